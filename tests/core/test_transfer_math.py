"""Style transfer in the data matrix: eq. 5 of the paper, its amount slider, style scaling."""

from __future__ import annotations

import numpy as np
import pytest
from known_sources import known_mixture
from synthetic_gait import gait

from stylecomp.core.decompose import StyleDecomposition
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import LiveTransfer, TransferSettings
from stylecomp.core.transfer import interpolate_rows, scale_delta, style_delta


@pytest.fixture(scope="module")
def walk_sneak():
    walk, sneak = gait(0.0, frames=90), gait(1.0, frames=75, phase0=0.3)
    return StyleDecomposition(n_components=5).fit(walk, sneak)


@pytest.fixture(scope="module")
def full_rank():
    """Four known sources, four components: the model reproduces the data exactly."""
    a, b, _ = known_mixture(n_a=200, n_b=200)
    return StyleDecomposition(n_components=4, translation_joint="Hips").fit(a, b)


def linear_time(n_base: int, n_style: int) -> np.ndarray:
    return np.linspace(0.0, n_style - 1.0, n_base)


def test_amount_zero_is_the_base_exactly(walk_sneak):
    d = walk_sneak
    X, delta = style_delta(d, d.suggested_, "a_gets_b", linear_time(90, 75))
    np.testing.assert_array_equal(X + 0.0 * delta, d.X_a_)
    X, delta = style_delta(d, d.suggested_, "b_gets_a", linear_time(75, 90))
    np.testing.assert_array_equal(X + 0.0 * delta, d.X_b_)
    assert X is not d.X_b_  # a copy: the caller may edit it


def test_amount_one_is_equation_five_with_the_residual_kept(walk_sneak):
    d = walk_sneak
    s = d.suggested_
    t = linear_time(90, 75)
    X, delta = style_delta(d, s, "a_gets_b", t)
    # Eq. 5 straight from the model: u_a with its style sources replaced by B's (aligned).
    u = d.sources_a_.copy()
    u[:, s] = np.stack([np.interp(t, np.arange(75), d.sources_b_[:, i]) for i in s], axis=1)
    eq5 = d.mean_ + u @ d.mixing_.T
    residual = d.X_a_ - d.reconstruct(None, "a")
    np.testing.assert_allclose(X + delta, eq5 + residual, atol=1e-10)


def test_the_slider_moves_the_engines_matrix_along_one_line(walk_sneak):
    """The editor's slider: LiveTransfer's data matrix at any amount lies on the line through
    the base (amount 0) and the full transfer (amount 1); with the shared cycle not kept, amount
    1 is the paper's eq. 5 on the engine's own warp."""
    d = walk_sneak
    for keep_cycle in (True, False):
        live = LiveTransfer(d, TransferSettings(components=[0, 2], cutoff_hz=None, keep_cycle=keep_cycle))
        at = {a: live.matrix(a) for a in (-0.5, 0.0, 0.5, 1.0, 2.0)}
        np.testing.assert_array_equal(at[0.0], d.X_a_)
        assert np.abs(at[1.0] - at[0.0]).max() > 1.0  # the style moves something
        for a in (-0.5, 0.5, 2.0):
            np.testing.assert_allclose(at[a], at[0.0] + a * (at[1.0] - at[0.0]), atol=1e-9)
    X, delta = style_delta(d, [0, 2], "a_gets_b", live.warp.style_time)
    np.testing.assert_allclose(at[1.0], X + delta, atol=1e-12)


def test_transferring_every_component_turns_a_into_b(full_rank):
    d = full_rank
    t = np.arange(200, dtype=float)  # equal lengths, frame for frame
    X, delta = style_delta(d, range(4), "a_gets_b", t)
    np.testing.assert_allclose(X + delta, d.X_b_, atol=1e-8)
    X, delta = style_delta(d, range(4), "b_gets_a", t)
    np.testing.assert_allclose(X + delta, d.X_a_, atol=1e-8)


def test_only_the_chosen_sources_change(full_rank):
    d = full_rank
    t = np.arange(200, dtype=float)
    X, delta = style_delta(d, [3], "a_gets_b", t)
    unmix = np.linalg.pinv(d.mixing_)
    u = (X + delta - d.mean_) @ unmix.T
    np.testing.assert_allclose(u[:, :3], d.sources_a_[:, :3], atol=1e-8)
    np.testing.assert_allclose(u[:, 3], d.sources_b_[:, 3], atol=1e-8)


def test_style_sources_are_interpolated_between_frames(walk_sneak):
    d = walk_sneak
    t = np.full(90, 10.25)
    _, delta = style_delta(d, [1], "a_gets_b", t)
    u_style = 0.75 * d.sources_b_[10, 1] + 0.25 * d.sources_b_[11, 1]
    expected = np.outer(u_style - d.sources_a_[:, 1], d.mixing_[:, 1])
    np.testing.assert_allclose(delta, expected, atol=1e-12)
    values = np.arange(12.0).reshape(4, 3)
    np.testing.assert_allclose(
        interpolate_rows(values, np.array([0.0, 1.5, 3.0])), [[0, 1, 2], [4.5, 5.5, 6.5], [9, 10, 11]]
    )


