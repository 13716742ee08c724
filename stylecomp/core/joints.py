"""Keeping a points transfer's joints within what the two clips do.

The points representation edits joint positions and solves rotations from them
(:func:`stylecomp.core.ik.positions_to_rotations`). A few components describe the body's
large movements well, but they do not move a 3 cm finger rigidly with its hand: the change
they give a finger's two ends differs by about as much as the finger is long, and a bone
aimed along that difference turns by any angle (fingers folded back on themselves at an
amount of 0.05). Two things keep the joints in range:

* **Rotations from the same components for short bones.** Each joint's local rotation
  (as a rotation vector about its mean over both clips) is regressed on the decomposition's
  sources; the chosen components' change of those sources gives the joint's rotational
  change, exactly as ``PA(u^s e_s)`` gives the positions' (eq. 5 on rotations that ride along
  with the components instead of taking part in ICA). The solve trusts the aimed rotation in
  proportion to the squared bone length (``w = L^2 / (L^2 + L0^2)``, an inverse-variance
  weight: an aim's angular error is a position error over ``L``) and this rotation
  otherwise, so fingers, hands and toes curl as the style curls them and move with their
  hands as the style moves those.
* **Bend limits from the two clips.** No joint bends (the angle between its bone and its
  longest child bone, :mod:`stylecomp.core.bends`) past the largest bend it has in either
  clip by more than a margin it approaches smoothly: 8 degrees up to amount 1, growing with
  the amount beyond (an exaggeration may exaggerate, in proportion). Planted legs too
  (:class:`PlantedLegs`): they swivel about the hip-ankle line, and where that is not
  enough the footprint moves towards the base's own, the foot still standing still.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from scipy import ndimage

from .bends import bend_plan, joint_bends
from .contacts import pin_feet
from .decompose import StyleDecomposition
from .ik import JointGuide, zero_length_joints
from .kinematics import point_parents
from .motion import Motion, unroll_quaternions
from .postprocess import lowpass
from .quat import cross, qconj, qfrom_axis_angle, qmul, qrot, unit
from .trajectory import body_height
from .transfer import interpolate_rows
from .vocabulary import Up

# The bone length, as a fraction of the body height, at which positions and the components'
# rotations count equally: 4 % is 7 cm on a 1.75 m body (a finger is 2-4 cm, a hand 8-10 cm
# to the knuckles, a forearm 25-28 cm: weights about 0.2, 0.6 and 0.98).
TRUST_FRACTION = 0.04
# Degrees past the inputs' largest bend that a joint approaches at amounts up to 1.
BEND_MARGIN = 8.0


def bend_limits(motions: Sequence[Motion], translation_joint: int | None = None) -> np.ndarray:
    """The largest bend of every joint over ``motions`` (degrees, (J,); NaN where unmeasured).

    A joint is measured where :func:`stylecomp.core.bends.bend_plan` of the first motion
    measures it and at least one motion gives its two bones length.
    """
    first = motions[0]
    plan = bend_plan(first, translation_joint)
    largest = np.full(first.skeleton.num_joints, np.nan)
    with np.errstate(all="ignore"):
        values = [joint_bends(m, plan) for m in motions if m.num_frames]
        if values and len(plan.joints):
            stacked = np.concatenate(values, axis=0)
            seen = np.isfinite(stacked).any(axis=0)
            largest[plan.joints[seen]] = np.nanmax(stacked[:, seen], axis=0)
    return largest


def bend_margin(amount: float) -> float:
    """Degrees past the inputs' largest bend a joint may approach at ``amount``."""
    return BEND_MARGIN * max(1.0, abs(float(amount)))


