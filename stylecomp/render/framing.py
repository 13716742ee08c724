"""Framing a clip: where the floor is and where the camera goes.

Shared by the offscreen helpers and the editor's viewports, so a GIF preview and the
viewport it came from frame the character the same way.
"""

from __future__ import annotations

import numpy as np

from . import geometry
from .camera import OrbitCamera, UpAxis, ground_basis


def floor_height(points: np.ndarray, up: UpAxis = "y") -> float:
    """Where the floor is: the median over frames of the lowest point along ``up``.

    The median keeps the floor under the feet through jumps and flight phases.
    Points ``(F, P, 3)`` or ``(P, 3)``; scene units.
    """
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[None] if pts.ndim == 2 else pts
    heights = pts @ ground_basis(up)[1]
    return float(np.nanmedian(np.nanmin(heights, axis=1)))


def auto_camera(points: np.ndarray, parents: np.ndarray, aspect: float, up: UpAxis = "y") -> OrbitCamera:
    """A camera that shows a clip well.

    An in-place clip is fitted whole, from a three-quarter front view. A clip that travels
    further than the body's size is followed (see :meth:`OrbitCamera.track`) at the distance
    that fits one pose, seen from the side of its travel, so the figure stays large.

    Parameters
    ----------
    points : ndarray of shape (F, P, 3)
    parents : ndarray of int, shape (P,)
    aspect : float
        Width over height of the images.
    up : {"y", "z"}
    """
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[None] if pts.ndim == 2 else pts
    g1, _, g2 = ground_basis(up)
    topo = geometry.analyse(pts, parents)
    root = pts[:, topo.track]
    ground = np.stack([root @ g1, root @ g2], axis=1)
    cam = OrbitCamera(up=up, yaw=35.0, pitch=16.0)
    travels = np.linalg.norm(np.ptp(ground, axis=0)) > topo.size
    if travels:
        # Heading of the travel in the camera's yaw convention (yaw = heading puts the eye
        # in front); 60 degrees off the front shows the face and the stride.
        travel = ground[-1] - ground[0]
        cam.yaw = float(np.degrees(np.arctan2(travel[0], travel[1]))) + 60.0
    fit_clip(cam, pts, parents, aspect, follow=travels)
    return cam


def fit_clip(
    camera: OrbitCamera,
    points: np.ndarray,
    parents: np.ndarray,
    aspect: float,
    follow: bool | None = None,
    frame: int = 0,
) -> None:
    """Aim ``camera`` at a clip, keeping its yaw and pitch.

    Without following, the whole clip's drawn points are fitted. Following, the distance
    fits one pose (every pose moved to the root's ground position on ``frame``), and the
    target follows the root from there.

    Parameters
    ----------
    camera : OrbitCamera
    points : ndarray of shape (F, P, 3)
    parents : ndarray of int, shape (P,)
    aspect : float
        Width over height of the image.
    follow : bool, optional
        Switch follow mode on or off; by default keep the camera's.
    frame : int
        The frame shown now (where a following camera starts).
    """
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[None] if pts.ndim == 2 else pts
    follow = camera.follow if follow is None else follow
    upv = ground_basis(camera.up)[1]
    topo = geometry.analyse(pts, parents)
    root = pts[:, topo.track]
    drawn = pts[:, topo.drawn]
    frame = int(np.clip(frame, 0, len(pts) - 1))
    if not follow:
        camera.set_follow(False)
        camera.fit(drawn, aspect)
        return
    root_ground = root - (root @ upv)[:, None] * upv
    camera.fit(drawn - root_ground[:, None, :] + root_ground[frame], aspect)
    # Follow from here without re-centring on the root: the poses' centre (a sneak leans
    # well ahead of its hips) stays in the middle of the view.
    camera.set_follow(True)
    camera.track(root[frame])
