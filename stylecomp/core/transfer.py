"""Style transfer and style scaling in the data matrix (the paper's section 4.5, eq. 5).

Eq. 5 replaces the base's style sources by the (time-aligned) style clip's::

    x = E{x} + PA(u_base + (u_style^s - u_base^s) e_s)

Written as ``X_base + amount * delta`` with ``delta = PA((u_style^s - u_base^s) e_s)`` and
``X_base`` the base's *own* data matrix rather than its k-component reconstruction, the base's
residual (whatever the k components do not explain) is kept, so ``amount = 0`` returns the
base exactly, ``amount = 1`` is eq. 5 plus that residual, and the result is linear in the
slider. Both functions return the two matrices; the caller forms the sum, decodes and
post-processes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .decompose import SPREAD_LIMITS, StyleDecomposition
from .errors import StylecompError
from .vocabulary import Clip, Direction

# How far a style's change learnt on two clips is rescaled to a third clip's own spread of
# each source (apply_change): at most halved or doubled.
CHANGE_SCALE_LIMITS = (0.5, 2.0)


def style_delta(
    decomp: StyleDecomposition,
    components: Sequence[int],
    direction: Direction,
    style_time: np.ndarray,
    cyclic: Sequence[int] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """The base's data matrix and the change that gives it the style clip's components.

    Parameters
    ----------
    decomp : StyleDecomposition
        A fitted decomposition.
    components : sequence of int
        The style component(s) ``s``; empty gives a zero change.
    direction : {"a_gets_b", "b_gets_a"}
        ``"a_gets_b"``: clip A is the base and takes B's style; ``"b_gets_a"`` the reverse.
    style_time : ndarray of shape (Fbase,)
        For every base frame, the (fractional) frame of the style clip it is aligned with,
        e.g. :attr:`stylecomp.core.dtw.Warp.style_time`; within ``[0, Fstyle - 1]``.
    cyclic : sequence of int
        Those of ``components`` that carry the gait cycle both clips share: the base keeps
        its own cycle of them and takes only the style's mean and spread
        (:func:`cycle_change`).

    Returns
    -------
    X_base : ndarray of shape (Fbase, D)
        The base's own data matrix (a copy).
    delta : ndarray of shape (Fbase, D)
        ``PA((u_style^s(style_time) - u_base^s) e_s)``, the style sources interpolated
        linearly between frames.
    """
    base, _ = _clips(direction)
    change = source_change(decomp, components, direction, style_time, cyclic)
    return base_matrix(decomp, direction), change_delta(decomp, components, change)


def base_matrix(decomp: StyleDecomposition, direction: Direction) -> np.ndarray:
    """The base clip's own data matrix (a copy) for ``direction``."""
    return _matrix(decomp, _clips(direction)[0])


def change_delta(decomp: StyleDecomposition, components: Sequence[int], change: np.ndarray) -> np.ndarray:
    """The data matrix's change ``PA(change e_s)`` (F, D) for a change of the chosen sources (F, c)."""
    return change @ decomp.mixing_[:, decomp.components_index(components)].T


def source_change(
    decomp: StyleDecomposition,
    components: Sequence[int],
    direction: Direction,
    style_time: np.ndarray,
    cyclic: Sequence[int] = (),
) -> np.ndarray:
    """The change of the chosen sources that :func:`style_delta` gives the base, (Fbase, c):
    ``u_style^s(style_time) - u_base^s``, and :func:`cycle_change` for the ``cyclic`` ones.
    Whatever rides along with the components (the joints' rotations,
    :class:`stylecomp.core.joints.RotationChange`) takes the same change."""
    idx = decomp.components_index(components)
    base, style = _clips(direction)
    u_base = decomp.sources(base)[:, idx]
    u_style = decomp.sources(style)[:, idx]
    t = _check_time(style_time, len(u_base), len(u_style))
    change = interpolate_rows(u_style, t) - u_base
    keep = np.isin(idx, np.asarray(list(cyclic), dtype=np.intp))
    if keep.any():
        change[:, keep] = cycle_change(u_base[:, keep], u_base[:, keep], u_style[:, keep])
    return change


def cycle_change(u_base: np.ndarray, u_from: np.ndarray, u_to: np.ndarray) -> np.ndarray:
    """The change of sources that carry the gait cycle: the base keeps its own cycle.

    Replacing such a source frame for frame would give the base the other clip's steps (a
    run given a walk's would walk). Instead the base's own curve is moved by the change of
    mean from ``u_from`` to ``u_to`` and scaled about its mean by their ratio of spreads::

        (mean u_to - mean u_from) + (std u_to / std u_from - 1) (u_base - mean u_base)

    so its timing (cadence, flight) stays while the posture and the size of the movement
    change. For a two-clip transfer ``u_from`` is the base itself; with a neutral clip it is
    the neutral's.

    Parameters
    ----------
    u_base : ndarray of shape (F, c)
    u_from, u_to : ndarray of shape (Ff, c), (Ft, c)

    Returns
    -------
    ndarray of shape (F, c)
    """
    ratio = np.clip(u_to.std(axis=0) / np.maximum(u_from.std(axis=0), 1e-12), *SPREAD_LIMITS)
    return (u_to.mean(axis=0) - u_from.mean(axis=0)) + (ratio - 1.0) * (u_base - u_base.mean(axis=0))


