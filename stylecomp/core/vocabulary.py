"""The words every layer shares, and the one check of the decomposition's parameters.

The engine, the session, the editor's controls, the command line, batch plans and project
files all speak of the same things: the two clips, the transfer directions, the
representations, the up axes, the alignments, the body-mask presets and the limits of k, the
amount and the seed. They are spelled here once; :func:`check_fit_params` is the one validator
of the fit parameters, so a value the engine refuses is refused with the same words whether
it came from a spin box, a flag, a plan's cell or a project file.

Glossary
--------
clip
    ``"a"`` or ``"b"``: the first and the second clip of a decomposition. The joined
    timeline (A's frames, then B's) is ``"ab"``.
direction
    ``"a_gets_b"`` (A is the base and takes B's style) or ``"b_gets_a"``; the editor may show
    ``"both"``.
representation
    What the decomposition sees of a pose: ``"points"`` (joint positions), ``"quaternions"``
    or ``"euler"`` (the file's own angles).
up
    The axis the body stands along; ``"auto"`` finds it from the body.
alignment
    How the style clip is aligned to the base: ``"phase"`` (gait phase), ``"dtw"`` (dynamic
    time warping on a DOF) or ``"auto"`` (phase where both clips have a clear cycle).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Literal, get_args

from .errors import StylecompError

Clip = Literal["a", "b"]
CLIPS: tuple[Clip, ...] = get_args(Clip)
Timing = Literal["a", "b", "ab"]
"""Which timeline a frame number counts on: one clip's, or the joined clip's."""

Direction = Literal["a_gets_b", "b_gets_a"]
DIRECTIONS: tuple[Direction, ...] = get_args(Direction)
SessionDirection = Literal["a_gets_b", "b_gets_a", "both"]
SESSION_DIRECTIONS: tuple[SessionDirection, ...] = get_args(SessionDirection)

Representation = Literal["points", "quaternions", "euler"]
REPRESENTATIONS: tuple[Representation, ...] = get_args(Representation)

Up = Literal["x", "y", "z"]
UP_AXES: tuple[Up, ...] = get_args(Up)
UP_CHOICES: tuple[str, ...] = ("auto", *UP_AXES)

Alignment = Literal["auto", "phase", "dtw"]
ALIGNMENTS: tuple[Alignment, ...] = get_args(Alignment)

MASK_PRESETS: tuple[str, ...] = ("upper", "lower")
"""Body-mask presets, beside joint names: the joints above or below the hips."""

# k: FastICA of more sources than this on a few hundred frames finds noise, and the editor
# shows one viewport per component; the suggestion tries every subset up to 12 components.
MIN_COMPONENTS = 1
MAX_COMPONENTS = 64
DEFAULT_COMPONENTS = 5

# The largest amount (or scale factor) accepted. The change grows with the amount (a hips
# height change of 14 cm puts the root 140 km away at 1e6): up to here world positions
# still hold the bones to 1e-10 of their length; at 1e15 they are 7 % off and at 1e300 the
# arithmetic overflows. A slider never goes near it: this guards against a typing slip.
MAX_AMOUNT = 1e6

# FastICA's seed. numpy's generator takes 0 to 2**32 - 1; the editor's spin box holds a C int,
# so every door stops at 2**31 - 1 (a seed the command line takes, the editor can show).
MAX_SEED = 2**31 - 1
SEED_RANGE = (0, MAX_SEED)
K_RANGE = (MIN_COMPONENTS, MAX_COMPONENTS)
# The editor's variance target (its spin box is in percent, 50 to 100).
EDITOR_VARIANCE_RANGE = (0.5, 1.0)
# The editor's amount slider and spin box, and its component scale factors. A session file
# outside them is clamped to them, with a message.
EDITOR_AMOUNT_RANGE = (-1.0, 2.0)
EDITOR_SCALE_RANGE = (-1.0, 3.0)
# The low-pass cutoff of the transferred change, Hz. Below 0.01 Hz (a 100 s period) the
# filter would remove everything a clip of any real length holds, and scipy's Butterworth
# design loses its precision; above 1000 Hz it is above the Nyquist frequency of any capture.
CUTOFF_RANGE_HZ = (0.01, 1000.0)
# The editor's cutoff spin box (one decimal; 0 is off).
EDITOR_CUTOFF_RANGE_HZ = (0.1, 30.0)
# The body height (file units, along the up axis) the engine works with: 1e-3 to 1e6 holds
# metres, centimetres, millimetres and CMU's units with room to spare either way. Outside it
# fixed tolerances of the solvers would start to tell, so such clips are refused.
HEIGHT_RANGE = (1e-3, 1e6)
# Joints a decomposition takes: 13 times the largest real rig seen (75 joints with fingers).
# Reading, converting and rendering take any number; the heading and foot analysis of a
# transfer grow with the square of a long chain's depth (a 10,000-joint chain took 34 s and
# 2.7 GB), so larger skeletons are refused at once.
MAX_JOINTS = 1000
# Warp DOF names, joint names in a mask: longer than any a BVH file holds.
MAX_NAME = 1000


def in_range(value: float, bounds: tuple[float, float]) -> bool:
    """``bounds[0] <= value <= bounds[1]``."""
    return bounds[0] <= value <= bounds[1]


def check_fit_params(
    n_components: int | None = DEFAULT_COMPONENTS,
    variance: float | None = None,
    representation: str = "points",
    seed: int = 0,
    max_iter: int = 1000,
    names: Mapping[str, str] | None = None,
) -> None:
    """Refuse fit parameters the decomposition cannot use, saying which and why.

    Parameters
    ----------
    n_components : int or None
        Number of components k, :data:`MIN_COMPONENTS` to :data:`MAX_COMPONENTS`; None lets
        ``variance`` decide.
    variance : float or None
        Share of the variance to cover, in (0, 1]; used when ``n_components`` is None.
    representation : {"points", "quaternions", "euler"}
    seed : int
        FastICA's seed, 0 to :data:`MAX_SEED`.
    max_iter : int
        FastICA's iteration limit, at least 1.
    names : mapping, optional
        What the user calls each parameter where it came from, for the message (the command
        line passes ``{"n_components": "-k", "seed": "--seed", ...}``; a plan its column names).

    Raises
    ------
    StylecompError
        For the first parameter out of range (booleans and non-integers count as wrong types).
    """
    name = {**_PARAM_NAMES, **(names or {})}
    if n_components is None and variance is None:
        raise StylecompError(f"give {name['n_components']} or {name['variance']}")
    if n_components is not None:
        if not _is_int(n_components) or not MIN_COMPONENTS <= n_components <= MAX_COMPONENTS:
            raise StylecompError(
                f"{name['n_components']} must be a whole number from {MIN_COMPONENTS} to "
                f"{MAX_COMPONENTS}, got {n_components!r}"
            )
    if variance is not None:
        if (
            isinstance(variance, bool)
            or not isinstance(variance, (int, float))
            or not math.isfinite(variance)
            or not 0.0 < variance <= 1.0
        ):
            raise StylecompError(f"{name['variance']} must lie in (0, 1], got {variance!r}")
    if representation not in REPRESENTATIONS:
        raise StylecompError(
            f"unknown {name['representation']} {representation!r}; choose one of {', '.join(REPRESENTATIONS)}"
        )
    if not _is_int(seed) or not 0 <= seed <= MAX_SEED:
        raise StylecompError(f"{name['seed']} must be a whole number from 0 to {MAX_SEED}, got {seed!r}")
    if not _is_int(max_iter) or max_iter < 1:
        raise StylecompError(f"{name['max_iter']} must be a whole number of at least 1, got {max_iter!r}")


_PARAM_NAMES = {
    "n_components": "the number of components (k)",
    "variance": "the variance target",
    "representation": "representation",
    "seed": "the seed",
    "max_iter": "the iteration limit",
}


def _is_int(value: object) -> bool:
    # numpy integers count; True and False are not numbers of components.
    return not isinstance(value, bool) and hasattr(value, "__index__")


# ----------------------------------------------------------- values typed as text
def finite(value: float, option: str) -> float:
    """``value`` when it is a finite number; else an error naming ``option``."""
    if not math.isfinite(value):
        raise StylecompError(f"{option} must be a finite number, got {value}")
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
    negative = [v for v in values if v < 0]
    if negative:
        raise StylecompError(f"--components are indices from 0 up, got {negative[0]}")
    twice = sorted({v for v in values if values.count(v) > 1})
    if twice:
        # A component named twice would count twice: say so rather than double its amount.
        raise StylecompError(
            f"--components names component {twice[0]} more than once ({text!r}); "
            "list each component once (use --amount for more of it)"
        )
    return values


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
    low, high = CUTOFF_RANGE_HZ
    if not low <= value <= high:
        raise StylecompError(f"--cutoff must lie between {low:g} and {high:g} Hz (or be 'none'), got {text}")
    return value


def parse_mask(text: str | None) -> list[str] | None:
    """``"upper"``, ``"lower"`` or comma-separated joint names; None for the whole body."""
    if text is None:
        return None
    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        # An empty list is not "the whole body": that is what leaving --mask out means.
        raise StylecompError(
            f"--mask {text!r} names no joint; give joint names, 'upper' or 'lower' "
            "(leave --mask out for the whole body)"
        )
    return names
