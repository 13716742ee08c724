"""Planted feet stay where the base's are while the bend limits work on the legs, and a
retargeted copy of a clip's own skeleton gets the clip's own rotations.

* During every contact the result's foot is the base's moved by one constant offset (so the
  feet skate exactly as the base's do), with the bend limits on; the same transfer keeps its
  joints within 10 degrees of the inputs' largest bends.
* The planted legs' swivel moves no foot and bends no knee.
* Between two close contacts the pin's offset moves from one to the other without a jump.
* Retargeting onto a renamed or re-posed copy reproduces the local rotations, not only the
  points (the twist about each bone is the source's).
"""

from __future__ import annotations

import numpy as np
import pytest
from retarget_rigs import a_pose, cmu_names, walk, z_up

from stylecomp.core.bends import bend_excess
from stylecomp.core.contacts import Contacts, Leg, plan_feet
from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.quat import qconj, qmul
from stylecomp.core.trajectory import body_height
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.mapping import auto_map
from stylecomp.retarget.solve import retarget
from stylecomp.retarget.up import detect_up


@pytest.mark.parametrize(
    "base_name, style_name",
    [("cmu_131_01", "cmu_131_02"), ("bandai1_walk_normal_001", "bandai1_run_tired_001")],
)
def test_planted_feet_follow_the_base_rigidly_with_bends_limited(mocap_dir, base_name, style_name):
    base, style = (load_motion(mocap_dir / f"{n}.bvh") for n in (base_name, style_name))
    live = LiveTransfer(decompose_pair(base, style), TransferSettings())
    result = live.evaluate(1.0)
    plan = live.plan
    height = body_height(base)
    got, want = world_positions(result), world_positions(base)
    for foot, leg in enumerate(plan.contacts.legs):
        points = [leg.ankle] + ([leg.toe] if leg.toe is not None else [])
        offsets = got[:, points] - want[:, points]
        for contact in np.unique(plan.interval[plan.planted[:, foot], foot]):
            frames = np.flatnonzero(plan.planted[:, foot] & (plan.interval[:, foot] == contact))
            spread = np.abs(offsets[frames] - offsets[frames].mean(axis=0)).max()
            assert spread < 1e-9 * height, (leg.side, contact)
    bends = bend_excess(result, [base, style], tolerance=10.0)
    assert bends["degrees"] <= 10.0, bends["joint"]


def test_the_swivel_moves_no_foot_and_bends_no_knee(mocap_dir):
    base = load_motion(mocap_dir / "cmu_131_01.bvh")
    style = load_motion(mocap_dir / "cmu_131_02.bvh")
    live = LiveTransfer(decompose_pair(base, style), TransferSettings())
    motion = live.evaluate(0.7)
    swivel = live.leg_swivel
    assert swivel.legs
    swivel._angles = lambda rot, trans, frames, *rest: np.full(len(frames), 0.4)  # any swivel
    turned = swivel.apply(motion, 8.0, np.ones_like(live.plan.weight))
    legs = live.plan.contacts.legs
    before, after = world_positions(motion), world_positions(turned)
    feet = [j for leg in legs for j in (leg.ankle, leg.toe) if j is not None]
    assert np.abs(after[:, feet] - before[:, feet]).max() < 1e-9 * body_height(base)
    knees = [leg.knee for leg in legs]
    assert np.abs(after[:, knees] - before[:, knees]).max() > 1e-3 * body_height(base)  # it did turn

    def knee_bend(p, leg):
        u, v = p[:, leg.knee] - p[:, leg.hip], p[:, leg.ankle] - p[:, leg.knee]
        return np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)

    for leg in legs:
        np.testing.assert_allclose(knee_bend(after, leg), knee_bend(before, leg), atol=1e-12)


def test_the_pin_offset_moves_between_close_contacts_without_a_jump():
    frames = 40
    mask = np.zeros((frames, 2), bool)
    mask[5:15, 0] = True  # two contacts of the left foot, 6 frames apart: their blends meet
    mask[21:32, 0] = True
    legs = (Leg("left", 0, 0, 0, 0, None), Leg("right", 1, 1, 1, 1, None))  # the ankles are points 0, 1
    contacts = Contacts(
        legs=legs,
        points=np.array([0, 1]),
        leg=np.array([0, 1]),
        is_toe=np.array([False, False]),
        mask=mask,
        positions=np.zeros((frames, 2, 3)),
        body_height=170.0,
    )
    plan = plan_feet(contacts, 1.0 / 30.0)
    from stylecomp.core.contacts import _offsets

    current = np.zeros((frames, 2, 3))  # the two ankles' positions (joints 0 and 1)
    current[:16, 0, 0] = 1.0  # the result's foot 1 unit off on the first contact, 3 on the second
    current[16:, 0, 0] = 3.0
    rows = plan.pinned_rows
    left = rows.foot == 0
    offset = np.full(frames, np.nan)
    offset[rows.frame[left]] = _offsets(current, rows, plan.n_intervals)[0, left]
    pinned = plan.weight[:, 0] > 0
    assert pinned[15:21].all()  # the gap is pinned throughout
    assert offset[5:16].tolist() == [1.0] * 11 and offset[20:32].tolist() == [3.0] * 12
    assert np.abs(np.diff(offset[pinned])).max() < 0.75  # no 2-unit jump mid-gap
    assert np.all(np.diff(offset[15:21]) >= 0)


@pytest.mark.parametrize(
    "copy", [cmu_names, lambda m: cmu_names(z_up(a_pose(m)))], ids=["cmu names", "z-up a-pose"]
)
def test_a_copy_of_the_own_skeleton_gets_the_clips_local_rotations(copy):
    base, style = walk(seed=2), walk(seed=1, hunch=25.0, stride=0.8, frames=150)
    other = copy(style)
    up = detect_up(other)[0]
    moved = retarget(other, base, auto_map(base, other, "y", up), up, "y").motion
    rel = qmul(qconj(style.rotations), moved.rotations)
    angle = 2.0 * np.arcsin(np.clip(np.linalg.norm(rel[..., :3], axis=-1), 0.0, 1.0))  # exact near 0
    assert np.degrees(angle).max() < 1e-6
