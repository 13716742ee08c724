"""Options and helpers shared by ``stylecomp decompose``, ``transfer``, ``batch`` and ``demo``.

Nothing here imports Qt or the renderer: these commands run on machines without either.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from stylecomp.core.errors import StylecompError, printable
from stylecomp.core.vocabulary import (  # the values' parsers are the engine's, shared with batch plans
    ALIGNMENTS,
    REPRESENTATIONS,
    UP_CHOICES,
    check_fit_params,
    finite,
    parse_components,
    parse_cutoff,
    parse_mask,
)

# Re-exported for the commands: the output checks and the one atomic writer.
from stylecomp.io.files import check_outputs, same_file, write_text_atomic, write_texts_atomic  # noqa: F401


def add_decomposition_arguments(parser: argparse.ArgumentParser) -> None:
    """``-k``/``--variance``, ``--representation``, ``--seed``, ``--up``."""
    size = parser.add_mutually_exclusive_group()
    size.add_argument(
        "-k",
        dest="k",
        type=int,
        default=5,
        metavar="K",
        help="number of style components (default 5); where the suggested ones cover less than "
        "80%% of the clips' difference, up to 3 more are tried (--exact-k keeps K)",
    )
    size.add_argument(
        "--variance",
        type=float,
        default=None,
        metavar="FRACTION",
        help="instead of -k: as many components as cover this fraction of the variance, e.g. 0.95",
    )
    parser.add_argument(
        "--exact-k",
        action="store_true",
        help="exactly K components, never more (see -k)",
    )
    parser.add_argument(
        "--representation",
        choices=REPRESENTATIONS,
        default="points",
        help="what the decomposition sees (default points)",
    )
    parser.add_argument("--seed", type=int, default=0, help="FastICA's random seed (default 0)")
    parser.add_argument(
        "--up",
        choices=UP_CHOICES,
        default="auto",
        help="the clips' up axis (default auto: found from each body)",
    )
    parser.add_argument(
        "--max-iter",
        type=int,
        default=1000,
        metavar="N",
        help="FastICA's iteration limit (default 1000); a fit that reaches it is kept, with a warning",
    )


def add_transfer_arguments(parser: argparse.ArgumentParser) -> None:
    """Every option of a transfer besides its files: the decomposition's
    (:func:`add_decomposition_arguments`), ``--components``, ``--amount``, ``--warp-dof``,
    ``--align``, ``--warp-band``, ``--cutoff``, ``--keep-feet`` and ``--mask``. ``transfer`` takes them for
    one pair, ``batch`` for every job."""
    add_decomposition_arguments(parser)
    parser.add_argument(
        "--components",
        default="auto",
        metavar="auto|I,J",
        help="the style component(s): 'auto' (the suggestion, default) or indices such as 2,4",
    )
    parser.add_argument(
        "--amount",
        type=float,
        default=1.0,
        help="how much style: 0 = BASE, 1 = full (default), >1 exaggerates, <0 pushes away",
    )
    parser.add_argument(
        "--warp-dof",
        default="auto",
        metavar="auto|NAME",
        help="the DOF to time-warp on: 'auto' (left/right-aware gait phase), a channel "
        "such as LeftUpLeg.Xrotation or a coordinate such as LeftFoot.y",
    )
    parser.add_argument(
        "--align",
        choices=ALIGNMENTS,
        default="auto",
        help="align the clips by gait phase (auto: where both have a clear cycle and the "
        "warp DOF is auto) or by DTW on --warp-dof (default auto)",
    )
    parser.add_argument(
        "--warp-band",
        type=float,
        default=None,
        metavar="FRACTION",
        help="keep the time warp within this fraction of the longer clip of the "
        "straight diagonal (Sakoe-Chiba band; default: free)",
    )
    parser.add_argument(
        "--cutoff",
        default="6",
        metavar="HZ|none",
        help="low-pass cutoff of the transferred change in Hz, or 'none' (default 6)",
    )
    parser.add_argument(
        "--keep-feet",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="pin the feet where BASE has them planted (default on)",
    )
    parser.add_argument(
        "--mask",
        default=None,
        metavar="JOINT,...|upper|lower",
        help="apply the style only to these joints' subtrees, or the upper or lower body",
    )


def transfer_settings(args: argparse.Namespace) -> dict:
    """Keyword arguments of :class:`~stylecomp.core.pipeline.TransferSettings` from the
    options of :func:`add_transfer_arguments` (checked; no engine module imported)."""
    band = args.warp_band
    if band is not None and not (finite(band, "--warp-band") >= 0):
        raise StylecompError(f"--warp-band must be a fraction of at least 0, got {band:g}")
    return {
        "components": parse_components(args.components),
        "amount": finite(args.amount, "--amount"),
        "warp_dof": args.warp_dof,
        "cutoff_hz": parse_cutoff(args.cutoff),
        "keep_feet": args.keep_feet,
        "mask": parse_mask(args.mask),
        "warp_band": band,
        "align": args.align,
    }


# The decomposition's parameters as the command line spells them, for the engine's messages.
_OPTION_NAMES = {
    "n_components": "-k",
    "variance": "--variance",
    "representation": "--representation",
    "seed": "--seed",
    "max_iter": "--max-iter",
}


def decomposition_options(args: argparse.Namespace) -> dict:
    """Keyword arguments of :class:`StyleDecomposition` from the parsed options, checked by the
    engine's own validator (:func:`stylecomp.core.vocabulary.check_fit_params`)."""
    if args.variance is not None:
        finite(args.variance, "--variance")
    k = None if args.variance is not None else args.k
    check_fit_params(k, args.variance, args.representation, args.seed, args.max_iter, names=_OPTION_NAMES)
    return {
        "n_components": k,
        "variance": args.variance,
        "representation": args.representation,
        "seed": args.seed,
        "up": args.up,
        "max_iter": args.max_iter,
        "grow": not args.exact_k,
    }


def add_force_argument(parser: argparse.ArgumentParser) -> None:
    """``--force``: replace write-protected outputs (never an input, a folder or a device)."""
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace outputs that are write-protected (inputs, folders, FIFOs and "
        "devices are never replaced)",
    )


def refuse_overwrite(output: Path, inputs: list[Path], what: str = "output") -> None:
    """StylecompError when ``output`` is one of ``inputs``."""
    for path in inputs:
        if same_file(output, path):
            raise StylecompError(
                f"{output}: refusing to overwrite the input file {path} with the {what}; choose another name"
            )


def require_folders(outputs: list[Path]) -> None:
    """StylecompError unless every output's folder exists: checked before any work, so a
    typo in the last of several outputs does not leave the first ones written."""
    for out in outputs:
        folder = os.path.dirname(os.path.realpath(out))
        if not os.path.isdir(folder):
            raise StylecompError(
                f"{out}: cannot write: the folder {os.path.dirname(out) or folder} "
                "does not exist; nothing was written"
            )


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


def split_reference(motion):
    """``motion`` without the reference pose before its motion, and how many frames that was."""
    from stylecomp.core.reference import reference_frames

    n = reference_frames(motion)
    return (motion[n:] if n else motion), n
