"""Writing BVH: lossless round trips, the standard layout, and atomic replacement."""

from __future__ import annotations

import os
import re
import stat

import numpy as np
import pytest
from bvh_fixtures import SMALL, SMALL_POSITIONS, deep_chain

import stylecomp.io.bvh as bvh_module
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.skeleton import Skeleton
from stylecomp.io.bvh import BVHError, BVHFile, format_bvh, parse_bvh, read_bvh, save_motion, write_bvh

KEYWORDS = {"HIERARCHY", "ROOT", "JOINT", "End", "OFFSET", "CHANNELS", "{", "}", "MOTION", "Frames:", "Frame"}
FIXED_POINT = re.compile(r"-?[0-9]+\.[0-9]+")


def assert_same_layout(a: BVHFile, b: BVHFile) -> None:
    sa, sb = a.skeleton, b.skeleton
    assert sa.names == sb.names
    np.testing.assert_array_equal(sa.parents, sb.parents)
    assert sa.channels == sb.channels
    np.testing.assert_array_equal(sa.offsets, sb.offsets)
    np.testing.assert_array_equal(sa.end_parents, sb.end_parents)
    np.testing.assert_array_equal(sa.end_offsets, sb.end_offsets)
    assert a.frame_time == b.frame_time


def test_every_clip_round_trips(bvh_path, tmp_path):
    clip = read_bvh(bvh_path)
    out = tmp_path / "out.bvh"
    write_bvh(out, clip)
    again = read_bvh(out)
    assert_same_layout(clip, again)
    # The brief asks for 1e-6 (relative 1e-9 for large values); the writer is exact.
    np.testing.assert_allclose(again.values, clip.values, rtol=1e-9, atol=1e-6)
    np.testing.assert_array_equal(again.values, clip.values)


def test_every_clip_written_in_the_standard_layout(bvh_path):
    text = format_bvh(read_bvh(bvh_path))
    lines = text.split("\n")
    assert text.endswith("\n") and "\r" not in text
    motion = lines.index("MOTION")
    for line in lines[:motion]:
        assert line.strip().split()[0] in KEYWORDS
        assert line == line.rstrip() and re.fullmatch(r"\t*\S.*", line)  # tab indented
        if line.strip().startswith(("OFFSET", "CHANNELS")) or line.strip().startswith("End"):
            assert line.strip().split()[0] in {"OFFSET", "CHANNELS", "End"}
    assert re.fullmatch(r"Frames: \d+", lines[motion + 1])
    assert re.fullmatch(r"Frame Time: \d+\.\d+", lines[motion + 2])
    numbers = " ".join(lines[motion + 3 :]).split()
    assert all(FIXED_POINT.fullmatch(n) for n in numbers)  # no exponents, no nan


def test_small_clip_written_text_is_standard():
    text = format_bvh(parse_bvh(SMALL))
    assert text.startswith(
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.0 0.0 0.0\n\tCHANNELS 6 Xposition "
        "Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Spine\n"
    )
    assert "\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0.0 2.0 0.0\n\t\t\t}\n" in text
    assert "MOTION\nFrames: 3\nFrame Time: 0.0333333\n0.0 0.0" in text


@pytest.mark.parametrize(
    "value",
    [
        1.87007e-05,
        5e-324,
        1e-300,
        1.5e16,
        1.7976931348623157e308,
        -0.0,
        0.1 + 0.2,
        123456789.123456789,
        -7.5e-7,
    ],
)
def test_extreme_values_written_fixed_point_and_exact(value):
    clip = parse_bvh(SMALL)
    clip.values[1, 4] = value
    text = format_bvh(clip)
    row = text.split("\n")[-3].split()
    assert "e" not in row[4].lower()
    again = parse_bvh(text).values[1, 4]
    assert again == value and np.signbit(again) == np.signbit(value)


def test_frame_time_written_so_it_reads_back_exactly():
    for frame_time in (1 / 120, 0.0083333, 1 / 30, 1e-5, 1 / 23.976):
        clip = parse_bvh(SMALL)
        clip.frame_time = frame_time
        line = [ln for ln in format_bvh(clip).split("\n") if ln.startswith("Frame Time")][0]
        assert "e" not in line.split()[-1]
        assert parse_bvh(format_bvh(clip)).frame_time == frame_time


def test_write_motion_keeps_positions(tmp_path):
    motion = parse_bvh(SMALL).to_motion()
    write_bvh(tmp_path / "m.bvh", motion)
    again = read_bvh(tmp_path / "m.bvh").to_motion()
    np.testing.assert_allclose(world_positions(again, end_sites=True), SMALL_POSITIONS, atol=1e-9)


def test_save_motion_with_reference_writes_back_the_files_angles(mocap_dir, tmp_path):
    clip = read_bvh(mocap_dir / "cmu_131_01.bvh")
    save_motion(tmp_path / "c.bvh", clip.to_motion(), reference=clip.values)
    np.testing.assert_allclose(read_bvh(tmp_path / "c.bvh").values, clip.values, atol=1e-6)