class RotationChange:
    """The local rotations that a points transfer's components carry, for every joint.

    Parameters
    ----------
    decomp : StyleDecomposition
        Fitted (any representation; this reads its sources and its two motions).
    components : sequence of int
        The style components.
    clip : {"a", "b"}
        The base clip.
    style_time : ndarray of shape (F_base,), optional
        For a transfer, the style clip's frame at every base frame (the warp); None scales
        the base's own components (``X + (f - 1) PA(u^s e_s)``, :class:`LiveScale`).
    fps : float
    cutoff_hz : float or None
        The low-pass of the change, the same as the positions'.
    guided : ndarray of bool, shape (J,)
        Joints whose rotations are used (the others: the translation joint and above).
    external : (Motion, ndarray of shape (F, c)), optional
        A base the decomposition was not fitted on (:class:`~stylecomp.core.pipeline.LiveApply`)
        and the chosen sources' change it gets, frame by frame; ``clip`` and ``style_time`` are
        then not used.
    change : ndarray of shape (F_base, c), optional
        For a transfer, the chosen sources' change the positions get
        (:func:`stylecomp.core.transfer.source_change`: components that carry the gait cycle
        keep the base's), used instead of the style's sources at ``style_time`` frame for
        frame. The rotations must follow the positions' rule: a cyclic component's rotations
        replaced frame for frame would give the short bones the style's steps (and its held
        frames under DTW) while the long bones keep the base's.
    fixed : ndarray of bool, shape (J,), optional
        Joints whose rotations do not change (:func:`fixed_joints`): they keep the base's.
    """

    def __init__(
        self,
        decomp: StyleDecomposition,
        components: Sequence[int],
        clip: Literal["a", "b"],
        style_time: np.ndarray | None,
        cutoff_hz: float | None,
        guided: np.ndarray,
        external: tuple[Motion, np.ndarray] | None = None,
        change: np.ndarray | None = None,
        fixed: np.ndarray | None = None,
    ) -> None:
        a, b = decomp.motion_a_, decomp.motion_b_
        joints = np.flatnonzero(guided)
        self.joints = joints
        qa, qb = unroll_quaternions(a.rotations[:, joints]), unroll_quaternions(b.rotations[:, joints])
        # One side of the sphere for both clips, joint by joint, then the mean rotation.
        qb[np.einsum("fjc,jc->fj", qb, qa[0]) < 0] *= -1.0 if len(qa) else 1.0
        both = np.concatenate([qa, qb], axis=0)
        both[np.einsum("fjc,jc->fj", both, both[0]) < 0] *= -1.0
        mean = both.sum(axis=0)
        mean /= np.maximum(np.linalg.norm(mean, axis=-1, keepdims=True), 1e-300)
        self.mean = mean
        n = len(joints)
        logs = self._log(both).reshape(len(both), 3 * n)
        sources = np.concatenate([decomp.sources_a_, decomp.sources_b_], axis=0)
        centred = sources - sources.mean(axis=0)
        # Least squares by its normal equations (k x k): the sources are uncorrelated, so the
        # system is near diagonal. ``np.linalg.lstsq`` on these few hundred rows took 40 ms of
        # a busy machine's BLAS threads, about as much as the whole rest of a transfer.
        gram = np.einsum("fi,fj->ij", centred, centred)
        cross_ = np.einsum("fi,fc->ic", centred, logs - logs.mean(axis=0))
        coef = np.linalg.solve(gram + 1e-12 * np.trace(gram) * np.eye(len(gram)), cross_)  # (k, 3n)
        idx = decomp.components_index(components)
        if external is not None:
            base, change = external
            base_logs = self._log(unroll_quaternions(base.rotations[:, joints])).reshape(len(base), 3 * n)
            fps = base.fps
        else:
            base_rows = slice(0, len(qa)) if clip == "a" else slice(len(qa), len(both))
            base_logs = logs[base_rows]
            u_base = (decomp.sources_a_ if clip == "a" else decomp.sources_b_)[:, idx]
            if change is not None:
                change = np.asarray(change, dtype=np.float64)
            elif style_time is None:
                change = u_base
            else:
                u_style = (decomp.sources_b_ if clip == "a" else decomp.sources_a_)[:, idx]
                change = interpolate_rows(u_style, np.asarray(style_time, dtype=np.float64)) - u_base
            fps = (a if clip == "a" else b).fps
        delta = change @ coef[idx]
        delta, _ = lowpass(delta, fps, cutoff_hz)
        if fixed is not None and np.any(fixed[joints]):
            delta = np.asarray(delta).reshape(len(delta), n, 3).copy()
            delta[:, np.asarray(fixed, dtype=bool)[joints]] = 0.0
            delta = delta.reshape(len(delta), 3 * n)
        # Joint-major, as the solve reads them.
        self.base_log = np.ascontiguousarray(base_logs.reshape(-1, n, 3).transpose(1, 0, 2))
        self.delta_log = np.ascontiguousarray(np.asarray(delta).reshape(-1, n, 3).transpose(1, 0, 2))
        self.num_joints = a.skeleton.num_joints

    def _log(self, q: np.ndarray) -> np.ndarray:
        """Rotation vectors (..., n, 3) of ``mean^-1 q`` for quaternions ``q`` (..., n, 4)."""
        rel = qmul(qconj(self.mean), q)
        rel[rel[..., 3] < 0] *= -1.0
        s = np.sqrt(np.einsum("...c,...c->...", rel[..., :3], rel[..., :3]))
        angle = 2.0 * np.arctan2(s, rel[..., 3])
        return rel[..., :3] * (angle / np.where(s > 1e-12, s, 1.0) + np.where(s > 1e-12, 0.0, 2.0))[..., None]

    def rotations(self, t: float, frames: slice | None = None) -> np.ndarray:
        """Joint-major local rotations (J, F, 4) at amount ``t``: ``mean * exp(log_base + t *
        delta)`` for the guided joints; the rows of the others are left unset (the solve does
        not read them)."""
        rows = slice(None) if frames is None else frames
        logs = self.base_log[:, rows] + t * self.delta_log[:, rows]
        n, f = logs.shape[:2]
        # exp of the rotation vectors, then the mean times it: written out, as on the
        # slider path scipy's Rotation objects cost several times these few array operations.
        angle = np.sqrt(np.einsum("jfc,jfc->jf", logs, logs))
        step = np.empty((n, f, 4))
        step[..., :3] = (
            logs
            * (np.sin(0.5 * angle) / np.where(angle > 1e-12, angle, 1.0) + np.where(angle > 1e-12, 0.0, 0.5))[
                ..., None
            ]
        )
        step[..., 3] = np.cos(0.5 * angle)
        out = np.empty((self.num_joints, f, 4))
        out[self.joints] = qmul(self.mean[:, None], step)
        return out


def joint_guide(
    change: RotationChange, trust_length: np.ndarray, t: float, frames: slice | None = None
) -> JointGuide:
    """The :class:`~stylecomp.core.ik.JointGuide` of a transfer at amount ``t``."""
    return JointGuide(prior=change.rotations(t, frames), trust_length=trust_length)


