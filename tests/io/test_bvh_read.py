"""Reading BVH: every real clip, the file layout kept, and the dialects real files use."""

from __future__ import annotations

import re

import numpy as np
import pytest
from bvh_fixtures import SMALL, SMALL_POSITIONS, SMALL_VALUES, deep_chain

from stylecomp.core.kinematics import world_positions
from stylecomp.io.bvh import BVHError, BVHFile, load_motion, parse_bvh, read_bvh


def _header(path) -> tuple[int, str]:
    """Frames and the frame-time token as the file writes them (a regex, not our parser)."""
    text = path.read_text(encoding="utf-8-sig")
    frames = int(re.search(r"Frames:\s*(\d+)", text).group(1))
    frame_time = re.search(r"Frame Time:\s*(\S+)", text).group(1)
    return frames, frame_time


def test_every_clip_reads_with_its_declared_shape(bvh_path):
    clip = read_bvh(bvh_path)
    frames, frame_time = _header(bvh_path)
    sk = clip.skeleton
    assert clip.values.shape == (frames, sk.num_channels)
    assert clip.frame_time == float(frame_time)  # exact, never rounded to an integer fps
    assert np.isfinite(clip.values).all()
    text = bvh_path.read_text(encoding="utf-8-sig")
    assert sk.num_joints == len(re.findall(r"^\s*(?:ROOT|JOINT)\s", text, re.M | re.I))
    assert len(sk.end_parents) == len(re.findall(r"^\s*End\s+Site", text, re.M | re.I))
    motion = clip.to_motion()
    assert motion.num_frames == frames
    assert np.isfinite(world_positions(motion)).all()


def test_first_frame_values_are_the_files_numbers(bvh_path):
    text = bvh_path.read_text(encoding="utf-8-sig")
    first = text.splitlines()[
        [i for i, line in enumerate(text.splitlines()) if line.strip().lower().startswith("frame time")][0]
        + 1
    ]
    np.testing.assert_array_equal(read_bvh(bvh_path).values[0], [float(v) for v in first.split()])


def test_bandai_layout_is_kept(mocap_dir):
    clip = read_bvh(mocap_dir / "bandai1_dash_normal_001.bvh")
    sk = clip.skeleton
    assert sk.names[:2] == ["joint_Root", "Hips"] and sk.parents[1] == 0
    assert all(
        c == ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
        for c in sk.channels
    )
    assert clip.frame_time == 0.0333333
    head_end = list(sk.end_parents).index(sk.index("Head"))
    np.testing.assert_array_equal(sk.end_offsets[head_end], [10, 0, 0])
    np.testing.assert_array_equal(sk.offsets[1], [0.0408292, 93.9915, 0.0639531])


def test_cmu_layout_is_kept(mocap_dir):
    clip = read_bvh(mocap_dir / "cmu_131_01.bvh")
    sk = clip.skeleton
    assert clip.frame_time == 0.0083333  # written '.0083333'; 1/120 would be 0.008333...
    assert sk.channels[0] == ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
    orders = {sk.rotation_order(j) for j in range(1, sk.num_joints)}
    assert orders == {"ZYX", "ZXY"}  # two rotation orders in one file
    assert np.all(sk.offsets[sk.index("LHipJoint")] == 0)  # a zero-length bone
    assert clip.values[0, 0] == 5.23


def test_small_clip_positions_by_hand():
    motion = parse_bvh(SMALL).to_motion()
    np.testing.assert_allclose(world_positions(motion, end_sites=True), SMALL_POSITIONS, atol=1e-12)


def test_load_motion_reads_a_file(tmp_path):
    path = tmp_path / "small.bvh"
    path.write_text(SMALL)
    motion = load_motion(path)
    np.testing.assert_allclose(world_positions(motion, end_sites=True), SMALL_POSITIONS, atol=1e-12)


# ----------------------------------------------------------------- accepted dialects


def _same(a: BVHFile, b: BVHFile) -> None:
    assert a.skeleton.names == b.skeleton.names
    np.testing.assert_array_equal(a.skeleton.parents, b.skeleton.parents)
    np.testing.assert_array_equal(a.skeleton.offsets, b.skeleton.offsets)
    assert a.skeleton.channels == b.skeleton.channels
    np.testing.assert_array_equal(a.skeleton.end_parents, b.skeleton.end_parents)
    np.testing.assert_array_equal(a.skeleton.end_offsets, b.skeleton.end_offsets)
    assert a.frame_time == b.frame_time
    np.testing.assert_array_equal(a.values, b.values)


