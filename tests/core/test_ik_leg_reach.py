"""Edited leg points that the bones cannot meet: the ankle goes where its target is, the knee
bends to reach it, and a run given a walk's style keeps the run's feet timing."""

from __future__ import annotations

import numpy as np
import pytest
from paths import MOCAP_DIR

from stylecomp.core.contacts import Leg
from stylecomp.core.ik import reach_leg_targets

LEG = Leg(side="left", top=0, hip=0, knee=1, ankle=2, toe=3)
BELOW = {2: np.array([2, 3])}


def _leg(frames: int = 20) -> np.ndarray:
    """A leg 1 + 1 long, hip at the origin, knee bent forward by a changing angle, a toe."""
    angle = np.linspace(0.1, 1.0, frames)
    knee = np.stack([0.3 * np.sin(angle), -np.sqrt(1 - (0.3 * np.sin(angle)) ** 2), 0 * angle], axis=1)
    ankle = knee + np.array([0.0, -1.0, 0.0])
    pts = np.zeros((frames, 4, 3))
    pts[:, 1], pts[:, 2], pts[:, 3] = knee, ankle, ankle + np.array([0.0, 0.0, 0.2])
    return pts


def _lengths(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.linalg.norm(p[:, 1] - p[:, 0], axis=-1), np.linalg.norm(p[:, 2] - p[:, 1], axis=-1)


def test_targets_the_bones_meet_stay_exactly():
    ref = _leg()
    assert np.array_equal(reach_leg_targets(ref, ref, [LEG], BELOW), ref)


def test_a_stretched_shin_keeps_the_ankle_and_bends_the_knee():
    ref = _leg()
    targets = ref.copy()
    targets[:, 2:] += np.array([0.1, 0.15, 0.0])  # the ankle target higher and forward
    out = reach_leg_targets(targets, ref, [LEG], BELOW)
    assert np.allclose(out[:, 2:], targets[:, 2:])  # ankle and toe where the targets are
    l1, l2 = _lengths(out)
    assert np.allclose(l1, 1.0) and np.allclose(l2, 1.0)
    # Aiming bones along the target directions would have put the ankle elsewhere.
    d1 = (targets[:, 1] - targets[:, 0]) / np.linalg.norm(targets[:, 1] - targets[:, 0], axis=-1)[:, None]
    d2 = (targets[:, 2] - targets[:, 1]) / np.linalg.norm(targets[:, 2] - targets[:, 1], axis=-1)[:, None]
    assert np.max(np.linalg.norm(d1 + d2 - targets[:, 2], axis=-1)) > 0.05


def test_an_ankle_out_of_reach_comes_to_the_reach_limit_with_its_foot():
    ref = _leg()
    targets = ref.copy()
    targets[:, 2:] += np.array([0.0, -0.5, 0.0])
    out = reach_leg_targets(targets, ref, [LEG], BELOW)
    reach = np.linalg.norm(out[:, 2] - out[:, 0], axis=-1)
    assert np.allclose(reach, 2.0, atol=1e-5)
    assert np.allclose(out[:, 3] - out[:, 2], targets[:, 3] - targets[:, 2])  # the foot moved with it
    l1, l2 = _lengths(out)
    assert np.allclose(l1, 1.0) and np.allclose(l2, 1.0)


def test_a_run_given_a_walks_style_keeps_its_feet_timing():
    """Bandai run_old given walk_proud's style: the ankles' heights followed the walk's
    mixture badly (correlation with the run's 0.67) while the data matrix kept 0.99."""
    if not MOCAP_DIR.is_dir():
        pytest.skip("the shared mocap folder is absent")
    from stylecomp.core.contacts import find_legs
    from stylecomp.core.kinematics import world_positions
    from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
    from stylecomp.io.bvh import load_motion

    run, walk = (load_motion(MOCAP_DIR / f"bandai1_{n}_001.bvh") for n in ("run_old", "walk_proud"))
    result = LiveTransfer(decompose_pair(run, walk), TransferSettings()).result().motion
    legs = find_legs(run)
    ankles = [legs[0].ankle, legs[1].ankle]
    yr, yb = world_positions(result)[:, ankles, 1], world_positions(run)[:, ankles, 1]
    r = np.mean([np.corrcoef(yr[:, i], yb[:, i])[0, 1] for i in range(2)])
    assert r > 0.9
