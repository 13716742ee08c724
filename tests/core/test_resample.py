"""Resampling: frame rate and duration, positions kept where frames coincide, rotations
interpolated as rotations."""

from __future__ import annotations

import numpy as np
import pytest
from paths import MOCAP_DIR
from scipy.spatial.transform import Rotation
from synthetic_bodies import walking

from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.resample import interpolate_frames, resample, resample_to_length
from stylecomp.core.skeleton import Skeleton
from stylecomp.core.trajectory import body_height
from stylecomp.io.bvh import load_motion

MOCAP = MOCAP_DIR


def one_joint(quats: np.ndarray, translations: np.ndarray, frame_time: float = 0.1) -> Motion:
    sk = Skeleton(
        ["a"],
        [-1],
        [[0, 0, 0]],
        [("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")],
    )
    return Motion(sk, frame_time, np.asarray(quats)[:, None], np.asarray(translations, dtype=float)[:, None])


def test_cmu_120_to_30_fps_keeps_positions_at_coinciding_frames():
    if not MOCAP.is_dir():
        pytest.skip("shared mocap folder absent")
    m = load_motion(MOCAP / "cmu_131_01.bvh")
    assert m.frame_time == 0.0083333
    r = resample(m, 30)
    assert r.frame_time == 1 / 30
    # Until a frame reaches the clip's last instant (issue 14: the end is never dropped).
    assert r.num_frames == int(np.ceil(m.duration * 30)) + 1 == 250
    assert (r.num_frames - 2) * r.frame_time < m.duration <= (r.num_frames - 1) * r.frame_time
    assert abs(m.duration - r.duration) < r.frame_time
    np.testing.assert_allclose(world_positions(r[-1], True), world_positions(m[-1], True), atol=1e-9)
    # The file's frame time is 0.0083333 s, not 1/120, so frame 4k falls 1.3e-7 k seconds
    # before k/30: the positions agree to that drift's share of a frame's movement.
    there = world_positions(m, end_sites=True)[::4]
    here = world_positions(r, end_sites=True)[: len(there)]
    assert np.abs(here - there).max() < 1e-3 * body_height(m)
    np.testing.assert_allclose(here[0], there[0], atol=1e-12)


def test_exact_frame_rates_keep_coinciding_frames_exactly():
    m = walking(frames=121, fps=120.0)
    r = resample(m, 30.0)
    assert r.num_frames == 31 and r.frame_time == 1 / 30
    np.testing.assert_allclose(world_positions(r, True), world_positions(m, True)[::4], atol=1e-9)
    # and back up: the 30 fps frames reappear at every fourth 120 fps frame
    up = resample(r, 120.0)
    assert up.num_frames == 121
    np.testing.assert_allclose(world_positions(up, True)[::4], world_positions(r, True), atol=1e-9)


def test_rotations_are_slerped():
    # A quarter of the way from 0 to 90 degrees about Z is 22.5 degrees; blending the
    # quaternions linearly would give 21.6 degrees.
    q = Rotation.from_euler("z", [[0.0], [90.0]], degrees=True).as_quat()
    m = one_joint(q, np.zeros((2, 3)))
    out = interpolate_frames(m, [0.25, 0.5])
    np.testing.assert_allclose(
        Rotation.from_quat(out.rotations[:, 0]).magnitude(), np.deg2rad([22.5, 45.0]), atol=1e-12
    )


def test_interpolation_takes_the_short_way_whatever_the_sign():
    q = Rotation.from_euler("z", [[10.0], [30.0]], degrees=True).as_quat()
    q[1] *= -1  # same rotation, other hemisphere
    out = interpolate_frames(one_joint(q, np.zeros((2, 3))), [0.5])
    assert np.rad2deg(Rotation.from_quat(out.rotations[0, 0]).magnitude()) == pytest.approx(20.0)


def test_translations_are_linear_and_ends_clamped():
    m = one_joint(np.tile([0, 0, 0, 1.0], (3, 1)), [[0, 0, 0], [2, 4, 0], [2, 4, 10]])
    out = interpolate_frames(m, [-1.0, 0.5, 1.25, 2.0, 7.0])
    np.testing.assert_allclose(
        out.translations[:, 0], [[0, 0, 0], [1, 2, 0], [2, 4, 2.5], [2, 4, 10], [2, 4, 10]]
    )
    assert out.frame_time == m.frame_time


def test_resample_to_length_keeps_the_ends_and_the_duration():
    m = walking(frames=50)
    r = resample_to_length(m, 80)
    assert r.num_frames == 80
    assert r.duration == pytest.approx(m.duration)
    np.testing.assert_allclose(world_positions(r)[[0, -1]], world_positions(m)[[0, -1]], atol=1e-9)
    assert resample_to_length(m, 1).num_frames == 1


def test_one_frame_and_same_rate():
    m = walking(frames=30)
    assert resample(m[:1], 120).num_frames == 1
    same = resample(m, 30)
    np.testing.assert_allclose(world_positions(same), world_positions(m), atol=1e-9)


@pytest.mark.parametrize("fps", [0, -30, float("nan"), float("inf")])
def test_bad_frame_rates_are_refused(fps):
    with pytest.raises(StylecompError, match="frame rate"):
        resample(walking(frames=5), fps)


def test_empty_motion_and_bad_lengths_are_refused():
    m = walking(frames=5)
    with pytest.raises(StylecompError, match="no frames"):
        resample(m[:0], 30)
    with pytest.raises(StylecompError, match="0 frames"):
        resample_to_length(m, 0)