class BendGuard:
    """Eases joints back where they bend past a limit, on a motion's local rotations.

    The bend of a joint depends only on its own local rotation and the offsets of its two
    bones (and the rotations of zero-length joints between it and its child bone), so every
    joint is limited on its own, all at once: the subtree below turns with it, keeping its
    own bends.

    Parameters
    ----------
    motion : Motion
        Gives the skeleton and the bone lengths (:func:`~stylecomp.core.bends.bend_plan`).
    limits : ndarray of shape (J,)
        Degrees: where easing starts, per joint (NaN: free), e.g. :func:`bend_limits`.
    translation_joint : int, optional
    """

    def __init__(self, motion: Motion, limits: np.ndarray, translation_joint: int | None = None) -> None:
        sk = motion.skeleton
        plan = bend_plan(motion, translation_joint)
        limits = np.asarray(limits, dtype=np.float64)
        keep = np.isfinite(limits[plan.joints])
        self.joints = plan.joints[keep]
        self.ends = plan.end[keep]
        self.limits = np.radians(limits[self.joints])
        parents = point_parents(sk)
        # The zero-length joints between each joint and its child bone's end, nearest first.
        self.chains = []
        for j, e in zip(self.joints, self.ends):
            chain, p = [], int(parents[e])
            while p != j:
                chain.append(p)
                p = int(parents[p])
            self.chains.append(chain[::-1])
        self.num_joints = sk.num_joints
        simple = np.array([not c for c in self.chains], dtype=bool)
        to_joint = self.ends < sk.num_joints
        # Child bones are gathered in three groups, so the slider path does no Python loop
        # over joints: to a child joint, to an End Site, through zero-length joints.
        self._to_joint = np.flatnonzero(simple & to_joint)
        self._to_end = np.flatnonzero(simple & ~to_joint)
        self._chained = np.flatnonzero(~simple)
        self._end_offsets = (
            sk.end_offsets[self.ends[self._to_end] - sk.num_joints] if len(self._to_end) else np.zeros((0, 3))
        )
        # Whether a limited joint lies on another's chain (then easing it moves that one's child).
        self._chains_eased = bool(set(self.joints.tolist()) & {z for c in self.chains for z in c})

    def apply(self, motion: Motion, margin_deg: float, fade: np.ndarray | None = None) -> Motion:
        """``motion`` with every limited joint's bend ``b`` above its limit ``M`` brought to
        ``M + margin * tanh((b - M) / margin)``, turning the child bone back in the plane of
        the two bones; joints within their limits keep their rotations exactly.

        ``fade`` (F, len(joints)), in [0, 1], scales each joint's easing on each frame: 0
        leaves the joint as it is (a leg whose foot is pinned there), 1 eases it fully."""
        return self.apply_measured(motion, margin_deg, fade)[0]

    def apply_measured(
        self, motion: Motion, margin_deg: float, fade: np.ndarray | None = None
    ) -> tuple[Motion, np.ndarray]:
        """:meth:`apply`, and the bends of the motion it returns (its :meth:`bends`, (F,
        len(joints))) without measuring it all again: only the eased joints' bends changed,
        and those are measured as :meth:`bends` measures them (the planted legs check every
        pinning they try this way)."""
        if len(self.joints) == 0 or motion.num_frames == 0:
            return motion, np.zeros((motion.num_frames, len(self.joints)))
        rot = motion.rotations
        own, child, d, n, sin, bend = self._measure(motion)
        over = bend > self.limits
        if not np.any(over):
            return motion, bend
        margin = np.radians(margin_deg)
        excess = (bend - self.limits)[over]
        back = excess - margin * np.tanh(excess / margin)
        if fade is not None:
            back = back * np.asarray(fade, dtype=np.float64)[over]
        axis = n[over]
        flat = sin[over] <= 1e-12 * np.linalg.norm(own[over], axis=-1) * np.linalg.norm(d[over], axis=-1)
        if np.any(flat):  # folded straight back: any axis across the bone
            a = own[over][flat]
            axis[flat] = cross(a, np.eye(3)[np.argmin(np.abs(a), axis=-1)])
        axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-300)
        q = rot[:, self.joints].copy()
        q[over] = qmul(qfrom_axis_angle(axis, -back), q[over])
        rotations = rot.copy()
        rotations[:, self.joints] = q
        eased = motion.with_arrays(rotations=rotations)
        if self._chains_eased:
            return eased, self.bends(eased)
        # A joint's bend reads its own rotation and its child bone (unchanged: no eased joint
        # lies on another's chain), so only the eased entries change.
        bend = bend.copy()
        d = qrot(q[over], child[over])
        n = cross(own[over], d)
        bend[over] = np.arctan2(np.sqrt(np.einsum("mc,mc->m", n, n)), np.einsum("mc,mc->m", own[over], d))
        return eased, bend

    def bends(self, motion: Motion) -> np.ndarray:
        """The bend of every limited joint on every frame, radians, (F, len(joints))."""
        if len(self.joints) == 0 or motion.num_frames == 0:
            return np.zeros((motion.num_frames, len(self.joints)))
        return self._measure(motion)[5]

    def _measure(self, motion: Motion):
        """Per frame and limited joint: its own bone, its child bone (in its own frame and as
        its parent sees it), their cross product, its length and the bend (radians)."""
        sk = motion.skeleton
        rot, trans = motion.rotations, motion.translations
        own = trans[:, self.joints]
        child = np.empty_like(own)
        child[:, self._to_joint] = trans[:, self.ends[self._to_joint]]
        child[:, self._to_end] = self._end_offsets
        for k in self._chained:
            e = self.ends[k]
            v = (
                trans[:, e]
                if e < self.num_joints
                else np.broadcast_to(sk.end_offsets[e - self.num_joints], own[:, k].shape)
            )
            for z in reversed(self.chains[k]):
                v = qrot(rot[:, z], v)
            child[:, k] = v
        d = qrot(rot[:, self.joints], child)
        n = cross(own, d)
        sin = np.sqrt(np.einsum("fkc,fkc->fk", n, n))
        bend = np.arctan2(sin, np.einsum("fkc,fkc->fk", own, d))
        return own, child, d, n, sin, bend


