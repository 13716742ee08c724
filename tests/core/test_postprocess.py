"""Post-processing pieces: the low-pass filter, two-bone IK, legs and contacts, foot pinning
and the body mask, on the generated samples (whose feet are planted by construction) and on
the real clips' skeletons."""

from __future__ import annotations

import numpy as np
import pytest
from paths import MOCAP_DIR

from stylecomp.core.contacts import (
    detect_contacts,
    find_legs,
    horizontal_speed,
    pin_feet,
    plan_feet,
    two_bone_ik,
)
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import forward_kinematics
from stylecomp.core.postprocess import apply_mask, body_mask, lowpass
from stylecomp.core.quat import qfrom_axis_angle, qmul, qrot
from stylecomp.core.report import bone_length_error, foot_skating
from stylecomp.samples import generate

MOCAP = MOCAP_DIR


@pytest.fixture(scope="module")
def walk():
    return generate("walk")


def _real(name: str):
    if not MOCAP.is_dir():
        pytest.skip("no shared/mocap folder")
    from stylecomp.io.bvh import load_motion

    return load_motion(MOCAP / name)


# ------------------------------------------------------------------ low-pass
def test_lowpass_removes_fast_and_keeps_slow_content_without_lag():
    fps, t = 30.0, np.arange(300) / 30.0
    slow = np.sin(2 * np.pi * 1.0 * t)
    fast = 0.5 * np.sin(2 * np.pi * 12.0 * t)
    out, note = lowpass(np.stack([slow + fast, slow], axis=1), fps, 6.0)
    assert note is None
    inner = slice(30, -30)
    assert np.max(np.abs(out[inner, 0] - slow[inner])) < 0.03  # the 12 Hz part is gone
    assert np.max(np.abs(out[inner, 1] - slow[inner])) < 0.01  # 1 Hz passes, in phase


def test_lowpass_handles_short_clips_and_says_when_it_cannot():
    values = np.random.default_rng(0).normal(size=(6, 3))
    out, note = lowpass(values, 30.0, 6.0)
    assert out.shape == values.shape and note is None and np.all(np.isfinite(out))
    same, note = lowpass(values[:3], 30.0, 6.0)
    assert same is values[:3].base or np.array_equal(same, values[:3])
    assert "too few" in note
    _, note = lowpass(values, 30.0, 20.0)
    assert "Nyquist" in note
    untouched, note = lowpass(values, 30.0, None)
    assert untouched is values and note is None


def test_lowpass_rejects_a_bad_cutoff():
    with pytest.raises(StylecompError, match="cutoff"):
        lowpass(np.zeros((10, 2)), 30.0, -1.0)


# ------------------------------------------------------------------ two-bone IK
def test_two_bone_ik_reaches_reachable_targets_and_keeps_bone_lengths():
    rng = np.random.default_rng(1)
    n = 500
    a = np.zeros((n, 3))
    b = np.tile([0.0, -42.0, 3.0], (n, 1))
    c = b + np.tile([0.0, -40.0, -2.0], (n, 1))
    target = c + rng.normal(scale=8.0, size=(n, 3))
    r_hip, r_knee = two_bone_ik(a, b, c, target, np.tile([-1.0, 0.0, 0.0], (n, 1)))
    b2 = a + qrot(r_hip, b - a)
    c2 = b2 + qrot(r_knee, c - b)
    np.testing.assert_allclose(np.linalg.norm(b2 - a, axis=1), np.linalg.norm(b - a, axis=1))
    np.testing.assert_allclose(np.linalg.norm(c2 - b2, axis=1), np.linalg.norm(c - b, axis=1))
    reach = np.linalg.norm(target - a, axis=1)
    ok = reach < 0.999 * (np.linalg.norm(b - a, axis=1) + np.linalg.norm(c - b, axis=1))
    assert ok.sum() > 100
    assert np.max(np.linalg.norm(c2 - target, axis=1)[ok]) < 1e-9
    # Out of reach: the leg points straight at the target.
    far = ~ok
    direction = (target - a)[far] / reach[far, None]
    got = (c2 - a)[far] / np.linalg.norm((c2 - a)[far], axis=1, keepdims=True)
    assert np.min(np.sum(direction * got, axis=1)) > 0.9999


