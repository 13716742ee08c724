"""The level-wise solve gives the joint-by-joint solve's rotations, to rounding.

:func:`stylecomp.core.ik.positions_to_rotations` solves every joint at one depth of the
hierarchy at once. The reference here is the solve as the module defines it, one joint at a
time, parents first, each joint's directions gathered and turned on their own (the code the
level-wise solve replaced). Both must agree on real rigs (zero-length bones, End Sites at the
joint, six channels per joint), with every kind of joint a guide makes: turned all of the way,
part of the way, branching and blended, taking the prior.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from paths import MOCAP_DIR, SAMPLE_DIR
from scipy.spatial.transform import Rotation

from stylecomp.core import ik
from stylecomp.core.ik import JointGuide, positions_to_rotations
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion, unroll_quaternions
from stylecomp.core.quat import qbetween, qconj, qmul, qrot
from stylecomp.core.skeleton import Skeleton
from stylecomp.core.trajectory import body_height
from stylecomp.io.bvh import load_motion

CLIPS = [SAMPLE_DIR / "walk.bvh", MOCAP_DIR / "bandai1_walk_proud_001.bvh", MOCAP_DIR / "cmu_131_01.bvh"]


@functools.cache
def clip(path) -> Motion:
    if not path.is_file():
        pytest.skip(f"{path.name} absent")
    m = load_motion(path)
    return m[:: max(1, m.num_frames // 120)]


def joint_by_joint(targets, reference, end_sites=None, free=None, aim="bones", guide=None):
    """Rotations and translations (F, J, 4), (F, J, 3) solved one joint at a time."""
    sk, frames, n = reference.skeleton, len(targets), reference.skeleton.num_joints

    def joint_major(a):  # (F or 1, J, k) -> a new (J, F, k)
        return np.array(np.broadcast_to(a, (frames,) + a.shape[1:]).transpose(1, 0, 2))

    ref_rot = joint_major(reference.rotations)
    ref_rot /= np.linalg.norm(ref_rot, axis=-1, keepdims=True)
    trans = joint_major(reference.translations)
    goal = {"joint": joint_major(targets)}
    if end_sites is not None:
        goal["end"] = joint_major(end_sites)
    pinned = ik._pinned_joints(reference, None)
    size = ik._ZERO_LENGTH * ik._scale(sk)
    zero = np.einsum("jfc,jfc->jf", trans, trans).max(axis=1) <= size * size
    aimed = pinned if free is None else pinned | free[:n]
    plan = ik._plan(sk, zero, aimed, end_sites is not None, None if free is None else free[n:])
    shaping = None if guide is None else ik._shaping(sk, plan, guide, trans, frames)

    def directions(j, items, start, origin, inv_parent):
        """The joint's bones as ``start`` turns them, and where they should point (F, K, 3),
        in the parent's frame."""
        bones, wanted = np.empty((frames, len(items), 3)), np.empty((frames, len(items), 3))
        for k, (chain, kind, idx) in enumerate(items):
            v = trans[idx] if kind == "joint" else np.broadcast_to(sk.end_offsets[idx], (frames, 3))
            for c in reversed(chain):
                v = qrot(ref_rot[c], v)
            bones[:, k] = qrot(start, v)
            wanted[:, k] = goal[kind][idx] - origin
        return bones, wanted if inv_parent is None else qrot(inv_parent[:, None], wanted)

    local = ref_rot.copy()
    world_rot, world_pos = np.empty_like(ref_rot), np.empty_like(trans)
    for j, p in enumerate(sk.parents):
        inv_parent = qconj(world_rot[p]) if p >= 0 else None
        if pinned[j]:
            to = goal["joint"][j] - world_pos[p] if p >= 0 else goal["joint"][j]
            trans[j] = to if inv_parent is None else qrot(inv_parent, to)
        world_pos[j] = world_pos[p] + qrot(world_rot[p], trans[j]) if p >= 0 else trans[j]
        if plan[j]:
            origin = goal["joint"][j] if aim == "bones" else world_pos[j]
            w = 1.0 if shaping is None else shaping.weight[j]
            if w < ik._FULL_TRUST and (len(plan[j]) == 1 or w < ik._SWING_ONLY):
                # Part of the way: the prior's longest bone swung a fraction w to its target.
                item = plan[j][shaping.longest[j]]
                current, wanted = directions(j, [item], shaping.prior[j], origin, inv_parent)
                mixed = (1.0 - w) * unit(current[:, 0]) + w * unit(wanted[:, 0])
                local[j] = qmul(qbetween(current[:, 0], mixed), shaping.prior[j])
            else:
                current, wanted = directions(j, plan[j], ref_rot[j], origin, inv_parent)
                hard = np.array([not chain for chain, _, _ in plan[j]])
                turn = ik._align((current[:, hard], wanted[:, hard]), (current[:, ~hard], wanted[:, ~hard]))
                local[j] = qmul(turn, ref_rot[j])
                if w < ik._FULL_TRUST:
                    local[j] = ik._blend(shaping.prior[j], local[j], w)
        elif shaping is not None and shaping.unaimed[j]:
            local[j] = shaping.prior[j]
        world_rot[j] = qmul(world_rot[p], local[j]) if p >= 0 else local[j]
    # In the reference's hemisphere, then sign-continuous over frames.
    local[np.sum(local * ref_rot, axis=-1) < 0] *= -1.0
    return unroll_quaternions(local, axis=1).transpose(1, 0, 2), trans.transpose(1, 0, 2)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def noisy_points(m: Motion, scale: float, seed: int = 0) -> np.ndarray:
    """The clip's points (joints, then End Sites) moved by noise of about ``scale`` of its height."""
    rng = np.random.default_rng(seed)
    points = world_positions(m, end_sites=True)
    return points + scale * body_height(m) * rng.normal(size=points.shape)


