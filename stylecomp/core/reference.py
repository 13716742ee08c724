"""A reference pose before the motion: leading frames that are not motion.

Some exports start with a pose that is not part of the take: CMU's clips as converted for
MotionBuilder begin with a T-pose written as integers, Kinect/OpenNI recordings with a frame
of zeros (``docs/hostile-inputs.md``). A style transfer that takes that frame for motion fits
a component to it, aligns steps against it and low-passes across its jump. The frames are
found here; the transfer leaves them out of everything it fits and measures, and writes them
back unchanged at the front of the result, so the file keeps its frame count and its
reference pose.

A leading frame counts as a reference pose when the pose jumps from it to the next frame by
far more than the motion ever moves between two frames: on average over the joints at least
:data:`MIN_JUMP_DEGREES`, and at least :data:`JUMP_RATIO` times the largest frame-to-frame
change of the rest of the clip. A run of identical leading frames before such a jump counts
as one reference pose. ``tests/core/test_reference_frames.py`` checks on every shared and
bundled clip that none is found in the clip as it is, and that a T-pose, a held T-pose and a
frame of zeros put before it are.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .motion import Motion

# A reference frame's pose differs from the next frame's by at least this mean joint angle...
MIN_JUMP_DEGREES = 5.0
# ... and by this many times the largest change between two frames of the rest of the clip.
JUMP_RATIO = 2.0
# Fewer frames of motion than this after the leading ones: too little to tell.
MIN_MOTION_FRAMES = 8
# Leading frames this alike (mean joint angle, degrees) are one held reference pose.
_SAME_DEGREES = 1e-6


def _steps(rotations: np.ndarray) -> np.ndarray:
    """Mean over joints of the angle (degrees) each frame turns to the next, (F - 1,)."""
    dot = np.abs(np.einsum("fjc,fjc->fj", rotations[1:], rotations[:-1]))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0))).mean(axis=1)


def reference_frames(motion: Motion) -> int:
    """How many leading frames of ``motion`` are a reference pose (module docstring); 0 when
    the clip starts with its motion."""
    if motion.num_frames < MIN_MOTION_FRAMES + 1 or motion.skeleton.num_joints == 0:
        return 0
    steps = _steps(motion.rotations)
    held = 0
    while held < len(steps) and steps[held] <= _SAME_DEGREES:
        held += 1
    lead = held + 1  # the frames up to and including the last of the held pose
    if motion.num_frames - lead < MIN_MOTION_FRAMES:
        return 0
    jump, rest = steps[held], steps[lead:]
    if jump < MIN_JUMP_DEGREES or jump < JUMP_RATIO * float(rest.max(initial=0.0)):
        return 0
    return lead


def describe(n: int, name: str, written_back: bool = False) -> str:
    """The note a transfer gives for ``n`` reference frames of the clip ``name``."""
    which = "frame 1 is" if n == 1 else f"frames 1-{n} are"
    return f"{name}: {which} a reference pose, not motion: left out of the decomposition and the transfer" + (
        ", and written back as it is" if written_back else ""
    )


def prepend(lead: Motion, motion: Motion) -> Motion:
    """``lead``'s frames (a reference pose) before ``motion``'s, on ``motion``'s skeleton."""
    return Motion(
        motion.skeleton,
        motion.frame_time,
        np.concatenate([lead.rotations, motion.rotations]),
        np.concatenate([lead.translations, motion.translations]),
    )


def with_reference(result, base: Motion, n: int, name: str = "the base"):
    """``result`` (a :class:`~stylecomp.core.pipeline.TransferResult` of ``base[n:]``) with
    ``base``'s ``n`` reference frames put back at the front, unchanged; its report's frame
    counts are the whole clip's, and its measures those of the motion (the reference frames
    are the base's own, and their jump would swamp the jerk)."""
    if n == 0:
        return result
    whole = prepend(base[:n], result.motion)
    report = dict(result.report)
    frames = dict(report.get("frames") or {})
    frames.update(
        base=base.num_frames,
        result=whole.num_frames,
        kept=whole.num_frames == base.num_frames,
        reference=n,
    )
    report["frames"] = frames
    report["notes"] = list(report.get("notes", [])) + [describe(n, name, written_back=True)]
    return replace(result, motion=whole, report=report)
