"""Small batched quaternion functions for the kinematics inner loops.

Glossary
--------
quaternion
    ``(..., 4)`` float64 in scipy's scalar-last order ``(x, y, z, w)``, unit length.
product
    ``qmul(a, b)`` is the rotation "first ``b``, then ``a``" (scipy's ``Ra * Rb``), so a
    child's world rotation is ``qmul(world_parent, local_child)``.
shapes
    every function broadcasts over leading axes: ``(F, 4)`` with ``(F, 3)``, ``(F, J, 4)``
    with ``(4,)`` and so on.

Why not scipy's ``Rotation`` here: these run once per joint inside forward kinematics and
positions-to-rotations, which the editor calls on every slider release. ``Rotation``
validates and copies on every construction, several times the cost of the plain numpy
expressions below for the few hundred quaternions of one joint (docs/performance.md,
"Measured when the design was chosen"); scipy stays the boundary for Euler angles,
matrices and slerp.
"""

from __future__ import annotations

import numpy as np

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def _out_shape(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, ...]:
    # np.broadcast_shapes costs a microsecond or two, as much as the arithmetic on a short
    # batch; the shapes are usually equal.
    return a if a == b else np.broadcast_shapes(a, b)


def qnormalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions; a zero quaternion becomes the identity."""
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(n > 0, q / np.where(n > 0, n, 1.0), IDENTITY)


def qconj(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions, shape of ``q``."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first), broadcast over leading axes."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(_out_shape(a.shape, b.shape))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def unit(v: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) scaled to unit length over the last axis; a zero vector stays zero."""
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis, (..., 3); written out because ``np.cross`` is
    several times slower on short batches."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(_out_shape(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    # v' = v + w t + u x t with t = 2 u x v (u the vector part).
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    out = np.empty(_out_shape(q.shape[:-1] + (3,), v.shape))
    out[..., 0] = vx + w * tx + y * tz - z * ty
    out[..., 1] = vy + w * ty + z * tx - x * tz
    out[..., 2] = vz + w * tz + x * ty - y * tx
    return out


def qbetween(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minimal rotation taking direction ``a`` onto direction ``b``, shape (..., 4).

    ``a`` and ``b`` need not be unit length. Opposite directions turn by half a turn about
    an axis perpendicular to ``a``; a zero vector gives the identity.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    # The half-way construction: q = (a x b, |a||b| + a.b), normalised.
    q = np.empty(_out_shape(a.shape, b.shape)[:-1] + (4,))
    q[..., :3] = cross(a, b)
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    lengths = np.sqrt((ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz))
    q[..., 3] = lengths + ax * bx + ay * by + az * bz
    n = np.sqrt(np.einsum("...i,...i->...", q, q))
    # Near-opposite vectors make it vanish: turn about any axis perpendicular to a (cross
    # with the coordinate axis least aligned with a).
    opposite = (n <= 1e-12 * lengths) & (lengths > 0)
    if np.any(opposite):
        ao = np.broadcast_to(a, q.shape[:-1] + (3,))[opposite]
        axis = cross(ao, np.eye(3)[np.argmin(np.abs(ao), axis=-1)])
        q[opposite, :3] = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        q[opposite, 3] = 0.0
        n = np.sqrt(np.sum(q * q, axis=-1))
    zero = n == 0
    q /= np.where(zero, 1.0, n)[..., None]
    if np.any(zero):
        q[zero] = IDENTITY
    return q


def qfrom_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations by ``angle`` (radians, shape (...)) about the unit ``axis`` (3,) or (..., 3)."""
    angle = np.asarray(angle, dtype=np.float64)[..., None]
    axis = np.asarray(axis, dtype=np.float64)
    return np.concatenate(
        [np.broadcast_to(axis, angle.shape[:-1] + (3,)) * np.sin(angle / 2), np.cos(angle / 2)], axis=-1
    )
