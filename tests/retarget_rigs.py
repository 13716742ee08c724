"""Rigs for the retargeting tests, built in code: one body, many skeletons.

``rig()`` is a Mixamo-like body (Y-up, facing +Z, left on +X, T-pose rest, toes, collar
bones, three spine joints); ``walk()`` animates it. The other functions rebuild a clip on a
changed copy of its skeleton *with the same world positions*: renamed joints, a name prefix,
other rest poses and bone axes (each joint's frame turned, which is how an A-pose rest or a
rig with bones along X differ from a T-pose rig with bones along Y), other rotation orders,
Z up, an extra spine joint. ``other_actor()`` makes a clip another actor's take on the same
joints: its bones scaled.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from stylecomp.core.motion import Motion
from stylecomp.core.quat import qconj, qmul, qrot
from stylecomp.core.skeleton import Skeleton

POS = ("Xposition", "Yposition", "Zposition")
ZXY = ("Zrotation", "Xrotation", "Yrotation")

# name, parent, offset (cm)
_BODY = [
    ("Hips", None, (0, 95, 0)),
    ("Spine", "Hips", (0, 10, -1)),
    ("Spine1", "Spine", (0, 12, 0)),
    ("Spine2", "Spine1", (0, 12, 0)),
    ("Neck", "Spine2", (0, 15, 1)),
    ("Head", "Neck", (0, 9, 1)),
    ("LeftShoulder", "Spine2", (4, 11, 0)),
    ("LeftArm", "LeftShoulder", (12, 0, 0)),
    ("LeftForeArm", "LeftArm", (28, 0, 0)),
    ("LeftHand", "LeftForeArm", (25, 0, 0)),
    ("RightShoulder", "Spine2", (-4, 11, 0)),
    ("RightArm", "RightShoulder", (-12, 0, 0)),
    ("RightForeArm", "RightArm", (-28, 0, 0)),
    ("RightHand", "RightForeArm", (-25, 0, 0)),
    ("LeftUpLeg", "Hips", (9, -6, 0)),
    ("LeftLeg", "LeftUpLeg", (0, -42, 0)),
    ("LeftFoot", "LeftLeg", (0, -40, 0)),
    ("LeftToeBase", "LeftFoot", (0, -7, 12)),
    ("RightUpLeg", "Hips", (-9, -6, 0)),
    ("RightLeg", "RightUpLeg", (0, -42, 0)),
    ("RightFoot", "RightLeg", (0, -40, 0)),
    ("RightToeBase", "RightFoot", (0, -7, 12)),
]
_ENDS = [
    ("Head", (0, 18, 2)),
    ("LeftHand", (18, 0, 0)),
    ("RightHand", (-18, 0, 0)),
    ("LeftToeBase", (0, 0, 6)),
    ("RightToeBase", (0, 0, 6)),
]


def rig() -> Skeleton:
    """The 22-joint body; root with 6 channels, the rest 3 (Z X Y)."""
    names = [b[0] for b in _BODY]
    parents = [-1 if b[1] is None else names.index(b[1]) for b in _BODY]
    channels = [POS + ZXY if b[1] is None else ZXY for b in _BODY]
    return Skeleton(
        names,
        parents,
        [b[2] for b in _BODY],
        channels,
        [names.index(e[0]) for e in _ENDS],
        [e[1] for e in _ENDS],
    )


def walk(
    frames: int = 120, fps: float = 30.0, seed: int = 0, hunch: float = 0.0, stride: float = 1.0
) -> Motion:
    """A walk on :func:`rig`: along +Z turning a little, legs, arms and spine swinging, the
    arms down at the sides; ``hunch`` (degrees) bends the spine forward and the knees, a style."""
    sk = rig()
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / fps
    ph = 2 * np.pi * t
    e = np.zeros((frames, sk.num_joints, 3))  # Z X Y degrees per joint
    idx = sk.index
    e[:, 0] = np.stack([3 * np.sin(2 * ph), 2 * np.cos(ph), 10 * t + 6 * np.sin(ph)], -1)
    for n in ("Spine", "Spine1", "Spine2"):
        e[:, idx(n), 1] = hunch / 3 + 2 * np.sin(2 * ph)
        e[:, idx(n), 2] = -3 * np.sin(ph)
    e[:, idx("Neck"), 1] = -hunch / 2
    for side, sign in (("Left", 1), ("Right", -1)):
        e[:, idx(f"{side}UpLeg"), 1] = -25 * sign * np.sin(ph) - hunch / 2
        e[:, idx(f"{side}Leg"), 1] = 30 + 25 * sign * np.sin(ph + 1) + hunch / 2
        e[:, idx(f"{side}Foot"), 1] = -10 * sign * np.sin(ph)
        e[:, idx(f"{side}Arm"), 0] = -sign * (75 + 5 * np.sin(2 * ph))  # arms down
        e[:, idx(f"{side}Arm"), 2] = 20 * sign * np.sin(ph) * sign
        e[:, idx(f"{side}ForeArm"), 2] = sign * (20 + 10 * np.sin(ph))
    e += rng.normal(scale=1.5, size=e.shape)
    rot = np.stack(
        [Rotation.from_euler("ZXY", e[:, j], degrees=True).as_quat() for j in range(sk.num_joints)], 1
    )
    trans = np.broadcast_to(sk.offsets, (frames, sk.num_joints, 3)).copy()
    heading = np.radians(10 * t)
    trans[:, 0, 0] = 110 * stride * np.cumsum(np.sin(heading)) / fps
    trans[:, 0, 2] = 110 * stride * np.cumsum(np.cos(heading)) / fps
    trans[:, 0, 1] = 95 - 2 * np.cos(2 * ph) - hunch / 4
    return Motion(sk, 1.0 / fps, rot, trans)


def renamed(motion: Motion, names) -> Motion:
    """The same clip with its joints renamed (a dict old -> new, or a function)."""
    sk = motion.skeleton
    f = names.get if isinstance(names, dict) else names
    new = [f(n) or n for n in sk.names] if isinstance(names, dict) else [f(n) for n in sk.names]
    return Motion(
        Skeleton(new, sk.parents, sk.offsets, sk.channels, sk.end_parents, sk.end_offsets),
        motion.frame_time,
        motion.rotations,
        motion.translations,
    )


# Names with no side marker or body-part word: only the shape can map them.
def opaque_names(motion: Motion) -> Motion:
    return renamed(motion, lambda n: f"bone{motion.skeleton.index(n):02d}")


CMU_LIKE = {
    "LeftUpLeg": "LeftHip",
    "LeftLeg": "LeftKnee",
    "LeftFoot": "LeftAnkle",
    "LeftToeBase": "LeftToe",
    "RightUpLeg": "RightHip",
    "RightLeg": "RightKnee",
    "RightFoot": "RightAnkle",
    "RightToeBase": "RightToe",
    "LeftShoulder": "LeftCollar",
    "LeftArm": "LeftShoulder",
    "LeftForeArm": "LeftElbow",
    "LeftHand": "LeftWrist",
    "RightShoulder": "RightCollar",
    "RightArm": "RightShoulder",
    "RightForeArm": "RightElbow",
    "RightHand": "RightWrist",
    "Spine": "lowerback",
    "Spine1": "Chest",
    "Spine2": "Chest2",
}


def cmu_names(motion: Motion) -> Motion:
    """CMU's names, where ``LeftShoulder`` is the upper arm and ``LeftHip`` the thigh."""
    return renamed(motion, CMU_LIKE)