def test_two_bone_ik_bends_a_straight_leg_forward():
    n = 3
    a, b, c = np.zeros((n, 3)), np.tile([0.0, -42.0, 0.0], (n, 1)), np.tile([0.0, -82.0, 0.0], (n, 1))
    target = np.tile([0.0, -70.0, 0.0], (n, 1))
    right = np.tile([-1.0, 0.0, 0.0], (n, 1))  # the body's right for a figure facing +Z
    r_hip, r_knee = two_bone_ik(a, b, c, target, right)
    knee = a + qrot(r_hip, b - a)
    assert np.all(knee[:, 2] > 5.0)  # the knee comes forward, not backward


# ------------------------------------------------------------------ legs and contacts
def test_find_legs_on_the_sample_skeleton(walk):
    left, right = find_legs(walk)
    names = walk.skeleton.names
    assert [names[j] for j in (left.hip, left.knee, left.ankle, left.toe)] == [
        "LeftUpLeg",
        "LeftLeg",
        "LeftFoot",
        "LeftToeBase",
    ]
    assert names[right.ankle] == "RightFoot" and right.side == "right"


@pytest.mark.parametrize(
    "clip, expected",
    [
        ("bandai1_walk_normal_001.bvh", ("UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L")),
        ("cmu_131_01.bvh", ("LeftHip", "LeftKnee", "LeftAnkle", "LeftToe")),
    ],
)
def test_find_legs_on_real_skeletons(clip, expected):
    motion = _real(clip)
    left, _ = find_legs(motion)
    names = motion.skeleton.names
    assert tuple(names[j] for j in (left.hip, left.knee, left.ankle, left.toe)) == expected


def test_sides_come_from_the_body_when_names_do_not_tell(walk):
    sk = walk.skeleton.copy()
    sk.names = [n.replace("Left", "Aaa").replace("Right", "Bbb") for n in sk.names]
    renamed = type(sk)(sk.names, sk.parents, sk.offsets, sk.channels, sk.end_parents, sk.end_offsets)
    left, right = find_legs(walk.__class__(renamed, walk.frame_time, walk.rotations, walk.translations))
    assert renamed.names[left.ankle] == "AaaFoot" and renamed.names[right.ankle] == "BbbFoot"


def test_contacts_alternate_and_are_planted(walk):
    contacts = detect_contacts(walk)
    ankle_l, ankle_r = 0, 2  # points: left ankle, left toe, right ankle, right toe
    frac = contacts.fraction
    assert np.all((frac > 0.3) & (frac < 0.85))
    # A walk has double support but never both feet in the air.
    either = contacts.mask[:, [0, 1]].any(1) | contacts.mask[:, [2, 3]].any(1)
    assert either.mean() > 0.95
    assert not np.all(contacts.mask[:, ankle_l] == contacts.mask[:, ankle_r])
    speed = horizontal_speed(contacts.positions, walk.frame_time)
    swing = ~contacts.mask
    assert speed[contacts.mask].mean() < 0.1 * speed[swing].mean()


def test_contacts_on_a_real_walk():
    motion = _real("bandai1_walk_normal_001.bvh")
    contacts = detect_contacts(motion)
    assert np.all((contacts.fraction > 0.25) & (contacts.fraction < 0.9))


# ------------------------------------------------------------------ pinning
def _sliding(walk):
    """The walk with its pelvis pushed sideways by a slow wave: every planted foot slides."""
    sk = walk.skeleton
    translations = walk.translations.copy()
    t = np.arange(walk.num_frames) * walk.frame_time
    translations[:, 0, 0] += 6.0 * np.sin(2 * np.pi * 0.7 * t)
    rotations = walk.rotations.copy()
    turn = qfrom_axis_angle(np.array([0.0, 1.0, 0.0]), 0.08 * np.sin(2 * np.pi * 0.5 * t))
    spine = sk.index("Spine")
    rotations[:, spine] = qmul(turn, rotations[:, spine])
    return walk.with_arrays(rotations, translations)


