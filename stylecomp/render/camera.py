"""An orbit camera: yaw and pitch about a target, pan, zoom, follow and fit.

Conventions
-----------
matrices
    ``(4, 4)`` float64 numpy arrays acting on column vectors (``clip = P @ V @ [x, y, z, 1]``),
    OpenGL clip space (``z`` in ``[-w, w]``). :func:`gl_bytes` gives the column-major float32
    bytes a GLSL ``mat4`` uniform expects.
up axis
    ``"y"`` (the default, BVH's usual convention) or ``"z"``. The ground plane is spanned by two
    axes ``g1, g2`` with ``(g1, up, g2)`` right-handed: ``(x, y, z)`` for Y-up, ``(x, z, -y)``
    for Z-up.
angles
    degrees. ``yaw = 0`` looks from ``+g2`` towards ``-g2``; positive yaw turns the camera
    anticlockwise seen from above. ``pitch`` is the elevation above the ground plane.
pixels
    ``(x, y)`` from the top-left corner of the image, ``x`` to the right, ``y`` down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

UpAxis = Literal["y", "z"]

# (g1, up, g2) for each up axis; see the module docstring.
_BASES = {
    "y": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    "z": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])),
}

# Pitch stays short of the poles, where the view's up vector would be undefined.
_MAX_PITCH = 89.0


def ground_basis(up: UpAxis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit vectors ``(g1, up, g2)`` of the ground frame for up axis ``up``."""
    if up not in _BASES:
        raise ValueError(f"up axis must be 'y' or 'z', got {up!r}")
    return _BASES[up]


def gl_bytes(matrix: np.ndarray) -> bytes:
    """Column-major float32 bytes of a ``(4, 4)`` matrix, as a GLSL ``mat4`` uniform takes."""
    return np.asarray(matrix, dtype=np.float32).T.tobytes()


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~40 us on 3-vectors (axis handling); a camera matrix needs two a frame
    # per viewport.
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The view matrix ``(4, 4)`` of a camera at ``eye`` looking at ``target``."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    side = _cross(forward, up)
    side = side / np.linalg.norm(side)
    true_up = _cross(side, forward)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = side, true_up, -forward
    view[:3, 3] = -view[:3, :3] @ eye
    return view


