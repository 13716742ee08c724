"""Framing a clip from its bounds read once frames it as reading every point each time did.

The editor frames a tile again at every new shape; a long take's points are read once
(:func:`stylecomp.render.framing.clip_bounds`) and every refit uses what was read.
"""

from __future__ import annotations

import numpy as np
import pytest

from stylecomp import samples
from stylecomp.core.kinematics import point_parents, world_positions
from stylecomp.io import bvh
from stylecomp.render import geometry
from stylecomp.render.camera import OrbitCamera, ground_basis
from stylecomp.render.framing import clip_bounds, fit_bounds, fit_clip


def every_point_fit(camera: OrbitCamera, points, parents, aspect, follow, frame) -> None:
    """The framing as it was: every drawn point of every frame handed to the camera."""
    pts = np.asarray(points, dtype=np.float64)
    topo = geometry.analyse(pts, parents)
    root, drawn = pts[:, topo.track], pts[:, topo.drawn]
    if not follow:
        camera.set_follow(False)
        camera.fit(drawn, aspect)
        return
    upv = ground_basis(camera.up)[1]
    ground = root - (root @ upv)[:, None] * upv
    camera.fit(drawn - ground[:, None, :] + ground[frame], aspect)
    camera.set_follow(True)
    camera.track(root[frame])


@pytest.fixture(scope="module")
def walk():
    motion = bvh.load_motion(samples.sample_path("walk"))
    return world_positions(motion, end_sites=True).astype(np.float32), point_parents(motion.skeleton)


@pytest.mark.parametrize("follow", [False, True])
@pytest.mark.parametrize("frame", [0, 57])
@pytest.mark.parametrize("damaged", [False, True])
def test_bounds_frame_a_clip_as_every_point_does(walk, follow, frame, damaged):
    points, parents = walk
    if damaged:  # a non-finite coordinate drops its point, a frame of them drops the frame
        points = points.copy()
        points[3, 5, 1] = np.nan
        points[9, :, :] = np.inf
    expected, camera = OrbitCamera(), OrbitCamera()
    with np.errstate(invalid="ignore"):
        every_point_fit(expected, points, parents, 1.4, follow, frame)
        fit_clip(camera, points, parents, 1.4, follow=follow, frame=frame)
    np.testing.assert_allclose(camera.target, expected.target, atol=1e-5)
    assert camera.distance == pytest.approx(expected.distance, abs=1e-5)
    assert camera.follow == expected.follow


def test_one_reading_serves_every_shape(walk):
    points, parents = walk
    bounds = clip_bounds(points, parents)
    for aspect in (0.4, 1.0, 2.5):
        again, once = OrbitCamera(), OrbitCamera()
        fit_clip(again, points, parents, aspect)
        fit_bounds(once, bounds, aspect)
        np.testing.assert_array_equal(once.target, again.target)
        assert once.distance == again.distance
