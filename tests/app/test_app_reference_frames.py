"""The editor and a file that starts with a reference pose (a cgspeed CMU T-pose frame): the
clip opens without it, the status bar says so, and an export writes it back at the front,
byte for byte what ``stylecomp transfer`` writes for the same files."""

from __future__ import annotations

import numpy as np
from app_support import SNEAK, WALK, xcb  # noqa: F401

from stylecomp import cli
from stylecomp.core.motion import Motion
from stylecomp.io.bvh import load_motion, save_motion


def _with_tpose(source, target) -> None:
    m = load_motion(source)
    rot = np.concatenate([np.tile([0.0, 0.0, 0.0, 1.0], (1, m.skeleton.num_joints, 1)), m.rotations])
    trans = np.concatenate([m.translations[:1].round(), m.translations])
    save_motion(target, Motion(m.skeleton, m.frame_time, rot, trans))


def _frame_lines(path) -> list[str]:
    text = path.read_text()
    return text[text.index("Frame Time") :].splitlines()[1:]


def test_a_reference_pose_is_left_out_and_written_back_on_export(window, tmp_path):
    walk, sneak = tmp_path / "walk_ref.bvh", tmp_path / "sneak_ref.bvh"
    _with_tpose(WALK, walk)
    _with_tpose(SNEAK, sneak)
    assert window.guard(window.open_files, [walk, sneak])
    window.wait_for_fit()
    session = window.session
    assert session.motion("a").num_frames == load_motion(WALK).num_frames  # the motion only
    assert session.reference_frames("a") == 1 and session.reference_frames("b") == 1
    said = window.statusBar().currentMessage()
    assert said.startswith("walk_ref.bvh and sneak_ref.bvh: frame 1 is a reference pose, not motion")
    assert said.endswith("written back on export") and "\n" not in said
    ours, theirs = tmp_path / "editor.bvh", tmp_path / "cli.bvh"
    assert window.export("a_gets_b", ours, wait=True)
    ticked = ",".join(str(i) for i in session.ticked)
    args = ["transfer", str(walk), str(sneak), "-o", str(theirs), "--components", ticked, "-k", "5"]
    assert cli.main(args + ["--seed", "0"]) == 0
    assert _frame_lines(ours)[0] == _frame_lines(walk)[0]
    assert ours.read_text() == theirs.read_text()
