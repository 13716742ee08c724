"""Where the body is and which way it faces: translation joint, ground path, heading.

The style-components method removes each clip's global translation and heading before the
decomposition (paper, section 3) and gives the result the base clip's back afterwards.
This module finds the joint that carries the translation, measures its path over the ground
and the body's facing direction, and moves a motion to the origin facing a fixed direction
and back again.

Conventions
-----------
up axis
    ``"x"``, ``"y"`` or ``"z"``; BVH is Y-up by convention. The ground plane is the plane
    perpendicular to it.
heading
    radians about the up axis (right-handed), zero when the body faces the *reference
    forward* axis: ``+Z`` for Y-up, ``+X`` for Z-up, ``+Y`` for X-up (the cyclic successor of
    the up axis, so that ``heading = atan2(f . lateral, f . forward)`` for every up axis).
facing
    the body's forward is ``lateral x up``, where ``lateral`` points from the body's right
    to its left (BVH characters face ``+Z`` with their left side on ``+X``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .errors import StylecompError
from .kinematics import end_site_positions, forward_kinematics, joint_positions, rest_positions
from .motion import Motion, unroll_quaternions
from .quat import IDENTITY, cross, qconj, qfrom_axis_angle, qmul, qnormalize, qrot
from .skeleton import Skeleton

UpAxis = Literal["x", "y", "z"]

#: Names of the up axes and their coordinate index.
UP_AXES: dict[str, int] = {"x": 0, "y": 1, "z": 2}

# A joint is "static" when its world position never moves further than this fraction of
# the body's size; the Bandai-Namco ground node moves exactly zero.
_STATIC_TOLERANCE = 1e-6


@dataclass(eq=False)
class RootMotion:
    """A clip's ground path and heading, removed from it and re-applicable to another motion.

    Parameters
    ----------
    path : ndarray of shape (F, 3)
        World position of the translation joint with its up component zeroed (file units).
    heading : ndarray of shape (F,)
        Smoothed facing angle about the up axis (radians, continuous); zeros when the
        heading was kept in the data.
    joint : int
        The translation joint.
    up : {"x", "y", "z"}
        The up axis the path and heading refer to.
    ancestor_rotations, ancestor_translations : ndarray of shape (F, A, 4) and (F, A, 3)
        Local tracks of the joints above the translation joint (root first), e.g. the
        Bandai-Namco ground node; empty (A = 0) when the translation joint is the root.
    """

    path: np.ndarray
    heading: np.ndarray
    joint: int
    up: UpAxis = "y"
    ancestor_rotations: np.ndarray | None = None
    ancestor_translations: np.ndarray | None = None

    def __post_init__(self) -> None:
        f = len(self.path)
        if self.ancestor_rotations is None:
            self.ancestor_rotations = np.zeros((f, 0, 4))
        if self.ancestor_translations is None:
            self.ancestor_translations = np.zeros((f, 0, 3))

    @property
    def num_frames(self) -> int:
        return len(self.path)


def _axis(up: str) -> int:
    try:
        return UP_AXES[up]
    except (KeyError, TypeError):
        raise StylecompError(f"unknown up axis {up!r}; use one of x, y, z") from None


def up_vector(up: UpAxis = "y") -> np.ndarray:
    """Unit vector of the up axis, shape (3,)."""
    v = np.zeros(3)
    v[_axis(up)] = 1.0
    return v


def _static_joints(positions: np.ndarray) -> np.ndarray:
    """Which joints never move over the clip, bool (J,), from world positions (F, J, 3)."""
    size = float(np.ptp(positions[0], axis=0).max()) if len(positions) else 0.0
    travel = np.linalg.norm(positions - positions[:1], axis=-1).max(axis=0)
    return travel <= _STATIC_TOLERANCE * max(size, 1.0)


def find_translation_joint(motion: Motion, override: str | None = None) -> int:
    """The joint that carries the clip's global translation: the root of the body.

    Starting at the BVH root, descend through *wrapper* nodes, joints with a single child,
    as long as that child can carry a translation itself (it has position channels) or the
    wrapper never moves. That passes the Bandai-Namco ground node ``joint_Root`` above
    ``Hips``, which is static in most of their clips but carries the translation in a few
    (``dash``, ``run_normal``, ``walk-back``), so all of them get ``Hips``; and it stops at the
    first joint the body branches from (CMU's ``Hips``).

    Parameters
    ----------
    motion : Motion
    override : str, optional
        A joint name to use instead of detecting one.

    Returns
    -------
    int
        Joint index.

    Raises
    ------
    StylecompError
        If ``override`` names no joint of the skeleton.
    """
    sk = motion.skeleton
    if override is not None:
        if override not in sk:
            few = ", ".join(sk.names[:6]) + (", ..." if sk.num_joints > 6 else "")
            raise StylecompError(f"no joint named {override!r} for the translation joint; joints are {few}")
        return sk.index(override)
    static = None
    joint = 0
    while len(kids := sk.children(joint)) == 1:
        child = int(kids[0])
        if not sk.has_positions(child):
            if static is None:  # computed only for skeletons that need it
                static = (
                    _static_joints(forward_kinematics(motion)[0])
                    if motion.num_frames
                    else np.ones(sk.num_joints, bool)
                )
            if not static[joint]:
                break
        joint = child
    return joint


def ancestors(skeleton: Skeleton, joint: int) -> list[int]:
    """The joints above ``joint``, root first."""
    chain = []
    j = skeleton.parents[joint]
    while j >= 0:
        chain.append(int(j))
        j = skeleton.parents[j]
    return chain[::-1]


# ----------------------------------------------------------------------------- facing

_LEFT = (
    re.compile(r"left", re.I),
    re.compile(r"^L(?=[A-Z0-9_.\- ])"),
    re.compile(r"^l(?=[_.\- ])"),
    re.compile(r"(?<=[_.\- ])[Ll]$"),
)
_RIGHT = (
    re.compile(r"right", re.I),
    re.compile(r"^R(?=[A-Z0-9_.\- ])"),
    re.compile(r"^r(?=[_.\- ])"),
    re.compile(r"(?<=[_.\- ])[Rr]$"),
)


def _side_stem(name: str, patterns) -> str | None:
    """The name with its side marker replaced by ``#``, or None if it has none."""
    for pat in patterns:
        stem, n = pat.subn("#", name, count=1)
        if n:
            return stem
    return None


def side_pairs(skeleton: Skeleton, joints=None) -> list[tuple[int, int]]:
    """Left/right joint pairs told apart by their names, e.g. ``LeftHip``/``RightHip``,
    ``UpperLeg_L``/``UpperLeg_R``, ``LHipJoint``/``RHipJoint``.

    Parameters
    ----------
    skeleton : Skeleton
    joints : iterable of int, optional
        Restrict the search to these joints.

    Returns
    -------
    list of (left, right) joint indices, shallowest first.
    """
    joints = range(skeleton.num_joints) if joints is None else joints
    lefts, rights = {}, {}
    for j in joints:
        name = skeleton.names[j]
        left, right = _side_stem(name, _LEFT), _side_stem(name, _RIGHT)
        if left is not None and right is None:
            lefts[left] = j
        elif right is not None and left is None:
            rights[right] = j
    depth = skeleton.depth()
    pairs = [(lefts[s], rights[s]) for s in lefts if s in rights]
    return sorted(pairs, key=lambda lr: (max(depth[lr[0]], depth[lr[1]]), lr))


def _descendants(skeleton: Skeleton, joint: int) -> list[int]:
    inside = np.zeros(skeleton.num_joints, bool)
    inside[joint] = True
    for i in range(joint + 1, skeleton.num_joints):
        inside[i] = inside[skeleton.parents[i]]
    inside[joint] = False
    return list(np.flatnonzero(inside))


def _local_lateral(
    skeleton: Skeleton, joint: int, positions: np.ndarray, rotations: np.ndarray
) -> np.ndarray | None:
    """Right-to-left direction in ``joint``'s own frame, shape (3,), or None if unknown.

    Measured on the motion itself (mean over frames of the shallowest left/right pair below
    the joint, in the joint's frame) rather than on the rest pose, because a rest pose need
    not be upright (the Bandai-Namco one lies on its side) and zero-length bones such as
    CMU's ``LHipJoint`` put their own pair on top of each other. It only depends on the
    joints below ``joint``, so turning the whole clip leaves it unchanged.
    """
    depth = skeleton.depth()
    size = max(float(np.ptp(rest_positions(skeleton), axis=0).max()), 1e-12)
    inv = qconj(rotations[:, joint])
    best_depth, lateral = None, np.zeros(3)
    for left, right in side_pairs(skeleton, _descendants(skeleton, joint)):
        d = max(depth[left], depth[right])
        if best_depth is not None and d > best_depth:
            break
        v = qrot(inv, positions[:, left] - positions[:, right]).mean(axis=0)
        if np.linalg.norm(v) > 1e-6 * size:
            best_depth, lateral = d, lateral + v
    n = np.linalg.norm(lateral)
    return lateral / n if best_depth is not None and n > 0 else None


FK = tuple[np.ndarray, np.ndarray]


def facing_directions(
    motion: Motion, joint: int | None = None, up: UpAxis = "y", *, fk: FK | None = None
) -> np.ndarray:
    """The body's forward direction on every frame, in the ground plane, shape (F, 3).

    Not normalised; its length is near 1 when the body is upright. ``fk`` is
    ``forward_kinematics(motion)`` if the caller has it already.
    """
    a = _axis(up)
    j = find_translation_joint(motion) if joint is None else joint
    pos, rot = forward_kinematics(motion) if fk is None else fk
    lateral = _local_lateral(motion.skeleton, j, pos, rot)
    if lateral is None:
        # No left/right joints to go by: assume the joint's own frame faces the reference
        # forward axis (+Z for Y-up, as BVH rest poses do).
        forward_local = np.zeros(3)
        forward_local[(a + 1) % 3] = 1.0
        f = qrot(rot[:, j], forward_local)
    else:
        f = cross(qrot(rot[:, j], lateral), up_vector(up))
    f[:, a] = 0.0
    return f


def _smooth_angle(theta: np.ndarray, frames: int) -> np.ndarray:
    """Zero-phase moving average of a continuous angle over ``frames`` frames.

    A box filter run forwards and backwards (a triangle of ``2 * frames - 1`` taps) has
    zeros at the gait frequency when ``frames`` spans one cycle, so the pelvis's yaw swing
    vanishes. Each end is padded by point reflection about the centre and mean of its first
    (last) ``frames`` samples: that continues a steady turn straight through the end and a
    swing of that period in phase, so the end frames are smoothed as well as the middle
    (reflecting about the end sample itself leaves the end frames unsmoothed; a constant
    pad bends a turn). A clip shorter than two windows gets a window of half its length.
    """
    frames = min(frames, (len(theta) + 1) // 2)
    if frames < 2:
        return theta
    box = np.ones(frames) / frames
    kernel = np.convolve(box, box)
    k = np.arange(1, frames)  # pad samples, outwards from each end
    before = 2.0 * theta[:frames].mean() - theta[frames - 1 + k]
    after = 2.0 * theta[-frames:].mean() - theta[len(theta) - frames - k]
    padded = np.concatenate([before[::-1], theta, after])
    return np.convolve(padded, kernel, mode="valid")


def heading(
    motion: Motion,
    joint: int | None = None,
    up: UpAxis = "y",
    smooth_seconds: float | None = 1.0,
    *,
    fk: FK | None = None,
) -> np.ndarray:
    """The facing angle about the up axis on every frame, radians, shape (F,).

    Parameters
    ----------
    motion : Motion
    joint : int, optional
        The translation joint; detected when omitted.
    up : {"x", "y", "z"}
    smooth_seconds : float or None
        Width of the zero-phase smoothing window, seconds: one gait cycle (about a second)
        removes the pelvis's swing from step to step. ``None`` or 0 keeps the raw angle.
    fk : (positions, rotations), optional
        ``forward_kinematics(motion)``, if the caller has it already.

    Returns
    -------
    ndarray of shape (F,)
        Continuous (unwrapped) angle; 0 faces the reference forward axis (module docstring).
    """
    a = _axis(up)
    if smooth_seconds is not None and not smooth_seconds >= 0:
        raise StylecompError(
            f"heading smoothing must be a non-negative number of seconds, got {smooth_seconds}"
        )
    if motion.num_frames == 0:
        return np.zeros(0)
    f = facing_directions(motion, joint, up, fk=fk)
    theta = np.unwrap(np.arctan2(f[:, (a + 2) % 3], f[:, (a + 1) % 3]))
    if smooth_seconds:
        n = int(round(smooth_seconds / motion.frame_time))
        theta = _smooth_angle(theta, n)
    return theta


_heading = heading


def ground_path(
    motion: Motion, joint: int | None = None, up: UpAxis = "y", *, fk: FK | None = None
) -> np.ndarray:
    """World position of the translation joint with the up component zeroed, shape (F, 3).

    ``fk`` is ``forward_kinematics(motion)`` if the caller has it already.
    """
    a = _axis(up)
    j = find_translation_joint(motion) if joint is None else joint
    path = (forward_kinematics(motion) if fk is None else fk)[0][:, j].copy()
    path[:, a] = 0.0
    return path


def body_height(motion: Motion, up: UpAxis = "y") -> float:
    """Height of the character in file units.

    The extent along the up axis of the first frame's joints and End Sites (the rest pose
    when the motion has no frames). It is a scale for tolerances and thresholds, not an
    anthropometric measurement.
    """
    a = _axis(up)
    if motion.num_frames == 0:
        return float(np.ptp(rest_positions(motion.skeleton)[:, a]))
    first = motion[:1]
    pos, rot = forward_kinematics(first)
    points = np.concatenate([pos, end_site_positions(first, pos, rot)], axis=1)
    return float(np.ptp(points[0, :, a]))


# ------------------------------------------------------------------ remove / restore


def _move_joint(
    motion: Motion,
    at: FK,
    joint: int,
    turn: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
    above_rot: np.ndarray,
    above_trans: np.ndarray,
) -> Motion:
    """Move ``joint`` (and so the body under it) rigidly in world space on every frame.

    Its new world position is ``turn * (p + before) + after`` and its world rotation
    ``turn * R`` (``turn`` (F, 4), ``before`` and ``after`` (F, 3)); the joints above it take
    the local tracks ``above_rot`` (F, A, 4) and ``above_trans`` (F, A, 3), and the joint's own
    local translation and rotation are solved under them. ``at`` is the joint's own world
    position (F, 3) and rotation (F, 4) in the motion: nothing else of its FK is needed.
    """
    pos, rot = at
    new_pos = qrot(turn, pos + before) + after
    new_rot = qmul(turn, rot)
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    chain = ancestors(motion.skeleton, joint)
    if chain:
        rotations[:, chain] = above_rot
        translations[:, chain] = above_trans
        parent_pos, parent_rot = translations[:, chain[0]], rotations[:, chain[0]]
        for a in chain[1:]:
            parent_pos = parent_pos + qrot(parent_rot, translations[:, a])
            parent_rot = qmul(parent_rot, rotations[:, a])
        inv = qconj(qnormalize(parent_rot))
        new_pos = qrot(inv, new_pos - parent_pos)
        new_rot = qmul(inv, new_rot)
    rotations[:, joint] = unroll_quaternions(new_rot)
    translations[:, joint] = new_pos
    return motion.with_arrays(rotations, translations)


def remove_root_motion(
    motion: Motion,
    joint: int | None = None,
    up: UpAxis = "y",
    heading: bool = True,
    smooth_seconds: float | None = 1.0,
    *,
    fk: FK | None = None,
) -> tuple[Motion, RootMotion]:
    """Move the clip to the origin of the ground plane, facing the reference forward axis.

    The translation joint's ground position becomes the origin on every frame (its height
    stays in the data, so a crouch stays a crouch) and the whole body turns by minus the
    *smoothed* heading, so the step-to-step swing of the pelvis stays in the motion. Joints
    above the translation joint (a ground node) are set to their rest offset and no
    rotation, so they are static and the same in every clip, even in clips whose ground
    node carried part of the translation; their tracks are kept in the returned
    :class:`RootMotion`. Only those joints and the translation joint change.

    Parameters
    ----------
    motion : Motion
    joint : int, optional
        The translation joint; detected when omitted.
    up : {"x", "y", "z"}
    heading : bool
        Also remove the heading; if False only the ground path is removed.
    smooth_seconds : float or None
        Heading smoothing window (see :func:`heading`).
    fk : (positions, rotations), optional
        ``forward_kinematics(motion)``, if the caller has it already.

    Returns
    -------
    Motion
        The motion in place, same skeleton and timeline.
    RootMotion
        What was removed, for :func:`restore_root_motion`.
    """
    fk = forward_kinematics(motion) if fk is None else fk
    root = measure_root_motion(motion, joint, up, heading, smooth_seconds, fk=fk)
    j, chain, f = root.joint, ancestors(motion.skeleton, root.joint), motion.num_frames
    rest_rot = np.broadcast_to(IDENTITY, (f, len(chain), 4))
    rest_trans = np.broadcast_to(motion.skeleton.offsets[chain], (f, len(chain), 3))
    turn = qfrom_axis_angle(up_vector(up), -root.heading)
    at = (fk[0][:, j], fk[1][:, j])
    return _move_joint(motion, at, j, turn, -root.path, np.zeros_like(root.path), rest_rot, rest_trans), root


def measure_root_motion(
    motion: Motion,
    joint: int | None = None,
    up: UpAxis = "y",
    heading: bool = True,
    smooth_seconds: float | None = 1.0,
    *,
    fk: FK | None = None,
) -> RootMotion:
    """What :func:`remove_root_motion` removes (same parameters), without moving the motion.

    For a caller that needs only the root motion, or only root-removed points
    (:func:`to_root_frame`): it saves building the root-removed motion.
    """
    j = find_translation_joint(motion) if joint is None else int(joint)
    fk = forward_kinematics(motion) if fk is None else fk
    path = ground_path(motion, j, up, fk=fk)
    # The parameter ``heading`` shadows the function of that name here.
    angle = _heading(motion, j, up, smooth_seconds, fk=fk) if heading else np.zeros(motion.num_frames)
    chain = ancestors(motion.skeleton, j)
    return RootMotion(
        path, angle, j, up, motion.rotations[:, chain].copy(), motion.translations[:, chain].copy()
    )


def restore_root_motion(motion: Motion, root: RootMotion) -> Motion:
    """Give a motion in place (as :func:`remove_root_motion` leaves it) a ground path and heading.

    Typically the base clip's, after an edit on the same timeline: the translation joint is
    turned by ``root.heading`` about the up axis and moved by ``root.path``, and the joints
    above it get their recorded tracks back.

    Raises
    ------
    StylecompError
        If the frame counts or the joints above the translation joint differ.
    """
    if motion.num_frames != root.num_frames:
        raise StylecompError(
            f"cannot restore a root motion of {root.num_frames} frames "
            f"onto a motion of {motion.num_frames} frames"
        )
    assert root.ancestor_rotations is not None and root.ancestor_translations is not None  # __post_init__
    if len(ancestors(motion.skeleton, root.joint)) != root.ancestor_rotations.shape[1]:
        raise StylecompError(
            "the root motion was recorded on a skeleton with other joints above the translation joint"
        )
    turn = qfrom_axis_angle(up_vector(root.up), root.heading)
    pos, rot = joint_positions(motion, [root.joint])
    return _move_joint(
        motion,
        (pos[:, 0], rot[:, 0]),
        root.joint,
        turn,
        np.zeros_like(root.path),
        root.path,
        root.ancestor_rotations,
        root.ancestor_translations,
    )


def _turn_about_up(v: np.ndarray, angle: np.ndarray, up: UpAxis) -> np.ndarray:
    """Vectors (F, P, 3) turned by ``angle`` (F,) radians about the up axis, right-handed.

    A turn about a coordinate axis mixes only the two other coordinates; written out, it is
    several times cheaper than a general quaternion rotation of every point.
    """
    a = _axis(up)
    u, w = (a + 1) % 3, (a + 2) % 3  # the turn takes u towards w
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    out = np.empty(v.shape)
    out[..., a] = v[..., a]
    out[..., u] = c * v[..., u] - s * v[..., w]
    out[..., w] = s * v[..., u] + c * v[..., w]
    return out


def to_root_frame(points: np.ndarray, root: RootMotion, out: np.ndarray | None = None) -> np.ndarray:
    """Points (F, P, 3) moved as :func:`remove_root_motion` moves the translation joint's
    subtree: ``turn * (p - path)`` on each frame, ``turn`` the heading undone; into ``out``
    (which may be ``points`` itself) when given."""
    out = np.empty(points.shape) if out is None else out
    for start in range(0, len(points), 4096):  # blocks that stay in cache: twice as fast
        f = slice(start, start + 4096)
        out[f] = _turn_about_up(points[f] - root.path[f, None], -root.heading[f], root.up)
    return out


def _inside(sk: Skeleton, joint: int, end_sites: bool) -> np.ndarray:
    """Which points (joints, then End Sites if ``end_sites``) lie in ``joint``'s subtree."""
    inside = np.zeros(sk.num_joints, bool)
    inside[joint] = True
    for i in range(joint + 1, sk.num_joints):
        inside[i] = inside[sk.parents[i]]
    return np.concatenate([inside, inside[sk.end_parents]]) if end_sites else inside


def in_place_points(
    in_place: Motion | Skeleton, root: RootMotion, points: np.ndarray, overwrite: bool = False
) -> np.ndarray:
    """World points of a root-removed motion, from the points of the motion it came from.

    :func:`remove_root_motion` moves the translation joint's subtree rigidly (``turn * (p -
    path)`` on each frame), so the subtree's points follow from the original ones without a
    second forward kinematics pass, which on a long take costs as much as the removal itself.
    The joints above the translation joint rest at their offsets; any other joint outside its
    subtree is computed on ``in_place``.

    Parameters
    ----------
    in_place : Motion or Skeleton
        ``remove_root_motion(motion, ...)[0]``, or just the skeleton when every joint outside
        the translation joint's subtree is above it (then the root-removed motion, two copies
        of the clip, need not be built: :func:`measure_root_motion` gives ``root``).
    root : RootMotion
        What was removed.
    points : ndarray of shape (F, J, 3) or (F, J + E, 3)
        ``world_positions(motion)`` of the original motion, End Sites appended or not.
    overwrite : bool
        Write the result into ``points`` (a long take's points are tens of megabytes).

    Returns
    -------
    ndarray, shape of ``points``
        ``world_positions(in_place)`` likewise, equal up to rounding.

    Raises
    ------
    ValueError
        Given a skeleton with joints outside the subtree that are not above it.
    """
    sk = in_place if isinstance(in_place, Skeleton) else in_place.skeleton
    j = sk.num_joints
    outside = np.flatnonzero(~_inside(sk, root.joint, points.shape[1] > j))
    joints, ends = outside[outside < j], outside[outside >= j] - j
    at_rest = len(ends) == 0 and set(ancestors(sk, root.joint)).issuperset(joints.tolist())
    if isinstance(in_place, Skeleton) and not at_rest:
        raise ValueError("joints outside the translation joint's subtree need the root-removed motion")
    out = to_root_frame(points, root, out=points if overwrite else None)
    if at_rest:
        out[:, joints] = rest_positions(sk)[joints]  # remove_root_motion rests them
    else:
        assert not isinstance(in_place, Skeleton)  # refused above
        pos, rot = joint_positions(in_place, np.concatenate([joints, sk.end_parents[ends]]))
        n = len(joints)
        out[:, joints] = pos[:, :n]
        out[:, j + ends] = pos[:, n:] + qrot(rot[:, n:], sk.end_offsets[ends])
    return out