def perspective(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection ``(4, 4)``; ``fov_y`` in degrees, ``aspect = w / h``."""
    f = 1.0 / np.tan(np.radians(fov_y) / 2.0)
    proj = np.zeros((4, 4))
    proj[0, 0] = f / aspect
    proj[1, 1] = f
    proj[2, 2] = (far + near) / (near - far)
    proj[2, 3] = 2.0 * far * near / (near - far)
    proj[3, 2] = -1.0
    return proj


@dataclass
class OrbitCamera:
    """A camera orbiting a target point.

    Parameters
    ----------
    target : ndarray of shape (3,)
        The point looked at and orbited (scene units).
    distance : float
        Distance from the eye to the target (scene units).
    yaw, pitch : float
        Orbit angles in degrees (see the module docstring).
    fov_y : float
        Vertical field of view in degrees.
    up : {"y", "z"}
        The world's up axis.
    follow : bool
        When true, :meth:`track` moves the target with a tracked point's ground position.
    """

    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    distance: float = 300.0
    yaw: float = 30.0
    pitch: float = 15.0
    fov_y: float = 40.0
    up: UpAxis = "y"
    follow: bool = False
    _anchor: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.target = np.array(self.target, dtype=np.float64).reshape(3)
        ground_basis(self.up)  # validates
        self.pitch = float(np.clip(self.pitch, -_MAX_PITCH, _MAX_PITCH))

    # ----------------------------------------------------------------- geometry
    def forward_axis(self) -> np.ndarray:
        """Unit vector from the eye towards the target."""
        g1, up, g2 = ground_basis(self.up)
        yaw, pitch = math.radians(self.yaw), math.radians(self.pitch)
        cp = math.cos(pitch)
        towards_eye = (cp * math.sin(yaw)) * g1 + (cp * math.cos(yaw)) * g2 + math.sin(pitch) * up
        return -towards_eye

    def eye(self) -> np.ndarray:
        """The eye position, shape (3,)."""
        return self.target - self.distance * self.forward_axis()

    def view_matrix(self, eye: np.ndarray | None = None) -> np.ndarray:
        """World to eye coordinates, ``(4, 4)`` (``eye``: :meth:`eye`, if already known)."""
        return look_at(self.eye() if eye is None else eye, self.target, ground_basis(self.up)[1])

    def clip_range(self) -> tuple[float, float]:
        """Near and far planes: relative to the distance, so zooming never clips the subject."""
        return self.distance * 0.01, self.distance * 100.0

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """Eye to clip coordinates for an image of ``aspect = width / height``."""
        near, far = self.clip_range()
        return perspective(self.fov_y, aspect, near, far)

    def view_projection(self, aspect: float, eye: np.ndarray | None = None) -> np.ndarray:
        """World to clip coordinates, ``(4, 4)``."""
        return self.projection_matrix(aspect) @ self.view_matrix(eye)

    def project(self, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Pixel coordinates of world points in an image of ``size = (width, height)``.

        Parameters
        ----------
        points : ndarray of shape (..., 3)
        size : (int, int)

        Returns
        -------
        ndarray of shape (..., 2)
            ``(x, y)`` from the top-left corner, in pixels; pixel ``(i, j)``'s centre is at
            ``(i + 0.5, j + 0.5)``.
        """
        w, h = size
        pts = np.asarray(points, dtype=np.float64)
        homo = np.concatenate([pts, np.ones(pts.shape[:-1] + (1,))], axis=-1)
        clip = homo @ self.view_projection(w / h).T
        ndc = clip[..., :2] / clip[..., 3:4]
        return np.stack([(ndc[..., 0] + 1.0) * 0.5 * w, (1.0 - ndc[..., 1]) * 0.5 * h], axis=-1)

    # ----------------------------------------------------------------- interaction
    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        """Turn the camera about the target by ``d_yaw`` and ``d_pitch`` degrees."""
        self.yaw = (self.yaw + d_yaw) % 360.0
        self.pitch = float(np.clip(self.pitch + d_pitch, -_MAX_PITCH, _MAX_PITCH))

    def pan(self, dx: float, dy: float) -> None:
        """Slide the target in the image plane.

        ``dx``, ``dy`` are a mouse drag in screen axes (``x`` right, ``y`` down) as fractions
        of the image height; the scene follows the mouse, so a drag by the full height moves
        the target by the visible height at the target's depth.
        """
        view = self.view_matrix()
        right, up = view[0, :3], view[1, :3]
        visible = 2.0 * self.distance * np.tan(np.radians(self.fov_y) / 2.0)
        self.target = self.target - visible * (dx * right - dy * up)

    def zoom(self, factor: float) -> None:
        """Multiply the distance by ``factor`` (``< 1`` moves closer)."""
        if not np.isfinite(factor) or factor <= 0:
            raise ValueError(f"zoom factor must be positive, got {factor}")
        self.distance = float(self.distance * factor)

    def fit(self, points: np.ndarray, aspect: float = 1.0, margin: float = 1.1) -> None:
        """Aim at the bounding box of ``points`` and back off until its sphere fits the view.

        Parameters
        ----------
        points : ndarray of shape (..., 3)
            Any number of points, e.g. a whole clip ``(F, P, 3)``; non-finite ones are ignored.
        aspect : float
            ``width / height`` of the image the camera will draw.
        margin : float
            Extra room around the bounding sphere (1 = touching the edges).
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            return
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-6)
        # The narrower of the two fields of view decides.
        half_fov = np.radians(self.fov_y) / 2.0
        half_fov = min(half_fov, np.arctan(np.tan(half_fov) * aspect))
        self.target = 0.5 * (lo + hi)
        self.distance = margin * radius / np.sin(half_fov)
        self._anchor = None

    def track(self, point: np.ndarray) -> None:
        """Follow ``point``'s ground position (in follow mode; otherwise only remember it).

        The target moves by the point's ground displacement since the last call, so a pan
        made while following is kept and the target's height never bobs with the hips.

        Parameters
        ----------
        point : ndarray of shape (3,)
            The tracked point this frame, usually the character's root.
        """
        p = np.asarray(point, dtype=np.float64).reshape(3)
        up = ground_basis(self.up)[1]
        ground = p - np.dot(p, up) * up
        if self.follow and self._anchor is not None:
            self.target = self.target + (ground - self._anchor)
        self._anchor = ground

    def set_follow(self, follow: bool, point: np.ndarray | None = None) -> None:
        """Switch follow mode; with ``point``, centre the target's ground position on it."""
        self.follow = bool(follow)
        if follow and point is not None:
            p = np.asarray(point, dtype=np.float64).reshape(3)
            up = ground_basis(self.up)[1]
            self.target = np.dot(self.target, up) * up + (p - np.dot(p, up) * up)
            self._anchor = p - np.dot(p, up) * up
