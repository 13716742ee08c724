"""The quality report tells the truth about a bad result (issue 9, section 6): the worst joint
bend past the inputs, the posture distance to the style before and after, warnings, and one
JSON schema from ``stylecomp transfer --report`` with or without ``--both``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stylecomp.cli import main
from stylecomp.core.bends import bend_excess
from stylecomp.core.motion import Motion
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.report import FOLD_WARNING_DEGREES, JERK_WARNING_RATIO, quality_report, report_warnings
from stylecomp.io.bvh import load_motion, save_motion
from stylecomp.samples import generate, sample_path


def _folded(motion: Motion, joint: str, degrees: float, frames: slice) -> Motion:
    """``motion`` with ``joint`` turned by ``degrees`` more about its local z (across the
    samples' arm bones, which lie along x) on ``frames``."""
    rotations = motion.rotations.copy()
    j = motion.skeleton.index(joint)
    turn = Rotation.from_euler("z", degrees, degrees=True)
    rotations[frames, j] = (Rotation.from_quat(rotations[frames, j]) * turn).as_quat()
    return motion.with_arrays(rotations=rotations)


def test_the_report_names_the_joint_that_folds_its_degrees_and_frames():
    walk, sneak = generate("walk"), generate("sneak")
    bad = _folded(walk, "LeftHand", 110.0, slice(40, 61))
    report = quality_report(bad, walk, sneak, settings={"amount": 1.0})
    bends = report["joint_bends"]
    assert bends["joint"] == "LeftHand"
    assert bends["degrees"] > 30.0
    assert bends["bend"] == pytest.approx(bends["inputs_largest"] + bends["degrees"], abs=1e-2)
    first, last = bends["frames"][0]
    assert 40 <= first and last <= 60 and bends["frame"] in range(40, 61)
    assert bends["joints_past"] >= 1
    assert bends["per_joint"]["LeftHand"] == bends["degrees"]
    warning = [w for w in report["warnings"] if "LeftHand" in w]
    assert len(warning) == 1 and "degrees past" in warning[0] and "40" in warning[0]
    assert all("\n" not in w for w in report["warnings"])
    # the base itself folds nothing past itself or the style
    clean = quality_report(walk, walk, sneak, settings={"amount": 0.0})
    assert clean["joint_bends"]["degrees"] <= 0.0 and clean["warnings"] == []


def test_posture_before_and_after_and_the_warning_when_the_result_moves_away():
    walk, sneak = generate("walk"), generate("sneak")
    decomp = decompose_pair(walk, sneak)
    toward = LiveTransfer(decomp, TransferSettings()).result().report
    assert toward["posture"]["result_to_style"] < toward["posture"]["base_to_style"]
    assert not any("moves away" in w for w in toward["warnings"])
    # pushed the other way (the style's component at -1, reported as a positive amount would be)
    away = LiveTransfer(decomp, TransferSettings()).result(-1.0).report
    assert away["posture"]["result_to_style"] > away["posture"]["base_to_style"]
    assert not any("moves away" in w for w in away["warnings"])  # asked for: no warning
    away["settings"]["amount"] = 1.0
    assert any("moves away from the style" in w for w in report_warnings(away))


def test_jerk_over_twice_the_bases_is_a_warning():
    report = {"body_height": 170.0, "jerk": {"ratio": JERK_WARNING_RATIO + 0.5}, "settings": {"amount": 1.0}}
    lines = report_warnings(report)
    assert len(lines) == 1 and "jerk is 2.5 times the base's" in lines[0]
    report["jerk"]["ratio"] = JERK_WARNING_RATIO - 0.1
    assert report_warnings(report) == []
    # a base that holds still has nothing to compare with
    still = {"body_height": 170.0, "jerk": {"ratio": 1e10, "base": 0.0}, "settings": {"amount": 1.0}}
    assert report_warnings(still) == []


def test_bend_excess_skips_bones_a_clip_gives_no_length():
    walk = generate("walk")
    sk = walk.skeleton.copy()
    sk.end_offsets[:] = 0.0  # every End Site at its joint, as some exports have them
    flat = Motion(sk, walk.frame_time, walk.rotations, walk.translations)
    ex = bend_excess(walk, [walk, flat])
    assert ex["degrees"] == pytest.approx(0.0, abs=1e-9)


def _jittery_style(tmp_path) -> str:
    """The sneak with a few degrees of frame-to-frame noise on every joint: transferred whole
    without the low-pass, the result shakes."""
    sneak = load_motion(sample_path("sneak"))
    rng = np.random.default_rng(3)
    noise = Rotation.from_rotvec(
        np.radians(4.0) * rng.normal(size=sneak.rotations.shape[:2] + (3,)).reshape(-1, 3)
    )
    rotations = (
        (Rotation.from_quat(sneak.rotations.reshape(-1, 4)) * noise).as_quat().reshape(sneak.rotations.shape)
    )
    path = tmp_path / "jittery.bvh"
    save_motion(path, sneak.with_arrays(rotations=rotations))
    return str(path)


def test_cli_prints_warnings_on_stderr_and_writes_them_in_the_report(tmp_path, capsys):
    style = _jittery_style(tmp_path)
    out, report = tmp_path / "out.bvh", tmp_path / "r.json"
    assert (
        main(
            [
                "transfer",
                str(sample_path("walk")),
                style,
                "-o",
                str(out),
                "--cutoff",
                "none",
                "--components",
                "0,1,2,3,4",
                "--report",
                str(report),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    data = json.loads(report.read_text())["results"][0]
    assert any("jerk" in w for w in data["warnings"])
    lines = [line for line in err.splitlines() if line.startswith("stylecomp: warning: ")]
    assert len(lines) >= len(data["warnings"])
    for w in data["warnings"]:
        assert f"stylecomp: warning: {out}: {w}" in lines


def test_cli_report_has_one_schema_with_or_without_both(tmp_path, capsys):
    walk, sneak = str(sample_path("walk")), str(sample_path("sneak"))
    one, two = tmp_path / "one.json", tmp_path / "two.json"
    assert main(["transfer", walk, sneak, "-o", str(tmp_path / "a.bvh"), "--report", str(one)]) == 0
    assert (
        main(
            [
                "transfer",
                walk,
                sneak,
                "-o",
                str(tmp_path / "b.bvh"),
                "--both",
                str(tmp_path / "c.bvh"),
                "--report",
                str(two),
            ]
        )
        == 0
    )
    first, second = json.loads(one.read_text()), json.loads(two.read_text())
    assert set(first) == set(second) == {"schema", "results"}
    assert first["schema"] == second["schema"]
    assert [r["direction"] for r in first["results"]] == ["a_gets_b"]
    assert [r["direction"] for r in second["results"]] == ["a_gets_b", "b_gets_a"]
    keys = set(first["results"][0])
    assert all(set(r) == keys for r in second["results"])
    for key in ("joint_bends", "posture", "warnings", "jerk", "foot_skating", "files"):
        assert key in keys
    result = first["results"][0]
    assert result["posture"]["result_to_style"] < result["posture"]["base_to_style"]
    assert {"joint", "degrees", "frames"} <= set(result["joint_bends"])
    assert result["joint_bends"]["degrees"] <= FOLD_WARNING_DEGREES and result["warnings"] == []
    # the walk-like sneak is reported about the sneak (its base) and the walk (its style)
    back = second["results"][1]
    assert back["files"]["base"] == sneak and back["files"]["style"] == walk


def test_jerk_the_style_brings_is_said_to_be_the_styles():
    report = {
        "body_height": 170.0,
        "jerk": {"ratio": 2.3, "base": 1.0, "style_ratio": 4.8},
        "settings": {"amount": 1.0},
    }
    (line,) = report_warnings(report)
    assert "jerk is 2.3 times the base's" in line and "style clip's own is (4.8 times)" in line
    report["jerk"]["style_ratio"] = 1.1  # a smooth style: the shaking is the transfer's
    (line,) = report_warnings(report)
    assert "the result shakes" in line


def test_the_report_has_the_style_clips_own_jerk():
    walk, sneak = generate("walk"), generate("sneak")
    report = LiveTransfer(decompose_pair(walk, sneak), TransferSettings()).result().report
    jerk = report["jerk"]
    assert jerk["style"] > 0
    assert jerk["style_ratio"] == pytest.approx(jerk["style"] / jerk["base"])


def test_a_posture_past_the_style_is_not_moving_away():
    report = {
        "body_height": 170.0,
        "posture": {"base_to_style": 8.4, "result_to_style": 10.5, "share_of_the_way": 2.05},
        "settings": {"amount": 1.0},
    }
    assert report_warnings(report) == []  # went twice the way: past the style, not away
    report["posture"]["share_of_the_way"] = 0.3  # a third of the way and further off: away
    (line,) = report_warnings(report)
    assert "moves away from the style" in line


def test_the_share_of_the_way_is_measured_along_the_style(mocap_dir):
    from stylecomp.core.pipeline import transfer_with_neutral
    from stylecomp.io.bvh import load_motion

    run, old, normal = (
        load_motion(mocap_dir / f"bandai1_{n}_001.bvh") for n in ("run_normal", "walk_old", "walk_normal")
    )
    report = transfer_with_neutral(run, old, normal, TransferSettings()).report
    # the normal walk-to-old change, in the run's own measure, takes the run past the walks' change
    assert report["posture"]["share_of_the_way"] > 1.0
    assert not any("moves away" in w for w in report["warnings"])
    two = LiveTransfer(decompose_pair(normal, old), TransferSettings()).result().report
    assert 0.5 < two["posture"]["share_of_the_way"] < 1.2
