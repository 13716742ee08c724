"""Options and helpers shared by ``stylecomp decompose``, ``transfer`` and ``demo``.

Nothing here imports Qt or the renderer: these commands run on machines without either.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from stylecomp.core import limits
from stylecomp.core.errors import StylecompError, printable
# Re-exported for the commands: the output checks and the one atomic writer.
from stylecomp.io.files import check_outputs, same_file, write_text_atomic, write_texts_atomic  # noqa: F401

REPRESENTATIONS = ("points", "quaternions", "euler")


def add_decomposition_arguments(parser: argparse.ArgumentParser) -> None:
    """``-k``/``--variance``, ``--representation``, ``--seed``, ``--up``."""
    size = parser.add_mutually_exclusive_group()
    size.add_argument("-k", dest="k", type=int, default=5, metavar="K",
                      help="number of style components (default 5)")
    size.add_argument("--variance", type=float, default=None, metavar="FRACTION",
                      help="instead of -k: as many components as cover this fraction of the "
                      "variance, e.g. 0.95")
    parser.add_argument("--representation", choices=REPRESENTATIONS, default="points",
                        help="what the decomposition sees (default points)")
    parser.add_argument("--seed", type=int, default=0, help="FastICA's random seed (default 0)")
    parser.add_argument("--up", choices=("x", "y", "z"), default="y", help="the clips' up axis (default y)")
    parser.add_argument("--max-iter", type=int, default=1000, metavar="N",
                        help="FastICA's iteration limit (default 1000); a fit that reaches it is "
                        "kept, with a warning")


def decomposition_options(args: argparse.Namespace) -> dict:
    """Keyword arguments of :class:`StyleDecomposition` from the parsed options."""
    if args.variance is not None and not 0.0 < args.variance <= 1.0:
        raise StylecompError(f"--variance must lie in (0, 1], got {args.variance:g}")
    if args.variance is None and args.k < 1:
        raise StylecompError(f"-k must be at least 1, got {args.k}")
    low, high = limits.SEED_RANGE
    if not low <= args.seed <= high:
        raise StylecompError(f"--seed must be a whole number from {low} to {high}, got {args.seed}")
    max_iter = args.max_iter
    if max_iter < 1:
        raise StylecompError(f"--max-iter must be at least 1, got {max_iter}")
    return {"n_components": None if args.variance is not None else args.k, "variance": args.variance,
            "representation": args.representation, "seed": args.seed, "up": args.up,
            "max_iter": max_iter}


def add_force_argument(parser: argparse.ArgumentParser) -> None:
    """``--force``: replace write-protected outputs (never an input, a folder or a device)."""
    parser.add_argument("--force", action="store_true",
                        help="replace outputs that are write-protected (inputs, folders, FIFOs and "
                        "devices are never replaced)")


def refuse_overwrite(output: Path, inputs: list[Path], what: str = "output") -> None:
    """StylecompError when ``output`` is one of ``inputs``."""
    for path in inputs:
        if same_file(output, path):
            raise StylecompError(f"{output}: refusing to overwrite the input file {path} with the "
                                 f"{what}; choose another name")


def require_folders(outputs: list[Path]) -> None:
    """StylecompError unless every output's folder exists: checked before any work, so a
    typo in the last of several outputs does not leave the first ones written."""
    for out in outputs:
        folder = os.path.dirname(os.path.realpath(out))
        if not os.path.isdir(folder):
            raise StylecompError(f"{out}: cannot write: the folder {os.path.dirname(out) or folder} "
                                 "does not exist; nothing was written")


def parse_cutoff(text: str) -> float | None:
    """``"6"`` -> 6.0; ``"none"``/``"off"`` -> None."""
    if text.strip().lower() in ("none", "off", "0"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise StylecompError(f"--cutoff expects a frequency in Hz or 'none', got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise StylecompError(f"--cutoff must be a positive frequency in Hz, got {text!r}")
    low, high = limits.CUTOFF_RANGE_HZ
    if not low <= value <= high:
        raise StylecompError(f"--cutoff must lie between {low:g} and {high:g} Hz (or be 'none'), got {text}")
    return value


def parse_components(text: str) -> list[int] | str:
    """``"auto"`` or a comma-separated list of component indices such as ``"0,2"``."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        values = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise StylecompError(f"--components expects 'auto' or indices such as 0,2; got {text!r}") from None
    if not values:
        raise StylecompError("--components needs at least one index (or 'auto')")
    twice = sorted({v for v in values if values.count(v) > 1})
    if twice:
        raise StylecompError(f"--components names component {twice[0]} more than once ({text!r}); "
                             "list each component once (use --amount for more of it)")
    return values


def parse_mask(text: str | None) -> list[str] | None:
    """``"upper"``, ``"lower"`` or comma-separated joint names; None for the whole body."""
    if text is None:
        return None
    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        raise StylecompError(f"--mask {text!r} names no joint; give joint names, 'upper' or 'lower' "
                             "(leave --mask out for the whole body)")
    return names


def warn(notes) -> list[str]:
    """Print the notes that are warnings (a fit that did not converge) on stderr as
    ``stylecomp: warning: ...`` lines, where a script or a terminal sees them even when
    stdout is redirected; return the other notes, without duplicates, in order."""
    from stylecomp.core.decompose import NOT_CONVERGED

    rest = []
    for note in dict.fromkeys(notes):
        if note.startswith(NOT_CONVERGED):
            print(f"stylecomp: warning: {printable(note)}", file=sys.stderr)
        else:
            rest.append(printable(note))
    return rest


def finite(value: float, option: str) -> float:
    if not math.isfinite(value):
        raise StylecompError(f"{option} must be a finite number, got {value}")
    return value
