"""Style components: FastICA on two joined clips, canonical order and sign, the paper's identities,
the separation measure and the suggestion rule."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from known_sources import known_mixture
from paths import MOCAP_DIR
from synthetic_gait import gait, turned

from stylecomp.core.decompose import StyleDecomposition, clip_separation, suggest_components
from stylecomp.core.errors import StylecompError
from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton

MOCAP = MOCAP_DIR


# ----------------------------------------------------------------- known sources
def align(found: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Reorder and re-sign ``found`` (F, k) to best match ``truth`` (F, k), greedily."""
    c = np.corrcoef(found.T, truth.T)[: found.shape[1], found.shape[1] :]
    out = np.empty_like(truth)
    used = set()
    for j in np.argsort(-np.abs(c).max(axis=0)):
        i = max((i for i in range(found.shape[1]) if i not in used), key=lambda i: abs(c[i, j]))
        used.add(i)
        out[:, j] = np.sign(c[i, j]) * found[:, i]
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_known_sources_are_recovered(seed):
    a, b, truth = known_mixture()
    d = StyleDecomposition(n_components=4, seed=seed, translation_joint="Hips").fit(a, b)
    assert d.converged_
    found = np.concatenate([d.sources_a_, d.sources_b_])
    recovered = align(found, truth)
    for j in range(4):
        assert abs(np.corrcoef(recovered[:, j], truth[:, j])[0, 1]) > 0.98


@pytest.mark.parametrize("seed", [0, 1, 5, 11])
def test_canonical_order_and_sign_do_not_depend_on_the_seed(seed):
    a, b, truth = known_mixture()
    d = StyleDecomposition(n_components=4, seed=seed, translation_joint="Hips").fit(a, b)
    found = np.concatenate([d.sources_a_, d.sources_b_])
    # Without any alignment: variance share orders them as the mixing strengths do.
    corr = [np.corrcoef(found[:, j], truth[:, j])[0, 1] for j in range(4)]
    assert all(abs(c) > 0.98 for c in corr)
    assert np.all(np.diff(d.variance_share_) <= 0)
    # The step (the faintest source) rises from A to B, and the canonical sign says so.
    assert corr[3] > 0.98
    assert d.sources_b_[:, 3].mean() > d.sources_a_[:, 3].mean()
    assert np.all(d.effect_size_ >= 0)
    reference = StyleDecomposition(n_components=4, seed=0, translation_joint="Hips").fit(a, b)
    np.testing.assert_allclose(d.sources_a_, reference.sources_a_, atol=0.05)


def test_refit_with_the_same_seed_is_identical():
    walk, sneak = gait(0.0, frames=90), gait(1.0, frames=80, phase0=0.2)
    d1 = StyleDecomposition(n_components=5, seed=3).fit(walk, sneak)
    d2 = StyleDecomposition(n_components=5, seed=3).fit(walk, sneak)
    for attr in ("mean_", "mixing_", "sources_a_", "sources_b_", "variance_share_", "separation_"):
        np.testing.assert_array_equal(getattr(d1, attr), getattr(d2, attr))
    assert d1.suggested_ == d2.suggested_


def test_the_step_source_is_suggested_as_the_style():
    a, b, _ = known_mixture()
    d = StyleDecomposition(n_components=4, translation_joint="Hips").fit(a, b)
    assert d.suggested_ == [3]
    assert d.separation_[3] > 0.9
    assert np.all(d.separation_[:3] < 0.3)
    assert d.effect_size_[3] > 5.0


# ------------------------------------------------------------- paper identities
@pytest.mark.parametrize("representation", ["points", "quaternions", "euler"])
def test_component_reconstructions_add_up(representation):
    walk, sneak = gait(0.0, frames=60), gait(1.0, frames=50, phase0=0.4)
    d = StyleDecomposition(n_components=4, representation=representation).fit(walk, sneak)
    k = d.n_components_
    for clip in ("a", "b", "ab"):
        parts = [d.reconstruct([i], clip) - d.mean_ for i in range(k)]
        # sum_i (x^i - E{x}) + E{x} = the full reconstruction (eq. 3 summed).
        np.testing.assert_allclose(sum(parts) + d.mean_, d.reconstruct(None, clip), atol=1e-10)
        # A merge (eq. 4) equals the sum of its parts.
        np.testing.assert_allclose(d.reconstruct([0, 2], clip), parts[0] + parts[2] + d.mean_, atol=1e-10)
    ab = d.reconstruct(None, "ab")
    np.testing.assert_allclose(ab, np.concatenate([d.reconstruct(None, "a"), d.reconstruct(None, "b")]))


