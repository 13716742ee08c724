"""Planted legs within what the two clips do, their feet still on their footprints (issue 9,
section 1: planted legs included).

* A walk given a dash's style (its feet land under the body) and a walk given a backward
  walk's style (hips lowered for one foot fold the other leg): no joint more than 10 degrees
  past the inputs at amounts up to 1 and 20 at amount 2, while every planted foot stands
  still through its contact, the hips keep their ground path and the skating is the base's.
* The swivel that eases one joint of a planted leg does not fold the other past its limit.
* Pinning bends a straight or over-straightened knee forwards, about the axis real knees
  flex about.
* A contact that keeps none of its offset stands on the base's own footprint.
* The editor's few-frames path gives the whole clip's result there, footprints moved or not.
"""

from __future__ import annotations

import numpy as np
import pytest

from stylecomp.core.bends import bend_excess, bend_plan, joint_bends
from stylecomp.core.contacts import _knee_hinge, find_legs, pin_feet, two_bone_ik
from stylecomp.core.kinematics import forward_kinematics, world_positions
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.quat import qrot
from stylecomp.core.trajectory import body_height, ground_path
from stylecomp.io.bvh import load_motion

# (base, style): the worst planted legs of the Bandai-Namco pairs before footprints could move
# (a hip 21 degrees past at amount 1, 38 at amount 2; an ankle 14 past under lowered hips).
PAIRS = [
    ("bandai1_walk_angry_001", "bandai1_dash_normal_001"),
    ("bandai1_walk_proud_001", "bandai1_walk-back_normal_001"),
    # An ankle 21.7 degrees past at amount 2 where its pin lets go (k grown to 6).
    ("bandai1_walk_tired_001", "bandai1_dash_normal_001"),
]


def _pair(mocap_dir, names):
    base, style = (load_motion(mocap_dir / f"{n}.bvh") for n in names)
    return base, style, LiveTransfer(decompose_pair(base, style), TransferSettings())


def _feet_still(live, base, result) -> float:
    """Largest spread (file units) of a planted foot's offset from the base's over a contact."""
    plan = live.plan
    got, want = world_positions(result), world_positions(base)
    worst = 0.0
    for foot, leg in enumerate(plan.contacts.legs):
        points = [leg.ankle] + ([leg.toe] if leg.toe is not None else [])
        offsets = got[:, points] - want[:, points]
        for contact in np.unique(plan.interval[plan.planted[:, foot], foot]):
            frames = np.flatnonzero(plan.planted[:, foot] & (plan.interval[:, foot] == contact))
            worst = max(worst, float(np.abs(offsets[frames] - offsets[frames].mean(axis=0)).max()))
    return worst


@pytest.mark.parametrize("names", PAIRS, ids=["walk <- dash", "walk <- backward walk", "tired walk <- dash"])
def test_planted_legs_stay_in_range_with_their_feet_on_their_footprints(mocap_dir, names):
    base, style, live = _pair(mocap_dir, names)
    height = body_height(base)
    plan = bend_plan(base)
    for amount, limit in ((0.25, 10.0), (0.5, 10.0), (0.75, 10.0), (1.0, 10.0), (2.0, 20.0)):
        result = live.evaluate(amount)
        ex = bend_excess(result, [base, style], plan=plan)
        assert ex["degrees"] <= limit, (amount, ex["joint"], ex["degrees"])
        assert _feet_still(live, base, result) < 1e-9 * height, amount
        path = np.abs(ground_path(result) - ground_path(base)).max()
        assert path < 1e-9 * height, amount
    report = live.result(1.0).report
    assert report["foot_skating"]["ratio"] == pytest.approx(1.0, abs=5e-3)


def test_a_few_frames_are_the_whole_clips_where_footprints_move(mocap_dir):
    base, style, live = _pair(mocap_dir, PAIRS[0])
    frames = [0, 40, 79, 105, base.num_frames - 1]
    alone = np.concatenate([live.points(1.0, frames=[f]) for f in frames])  # before the full result
    np.testing.assert_allclose(alone, live.points(1.0)[frames], rtol=0, atol=1e-9)


def test_the_swivel_eases_one_joint_without_folding_the_other_further(mocap_dir):
    """Per planted leg and frame, the larger of its hip's and its ankle's bends past their
    limits does not grow: a swivel that eased the ankle by folding a hip that was within its
    limit 21 degrees past (a walk given a dash's style) is not one."""
    base, style, live = _pair(mocap_dir, PAIRS[0])
    swivel = live.leg_swivel
    motion = live.evaluate(2.0)  # planted legs past their limits by up to 16 degrees
    margin = 1.0  # eased to 1 degree past: the swivel has work to do
    turned = swivel.apply(motion, margin, np.ones_like(live.plan.weight))
    plan = bend_plan(base)
    before, after = joint_bends(motion, plan), joint_bends(turned, plan)
    assert np.any(after != before)  # it did turn some legs
    for leg in live.plan.contacts.legs:
        columns = [list(plan.joints).index(j) for j in (leg.hip, leg.ankle)]
        limits = live.bend_limit[[leg.hip, leg.ankle]]
        worst_before = (before[:, columns] - limits).max(axis=1)
        worst_after = (after[:, columns] - limits).max(axis=1)
        assert np.all(worst_after <= np.maximum(worst_before, 0.0) + margin + 0.1), leg.side


