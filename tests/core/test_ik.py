"""Positions to rotations: exact on a clip's own positions and on any pose its bones can
reach, bone lengths exact on positions they cannot, the reference's twist kept."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from paths import MOCAP_DIR
from scipy.spatial.transform import Rotation
from synthetic_bodies import ground_node_version, walking

from stylecomp.core.errors import StylecompError
from stylecomp.core.ik import positions_to_rotations
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.trajectory import ancestors, body_height, find_translation_joint
from stylecomp.io.bvh import load_motion

MOCAP = MOCAP_DIR
CLIPS = sorted(p.name for p in MOCAP.glob("*.bvh")) if MOCAP.is_dir() else []


@functools.cache
def clip(name: str) -> Motion:
    if not MOCAP.is_dir():
        pytest.skip("shared mocap folder absent")
    m = load_motion(MOCAP / name)
    return m[:: max(1, m.num_frames // 250)]  # the long CMU clips thinned to ~250 frames


def real_clips():
    return pytest.mark.parametrize(
        "name", CLIPS or [pytest.param("none", marks=pytest.mark.skip("no clips"))]
    )


def fixed_joints(m: Motion) -> list[int]:
    """The translation joint and the joints above it: placed, not rotated, by the solver."""
    j = find_translation_joint(m)
    return ancestors(m.skeleton, j) + [j]


def perturbed(m: Motion, degrees: float, seed: int = 0) -> Motion:
    """Every joint below the translation joint turned by a random rotation of about
    ``degrees``: a pose the same bones can reach."""
    rng = np.random.default_rng(seed)
    f, j = m.num_frames, m.skeleton.num_joints
    turn = Rotation.from_rotvec(np.deg2rad(degrees) * rng.normal(size=(f * j, 3)) / np.sqrt(3))
    rot = (Rotation.from_quat(m.rotations.reshape(-1, 4)) * turn).as_quat().reshape(f, j, 4)
    keep = fixed_joints(m)
    rot[:, keep] = m.rotations[:, keep]
    return m.with_arrays(rotations=rot)


def twist_about(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angle (radians, (F,)) of the twist part of rotations ``q`` (F, 4) about ``axis``."""
    axis = axis / np.linalg.norm(axis)
    along = q[:, :3] @ axis
    return 2 * np.arctan2(np.abs(along), np.abs(q[:, 3]))


def position_error(m: Motion, targets: np.ndarray, end_sites: bool = False) -> float:
    return float(np.abs(world_positions(m, end_sites) - targets).max()) / body_height(m)


# ------------------------------------------------------------------------- real clips


@real_clips()
def test_own_positions_give_back_the_clip(name):
    m = clip(name)
    solved = positions_to_rotations(world_positions(m), m)
    assert position_error(solved, world_positions(m)) < 1e-6
    # and, positions being consistent, the rotations are the clip's own
    assert np.abs(np.abs(np.sum(solved.rotations * m.rotations, axis=-1)) - 1).max() < 1e-9


@real_clips()
def test_reachable_poses_are_reproduced(name):
    # Perturbed rotations keep the bone lengths, so the targets are reachable exactly,
    # through CMU's zero-length bones (LHipJoint, lowerback, lhand, LThumb) too.
    m = clip(name)
    moved = perturbed(m, 12.0)
    targets = world_positions(moved, end_sites=True)
    j = m.skeleton.num_joints
    solved = positions_to_rotations(targets[:, :j], m)
    assert position_error(solved, targets[:, :j]) < 1e-6
    with_ends = positions_to_rotations(targets[:, :j], m, end_sites=targets[:, j:])
    assert position_error(with_ends, targets, end_sites=True) < 1e-6


@real_clips()
def test_twist_of_the_reference_is_kept(name):
    # A joint with one bone (no End Site, no zero-length bone after it) only swings: the
    # change from the reference's local rotation has no twist about the bone.
    m = clip(name)
    sk = m.skeleton
    solved = positions_to_rotations(world_positions(perturbed(m, 12.0, seed=3)), m)
    checked = 0
    for joint in range(sk.num_joints):
        kids = sk.children(joint)
        if joint in fixed_joints(m) or len(kids) != 1 or joint in sk.end_parents:
            continue
        bone = m.translations[0, kids[0]]
        if np.linalg.norm(bone) < 1e-6:
            continue
        change = (
            Rotation.from_quat(m.rotations[:, joint]).inv() * Rotation.from_quat(solved.rotations[:, joint])
        ).as_quat()
        assert np.rad2deg(twist_about(change, bone)).max() < 1e-6, sk.names[joint]
        checked += 1
    assert checked >= 6


