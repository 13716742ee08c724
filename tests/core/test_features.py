"""The ICA data matrix: what each representation holds, and that decoding undoes encoding."""

from __future__ import annotations

import numpy as np
import pytest
from paths import MOCAP_DIR
from synthetic_gait import gait, gait_skeleton, turned

from stylecomp.core.errors import StylecompError
from stylecomp.core.features import FeatureSpace, require_same_joints
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.trajectory import body_height, remove_root_motion

MOCAP = MOCAP_DIR
REPRESENTATIONS = ("points", "quaternions", "euler")


def mocap(name: str) -> Motion:
    if not MOCAP.is_dir():
        pytest.skip("the shared mocap folder is absent")
    from stylecomp.io.bvh import load_motion

    return load_motion(MOCAP / name)


def roundtrip_error(space: FeatureSpace, motion: Motion) -> float:
    """Largest point error of decode(encode(m)) as a fraction of the body height."""
    X, root = space.encode(motion)
    back = space.decode(X, like=motion, root=root)
    err = np.abs(world_positions(back, end_sites=True) - world_positions(motion, end_sites=True)).max()
    return float(err / body_height(motion))


@pytest.mark.parametrize("representation", REPRESENTATIONS)
@pytest.mark.parametrize("ground_root", [False, True])
def test_decode_undoes_encode_on_synthetic_clips(representation, ground_root):
    walk = gait(0.0, frames=60, heading=35.0, ground_root=ground_root)
    sneak = gait(1.0, frames=45, heading=-120.0, ground_root=ground_root)
    space = FeatureSpace(representation).fit([walk, sneak])
    assert roundtrip_error(space, walk) < 1e-6
    assert roundtrip_error(space, sneak) < 1e-6


@pytest.mark.parametrize("representation", REPRESENTATIONS)
@pytest.mark.parametrize(
    "files",
    [("bandai1_walk_normal_001.bvh", "bandai1_walk_old_001.bvh"), ("cmu_131_01.bvh", "cmu_131_02.bvh")],
)
def test_decode_undoes_encode_on_real_clips(representation, files):
    a, b = (mocap(f)[:90] for f in files)
    space = FeatureSpace(representation).fit([a, b])
    assert roundtrip_error(space, a) < 1e-6
    assert roundtrip_error(space, b) < 1e-6


def test_static_ground_root_takes_no_part():
    walk = gait(0.0, frames=40, ground_root=True)
    for representation in REPRESENTATIONS:
        space = FeatureSpace(representation).fit([walk])
        assert space.translation_joint_ == walk.skeleton.index("Hips")
        assert not any(n.startswith("joint_Root") for n in space.column_names)
        assert 0 not in space.column_joints


def test_bandai_ground_root_takes_no_part():
    clip = mocap("bandai1_walk_normal_001.bvh")[:30]
    space = FeatureSpace("points").fit([clip])
    assert clip.skeleton.names[space.translation_joint_] == "Hips"
    assert "joint_Root" not in {clip.skeleton.names[j] for j in space.column_joints}


def test_points_keep_the_hips_height_and_drop_the_ground_path():
    sneak = gait(1.0, frames=50, heading=70.0)
    space = FeatureSpace("points").fit([sneak])
    X, _ = space.encode(sneak)
    names = space.column_names
    # The ground path is removed, so the hips' ground coordinates are constant zero and
    # dropped; the height stays in the data, where a crouch shows.
    assert "Hips.x" not in names and "Hips.z" not in names
    height = X[:, names.index("Hips.y")]
    np.testing.assert_allclose(height, world_positions(sneak)[:, 0, 1], atol=1e-9)


def test_points_are_root_relative_and_face_one_way():
    walk = gait(0.0, frames=60)
    space = FeatureSpace("points").fit([walk])
    X, _ = space.encode(walk)
    for heading in (90.0, 180.0, -45.0):
        Xt, root = space.encode(turned(walk, heading))
        np.testing.assert_allclose(Xt, X, atol=1e-9 * body_height(walk))
        # The removed heading is the turn (the clip walks along +Z before turning).
        off = (np.degrees(np.median(root.heading)) - heading + 180.0) % 360.0 - 180.0
        assert abs(off) < 1.0


@pytest.mark.parametrize("representation", ["quaternions", "euler"])
def test_rotation_representations_face_one_way(representation):
    walk = gait(0.0, frames=60)
    space = FeatureSpace(representation).fit([walk])
    X, _ = space.encode(walk)
    Xt, _ = space.encode(turned(walk, 180.0))
    np.testing.assert_allclose(Xt, X, atol=1e-7)


