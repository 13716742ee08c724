"""A style on another rig at another frame rate is resampled before it is retargeted.

The retargeting solves each frame's rotations from positions; a bone whose twist about itself
the source does not fix may turn a long way between two frames where the arms move fast (the
angry Bandai-Namco walk put onto CMU's skeleton: its collar and elbows). Resampled after the
retargeting, those turns swung the points below them through poses the clip never has, and a
CMU walk given the angry walk's style bent a shoulder 20 degrees past both clips.
"""

from __future__ import annotations

from stylecomp.core.bends import bend_excess, bend_plan
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.solve import style_onto_base
from stylecomp.retarget.up import resolve_up


def test_a_style_at_another_rate_is_retargeted_at_the_bases(mocap_dir):
    base = load_motion(mocap_dir / "cmu_131_01.bvh")  # 120 fps
    style = load_motion(mocap_dir / "bandai1_walk_angry_001.bvh")  # 30 fps
    moved, retargeted = style_onto_base(base, style, resolve_up("auto", base), resolve_up("auto", style))
    assert abs(moved.fps - base.fps) < 1e-3 * base.fps
    assert "style clip resampled from 30 to 120 fps" in retargeted.notes
    # the clip's duration kept to a frame
    assert abs(moved.duration - style.duration) <= moved.frame_time
    keep = [n for n in retargeted.free if n in base.skeleton.names] or None
    live = LiveTransfer(decompose_pair(base, moved), TransferSettings(keep_base=keep))
    plan = bend_plan(base)
    for amount in (0.5, 1.0):
        past = bend_excess(live.evaluate(amount), [base, moved], plan=plan)
        assert past["degrees"] <= 10.0, (amount, past["joint"], past["degrees"])
    # the shoulder the resampling used to bend stays within too
    assert bend_excess(live.evaluate(1.0), [base, moved], plan=plan)["per_joint"]["RightShoulder"] <= 10.0
