"""Planted knees that a crouching style would fold past the inputs are unfolded by raising
the hips (``contacts.pin_feet``'s ``fold``), not by moving the feet.

A CMU walk (long steps, hips high) given the bundled run's style (hips low) folded a planted
knee 12 degrees past anything either clip does, in the blends in and out of its contacts; the
bundled sneak's crouch on a Mixamo-like walk 10. The hips now rise there, no higher than both
planted legs still reach, and the feet stay on their footprints. Where the hips are lowered
near such a frame (eased over the frames around a leg that cannot reach), the rise is worked
out from the lowered hips.
"""

from __future__ import annotations

import numpy as np
import pytest
from paths import SAMPLE_DIR

from stylecomp.core.contacts import detect_contacts, pin_feet, plan_feet
from stylecomp.core.joints import bend_margin
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.trajectory import UP_AXES, find_translation_joint
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.solve import bend_angles, style_onto_base
from stylecomp.retarget.up import resolve_up


def test_a_crouching_style_on_long_steps_keeps_the_knees_within(mocap_dir):
    base = load_motion(mocap_dir / "cmu_131_02.bvh")
    style = load_motion(SAMPLE_DIR / "run.bvh")
    style, retargeted = style_onto_base(base, style, resolve_up("auto", base), resolve_up("auto", style))
    keep = [n for n in retargeted.free if n in base.skeleton.names] or None
    result = LiveTransfer(decompose_pair(base, style), TransferSettings(keep_base=keep)).result()
    bends = result.report["joint_bends"]
    assert bends["degrees"] <= 10.0, bends["joint"]
    assert result.report["foot_skating"]["ratio"] <= 1.0 + 1e-3  # the feet did not move for it


def test_an_exaggerated_crouch_rises_from_the_hips_as_lowered(mocap_dir):
    # CMU 131_02 given 131_01's style at amount 2: the hips come down for a leg planted far
    # out, eased over the frames around it, and the other leg's knee, planted under a
    # doubled crouch, folded 19-21 degrees past both clips where the rise was worked out
    # from the hips before they came down (0.2 of rise against 2.4 of drop).
    base = load_motion(mocap_dir / "cmu_131_02.bvh")
    style = load_motion(mocap_dir / "cmu_131_01.bvh")
    live = LiveTransfer(decompose_pair(base, style), TransferSettings())
    result = live.result(2.0)
    bends = result.report["joint_bends"]
    # The planted knees stay within the margin the guard keeps everything else in at 2.
    assert bends["degrees"] <= bend_margin(2.0) + 1.0, (bends["joint"], bends["degrees"])
    assert result.report["foot_skating"]["ratio"] <= 1.0 + 1e-3


def _crouched(motion: Motion, down: float) -> Motion:
    """``motion`` with its hips ``down`` lower (knees folding to keep the feet)."""
    j = find_translation_joint(motion)
    translations = motion.translations.copy()
    translations[:, j, UP_AXES["y"]] -= down
    return motion.with_arrays(translations=translations)


@pytest.mark.parametrize("down", [0.06, 0.12])
def test_the_hips_rise_until_the_knees_are_within_their_fold(down):
    walk = load_motion(SAMPLE_DIR / "walk.bvh")
    plan = plan_feet(detect_contacts(walk, "y"), walk.frame_time, root=find_translation_joint(walk))
    legs = plan.contacts.legs
    names, bends = bend_angles(walk)
    knees = [names.index(walk.skeleton.names[leg.knee]) for leg in legs]
    fold = np.radians(bends[:, knees].max(axis=0))  # the walk's own deepest knee bends
    height = np.ptp(world_positions(walk)[:, :, 1])
    low = _crouched(walk, down * height)
    # pinned to the walk's own footprints (no offset kept): the legs must fold to reach down
    footprints = np.zeros(plan.n_intervals)
    free = pin_feet(low, plan, footprints)
    held = pin_feet(low, plan, footprints, fold=fold)
    planted = plan.weight.max(axis=1) >= 1.0  # frames with a foot fully down
    _, b_free = bend_angles(free)
    _, b_held = bend_angles(held)
    over_free = b_free[planted][:, knees].max(axis=0) - bends[:, knees].max(axis=0)  # degrees
    over_held = b_held[planted][:, knees].max(axis=0) - bends[:, knees].max(axis=0)
    assert over_free.max() > 5.0  # crouched, the pinned knees fold past the walk's
    assert over_held.max() <= 1.0  # raised, they do not
    # the feet stay where the pins put them: the ankles' planted positions are the same
    ankles = [leg.ankle for leg in legs]
    p_free, p_held = world_positions(free)[:, ankles], world_positions(held)[:, ankles]
    for i in range(2):
        down_frames = plan.weight[:, i] >= 1.0
        assert np.abs(p_free[down_frames, i] - p_held[down_frames, i]).max() < 1e-3 * height
    # and the hips only rose
    j = find_translation_joint(walk)
    assert np.all(held.translations[:, j, 1] >= free.translations[:, j, 1] - 1e-9)
