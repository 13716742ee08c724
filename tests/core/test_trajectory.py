"""Translation joint, ground path, heading, body height and root-motion removal, on synthetic
bodies whose path and heading are known by construction and on the real clips."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from paths import MOCAP_DIR
from scipy.spatial.transform import Rotation
from synthetic_bodies import ground_node_version, humanoid, turned, walking

from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import forward_kinematics, world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton
from stylecomp.core.trajectory import (
    UP_AXES,
    RootMotion,
    ancestors,
    body_height,
    find_translation_joint,
    ground_path,
    heading,
    remove_root_motion,
    restore_root_motion,
    side_pairs,
    up_vector,
)
from stylecomp.io.bvh import load_motion

MOCAP = MOCAP_DIR
CLIPS = sorted(p.name for p in MOCAP.glob("*.bvh")) if MOCAP.is_dir() else []


@functools.cache
def clip(name: str) -> Motion:
    if not MOCAP.is_dir():
        pytest.skip("shared mocap folder absent")
    return load_motion(MOCAP / name)


def real_clips():
    return pytest.mark.parametrize(
        "name", CLIPS or [pytest.param("none", marks=pytest.mark.skip("no clips"))]
    )


def synthetic(kind: str, **kw) -> Motion:
    m = walking(**kw)
    return ground_node_version(m) if kind == "ground node" else m


def same_rotations(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference between two quaternion arrays, up to sign."""
    return float(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1.0).max(initial=0.0))


# --------------------------------------------------------------------- translation joint


@real_clips()
def test_translation_joint_of_real_clips_is_hips(name):
    # Bandai's ROOT joint_Root is a ground node: static in most clips, but in dash,
    # run_normal and walk-back it carries the forward translation itself.
    m = clip(name)
    assert m.skeleton.names[find_translation_joint(m)] == "Hips"


@pytest.mark.parametrize("kind", ["plain", "ground node"])
def test_translation_joint_of_synthetic_bodies(kind):
    m = synthetic(kind)
    assert m.skeleton.names[find_translation_joint(m)] == "Hips"
    # one still frame of the rest pose too: detection does not need movement
    still = m[:1].with_arrays(rotations=np.tile([0, 0, 0, 1.0], (1, m.skeleton.num_joints, 1)))
    assert still.skeleton.names[find_translation_joint(still)] == "Hips"


def test_translation_joint_override_and_unknown_name():
    m = walking(frames=10)
    assert find_translation_joint(m, override="Spine") == m.skeleton.index("Spine")
    with pytest.raises(StylecompError, match="'Pelvis'.*Hips, LHipJoint"):
        find_translation_joint(m, override="Pelvis")


def test_moving_root_whose_only_child_has_no_position_channels_keeps_the_translation():
    rot = ("Zrotation", "Yrotation", "Xrotation")
    sk = Skeleton(
        ["Root", "Pelvis", "LeftLeg", "RightLeg"],
        [-1, 0, 1, 1],
        [[0, 0, 0], [0, 0, 0], [5, -40, 0], [-5, -40, 0]],
        [("Xposition", "Yposition", "Zposition") + rot, rot, rot, rot],
    )
    values = np.zeros((10, sk.num_channels))
    values[:, 1] = 90.0
    values[:, 2] = np.linspace(0, 50, 10)  # walks along +Z
    assert find_translation_joint(Motion.from_channels(sk, values, 0.1)) == 0


# --------------------------------------------------------------------- up axis, path


def test_up_vector_and_unknown_axis():
    assert set(UP_AXES) == {"x", "y", "z"}
    np.testing.assert_array_equal(up_vector(), [0, 1, 0])
    np.testing.assert_array_equal(up_vector("z"), [0, 0, 1])
    with pytest.raises(StylecompError, match="up axis 'w'"):
        up_vector("w")


@pytest.mark.parametrize("kind", ["plain", "ground node"])
def test_ground_path_is_hips_position_on_the_ground(kind):
    m = synthetic(kind)
    hips = world_positions(m)[:, m.skeleton.index("Hips")]
    path = ground_path(m)
    np.testing.assert_array_equal(path[:, 1], 0.0)
    np.testing.assert_allclose(path[:, [0, 2]], hips[:, [0, 2]], atol=1e-12)
    np.testing.assert_array_equal(ground_path(m, up="z")[:, 2], 0.0)