def _blank_lines_everywhere(text: str) -> str:
    return "\n\n".join(text.splitlines()) + "\n\n\n"


DIALECTS = {
    "crlf": lambda t: t.replace("\n", "\r\n"),
    "cr": lambda t: t.replace("\n", "\r"),
    "mixed line ends": lambda t: "".join(
        line + ("\r\n", "\n", "\r")[i % 3] for i, line in enumerate(t.splitlines())
    ),
    "no newline at end": lambda t: t.rstrip("\n"),
    "utf-8 bom": lambda t: "\ufeff" + t,
    "blank lines everywhere": _blank_lines_everywhere,
    "blank line between MOTION and Frames": lambda t: t.replace("MOTION\n", "MOTION\n\n \t\n"),
    "tabs as separators": lambda t: re.sub(r"(?<=\S) (?=\S)", "\t", t),
    "runs of spaces and trailing whitespace": lambda t: re.sub(r"(?<=\S) (?=\S)", "   ", t).replace(
        "\n", "  \t\n"
    ),
    "no indentation": lambda t: re.sub(r"^\s+", "", t, flags=re.M),
    "lower-case keywords": lambda t: re.sub(
        r"^(\s*)(\w+)", lambda m: m[1] + m[2].lower(), t, flags=re.M
    ).replace("Frame Time", "frame time"),
    "upper-case keywords and channels": lambda t: (
        t.replace("End Site", "END SITE")
        .replace("rotation", "ROTATION")
        .replace("position", "POSITION")
        .replace("JOINT", "JOINT")
    ),
    "End site": lambda t: t.replace("End Site", "End site"),
    "End Site with a name": lambda t: t.replace("End Site", "End Site Head_end"),
    "Frames tab": lambda t: t.replace("Frames: 3", "Frames:\t3").replace("Time: ", "Time:\t"),
    "Frames padded": lambda t: t.replace("Frames: 3", "Frames:    3    "),
    "Frames no space": lambda t: t.replace("Frames: 3", "Frames:3"),
    "numbers spelt differently": lambda t: (
        t.replace("OFFSET 0 10 0", "OFFSET +0 1.0E+1 -0.0")
        .replace("OFFSET 3 0 0", "OFFSET 3.000 .0 0e0")
        .replace("1 2 3 90", "1.0 2e0 +3 9.0e1")
    ),
    "blank lines between frames": lambda t: t.replace("0 0 0 0\n1 2", "0 0 0 0\n\n  \n1 2"),
}


@pytest.mark.parametrize("dialect", DIALECTS, ids=list(DIALECTS))
def test_dialect_reads_equal_to_the_plain_file(dialect):
    _same(parse_bvh(DIALECTS[dialect](SMALL)), parse_bvh(SMALL))


@pytest.mark.parametrize("codec", ["utf-8", "utf-8-sig", "utf-16", "utf-16-be-bom", "utf-32"])
def test_bytes_in_any_encoding_with_a_bom(codec):
    if codec == "utf-16-be-bom":
        data = b"\xfe\xff" + SMALL.encode("utf-16-be")
    else:
        data = SMALL.encode(codec)
    _same(parse_bvh(data), parse_bvh(SMALL))


def test_frame_time_kept_exactly():
    for token in (".0083333", "0.016666666666666666", "0.0417083750417", "8.333e-3", "1"):
        clip = parse_bvh(SMALL.replace("Frame Time: 0.0333333", f"Frame Time: {token}"))
        assert clip.frame_time == float(token)


def test_names_are_the_rest_of_the_line():
    names = ["mixamorig:Hips", "Bip01 Spine  2", "Kopf-Γλώσσα 頭"]
    text = SMALL.replace("ROOT Hips", f"ROOT {names[0]}   ")
    text = text.replace("JOINT Spine", f"JOINT\t{names[1]}\t").replace("JOINT Head", f"JOINT {names[2]}")
    assert parse_bvh(text.encode("utf-8")).skeleton.names[:3] == names


