"""``stylecomp info`` and ``stylecomp convert`` as a user runs them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from bvh_fixtures import SMALL

from stylecomp.cli import main
from stylecomp.core.kinematics import world_positions
from stylecomp.core.trajectory import body_height
from stylecomp.io.bvh import read_bvh


@pytest.fixture
def small(tmp_path):
    path = tmp_path / "small.bvh"
    path.write_text(SMALL)
    return path


@pytest.fixture
def broken(tmp_path):
    path = tmp_path / "broken.bvh"
    path.write_text(SMALL.replace("Frames: 3", "Frames: abc"))
    return path


# ------------------------------------------------------------------------- info


def test_info_json_matches_the_clip(bvh_path, capsys):
    assert main(["info", "--json", str(bvh_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1
    info = json.loads(out[0])
    clip = read_bvh(bvh_path)
    assert info["file"] == str(bvh_path)
    assert info["joints"] == clip.skeleton.num_joints
    assert info["channels"] == clip.skeleton.num_channels
    assert info["frames"] == clip.num_frames
    assert info["frame_time"] == clip.frame_time
    assert info["fps"] == pytest.approx(1 / clip.frame_time)
    assert info["duration"] == pytest.approx((clip.num_frames - 1) * clip.frame_time)
    assert info["translation_joint"] in clip.skeleton.names
    assert info["height"] > 0


def test_info_text_for_the_small_clip(small, capsys):
    assert main(["info", str(small)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == str(small)
    fields = dict(line.split(None, 1) for line in lines[1:])
    assert fields == {
        "joints": "4 (2 End Sites)",
        "channels": "15",
        "frames": "3",
        "fps": "30.00003 (frame time 0.0333333 s)",
        "duration": "0.067 s",
        "translation": "Hips",
        "up": "y (detected)",
        "height": "25 file units",  # head End Site at 17 down to the leg's End Site at -8
    }


def test_info_bandai_translation_joint_is_hips(mocap_dir, capsys):
    main(["info", "--json", str(mocap_dir / "bandai1_walk_normal_001.bvh")])
    info = json.loads(capsys.readouterr().out)
    assert info["translation_joint"] == "Hips" and info["frame_time"] == 0.0333333


def test_info_reports_good_files_despite_bad_ones(small, broken, tmp_path, capsys):
    missing = tmp_path / "missing.bvh"
    status = main(["info", "--json", str(small), str(broken), str(missing), str(small)])
    assert status == 2
    captured = capsys.readouterr()
    records = [json.loads(line) for line in captured.out.splitlines()]
    assert [r["file"] for r in records] == [str(small), str(broken), str(missing), str(small)]
    assert records[0]["frames"] == 3 and records[3]["frames"] == 3
    assert records[1]["error"] == f"{broken}:31:9: expected a whole number after 'Frames:', found 'abc'"
    assert records[2]["error"] == f"{missing}: No such file or directory"
    errors = captured.err.splitlines()
    assert errors == [f"stylecomp: error: {records[1]['error']}", f"stylecomp: error: {records[2]['error']}"]


def test_info_text_with_a_bad_file(small, broken, capsys):
    assert main(["info", str(broken), str(small)]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith(str(small))
    assert (
        captured.err
        == f"stylecomp: error: {broken}:31:9: expected a whole number after 'Frames:', found 'abc'\n"
    )


def test_info_all_good_exits_zero(small, capsys):
    assert main(["info", str(small), str(small)]) == 0
    assert capsys.readouterr().out.count("translation") == 2


# ------------------------------------------------------------------------- convert


def test_convert_keeps_joint_positions(bvh_path, tmp_path, capsys):
    out = tmp_path / "out.bvh"
    assert main(["convert", str(bvh_path), str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: ")
    before, after = read_bvh(bvh_path), read_bvh(out)
    assert after.skeleton.names == before.skeleton.names
    assert after.skeleton.channels == before.skeleton.channels
    assert after.frame_time == before.frame_time
    a, b = before.to_motion(), after.to_motion()
    tolerance = 1e-6 * body_height(a)
    np.testing.assert_allclose(
        world_positions(b, end_sites=True), world_positions(a, end_sites=True), atol=tolerance, rtol=0
    )


def test_convert_resamples(mocap_dir, tmp_path, capsys):
    src = mocap_dir / "bandai1_walk_normal_001.bvh"
    out = tmp_path / "half.bvh"
    assert main(["convert", str(src), str(out), "--fps", "15"]) == 0
    before, after = read_bvh(src).to_motion(), read_bvh(out).to_motion()
    assert after.frame_time == 1 / 15
    # Frames up to and including the original's last instant: 194 frames of 0.0333333 s are
    # a hair under 97 of 1/15 s, and still 98 frames (before issue 14: 97, the end dropped).
    n = after.num_frames
    assert n == 98
    np.testing.assert_allclose(world_positions(after[-1]), world_positions(before[-1]), atol=1e-9)
    # 15 fps frame k is (almost exactly) 30 fps frame 2k.
    np.testing.assert_allclose(
        world_positions(after), world_positions(before)[: 2 * n : 2], atol=1e-3 * body_height(before)
    )
    assert f"{after.num_frames} frames at 15 fps" in capsys.readouterr().out


def test_convert_decimals_rounds(small, tmp_path):
    out = tmp_path / "r.bvh"
    assert main(["convert", str(small), str(out), "--decimals", "3"]) == 0
    np.testing.assert_allclose(read_bvh(out).values, read_bvh(small).values, atol=5e-4)


def test_convert_refuses_to_overwrite_its_input(small, tmp_path, capsys):
    link = tmp_path / "link.bvh"
    link.symlink_to(small)
    for target in (small, link, tmp_path / "." / "small.bvh"):
        assert main(["convert", str(small), str(target)]) == 2
        assert "refusing to overwrite the input file" in capsys.readouterr().err
    assert small.read_text() == SMALL


@pytest.mark.parametrize("fps", ["0", "-30", "nan", "inf"])
def test_convert_rejects_bad_fps(small, tmp_path, capsys, fps):
    assert main(["convert", str(small), str(tmp_path / "o.bvh"), "--fps", fps]) == 2
    assert capsys.readouterr().err.startswith("stylecomp: error: --fps must be a positive number")
    assert not (tmp_path / "o.bvh").exists()


def test_convert_bad_input_is_one_line_and_writes_nothing(broken, tmp_path, capsys):
    out = tmp_path / "o.bvh"
    assert main(["convert", str(broken), str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"stylecomp: error: {broken}:31:9: expected a whole number after 'Frames:', found 'abc'\n"
    assert not out.exists()


def test_convert_missing_input_and_folder(small, tmp_path, capsys):
    assert main(["convert", str(tmp_path / "nope.bvh"), str(tmp_path / "o.bvh")]) == 2
    assert "No such file or directory" in capsys.readouterr().err
    assert main(["convert", str(small), str(tmp_path / "no" / "o.bvh")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_commands_run_as_a_program_without_a_traceback(broken, small, tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    for argv in (["info", str(broken), str(small)], ["convert", str(broken), str(tmp_path / "o.bvh")]):
        done = subprocess.run(
            [sys.executable, "-m", "stylecomp", *argv], capture_output=True, text=True, env=env, timeout=120
        )
        assert done.returncode == 2
        assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1