def bandai_names(motion: Motion) -> Motion:
    """Bandai-Namco's style: ``UpperLeg_L``, ``LowerArm_R``, ``Shoulder_L`` for the collar."""

    def name(n: str) -> str:
        side = "_L" if n.startswith("Left") else "_R" if n.startswith("Right") else ""
        stem = n.removeprefix("Left").removeprefix("Right")
        stem = {
            "UpLeg": "UpperLeg",
            "Leg": "LowerLeg",
            "ToeBase": "Toes",
            "Arm": "UpperArm",
            "ForeArm": "LowerArm",
            "Spine1": "Chest",
            "Spine2": "Chest2",
        }.get(stem, stem)
        return stem + side

    return renamed(motion, name)


def reaxed(
    motion: Motion,
    frames: np.ndarray | None = None,
    world: np.ndarray | None = None,
    orders: str | None = None,
) -> Motion:
    """The same world positions on a skeleton whose joints' frames are turned.

    ``frames`` (J, 4) turns each joint's own frame: the offsets of its children become
    ``C_j o`` and its local rotation ``C_parent L_j C_j^-1``, so the rest pose changes
    (a T-pose becomes an A-pose when the shoulders' frames turn the arms down) while every
    animated frame keeps its world positions. ``world`` (4,) turns the whole clip, offsets
    and rest pose included (Z up instead of Y up). ``orders`` gives every joint another
    rotation order.
    """
    sk = motion.skeleton
    j = sk.num_joints
    c = np.tile([0.0, 0.0, 0.0, 1.0], (j, 1)) if frames is None else np.asarray(frames, float)
    u = np.array([0.0, 0.0, 0.0, 1.0]) if world is None else np.asarray(world, float)
    # World turn U: G'_j = U G_j U^-1 C_j^-1 (so p' = U p), offsets o' = C_p U o.
    cu = qmul(c, u)  # per joint: C_j U
    offsets = sk.offsets.copy()
    trans = motion.translations.copy()
    for k in range(j):
        p = sk.parents[k]
        if p >= 0:
            offsets[k] = qrot(cu[p], sk.offsets[k])
            trans[:, k] = qrot(cu[p], motion.translations[:, k])
        else:
            trans[:, k] = qrot(u, motion.translations[:, k])
    end_offsets = np.array([qrot(cu[p], o) for p, o in zip(sk.end_parents, sk.end_offsets)]).reshape(-1, 3)
    rot = motion.rotations.copy()
    for k in range(j):
        p = sk.parents[k]
        left = cu[p] if p >= 0 else u
        rot[:, k] = qmul(qmul(left, motion.rotations[:, k]), qconj(cu[k]))
    channels = sk.channels
    if orders is not None:
        channels = [
            tuple(ch for ch in chans if ch.endswith("position")) + tuple(f"{a}rotation" for a in orders)
            for chans in sk.channels
        ]
    new = Skeleton(sk.names, sk.parents, offsets, channels, sk.end_parents, end_offsets)
    return Motion(new, motion.frame_time, rot, trans)