def test_quaternions_share_one_hemisphere_across_clips():
    walk = gait(0.0, frames=40)
    sneak = gait(1.0, frames=40)
    flipped = sneak.with_arrays(rotations=-sneak.rotations)  # the same rotations, other sign
    space = FeatureSpace("quaternions").fit([walk, flipped])
    X, _ = space.encode(sneak)
    Xf, _ = space.encode(flipped)
    np.testing.assert_allclose(Xf, X, atol=1e-12)
    # And on the walk's side: every joint's mean quaternion points the same way in both clips.
    Xw, _ = space.encode(walk)
    names = space.column_names
    for joint in walk.skeleton.names:
        # Constant columns are the same in both clips and dropped; the rest must agree.
        cols = [names.index(f"{joint}.q{c}") for c in "xyzw" if f"{joint}.q{c}" in names]
        if cols:
            assert Xw[:, cols].mean(axis=0) @ X[:, cols].mean(axis=0) > 0, joint


def test_quaternion_columns_are_unit_and_decoding_renormalises():
    walk = gait(0.0, frames=40)
    space = FeatureSpace("quaternions").fit([walk])
    X, root = space.encode(walk)
    names = space.column_names
    hips = [names.index(f"Hips.q{c}") for c in "xyzw"]
    np.testing.assert_allclose(np.linalg.norm(X[:, hips], axis=1), 1.0, atol=1e-12)
    # Scaling every quaternion column by 2 changes no rotation: decoding renormalises.
    scaled = X.copy()
    qcols = [i for i, n in enumerate(names) if ".q" in n]
    scaled[:, qcols] *= 2.0
    back = space.decode(scaled, like=walk, root=root)
    np.testing.assert_allclose(world_positions(back), world_positions(walk), atol=1e-9)


def test_euler_angles_are_continuous_and_agree_across_clips():
    walk = gait(0.0, frames=40)
    channels = walk.to_channels()
    spin = channels.copy()
    col = walk.skeleton.channel_names().index("LeftLeg.Xrotation")
    spin[:, col] += 360.0  # the same pose written a turn further on
    respun = Motion.from_channels(walk.skeleton, spin, walk.frame_time)
    space = FeatureSpace("euler").fit([walk, respun])
    X, _ = space.encode(walk)
    Xr, _ = space.encode(respun)
    np.testing.assert_allclose(Xr, X, atol=1e-9)
    assert np.abs(np.diff(X, axis=0)).max() < 90.0


def test_translation_columns_are_scaled_by_body_height():
    walk = gait(0.0, frames=40)
    height = body_height(walk)
    for representation, unit in (("quaternions", 0.5), ("euler", np.degrees(1.0))):
        space = FeatureSpace(representation).fit([walk])
        X, _ = space.encode(walk)
        col = space.column_names.index("Hips.Yposition")
        np.testing.assert_allclose(X[:, col], world_positions(walk)[:, 0, 1] * unit / height, atol=1e-9)


def test_constant_columns_are_dropped_and_restored():
    walk = gait(0.0, frames=40)
    rot = walk.rotations.copy()
    head = walk.skeleton.index("Head")
    rot[:, head] = [0.0, 0.0, 0.0, 1.0]  # the head never turns
    still_head = walk.with_arrays(rotations=rot)
    space = FeatureSpace("quaternions").fit([still_head])
    assert not any(n.startswith("Head.q") for n in space.column_names)
    assert space.dimension == int((~space.constant_mask_).sum())
    X, root = space.encode(still_head)
    assert np.all(np.ptp(X, axis=0) > 0)
    back = space.decode(X, like=still_head, root=root)
    np.testing.assert_allclose(back.rotations[:, head], rot[:, head], atol=1e-12)


def test_column_joints_name_every_column():
    walk = gait(0.0, frames=30)
    sk = walk.skeleton
    for representation in REPRESENTATIONS:
        space = FeatureSpace(representation).fit([walk])
        assert len(space.column_names) == len(space.column_joints) == space.dimension
        for name, joint in zip(space.column_names, space.column_joints):
            assert name.startswith(sk.names[joint])
    space = FeatureSpace("points").fit([walk])
    assert "Head (End Site).y" in space.column_names