def fixed_joints(base: Motion, guided: np.ndarray, translation_joint: int) -> np.ndarray:
    """The pelvis's zero-length joints that the base never turns, (J,) bool: guided joints
    with no bone of their own hanging from ``translation_joint`` (or from another such
    joint) whose rotation is the same on every frame.

    A zero-length joint there (CMU's ``LHipJoint`` and ``RHipJoint``) only orients the bone
    from the hips' centre to one hip: turned, it bends the pelvis out of shape. A capture
    that never turns one holds the pelvis rigid, so the result keeps the base's rotation
    (rotations alone, no change). Solved from positions instead, each took up what the rest
    of the solve left over: a style put onto CMU's skeleton from another rig turns them by
    20-30 degrees (its hips' rotation is carried across the rigs' rest poses, its pelvis kept
    rigid in the world), an amount of 2 doubled that, CMU's pelvis bones swung apart and a
    planted hip or knee folded up to 27 degrees past both clips (``benchmarks/bench_joints.py
    --rig cross``, amount 2). Zero-length joints elsewhere (CMU's collars and palms) stay free:
    a style may shrug the shoulders or turn the hands of a base that holds them still, and
    fixing them too raised the CMU pair's jerk (``benchmarks/eval_styles.py``, 1.43 to 1.46
    of the base's) for no joint kept nearer the inputs."""
    sk = base.skeleton
    out = np.zeros(sk.num_joints, dtype=bool)
    if base.num_frames < 2:
        return out
    zero = zero_length_joints(base)  # the solve's own rule
    q = base.rotations
    q = q * np.where(np.einsum("fjc,jc->fj", q, q[0]) < 0, -1.0, 1.0)[..., None]
    still = np.ptp(q, axis=0).max(axis=-1) <= 1e-9
    rigid = np.asarray(guided, dtype=bool) & zero & still
    for j in range(sk.num_joints):  # parents come before their children
        p = int(sk.parents[j])
        out[j] = rigid[j] and p >= 0 and (p == translation_joint or out[p])
    return out


def trust_lengths(base: Motion, guided: np.ndarray, up: Up = "y", style: Motion | None = None) -> np.ndarray:
    """Per joint, the bone length at which positions and rotations count equally (file
    units): :data:`TRUST_FRACTION` of the body height where guided, 0 (positions only)
    elsewhere, and infinity (rotations only) for a joint whose End Site the two clips put at
    different distances: its End Site's positions then differ by the offsets, not by the
    style (one Bandai-Namco export has 10 cm heads, another puts the End Site at the joint)."""
    out = np.where(guided, TRUST_FRACTION * float(body_height(base, up=up)), 0.0)
    if style is not None:
        sk, other = base.skeleton, style.skeleton
        a, b = np.linalg.norm(sk.end_offsets, axis=-1), np.linalg.norm(other.end_offsets, axis=-1)
        if len(a) == len(b):
            differ = np.abs(a - b) > 0.1 * np.maximum(a, b)
            for parent in sk.end_parents[differ]:
                if guided[parent] and len(sk.children(parent)) == 0:
                    out[parent] = np.inf
    return out


