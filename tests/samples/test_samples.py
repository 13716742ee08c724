"""The bundled sample clips: the committed files are what the generator makes, and each clip
has the properties its name promises (planted feet, a lower and more bent sneak, a run with a
flight phase, an old man's tremor and bow legs, seamless loops).

Properties are checked on the committed files read back through the BVH reader, as a user
gets them, not on the generator's arrays.
"""

from __future__ import annotations

import numpy as np
import pytest
from paths import SAMPLE_DIR
from scipy.spatial.transform import Rotation

from stylecomp import cli, samples
from stylecomp.commands import samples as samples_command
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.io.bvh import load_motion, read_bvh
from stylecomp.samples import generator

if not SAMPLE_DIR.is_dir():  # pragma: no cover - only outside a source checkout
    pytest.skip("no data/samples folder beside the tests", allow_module_level=True)

STANDARD_NAMES = [
    "Hips",
    "Spine",
    "Spine1",
    "Spine2",
    "Neck",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "LeftHandThumb1",
    "LeftHandIndex1",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
]


class Clip:
    """A committed sample read back, with its world positions (F, J + E, 3) in cm."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.gait = samples.GAITS[name]
        self.motion = load_motion(SAMPLE_DIR / f"{name}.bvh")
        self.skeleton = self.motion.skeleton
        self.points = world_positions(self.motion, end_sites=True)
        self.ends = {
            self.skeleton.names[j]: self.skeleton.num_joints + e
            for e, j in enumerate(self.skeleton.end_parents)
        }

    def joint(self, name: str) -> np.ndarray:
        return self.points[:, self.skeleton.index(name)]

    def toe_tip(self, side: str) -> np.ndarray:
        return self.points[:, self.ends[side + "ToeBase"]]

    def trunk_lean(self) -> float:
        """Mean forward angle of Hips -> Neck from vertical, degrees."""
        v = self.joint("Neck") - self.joint("Hips")
        return float(np.degrees(np.arctan2(v[:, 2], v[:, 1])).mean())

    def foot_down(self, side: str, margin: float = 1.5) -> np.ndarray:
        """Frames (F,) where some part of the foot is within ``margin`` cm of its lowest."""
        parts = [self.joint(side + "Foot"), self.joint(side + "ToeBase"), self.toe_tip(side)]
        return np.any([p[:, 1] < p[:, 1].min() + margin for p in parts], axis=0)


@pytest.fixture(scope="module")
def clips() -> dict[str, Clip]:
    return {name: Clip(name) for name in samples.SAMPLES}


# --------------------------------------------------------------------- the files
def test_committed_files_are_exactly_what_the_generator_writes(tmp_path):
    written = samples_command.write_samples(tmp_path)
    assert [p.name for p in written] == [f"{n}.bvh" for n in samples.SAMPLES]
    for path in written:
        for folder in (SAMPLE_DIR, samples.package_dir()):
            assert path.read_bytes() == (folder / path.name).read_bytes(), (
                f"{folder / path.name} is stale: run 'stylecomp samples' and commit both copies"
            )


def test_generation_is_deterministic():
    for name in samples.SAMPLES:
        a, b = samples.generate(name), samples.generate(name)
        assert np.array_equal(a.rotations, b.rotations)
        assert np.array_equal(a.translations, b.translations)


@pytest.mark.parametrize("name", samples.SAMPLES)
def test_file_length_rate_and_layout(name):
    bvh = read_bvh(samples.sample_path(name))
    gait = samples.GAITS[name]
    assert bvh.frame_time == 1.0 / 30.0
    assert bvh.num_frames == gait.cycle_frames * gait.cycles
    assert 4.0 <= bvh.duration <= 6.0
    sk = bvh.skeleton
    assert sk.num_joints == 30
    assert set(STANDARD_NAMES) <= set(sk.names)
    assert sk.names[0] == "Hips" and sk.parents[0] == -1
    assert sk.channels[0] == ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    assert all(c == ("Zrotation", "Xrotation", "Yrotation") for c in sk.channels[1:])
    leaves = {sk.names[j] for j in range(sk.num_joints) if len(sk.children(j)) == 0}
    assert leaves == {sk.names[j] for j in sk.end_parents}, "every leaf ends in an End Site"


@pytest.mark.parametrize("name", samples.SAMPLES)
def test_euler_channels_are_continuous_and_clear_of_gimbal_lock(name):
    bvh = read_bvh(samples.sample_path(name))
    angles = bvh.values[:, 3:]  # every column after the root's positions is a rotation
    assert np.abs(angles).max() < 180.0
    assert np.abs(np.diff(angles, axis=0)).max() < 30.0
    # ZXY puts X in the middle: at +-90 degrees Z and Y lose their meaning.
    x_columns = [i for i, n in enumerate(bvh.skeleton.channel_names()) if n.endswith("Xrotation")]
    assert np.abs(bvh.values[:, x_columns]).max() < 86.0


# ------------------------------------------------------------------ the skeleton
def test_skeleton_is_a_170_cm_y_up_humanoid_facing_z():
    sk = samples.sample_skeleton()
    rest = samples.generate("walk")[:1].with_arrays(
        rotations=np.tile([0.0, 0.0, 0.0, 1.0], (1, sk.num_joints, 1)),
        translations=sk.offsets[None],
    )
    pts = world_positions(rest, end_sites=True)[0]
    head_top = pts[sk.num_joints + list(sk.end_parents).index(sk.index("Head"))]
    assert pts[:, 1].min() >= 0.0
    assert head_top[1] == pytest.approx(170.0, abs=3.0)
    assert pts[sk.index("LeftHand"), 0] > 40.0 > -40.0 > pts[sk.index("RightHand"), 0]
    toe = pts[sk.index("LeftToeBase")] - pts[sk.index("LeftFoot")]
    assert toe[2] > 10.0  # the feet point along +Z


# ------------------------------------------------------------------- every clip
@pytest.mark.parametrize("name", samples.SAMPLES)
def test_walks_forward_along_z_at_constant_speed(clips, name):
    hips = clips[name].joint("Hips")
    step = np.diff(hips[:, 2])
    gait = clips[name].gait
    assert np.allclose(step, gait.stride / gait.cycle_frames, atol=1e-3)
    assert np.abs(hips[:, 0]).max() < 10.0
    forward = Rotation.from_quat(clips[name].motion.rotations[:, 0]).apply([0.0, 0.0, 1.0])
    assert forward[:, 2].min() > 0.95  # the pelvis faces where it goes


@pytest.mark.parametrize("name", samples.SAMPLES)
def test_planted_feet_do_not_skate(clips, name):
    clip = clips[name]
    for side in ("Left", "Right"):
        toe = clip.joint(side + "ToeBase")
        down = toe[:, 1] < toe[:, 1].min() + 0.1
        both = down[:-1] & down[1:]
        speed = np.linalg.norm(np.diff(toe[:, [0, 2]], axis=0), axis=1) / clip.motion.frame_time
        assert both.sum() >= 0.25 * len(toe) / 2, "the foot is down for a good part of the clip"
        assert speed[both].max() < 2.0  # cm/s, including the frames the toe peels off


@pytest.mark.parametrize("name", samples.SAMPLES)
def test_foot_is_fixed_from_flat_to_toe_off_by_construction(clips, name):
    """From foot-flat to toe-off the ToeBase joint is the pivot: it must not move at all."""
    clip, gait = clips[name], clips[name].gait
    phase = np.arange(clip.motion.num_frames) / gait.cycle_frames
    for side, offset in (("Left", 0.0), ("Right", 0.5)):
        local = (phase - offset) % 1.0
        planted = (local >= gait.duty * gait.heel_roll) & (local <= gait.duty)
        step = np.floor(phase - offset)
        toe = clip.joint(side + "ToeBase")
        for k in np.unique(step[planted]):
            frames = toe[planted & (step == k)]
            assert np.ptp(frames, axis=0).max() < 0.01, f"{side} foot moved in step {k}"


@pytest.mark.parametrize("name", samples.SAMPLES)
def test_feet_never_dip_below_where_they_stand(clips, name):
    clip = clips[name]
    for side in ("Left", "Right"):
        stand = clip.joint(side + "ToeBase")[:, 1].min()
        assert clip.toe_tip(side)[:, 1].min() >= stand - 0.05
        assert clip.joint(side + "Foot")[:, 1].min() >= stand  # the ankle is above the toes


@pytest.mark.parametrize("name", samples.SAMPLES)
def test_knees_bend_forward(clips, name):
    """Each knee lies ahead of its hip-ankle line, towards where the foot points."""
    clip = clips[name]
    for side in ("Left", "Right"):
        hip, knee, ankle = (clip.joint(side + j) for j in ("UpLeg", "Leg", "Foot"))
        axis = (ankle - hip) / np.linalg.norm(ankle - hip, axis=1, keepdims=True)
        off = (knee - hip) - np.sum((knee - hip) * axis, axis=1, keepdims=True) * axis
        assert off[:, 2].min() > 0.0


@pytest.mark.parametrize("name", samples.SAMPLES)
def test_clip_loops_seamlessly(clips, name):
    """The last frame flows into the first: no jump bigger than an ordinary frame step."""
    clip = clips[name]
    rel = clip.points - clip.joint("Hips")[:, None]
    steps = np.abs(np.diff(rel, axis=0)).max(axis=(1, 2))
    assert np.abs(rel[0] - rel[-1]).max() <= 1.5 * steps.max()
    hips = clip.joint("Hips")[:, :2]
    assert np.abs(hips[0] - hips[-1]).max() <= 1.5 * np.abs(np.diff(hips, axis=0)).max()
    q = clip.motion.rotations
    turn = Rotation.from_quat(q[0]) * Rotation.from_quat(q[-1]).inv()
    turns = Rotation.from_quat(q[1:].reshape(-1, 4)) * Rotation.from_quat(q[:-1].reshape(-1, 4)).inv()
    assert turn.magnitude().max() <= 1.5 * turns.magnitude().max()


# ------------------------------------------------------------- what makes each clip
def test_walk_swings_arms_opposite_to_legs(clips):
    walk = clips["walk"]
    hips = walk.joint("Hips")[:, 2]
    for side in ("Left", "Right"):
        hand = walk.joint(side + "Hand")[:, 2] - hips
        foot = walk.joint(side + "Foot")[:, 2] - hips
        assert np.corrcoef(hand, foot)[0, 1] < -0.7
    assert 0.0 <= walk.trunk_lean() < 10.0, "the walk is upright"


def test_walking_clips_always_have_a_foot_down_and_the_run_flies(clips):
    for name in ("walk", "sneak", "oldwalk"):
        clip = clips[name]
        assert np.all(clip.foot_down("Left") | clip.foot_down("Right")), name
    run = clips["run"]
    flight = ~run.foot_down("Left") & ~run.foot_down("Right")
    assert flight.sum() >= 2 * run.gait.cycles, "both feet off the ground in every step"


def test_sneak_is_lower_more_bent_slower_and_shorter_stepped_than_walk(clips):
    walk, sneak = clips["walk"], clips["sneak"]
    assert walk.joint("Hips")[:, 1].mean() - sneak.joint("Hips")[:, 1].mean() >= 10.0
    assert 25.0 <= sneak.trunk_lean() <= 35.0
    assert sneak.trunk_lean() - walk.trunk_lean() >= 15.0
    assert sneak.gait.cycle_frames > walk.gait.cycle_frames  # slower cadence
    assert sneak.gait.stride < 0.8 * walk.gait.stride  # shorter steps


def test_sneak_holds_its_hands_up_in_front_of_the_chest(clips):
    sneak, walk = clips["sneak"], clips["walk"]
    for side in ("Left", "Right"):
        hand, chest = sneak.joint(side + "Hand"), sneak.joint("Spine2")
        assert np.all(hand[:, 2] > chest[:, 2] + 10.0), "hands in front of the chest"
        assert np.all(hand[:, 1] > sneak.joint("Hips")[:, 1] + 25.0), "hands raised"
        assert elbow_flexion(sneak, side).mean() > elbow_flexion(walk, side).mean() + 50.0


def elbow_flexion(clip: Clip, side: str) -> np.ndarray:
    """Angle (F,) between the upper arm and the forearm, degrees (0 = straight)."""
    shoulder, elbow, wrist = (clip.joint(side + j) for j in ("Arm", "ForeArm", "Hand"))
    a, b = elbow - shoulder, wrist - elbow
    cos = np.sum(a * b, axis=1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def upper_arm_swing(clip: Clip, side: str) -> float:
    """Range (degrees) of the upper arm's forward angle in the side view."""
    arm = clip.joint(side + "ForeArm") - clip.joint(side + "Arm")
    return float(np.ptp(np.degrees(np.arctan2(arm[:, 2], -arm[:, 1]))))


