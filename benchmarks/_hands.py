"""Real body motion on a rig with full hands: the Bandai-Namco clips put onto a Mixamo-like
skeleton with five three-joint fingers a hand, the fingers curled by style.

The shared clips have no fingers (Bandai-Namco stops at the wrist, CMU has one finger bone and
a thumb), while the rigs users bring from other studios (Mixamo, Rokoko, most game rigs) have
fifteen finger joints a hand with 2-4 cm bones: the bones on which aiming at edited points
used to fold joints back on themselves. This module makes such clips from the real ones:

1. each clip is retargeted (:func:`stylecomp.retarget.solve.retarget_auto`) onto the test
   suite's Mixamo-like body (``tests/retarget_rigs.py``: T-pose rest, Y up, centimetres)
   with the fingers added, so the body moves as the actor did;
2. the fingers, which the source does not have, are animated: each joint curls about the
   finger's hinge axis by an amount that depends on the clip's style (an angry walk's fists,
   a proud walk's open hands, a tired walk's loose ones), flexes a little with a period near
   the step's and drifts slowly, as a captured hand does. The curls are invented; they make
   the style something the fingers carry, so a transfer must move them as well as keep them
   inside their range.
"""

from __future__ import annotations

import sys

import numpy as np
from _harness import MOCAP, ROOT
from scipy.spatial.transform import Rotation

from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.solve import retarget_auto

# The body is the test suite's (one definition of the Mixamo-like rig in the project).
sys.path.insert(0, str(ROOT / "tests"))
import retarget_rigs

# finger, first joint's offset from the wrist for a left hand (cm; +X is along the hand),
# the first phalanx's length (the next two are 82 % and 64 % of it).
FINGERS = (
    ("Thumb", (2.5, -1.0, 2.5), 3.0),
    ("Index", (8.5, 0.0, 2.2), 3.6),
    ("Middle", (8.8, 0.0, 0.3), 4.0),
    ("Ring", (8.4, 0.0, -1.6), 3.7),
    ("Pinky", (7.8, 0.0, -3.3), 2.9),
)
# Mean curl of each finger joint by style, degrees.
CURL = {"normal": 25.0, "old": 45.0, "tired": 35.0, "proud": 10.0, "angry": 70.0}
CLIPS = (
    "walk_normal",
    "walk_old",
    "walk_tired",
    "walk_proud",
    "walk_angry",
    "run_normal",
    "run_old",
    "run_tired",
)


def hand_rig() -> Skeleton:
    """The Mixamo-like body with ``{Left,Right}Hand{Finger}{1,2,3}`` joints and their End Sites."""
    body = list(retarget_rigs._BODY)
    ends = [e for e in retarget_rigs._ENDS if not e[0].endswith("Hand")]
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        for finger, (x, y, z), length in FINGERS:
            parent = f"{side}Hand"
            for k in (1, 2, 3):
                offset = (sign * x, y, z) if k == 1 else (sign * length * (1.18 - 0.18 * k), 0.0, 0.0)
                name = f"{side}Hand{finger}{k}"
                body.append((name, parent, offset))
                parent = name
            ends.append((parent, (sign * 2.0, 0.0, 0.0)))
    names = [b[0] for b in body]
    return Skeleton(
        names,
        [-1 if b[1] is None else names.index(b[1]) for b in body],
        [b[2] for b in body],
        [retarget_rigs.POS + retarget_rigs.ZXY if b[1] is None else retarget_rigs.ZXY for b in body],
        [names.index(e[0]) for e in ends],
        [e[1] for e in ends],
    )


def curled(motion: Motion, style: str, seed: int) -> Motion:
    """``motion`` (on :func:`hand_rig`) with its fingers curled as ``style`` curls them."""
    sk = motion.skeleton
    rng = np.random.default_rng(seed)
    t = np.arange(motion.num_frames) * motion.frame_time
    rot = motion.rotations.copy()
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        for finger, _, _ in FINGERS:
            # the fingers close towards the palm (-Y); a left finger along +X curls about -Z
            axis = np.array([0.0, -1.0, 0.0]) if finger == "Thumb" else np.array([0.0, 0.0, -sign])
            for k in (1, 2, 3):
                drift = np.cumsum(rng.normal(0.0, 0.1, len(t)))
                angle = (
                    CURL[style] * (1.1 if k == 1 else 0.9) + 8.0 * np.sin(2 * np.pi * 0.9 * t + sign) + drift
                )
                rot[:, sk.index(f"{side}Hand{finger}{k}")] = Rotation.from_rotvec(
                    np.radians(angle)[:, None] * axis
                ).as_quat()
    return Motion(sk, motion.frame_time, rot, motion.translations.copy())


def clips() -> list[tuple[str, Motion]]:
    """The Bandai-Namco walks and runs on :func:`hand_rig`, fingers curled; [] without them."""
    sk = hand_rig()
    rest = Motion(sk, 1 / 30, np.tile([0.0, 0.0, 0.0, 1.0], (1, sk.num_joints, 1)), sk.offsets[None].copy())
    out = []
    for seed, name in enumerate(CLIPS):
        path = MOCAP / f"bandai1_{name}_001.bvh"
        if path.is_file():
            body = retarget_auto(load_motion(path), rest).motion
            out.append((name, curled(body, name.split("_")[1], seed)))
    return out


def finger_curl(motion: Motion) -> float:
    """Mean bend (degrees) of the four fingers' first two joints over the clip."""
    from stylecomp.retarget.solve import bend_angles

    names, bends = bend_angles(motion)
    cols = [i for i, n in enumerate(names) if "Hand" in n and n[-1] in "12" and "Thumb" not in n]
    return float(bends[:, cols].mean())
