"""Framing a clip: where the floor is and where the camera goes.

Shared by the offscreen helpers and the editor's viewports, so a GIF preview and the
viewport it came from frame the character the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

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


@dataclass(frozen=True)
class ClipBounds:
    """What framing a clip needs of its points, read once (:func:`clip_bounds`): a long
    take's framing reads every frame, and a viewport frames its clip again at every new
    shape (:func:`fit_bounds` then costs nothing).

    Attributes
    ----------
    lo, hi : ndarray of shape (3,)
        The box of every drawn point of every frame (non-finite points left out).
    near_lo, near_hi : ndarray of shape (F, 3)
        Each frame's box of its drawn points, relative to its root's ground position.
    root : ndarray of shape (F, 3)
        The tracked point (the root) on every frame.
    root_ground : ndarray of shape (F, 3)
        The root's ground position (its height along up taken away).
    """

    lo: np.ndarray
    hi: np.ndarray
    near_lo: np.ndarray
    near_hi: np.ndarray
    root: np.ndarray
    root_ground: np.ndarray


def clip_bounds(points: np.ndarray, parents: np.ndarray, up: UpAxis = "y") -> ClipBounds:
    """Read the boxes :func:`fit_bounds` frames a clip ``(F, P, 3)`` (or a pose) by."""
    pts = np.asarray(points)
    pts = pts[None] if pts.ndim == 2 else pts
    upv = ground_basis(up)[1]
    topo = geometry.analyse(pts, parents)
    root = np.asarray(pts[:, topo.track], dtype=np.float64)
    drawn = pts[:, topo.drawn]  # in the clip's own precision: min and max are exact in it
    finite = np.all(np.isfinite(drawn), axis=-1, keepdims=True)
    low = np.where(finite, drawn, np.inf).min(axis=1).astype(np.float64)
    high = np.where(finite, drawn, -np.inf).max(axis=1).astype(np.float64)
    root_ground = root - (root @ upv)[:, None] * upv
    return ClipBounds(
        low.min(axis=0), high.max(axis=0), low - root_ground, high - root_ground, root, root_ground
    )


def fit_bounds(
    camera: OrbitCamera, bounds: ClipBounds, aspect: float, follow: bool | None = None, frame: int = 0
) -> None:
    """:func:`fit_clip` from a clip's :class:`ClipBounds`."""
    follow = camera.follow if follow is None else follow
    frame = int(np.clip(frame, 0, len(bounds.root) - 1))
    if not follow:
        camera.set_follow(False)
        _fit_box(camera, bounds.lo, bounds.hi, aspect)
        return
    # Every pose moved to the root's ground position on ``frame``: the box of one pose.
    here = bounds.root_ground[frame]
    with np.errstate(invalid="ignore"):
        ok = np.all(np.isfinite(bounds.near_lo) & np.isfinite(bounds.near_hi), axis=1)
    if ok.any():
        _fit_box(camera, bounds.near_lo[ok].min(axis=0) + here, bounds.near_hi[ok].max(axis=0) + here, aspect)
    # Follow from here without re-centring on the root: the poses' centre (a sneak leans
    # well ahead of its hips) stays in the middle of the view.
    camera.set_follow(True)
    camera.track(bounds.root[frame])


def _fit_box(camera: OrbitCamera, lo: np.ndarray, hi: np.ndarray, aspect: float) -> None:
    """:meth:`OrbitCamera.fit` on a box's two corners (nothing where no point was finite)."""
    if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
        camera.fit(np.stack([lo, hi]), aspect)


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
    fit_bounds(camera, clip_bounds(points, parents, camera.up), aspect, follow, frame)