def test_run_is_faster_leans_forward_and_pumps_bent_arms(clips):
    run, walk = clips["run"], clips["walk"]
    assert run.gait.cycle_frames < walk.gait.cycle_frames  # higher cadence
    assert run.gait.stride > 1.5 * walk.gait.stride
    assert run.trunk_lean() >= walk.trunk_lean() + 8.0
    for side in ("Left", "Right"):
        assert 75.0 <= elbow_flexion(run, side).mean() <= 105.0
        assert upper_arm_swing(run, side) > 1.5 * upper_arm_swing(walk, side)

        def knee_lift(c, side=side):
            return c.joint(side + "Leg")[:, 1].max() - c.joint(side + "Leg")[:, 1].min()

        assert knee_lift(run) > knee_lift(walk) + 5.0


def high_frequency_energy(clip: Clip, joint: str, above_hz: float = 3.0) -> float:
    """Energy (cm^2) of a joint's motion relative to the hips above ``above_hz``."""
    rel = clip.joint(joint) - clip.joint("Hips")
    spectrum = np.abs(np.fft.rfft(rel - rel.mean(axis=0), axis=0)) ** 2
    freqs = np.fft.rfftfreq(len(rel), clip.motion.frame_time)
    return float(spectrum[freqs > above_hz].sum() / len(rel))