def test_breadth_first_skeleton_written_in_hierarchy_order():
    # Joint order (0 root, 1 a, 2 b, 3 a's child) is valid (parents[i] < i) but not depth
    # first; BVH columns must follow the hierarchy, so the writer reorders them.
    sk = Skeleton(
        ["root", "a", "b", "a1"],
        [-1, 0, 0, 1],
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
        [("Zrotation",), ("Zrotation",), ("Xrotation",), ("Yrotation",)],
        [3],
        [[0, 0, 2]],
    )
    values = np.array([[10.0, 20.0, 30.0, 40.0], [11.0, 21.0, 31.0, 41.0]])
    clip = BVHFile(sk, 0.1, values)
    again = parse_bvh(format_bvh(clip))
    assert again.skeleton.names == ["root", "a", "a1", "b"]
    np.testing.assert_array_equal(again.values, values[:, [0, 1, 3, 2]])
    before = world_positions(clip.to_motion(), end_sites=True)
    after = world_positions(again.to_motion(), end_sites=True)
    np.testing.assert_allclose(after, before[:, [0, 1, 3, 2, 4]], atol=1e-12)


def test_end_sites_on_inner_joints_round_trip():
    text = SMALL.replace(
        "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Head",
        "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n"
        "\t\t\tOFFSET 1 2 3\n\t\t}\n\t\tJOINT Head",
    )
    clip = parse_bvh(text)
    assert len(clip.skeleton.end_parents) == 3
    again = parse_bvh(format_bvh(clip))
    assert_same_layout(clip, again)


def test_deep_chain_writes_and_reads_back():
    clip = parse_bvh(deep_chain(5000))
    text = format_bvh(clip)
    assert len(text) < 2_000_000  # indentation is capped, not one tab per level
    assert_same_layout(clip, parse_bvh(text))


def test_decimals_rounds_computed_values():
    clip = parse_bvh(SMALL)
    clip.values[1, 4] = 1 / 3
    text = format_bvh(clip, decimals=6)
    assert " 0.333333 " in text
    assert parse_bvh(text).values[1, 3] == 90.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values_are_refused_and_nothing_written(tmp_path, bad):
    clip = parse_bvh(SMALL)
    clip.values[2, 5] = bad
    out = tmp_path / "out.bvh"
    with pytest.raises(BVHError, match=r"out\.bvh: cannot write frame 2, channel Hips\.Yrotation"):
        write_bvh(out, clip)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["", " padded", "two\nlines", "nul\0"])
def test_names_bvh_cannot_hold_are_refused(name):
    clip = parse_bvh(SMALL)
    clip.skeleton.names[1] = name
    with pytest.raises(BVHError, match="cannot be written"):
        format_bvh(clip)


def test_failed_write_leaves_the_existing_file_intact(tmp_path, monkeypatch):
    out = tmp_path / "keep.bvh"
    out.write_text("original")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(bvh_module.os, "replace", broken_replace)
    with pytest.raises(OSError):
        write_bvh(out, parse_bvh(SMALL))
    assert out.read_text() == "original"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.bvh"]  # no temp file left


def test_write_replaces_and_leaves_no_temp_file(tmp_path):
    out = tmp_path / "a.bvh"
    out.write_text("old")
    os.chmod(out, 0o640)
    write_bvh(out, parse_bvh(SMALL))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bvh"]
    assert stat.S_IMODE(out.stat().st_mode) == 0o640  # an existing file keeps its mode
    assert read_bvh(out).values.shape == (3, 15)


def test_new_file_gets_umask_permissions(tmp_path):
    old = os.umask(0o027)
    try:
        write_bvh(tmp_path / "n.bvh", parse_bvh(SMALL))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "n.bvh").stat().st_mode) == 0o640


def test_write_through_a_symlink_replaces_its_target(tmp_path):
    real = tmp_path / "real.bvh"
    real.write_text("old")
    link = tmp_path / "link.bvh"
    link.symlink_to(real)
    write_bvh(link, parse_bvh(SMALL))
    assert link.is_symlink() and read_bvh(real).values.shape == (3, 15)


def test_write_into_missing_folder_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_bvh(tmp_path / "nope" / "x.bvh", parse_bvh(SMALL))


def test_motion_of_a_read_clip_round_trips_in_layout(mocap_dir, tmp_path):
    clip = read_bvh(mocap_dir / "bandai1_dash_normal_001.bvh")
    motion = clip.to_motion()
    write_bvh(tmp_path / "m.bvh", motion)
    again = read_bvh(tmp_path / "m.bvh")
    assert_same_layout(clip, again)
    np.testing.assert_allclose(world_positions(again.to_motion()), world_positions(motion), atol=1e-6)


def test_write_motion_equals_writing_its_channels():
    motion = parse_bvh(SMALL).to_motion()
    assert format_bvh(motion) == format_bvh(BVHFile(motion.skeleton, motion.frame_time, motion.to_channels()))
    assert isinstance(motion, Motion)