class LegSwivel:
    """Keeps a planted leg's hip and ankle within their bend limits by turning the leg about
    the line from its hip to its ankle.

    Pinning (:func:`stylecomp.core.contacts.pin_feet`) fixes where a planted foot is and how
    it is turned (the base's footprint), and the hip and the ankle where the body puts them;
    the knee's bend follows from their distance. What remains free is the leg's swivel: the
    plane of thigh and shin may turn about the hip-to-ankle line without moving the foot or
    changing the knee's bend. The ankle's bend (shin against foot) and the hip's (pelvis
    against thigh) depend on it, so where a style's leg posture over the base's footprint
    would fold either past the inputs' largest bend (a shin tilted sideways over a flat foot),
    the leg swivels by the least angle that brings both to where :class:`BendGuard` would ease
    them (``M + m tanh((b - M) / m)``), in proportion to the pin's weight, by at most
    :data:`MAX_SWIVEL`, and keeps the other within its limit if it was (easing an ankle by
    folding the hip 21 degrees past, as it did, is no help); where no angle serves both, the
    one that leaves the smaller excess.
    The hip turns by the swivel and the ankle by its inverse, so the foot keeps its world
    rotation and position exactly.

    Parameters
    ----------
    motion : Motion
        Gives the skeleton and the bone lengths.
    legs : sequence of :class:`~stylecomp.core.contacts.Leg`
        In the order of the foot plan's weight columns.
    limits : ndarray of shape (J,)
        Degrees, per joint (:func:`bend_limits`).
    translation_joint : int, optional
    """

    #: The largest swivel (radians): further would turn a knee visibly out or in.
    MAX_SWIVEL = np.radians(45.0)

    def __init__(
        self, motion: Motion, legs, limits: np.ndarray, translation_joint: int | None = None
    ) -> None:
        sk = motion.skeleton
        plan = bend_plan(motion, translation_joint)
        where = {int(j): k for k, j in enumerate(plan.joints)}
        self.legs = []
        for column, leg in enumerate(legs):
            hip, knee, ankle = int(leg.hip), int(leg.knee), int(leg.ankle)
            if sk.parents[knee] != hip or sk.parents[ankle] != knee:
                continue
            k = where.get(ankle)
            child = None
            if k is not None and np.isfinite(limits[ankle]) and plan.start[k] == knee:
                end = int(plan.end[k])
                if end < sk.num_joints and sk.parents[end] == ankle:
                    child = ("joint", end)
                elif end >= sk.num_joints and sk.end_parents[end - sk.num_joints] == ankle:
                    child = ("end", end - sk.num_joints)
            k = where.get(hip)
            # The hip's own bone (from the pelvis) as the hip's parent sees it: its offset,
            # where that parent sits at the bone's start (itself, or a zero-length joint there).
            pelvis = False
            if k is not None and np.isfinite(limits[hip]) and plan.end[k] == knee:
                parent = int(sk.parents[hip])
                pelvis = parent == plan.start[k] or bool(np.allclose(motion.translations[:, parent], 0.0))
            if child is None and not pelvis:
                continue
            self.legs.append(
                (
                    column,
                    hip,
                    knee,
                    ankle,
                    child,
                    bool(pelvis),
                    float(np.radians(limits[ankle])),
                    float(np.radians(limits[hip])),
                )
            )
        self.end_offsets = sk.end_offsets
        # Legs measured alike (the same kind of child bone, the pelvis or not: on every rig
        # both legs) are swivelled together, in one pass over all their planted frames: on
        # the slider path each array operation here costs more in numpy's call overhead than
        # in arithmetic, so two legs in one pass cost little more than one.
        groups: dict[tuple, list[int]] = {}
        for i, (_, _, _, _, child, pelvis, _, _) in enumerate(self.legs):
            groups.setdefault((None if child is None else child[0], pelvis), []).append(i)
        self._groups = [_SwivelGroup([self.legs[i] for i in group]) for group in groups.values()]

    def apply(self, motion: Motion, margin_deg: float, weight: np.ndarray, smooth: float = 0.0) -> Motion:
        """``motion`` with each planted leg swivelled where its hip or ankle bends past its
        limit; ``weight`` (F, legs) the pins' weights (0: free, the leg is left as it is).

        ``smooth`` (frames) is the sigma of a Gaussian over the swivel angles, cut at 4
        sigma, after a maximum filter as wide (so the swivel reaches 8 sigma): where the least swivel that serves both joints changes which of them it
        serves it can change quickly (a run given a walk's style with ``--neutral``: jerk
        1.15 to 1.39 unsmoothed). The swivel then reaches the frames around, which it may:
        it never moves a foot."""
        if not self.legs or motion.num_frames == 0:
            return motion
        rot, trans = motion.rotations, motion.translations
        margin = np.radians(margin_deg)
        rotations = None
        for group in self._groups:
            # One row per (planted frame, leg), leg by leg.
            per_leg = [np.flatnonzero(weight[:, column] > 0) for column in group.column]
            which = np.repeat(np.arange(len(per_leg)), [len(f) for f in per_leg])
            frames = np.concatenate(per_leg)
            if not len(frames):
                continue
            phi = self._angles(rot, trans, frames, group, which, weight[frames, group.column[which]], margin)
            if phi is None:
                continue
            full = np.zeros((len(weight), len(group.column)))
            full[frames, which] = phi
            if smooth > 0:
                # Each sign widened by a maximum filter of the Gaussian's reach first (as the
                # hips' drop is, contacts._root_drop), so no frame swivels less than it needs.
                reach = int(4.0 * smooth + 0.5)
                parts = [
                    ndimage.maximum_filter1d(
                        np.maximum(sign * full, 0.0), 2 * reach + 1, axis=0, mode="nearest"
                    )
                    for sign in (1.0, -1.0)
                ]
                full = ndimage.gaussian_filter1d(
                    parts[0], smooth, axis=0, mode="nearest", truncate=4.0
                ) - ndimage.gaussian_filter1d(parts[1], smooth, axis=0, mode="nearest", truncate=4.0)
            frames, which = np.nonzero(full != 0.0)
            if not len(frames):
                continue
            phi = full[frames, which]
            hip, knee, ankle = group.hip[which], group.knee[which], group.ankle[which]
            if rotations is None:
                rotations = rot.copy()
            lh, lk, la = rotations[frames, hip], rot[frames, knee], rotations[frames, ankle]
            shin = trans[frames, ankle]
            line_knee = unit(qrot(qconj(lk), trans[frames, knee]) + shin)
            line_parent = unit(qrot(lh, trans[frames, knee] + qrot(lk, shin)))
            # Turning the leg by phi about the line: the hip's local rotation turns about the
            # line as its parent sees it, the ankle's by the inverse as the knee sees it.
            rotations[frames, hip] = qmul(qfrom_axis_angle(line_parent, phi), lh)
            rotations[frames, ankle] = qmul(qfrom_axis_angle(line_knee, -phi), la)
        return motion if rotations is None else motion.with_arrays(rotations=rotations)

    def _angles(self, rot, trans, frames, group: _SwivelGroup, which, w, margin) -> np.ndarray | None:
        """The least swivel (radians) of every row (``frames``, the leg ``which`` of ``group``,
        its pin weight ``w``), or None where no joint is past."""
        hip, knee, ankle = group.hip[which], group.knee[which], group.ankle[which]
        lh, lk, la = rot[frames, hip], rot[frames, knee], rot[frames, ankle]
        # (x, y, which line, limit, sign): the bend is the angle between R(sign phi) x and y.
        bends = []
        if group.child is not None:
            local = (
                trans[frames, group.child[which]]
                if group.child_kind == "joint"
                else self.end_offsets[group.child[which]]
            )
            # The shin turns by phi about the line, the foot stays.
            bends.append((trans[frames, ankle], qrot(la, local), "knee", group.ankle_limit[which], 1.0))
        if group.pelvis:
            # The thigh turns by phi, the pelvis stays: angle(R(-phi) pelvis, thigh).
            bends.append(
                (trans[frames, hip], qrot(lh, trans[frames, knee]), "parent", group.hip_limit[which], -1.0)
            )
        # Only frames where a joint is past need the arcs (most planted frames are within).
        need = np.zeros(len(frames), dtype=bool)
        for x, y, _, limit, _ in bends:
            cos = np.einsum("fc,fc->f", x, y)
            need |= np.arctan2(np.linalg.norm(cross(x, y), axis=-1), cos) > limit
        if not np.any(need):
            return None
        sub = np.flatnonzero(need)
        # Runs of frames in need, each within one leg (a run is numbered where it starts).
        start = need & np.concatenate([[True], ~need[:-1] | (which[1:] != which[:-1])])
        runs = np.cumsum(start) * need
        shin = trans[frames[sub], ankle[sub]]
        lines = {
            "knee": unit(qrot(qconj(lk[sub]), trans[frames[sub], knee[sub]]) + shin),
            "parent": unit(qrot(lh[sub], trans[frames[sub], knee[sub]] + qrot(lk[sub], shin))),
        }
        arcs = [
            _Arc(x[sub], y[sub], lines[line], limit[sub], margin, w[sub], sign)
            for x, y, line, limit, sign in bends
        ]
        active = np.any([arc.over for arc in arcs], axis=0)
        if not np.any(active):
            return None
        phi = np.zeros(len(frames))
        phi[sub] = np.where(active, _least_swivel(arcs, self.MAX_SWIVEL, active, runs[sub]), 0.0)
        return phi if np.any(phi) else None