def test_body_height_of_the_standing_rest_pose():
    sk = humanoid()
    stand = Motion(sk, 1 / 30, np.tile([0, 0, 0, 1.0], (1, sk.num_joints, 1)), sk.offsets[None].copy())
    # head End Site 12 + 10 + 18 + 20 + 12 above the hips; ankle End Site 6 + 42 + 40 + 8 below
    assert body_height(stand) == pytest.approx(168.0)
    assert body_height(stand, up="x") == pytest.approx(32.0)  # arms hang at +-16


@real_clips()
def test_body_height_of_real_clips(name):
    h = body_height(clip(name))
    if name.startswith("bandai"):
        assert 100 < h < 200  # centimetres; End Sites at zero offset, so up to the head joint
    else:
        assert 20 < h < 40  # CMU units of about 5.6 cm


# --------------------------------------------------------------------- heading


def test_side_pairs_by_name():
    names = humanoid().names
    pairs = {(names[a], names[b]) for a, b in side_pairs(humanoid())}
    assert {("LHipJoint", "RHipJoint"), ("LeftHip", "RightHip"), ("LeftShoulder", "RightShoulder")} <= pairs
    assert all("Spine" not in a for a, _ in pairs)


@pytest.mark.parametrize("kind", ["plain", "ground node"])
@pytest.mark.parametrize("turn", [0.0, 90.0, -250.0])
def test_heading_follows_the_turn_through_the_ends(kind, turn):
    # The pelvis swings +-8 degrees once per second about a heading turning steadily from
    # 0.3 rad; one second of smoothing leaves the trend, the end frames included.
    m = synthetic(kind, frames=120, turn_deg=turn)
    t = np.arange(120) / 30.0
    nominal = 0.3 + np.deg2rad(turn) * t / t[-1]
    smooth = heading(m)
    raw = heading(m, smooth_seconds=None)
    assert np.rad2deg(np.abs(smooth - nominal)).max() < 1.0
    assert np.rad2deg(np.abs(raw - nominal)).max() > 5.0
    assert np.abs(np.diff(smooth)).max() < 0.1  # continuous: no 2 pi jumps


@pytest.mark.parametrize("kind", ["plain", "ground node"])
def test_heading_of_a_clip_turned_half_a_turn(kind):
    m = synthetic(kind, frames=60, turn_deg=40)
    diff = heading(turned(m, 180.0)) - heading(m)
    np.testing.assert_allclose(np.abs(diff), np.pi, atol=1e-9)
    np.testing.assert_allclose(heading(turned(m, 30.0)) - heading(m), np.deg2rad(30.0), atol=1e-9)


def test_heading_smoothing_must_be_non_negative_and_empty_clips_have_none():
    m = walking(frames=20)
    with pytest.raises(StylecompError, match="non-negative"):
        heading(m, smooth_seconds=-1.0)
    np.testing.assert_array_equal(heading(m, smooth_seconds=0), heading(m, smooth_seconds=None))
    assert heading(m[:0]).shape == (0,)


@real_clips()
def test_real_clip_heading_turns_with_the_clip(name):
    m = clip(name)
    diff = heading(turned(m, 180.0)) - heading(m)
    assert np.allclose(np.abs(diff), np.pi, atol=1e-9)


def test_heading_with_another_up_axis():
    # The same clip with Z up: rotating the world by +90 degrees about X sends +Y to +Z and
    # the +Z facing to -Y, which is -90 degrees from Z-up's reference forward +X.
    m = walking(frames=60, turn_deg=30)
    to_z = Rotation.from_euler("x", 90, degrees=True)
    rot = m.rotations.copy()
    tr = m.translations.copy()
    rot[:, 0] = (to_z * Rotation.from_quat(rot[:, 0])).as_quat()
    tr[:, 0] = to_z.apply(tr[:, 0])
    z_up = m.with_arrays(rot, tr)
    np.testing.assert_allclose(heading(z_up, up="z"), heading(m) - np.pi / 2, atol=1e-9)


def test_walk_back_faces_like_walk_but_moves_the_other_way():
    walk, back = clip("bandai1_walk_normal_001.bvh"), clip("bandai1_walk-back_normal_001.bvh")
    for m, direction in ((walk, 0.0), (back, np.pi)):
        h = heading(m)
        path = ground_path(m)
        moved = path[-1] - path[0]
        travel = np.arctan2(moved[0], moved[2])
        assert np.abs(np.rad2deg(h)).max() < 15.0  # both face +Z
        assert abs(np.angle(np.exp(1j * (travel - h.mean() - direction)))) < np.deg2rad(15.0)


# --------------------------------------------------------------------- remove / restore


