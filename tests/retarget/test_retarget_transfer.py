"""Style transfer from a clip on another skeleton: in the engine, on the command line, on real rigs.

* From a renamed, re-posed copy of the base's own skeleton the transfer equals the
  same-skeleton transfer.
* ``stylecomp transfer``/``decompose``/``map``/``retarget``/``info`` on such clips.
* Bandai-Namco and CMU both ways: the result keeps the base's skeleton exactly, its frames,
  frame time and root path, no joint bends more than 10 degrees past what the inputs do, and
  the feet skate no more than the base's.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from retarget_rigs import a_pose, cmu_names, renamed, walk, with_extra_spine, z_up

from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import TransferSettings, transfer
from stylecomp.core.trajectory import body_height, find_translation_joint, ground_path
from stylecomp.io.bvh import load_motion, read_bvh, save_motion
from stylecomp.retarget.mapping import auto_map
from stylecomp.retarget.solve import bend_angles, retarget
from stylecomp.retarget.up import detect_up

BASE = walk(seed=2)
STYLE = walk(seed=1, hunch=25.0, stride=0.8, frames=150)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "stylecomp", *args], capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize(
    "copy",
    [cmu_names, lambda m: renamed(m, lambda n: "mixamorig:" + n), lambda m: cmu_names(z_up(a_pose(m)))],
    ids=["cmu names", "prefix", "z-up a-pose"],
)
def test_transfer_from_a_renamed_copy_equals_the_same_skeleton_transfer(copy):
    same = transfer(BASE, STYLE)
    other = copy(STYLE)
    moved = retarget(other, BASE, auto_map(BASE, other, "y", detect_up(other)[0]), detect_up(other)[0], "y")
    crossed = transfer(BASE, moved.motion)
    assert crossed.motion.skeleton is BASE.skeleton
    a, b = world_positions(same.motion, end_sites=True), world_positions(crossed.motion, end_sites=True)
    assert np.abs(a - b).max() < 1e-6 * body_height(BASE)
    assert [c["index"] for c in same.report["components"]] == [
        c["index"] for c in crossed.report["components"]
    ]


def test_cli_transfer_across_skeletons_writes_the_base_skeleton(tmp_path):
    base, style = tmp_path / "base.bvh", tmp_path / "style.bvh"
    save_motion(base, BASE)
    save_motion(style, cmu_names(z_up(a_pose(STYLE))))
    same_style = tmp_path / "same.bvh"
    save_motion(same_style, STYLE)
    out, ref, report = tmp_path / "out.bvh", tmp_path / "ref.bvh", tmp_path / "r.json"
    run = _cli("transfer", str(base), str(style), "-o", str(out), "--report", str(report))
    assert run.returncode == 0, run.stderr
    assert "retarget" in run.stdout and "points mapped" in run.stdout
    assert _cli("transfer", str(base), str(same_style), "-o", str(ref)).returncode == 0
    got, want = read_bvh(out), read_bvh(ref)
    assert got.skeleton.names == read_bvh(base).skeleton.names
    np.testing.assert_allclose(got.skeleton.offsets, read_bvh(base).skeleton.offsets)
    assert got.num_frames == BASE.num_frames and got.frame_time == read_bvh(base).frame_time
    pos_got = world_positions(got.to_motion(), end_sites=True)
    pos_want = world_positions(want.to_motion(), end_sites=True)
    assert np.abs(pos_got - pos_want).max() < 1e-5 * body_height(BASE)
    data = json.loads(report.read_text())["results"][0]  # the report's one schema (a list of results)
    assert data["retarget"]["up"] == {"style": "z", "base": "y"}
    assert data["retarget"]["mapped"]["LeftUpLeg"] == "LeftHip"
    assert data["retarget"]["direction_error_deg"]["L.leg"]["max"] < 1e-3


def test_cli_map_writes_an_editable_file_that_transfer_reads(tmp_path):
    base, style = tmp_path / "base.bvh", tmp_path / "style.bvh"
    save_motion(base, with_extra_spine(BASE))
    save_motion(style, cmu_names(STYLE))
    path = tmp_path / "map.json"
    run = _cli("map", str(base), str(style), "-o", str(path))
    assert run.returncode == 0, run.stderr
    assert "LeftUpLeg" in run.stdout and "LeftHip" in run.stdout and "conf." in run.stdout
    data = json.loads(path.read_text())
    assert data["joints"]["LeftArm"] == "LeftShoulder" and data["joints"]["Spine1b"] is None
    assert 0.0 < data["confidence"]["LeftArm"] <= 1.0
    data["joints"]["LeftLeg"] = "RightKnee"  # an edit the transfer must honour
    path.write_text(json.dumps(data))
    out = tmp_path / "out.bvh"
    run = _cli("retarget", str(style), "--onto", str(base), "-o", str(out), "--map", str(path))
    assert run.returncode == 0, run.stderr
    moved = load_motion(out)
    assert moved.skeleton.names == with_extra_spine(BASE).skeleton.names
    knee = moved.skeleton.index("LeftLeg")
    source = cmu_names(STYLE)
    sk = source.skeleton
    # The left thigh now follows the source's right thigh (half way between that bone and
    # the chord from the left hip, as for any joint whose parent is not its parent's
    # counterpart), no longer its left one.
    r, s = world_positions(moved), world_positions(source)
    mine = r[:, knee] - r[:, moved.skeleton.index("LeftUpLeg")]

    def cos(v):
        return np.sum(mine * v, -1) / np.linalg.norm(mine, axis=-1) / np.linalg.norm(v, axis=-1)

    right = cos(s[:, sk.index("RightKnee")] - s[:, sk.index("RightHip")])
    left = cos(s[:, sk.index("LeftKnee")] - s[:, sk.index("LeftHip")])
    assert right.min() > 0.95 and right.mean() > left.mean() + 0.02


def test_cli_bad_map_is_one_line_exit_2(tmp_path):
    base, style = tmp_path / "base.bvh", tmp_path / "style.bvh"
    save_motion(base, BASE)
    save_motion(style, cmu_names(STYLE))
    bad = tmp_path / "map.json"
    bad.write_text('{"joints": {"LeftUpLeg": "LeftHipp"}}')
    run = _cli("transfer", str(base), str(style), "-o", str(tmp_path / "o.bvh"), "--map", str(bad))
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "LeftHipp" in run.stderr and str(bad) in run.stderr
    assert not (tmp_path / "o.bvh").exists()


def test_cli_info_reports_the_detected_up_axis_and_the_real_height(tmp_path):
    path = tmp_path / "zup.bvh"
    save_motion(path, z_up(BASE))
    run = _cli("info", str(path), "--json")
    assert run.returncode == 0, run.stderr
    info = json.loads(run.stdout)
    assert info["up"] == "z" and info["up_detected"]
    assert info["height"] == pytest.approx(body_height(BASE, "y"), rel=1e-6)
    forced = json.loads(_cli("info", str(path), "--json", "--up", "y").stdout)
    assert forced["up"] == "y" and not forced["up_detected"] and forced["height"] < 0.7 * info["height"]


def test_cli_decompose_across_skeletons(tmp_path):
    base, style = tmp_path / "base.bvh", tmp_path / "style.bvh"
    save_motion(base, BASE)
    save_motion(style, cmu_names(STYLE))
    run = _cli("decompose", str(base), str(style), "--json")
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    assert data["retarget"]["mapped"]["LeftArm"] == "LeftShoulder"
    assert data["b"]["frames"] == STYLE.num_frames


# ------------------------------------------------------------------ real rigs


def _bend_excess(result, inputs) -> float:
    """How far (degrees) any joint of ``result`` bends past the most either input bends it."""
    names, got = bend_angles(result)
    limit = np.full(len(names), -np.inf)
    for motion in inputs:
        theirs, angles = bend_angles(motion)
        where = {n: i for i, n in enumerate(theirs)}
        for k, n in enumerate(names):
            if n in where:
                limit[k] = max(limit[k], angles[:, where[n]].max())
    return float((got.max(axis=0) - limit).max())


PAIRS = [
    ("bandai1_walk_normal_001.bvh", "cmu_131_02.bvh"),
    ("cmu_131_02.bvh", "bandai1_walk_old_001.bvh"),
    ("bandai1_walk_proud_001.bvh", "cmu_131_01.bvh"),
    ("cmu_131_01.bvh", "bandai1_walk_tired_001.bvh"),
]


def _cross(mocap_dir, base_name, style_name):
    base, style = load_motion(mocap_dir / base_name), load_motion(mocap_dir / style_name)
    up_b, up_s = detect_up(base)[0], detect_up(style)[0]
    jmap = auto_map(base, style, up_b, up_s)
    moved = retarget(style, base, jmap, up_s, up_b)
    joints = set(base.skeleton.names)
    settings = TransferSettings(keep_base=[n for n in moved.free if n in joints] or None)
    return base, style, (up_b, up_s), moved, transfer(base, moved.motion, settings)


@pytest.fixture(scope="module")
def crossed():
    """``crossed(mocap_dir, base_name, style_name)`` is ``_cross`` of that pair, worked out
    once per module: both real-rig tests read the same pair's retarget and transfer (and
    neither changes them)."""
    cache: dict[tuple, tuple] = {}

    def cross(mocap_dir, base_name, style_name):
        key = (str(mocap_dir), base_name, style_name)
        if key not in cache:
            cache[key] = _cross(mocap_dir, base_name, style_name)
        return cache[key]

    return cross


@pytest.mark.parametrize("base_name, style_name", PAIRS)
def test_real_rigs_both_ways(mocap_dir, crossed, base_name, style_name):
    base, style, ups, moved, result = crossed(mocap_dir, base_name, style_name)
    assert ups == ("y", "y")
    for chain in ("spine", "L.arm", "R.arm", "L.leg", "R.leg"):
        assert moved.errors[chain]["bones"] >= 2 and moved.errors[chain]["max"] < 1e-3, (chain, moved.errors)
    motion = result.motion
    # The base's skeleton exactly, its frames, frame time and root path.
    assert motion.skeleton is base.skeleton
    assert motion.num_frames == base.num_frames and motion.frame_time == base.frame_time
    height = body_height(base, "y")
    np.testing.assert_allclose(ground_path(motion), ground_path(base), atol=1e-6 * height)
    r = world_positions(motion, end_sites=True)
    sk = base.skeleton
    hips = find_translation_joint(base)
    bones = np.array([j for j in range(sk.num_joints) if sk.parents[j] >= 0 and j != hips])
    lengths = np.linalg.norm(r[:, bones] - r[:, sk.parents[bones]], axis=-1)
    b = world_positions(base, end_sites=True)
    base_lengths = np.linalg.norm(b[:, bones] - b[:, sk.parents[bones]], axis=-1)
    assert np.abs(lengths - base_lengths).max() < 1e-6 * height
    assert result.report["components"]
    # The retargeted clip bends no joint more than 10 degrees past what the base or the source
    # (at the joint's counterpart) do.
    names, bends = bend_angles(moved.motion)
    src_names, src_bends = bend_angles(style)
    base_names, base_bends = bend_angles(base)
    for k, name in enumerate(names):
        limit = base_bends[:, base_names.index(name)].max()
        mate = moved.mapping.pairs.get(name)
        if mate in src_names:
            limit = max(limit, src_bends[:, src_names.index(mate)].max())
        assert bends[:, k].max() <= limit + 10.0, name
    # Feet skate no more than the base's.
    skating = result.report["foot_skating"]
    assert skating is not None and skating["ratio"] <= 1.0 + 1e-6, skating


@pytest.mark.parametrize("base_name, style_name", PAIRS)
def test_real_rigs_no_joint_bends_past_the_inputs(mocap_dir, crossed, base_name, style_name):
    base, _, _, moved, result = crossed(mocap_dir, base_name, style_name)
    assert _bend_excess(result.motion, [base, moved.motion]) <= 10.0


def test_retargeted_bends_follow_the_source(mocap_dir):
    # Mapped joints bend as their counterparts in the source do: the knee of the Bandai rig
    # retargeted from CMU bends as CMU's knee.
    base, style = (
        load_motion(mocap_dir / "bandai1_walk_normal_001.bvh"),
        load_motion(mocap_dir / "cmu_131_02.bvh"),
    )
    jmap = auto_map(base, style)
    moved = retarget(style, base, jmap)
    names_r, bends_r = bend_angles(moved.motion)
    names_s, bends_s = bend_angles(style)
    for joint in ("LowerLeg_L", "LowerLeg_R", "LowerArm_L", "Foot_R"):
        mine = bends_r[:, names_r.index(joint)]
        theirs = bends_s[:, names_s.index(jmap.pairs[joint])]
        assert np.abs(mine - theirs).max() < 1e-3, joint
