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
        if f.suffix == ".stylecomp":
            _check_session(f)
    try:
        from stylecomp.app import run_editor
    except ImportError as exc:  # a headless install: the engine works, the editor cannot
        raise StylecompError(f"the editor needs Qt for Python (PySide6) and moderngl: {exc}") from None
    return run_editor(files)


def _check_session(path: Path) -> None:
    """A session that cannot be opened is one line here, before any window: the schema
    (:mod:`stylecomp.session.schema`), its clips found, and each clip a readable BVH file."""
    from stylecomp.io.bvh import read_bvh
    from stylecomp.session.project import read_project, state_from_project

    state = state_from_project(read_project(path), path)
    for clip in (state.path_a, state.path_b):
        if clip is not None:
            read_bvh(clip)
