"""The transfer pipeline on the generated samples, whose styles are known by construction:
the sneak carries the hips about 10 cm lower and bends the spine forward, the walk is upright.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import forward_kinematics
from stylecomp.core.pipeline import (
    LiveScale,
    LiveTransfer,
    TransferSettings,
    decompose_pair,
    scale_style,
    transfer,
)
from stylecomp.core.trajectory import ground_path
from stylecomp.samples import generate


@pytest.fixture(scope="module")
def clips():
    return generate("walk"), generate("sneak")


@pytest.fixture(scope="module")
def decomp(clips):
    return decompose_pair(*clips)


@pytest.fixture(scope="module")
def sneaky_walk(decomp):
    return LiveTransfer(decomp, TransferSettings())


def hips_height(motion) -> float:
    return float(forward_kinematics(motion)[0][:, 0, 1].mean())


def spine_lean(motion) -> float:
    """Mean angle (degrees) of the Spine-to-Neck line from the vertical."""
    p = forward_kinematics(motion)[0]
    sk = motion.skeleton
    v = p[:, sk.index("Neck")] - p[:, sk.index("Spine")]
    return float(np.degrees(np.arccos(v[:, 1] / np.linalg.norm(v, axis=1))).mean())


def test_the_walk_gets_the_sneaks_posture(clips, sneaky_walk):
    walk, sneak = clips
    result = sneaky_walk.evaluate(1.0)
    assert hips_height(result) < hips_height(walk) - 0.7 * (hips_height(walk) - hips_height(sneak))
    assert spine_lean(result) > spine_lean(walk) + 0.7 * (spine_lean(sneak) - spine_lean(walk))


def test_the_walk_keeps_its_path_timing_and_bones(clips, sneaky_walk):
    walk, _ = clips
    result = sneaky_walk.evaluate(1.0)
    assert result.num_frames == walk.num_frames
    assert result.frame_time == walk.frame_time
    assert result.skeleton is walk.skeleton
    np.testing.assert_allclose(ground_path(result), ground_path(walk), atol=1e-9)
    report = sneaky_walk.result(1.0).report
    assert report["bone_length"]["max_relative_error"] < 1e-9
    assert report["root_path"]["max_deviation"] < 1e-9
    assert report["frames"]["kept"] and report["frame_time"]["kept"]


def test_the_sneak_gets_the_walks_posture(decomp, clips):
    walk, sneak = clips
    live = LiveTransfer(decomp, TransferSettings(direction="b_gets_a"))
    result = live.evaluate(1.0)
    assert result.num_frames == sneak.num_frames
    assert hips_height(result) > hips_height(sneak) + 0.7 * (hips_height(walk) - hips_height(sneak))
    assert spine_lean(result) < spine_lean(sneak) - 0.7 * (spine_lean(sneak) - spine_lean(walk))
    np.testing.assert_allclose(ground_path(result), ground_path(sneak), atol=1e-9)


def test_amount_zero_is_the_base_itself(decomp, sneaky_walk):
    assert sneaky_walk.evaluate(0.0) is decomp.motion_a_
    assert LiveScale(decomp, "b").evaluate(1.0) is decomp.motion_b_


def test_before_post_processing_the_result_is_linear_in_amount(decomp, sneaky_walk):
    x0, x1 = sneaky_walk.matrix(0.0), sneaky_walk.matrix(1.0)
    np.testing.assert_array_equal(x0, decomp.X_a_)
    for amount in (-0.7, 0.3, 2.5):
        np.testing.assert_allclose(sneaky_walk.matrix(amount), x0 + amount * (x1 - x0), atol=1e-9)


def test_amount_exaggerates_and_pushes_away(clips, sneaky_walk):
    walk, _ = clips
    heights = [hips_height(sneaky_walk.evaluate(a)) for a in (-0.5, 0.5, 1.0, 1.5)]
    assert heights[0] > hips_height(walk)
    assert heights[0] > heights[1] > heights[2] > heights[3]


def test_feet_are_kept_planted(decomp):
    kept = LiveTransfer(decomp, TransferSettings(keep_feet=True)).result().report
    loose = LiveTransfer(decomp, TransferSettings(keep_feet=False)).result().report
    assert kept["foot_skating"]["ratio"] <= 1.2
    assert kept["foot_skating"]["ratio"] < loose["foot_skating"]["ratio"]


def test_upper_mask_keeps_the_base_legs(decomp, clips):
    walk, _ = clips
    live = LiveTransfer(decomp, TransferSettings(mask=["upper"]))
    result = live.evaluate(1.0)
    sk = walk.skeleton
    legs = [sk.index(n) for n in ("Hips", "LeftUpLeg", "LeftLeg", "RightFoot", "RightToeBase")]
    np.testing.assert_allclose(result.rotations[:, legs], walk.rotations[:, legs], atol=1e-12)
    assert spine_lean(result) > spine_lean(walk) + 10.0
    # The hips keep the walk's height: only the upper body hunches.
    assert hips_height(result) == pytest.approx(hips_height(walk), abs=1e-9)


def test_lower_mask_keeps_the_base_upper_body(decomp, clips):
    walk, _ = clips
    result = LiveTransfer(decomp, TransferSettings(mask=["lower"])).evaluate(1.0)
    sk = walk.skeleton
    upper = [sk.index(n) for n in ("Spine", "Spine1", "Neck", "Head", "LeftArm")]
    np.testing.assert_allclose(result.rotations[:, upper], walk.rotations[:, upper], atol=1e-12)
    assert hips_height(result) < hips_height(walk) - 5.0


def test_the_filter_smooths_only_the_change(decomp, sneaky_walk):
    raw = LiveTransfer(decomp, TransferSettings(cutoff_hz=None))

    def roughness(delta):
        return float(np.abs(np.diff(delta, n=2, axis=0)).mean())

    assert roughness(sneaky_walk.delta) < roughness(raw.delta)
    np.testing.assert_array_equal(sneaky_walk.X_base, raw.X_base)


def test_scaling_reduces_and_exaggerates_a_clips_own_style(decomp, clips):
    _, sneak = clips
    live = LiveScale(decomp, "b", TransferSettings(components="auto"))
    assert hips_height(live.evaluate(0.0)) > hips_height(sneak) + 3.0
    assert hips_height(live.evaluate(2.0)) < hips_height(sneak) - 3.0
    result = scale_style(decomp, "auto", "b", 2.0)
    assert result.motion.num_frames == sneak.num_frames
    assert result.report["bone_length"]["max_relative_error"] < 1e-9
    assert result.report["settings"]["amount"] == 2.0


def test_the_report_is_json_and_complete(sneaky_walk, decomp):
    report = sneaky_walk.result().report
    text = json.dumps(report)
    assert json.loads(text) == report
    for key in (
        "frames",
        "frame_time",
        "bone_length",
        "root_path",
        "foot_skating",
        "jerk",
        "posture",
        "components",
        "warp",
        "notes",
        "timings_ms",
        "settings",
    ):
        assert key in report, key
    assert report["components"][0]["index"] in decomp.suggested_
    # A gait in both clips: aligned by phase (DTW on the auto DOF where there is none).
    assert report["warp"]["dof"].startswith(("phase:", "auto:"))
    assert {"warp", "delta", "filter", "contacts", "evaluate", "report"} <= set(report["timings_ms"])
    # The style's posture: much closer after the transfer than before.
    assert report["posture"]["result_to_style"] < 0.3 * report["posture"]["base_to_style"]


def test_explicit_components_and_errors(decomp):
    live = LiveTransfer(decomp, TransferSettings(components=[0, 1]))
    assert live.components == [0, 1]
    with pytest.raises(StylecompError, match="no component 9"):
        LiveTransfer(decomp, TransferSettings(components=[9]))
    with pytest.raises(StylecompError, match="direction"):
        LiveTransfer(decomp, TransferSettings(direction="sideways"))
    with pytest.raises(StylecompError, match="warp DOF"):
        LiveTransfer(decomp, TransferSettings(warp_dof="Nope.y"))


def test_points_are_the_results_world_points(sneaky_walk):
    from stylecomp.core.kinematics import world_positions

    np.testing.assert_allclose(
        sneaky_walk.points(0.6), world_positions(sneaky_walk.evaluate(0.6), end_sites=True)
    )


def test_transfer_in_one_call(clips):
    walk, sneak = clips
    result = transfer(walk, sneak, TransferSettings(amount=1.0))
    assert result.motion.num_frames == walk.num_frames
    assert "decompose" in result.report["timings_ms"]
    assert hips_height(result.motion) < hips_height(walk) - 5.0


def test_a_non_finite_amount_is_refused(sneaky_walk):
    with pytest.raises(StylecompError, match="finite"):
        sneaky_walk.evaluate(float("nan"))


def test_a_style_clip_at_another_rate(clips):
    """The style clip is resampled to the base's rate; the result keeps the base's timing."""
    from stylecomp.core.resample import resample

    walk, sneak = clips
    decomp = decompose_pair(walk, resample(sneak, 60.0))
    result = LiveTransfer(decomp, TransferSettings()).result()
    assert result.motion.num_frames == walk.num_frames and result.motion.frame_time == walk.frame_time
    assert any("resampled" in note for note in result.report["notes"])
    assert hips_height(result.motion) < hips_height(walk) - 5.0


def test_the_warp_band_reaches_the_warp(decomp):
    live = LiveTransfer(decomp, TransferSettings(warp_band=0.02))
    path = live.warp.path
    n, m = decomp.motion_a_.num_frames, decomp.motion_b_.num_frames
    diagonal = path[:, 0] * (m - 1) / (n - 1)
    assert np.max(np.abs(path[:, 1] - diagonal)) <= max(0.02 * max(n, m), (m - 1) / (n - 1)) + 2


def test_asking_again_at_the_same_amount_reuses_the_result(decomp):
    live = LiveTransfer(decomp, TransferSettings())
    first = live.evaluate(0.4)
    assert live.evaluate(0.4) is first
    assert live.points(0.4) is live.points(0.4)
    assert live.evaluate(0.5) is not first


# At 2.0 the sneak reaches further than its legs allow: the hips are lowered (smoothed over
# frames), the furthest-reaching part of the feet pinning.
@pytest.mark.parametrize("direction, amount", [("a_gets_b", 1.0), ("b_gets_a", 2.0)])
def test_a_few_frames_are_the_full_results_frames(decomp, direction, amount):
    """The editor's slider shows the frame on screen first: frame by frame, the subset path
    must give what the whole clip's evaluation gives there, feet pinning included."""
    live = LiveTransfer(decomp, TransferSettings(direction=direction))
    assert live.plan is not None and live.plan.n_intervals > 0  # the feet are pinned
    n = live.base.num_frames
    alone = np.concatenate([live.points(amount, frames=[f]) for f in range(n)])  # before any full result
    some = live.points(amount, frames=[n - 1, 0, n // 2])
    full = live.points(amount)
    np.testing.assert_allclose(alone, full, rtol=0, atol=1e-9)
    np.testing.assert_allclose(some, full[[n - 1, 0, n // 2]], rtol=0, atol=1e-9)
    assert live.points(amount, frames=[3]).shape == (1,) + full.shape[1:]
    np.testing.assert_array_equal(live.points(0.0, frames=[5]), live.points(0.0)[[5]])


def test_a_few_frames_of_a_masked_or_scaled_result(decomp):
    masked = LiveTransfer(decomp, TransferSettings(mask=["upper"], keep_feet=False))
    frames = [0, 7, 40]
    np.testing.assert_allclose(
        masked.points(1.5, frames=frames), masked.points(1.5)[frames], rtol=0, atol=1e-9
    )
    scaled = LiveScale(decomp, "b", TransferSettings(components=[0]))
    np.testing.assert_allclose(
        scaled.points(0.0, frames=frames), scaled.points(0.0)[frames], rtol=0, atol=1e-9
    )
    with pytest.raises(StylecompError, match="frames must be integers"):
        masked.points(1.0, frames=[masked.base.num_frames])
