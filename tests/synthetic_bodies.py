"""Small synthetic skeletons and motions for the kinematics tests, built in code.

``humanoid()`` is a CMU-like body (Y-up, facing +Z, left on +X, zero-length hip joints);
``walking()`` animates it along a known ground path and heading; ``ground_node_version()``
rebuilds a motion in the Bandai-Namco layout (a static ground ROOT above a 6-channel Hips
whose own frame is turned, so its rest pose is not upright) with the same world positions.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton

POS = ("Xposition", "Yposition", "Zposition")
ZYX = ("Zrotation", "Yrotation", "Xrotation")
ZXY = ("Zrotation", "Xrotation", "Yrotation")

# name, parent, offset (cm), rotation order
_BODY = [
    ("Hips", None, (0, 0, 0), ZYX),
    ("LHipJoint", "Hips", (0, 0, 0), ZYX),
    ("LeftHip", "LHipJoint", (9, -6, 1), ZYX),
    ("LeftKnee", "LeftHip", (0, -42, 0), ZYX),
    ("LeftAnkle", "LeftKnee", (0, -40, 0), ZYX),
    ("RHipJoint", "Hips", (0, 0, 0), ZYX),
    ("RightHip", "RHipJoint", (-9, -6, 1), ZYX),
    ("RightKnee", "RightHip", (0, -42, 0), ZYX),
    ("RightAnkle", "RightKnee", (0, -40, 0), ZYX),
    ("Spine", "Hips", (0, 12, -1), ZYX),
    ("Chest", "Spine", (0, 20, 0), ZYX),
    ("Neck", "Chest", (0, 18, 0), ZYX),
    ("Head", "Neck", (0, 10, 1), ZYX),
    ("LeftShoulder", "Chest", (16, 14, 0), ZXY),
    ("LeftElbow", "LeftShoulder", (0, -28, 0), ZXY),
    ("LeftWrist", "LeftElbow", (0, -25, 0), ZXY),
    ("RightShoulder", "Chest", (-16, 14, 0), ZXY),
    ("RightElbow", "RightShoulder", (0, -28, 0), ZXY),
    ("RightWrist", "RightElbow", (0, -25, 0), ZXY),
]
_ENDS = [
    ("LeftAnkle", (0, -8, 14)),
    ("RightAnkle", (0, -8, 14)),
    ("Head", (0, 12, 0)),
    ("LeftWrist", (0, -9, 0)),
    ("RightWrist", (0, -9, 0)),
]


def humanoid() -> Skeleton:
    """A 19-joint body, hips about 88 cm high, root with 6 channels, the rest 3."""
    names = [b[0] for b in _BODY]
    parents = [-1 if b[1] is None else names.index(b[1]) for b in _BODY]
    channels = [POS + b[3] if b[1] is None else b[3] for b in _BODY]
    offsets = [b[2] for b in _BODY]
    return Skeleton(
        names,
        parents,
        offsets,
        channels,
        [names.index(e[0]) for e in _ENDS],
        [e[1] for e in _ENDS],
    )


def walking(frames: int = 90, fps: float = 30.0, turn_deg: float = 0.0, seed: int = 0) -> Motion:
    """A walk-like clip on :func:`humanoid`: forward along the heading, pelvis yaw swinging
    +-8 degrees at the gait frequency (1 Hz) about a heading that turns ``turn_deg`` in total,
    legs and arms swinging, and a small random wobble on every joint."""
    sk = humanoid()
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / fps
    phase = 2 * np.pi * t  # one gait cycle per second
    heading = np.deg2rad(turn_deg) * t / max(t[-1], 1e-9) + 0.3
    euler = np.zeros((frames, sk.num_joints, 3))  # degrees, each joint's own order
    euler[:, 0] = np.stack(
        [3 * np.sin(2 * phase), np.rad2deg(heading) + 8 * np.sin(phase), 4 * np.cos(phase)], -1
    )
    for name, sign in (("LeftHip", 1), ("RightHip", -1)):
        euler[:, sk.index(name), 2] = 25 * sign * np.sin(phase)
        euler[:, sk.index(name.replace("Hip", "Knee")), 2] = 30 + 25 * sign * np.sin(phase + 1)
    for name, sign in (("LeftShoulder", -1), ("RightShoulder", 1)):
        euler[:, sk.index(name), 1] = 20 * sign * np.sin(phase)
        euler[:, sk.index(name), 0] = 10 * sign
        euler[:, sk.index(name.replace("Shoulder", "Elbow")), 1] = -20 - 10 * np.sin(phase)
    euler += rng.normal(scale=2.0, size=euler.shape)
    rotations = np.stack(
        [
            Rotation.from_euler(sk.rotation_order(j), euler[:, j], degrees=True).as_quat()
            for j in range(sk.num_joints)
        ],
        axis=1,
    )
    speed = 120.0  # cm/s along the heading
    step = speed / fps * np.stack([np.sin(heading), np.zeros(frames), np.cos(heading)], -1)
    path = np.cumsum(step, axis=0) - step[0] + np.array([30.0, 0.0, -50.0])
    translations = np.broadcast_to(sk.offsets, (frames, sk.num_joints, 3)).copy()
    translations[:, 0] = path + np.array([0.0, 88.0, 0.0])
    translations[:, 0, 1] += 2 * np.cos(2 * phase)
    return Motion(sk, 1.0 / fps, rotations, translations)


#: The turn of Hips' own frame in :func:`ground_node_version`: its rest pose lies on its side.
FRAME_TURN = Rotation.from_euler("ZX", [90, 20], degrees=True)


def ground_node_version(motion: Motion) -> Motion:
    """The same world motion in the Bandai-Namco layout.

    A static ROOT ``joint_Root`` at the origin above ``Hips``; every joint has 6 channels;
    Hips' own frame is turned by :data:`FRAME_TURN`, so its children's offsets (and its rest
    pose) are turned the other way and its local rotation carries the turn back.
    """
    sk = motion.skeleton
    c = FRAME_TURN
    names = ["joint_Root"] + sk.names
    parents = [-1] + [p + 1 for p in sk.parents]
    offsets = np.concatenate([[[0.0, 0.0, 0.0]], sk.offsets])
    offsets[1] = (0.0, 90.0, -3.0)
    for child in sk.children(0):
        offsets[child + 1] = c.inv().apply(sk.offsets[child])
    channels = [POS + ZXY] * (sk.num_joints + 1)
    ends = np.array([c.inv().apply(o) if p == 0 else o for p, o in zip(sk.end_parents, sk.end_offsets)])
    skeleton = Skeleton(names, parents, offsets, channels, sk.end_parents + 1, ends.reshape(-1, 3))
    f = motion.num_frames
    rotations = np.concatenate([np.tile([0.0, 0, 0, 1], (f, 1, 1)), motion.rotations], axis=1)
    rotations[:, 1] = (Rotation.from_quat(motion.rotations[:, 0]) * c).as_quat()
    translations = np.concatenate([np.zeros((f, 1, 3)), motion.translations], axis=1)
    for child in sk.children(0):
        translations[:, child + 1] = offsets[child + 1]
        rotations[:, child + 1] = (c.inv() * Rotation.from_quat(motion.rotations[:, child])).as_quat()
    return Motion(skeleton, motion.frame_time, rotations, translations)


def turned(motion: Motion, degrees: float, up: str = "y") -> Motion:
    """The whole clip turned about the world up axis through the origin, by moving the
    BVH root (joint 0): its local rotation and translation are world transforms."""
    axis = np.eye(3)["xyz".index(up)]
    turn = Rotation.from_rotvec(np.deg2rad(degrees) * axis)
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    rotations[:, 0] = (turn * Rotation.from_quat(rotations[:, 0])).as_quat()
    translations[:, 0] = turn.apply(translations[:, 0])
    return motion.with_arrays(rotations, translations)