def guide_of(m: Motion) -> JointGuide:
    """A guide with every kind of trust: none, little, some, and the prior alone."""
    n = m.skeleton.num_joints
    prior = Rotation.from_quat(np.roll(m.rotations, 5, axis=0).reshape(-1, 4)).as_quat()
    trust = np.tile([0.0, 0.01, 0.04, 0.2, np.inf], n)[:n] * body_height(m)
    return JointGuide(
        prior=np.ascontiguousarray(prior.reshape(m.rotations.shape).transpose(1, 0, 2)), trust_length=trust
    )


def assert_same(solved: Motion, rotations: np.ndarray, translations: np.ndarray, m: Motion) -> None:
    assert np.abs(solved.rotations - rotations).max() < 1e-9
    assert np.abs(solved.translations - translations).max() < 1e-9 * body_height(m)


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
@pytest.mark.parametrize("aim", ["bones", "points"])
@pytest.mark.parametrize("guided", [False, True], ids=["plain", "guided"])
def test_levels_match_the_joint_by_joint_solve(path, aim, guided):
    m = clip(path)
    n = m.skeleton.num_joints
    points = noisy_points(m, 0.01)
    guide = guide_of(m) if guided else None
    solved = positions_to_rotations(points[:, :n], m, end_sites=points[:, n:], aim=aim, guide=guide)
    assert_same(solved, *joint_by_joint(points[:, :n], m, points[:, n:], aim=aim, guide=guide), m)


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_levels_match_without_end_sites_and_with_free_points(path):
    m = clip(path)
    n = m.skeleton.num_joints
    points = noisy_points(m, 0.02, seed=1)
    one_frame = m[:1]  # a one-frame reference serves every frame
    solved = positions_to_rotations(points[:, :n], one_frame, guide=guide_of(m))
    assert_same(solved, *joint_by_joint(points[:, :n], one_frame, guide=guide_of(m)), m)
    # The last joint's subtree and the last End Site have no targets (as retargeting marks them).
    free = np.zeros(n + len(m.skeleton.end_parents), dtype=bool)
    free[n - 1] = free[-1] = True
    solved = positions_to_rotations(points[:, :n], m, end_sites=points[:, n:], free=free)
    assert_same(solved, *joint_by_joint(points[:, :n], m, points[:, n:], free=free), m)


def test_levels_match_across_blocks_of_frames(monkeypatch):
    """Frames are solved a block at a time: a clip longer than a block matches too."""
    m = clip(CLIPS[0])
    n = m.skeleton.num_joints
    monkeypatch.setattr(ik, "_BLOCK", 32)
    points = noisy_points(m, 0.01, seed=2)
    solved = positions_to_rotations(points[:, :n], m, end_sites=points[:, n:], guide=guide_of(m))
    assert_same(solved, *joint_by_joint(points[:, :n], m, points[:, n:], guide=guide_of(m)), m)