def check_removed(m: Motion, in_place: Motion, root: RootMotion) -> None:
    j = root.joint
    before, after = world_positions(m), world_positions(in_place)
    # the translation joint stands over the origin at its own height
    np.testing.assert_allclose(after[:, j, [0, 2]], 0.0, atol=1e-9)
    np.testing.assert_allclose(after[:, j, 1], before[:, j, 1], atol=1e-9)
    # the body is moved rigidly: distances from the translation joint are kept
    body = [i for i in range(m.skeleton.num_joints) if i not in ancestors(m.skeleton, j)]
    np.testing.assert_allclose(
        np.linalg.norm(after[:, body] - after[:, j : j + 1], axis=-1),
        np.linalg.norm(before[:, body] - before[:, j : j + 1], axis=-1),
        atol=1e-9,
    )
    # it is turned by minus the smoothed heading, so it faces +Z up to the pelvis's swing
    raw_before, raw_after = heading(m, smooth_seconds=None), heading(in_place, smooth_seconds=None)
    np.testing.assert_allclose(raw_after, raw_before - root.heading, atol=1e-9)
    assert abs(np.rad2deg(raw_after.mean())) < 2.0
    # joints above it are static
    for a in ancestors(m.skeleton, j):
        assert np.ptp(after[:, a], axis=0).max() == 0.0


def check_round_trip(m: Motion, in_place: Motion, root: RootMotion) -> None:
    back = restore_root_motion(in_place, root)
    assert same_rotations(back.rotations, m.rotations) < 1e-9
    assert np.abs(back.translations - m.translations).max() < 1e-9
    np.testing.assert_allclose(world_positions(back, True), world_positions(m, True), atol=1e-9)


@pytest.mark.parametrize("kind", ["plain", "ground node"])
def test_remove_and_restore_root_motion_synthetic(kind):
    m = synthetic(kind, frames=90, turn_deg=150)
    in_place, root = remove_root_motion(m)
    assert root.joint == m.skeleton.index("Hips") and root.up == "y"
    assert root.path.shape == (90, 3) and root.heading.shape == (90,)
    np.testing.assert_allclose(root.heading, heading(m))
    check_removed(m, in_place, root)
    check_round_trip(m, in_place, root)


@real_clips()
def test_remove_and_restore_root_motion_real(name):
    m = clip(name)
    in_place, root = remove_root_motion(m)
    check_removed(m, in_place, root)
    check_round_trip(m, in_place, root)


def test_moving_ground_node_becomes_static_and_comes_back():
    m = clip("bandai1_dash_normal_001.bvh")
    assert np.ptp(m.translations[:, 0, 2]) > 100.0  # joint_Root carries the dash forward
    in_place, root = remove_root_motion(m)
    np.testing.assert_array_equal(in_place.translations[:, 0], 0.0)
    np.testing.assert_array_equal(in_place.rotations[:, 0], np.tile([0, 0, 0, 1.0], (m.num_frames, 1)))
    np.testing.assert_array_equal(root.ancestor_translations[:, 0], m.translations[:, 0])
    check_round_trip(m, in_place, root)


def test_restore_gives_another_motion_the_base_path_and_heading():
    base = walking(frames=60, turn_deg=90, seed=1)
    other = walking(frames=60, turn_deg=-30, seed=2)
    _, base_root = remove_root_motion(base)
    other_in_place, _ = remove_root_motion(other)
    moved = restore_root_motion(other_in_place, base_root)
    np.testing.assert_allclose(ground_path(moved), base_root.path, atol=1e-9)
    # its smoothed heading is the base's, up to the other clip's leftover swing
    assert np.rad2deg(np.abs(heading(moved) - base_root.heading)).max() < 1.0


def test_remove_path_only_keeps_the_heading():
    m = walking(frames=60, turn_deg=90)
    in_place, root = remove_root_motion(m, heading=False)
    np.testing.assert_array_equal(root.heading, 0.0)
    np.testing.assert_allclose(heading(in_place), heading(m), atol=1e-9)
    check_round_trip(m, in_place, root)


def test_restore_checks_the_frame_count():
    m = walking(frames=30)
    in_place, root = remove_root_motion(m)
    with pytest.raises(StylecompError, match="30 frames onto a motion of 10"):
        restore_root_motion(in_place[:10], root)


def test_remove_with_z_up():
    m = walking(frames=40)
    in_place, root = remove_root_motion(m, up="z")
    np.testing.assert_array_equal(root.path[:, 2], 0.0)
    pos = forward_kinematics(in_place)[0][:, 0]
    np.testing.assert_allclose(pos[:, :2], 0.0, atol=1e-9)
    check_round_trip(m, in_place, root)
