"""What a viewport draws with a skeleton besides its bones: a facing cue, foot pins and tints.

numpy only (no GL, no Qt). A :class:`Decor` adds points to every pose, drawn with the
skeleton in the same two draw calls (a decoration costs no draw call of its own):

- a *nose*: a short bone from the head towards where the body faces (the line across the
  hips, or the shoulders, crossed with up), so a walker seen from the front is not read as
  seen from the back;
- a *foot pin* per contact point: while the foot is planted a bone from the foot down to the
  floor with a marker there (the frames on which the result's feet are held in place); while
  it is not, the pin folds into the foot (a bone of zero length, which is not drawn).

It also carries each point's tint (left and right sides apart, joints tinted by how much a
component moves them) and joint sphere scale, for :meth:`SkeletonRenderer.set_skeleton`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import UpAxis
from .palette import RGB, hex_rgb

NOSE_TINT: RGB = hex_rgb("#f4f6fa")
PIN_TINT: RGB = hex_rgb("#ffe27a")
# The nose's length, in bone radii of the body (the renderer's radius is 1.6 % of its size).
NOSE_RADII = 5.0
PIN_SCALE = (
    1.2  # the pin's marker: inside the foot's sphere (1.3) while folded, a dome on the floor when planted
)


@dataclass(frozen=True, eq=False)
class Decor:
    """Decorations of one skeleton of ``points`` points (joints then End Sites).

    Parameters
    ----------
    points : int
        Points per pose of the skeleton decorated.
    tints : ndarray of shape (points, 3), optional
        Each point's colour; None: the skeleton's colour.
    joint_scales : ndarray of shape (points,), optional
        Each joint sphere's scale; None: all 1.
    head : int, optional
        The head's point: a nose is drawn in front of it when ``left`` and ``right`` are given.
    left, right : int, optional
        A left and a right point (upper legs, shoulders) whose line gives the facing.
    contact_points : ndarray of int, optional
        The foot points that may be planted.
    contacts : ndarray of bool, shape (F, n), optional
        Frame by frame, which of ``contact_points`` is planted.
    up : {"y", "z"}
    """

    points: int
    tints: np.ndarray | None = None
    joint_scales: np.ndarray | None = None
    head: int | None = None
    left: int | None = None
    right: int | None = None
    contact_points: np.ndarray | None = None
    contacts: np.ndarray | None = None
    up: UpAxis = "y"

    @property
    def has_nose(self) -> bool:
        return self.head is not None and self.left is not None and self.right is not None

    @property
    def pins(self) -> int:
        return 0 if self.contact_points is None or self.contacts is None else len(self.contact_points)

    @property
    def extra(self) -> int:
        """How many points the decorations add to a pose."""
        return int(self.has_nose) + self.pins

    def parents(self, parents: np.ndarray) -> np.ndarray:
        """The skeleton's parents with the decorations' points added."""
        extra = ([self.head] if self.has_nose else []) + ([] if not self.pins else list(self.contact_points))
        return np.concatenate([np.asarray(parents, dtype=np.intp), np.asarray(extra, dtype=np.intp)])

    def tints_for(self, colour: RGB) -> np.ndarray:
        """Every point's tint, the decorations' included, shape (points + extra, 3)."""
        base = (
            np.tile(np.asarray(colour, dtype=np.float32), (self.points, 1))
            if self.tints is None
            else np.asarray(self.tints, dtype=np.float32)
        )
        extra = [NOSE_TINT] * int(self.has_nose) + [PIN_TINT] * self.pins
        return np.concatenate([base, np.asarray(extra, dtype=np.float32).reshape(-1, 3)])

    def scales(self) -> np.ndarray | None:
        """Joint sphere scales, the decorations' included (None when all are 1)."""
        if self.joint_scales is None and not self.extra:
            return None
        base = (
            np.ones(self.points, np.float32)
            if self.joint_scales is None
            else np.asarray(self.joint_scales, np.float32)
        )
        extra = [0.5] * int(self.has_nose) + [PIN_SCALE] * self.pins
        return np.concatenate([base, np.asarray(extra, dtype=np.float32)])

    def apply(
        self,
        poses: np.ndarray,
        frames: np.ndarray | None = None,
        floor: float = 0.0,
        size: float = 1.0,
        pins: bool = True,
    ) -> np.ndarray:
        """Poses (F, points, 3) with the decorations' points added, (F, points + extra, 3).

        ``frames`` are the poses' frame numbers (for the contacts; 0.. by default), ``floor``
        the floor's height, ``size`` the body's size (the nose's length follows it); without
        ``pins`` every pin stays folded (a ghost, a pose whose contacts are not known).
        """
        poses = np.asarray(poses, dtype=np.float32)
        if not self.extra:
            return poses
        f = len(poses)
        out = np.empty((f, self.points + self.extra, 3), dtype=np.float32)
        out[:, : self.points] = poses
        at = self.points
        axis = {"y": 1, "z": 2}[self.up]
        if self.has_nose:
            across = poses[:, self.left] - poses[:, self.right]
            up = np.zeros(3, dtype=np.float32)
            up[axis] = 1.0
            forward = np.cross(across, up)
            forward[:, axis] = 0.0
            norm = np.linalg.norm(forward, axis=1, keepdims=True)
            forward = np.divide(forward, norm, out=np.zeros_like(forward), where=norm > 1e-9)
            out[:, at] = poses[:, self.head] + forward * (NOSE_RADII * 0.016 * size)
            at += 1
        if self.pins:
            feet = poses[:, self.contact_points]  # (F, n, 3)
            pinned = feet.copy()
            pinned[..., axis] = floor
            if pins:
                index = np.arange(f) if frames is None else np.asarray(frames, dtype=np.intp)
                index = np.clip(index, 0, len(self.contacts) - 1)
                down = self.contacts[index][..., None]
            else:
                down = np.zeros((f, self.pins, 1), dtype=bool)
            out[:, at:] = np.where(down, pinned, feet)
        return out
