"""Resampling in time: another frame rate, another length, or any fractional frames.

Rotations are interpolated as rotations (spherical linear interpolation between the two
neighbouring frames, through scipy's ``Rotation``), translations linearly. The two clips of
a style transfer must share a frame rate (the CMU clips are 120 fps, Bandai-Namco 30 fps),
and a time warp samples the style clip at fractional frames.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import StylecompError
from .motion import Motion, unroll_quaternions

# The most joint-frames (frames times joints) resampling may make: 20 million is 2.2 hours of a
# 31-joint body at 80 fps, about 1.1 GB of rotations and translations. Past it a frame rate
# (``--fps 1e6``, a base clip at ``Frame Time: 0.000001``) is refused at once rather than
# filling the memory.
MAX_JOINT_FRAMES = 20_000_000
# Frame rates closer than this (relative) are the same rate written with different rounding
# (0.0083333 and 0.008333 are both 120 fps).
FPS_RTOL = 1e-3


def check_frame_count(frames: float, joints: int, what: str) -> None:
    """StylecompError, naming the limit, when ``frames`` of ``joints`` joints are too many."""
    if frames * max(joints, 1) > MAX_JOINT_FRAMES:
        most = MAX_JOINT_FRAMES // max(joints, 1)
        raise StylecompError(
            f"{what} would make {frames:,.0f} frames; at most {most:,} frames of this "
            f"{joints}-joint skeleton can be made ({MAX_JOINT_FRAMES:,} joint-frames)"
        )


def interpolate_frames(motion: Motion, frames: np.ndarray, frame_time: float | None = None) -> Motion:
    """The motion sampled at fractional frame indices.

    Parameters
    ----------
    motion : Motion
        At least one frame.
    frames : ndarray of shape (K,)
        Frame indices, fractional allowed; values outside ``[0, F - 1]`` are clamped to the
        first or last frame.
    frame_time : float, optional
        Seconds per frame of the result; the input's when omitted.

    Returns
    -------
    Motion
        K frames on the same skeleton: rotations slerped, translations interpolated linearly.
    """
    if motion.num_frames == 0:
        raise StylecompError("cannot resample a motion with no frames")
    frames = np.clip(np.asarray(frames, dtype=np.float64).reshape(-1), 0.0, motion.num_frames - 1)
    if not np.all(np.isfinite(frames)):
        raise StylecompError("frame indices to sample must be finite")
    last = max(motion.num_frames - 2, 0)
    i0 = np.minimum(np.floor(frames).astype(np.intp), last)
    i1 = np.minimum(i0 + 1, motion.num_frames - 1)
    alpha = (frames - i0)[:, None]
    t0, t1 = motion.translations[i0], motion.translations[i1]
    translations = t0 + alpha[..., None] * (t1 - t0)
    j = motion.skeleton.num_joints
    r0 = Rotation.from_quat(motion.rotations[i0].reshape(-1, 4))
    r1 = Rotation.from_quat(motion.rotations[i1].reshape(-1, 4))
    # Slerp between neighbours: q0 * exp(alpha * log(q0^-1 q1)), the shorter way round.
    step = (r0.inv() * r1).as_rotvec() * np.repeat(alpha, j, axis=1).reshape(-1, 1)
    rotations = (r0 * Rotation.from_rotvec(step)).as_quat().reshape(len(frames), j, 4)
    return Motion(
        motion.skeleton,
        motion.frame_time if frame_time is None else frame_time,
        unroll_quaternions(rotations),
        translations,
    )


def resample(motion: Motion, fps: float) -> Motion:
    """The motion at another frame rate, same duration.

    Parameters
    ----------
    motion : Motion
    fps : float
        Frames per second of the result; its frame time is exactly ``1 / fps``.

    Returns
    -------
    Motion
        Frames at ``k / fps`` seconds from the first frame until one reaches the original's
        last frame (``motion.duration``; a time past it samples the last frame), so the first
        and last instants are both kept and the duration is kept to within one new frame.

    Raises
    ------
    StylecompError
        If ``fps`` is not a positive finite number, or the motion has no frames.
    """
    fps = float(fps)
    if not math.isfinite(fps) or fps <= 0:
        raise StylecompError(f"frame rate must be a positive number, got {fps:g}")
    if motion.num_frames == 0:
        raise StylecompError("cannot resample a motion with no frames")
    span = motion.duration * fps
    check_frame_count(
        span + 1,
        motion.skeleton.num_joints,
        f"resampling {motion.num_frames} frames at {motion.fps:.6g} fps to {fps:.6g} fps",
    )
    # Frames at k / fps until one reaches the last instant of the clip (sampled there: frame
    # indices past the end are clamped), so the clip's end is never dropped. A Bandai-Namco
    # take of 389 frames at 0.0333333 s spans 387.9996 frames of 1/30 s: 389 frames, not 388.
    # The tolerance keeps a last frame that lands on the end up to rounding from adding one.
    count = int(math.ceil(span - max(1e-6, 1e-12 * span))) + 1
    times = np.arange(count) / fps
    return interpolate_frames(motion, times / motion.frame_time, 1.0 / fps)


def resample_to_length(motion: Motion, n_frames: int) -> Motion:
    """The motion stretched or squeezed to ``n_frames`` frames over the same duration.

    The first and last frames are kept; the frame time becomes
    ``duration / (n_frames - 1)`` (unchanged for a single frame).
    """
    n_frames = int(n_frames)
    if n_frames < 1:
        raise StylecompError(f"cannot resample to {n_frames} frames")
    if motion.num_frames == 0:
        raise StylecompError("cannot resample a motion with no frames")
    if n_frames == 1 or motion.num_frames == 1:
        return interpolate_frames(motion, np.zeros(n_frames))
    frames = np.linspace(0.0, motion.num_frames - 1, n_frames)
    return interpolate_frames(motion, frames, motion.duration / (n_frames - 1))
