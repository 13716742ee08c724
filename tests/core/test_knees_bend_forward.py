"""Knees bend forward only: the legs' IK never folds one backwards, and a knee target a mixed
pose puts behind a nearly straight leg is brought in front of it, continuously.

On the Bandai-Namco clips no input bends a knee backwards by 3 degrees on any frame; before
this, the walk pairs' default transfers did on 59 frames, and where a foot was pinned the knee
swung through the leg from one frame to the next (the knees' jerk 8 times the base's).
"""

from __future__ import annotations

import numpy as np
import pytest

from stylecomp.core.contacts import Leg, two_bone_ik
from stylecomp.core.ik import reach_leg_targets
from stylecomp.core.quat import qrot

RIGHT = np.array([-1.0, 0.0, 0.0])  # the body's right for a figure facing +Z, Y up


def _chain(knee_z: np.ndarray):
    """Hip at 1 m, thigh and shin 0.5 m, the knee ``knee_z`` in front of (or behind) the line."""
    n = len(knee_z)
    a = np.tile([0.0, 1.0, 0.0], (n, 1))
    thigh = np.stack([0 * knee_z, -np.sqrt(0.25 - knee_z**2), knee_z], axis=1)
    b = a + thigh
    c = a + 2.0 * np.stack([0 * knee_z, thigh[:, 1], 0 * knee_z], axis=1)
    return a, b, c


def _forward_bend_deg(hip, knee, ankle, right=RIGHT) -> np.ndarray:
    """Signed bend of the knee towards the front, degrees (negative: bent backwards)."""
    ab, ac = knee - hip, ankle - hip
    s = np.sum(np.cross(ac, ab) * right, axis=-1)
    s /= np.linalg.norm(ac, axis=-1) * np.linalg.norm(ab, axis=-1)
    return np.degrees(np.arcsin(np.clip(s, -1.0, 1.0)))


def test_two_bone_ik_bends_a_backward_chain_forward_onto_the_target():
    knee_z = np.array([0.2, 0.05, 0.001, -0.001, -0.05, -0.2])
    a, b, c = _chain(knee_z)
    target = np.tile([0.0, 0.25, 0.1], (len(knee_z), 1))
    r_hip, r_knee = two_bone_ik(a, b, c, target, np.tile(RIGHT, (len(knee_z), 1)))
    knee = a + qrot(r_hip, b - a)
    ankle = knee + qrot(r_knee, c - b)
    assert np.allclose(ankle, target, atol=1e-9)
    assert np.allclose(np.linalg.norm(knee - a, axis=-1), 0.5)
    assert np.allclose(np.linalg.norm(ankle - knee, axis=-1), 0.5)
    assert np.all(_forward_bend_deg(a, knee, ankle) > 20.0)
    # Whichever side of straight the chain started on, the same target gives the same knee.
    assert np.allclose(knee, knee[0], atol=1e-6)


def test_two_bone_ik_keeps_a_chain_that_already_reaches_its_target():
    knee_z = np.array([0.1, -0.1])
    a, b, c = _chain(knee_z)
    r_hip, r_knee = two_bone_ik(a, b, c, c.copy(), np.tile(RIGHT, (2, 1)))
    knee = a + qrot(r_hip, b - a)
    assert np.allclose(knee[0], b[0], atol=1e-9)  # bent forward: untouched
    assert knee[1, 2] > 0.09  # bent backward: the same leg mirrored forward


def _two_legs(knee_z: np.ndarray) -> np.ndarray:
    """Points of a pelvis with two legs: 0 left hip, 1 knee, 2 ankle, 3 toe; 4 right hip, 5-7."""
    n = len(knee_z)
    pts = np.zeros((n, 8, 3))
    for side, x, z in ((0, 0.1, knee_z), (4, -0.1, np.full(n, 0.15))):
        pts[:, side] = [x, 1.0, 0.0]
        pts[:, side + 1] = np.stack([np.full(n, x), 0.55 + 0 * z, z], axis=1)
        pts[:, side + 2] = [x, 0.12, 0.0]
        pts[:, side + 3] = [x, 0.05, 0.15]
    return pts


LEGS = [Leg("left", 0, 0, 1, 2, 3), Leg("right", 4, 4, 5, 6, 7)]
BELOW = {2: np.array([2, 3]), 6: np.array([6, 7])}


def test_reach_brings_a_knee_target_behind_the_leg_in_front_of_it():
    knee_z = np.linspace(0.155, -0.155, 31)  # the left knee target crosses behind the leg
    targets = _two_legs(knee_z)
    reference = _two_legs(np.full(len(knee_z), 0.12))  # bones the targets do not meet
    # Planted (the reach weight 0) or free, the knee never ends behind the hip-ankle line.
    for weight in (None, {2: np.zeros(len(knee_z)), 6: np.zeros(len(knee_z))}):
        out = reach_leg_targets(targets, reference, LEGS, BELOW, weight=weight)
        bend = _forward_bend_deg(out[:, 0], out[:, 1], out[:, 2])
        assert np.all(bend >= -1e-9)
        # Continuous through the line: no frame-to-frame jump larger than the targets' own.
        step = np.linalg.norm(np.diff(out[:, 1], axis=0), axis=-1)
        assert np.max(step) <= 2.0 * np.max(np.linalg.norm(np.diff(targets[:, 1], axis=0), axis=-1)) + 1e-9
    assert np.array_equal(out[:, 4:], targets[:, 4:])  # the right leg was in front: kept


@pytest.mark.parametrize(
    "base, style",
    [
        ("walk_old", "walk_proud"),
        ("walk_old", "walk_normal"),
        ("run_tired", "walk_proud"),
        ("run_normal", "walk_proud"),
        ("run_old", "walk_proud"),
    ],
)
def test_real_transfers_bend_no_knee_backwards_and_do_not_pop(mocap_dir, base, style):
    from stylecomp.core.kinematics import world_positions
    from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
    from stylecomp.io.bvh import load_motion

    clips = [load_motion(mocap_dir / f"bandai1_{name}_001.bvh") for name in (base, style)]
    live = LiveTransfer(decompose_pair(*clips), TransferSettings())
    result = live.result()
    legs = live.plan.contacts.legs
    p_r, p_b = world_positions(result.motion), world_positions(clips[0])
    for leg in legs:
        right = p_r[:, legs[1].hip] - p_r[:, legs[0].hip]
        right /= np.linalg.norm(right, axis=-1, keepdims=True)
        bend = _forward_bend_deg(p_r[:, leg.hip], p_r[:, leg.knee], p_r[:, leg.ankle], right)
        assert bend.min() > -3.0, f"{leg.side} knee {bend.min():.1f} deg backwards"

        def jerk(p, knee=leg.knee):
            return np.linalg.norm(np.diff(p[:, knee], n=3, axis=0), axis=-1).mean()

        # The knees' own jerk was 3-8.4 times the base's on these pairs (the knee swinging
        # through a pinned leg); what is left (up to 4.6 on runs given the proud walk) is the
        # pins' release at toe-off.
        assert jerk(p_r) < 5.0 * jerk(p_b), f"{leg.side} knee jerk {jerk(p_r) / jerk(p_b):.2f}x"