def test_all_components_at_full_rank_reproduce_the_data():
    a, b, _ = known_mixture()
    d = StyleDecomposition(n_components=4, translation_joint="Hips").fit(a, b)
    assert d.explained_variance_ == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(d.reconstruct(None, "a"), d.X_a_, atol=1e-8)
    np.testing.assert_allclose(d.reconstruct(None, "b"), d.X_b_, atol=1e-8)


def test_model_attributes_have_the_contract_shapes():
    walk, sneak = gait(0.0, frames=70), gait(1.0, frames=40)
    d = StyleDecomposition(n_components=5).fit(walk, sneak)
    dim = d.features_.dimension
    assert d.X_a_.shape == (70, dim) and d.X_b_.shape == (40, dim)
    assert d.mean_.shape == (dim,) and d.mixing_.shape == (dim, 5)
    assert d.sources_a_.shape == (70, 5) and d.sources_b_.shape == (40, 5)
    for attr in ("variance_share_", "separation_", "effect_size_"):
        assert getattr(d, attr).shape == (5,)
    joined = np.concatenate([d.sources_a_, d.sources_b_])
    np.testing.assert_allclose(joined.std(axis=0), 1.0, atol=1e-9)  # unit variance
    assert 0 < d.variance_share_.sum() <= 1.0 + 1e-9
    assert d.variance_share_.sum() == pytest.approx(d.explained_variance_, abs=1e-6)
    pts = d.component_points([0])
    assert pts.shape == (110, walk.skeleton.num_joints + len(walk.skeleton.end_parents), 3)


# --------------------------------------------------------------- choosing k
def test_variance_fraction_chooses_k():
    walk, sneak = gait(0.0, frames=60), gait(1.0, frames=60)
    d = StyleDecomposition(n_components=None, variance=0.95).fit(walk, sneak)
    X = np.concatenate([d.X_a_, d.X_b_])
    s = np.linalg.svd(X - X.mean(axis=0), compute_uv=False) ** 2
    ratio = np.cumsum(s) / s.sum()
    assert ratio[d.n_components_ - 1] >= 0.95 > ratio[d.n_components_ - 2]
    assert d.explained_variance_ >= 0.95 - 1e-9
    assert any("95% of the variance" in n for n in d.notes_)


def test_k_is_clipped_to_the_rank():
    a, b, _ = known_mixture()
    d = StyleDecomposition(n_components=12, translation_joint="Hips").fit(a, b)
    assert d.n_components_ == 4
    assert any("rank 4" in n for n in d.notes_)


def test_bad_parameters_are_refused():
    walk, sneak = gait(0.0, frames=20), gait(1.0, frames=20)
    with pytest.raises(StylecompError, match="variance"):
        StyleDecomposition(variance=1.5).fit(walk, sneak)
    for k in (0, 65, 2.5, True):
        with pytest.raises(StylecompError, match=r"components \(k\) must be a whole number from 1 to 64"):
            StyleDecomposition(n_components=k).fit(walk, sneak)
    for seed in (-1, 2**32):
        with pytest.raises(StylecompError, match="seed must be a whole number from 0 to 2147483647"):
            StyleDecomposition(seed=seed).fit(walk, sneak)
    with pytest.raises(StylecompError, match="frame"):
        StyleDecomposition().fit(walk, sneak[:1])
    d = StyleDecomposition(n_components=3).fit(walk, sneak)
    with pytest.raises(StylecompError, match="no component 3"):
        d.reconstruct([3])


