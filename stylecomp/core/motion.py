"""The motion: a skeleton with per-frame local rotations and translations.

A :class:`Motion` is a struct of arrays, never a list of poses, so that every operation
(forward kinematics, decomposition, a slider move) is one vectorised pass over all frames.

Conventions
-----------
quaternions
    ``(..., 4)`` in scipy's scalar-last order ``(x, y, z, w)``. Motions keep them
    sign-continuous over time (``q[t] . q[t-1] >= 0``) so linear methods see no flips.
translations
    ``(F, J, 3)`` local translation of each joint in its parent's frame. For a joint without
    position channels this is its rest offset on every frame; a joint with position channels
    takes the channel values (BVH position channels replace the offset, which is how
    Bandai-Namco's 6-channel joints and the CMU root are written), and an axis the file does
    not animate keeps the offset's value.
Euler angles
    degrees, intrinsic, in each joint's own channel order (see :mod:`stylecomp.core.skeleton`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .quat import qmul
from .skeleton import POSITION_CHANNELS, ROTATION_CHANNELS, Skeleton


def unroll_quaternions(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs so consecutive quaternions along ``axis`` lie in the same hemisphere.

    ``q`` and ``-q`` are the same rotation; linear methods (ICA, filtering, blending) need
    one consistent sign over time. Returns a new array of the same shape.
    """
    q = np.moveaxis(np.array(q, dtype=np.float64, copy=True), axis, 0)
    if len(q) > 1:
        dots = np.sum(q[1:] * q[:-1], axis=-1)
        # Every negative dot product flips all later frames: a cumulative parity.
        flips = np.cumsum(dots < 0, axis=0) % 2 == 1
        q[1:][flips] *= -1.0
    return np.moveaxis(q, 0, axis)


