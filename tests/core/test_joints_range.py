"""The default transfer keeps every joint within what the two clips do (issue 9, section 1).

The joint-range property: with the defaults (points, the suggested components, feet kept), at
any amount in [0, 1] no joint of the result bends more than 10 degrees past the largest bend
that joint has in either input (the bend: the angle between a joint's bone and its longest
child bone), and beyond 1 the overshoot grows no faster than the amount. Checked on a
synthetic body with two-segment thumbs and three-segment index fingers (2-4 cm bones, where
aiming bones at edited points used to fold fingers back on themselves), on the bundled samples
(which have fingers) and on the real clips; and the fingers still curl as the style curls them.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stylecomp.core.bends import bend_excess, bend_plan, joint_bends
from stylecomp.core.motion import Motion
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.skeleton import Skeleton
from stylecomp.io.bvh import load_motion
from tests.synthetic_bodies import humanoid, walking

AMOUNTS = (0.05, 0.1, 0.25, 0.5, 0.75, 1.0)
LIMIT = 10.0
ZXY = ("Zrotation", "Xrotation", "Yrotation")
# name, offset from the parent (cm), per wrist: the hand's End Site becomes two fingers.
_FINGERS = [
    ("Index1", None, (1.0, -8.0, 1.0)),
    ("Index2", "Index1", (0.0, -3.0, 0.0)),
    ("Index3", "Index2", (0.0, -2.5, 0.0)),
    ("Thumb1", None, (-2.0, -3.0, 2.0)),
    ("Thumb2", "Thumb1", (0.0, -3.0, 1.0)),
]
_TIPS = {"Index3": (0.0, -2.0, 0.0), "Thumb2": (0.0, -2.5, 0.0)}


def fingered_skeleton() -> Skeleton:
    """:func:`humanoid` with an index finger (3 bones) and a thumb (2) on each wrist."""
    sk = humanoid()
    names, parents = list(sk.names), list(sk.parents)
    offsets, channels = [tuple(o) for o in sk.offsets], list(sk.channels)
    ends = [(p, tuple(o)) for p, o in zip(sk.end_parents, sk.end_offsets) if "Wrist" not in sk.names[p]]
    for side in ("Left", "Right"):
        wrist = names.index(f"{side}Wrist")
        for name, parent, offset in _FINGERS:
            names.append(f"{side}{name}")
            parents.append(wrist if parent is None else names.index(f"{side}{parent}"))
            offsets.append(offset)
            channels.append(ZXY)
            if name in _TIPS:
                ends.append((len(names) - 1, _TIPS[name]))
    return Skeleton(names, parents, offsets, channels, [e[0] for e in ends], [e[1] for e in ends])


def fingered_walk(style: str, frames: int = 120, seed: int = 0) -> Motion:
    """A walk on :func:`fingered_skeleton`. ``"plain"``: upright, fingers loosely curled
    (10 degrees a joint); ``"hunched"``: chest 25 degrees forward, elbows 35 more, arms
    swinging less, fingers curled to 45 degrees a joint and flexing with the step."""
    body = walking(frames=frames, seed=seed)
    sk = fingered_skeleton()
    n = body.skeleton.num_joints
    t = np.arange(frames) * body.frame_time
    phase = 2 * np.pi * t
    rotations = np.tile([0.0, 0.0, 0.0, 1.0], (frames, sk.num_joints, 1))
    rotations[:, :n] = body.rotations
    translations = np.broadcast_to(sk.offsets, (frames, sk.num_joints, 3)).copy()
    translations[:, :n] = body.translations
    rng = np.random.default_rng(seed + 7)
    hunched = style == "hunched"
    if hunched:
        for name, degrees in (("Chest", 25.0), ("Neck", -10.0)):
            j = sk.index(name)
            rotations[:, j] = (
                Rotation.from_euler("X", degrees, degrees=True) * Rotation.from_quat(rotations[:, j])
            ).as_quat()
        for side in ("Left", "Right"):
            j = sk.index(f"{side}Elbow")
            rotations[:, j] = (
                Rotation.from_euler("X", -35.0, degrees=True) * Rotation.from_quat(rotations[:, j])
            ).as_quat()
    for side in ("Left", "Right"):
        for name, _, _ in _FINGERS:
            j = sk.index(f"{side}{name}")
            curl = (45.0 + 10.0 * np.sin(phase + 0.5)) if hunched else 10.0 + 3.0 * np.sin(phase)
            angles = np.stack(
                [np.zeros(frames), curl + rng.normal(scale=1.0, size=frames), np.zeros(frames)], -1
            )
            rotations[:, j] = Rotation.from_euler("ZXY", angles, degrees=True).as_quat()
    return Motion(sk, body.frame_time, rotations, translations)


def _worst(live, base, style, amounts):
    plan = bend_plan(base)
    return {t: bend_excess(live.evaluate(t), [base, style], plan=plan) for t in amounts}


def _finger_joints(plan) -> np.ndarray:
    return np.array([k for k, name in enumerate(plan.names) if "Index" in name or "Thumb" in name])


@pytest.mark.parametrize("direction", ["a_gets_b", "b_gets_a"])
def test_no_joint_of_a_fingered_body_folds_past_the_inputs(direction):
    plain, hunched = fingered_walk("plain"), fingered_walk("hunched", seed=1)
    decomp = decompose_pair(plain, hunched)
    base, style = (plain, hunched) if direction == "a_gets_b" else (hunched, plain)
    live = LiveTransfer(decomp, TransferSettings(direction=direction))
    for t, ex in _worst(live, base, style, AMOUNTS).items():
        assert ex["degrees"] <= LIMIT, (t, ex["joint"], ex["degrees"])
    # fingers are measured (the plan has them), so the bound says something about them
    assert len(_finger_joints(bend_plan(base))) == 10


def test_beyond_one_the_overshoot_grows_no_faster_than_the_amount():
    plain, hunched = fingered_walk("plain"), fingered_walk("hunched", seed=1)
    live = LiveTransfer(decompose_pair(plain, hunched), TransferSettings())
    excess = {t: ex["degrees"] for t, ex in _worst(live, plain, hunched, (1.0, 1.5, 2.0, 3.0)).items()}
    for t, degrees in excess.items():
        assert degrees <= LIMIT * t, (t, degrees)
    # and it is a bound, not a clamp to the inputs: the exaggeration does exaggerate
    assert excess[3.0] > excess[1.0]


def test_fingers_curl_as_the_style_curls_them():
    plain, hunched = fingered_walk("plain"), fingered_walk("hunched", seed=1)
    live = LiveTransfer(decompose_pair(plain, hunched), TransferSettings())
    plan = bend_plan(plain)
    fingers = _finger_joints(plan)
    # the joints whose bend is the curl of the finger bone below them
    curling = [k for k in fingers if plan.names[k][-1] in "12"]
    before = joint_bends(plain, plan)[:, curling].mean()
    style = joint_bends(hunched, plan)[:, curling].mean()
    after = joint_bends(live.evaluate(1.0), plan)[:, curling].mean()
    assert style - before > 20.0  # the clips differ in curl
    # most of the way to the style's curl, and not past it by much
    assert before + 0.6 * (style - before) < after < style + 5.0, (before, after, style)
    # halfway is about halfway: the curl follows the slider
    half = joint_bends(live.evaluate(0.5), plan)[:, curling].mean()
    assert abs(half - (before + after) / 2) < 0.2 * (after - before)


def test_points_aimed_from_the_solved_joints_would_fold_the_fingers():
    """The failure this guards against, shown on the same clips: the old solve (bones aimed
    from where the solved joint is, no rotations from the components, no limits) folds a
    finger far past the inputs at a small amount."""
    from stylecomp.core.ik import positions_to_rotations

    plain, hunched = fingered_walk("plain"), fingered_walk("hunched", seed=1)
    decomp = decompose_pair(plain, hunched)
    live = LiveTransfer(decomp, TransferSettings(keep_feet=False))
    fs = decomp.features_
    full = fs._restore_constants(live.matrix(0.5))
    like_rr, points = fs._decoding_reference(plain)
    targets = points.copy()
    targets[:, fs._point_index] = full.reshape(len(full), -1, 3)
    j = plain.skeleton.num_joints
    old = positions_to_rotations(targets[:, :j], like_rr, targets[:, j:], fs.translation_joint_, aim="points")
    assert bend_excess(old, [plain, hunched])["degrees"] > 2 * LIMIT
    assert bend_excess(live.evaluate(0.5), [plain, hunched])["degrees"] <= LIMIT


def test_bundled_samples_with_fingers_stay_in_range(sample_dir):
    walk, sneak = load_motion(sample_dir / "walk.bvh"), load_motion(sample_dir / "sneak.bvh")
    assert "RightHandIndex1" in walk.skeleton
    decomp = decompose_pair(walk, sneak)
    for direction, base, style in (("a_gets_b", walk, sneak), ("b_gets_a", sneak, walk)):
        live = LiveTransfer(decomp, TransferSettings(direction=direction))
        for t, ex in _worst(live, base, style, (0.05, 0.25, 1.0)).items():
            assert ex["degrees"] <= LIMIT, (direction, t, ex["joint"], ex["degrees"])


@pytest.mark.parametrize(
    "pair",
    [
        ("cmu_131_01", "cmu_131_02"),
        ("bandai1_run_normal_001", "bandai1_walk_old_001"),
        ("bandai1_walk_normal_001", "bandai1_run_normal_001"),
    ],
)
def test_real_pairs_stay_in_range(mocap_dir, pair):
    a, b = (load_motion(mocap_dir / f"{name}.bvh") for name in pair)
    live = LiveTransfer(decompose_pair(a, b), TransferSettings())
    for t, ex in _worst(live, a, b, (0.25, 1.0)).items():
        assert ex["degrees"] <= LIMIT, (pair, t, ex["joint"], ex["degrees"])