def a_pose(motion: Motion, degrees: float = 45.0) -> Motion:
    """The clip on a copy of its skeleton whose rest pose has the arms ``degrees`` down."""
    sk = motion.skeleton
    c = np.tile([0.0, 0.0, 0.0, 1.0], (sk.num_joints, 1))
    for side, sign in (("Left", -1), ("Right", 1)):
        # The collar's frame turned: the upper arm's offset (and so the whole arm) points down.
        c[sk.index(f"{side}Shoulder")] = Rotation.from_euler("z", sign * degrees, degrees=True).as_quat()
    return reaxed(motion, c)


def bones_along_x(motion: Motion) -> Motion:
    """Every joint's frame turned (as Bandai-Namco's rig, whose rest pose lies on its side)."""
    rng = np.random.default_rng(7)
    return reaxed(
        motion, Rotation.random(motion.skeleton.num_joints, random_state=rng).as_quat(), orders="XYZ"
    )


def z_up(motion: Motion) -> Motion:
    """The clip turned so Z is up (Y up becomes Z up, Z forward becomes X forward)."""
    # The cyclic turn (x, y, z) -> (y, z, x): a rotation of 120 degrees about (1, 1, 1).
    turn = Rotation.from_matrix([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).as_quat()
    return reaxed(motion, world=turn)


def with_extra_spine(motion: Motion, after: str = "Spine1") -> Motion:
    """A joint ``Spine1b`` inserted halfway along the bone below ``after``'s child: the points
    that were there stay where they were (it does not turn)."""
    sk = motion.skeleton
    k = sk.index(after)
    child = int(next(c for c in sk.children(k) if sk.names[c].startswith("Spine") or sk.names[c] == "Chest2"))
    order = list(range(child)) + [None] + list(range(child, sk.num_joints))
    names, parents, offsets, channels = [], [], [], []
    where = {}
    for i, old in enumerate(order):
        if old is None:
            names.append("Spine1b"), parents.append(k), offsets.append(sk.offsets[child] / 2)
            channels.append(sk.channels[child])
            where["new"] = i
            continue
        where[old] = i
        names.append(sk.names[old])
        p = sk.parents[old]
        parents.append(where["new"] if old == child else (-1 if p < 0 else where[int(p)]))
        offsets.append(sk.offsets[old] / 2 if old == child else sk.offsets[old])
        channels.append(sk.channels[old])
    end_parents = [where[int(p)] for p in sk.end_parents]
    new = Skeleton(names, parents, offsets, channels, end_parents, sk.end_offsets)
    f = motion.num_frames
    rot = np.zeros((f, len(names), 4))
    trans = np.zeros((f, len(names), 3))
    for old, i in where.items():
        if old == "new":
            rot[:, i] = [0, 0, 0, 1]
            trans[:, i] = motion.translations[:, child] / 2
        else:
            rot[:, i] = motion.rotations[:, old]
            trans[:, i] = motion.translations[:, old] / 2 if old == child else motion.translations[:, old]
    return Motion(new, motion.frame_time, rot, trans)


def other_actor(motion: Motion, legs: float = 1.12, rest: float = 1.04) -> Motion:
    """``motion`` as an actor with legs ``legs`` times as long and the other bones ``rest``
    times, on the same joints (the path scaled with the legs)."""
    sk = motion.skeleton.copy()
    leg = np.array([any(k in n for k in ("Leg", "Foot", "Toe")) for n in sk.names])
    factor = np.where(leg, legs, rest)
    sk.offsets = sk.offsets * factor[:, None]
    sk.end_offsets = sk.end_offsets * factor[sk.end_parents][:, None]
    translations = motion.translations * factor[None, :, None]
    top = sk.parents < 0  # the roots carry the path
    translations[:, top] = motion.translations[:, top] * legs
    if sk.names[0] == "joint_Root":  # Bandai-Namco: the hips under a static ground node carry it
        translations[:, 1] = motion.translations[:, 1] * legs
    return Motion(sk, motion.frame_time, motion.rotations.copy(), translations)
