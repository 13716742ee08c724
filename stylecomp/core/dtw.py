"""Dynamic time warping (Sankoff & Kruskal) between two clips on one degree of freedom.

The paper aligns the base and the style clip by warping them on a single DOF the user picks
(Section 4.5); "the hip swing" is its example for keeping foot contacts. This module offers
every channel of the file (``"LeftUpLeg.Xrotation"``), every joint coordinate in the
root-removed, heading-aligned frame (``"LeftFoot.y"``) and ``"auto"``.

``auto`` warps on the left-minus-right ankle offset along the body's forward direction (plus
its velocity); for clips without a gait (no legs found, or feet that hardly pass each other)
it falls back to the pose: both clips projected on the base's first principal component of
root-relative joint positions. The hips' height alone rises and falls twice per gait cycle, once per step,
so it cannot tell a left step from a right one and may warp half a cycle out of phase; the
left-minus-right offset has one period per cycle and changes sign between the two steps.

Every signal is z-scored per clip before matching, so a lower sneak still matches a walk by
the shape of its curve, and is given a velocity term so a rising and a falling half of a
curve do not match each other.

The solver
----------
No well-kept library fits: dtaidistance's path functions allocate the full
``(N + 1) x (M + 1)`` matrix even with a window (2 x 72,000 frames would need 41 GB), and
fastdtw is a pure-Python loop over cells. The solver here is numpy, vectorised over rows:
with ``m[j] = min(D[i-1, j-1], D[i-1, j])`` and ``C`` the running sum of row ``i``'s costs,
``D[i, j] = C[j] + min_{k <= j} (m[k] - C[k-1])``, one ``np.minimum.accumulate`` per row.
Long clips are solved coarse-to-fine (FastDTW, Salvador & Chan 2007): halve both signals
until the problem is small, solve it exactly, project the path one level finer, widen it by
a radius and solve only inside that window. At the finer levels the window is cut into
segments pinned on the projected path, and all segments are solved at once (vectorised over
segments), so the Python loop runs a few hundred rows per level whatever the length. Memory
is two booleans per window cell (which of the three steps led into it), never the full
matrix.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.ndimage import gaussian_filter1d, maximum_filter1d, minimum_filter1d
from scipy.spatial.distance import cdist

from .errors import StylecompError
from .kinematics import forward_kinematics, joint_positions
from .motion import Motion
from .vocabulary import Up

AXES = "xyz"
# Weight of the z-scored velocity beside the z-scored value in every warp signal.
VELOCITY_WEIGHT = 0.5
# Exact DTW is solved directly while the problem has at most this many cells.
_EXACT_CELLS = 1 << 20
# A side is halved only while it is longer than this (a very short side stays as it is).
_MIN_COARSE = 32
# Coarsening keeps at least this many samples per period of the content it keeps ...
_SAMPLES_PER_PERIOD = 6
# ... allowing this share of the signal's energy at shorter periods to be averaged away.
_ALIAS_ENERGY = 0.25
# The coarsest level of a long pair is solved inside a band of at most this many cells ...
_BAND_CELLS = 1 << 23
# ... but never narrower than this fraction of the longer side.
_MIN_BAND = 0.02
# Half-width (frames) by which a projected coarse path is widened at each finer level.
_RADIUS = 8
# Rows per pinned segment at the finer levels.
_SEGMENT = 192
# Below this spread of the left-minus-right foot offset (fraction of the leg length) a clip
# has no gait to warp on, and the auto DOF falls back to the pose.
_MIN_GAIT = 0.05
# Gaussian smoothing (frames) of the base-to-style time map.
_TIME_SMOOTHING = 1.0

# Rows whose window costs are computed in one vectorised batch.
_COST_CHUNK = 32
# Up to this many segments are backtracked one by one with Python scalars.
_SCALAR_BACKTRACK = 8


@dataclass
class Warp:
    """A time warp between a base clip and a style clip.

    Attributes
    ----------
    dof : str
        The resolved DOF, e.g. ``"auto: Foot_L-Foot_R forward offset"`` or ``"LeftFoot.y"``.
    path : ndarray of int, shape (L, 2)
        Matched ``(base frame, style frame)`` pairs, monotonic, from ``(0, 0)`` to
        ``(Fbase - 1, Fstyle - 1)``.
    style_time : ndarray of float, shape (Fbase,)
        Fractional style frame for every base frame, monotonic non-decreasing.
    base_signal : ndarray of float, shape (Fbase,)
        The DOF curve of the base (file units or degrees), for drawing.
    style_signal : ndarray of float, shape (Fstyle,)
        The DOF curve of the style clip.
    note : str or None
        What the user should know about this warp (a clip that does not move, so the clips
        were aligned linearly in time); None when nothing.
    """

    dof: str
    path: np.ndarray
    style_time: np.ndarray
    base_signal: np.ndarray
    style_signal: np.ndarray
    note: str | None = None


# ============================================================================ DOF signals
def warp_dof_names(motion: Motion) -> list[str]:
    """Every DOF a clip can be warped on, besides ``"auto"``.

    Every channel of the file (``"Joint.Xrotation"``, in file order), then every joint
    coordinate in the root-removed, heading-aligned frame (``"Joint.x"``, ``"Joint.y"``,
    ``"Joint.z"``).
    """
    sk = motion.skeleton
    return sk.channel_names() + [f"{name}.{axis}" for name in sk.names for axis in AXES]


def resolve_dof(motion: Motion, dof: str) -> str:
    """The canonical spelling of ``dof`` for ``motion``; ``StylecompError`` if unknown.

    Exact names win; otherwise a unique case-insensitive match is accepted. The error lists
    the closest names (difflib), so a typo is one glance from its fix.
    """
    if dof == "auto":
        return dof
    names = warp_dof_names(motion)
    if dof in names:
        return dof
    folded = [n for n in names if n.lower() == dof.lower()]
    if len(folded) == 1:
        return folded[0]
    close = difflib.get_close_matches(dof, names, n=5, cutoff=0.6)
    if not close:
        close = difflib.get_close_matches(dof.lower(), [n.lower() for n in names], n=5, cutoff=0.6)
        close = [n for n in names if n.lower() in close]
    hint = (
        f"; close matches: {', '.join(close)}"
        if close
        else ("; use 'auto', a channel such as 'Joint.Xrotation' or a coordinate such as 'Joint.y'")
    )
    raise StylecompError(f"unknown warp DOF {dof!r}{hint}")


def dof_signal(motion: Motion, dof: str, up: Up = "y") -> tuple[str, np.ndarray]:
    """The curve of one DOF over time, as it is drawn and matched.

    Parameters
    ----------
    motion : Motion
    dof : str
        ``"auto"``, a channel name or a coordinate name (see :func:`warp_dof_names`).
    up : {"x", "y", "z"}
        The up axis, for the root-removed frame and the auto signal.

    Returns
    -------
    name : str
        The resolved DOF name.
    signal : ndarray of shape (F,)
        Degrees for rotation channels, file units for positions and coordinates.
    """
    if dof == "auto":
        return _auto_signal(motion, up)
    dof = resolve_dof(motion, dof)
    joint_name, _, part = dof.rpartition(".")
    if part in AXES:
        from .trajectory import remove_root_motion

        local, _ = remove_root_motion(motion, up=up)
        pos, _ = forward_kinematics(local)
        return dof, pos[:, motion.skeleton.index(joint_name), AXES.index(part)]
    column = motion.skeleton.channel_names().index(dof)
    return dof, motion.to_channels()[:, column]


def _auto_signal(motion: Motion, up: Up) -> tuple[str, np.ndarray]:
    """Left-minus-right ankle offset along the pelvis's forward direction, shape (F,)."""
    from .contacts import find_legs

    left, right = find_legs(motion, up=up)
    # Only the hips' and ankles' chains: a third of the skeleton's forward kinematics.
    pos, _ = joint_positions(motion, [left.hip, right.hip, left.ankle, right.ankle])
    u = AXES.index(up)
    lateral = pos[:, 0] - pos[:, 1]
    up_vec = np.zeros(3)
    up_vec[u] = 1.0
    forward = np.cross(lateral, up_vec)
    forward[:, u] = 0.0
    forward /= np.maximum(np.linalg.norm(forward, axis=1, keepdims=True), 1e-12)
    offset = np.sum((pos[:, 2] - pos[:, 3]) * forward, axis=1)
    names = motion.skeleton.names
    return f"auto: {names[left.ankle]}-{names[right.ankle]} forward offset", offset


