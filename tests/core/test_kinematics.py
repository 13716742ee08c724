"""Forward kinematics: a chain checked by hand, every rotation order against explicit matrix
products, the real clips against an independent 4x4-matrix computation from their raw
channel values, and the channel round trip on the real clips."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from paths import MOCAP_DIR
from scipy.spatial.transform import Rotation

from stylecomp.core.kinematics import (
    end_site_positions,
    forward_kinematics,
    point_parents,
    rest_positions,
    world_positions,
)
from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton
from stylecomp.io.bvh import read_bvh

MOCAP = MOCAP_DIR
CLIPS = sorted(p.name for p in MOCAP.glob("*.bvh")) if MOCAP.is_dir() else []
ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
POS = ("Xposition", "Yposition", "Zposition")


@functools.cache
def clip(name: str):
    if not MOCAP.is_dir():
        pytest.skip("shared mocap folder absent")
    return read_bvh(MOCAP / name)


def real_clips():
    return pytest.mark.parametrize(
        "name", CLIPS or [pytest.param("none", marks=pytest.mark.skip("no clips"))]
    )


def elementary(axis: str, degrees: np.ndarray) -> np.ndarray:
    """Rotation matrices about one coordinate axis, (F, 3, 3), written out by hand."""
    a = np.deg2rad(degrees)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    rows = {
        "X": [[one, zero, zero], [zero, c, -s], [zero, s, c]],
        "Y": [[c, zero, s], [zero, one, zero], [-s, zero, c]],
        "Z": [[c, -s, zero], [s, c, zero], [zero, zero, one]],
    }[axis]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


# ------------------------------------------------------------------ hand-checked chain


def test_chain_positions_by_hand():
    # root at (1, 2, 3) turned 90 deg about Z (x -> y, y -> -x); its child 2 up, turned 90
    # deg about X (y -> z, z -> -y); the grandchild 3 along x; an End Site 1 along z.
    sk = Skeleton(
        ["root", "mid", "tip"],
        [-1, 0, 1],
        [[0, 0, 0], [0, 2, 0], [3, 0, 0]],
        [
            POS + ("Zrotation", "Xrotation", "Yrotation"),
            ("Zrotation", "Xrotation", "Yrotation"),
            ("Zrotation", "Xrotation", "Yrotation"),
        ],
        [2],
        [[0, 0, 1]],
    )
    values = np.array(
        [
            [1, 2, 3, 90, 0, 0, 0, 90, 0, 0, 0, 0],
            [1, 2, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0],
        ],
        dtype=float,
    )
    pos = world_positions(Motion.from_channels(sk, values, 1 / 30), end_sites=True)
    expected = np.array(
        [
            # mid = root + Rz(0,2,0) = (1,2,3) + (-2,0,0); tip = mid + Rz Rx (3,0,0) = mid + (0,3,0);
            # end = tip + Rz Rx (0,0,1) = tip + Rz (0,-1,0) = tip + (1,0,0)
            [[1, 2, 3], [-1, 2, 3], [-1, 5, 3], [0, 5, 3]],
            # no rotations: the rest pose at the root position
            [[1, 2, 3], [1, 4, 3], [4, 4, 3], [4, 4, 4]],
        ],
        dtype=float,
    )
    np.testing.assert_allclose(pos, expected, atol=1e-12)
    np.testing.assert_array_equal(point_parents(sk), [-1, 0, 1, 2])


def test_rest_positions_are_summed_offsets():
    sk = Skeleton(
        ["a", "b", "c", "d"], [-1, 0, 1, 0], [[1, 0, 0], [0, 2, 0], [0, 0, 3], [-1, 0, 0]], [()] * 4
    )
    np.testing.assert_allclose(rest_positions(sk), [[1, 0, 0], [1, 2, 0], [1, 2, 3], [0, 0, 0]])


# ------------------------------------------------------------------ rotation orders


@pytest.mark.parametrize("child_order", ORDERS)
@pytest.mark.parametrize("order", ORDERS)
def test_rotation_orders_match_explicit_matrix_products(order, child_order):
    rng = np.random.default_rng(6 * ORDERS.index(order) + ORDERS.index(child_order))
    angles = rng.uniform(-170, 170, size=(7, 2, 3))
    chans = lambda o: tuple(f"{a}rotation" for a in o)  # noqa: E731
    sk = Skeleton(
        ["a", "b", "c"],
        [-1, 0, 1],
        [[0, 0, 0], [1.5, -2, 0.5], [0.3, 1, -2]],
        [POS + chans(order), chans(child_order), ()],
    )
    values = np.concatenate([rng.normal(size=(7, 3)), angles[:, 0], angles[:, 1]], axis=1)
    pos, rot = forward_kinematics(Motion.from_channels(sk, values, 0.01))

    def local(o, ang):  # intrinsic: R = R_first @ R_second @ R_third, in channel order
        return elementary(o[0], ang[:, 0]) @ elementary(o[1], ang[:, 1]) @ elementary(o[2], ang[:, 2])

    ra, rb = local(order, angles[:, 0]), local(child_order, angles[:, 1])
    np.testing.assert_allclose(
        ra, Rotation.from_euler(order, angles[:, 0], degrees=True).as_matrix(), atol=1e-12
    )
    expected_b = values[:, :3] + ra @ sk.offsets[1]
    expected_c = expected_b + (ra @ rb) @ sk.offsets[2]
    np.testing.assert_allclose(pos[:, 1], expected_b, atol=1e-12)
    np.testing.assert_allclose(pos[:, 2], expected_c, atol=1e-12)
    np.testing.assert_allclose(Rotation.from_quat(rot[:, 1]).as_matrix(), ra @ rb, atol=1e-12)


def test_fewer_rotation_channels_use_their_own_axes():
    sk = Skeleton(["a", "b"], [-1, 0], [[0, 0, 0], [0, 1, 0]], [("Xrotation",), ()])
    pos = world_positions(Motion.from_channels(sk, np.array([[90.0]]), 0.1))
    np.testing.assert_allclose(pos[0, 1], [0, 0, 1], atol=1e-12)


def test_unnormalised_quaternions_are_normalised_like_scipy():
    sk = Skeleton(["a", "b"], [-1, 0], [[0, 0, 0], [0, 1, 0]], [(), ()])
    q = Rotation.from_euler("z", [[30], [60]], degrees=True).as_quat() * 3.0
    m = Motion(
        sk, 0.1, np.stack([q, np.tile([0, 0, 0, 2.0], (2, 1))], axis=1), np.tile(sk.offsets, (2, 1, 1))
    )
    pos, _ = forward_kinematics(m)
    np.testing.assert_allclose(
        pos[:, 1], Rotation.from_euler("z", [[30], [60]], degrees=True).apply([0, 1, 0]), atol=1e-12
    )


def test_empty_motion():
    sk = Skeleton(["a"], [-1], [[0, 0, 0]], [POS], [0], [[0, 1, 0]])
    m = Motion(sk, 0.1, np.zeros((0, 1, 4)), np.zeros((0, 1, 3)))
    pos, rot = forward_kinematics(m)
    assert pos.shape == (0, 1, 3) and rot.shape == (0, 1, 4)
    assert world_positions(m, end_sites=True).shape == (0, 2, 3)


# ------------------------------------------------------------------ real clips


def independent_fk(skeleton: Skeleton, values: np.ndarray) -> np.ndarray:
    """World positions of joints and End Sites (F, J + E, 3) from 4x4 homogeneous matrices.

    Built straight from the raw channel values, without quaternions or the Motion class:
    each joint's local matrix is a translation (the OFFSET, with any position channel
    replacing its axis) times the elementary rotations in channel order.
    """
    f = len(values)
    world = []
    for j, chans in enumerate(skeleton.channels):
        cols = values[:, skeleton.channel_slice(j)]
        m = np.tile(np.eye(4), (f, 1, 1))
        m[:, :3, 3] = skeleton.offsets[j]
        rot = np.tile(np.eye(3), (f, 1, 1))
        for k, c in enumerate(chans):
            if c in POS:
                m[:, POS.index(c), 3] = cols[:, k]
            else:
                rot = rot @ elementary(c[0], cols[:, k])
        m[:, :3, :3] = rot
        p = skeleton.parents[j]
        world.append(m if p < 0 else world[p] @ m)
    points = [w[:, :3, 3] for w in world]
    for p, off in zip(skeleton.end_parents, skeleton.end_offsets):
        points.append((world[p] @ np.append(off, 1.0))[:, :3])
    return np.stack(points, axis=1)


@real_clips()
def test_real_clip_fk_matches_independent_matrices(name):
    bvh = clip(name)
    ours = world_positions(bvh.to_motion(), end_sites=True)
    theirs = independent_fk(bvh.skeleton, bvh.values)
    scale = np.ptp(theirs[0], axis=0).max()
    assert np.abs(ours - theirs).max() <= 1e-9 * scale


@real_clips()
def test_real_clip_end_sites_hang_from_their_joints(name):
    m = clip(name).to_motion()[:50]
    pos, rot = forward_kinematics(m)
    ends = end_site_positions(m, pos, rot)
    sk = m.skeleton
    lengths = np.linalg.norm(ends - pos[:, sk.end_parents], axis=-1)
    np.testing.assert_allclose(
        lengths, np.broadcast_to(np.linalg.norm(sk.end_offsets, axis=1), lengths.shape), atol=1e-9
    )


@real_clips()
def test_real_clip_channels_round_trip_with_reference(name):
    bvh = clip(name)
    again = bvh.to_motion().to_channels(reference=bvh.values)
    assert np.abs(again - bvh.values).max() <= 1e-6  # degrees and file units


@real_clips()
def test_real_clip_channels_round_trip_without_reference(name):
    bvh = clip(name)
    motion = bvh.to_motion()
    again = motion.to_channels()
    rot = np.array([c.endswith("rotation") for chans in bvh.skeleton.channels for c in chans])
    # Whole turns are gone (the file itself wraps at +-180 degrees, e.g. Bandai's
    # UpperLeg_R by 359 degrees in one frame); passages through gimbal lock may still turn
    # by up to half a turn in one frame, as they do in the files.
    assert np.abs(np.diff(again[:, rot], axis=0)).max(initial=0.0) < 200.0
    rebuilt = Motion.from_channels(bvh.skeleton, again, bvh.frame_time)
    original = world_positions(motion, end_sites=True)
    scale = np.ptp(original[0], axis=0).max()
    assert np.abs(world_positions(rebuilt, end_sites=True) - original).max() <= 1e-9 * scale


# ------------------------------------------------------------------ quaternion helpers


def test_quaternion_helpers_agree_with_scipy():
    from stylecomp.core.quat import qbetween, qconj, qmul, qrot

    a, b = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    v = np.random.default_rng(3).normal(size=(50, 3))
    np.testing.assert_allclose(
        np.abs(np.sum(qmul(a.as_quat(), b.as_quat()) * (a * b).as_quat(), -1)), 1, atol=1e-12
    )
    np.testing.assert_allclose(qrot(a.as_quat(), v), a.apply(v), atol=1e-12)
    np.testing.assert_allclose(qrot(qconj(a.as_quat()), a.apply(v)), v, atol=1e-12)
    # the minimal rotation between two directions maps one onto the other, about their normal
    w = np.random.default_rng(4).normal(size=(50, 3))
    q = qbetween(v, w)
    unit = lambda x: x / np.linalg.norm(x, axis=-1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(unit(qrot(q, v)), unit(w), atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(q[:, :3] * v, -1)), 0, atol=1e-12)
    # opposite directions: half a turn; a zero vector: no turn
    q = qbetween(np.array([[0.0, 2, 0], [0, 0, 0]]), np.array([[0.0, -1, 0], [1, 0, 0]]))
    np.testing.assert_allclose(qrot(q[0], np.array([0.0, 1, 0])), [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(q[1], [0, 0, 0, 1])