@real_clips()
def test_unreachable_targets_keep_bone_lengths(name):
    m = clip(name)
    rng = np.random.default_rng(5)
    targets = world_positions(perturbed(m, 8.0))
    noisy = targets + rng.normal(scale=0.01 * body_height(m), size=targets.shape)
    solved = positions_to_rotations(noisy, m)
    pos = world_positions(solved)
    sk = m.skeleton
    # every bone below the translation joint (which itself follows the targets)
    child = np.array([i for i in range(sk.num_joints) if sk.parents[i] >= 0 and i not in fixed_joints(m)])
    lengths = np.linalg.norm(pos[:, child] - pos[:, sk.parents[child]], axis=-1)
    np.testing.assert_allclose(lengths, np.linalg.norm(m.translations[:, child], axis=-1), atol=1e-9)
    # and the pose is close to the targets: the noise was 1% of the body's height
    assert np.median(np.linalg.norm(pos - noisy, axis=-1)) < 0.03 * body_height(m)


# ------------------------------------------------------------------------- synthetic


@pytest.mark.parametrize("layout", ["plain", "ground node"])
def test_synthetic_reachable_pose_and_translation(layout):
    m = walking(frames=60, turn_deg=60)
    m = ground_node_version(m) if layout == "ground node" else m
    moved = perturbed(m, 25.0, seed=1)
    # the target path differs too: the translation joint follows it
    hips = m.skeleton.index("Hips")
    trans = moved.translations.copy()
    trans[:, hips] += np.array([10.0, -5.0, 3.0])
    moved = moved.with_arrays(translations=trans)
    targets = world_positions(moved, end_sites=True)
    j = m.skeleton.num_joints
    solved = positions_to_rotations(targets[:, :j], m, end_sites=targets[:, j:])
    assert position_error(solved, targets, end_sites=True) < 1e-9
    np.testing.assert_allclose(solved.translations[:, hips], trans[:, hips], atol=1e-9)
    # every other joint keeps the reference's local translation
    others = [i for i in range(j) if i != hips]
    np.testing.assert_array_equal(solved.translations[:, others], m.translations[:, others])


def test_twist_comes_from_the_reference():
    # Two references differing only by a 40-degree twist of the left forearm about its own
    # bone have the same joint positions; each solve keeps its own reference's twist.
    a = walking(frames=30)
    elbow = a.skeleton.index("LeftElbow")
    rot = a.rotations.copy()
    rot[:, elbow] = (Rotation.from_quat(rot[:, elbow]) * Rotation.from_euler("y", 40, degrees=True)).as_quat()
    b = a.with_arrays(rotations=rot)
    targets = world_positions(a)
    np.testing.assert_allclose(world_positions(b), targets, atol=1e-9)
    for ref in (a, b):
        solved = positions_to_rotations(targets, ref)
        dots = np.abs(np.sum(solved.rotations[:, elbow] * ref.rotations[:, elbow], axis=-1))
        np.testing.assert_allclose(dots, 1.0, atol=1e-12)


def test_leaf_joints_keep_the_reference_rotation_without_end_site_targets():
    m = walking(frames=20)
    moved = perturbed(m, 30.0)
    solved = positions_to_rotations(world_positions(moved), m)
    for name in ("LeftAnkle", "Head", "RightWrist"):
        j = m.skeleton.index(name)
        np.testing.assert_allclose(
            np.abs(np.sum(solved.rotations[:, j] * m.rotations[:, j], -1)), 1.0, atol=1e-12
        )


def test_one_frame_reference_serves_every_frame():
    m = walking(frames=40)
    solved = positions_to_rotations(world_positions(m), m[:1])
    assert solved.num_frames == 40
    assert position_error(solved, world_positions(m)) < 1e-9


def test_quaternions_are_continuous_and_in_the_reference_hemisphere():
    m = walking(frames=60)
    flipped = m.with_arrays(rotations=-m.rotations)
    solved = positions_to_rotations(world_positions(perturbed(m, 10.0)), flipped)
    assert np.all(np.sum(solved.rotations[1:] * solved.rotations[:-1], axis=-1) >= 0)
    assert np.all(np.sum(solved.rotations * flipped.rotations, axis=-1) > 0)


def test_bad_targets_are_refused():
    m = walking(frames=10)
    pos = world_positions(m)
    with pytest.raises(StylecompError, match=r"shape \(10, 18, 3\)"):
        positions_to_rotations(pos[:, 1:], m)
    with pytest.raises(StylecompError, match="reference has 10 frames, the targets 5"):
        positions_to_rotations(pos[:5], m)
    pos[3, 4, 1] = np.nan
    with pytest.raises(StylecompError, match="NaN"):
        positions_to_rotations(pos, m)
    with pytest.raises(StylecompError, match="End Site targets"):
        positions_to_rotations(world_positions(m), m, end_sites=np.zeros((10, 2, 3)))
