"""The engine's fast paths give what the plain computations they replace give.

Long takes made the engine take shortcuts: forward kinematics of a few joints' chains,
root-removed points from the original points instead of a second FK pass, a posture without
the root-removed motion, Euler angles to quaternions without scipy, the quality report's
measures a block of frames at a time. Each is checked against the plain way on a synthetic
body (with a ground node, and with joints beside the translation joint's subtree) and on the
real clips.
"""

from __future__ import annotations

import numpy as np
import pytest
from paths import MOCAP_DIR
from scipy.spatial.transform import Rotation
from synthetic_bodies import ground_node_version, walking

from stylecomp.core.kinematics import forward_kinematics, joint_positions, world_positions
from stylecomp.core.motion import Motion, _euler_to_quat
from stylecomp.core.report import _bone_error, jerk, posture
from stylecomp.core.trajectory import in_place_points, measure_root_motion, remove_root_motion
from stylecomp.io.bvh import load_motion

MOCAP = MOCAP_DIR
REAL = ("bandai1_walk_old_001.bvh", "bandai1_dash_normal_001.bvh", "cmu_131_01.bvh")


def _clips() -> list[Motion]:
    clips = [walking(frames=120, turn_deg=60.0), ground_node_version(walking(frames=120, turn_deg=-40.0))]
    if MOCAP.is_dir():
        clips += [load_motion(MOCAP / name) for name in REAL]
    return clips


@pytest.fixture(params=range(len(_clips())), ids=lambda i: f"clip{i}")
def clip(request) -> Motion:
    return _clips()[request.param]


def test_joint_positions_match_full_forward_kinematics(clip):
    pos, rot = forward_kinematics(clip)
    some = [clip.skeleton.num_joints - 1, 0, clip.skeleton.num_joints // 2]
    p, r = joint_positions(clip, some)
    np.testing.assert_array_equal(p, pos[:, some])
    np.testing.assert_array_equal(r, rot[:, some])


def test_forward_kinematics_in_blocks_matches_one_block(clip, monkeypatch):
    import stylecomp.core.kinematics as kinematics

    whole = forward_kinematics(clip)
    monkeypatch.setattr(kinematics, "_BLOCK", 7)  # many blocks, a short last one
    blocks = forward_kinematics(clip)
    np.testing.assert_array_equal(whole[0], blocks[0])
    np.testing.assert_array_equal(whole[1], blocks[1])


@pytest.mark.parametrize("end_sites", [False, True])
def test_in_place_points_match_forward_kinematics_of_the_removed_motion(clip, end_sites):
    local, root = remove_root_motion(clip)
    expected = world_positions(local, end_sites=end_sites)
    points = world_positions(clip, end_sites=end_sites)
    scale = np.ptp(expected)
    np.testing.assert_allclose(in_place_points(local, root, points), expected, rtol=0, atol=1e-12 * scale)
    # From the skeleton alone (only ground nodes lie outside the body), and in place.
    measured = measure_root_motion(clip)
    np.testing.assert_array_equal(measured.path, root.path)
    np.testing.assert_array_equal(measured.heading, root.heading)
    again = in_place_points(clip.skeleton, measured, points.copy(), overwrite=True)
    np.testing.assert_allclose(again, expected, rtol=0, atol=1e-12 * scale)


def test_joints_beside_the_body_need_the_removed_motion():
    walk = walking(frames=60)
    spine = walk.skeleton.index("Spine")  # the legs hang beside this "translation joint"
    local, root = remove_root_motion(walk, joint=spine)
    points = world_positions(walk, end_sites=True)
    with pytest.raises(ValueError):
        in_place_points(walk.skeleton, root, points.copy(), overwrite=True)
    np.testing.assert_allclose(
        in_place_points(local, root, points), world_positions(local, end_sites=True), rtol=0, atol=1e-9
    )


def test_posture_matches_its_definition(clip):
    local, _ = remove_root_motion(clip)
    expected = forward_kinematics(local)[0].mean(axis=0)
    np.testing.assert_allclose(posture(clip), expected, rtol=0, atol=1e-12 * np.ptp(expected))


@pytest.mark.parametrize("order", ["ZXY", "ZYX", "XYZ", "YZX", "ZX", "Y"])
def test_euler_to_quaternions_is_scipys_to_the_last_bit(order):
    angles = np.random.default_rng(3).uniform(-400.0, 400.0, size=(500, len(order)))
    expected = Rotation.from_euler(order, angles, degrees=True).as_quat()
    np.testing.assert_array_equal(_euler_to_quat(angles, order), expected)


def test_report_measures_in_blocks_match_the_plain_formulas(monkeypatch):
    import stylecomp.core.report as report

    base = walking(frames=150, seed=1)
    p_b = world_positions(base)
    p_r = p_b + np.random.default_rng(2).normal(scale=0.5, size=p_b.shape)  # bones off by ~1 %
    d3 = np.diff(p_r, n=3, axis=0) / base.frame_time**3
    plain_jerk = float(np.mean(np.linalg.norm(d3, axis=-1)))
    kids = np.arange(1, base.skeleton.num_joints)
    par = base.skeleton.parents[kids]
    l_r = np.linalg.norm(p_r[:, kids] - p_r[:, par], axis=-1)
    l_b = np.linalg.norm(p_b[:, kids] - p_b[:, par], axis=-1)
    real = l_b > 1e-6 * l_b.max()
    plain_bones = float(np.max(np.abs(l_r[real] - l_b[real]) / l_b[real]))
    assert plain_bones > 1e-3
    monkeypatch.setattr(report, "_BLOCK", 16)  # many blocks
    assert jerk(p_r, base.frame_time) == pytest.approx(plain_jerk, rel=1e-12)
    assert _bone_error(p_r, p_b, base.skeleton, 0) == pytest.approx(plain_bones, rel=1e-9)


def test_ik_leaves_its_reference_untouched():
    from stylecomp.core.ik import positions_to_rotations

    walk = walking(frames=40)
    for reference, targets in (
        (walk[:1], world_positions(walk[:1])),  # one frame: no transpose copy
        (walk[:1], world_positions(walk)),  # a reference broadcast
        (walk, world_positions(walk)),
    ):
        before = reference.with_arrays(
            rotations=reference.rotations * 2.0,  # not unit length
            translations=reference.translations.copy(),
        )
        kept = before.rotations.copy(), before.translations.copy()
        solved = positions_to_rotations(targets, before, translation_joint=0)
        np.testing.assert_array_equal(before.rotations, kept[0])
        np.testing.assert_array_equal(before.translations, kept[1])
        np.testing.assert_allclose(world_positions(solved)[:1], targets[:1], atol=1e-6)