def apply_change(
    decomp: StyleDecomposition,
    components: Sequence[int],
    u_base: np.ndarray,
    u_from: np.ndarray,
    u_to: np.ndarray,
    from_time: np.ndarray,
    to_time: np.ndarray,
    cyclic: Sequence[int] = (),
) -> np.ndarray:
    """The change of the chosen sources that gives a clip the difference from one fitted
    clip to the other (the paper's clumsy run: a style learnt from two walks, applied to a
    run), (F, c); :func:`change_delta` turns it into the data matrix's change.

    ``u_to^s(to_time) - u_from^s(from_time)``: for every base frame, the style sources'
    change between the two clips at the same point of the step; ``cyclic`` components
    change as :func:`cycle_change` says, on the base's own cycle. Each source's change is
    then multiplied by the base's spread of it over ``u_from``'s (``std u_base / std
    u_from``, within :data:`CHANGE_SCALE_LIMITS`): the style's change in the base's own
    measure.

    Parameters
    ----------
    decomp : StyleDecomposition
        Fitted on the two clips (typically a neutral walk as A and a styled walk as B).
    components : sequence of int
    u_base : ndarray of shape (F, k)
        The base's sources, :meth:`StyleDecomposition.transform`.
    u_from, u_to : ndarray of shape (Ff, k), (Ft, k)
        The sources of the clip the style is measured from and of the one it is measured to.
    from_time, to_time : ndarray of shape (F,)
        For every base frame, the fractional frame of each of those clips.
    """
    idx = decomp.components_index(components)
    n = len(u_base)
    a = interpolate_rows(u_from[:, idx], _check_time(from_time, n, len(u_from)))
    b = interpolate_rows(u_to[:, idx], _check_time(to_time, n, len(u_to)))
    change = b - a
    keep = np.isin(idx, np.asarray(list(cyclic), dtype=np.intp))
    if keep.any():
        change[:, keep] = cycle_change(u_base[:, idx[keep]], u_from[:, idx[keep]], u_to[:, idx[keep]])
    # The change in the base's own measure: what the style moves a source by, in standard
    # deviations of the clip it is measured from, the base gets in its own standard
    # deviations of that source. A run moves every gait-bound source further than a walk
    # does, and a walk's stoop measured against the walk's own sway is a small change of the
    # run's: given as it is, the old walk's change named the style in 2 of 10 Bandai-Namco
    # runs (mean P 0.26); in the base's measure in 5 of 10 (0.47), the runs still runs
    # (benchmarks/eval_styles.py, docs/real-clips.md). The cyclic sources' spread already
    # changes by a ratio; their change of mean is scaled like every other change. A base that
    # is the clip the style is measured from (a fitted clip) has the scale 1 exactly.
    spread = u_from[:, idx].std(axis=0)
    scale = np.clip(u_base[:, idx].std(axis=0) / np.maximum(spread, 1e-12), *CHANGE_SCALE_LIMITS)
    scale = np.where(spread > 0, scale, 1.0)
    change[:, ~keep] *= scale[~keep]
    if keep.any():
        shift = u_to[:, idx[keep]].mean(axis=0) - u_from[:, idx[keep]].mean(axis=0)
        change[:, keep] += (scale[keep] - 1.0) * shift
    return change


def scale_delta(
    decomp: StyleDecomposition, components: Sequence[int], clip: Clip
) -> tuple[np.ndarray, np.ndarray]:
    """A clip's data matrix and its own style components' contribution.

    ``X_clip + (s - 1) * delta`` scales the chosen components of the clip by ``s``: 0 removes
    them (leaving the joined mean's share), 1 is the clip unchanged, 2 exaggerates them.

    Returns
    -------
    X_clip : ndarray of shape (F, D)
        The clip's own data matrix (a copy).
    delta : ndarray of shape (F, D)
        ``PA(u^s e_s)`` over the clip's frames.
    """
    if clip not in ("a", "b"):
        raise ValueError(f"clip must be 'a' or 'b', got {clip!r}")
    idx = decomp.components_index(components)
    X_clip = _matrix(decomp, clip)
    delta = decomp.sources(clip)[:, idx] @ decomp.mixing_[:, idx].T
    return X_clip, delta


def interpolate_rows(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (F, k) at fractional row indices ``t`` (n,), linearly; shape (n, k)."""
    if len(values) == 1:
        return np.repeat(values, len(t), axis=0)
    i0 = np.clip(np.floor(t).astype(np.intp), 0, len(values) - 2)
    w = (t - i0)[:, None]
    return (1.0 - w) * values[i0] + w * values[i0 + 1]


def _clips(direction: Direction) -> tuple[Clip, Clip]:
    if direction == "a_gets_b":
        return "a", "b"
    if direction == "b_gets_a":
        return "b", "a"
    raise StylecompError(f"unknown direction {direction!r}; choose a_gets_b or b_gets_a")


def _matrix(decomp: StyleDecomposition, clip: Clip) -> np.ndarray:
    return (decomp.X_a_ if clip == "a" else decomp.X_b_).copy()


def _check_time(style_time: np.ndarray, n_base: int, n_style: int) -> np.ndarray:
    t = np.asarray(style_time, dtype=np.float64).reshape(-1)
    if len(t) != n_base:
        raise ValueError(f"style_time has {len(t)} entries, expected one per base frame ({n_base})")
    if not np.all(np.isfinite(t)):
        raise ValueError("style_time contains NaN or infinite values")
    # Float noise from a warp's interpolation may land a hair outside the clip.
    if len(t) and (t.min() < -1e-6 or t.max() > n_style - 1 + 1e-6):
        raise ValueError(
            f"style_time runs from {t.min():.6g} to {t.max():.6g}, outside the style clip's "
            f"frames 0 to {n_style - 1}"
        )
    return np.clip(t, 0.0, n_style - 1)
