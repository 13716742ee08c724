"""The editor's one-frame path where the frame depends on the whole clip.

While the slider is dragged the editor asks for the frame on screen at each new amount
(``LiveTransfer.points(amount, frames=[k])``) and, once the drag pauses, for the whole clip at
the last amount. Where the frame's result depends on every frame of the clip (CMU 131's feet
stay planted across it, so its contacts reach from end to end), the one-frame path evaluates
the whole clip, once, and the whole clip asked for next at that amount is the one remembered;
where it depends on a stretch (a Bandai-Namco walk's frame), only that stretch is solved.
Either way the frame is the whole clip's result there, and only the frames asked for are
turned into points.
"""

from __future__ import annotations

import numpy as np
import pytest
from paths import MOCAP_DIR

from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion


def _live(a: str, b: str) -> LiveTransfer:
    paths = [MOCAP_DIR / f"{name}.bvh" for name in (a, b)]
    for path in paths:
        if not path.is_file():
            pytest.skip(f"{path.name} absent")
    return LiveTransfer(decompose_pair(*(load_motion(p)[:300] for p in paths)), TransferSettings())


def test_a_frame_that_depends_on_the_whole_clip_leaves_the_whole_clip_remembered():
    live = _live("cmu_131_01", "cmu_131_02")
    frame = np.array([150])
    assert live._support(frame) == slice(0, live.base.num_frames)  # the contacts reach end to end
    got = live.points(0.7, frames=frame)
    # The whole clip at this amount is at hand: the complete after a drag solves nothing.
    assert live._last[0] == 0.7
    motion = live._last[1]
    assert live.evaluate(0.7) is motion
    whole = live.points(0.7)
    np.testing.assert_array_equal(live.points(0.7, frames=[7, 150]), whole[[7, 150]])
    np.testing.assert_array_equal(got, whole[frame])
    fresh = _live("cmu_131_01", "cmu_131_02").points(0.7)  # the whole clip, asked for first
    np.testing.assert_allclose(whole, fresh, rtol=0, atol=1e-9)


def test_a_frame_that_depends_on_a_stretch_solves_only_the_stretch():
    live = _live("bandai1_walk_proud_001", "bandai1_walk_old_001")
    frame = np.array([150])
    span = live._support(frame)
    assert span.stop - span.start < live.base.num_frames
    got = live.points(0.7, frames=frame)
    assert getattr(live, "_last", None) is None  # nothing of the whole clip was evaluated
    np.testing.assert_allclose(got, live.points(0.7)[frame], rtol=0, atol=1e-9)
