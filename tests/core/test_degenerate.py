"""Degenerate motions through the engine and the command line.

Each case either gives a sensible result (checked for what a user would look at: the frames,
finite values, exact bones, the note that explains it) or a one-line StylecompError, which
the command line prints as one line with exit status 2 and no traceback. The cases and what
the program does with each are listed in ``docs/hostile-inputs.md``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from synthetic_bodies import walking
from synthetic_gait import gait

from stylecomp.cli import main
from stylecomp.core.decompose import StyleDecomposition
from stylecomp.core.dtw import time_warp
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.pipeline import MAX_AMOUNT, LiveScale, LiveTransfer, TransferSettings, transfer
from stylecomp.core.skeleton import Skeleton
from stylecomp.core.vocabulary import MAX_COMPONENTS
from stylecomp.io.bvh import load_motion, read_bvh, save_motion
from stylecomp.samples import sample_path

ROT3 = ("Zrotation", "Xrotation", "Yrotation")


# ------------------------------------------------------------------------- clips
@pytest.fixture(scope="module")
def walk() -> Motion:
    return gait(0.0, frames=60)


@pytest.fixture(scope="module")
def sneak() -> Motion:
    return gait(1.0, frames=66)


def held(motion: Motion) -> Motion:
    """Every frame the first one: nothing moves at all."""
    f = motion.num_frames
    return motion.with_arrays(np.repeat(motion.rotations[:1], f, 0), np.repeat(motion.translations[:1], f, 0))


def root_only(motion: Motion) -> Motion:
    """The body frozen in its first pose; only the root travels and turns."""
    moved = held(motion)
    moved.rotations[:, 0] = motion.rotations[:, 0]
    moved.translations[:, 0] = motion.translations[:, 0]
    return moved


def scaled(motion: Motion, factor: float) -> Motion:
    """The clip in other length units (x 10: millimetres from centimetres)."""
    sk = motion.skeleton
    skeleton = Skeleton(
        sk.names, sk.parents, sk.offsets * factor, sk.channels, sk.end_parents, sk.end_offsets * factor
    )
    return Motion(skeleton, motion.frame_time, motion.rotations.copy(), motion.translations * factor)


def zero_length_twins(motion: Motion, seed: int = 0) -> Motion:
    """Every joint followed by a zero-length joint (``<name>_twist``) that carries its
    children and turns a little: a zero-length bone at every joint, as CMU has at a few."""
    sk, rng = motion.skeleton, np.random.default_rng(seed)
    names, parents, offsets, channels, twin = [], [], [], [], {}
    for j, name in enumerate(sk.names):
        parent = -1 if sk.parents[j] < 0 else twin[int(sk.parents[j])]
        names += [name, f"{name}_twist"]
        parents += [parent, len(names) - 2]
        offsets += [sk.offsets[j], np.zeros(3)]
        channels += [sk.channels[j], ROT3]
        twin[j] = len(names) - 1
    skeleton = Skeleton(
        names, parents, offsets, channels, [twin[int(p)] for p in sk.end_parents], sk.end_offsets
    )
    f, J = motion.num_frames, sk.num_joints
    wobble = np.radians(4.0) * np.sin(np.linspace(0, 6, f)[:, None, None] + rng.uniform(0, 6, (1, J, 3)))
    from scipy.spatial.transform import Rotation

    twist = Rotation.from_rotvec(wobble.reshape(-1, 3)).as_quat().reshape(f, J, 4)
    rotations = np.stack([motion.rotations, twist], axis=2).reshape(f, 2 * J, 4)
    translations = np.stack([motion.translations, np.zeros((f, J, 3))], axis=2).reshape(f, 2 * J, 3)
    return Motion(skeleton, motion.frame_time, rotations, translations)


def bone_error(result: Motion) -> float:
    """Largest relative change of a bone's length against the skeleton's, over all frames."""
    p = world_positions(result)
    sk = result.skeleton
    child = np.flatnonzero((sk.parents >= 0) & (sk.bone_lengths() > 0))
    lengths = np.linalg.norm(p[:, child] - p[:, sk.parents[child]], axis=-1)
    return float(np.max(np.abs(lengths / sk.bone_lengths()[child] - 1.0), initial=0.0))


def assert_valid(motion: Motion, like: Motion) -> None:
    """A motion a user can export: base's skeleton and timing, finite, bones exact."""
    assert motion.skeleton.names == like.skeleton.names
    assert motion.num_frames == like.num_frames and motion.frame_time == like.frame_time
    assert np.isfinite(motion.rotations).all() and np.isfinite(motion.translations).all()
    assert np.allclose(np.linalg.norm(motion.rotations, axis=-1), 1.0)
    assert bone_error(motion) < 1e-9