def test_a_reference_edited_in_place_is_solved_afresh():
    """The solve remembers what it reads from a reference motion; a reference whose arrays
    were changed in place since must be read again, not served from memory."""
    m = clip(CLIPS[0])
    n = m.skeleton.num_joints
    reference = Motion(m.skeleton, m.frame_time, m.rotations.copy(), m.translations.copy())
    points = noisy_points(m, 0.01, seed=3)
    first = positions_to_rotations(points[:, :n], reference, end_sites=points[:, n:])
    # A joint with one bone keeps the reference's twist about it: twist an arm's reference.
    sk = m.skeleton
    j = next(i for i in range(n) if len(sk.children(i)) == 1 and "Arm" in sk.names[i])
    twist = Rotation.from_rotvec(
        0.4 * sk.offsets[sk.children(j)[0]] / np.linalg.norm(sk.offsets[sk.children(j)[0]])
    )
    reference.rotations[:, j] = (Rotation.from_quat(reference.rotations[:, j]) * twist).as_quat()
    again = positions_to_rotations(points[:, :n], reference, end_sites=points[:, n:])
    assert np.abs(again.rotations[:, j] - first.rotations[:, j]).max() > 0.1
    fresh = Motion(m.skeleton, m.frame_time, reference.rotations.copy(), reference.translations.copy())
    assert_same(again, *joint_by_joint(points[:, :n], fresh, points[:, n:]), m)


def test_the_level_loops_turn_matches_qbetween_on_opposite_and_zero_directions():
    """The component-major swing hands qbetween's special cases to qbetween itself."""
    rng = np.random.default_rng(4)
    a = rng.normal(size=(3, 2, 50))
    b = rng.normal(size=(3, 2, 50))
    b[:, 0, :10] = -2.0 * a[:, 0, :10]  # opposite
    b[:, 1, :5] = 0.0  # no direction
    start = Rotation.random(100, random_state=5).as_quat().reshape(2, 50, 4)
    expected = qmul(qbetween(a.transpose(1, 2, 0), b.transpose(1, 2, 0)), start)
    got = ik._turned(a, b, np.ascontiguousarray(start.transpose(2, 0, 1))).transpose(1, 2, 0)
    assert np.abs(got - expected).max() < 1e-12


def test_levels_match_where_a_branching_joints_bones_are_collinear():
    """A chest whose two bones lie on one line (a T-pose's shoulders) fits no twist about
    it: both solves swing the line there, the level-wise one in the parent's frame after
    fitting every branching joint at once."""
    zyx = ("Zrotation", "Yrotation", "Xrotation")
    pos = ("Xposition", "Yposition", "Zposition")
    names = ["Hips", "Chest", "LeftArm", "LeftHand", "RightArm", "RightHand", "LeftLeg", "RightLeg"]
    parents = [-1, 0, 1, 2, 1, 4, 0, 0]
    offsets = [
        (0, 90, 0),
        (0, 40, 0),
        (20, 0, 0),
        (25, 0, 0),
        (-20, 0, 0),
        (-25, 0, 0),
        (10, -45, 0),
        (-10, -45, 0),
    ]
    sk = Skeleton(
        names,
        np.array(parents),
        np.array(offsets, dtype=float),
        [pos + zyx] + [zyx] * 7,
        np.array([3, 5, 6, 7]),
        np.array([(8, 0, 0), (-8, 0, 0), (0, -40, 0), (0, -40, 0)], dtype=float),
    )
    frames = 40
    rng = np.random.default_rng(6)
    rotations = Rotation.from_rotvec(0.3 * rng.normal(size=(frames * 8, 3))).as_quat().reshape(frames, 8, 4)
    translations = np.broadcast_to(sk.offsets, (frames, 8, 3)).copy()
    m = Motion(sk, 1 / 30, rotations, translations)
    points = noisy_points(m, 0.01, seed=7)
    solved = positions_to_rotations(points[:, :8], m, end_sites=points[:, 8:])
    assert_same(solved, *joint_by_joint(points[:, :8], m, points[:, 8:]), m)
