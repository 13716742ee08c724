"""Small hand-built clips for the engine's tests: a 17-joint figure that walks or sneaks.

Everything is a smooth function of the gait phase, so a test can reason about what a clip
contains: the sneak carries the hips lower, bends the spine and knees and raises the arms;
``heading`` turns the whole clip about the vertical axis; ``ground_root`` puts a static
Bandai-Namco style ``joint_Root`` above the hips and gives every joint six channels.
"""

from __future__ import annotations

import numpy as np

from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton

ROOT6 = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
ROT3 = ("Zrotation", "Xrotation", "Yrotation")

# (name, parent, offset cm); Y up, facing +Z, the figure's left on +X.
JOINTS = (
    ("Hips", None, (0.0, 0.0, 0.0)),
    ("Spine", "Hips", (0.0, 12.0, 0.0)),
    ("Chest", "Spine", (0.0, 15.0, 0.0)),
    ("Neck", "Chest", (0.0, 15.0, 0.0)),
    ("Head", "Neck", (0.0, 8.0, 1.0)),
    ("LeftUpLeg", "Hips", (9.0, -5.0, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -42.0, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -40.0, 0.0)),
    ("RightUpLeg", "Hips", (-9.0, -5.0, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, -42.0, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -40.0, 0.0)),
    ("LeftArm", "Chest", (16.0, 12.0, 0.0)),
    ("LeftForeArm", "LeftArm", (26.0, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", (24.0, 0.0, 0.0)),
    ("RightArm", "Chest", (-16.0, 12.0, 0.0)),
    ("RightForeArm", "RightArm", (-26.0, 0.0, 0.0)),
    ("RightHand", "RightForeArm", (-24.0, 0.0, 0.0)),
)
ENDS = (
    ("Head", (0.0, 15.0, 0.0)),
    ("LeftFoot", (0.0, -6.0, 14.0)),
    ("RightFoot", (0.0, -6.0, 14.0)),
    ("LeftHand", (8.0, 0.0, 0.0)),
    ("RightHand", (-8.0, 0.0, 0.0)),
)


def gait_skeleton(ground_root: bool = False) -> Skeleton:
    """The figure's skeleton; with ``ground_root`` a static ``joint_Root`` above ``Hips``."""
    table = ([("joint_Root", None, (0.0, 0.0, 0.0))] if ground_root else []) + list(JOINTS)
    if ground_root:
        table[1] = ("Hips", "joint_Root", (0.0, 0.0, 0.0))
    names = [n for n, _, _ in table]
    parents = [-1 if p is None else names.index(p) for _, p, _ in table]
    offsets = [o for _, _, o in table]
    if ground_root:
        channels = [ROOT6] * len(names)
    else:
        channels = [ROOT6] + [ROT3] * (len(names) - 1)
    end_parents = [names.index(j) for j, _ in ENDS]
    return Skeleton(names, parents, offsets, channels, end_parents, [o for _, o in ENDS])


def gait(
    sneak: float = 0.0,
    frames: int = 90,
    fps: float = 30.0,
    heading: float = 0.0,
    cycle_s: float = 1.0,
    ground_root: bool = False,
    phase0: float = 0.0,
) -> Motion:
    """A walk (``sneak=0``), a sneak (``sneak=1``) or anything between.

    Parameters
    ----------
    sneak : float
        0 walks upright; 1 sneaks: hips 14 cm lower, spine bent 25 degrees, knees bent,
        arms raised with bent elbows.
    frames, fps : int, float
    heading : float
        Degrees about +Y that the whole clip (path and facing) is turned.
    cycle_s : float
        Seconds per gait cycle.
    ground_root : bool
        Bandai-Namco layout (static ``joint_Root``, six channels everywhere).
    phase0 : float
        Gait phase of the first frame, in cycles.
    """
    sk = gait_skeleton(ground_root)
    t = np.arange(frames) / fps
    phi = 2.0 * np.pi * (t / cycle_s + phase0)
    s = float(sneak)
    angles = {name: np.zeros((frames, 3)) for name in sk.names}  # (Z, X, Y) degrees
    _body(angles, phi, s)
    speed = 120.0 - 50.0 * s
    local = np.stack([2.0 * np.sin(phi), 90.0 - 14.0 * s + 1.5 * np.cos(2 * phi), speed * t], axis=-1)
    h = np.radians(heading)
    world = local.copy()
    world[:, 0] = np.cos(h) * local[:, 0] + np.sin(h) * local[:, 2]
    world[:, 2] = -np.sin(h) * local[:, 0] + np.cos(h) * local[:, 2]
    angles["Hips"][:, 2] += heading + 6.0 * np.sin(phi)
    return Motion.from_channels(sk, _channels(sk, angles, world), 1.0 / fps)


def _body(angles: dict, phi: np.ndarray, s: float) -> None:
    """Joint angles (Z, X, Y) in degrees of every joint below the hips."""
    angles["Hips"][:, 1] = 4.0 * np.sin(2 * phi) + 10.0 * s
    angles["Spine"][:, 1] = 3.0 + 25.0 * s
    angles["Chest"][:, 0] = 4.0 * np.sin(phi)
    angles["Neck"][:, 1] = -10.0 * s
    angles["Head"][:, 1] = -8.0 * s + 2.0 * np.sin(2 * phi)
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        swing = sign * np.sin(phi)
        angles[f"{side}UpLeg"][:, 1] = -25.0 * swing - 30.0 * s
        angles[f"{side}Leg"][:, 1] = 10.0 + 25.0 * (1.0 + np.sin(phi + sign * 1.2)) + 35.0 * s
        angles[f"{side}Foot"][:, 1] = -10.0 * swing
        angles[f"{side}Arm"][:, 0] = sign * (-70.0 + 35.0 * s)
        angles[f"{side}Arm"][:, 1] = 20.0 * swing * (1.0 - 0.6 * s)
        angles[f"{side}ForeArm"][:, 2] = sign * (-15.0 - 50.0 * s - 8.0 * (1 + swing))
        angles[f"{side}Hand"][:, 0] = sign * 10.0 * np.sin(2 * phi)


def _channels(sk: Skeleton, angles: dict, root_position: np.ndarray) -> np.ndarray:
    frames = len(root_position)
    values = np.zeros((frames, sk.num_channels))
    for j, name in enumerate(sk.names):
        sl = sk.channel_slice(j)
        pos = root_position if name == "Hips" else np.broadcast_to(sk.offsets[j], (frames, 3))
        by_channel = {
            "Xposition": pos[:, 0],
            "Yposition": pos[:, 1],
            "Zposition": pos[:, 2],
            "Zrotation": angles[name][:, 0],
            "Xrotation": angles[name][:, 1],
            "Yrotation": angles[name][:, 2],
        }
        for k, c in enumerate(sk.channels[j]):
            values[:, sl.start + k] = by_channel[c]
    return values


def turned(motion: Motion, degrees: float, up: int = 1) -> Motion:
    """``motion`` rotated rigidly about the vertical axis through the origin."""
    from scipy.spatial.transform import Rotation

    axis = np.zeros(3)
    axis[up] = 1.0
    r = Rotation.from_rotvec(np.radians(degrees) * axis)
    root = 0
    rot = motion.rotations.copy()
    trans = motion.translations.copy()
    rot[:, root] = (r * Rotation.from_quat(rot[:, root])).as_quat()
    trans[:, root] = r.apply(trans[:, root])
    return motion.with_arrays(rotations=rot, translations=trans)
