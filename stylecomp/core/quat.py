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


# ------------------------------------------------------------------ component-major
# Quaternions as (4, ...) and vectors as (3, ...) arrays, each component one contiguous row (of
# frames, or of a solve's rows): the formulas above, read without a stride. The same products
# on (..., 4) arrays read every component with a stride of four and took 1.5 to 1.8 times as
# long (qbetween and qmul on the IK's level of joints); a length over the last axis of
# (..., 3) arrays (np.linalg.norm, einsum) costs several times the three products and two
# sums written out. The IK's solve and the feet's pins work on such rows.


def rows_dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot products of component-major vectors (3, ...), shape (...)."""
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def rows_norm(u: np.ndarray) -> np.ndarray:
    """Lengths of component-major vectors (3, ...), shape (...)."""
    return np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])


def rows_unit(u: np.ndarray) -> np.ndarray:
    """Component-major vectors (3, ...) scaled to unit length; a zero vector stays zero."""
    return u / np.maximum(rows_norm(u), 1e-300)


def rows_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of component-major vectors (3, ...)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    out = np.empty(_out_shape(a.shape, b.shape))
    out[0] = a1 * b2 - a2 * b1
    out[1] = a2 * b0 - a0 * b2
    out[2] = a0 * b1 - a1 * b0
    return out


def rows_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products ``a * b`` (apply ``b`` first) of component-major quaternions (4, ...)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    out = np.empty(_out_shape(a.shape, b.shape))
    out[0] = aw * bx + ax * bw + ay * bz - az * by
    out[1] = aw * by - ax * bz + ay * bw + az * bx
    out[2] = aw * bz + ax * by - ay * bx + az * bw
    out[3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def rows_local(parent: np.ndarray, world: np.ndarray) -> np.ndarray:
    """The unit local rotations ``qnormalize(qmul(qconj(parent), world))`` that give a joint
    world rotations ``world`` under a parent's ``parent``, component-major (4, ...); a zero
    product becomes the identity."""
    ax, ay, az, aw = parent
    bx, by, bz, bw = world
    out = np.empty(_out_shape(parent.shape, world.shape))
    # qmul with the parent's vector part negated (qconj), term by term.
    out[0] = aw * bx + -ax * bw + -ay * bz - -az * by
    out[1] = aw * by - -ax * bz + -ay * bw + -az * bx
    out[2] = aw * bz + -ax * by - -ay * bx + -az * bw
    out[3] = aw * bw - -ax * bx - -ay * by - -az * bz
    norm = np.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3])
    zero = ~(norm > 0)
    if zero.any():
        norm[zero] = 1.0
        out[:, zero] = IDENTITY[:, None]
    out /= norm
    return out


def rows_turn(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (3, ...) turned by unit quaternions ``q`` (4, ...) (``qrot``)."""
    x, y, z, w = q
    vx, vy, vz = v
    # v + w t + u x t with t = 2 u x v (u the vector part).
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    out = np.empty((3,) + np.broadcast_shapes(q.shape[1:], v.shape[1:]))
    out[0] = vx + w * tx + y * tz - z * ty
    out[1] = vy + w * ty + z * tx - x * tz
    out[2] = vz + w * tz + x * ty - y * tx
    return out


def rows_unturn(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (3, ...) turned by the inverses of unit quaternions ``q`` (4, ...): a
    parent's frame seen from the world (``qrot(qconj(q), v)``, component-major)."""
    x, y, z, w = q
    vx, vy, vz = v
    # v + w t - u x t with t = -2 u x v (u the vector part; the inverse's is -u).
    tx = 2.0 * (z * vy - y * vz)
    ty = 2.0 * (x * vz - z * vx)
    tz = 2.0 * (y * vx - x * vy)
    out = np.empty(v.shape)
    out[0] = vx + w * tx - y * tz + z * ty
    out[1] = vy + w * ty - z * tx + x * tz
    out[2] = vz + w * tz - x * ty + y * tx
    return out


def rows_turned(a: np.ndarray, b: np.ndarray, start: np.ndarray) -> np.ndarray:
    """``start`` (4, ...) turned by the minimal rotation taking direction ``a`` onto ``b``
    (3, ...): ``qmul(qbetween(a, b), start)``, component-major; the rare opposite or zero
    directions go to :func:`qbetween` itself."""
    ax, ay, az = a
    bx, by, bz = b
    q = np.empty((4,) + a.shape[1:])
    q[0] = ay * bz - az * by
    q[1] = az * bx - ax * bz
    q[2] = ax * by - ay * bx
    lengths = np.sqrt((ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz))
    q[3] = lengths + ax * bx + ay * by + az * bz
    norm = np.sqrt(np.einsum("c...,c...->...", q, q))
    odd = norm <= 1e-12 * lengths  # opposite directions, or a zero one (qbetween's cases)
    if odd.any():
        q[:, odd] = qbetween(a[:, odd].T, b[:, odd].T).T
        norm[odd] = 1.0
    q /= norm
    return rows_mul(q, start)


def rows_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (4, ...) by ``angle`` (radians, (...)) about unit ``axis`` (3, ...)."""
    half = np.asarray(angle, dtype=np.float64) / 2
    out = np.empty((4,) + np.broadcast_shapes(axis.shape[1:], half.shape))
    out[:3] = axis * np.sin(half)
    out[3] = np.cos(half)
    return out