def test_no_components_change_nothing(walk_sneak):
    X, delta = style_delta(walk_sneak, [], "a_gets_b", linear_time(90, 75))
    assert delta.shape == X.shape and not delta.any()


@pytest.mark.parametrize("factor", [0.0, 0.5, 2.0])
def test_scaling_multiplies_the_clip_own_sources(full_rank, factor):
    d = full_rank
    X, delta = scale_delta(d, [1, 3], "b")
    np.testing.assert_array_equal(X, d.X_b_)
    scaled = X + (factor - 1.0) * delta
    u = (scaled - d.mean_) @ np.linalg.pinv(d.mixing_).T
    np.testing.assert_allclose(u[:, [1, 3]], factor * d.sources_b_[:, [1, 3]], atol=1e-8)
    np.testing.assert_allclose(u[:, [0, 2]], d.sources_b_[:, [0, 2]], atol=1e-8)


def test_the_sneak_component_lowers_the_walk_and_raises_the_sneak(walk_sneak):
    d = walk_sneak
    hips = d.features_.column_names.index("Hips.y")
    X, delta = style_delta(d, d.suggested_, "a_gets_b", linear_time(90, 75))
    assert (X + delta)[:, hips].mean() < X[:, hips].mean() - 8.0
    X, delta = style_delta(d, d.suggested_, "b_gets_a", linear_time(75, 90))
    assert (X + delta)[:, hips].mean() > X[:, hips].mean() + 8.0
    # Decoded (inverse kinematics, the walk's path back): a valid motion, hips lower.
    X, delta = style_delta(d, d.suggested_, "a_gets_b", linear_time(90, 75))
    sneaky = d.features_.decode(X + delta, like=d.motion_a_, root=d.root_a_)
    np.testing.assert_allclose(np.linalg.norm(sneaky.rotations, axis=-1), 1.0, atol=1e-9)
    walk_hips, sneaky_hips = world_positions(d.motion_a_)[:, 0], world_positions(sneaky)[:, 0]
    assert sneaky_hips[:, 1].mean() < walk_hips[:, 1].mean() - 8.0
    np.testing.assert_allclose(sneaky_hips[:, [0, 2]], walk_hips[:, [0, 2]], atol=1e-6)


def test_bad_requests_are_refused(walk_sneak):
    d = walk_sneak
    with pytest.raises(ValueError, match="one per base frame"):
        style_delta(d, [0], "a_gets_b", np.zeros(10))
    with pytest.raises(ValueError, match="outside the style clip"):
        style_delta(d, [0], "a_gets_b", np.full(90, 80.0))
    with pytest.raises(ValueError, match="NaN"):
        style_delta(d, [0], "a_gets_b", np.full(90, np.nan))
    with pytest.raises(StylecompError, match="no component 7"):
        style_delta(d, [7], "a_gets_b", linear_time(90, 75))
    with pytest.raises(StylecompError, match="direction"):
        style_delta(d, [0], "sideways", linear_time(90, 75))
    with pytest.raises(ValueError, match="clip"):
        scale_delta(d, [0], "ab")


# --------------------------------------------------------------- a style applied to a third clip
def test_a_third_clip_gets_the_change_in_its_own_measure(full_rank):
    """apply_change: the change from one fitted clip to the other, each source's scaled by the
    base's spread of it over the clip the change is measured from (within the limits)."""
    from stylecomp.core.transfer import CHANGE_SCALE_LIMITS, apply_change

    decomp = full_rank
    k = decomp.n_components_
    u_a, u_b = decomp.sources_a_, decomp.sources_b_
    n = len(u_a)
    same = np.arange(n, dtype=float)
    t_b = np.linspace(0.0, len(u_b) - 1.0, n)
    plain = apply_change(decomp, range(k), u_a, u_a, u_b, same, t_b)
    # The clip the change is measured from, as the base: the change as it is (the two-clip
    # transfer), frame for frame.
    assert np.allclose(plain, interpolate_rows(u_b, t_b) - u_a)
    # A base that moves each source 1.5 times as far (about the same mean) gets 1.5 times the
    # change; 10 times as far, the upper limit.
    for factor, expected in ((1.5, 1.5), (10.0, CHANGE_SCALE_LIMITS[1]), (0.1, CHANGE_SCALE_LIMITS[0])):
        wide = u_a.mean(axis=0) + factor * (u_a - u_a.mean(axis=0))
        got = apply_change(decomp, range(k), wide, u_a, u_b, same, t_b)
        assert np.allclose(got, expected * plain)
