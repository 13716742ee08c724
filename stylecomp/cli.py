"""The ``stylecomp`` command line.

Each subcommand lives in :mod:`stylecomp.commands` and is imported only when it runs, so
``stylecomp info`` never pays for Qt or scikit-learn. A subcommand module provides
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys

# name -> module under stylecomp.commands; the order is the order of ``--help``.
COMMANDS = {
    "gui": "gui",
    "info": "info",
    "convert": "convert",
    "decompose": "decompose",
    "transfer": "transfer",
    "batch": "batch",
    "map": "map",
    "retarget": "retarget",
    "demo": "demo",
    "render": "render",
    "samples": "samples",
}

# One-line help per command, kept here so ``--help`` imports no command module.
HELP = {
    "gui": "open the editor (default when no command is given)",
    "info": "summarise BVH files",
    "convert": "rewrite a BVH clip through the motion model, optionally resampled",
    "decompose": "split two clips into style components and print them",
    "transfer": "transfer the style of one clip onto another and write BVH",
    "batch": "transfer a style onto many clips (or a plan of pairs) on a Dask cluster",
    "map": "print (and write) the joint map between two clips' skeletons",
    "retarget": "put a clip onto another clip's skeleton and write BVH",
    "demo": "run the paper's walk/sneak transfer on the bundled samples",
    "render": "render a clip to an animated GIF or MP4 preview",
    "samples": "regenerate the bundled sample clips",
}


# argparse takes "-1" and "-0.5" as values but "-1e6" and "-inf" as unknown options, so
# ``--amount -1e6`` needed an "=". Every negative number in Python's spelling is a value here
# (no option of stylecomp looks like a number).
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors exit with status 2 and one line."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # pragma: no cover - exercised via CLI tests
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="stylecomp", description="Style components for motion capture.")
    from stylecomp import __version__

    parser.add_argument("--version", action="version", version=f"stylecomp {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    for name in COMMANDS:
        sub.add_parser(name, help=HELP[name])
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv:
        argv = ["gui"]
    if argv[0] in COMMANDS:
        name = argv[0]
        module = importlib.import_module(f"stylecomp.commands.{COMMANDS[name]}")
        sub = _Parser(prog=f"stylecomp {name}", description=HELP[name])
        module.add_arguments(sub)
        args = sub.parse_args(argv[1:])
        return _run(module, args)
    parser.parse_args(argv)  # prints help / version / a usage error
    return 0


def _run(module, args) -> int:
    from stylecomp.core.errors import StylecompError, printable

    try:
        code = int(module.run(args) or 0)
        sys.stdout.flush()  # here, where a closed pipe is caught, not at the interpreter's exit
        return code
    except BrokenPipeError:
        # The reader of stdout went away (``stylecomp info *.bvh | head``): stop quietly, as
        # the Python documentation's note on SIGPIPE does, pointing stdout at devnull so the
        # interpreter's final flush does not fail again.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except StylecompError as exc:
        print(f"stylecomp: error: {printable(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:
        # "FILE: why", as BVH errors, ``info`` and the editor put it.
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"stylecomp: error: {printable(where + str(exc.strerror or exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("stylecomp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
