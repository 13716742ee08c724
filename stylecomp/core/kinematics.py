"""Forward kinematics, vectorised over frames.

One pass over the joints in index order (``parents[i] < i``) composes every frame at once:
``world_rot[i] = world_rot[parent] * local_rot[i]`` and
``world_pos[i] = world_pos[parent] + world_rot[parent].apply(local_t[i])``.
Quaternions are scalar-last ``(x, y, z, w)``, as scipy's. The products are written out on
component-major blocks of a few thousand frames (each component of each joint one contiguous
row, the block small enough to stay in cache) rather than through scipy's ``Rotation``,
because the renderer and the editor call this on every frame change and a long take's
transfer calls it on 72,000-frame clips: that layout is three to four times as fast as the
same products on ``(F, 4)`` slices (0.2 s against 0.65 s for 72,000 frames of 31 joints),
and scipy's ``Rotation`` composition is slower still.
"""

from __future__ import annotations

import numpy as np

from .motion import Motion
from .quat import qrot

# Frames per block: 4096 frames of a 31-joint skeleton are 4 MB of rotations and positions,
# which stays in a core's cache; on 72,000 frames, blocks of 1,000 to 8,000 time within 15 %.
_BLOCK = 4096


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
    f, j = motion.rotations.shape[:2]
    positions, rotations = np.empty((f, j, 3)), np.empty((f, j, 4))
    _fk_blocks(motion, np.arange(j), positions, rotations)
    return positions, rotations


def joint_positions(motion: Motion, joints) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of some joints, computing only their chains to the root.

    Parameters
    ----------
    motion : Motion
    joints : sequence of int
        Joint indices.

    Returns
    -------
    positions : ndarray of shape (F, len(joints), 3)
    rotations : ndarray of shape (F, len(joints), 4)
        As :func:`forward_kinematics` gives them for these joints.
    """
    parents = motion.skeleton.parents
    joints = np.asarray(joints, dtype=np.intp).reshape(-1)
    needed = np.zeros(len(parents), dtype=bool)
    for joint in joints:
        while joint >= 0 and not needed[joint]:
            needed[joint] = True
            joint = parents[joint]
    chain = np.flatnonzero(needed)
    f = motion.num_frames
    positions, rotations = np.empty((f, len(chain), 3)), np.empty((f, len(chain), 4))
    _fk_blocks(motion, chain, positions, rotations)
    where = np.searchsorted(chain, joints)
    return positions[:, where], rotations[:, where]


def _fk_blocks(motion: Motion, chain: np.ndarray, positions: np.ndarray, rotations: np.ndarray) -> None:
    """Forward kinematics of the joints ``chain`` (ascending, closed under parents), block by
    block of frames, into ``positions`` (F, len(chain), 3) and ``rotations`` (F, len(chain), 4)."""
    full = len(chain) == motion.skeleton.num_joints
    slot = np.full(motion.skeleton.num_joints, -1)
    slot[chain] = np.arange(len(chain))
    parents = [int(slot[p]) if p >= 0 else -1 for p in motion.skeleton.parents[chain]]
    for start in range(0, motion.num_frames, _BLOCK):
        frames = slice(start, start + _BLOCK)
        local_rot, local_trans = motion.rotations[frames], motion.translations[frames]
        if not full:
            local_rot, local_trans = local_rot[:, chain], local_trans[:, chain]
        pos, rot = _fk_block(parents, _unit_rows(local_rot), local_trans.transpose(2, 1, 0))
        positions[frames] = pos.transpose(2, 1, 0)
        rotations[frames] = rot.transpose(2, 1, 0)


def _unit_rows(q: np.ndarray) -> np.ndarray:
    """Quaternions (B, J, 4) as unit component rows (4, J, B); a zero or non-finite one becomes
    the identity, as :func:`stylecomp.core.quat.qnormalize` makes it."""
    rows = np.ascontiguousarray(q.transpose(2, 1, 0))
    norm = np.sqrt(rows[0] * rows[0] + rows[1] * rows[1] + rows[2] * rows[2] + rows[3] * rows[3])
    zero = ~(norm > 0)
    if zero.any():
        norm[zero] = 1.0
        rows[:, zero] = np.array([0.0, 0.0, 0.0, 1.0])[:, None]
    rows /= norm
    return rows


def _fk_block(parents: list[int], q: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions (3, J, B) and rotations (4, J, B) from unit local rotations ``q``
    (4, J, B) and local translations ``t`` (3, J, B), component rows, parents before children."""
    rot, pos = np.empty(q.shape), np.empty(t.shape)
    for i, p in enumerate(parents):
        if p < 0:
            rot[:, i], pos[:, i] = q[:, i], t[:, i]
            continue
        ax, ay, az, aw = rot[0, p], rot[1, p], rot[2, p], rot[3, p]
        bx, by, bz, bw = q[0, i], q[1, i], q[2, i], q[3, i]
        rot[0, i] = aw * bx + ax * bw + ay * bz - az * by
        rot[1, i] = aw * by - ax * bz + ay * bw + az * bx
        rot[2, i] = aw * bz + ax * by - ay * bx + az * bw
        rot[3, i] = aw * bw - ax * bx - ay * by - az * bz
        # v + w c + u x c with c = 2 u x v: the parent's rotation applied to the offset.
        vx, vy, vz = t[0, i], t[1, i], t[2, i]
        cx, cy, cz = 2.0 * (ay * vz - az * vy), 2.0 * (az * vx - ax * vz), 2.0 * (ax * vy - ay * vx)
        pos[0, i] = pos[0, p] + vx + aw * cx + (ay * cz - az * cy)
        pos[1, i] = pos[1, p] + vy + aw * cy + (az * cx - ax * cz)
        pos[2, i] = pos[2, p] + vz + aw * cz + (ax * cy - ay * cx)
    return pos, rot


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
