"""Retargeting between skeletons built in the tests: one body, many rigs.

A clip retargeted onto a copy of its own skeleton that differs only in how it is written
(joint names, a prefix, the rest pose, the bone axes, the rotation orders, the up axis) must
land every point where the clip has it; an extra spine joint shares the chain's rotation; a
map file overrides the automatic map; the up axis is found from the body.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from retarget_rigs import (
    a_pose,
    bandai_names,
    bones_along_x,
    cmu_names,
    opaque_names,
    renamed,
    rig,
    walk,
    with_extra_spine,
    z_up,
)

from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.trajectory import body_height
from stylecomp.retarget.mapping import auto_map, load_map, map_text
from stylecomp.retarget.names import parse
from stylecomp.retarget.solve import retarget, up_turn
from stylecomp.retarget.up import detect_up

SOURCE = walk(seed=1)
BASE = walk(seed=2, hunch=10.0)

COPIES = {
    "same": lambda m: m,
    "prefix": lambda m: renamed(m, lambda n: "mixamorig:" + n),
    "cmu names": cmu_names,
    "bandai names": bandai_names,
    "opaque names": opaque_names,
    "a-pose": a_pose,
    "bones along x, XYZ order": bones_along_x,
    "z up": z_up,
    "z up, a-pose, cmu names": lambda m: cmu_names(z_up(a_pose(m))),
}


def _positions_error(result, source, jmap, source_up, target_up, scale) -> float:
    """Largest distance between a mapped point of the result and its source point (after
    the up turn and the scale), over every frame, as a fraction of the body height."""
    r = world_positions(result, end_sites=True)
    s = world_positions(source, end_sites=True) @ up_turn(source_up, target_up).T * scale
    pairs = jmap.index_pairs()
    err = np.linalg.norm(r[:, list(pairs)] - s[:, list(pairs.values())], axis=-1).max()
    return float(err / body_height(result, target_up))


@pytest.mark.parametrize("copy", list(COPIES), ids=list(COPIES))
def test_retarget_onto_a_copy_of_its_own_skeleton_reproduces_every_point(copy):
    target = COPIES[copy](BASE)
    up = detect_up(target)[0]
    jmap = auto_map(target, SOURCE, up, "y")
    # Every joint with length and every End Site finds its counterpart.
    assert jmap.unmapped == [], jmap.table()
    result = retarget(SOURCE, target, jmap, "y", up)
    assert result.motion.skeleton is target.skeleton
    assert result.motion.num_frames == SOURCE.num_frames and result.motion.frame_time == SOURCE.frame_time
    assert result.scale == pytest.approx(1.0, abs=1e-9)
    assert _positions_error(result.motion, SOURCE, jmap, "y", up, result.scale) < 1e-6
    for chain, stats in result.errors.items():
        assert stats["max"] < 1e-5, (chain, stats)


def test_retarget_from_a_copy_reproduces_the_clip_on_the_original_skeleton():
    # The other way round: the source is the odd rig (Z up, A-pose, CMU names), the target the plain one.
    source = cmu_names(z_up(a_pose(SOURCE)))
    jmap = auto_map(BASE, source, "y", detect_up(source)[0])
    result = retarget(source, BASE, jmap, "z", "y")
    np.testing.assert_allclose(
        world_positions(result.motion, end_sites=True),
        world_positions(SOURCE, end_sites=True),
        atol=1e-6 * body_height(BASE),
    )


def test_root_path_and_height_scale_with_the_legs():
    from stylecomp.core.motion import Motion
    from stylecomp.core.skeleton import Skeleton

    sk = BASE.skeleton
    big = Motion(
        Skeleton(sk.names, sk.parents, 1.25 * sk.offsets, sk.channels, sk.end_parents, 1.25 * sk.end_offsets),
        BASE.frame_time,
        BASE.rotations.copy(),
        1.25 * BASE.translations,
    )
    jmap = auto_map(big, SOURCE)
    result = retarget(SOURCE, big, jmap)
    assert result.scale == pytest.approx(1.25)
    np.testing.assert_allclose(
        world_positions(result.motion, end_sites=True),
        1.25 * world_positions(SOURCE, end_sites=True),
        atol=1e-6 * body_height(big),
    )


def test_an_extra_spine_joint_shares_the_chain_and_the_rest_is_exact():
    for target, source in ((with_extra_spine(BASE), SOURCE), (BASE, with_extra_spine(SOURCE))):
        jmap = auto_map(target, source)
        extra = [n for n in jmap.unmapped if not jmap.how[n].startswith("zero")]
        result = retarget(source, target, jmap)
        # Every mapped point but the spine's is where the source has it; the spine's shape
        # differs where one rig has a joint the other has not.
        r = world_positions(result.motion, end_sites=True)
        s = world_positions(source, end_sites=True)
        height = body_height(target)
        pairs = jmap.index_pairs()
        hips = target.skeleton.index("Hips")
        assert np.abs(r[:, hips] - s[:, pairs[hips]]).max() < 1e-9 * height
        # Directions of all mapped bones whose ends are both mapped follow the source exactly,
        # the chord over the extra joint too (it is measured from the nearest mapped joint).
        for chain, stats in result.errors.items():
            assert stats["max"] < 1e-5, (chain, stats, jmap.table())
        if target is not BASE:
            assert extra == ["Spine1b"] and result.shared == ["Spine1b"]
        else:
            assert extra == [] and result.shared == []
        # Bone lengths are the target's.
        lengths = np.linalg.norm(
            r[:, 1 : target.skeleton.num_joints] - r[:, target.skeleton.parents[1:]], axis=-1
        )
        np.testing.assert_allclose(
            lengths, np.broadcast_to(target.skeleton.bone_lengths()[1:], lengths.shape), atol=1e-9 * height
        )


def test_joints_with_no_counterpart_keep_the_reference_pose():
    # The source has no hands' End Sites: the target's hands have nothing to aim at, so they
    # keep the reference's local rotation.
    sk = SOURCE.skeleton
    keep = [e for e, p in enumerate(sk.end_parents) if "Hand" not in sk.names[p]]
    from stylecomp.core.motion import Motion
    from stylecomp.core.skeleton import Skeleton

    handless = Motion(
        Skeleton(sk.names, sk.parents, sk.offsets, sk.channels, sk.end_parents[keep], sk.end_offsets[keep]),
        SOURCE.frame_time,
        SOURCE.rotations,
        SOURCE.translations,
    )
    jmap = auto_map(BASE, handless)
    assert jmap.pairs["LeftHand (End Site)"] is None
    result = retarget(handless, BASE, jmap)
    assert "LeftHand (End Site)" in result.free
    hand = BASE.skeleton.index("LeftHand")
    np.testing.assert_allclose(
        result.motion.rotations[:, hand] * np.sign(result.motion.rotations[:, hand, 3:]),
        np.broadcast_to(
            BASE.rotations[0, hand] * np.sign(BASE.rotations[0, hand, 3]), (SOURCE.num_frames, 4)
        ),
        atol=1e-9,
    )


def test_names_normalise_across_rigs():
    assert parse("mixamorig:LeftUpLeg").normal == parse("Left_Up_Leg").normal == parse("leftupleg").normal
    assert parse("UpperLeg_L").role == parse("thigh.L").role == parse("LeftHip").role == "upleg"
    assert parse("Bip01 L Thigh").side == "L" and parse("RightForeArm").side == "R"
    assert parse("lhand") == parse("LeftHand")
    assert parse("LowerArm_R").role == parse("RightElbow").role == "forearm"
    assert parse("Spine1").role == parse("Chest").role == "spine"
    assert parse("LHipJoint").role is None  # CMU's zero-length pelvis bone, not a thigh


def test_shoulder_means_collar_or_upper_arm_by_the_shape():
    jmap = auto_map(cmu_names(BASE), bandai_names(SOURCE))
    assert jmap.pairs["LeftCollar"] == "Shoulder_L"
    assert jmap.pairs["LeftShoulder"] == "UpperArm_L"
    assert jmap.pairs["LeftHip"] == "UpperLeg_L"
    assert jmap.confidence["LeftShoulder"] == 1.0


def test_sides_by_shape_when_names_say_nothing():
    jmap = auto_map(opaque_names(BASE), SOURCE)
    names = BASE.skeleton.names
    for i, name in enumerate(names):
        assert jmap.pairs[f"bone{i:02d}"] == name
    assert all(0.7 <= jmap.confidence[f"bone{i:02d}"] < 1.0 for i in range(len(names)))


def test_map_file_round_trip_and_override(tmp_path):
    jmap = auto_map(cmu_names(BASE), SOURCE)
    path = tmp_path / "map.json"
    path.write_text(map_text(jmap, "base.bvh", "style.bvh"))
    data = json.loads(path.read_text())
    assert data["format"] == "stylecomp-joint-map" and data["joints"]["LeftShoulder"] == "LeftArm"
    assert load_map(path, jmap).pairs == jmap.pairs
    # Only the listed joints change; null unmaps.
    path.write_text(json.dumps({"joints": {"LeftCollar": None, "Neck": "Spine2"}}))
    edited = load_map(path, jmap)
    assert edited.pairs["LeftCollar"] is None and edited.pairs["Neck"] == "Spine2"
    assert edited.how["Neck"] == "map file" and edited.pairs["LeftShoulder"] == "LeftArm"
    result = retarget(SOURCE, cmu_names(BASE), edited)
    assert "LeftCollar" in result.shared


@pytest.mark.parametrize(
    "text, message",
    [
        ("{", "map.json:1:2: not valid JSON"),
        ('{"joints": {"Nope": "Hips"}}', "no joint 'Nope' in the base clip"),
        ('{"joints": {"Neck": "Nek"}}', "no joint 'Nek' in the style clip; close matches: Neck"),
        ('{"joints": {"Neck": 3}}', "expected a style joint name or null"),
        ("[1, 2]", "not a joint map"),
    ],
)
def test_bad_map_files_are_refused_with_the_file_named(tmp_path, text, message):
    path = tmp_path / "map.json"
    path.write_text(text)
    with pytest.raises(StylecompError, match=message.replace("(", r"\(")) as info:
        load_map(path, auto_map(BASE, SOURCE))
    assert str(info.value).startswith(str(path))


def test_up_axis_is_detected_from_the_body():
    assert detect_up(BASE)[0] == "y"
    assert detect_up(z_up(BASE))[0] == "z"
    assert detect_up(bones_along_x(BASE))[0] == "y"  # the rest pose's axes do not matter
    assert body_height(z_up(BASE), detect_up(z_up(BASE))[0]) == pytest.approx(body_height(BASE, "y"))


def test_no_counterpart_for_the_hips_is_a_clear_error():
    jmap = auto_map(BASE, SOURCE)
    jmap.pairs["Hips"] = None
    with pytest.raises(StylecompError, match="translation joint 'Hips' has no counterpart"):
        retarget(SOURCE, BASE, jmap)


def test_rig_is_what_the_tests_say():
    sk = rig()
    assert sk.num_joints == 22 and len(sk.end_parents) == 5
