"""The engine's commands: ``decompose``, ``transfer`` and ``demo``, as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from stylecomp.cli import main
from stylecomp.core.kinematics import forward_kinematics
from stylecomp.io.bvh import load_motion
from stylecomp.samples import GAITS, sample_path

BAD_BVH = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition\n}\n"


@pytest.fixture(scope="module")
def walk_path():
    return sample_path("walk")


@pytest.fixture(scope="module")
def sneak_path():
    return sample_path("sneak")


def test_decompose_prints_a_table(walk_path, sneak_path, capsys):
    assert main(["decompose", str(walk_path), str(sneak_path), "-k", "4"]) == 0
    out = capsys.readouterr().out
    assert "variance" in out and "separation" in out
    assert "suggested style component(s): 0" in out
    assert len([line for line in out.splitlines() if line[:3].strip().isdigit()]) == 4


def test_decompose_json(walk_path, sneak_path, capsys):
    assert (
        main(["decompose", str(walk_path), str(sneak_path), "--json", "--representation", "quaternions"]) == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["representation"] == "quaternions"
    assert (
        summary["a"]["frames"] == GAITS["walk"].num_frames
        and summary["b"]["frames"] == GAITS["sneak"].num_frames
    )
    shares = [c["variance_share"] for c in summary["components"]]
    assert shares == sorted(shares, reverse=True)
    assert summary["suggested"] and all(summary["components"][i]["suggested"] for i in summary["suggested"])


def test_transfer_writes_the_base_with_the_style(walk_path, sneak_path, tmp_path, capsys):
    out, report = tmp_path / "sneaky.bvh", tmp_path / "report.json"
    assert main(["transfer", str(walk_path), str(sneak_path), "-o", str(out), "--report", str(report)]) == 0
    assert "wrote" in capsys.readouterr().out
    walk, result = load_motion(walk_path), load_motion(out)
    assert result.num_frames == walk.num_frames and result.frame_time == walk.frame_time
    assert result.skeleton.names == walk.skeleton.names
    hips = forward_kinematics(result)[0][:, 0, 1].mean()
    assert hips < forward_kinematics(walk)[0][:, 0, 1].mean() - 5.0
    data = json.loads(report.read_text())["results"][0]
    assert data["files"]["output"] == str(out)
    assert data["bone_length"]["max_relative_error"] < 1e-6


def test_transfer_options_and_both(walk_path, sneak_path, tmp_path, capsys):
    out, back, report = tmp_path / "a.bvh", tmp_path / "b.bvh", tmp_path / "r.json"
    code = main(
        [
            "transfer",
            str(walk_path),
            str(sneak_path),
            "-o",
            str(out),
            "--both",
            str(back),
            "--components",
            "0",
            "--amount",
            "0.5",
            "--cutoff",
            "none",
            "--no-keep-feet",
            "--mask",
            "upper",
            "--warp-dof",
            "LeftUpLeg.Xrotation",
            "--warp-band",
            "0.2",
            "--report",
            str(report),
        ]
    )
    assert code == 0
    data = {r["direction"]: r for r in json.loads(report.read_text())["results"]}
    assert set(data) == {"a_gets_b", "b_gets_a"}
    settings = data["a_gets_b"]["settings"]
    assert settings["amount"] == 0.5 and settings["cutoff_hz"] is None
    assert settings["keep_feet"] is False and settings["mask"] == ["upper"]
    assert settings["warp_band"] == 0.2
    assert data["a_gets_b"]["warp"]["dof"] == "LeftUpLeg.Xrotation"
    assert load_motion(back).num_frames == load_motion(sneak_path).num_frames
    # The upper mask leaves the walk's legs exactly as they were.
    walk, result = load_motion(walk_path), load_motion(out)
    leg = walk.skeleton.index("LeftLeg")
    np.testing.assert_allclose(
        np.abs(np.sum(result.rotations[:, leg] * walk.rotations[:, leg], -1)), 1.0, atol=1e-9
    )


def test_transfer_never_overwrites_an_input(walk_path, sneak_path, tmp_path, capsys):
    base = tmp_path / "walk.bvh"
    base.write_bytes(walk_path.read_bytes())
    before = base.read_bytes()
    assert main(["transfer", str(base), str(sneak_path), "-o", str(base)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert (
        main(
            ["transfer", str(base), str(sneak_path), "-o", str(tmp_path / "x.bvh"), "--both", str(sneak_path)]
        )
        == 2
    )
    assert (
        main(["transfer", str(base), str(sneak_path), "-o", str(tmp_path / "x.bvh"), "--report", str(base)])
        == 2
    )
    assert base.read_bytes() == before


def test_bad_input_is_one_line_naming_the_file_and_line(walk_path, tmp_path, capsys):
    bad = tmp_path / "broken.bvh"
    bad.write_text(BAD_BVH)
    assert main(["transfer", str(bad), str(walk_path), "-o", str(tmp_path / "o.bvh")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "broken.bvh:5" in err
    assert main(["decompose", str(walk_path), str(tmp_path / "missing.bvh")]) == 2
    assert "missing.bvh" in capsys.readouterr().err


@pytest.mark.parametrize(
    "option, message",
    [
        (["--warp-dof", "LeftFot.y"], "LeftFoot.y"),
        (["--components", "0,x"], "--components"),
        (["--components", "7"], "no component 7"),
        (["--cutoff", "-3"], "--cutoff"),
        (["--mask", "LeftArn"], "LeftArm"),
        (["--variance", "1.5"], "--variance"),
        (["--warp-band", "-1"], "--warp-band"),
    ],
)
def test_bad_options_are_one_line_errors(walk_path, sneak_path, tmp_path, capsys, option, message):
    out = tmp_path / "o.bvh"
    assert main(["transfer", str(walk_path), str(sneak_path), "-o", str(out), *option]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not out.exists()


def test_demo_writes_the_papers_two_results(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    for stem in ("sneaky_walk", "walklike_sneak"):
        assert load_motion(out / f"{stem}.bvh").num_frames > 0
        report = json.loads((out / f"{stem}.json").read_text())["results"][0]
        assert report["posture"]["result_to_style"] < 0.3 * report["posture"]["base_to_style"]
        png = out / f"{stem}.png"
        if not png.exists():  # no OpenGL here: the demo must have said so
            assert f"{stem}.png skipped" in captured.err
            continue
        from PIL import Image

        with Image.open(png) as image:
            assert image.width > 300 and image.height > 300


def test_engine_commands_never_import_qt(walk_path, sneak_path, tmp_path):
    """Run the commands where Qt and GL cannot be imported at all."""
    code = textwrap.dedent(f"""
        import importlib.abc, sys
        class NoGui(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in {{"PySide6", "shiboken6", "pyqtgraph", "moderngl"}}:
                    raise ImportError(name + " blocked by the test")
        sys.meta_path.insert(0, NoGui())
        from stylecomp.cli import main
        assert main(["decompose", {str(walk_path)!r}, {str(sneak_path)!r}]) == 0
        assert main(["transfer", {str(walk_path)!r}, {str(sneak_path)!r}, "-o", {str(tmp_path / "o.bvh")!r}]) == 0
        assert main(["demo", "--out", {str(tmp_path / "demo")!r}]) == 0
        assert not [m for m in sys.modules if m.split(".")[0] in ("PySide6", "pyqtgraph", "moderngl")]
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "png skipped" in proc.stderr  # the demo's images need the renderer
    assert Path(tmp_path / "demo" / "sneaky_walk.bvh").exists()


def test_transfer_exit_status_as_a_process(walk_path, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "stylecomp", "transfer", str(walk_path), str(walk_path), "-o", str(walk_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("stylecomp: error:") and "Traceback" not in proc.stderr
