"""Gait phase: where in its step cycle every frame of a walk or a run is, and alignment by it.

The curve is the one the auto warp DOF uses (:mod:`stylecomp.core.dtw`): the left ankle's
offset from the right along the pelvis's forward direction. It has one period per gait cycle
and changes sign between the steps: it crosses zero upwards in the middle of one leg's swing
and downwards in the middle of the other's. Those crossings are the landmarks; the phase (in
cycles, unwrapped) is 0, 1, 2, ... at the upward ones and 0.5, 1.5, ... at the downward
ones, a quarter at the extremes between them (a foot furthest ahead), linear in between, so
a fractional phase below 0.5 is always the same leg's step.

Phase alignment maps every base frame to the style frame at the same fractional phase (left
steps to left steps), looping the style's whole cycles when it has fewer steps than the base.
Unlike DTW it never holds the style still: the style plays at the base's cadence, cycle for
cycle. It needs a clear cycle in both clips (:func:`gait_phase` says when there is none: no
legs, feet that hardly pass each other, crossings at irregular intervals or long stretches
without any); the caller falls back to DTW then.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .errors import StylecompError
from .motion import Motion
from .vocabulary import Up

# The curve is smoothed by a Gaussian of this many seconds before its crossings are found.
_SMOOTH_SECONDS = 0.03
# Hysteresis: a crossing counts once the curve has gone this many standard deviations past
# zero on the other side (mocap jitter near zero makes no landmarks).
_HYSTERESIS = 0.3
# A clear cycle: every half-cycle within these multiples of the median half-cycle ...
_IRREGULAR = (0.4, 2.5)
# ... and no more than this many median half-cycles before the first or after the last landmark.
_END_GAP = 2.0
# Harmonics of the gait phase a cyclic source is fitted with (:func:`cyclic_share`).
_HARMONICS = 2


@dataclass
class GaitPhase:
    """The gait phase of a clip.

    Attributes
    ----------
    name : str
        What the phase was measured on, e.g. ``"Foot_L-Foot_R forward offset"``.
    signal : ndarray of shape (F,)
        The curve (file units).
    phase : ndarray of shape (F,)
        Unwrapped phase in cycles, strictly increasing; extrapolated at the clip's mean
        cadence before the first landmark and after the last.
    landmarks : ndarray of shape (n,)
        Fractional frames of the landmarks (crossings and extremes), n >= 2.
    first, last : float
        The phase at the first and at the last landmark.
    """

    name: str
    signal: np.ndarray
    phase: np.ndarray
    landmarks: np.ndarray
    first: float
    last: float

    @property
    def cycles(self) -> float:
        """Whole and partial cycles between the first and the last landmark."""
        return self.last - self.first


def gait_curve(motion: Motion, up: Up = "y") -> tuple[str, np.ndarray] | None:
    """The left-minus-right ankle curve, or None where the clip has no gait (no legs, or
    feet that hardly pass each other: the auto DOF's own test)."""
    from .contacts import find_legs
    from .dtw import _MIN_GAIT, _auto_signal
    from .kinematics import joint_positions

    try:
        name, signal = _auto_signal(motion, up)
        left, _ = find_legs(motion, up=up)
    except StylecompError:
        return None
    sample = motion[:: max(1, motion.num_frames // 64)]
    pos, _ = joint_positions(sample, [left.hip, left.ankle])
    leg = float(np.mean(np.linalg.norm(pos[:, 0] - pos[:, 1], axis=-1)))
    if not np.all(np.isfinite(signal)) or np.std(signal) < _MIN_GAIT * leg:
        return None
    return name.removeprefix("auto: "), signal


def gait_phase(motion: Motion, up: Up = "y") -> GaitPhase | None:
    """The clip's gait phase, or None where it has no clear cycle (module docstring)."""
    curve = gait_curve(motion, up)
    if curve is None:
        return None
    name, signal = curve
    landmarks, values = _landmarks(signal, motion.fps)
    if len(landmarks) < 2:
        return None
    # Frames per cycle over every stretch between landmarks: a clear cycle keeps to its pace.
    pace = np.diff(landmarks) / np.diff(values)
    median = float(np.median(pace))
    if median <= 0 or pace.min() < _IRREGULAR[0] * median or pace.max() > _IRREGULAR[1] * median:
        return None
    half = 0.5 * median
    if landmarks[0] > _END_GAP * half or (len(signal) - 1 - landmarks[-1]) > _END_GAP * half:
        return None
    rate = (values[-1] - values[0]) / (landmarks[-1] - landmarks[0])
    frames = np.arange(len(signal), dtype=np.float64)
    phase = np.interp(frames, landmarks, values)
    before, after = frames < landmarks[0], frames > landmarks[-1]
    phase[before] = values[0] - rate * (landmarks[0] - frames[before])
    phase[after] = values[-1] + rate * (frames[after] - landmarks[-1])
    return GaitPhase(name, signal, phase, landmarks, float(values[0]), float(values[-1]))


def _landmarks(signal: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Fractional frames of the curve's landmarks and their phases (cycles), both (n,).

    The zero crossings (with hysteresis) at whole and half cycles, and the curve's extremes
    between them at the quarters (one leg furthest ahead: about its heel strike). Extremes
    before the first crossing and after the last count where they lie inside the clip, so a
    run of one cycle (24 frames) still has a cadence.
    """
    empty = np.zeros(0), np.zeros(0)
    s = np.asarray(signal, dtype=np.float64)
    s = s - s.mean()
    sigma = _SMOOTH_SECONDS * fps
    if sigma >= 0.5 and len(s) > 4:
        s = gaussian_filter1d(s, sigma, mode="nearest")
    threshold = _HYSTERESIS * float(np.std(s))
    if threshold <= 0:
        return empty
    beyond = np.flatnonzero(np.abs(s) > threshold)
    if len(beyond) < 2:
        return empty
    sign = np.sign(s[beyond])
    switch = np.flatnonzero(sign[1:] != sign[:-1])  # between beyond[k] and beyond[k + 1]
    if len(switch) == 0:
        return empty
    raw = np.flatnonzero(np.signbit(s[:-1]) != np.signbit(s[1:]))  # s changes sign after raw[i]
    ends = beyond[switch + 1]
    # The last raw crossing before the curve is past the threshold on the other side.
    i = raw[np.searchsorted(raw, ends) - 1]
    crossings = i + s[i] / (s[i] - s[i + 1])
    phases = (0.0 if sign[switch[0] + 1] > 0 else 0.5) + 0.5 * np.arange(len(crossings))
    frames, values = list(crossings), list(phases)
    bounds = np.concatenate([[0.0], crossings, [len(s) - 1.0]])
    for k in range(len(bounds) - 1):
        lo, hi = int(np.ceil(bounds[k])), int(np.floor(bounds[k + 1]))
        if hi - lo < 2:
            continue
        j = lo + int(np.argmax(np.abs(s[lo : hi + 1])))
        if j in (0, len(s) - 1) or abs(s[j]) <= threshold:
            continue  # the clip starts or ends before the extreme: it is not one
        frames.append(j + _vertex(s[j - 1], s[j], s[j + 1]))
        values.append(phases[k] - 0.25 if k < len(crossings) else phases[-1] + 0.25)
    order = np.argsort(frames)
    return np.asarray(frames)[order], np.asarray(values)[order]


def _vertex(a: float, b: float, c: float) -> float:
    """Offset (-0.5..0.5) of a parabola's vertex through three equally spaced values."""
    d = a - 2.0 * b + c
    return 0.0 if d == 0 else float(np.clip(0.5 * (a - c) / d, -0.5, 0.5))


def phase_style_time(base: GaitPhase, style: GaitPhase) -> tuple[np.ndarray, bool] | None:
    """For every base frame, the fractional style frame at the same point of the step.

    The style's phase is the base's plus a whole number of cycles (chosen to centre the base
    on the style clip), so the same leg is in the same part of its step. Where that falls
    outside the style clip, whole cycles of the style between its first and last landmarks
    are looped. None when the style has less than one whole cycle to loop and would need it.

    Returns
    -------
    style_time : ndarray of shape (Fbase,)
    looped : bool
        Whether any base frame needed a looped cycle.
    """
    shift = np.round(0.5 * (style.phase[0] + style.phase[-1]) - 0.5 * (base.phase[0] + base.phase[-1]))
    p = base.phase + shift
    lo, hi = style.phase[0], style.phase[-1]
    outside = (p < lo) | (p > hi)
    if outside.any():
        loop = np.floor(style.cycles + 1e-9)
        if loop < 1:
            return None
        above, below = p > hi, p < lo
        p[above] -= loop * np.ceil((p[above] - style.last) / loop)
        p[below] += loop * np.ceil((style.first - p[below]) / loop)
    frames = np.arange(len(style.phase), dtype=np.float64)
    return np.interp(p, style.phase, frames), bool(outside.any())


def cyclic_share(sources: np.ndarray, phase: GaitPhase) -> np.ndarray:
    """Share of each source's variance over a clip that follows the clip's gait cycle, (k,).

    The R^2 of a least-squares fit of each source (F, k) by a constant and the first two
    harmonics of the gait phase: 1 for a source that repeats every cycle (a leg's swing),
    near 0 for one that does not (a posture held through the clip, a drift).
    """
    angle = 2.0 * np.pi * phase.phase
    basis = [np.ones_like(angle)]
    for h in range(1, _HARMONICS + 1):
        basis += [np.sin(h * angle), np.cos(h * angle)]
    A = np.stack(basis, axis=1)
    coef, *_ = np.linalg.lstsq(A, sources, rcond=None)
    residual = sources - A @ coef
    var = sources.var(axis=0)
    return np.where(var > 1e-12, 1.0 - residual.var(axis=0) / np.maximum(var, 1e-12), 0.0)


# Default of :func:`phase_warp`'s phases: not known to the caller, to be measured (None is an
# answer: the clip has no clear cycle).
UNKNOWN = object()


def phase_warp(base: Motion, style: Motion, up: Up = "y", base_phase=UNKNOWN, style_phase=UNKNOWN):
    """A :class:`~stylecomp.core.dtw.Warp` by gait phase, or None where either clip has no
    clear cycle or the style has less than one whole cycle to loop and would need it.

    ``base_phase`` and ``style_phase`` are the clips' :func:`gait_phase` (None included) if
    the caller has them (a decomposition keeps its clips').
    """
    from .dtw import Warp

    pb = gait_phase(base, up) if base_phase is UNKNOWN else base_phase
    ps = gait_phase(style, up) if style_phase is UNKNOWN else style_phase
    if pb is None or ps is None:
        return None
    mapped = phase_style_time(pb, ps)
    if mapped is None:
        return None
    style_time, looped = mapped
    frames = np.arange(len(style_time))
    path = np.column_stack([frames, np.clip(np.round(style_time), 0, style.num_frames - 1)]).astype(np.intp)
    note = None
    if looped:
        note = (
            f"phase alignment: the style clip has {ps.cycles:.1f} gait cycles between its first and "
            f"last landmarks, the base {pb.cycles:.1f}; the style's cycles are looped"
        )
    return Warp(f"phase: {pb.name} gait cycle", path, style_time, pb.signal, ps.signal, note)