def test_pinning_stops_the_feet_sliding_and_keeps_bones(walk):
    contacts = detect_contacts(walk)
    plan = plan_feet(contacts, walk.frame_time)
    sliding = _sliding(walk)
    pinned = pin_feet(sliding, plan)

    def skate(m):
        return foot_skating(forward_kinematics(m)[0][:, contacts.points], contacts.mask, walk.frame_time)

    assert skate(sliding) > 2.0 * skate(walk)
    assert skate(pinned) <= 1.05 * skate(walk) + 1e-6
    assert bone_length_error(pinned, walk, 0) < 1e-9
    # Only the legs change, and only where a pin is blended in.
    changed = np.any(np.abs(pinned.rotations - sliding.rotations) > 1e-12, axis=(0, 2))
    legs = {j for leg in contacts.legs for j in (leg.hip, leg.knee, leg.ankle)}
    assert set(np.flatnonzero(changed)) <= legs
    free = np.all(plan.weight == 0, axis=1)
    np.testing.assert_array_equal(pinned.rotations[free], sliding.rotations[free])


def test_pinning_the_base_onto_itself_changes_nothing(walk):
    plan = plan_feet(detect_contacts(walk), walk.frame_time)
    pinned = pin_feet(walk, plan)
    np.testing.assert_allclose(forward_kinematics(pinned)[0], forward_kinematics(walk)[0], atol=1e-9)


# ------------------------------------------------------------------ mask
def _names(motion, inside):
    return {motion.skeleton.names[j] for j in np.flatnonzero(inside)}


def test_mask_presets(walk):
    legs = find_legs(walk)
    upper = _names(walk, body_mask(walk, ["upper"], legs, 0))
    lower = _names(walk, body_mask(walk, ["lower"], legs, 0))
    assert {"Spine", "Head", "LeftHand", "RightForeArm"} <= upper
    assert not upper & {"Hips", "LeftUpLeg", "RightFoot"}
    assert {"Hips", "LeftUpLeg", "LeftToeBase", "RightLeg"} <= lower
    assert not lower & {"Spine", "Head"}
    assert upper | lower == set(walk.skeleton.names)


def test_mask_joint_names_bring_their_subtrees(walk):
    inside = _names(walk, body_mask(walk, "LeftArm, Head", None, 0))
    assert {"LeftArm", "LeftForeArm", "LeftHand", "LeftHandIndex2", "LeftHandThumb1", "Head"} <= inside
    assert not inside & {"LeftShoulder", "Neck", "RightArm", "Hips", "LeftUpLeg"}


def test_mask_unknown_joint_suggests_names(walk):
    with pytest.raises(StylecompError, match="LeftArm"):
        body_mask(walk, ["LeftArn"], None, 0)


def test_apply_mask_keeps_the_base_outside(walk):
    other = generate("sneak")[: walk.num_frames]
    inside = body_mask(walk, ["upper"], find_legs(walk), 0)
    mixed = apply_mask(other, walk, inside)
    np.testing.assert_array_equal(mixed.rotations[:, ~inside], walk.rotations[:, ~inside])
    np.testing.assert_array_equal(mixed.translations[:, ~inside], walk.translations[:, ~inside])
    np.testing.assert_array_equal(mixed.rotations[:, inside], other.rotations[:, inside])


def test_hips_come_down_where_the_legs_cannot_reach(walk):
    """A result whose hips bob higher than the base's cannot reach the base's footprints
    with straight legs: the hips are lowered there, and the feet stay planted."""
    contacts = detect_contacts(walk)
    plan = plan_feet(contacts, walk.frame_time, root=0)
    translations = walk.translations.copy()
    t = np.arange(walk.num_frames) * walk.frame_time
    lift = 4.0 * (1.0 + np.sin(2 * np.pi * t / (33 * walk.frame_time) * 2))
    translations[:, 0, 1] += lift
    raised = walk.with_arrays(translations=translations)
    pinned = pin_feet(raised, plan)
    p = forward_kinematics(pinned)[0]
    skate = foot_skating(p[:, contacts.points], contacts.mask, walk.frame_time)
    base_skate = foot_skating(contacts.positions, contacts.mask, walk.frame_time)
    assert skate <= 1.01 * base_skate
    lowered = translations[:, 0, 1] - pinned.translations[:, 0, 1]
    assert lowered.max() > 0.5 and lowered.min() >= -1e-9  # only ever down
    assert lowered.max() <= lift.max() + 1e-9
    np.testing.assert_allclose(ground_xz(pinned), ground_xz(raised), atol=1e-9)
    assert bone_length_error(pinned, walk, 0) < 1e-9


def ground_xz(motion):
    return forward_kinematics(motion)[0][:, 0][:, [0, 2]]