def _auto_signals(base: Motion, style: Motion, up: Up) -> tuple[str, np.ndarray, np.ndarray]:
    """The gait signal of both clips, or the pose fallback when either has no gait.

    A clip has no gait when its legs cannot be found or its feet hardly pass each other (the
    offset's spread is under ``_MIN_GAIT`` of the leg length: standing, dancing on the spot).
    """
    from .contacts import find_legs

    signals = []
    for motion in (base, style):
        try:
            name, signal = _auto_signal(motion, up)
            left, _ = find_legs(motion, up=up)
        except StylecompError:
            return _pose_signals(base, style, up)
        pos, _ = forward_kinematics(motion[:: max(1, motion.num_frames // 64)])
        leg = np.mean(np.linalg.norm(pos[:, left.hip] - pos[:, left.ankle], axis=-1))
        if np.std(signal) < _MIN_GAIT * leg:
            return _pose_signals(base, style, up)
        signals.append(signal)
    return name, signals[0], signals[1]


def _pose_signals(base: Motion, style: Motion, up: Up) -> tuple[str, np.ndarray, np.ndarray]:
    """Both clips' root-relative poses projected on the base's first principal component."""
    from .trajectory import remove_root_motion

    flat = []
    for motion in (base, style):
        local, _ = remove_root_motion(motion, up=up)
        pos, _ = forward_kinematics(local)
        flat.append(pos.reshape(len(pos), -1))
    centred = [f - f.mean(axis=0) for f in flat]
    # One axis for both clips, so their curves have the same sign and meaning; the style's
    # when the base holds still (the base's would be arbitrary and hide the style's motion).
    source = centred[0] if np.any(centred[0]) else centred[1]
    _, _, vt = np.linalg.svd(source, full_matrices=False)
    return "auto: pose (principal component)", centred[0] @ vt[0], centred[1] @ vt[0]


def _moves(signal: np.ndarray) -> bool:
    """Whether a DOF curve changes at all (beyond float noise relative to its size)."""
    signal = np.asarray(signal, dtype=np.float64)
    scale = np.std(signal)
    return bool(np.isfinite(scale) and scale > 1e-9 * max(1.0, float(np.max(np.abs(signal)))))


def warp_features(signal: np.ndarray, what: str, dof: str) -> np.ndarray:
    """Z-scored value and velocity, shape (F, 2); ``StylecompError`` if the DOF is constant."""
    signal = np.asarray(signal, dtype=np.float64)
    scale = np.std(signal)
    if not _moves(signal):
        raise StylecompError(
            f"warp DOF {dof!r} does not move in the {what} clip; choose one that does (or 'auto')"
        )
    z = (signal - signal.mean()) / scale
    v = np.gradient(z) if len(z) > 1 else np.zeros_like(z)
    v_scale = np.std(v)
    v = v / v_scale if v_scale > 1e-12 else v
    return np.stack([z, VELOCITY_WEIGHT * v], axis=1)


# ============================================================================ public warp
def time_warp(
    base: Motion, style: Motion, dof: str = "auto", band: float | None = None, up: Up = "y"
) -> Warp:
    """Align ``style`` to ``base`` by DTW on one DOF.

    Parameters
    ----------
    base, style : Motion
        Clips at the same frame rate (the decomposition resamples the style clip).
    dof : str
        ``"auto"`` (left/right-aware gait phase), a channel or a coordinate name.
    band : float, optional
        Sakoe-Chiba band: the largest deviation from the straight diagonal, as a fraction of
        the longer clip. None: unconstrained.
    up : {"x", "y", "z"}
        The up axis.

    Returns
    -------
    Warp
    """
    if base.num_frames == 0 or style.num_frames == 0:
        raise StylecompError("cannot time-warp an empty clip")
    if dof == "auto":
        name, base_signal, style_signal = _auto_signals(base, style, up)
        still = [what for what, s in (("base", base_signal), ("style", style_signal)) if not _moves(s)]
        if still:
            return _linear_warp(base_signal, style_signal, " and ".join(still))
    else:
        name, base_signal = dof_signal(base, dof, up)
        _, style_signal = dof_signal(style, name, up)
    x = warp_features(base_signal, "base", name)
    y = warp_features(style_signal, "style", name)
    path = dtw_path(x, y, band=band)
    return Warp(name, path, style_time_from_path(path, base.num_frames), base_signal, style_signal)


def _linear_warp(base_signal: np.ndarray, style_signal: np.ndarray, still: str) -> Warp:
    """The straight alignment, for ``auto`` when a clip does not move (nothing to match on).

    A motionless clip (a held pose, a single frame) has no curve to warp on, whatever the
    DOF; refusing would leave the user no way to transfer onto or from a pose. Uniform time
    is the alignment that assumes nothing.
    """
    n, m = len(base_signal), len(style_signal)
    # The DTW path of two identical ramps is the staircase along the diagonal.
    path = dtw_path(np.linspace(0.0, 1.0, n)[:, None], np.linspace(0.0, 1.0, m)[:, None])
    clips = "clips do" if " and " in still else "clip does"
    note = f"the {still} {clips} not move: the clips are aligned linearly in time"
    return Warp(
        f"auto: linear in time ({still} still)",
        path,
        np.linspace(0.0, m - 1.0, n),
        base_signal,
        style_signal,
        note,
    )


def style_time_from_path(path: np.ndarray, num_base: int, smoothing: float = _TIME_SMOOTHING) -> np.ndarray:
    """Fractional style frame per base frame from a DTW path, shape (num_base,).

    The path's style frames are averaged per base frame, lightly smoothed (a Gaussian of
    ``smoothing`` frames, which keeps a monotonic sequence monotonic) and made monotonic.
    """
    counts = np.bincount(path[:, 0], minlength=num_base)
    sums = np.bincount(path[:, 0], weights=path[:, 1], minlength=num_base)
    t = sums / np.maximum(counts, 1)
    pad = int(np.ceil(4 * smoothing))
    if smoothing > 0 and num_base > pad + 1:
        # Point reflection at the ends keeps a straight run straight up to the last frame
        # (an even reflection would bend it); it keeps a monotonic sequence monotonic.
        ext = np.concatenate([2 * t[0] - t[pad:0:-1], t, 2 * t[-1] - t[-2 : -pad - 2 : -1]])
        t = gaussian_filter1d(ext, smoothing, mode="nearest")[pad:-pad]
    t = np.maximum.accumulate(t)
    return np.clip(t, 0.0, float(path[-1, 1]))


# ============================================================================ the solver
def dtw_path(
    x: np.ndarray,
    y: np.ndarray,
    band: float | None = None,
    radius: int = _RADIUS,
    exact_cells: int = _EXACT_CELLS,
) -> np.ndarray:
    """Optimal monotone alignment of two multi-dimensional signals.

    Small problems are solved exactly. Larger ones are solved coarse-to-fine: both signals
    are averaged down by a power of two, but only as far as their spectra allow (a gait
    averaged over more than an eighth of its cycle aliases, and a coarse path would then slip
    whole cycles that no later level can repair); the coarsest level is solved exactly,
    within a Sakoe-Chiba band around the diagonal when it is still large, and each finer
    level only near the projected path.

    Parameters
    ----------
    x : ndarray of shape (N, d)
    y : ndarray of shape (M, d)
    band : float, optional
        Sakoe-Chiba half-width around the straight diagonal as a fraction of ``max(N, M)``,
        applied to the coarsest level. Long clips get one anyway, as wide as
        ``_BAND_CELLS`` allows and at least ``_MIN_BAND`` of their length.
    radius : int
        Frames by which a coarse path is widened at each finer level.
    exact_cells : int
        Problems with at most this many cells are solved exactly in one level.

    Returns
    -------
    ndarray of int, shape (L, 2)
        ``(i, j)`` pairs from ``(0, 0)`` to ``(N - 1, M - 1)``, each step one of (1, 1),
        (1, 0), (0, 1). The cost is the sum of squared distances along the path.
    """
    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    y = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
    n, m = len(x), len(y)
    if n == 0 or m == 0:
        raise ValueError("dtw_path needs two non-empty signals")
    halvings = int(np.log2(min(_max_coarsening(x), _max_coarsening(y))))
    return _multiscale(x, y, band, radius, exact_cells, halvings)


def _multiscale(x, y, band, radius, exact_cells, halvings) -> np.ndarray:
    n, m = len(x), len(y)
    small = n * m <= exact_cells or (n <= _MIN_COARSE and m <= _MIN_COARSE)
    if small or halvings == 0:
        if band is None and small:
            return _solve_full(x, y)
        if not small:
            # Still too large and no coarser level to be had: a band bounds time and memory.
            band = max(band or 0.0, _MIN_BAND, 0.5 * _BAND_CELLS / (n * max(n, m)))
        return _solve_band(x, y, *_band_window(n, m, band))
    fx = 2 if n > _MIN_COARSE else 1
    fy = 2 if m > _MIN_COARSE else 1
    coarse = _multiscale(_coarsen(x, fx), _coarsen(y, fy), band, radius, exact_cells, halvings - 1)
    lo_core, hi_core = _project(coarse, fx, fy, n, m)
    lo = np.maximum(minimum_filter1d(lo_core, 2 * radius + 1, mode="nearest") - radius, 0)
    hi = np.minimum(maximum_filter1d(hi_core, 2 * radius + 1, mode="nearest") + radius, m - 1)
    rows = np.unique(np.r_[np.arange(0, n - 1, _SEGMENT), n - 1])
    pins = lo_core[rows]
    pins[0], pins[-1] = 0, m - 1
    return _solve_window(x, y, lo, hi, rows, pins)


def _max_coarsening(x: np.ndarray) -> int:
    """The largest power-of-two averaging that keeps at least 8 samples per period of the
    signal's main content: at most ``_ALIAS_ENERGY`` of the first column's energy may lie at
    shorter periods."""
    n = len(x)
    if n < 2 * _MIN_COARSE:
        return 1
    spectrum = np.abs(np.fft.rfft(x[:, 0] - x[:, 0].mean())) ** 2
    total = spectrum[1:].sum()
    if total <= 0:
        return 1 << 30  # constant: any averaging keeps it
    freq = np.fft.rfftfreq(n)
    factor = 1
    while (
        factor < n
        and spectrum[freq > 1.0 / (_SAMPLES_PER_PERIOD * 2 * factor)].sum() <= _ALIAS_ENERGY * total
    ):
        factor *= 2
    return factor


def _coarsen(x: np.ndarray, factor: int) -> np.ndarray:
    """Average consecutive frames in groups of ``factor`` (the last group may be short)."""
    if factor == 1:
        return x
    n = len(x)
    pad = (-n) % factor
    padded = np.concatenate([x, x[-1:].repeat(pad, axis=0)]) if pad else x
    return padded.reshape(-1, factor, x.shape[1]).mean(axis=1)


def _project(path: np.ndarray, fx: int, fy: int, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per fine row, the first and last column the coarse path covers, each shape (n,)."""
    rows = len(np.unique(path[:, 0]))
    lo_c = np.full(rows, np.iinfo(np.intp).max)
    hi_c = np.zeros(rows, dtype=np.intp)
    np.minimum.at(lo_c, path[:, 0], path[:, 1])
    np.maximum.at(hi_c, path[:, 0], path[:, 1])
    coarse_row = np.arange(n) // fx
    lo = np.minimum(lo_c[coarse_row] * fy, m - 1)
    hi = np.minimum(hi_c[coarse_row] * fy + fy - 1, m - 1)
    return lo, hi


def _band_window(n: int, m: int, band: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Columns allowed per row: all, or a slanted Sakoe-Chiba band that keeps a path."""
    if band is None:
        return np.zeros(n, dtype=np.intp), np.full(n, m - 1, dtype=np.intp)
    if not band >= 0:  # written so that NaN is refused too
        raise StylecompError(f"the warp band must be a non-negative fraction, got {band}")
    slope = (m - 1) / max(n - 1, 1)
    # At least one step's worth either side, or the band would have no connected path.
    width = max(band * max(n, m), slope, 1.0)
    centre = np.arange(n) * slope
    lo = np.clip(np.floor(centre - width), 0, m - 1).astype(np.intp)
    hi = np.clip(np.ceil(centre + width), 0, m - 1).astype(np.intp)
    hi[-1] = m - 1
    return lo, hi


def _solve_full(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Exact DTW over the whole matrix: the common, interactive case, with 1-D row slices."""
    n, m = len(x), len(y)
    cost = cdist(x, y, "sqeuclidean")
    from_left = np.zeros((n, m), dtype=bool)
    from_diag = np.zeros((n, m), dtype=bool)
    prev = np.empty(m + 1)  # prev[1:] is the previous row; prev[0] an inf border
    prev[0] = np.inf
    prev[1:] = np.cumsum(cost[0])
    from_left[0, 1:] = True
    for i in range(1, n):
        c = cost[i]
        p_up, p_dg = prev[1:], prev[:-1]
        np.less_equal(p_dg, p_up, out=from_diag[i])
        run = np.cumsum(c)
        gap = np.minimum(p_dg, p_up) - run + c
        acc = np.minimum.accumulate(gap)
        np.less(acc, gap, out=from_left[i])
        prev[1:] = run + acc
    return _backtrack_one(from_left, from_diag, np.zeros(n, dtype=np.intp), n - 1, 0, m - 1)


def _solve_band(x: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Exact DTW inside a per-row column window ``[lo[i], hi[i]]`` (monotonic), 1-D rows.

    Each row is stored from its own ``lo``; the previous row is read through a view shifted
    by how far the window moved, so a row costs a handful of slices.
    """
    n, m = len(x), len(y)
    width = int(np.max(hi - lo)) + 1
    shift = np.diff(lo, prepend=lo[0])
    pad = int(shift.max()) + 1
    from_left = np.zeros((n, width), dtype=bool)
    from_diag = np.zeros((n, width), dtype=bool)
    prev = np.full(width + pad + 1, np.inf)  # prev[1:width+1] is the previous row; inf around
    padded = np.concatenate([y, np.repeat(y[-1:], width, axis=0)])
    last = hi - lo  # last valid compact column of every row
    for i in range(n):
        # A contiguous slice per row: cheaper than gathering the whole band's windows.
        diff = padded[lo[i] : lo[i] + width] - x[i]
        cost = np.einsum("wd,wd->w", diff, diff)
        cost[last[i] + 1 :] = 0.0
        run = np.cumsum(cost)
        if i == 0:
            gap = np.full(width, np.inf)
            gap[0] = 0.0
            from_diag[0] = True
        else:
            s = int(shift[i])
            p_up = prev[1 + s : 1 + s + width]
            p_dg = prev[s : s + width]
            np.less_equal(p_dg, p_up, out=from_diag[i])
            gap = np.minimum(p_dg, p_up) - run + cost
        acc = np.minimum.accumulate(gap)
        np.less(acc, gap, out=from_left[i])
        row = run + acc
        row[last[i] + 1 :] = np.inf
        prev[1 : width + 1] = row
    return _backtrack_one(from_left, from_diag, lo, n - 1, 0, m - 1)


def _solve_window(
    x: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray, rows: np.ndarray, pins: np.ndarray
) -> np.ndarray:
    """DTW inside a per-row column window, pinned at ``(rows[k], pins[k])``.

    Segment ``k`` runs from ``(rows[k], pins[k])`` to ``(rows[k+1], pins[k+1])`` inside
    columns ``[max(lo, pins[k]), min(hi, pins[k+1])]``; all segments are solved at once.
    """
    starts, ends = rows[:-1], rows[1:]
    s_lo, s_hi = pins[:-1], pins[1:]
    length = int(np.max(ends - starts)) + 1
    t = np.arange(length)
    row = np.minimum(starts[:, None] + t, ends[:, None])  # (K, T)
    w_lo = np.maximum(lo[row], s_lo[:, None])
    w_hi = np.minimum(hi[row], s_hi[:, None])
    w_lo[:, 0] = s_lo  # start at the pin
    widths = np.max(w_hi - w_lo, axis=1) + 1
    # Segments are solved in groups of similar width: a few wide segments (a pause in one
    # clip) would otherwise widen every segment's arrays.
    group = np.ceil(np.log2(widths)).astype(int)
    pieces: list[np.ndarray | None] = [None] * len(starts)
    for g in np.unique(group):
        sel = np.flatnonzero(group == g)
        width = int(widths[sel].max())
        from_left, from_diag = _forward(x, y, row[sel], w_lo[sel], w_hi[sel], width)
        for s, piece in zip(
            sel, _backtrack(from_left, from_diag, w_lo[sel], (ends - starts)[sel], s_lo[sel], s_hi[sel])
        ):
            pieces[s] = np.column_stack([piece[:, 0] + starts[s], piece[:, 1]])
    done = cast("list[np.ndarray]", pieces)  # every segment is in one group
    return np.concatenate([done[0]] + [p[1:] for p in done[1:]]).astype(np.intp)


def _forward(x, y, row, w_lo, w_hi, width) -> tuple[np.ndarray, np.ndarray]:
    """Fill the windowed cumulative-cost rows of every segment.

    Returns two boolean arrays of shape (K, T, W): whether the best step into a cell came
    from the left (same row) and, if not, whether it came from the diagonal.
    """
    k, length = row.shape
    cols = np.arange(width)
    from_left = np.zeros((k, length, width), dtype=bool)
    from_diag = np.zeros((k, length, width), dtype=bool)
    # Each segment's previous row plus one sentinel inf column, flattened for np.take.
    prev = np.full((k, width + 1), np.inf)
    start = np.full((k, width), np.inf)
    start[:, 0] = 0.0
    windows = _windows(y, width)
    diag: bool | np.ndarray  # whether the best step came from the diagonal, per cell
    for t0 in range(0, length, _COST_CHUNK):
        chunk = slice(t0, t0 + _COST_CHUNK)
        costs, valids = _cost_chunk(x, windows, row[:, chunk], w_lo[:, chunk], w_hi[:, chunk], cols)
        ups, diags = _predecessors(w_lo, chunk, cols)
        for dt in range(costs.shape[1]):
            t = t0 + dt
            cost = costs[:, dt]
            if t == 0:
                best_prev, diag = start, True
            else:
                p_up = np.take(prev, ups[:, dt])
                p_dg = np.take(prev, diags[:, dt])
                diag = p_dg <= p_up
                best_prev = np.minimum(p_dg, p_up)
            run = np.cumsum(cost, axis=1)
            gap = best_prev - (run - cost)
            acc = np.minimum.accumulate(gap, axis=1)
            from_left[:, t] = acc < gap
            from_diag[:, t] = diag
            np.copyto(prev[:, :width], np.where(valids[:, dt], run + acc, np.inf))
    return from_left, from_diag


def _predecessors(w_lo, chunk: slice, cols) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices into the previous row of the up and diagonal neighbours, (K, t, W).

    Neighbours outside the previous row's window point at its sentinel inf column.
    """
    k, length = w_lo.shape
    width = len(cols)
    t = np.arange(length)[chunk]
    shift = w_lo[:, t] - w_lo[:, np.maximum(t - 1, 0)]
    up = cols + shift[..., None]
    dg = up - 1
    base = (np.arange(k) * (width + 1))[:, None, None]
    up = np.where(up < width, up, width) + base
    dg = np.where((dg >= 0) & (dg < width), dg, width) + base
    return up, dg


def _windows(y: np.ndarray, width: int) -> np.ndarray:
    """Every run of ``width`` consecutive frames of ``y``, a view of shape (M, d, width).

    ``y`` is padded at the end with its last frame, so a window may start at any frame.
    """
    padded = np.concatenate([y, np.repeat(y[-1:], width, axis=0)])
    return sliding_window_view(padded, width, axis=0)[: len(y)]


def _cost_chunk(x, windows, row, w_lo, w_hi, cols) -> tuple[np.ndarray, np.ndarray]:
    """Squared distances of a few rows' window cells (0 outside the window), (..., W).

    Parameters
    ----------
    windows : ndarray of shape (M, d, W)
        :func:`_windows` of the style signal.
    row, w_lo, w_hi : ndarray of int, shape (...)
        Base frame, first and last style frame of each window.
    """
    diff = windows[w_lo] - x[row][..., None]
    total = np.einsum("...dw,...dw->...w", diff, diff)
    valid = cols <= (w_hi - w_lo)[..., None]
    return np.where(valid, total, 0.0), valid


def _backtrack(from_left, from_diag, w_lo, last_t, s_lo, s_hi) -> list[np.ndarray]:
    """Each segment's path as (t, j) pairs from its pinned start to its pinned end."""
    if len(last_t) <= _SCALAR_BACKTRACK:
        return [
            _backtrack_one(from_left[s], from_diag[s], w_lo[s], int(last_t[s]), int(s_lo[s]), int(s_hi[s]))
            for s in range(len(last_t))
        ]
    return _backtrack_batch(from_left, from_diag, w_lo, last_t, s_lo, s_hi)


def _backtrack_one(left, diag, lo, t, j_start, j) -> np.ndarray:
    """One segment's path as (t, j) pairs from its start, with plain Python scalars.

    For a handful of segments a scalar loop is several times faster than numpy calls on
    length-1 arrays.
    """
    out = [(t, j)]
    while t > 0 or j > j_start:
        c = j - int(lo[t])
        if left[t, c]:
            j -= 1
        elif diag[t, c]:
            t, j = t - 1, j - 1
        else:
            t -= 1
        out.append((t, j))
    return np.array(out[::-1], dtype=np.intp)


def _backtrack_batch(from_left, from_diag, w_lo, last_t, s_lo, s_hi) -> list[np.ndarray]:
    """Every segment's path at once, vectorised over segments."""
    k = len(last_t)
    t = last_t.copy()
    j = s_hi.copy()
    max_len = int(np.max(last_t + (s_hi - s_lo))) + 1
    out_t = np.full((k, max_len), -1, dtype=np.intp)
    out_j = np.full((k, max_len), -1, dtype=np.intp)
    seg = np.arange(k)
    active = np.ones(k, dtype=bool)
    for n in range(max_len):
        out_t[active, n] = t[active]
        out_j[active, n] = j[active]
        active &= ~((t == 0) & (j == s_lo))
        if not active.any():
            break
        c = j - w_lo[seg, t]
        left = from_left[seg, t, c]
        move_t = active & ~left
        move_j = active & (left | from_diag[seg, t, c])
        t = t - move_t
        j = j - move_j
    pieces = []
    for s in range(k):
        keep = out_t[s] >= 0
        pieces.append(np.column_stack([out_t[s, keep][::-1], out_j[s, keep][::-1]]))
    return pieces