def test_any_channel_layout():
    text = """HIERARCHY
ROOT root
{
  OFFSET 1 2 3
  CHANNELS 6 Yrotation Xrotation Zrotation Zposition Xposition Yposition
  JOINT none
  {
    OFFSET 0 1 0
    CHANNELS 0
    JOINT one
    {
      OFFSET 0 1 0
      CHANNELS 1 Xrotation
      JOINT two
      {
        OFFSET 0 1 0
        CHANNELS 2 Yrotation Zrotation
        JOINT moves
        {
          OFFSET 0 1 0
          CHANNELS 3 Yposition Xrotation Xposition
        }
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.01
10 20 30 1 2 3 40 50 60 4 5 6
11 21 31 1.5 2.5 3.5 41 51 61 4.5 5.5 6.5
"""
    clip = parse_bvh(text)
    sk = clip.skeleton
    assert [len(c) for c in sk.channels] == [6, 0, 1, 2, 3]
    assert sk.channels[4] == ("Yposition", "Xrotation", "Xposition")
    assert sk.rotation_order(0) == "YXZ" and sk.rotation_order(3) == "YZX"
    assert len(sk.end_parents) == 0  # a leaf without an End Site
    motion = clip.to_motion()
    np.testing.assert_allclose(motion.translations[0, 0], [2, 3, 1])
    # Position channels on a non-root joint replace its offset; the axis without a channel
    # keeps the offset's value.
    np.testing.assert_allclose(motion.translations[1, 4], [6.5, 4.5, 0])
    np.testing.assert_allclose(motion.to_channels(clip.values), clip.values, atol=1e-9)


def test_several_roots_are_separate_trees():
    second = (
        SMALL[SMALL.index("ROOT") : SMALL.index("MOTION")]
        .replace("Hips", "Prop")
        .replace("Spine", "PropA")
        .replace("Head", "PropB")
        .replace("LeftLeg", "PropC")
    )
    text = SMALL.replace("MOTION", second + "MOTION")
    rows = [line + " " + line for line in SMALL.strip().splitlines()[-3:]]
    text = text[: text.index("Frame Time")] + "Frame Time: 0.0333333\n" + "\n".join(rows) + "\n"
    clip = parse_bvh(text)
    assert list(clip.skeleton.parents) == [-1, 0, 1, 0, -1, 4, 5, 4]
    positions = world_positions(clip.to_motion(), end_sites=False)
    np.testing.assert_allclose(positions[:, 4:], positions[:, :4], atol=1e-12)


def test_rotation_before_position_on_the_root():
    text = SMALL.replace(
        "Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        "Zrotation Xrotation Yrotation Xposition Yposition Zposition",
    )
    rows = SMALL_VALUES.copy()
    rows[:, :6] = np.roll(rows[:, :6], 3, axis=1)
    lines = text.splitlines()[:-3] + [" ".join(map(str, r)) for r in rows]
    motion = parse_bvh("\n".join(lines)).to_motion()
    np.testing.assert_allclose(world_positions(motion, end_sites=True), SMALL_POSITIONS, atol=1e-12)


def test_zero_frames_is_an_empty_clip():
    text = SMALL[: SMALL.index("Frames")] + "Frames: 0\nFrame Time: 0.04\n"
    clip = parse_bvh(text)
    assert clip.values.shape == (0, 15) and clip.to_motion().num_frames == 0


def test_5000_deep_chain_reads_without_recursion():
    clip = parse_bvh(deep_chain(5000))
    assert clip.skeleton.num_joints == 5000
    assert clip.skeleton.parents[-1] == 4998
    assert clip.values.shape == (2, 5000)


def test_str_and_bytes_give_the_same_clip():
    _same(parse_bvh(SMALL), parse_bvh(SMALL.encode()))


def test_error_names_the_file(tmp_path):
    path = tmp_path / "walk.bvh"
    path.write_text(SMALL.replace("Frames: 3", "Frames: abc"))
    with pytest.raises(BVHError) as info:
        read_bvh(path)
    assert str(info.value) == f"{path}:31:9: expected a whole number after 'Frames:', found 'abc'"
    assert (info.value.path, info.value.line, info.value.column) == (str(path), 31, 9)
    assert isinstance(info.value, ValueError)
