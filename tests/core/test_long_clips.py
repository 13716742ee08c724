"""Long takes: the whole transfer in memory that grows with the clip, not with its square.

Two takes of 12,000 frames (100 s at 120 fps) are built from the CMU 131 clips, each repeat
perturbed in tempo, amplitude and heading (``long_takes.py``). A time warp that kept the full
cost matrix would hold 12,000 x 13,200 cells: 1.27 GB as float64, 158 MB as one byte a cell.
The bounds below sit well under those and about twice above what the engine needs (about
16 KB a frame for the whole transfer), so they fail on a quadratic step and not on noise.
The benchmark suite (``benchmarks/bench_long.py``) runs the 72,000-frame case.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from long_takes import long_take
from paths import MOCAP_DIR

from stylecomp.core.dtw import time_warp
from stylecomp.core.pipeline import transfer
from stylecomp.core.trajectory import body_height, ground_path
from stylecomp.io.bvh import load_motion

MOCAP = MOCAP_DIR
FRAMES = 12_000


@pytest.fixture(scope="module")
def takes():
    if not MOCAP.is_dir():
        pytest.skip("no shared/mocap folder")
    base = long_take(load_motion(MOCAP / "cmu_131_01.bvh"), FRAMES, seed=1)
    style = long_take(load_motion(MOCAP / "cmu_131_02.bvh"), int(FRAMES * 1.1), seed=2)
    return base, style


@pytest.fixture(scope="module")
def long_transfer(takes):
    """The transfer of the two takes and the peak memory it traced."""
    base, style = takes
    return _traced_peak(lambda: transfer(base, style))


def _traced_peak(fn):
    """``fn()`` and the peak of memory traced while it ran, bytes (numpy reports its buffers)."""
    tracemalloc.start()
    try:
        out = fn()
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_the_takes_are_long_and_vary(takes):
    base, style = takes
    assert (base.num_frames, style.num_frames) == (FRAMES, int(FRAMES * 1.1))
    assert base.fps == pytest.approx(120.0, rel=1e-3)
    # Repeats are perturbed, so no stretch of the take is a copy of another.
    period = 994  # frames of cmu_131_01
    assert not np.allclose(base.rotations[:period], base.rotations[period : 2 * period])


def test_time_warp_memory_is_linear(takes):
    base, style = takes
    warp, peak = _traced_peak(lambda: time_warp(base, style))
    assert peak < 64e6, f"time warp traced {peak / 1e6:.0f} MB"
    assert len(warp.style_time) == base.num_frames
    assert np.all(np.diff(warp.style_time) >= 0)
    assert warp.style_time[0] == pytest.approx(0.0, abs=2.0)
    assert warp.style_time[-1] == pytest.approx(style.num_frames - 1, abs=2.0)


def test_long_transfer_keeps_the_base_in_bounded_memory(takes, long_transfer):
    base, style = takes
    result, peak = long_transfer
    assert peak < 400e6, f"the transfer traced {peak / 1e6:.0f} MB for 2 x {FRAMES} frames"
    motion, report = result.motion, result.report
    assert motion.num_frames == base.num_frames and motion.frame_time == base.frame_time
    assert np.all(np.isfinite(motion.rotations)) and np.all(np.isfinite(motion.translations))
    height = body_height(base)
    deviation = np.linalg.norm(ground_path(motion) - ground_path(base), axis=-1).max()
    assert deviation < 1e-9 * height
    assert report["bone_length"]["max_relative_error"] < 1e-9
    # The style is really transferred: the result's posture moves towards the style's.
    assert report["posture"]["ratio"] < 1.0


def test_transfer_memory_grows_linearly_with_length(takes, long_transfer):
    base, style = takes
    half = FRAMES // 2
    _, small = _traced_peak(lambda: transfer(base[:half], style[: int(half * 1.1)]))
    _, large = long_transfer
    # Linear: twice the frames, about twice the memory; a quadratic step would give four.
    assert large / small < 2.6, f"{half} frames: {small / 1e6:.0f} MB, {FRAMES}: {large / 1e6:.0f} MB"
