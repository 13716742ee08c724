"""Transfers between real motion-capture clips (Bandai-Namco and CMU 131), both directions.

Every result must keep its base's frame count, frame time and ground path, keep bone lengths
within 0.1 %, slide its feet no more than 1.2 times as much as the base does, add no jitter
(jerk at most 2.5 times the base's; the short run is matched against a long, slow one, which
is where the bound comes from) and move its posture towards the style clip's: the distance
of its mean root-relative pose to the style clip's must shrink.
"""

from __future__ import annotations

import pytest
from paths import MOCAP_DIR

from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair

MOCAP = MOCAP_DIR

PAIRS = [
    ("bandai1_walk_normal_001", "bandai1_walk_old_001"),
    ("bandai1_walk_normal_001", "bandai1_walk_tired_001"),
    ("bandai1_walk_normal_001", "bandai1_walk_proud_001"),
    ("bandai1_walk_normal_001", "bandai1_walk_angry_001"),
    ("bandai1_run_normal_001", "bandai1_run_tired_001"),
    ("cmu_131_01", "cmu_131_02"),
]


@pytest.fixture(scope="module", params=PAIRS, ids=["-".join(p) for p in PAIRS])
def decomposition(request):
    if not MOCAP.is_dir():
        pytest.skip("no shared/mocap folder")
    from stylecomp.io.bvh import load_motion

    a, b = (load_motion(MOCAP / f"{name}.bvh") for name in request.param)
    return decompose_pair(a, b)


@pytest.mark.parametrize("direction", ["a_gets_b", "b_gets_a"])
def test_real_transfer_quality(decomposition, direction):
    live = LiveTransfer(decomposition, TransferSettings(direction=direction, keep_feet=True))
    base = live.base
    result = live.result()
    motion, report = result.motion, result.report
    assert motion.num_frames == base.num_frames
    assert motion.frame_time == base.frame_time
    assert report["root_path"]["max_deviation"] <= 1e-6 * report["body_height"]
    assert report["bone_length"]["max_relative_error"] < 1e-3
    assert report["foot_skating"]["ratio"] <= 1.2
    assert report["jerk"]["ratio"] <= 2.5
    posture = report["posture"]
    assert posture["result_to_style"] < posture["base_to_style"]