class _SwivelGroup:
    """Legs a :class:`LegSwivel` measures alike, as arrays over the legs (one entry a leg):
    their weight columns, joints, child bones (joint or End Site indices, of one kind) and
    limits (radians)."""

    def __init__(self, legs: list[tuple]) -> None:
        column, hip, knee, ankle, child, pelvis, ankle_limit, hip_limit = zip(*legs)
        self.column = np.array(column, dtype=np.intp)
        self.hip, self.knee, self.ankle = (np.array(j, dtype=np.intp) for j in (hip, knee, ankle))
        self.child_kind = None if child[0] is None else child[0][0]
        self.child = None if child[0] is None else np.array([c[1] for c in child], dtype=np.intp)
        self.pelvis = bool(pelvis[0])
        self.ankle_limit, self.hip_limit = np.array(ankle_limit), np.array(hip_limit)


class _Arc:
    """One bend as a function of a swivel ``phi``: the angle between ``R(sign phi) x`` and
    ``y`` (R about the unit ``axis``), ``arccos((c + rho cos(phi - psi)) / (|x||y|))``, and
    the bend it should not pass (the guard's eased bend, by the pin's weight)."""

    def __init__(self, x, y, axis, limit, margin, weight, sign):
        par = np.einsum("fc,fc->f", x, axis)[:, None] * axis
        perp = x - par
        self.norm = np.linalg.norm(x, axis=-1) * np.linalg.norm(y, axis=-1)
        self.c = np.einsum("fc,fc->f", par, y)
        a = np.einsum("fc,fc->f", perp, y)
        b = np.einsum("fc,fc->f", cross(axis, perp), y) * sign
        self.rho, self.psi = np.hypot(a, b), np.arctan2(b, a)
        ok = self.norm > 0
        bend = self.bend(np.zeros(len(x)))
        excess = bend - limit
        eased = excess - margin * np.tanh(excess / margin)
        # A joint within its limit may bend up to it, no further: the swivel that serves the
        # other joint must not fold this one past the inputs instead (it did: a planted hip
        # 21 degrees past, turned there to ease its ankle).
        self.wanted = np.where(excess > 0, bend - weight * eased, limit)
        self.over = ok & (excess > 0) & (self.rho > 0)
        self.bound = ok & (self.rho > 0)
        # Where the bend is at most ``wanted``: |phi - psi| <= gap (gap < 0: nowhere).
        ratio = (self.norm * np.cos(self.wanted) - self.c) / np.where(self.rho > 0, self.rho, 1.0)
        self.gap = np.where(ratio <= 1.0, np.arccos(np.clip(ratio, -1.0, 1.0)), -1.0)
        self.gap = np.where(self.bound, self.gap, np.pi)  # a bend no swivel changes takes any

    def bend(self, phi):
        cos = (self.c + self.rho * np.cos(phi - self.psi)) / np.where(self.norm > 0, self.norm, 1.0)
        return np.arccos(np.clip(cos, -1.0, 1.0))

    def excess(self, phi):
        """How far past ``wanted`` the bend is at ``phi`` (0 where within)."""
        return np.where(self.bound, np.maximum(self.bend(phi) - self.wanted, 0.0), 0.0)


