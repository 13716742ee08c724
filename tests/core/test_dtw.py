"""Time warping: the solver against brute force, the coarse-to-fine pass on long clips, and
the DOF choice on motions (the auto DOF must tell a left step from a right one)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from stylecomp.core.dtw import dtw_path, style_time_from_path, time_warp, warp_dof_names
from stylecomp.core.errors import StylecompError
from stylecomp.core.quat import qfrom_axis_angle, qmul, qrot
from stylecomp.samples import GAITS, generate


def _brute_force_cost(x: np.ndarray, y: np.ndarray) -> float:
    n, m = len(x), len(y)
    d = np.full((n + 1, m + 1), np.inf)
    d[0, 0] = 0.0
    c = ((x[:, None, :] - y[None, :, :]) ** 2).sum(-1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            d[i, j] = c[i - 1, j - 1] + min(d[i - 1, j - 1], d[i - 1, j], d[i, j - 1])
    return float(d[n, m])


def _path_cost(x, y, path) -> float:
    return float(((x[path[:, 0]] - y[path[:, 1]]) ** 2).sum())


def _assert_valid(path: np.ndarray, n: int, m: int) -> None:
    assert tuple(path[0]) == (0, 0)
    assert tuple(path[-1]) == (n - 1, m - 1)
    steps = {tuple(s) for s in np.diff(path, axis=0)}
    assert steps <= {(1, 1), (1, 0), (0, 1)}


def _warped_pair(n: int, rng: np.random.Generator, period: float = 40.0):
    """A base signal and a style signal that is the base played at a varying speed.

    Returns the two (F, 2) signals and, for every base frame, the true style frame.
    """
    ratio = 1.2 + 0.2 * rng.random()  # the style clip is this much longer
    style_len = int(n * ratio)
    s = np.arange(style_len, dtype=float)
    # Base time shown by each style frame: monotonic (slope 1/ratio +- 30 %), 0 to n - 1.
    b_of_s = s / ratio + 0.3 * (style_len / ratio) / (6 * np.pi) * np.sin(6 * np.pi * s / style_len)
    b_of_s *= (n - 1) / b_of_s[-1]
    base_t = np.arange(n, dtype=float)
    w = 2 * np.pi / period
    x = np.stack([np.sin(w * base_t), np.cos(w * base_t)], axis=1)
    y = np.stack([np.sin(w * b_of_s), np.cos(w * b_of_s)], axis=1)
    return x, y, np.interp(base_t, b_of_s, s)


@pytest.mark.parametrize("seed", range(8))
def test_exact_solver_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    n, m = rng.integers(1, 30, size=2)
    x, y = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
    path = dtw_path(x, y)
    _assert_valid(path, n, m)
    assert _path_cost(x, y, path) == pytest.approx(_brute_force_cost(x, y), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_windowed_solver_with_a_full_band_is_exact(seed):
    rng = np.random.default_rng(10 + seed)
    x, y = rng.normal(size=(37, 3)), rng.normal(size=(23, 3))
    banded = dtw_path(x, y, band=1.0)
    _assert_valid(banded, 37, 23)
    assert _path_cost(x, y, banded) == pytest.approx(_brute_force_cost(x, y), rel=1e-12)


def test_band_keeps_the_path_near_the_diagonal():
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(120, 1)), rng.normal(size=(150, 1))
    path = dtw_path(x, y, band=0.05)
    _assert_valid(path, 120, 150)
    diagonal = path[:, 0] * (149 / 119)
    assert np.max(np.abs(path[:, 1] - diagonal)) <= 0.05 * 150 + 2
    # An unconstrained path on noise wanders much further.
    free = dtw_path(x, y)
    assert np.max(np.abs(free[:, 1] - free[:, 0] * (149 / 119))) > 0.05 * 150 + 2


def test_coarse_to_fine_recovers_a_known_warp():
    x, y, truth = _warped_pair(6000, np.random.default_rng(0))
    # A small exact budget forces several coarse-to-fine levels.
    path = dtw_path(x, y, exact_cells=20_000)
    _assert_valid(path, len(x), len(y))
    t = style_time_from_path(path, len(x))
    inner = slice(50, -50)
    assert np.median(np.abs(t[inner] - truth[inner])) < 1.0
    assert np.percentile(np.abs(t[inner] - truth[inner]), 99) < 3.0


def test_coarse_to_fine_cost_is_close_to_exact():
    x, y, _ = _warped_pair(900, np.random.default_rng(1))
    rng = np.random.default_rng(2)
    x = x + 0.05 * rng.normal(size=x.shape)
    exact = _path_cost(x, y, dtw_path(x, y))
    approx = _path_cost(x, y, dtw_path(x, y, exact_cells=5_000))
    assert exact <= approx <= 1.05 * exact + 1e-9


def test_coarse_to_fine_keeps_the_phase_of_a_periodic_gait(walk):
    """Averaging a gait over more than a fraction of its cycle loses its phase; a coarse
    path found there slips whole steps. Coarsening must stop before that."""
    from stylecomp.core.dtw import dof_signal, warp_features

    _, one = dof_signal(walk, "auto")
    n = 3000
    base = np.tile(one, n // len(one) + 1)[:n]
    s = np.arange(int(1.15 * n))
    clock = np.clip(s / 1.15 + 40 * np.sin(2 * np.pi * s / len(s) * 3), 0, n - 1)
    style = np.interp(clock, np.arange(n), base)
    x, y = warp_features(base, "base", "auto"), warp_features(style, "style", "auto")
    exact = _path_cost(x, y, dtw_path(x, y, exact_cells=10**9))
    assert _path_cost(x, y, dtw_path(x, y, exact_cells=20_000)) <= 1.05 * exact


def test_long_clips_never_build_the_full_matrix():
    n = 72_000
    x, y, truth = _warped_pair(n, np.random.default_rng(4), period=60.0)
    tracemalloc.start()
    try:
        path = dtw_path(x, y)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    _assert_valid(path, len(x), len(y))
    # The full matrix would be 72,000 x 95,000 cells: 6.8 GB even at one byte per cell.
    assert peak < 300e6
    t = style_time_from_path(path, n)
    assert np.median(np.abs(t[100:-100] - truth[100:-100])) < 1.0


def test_style_time_is_monotonic_and_spans_the_style_clip():
    rng = np.random.default_rng(5)
    x, y = rng.normal(size=(80, 2)), rng.normal(size=(50, 2))
    t = style_time_from_path(dtw_path(x, y), 80)
    assert t.shape == (80,)
    assert np.all(np.diff(t) >= 0)
    assert t[0] >= 0 and t[-1] <= 49


# ------------------------------------------------------------------ motions and DOFs
@pytest.fixture(scope="module")
def walk():
    return generate("walk")


def _turned(motion, degrees: float):
    """The clip turned about the vertical axis through the origin."""
    q = qfrom_axis_angle(np.array([0.0, 1.0, 0.0]), np.radians(degrees))
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    rotations[:, 0] = qmul(q, rotations[:, 0])
    translations[:, 0] = qrot(q, translations[:, 0])
    return motion.with_arrays(rotations, translations)


def test_dof_names_cover_channels_and_coordinates(walk):
    names = warp_dof_names(walk)
    assert "Hips.Xposition" in names and "LeftUpLeg.Xrotation" in names
    assert "LeftFoot.y" in names and "Head.z" in names
    assert len(names) == walk.skeleton.num_channels + 3 * walk.skeleton.num_joints


def test_auto_warp_tells_left_from_right(walk):
    """A clip that starts half a cycle later (on the other foot) must be matched left step
    to left step. The hips' height repeats every step, so it cannot tell; the auto DOF
    changes sign between the steps."""
    half = GAITS["walk"].cycle_frames // 2
    style = walk[half:]
    base_frames = np.arange(walk.num_frames)
    truth = base_frames - half
    inner = (base_frames > half + 5) & (base_frames < walk.num_frames - 5)
    warp = time_warp(walk, style, "auto")
    assert warp.dof.startswith("auto:")
    assert np.median(np.abs(warp.style_time[inner] - truth[inner])) < 1.5
    # The auto signal half a cycle on is the mirror image: left and right swap.
    np.testing.assert_allclose(
        warp.base_signal[half : 2 * half], -warp.base_signal[:half], atol=0.1 * np.ptp(warp.base_signal)
    )


def test_warp_signals_are_the_dof_curves(walk):
    warp = time_warp(walk, walk[5:], "LeftUpLeg.Xrotation")
    column = walk.skeleton.channel_names().index("LeftUpLeg.Xrotation")
    np.testing.assert_allclose(warp.base_signal, walk.to_channels()[:, column])
    assert warp.style_signal.shape == (walk.num_frames - 5,)
    assert warp.path.shape[1] == 2 and warp.style_time.shape == (walk.num_frames,)


def test_coordinates_are_heading_aligned(walk):
    turned = _turned(walk, 70.0)
    a = time_warp(walk, walk, "LeftFoot.x")
    b = time_warp(turned, turned, "LeftFoot.x")
    np.testing.assert_allclose(a.base_signal, b.base_signal, atol=1e-6)


def test_identical_clips_warp_onto_the_diagonal(walk):
    warp = time_warp(walk, walk, "auto")
    np.testing.assert_allclose(warp.style_time, np.arange(walk.num_frames), atol=1e-9)


def test_unknown_dof_lists_close_matches(walk):
    with pytest.raises(StylecompError, match="LeftFoot.y"):
        time_warp(walk, walk, "LeftFot.y")


def test_dof_names_are_case_insensitive_when_unique(walk):
    assert time_warp(walk, walk, "leftfoot.Y").dof == "LeftFoot.y"


def test_a_dof_that_never_moves_is_refused(walk):
    # The head's End Site joint chain: a joint whose channel is constant in this clip.
    constant = [n for n, col in zip(walk.skeleton.channel_names(), walk.to_channels().T) if np.ptp(col) == 0]
    assert constant, "the sample should have a channel that never moves"
    with pytest.raises(StylecompError, match="does not move"):
        time_warp(walk, walk, constant[0])


def test_auto_falls_back_to_the_pose_without_a_gait(walk):
    """Feet that never pass each other (a clip that stands and sways) give no gait signal."""
    sk = walk.skeleton
    legs = [sk.index(n) for n in ("LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot")]
    rotations = walk.rotations.copy()
    rotations[:, legs] = walk.rotations[:1, legs]  # legs frozen in the first pose
    translations = walk.translations.copy()
    translations[:, 0, 2] = walk.translations[0, 0, 2]  # no travel
    standing = walk.with_arrays(rotations, translations)
    warp = time_warp(standing, standing[3:], "auto")
    assert warp.dof == "auto: pose (principal component)"
    assert np.all(np.diff(warp.style_time) >= 0)