def quat_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest rotation angle (radians) between two quaternion arrays."""
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    chord = np.linalg.norm(a - sign * b, axis=-1)  # arcsin of the chord: exact near zero, unlike arccos
    return float(np.max(4 * np.arcsin(np.clip(chord / 2, 0, 1))))


# ----------------------------------------------------------- the API, case by case
def test_a_clip_transferred_onto_itself_is_the_clip(walk):
    result = transfer(walk, walk)
    assert quat_distance(result.motion.rotations, walk.rotations) < 1e-9
    assert np.allclose(result.motion.translations, walk.translations, atol=1e-9)
    assert any("same motion" in n for n in result.report["notes"])
    assert max(c["separation"] for c in result.report["components"]) < 1e-6


def test_clips_of_different_skeletons_are_refused_naming_the_joints(walk):
    with pytest.raises(StylecompError, match=r"missing in B: .*LeftUpLeg.*missing in A: .*LHipJoint"):
        StyleDecomposition().fit(walk, walking(60))
    with pytest.raises(StylecompError, match=r"missing in A: joint_Root"):
        transfer(walk, gait(1.0, frames=60, ground_root=True))


@pytest.mark.parametrize("frames", [0, 1])
@pytest.mark.parametrize("short", ["a", "b"])
def test_a_one_frame_clip_needs_two_frames(walk, sneak, short, frames):
    a, b = (walk[:frames], sneak) if short == "a" else (walk, sneak[:frames])
    label = short.upper()
    with pytest.raises(
        StylecompError, match=rf"clip {label} has {frames} frame\(s\); a decomposition needs at least 2"
    ):
        StyleDecomposition().fit(a, b)


@pytest.mark.parametrize("frames", [2, 3])
@pytest.mark.parametrize("both", [False, True])
def test_two_and_three_frame_clips_give_a_valid_result(walk, sneak, frames, both):
    base = walk[:frames]
    result = transfer(base, sneak[:frames] if both else sneak)
    assert_valid(result.motion, base)
    assert any(f"{frames} frames are too few to filter" in n for n in result.report["notes"])
    if both:
        # Two 2-frame clips have 3 free rows once centred: k = 5 cannot be honoured.
        assert any("rank" in n for n in result.report["notes"]) == (frames == 2)


def test_a_one_frame_clip_can_still_be_time_warped(walk):
    warp = time_warp(walk[:1], walk)
    assert warp.style_time.shape == (1,) and np.isfinite(warp.style_time).all()
    assert "does not move" in warp.note


def test_a_motionless_base_takes_the_style(walk, sneak):
    base = held(walk)
    result = transfer(base, sneak)
    assert_valid(result.motion, base)
    assert "base clip does not move" in " ".join(result.report["notes"])
    assert result.warp.dof.startswith("auto: linear")
    # Uniform time: the style clip is read from its first frame to its last.
    assert result.warp.style_time[0] == 0 and result.warp.style_time[-1] == sneak.num_frames - 1
    posture = result.report["posture"]
    assert posture["result_to_style"] < 0.6 * posture["base_to_style"]
    # The pose now moves with the style component, where the base never did.
    assert np.ptp(world_positions(result.motion)[:, 0, 1]) > 1.0


def test_a_motionless_style_gives_its_pose(walk, sneak):
    style = held(sneak)
    result = transfer(walk, style)
    assert_valid(result.motion, walk)
    assert "style clip does not move" in " ".join(result.report["notes"])
    posture = result.report["posture"]
    assert posture["result_to_style"] < 0.6 * posture["base_to_style"]


def test_two_identical_motionless_clips_are_refused(walk):
    with pytest.raises(StylecompError, match="neither clip moves"):
        transfer(held(walk), held(walk))


def test_only_the_root_moving(walk, sneak):
    base = root_only(walk)
    result = transfer(base, sneak)
    assert_valid(result.motion, base)
    root = result.report["root_path"]
    assert root["max_deviation_percent_height"] < 1e-6  # the base's ground path, exactly
    assert result.report["posture"]["result_to_style"] < 0.6 * result.report["posture"]["base_to_style"]
    # Both clips frozen bodies: the only data left is the hips' height and the pelvis's yaw.
    both = transfer(base, root_only(sneak))
    assert_valid(both.motion, base)


def test_k_larger_than_the_rank_is_clipped_with_a_note(walk, sneak):
    d = StyleDecomposition(n_components=MAX_COMPONENTS).fit(walk, sneak)
    assert 1 <= d.n_components_ < MAX_COMPONENTS
    assert d.mixing_.shape[1] == d.n_components_
    assert any(
        f"{MAX_COMPONENTS} components asked for but the data has rank {d.n_components_}" in n
        for n in d.notes_
    )
    assert d.explained_variance_ > 1 - 1e-9  # all of the data's rank: all of the data


def test_fastica_that_does_not_converge_still_gives_its_best_estimate(walk, sneak):
    good = StyleDecomposition(n_components=4).fit(walk, sneak)
    bad = StyleDecomposition(n_components=4, max_iter=1, tol=0.0).fit(walk, sneak)
    assert good.converged_ and not bad.converged_
    note = " ".join(bad.notes_)
    assert "did not converge in 1 iterations" in note
    assert "another seed" in note and "fewer components" in note
    # An unconverged ICA is still a rotation of the same principal subspace: its components
    # together explain as much as the converged ones.
    assert bad.explained_variance_ == pytest.approx(good.explained_variance_, abs=1e-9)
    assert np.allclose(bad.reconstruct(), good.reconstruct(), atol=1e-8 * np.abs(good.mean_).max())
    assert_valid(LiveTransfer(bad).evaluate(), walk)


def test_a_style_clip_at_another_frame_rate_is_resampled(walk):
    style = gait(1.0, frames=4 * 66, fps=120.0)
    result = transfer(walk, style)
    assert_valid(result.motion, walk)
    assert "style clip resampled from 120 to 30 fps" in result.report["notes"]


@pytest.fixture(scope="module")
def live(walk, sneak) -> LiveTransfer:
    return LiveTransfer(StyleDecomposition().fit(walk, sneak))


@pytest.mark.parametrize("amount", [-100.0, 1e3, MAX_AMOUNT, -MAX_AMOUNT])
def test_extreme_finite_amounts_give_an_exportable_motion(live, walk, amount, tmp_path):
    motion = live.evaluate(amount)
    assert_valid(motion, walk)
    save_motion(tmp_path / "far.bvh", motion)
    assert np.isfinite(read_bvh(tmp_path / "far.bvh").values).all()


@pytest.mark.parametrize(
    "amount, message",
    [
        (float("nan"), "finite"),
        (float("inf"), "finite"),
        (-float("inf"), "finite"),
        (1e7, "between -1e\\+06 and 1e\\+06"),
        (-1e300, "between"),
    ],
)
def test_unusable_amounts_are_refused(live, walk, amount, message):
    with pytest.raises(StylecompError, match=message):
        live.evaluate(amount)
    with pytest.raises(StylecompError, match=message):
        live.result(amount)
    with pytest.raises(StylecompError, match=message):
        LiveScale(live.decomp, "a").evaluate(amount)


def test_a_warp_dof_that_does_not_exist_suggests_close_names(walk, sneak):
    with pytest.raises(StylecompError, match=r"unknown warp DOF 'LeftFot\.y'; close matches: LeftFoot\.y"):
        time_warp(walk, sneak, "LeftFot.y")
    assert time_warp(walk, sneak, "leftfoot.Y").dof == "LeftFoot.y"  # unique up to case
    with pytest.raises(StylecompError, match="close matches: LeftUpLeg.Xrotation"):
        LiveTransfer(StyleDecomposition().fit(walk, sneak), TransferSettings(warp_dof="LeftUpLeg.Xrotaton"))


def test_a_warp_dof_that_never_moves_is_refused(walk, sneak):
    # The figure never turns its upper arms about their own Y axis.
    with pytest.raises(StylecompError, match="'LeftArm.Yrotation' does not move in the base clip"):
        time_warp(walk, sneak, "LeftArm.Yrotation")


@pytest.mark.parametrize("band", [float("nan"), -0.1])
def test_a_bad_warp_band_is_refused(walk, sneak, band):
    with pytest.raises(StylecompError, match="warp band"):
        time_warp(walk, sneak, band=band)


@pytest.mark.parametrize(
    "damage, message",
    [
        ("nan rotation", "a non-finite rotation or translation at frame 5, joint Neck"),
        ("inf translation", "a non-finite rotation or translation at frame 5, joint Hips"),
        ("zero quaternion", "a zero-length quaternion at frame 5, joint Neck"),
    ],
)
def test_a_motion_built_in_code_with_broken_arrays_is_refused(walk, sneak, damage, message):
    bad = walk.copy()
    if damage == "nan rotation":
        bad.rotations[5, 3] = np.nan
    elif damage == "inf translation":
        bad.translations[5, 0, 1] = np.inf
    else:
        bad.rotations[5, 3] = 0.0
    with pytest.raises(StylecompError, match=f"clip B has {message}"):
        StyleDecomposition().fit(sneak, bad)


def _single_joint(seed: int) -> Motion:
    sk = Skeleton(
        ["Hips"],
        [-1],
        [[0, 0, 0]],
        [("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")],
        [0],
        [[0, 10, 0]],
    )
    values = np.cumsum(np.random.default_rng(seed).normal(size=(60, 6)), axis=0)
    return Motion.from_channels(sk, values, 1 / 30)


def _two_roots(seed: int) -> Motion:
    pos_rot = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    sk = Skeleton(
        ["A", "A1", "B", "B1"],
        [-1, 0, -1, 2],
        [[0, 0, 0], [0, 10, 0], [50, 0, 0], [0, 10, 0]],
        [pos_rot, ROT3, pos_rot, ROT3],
        [1, 3],
        [[0, 5, 0], [0, 5, 0]],
    )
    values = np.cumsum(np.random.default_rng(seed).normal(size=(60, 18)), axis=0)
    return Motion.from_channels(sk, values, 1 / 30)


@pytest.mark.parametrize("make", [_single_joint, _two_roots], ids=["single joint", "two roots"])
def test_a_body_without_legs_is_transferred_without_keeping_feet(make):
    base = make(0)
    result = transfer(base, make(1))
    assert_valid(result.motion, base)
    assert any(n.startswith("feet not kept") for n in result.report["notes"])
    assert result.report["foot_skating"] is None


@pytest.mark.parametrize("base_frames, style_frames", [(60, 3), (3, 600), (60, 3000)])
def test_clips_of_very_different_lengths(base_frames, style_frames):
    base = gait(0.0, frames=base_frames)
    result = transfer(base, gait(1.0, frames=style_frames))
    assert_valid(result.motion, base)
    t = result.warp.style_time
    assert np.all(np.diff(t) >= 0) and t[0] >= 0 and t[-1] <= style_frames - 1


def _relaid(motion: Motion, changes: dict[str, tuple[str, ...]]) -> Motion:
    """The same motion written with other channel orders for some joints."""
    sk = motion.skeleton
    channels = [changes.get(name, c) for name, c in zip(sk.names, sk.channels)]
    skeleton = Skeleton(sk.names, sk.parents, sk.offsets, channels, sk.end_parents, sk.end_offsets)
    return Motion(skeleton, motion.frame_time, motion.rotations, motion.translations)


def _taller(motion: Motion, factor: float = 1.2) -> Motion:
    """Another performer on the same rig: every bone ``factor`` times as long."""
    sk = motion.skeleton
    skeleton = Skeleton(
        sk.names, sk.parents, sk.offsets * factor, sk.channels, sk.end_parents, sk.end_offsets * factor
    )
    return Motion(skeleton, motion.frame_time, motion.rotations, motion.translations * factor)


@pytest.mark.parametrize("representation", ["points", "quaternions", "euler"])
@pytest.mark.parametrize("direction", ["a_gets_b", "b_gets_a"])
def test_another_performer_on_the_same_rig_keeps_each_clips_bones(representation, direction):
    # Six channels on every joint, as Bandai-Namco writes: the translations restate the
    # offsets, which differ between the performers. They are proportions, not style.
    a = gait(0.0, frames=60, ground_root=True)
    b = _taller(gait(1.0, frames=66, ground_root=True))
    result = transfer(a, b, TransferSettings(direction=direction), representation=representation)
    base = a if direction == "a_gets_b" else b
    assert result.motion.skeleton is base.skeleton
    assert result.report["bone_length"]["max_relative_error"] < 1e-9


@pytest.mark.parametrize("representation", ["points", "quaternions", "euler"])
@pytest.mark.parametrize("direction", ["a_gets_b", "b_gets_a"])
def test_the_same_motion_in_another_channel_layout_transfers_the_same(walk, sneak, representation, direction):
    # Two releases of one rig (CMU's BVH releases list some joints' rotations in other orders).
    other = _relaid(
        sneak,
        {
            "Spine": ("Yrotation", "Xrotation", "Zrotation"),
            "LeftForeArm": ("Xrotation", "Yrotation", "Zrotation"),
        },
    )
    settings = TransferSettings(direction=direction)
    same = transfer(walk, sneak, settings, representation=representation).motion
    relaid = transfer(walk, other, settings, representation=representation).motion
    assert np.abs(world_positions(relaid) - world_positions(same)).max() < 1e-9
    base = walk if direction == "a_gets_b" else other
    assert relaid.skeleton.channels == base.skeleton.channels  # written as the base's file was


# ----------------------------------------------------------------- units and bones
@pytest.fixture(scope="module")
def samples() -> tuple[Motion, Motion]:
    """The bundled walk and sneak, which plant their feet (the synthetic gait slides)."""
    return load_motion(sample_path("walk"))[:90], load_motion(sample_path("sneak"))[:100]


@pytest.mark.parametrize("factor", [0.01, 10.0, 1000.0])
def test_any_length_unit_gives_the_same_result_up_to_scale(samples, factor):
    base, style = samples
    ref = transfer(base, style)
    other = transfer(scaled(base, factor), scaled(style, factor))
    p_ref = world_positions(ref.motion, end_sites=True)
    p = world_positions(other.motion, end_sites=True) / factor
    height = ref.report["body_height"]
    assert np.abs(p - p_ref).max() < 1e-9 * height
    for c, c_ref in zip(other.report["components"], ref.report["components"], strict=True):
        assert c["index"] == c_ref["index"]
        assert c["variance_share"] == pytest.approx(c_ref["variance_share"], abs=1e-9)
    assert other.report["notes"] == ref.report["notes"]
    # Contacts (thresholds in body heights) and the skating measured on them.
    skate, skate_ref = other.report["foot_skating"], ref.report["foot_skating"]
    assert skate_ref["ratio"] is not None
    assert skate["ratio"] == pytest.approx(skate_ref["ratio"], rel=1e-6)
    assert skate["contact_fraction"] == skate_ref["contact_fraction"] > 0.2


def test_zero_length_bones_at_every_joint(walk, sneak):
    base, style = zero_length_twins(walk), zero_length_twins(sneak, seed=1)
    for representation in ("points", "quaternions"):
        result = transfer(base, style, representation=representation)
        assert_valid(result.motion, base)
        posture = result.report["posture"]
        assert posture["result_to_style"] < 0.6 * posture["base_to_style"]


def test_zero_length_bones_of_a_real_cmu_clip(mocap_dir):
    a = load_motion(mocap_dir / "cmu_131_01.bvh")[:240]
    b = load_motion(mocap_dir / "cmu_131_02.bvh")[:240]
    assert np.any(a.skeleton.bone_lengths()[1:] == 0)
    result = transfer(a, b)
    assert_valid(result.motion, a)


# -------------------------------------------------------------- the command line
@pytest.fixture(scope="module")
def files(tmp_path_factory, walk, sneak) -> Path:
    """The degenerate clips as BVH files."""
    d = tmp_path_factory.mktemp("degenerate")
    clips = {
        "walk": walk,
        "sneak": sneak,
        "walk1": walk[:1],
        "walk2": walk[:2],
        "held": held(walk),
        "other": walking(60),
        "sneak120": gait(1.0, frames=4 * 66, fps=120.0),
    }
    for name, motion in clips.items():
        save_motion(d / f"{name}.bvh", motion)
    return d


def _cli(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _refused(code: int, err: str, *needles: str) -> None:
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("stylecomp: error: ")
    for needle in needles:
        assert needle in err


@pytest.mark.parametrize("command", ["decompose", "transfer"])
@pytest.mark.parametrize(
    "a, b, needles",
    [
        ("walk1", "sneak", ["clip A has 1 frame(s); a decomposition needs at least 2"]),
        ("held", "held", ["neither clip moves"]),
    ],
)
def test_the_cli_refuses_what_cannot_be_decomposed_in_one_line(
    files, capsys, command, a, b, needles, tmp_path
):
    out = tmp_path / "out.bvh"
    extra = ["-o", out] if command == "transfer" else []
    code, _, err = _cli(capsys, command, files / f"{a}.bvh", files / f"{b}.bvh", *extra)
    _refused(code, err, *needles)
    assert not out.exists()


@pytest.mark.parametrize("command", ["decompose", "transfer"])
def test_the_cli_retargets_a_clip_on_another_skeleton(files, capsys, command, tmp_path):
    # Refused before issue 13 ("clips have different joints"); now put onto A's skeleton.
    out = tmp_path / "out.bvh"
    extra = ["-o", out] if command == "transfer" else []
    code, stdout, err = _cli(capsys, command, files / "walk.bvh", files / "other.bvh", *extra)
    assert code == 0 and err == ""
    assert "retargeted onto walk.bvh's skeleton" in stdout
    if command == "transfer":
        assert_valid(load_motion(out), load_motion(files / "walk.bvh"))


@pytest.mark.parametrize(
    "b, args, note",
    [
        ("walk", [], "same motion"),
        ("sneak", ["-k", "64"], "64 components asked for but the data has rank"),
        ("sneak120", [], "style clip resampled from 120 to 30 fps"),
    ],
)
def test_the_cli_transfers_degenerate_pairs_with_a_note(files, capsys, tmp_path, b, args, note):
    out = tmp_path / "out.bvh"
    code, stdout, err = _cli(capsys, "transfer", files / "walk.bvh", files / f"{b}.bvh", "-o", out, *args)
    # Nothing on stderr but the report's warnings: every component of a rank-limited fit
    # transferred at once shakes (jerk 16 times the base's), and the report says so.
    assert code == 0 and all(line.startswith("stylecomp: warning: ") for line in err.splitlines())
    assert any(line.startswith("note: ") and note in line for line in stdout.splitlines())
    assert_valid(load_motion(out), load_motion(files / "walk.bvh"))


@pytest.mark.parametrize(
    "base, style, note",
    [
        ("walk2", "sneak", "low-pass skipped: 2 frames are too few to filter"),
        ("held", "sneak", "the base clip does not move"),
        ("walk", "held", "the style clip does not move"),
    ],
)
def test_the_cli_transfers_short_and_motionless_clips(files, capsys, tmp_path, base, style, note):
    out = tmp_path / "out.bvh"
    code, stdout, err = _cli(capsys, "transfer", files / f"{base}.bvh", files / f"{style}.bvh", "-o", out)
    # Nothing on stderr but the report's warnings (a walk given a held pose's components
    # loses their motion abruptly: jerk 2.7 times the base's, which the report says).
    assert code == 0 and all(line.startswith("stylecomp: warning: ") for line in err.splitlines())
    assert note in stdout
    assert_valid(load_motion(out), load_motion(files / f"{base}.bvh"))


def test_the_cli_warns_on_stderr_when_fastica_does_not_converge(files, capsys, tmp_path):
    out, report = tmp_path / "out.bvh", tmp_path / "r.json"
    code, stdout, err = _cli(
        capsys,
        "transfer",
        files / "walk.bvh",
        files / "sneak.bvh",
        "-o",
        out,
        "--max-iter",
        "1",
        "--report",
        report,
    )
    assert code == 0
    assert err.startswith("stylecomp: warning: FastICA did not converge in 1 iterations")
    assert err.count("\n") == 1 and "another seed" in err
    assert "wrote" in stdout and "did not converge" not in stdout
    assert_valid(load_motion(out), load_motion(files / "walk.bvh"))
    assert any("did not converge" in n for n in json.loads(report.read_text())["results"][0]["notes"])
    code, stdout, err = _cli(capsys, "decompose", files / "walk.bvh", files / "sneak.bvh", "--max-iter", "1")
    assert code == 0 and err.startswith("stylecomp: warning: FastICA did not converge")
    assert "did NOT converge" in stdout


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--amount", "nan"], "--amount must be a finite number"),
        (["--amount", "inf"], "--amount must be a finite number"),
        (["--amount", "1e300"], "the amount must lie between -1e+06 and 1e+06"),
        (["--warp-dof", "LeftFot.y"], "close matches: LeftFoot.y"),
        (["--warp-dof", "LeftArm.Yrotation"], "does not move in the base clip"),
        (["--warp-band", "nan"], "--warp-band must be a finite number"),
        (["--max-iter", "0"], "--max-iter must be a whole number of at least 1"),
        (["--seed", "-1"], "--seed must be a whole number from 0 to 2147483647"),
        (["--seed", "4294967296"], "--seed must be a whole number from 0 to 2147483647"),
        (["-k", "65"], "-k must be a whole number from 1 to 64"),
        (["--components", "0,0"], "--components names component 0 more than once"),
        (["--mask", ","], "names no joint; give joint names"),
    ],
)
def test_the_cli_refuses_bad_settings_in_one_line(files, capsys, tmp_path, args, needle):
    out = tmp_path / "out.bvh"
    code, _, err = _cli(capsys, "transfer", files / "walk.bvh", files / "sneak.bvh", "-o", out, *args)
    _refused(code, err, needle)
    assert not out.exists()


@pytest.mark.parametrize("amount", ["-100", "1e6"])
def test_the_cli_takes_a_huge_finite_amount(files, capsys, tmp_path, amount):
    out = tmp_path / "out.bvh"
    code, _, err = _cli(
        capsys, "transfer", files / "walk.bvh", files / "sneak.bvh", "-o", out, "--amount", amount
    )
    # Such an amount makes a result no one would ship (jerk tens of times the base's); the
    # report's warnings say so, and nothing else reaches stderr.
    assert code == 0 and err and all(line.startswith("stylecomp: warning: ") for line in err.splitlines())
    assert_valid(load_motion(out), load_motion(files / "walk.bvh"))


def test_a_degenerate_pair_as_a_real_process_prints_no_traceback(files, tmp_path):
    out = tmp_path / "out.bvh"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "stylecomp",
            "transfer",
            str(files / "held.bvh"),
            str(files / "held.bvh"),
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    assert "neither clip moves" in run.stderr
    assert not out.exists()
