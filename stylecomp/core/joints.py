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
  the amount beyond (an exaggeration may exaggerate, in proportion).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from .bends import bend_plan, joint_bends
from .decompose import StyleDecomposition
from .ik import JointGuide
from .kinematics import point_parents
from .motion import Motion, unroll_quaternions
from .quat import cross, qconj, qfrom_axis_angle, qmul, qrot
from .postprocess import lowpass
from .transfer import interpolate_rows
from .trajectory import body_height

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
    """

    def __init__(self, decomp: StyleDecomposition, components: Sequence[int], clip: Literal["a", "b"],
                 style_time: np.ndarray | None, cutoff_hz: float | None, guided: np.ndarray,
                 external: tuple[Motion, np.ndarray] | None = None) -> None:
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
            if style_time is None:
                change = u_base
            else:
                u_style = (decomp.sources_b_ if clip == "a" else decomp.sources_a_)[:, idx]
                change = interpolate_rows(u_style, np.asarray(style_time, dtype=np.float64)) - u_base
            fps = (a if clip == "a" else b).fps
        delta = change @ coef[idx]
        delta, _ = lowpass(delta, fps, cutoff_hz)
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
        step[..., :3] = logs * (np.sin(0.5 * angle) / np.where(angle > 1e-12, angle, 1.0)
                                + np.where(angle > 1e-12, 0.0, 0.5))[..., None]
        step[..., 3] = np.cos(0.5 * angle)
        out = np.empty((self.num_joints, f, 4))
        out[self.joints] = qmul(self.mean[:, None], step)
        return out


def joint_guide(change: RotationChange, trust_length: np.ndarray, t: float,
                frames: slice | None = None) -> JointGuide:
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
        self._end_offsets = sk.end_offsets[self.ends[self._to_end] - sk.num_joints] if len(self._to_end) \
            else np.zeros((0, 3))

    def apply(self, motion: Motion, margin_deg: float) -> Motion:
        """``motion`` with every limited joint's bend ``b`` above its limit ``M`` brought to
        ``M + margin * tanh((b - M) / margin)``, turning the child bone back in the plane of
        the two bones; joints within their limits keep their rotations exactly."""
        if len(self.joints) == 0 or motion.num_frames == 0:
            return motion
        sk = motion.skeleton
        rot, trans = motion.rotations, motion.translations
        own = trans[:, self.joints]
        child = np.empty_like(own)
        child[:, self._to_joint] = trans[:, self.ends[self._to_joint]]
        child[:, self._to_end] = self._end_offsets
        for k in self._chained:
            e = self.ends[k]
            v = trans[:, e] if e < self.num_joints else np.broadcast_to(sk.end_offsets[e - self.num_joints],
                                                                        own[:, k].shape)
            for z in reversed(self.chains[k]):
                v = qrot(rot[:, z], v)
            child[:, k] = v
        q = rot[:, self.joints]
        d = qrot(q, child)
        n = cross(own, d)
        sin = np.sqrt(np.einsum("fkc,fkc->fk", n, n))
        bend = np.arctan2(sin, np.einsum("fkc,fkc->fk", own, d))
        over = bend > self.limits
        if not np.any(over):
            return motion
        margin = np.radians(margin_deg)
        excess = (bend - self.limits)[over]
        back = excess - margin * np.tanh(excess / margin)
        axis = n[over]
        flat = sin[over] <= 1e-12 * np.linalg.norm(own[over], axis=-1) * np.linalg.norm(d[over], axis=-1)
        if np.any(flat):  # folded straight back: any axis across the bone
            a = own[over][flat]
            axis[flat] = cross(a, np.eye(3)[np.argmin(np.abs(a), axis=-1)])
        axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-300)
        q = q.copy()
        q[over] = qmul(qfrom_axis_angle(axis, -back), q[over])
        rotations = rot.copy()
        rotations[:, self.joints] = q
        return motion.with_arrays(rotations=rotations)


def trust_lengths(base: Motion, guided: np.ndarray, up: str = "y", style: Motion | None = None) -> np.ndarray:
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
