"""A reference pose before the motion (a cgspeed CMU file's T-pose frame, a Kinect recording's
frame of zeros) is not motion: found, left out of the transfer, written back as it was.

* No shared clip or bundled sample starts with one (nothing is cut from real motion).
* A T-pose, a held T-pose and a frame of zeros before real clips are found.
* ``stylecomp transfer`` (two clips, ``--both``, ``--neutral``) on such files writes the
  reference frame's line exactly as the base file has it, and after it the transfer of the
  clips without their reference frames; the report counts the whole file's frames.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from stylecomp.cli import main
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.reference import reference_frames
from stylecomp.io.bvh import load_motion, save_motion


def test_no_real_clip_starts_with_a_reference_pose(bvh_path):
    assert reference_frames(load_motion(bvh_path)) == 0


def _before(motion: Motion, kind: str = "tpose", count: int = 1) -> Motion:
    """``motion`` with ``count`` reference frames before it: the rest pose (a T-pose on the
    rigs that have one) at the first frame's place, or every channel zero."""
    j = motion.skeleton.num_joints
    rot = np.tile([0.0, 0.0, 0.0, 1.0], (count, j, 1))
    trans = np.repeat(motion.translations[:1].round(), count, axis=0)
    if kind == "zeros":
        trans = np.zeros_like(trans)
        trans[:, 1:] = motion.skeleton.offsets[1:]
    return Motion(
        motion.skeleton,
        motion.frame_time,
        np.concatenate([rot, motion.rotations]),
        np.concatenate([trans, motion.translations]),
    )


@pytest.mark.parametrize("kind, count", [("tpose", 1), ("tpose", 3), ("zeros", 1)])
def test_a_reference_pose_before_real_motion_is_found(bvh_path, kind, count):
    motion = load_motion(bvh_path)
    assert reference_frames(_before(motion, kind, count)) == count


def test_a_clip_that_jumps_only_later_has_none(mocap_dir):
    # a jump as large as the T-pose's in the middle of the motion: a cut, not a reference pose
    walk = load_motion(mocap_dir / "bandai1_walk_normal_001.bvh")
    cut = Motion(
        walk.skeleton,
        walk.frame_time,
        np.concatenate([walk.rotations[:3], _before(walk[3:]).rotations]),
        np.concatenate([walk.translations[:3], _before(walk[3:]).translations]),
    )
    assert reference_frames(cut) == 0


def _frame_lines(path) -> list[str]:
    text = path.read_text()
    return text[text.index("Frame Time") :].splitlines()[1:]


@pytest.fixture
def with_reference_files(mocap_dir, tmp_path):
    names = ("walk_normal", "walk_old", "run_normal")
    files = {}
    for n in names:
        motion = load_motion(mocap_dir / f"bandai1_{n}_001.bvh")
        plain, ref = tmp_path / f"{n}.bvh", tmp_path / f"{n}_ref.bvh"
        save_motion(plain, motion)
        save_motion(ref, _before(motion))
        files[n] = (plain, ref)
    return files


def test_cli_leaves_the_reference_out_and_writes_it_back(with_reference_files, tmp_path, capsys):
    (base, base_ref), (style, style_ref) = (
        with_reference_files["walk_normal"],
        with_reference_files["walk_old"],
    )
    plain, out, back, report = (tmp_path / f"{n}.bvh" for n in ("plain", "out", "back", "report"))
    assert main(["transfer", str(base), str(style), "-o", str(plain)]) == 0
    args = ["transfer", str(base_ref), str(style_ref), "-o", str(out), "--both", str(back)]
    assert main(args + ["--report", str(report)]) == 0
    printed = capsys.readouterr().out
    assert f"{base_ref.name}: frame 1 is a reference pose" in printed
    assert f"{style_ref.name}: frame 1 is a reference pose" in printed
    # the reference frame's line as the base file has it, then the transfer without it
    assert _frame_lines(out)[0] == _frame_lines(base_ref)[0]
    assert _frame_lines(back)[0] == _frame_lines(style_ref)[0]
    got, want = load_motion(out), load_motion(plain)
    assert got.num_frames == want.num_frames + 1
    np.testing.assert_allclose(world_positions(got[1:]), world_positions(want), atol=1e-9)
    first = json.loads(report.read_text())["results"][0]
    assert first["frames"] == {"base": got.num_frames, "result": got.num_frames, "kept": True, "reference": 1}


def test_cli_neutral_leaves_every_clips_reference_out(with_reference_files, tmp_path, capsys):
    files = with_reference_files
    plain, out = tmp_path / "plain.bvh", tmp_path / "out.bvh"
    run, old, normal = files["run_normal"], files["walk_old"], files["walk_normal"]
    assert main(["transfer", str(run[0]), str(old[0]), "--neutral", str(normal[0]), "-o", str(plain)]) == 0
    assert main(["transfer", str(run[1]), str(old[1]), "--neutral", str(normal[1]), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.count("a reference pose") == 3
    assert _frame_lines(out)[0] == _frame_lines(run[1])[0]
    got, want = load_motion(out), load_motion(plain)
    np.testing.assert_allclose(world_positions(got[1:]), world_positions(want), atol=1e-9)


def test_a_batch_job_writes_what_the_command_line_writes(with_reference_files, tmp_path):
    from stylecomp.batch.settings import job_settings
    from stylecomp.batch.work import pack, run_job

    (_, base), (_, style) = with_reference_files["walk_normal"], with_reference_files["walk_old"]
    out = tmp_path / "out.bvh"
    assert main(["transfer", str(base), str(style), "-o", str(out)]) == 0
    job = run_job(pack(base.read_bytes()), pack(style.read_bytes()), base.name, style.name, job_settings())
    assert job["status"] == "ok", job["message"]
    assert job["bvh"] == out.read_text()
    assert job["report"]["frames"]["reference"] == 1
