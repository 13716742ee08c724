"""Legs, foot contacts and foot pinning.

A transfer changes the pose under the base's own ground path, so a foot that the base keeps
planted may slide in the result. Post-processing finds where the base's feet are planted and
pins the result's feet there with analytic two-bone leg IK, blended in and out over a few
frames, so the result slides no more than the base does.

Glossary
--------
leg
    hip, knee and ankle joints (the two bones whose rotations the IK changes) and the toe
    joint when the skeleton has one, found from the motion itself (:func:`find_legs`).
contact point
    the ankle and the toe of each leg; each has its own contact intervals.
contact
    a frame on which a point is low (within a fraction of the body height of its own lowest
    height in the clip) and slow (horizontal speed below a fraction of the body height per
    second). Two thresholds give hysteresis: a contact starts below the strict ones and lasts
    while the point stays below the loose ones; contacts shorter than ``min_seconds`` are
    dropped.
pin
    a foot is planted while its ankle or its toe is; during such a contact the result's foot
    follows the base's foot plus a constant offset (the mean difference of the ankles over that
    contact), so it moves exactly as the base's does (heel strike, roll, toe-off) while keeping
    the style's posture; around it the pin is blended in and out.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
from scipy import ndimage

from .errors import StylecompError
from .kinematics import forward_kinematics, joint_positions
from .motion import Motion, unroll_quaternions
from .quat import (
    cross,
    qbetween,
    qconj,
    qfrom_axis_angle,
    qmul,
    qrot,
    rows_cross,
    rows_dot,
    rows_from_axis_angle,
    rows_local,
    rows_mul,
    rows_norm,
    rows_turn,
    rows_turned,
    rows_unit,
)
from .trajectory import UP_AXES, facing_directions, side_pairs
from .vocabulary import Up

Side = Literal["left", "right"]

# Thresholds as fractions of the body height (heights) and body heights per second (speeds).
ENTER_HEIGHT, STAY_HEIGHT = 0.04, 0.06
ENTER_SPEED, STAY_SPEED = 0.25, 0.40
MIN_CONTACT_SECONDS = 0.1
# Gaps in a contact up to this long are closed (mocap jitter crossing a threshold).
MAX_GAP_SECONDS = 0.05
# Pins are blended in and out over this long on either side of a contact. A tenth of a
# second turned the knees quickly enough to read as a pop (up to three times the base's
# energy above 6 Hz at the knees on Bandai-Namco walks; benchmarks/bench_feet.py).
BLEND_SECONDS = 0.2
# A pin further from the hip than this fraction of the leg's length lowers the hips.
_REACH = 0.995
# The least pin weight the hips' rise is worked out for (_root_rise): a rise divided by a
# weight near zero would be unbounded for a row whose target is its own ankle anyway.
_MIN_RISE_WEIGHT = 0.2
# Frames used to find the legs (evenly spread over the clip).
_LEG_FRAMES = 64
# A bone shorter than this fraction of the body height is zero-length (CMU's LHipJoint).
_ZERO_BONE = 1e-3
# The two legs must branch at least this fraction of the body height above the lowest foot.
_BRANCH_HEIGHT = 0.3


@dataclass(frozen=True)
class Leg:
    """The joints of one leg.

    Attributes
    ----------
    side : {"left", "right"}
    top : int
        The first joint of the leg's own subtree (its subtree is the whole leg).
    hip, knee, ankle : int
        The joints at the hip, the knee and the ankle; the IK turns ``hip`` and ``knee``.
    toe : int or None
        The joint at the ball of the foot, when the skeleton has one.
    """

    side: Side
    top: int
    hip: int
    knee: int
    ankle: int
    toe: int | None


def _sample(motion: Motion) -> Motion:
    step = max(1, motion.num_frames // _LEG_FRAMES)
    return motion[::step]


def _ancestors(parents: np.ndarray, joint: int) -> list[int]:
    """``joint`` and its ancestors, from the joint up to the root."""
    out = [joint]
    while parents[out[-1]] >= 0:
        out.append(int(parents[out[-1]]))
    return out


def find_legs(motion: Motion, up: Up = "y") -> tuple[Leg, Leg]:
    """The left and the right leg of a clip.

    The feet are the two lowest leaf joints (mean height over the clip) whose chains branch
    well above the ground; each leg's hip, knee, ankle and toe are the last joints with
    length on the chain from the branch down to its foot (zero-length bones such as CMU's
    ``LHipJoint`` are looked through). Left and right come from the joint names
    (:func:`stylecomp.core.trajectory.side_pairs`), else from the body's facing direction.

    Raises
    ------
    StylecompError
        When the skeleton has no two legs of at least three joints.
    """
    sk = motion.skeleton
    if motion.num_frames == 0:
        raise StylecompError("cannot find the legs of an empty clip")
    sample = _sample(motion)
    pos, _ = forward_kinematics(sample)
    u = UP_AXES[up]
    height = pos[..., u].mean(axis=0)
    body = max(float(np.ptp(height)), 1e-9)
    leaves = [j for j in range(sk.num_joints) if len(sk.children(j)) == 0]
    leaves.sort(key=lambda j: height[j])
    if len(leaves) < 2:
        raise StylecompError("the skeleton has no two legs (fewer than two leaf joints)")
    first = leaves[0]
    chain_first = _ancestors(sk.parents, first)
    second = branch = None
    for leaf in leaves[1:]:
        common = next((j for j in _ancestors(sk.parents, leaf) if j in chain_first), None)
        if common is not None and height[common] - height[first] >= _BRANCH_HEIGHT * body:
            second, branch = leaf, common
            break
    if second is None:
        raise StylecompError("cannot find two legs: no two low leaf joints branch from the body")
    assert branch is not None  # found with the second leg
    lengths = np.linalg.norm(pos - pos[:, np.maximum(sk.parents, 0)], axis=-1).mean(axis=0)
    legs = [_leg(sk.parents, foot, branch, lengths > _ZERO_BONE * body, sk.names) for foot in (first, second)]
    return _order_sides(motion, legs, up)


def _leg(parents, foot: int, branch: int, has_length: np.ndarray, names) -> dict:
    chain = _ancestors(parents, foot)
    chain = chain[: chain.index(branch)][::-1]  # from below the branch down to the foot
    joints = [j for j in chain if has_length[j]]
    if len(joints) < 3:
        raise StylecompError(f"the leg ending in {names[foot]!r} has fewer than three bones")
    if len(joints) >= 4:
        hip, knee, ankle, toe = joints[-4:]
    else:
        (hip, knee, ankle), toe = joints, None
    return {"top": chain[0], "hip": hip, "knee": knee, "ankle": ankle, "toe": toe}


def _order_sides(motion: Motion, legs: list[dict], up: Up) -> tuple[Leg, Leg]:
    """Label the two legs left and right: by name, or by which side of the body they are on."""
    sk = motion.skeleton
    one, two = legs
    pairs = set(side_pairs(sk))
    for key in ("hip", "knee", "ankle", "toe", "top"):
        a, b = one[key], two[key]
        if (a, b) in pairs:
            return Leg("left", **one), Leg("right", **two)
        if (b, a) in pairs:
            return Leg("left", **two), Leg("right", **one)
    # No names to go by: the left hip is on the left of the facing direction.
    sample = _sample(motion)
    pos, _ = forward_kinematics(sample)
    up_vec = np.eye(3)[UP_AXES[up]]
    forward = facing_directions(sample, up=up)
    lateral = cross(np.broadcast_to(up_vec, forward.shape), forward)
    side = np.mean(np.sum((pos[:, one["hip"]] - pos[:, two["hip"]]) * lateral, axis=-1))
    if side >= 0:
        return Leg("left", **one), Leg("right", **two)
    return Leg("left", **two), Leg("right", **one)


# ============================================================================ contacts
@dataclass
class Contacts:
    """Where the feet of a clip are planted.

    Attributes
    ----------
    legs : tuple of Leg
        The left and the right leg.
    points : ndarray of int, shape (n,)
        Joint index of every contact point: each leg's ankle, then its toe when it has one.
    leg : ndarray of int, shape (n,)
        Which leg (0 left, 1 right) each point belongs to.
    is_toe : ndarray of bool, shape (n,)
    mask : ndarray of bool, shape (F, n)
        True while the point is planted.
    positions : ndarray of shape (F, n, 3)
        World positions of the points in the clip the contacts were found in (file units).
    body_height : float
        The scale the thresholds were relative to (file units).
    up : {"x", "y", "z"}
        The up axis.
    """

    legs: tuple[Leg, Leg]
    points: np.ndarray
    leg: np.ndarray
    is_toe: np.ndarray
    mask: np.ndarray
    positions: np.ndarray
    body_height: float
    up: Up = "y"

    @property
    def fraction(self) -> np.ndarray:
        """Fraction of frames each point is planted, shape (n,)."""
        return self.mask.mean(axis=0) if len(self.mask) else np.zeros(len(self.points))


def _contact_points(legs: tuple[Leg, Leg]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    points, which, toe = [], [], []
    for i, leg in enumerate(legs):
        for joint, is_toe in ((leg.ankle, False), (leg.toe, True)):
            if joint is not None:
                points.append(joint)
                which.append(i)
                toe.append(is_toe)
    return np.array(points, dtype=np.intp), np.array(which, dtype=np.intp), np.array(toe, dtype=bool)


def horizontal_speed(positions: np.ndarray, frame_time: float, up: Up = "y") -> np.ndarray:
    """Speed in the ground plane of points (F, n, 3), file units per second, shape (F, n)."""
    if len(positions) < 2:
        return np.zeros(positions.shape[:2])
    flat = positions.copy()
    flat[..., UP_AXES[up]] = 0.0
    return np.linalg.norm(np.gradient(flat, frame_time, axis=0), axis=-1)


def detect_contacts(
    motion: Motion, up: Up = "y", legs: tuple[Leg, Leg] | None = None, body_height: float | None = None
) -> Contacts:
    """Find the frames on which each foot point is planted (module glossary).

    Parameters
    ----------
    motion : Motion
    up : {"x", "y", "z"}
    legs : tuple of Leg, optional
        From :func:`find_legs`; found when omitted.
    body_height : float, optional
        The scale of the thresholds (file units); measured when omitted.

    Returns
    -------
    Contacts
    """
    from .trajectory import body_height as measure_height

    legs = find_legs(motion, up) if legs is None else legs
    h = float(measure_height(motion, up=up)) if body_height is None else float(body_height)
    h = max(h, 1e-9)
    points, which, toe = _contact_points(legs)
    p, _ = joint_positions(motion, points)  # only the legs' chains
    height = p[..., UP_AXES[up]]
    floor = np.percentile(height, 5, axis=0) if len(height) else np.zeros(len(points))
    above = (height - floor) / h
    speed = (
        ndimage.gaussian_filter1d(horizontal_speed(p, motion.frame_time, up), 1.0, axis=0) / h
        if len(p) > 2
        else horizontal_speed(p, motion.frame_time, up) / h
    )
    enter = (above < ENTER_HEIGHT) & (speed < ENTER_SPEED)
    stay = (above < STAY_HEIGHT) & (speed < STAY_SPEED)
    mask = (
        np.stack([_hysteresis(enter[:, i], stay[:, i], motion.fps) for i in range(len(points))], axis=1)
        if len(points)
        else np.zeros((motion.num_frames, 0), bool)
    )
    return Contacts(legs, points, which, toe, mask.reshape(motion.num_frames, len(points)), p, h, up)


def _hysteresis(enter: np.ndarray, stay: np.ndarray, fps: float) -> np.ndarray:
    """Runs of ``stay`` that contain an ``enter`` frame, gaps closed, short runs dropped."""
    gap = int(round(MAX_GAP_SECONDS * fps))
    if gap > 0 and len(stay) > 2 * gap:
        closed = ndimage.binary_closing(stay, structure=np.ones(2 * gap + 1, bool))
        # binary_closing erodes the clip's ends; they keep their own values.
        closed[:gap], closed[-gap:] = stay[:gap], stay[-gap:]
        stay = closed | stay
    labels, n = ndimage.label(stay)
    if n == 0:
        return np.zeros_like(stay)
    hit = np.zeros(n + 1, bool)
    hit[np.unique(labels[enter & stay])] = True
    hit[0] = False
    sizes = np.bincount(labels, minlength=n + 1)
    hit &= sizes >= max(1, int(round(MIN_CONTACT_SECONDS * fps)))
    return hit[labels]


# ============================================================================ pinning
@dataclass
class FootPlan:
    """What pinning needs from the base, computed once per transfer.

    A foot is planted while its ankle or its toe is (the union of their contacts), and it is
    pinned as a rigid whole: during a contact the result's foot follows the base's foot moved
    by a constant offset, so heel strike, roll and toe-off stay as the base has them.

    Attributes
    ----------
    contacts : Contacts
        The base's contacts.
    weight : ndarray of shape (F, 2)
        Pin weight of each foot (left, right) per frame: 1 while planted, easing to 0 outside.
    interval : ndarray of int, shape (F, 2)
        The contact each frame's pin refers to (the nearest one), -1 where the weight is 0.
    planted : ndarray of bool, shape (F, 2)
        The feet's contacts (ankle or toe planted).
    n_intervals : int
        Number of contacts of both feet (``interval`` indexes them).
    root : int or None
        The joint lowered where a leg is too short to reach its pin (the translation joint);
        None never lowers it.
    ramp : int
        Blend length in frames.
    other : ndarray of int, shape (F, 2), optional
        Between two contacts of a foot whose blends meet, the other one (-1 elsewhere): the
        pin's offset there moves from the one contact's to the next's (``mix``) instead of
        jumping between them where the nearest contact changes.
    mix : ndarray of shape (F, 2), optional
        The share of ``other``'s offset in the pin's (0 where ``other`` is -1).
    """

    contacts: Contacts
    weight: np.ndarray
    interval: np.ndarray
    planted: np.ndarray
    n_intervals: int
    root: int | None = None
    ramp: int = 1
    other: np.ndarray | None = None
    mix: np.ndarray | None = None

    @cached_property
    def pinned_rows(self) -> _PinRows:
        """Both feet's pinned frames as one list of rows (:class:`_PinRows`), gathered once.

        Everything in it follows from the plan alone, so the slider, which pins the same
        plan on every move, gathers it once; a plan is not changed in place (a stretch of it
        is a new plan, :func:`dataclasses.replace`), so it is never stale."""
        return _PinRows.of(self)


@dataclass(frozen=True)
class _PinRows:
    """A foot plan's pinned (frame, foot) pairs, the left foot's frames then the right's, and
    what pinning reads of the plan on them.

    Pinning works on both legs in one pass over these rows, on component-major arrays ((3, N)
    vectors, (4, N) quaternions: :mod:`stylecomp.core.quat`'s ``rows_*``): on the slider path
    each of its array operations on a few hundred rows costs more in numpy's call overhead and
    strided reads than in arithmetic, so the two legs pinned together cost little more than
    one did alone.

    Attributes
    ----------
    frame, foot : ndarray of int, shape (N,)
        The frame and the foot (the plan's weight column) of every row: the frames where
        the foot's pin weight is above zero.
    hip, knee, ankle : ndarray of int, shape (N,)
        The row's leg's joints.
    points : ndarray of int, shape (N, 6)
        The joints whose positions pinning reads on the row: its leg's hip, knee, ankle and
        toe (the ankle again where the leg has no toe: the foot's direction is then a zero
        vector, which adds nothing to the knee's hinge), and the left and the right hip (the
        body's lateral axis).
    weight : ndarray of shape (N,)
        The pin weight.
    contact : ndarray of int, shape (N,)
        The contact the row's pin refers to.
    base_ankle : ndarray of shape (3, N)
        The base's ankle (the footprint's ankle before the offset).
    toe_rows : slice or ndarray of int
        The rows whose foot turns so its toe meets a pin (its leg's toe is a contact point);
        ``slice(None)`` where every row's does.
    base_toe : ndarray of shape (3, T)
        The base's toe on those rows.
    between, other, mix : ndarray, shape (M,)
        Rows between two contacts whose blends meet, the other contact and its share of
        the offset (:attr:`FootPlan.other`, :attr:`FootPlan.mix`).
    on_frame, on_ankle, on_contact : ndarray of int, shape (P,)
        The planted frames of each foot, its ankle and their contact (the offsets are means
        over them).
    on_base : ndarray of shape (P, 3)
        The base's ankle there.
    on_count : ndarray of shape (n_intervals, 1)
        The planted frames of every contact (at least 1).
    """

    frame: np.ndarray
    foot: np.ndarray
    hip: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray
    points: np.ndarray
    weight: np.ndarray
    contact: np.ndarray
    base_ankle: np.ndarray
    toe_rows: slice | np.ndarray
    base_toe: np.ndarray
    between: np.ndarray
    other: np.ndarray
    mix: np.ndarray
    on_frame: np.ndarray
    on_ankle: np.ndarray
    on_contact: np.ndarray
    on_base: np.ndarray
    on_count: np.ndarray

    @classmethod
    def of(cls, plan: FootPlan) -> _PinRows:
        c = plan.contacts
        legs, points = c.legs, c.points.tolist()
        rows = [np.flatnonzero(plan.weight[:, i] > 0) for i in range(plan.weight.shape[1])]
        frame = np.concatenate(rows)
        foot = np.repeat(np.arange(len(rows)), [len(r) for r in rows])

        def per_row(values) -> np.ndarray:  # one value per leg, spread over its rows
            return np.asarray(values, dtype=np.intp)[foot]

        toe_point = [
            points.index(leg.toe) if leg.toe is not None and leg.toe in points else -1 for leg in legs
        ]
        has_toe = per_row(toe_point) >= 0
        toe_rows: slice | np.ndarray = slice(None) if has_toe.all() else np.flatnonzero(has_toe)
        ankle_point = np.array([points.index(leg.ankle) for leg in legs], dtype=np.intp)
        hip, knee, ankle = (per_row([getattr(leg, j) for leg in legs]) for j in ("hip", "knee", "ankle"))
        toe = per_row([leg.ankle if leg.toe is None else leg.toe for leg in legs])
        sides = np.broadcast_to(np.array([legs[0].hip, legs[1].hip], dtype=np.intp), (len(frame), 2))
        other = np.full(len(frame), -1, dtype=np.intp) if plan.other is None else plan.other[frame, foot]
        between = np.flatnonzero(other >= 0)
        on_foot, on_frame = np.nonzero(plan.planted.T)  # foot by foot, frames ascending
        on_contact = plan.interval[on_frame, on_foot]
        count = np.bincount(on_contact, minlength=plan.n_intervals)[:, None]
        return cls(
            frame=frame,
            foot=foot,
            hip=hip,
            knee=knee,
            ankle=ankle,
            points=np.column_stack([hip, knee, ankle, toe, sides]),
            weight=plan.weight[frame, foot],
            contact=plan.interval[frame, foot],
            base_ankle=np.ascontiguousarray(c.positions[frame, ankle_point[foot]].T),
            toe_rows=toe_rows,
            base_toe=np.ascontiguousarray(c.positions[frame[toe_rows], per_row(toe_point)[toe_rows]].T),
            between=between,
            other=other[between],
            mix=np.zeros(0) if plan.mix is None else plan.mix[frame[between], foot[between]],
            on_frame=on_frame,
            on_ankle=np.array([leg.ankle for leg in legs], dtype=np.intp)[on_foot],
            on_contact=on_contact,
            on_base=c.positions[on_frame, ankle_point[on_foot]],
            on_count=np.maximum(count, 1).astype(np.float64),
        )


def plan_feet(
    contacts: Contacts, frame_time: float, blend_seconds: float = BLEND_SECONDS, root: int | None = None
) -> FootPlan:
    """Pin weights and contact ids of every frame from a clip's contacts.

    ``root`` is the joint to lower where a leg cannot reach its pin (the translation joint).
    """
    f = len(contacts.mask)
    planted = (
        np.stack([contacts.mask[:, contacts.leg == i].any(axis=1) for i in range(2)], axis=1)
        if f
        else np.zeros((0, 2), bool)
    )
    ramp = max(1, int(round(blend_seconds / frame_time)))
    weight = np.zeros((f, 2))
    interval = np.full((f, 2), -1, dtype=np.intp)
    other = np.full((f, 2), -1, dtype=np.intp)
    mix = np.zeros((f, 2))
    frames = np.arange(f)
    count = 0
    for i in range(2):
        labels, k = ndimage.label(planted[:, i])
        if k == 0:
            continue
        # Distance to the nearest planted frame and which contact that is.
        dist, idx = ndimage.distance_transform_edt(~planted[:, i], return_indices=True)
        near = labels[idx[0]]
        # Fully pinned one frame beyond the contact, so a velocity taken across its first or
        # last frame (a central difference) sees the pin on both sides.
        w = np.clip(1.0 - np.maximum(dist - 1.0, 0.0) / (ramp + 1), 0.0, 1.0)
        w = w * w * (3.0 - 2.0 * w)  # smoothstep: no kink where the blend starts
        weight[:, i] = w
        interval[:, i] = np.where(w > 0, near - 1 + count, -1)
        # Between two contacts whose blends meet (a step's swing shorter than two blends: 0.4 s)
        # the nearest contact changes half way, and with it the pin's offset, by as much as the
        # result's feet sit differently from the base's on the two steps: a jump of the pin
        # mid-swing (the ankles' jerk 14 times the base's on CMU 131). The offset moves from
        # the one contact's to the next's instead, smoothly across the gap.
        on = planted[:, i]
        last = np.maximum.accumulate(np.where(on, frames, -1))
        following = np.minimum.accumulate(np.where(on, frames, f)[::-1])[::-1]
        gap = ~on & (last >= 0) & (following < f) & (w > 0)
        if np.any(gap):
            # Each contact's own offset holds one frame beyond it, as its pin's weight does.
            s_ = np.clip(
                (frames[gap] - last[gap] - 1.0) / np.maximum(following[gap] - last[gap] - 2.0, 1.0), 0.0, 1.0
            )
            s_ = s_ * s_ * (3.0 - 2.0 * s_)  # the share of the next contact's offset
            before, after = labels[last[gap]] - 1 + count, labels[following[gap]] - 1 + count
            nearest = interval[gap, i]
            other[gap, i] = np.where(nearest == before, after, before)
            mix[gap, i] = np.where(nearest == before, s_, 1.0 - s_)
        count += k
    return FootPlan(contacts, weight, interval, planted, count, root, ramp, other, mix)


def pin_feet(
    motion: Motion, plan: FootPlan, keep: np.ndarray | None = None, fold: np.ndarray | None = None
) -> Motion:
    """Pin the feet of ``motion`` (the result, on the base's timeline) where the base's are.

    During each base contact of a foot the result's ankle and toe follow the base's plus the
    mean offset of the result's ankle from the base's over that contact. The leg reaches the
    ankle's pin by analytic two-bone IK (hip and knee; the knee's bend plane is the result's
    own where its knee is bent forwards, else across the leg towards the body's front and the
    toes: :func:`two_bone_ik`'s ``hinge``) and the foot turns so the toe meets its pin;
    outside contacts the pin is blended out and the foot keeps the result's orientation.

    ``keep`` (n_intervals,), in [0, 1], is the share of each contact's offset kept (1 where
    omitted): 0 puts the foot on the base's own footprint. Any share keeps the foot still
    through its contact; :class:`stylecomp.core.joints.PlantedLegs` takes less of the
    offset where the leg cannot reach the result's footprint within its bend limits.

    ``fold`` (2,), radians, is the most each foot's knee may bend: where a pinned leg's hip
    sits so near its pin that its knee would fold further, the hips rise until it does not
    (no further than the other pinned leg still reaches), as they come down where a leg cannot
    reach (:func:`_root_drop`).

    Returns
    -------
    Motion
        A new motion; only the legs' hip, knee and ankle rotations change, and only on frames
        with a pin weight above zero.
    """
    c = plan.contacts
    if plan.n_intervals == 0 or not np.any(plan.weight > 0):
        return motion
    rows = plan.pinned_rows
    pos, rot = _legs_kinematics(motion, c.legs)
    offset = _offsets(pos, rows, plan.n_intervals, keep)
    pin = rows.base_ankle + offset  # where each pinned row's ankle goes at full weight
    # The legs' points on the pinned rows (rows.points), component-major (3, 6, N).
    at = np.ascontiguousarray(pos[rows.frame[:, None], rows.points].transpose(2, 1, 0))
    translations = motion.translations
    if plan.root is not None:
        drop = _root_drop(at, plan, pin, fold)
        if drop is not None:
            u = UP_AXES[c.up]
            translations = _lower(motion, rot, plan.root, drop, u)
            at = at - drop[rows.frame] * np.eye(3)[u][:, None, None]
    rotations = motion.rotations.copy()
    _pin_legs(rotations, at, rot, motion.skeleton.parents, rows, pin, offset, c.up)
    changed = [j for leg in c.legs for j in (leg.hip, leg.knee, leg.ankle)]
    rotations[:, changed] = unroll_quaternions(rotations[:, changed])  # only these were solved
    return motion.with_arrays(rotations=rotations, translations=translations)


def _root_drop(
    at: np.ndarray, plan: FootPlan, pin: np.ndarray, fold: np.ndarray | None = None
) -> np.ndarray | None:
    """How far to lower the root on each frame so both legs reach their pins, (F,) or None;
    negative where it rises so that no pinned knee folds past ``fold`` (see :func:`pin_feet`).

    A style can lengthen the legs' reach beyond what the bones allow (higher hips over the
    base's footprints); lowering the hips there (Kovar et al.'s footskate cleanup does the
    same) keeps the feet planted. A crouching style given to a clip with longer steps does the
    opposite: hips as low as the crouch's over footprints as far apart as the base's fold the
    planted knees past anything either clip does (a CMU walk given the bundled run's style: 12
    degrees past); raising them there unfolds the knees and leaves the feet where they are.
    Reaching comes first: the hips rise only as far as every pinned leg still reaches, and
    not on frames that need them lowered. Smoothed over the blend length so it eases in and out.
    ``at`` (3, 6, N) are the legs' points on the plan's pinned rows (``_PinRows.points``),
    ``pin`` (3, N) where each row puts its ankle at full weight.
    """
    rows = plan.pinned_rows
    u = UP_AXES[plan.contacts.up]
    hip, knee, ankle = at[:, 0], at[:, 1], at[:, 2]
    goal = ankle + rows.weight * (pin - ankle)
    thigh, shin = rows_norm(knee - hip), rows_norm(ankle - knee)
    reach = _REACH * (thigh + shin)
    v = goal - hip
    # Smallest drop d with |v + d up| = reach; where none exists, the lowest the hip can go.
    vu = v[u]
    length2 = rows_dot(v, v)
    disc = vu**2 - (length2 - reach**2)
    need = np.where(disc >= 0, -vu - np.sqrt(np.maximum(disc, 0.0)), -vu)
    drop = np.zeros(len(plan.weight))
    # The larger of the two legs' drops on every frame.
    np.maximum.at(drop, rows.frame, np.where(length2 > reach**2, np.maximum(need, 0.0), 0.0))
    r = plan.ramp
    out = np.zeros(len(plan.weight))
    if np.any(drop > 0):
        wide = ndimage.maximum_filter1d(drop, 2 * r + 1, mode="nearest")
        out = ndimage.gaussian_filter1d(wide, max(r / 2.0, 0.5), mode="nearest")
    # The rise is worked out from the hips as lowered: the drop is eased over the frames
    # around a leg that needs it, and a knee folded there (a crouch exaggerated, the other
    # foot planted far out) folds further for it. Lowering the root by D gains a row's hip
    # w D on its target, as rising loses it (_root_rise). Worked out from the hips before
    # the drop instead, CMU 131_02 given 131_01's style at amount 2 rose 0.2 where the eased
    # drop had lowered it 2.4, and a planted knee folded 21 degrees past both clips.
    if fold is not None and np.any(out > 0):
        v = v.copy()
        v[u] += rows.weight * out[rows.frame]
        vu, length2 = v[u], rows_dot(v, v)
    rise = _root_rise(plan, rows, v, vu, length2, reach, thigh, shin, fold, drop)
    if not np.any(drop > 0) and rise is None:
        return None
    if rise is not None:
        # The rise is eased in and out the same way; it never lifts a frame past the height
        # at which one of its pinned legs would stop reaching (the bound is taken before
        # smoothing, so the smoothed rise, which is at most the widened one, keeps to it).
        wide_rise = ndimage.maximum_filter1d(rise, 2 * r + 1, mode="nearest")
        eased = ndimage.gaussian_filter1d(wide_rise, max(r / 2.0, 0.5), mode="nearest")
        out = out - np.minimum(eased, _rise_bound(plan, rows, v, vu, length2, reach))
    return out


def _root_rise(plan, rows, v, vu, length2, reach, thigh, shin, fold, drop) -> np.ndarray | None:
    """Per frame, how far the hips must rise so that no pinned knee bends past ``fold``, (F,)
    (0 where the hips are lowered instead); None where no frame needs it."""
    if fold is None:
        return None
    limit = np.asarray(fold, dtype=np.float64)[rows.foot]
    # The hip-to-ankle distance at which the knee bends by its limit (law of cosines).
    least2 = thigh**2 + shin**2 + 2.0 * thigh * shin * np.cos(limit)
    short = (length2 < least2) & (rows.weight > 0)
    if not np.any(short):
        return None
    # Raising the root raises the whole leg, and a row's target (its ankle blended towards
    # the pin by the weight w) with it by (1 - w) of the rise: the hip gains w h on it. The
    # smallest rise h with |v - w h up| = least (the weight held off zero: where it is small
    # the target is the leg's own ankle, as far from the hip as the leg's own pose has it).
    w = np.maximum(rows.weight, _MIN_RISE_WEIGHT)
    need = (vu + np.sqrt(np.maximum(vu**2 - (length2 - least2), 0.0))) / w
    rise = np.zeros(len(plan.weight))
    np.maximum.at(rise, rows.frame[short], np.maximum(need[short], 0.0))
    rise[drop > 0] = 0.0
    return rise if np.any(rise > 0) else None


def _rise_bound(plan, rows, v, vu, length2, reach) -> np.ndarray:
    """Per frame, the most the hips may rise with every pinned leg still reaching, (F,)."""
    # Largest h with |v - w h up| <= reach (the hip gains w h on the row's target, as in
    # _root_rise): w h = vu + sqrt(vu^2 - |v|^2 + reach^2).
    disc = vu**2 - (length2 - reach**2)
    w = np.maximum(rows.weight, _MIN_RISE_WEIGHT)
    most = np.where(disc >= 0, (vu + np.sqrt(np.maximum(disc, 0.0))) / w, 0.0)
    bound = np.full(len(plan.weight), np.inf)  # frames with no foot pinned: no bound
    np.minimum.at(bound, rows.frame, np.maximum(most, 0.0))
    return bound


def _lower(motion: Motion, rot: np.ndarray, joint: int, drop: np.ndarray, u: int) -> np.ndarray:
    """Translations with ``joint`` moved down by ``drop`` (F,) in world space."""
    world = np.zeros((len(drop), 3))
    world[:, u] = -drop
    parent = motion.skeleton.parents[joint]
    local = qrot(qconj(rot[:, parent]), world) if parent >= 0 else world
    translations = motion.translations.copy()
    translations[:, joint] += local
    return translations


def _legs_kinematics(motion: Motion, legs: tuple[Leg, Leg]) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations (F, J, 3), (F, J, 4) of the legs and the joints above them.

    Forward kinematics restricted to the chains from the root down to the toes: on the
    slider path the other two thirds of the skeleton would be computed for nothing. Entries
    of other joints are left zero.
    """
    sk = motion.skeleton
    needed = np.zeros(sk.num_joints, dtype=bool)
    for leg in legs:
        for j in _ancestors(sk.parents, leg.toe if leg.toe is not None else leg.ankle):
            needed[j] = True
    f = motion.num_frames
    pos = np.zeros((f, sk.num_joints, 3))
    rot = np.zeros((f, sk.num_joints, 4))
    joints = np.flatnonzero(needed)
    pos[:, joints], rot[:, joints] = joint_positions(motion, joints)
    return pos, rot


def _offsets(pos: np.ndarray, rows: _PinRows, n_intervals: int, keep: np.ndarray | None = None) -> np.ndarray:
    """Per pinned row, the mean of (current - base) ankle positions over its contact, (3, N),
    times ``keep`` (n_intervals,) of that contact where given; ``pos`` (F, J, 3) are the
    current joint positions. Between two contacts whose blends meet, the mix of both means."""
    sums = np.zeros((n_intervals, 3))
    np.add.at(sums, rows.on_contact, pos[rows.on_frame, rows.on_ankle] - rows.on_base)
    means = sums / rows.on_count
    if keep is not None:
        means = means * keep[:, None]
    means = means.T
    out = means[:, rows.contact]
    if len(rows.between):
        m = rows.mix
        out[:, rows.between] = (1.0 - m) * out[:, rows.between] + m * means[:, rows.other]
    return out


def _pin_legs(rotations, at, rot, parents, rows: _PinRows, pin, offset, up: Up) -> None:
    """Two-bone IK of both legs on the frames they are pinned (``rows``), writing local
    rotations in place. ``at`` (3, 6, N) are the legs' points there (``_PinRows.points``),
    ``pin`` (3, N) where each row's ankle goes at full weight, the base's ankle plus
    ``offset``, its contact's offset (the toe's pin has it too)."""
    f, w = rows.frame, rows.weight
    a, b, ankle, toe = at[:, 0], at[:, 1], at[:, 2], at[:, 3]
    target = ankle + w * (pin - ankle)
    side = at[:, 4] - at[:, 5]
    hinge = _knee_hinge(a, ankle, toe, side, up)
    r_hip, r_knee = _two_bone_rows(a, b, ankle, target, hinge)
    hip_w, knee_w = (np.ascontiguousarray(rot[f, j].T) for j in (rows.hip, rows.knee))
    ankle_w = np.ascontiguousarray(rot[f, rows.ankle].T)
    t = rows.toe_rows
    if rows.base_toe.shape[1]:  # some leg's toe is a contact point: the foot turns to its pin
        foot = toe[:, t] - ankle[:, t]
        new_ankle = (
            a[:, t]
            + rows_turn(r_hip[:, t], b[:, t] - a[:, t])
            + rows_turn(r_knee[:, t], ankle[:, t] - b[:, t])
        )
        pin_toe = rows.base_toe + offset[:, t]
        toe_goal = new_ankle + foot + w[t] * (pin_toe - new_ankle - foot)
        ankle_w[:, t] = rows_turned(foot, toe_goal - new_ankle, ankle_w[:, t])
    # World rotations, then the local ones under each joint's (turned) parent. Where the
    # parent is the IK's joint above (hip to knee to ankle, on every rig so far), its new
    # world rotation is the one just found.
    hip_w, knee_w = rows_mul(r_hip, hip_w), rows_mul(r_knee, knee_w)
    _set_local(rotations, rot, parents, f, rows.hip, hip_w, None, None)
    _set_local(rotations, rot, parents, f, rows.knee, knee_w, r_hip, (rows.hip, hip_w))
    _set_local(rotations, rot, parents, f, rows.ankle, ankle_w, r_knee, (rows.knee, knee_w))


def _set_local(rotations, rot, parents, frames, joints, world, r_parent, above) -> None:
    """Write the local rotations that give ``joints`` (one per frame of ``frames``) world
    rotations ``world`` (4, N).

    ``r_parent`` (4, N) is the world rotation the IK applied to each joint's parent (and
    every joint between it and the IK joint above), None when the parent is unchanged;
    ``above`` that IK joint and its new world rotation, used where it is the parent. A leg's
    joints always have a parent (the legs branch below the body).
    """
    parent = parents[joints]
    if above is not None and np.array_equal(parent, above[0]):
        parent_w = above[1]
    else:
        parent_w = np.ascontiguousarray(rot[frames, parent].T)
        if r_parent is not None:
            parent_w = rows_mul(r_parent, parent_w)
    rotations[frames, joints] = rows_local(parent_w, world).T


def two_bone_ik(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    target: np.ndarray,
    side_axis: np.ndarray,
    hinge: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World rotations that bring the ankle of a hip-knee-ankle chain onto a target.

    The knee bends in the plane the chain already lies in (the result's own knee is the
    pole), to the anatomical side (``side_axis``, or ``hinge``); the law of cosines gives the
    hip and knee angles for the target distance, then the whole chain swings about the hip
    onto the target. A target out of reach is
    approached as closely as the bone lengths allow.

    Parameters
    ----------
    a, b, c : ndarray of shape (N, 3)
        World positions of hip, knee and ankle.
    target : ndarray of shape (N, 3)
        Wanted ankle positions.
    side_axis : ndarray of shape (N, 3)
        The axis a correctly bent chain turns about from thigh to shin,
        ``cross(ankle - hip, knee - hip)`` for a knee bent forward: the body's right-pointing
        lateral axis. Without ``hinge`` the knee always bends to that side, and about it where
        the chain is straight (its plane undefined).
    hinge : ndarray of shape (N, 3), optional
        The knee's flexion axis in world space: the shin turns positively about it as the
        knee flexes (``thigh x shin`` of a knee bent forwards). Given, the knee bends in the
        chain's plane where the chain is bent forwards about it, and about the hinge where it
        is straight or bent backwards (its plane then says nothing, or the wrong way: a leg
        extrapolated past straight was folded backwards by 80 degrees), blending the two
        continuously (the pins use it).

    Returns
    -------
    r_hip, r_knee : ndarray of shape (N, 4)
        World rotations to apply: the hip's new world rotation is ``r_hip * hip``, the knee's
        ``r_knee * knee`` (``r_knee`` includes ``r_hip``).
    """
    if hinge is not None:
        r_hip, r_knee = _two_bone_rows(*(np.ascontiguousarray(v.T) for v in (a, b, c, target, hinge)))
        return r_hip.T, r_knee.T
    ab, bc, ac, at = b - a, c - b, c - a, target - a
    l1 = np.linalg.norm(ab, axis=-1)
    l2 = np.linalg.norm(bc, axis=-1)
    eps = 1e-6 * (l1 + l2)
    reach = np.clip(np.linalg.norm(at, axis=-1), np.abs(l1 - l2) + eps, l1 + l2 - eps)
    axis = cross(ac, ab)
    norm = np.linalg.norm(axis, axis=-1)
    straight = norm <= 1e-6 * l1 * np.maximum(np.linalg.norm(ac, axis=-1), eps)
    side = side_axis / np.maximum(np.linalg.norm(side_axis, axis=-1, keepdims=True), 1e-12)
    # A knee bends one way. A chain bent backwards (a nearly straight leg whose knee a
    # style's mixed pose put a little behind the hip-ankle line) would be bent further the
    # wrong way in its own plane: on Bandai-Namco transfers 59 frames of the walk pairs'
    # results had a knee 3 degrees or more backwards, against none in any input, and where
    # the foot was pinned the knee swung through the leg (its jerk 8 times the base's). Such
    # a chain is bent in the same plane to the other side: the axis reversed and its angles
    # measured through straight (the thigh on the far side of the hip-ankle line, the knee's
    # interior angle beyond a half turn), which agrees with the unmirrored solve where the
    # chain is straight.
    backwards = ~straight & (np.sum(axis * side, axis=-1) < 0.0)
    axis = np.where(straight[:, None], side, np.where(backwards[:, None], -axis, axis))
    axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    hip_now = np.where(backwards, -1.0, 1.0) * _angle(ac, ab)
    knee_now = _angle(-ab, bc)
    knee_now = np.where(backwards, 2.0 * np.pi - knee_now, knee_now)
    hip_want = np.arccos(np.clip((l2**2 - l1**2 - reach**2) / (-2.0 * l1 * reach), -1.0, 1.0))
    knee_want = np.arccos(np.clip((reach**2 - l1**2 - l2**2) / (-2.0 * l1 * l2), -1.0, 1.0))
    r0 = qfrom_axis_angle(axis, hip_want - hip_now)
    r1 = qfrom_axis_angle(axis, knee_want - knee_now)
    # After bending, the ankle lies on the old hip-ankle line at distance ``reach``.
    c1 = qrot(r0, ab) + qrot(qmul(r0, r1), bc)
    swing = qbetween(c1, at)
    r_hip = qmul(swing, r0)
    return r_hip, qmul(r_hip, r1)


# Below this sine of the knee's bend the chain's own plane gives way to the hinge (about 6
# degrees): the blend of the two axes is continuous, so the knee turns no faster.
_PLANE_TRUST = 0.1


def _two_bone_rows(a, b, c, target, hinge) -> tuple[np.ndarray, np.ndarray]:
    """:func:`two_bone_ik` about a known knee hinge, on component-major rows: positions and
    the hinge (3, N), the world rotations to apply (4, N).

    The knee bends in the chain's own plane where the chain is bent forwards about the
    hinge; where it is about straight its plane says nothing, and where it is bent backwards
    (past straight) the wrong thing: the hinge (across the thigh) takes over, continuously.
    Where the shin then lies too far off the hinge's plane to reach (seldom), the chain's own
    plane, turned forwards."""
    ab, bc, ac, at = b - a, c - b, c - a, target - a
    l1, l2 = rows_norm(ab), rows_norm(bc)
    eps = 1e-6 * (l1 + l2)
    reach = np.clip(rows_norm(at), np.abs(l1 - l2) + eps, l1 + l2 - eps)
    h = hinge - rows_dot(hinge, ab) * ab / np.maximum(l1 * l1, 1e-300)
    h /= np.maximum(rows_norm(h), 1e-300)
    # The chain's flexion axis, sized by the sine of its bend, less any backward part.
    bent = rows_cross(ab, bc)
    own = bent / np.maximum(l1 * l2, 1e-300)
    along = rows_dot(own, h)
    axis = rows_unit(own - np.minimum(along, 0.0) * h + _PLANE_TRUST * h)
    delta, ok = _knee_turn(ab, bc, bent, axis, l1, l2, reach)
    own *= np.where(along < 0.0, -1.0, 1.0)  # forwards, for the fallback below
    # Out of the blended axis's range (a shin off the hinge's plane at full reach): the
    # chain's own plane, where every reach is within range.
    if not np.all(ok):
        plane = rows_norm(own) > 1e-9
        swap = ~ok & plane
        axis[:, swap] = rows_unit(own[:, swap])
        delta[swap] = _knee_turn(
            ab[:, swap], bc[:, swap], bent[:, swap], axis[:, swap], l1[swap], l2[swap], reach[swap]
        )[0]
    r1 = rows_from_axis_angle(axis, delta)
    c1 = ab + rows_turn(r1, bc)
    # The hip turns about the axis so the ankle comes onto the old hip-ankle line (the leg's
    # plane kept), then swings onto the target.
    u = c1 - rows_dot(c1, axis) * axis
    v = ac - rows_dot(ac, axis) * axis
    r0 = rows_from_axis_angle(axis, np.arctan2(rows_dot(rows_cross(u, v), axis), rows_dot(u, v)))
    r_hip = rows_turned(rows_turn(r0, c1), at, r0)
    return r_hip, rows_mul(r_hip, r1)


def _knee_turn(ab, bc, bent, axis, l1, l2, reach) -> tuple[np.ndarray, np.ndarray]:
    """The turn of the shin about ``axis`` that puts the ankle ``reach`` from the hip, the
    knee then bent forwards about the axis; and where that reach was within range.
    Component-major rows; ``bent`` is ``ab x bc``.

    ``|ab + R(delta) bc|^2 = reach^2`` is ``ab . R(delta) bc = (reach^2 - l1^2 - l2^2) / 2``,
    with ``ab . R(delta) bc = p + rho cos(delta - psi)`` (bc split along and across the axis)."""
    par = rows_dot(bc, axis) * axis
    perp = bc - par
    p = rows_dot(ab, par)
    x, y = rows_dot(ab, perp), rows_dot(ab, rows_cross(axis, perp))
    rho, psi = np.hypot(x, y), np.arctan2(y, x)
    ratio = (0.5 * (reach**2 - l1**2 - l2**2) - p) / np.maximum(rho, 1e-300)
    gap = np.arccos(np.clip(ratio, -1.0, 1.0))
    # Of the two solutions psi +- gap, the one that leaves the knee bent forwards about the
    # axis (in (0, pi)); where both do, the smaller turn.
    now = np.arctan2(rows_dot(bent, axis), rows_dot(ab, bc))
    options = (np.stack([psi + gap, psi - gap]) + np.pi) % (2.0 * np.pi) - np.pi
    after = (now + options + np.pi) % (2.0 * np.pi) - np.pi
    pick = np.argmax(np.where(after >= 0.0, 10.0, 0.0) - np.abs(options), axis=0)
    return np.where(pick == 0, options[0], options[1]), np.abs(ratio) <= 1.0 + 1e-12


def _knee_hinge(
    hip: np.ndarray, ankle: np.ndarray, toe: np.ndarray, lateral: np.ndarray, up: Up
) -> np.ndarray:
    """The axis a leg's knee flexes about (world, component-major (3, n)), from its hip,
    ankle and toe positions (3, n) and the body's lateral axis: across the hip-ankle line,
    with the knee towards the body's front and the toes (a knee goes over its foot). A leg
    without a toe gives its ankle as ``toe`` (the foot's direction, a zero vector, then adds
    nothing).

    Taken from where the body and the foot face, not from the thigh's own frame: a style's
    thigh may turn about itself (positions do not see it, a retargeted clip's twist differs)
    while its knee turns back, and the thigh's frame then says nothing about the knee."""
    line = rows_unit(ankle - hip)
    forward = rows_unit(rows_cross(lateral, np.eye(3)[UP_AXES[up]][:, None]))
    forward = forward + rows_unit(toe - ankle)
    across = forward - rows_dot(forward, line) * line
    return rows_cross(rows_unit(across), line)


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    nu = np.linalg.norm(u, axis=-1)
    nv = np.linalg.norm(v, axis=-1)
    cos = np.sum(u * v, axis=-1) / np.maximum(nu * nv, 1e-300)
    return np.arccos(np.clip(cos, -1.0, 1.0))