def test_old_man_hands_tremble_at_a_few_hertz(clips):
    old, walk = clips["oldwalk"], clips["walk"]
    for side in ("Left", "Right"):
        tremor = high_frequency_energy(old, side + "Hand")
        assert tremor > 100.0 * high_frequency_energy(walk, side + "Hand")
        rel = old.joint(side + "Hand") - old.joint("Hips")
        spectrum = (np.abs(np.fft.rfft(rel - rel.mean(axis=0), axis=0)) ** 2).sum(axis=1)
        freqs = np.fft.rfftfreq(len(rel), old.motion.frame_time)
        fast = freqs > 3.0
        assert 4.0 <= freqs[fast][spectrum[fast].argmax()] <= 7.0


def test_old_man_is_hunched_slow_and_bow_legged(clips):
    old, walk = clips["oldwalk"], clips["walk"]
    assert old.trunk_lean() >= walk.trunk_lean() + 12.0
    assert old.gait.stride < 0.7 * walk.gait.stride
    assert old.gait.cycle_frames > walk.gait.cycle_frames

    def knee_out(clip: Clip, side: str, sign: float) -> float:
        hip, knee, ankle = (clip.joint(side + j) for j in ("UpLeg", "Leg", "Foot"))
        return float(np.mean(sign * (knee[:, 0] - (hip[:, 0] + ankle[:, 0]) / 2.0)))

    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        assert knee_out(old, side, sign) > knee_out(walk, side, sign) + 3.0

    # The head juts forward of the shoulders more than in the walk.
    def reach(c):
        return np.mean(c.joint("Head")[:, 2] - c.joint("Spine2")[:, 2])

    assert reach(old) > reach(walk) + 5.0


