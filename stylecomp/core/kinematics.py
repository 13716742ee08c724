"""Forward kinematics, vectorised over frames.

One pass over the joints in index order (``parents[i] < i``) composes every frame at once:
``world_rot[i] = world_rot[parent] * local_rot[i]`` and
``world_pos[i] = world_pos[parent] + world_rot[parent].apply(local_t[i])``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .motion import Motion


def forward_kinematics(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint on every frame.

    Returns
    -------
    positions : ndarray of shape (F, J, 3)
        World joint positions (file units).
    rotations : ndarray of shape (F, J, 4)
        World joint rotations as quaternions ``(x, y, z, w)``.
    """
    sk = motion.skeleton
    f, j = motion.num_frames, sk.num_joints
    positions = np.zeros((f, j, 3))
    world = [None] * j
    for i, p in enumerate(sk.parents):
        local = Rotation.from_quat(motion.rotations[:, i]) if f else None
        if p < 0:
            world[i] = local
            positions[:, i] = motion.translations[:, i]
        else:
            world[i] = world[p] * local
            positions[:, i] = positions[:, p] + world[p].apply(motion.translations[:, i])
    rotations = np.stack([w.as_quat() for w in world], axis=1) if f else np.zeros((0, j, 4))
    return positions, rotations


def end_site_positions(motion: Motion, positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """World positions of the End Sites, shape (F, E, 3), from FK results."""
    sk = motion.skeleton
    out = np.zeros((motion.num_frames, len(sk.end_parents), 3))
    for e, (p, off) in enumerate(zip(sk.end_parents, sk.end_offsets)):
        out[:, e] = positions[:, p] + Rotation.from_quat(rotations[:, p]).apply(off)
    return out


def world_positions(motion: Motion, end_sites: bool = False) -> np.ndarray:
    """World positions, shape (F, J, 3), or (F, J + E, 3) with the End Sites appended."""
    pos, rot = forward_kinematics(motion)
    if not end_sites or len(motion.skeleton.end_parents) == 0:
        return pos
    return np.concatenate([pos, end_site_positions(motion, pos, rot)], axis=1)


def point_parents(skeleton) -> np.ndarray:
    """Parent index of every point in ``world_positions(..., end_sites=True)``, shape (J + E,)."""
    return np.concatenate([skeleton.parents, skeleton.end_parents])
