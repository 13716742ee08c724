"""Soft reach: a leg whose ankle target nears or passes its reach eases towards straight
instead of snapping to it (``ik.reach_leg_targets``, ``ik.SOFT_REACH``).

Clamped at the reach limit, the knee jumps in and out of straight: its offset from the
hip-ankle line goes as the square root of the distance left. The Bandai-Namco tired run given
the proud walk's straight legs, with the feet not kept, had its knees' jerk 4 times the base's.
"""

from __future__ import annotations

import numpy as np

from stylecomp.core import ik
from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion


def _knee_jerk(motion, knees) -> float:
    p = world_positions(motion)[:, knees]
    return float(np.linalg.norm(np.diff(p, n=3, axis=0), axis=-1).mean())


def _run_given_proud(mocap_dir):
    base = load_motion(mocap_dir / "bandai1_run_tired_001.bvh")
    style = load_motion(mocap_dir / "bandai1_walk_proud_001.bvh")
    live = LiveTransfer(decompose_pair(base, style), TransferSettings(keep_feet=False))
    knees = [base.skeleton.index(n) for n in ("LowerLeg_L", "LowerLeg_R")]
    return base, live, knees


def test_straight_legs_from_the_style_do_not_snap_the_knees(mocap_dir):
    base, live, knees = _run_given_proud(mocap_dir)
    ratio = _knee_jerk(live.evaluate(1.0), knees) / _knee_jerk(base, knees)
    assert ratio <= 2.5, ratio


def test_clamped_at_the_limit_they_would(mocap_dir, monkeypatch):
    # The same transfer with the soft zone shrunk to nothing: the clamp the soft reach replaced.
    monkeypatch.setattr(ik, "SOFT_REACH", 1e-9)
    base, live, knees = _run_given_proud(mocap_dir)
    ratio = _knee_jerk(live.evaluate(1.0), knees) / _knee_jerk(base, knees)
    assert ratio > 3.0, ratio


def test_the_soft_distance_is_smooth_and_short_of_the_limit():
    # The remapped hip-ankle distance as reach_leg_targets computes it, on one straight leg
    # whose ankle target is pulled from bent to far past its reach.
    from stylecomp.core.contacts import Leg

    l1 = l2 = 1.0
    r = np.linspace(1.6, 2.4, 801)  # the targets' hip-ankle distance
    frames = len(r)
    targets = np.zeros((frames, 3, 3))
    targets[:, 1] = [0.0, -1.0, 0.3]  # a knee target in front
    targets[:, 2, 1] = -r  # the ankle straight below the hip
    reference = np.zeros((frames, 3, 3))
    reference[:, 1] = [0.0, -1.0, 0.0]
    reference[:, 2] = [0.0, -2.0, 0.0]
    leg = Leg(side="left", top=0, hip=0, knee=1, ankle=2, toe=None)
    out = ik.reach_leg_targets(targets, reference, [leg], {2: np.array([2])})
    d = np.linalg.norm(out[:, 2] - out[:, 0], axis=-1)
    assert np.all(d < l1 + l2)  # never quite straight
    assert np.all(np.diff(d) > 0)  # still moving as the target moves
    slope = np.diff(d) / np.diff(r)
    assert np.abs(np.diff(slope)).max() < 0.05  # no kink where the soft zone starts or ends
    inside = r < (l1 + l2) * (1 - ik.SOFT_REACH)
    np.testing.assert_allclose(d[inside], r[inside], atol=1e-12)  # untouched below the zone