def test_pinning_bends_an_over_straightened_knee_forwards():
    n = 4
    a = np.zeros((n, 3))
    b = np.tile([0.0, -42.0, -1.0], (n, 1))  # the knee 1 cm behind the hip-ankle line
    c = np.tile([0.0, -82.0, 0.0], (n, 1))
    target = np.tile([0.0, -68.0, 0.0], (n, 1))
    right = np.tile([-1.0, 0.0, 0.0], (n, 1))  # the body's right for a figure facing +Z
    # A knee flexes the shin backwards: thigh x shin points to the body's left.
    r_hip, r_knee = two_bone_ik(a, b, c, target, right, -right)
    knee = a + qrot(r_hip, b - a)
    ankle = knee + qrot(r_knee, c - b)
    assert np.all(knee[:, 2] > 10.0)  # forwards, not further backwards
    np.testing.assert_allclose(ankle, target, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(knee - a, axis=1), np.linalg.norm(b - a, axis=1))
    # Without a hinge the chain's own plane is mirrored to the body's side: forwards too.
    r_hip, _ = two_bone_ik(a, b, c, target, right)
    assert np.all((a + qrot(r_hip, b - a))[:, 2] > 10.0)


def test_the_hinged_solve_reaches_reachable_targets_and_keeps_bone_lengths():
    rng = np.random.default_rng(3)
    n = 400
    a = np.zeros((n, 3))
    b = np.tile([0.0, -42.0, 3.0], (n, 1)) + rng.normal(scale=2.0, size=(n, 3))
    c = b + np.tile([0.0, -40.0, -2.0], (n, 1)) + rng.normal(scale=4.0, size=(n, 3))
    target = c + rng.normal(scale=8.0, size=(n, 3))
    hinge = np.tile([-1.0, 0.0, 0.0], (n, 1)) + rng.normal(scale=0.2, size=(n, 3))
    r_hip, r_knee = two_bone_ik(a, b, c, target, np.tile([-1.0, 0.0, 0.0], (n, 1)), hinge)
    b2 = a + qrot(r_hip, b - a)
    c2 = b2 + qrot(r_knee, c - b)
    np.testing.assert_allclose(np.linalg.norm(b2 - a, axis=1), np.linalg.norm(b - a, axis=1))
    np.testing.assert_allclose(np.linalg.norm(c2 - b2, axis=1), np.linalg.norm(c - b, axis=1))
    l1, l2 = np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1)
    reach = np.linalg.norm(target - a, axis=1)
    ok = (reach < 0.999 * (l1 + l2)) & (reach > 1.001 * np.abs(l1 - l2))
    assert ok.sum() > 100
    assert np.max(np.linalg.norm(c2 - target, axis=1)[ok]) < 1e-9


@pytest.mark.parametrize("name", ["bandai1_walk_normal_001", "bandai1_walk-back_normal_001", "cmu_131_01"])
def test_the_knee_hinge_is_the_way_real_knees_bend(mocap_dir, name):
    """The axis pinning bends a straight knee about (from where the body and the foot face)
    is the one the clip's own knees flex about, walking backwards too."""
    walk = load_motion(mocap_dir / f"{name}.bvh")
    legs = find_legs(walk)
    pos, _ = forward_kinematics(walk)
    lateral = pos[:, legs[0].hip] - pos[:, legs[1].hip]
    for leg in legs:
        thigh, shin = pos[:, leg.knee] - pos[:, leg.hip], pos[:, leg.ankle] - pos[:, leg.knee]
        flex = np.cross(thigh, shin) / (np.linalg.norm(thigh, axis=1) * np.linalg.norm(shin, axis=1))[:, None]
        bent = np.linalg.norm(flex, axis=1) > np.sin(np.radians(20.0))
        hinge = _knee_hinge(pos[:, leg.hip].T, pos[:, leg.ankle].T, pos[:, leg.toe].T, lateral.T, "y").T
        agree = np.einsum("fc,fc->f", hinge[bent], flex[bent]) / np.linalg.norm(flex[bent], axis=1)
        assert bent.sum() > 10 and np.median(agree) > 0.9 and agree.min() > 0.0, leg.side


def test_a_contact_keeping_none_of_its_offset_stands_on_the_base_footprint(mocap_dir):
    base, style, live = _pair(mocap_dir, PAIRS[0])
    plan = live.plan
    moved = pin_feet(live.evaluate(1.0), plan, keep=np.zeros(plan.n_intervals))
    got, want = world_positions(moved), world_positions(base)
    for foot, leg in enumerate(plan.contacts.legs):
        frames = np.flatnonzero(plan.planted[:, foot])
        np.testing.assert_allclose(
            got[frames, leg.ankle], want[frames, leg.ankle], atol=1e-6 * body_height(base)
        )


def test_a_contact_keeps_the_largest_share_of_its_offset_that_serves():
    from stylecomp.core.joints import _largest_share

    shares = np.array([1.0, 0.75, 0.5, 0.25, 0.0])
    per_contact = {  # degrees past limit + margin at the shares 1, 3/4, 1/2, 1/4, 0
        "within as it is": [-1.0, -2.0, -3.0, -4.0, -5.0],
        "crosses between 1 and 3/4": [2.0, -1.0, -2.0, -3.0, -4.0],
        "crosses between 3/4 and 1/2": [4.0, 2.0, -2.0, -3.0, -3.0],
        "never within, 1/2 buys most": [4.5, 3.2, 2.1, 2.0, 1.9],
        "never within, nothing bought": [2.1, 2.0, 2.0, 1.9, 1.9],
    }
    excess = np.radians(np.array(list(per_contact.values())).T)
    share, safe = _largest_share(excess, shares, np.radians(1.0))
    np.testing.assert_allclose(share, [1.0, 1.0 - 0.25 * 2.0 / 3.0, 0.625, 0.5, 1.0])
    np.testing.assert_allclose(safe, [1.0, 0.75, 0.5, 0.5, 1.0])
