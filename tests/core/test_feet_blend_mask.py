"""Foot pinning blends over at least 0.2 s; a body mask leaves the rest exactly the base's
(issue 9, section 5)."""

from __future__ import annotations

import numpy as np
import pytest

from stylecomp.core.contacts import BLEND_SECONDS, detect_contacts, plan_feet
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion
from stylecomp.samples import generate


def _blend_runs(weight: np.ndarray) -> list[int]:
    """Lengths of the runs of frames where a pin is blending (weight strictly between 0 and 1)
    that end on both sides at a full pin or at no pin (the clip's ends cut the others)."""
    mid = (weight > 0) & (weight < 1)
    runs, start = [], None
    for i, m in enumerate(np.concatenate([mid, [False]])):
        if m and start is None:
            start = i
        elif not m and start is not None:
            if start > 0 and i < len(weight):
                runs.append(i - start)
            start = None
    return runs


@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_pins_blend_in_and_out_over_at_least_a_fifth_of_a_second(fps):
    walk = generate("walk")
    if fps != walk.fps:
        from stylecomp.core.resample import resample

        walk = resample(walk, fps)
    plan = plan_feet(detect_contacts(walk), walk.frame_time)
    assert BLEND_SECONDS >= 0.2
    checked = 0
    for foot in range(2):
        w = plan.weight[:, foot]
        # from full pin to none: the blend's frames span at least 0.2 s
        for run in _blend_runs(w):
            assert run * walk.frame_time >= 0.2 - walk.frame_time, (foot, run)
            checked += 1
        # and it eases: no frame-to-frame jump bigger than a smoothstep over 0.2 s allows
        assert np.abs(np.diff(w)).max() <= 1.5 * walk.frame_time / 0.2 + 1e-9
    assert checked >= 4


def _pair():
    return generate("walk"), generate("sneak")


@pytest.mark.parametrize("mask", [["upper"], ["lower"], ["LeftArm"], ["LeftUpLeg", "Head"]])
@pytest.mark.parametrize("keep_feet", [True, False])
def test_joints_outside_the_mask_are_exactly_the_bases(mask, keep_feet):
    walk, sneak = _pair()
    live = LiveTransfer(decompose_pair(walk, sneak), TransferSettings(mask=mask, keep_feet=keep_feet))
    outside = ~live.inside
    assert outside.any() and live.inside.any()
    for amount in (0.5, 1.0, 2.0):
        result = live.evaluate(amount)
        assert np.array_equal(result.rotations[:, outside], live.base.rotations[:, outside]), (mask, amount)
        assert np.array_equal(result.translations[:, outside], live.base.translations[:, outside]), (
            mask,
            amount,
        )
        # and the few-frames path (the editor's first frame) agrees
        frames = [0, 7, result.num_frames - 1]
        np.testing.assert_allclose(live.points(amount, frames=frames), live.points(amount)[frames], atol=1e-9)
    # the joints inside do take the style
    changed = live.evaluate(1.0).rotations[:, live.inside] - live.base.rotations[:, live.inside]
    assert np.abs(changed).max() > 1e-3


@pytest.mark.parametrize("keep_feet", [True, False])
def test_upper_mask_on_real_clips_keeps_the_legs_to_the_bit(mocap_dir, keep_feet):
    base = load_motion(mocap_dir / "bandai1_walk_normal_001.bvh")
    style = load_motion(mocap_dir / "bandai1_walk_old_001.bvh")
    live = LiveTransfer(decompose_pair(base, style), TransferSettings(mask=["upper"], keep_feet=keep_feet))
    result = live.evaluate(1.0)
    legs = [j for leg in live.legs for j in (leg.hip, leg.knee, leg.ankle, leg.toe) if j is not None]
    assert np.array_equal(result.rotations[:, legs], live.base.rotations[:, legs])
    outside = ~live.inside
    assert np.array_equal(result.translations[:, outside], live.base.translations[:, outside])