# ---------------------------------------------------------------------------- IK
def test_two_bone_ik_reaches_reachable_targets_with_the_knee_towards_the_pole():
    rng = np.random.default_rng(3)
    hip = rng.normal(size=(200, 3)) * 10.0
    direction = rng.normal(size=(200, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    ankle = hip + direction * rng.uniform(5.0, 0.97 * 80.0, size=(200, 1))
    pole = rng.normal(size=(200, 3))
    thigh, shin, stretch = generator.two_bone_ik(hip, ankle, pole, 41.0, 39.0)
    knee = hip + thigh.apply([0.0, -41.0, 0.0])
    end = knee + shin.apply([0.0, -39.0, 0.0])
    assert np.allclose(end, ankle, atol=1e-9)
    assert np.all(stretch < 1.0)
    axis = (ankle - hip) / np.linalg.norm(ankle - hip, axis=1, keepdims=True)
    bend = (knee - hip) - np.sum((knee - hip) * axis, axis=1, keepdims=True) * axis
    assert np.all(np.sum(bend * pole, axis=1) > 0.0)
    # The knee is a hinge: the shin turns about the thigh's X axis only.
    relative = (thigh.inv() * shin).as_rotvec()
    assert np.allclose(relative[:, 1:], 0.0, atol=1e-9)


def test_two_bone_ik_eases_towards_straight_out_of_reach():
    hip = np.zeros((3, 3))
    ankle = np.array([[0.0, -81.0, 0.0], [0.0, -90.0, 0.0], [0.0, -200.0, 0.0]])
    pole = np.tile([0.0, 0.0, 1.0], (3, 1))
    thigh, shin, stretch = generator.two_bone_ik(hip, ankle, pole, 40.0, 40.0)
    end = thigh.apply([0.0, -40.0, 0.0]) + shin.apply([0.0, -40.0, 0.0])
    assert np.allclose(stretch, [81 / 80, 90 / 80, 200 / 80])
    reach = -end[:, 1]
    assert np.all(np.diff(reach) >= 0.0) and np.all(reach < 80.0) and reach[0] > 79.9
    assert np.allclose(end[:, [0, 2]], 0.0, atol=1e-9), "short of the target, but towards it"


# ---------------------------------------------------------------- finding the files
@pytest.mark.parametrize("name", samples.SAMPLES)
def test_sample_path_finds_the_bundled_file(name):
    path = samples.sample_path(name)
    assert path == samples.package_dir() / f"{name}.bvh" and path.is_file()
    assert path.read_bytes() == (SAMPLE_DIR / f"{name}.bvh").read_bytes()


def test_sample_path_errors_name_the_problem(monkeypatch, tmp_path):
    with pytest.raises(StylecompError, match="no sample clip named 'skip'"):
        samples.sample_path("skip")
    monkeypatch.setattr(samples, "package_dir", lambda: tmp_path / "clips")
    with pytest.raises(StylecompError, match=r"bundled sample 'walk' not found at .*walk\.bvh"):
        samples.sample_path("walk")


# ------------------------------------------------------------------------ the CLI
def test_cli_writes_and_checks_samples(tmp_path, capsys):
    out = tmp_path / "new"
    assert cli.main(["samples", "--out", str(out), "--only", "run"]) == 0
    run = samples.GAITS["run"]
    assert (
        f"run.bvh ({run.num_frames} frames, {run.num_frames / samples.FPS:g} s at 30 fps)"
        in capsys.readouterr().out
    )
    assert [p.name for p in out.iterdir()] == ["run.bvh"]
    assert (out / "run.bvh").read_bytes() == (SAMPLE_DIR / "run.bvh").read_bytes()
    assert cli.main(["samples", "--out", str(out), "--only", "run", "--check"]) == 0
    (out / "run.bvh").write_text("HIERARCHY\n", encoding="utf-8")
    assert cli.main(["samples", "--out", str(out), "--only", "run", "--check"]) == 1
    assert "run.bvh: differs" in capsys.readouterr().out


def test_cli_checks_the_committed_samples(capsys):
    assert cli.main(["samples", "--check"]) == 0
    out = capsys.readouterr().out
    assert "4 sample file(s)" in out and str(samples.package_dir()) in out and str(SAMPLE_DIR) in out


def test_cli_refuses_a_default_folder_outside_a_source_tree(monkeypatch, tmp_path, capsys):
    fake = tmp_path / "site-packages" / "stylecomp" / "samples" / "clips"
    fake.mkdir(parents=True)
    monkeypatch.setattr(samples, "package_dir", lambda: fake)
    monkeypatch.setattr(samples, "source_tree_dir", lambda: None)
    assert cli.main(["samples"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pass --out DIR" in err
    assert list(fake.iterdir()) == []