def _least_swivel(arcs: list[_Arc], limit: float, active: np.ndarray, runs: np.ndarray) -> np.ndarray:
    """Per frame, the swivel nearest 0 (within ``+-limit``) at which no arc's bend passes its
    wanted bend; where none exists, the candidate leaving the smallest largest excess. The
    answer is 0 or an end of some arc's feasible range (or ``+-limit``), so those are tried.

    The leg keeps to one side (outwards or inwards) through each run of frames (``runs``,
    labels from 1), the side that needs less turning over the run: frame by frame the
    nearest answer can change side where both are about as near, and a leg swinging between
    them adds jerk (a run given a walk's style with ``--neutral``: 1.15 to 1.39)."""
    frames = len(arcs[0].psi)
    candidates = [np.zeros(frames), np.full(frames, limit), np.full(frames, -limit)]
    for arc in arcs:
        for edge in (arc.psi, arc.psi + np.maximum(arc.gap, 0.0), arc.psi - np.maximum(arc.gap, 0.0)):
            candidates.append(np.clip((edge + np.pi) % (2.0 * np.pi) - np.pi, -limit, limit))
    phi = np.stack(candidates)  # (C, F)
    worst = np.max([arc.excess(phi) for arc in arcs], axis=0)  # (C, F)
    # Feasible (to rounding) and nearest 0; else the smallest excess, then nearest 0.
    score = np.where(worst <= 1e-9, 0.0, worst) * 1e3 + np.abs(phi)
    columns = np.arange(frames)
    sides = []
    for side in (1.0, -1.0):
        mine = np.where(side * phi >= 0.0, score, np.inf)
        best = np.argmin(mine, axis=0)
        sides.append((phi[best, columns], mine[best, columns]))
    n = int(runs.max(initial=0))
    totals = [np.bincount(runs, weights=np.where(active, cost, 0.0), minlength=n + 1) for _, cost in sides]
    outwards = totals[0] <= totals[1]
    return np.where(outwards[runs], sides[0][0], sides[1][0])


def release(weight: np.ndarray) -> np.ndarray:
    """How much a leg's joints are eased at a pin weight (0 planted, 1 free): ``1 - w^3``.

    Not ``1 - w``: through the blend out of a contact the foot is already lifting, and a
    leg eased only as far as its foot is free kept a walk's ankle 21.7 degrees past the
    inputs at amount 2 (the Bandai tired walk given the dash's style, pin weight 0.61);
    ``1 - w^3`` is 0 and flat where the foot is planted and eases most of the way once the
    pin lets go (at most 17.4 degrees there, ``benchmarks/bench_joints.py``)."""
    return 1.0 - weight**3