def _euler_to_quat(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Quaternions (..., 4) of intrinsic Euler angles (..., len(order)) in degrees.

    ``order`` may name one or two axes: BVH joints animated about fewer than three axes.
    The product of the per-axis quaternions, written out rather than through scipy's
    ``Rotation.from_euler``, which (scipy 1.17) costs a microsecond or more per rotation,
    seconds for a long take; the result is the same to the last bit, signs included.
    """
    half = np.radians(angles_deg) * 0.5
    sin, cos = np.sin(half), np.cos(half)
    out: np.ndarray | None = None
    for k, axis in enumerate(order):
        q = np.zeros(angles_deg.shape[:-1] + (4,))
        q[..., "XYZ".index(axis)] = sin[..., k]
        q[..., 3] = cos[..., k]
        out = q if out is None else qmul(out, q)
    assert out is not None, "order names no axis"  # callers pass only joints that rotate
    return out


def quat_to_euler(q: np.ndarray, order: str, reference: np.ndarray | None = None) -> np.ndarray:
    """Euler angles (degrees, intrinsic ``order``) of quaternions ``q`` of shape (F, 4).

    The result is continuous over frames: no 360-degree jumps. With ``reference``
    (angles of shape (F, 3) in the same order), each angle is moved by whole turns to lie
    nearest the reference, so an unedited motion reproduces its file's angles even where
    they exceed +-180 degrees.
    """
    # Imported here: reading a clip needs no scipy, and ``scipy.spatial`` (which loads
    # ``scipy.sparse`` and ``scipy.linalg``) is a quarter of a second of ``stylecomp info``.
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    ang = _as_euler(Rotation.from_quat(q), order)
    if reference is not None:
        ref = np.asarray(reference, dtype=np.float64).reshape(ang.shape)
        # Intrinsic Tait-Bryan angles have a second solution (a + 180, 180 - b, c + 180);
        # files use either, so take whichever lies nearer the reference.
        alt = ang * np.array([1.0, -1.0, 1.0]) + np.array([180.0, 180.0, 180.0])
        ang = ang + 360.0 * np.round((ref - ang) / 360.0)
        alt = alt + 360.0 * np.round((ref - alt) / 360.0)
        use_alt = np.abs(alt - ref).sum(axis=1) < np.abs(ang - ref).sum(axis=1)
        ang[use_alt] = alt[use_alt]
    elif len(ang) > 1:
        ang = _continuous_branch(ang)
        ang = np.unwrap(ang, period=360.0, axis=0)
    return ang


def _as_euler(rotation, order: str) -> np.ndarray:
    """scipy's Euler angles in degrees, without its gimbal-lock warning.

    At gimbal lock (the middle angle at exactly +-90 degrees) only the sum or difference of
    the other two is defined; scipy sets the third to zero and says so on stderr in raw
    warning lines. The angles still give the same rotation, and where the motion was not
    changed :meth:`Motion.to_channels` writes the file's own angles instead, so there is
    nothing to warn about.
    """
    try:
        return rotation.as_euler(order, degrees=True, suppress_warnings=True)
    except TypeError:  # scipy before 1.15 has no such argument
        import warnings

        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Gimbal lock detected")
            return rotation.as_euler(order, degrees=True)


def _wrap180(a: np.ndarray) -> np.ndarray:
    return (a + 180.0) % 360.0 - 180.0


def _continuous_branch(ang: np.ndarray) -> np.ndarray:
    """Switch between the two Euler solutions so the angles stay continuous.

    scipy returns the solution whose middle angle lies in [-90, 90]. A joint whose middle
    axis really passes 90 degrees (a knee bent past a right angle about the middle axis of a
    Z X Y order) then jumps by 180 degrees on its other two axes. Between two frames,
    switching to the other solution is right when it lies nearer; the choice is symmetric
    in the two solutions, so the branch of every frame is the parity of the switches before
    it, computed for all frames at once.
    """
    alt = ang * np.array([1.0, -1.0, 1.0]) + 180.0
    stay = np.abs(_wrap180(ang[1:] - ang[:-1])).sum(axis=1)
    switch = np.abs(_wrap180(alt[1:] - ang[:-1])).sum(axis=1)
    use_alt = np.concatenate([[False], np.cumsum(switch < stay) % 2 == 1])
    out = ang.copy()
    out[use_alt] = alt[use_alt]
    return out


def _same_rotation(q: np.ndarray, r: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Boolean (F,): frames where quaternions ``q`` and ``r`` (F, 4) are one rotation, to
    ``tol`` (either sign: q and -q are the same rotation)."""
    diff = np.minimum(np.abs(q - r).max(axis=-1), np.abs(q + r).max(axis=-1))
    return diff <= tol


def within_channels(motion: Motion) -> Motion:
    """The motion as its skeleton's channels can hold it.

    A joint with fewer than three rotation channels (a knee written ``CHANNELS 1
    Xrotation``, a joint with ``CHANNELS 0``) can only turn about its own axes: a solver that
    turned it about others would describe a pose the file cannot store, and the written
    feet would land elsewhere than the result said. Such joints keep the part of their
    rotation about their own axes (the angles the writer would write); a motion whose joints
    all have three rotation channels is returned as it is.
    """
    sk = motion.skeleton
    axes = ["".join(c[0] for c in chans if c in ROTATION_CHANNELS) for chans in sk.channels]
    limited = [j for j, a in enumerate(axes) if len(a) < 3]
    if not limited:
        return motion
    rotations = motion.rotations.copy()
    for j in limited:
        if not axes[j]:
            rotations[:, j] = (0.0, 0.0, 0.0, 1.0)
        else:
            rotations[:, j] = _euler_to_quat(motion._joint_euler(j, axes[j], None), axes[j])
    return motion.with_arrays(unroll_quaternions(rotations))


class Timed:
    """Frame rate and duration, for a clip that has ``frame_time`` and ``num_frames``."""

    if TYPE_CHECKING:  # what the subclass provides (a dataclass field and a property)
        frame_time: float

        @property
        def num_frames(self) -> int: ...

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the last."""
        return max(self.num_frames - 1, 0) * self.frame_time


@dataclass(eq=False)
class Motion(Timed):
    """A clip: skeleton, frame time and per-frame local transforms.

    Parameters
    ----------
    skeleton : Skeleton
    frame_time : float
        Seconds per frame, exactly as the file gives it (``0.0083333`` stays that).
    rotations : ndarray of float64, shape (F, J, 4)
        Local joint rotations as quaternions ``(x, y, z, w)``.
    translations : ndarray of float64, shape (F, J, 3)
        Local joint translations (file units).
    """

    skeleton: Skeleton
    frame_time: float
    rotations: np.ndarray
    translations: np.ndarray

    def __post_init__(self) -> None:
        self.frame_time = float(self.frame_time)
        if not np.isfinite(self.frame_time) or self.frame_time <= 0:
            raise ValueError(f"frame time must be positive and finite, got {self.frame_time}")
        j = self.skeleton.num_joints
        self.rotations = np.asarray(self.rotations, dtype=np.float64).reshape(-1, j, 4)
        self.translations = np.asarray(self.translations, dtype=np.float64).reshape(-1, j, 3)
        if len(self.rotations) != len(self.translations):
            raise ValueError("rotations and translations must have the same number of frames")

    # ------------------------------------------------------------------ basics
    @property
    def num_frames(self) -> int:
        return len(self.rotations)

    def __len__(self) -> int:
        return self.num_frames

    def __getitem__(self, frames) -> Motion:
        """Slice by frames: ``motion[10:50]``, ``motion[::2]`` or an index array."""
        if isinstance(frames, (int, np.integer)):
            frames = slice(int(frames), int(frames) + 1 if frames != -1 else None)
        return Motion(self.skeleton, self.frame_time, self.rotations[frames], self.translations[frames])

    def copy(self) -> Motion:
        return Motion(self.skeleton.copy(), self.frame_time, self.rotations.copy(), self.translations.copy())

    def with_arrays(self, rotations=None, translations=None) -> Motion:
        """A motion on the same skeleton with some arrays replaced."""
        return Motion(
            self.skeleton,
            self.frame_time,
            self.rotations if rotations is None else rotations,
            self.translations if translations is None else translations,
        )

    def __repr__(self) -> str:
        return f"Motion({self.num_frames} frames at {self.fps:.6g} fps, {self.skeleton!r})"

    # -------------------------------------------------------- channel conversion
    @classmethod
    def from_channels(cls, skeleton: Skeleton, values: np.ndarray, frame_time: float) -> Motion:
        """Build a motion from a BVH channel matrix of shape (F, C)."""
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != skeleton.num_channels:
            raise ValueError(
                f"channel matrix has shape {values.shape}, expected (F, {skeleton.num_channels})"
            )
        f, j = len(values), skeleton.num_joints
        rotations = np.zeros((f, j, 4))
        rotations[..., 3] = 1.0
        translations = np.broadcast_to(skeleton.offsets, (f, j, 3)).copy()
        for joint, chans in enumerate(skeleton.channels):
            cols = values[:, skeleton.channel_slice(joint)]
            rot_axes = ""
            rot_cols = []
            for k, name in enumerate(chans):
                if name in POSITION_CHANNELS:
                    translations[:, joint, POSITION_CHANNELS.index(name)] = cols[:, k]
                else:
                    rot_axes += name[0]
                    rot_cols.append(cols[:, k])
            if rot_axes:
                rotations[:, joint] = _euler_to_quat(np.stack(rot_cols, axis=-1), rot_axes)
        return cls(skeleton, frame_time, unroll_quaternions(rotations), translations)

    def to_channels(self, reference: np.ndarray | None = None) -> np.ndarray:
        """The BVH channel matrix (F, C) in the skeleton's own layout.

        Euler angles are continuous over time; with ``reference`` (a channel matrix of the
        same shape, typically what was read from the file) angles are moved by whole turns
        to match it, so an unedited motion writes back the values it was read from.
        """
        sk = self.skeleton
        out = np.zeros((self.num_frames, sk.num_channels))
        if reference is not None and np.shape(reference) != out.shape:
            reference = None  # other frames: there are no file angles to stay near
        for joint, chans in enumerate(sk.channels):
            sl = sk.channel_slice(joint)
            rot_axes = "".join(c[0] for c in chans if c in ROTATION_CHANNELS)
            angles = None
            if rot_axes:
                ref = None
                if reference is not None:
                    ref_cols = reference[:, sl]
                    ref = np.stack(
                        [ref_cols[:, k] for k, c in enumerate(chans) if c in ROTATION_CHANNELS], axis=-1
                    )
                angles = self._joint_euler(joint, rot_axes, ref)
                if ref is not None:
                    # Where the rotation is still the one the file's angles give, write those
                    # angles as they were read: no float noise, and at gimbal lock not another
                    # of the many angle triples of the same rotation.
                    same = _same_rotation(self.rotations[:, joint], _euler_to_quat(ref, rot_axes))
                    angles[same] = ref[same]
            k_rot = 0
            for k, name in enumerate(chans):
                col = sl.start + k
                if name in POSITION_CHANNELS:
                    out[:, col] = self.translations[:, joint, POSITION_CHANNELS.index(name)]
                    if reference is not None:  # -0.0 and 0.0 are one translation: keep the file's
                        keep = out[:, col] == reference[:, col]
                        out[keep, col] = reference[keep, col]
                else:
                    assert angles is not None  # a rotation channel, so rot_axes was not empty
                    out[:, col] = angles[:, k_rot]
                    k_rot += 1
        return out

    def _joint_euler(self, joint: int, rot_axes: str, reference: np.ndarray | None) -> np.ndarray:
        """Euler angles of one joint in its file axes, which may be fewer than three."""
        q = self.rotations[:, joint]
        if len(rot_axes) == 3:
            return quat_to_euler(q, rot_axes, reference)
        # A joint animated about fewer than three axes: decompose in a full order that starts
        # with its axes and keep those; the dropped axes are (near) zero for motions that came
        # from such a file.
        full = rot_axes + "".join(a for a in "XYZ" if a not in rot_axes)
        ref = None
        if reference is not None:
            ref = np.zeros((len(q), 3))
            ref[:, : len(rot_axes)] = reference
        return quat_to_euler(q, full, ref)[:, : len(rot_axes)]
