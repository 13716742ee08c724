"""Post-processing of a transfer (the paper's section 4.6) and the body mask.

The paper re-adds the base's global translation, restores bone lengths and low-pass filters
the result. Here:

* the low-pass filter acts on the transferred *change* (the delta of the data matrix), not on
  the result, so the base's own detail survives and ``amount = 0`` is the base exactly;
* translation, heading and bone lengths come back in
  :meth:`stylecomp.core.features.FeatureSpace.decode` (inverse kinematics for points);
* the body mask keeps the base's local transforms outside the chosen joints' subtrees;
* foot contacts are kept by :mod:`stylecomp.core.contacts`.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Literal

import numpy as np
from scipy.signal import butter, sosfiltfilt

from .contacts import Leg
from .errors import StylecompError
from .motion import Motion

MaskPreset = Literal["upper", "lower"]
MASK_PRESETS: tuple[str, ...] = ("upper", "lower")
# Butterworth order of the low-pass filter (run forwards and backwards: twice this in effect).
FILTER_ORDER = 4


def lowpass(
    values: np.ndarray, fps: float, cutoff_hz: float | None, order: int = FILTER_ORDER
) -> tuple[np.ndarray, str | None]:
    """Zero-phase Butterworth low-pass along the first axis.

    Parameters
    ----------
    values : ndarray of shape (F, ...)
        Signals over frames, e.g. a transfer's delta (F, D).
    fps : float
        Frames per second.
    cutoff_hz : float or None
        -3 dB frequency of each pass (Hz); None leaves the values as they are.
    order : int

    Returns
    -------
    filtered : ndarray of the shape of ``values``
        A new array (or ``values`` itself when nothing was filtered).
    note : str or None
        Why the filter was skipped, when it was although asked for.
    """
    if cutoff_hz is None:
        return values, None
    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0:
        raise StylecompError(f"the low-pass cutoff must be a positive frequency in Hz, got {cutoff_hz}")
    nyquist = 0.5 * fps
    if cutoff_hz >= nyquist:
        return (
            values,
            f"low-pass skipped: {cutoff_hz:g} Hz is not below the Nyquist frequency ({nyquist:g} Hz)",
        )
    frames = len(values)
    if frames < 4:
        return values, f"low-pass skipped: {frames} frames are too few to filter"
    sos = butter(order, cutoff_hz / nyquist, output="sos")
    # scipy's default pad (3 * (2 * sections + 1) samples) exceeds a short clip; reflect what
    # there is. An odd reflection continues each end's value and slope, so the ends stay put.
    padlen = min(3 * (2 * len(sos) + 1), frames - 1)
    return sosfiltfilt(sos, values, axis=0, padtype="odd", padlen=padlen), None


# ============================================================================ body mask
def subtree(skeleton, joint: int) -> np.ndarray:
    """Boolean (J,): ``joint`` and everything below it."""
    inside = np.zeros(skeleton.num_joints, dtype=bool)
    inside[joint] = True
    for i in range(joint + 1, skeleton.num_joints):
        p = skeleton.parents[i]
        if p >= 0 and inside[p]:
            inside[i] = True
    return inside


def lower_body(skeleton, legs: tuple[Leg, Leg], translation_joint: int) -> np.ndarray:
    """Boolean (J,): the translation joint, the joints between it and the legs, and the legs."""
    inside = np.zeros(skeleton.num_joints, dtype=bool)
    for leg in legs:
        inside |= subtree(skeleton, leg.top)
        j = int(skeleton.parents[leg.top])
        while j >= 0 and j != translation_joint:
            inside[j] = True
            j = int(skeleton.parents[j])
    inside[translation_joint] = True
    return inside


def body_mask(
    motion: Motion, mask: Sequence[str] | str | None, legs: tuple[Leg, Leg] | None, translation_joint: int
) -> np.ndarray | None:
    """The joints that take the style, boolean (J,), or None for the whole body.

    Parameters
    ----------
    motion : Motion
    mask : sequence of str, str or None
        Joint names (each brings its subtree), or one of the presets ``"upper"`` (from the
        spine up: everything below the translation joint that is not hips or legs) and
        ``"lower"`` (the translation joint, hips and legs). A comma-separated string is split.
    legs : tuple of Leg or None
        Needed by the presets.
    translation_joint : int

    Raises
    ------
    StylecompError
        Naming an unknown joint, with the closest names.
    """
    if mask is None:
        return None
    names = [m.strip() for m in (mask.split(",") if isinstance(mask, str) else mask) if m.strip()]
    if not names:
        return None
    sk = motion.skeleton
    body = subtree(sk, translation_joint)
    inside = np.zeros(sk.num_joints, dtype=bool)
    for name in names:
        if name in MASK_PRESETS:
            if legs is None:
                raise StylecompError(f"the {name!r} mask needs two legs, and none were found")
            lower = lower_body(sk, legs, translation_joint)
            inside |= lower if name == "lower" else body & ~lower
        elif name in sk:
            inside |= subtree(sk, sk.index(name))
        else:
            close = difflib.get_close_matches(name, sk.names + list(MASK_PRESETS), n=4, cutoff=0.5)
            hint = f"; close matches: {', '.join(close)}" if close else "; use joint names or 'upper'/'lower'"
            raise StylecompError(f"mask: no joint named {name!r}{hint}")
    return inside


def apply_mask(result: Motion, base: Motion, inside: np.ndarray | None) -> Motion:
    """Keep the base's local rotations and translations outside the mask."""
    if inside is None or inside.all():
        return result
    outside = ~inside
    rotations = result.rotations.copy()
    translations = result.translations.copy()
    rotations[:, outside] = base.rotations[:, outside]
    translations[:, outside] = base.translations[:, outside]
    # The base's quaternions may sit in the other hemisphere than the result's at a joint
    # boundary; each joint's sequence is continuous on its own, which is all that matters.
    return result.with_arrays(rotations, translations)
