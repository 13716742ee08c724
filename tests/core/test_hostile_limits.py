"""Work is bounded or refused up front, and numbers at the edges (issue 14, parts 3 and 4).

Every input here either gives a correct result or one line naming the limit, quickly and in
little memory: special files as inputs, a 10,000-joint chain, absurd frame rates, an
18-minute GIF (streamed), a 20 MB data row; units far from a body's, options at their
edges, knees with one rotation channel, gimbal lock, and ``convert`` writing back exactly
what it read.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from paths import PROJECT
from synthetic_gait import gait
from test_degenerate import scaled

from stylecomp.cli import main
from stylecomp.core import vocabulary
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion, within_channels
from stylecomp.core.pipeline import transfer
from stylecomp.core.resample import MAX_JOINT_FRAMES
from stylecomp.core.skeleton import Skeleton
from stylecomp.core.trajectory import body_height
from stylecomp.io.bvh import format_motion, load_motion, parse_bvh, read_bvh, save_motion
from stylecomp.samples import sample_path


def _cli(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("stylecomp: error: "), err
    for needle in needles:
        assert needle in err, err


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("clips")
    save_motion(d / "walk.bvh", gait(0.0, frames=40))
    save_motion(d / "sneak.bvh", gait(1.0, frames=44))
    return d


# ------------------------------------------------------------------ inputs must be files
def test_info_of_dev_zero_and_of_a_fifo_is_refused_at_once(tmp_path):
    fifo = tmp_path / "clip.bvh"
    os.mkfifo(fifo)
    for path, what in (
        ("/dev/zero", "is a character device, not a regular file"),
        (fifo, "is a FIFO (named pipe), not a regular file"),
    ):
        start = time.monotonic()
        result = subprocess.run(
            [sys.executable, "-m", "stylecomp", "info", str(path)],
            capture_output=True,
            text=True,
            cwd=PROJECT,
            timeout=60,
        )
        assert time.monotonic() - start < 30  # no reading until memory runs out, no hang
        assert (
            result.returncode == 2
            and result.stderr == f"stylecomp: error: {path}: {what}; only files can be read\n"
        )


def test_every_command_refuses_a_fifo_as_input(clips, tmp_path, capsys):
    fifo = tmp_path / "in.bvh"
    os.mkfifo(fifo)
    for args in (
        ["convert", fifo, tmp_path / "o.bvh"],
        ["transfer", fifo, clips / "sneak.bvh", "-o", tmp_path / "o.bvh"],
        ["decompose", clips / "walk.bvh", fifo],
        ["render", fifo, "-o", tmp_path / "o.gif"],
    ):
        code, _, err = _cli(capsys, *args)
        _one_line_error(code, err, "is a FIFO (named pipe), not a regular file")


# ------------------------------------------------------------------ bounded work
def _chain(joints: int, frames: int, phase: float) -> str:
    lines = ["HIERARCHY"]
    for j in range(joints):
        lines += [
            ("ROOT" if j == 0 else "JOINT") + f" j{j}",
            "{",
            "OFFSET 0 1 0" if j else "OFFSET 0 0 0",
            "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            if j == 0
            else "CHANNELS 3 Zrotation Xrotation Yrotation",
        ]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * joints
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    for f in range(frames):
        bend = 2.0 * np.sin(0.2 * f + phase + 0.01 * np.arange(joints - 1))
        lines.append("0 0 0 0 0 0 " + " ".join(f"{b:.4f} 0 0" for b in bend))
    return "\n".join(lines) + "\n"


def test_a_10000_joint_chain_reads_and_is_refused_by_the_decomposition_naming_the_limit(tmp_path, capsys):
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    a.write_text(_chain(10_000, 30, 0.0))
    b.write_text(_chain(10_000, 33, 1.0))
    code, out, _ = _cli(capsys, "info", a)
    assert code == 0 and "10000 (1 End Sites)" in out
    start = time.monotonic()
    code, _, err = _cli(capsys, "transfer", a, b, "-o", tmp_path / "o.bvh")
    _one_line_error(code, err, "clip A has 10,000 joints; a decomposition takes at most 1,000")
    assert time.monotonic() - start < 20


def test_wide_data_needs_no_d_by_d_matrix(tmp_path):
    """500 joints (1,500 columns) of 60 frames: the rank test and whitening work from the
    data, not from a 1,500 x 1,500 scatter matrix."""
    from stylecomp.core.decompose import StyleDecomposition

    a = parse_bvh(_chain(500, 30, 0.0)).to_motion()
    b = parse_bvh(_chain(500, 30, 1.0)).to_motion()
    tracemalloc.start()
    try:
        decomp = StyleDecomposition(n_components=3).fit(a, b)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert decomp.n_components_ >= 1
    # A 1,500 x 1,500 float64 matrix alone is 18 MB; the data is 60 x 1,500 (0.7 MB).
    assert peak < 18e6, peak


@pytest.mark.parametrize("case", ["convert --fps 1e6", "render --fps 1e6", "tiny base frame time"])
def test_absurd_frame_rates_are_refused_at_once_naming_the_limit(clips, tmp_path, capsys, case):
    tiny = tmp_path / "tiny.bvh"
    text = (clips / "walk.bvh").read_text()
    head, rows = text.split("Frame Time:")
    tiny.write_text(head + "Frame Time: 0.000001\n" + "\n".join(rows.split("\n")[1:11]) + "\n")
    tiny.write_text(tiny.read_text().replace("Frames: 40", "Frames: 10"))
    style = tmp_path / "long.bvh"
    save_motion(style, gait(1.0, frames=330))  # 11 s at 30 fps
    walk = sample_path("walk")  # 4.4 s: 4.4 million frames at 1e6 fps
    args = {
        "convert --fps 1e6": ["convert", walk, tmp_path / "o.bvh", "--fps", "1e6"],
        "render --fps 1e6": ["render", walk, "-o", tmp_path / "o.gif", "--fps", "1e6"],
        "tiny base frame time": ["transfer", tiny, style, "-o", tmp_path / "o.bvh"],
    }[case]
    start = time.monotonic()
    code, _, err = _cli(capsys, *args)
    _one_line_error(code, err, "would make", f"({MAX_JOINT_FRAMES:,} joint-frames)")
    assert time.monotonic() - start < 10
    assert not (tmp_path / "o.bvh").exists() and not (tmp_path / "o.gif").exists()


def test_a_gif_is_streamed_frame_by_frame(tmp_path, monkeypatch):
    """An 18-minute clip held every frame in memory (Pillow's GIF writer keeps them all);
    the writer now holds one: peak memory for 2,000 frames stays below 40 frames' worth."""
    from PIL import Image

    from stylecomp.render import offscreen

    size, count = (160, 120), 2000
    rng = np.random.default_rng(0)
    base = rng.integers(0, 255, (size[1], size[0], 3), dtype=np.uint8)

    def frame(k: int) -> np.ndarray:
        image = base.copy()
        image[:, k % size[0]] = 255
        return image

    def frames():
        for k in range(count):
            yield frame(k)

    probe = [frame(0), frame(count // 2), frame(count - 1)]
    tracemalloc.start()
    try:
        offscreen._write_gif(tmp_path / "long.gif", frames(), 30.0, probe)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 40 * base.nbytes, peak
    with Image.open(tmp_path / "long.gif") as gif:
        assert gif.n_frames == count and gif.info["loop"] == 0
        gif.seek(count - 1)
        assert np.asarray(gif.convert("RGB"))[:, (count - 1) % size[0]].min() > 200


def test_a_huge_data_row_is_refused_at_once(clips, tmp_path, capsys):
    """One 20 MB row took a minute and gigabytes to be told its count is wrong."""
    text = (clips / "walk.bvh").read_text()
    head, rows = text.split("Frame Time:")
    lines = rows.split("\n")
    bad = tmp_path / "row.bvh"
    bad.write_text(
        head
        + "Frame Time:"
        + lines[0]
        + "\n"
        + lines[1]
        + "\n"
        + "1.5 " * 5_000_000
        + "\n"
        + "\n".join(lines[3:])
    )
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.monotonic()
    code, _, err = _cli(capsys, "info", bad)
    _one_line_error(
        code,
        err,
        "row.bvh:",
        "frame 2 is 20,000,000 characters long; a row of 54 values may have at most 25,696",
    )
    assert time.monotonic() - start < 5
    assert (
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 400_000
    )  # kB: a few copies of the text


def test_a_huge_header_line_is_refused(tmp_path, capsys):
    bad = tmp_path / "name.bvh"
    bad.write_text("HIERARCHY\nROOT " + "x " * 1_000_000 + "\n{\n")
    code, _, err = _cli(capsys, "info", bad)
    _one_line_error(code, err, "name.bvh:2:1: line of 2,000,005 characters; a header line may have at most")


# ------------------------------------------------------------------ units
@pytest.fixture(scope="module")
def samples_pair():
    return load_motion(sample_path("walk"))[:90], load_motion(sample_path("sneak"))[:100]


@pytest.mark.parametrize("factor", [1e-7, 1e-30, 1e100, 1e200])
def test_units_outside_the_stated_range_are_refused(samples_pair, factor):
    base, style = samples_pair
    with pytest.raises(
        StylecompError,
        match=r"clip A is .* units tall along y; stylecomp works with bodies "
        r"0.001 to 1e\+06 units tall",
    ):
        transfer(scaled(base, factor), scaled(style, factor))


@pytest.mark.parametrize("height", [1.2e-3, 0.99e6])  # the walk's; the sneak is 11 % lower
def test_units_at_the_ends_of_the_range_give_the_same_result_up_to_scale(samples_pair, height):
    base, style = samples_pair
    factor = height / body_height(base)
    ref, other = transfer(base, style), transfer(scaled(base, factor), scaled(style, factor))
    p_ref = world_positions(ref.motion, end_sites=True)
    p = world_positions(other.motion, end_sites=True) / factor
    assert np.abs(p - p_ref).max() < 1e-9 * ref.report["body_height"]
    assert other.report["notes"] == ref.report["notes"]
    assert other.report["foot_skating"]["ratio"] == pytest.approx(
        ref.report["foot_skating"]["ratio"], rel=1e-6
    )


# ------------------------------------------------------------------ options at their edges
@pytest.mark.parametrize(
    "option, message",
    [
        (["--seed", "-1"], "--seed must be a whole number from 0 to 2147483647, got -1"),
        (["--seed", "4294967296"], "--seed must be a whole number from 0 to 2147483647, got 4294967296"),
        (["--cutoff", "1e-10"], "--cutoff must lie between 0.01 and 1000 Hz (or be 'none'), got 1e-10"),
        (["--components", "0,0"], "--components names component 0 more than once"),
        (["--mask", ","], "--mask ',' names no joint"),
        (["--amount", "-inf"], "--amount must be a finite number"),
    ],
)
def test_options_at_their_edges_are_one_line(clips, tmp_path, capsys, option, message):
    code, _, err = _cli(
        capsys, "transfer", clips / "walk.bvh", clips / "sneak.bvh", "-o", tmp_path / "o.bvh", *option
    )
    _one_line_error(code, err, message)
    assert not (tmp_path / "o.bvh").exists()


def test_a_negative_exponent_amount_parses_without_equals(clips, tmp_path, capsys):
    code, out, err = _cli(
        capsys,
        "transfer",
        clips / "walk.bvh",
        clips / "sneak.bvh",
        "-o",
        tmp_path / "o.bvh",
        "--amount",
        "-1e6",
    )
    assert code == 0, err
    assert "amount -1e+06" in out
    code, out, err = _cli(
        capsys, "decompose", clips / "walk.bvh", clips / "sneak.bvh", "--seed", "2147483647"
    )
    assert code == 0, err


def test_all_zero_bones_in_quaternions_are_one_line(tmp_path, capsys):
    sk = load_motion(sample_path("walk")).skeleton
    zero = Skeleton(
        sk.names,
        sk.parents,
        np.zeros_like(sk.offsets),
        sk.channels,
        sk.end_parents,
        np.zeros_like(sk.end_offsets),
    )
    for name in ("walk", "sneak"):
        m = load_motion(sample_path(name))
        save_motion(tmp_path / f"{name}.bvh", Motion(zero, m.frame_time, m.rotations, m.translations * 0))
    for representation in ("quaternions", "points", "euler"):
        code, _, err = _cli(
            capsys,
            "transfer",
            tmp_path / "walk.bvh",
            tmp_path / "sneak.bvh",
            "-o",
            tmp_path / "o.bvh",
            "--representation",
            representation,
        )
        _one_line_error(code, err, "clip A has no height (every bone of zero length?)")


def test_the_seed_range_is_the_controls_range():
    from stylecomp.session import FitParams

    with pytest.raises(StylecompError, match="seed must be a whole number from 0 to 2147483647"):
        FitParams(seed=2**31)
    assert FitParams(seed=vocabulary.SEED_RANGE[1]).seed == 2**31 - 1


# ------------------------------------------------------------------ joints with fewer DOFs
def _hinged(motion: Motion) -> Motion:
    """The knees as hinges: ``CHANNELS 1 Xrotation``, as some exporters write them."""
    sk = motion.skeleton
    channels = [("Xrotation",) if n in ("LeftLeg", "RightLeg") else c for n, c in zip(sk.names, sk.channels)]
    hinge = Skeleton(sk.names, sk.parents, sk.offsets, channels, sk.end_parents, sk.end_offsets)
    return within_channels(Motion(hinge, motion.frame_time, motion.rotations, motion.translations))


@pytest.mark.parametrize("representation", ["points", "quaternions"])
def test_hinged_knees_are_solved_within_their_own_axis(representation):
    """Before: solved with three axes and written with one, the written feet 11-15 cm from
    the result the report described. Now the written file is the result."""
    base, style = _hinged(load_motion(sample_path("walk"))), _hinged(load_motion(sample_path("sneak")))
    result = transfer(base, style, representation=representation)
    written = parse_bvh(format_motion(result.motion)).to_motion()
    height = result.report["body_height"]
    assert np.abs(world_positions(written, True) - world_positions(result.motion, True)).max() < 1e-9 * height
    knee = base.skeleton.index("LeftLeg")
    q = result.motion.rotations[:, knee]
    assert np.abs(q[:, 1:3]).max() < 1e-12  # a rotation about x only
    assert result.report["posture"]["result_to_style"] < 0.2 * result.report["posture"]["base_to_style"]


# ------------------------------------------------------------------ gimbal lock and exact values
GIMBAL = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 4
Frame Time: 0.0333333
0 90 0 0 0 0 30 90 40
0 90 0 0 0 0 -25 90 70
0 90 0 0 0 0 10 -90 -20
1.5 90 0 0 0 0 12.25 90.0 1e-05
"""


def test_gimbal_lock_writes_the_read_pose_with_no_raw_warnings(tmp_path):
    src, out = tmp_path / "g.bvh", tmp_path / "o.bvh"
    src.write_text(GIMBAL)
    result = subprocess.run(
        [sys.executable, "-W", "default", "-m", "stylecomp", "convert", str(src), str(out)],
        capture_output=True,
        text=True,
        cwd=PROJECT,
        timeout=60,
    )
    assert result.returncode == 0 and result.stderr == ""  # no raw scipy warning lines
    before, after = read_bvh(src), read_bvh(out)
    np.testing.assert_array_equal(after.values, before.values)
    np.testing.assert_allclose(
        world_positions(after.to_motion(), True), world_positions(before.to_motion(), True), atol=1e-12
    )
    resampled = tmp_path / "r.bvh"
    result = subprocess.run(
        [
            sys.executable,
            "-W",
            "default",
            "-m",
            "stylecomp",
            "convert",
            str(src),
            str(resampled),
            "--fps",
            "60",
        ],
        capture_output=True,
        text=True,
        cwd=PROJECT,
        timeout=60,
    )
    assert result.returncode == 0 and result.stderr.count("stylecomp: warning:") <= 1
    assert "Gimbal" not in result.stderr and "UserWarning" not in result.stderr
    r = read_bvh(resampled).to_motion()
    # 0.0333333 s is not quite two frames of 1/60 s: the poses agree to that drift, not 90 degrees off.
    np.testing.assert_allclose(
        world_positions(r[::2], True), world_positions(before.to_motion(), True), atol=1e-3
    )


def test_convert_without_fps_writes_the_numbers_as_read(mocap_dir, tmp_path, capsys):
    for name in ("bandai1_walk_normal_001.bvh", "cmu_131_01.bvh"):
        src = mocap_dir / name
        if not src.exists():
            continue
        out = tmp_path / name
        assert main(["convert", str(src), str(out)]) == 0

        def rows(p):
            return [ln.split() for ln in p.read_text().split("Frame Time:")[1].splitlines()[1:] if ln.strip()]

        assert rows(out) == rows(src)  # every number byte for byte
        assert out.stat().st_size <= 1.01 * src.stat().st_size
    capsys.readouterr()


def test_convert_with_fps_keeps_the_last_instant(mocap_dir, tmp_path, capsys):
    """A take of 389 frames at 0.0333333 s spans 387.9996 frames of 1/30 s: 389 frames, not 388."""
    motion = load_motion(mocap_dir / "bandai1_walk_normal_001.bvh")
    src = tmp_path / "take.bvh"
    long = Motion(
        motion.skeleton,
        motion.frame_time,
        np.concatenate([motion.rotations, motion.rotations[:194]]),
        np.concatenate([motion.translations, motion.translations[:194]]),
    )
    save_motion(src, long)
    assert long.num_frames == 389
    out = tmp_path / "30.bvh"
    assert main(["convert", str(src), str(out), "--fps", "30"]) == 0
    converted = read_bvh(out).to_motion()
    assert converted.num_frames == 389
    np.testing.assert_allclose(
        world_positions(converted[-1], True), world_positions(long[-1], True), atol=1e-9
    )
    capsys.readouterr()
