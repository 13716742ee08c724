"""Forward kinematics, vectorised over frames.

One pass over the joints in index order (``parents[i] < i``) composes every frame at once:
``world_rot[i] = world_rot[parent] * local_rot[i]`` and
``world_pos[i] = world_pos[parent] + world_rot[parent].apply(local_t[i])``.
The products use the plain numpy quaternion functions of :mod:`stylecomp.core.quat`
(scalar-last ``(x, y, z, w)``, as scipy), because the renderer and the editor call this on
every frame change.
"""

from __future__ import annotations

import numpy as np

from .motion import Motion
from .quat import qmul, qnormalize, qrot


def forward_kinematics(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint on every frame.

    Parameters
    ----------
    motion : Motion
        Local rotations (F, J, 4) and translations (F, J, 3); rotations need not be
        exactly unit length (they are normalised, as scipy's ``Rotation`` would).

    Returns
    -------
    positions : ndarray of shape (F, J, 3)
        World joint positions (file units).
    rotations : ndarray of shape (F, J, 4)
        World joint rotations as quaternions ``(x, y, z, w)``.
    """
    sk = motion.skeleton
    # Joint-major copies: each joint's (F, 4) block is contiguous, which makes the per-joint
    # products below about twice as fast as on strided (F, J, 4) slices.
    local = np.ascontiguousarray(qnormalize(motion.rotations).transpose(1, 0, 2))
    trans = np.ascontiguousarray(motion.translations.transpose(1, 0, 2))
    positions = np.empty(trans.shape)
    rotations = np.empty(local.shape)
    for i, p in enumerate(sk.parents):
        if p < 0:
            rotations[i] = local[i]
            positions[i] = trans[i]
        else:
            rotations[i] = qmul(rotations[p], local[i])
            positions[i] = positions[p] + qrot(rotations[p], trans[i])
    frame_major = (1, 0, 2)
    return (np.ascontiguousarray(positions.transpose(frame_major)),
            np.ascontiguousarray(rotations.transpose(frame_major)))


def end_site_positions(motion: Motion, positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """World positions of the End Sites, shape (F, E, 3), from FK results.

    Parameters
    ----------
    motion : Motion
        Supplies the skeleton's End Sites (parents and offsets).
    positions, rotations : ndarray of shape (F, J, 3) and (F, J, 4)
        The output of :func:`forward_kinematics` for ``motion``.
    """
    sk = motion.skeleton
    p = sk.end_parents
    return positions[:, p] + qrot(rotations[:, p], sk.end_offsets)


def world_positions(motion: Motion, end_sites: bool = False) -> np.ndarray:
    """World positions, shape (F, J, 3), or (F, J + E, 3) with the End Sites appended."""
    pos, rot = forward_kinematics(motion)
    if not end_sites or len(motion.skeleton.end_parents) == 0:
        return pos
    return np.concatenate([pos, end_site_positions(motion, pos, rot)], axis=1)


def rest_positions(skeleton) -> np.ndarray:
    """World positions of the joints in the rest pose (all rotations identity), shape (J, 3).

    The rest pose is the skeleton's OFFSET layout. It is not always a meaningful pose: the
    Bandai-Namco clips' joints each have their own frame, so their rest pose lies on its side
    with the legs folded, and only an animated frame shows the body upright.
    """
    pos = np.zeros((skeleton.num_joints, 3))
    for i, p in enumerate(skeleton.parents):
        pos[i] = skeleton.offsets[i] + (pos[p] if p >= 0 else 0.0)
    return pos


def point_parents(skeleton) -> np.ndarray:
    """Parent index of every point in ``world_positions(..., end_sites=True)``, shape (J + E,)."""
    return np.concatenate([skeleton.parents, skeleton.end_parents])