class PlantedLegs:
    """Pins the feet and keeps the planted legs' hips, knees and ankles within their limits.

    Pinning (:func:`stylecomp.core.contacts.pin_feet`) brings each foot onto its footprint,
    :class:`LegSwivel` turns a planted leg about its hip-ankle line towards its limits, and a
    :class:`BendGuard` on the legs' hips, knees and ankles eases them as far as the foot is
    free (:func:`release` of the pin's weight). Where a leg still folds a joint more than the margin
    past its limit (a walk given a dash's style: its feet land under the body, and over the
    walk's footprint orientation the ankle folds 21 degrees past anything either clip does),
    the footprint moves towards the base's own, where the base's legs reach it: each contact
    keeps the largest share of its offset from the base's footprint at which its leg stays
    within the margin (found on shares 1, 3/4, ... 0, and between two of them by linear
    interpolation, so the share changes continuously with the amount). The foot still stands
    still through every contact (foot skating stays the base's exactly), the hips keep their
    ground path, and the change blends in and out with the pin as any offset does.

    Parameters
    ----------
    motion : Motion
        Gives the skeleton and the bone lengths.
    legs : sequence of :class:`~stylecomp.core.contacts.Leg`
        In the order of the foot plan's weight columns.
    limits : ndarray of shape (J,)
        Degrees, per joint (:func:`bend_limits`); the legs' hips, knees and ankles are used.
    translation_joint : int, optional
    """

    #: The shares of a contact's offset tried, largest first.
    SHARES = (1.0, 0.75, 0.5, 0.25, 0.0)
    #: Where no share brings a leg within, a footprint moves no further than the least excess
    #: plus this (radians): a knee folded by hips too low (a sneak's crouch exaggerated) does
    #: not unfold for a footprint moved, and moving all of them 17 cm bought 0.2 degrees.
    SLACK = np.radians(1.0)

    def __init__(
        self, motion: Motion, legs, limits: np.ndarray, translation_joint: int | None = None
    ) -> None:
        pinned = {int(j): i for i, leg in enumerate(legs) for j in (leg.hip, leg.knee, leg.ankle)}
        only_legs = np.full_like(np.asarray(limits, dtype=np.float64), np.nan)
        only_legs[list(pinned)] = np.asarray(limits, dtype=np.float64)[list(pinned)]
        self.guard = BendGuard(motion, only_legs, translation_joint)
        self.swivel = LegSwivel(motion, legs, limits, translation_joint)
        #: The foot plan's weight column of every guarded joint.
        self.columns = np.array([pinned[int(j)] for j in self.guard.joints], dtype=np.intp)
        #: Each foot's knee limit (degrees; NaN unmeasured): pinning raises the hips where a
        #: planted knee would fold past it (:func:`~stylecomp.core.contacts.pin_feet`'s ``fold``).
        self.knee_limits = np.array([np.asarray(limits, dtype=np.float64)[leg.knee] for leg in legs])

    def apply(
        self, motion: Motion, plan, margin_deg: float, smooth: float = 0.0, search: bool = True
    ) -> Motion | None:
        """``motion`` with its feet pinned by ``plan`` (a :class:`~stylecomp.core.contacts.FootPlan`)
        and its planted legs within their limits; ``smooth`` as :meth:`LegSwivel.apply`.

        With ``search`` False (a few frames of a clip, whose contacts at the ends are cut
        short), None where a footprint would have to move: the whole clip decides how far."""

        fold = np.radians(self.knee_limits + margin_deg)

        def solve(keep):
            """The legs pinned keeping ``keep`` of each offset, and their joints' bends."""
            pinned = pin_feet(motion, plan, keep, fold)
            pinned = self.swivel.apply(pinned, margin_deg, plan.weight, smooth)
            return self.guard.apply_measured(pinned, margin_deg, release(plan.weight[:, self.columns]))

        result, bends = solve(None)
        if plan.n_intervals == 0 or len(self.guard.joints) == 0:
            return result
        excess = [self._excess(bends, plan, margin_deg)]
        need = excess[0] > 0.0
        if not np.any(need):
            return result
        if not search:
            return None
        # Shares tried in turn until every contact that needs one has found it.
        for tried in self.SHARES[1:]:
            excess.append(self._excess(solve(np.full(plan.n_intervals, tried))[1], plan, margin_deg))
            if np.all(np.any(np.stack(excess)[:, need] <= 0.0, axis=0)):
                break
        share, safe = _largest_share(np.stack(excess), np.array(self.SHARES[: len(excess)]), self.SLACK)
        result, bends = solve(share)
        # Between two shares the excess need not follow the straight line (the other foot's
        # share moves the hips too): a contact still past takes the share found within.
        again = (self._excess(bends, plan, margin_deg) > 0.0) & (safe < share)
        if np.any(again):
            result = solve(np.where(again, safe, share))[0]
        return result

    def _excess(self, bends: np.ndarray, plan, margin_deg: float) -> np.ndarray:
        """Per contact, how far (radians) the legs' joints pass ``limit + margin`` at most on
        the frames pinned to it (negative: within), (n_intervals,), from the guarded joints'
        ``bends`` (F, len(joints)).

        Both legs count on every frame: where one leg cannot reach its footprint the hips
        are lowered (:func:`~stylecomp.core.contacts.pin_feet`), which folds the other leg,
        and its own footprint moving nearer is what unfolds it (a walk given a backward
        walk's style: an ankle 14 degrees past under hips lowered 10 cm for the other foot)."""
        over = (bends - self.guard.limits).max(axis=1) - np.radians(margin_deg)
        out = np.full(plan.n_intervals, -np.inf)
        for foot in range(plan.weight.shape[1]):
            frames = np.flatnonzero(plan.interval[:, foot] >= 0)
            if len(frames):
                np.maximum.at(out, plan.interval[frames, foot], over[frames])
        return out


def _largest_share(excess: np.ndarray, shares: np.ndarray, slack: float) -> tuple[np.ndarray, np.ndarray]:
    """Per contact (columns of ``excess``, one row per share, largest share first), the
    largest share at which the excess is at most 0: between the last share over and the
    first within, where the straight line between their excesses crosses 0; where no share
    is within, the largest share whose excess is within ``slack`` of the least. Also that
    first share within (the same where none is), the one known to serve."""
    within = excess <= 0.0
    first = np.argmax(within, axis=0)
    found = within.any(axis=0)
    enough = np.argmax(excess <= excess.min(axis=0) + slack, axis=0)
    safe = np.where(found, shares[first], shares[enough])
    out = safe.copy()
    between = found & (first > 0)
    if np.any(between):
        cols = np.flatnonzero(between)
        k = first[cols]
        over, under = excess[k - 1, cols], excess[k, cols]
        t = over / np.maximum(over - under, 1e-300)
        out[cols] = shares[k - 1] + t * (shares[k] - shares[k - 1])
    return out, safe
