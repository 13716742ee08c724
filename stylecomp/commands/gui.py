"""``stylecomp gui [A.bvh B.bvh | session.stylecomp]``: open the editor."""

from __future__ import annotations

import argparse
from pathlib import Path

from stylecomp.core.errors import StylecompError

HELP = "open the editor (default when no command is given)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "files",
        nargs="*",
        metavar="FILE",
        help="clip A and clip B (BVH), or a .stylecomp session; the bundled walk and sneak when omitted",
    )


def run(args: argparse.Namespace) -> int:
    files = [Path(f) for f in args.files]
    if len(files) > 2 or (len(files) == 2 and any(f.suffix == ".stylecomp" for f in files)):
        raise StylecompError("give two BVH clips (A and B), one clip, or one .stylecomp session")
    for f in files:
        if not f.is_file():
            raise StylecompError(f"{f}: no such file")
    try:
        from stylecomp.app import run_editor
    except ImportError as exc:  # a headless install: the engine works, the editor cannot
        raise StylecompError(f"the editor needs Qt for Python (PySide6) and moderngl: {exc}") from None
    return run_editor(files)
