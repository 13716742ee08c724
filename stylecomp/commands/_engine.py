"""Options and helpers shared by ``stylecomp decompose``, ``transfer``, ``batch`` and ``demo``.

Nothing here imports Qt or the renderer: these commands run on machines without either.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from stylecomp.core.errors import StylecompError
from stylecomp.io.files import write_text_atomic  # re-exported for the commands

REPRESENTATIONS = ("points", "quaternions", "euler")
ALIGNMENTS = ("auto", "phase", "dtw")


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
    parser.add_argument("--up", choices=("auto", "x", "y", "z"), default="auto",
                        help="the clips' up axis (default auto: found from each body)")
    parser.add_argument("--max-iter", type=int, default=1000, metavar="N",
                        help="FastICA's iteration limit (default 1000); a fit that reaches it is "
                        "kept, with a warning")


def add_transfer_arguments(parser: argparse.ArgumentParser) -> None:
    """Every option of a transfer besides its files: the decomposition's
    (:func:`add_decomposition_arguments`), ``--components``, ``--amount``, ``--warp-dof``,
    ``--align``, ``--warp-band``, ``--cutoff``, ``--keep-feet`` and ``--mask``. ``transfer`` takes them for
    one pair, ``batch`` for every job."""
    add_decomposition_arguments(parser)
    parser.add_argument("--components", default="auto", metavar="auto|I,J",
                        help="the style component(s): 'auto' (the suggestion, default) or indices such as 2,4")
    parser.add_argument("--amount", type=float, default=1.0,
                        help="how much style: 0 = BASE, 1 = full (default), >1 exaggerates, <0 pushes away")
    parser.add_argument("--warp-dof", default="auto", metavar="auto|NAME",
                        help="the DOF to time-warp on: 'auto' (left/right-aware gait phase), a channel "
                        "such as LeftUpLeg.Xrotation or a coordinate such as LeftFoot.y")
    parser.add_argument("--align", choices=ALIGNMENTS, default="auto",
                        help="align the clips by gait phase (auto: where both have a clear cycle and the "
                        "warp DOF is auto) or by DTW on --warp-dof (default auto)")
    parser.add_argument("--warp-band", type=float, default=None, metavar="FRACTION",
                        help="keep the time warp within this fraction of the longer clip of the "
                        "straight diagonal (Sakoe-Chiba band; default: free)")
    parser.add_argument("--cutoff", default="6", metavar="HZ|none",
                        help="low-pass cutoff of the transferred change in Hz, or 'none' (default 6)")
    parser.add_argument("--keep-feet", action=argparse.BooleanOptionalAction, default=True,
                        help="pin the feet where BASE has them planted (default on)")
    parser.add_argument("--mask", default=None, metavar="JOINT,...|upper|lower",
                        help="apply the style only to these joints' subtrees, or the upper or lower body")


def transfer_settings(args: argparse.Namespace) -> dict:
    """Keyword arguments of :class:`~stylecomp.core.pipeline.TransferSettings` from the
    options of :func:`add_transfer_arguments` (checked; no engine module imported)."""
    band = args.warp_band
    if band is not None and not (finite(band, "--warp-band") >= 0):
        raise StylecompError(f"--warp-band must be a fraction of at least 0, got {band:g}")
    return {"components": parse_components(args.components), "amount": finite(args.amount, "--amount"),
            "warp_dof": args.warp_dof, "cutoff_hz": parse_cutoff(args.cutoff), "keep_feet": args.keep_feet,
            "mask": parse_mask(args.mask), "warp_band": band, "align": args.align}


def decomposition_options(args: argparse.Namespace) -> dict:
    """Keyword arguments of :class:`StyleDecomposition` from the parsed options."""
    if args.variance is not None and not 0.0 < args.variance <= 1.0:
        raise StylecompError(f"--variance must lie in (0, 1], got {args.variance:g}")
    if args.variance is None and args.k < 1:
        raise StylecompError(f"-k must be at least 1, got {args.k}")
    max_iter = args.max_iter
    if max_iter < 1:
        raise StylecompError(f"--max-iter must be at least 1, got {max_iter}")
    return {"n_components": None if args.variance is not None else args.k, "variance": args.variance,
            "representation": args.representation, "seed": args.seed, "up": args.up,
            "max_iter": max_iter}


def same_file(a: Path, b: Path) -> bool:
    """True when both paths name one file (or one path that does not exist yet)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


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
    return values


def parse_mask(text: str | None) -> list[str] | None:
    """``"upper"``, ``"lower"`` or comma-separated joint names; None for the whole body."""
    if text is None:
        return None
    names = [part.strip() for part in text.split(",") if part.strip()]
    return names or None


def warn(notes) -> list[str]:
    """Print the notes that are warnings (a fit that did not converge) on stderr as
    ``stylecomp: warning: ...`` lines, where a script or a terminal sees them even when
    stdout is redirected; return the other notes, without duplicates, in order."""
    from stylecomp.core.decompose import NOT_CONVERGED

    rest = []
    for note in dict.fromkeys(notes):
        if note.startswith(NOT_CONVERGED):
            print(f"stylecomp: warning: {note}", file=sys.stderr)
        else:
            rest.append(note)
    return rest


def finite(value: float, option: str) -> float:
    if not math.isfinite(value):
        raise StylecompError(f"{option} must be a finite number, got {value}")
    return value
