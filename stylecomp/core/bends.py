"""Joint bends: how far each joint folds, and how far a result folds past its inputs.

The **bend** of a joint is the angle between its own bone (from its parent to it) and its
longest child bone (to the child joint or End Site furthest from it): 0 for a straight limb,
90 degrees for a right-angled elbow. A transfer is trusted when no joint of the result bends
much further than the same joint does anywhere in either input clip; a finger folded back
on itself or an elbow bent the wrong way reads as broken to anyone watching.

Zero-length bones (CMU's ``LHipJoint``, ``LFingers``' End Site on some files) have no
direction: a joint's own bone starts at its nearest ancestor at another place, its child
bone ends at the first point with length below it, and a joint at its parent's place is not
measured (its ancestor at that place is). Joints above the translation joint (a static
ground node) and the translation joint itself (whose "bone" is the global translation) are
not measured either.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .kinematics import end_site_positions, forward_kinematics, point_parents
from .motion import Motion
from .postprocess import subtree
from .trajectory import find_translation_joint

# A bone shorter than this fraction of the clip's largest bone has no direction.
_ZERO = 1e-6
# Frames per block when measuring a long take (a few (B, n, 3) temporaries).
_BLOCK = 4096


@dataclass(frozen=True)
class BendPlan:
    """Which three points measure each joint's bend, for one skeleton.

    Attributes
    ----------
    joints : ndarray of int, shape (n,)
        The measured joints.
    names : list of str
        Their names.
    start, middle, end : ndarray of int, shape (n,)
        Point indices (joints, then End Sites, as ``world_positions(..., end_sites=True)``):
        the own bone runs ``start -> middle`` (``middle`` is the joint), the child bone
        ``middle -> end``.
    """

    joints: np.ndarray
    names: list[str]
    start: np.ndarray
    middle: np.ndarray
    end: np.ndarray


def bend_plan(motion: Motion, translation_joint: int | None = None) -> BendPlan:
    """The bend plan of ``motion``'s skeleton, bone lengths measured on ``motion``.

    Bone lengths come from the motion's local translations (mean over frames), so joints with
    position channels (Bandai-Namco's six-channel joints) count with the lengths they have.
    """
    sk = motion.skeleton
    joint = find_translation_joint(motion) if translation_joint is None else int(translation_joint)
    parents = point_parents(sk)
    n_points = len(parents)
    length = np.empty(n_points)
    length[: sk.num_joints] = (
        np.linalg.norm(motion.translations, axis=-1).mean(axis=0)
        if motion.num_frames
        else np.linalg.norm(sk.offsets, axis=-1)
    )
    length[sk.num_joints :] = np.linalg.norm(sk.end_offsets, axis=-1)
    zero = length <= _ZERO * max(float(length.max(initial=0.0)), 1e-300)
    children: list[list[int]] = [[] for _ in range(n_points)]
    for p, parent in enumerate(parents):
        if parent >= 0:
            children[int(parent)].append(p)

    def reach(point: int) -> list[tuple[float, int]]:
        """(length, point) of the first points with length below ``point``."""
        out = []
        for c in children[point]:
            out += reach(c) if zero[c] else [(float(length[c]), c)]
        return out

    inside = subtree(sk, joint)
    joints, start, end = [], [], []
    for j in np.flatnonzero(inside):
        if j == joint or zero[j]:
            continue
        below = reach(int(j))
        if not below:
            continue
        a = int(parents[j])
        while a >= 0 and zero[a] and parents[a] >= 0:
            a = int(parents[a])  # a zero-length parent sits where its own parent is
        if a < 0:
            continue
        joints.append(int(j))
        start.append(a)
        end.append(max(below)[1])
    joints_a = np.array(joints, dtype=np.intp)
    return BendPlan(
        joints_a,
        [sk.names[j] for j in joints_a],
        np.array(start, dtype=np.intp),
        joints_a.copy(),
        np.array(end, dtype=np.intp),
    )


def joint_bends(
    motion: Motion, plan: BendPlan | None = None, fk: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Bend of every planned joint on every frame, degrees, shape (F, n); NaN where this
    motion gives one of the joint's two bones no length.

    ``plan`` is :func:`bend_plan` of the motion (or of another clip on the same joints);
    ``fk`` its :func:`~stylecomp.core.kinematics.forward_kinematics` when the caller has it.
    """
    plan = bend_plan(motion) if plan is None else plan
    pos, rot = forward_kinematics(motion) if fk is None else fk
    ends = end_site_positions(motion, pos, rot) if len(motion.skeleton.end_parents) else pos[:, :0]
    out = np.empty((len(pos), len(plan.joints)))
    scale = max(
        float(np.abs(motion.translations).max(initial=0.0)),
        float(np.abs(motion.skeleton.end_offsets).max(initial=0.0)),
        1e-300,
    )
    for s in range(0, len(pos), _BLOCK):
        rows = slice(s, s + _BLOCK)
        points = np.concatenate([pos[rows], ends[rows]], axis=1)
        own = points[:, plan.middle] - points[:, plan.start]
        child = points[:, plan.end] - points[:, plan.middle]
        cos = np.einsum("fkc,fkc->fk", own, child)
        sin = np.linalg.norm(np.cross(own, child), axis=-1)
        # A bone this clip gives no length (an End Site at its joint) has no bend.
        size = np.sqrt(np.einsum("fkc,fkc->fk", own, own) * np.einsum("fkc,fkc->fk", child, child))
        out[rows] = np.where(size > _ZERO * _ZERO * scale * scale, np.degrees(np.arctan2(sin, cos)), np.nan)
    return out


def bend_excess(
    result: Motion,
    inputs: Sequence[Motion],
    *,
    plan: BendPlan | None = None,
    translation_joint: int | None = None,
    tolerance: float = 0.0,
    fk: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict:
    """How far ``result`` folds its joints past the largest bend either input has.

    Parameters
    ----------
    result : Motion
    inputs : sequence of Motion
        The clips the result was made from (base and style), on the same joints.
    plan : BendPlan, optional
        From :func:`bend_plan` of the first input (made when omitted).
    translation_joint : int, optional
    tolerance : float
        Degrees past the inputs' largest a joint may go before it counts in ``joints_past``.
    fk : tuple, optional
        ``forward_kinematics(result)``.

    Returns
    -------
    dict
        ``joint`` (the worst joint's name, None when nothing is measured), ``degrees`` (its
        largest bend minus the inputs' largest for it; negative when the result stays inside),
        ``bend`` and ``inputs_largest`` (degrees), ``frame`` (where it peaks), ``frames`` (runs
        ``[first, last]`` of the frames on which it bends past the inputs' largest at all, at
        most 20), ``joints_past`` (how many joints are more than ``tolerance`` past),
        ``tolerance`` and ``per_joint`` (name to degrees past, every measured joint).
    """
    plan = bend_plan(inputs[0], translation_joint) if plan is None else plan
    largest = np.full(len(plan.joints), -np.inf)
    for m in inputs:
        if m.num_frames:
            b = joint_bends(m, plan)
            largest = np.fmax(largest, np.where(np.isnan(b), -np.inf, b).max(axis=0))
    bends = joint_bends(result, plan, fk)
    measured = np.isfinite(largest) & np.isfinite(bends).any(axis=0) if bends.size else largest[:0] > 0
    bends = np.where(np.isnan(bends), -np.inf, bends)
    empty: dict[str, Any] = {
        "joint": None,
        "degrees": 0.0,
        "bend": None,
        "inputs_largest": None,
        "frame": None,
        "frames": [],
        "joints_past": 0,
        "per_joint": {},
        "tolerance": float(tolerance),
    }
    if bends.size == 0 or not measured.any():
        return empty
    past = np.where(measured, bends - np.where(measured, largest, 0.0), -np.inf)
    per_joint = past.max(axis=0)
    worst = int(np.argmax(per_joint))
    frame = int(np.argmax(past[:, worst]))
    return {
        "joint": plan.names[worst],
        "degrees": round(float(per_joint[worst]), 3),
        "bend": round(float(bends[frame, worst]), 3),
        "inputs_largest": round(float(largest[worst]), 3),
        "frame": frame,
        "frames": _runs(past[:, worst] > 0.0)[:20],
        "joints_past": int(np.sum(per_joint > tolerance)),
        "per_joint": {name: round(float(v), 3) for name, v, ok in zip(plan.names, per_joint, measured) if ok},
        "tolerance": float(tolerance),
    }


def _runs(mask: np.ndarray) -> list[list[int]]:
    """``[first, last]`` of every run of True frames."""
    if not mask.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [[int(a), int(b) - 1] for a, b in zip(edges[::2], edges[1::2])]