def test_motionless_clips_are_refused():
    still = gait(0.0, frames=20)
    still = still.with_arrays(
        rotations=np.broadcast_to(still.rotations[:1], still.rotations.shape),
        translations=np.broadcast_to(still.translations[:1], still.translations.shape),
    )
    with pytest.raises(StylecompError, match="constant"):
        StyleDecomposition().fit(still, still)


def test_non_convergence_is_reported_not_raised():
    walk, sneak = gait(0.0, frames=60), gait(1.0, frames=60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ConvergenceWarning may escape
        d = StyleDecomposition(n_components=5, max_iter=1, tol=1e-12).fit(walk, sneak)
    assert not d.converged_
    assert any("did not converge" in n and "seed" in n for n in d.notes_)
    assert np.all(np.isfinite(d.mixing_)) and d.sources_a_.shape == (60, 5)


# ------------------------------------------------------------ clips and inputs
def test_joint_mismatch_names_the_joints():
    walk = gait(0.0, frames=20)
    sk = walk.skeleton
    renamed = Skeleton(
        [n.replace("LeftHand", "LeftWrist") for n in sk.names],
        sk.parents,
        sk.offsets,
        sk.channels,
        sk.end_parents,
        sk.end_offsets,
    )
    other = Motion(renamed, walk.frame_time, walk.rotations, walk.translations)
    with pytest.raises(StylecompError, match="missing in B: LeftHand; missing in A: LeftWrist"):
        StyleDecomposition().fit(walk, other)


def test_a_style_clip_at_another_rate_is_resampled():
    walk = gait(0.0, frames=60, fps=30.0)
    sneak = gait(1.0, frames=240, fps=120.0)  # two seconds either way
    d = StyleDecomposition(n_components=4).fit(walk, sneak)
    assert d.motion_b_.fps == pytest.approx(30.0)
    assert abs(d.motion_b_.num_frames - 60) <= 1
    assert d.X_b_.shape[0] == d.motion_b_.num_frames
    assert "style clip resampled from 120 to 30 fps" in d.notes_


def test_constant_channels_take_no_part():
    walk, sneak = gait(0.0, frames=60), gait(1.0, frames=60)
    for clip in (walk, sneak):
        clip.rotations[:, clip.skeleton.index("Head")] = [0.0, 0.0, 0.0, 1.0]
    d = StyleDecomposition(n_components=4, representation="quaternions").fit(walk, sneak)
    assert not any(n.startswith("Head.") for n in d.features_.column_names)
    assert np.all(np.isfinite(d.mixing_)) and d.mixing_.shape[0] == d.features_.dimension


def test_a_clip_turned_half_a_turn_decomposes_like_the_original():
    walk, sneak = gait(0.0, frames=90), gait(1.0, frames=90, phase0=0.25)
    d = StyleDecomposition(n_components=5).fit(walk, sneak)
    t = StyleDecomposition(n_components=5).fit(walk, turned(sneak, 180.0))
    np.testing.assert_allclose(t.sources_a_, d.sources_a_, atol=1e-6)
    np.testing.assert_allclose(t.sources_b_, d.sources_b_, atol=1e-6)
    assert t.suggested_ == d.suggested_


def test_z_up_clips_decompose_like_y_up_ones():
    from scipy.spatial.transform import Rotation

    def stood_on_z(m: Motion) -> Motion:
        r = Rotation.from_euler("x", 90.0, degrees=True)  # +Y becomes +Z
        rot, trans = m.rotations.copy(), m.translations.copy()
        rot[:, 0] = (r * Rotation.from_quat(rot[:, 0])).as_quat()
        trans[:, 0] = r.apply(trans[:, 0])
        return m.with_arrays(rotations=rot, translations=trans)

    walk, sneak = gait(0.0, frames=90), gait(1.0, frames=90, phase0=0.25)
    y = StyleDecomposition(n_components=5).fit(walk, sneak)
    z = StyleDecomposition(n_components=5, up="z").fit(stood_on_z(walk), stood_on_z(sneak))
    assert "Hips.z" in z.features_.column_names and "Hips.y" not in z.features_.column_names
    np.testing.assert_allclose(z.sources_a_, y.sources_a_, atol=1e-6)
    np.testing.assert_allclose(z.sources_b_, y.sources_b_, atol=1e-6)


def test_the_walk_sneak_style_component_lowers_the_hips():
    walk, sneak = gait(0.0, frames=90), gait(1.0, frames=90, phase0=0.3)
    d = StyleDecomposition(n_components=5).fit(walk, sneak)
    hips = d.features_.column_names.index("Hips.y")
    style = d.suggested_[0]
    assert d.separation_[style] > 0.9
    recon = d.reconstruct([style], "ab")
    assert recon[90:, hips].mean() < recon[:90, hips].mean() - 5.0


def test_generated_samples_walk_and_sneak():
    from stylecomp.io.bvh import load_motion
    from stylecomp.samples import sample_path

    walk, sneak = load_motion(sample_path("walk")), load_motion(sample_path("sneak"))
    d = StyleDecomposition(n_components=5).fit(walk, sneak)
    assert d.suggested_
    hips = d.features_.column_names.index("Hips.y")
    best = max(d.suggested_, key=lambda i: d.separation_[i])
    assert d.separation_[best] > 0.8
    recon_a = d.reconstruct([best], "a")[:, hips]
    recon_b = d.reconstruct([best], "b")[:, hips]
    # The sneak (clip B) carries its hips lower in the style component's reconstruction.
    assert recon_b.mean() < recon_a.mean()


def test_real_clips_at_120_fps_with_zero_length_bones():
    if not MOCAP.is_dir():
        pytest.skip("the shared mocap folder is absent")
    from stylecomp.io.bvh import load_motion

    a = load_motion(MOCAP / "cmu_131_01.bvh")[:360]
    b = load_motion(MOCAP / "cmu_131_02.bvh")[:360]
    d = StyleDecomposition(n_components=5).fit(a, b)
    assert d.n_components_ == 5 and np.all(np.isfinite(d.sources_a_))
    # The suggestion is the fewest components covering most of the clips' difference: here
    # (a style spread over several components) it may take more than half of them.
    assert d.suggested_
    best = d.coverage(range(5))
    assert d.suggested_coverage_ >= min(0.8, best) - 0.05 - 1e-9


# ---------------------------------------------------------------------- rules
def test_separation_measures_mean_shift_and_spread():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(4000, 1))
    same = clip_separation(base[:2000], base[2000:])
    shifted = clip_separation(base[:2000], base[2000:] + 3.0)
    wider = clip_separation(base[:2000], 4.0 * base[2000:])
    apart = clip_separation(base[:2000], base[2000:] + 30.0)
    assert same[0] < 0.05
    assert 0.5 < shifted[0] < 0.95 and 0.3 < wider[0] < 0.9
    assert apart[0] == pytest.approx(1.0, abs=1e-6)
    flat = clip_separation(np.zeros((10, 1)), np.ones((10, 1)))
    assert np.isfinite(flat[0]) and flat[0] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "separation, share, expected",
    [
        ([0.1, 0.95, 0.2, 0.15, 0.05], [0.4, 0.3, 0.15, 0.1, 0.05], [1]),  # one stands out
        ([0.97, 0.3, 0.95, 0.2, 0.1], [0.4, 0.3, 0.15, 0.1, 0.05], [0, 2]),  # two together
        ([0.3, 0.28, 0.25, 0.2, 0.1], [0.4, 0.3, 0.15, 0.1, 0.05], [0]),  # none: the best one
        ([0.2, 0.1, 0.3, 0.1, 0.99], [0.5, 0.3, 0.15, 0.04, 0.01], [2]),  # too faint to see
        ([0.99, 0.98, 0.97, 0.96, 0.95], [0.4, 0.3, 0.15, 0.1, 0.05], [0, 1]),  # at most half
        ([0.4], [0.9], [0]),
    ],
)
def test_suggestion_rule(separation, share, expected):
    assert suggest_components(np.array(separation), np.array(share)) == expected


def test_fit_leaves_the_blas_thread_pools_as_it_found_them():
    from threadpoolctl import threadpool_info

    before = [p["num_threads"] for p in threadpool_info()]
    StyleDecomposition(n_components=3).fit(gait(0.0, frames=30), gait(1.0, frames=30))
    assert [p["num_threads"] for p in threadpool_info()] == before
