"""A style learnt from two clips (NEUTRAL, STYLE) applied to a third (BASE): the paper's
clumsy run from a clumsy walk (LiveApply, transfer_with_neutral, --neutral)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic_gait import gait

from stylecomp.cli import main
from stylecomp.core.decompose import StyleDecomposition
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import LiveApply, TransferSettings, transfer, transfer_with_neutral
from stylecomp.core.resample import resample
from stylecomp.io.bvh import load_motion
from stylecomp.samples import sample_path


def test_transform_gives_a_fitted_clip_its_own_sources():
    walk, sneak = gait(0.0, frames=90), gait(1.0, frames=75, phase0=0.3)
    d = StyleDecomposition(n_components=5).fit(walk, sneak)
    for clip, sources in ((walk, d.sources_a_), (sneak, d.sources_b_)):
        u, X, _ = d.transform(clip)
        np.testing.assert_allclose(u, sources, atol=1e-8)
    with pytest.raises(StylecompError, match="fps"):
        d.transform(resample(walk, 60.0))


def test_the_neutral_clip_as_base_is_the_two_clip_transfer():
    walk, sneak = gait(0.0, frames=120), gait(1.0, frames=100, phase0=0.3)
    two = transfer(walk, sneak)
    three = transfer_with_neutral(walk, sneak, walk)
    assert three.report["components"] == two.report["components"]
    np.testing.assert_allclose(world_positions(three.motion), world_positions(two.motion), atol=1e-9)
    # The posture measures: the base's posture plus the neutral-to-style change is the style's
    # own posture when the base is the neutral clip.
    for key in ("base_to_style", "result_to_style"):
        assert three.report["posture"][key] == pytest.approx(two.report["posture"][key], rel=1e-9)


def test_a_normal_walk_with_an_old_walks_style_matches_the_two_clip_result(mocap_dir):
    normal = load_motion(mocap_dir / "bandai1_walk_normal_001.bvh")
    old = load_motion(mocap_dir / "bandai1_walk_old_001.bvh")
    two = world_positions(transfer(normal, old).motion)
    three = world_positions(transfer_with_neutral(normal, old, normal).motion)
    height = np.ptp(world_positions(normal[:1])[0, :, 1])
    assert np.abs(three - two).max() < 1e-6 * height


def test_a_run_takes_the_style_change_and_keeps_its_own_steps():
    walk = gait(0.0, frames=120)
    sneak = gait(1.0, frames=100, phase0=0.3)
    run = gait(0.15, frames=60, cycle_s=0.6, phase0=0.1)  # faster steps, another clip
    d = StyleDecomposition(n_components=5).fit(walk, sneak)
    live = LiveApply(d, run, TransferSettings())
    result = live.result()
    r = result.report
    assert r["frames"]["kept"] and r["frame_time"]["kept"]
    assert r["root_path"]["max_deviation"] < 1e-9 * r["body_height"]
    assert r["bone_length"]["max_relative_error"] < 1e-9
    assert live.warp.dof.startswith("phase:") and live.neutral_warp.dof.startswith("phase:")
    assert r["neutral"]["frames"] == 120 and "selection" in r
    # The posture is measured against the run's own posture plus the walk-to-sneak change (a
    # run does not take the sneak's posture, it takes the sneak's change of it), and moves
    # towards it.
    assert "neutral" in r["posture"]["style"]
    assert r["posture"]["result_to_style"] < 0.5 * r["posture"]["base_to_style"]
    # The hips come down by about what separates the sneak from the walk (14 cm), not to the
    # sneak's height: the change is what is applied.
    hips = run.skeleton.index("Hips")
    drop = world_positions(result.motion)[:, hips, 1].mean() - world_positions(run)[:, hips, 1].mean()
    assert -18.0 < drop < -8.0
    # The run keeps its own cadence: its feet rise and fall when the run's do.
    foot = run.skeleton.index("LeftFoot")
    y_result, y_run = world_positions(result.motion)[:, foot, 1], world_positions(run)[:, foot, 1]
    assert np.corrcoef(y_result, y_run)[0, 1] > 0.9
    assert live.evaluate(0.0) is run


def test_the_command_line_neutral(tmp_path, capsys):
    out, report = tmp_path / "clumsy_run.bvh", tmp_path / "r.json"
    run, old, walk = (str(sample_path(n)) for n in ("run", "oldwalk", "walk"))
    assert main(["transfer", run, old, "--neutral", walk, "-o", str(out), "--report", str(report)]) == 0
    document = json.loads(report.read_text())
    assert document["schema"] == "stylecomp-transfer-report/2" and len(document["results"]) == 1
    data = document["results"][0]
    assert data["files"]["neutral"] == walk and data["frames"]["kept"]
    assert load_motion(out).num_frames == load_motion(run).num_frames
    assert "covering" in capsys.readouterr().out
    assert (
        main(["transfer", run, old, "--neutral", walk, "-o", str(out), "--both", str(tmp_path / "b.bvh")])
        == 2
    )
    assert main(["transfer", run, old, "--neutral", walk, "-o", walk]) == 2
