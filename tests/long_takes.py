"""Long takes for the long-clip tests and benchmarks: one short clip repeated and perturbed.

A real clip is taken apart into its pose in place and its root motion
(:func:`stylecomp.core.trajectory.remove_root_motion`), repeated until the take is long
enough, and put back together on one continuous ground path. Every repeat differs from the
others, so a time warp between two takes has real work to do and an ICA sees no exact copies:

* its **tempo** is stretched by a random factor (played up to 15 % slower or faster);
* its **amplitude**: every joint from the translation joint down turns a random 0.85 to 1.15
  times as far from the clip's mean pose;
* its **heading** drifts: the repeat starts turned a few degrees from where the last one
  ended, and its path carries on from the last one's end.

The pose is interpolated as each joint's rotation vector away from its mean rotation
(linear between neighbouring frames), which for a clip's own frames is as good as slerp and
keeps building two 72,000-frame takes to a few seconds.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from stylecomp.core.motion import Motion, unroll_quaternions
from stylecomp.core.quat import qfrom_axis_angle, qmul, qrot
from stylecomp.core.resample import resample
from stylecomp.core.trajectory import RootMotion, remove_root_motion, restore_root_motion, up_vector

TEMPO = 0.15  # a repeat plays 1 +- this many times as fast
AMPLITUDE = 0.15  # and turns its joints 1 +- this many times as far from the mean pose
DRIFT_DEG = 8.0  # and starts up to this many degrees off the last repeat's heading


def long_take(clip: Motion, frames: int, fps: float | None = None, seed: int = 0, up: str = "y") -> Motion:
    """``clip`` repeated, each repeat perturbed, to exactly ``frames`` frames.

    Parameters
    ----------
    clip : Motion
        The clip to repeat (at least two frames).
    frames : int
        Length of the take.
    fps : float, optional
        Frame rate of the take; the clip is resampled to it first. The clip's own when None.
    seed : int
        Seed of the perturbations; two seeds give two different takes of the same clip.
    up : {"x", "y", "z"}

    Returns
    -------
    Motion
        ``frames`` frames on ``clip``'s skeleton at ``fps``.
    """
    if fps is not None and abs(fps - clip.fps) > 1e-9:
        clip = resample(clip, fps)
    rng = np.random.default_rng(seed)
    in_place, root = remove_root_motion(clip, up=up)
    pieces = _repeat_indices(clip.num_frames, frames, rng)
    index = np.concatenate(pieces)
    amplitude = np.concatenate([np.full(len(p), 1.0 + AMPLITUDE * rng.uniform(-1, 1)) for p in pieces])
    take = _pose_at(in_place, root.joint, index, amplitude)
    path, heading = _chain_root(root, pieces, rng, up)
    nearest = np.rint(index).astype(int)
    track = RootMotion(
        path, heading, root.joint, up, root.ancestor_rotations[nearest], root.ancestor_translations[nearest]
    )
    return restore_root_motion(take, track)


def _repeat_indices(n: int, frames: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Fractional source frames of each repeat, each at its own tempo, ``frames`` in all."""
    pieces, total = [], 0
    while total < frames:
        step = 1.0 + TEMPO * rng.uniform(-1, 1)
        piece = np.arange(0.0, n - 1 + 1e-9, step)[: frames - total]
        pieces.append(piece)
        total += len(piece)
    return pieces


def _pose_at(in_place: Motion, joint: int, index: np.ndarray, amplitude: np.ndarray) -> Motion:
    """The in-place clip at fractional frames ``index`` (K,), every joint from ``joint`` down
    turned ``amplitude`` (K,) times as far from its mean rotation."""
    body = np.arange(joint, in_place.skeleton.num_joints)
    rot = in_place.rotations[:, body]
    mean = Rotation.from_quat(rot.mean(axis=0)).as_quat()  # chordal mean, (n, 4)
    away = (
        (
            Rotation.from_quat(np.broadcast_to(mean, rot.shape).reshape(-1, 4)).inv()
            * Rotation.from_quat(rot.reshape(-1, 4))
        )
        .as_rotvec()
        .reshape(rot.shape[:2] + (3,))
    )
    i0 = np.minimum(np.floor(index).astype(int), len(rot) - 2)
    alpha = (index - i0)[:, None, None]
    step = (away[i0] + alpha * (away[i0 + 1] - away[i0])) * amplitude[:, None, None]
    turned = Rotation.from_rotvec(step.reshape(-1, 3)).as_quat().reshape(step.shape[:2] + (4,))
    rotations = np.broadcast_to(in_place.rotations[:1], (len(index),) + in_place.rotations.shape[1:]).copy()
    rotations[:, body] = qmul(np.broadcast_to(mean, turned.shape), turned)
    t = in_place.translations
    translations = t[i0] + alpha * (t[i0 + 1] - t[i0])
    return Motion(in_place.skeleton, in_place.frame_time, unroll_quaternions(rotations), translations)


def _chain_root(
    root: RootMotion, pieces: list[np.ndarray], rng: np.random.Generator, up: str
) -> tuple[np.ndarray, np.ndarray]:
    """Ground path (F, 3) and heading (F,) of the repeats laid end to end with drift."""
    frames = np.arange(root.num_frames)
    axis = up_vector(up)
    at, yaw = root.path[0].copy(), float(root.heading[0])
    paths, headings = [], []
    for piece in pieces:
        local = np.stack([np.interp(piece, frames, root.path[:, c]) for c in range(3)], axis=1)
        turn = np.interp(piece, frames, root.heading)
        local -= local[0]
        turn = turn - turn[0]
        path = at + qrot(qfrom_axis_angle(axis, np.full(len(piece), yaw - root.heading[0])), local)
        paths.append(path)
        headings.append(yaw + turn)
        step = path[-1] - path[-2] if len(path) > 1 else np.zeros(3)
        at = path[-1] + step
        yaw = float(yaw + turn[-1] + np.deg2rad(DRIFT_DEG) * rng.uniform(-1, 1))
    return np.concatenate(paths), np.concatenate(headings)
