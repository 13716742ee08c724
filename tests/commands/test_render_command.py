"""``stylecomp render``: BVH in, animated GIF out, headless; bad input is one line, exit 2."""

from __future__ import annotations

import pytest
from PIL import Image

from stylecomp.cli import main
from stylecomp.render import GLUnavailableError, create_standalone_context

# A hand-written clip: a hip with a spine and a leg, 8 frames at 30 fps, bending the spine
# from 0 to 70 degrees about z while the hips move 10 units a frame along x.
TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 50 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 40 0
    }
  }
  JOINT Leg
  {
    OFFSET 0 -45 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -45 0
    }
  }
}
MOTION
Frames: 8
Frame Time: 0.0333333
""" + "".join(f"{10 * f} 90 0 0 0 0 {10 * f} 0 0 0 0 0\n" for f in range(8))


@pytest.fixture(scope="module", autouse=True)
def _gl():
    try:
        create_standalone_context().release()
    except GLUnavailableError as exc:
        pytest.skip(f"no OpenGL 3.3 on this machine: {exc}")


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.bvh"
    path.write_text(TINY)
    return path


def gif_frames(path):
    with Image.open(path) as gif:
        durations = []
        for k in range(gif.n_frames):
            gif.seek(k)
            durations.append(gif.info["duration"])
        return gif.size, durations


def test_render_writes_a_gif(tiny, tmp_path, capsys):
    out = tmp_path / "tiny.gif"
    assert main(["render", str(tiny), "-o", str(out), "--size", "96x64"]) == 0
    size, durations = gif_frames(out)
    assert size == (96, 64)
    assert len(durations) == 8 and sum(durations) == pytest.approx(8 / 30 * 1000, abs=10)
    assert "8 frames at 30 fps, 96x64" in capsys.readouterr().out


def test_frames_and_fps_select_and_resample(tiny, tmp_path):
    out = tmp_path / "part.gif"
    assert main(["render", str(tiny), "-o", str(out), "--size", "64x48", "--frames", "2:6"]) == 0
    assert len(gif_frames(out)[1]) == 4
    assert main(["render", str(tiny), "-o", str(out), "--size", "64x48", "--fps", "15"]) == 0
    _, durations = gif_frames(out)
    # 15 fps: 6.67 cs a frame; 7 frame times of 0.0333333 s are 3.5 of 1/15 s, and the frames
    # go on until one reaches the clip's last instant (issue 14): 5.
    assert len(durations) == 5 and set(durations) <= {60, 70}


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--size", "big"], "--size expects WIDTHxHEIGHT"),
        (["--size", "8x8"], "between 16 and"),
        (["--frames", "a:b"], "--frames expects A:B"),
        (["--frames", "7:2"], "selects no frames"),
        (["--fps", "0"], "--fps must be a positive number"),
    ],
)
def test_bad_options_are_one_line_errors(tiny, tmp_path, capsys, extra, message):
    assert main(["render", str(tiny), "-o", str(tmp_path / "x.gif"), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_files_are_one_line_errors(tiny, tmp_path, capsys):
    broken = tmp_path / "broken.bvh"
    broken.write_text(
        TINY.replace(
            "CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site", "CHANNELS 3 Zrotation\n    End Site", 1
        )
    )
    cases = [
        ([str(tmp_path / "missing.bvh"), "-o", str(tmp_path / "x.gif")], "missing.bvh"),
        ([str(broken), "-o", str(tmp_path / "x.gif")], "broken.bvh:"),
        ([str(tiny), "-o", str(tmp_path / "x.avi")], "unsupported output format"),
        ([str(tiny), "-o", str(tmp_path / "no" / "such" / "dir.gif")], "dir.gif"),
    ]
    for args, message in cases:
        assert main(["render", *args]) == 2, args
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err


def test_real_120fps_clip_plays_in_real_time(mocap_dir, tmp_path):
    out = tmp_path / "cmu.gif"
    # 48 frames at 120 fps are 0.4 s; the preview runs at 30 fps: 12 frames of 33 ms.
    assert (
        main(
            [
                "render",
                str(mocap_dir / "cmu_131_01.bvh"),
                "-o",
                str(out),
                "--frames",
                "0:48",
                "--size",
                "80x60",
            ]
        )
        == 0
    )
    _, durations = gif_frames(out)
    assert sum(durations) == pytest.approx(400, abs=40)
    assert len(durations) >= 6


def test_render_writes_an_mp4_that_ffmpeg_reads_back(tiny, tmp_path, capsys):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")  # the "video" extra; in the test extra too
    import re
    import subprocess

    out = tmp_path / "tiny.mp4"
    assert main(["render", str(tiny), "-o", str(out), "--size", "96x64"]) == 0
    probe = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(out), "-f", "null", "-"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert probe.returncode == 0, probe.stderr[-500:]
    assert "96x64" in probe.stderr and " 30 fps" in probe.stderr
    assert re.search(r"frame=\s*8\b", probe.stderr)  # every frame of the clip, decoded
