"""Gait-phase alignment: every base frame meets the style frame at the same point of the same
leg's step, the style's cycles looped when it has fewer (stylecomp/core/phase.py)."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_gait import gait

from stylecomp.core.dtw import time_warp
from stylecomp.core.phase import cyclic_share, gait_phase, phase_warp
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, align_clips, decompose_pair


def _phase_error(
    warp, base_cycle: float, style_cycle: float, style_phase0: float, fps: float = 30.0
) -> np.ndarray:
    """Per base frame, the style's true gait phase at the aligned frame minus the base's, in
    cycles, wrapped to [-0.5, 0.5)."""
    t = np.arange(len(warp.style_time)) / fps
    base = t / base_cycle
    style = warp.style_time / fps / style_cycle + style_phase0
    return (style - base + 0.5) % 1.0 - 0.5


def test_clips_with_different_step_counts_meet_at_the_same_point_of_the_step():
    base = gait(0.0, frames=180)  # 6 cycles
    style = gait(1.0, frames=75, cycle_s=1.2, phase0=0.3)  # under 2 cycles, slower
    warp = phase_warp(base, style)
    assert warp is not None and warp.dof.startswith("phase:")
    assert "looped" in warp.note
    error = _phase_error(warp, 1.0, 1.2, 0.3)
    # Left steps meet left steps (an error of half a cycle would be the other leg's).
    assert np.abs(error).max() < 0.05
    assert 0.0 <= warp.style_time.min() and warp.style_time.max() <= style.num_frames - 1
    # The style never stands still: it plays at the base's cadence except where a cycle loops.
    step = np.diff(warp.style_time)
    forward = step[step > 0]
    assert np.mean(step > 0) > 0.9 and np.all(forward > 0.5)


def test_a_longer_style_is_played_in_its_own_cycles_without_looping():
    base = gait(0.0, frames=60, cycle_s=0.8)
    style = gait(1.0, frames=240, cycle_s=1.1, phase0=0.6)
    warp = phase_warp(base, style)
    assert warp.note is None
    assert np.all(np.diff(warp.style_time) > 0)
    assert np.abs(_phase_error(warp, 0.8, 1.1, 0.6)).max() < 0.05


def test_a_clip_aligned_with_itself_is_the_identity():
    walk = gait(0.0, frames=150)
    warp = phase_warp(walk, walk)
    np.testing.assert_allclose(warp.style_time, np.arange(150), atol=1e-9)


def test_no_clear_cycle_falls_back_to_dtw():
    walk = gait(0.0, frames=90)
    still = walk[np.zeros(60, dtype=int)]  # a held pose: no steps
    assert gait_phase(still) is None and phase_warp(walk, still) is None
    settings = TransferSettings()
    assert align_clips(walk, still, settings).dof.startswith("auto:")
    # The user's choices: DTW on request, on a DOF, or in a band.
    sneak = gait(1.0, frames=75, phase0=0.3)
    assert align_clips(walk, sneak, settings).dof.startswith("phase:")
    assert align_clips(walk, sneak, TransferSettings(align="dtw")).dof.startswith("auto:")
    assert (
        align_clips(walk, sneak, TransferSettings(warp_dof="LeftUpLeg.Xrotation")).dof
        == "LeftUpLeg.Xrotation"
    )
    from stylecomp.core.errors import StylecompError

    with pytest.raises(StylecompError, match="phase alignment needs"):
        align_clips(walk, still, TransferSettings(align="phase"))


def test_phase_alignment_holds_the_style_still_less_than_dtw_and_adds_less_jerk():
    base = gait(0.0, frames=180)
    style = gait(1.0, frames=75, cycle_s=1.2, phase0=0.3)
    dtw = time_warp(base, style)
    phase = phase_warp(base, style)
    held = [np.mean(np.diff(w.style_time) < 0.2) for w in (dtw, phase)]
    assert held[1] < held[0]
    d = decompose_pair(base, style)
    jerks = [
        LiveTransfer(d, TransferSettings(components=[0, 1, 2], align=a)).result().report["jerk"]["ratio"]
        for a in ("dtw", "phase")
    ]
    assert jerks[1] <= jerks[0] + 1e-9


def test_the_gait_cycle_share_of_sources():
    walk = gait(0.0, frames=150)
    phase = gait_phase(walk)
    t = np.arange(150)
    cyclic = np.sin(2 * np.pi * phase.phase + 0.4)
    drift = np.linspace(-1.0, 1.0, 150)
    share = cyclic_share(
        np.stack([cyclic, drift, np.cos(4 * np.pi * phase.phase) + 0.01 * (t % 7)], axis=1), phase
    )
    assert share[0] > 0.99 and share[1] < 0.2 and share[2] > 0.9