@pytest.mark.parametrize("representation", REPRESENTATIONS)
def test_points_draw_the_root_relative_pose(representation):
    walk = gait(0.0, frames=30, heading=40.0, ground_root=True)
    space = FeatureSpace(representation).fit([walk])
    X, _ = space.encode(walk)
    pts = space.points(X)
    in_place, _ = remove_root_motion(walk, joint=space.translation_joint_)
    expected = world_positions(in_place, end_sites=True)
    assert pts.shape == expected.shape
    np.testing.assert_allclose(pts, expected, atol=1e-9 * body_height(walk))


def test_decode_gives_the_base_its_heading_back():
    walk = gait(0.0, frames=60, heading=100.0)
    sneak = gait(1.0, frames=60, heading=-30.0)
    space = FeatureSpace("points").fit([walk, sneak])
    Xs, _ = space.encode(sneak)
    _, walk_root = space.encode(walk)
    # The sneak's pose on the walk's path and heading: the hips follow the walk's path.
    moved = space.decode(Xs, like=walk, root=walk_root)
    hips_w, hips_m = world_positions(walk)[:, 0], world_positions(moved)[:, 0]
    np.testing.assert_allclose(hips_m[:, [0, 2]], hips_w[:, [0, 2]], atol=1e-6)
    np.testing.assert_allclose(hips_m[:, 1], world_positions(sneak)[:, 0, 1], atol=1e-6)


def test_joints_that_differ_are_named():
    full = gait(0.0, frames=10)
    sk = gait_skeleton()
    keep = [i for i, n in enumerate(sk.names) if n != "LeftHand"]
    parents = [keep.index(sk.parents[i]) if sk.parents[i] >= 0 else -1 for i in keep]
    ends = [(keep.index(p), o) for p, o in zip(sk.end_parents, sk.end_offsets) if p in keep]
    from stylecomp.core.skeleton import Skeleton

    small_sk = Skeleton(
        [sk.names[i] for i in keep],
        parents,
        sk.offsets[keep],
        [sk.channels[i] for i in keep],
        [p for p, _ in ends],
        [o for _, o in ends],
    )
    small = Motion(small_sk, full.frame_time, full.rotations[:, keep], full.translations[:, keep])
    with pytest.raises(StylecompError, match="missing in B: LeftHand"):
        require_same_joints([full, small], ["A", "B"])
    with pytest.raises(StylecompError, match="missing in A: LeftHand"):
        require_same_joints([small, full], ["A", "B"])
    space = FeatureSpace("points").fit([full])
    with pytest.raises(StylecompError, match="LeftHand"):
        space.encode(small)


def test_unknown_representation_is_refused():
    with pytest.raises(StylecompError, match="representation"):
        FeatureSpace("exponential-map").fit([gait(0.0, frames=10)])


def test_decode_checks_the_frame_count():
    walk = gait(0.0, frames=30)
    space = FeatureSpace("points").fit([walk])
    X, root = space.encode(walk)
    with pytest.raises(ValueError, match="frames"):
        space.decode(X[:20], like=walk, root=root)


@pytest.mark.parametrize("representation", REPRESENTATIONS)
def test_repeated_decodes_onto_one_base_agree(representation):
    # decode memoises the root-removed base; an edit in between must not leak into it.
    walk, sneak = gait(0.0, frames=40, heading=20.0), gait(1.0, frames=40)
    space = FeatureSpace(representation).fit([walk, sneak])
    Xw, root = space.encode(walk)
    Xs, _ = space.encode(sneak)
    first = world_positions(space.decode(Xw, like=walk, root=root))
    world_positions(space.decode(Xs, like=walk, root=root))
    again = world_positions(space.decode(Xw, like=walk, root=root))
    np.testing.assert_array_equal(again, first)


def test_a_refit_forgets_the_memoised_references():
    walk = gait(0.0, frames=40, heading=60.0, ground_root=True)
    space = FeatureSpace("points").fit([walk])
    X, root = space.encode(walk)
    space.decode(X, like=walk, root=root)  # memoises walk with the hips' root motion removed
    space.translation_joint = "joint_Root"  # now nothing is removed: the ground node is static
    space.fit([walk])
    X, root = space.encode(walk)
    assert roundtrip_error(space, walk) < 1e-6
    back = space.decode(X, like=walk, root=root)
    np.testing.assert_allclose(world_positions(back), world_positions(walk), atol=1e-6 * body_height(walk))
