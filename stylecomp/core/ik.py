"""Positions to rotations: the joint rotations that put a skeleton's joints on given points.

Editing in the ``points`` representation (and the low-pass filter of post-processing) gives
world positions, but BVH stores rotations, and the bones must keep their lengths. This
module solves each joint's local rotation so that forward kinematics reproduces the target
positions as closely as the skeleton's fixed offsets allow.

The solve is one pass down the hierarchy, parents first, each depth's joints at once and
vectorised over frames (:class:`_Level`):

* the translation joint (and the static nodes above it) takes the target position; every
  other joint keeps the reference's local translation, so bone lengths are exact by
  construction;
* each joint starts from the rotation the reference's local rotation gives under the newly
  solved parent, and turns by the smallest rotation that brings its bones onto the targets:
  the swing that maps its one bone onto the target direction, or, where the skeleton
  branches (hips, chest), the best-fit rotation over all its bones (Kabsch). A swing never
  turns a bone about itself, so the reference's twist is kept;
* zero-length bones (CMU's ``LHipJoint``, ``lowerback``) have no direction: their parent looks
  through them to the first bones with length, through the reference's rotations of the
  zero-length joints, and the zero-length joint itself then takes up what is left;
* leaf joints aim at their End Sites when End Site targets are given; otherwise (and for
  End Sites at zero offset, as in the Bandai-Namco clips) they keep the reference's local
  rotation.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import StylecompError
from .motion import Motion
from .quat import (
    IDENTITY,
    cross,
    qbetween,
    qconj,
    qfrom_axis_angle,
    qmul,
    qrot,
    rows_cross,
    rows_dot,
    rows_norm,
    rows_unit,
)
from .quat import rows_mul as _mul
from .quat import rows_turn as _turn
from .quat import rows_turned as _turned
from .quat import rows_unturn as _unturn
from .skeleton import Skeleton
from .trajectory import find_translation_joint

# A bone is zero-length when its offset is below this fraction of the skeleton's size.
_ZERO_LENGTH = 1e-9
# Branching joints whose bones are (nearly) collinear cannot fix the twist about that line;
# below this ratio of singular values they swing instead of fitting a rotation.
_COLLINEAR = 1e-9

# Frames solved at a time: a 4096-frame block of a 31-joint skeleton's arrays is a few MB.
_BLOCK = 4096

# One direction a joint aims: the chain of zero-length joints looked through, then the
# point ("joint" or "end") and its index.
_Item = tuple[tuple[int, ...], str, int]


def _points_below(
    sk: Skeleton,
    joint: int,
    zero: np.ndarray,
    pinned: np.ndarray,
    ends: bool,
    chain: tuple[int, ...] = (),
    free_ends: np.ndarray | None = None,
) -> list[_Item]:
    """The points whose positions fix ``joint``'s rotation, looking through zero-length bones.

    ``pinned`` joints (and End Sites marked in ``free_ends``) are left out: a pinned joint
    reaches its target whatever this joint does, a free one has no target.
    """
    items: list[_Item] = []
    for child in sk.children(joint):
        if pinned[child]:
            continue  # it reaches its target whatever this joint does
        if zero[child]:
            items += _points_below(sk, int(child), zero, pinned, ends, chain + (int(child),), free_ends)
        else:
            items.append((chain, "joint", int(child)))
    if ends:
        size = _ZERO_LENGTH * _scale(sk)
        for e in np.flatnonzero(sk.end_parents == joint):
            if np.linalg.norm(sk.end_offsets[e]) > size and not (free_ends is not None and free_ends[e]):
                items.append((chain, "end", int(e)))
    return items


def _plan(
    sk: Skeleton, zero: np.ndarray, pinned: np.ndarray, ends: bool, free_ends: np.ndarray | None = None
) -> tuple[list[_Item], ...]:
    """What every joint aims at (:func:`_points_below` of each), remembered: it depends only on
    the skeleton's structure and the bone and pin masks, and the editor's slider asks again with
    the same ones on every move (about a millisecond of a 300-frame solve)."""
    key = (sk.parents.tobytes(), sk.offsets.tobytes(), sk.end_parents.tobytes(), sk.end_offsets.tobytes())
    free = b"" if free_ends is None else np.asarray(free_ends, dtype=bool).tobytes()
    return _cached_plan(sk, key, zero.tobytes(), pinned.tobytes(), ends, free)


@lru_cache(maxsize=32)
def _cached_plan(
    sk: Skeleton, key: tuple, zero: bytes, pinned: bytes, ends: bool, free: bytes = b""
) -> tuple[list[_Item], ...]:
    # ``sk`` is hashed by identity; ``key`` holds what the plan reads from it, so a skeleton
    # changed in place gets a new plan.
    z, p = np.frombuffer(zero, dtype=bool), np.frombuffer(pinned, dtype=bool)
    f = np.frombuffer(free, dtype=bool) if free else None
    return tuple(_points_below(sk, j, z, p, ends, free_ends=f) for j in range(sk.num_joints))


Aim = Literal["bones", "points"]


@dataclass(frozen=True)
class JointGuide:
    """Rotations the solve trusts where positions say little (see :mod:`stylecomp.core.joints`).

    Attributes
    ----------
    prior : ndarray of shape (J, F, 4)
        Local rotations to fall back on, joint-major (``prior[j]`` is joint ``j``'s over the
        frames; rows of joints with ``trust_length`` 0 are not read). The positions weigh
        ``w = L^2 / (L^2 + trust_length^2)``, ``L`` the longest bone the joint aims: a joint
        with one bone takes ``prior`` swung a fraction ``w`` of the way towards its target
        direction (keeping the prior's twist), a branching joint the weighted mean of
        ``prior`` and its aimed rotation, or below ``w = 0.5`` the swing towards its longest
        bone's target. A 3 cm finger aimed by points that a few components
        moved by a few centimetres is noise; its rotation from the same components is not.
    trust_length : float or ndarray of shape (J,)
        The bone length (file units) at which positions and ``prior`` count equally, per
        joint or for all; 0 trusts the positions alone (and leaves a joint with nothing to aim
        the reference's rotation), infinity the prior alone. A joint with nothing to aim takes
        the prior where its ``trust_length`` is above 0.
    """

    prior: np.ndarray
    trust_length: float | np.ndarray = 0.0


class _Shaping:
    """A :class:`JointGuide` prepared for one solve.

    Attributes
    ----------
    weight : ndarray of shape (J,)
        How much each joint trusts the positions (1 where there is no guide).
    prior : ndarray of shape (J, F, 4)
        The guide's rotations, joint-major.
    unaimed : ndarray of bool, shape (J,)
        Joints with nothing to aim that take the prior.
    longest : ndarray of int, shape (J,)
        For each joint that aims, which of its plan's items is its longest bone.
    """

    def __init__(
        self, weight: np.ndarray, prior: np.ndarray, unaimed: np.ndarray, longest: np.ndarray
    ) -> None:
        self.weight, self.prior, self.unaimed, self.longest = weight, prior, unaimed, longest

    def block(self, f: slice) -> _Shaping:
        return _Shaping(self.weight, self.prior[:, f], self.unaimed, self.longest)

    def shape(self, j: int, q: np.ndarray) -> np.ndarray:
        """Joint ``j``'s aimed local rotation (B, 4) blended with the prior."""
        w = self.weight[j]
        return q if w >= _FULL_TRUST else _blend(self.prior[j], q, w)


# A joint trusted at least this much takes its aimed rotation as it is (no blend to compute).
_FULL_TRUST = 0.999
# A branching joint trusted less than this (a hand aiming 2-4 cm fingers) swings its prior
# towards its longest bone only: the prior then decides its twist anyway, and the best-fit
# rotation over all its bones (an SVD per frame) would be computed to be mostly discarded.
_SWING_ONLY = 0.5


@dataclass(frozen=True)
class _Points:
    """A plan's aimed points as arrays, for the weights of every call (:func:`_plan_points`).

    Attributes
    ----------
    single : ndarray of int
        Joints that aim one point, and ``single_point`` that point (a joint, or ``J + e``
        for End Site ``e``).
    multi : tuple of (int, ndarray)
        The joints that aim several points, with those points.
    count : ndarray of int, shape (J,)
        How many points each joint aims.
    """

    single: np.ndarray
    single_point: np.ndarray
    multi: tuple[tuple[int, np.ndarray], ...]
    count: np.ndarray


def _point_of(item: _Item, n: int) -> int:
    _, kind, idx = item
    return idx if kind == "joint" else n + idx


def _plan_points(plan: tuple[list[_Item], ...]) -> _Points:
    n = len(plan)
    single = [j for j in range(n) if len(plan[j]) == 1]
    return _Points(
        single=np.array(single, dtype=np.intp),
        single_point=np.array([_point_of(plan[j][0], n) for j in single], dtype=np.intp),
        multi=tuple(
            (j, np.array([_point_of(it, n) for it in plan[j]], dtype=np.intp))
            for j in range(n)
            if len(plan[j]) > 1
        ),
        count=np.array([len(items) for items in plan], dtype=np.intp),
    )


def _shaping(sk: Skeleton, plan, guide: JointGuide, trans: np.ndarray, frames: int) -> _Shaping:
    """Trust weights from the lengths of the bones each joint aims, and the prior joint-major."""
    n = sk.num_joints
    trust = np.broadcast_to(np.asarray(guide.trust_length, dtype=np.float64), (n,))
    points = _memo(plan, "points", (), lambda: _plan_points(plan))
    # Rotations keep lengths, so a bone seen through zero-length joints is as long as its offset.
    lengths = np.concatenate(
        [
            np.sqrt(np.einsum("jfc,jfc->j", trans, trans) / max(frames, 1)),
            np.linalg.norm(sk.end_offsets, axis=-1),
        ]
    )
    longest = np.zeros(n, dtype=np.intp)
    length = np.zeros(n)
    length[points.single] = lengths[points.single_point]
    for j, aimed in points.multi:  # the few branching joints
        longest[j] = int(np.argmax(lengths[aimed]))
        length[j] = lengths[aimed[longest[j]]]
    weight = np.ones(n)
    shaped = (points.count > 0) & (trust > 0)
    length, trust_ = length[shaped], trust[shaped]
    weight[shaped] = np.where(np.isinf(trust_), 0.0, length**2 / (length**2 + trust_**2))
    # Nothing to aim (a hand whose End Site is at the wrist): the prior.
    unaimed = (points.count == 0) & (trust > 0)
    prior = np.asarray(guide.prior, dtype=np.float64)
    if prior.shape != (n, frames, 4):
        raise StylecompError(f"the guide's rotations have shape {prior.shape}, expected ({n}, {frames}, 4)")
    return _Shaping(weight, prior, unaimed, longest)


# Things derived from a plan and a few small masks, asked for again with the same ones on every
# slider move: remembered here, each entry with its plan (so the plan's id is not reused while
# the entry lives; plans come from _cached_plan, one object per skeleton and masks).
_MEMO: dict[tuple, tuple] = {}
_MEMO_SIZE = 64
# The editor solves on two threads at once (the slider's preview on the GUI thread, a report or
# an export in a worker): the memo's look-up, insertion and eviction hold this lock, so an
# eviction never pops a key another thread popped first (KeyError) or iterates the dict while
# it changes size (RuntimeError). ``make`` runs outside it: two threads may both make a value
# (they are equal, the later one stays), and a make that asks the memo again cannot deadlock.
# Uncontended, the lock costs well under a microsecond a call, a few calls a solve.
_MEMO_LOCK = threading.Lock()


def _memo(plan: tuple, what: str, key: tuple, make):
    k = (id(plan), what) + key
    with _MEMO_LOCK:
        hit = _MEMO.get(k)
    if hit is not None and hit[0] is plan:
        return hit[1]
    value = make()
    with _MEMO_LOCK:
        _MEMO[k] = (plan, value)
        while len(_MEMO) > _MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
    return value


def _blend(p: np.ndarray, q: np.ndarray, w: float) -> np.ndarray:
    """The weighted mean of rotations ``p`` (weight ``1 - w``) and ``q`` (weight ``w``), unit
    quaternions (B, 4): ``(1 - w) p + w q`` on one side of the sphere, normalised. Between two
    rotations this turns monotonically from ``p`` to ``q`` as ``w`` goes from 0 to 1 (within
    a few degrees of slerp's path for the turns of a finger); it is the mean that averaging
    many rotations uses, and it costs a third of slerp's trigonometry on the slider path."""
    sign = np.where(np.einsum("bc,bc->b", p, q) < 0, -w, w)[:, None]
    out = (1.0 - w) * p + sign * q
    out /= np.sqrt(np.einsum("bc,bc->b", out, out))[:, None]
    return out


def _scale(sk: Skeleton) -> float:
    largest = max(np.abs(sk.offsets).max(initial=0.0), np.abs(sk.end_offsets).max(initial=0.0))
    return max(float(largest), 1.0)


def zero_length_joints(motion: Motion) -> np.ndarray:
    """Joints whose bone has no length on any frame (CMU's ``LHipJoint``, ``lhand``), (J,)
    bool: their local translation within :data:`_ZERO_LENGTH` of the skeleton's scale."""
    size = _ZERO_LENGTH * _scale(motion.skeleton)
    t = motion.translations
    return np.einsum("fjc,fjc->fj", t, t).max(axis=0, initial=0.0) <= size * size


def _pinned_joints(reference: Motion, translation_joint: int | None) -> np.ndarray:
    """Joints placed at their targets: roots and the path down to the translation joint.

    Only joints with position channels can carry a translation into a BVH file.
    """
    sk = reference.skeleton
    j = find_translation_joint(reference) if translation_joint is None else int(translation_joint)
    pinned = sk.parents < 0
    while j >= 0:
        pinned[j] = True
        j = sk.parents[j]
    return pinned & np.array([sk.has_positions(i) or sk.parents[i] < 0 for i in range(sk.num_joints)])


def _check_points(points: np.ndarray, count: int, what: str) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 3 or points.shape[1:] != (count, 3):
        raise StylecompError(f"{what} have shape {points.shape}, expected (frames, {count}, 3)")
    if not np.all(np.isfinite(points)):
        raise StylecompError(f"{what} contain NaN or infinite values")
    return points


def _joint_major(a: np.ndarray, frames: int) -> np.ndarray:
    """(F or 1, J, k) -> a new contiguous (J, F, k), broadcasting a one-frame reference.

    Always a copy (``np.ascontiguousarray`` would return a one-frame input itself), so the
    solver may write into it.
    """
    a = np.broadcast_to(a, (frames,) + a.shape[1:])
    return np.array(a.transpose(1, 0, 2), order="C")


def _quaternion_rows(q: np.ndarray, frames: int) -> np.ndarray:
    """Quaternions (F or 1, J, 4) as a new unit, component-major (4, J, F) array, a one-frame
    reference broadcast and a zero quaternion the identity (as
    :func:`~stylecomp.core.quat.qnormalize`, without its three full-size temporaries: on a
    long take each is tens of megabytes to fault in)."""
    q = np.array(np.broadcast_to(q, (frames,) + q.shape[1:]).transpose(2, 1, 0), order="C")
    norm = np.sqrt(np.einsum("cjf,cjf->jf", q, q))
    zero = ~(norm > 0)
    if zero.any():  # rare: a divide with a ``where`` mask costs twice a plain one
        norm[zero] = 1.0
        q[:, zero] = IDENTITY[:, None]
    q /= norm
    return q


def _point_rows(targets: np.ndarray, end_sites: np.ndarray | None) -> np.ndarray:
    """Target points (F, J, 3) and (F, E, 3) as one component-major (3, J + E, F) array
    (written in place: a concatenation first would be one more copy, tens of megabytes on a
    long take)."""
    n = targets.shape[1]
    out = np.empty((3, n + (0 if end_sites is None else end_sites.shape[1]), len(targets)))
    out[:, :n] = targets.transpose(2, 1, 0)
    if end_sites is not None:
        out[:, n:] = end_sites.transpose(2, 1, 0)
    return out


def _kabsch(current: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The rotation (F, 4) that best turns vectors ``current`` onto ``goal`` (F, K, 3).

    One vector: the minimal rotation (swing). Several: Kabsch's least-squares rotation
    (:func:`_fit`); frames where they are collinear (the twist about their line is
    undetermined) swing.
    """
    if current.shape[1] == 1:
        return qbetween(current[:, 0], goal[:, 0])
    q, collinear = _fit(goal.transpose(0, 2, 1) @ current)
    if np.any(collinear):
        q[collinear] = qbetween(current[collinear].sum(axis=1), goal[collinear].sum(axis=1))
    return q


def _valid_matrix_option() -> dict:
    """``assume_valid=True`` where scipy has it (1.16 and later): the matrices given are
    rotations already, and need not be orthonormalised again. Older scipy orthonormalises
    every matrix, which changes an orthonormal one by rounding only."""
    try:
        Rotation.from_matrix(np.eye(3), assume_valid=True)
    except TypeError:
        return {}
    return {"assume_valid": True}


_VALID_MATRIX = _valid_matrix_option()


def _from_matrix(r: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) of the rotation matrices ``r`` (..., 3, 3), orthonormal already."""
    return Rotation.from_matrix(r, **_VALID_MATRIX).as_quat()


def _fit(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kabsch's rotations (F, 4) from ``h = sum_k goal_k current_k^T`` (F, 3, 3), and the
    frames whose vectors are collinear (F,), where the caller swings instead.

    scipy's ``Rotation.align_vectors`` solves one frame per call (scipy 1.17), so this is the
    batched form of the same method. The rotation is the orthogonal polar factor of a matrix
    made from ``h``, found for all frames at once (:func:`_polar`); frames whose vectors are
    nearly collinear take the SVD of ``h``. ``np.linalg.svd`` calls LAPACK once per 3 x 3
    matrix, about 3 us each: with a skeleton's hips and chest that was 2 ms of the slider's
    16 ms. For a rotation ``R``, ``_fit(R h)`` is ``R _fit(h)`` (the solve uses it to fit every
    branching joint before the pass down the hierarchy).
    """
    r, done = _polar(h)
    q = np.empty((len(h), 4))
    collinear = np.zeros(len(h), dtype=bool)
    if done.any():
        q[done] = _from_matrix(r[done])
    rest = ~done
    if rest.any():
        q[rest], collinear[rest] = _fit_svd(h[rest])
    return q, collinear


def _fit_svd(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_fit` by the SVD of ``h``, for any frames."""
    u, s, vt = np.linalg.svd(h)
    r = u @ vt
    # A reflection is the best orthogonal fit where the data are degenerate: flip the
    # least significant axis to make it a rotation.
    d = np.sign(_det3(r))
    u[:, :, 2] *= np.where(d == 0, 1.0, d)[:, None]
    q = _from_matrix(u @ vt)
    return q, s[:, 1] <= _COLLINEAR * s[:, 0]


# The polar iteration takes the frames whose matrix m (see _polar) has det m above this
# fraction of |m|^3 (Frobenius norm): then the second singular value of h is at least about
# 1e-3 of the first (they are far from collinear) and m's condition number at most about 1e6,
# so Newton's iteration converges in a few steps (six on a walk's hips and chest).
_POLAR_DET = 1e-6
# It stops when no entry moves by more than this: convergence is quadratic, so the factor is
# then within rounding (the next step would move it by about the square of this).
_POLAR_TOL = 1e-10
_POLAR_STEPS = 30


def _cofactors(x: np.ndarray) -> np.ndarray:
    """Cofactor matrices of (3, 3, F) matrices, row by row (r1 x r2, r2 x r0, r0 x r1):
    ``cof(X) = det(X) X^-T``."""
    a, b = x[[1, 2, 0]], x[[2, 0, 1]]
    out = np.empty_like(x)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _polar(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kabsch's rotations (F, 3, 3) from the matrices ``h`` (F, 3, 3), and which frames have
    one here (F,); the others (nearly collinear vectors) are left for the SVD.

    With ``h = U S V^T``, ``S = diag(s1, s2, d s3)`` and ``U``, ``V`` rotations (``d`` the sign
    of ``det h``), Kabsch's rotation is ``U V^T``, the reflection of a negative ``det h``
    undone. It is the orthogonal polar factor of ``m = h + cof(h) / |h|``: ``cof(h) =
    U cof(S) V^T``, so ``m`` has the same singular vectors and the singular values
    ``s1 + d s2 s3 / |h|``, ``s2 + d s1 s3 / |h|``, ``d s3 + s1 s2 / |h|``, all positive where
    ``det m > 0`` (``|h| >= s1``). Unlike ``h``, ``m`` is invertible where the vectors lie in
    a plane (two bones, or hips whose three bones lie in one, as Bandai-Namco's do), which is
    what Newton's iteration needs.

    Newton's iteration with determinant scaling (Higham, *Functions of Matrices*, 2008,
    section 8.6): ``X <- (X / c + c X^-T) / 2`` with ``c = det(X)^(1/3)`` keeps the singular
    vectors and takes every singular value to 1, quadratically. Every frame at once, on a
    (3, 3, F) layout: each matrix entry is one contiguous row of frames.
    """
    x = np.ascontiguousarray(h.transpose(1, 2, 0))
    norm = np.sqrt(np.einsum("ijf,ijf->f", x, x))
    x = x + _cofactors(x) / np.where(norm > 0, norm, 1.0)
    size = np.einsum("ijf,ijf->f", x, x)
    suits = np.ones(len(h), dtype=bool)
    moved = np.zeros(len(h))
    for step in range(_POLAR_STEPS):
        cof = _cofactors(x)
        det = np.einsum("cf,cf->f", x[0], cof[0])
        if step == 0:
            suits = det > _POLAR_DET * size**1.5
            if not suits.all():
                x, cof, det = x[..., suits], cof[..., suits], det[suits]
        c = np.cbrt(det)
        new = x / (2.0 * c) + cof * (c / (2.0 * det))
        moved = np.abs(new - x).max(axis=(0, 1), initial=0.0)
        x = new
        if moved.max(initial=0.0) <= _POLAR_TOL:
            break
    done = suits.copy()
    done[suits] = moved <= _POLAR_TOL
    out = np.empty(h.shape)
    out[suits] = x.transpose(2, 0, 1)
    return out, done


def _det3(m: np.ndarray) -> np.ndarray:
    """Determinants of (F, 3, 3) matrices, written out (``np.linalg.det`` is 10x slower here)."""
    return (
        m[:, 0, 0] * (m[:, 1, 1] * m[:, 2, 2] - m[:, 1, 2] * m[:, 2, 1])
        - m[:, 0, 1] * (m[:, 1, 0] * m[:, 2, 2] - m[:, 1, 2] * m[:, 2, 0])
        + m[:, 0, 2] * (m[:, 1, 0] * m[:, 2, 1] - m[:, 1, 1] * m[:, 2, 0])
    )


def _twist(axis: np.ndarray, current: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The rotation (F, 4) about ``axis`` (F, 3) that best turns ``current`` onto ``goal``
    (F, K, 3) in the least-squares sense: the angle between their projections on the plane
    perpendicular to the axis, summed over K."""
    n = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-300)
    a = current - np.sum(current * n[:, None], axis=-1, keepdims=True) * n[:, None]
    b = goal - np.sum(goal * n[:, None], axis=-1, keepdims=True) * n[:, None]
    sin = np.sum(cross(a, b) * n[:, None], axis=(1, 2))
    cos = np.sum(a * b, axis=(1, 2))
    return qfrom_axis_angle(n, np.arctan2(sin, cos))


def _align(hard: tuple[np.ndarray, np.ndarray], soft: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """The turn (F, 4), in the parent's frame, of a joint's bones onto their wanted directions.

    ``hard`` are the joint's own bones (only its rotation moves them); ``soft`` are points
    behind zero-length bones, which those joints can still correct. Two or more own bones
    fix the rotation alone; one own bone is matched exactly and the soft points choose the
    twist about it; with none, the soft points fix it.
    """
    (hard_cur, hard_goal), (soft_cur, soft_goal) = hard, soft
    if hard_cur.shape[1] >= 2 or (hard_cur.shape[1] == 1 and soft_cur.shape[1] == 0):
        return _kabsch(hard_cur, hard_goal)
    if hard_cur.shape[1] == 0:
        return _kabsch(soft_cur, soft_goal)
    swing = qbetween(hard_cur[:, 0], hard_goal[:, 0])
    return qmul(_twist(hard_goal[:, 0], qrot(swing[:, None], soft_cur), soft_goal), swing)


# ---------------------------------------------------------------- the level-wise schedule
#
# A joint's solve needs only its parent's world rotation (and, aiming from the solved joints,
# its own world position), so every joint at one depth of the hierarchy is solved at once,
# with numpy over (joints, frames): a 31-joint skeleton is 10 levels, not 31 joints. Each
# joint used to cost a dozen small array operations of its own, most of the slider's solve.
#
# What a joint does is one of:
#
# * swing: one direction (one bone, or a weakly trusted joint's longest bone) turned from where
#   its start rotation points it towards its target direction, all of the way (``w = 1``, the
#   reference as the start) or a fraction ``w`` (the guide's prior as the start);
# * branch: several directions fitted at once (:func:`_align`): the hips, the chest, a couple
#   of joints per skeleton; aiming from the targets, their best fits are all found before the
#   pass (in the world frame, see _solve_frames) and only taken into the parent's frame in it;
# * prior: nothing to aim, the guide's rotation; or nothing at all: the reference's rotation.


@dataclass(frozen=True)
class _Level:
    """The joints at one depth of the hierarchy, as one step of the solve.

    Attributes
    ----------
    joints : ndarray of int, shape (n,)
        Ordered swing joints first, then branching ones, then the others.
    parents : ndarray of int, shape (n,)
        Their parents; -1 (a root) reads the world arrays' last row, the identity frame.
    swing : slice
        The swing joints' rows of the aim arrays (their first rows of ``joints`` too).
    branches : tuple of (int, int, slice)
        Per branching joint: its row of ``joints``, the joint, its rows of the aim arrays.
    pinned, posed, branching : ndarray of int
        Rows of ``joints`` that are pinned (their translation is solved), whose world position
        is needed (a pinned child's, or every aiming joint's when aiming from the solved
        joints), and whose world rotation is needed (a child of theirs reads it).
    """

    joints: np.ndarray
    parents: np.ndarray
    swing: slice
    branches: tuple[tuple[int, int, slice], ...]
    pinned: np.ndarray
    posed: np.ndarray
    branching: np.ndarray


@dataclass(frozen=True)
class _Schedule:
    """The solve's steps for one skeleton, plan and kind of guide (:func:`_schedule`).

    The aim arrays hold one row per direction a joint aims: the swing joints' single rows in
    the order of the levels, then each branching joint's rows.

    Attributes
    ----------
    levels : list of _Level
    row_joint : ndarray of int, shape (A,)
        The joint that aims each row.
    row_point : ndarray of int, shape (A,)
        The point it aims at: a joint, or ``J + e`` for End Site ``e``.
    row_prior : ndarray of bool, shape (A,)
        Rows that start from the guide's prior and turn part of the way (the swing joints
        trusted less than fully); the others start from the reference's rotation.
    prior_rows : ndarray of int
        Their indices.
    chain_steps : list of (ndarray, ndarray)
        Zero-length joints looked through, as (rows, joints) pairs to apply in order: the
        joint nearest the point first.
    swings : int
        How many rows are the swing joints' (the first rows).
    hard : dict
        Per branching joint, which of its rows are its own bones (no zero-length joint between).
    fits : dict
        Per branching joint whose rotation is a best fit alone (:func:`_align`: two or more
        own bones, or none and several behind zero-length joints), the rows fitted.
    prior : ndarray of int
        The joints that take the guide's rotation (they need nothing of their parents).
    """

    levels: list[_Level]
    row_joint: np.ndarray
    row_point: np.ndarray
    row_prior: np.ndarray
    prior_rows: np.ndarray
    chain_steps: list[tuple[np.ndarray, np.ndarray]]
    swings: int
    hard: dict[int, np.ndarray]
    fits: dict[int, np.ndarray]
    prior: np.ndarray


# What a joint does in the solve (see the comment above _Level).
_REST, _SWING, _PART, _BRANCH, _PRIOR = range(5)


def _schedule(
    sk: Skeleton, plan: tuple[list[_Item], ...], pinned: np.ndarray, shaping: _Shaping | None, bones: bool
) -> _Schedule:
    """What each joint does in the solve, grouped by depth; remembered, as it depends only on
    the plan, the pins and which joints the guide's weights put in which group."""
    n = sk.num_joints
    count = _memo(plan, "points", (), lambda: _plan_points(plan)).count
    does = np.where(count == 1, _SWING, np.where(count > 1, _BRANCH, _REST))
    longest = np.zeros(n, dtype=np.intp)
    if shaping is not None:
        w = shaping.weight
        does[(count > 0) & (w < _FULL_TRUST) & ((count == 1) | (w < _SWING_ONLY))] = _PART
        does[(count == 0) & shaping.unaimed] = _PRIOR
        longest = shaping.longest
    key = (does.tobytes(), longest.tobytes(), pinned.tobytes(), bones)
    return _memo(plan, "schedule", key, lambda: _make_schedule(sk, plan, pinned, does, longest, bones))


def _make_schedule(
    sk: Skeleton,
    plan: tuple[list[_Item], ...],
    pinned: np.ndarray,
    does: np.ndarray,
    longest: np.ndarray,
    bones: bool,
) -> _Schedule:
    n = sk.num_joints
    parents = sk.parents
    depth = sk.depth()
    # A joint's world rotation is needed where a child reads it: one that aims, is pinned, or
    # whose own world rotation is needed (a leaf that keeps a rotation reads nothing).
    needed = np.zeros(n, dtype=bool)
    for j in range(n - 1, -1, -1):  # children come after their parents
        if parents[j] >= 0 and (does[j] != _REST and does[j] != _PRIOR or pinned[j] or needed[j]):
            needed[parents[j]] = True
    pinned_child = np.zeros(n, dtype=bool)
    pinned_child[parents[pinned & (parents >= 0)]] = True

    levels = int(depth.max(initial=-1)) + 1
    groups: dict[int, list[list[int]]] = {g: [[] for _ in range(levels)] for g in range(5)}
    items: dict[int, list[_Item]] = {}
    for j in range(n):
        groups[does[j]][depth[j]].append(j)
        # A joint trusted less than fully swings its longest bone only.
        items[j] = [plan[j][longest[j]]] if does[j] == _PART else plan[j]
    # A level's swing joints: those that turn all the way, then those that turn part of it.
    swing = [a + b for a, b in zip(groups[_SWING], groups[_PART])]
    branch = groups[_BRANCH]

    # Aim rows: the swing joints' in level order, then the branching joints'.
    aimers = [j for level in swing for j in level] + [j for level in branch for j in level]
    row_items = [(j, item) for j in aimers for item in items[j]]
    row_joint = np.array([j for j, _ in row_items], dtype=np.intp)
    row_point = np.array([_point_of(item, n) for _, item in row_items], dtype=np.intp)
    row_prior = np.array([does[j] == _PART for j, _ in row_items], dtype=bool)
    chains = [chain for _, (chain, _, _) in row_items]
    steps = []
    for k in range(max((len(c) for c in chains), default=0)):
        # Step k applies the k-th joint from the point's end of every chain that long.
        rows = np.array([r for r, c in enumerate(chains) if len(c) > k], dtype=np.intp)
        steps.append((rows, np.array([chains[r][-1 - k] for r in rows], dtype=np.intp)))

    swings = sum(len(level) for level in swing)
    hard, fits, out, row, at = {}, {}, [], 0, swings
    for d in range(levels):
        joints = swing[d] + branch[d] + groups[_PRIOR][d] + groups[_REST][d]
        branches = []
        for k, j in enumerate(branch[d]):
            branches.append((len(swing[d]) + k, j, slice(at, at + len(items[j]))))
            hard[j] = np.array([not chain for chain, _, _ in items[j]])
            if hard[j].sum() >= 2:
                fits[j] = at + np.flatnonzero(hard[j])
            elif not hard[j].any():
                fits[j] = at + np.arange(len(items[j]))
            at += len(items[j])
        idx = np.array(joints, dtype=np.intp)
        aiming = np.array([bool(plan[j]) for j in joints], dtype=bool)
        level = _Level(
            joints=idx,
            parents=parents[idx],
            swing=slice(row, row + len(swing[d])),
            branches=tuple(branches),
            pinned=np.flatnonzero(pinned[idx]),
            posed=np.flatnonzero(pinned_child[idx] | (aiming & (not bones))),
            branching=np.flatnonzero(needed[idx]),
        )
        row += len(swing[d])
        if swing[d] or branches or len(level.pinned) or len(level.posed) or len(level.branching):
            out.append(level)  # else nothing to do there (leaves that keep a rotation)
    prior = np.array([j for level in groups[_PRIOR] for j in level], dtype=np.intp)
    return _Schedule(
        out, row_joint, row_point, row_prior, np.flatnonzero(row_prior), steps, swings, hard, fits, prior
    )


def _length(v: np.ndarray) -> np.ndarray:
    """Lengths (...) of component-major vectors (3, ...), never below 1e-300 (so a zero
    vector stays zero when divided by it)."""
    return np.maximum(np.sqrt(np.einsum("c...,c...->...", v, v)), 1e-300)


class _Prepared:
    """A reference motion as the solve reads it: its local rotations, unit and component-major
    (4, J, F), and its local translations joint-major (J, F, 3), both read-only; the pinned
    joints and the zero-length bones; and ``aims``, per schedule, the bones its rows aim
    along, in their joints' frames through the reference's zero-length joints
    (:func:`_solve_frames`)."""

    def __init__(self, reference: Motion, frames: int, translation_joint: int | None) -> None:
        self.rotations = _quaternion_rows(reference.rotations, frames)
        self.translations = _joint_major(reference.translations, frames)
        self.pinned = _pinned_joints(reference, translation_joint)
        self.zero = zero_length_joints(reference)
        self.rotations.flags.writeable = self.translations.flags.writeable = False
        self.aims: dict[int, tuple] = {}


# The editor's slider solves onto the same reference (the base clip, its root motion removed)
# on every move, and laying it out joint-major, normalising it and gathering the directions its
# bones aim was a third of a 300-frame solve. So it is remembered per reference motion, each
# entry with a copy of the motion's arrays that they must still equal exactly (an array edited
# in place is never served stale; the comparison costs a few tens of microseconds), for clips
# of one block and within a few tens of megabytes in all (an entry holds about five times its
# motion's rotations: 5 MB for a 1,250-frame CMU clip).
_PREPARED: dict[int, tuple] = {}
_PREPARED_BYTES = 48_000_000
# As _MEMO_LOCK: the GUI thread and a worker solve at once. The comparison with the entry's
# copies and the preparation itself run outside it. A _Prepared is read-only but for its
# ``aims``, whose entries are only ever added whole (one dict assignment each).
_PREPARED_LOCK = threading.Lock()


def _prepared(reference: Motion, frames: int, translation_joint: int | None) -> _Prepared:
    if frames > _BLOCK:
        return _Prepared(reference, frames, translation_joint)
    key = id(reference)
    with _PREPARED_LOCK:
        hit = _PREPARED.get(key)
    if (
        hit is not None
        and hit[0] is reference
        and hit[1] == (frames, translation_joint)
        and np.array_equal(hit[2], reference.rotations)
        and np.array_equal(hit[3], reference.translations)
    ):
        with _PREPARED_LOCK:
            if _PREPARED.get(key) is hit:
                _PREPARED[key] = _PREPARED.pop(key)  # the most recently used last
        return hit[4]
    prepared = _Prepared(reference, frames, translation_joint)
    entry = (
        reference,
        (frames, translation_joint),
        reference.rotations.copy(),
        reference.translations.copy(),
        prepared,
    )
    with _PREPARED_LOCK:
        _PREPARED[key] = entry
        while (
            len(_PREPARED) > 1
            and sum(3 * (e[2].nbytes + e[3].nbytes) for e in _PREPARED.values()) > _PREPARED_BYTES
        ):
            _PREPARED.pop(next(iter(_PREPARED)))  # the least recently used
    return prepared


def positions_to_rotations(
    targets: np.ndarray,
    reference: Motion,
    end_sites: np.ndarray | None = None,
    translation_joint: int | None = None,
    free: np.ndarray | None = None,
    *,
    aim: Aim = "bones",
    guide: JointGuide | None = None,
) -> Motion:
    """Solve local rotations so that forward kinematics reproduces target joint positions.

    Parameters
    ----------
    targets : ndarray of shape (F, J, 3)
        World positions of every joint (file units), e.g. edited positions.
    reference : Motion
        A motion on the same skeleton, with F frames or one: it supplies the bone offsets
        (its local translations), each joint's twist about its bone, and the rotations of
        joints the targets do not determine.
    end_sites : ndarray of shape (F, E, 3), optional
        World positions of the End Sites; they aim the leaf joints.
    translation_joint : int, optional
        The joint placed at its target (with the static nodes above it); detected from the
        reference when omitted (pass it to save a forward-kinematics pass per call).
    free : ndarray of bool, shape (J + E,), optional
        Points (joints, then End Sites) that have no target: they aim no joint, and a joint
        whose points are all free keeps the reference's local rotation. Retargeting marks
        the joints with no counterpart in the source clip so (:mod:`stylecomp.retarget`);
        a free joint's whole subtree should be free, and its targets are ignored.
    aim : {"bones", "points"}
        ``"bones"`` (default) turns each bone onto the direction between its two targets
        (the joint angles the targets describe, the paper's bone-length filter); ``"points"``
        turns it onto its child's target as seen from where the solved joint is, which also
        corrects what the bones above could not reach but amplifies it on short bones (a
        2 cm miss at the wrist turns a 3 cm finger by 40 degrees).
    guide : JointGuide, optional
        Rotations to trust on short bones (:class:`JointGuide`).

    Returns
    -------
    Motion
        On the reference's skeleton and frame time, with F frames: local rotations solved,
        local translations the reference's except for the translation joint. Quaternions are
        in the reference's hemisphere and sign-continuous.

    Raises
    ------
    StylecompError
        On arrays of the wrong shape, non-finite values or a reference of another length.
    """
    sk = reference.skeleton
    targets = _check_points(targets, sk.num_joints, "target positions")
    frames = len(targets)
    if reference.num_frames not in (frames, 1):
        raise StylecompError(f"the reference has {reference.num_frames} frames, the targets {frames}")
    if end_sites is not None:
        end_sites = _check_points(end_sites, len(sk.end_parents), "End Site targets")
        if len(end_sites) != frames:
            raise StylecompError(f"End Site targets have {len(end_sites)} frames, joint targets {frames}")
    prepared = _prepared(reference, frames, translation_joint)
    ref_rot, pinned, zero = prepared.rotations, prepared.pinned, prepared.zero
    trans = prepared.translations.copy()  # the solve writes the pinned joints' translations
    goal = _point_rows(targets, end_sites)
    free_ends = None
    if free is not None:
        free = np.asarray(free, dtype=bool).reshape(-1)
        if len(free) != sk.num_joints + len(sk.end_parents):
            raise StylecompError(
                f"the free mask has {len(free)} entries, expected {sk.num_joints + len(sk.end_parents)}"
            )
        # A free joint is skipped like a pinned one when its parent aims (only pinned joints
        # take their targets as translations, below, so the two masks stay apart there).
        free_ends = free[sk.num_joints :]
        plan = _plan(sk, zero, pinned | free[: sk.num_joints], end_sites is not None, free_ends)
    else:
        plan = _plan(sk, zero, pinned, end_sites is not None)

    if aim not in ("bones", "points"):
        raise StylecompError(f"aim must be 'bones' or 'points', got {aim!r}")
    shaping = None if guide is None else _shaping(sk, plan, guide, trans, frames)
    schedule = _schedule(sk, plan, pinned, shaping, aim == "bones")
    local = ref_rot.copy()
    # Frames are independent, so they are solved a block at a time: a block's arrays stay in
    # cache through the pass over the joints, which on a long take is twice as fast.
    for start in range(0, frames, _BLOCK):
        f = slice(start, start + _BLOCK)
        _solve_frames(
            sk,
            schedule,
            ref_rot[:, :, f],
            trans[:, f],
            goal[:, :, f],
            local[:, :, f],
            aim == "bones",
            None if shaping is None else shaping.block(f),
            prepared.aims if frames <= _BLOCK else None,
        )
    return reference.with_arrays(_hemisphere(local, ref_rot).transpose(2, 1, 0), trans.transpose(1, 0, 2))


def _gather(joints: np.ndarray, ends: np.ndarray, point: np.ndarray, n: int) -> np.ndarray:
    """Rows (A, B, 3) of the points ``point`` (a joint, or ``n + e`` for End Site ``e``) from
    joint-major ``joints`` (J, B, 3) and ``ends`` (E, B or 1, 3)."""
    out = np.empty((len(point),) + joints.shape[1:])
    end = point >= n
    out[~end] = joints[point[~end]]
    if end.any():
        out[end] = ends[point[end] - n]
    return out


# The solve's arrays are component-major, (4, n, B) quaternions and (3, n, B) vectors: each
# component of each joint one contiguous row of frames, as in kinematics._fk_block (the quat
# module's rows_* functions).


def _rows(a: np.ndarray) -> np.ndarray:
    """(n, B, k) -> component-major (k, n, B), contiguous."""
    return np.ascontiguousarray(a.transpose(2, 0, 1))


def _solve_frames(
    sk: Skeleton,
    schedule: _Schedule,
    ref: np.ndarray,
    trans: np.ndarray,
    goal: np.ndarray,
    local: np.ndarray,
    bones: bool = True,
    shaping: _Shaping | None = None,
    aims: dict | None = None,
) -> None:
    """One pass over the levels of the hierarchy, parents first, for a block of B frames:
    the reference's local rotations ``ref`` (4, J, B), the target points ``goal`` (3, J + E, B)
    (joints, then End Sites), component-major, and the local translations ``trans`` (J, B, 3);
    writes the solved rotations into ``local`` (4, J, B) and the pinned joints' translations
    into ``trans``. ``bones`` aims each bone from its joint's target (else from the solved
    joint); ``shaping`` blends in the guide's rotations. ``aims`` (:attr:`_Prepared.aims`,
    where the block is the whole clip) remembers the bones the rows aim along."""
    n, frames = ref.shape[1:]
    s = schedule
    if len(s.prior):
        assert shaping is not None  # only a guide has a prior
        local[:, s.prior] = shaping.prior[s.prior].transpose(2, 0, 1)
    # The world arrays have one row more, the identity frame that the roots hang from (parent
    # -1 reads it): a root needs no case of its own, its products with it are exact.
    world_rot = np.empty((4, n + 1, frames))
    world_rot[:, n] = IDENTITY[:, None]
    world_pos = np.empty((3, n + 1, frames))
    world_pos[:, n] = 0.0

    # Everything about a row that its parent's solve does not change, for all rows at once:
    # the bone it aims along in its joint's own frame (through the zero-length joints looked
    # through, by the reference's rotations), that bone as the start rotation turns it, and
    # the point it aims at.
    known = None if aims is None else aims.get(id(s))
    if known is not None and known[0] is s:
        bone = known[1]
    else:
        along = _gather(trans, sk.end_offsets[:, None], s.row_point, n)
        for rows, joints in s.chain_steps:
            along[rows] = qrot(ref[:, joints].transpose(1, 2, 0), along[rows])
        bone = _rows(along)
        if aims is not None:
            bone.flags.writeable = False
            aims[id(s)] = (s, bone)
    start = ref[:, s.row_joint]
    if shaping is not None and len(s.prior_rows):
        # Rows trusted less than fully start from the guide's rotations instead.
        start[:, s.prior_rows] = shaping.prior[s.row_joint[s.prior_rows]].transpose(2, 0, 1)
    current = _turn(start, bone)
    target = goal[:, s.row_point]
    # A swing turns its current direction onto the unit directions mixed 1 - w to w: the
    # current one's part is known now, the wanted one's once it is in the parent's frame
    # (turned level by level; turning keeps its length, so it is scaled now).
    count = s.swings
    w = (
        np.ones(count)
        if shaping is None
        else np.where(s.row_prior[:count], shaping.weight[s.row_joint[:count]], 1.0)
    )[:, None]
    swing_from = (1.0 - w) / _length(current[:, :count]) * current[:, :count]
    wanted = swing_to = None
    fitted: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if bones:  # aimed from the targets: the wanted directions are known in the world now
        wanted = target - goal[:, s.row_joint]
        swing_to = w / _length(wanted[:, :count]) * wanted[:, :count]
        if s.fits:
            # The branching joints' fits in the world frame, all at once (one polar iteration):
            # in the parent's frame each is the parent's inverse times its world fit.
            h = np.concatenate(
                [np.einsum("ikb,jkb->bij", wanted[:, rows], current[:, rows]) for rows in s.fits.values()]
            )
            q, collinear = _fit(h)
            for k, j in enumerate(s.fits):
                fitted[j] = q[k * frames : (k + 1) * frames], collinear[k * frames : (k + 1) * frames]

    for level in s.levels:
        js, ps = level.joints, level.parents
        parent_rot = world_rot[:, ps]
        # Everything below is in the parent's frame, where the joint's rotation is local.
        if len(level.pinned):
            r = level.pinned
            to = goal[:, js[r]] - world_pos[:, ps[r]]
            trans[js[r]] = _unturn(parent_rot[:, r], to).transpose(1, 2, 0)
        if len(level.posed):
            r = level.posed
            world_pos[:, js[r]] = world_pos[:, ps[r]] + _turn(
                parent_rot[:, r], trans[js[r]].transpose(2, 0, 1)
            )
        sw = level.swing
        m = sw.stop - sw.start
        if m:
            if swing_to is not None:
                to = swing_to[:, sw]
            else:  # aimed from the solved joints, placed just now
                to = target[:, sw] - world_pos[:, js[:m]]
                to = to * (w[sw] / _length(to))
            mixed = swing_from[:, sw] + _unturn(parent_rot[:, :m], to)
            local[:, js[:m]] = _turned(current[:, sw], mixed, start[:, sw])
        for row, j, its in level.branches:
            if j in fitted:
                world_fit, collinear = fitted[j]
                turn = qmul(qconj(parent_rot[:, row].T), world_fit)
                if collinear.any():  # the swing of the summed directions, in the parent's frame
                    assert wanted is not None  # fitted only when aiming from the targets
                    rows = s.fits[j]
                    aim = _unturn(parent_rot[:, row, collinear], wanted[:, rows][:, :, collinear].sum(axis=1))
                    turn[collinear] = qbetween(current[:, rows][:, :, collinear].sum(axis=1).T, aim.T)
            else:
                aim = wanted[:, its] if wanted is not None else target[:, its] - world_pos[:, j, None]
                # (B, K, 3), as _align takes them: the K directions frame by frame.
                cur = current[:, its].transpose(2, 1, 0)
                aim = _unturn(parent_rot[:, row, None], aim).transpose(2, 1, 0)
                hard = s.hard[j]
                turn = _align((cur[:, hard], aim[:, hard]), (cur[:, ~hard], aim[:, ~hard]))
            q = qmul(turn, ref[:, j].T)
            if shaping is not None:
                q = shaping.shape(j, q)
            local[:, j] = q.T
        if len(level.branching):
            r = level.branching
            world_rot[:, js[r]] = _mul(parent_rot[:, r], local[:, js[r]])


def _hemisphere(local: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Flip solved quaternions (4, J, F) into the reference's hemisphere, then make them
    sign-continuous over frames (as :func:`~stylecomp.core.motion.unroll_quaternions`), in
    place on the component-major layout."""
    # Dot products by einsum: no full-size temporaries, each tens of megabytes on a long take.
    # Flips are rare (a solved rotation starts from the reference's or the guide's): the
    # multiplies by signs are skipped where there are none.
    away = np.einsum("cjf,cjf->jf", local, reference) < 0
    if away.any():
        local *= np.where(away, -1.0, 1.0)
    if local.shape[2] > 1:
        turns = np.einsum("cjf,cjf->jf", local[:, :, 1:], local[:, :, :-1]) < 0
        if turns.any():
            flips = np.cumsum(turns, axis=1) % 2 == 1
            local[:, :, 1:] *= np.where(flips, -1.0, 1.0)
    return local


# Target bone lengths within this fraction of the bones' are met already (reach_leg_targets).
_LENGTH_RTOL = 1e-9
#: The share of a leg's length (thigh and shin) over which :func:`reach_leg_targets` eases an
#: ankle target towards the reach limit (``docs/method.md``, section 5, *Soft reach*: 2 %
#: smoothed less on ``benchmarks/eval_styles.py --no-feet``, 4 % named one run pair fewer).
SOFT_REACH = 0.03


def reach_leg_targets(
    targets: np.ndarray,
    reference: np.ndarray,
    legs,
    below: dict[int, np.ndarray],
    weight: dict[int, np.ndarray] | None = None,
) -> np.ndarray:
    """Leg targets the bones can meet: every ankle where its target is, the knee moved so
    that the thigh and shin keep their lengths.

    Edited points are linear mixtures of poses, so the target distances hip-knee and
    knee-ankle are not the bones' lengths (a walk's lower feet mixed into a run's pose
    stretch the shin target by several centimetres). Aiming each bone along its target
    direction then drops the along-bone part of the change and bends the ankle's height
    curve: the feet's timing against the base's fell to 0.63 on Bandai runs given a walk's
    style while the data matrix's ankle heights kept 0.96 (``docs/method.md``, section 5).
    Instead the knee target is put where a knee of the right lengths must be to reach the
    ankle target, bent towards the sum of the knee target's and the reference knee's offsets
    from the hip-ankle line (the target's offset alone turns about the line where the target
    leg is nearly straight, and the knees' jerk rose to 5 times the base's); an ankle target
    within :data:`SOFT_REACH` of the reach limit or past it moves along the hip-ankle line
    onto a distance that eases towards the limit (soft reach), the foot's points with it.
    Targets whose lengths are the bones' already are kept.

    Parameters
    ----------
    targets : ndarray of shape (F, P, 3)
        World targets of every point (joints then End Sites); a modified copy is returned.
    reference : ndarray of shape (F, P, 3)
        The reference motion's points (the bones' lengths, the fallback plane).
    legs : sequence of :class:`stylecomp.core.contacts.Leg`
    below : dict
        For each leg's ankle, the indices of its points (itself and everything below it).
    weight : dict, optional
        For each leg's ankle, per frame (F,), how far in [0, 1] the leg's points move to the
        met targets; fully where omitted.
    """
    out = targets.copy()
    n = len(legs)
    if n == 0:
        return out
    # Both legs at once, component-major (3, legs, F): they read and move only their own
    # points, and on the slider path each array operation costs more in numpy's overhead and
    # strided reads than in arithmetic.
    h, k, a = ([getattr(leg, name) for leg in legs] for name in ("hip", "knee", "ankle"))
    hip, knee, ankle = (
        np.ascontiguousarray(out[:, h + k + a].transpose(2, 1, 0)).reshape(3, 3, n, -1).swapaxes(0, 1)
    )
    l1, l2, fallback = _leg_reference(reference, legs)
    span = ankle - hip
    r = rows_norm(span)
    e = span / np.maximum(r, 1e-12)
    # The law of cosines needs a triangle: strictly inside the reach, as two_bone_ik keeps it.
    eps = 1e-6 * (l1 + l2)
    # Soft reach (the "soft IK" of game engines' leg solvers): within SOFT_REACH of a
    # straight leg the hip-ankle distance eases towards the reach limit instead of meeting
    # it. Clamped at the limit, an ankle target past it snaps the leg straight and back,
    # and the knee, whose offset from the hip-ankle line goes as the square root of the
    # distance left, jumps in and out of straight: a tired run given the proud walk's
    # straight legs had its knees' jerk four times the base's with the feet not kept.
    soft = SOFT_REACH * (l1 + l2)
    start = l1 + l2 - soft
    r_soft = np.where(r > start, start + soft * (1.0 - np.exp(-np.maximum(r - start, 0.0) / soft)), r)
    rc = np.clip(r_soft, np.abs(l1 - l2) + eps, l1 + l2 - eps)
    along = (l1**2 - l2**2 + rc**2) / (2.0 * rc)
    up = np.sqrt(np.maximum(l1**2 - along**2, 0.0))
    # Targets the bones already meet (a clip decoded onto itself) stay as they are: near a
    # straight leg the square root below would cost them their last digits.
    meets = (np.abs(rows_norm(knee - hip) - l1) <= _LENGTH_RTOL * l1) & (
        np.abs(rows_norm(ankle - knee) - l2) <= _LENGTH_RTOL * l2
    )
    # The body's right: legs come left then right (contacts.find_legs). A knee bends forward
    # only (see contacts.two_bone_ik); a bend direction behind the hip-ankle line, where a
    # mixed pose put the knee target behind a nearly straight leg, is mirrored forward.
    forward = None
    if n == 2:
        right = rows_unit((targets[:, legs[1].hip] - targets[:, legs[0].hip]).T)
        # On every frame, planted or not: a knee target behind the line is mirrored in
        # front of it (continuous, since a target on the line is its own mirror image).
        forward = rows_unit(rows_cross(right[:, None], e))
        behind = np.minimum(rows_dot(knee - hip, forward), 0.0)
        behind[meets] = 0.0
        knee = knee - 2.0 * behind * forward
    bend = _off_line(knee - hip, e)
    bend = _off_line(bend + 2.0 * fallback, e)
    if forward is not None:
        bend = bend - 2.0 * np.minimum(rows_dot(bend, forward), 0.0) * forward
    bend = bend / np.maximum(rows_norm(bend), 1e-12)
    moved = np.ones(r.shape)
    for i, leg in enumerate(legs):
        if weight is not None and leg.ankle in weight:
            moved[i] = weight[leg.ankle]
    w = np.where(meets, 0.0, moved)
    out[:, k] = (knee + w * (hip + along * e + up * bend - knee)).transpose(2, 1, 0)
    shift = w * (rc - r) * e
    for i, leg in enumerate(legs):
        out[:, below[leg.ankle]] += shift[:, i].T[:, None, :]
    return out


def _leg_reference(reference: np.ndarray, legs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`reach_leg_targets` reads of the reference points (F, P, 3): per leg and
    frame the thigh's and the shin's lengths (legs, F) and the reference knee's offset from
    its hip-ankle line (3, legs, F)."""
    h, k, a = ([getattr(leg, name) for leg in legs] for name in ("hip", "knee", "ankle"))
    hip, knee, ankle = (
        np.ascontiguousarray(reference[:, h + k + a].transpose(2, 1, 0))
        .reshape(3, 3, len(legs), -1)
        .swapaxes(0, 1)
    )
    l1, l2 = rows_norm(knee - hip), rows_norm(ankle - knee)
    ref_e = ankle - hip
    ref_e = ref_e / np.maximum(rows_norm(ref_e), 1e-12)
    return l1, l2, _off_line(knee - hip, ref_e)


def _off_line(v: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The part of component-major vectors ``v`` (3, ...) perpendicular to unit vectors ``e``."""
    return v - rows_dot(v, e) * e
