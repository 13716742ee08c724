"""A clip put onto another skeleton: the source's bone directions on the target's bones.

Retargeting by rotations needs the two rigs' rest poses to mean the same pose (a T-pose
against an A-pose, bones along X against bones along Y, one rotation order against another
all break a copy of local rotations), and real rigs' rest poses often mean nothing (the
Bandai-Namco one lies on its side). Positions have none of those problems, so this module
works on them:

1. the source's world positions (joints and End Sites) are turned from its up axis to the
   target's and scaled by the ratio of the legs' lengths (thigh plus shin), about the
   ground's origin, so the root path and the hips' height fit the target's legs;
2. the target's translation joint goes where the source's hips go; every other mapped point
   gets the *direction* from its mapped parent point in the source, at the target's own bone
   length, so a retarget onto a copy of the source's own skeleton (renamed, re-posed,
   other axes or rotation orders) puts every point where the source has it;
3. target points with no counterpart *inside* a chain (an extra spine joint, a collar bone
   the source lacks) turn with the chain: the mapped joint above them aims the chain's
   chord (from it to the first mapped points below) along the source's, and they keep the
   reference's bend; where the source has the extra joints instead, the target's bone takes
   the source's chord over them, so either way the chain's rotation is shared;
4. target points with no counterpart and none below them (fingers the source lacks) are
   free: they keep the reference's local rotation;
5. :func:`stylecomp.core.ik.positions_to_rotations` solves the target's local rotations,
   with a reference pose of the target (by default its first frame) giving each bone's twist
   about itself; bone lengths are exact by construction.

:func:`chain_errors` measures how well a retargeted clip follows its source: per chain, the
angle between each mapped bone's direction in the result and in the source.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from stylecomp.core.errors import StylecompError
from stylecomp.core.ik import _kabsch, positions_to_rotations
from stylecomp.core.kinematics import end_site_positions, forward_kinematics, point_parents, world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.postprocess import subtree
from stylecomp.core.quat import qconj, qmul, qrot
from stylecomp.core.resample import FPS_RTOL, resample
from stylecomp.core.trajectory import UP_AXES, find_translation_joint

from .body import ALIAS_RTOL, Body, analyse, point_names
from .mapping import JointMap

# Frames solved at a time (the arrays of a block stay small on a long take).
_BLOCK = 4096
# Below this confidence a pair is worth checking (names that disagree with the shape).
LOW_CONFIDENCE = 0.75
# Two clips on the same joints are one body when their bones' lengths differ by no more than
# this share of the body's summed bone length, summed over the bones (:func:`proportions_differ`).
PROPORTIONS_RTOL = 2e-3


@dataclass(eq=False)
class Retargeted:
    """A retargeted clip and what the retargeting did.

    Attributes
    ----------
    motion : Motion
        On the target's skeleton, with the source's frames and frame time.
    scale : float
        Target leg length over source leg length (positions were scaled by it).
    mapping : JointMap
    free : list of str
        Target points that keep the reference's motion (no counterpart, none below).
    shared : list of str
        Target points with no counterpart inside a chain (they share its rotation).
    errors : dict
        :func:`chain_errors` of the result against the source.
    source_up, target_up : str
    notes : list of str
    """

    motion: Motion
    scale: float
    mapping: JointMap
    free: list[str]
    shared: list[str]
    errors: dict
    source_up: str
    target_up: str
    notes: list[str] = field(default_factory=list)

    def describe(self, style_name: str, base_name: str) -> list[str]:
        """What was mapped, what was not, how well it follows, in lines for a person (the
        command line prints them, the editor shows them)."""
        jmap = self.mapping
        lines = [
            f"{style_name} retargeted onto {base_name}'s skeleton "
            f"(up {self.source_up} -> {self.target_up}, scale {self.scale:.4g}): "
            f"{len(jmap.mapped)} of {len(jmap.base_names)} points mapped"
        ]
        if self.shared:
            lines.append("  share their chain's rotation (no counterpart): " + ", ".join(self.shared))
        if self.free:
            lines.append("  keep the base's motion (no counterpart): " + ", ".join(self.free))
        low = self.low_confidence()
        if low:
            lines.append(
                "  low confidence (check with 'stylecomp map'): "
                + ", ".join(f"{n} -> {jmap.pairs[n]}" for n in low)
            )
        parts = []
        for chain, stats in self.errors.items():
            text = f"{chain} {stats['mean']:.2g} (max {stats['max']:.2g})"
            if "proportions" in stats:
                text += f", rig proportions {stats['proportions']['mean']:.2g}"
            parts.append(text)
        if parts:
            lines.append("  joint-direction error, degrees: " + "; ".join(parts))
        lines += [f"  note: {n}" for n in jmap.notes + self.notes]
        return lines

    def low_confidence(self) -> list[str]:
        """Mapped base points whose pair the automatic map is unsure of (below 0.75)."""
        return [n for n in self.mapping.mapped if self.mapping.confidence.get(n, 1.0) < LOW_CONFIDENCE]

    def report(self) -> dict:
        """What a transfer's report says about the retargeting, as JSON types."""
        return {
            "scale": self.scale,
            "up": {"style": self.source_up, "base": self.target_up},
            "mapped": {n: self.mapping.pairs[n] for n in self.mapping.mapped},
            "unmapped": {
                "keep_base": self.free,
                "share_chain": self.shared,
                "zero_length": [
                    n for n in self.mapping.unmapped if self.mapping.how.get(n, "").startswith("zero-length")
                ],
            },
            "confidence": {n: round(float(self.mapping.confidence[n]), 3) for n in self.mapping.mapped},
            "direction_error_deg": self.errors,
            "notes": list(self.notes),
        }


def up_turn(source_up: str, target_up: str) -> np.ndarray:
    """The 3x3 matrix taking the source's axes to the target's: up to up, and the axis after
    up (the reference forward, :mod:`stylecomp.core.trajectory`) to the axis after up. A cyclic
    permutation of the coordinates, so a proper rotation."""
    a, b = UP_AXES[source_up], UP_AXES[target_up]
    m = np.zeros((3, 3))
    for i in range(3):
        m[(i - a + b) % 3, i] = 1.0
    return m


def leg_length(body: Body, at: np.ndarray | None = None) -> float | None:
    """Mean thigh plus shin length over the legs the body has (file units), or None."""
    pos = body.positions if at is None else at
    total = []
    for side in ("L", "R"):
        hip, knee, ankle = (body.roles.get(f"{side}.{r}") for r in ("upleg", "leg", "foot"))
        if None in (hip, knee, ankle):
            continue
        total.append(
            float(
                np.linalg.norm(pos[..., knee, :] - pos[..., hip, :], axis=-1).mean()
                + np.linalg.norm(pos[..., ankle, :] - pos[..., knee, :], axis=-1).mean()
            )
        )
    return float(np.mean(total)) if total else None


def _height(points: np.ndarray, up: str) -> float:
    return float(np.ptp(points[0, :, UP_AXES[up]]))


def retarget(
    source: Motion,
    target: Motion,
    mapping: JointMap,
    source_up: str = "y",
    target_up: str = "y",
    reference: Motion | None = None,
) -> Retargeted:
    """Put ``source`` onto ``target``'s skeleton (module docstring).

    Parameters
    ----------
    source : Motion
        The clip to retarget.
    target : Motion
        A clip on the target skeleton (its first frame is the reference pose unless
        ``reference`` is given; its own frames are otherwise not used).
    mapping : JointMap
        From ``target``'s points to ``source``'s (:func:`stylecomp.retarget.mapping.auto_map`).
    source_up, target_up : {"x", "y", "z"}
    reference : Motion, optional
        One frame on the target skeleton: the pose whose local rotations unmapped joints keep
        and whose twist mapped bones keep.

    Raises
    ------
    StylecompError
        When the target's translation joint has no counterpart, or the map names points the
        skeletons do not have.
    """
    tsk = target.skeleton
    if mapping.base_names != point_names(tsk) or mapping.style_names != point_names(source.skeleton):
        raise StylecompError("the joint map was made for other skeletons")
    if source.num_frames == 0:
        raise StylecompError("the clip to retarget has no frames")
    ref = (target if reference is None else reference)[:1]
    if ref.num_frames == 0:
        raise StylecompError("the target clip has no frames to take a reference pose from")
    tb = analyse(target, target_up)
    still = _still_joints(target)
    sb = analyse(source, source_up)
    notes: list[str] = []
    pairs = mapping.index_pairs()
    same = _same_rig(source, target, pairs) if source_up == target_up else None
    if same is not None:
        # A copy of the target's own rig under other names (a prefix, renamed joints): the
        # source's own rotations on the target's joints, twists included, exactly (solving
        # from positions would give each bone the reference's twist instead).
        motion = Motion(tsk, source.frame_time, source.rotations[:, same], source.translations[:, same])
        errors = chain_errors(motion, source, mapping, tb, up_turn(source_up, target_up), pairs, set())
        return Retargeted(motion, 1.0, mapping, [], [], errors, source_up, target_up, notes)
    h = find_translation_joint(ref) if tb.hips is None else tb.hips
    if h not in pairs:
        raise StylecompError(
            f"the base's translation joint {tsk.names[h]!r} has no counterpart in the "
            "style clip; give one with --map"
        )
    # Aliases (zero-length) follow the point they sit on; a pair given for one is not used.
    canon = tb.canonical
    for p in list(pairs):
        if canon[p] != p:
            notes.append(f"{mapping.base_names[p]} has no length: it follows {mapping.base_names[canon[p]]}")
            del pairs[p]
    turn = up_turn(source_up, target_up)
    # The source's points (F, Ps, 3) in the target's axes, and its joints' world rotations
    # (their twist is carried over: _carried_reference), from one forward-kinematics pass.
    source_pos, source_world = forward_kinematics(source)
    src = source_pos
    if len(source.skeleton.end_parents):
        src = np.concatenate([source_pos, end_site_positions(source, source_pos, source_world)], axis=1)
    src = src @ turn.T
    ref_pts = world_positions(ref, end_sites=True)[0]  # (Pt, 3)
    t_leg = leg_length(tb, tb.positions)
    s_leg = leg_length(sb, sb.positions)
    if t_leg and s_leg:
        scale = t_leg / s_leg
    else:
        t_h, s_h = _height(tb.positions, target_up), _height(sb.positions, source_up)
        scale = t_h / s_h if s_h > 0 else 1.0
        notes.append("legs not matched: scaled by the body heights")
    src *= scale
    parents = point_parents(tsk)
    n = len(parents)
    frames = source.num_frames
    mapped = np.zeros(n, bool)
    mapped[list(pairs)] = True
    # Which points have a mapped point at or below them, and which lie above the hips.
    has_mapped = mapped.copy()
    for p in range(n - 1, -1, -1):
        if has_mapped[p] and parents[p] >= 0:
            has_mapped[parents[p]] = True
    above = np.zeros(n, bool)
    q = parents[h]
    while q >= 0:
        above[q] = True
        q = parents[q]
    # Canonical children of every canonical point, and the first mapped points at or below
    # each point (what the point's parent aims at through it).
    kids: dict[int, list[int]] = {}
    for p in range(n):
        if canon[p] == p and parents[p] >= 0:
            kids.setdefault(int(canon[parents[p]]), []).append(p)
    first: dict[int, list[int]] = {}
    for p in range(n - 1, -1, -1):
        if canon[p] != p:
            continue
        first[p] = [p] if mapped[p] else [d for c in kids.get(p, []) for d in first[c]]
    anchor = np.full(n, -1)  # nearest mapped canonical ancestor-or-self
    for p in range(n):
        if mapped[p] and canon[p] == p:
            anchor[p] = p
        elif parents[p] >= 0:
            anchor[p] = anchor[canon[parents[p]]] if canon[p] == p else anchor[canon[p]]
    # Each source point's parent point with length (through zero-length bones).
    src_parent = np.where(sb.parents >= 0, sb.canonical[np.maximum(sb.parents, 0)], -1)
    targets = np.empty((frames, n, 3))
    targets[:, above] = ref_pts[above]
    targets[:, h] = src[:, pairs[h]]
    turns = {h: None}
    free = np.zeros(n, bool)
    shared: list[int] = []
    # Goals aimed by a best-fit rotation of several, or across joints the target lacks: the
    # rigs' proportions decide how well they can follow (measured apart).
    rigid: set[int] = set()
    for a in range(n):
        if canon[a] != a:
            if parents[a] >= 0 and not above[a] and a != h:
                targets[:, a] = targets[:, canon[a]]
                free[a] = not has_mapped[a]
            continue
        if above[a] or (parents[a] < 0 and a != h):
            if a != h:
                targets[:, a] = ref_pts[a]
            continue
        if a not in turns:
            continue  # not below the hips
        if not mapped[a]:
            (shared if has_mapped[a] else []).append(a)
            free[a] = not has_mapped[a]
        # The turn of the reference's bones of ``a``: towards the first mapped points below it,
        # each on the ray from its mapped ancestor along the source's direction, at the
        # reference's distance from ``a`` (so the chain between them keeps its shape).
        # The bones hanging from ``a`` itself are rigid with each other; those hanging from a
        # zero-length joint at ``a`` (CMU's LHipJoint, LeftCollar) turn with that joint, so
        # each such group is aimed on its own, unless the target's clip never turns that
        # joint: then its bones are rigid with ``a``'s (CMU's pelvis has no degrees of freedom;
        # aimed on its own it would take the other rig's hip width and height as a pose, a
        # pelvis bent 20-30 degrees that a transfer then carries onto the base).
        groups: dict[int, list[int]] = {}
        for c in kids.get(a, []):
            hinge = int(parents[c])
            while hinge != a and parents[hinge] != a:
                hinge = int(parents[hinge])
            if hinge != a and still[hinge]:
                hinge = a
            groups.setdefault(hinge, []).append(c)
        for members in groups.values():
            goals = [d for c in members for d in (first[c] if c in first else [])]
            # A joint with no counterpart inside a chain keeps the reference's bend and turns
            # with the chain: the mapped joint above it has already aimed the chain's chord.
            # (Aiming it as well would make it take up the two rigs' difference in proportions,
            # as a collar bone folding down where the other rig's chest sits higher.)
            if not mapped[a]:
                goals = []
            w = (
                turns[a]
                if not goals
                else _turn(a, goals, anchor, pairs, targets, ref_pts, src, src_parent, rigid)
            )
            if len(goals) > 1:
                rigid.update(goals)
            for c in members:
                offset = ref_pts[c] - ref_pts[a]
                targets[:, c] = targets[:, a] + (offset if w is None else qrot(w, offset))
                turns[c] = w
    j = tsk.num_joints
    carried = _carried_reference(
        source, source_world, src, ref, pairs, canon, sb.canonical, kids, first, parents, turn
    )
    motion = positions_to_rotations(
        targets[:, :j], carried, end_sites=targets[:, j:], translation_joint=h, free=free
    )
    motion = Motion(tsk, source.frame_time, motion.rotations, motion.translations)
    errors = chain_errors(motion, source, mapping, tb, turn, pairs, rigid)
    names = mapping.base_names
    return Retargeted(
        motion,
        float(scale),
        mapping,
        [names[p] for p in range(n) if free[p] and canon[p] == p],
        [names[p] for p in shared],
        errors,
        source_up,
        target_up,
        notes,
    )


def _still_joints(motion: Motion) -> np.ndarray:
    """Joints whose local rotation ``motion`` never changes, (J,) bool (none for one frame):
    bones its capture gives no degrees of freedom (CMU's hip joints, collar bones, hands)."""
    if motion.num_frames < 2:
        return np.zeros(motion.skeleton.num_joints, dtype=bool)
    q = (
        motion.rotations
        * np.where(np.einsum("fjc,jc->fj", motion.rotations, motion.rotations[0]) < 0, -1.0, 1.0)[..., None]
    )
    return np.ptp(q, axis=0).max(axis=-1) <= 1e-9


def _rest_points(skeleton) -> np.ndarray:
    """World positions (P, 3) of every point (joints, then End Sites) in the rest pose."""
    j = skeleton.num_joints
    rest = Motion(skeleton, 1.0, np.tile([0.0, 0.0, 0.0, 1.0], (1, j, 1)), skeleton.offsets[None].copy())
    return world_positions(rest, end_sites=True)[0]


def _carried_reference(
    source: Motion,
    source_world: np.ndarray,
    src: np.ndarray,
    ref: Motion,
    pairs: dict[int, int],
    canon: np.ndarray,
    source_canon: np.ndarray,
    kids: dict[int, list[int]],
    first: dict[int, list[int]],
    parents: np.ndarray,
    turn: np.ndarray,
) -> Motion:
    """A reference for the solve, frame by frame: every mapped joint's rotation carried over
    from the source across the two rest poses, so each bone keeps the source's twist about
    itself (positions cannot see it); unmapped joints keep ``ref``'s local rotation.

    In a BVH rest pose every joint's frame is the world's, so two rigs differ there only in
    their bones' directions (a T-pose against an A-pose, a rig lying on its side). Each
    target joint ``j`` gets the rotation ``A_j`` that turns its rest bones onto the source's
    (in the target's axes), built down the hierarchy as a retargeter characterises two rigs
    in a common pose: the parent's ``A`` first, then the least turn of the bones hanging
    from ``j`` onto the source's (a swing for one bone, so no twist is invented; the best
    fit for several). The source's side of that fit is the chord to the bones' counterparts
    as the owner (the source joint that orients the last segment into them) sees it,
    averaged over the clip: the rest pose's chord where the chord is the owner's own
    segment, and what the owner's rotation actually carries where the source has joints the
    target lacks in between (a collar). The owner then gives, on every frame, the target
    joint's world rotation ``T G_s T^-1 A_j`` (``T`` the up turn).
    On a renamed or re-posed copy of the source's own skeleton this is its own rotation
    exactly, so the solve's swings vanish and the retargeted clip has the source's local
    rotations, not only its positions; on another rig the swings then correct the bones'
    directions and the twist follows the source's.

    ``source_world`` are the source joints' world rotations (F, Js, 4) and ``src`` its points
    (F, Ps, 3) in the target's axes (any uniform scale), both from the caller's forward
    kinematics.
    """
    tsk, ssk = ref.skeleton, source.skeleton
    nj = tsk.num_joints
    t_rest = _rest_points(tsk)
    s_rest = _rest_points(ssk) @ turn.T
    s_parents = point_parents(ssk)
    # The canonical points whose bones hang from each target joint: a point's offset lies in
    # its parent joint's frame, so that joint's rotation alone orients the bone to it.
    hanging: dict[int, list[int]] = {}
    for children in kids.values():
        for c in children:
            hanging.setdefault(int(parents[c]), []).append(c)
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    align = np.tile(identity, (nj, 1))
    owner = np.full(nj, -1)
    up = Rotation.from_matrix(turn).as_quat()
    for jt in range(nj):
        p = int(tsk.parents[jt])
        align[jt] = align[p] if p >= 0 else identity
        here = int(canon[jt])
        if here not in pairs:
            continue
        goals = [d for c in hanging.get(jt, []) for d in first.get(c, [])]
        if not goals:
            continue
        # The source joint that orients the last segment into a goal's counterpart, one whose
        # bone starts at the counterpart of ``jt`` where there is one.
        owners = [int(s_parents[pairs[d]]) for d in goals]
        candidates = [o for o in owners if 0 <= o < ssk.num_joints]
        start = int(source_canon[pairs[here]])
        at_start = [o for o in candidates if int(source_canon[o]) == start]
        o = (at_start or candidates or [-1])[0]
        # The directions of the goals' counterparts in that joint's own frame, averaged over
        # the clip: what its world rotation turns onto the source's chords. Where the chord is
        # one of its own segments this is the rest pose's (rigid with it, the same on every
        # frame). Where the source has joints the target lacks in between (a collar: the
        # target's bone from the chest to the upper arm, the source's from the chest through
        # its collar), the rest pose's chord is not what the owner's rotation carries: a
        # Bandai-Namco collar's local rotation is about 120 degrees, so the rest chord pointed
        # a CMU collar bone 137 degrees away from where it goes, and the solve's swing from
        # there spun the chest and collars by up to 177 degrees between frames on a walk with
        # lifted shoulders.
        u = t_rest[goals] - t_rest[here]
        if o >= 0:
            chords = src[:, [pairs[d] for d in goals]] - src[:, [pairs[here]]]
            own = qconj(qmul(qmul(up, source_world[:, o]), qconj(up)))
            v = qrot(own[:, None], chords).mean(axis=0)
        else:
            v = s_rest[[pairs[d] for d in goals]] - s_rest[pairs[here]]
        ok = (np.linalg.norm(u, axis=-1) > 0) & (np.linalg.norm(v, axis=-1) > 0)
        if not ok.any():
            continue
        align[jt] = qmul(_rotation(qrot(align[jt], u[ok])[None], v[ok][None])[0], align[jt])
        owner[jt] = o
    # World rotations: carried where a joint has a source owner, else the reference's local
    # rotation under the parent's.
    ref_local = ref.rotations[0]
    world = np.empty((source.num_frames, nj, 4))
    local = np.empty_like(world)
    for jt in range(nj):
        p = int(tsk.parents[jt])
        if owner[jt] >= 0:
            world[:, jt] = qmul(qmul(qmul(up, source_world[:, owner[jt]]), qconj(up)), align[jt])
            local[:, jt] = qmul(qconj(world[:, p]), world[:, jt]) if p >= 0 else world[:, jt]
        else:
            local[:, jt] = ref_local[jt]
            world[:, jt] = qmul(world[:, p], local[:, jt]) if p >= 0 else local[:, jt]
    trans = np.broadcast_to(ref.translations[:1], (source.num_frames,) + ref.translations.shape[1:])
    return Motion(tsk, ref.frame_time, local, trans.copy())


def _same_rig(source: Motion, target: Motion, pairs: dict[int, int]) -> np.ndarray | None:
    """The source joint of every target joint when the map pairs the two skeletons one to
    one, parents to parents, with the same offsets (joints and End Sites): the same rig under
    other names. None otherwise."""
    ssk, tsk = source.skeleton, target.skeleton
    j = tsk.num_joints
    if (
        ssk.num_joints != j
        or len(ssk.end_parents) != len(tsk.end_parents)
        or len(pairs) != j + len(tsk.end_parents)
    ):
        return None
    order = np.array([pairs.get(k, -1) for k in range(j)])
    if np.any(order < 0) or np.any(order >= j) or len(set(order.tolist())) != j:
        return None
    for k in range(j):
        p = tsk.parents[k]
        if (p < 0) != (ssk.parents[order[k]] < 0) or (p >= 0 and order[p] != ssk.parents[order[k]]):
            return None
    size = max(float(np.abs(tsk.offsets).max(initial=0.0)), 1e-300)
    if not np.allclose(tsk.offsets, ssk.offsets[order], rtol=0.0, atol=1e-9 * size):
        return None
    for e in range(len(tsk.end_parents)):
        mate = pairs.get(j + e, -1) - j
        if (
            not 0 <= mate < len(ssk.end_parents)
            or ssk.end_parents[mate] != order[tsk.end_parents[e]]
            or not np.allclose(tsk.end_offsets[e], ssk.end_offsets[mate], rtol=0.0, atol=1e-9 * size)
        ):
            return None
    return order


def _turn(
    a: int,
    goals: list[int],
    anchor: np.ndarray,
    pairs: dict[int, int],
    targets: np.ndarray,
    ref_pts: np.ndarray,
    src: np.ndarray,
    src_parent: np.ndarray,
    across: set[int],
) -> np.ndarray:
    """The world turn (F, 4) of point ``a``'s reference bones that best aims them at ``goals``.

    Each goal point ``d`` is wanted on the ray from its mapped ancestor (whose target is
    known) along the source's direction between their counterparts, at the reference's
    distance between the two: a swing when there is one goal, the least-squares rotation
    (Kabsch) when ``a`` branches (its bones are rigid: the hips' legs and spine cannot all
    follow).
    """
    u = ref_pts[goals] - ref_pts[a]  # (K, 3)
    centre = targets[:, a]  # (F, 3)
    v = np.empty((len(centre), len(goals), 3))
    for k, d in enumerate(goals):
        start = anchor[d] if anchor[d] != d else anchor[a]
        origin = targets[:, start]
        direction = _unit(src[:, pairs[d]] - src[:, pairs[start]])
        # Where the source has joints the target has not between the two (a collar bone),
        # its chord starts at a point the rigs place differently (CMU's chest sits at the
        # collar bones' height, Bandai-Namco's a hand lower), so it would tilt the bone; the
        # source's last bone alone ignores the chord's rise. Half way between the two keeps
        # both rigs' shoulders within their own range.
        before = int(src_parent[pairs[d]])
        if before != pairs[start] and before >= 0:
            across.add(d)
            direction = direction + _unit(src[:, pairs[d]] - src[:, before])
        norm = np.linalg.norm(direction, axis=-1, keepdims=True)
        # Wanted: along the source's direction from the mapped ancestor, as far as the
        # reference has the goal from it. From ``a`` itself that is exact; from a joint inside
        # an unmapped chain (Bandai-Namco's collar bone, which CMU's rig has not) the joint
        # turns towards that point only, never folding back to reach the ray.
        reach = float(np.linalg.norm(ref_pts[d] - ref_pts[start]))
        v[:, k] = origin + direction / np.where(norm > 0, norm, 1.0) * reach - centre
        v[norm[:, 0] <= 0, k] = u[k]
    return _rotation(np.broadcast_to(u, v.shape), v)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def _rotation(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The rotation (F, 4) turning the vectors ``u`` onto ``v`` (F, K, 3): the swing for one,
    the least-squares rotation for several (the IK's batched Kabsch, which swings where they
    are collinear)."""
    w = np.empty((len(v), 4))
    for start in range(0, len(v), _BLOCK):
        f = slice(start, start + _BLOCK)
        w[f] = _kabsch(np.ascontiguousarray(u[f]), np.ascontiguousarray(v[f]))
    return w


# ----------------------------------------------------------------------------- measures

CHAINS = ("spine", "L.arm", "R.arm", "L.leg", "R.leg", "other")


def chain_errors(
    result: Motion,
    source: Motion,
    mapping: JointMap,
    body: Body | None = None,
    turn: np.ndarray | None = None,
    pairs: dict[int, int] | None = None,
    rigid: set[int] | None = None,
) -> dict:
    """Per chain, how far the result's bone directions are from the source's (degrees).

    For every mapped point of the result whose nearest mapped ancestor point is mapped too,
    the angle between the vector from that ancestor to the point in the result and the
    vector between their counterparts in the source, on every frame.

    Bones ending in a ``rigid`` point hang from a branching joint (the hips' bones to the
    legs and the spine, the chest's to the neck and the arms: the target's proportions fix
    their angles to each other, so they can follow the source's only as a best fit) or span
    joints the target lacks (aimed along the source's last bone). They are measured apart,
    as ``proportions``.

    Returns
    -------
    dict
        chain (``"spine"``, ``"L.arm"`` ... ``"other"``) -> ``{"bones": n, "mean": deg, "max": deg}``
        over the bones the retargeting aims, with ``"proportions": {...}`` likewise for the
        rigid ones; only chains that have mapped bones.
    """
    rigid = set() if rigid is None else rigid
    body = analyse(result, "y") if body is None else body
    pairs = mapping.index_pairs() if pairs is None else pairs
    turn = np.eye(3) if turn is None else turn
    r = world_positions(result, end_sites=True)
    s = world_positions(source, end_sites=True) @ turn.T
    parents = point_parents(result.skeleton)
    angles: dict[str, list[np.ndarray]] = {}
    for p, sp in pairs.items():
        if body.canonical[p] != p:
            continue
        a = int(parents[p])
        while a >= 0 and a not in pairs:
            a = int(parents[a])
        if a < 0:
            continue
        u = r[:, p] - r[:, a]
        v = s[:, sp] - s[:, pairs[a]]
        nu, nv = np.linalg.norm(u, axis=-1), np.linalg.norm(v, axis=-1)
        ok = (nu > 0) & (nv > 0)
        if not ok.any():
            continue
        cos = np.sum(u[ok] * v[ok], axis=-1) / (nu[ok] * nv[ok])
        region = body.region[p] if body.region[p] in CHAINS else "other"
        kind = "proportions" if p in rigid else "aimed"
        angles.setdefault((region, kind), []).append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    out = {}
    for chain in CHAINS:
        entry = {}
        for kind in ("aimed", "proportions"):
            if (chain, kind) in angles:
                values = np.concatenate(angles[(chain, kind)])
                stats = {
                    "bones": len(angles[(chain, kind)]),
                    "mean": round(float(values.mean()), 4),
                    "max": round(float(values.max()), 4),
                }
                if kind == "aimed":
                    entry.update(stats)
                else:
                    entry["proportions"] = stats
        if entry:
            out[chain] = {"bones": 0, "mean": 0.0, "max": 0.0, **entry}
    return out


def retarget_auto(
    source: Motion,
    target: Motion,
    source_up: str = "y",
    target_up: str = "y",
    mapping: JointMap | None = None,
) -> Retargeted:
    """:func:`retarget` with the automatic map when none is given."""
    from .mapping import auto_map

    mapping = auto_map(target, source, target_up, source_up) if mapping is None else mapping
    return retarget(source, target, mapping, source_up, target_up)


def style_onto_base(
    base: Motion,
    style: Motion,
    base_up: str = "y",
    style_up: str = "y",
    map_file=None,
    pairs: dict | None = None,
) -> tuple[Motion, Retargeted | None]:
    """The style clip on BASE's skeleton and up axis, ready to be decomposed with BASE.

    As it is (and None) when both clips are on one skeleton with one up axis and no map file
    or pairs are given; else retargeted with the automatic map, a map file's pairs over it
    and ``pairs`` (base point -> style point or None, the editor's mapping table) over those
    (what ``stylecomp transfer``, ``decompose``, ``batch`` and the editor do with a style
    from another rig).
    """
    from .mapping import auto_map, load_map, override

    same_joints = base_up == style_up and base.skeleton.same_joints(style.skeleton)
    differ = proportions_differ(base, style) if same_joints else None
    if map_file is None and not pairs and same_joints and differ is None:
        return style, None
    jmap = auto_map(base, style, base_up, style_up)
    if map_file is not None:
        jmap = load_map(map_file, jmap)
    if pairs:
        jmap = override(jmap, pairs, "the joint mapping", how="mapping table")
    # At the base's frame rate before it is retargeted, not after: the retargeting solves each
    # frame's rotations from positions, and a bone whose twist about itself the source does not
    # fix (a collar bone, an elbow) may turn a long way between two frames where the arms move
    # fast; interpolated afterwards, those turns swung the points below them through poses the
    # clip never has (a CMU walk given the angry Bandai walk's style: a shoulder 20 degrees
    # past both clips, from the 30 fps style resampled to 120).
    resampled = None
    if abs(style.fps - base.fps) > FPS_RTOL * base.fps:
        resampled = f"style clip resampled from {style.fps:.4g} to {base.fps:.4g} fps"
        style = resample(style, base.fps)
    result = retarget(style, base, jmap, style_up, base_up)
    if resampled is not None:
        result.notes.append(resampled)
    if differ is not None:
        name, share = differ
        result.notes.append(
            f"the same joints with other bone lengths ({name} {share:+.0%}): another actor or "
            "calibration, put onto the base's proportions"
        )
    return result.motion, result


def bone_lengths(motion: Motion, translation_joint: int) -> np.ndarray:
    """Every joint's bone length (the median over frames of its offset from its parent), 0 for
    ``translation_joint`` and the joints above it, whose "bone" is the path."""
    inside = subtree(motion.skeleton, translation_joint)
    inside[translation_joint] = False
    out = np.zeros(motion.skeleton.num_joints)
    out[inside] = np.median(np.linalg.norm(motion.translations[:, inside], axis=-1), axis=0)
    return out


def proportions_differ(base: Motion, style: Motion) -> tuple[str, float] | None:
    """Whether two clips on the same joints have other bones: the bone that differs most (its
    name and relative difference, style against base), or None where the bones' differences
    sum to no more than ``PROPORTIONS_RTOL`` of the body's summed bone length.

    One actor's takes on a studio's rig have the same bones (the shared clips of each rig
    agree exactly); another actor, or the same one calibrated again, has others, and a
    decomposition of the two as they are would take the difference in proportions for
    style: a taller actor's feet sit lower under the hips, and the base's legs would be
    stretched towards them. End Sites are left out: exporters write them with and without
    length for one body.
    """
    h = find_translation_joint(base)
    a, b = bone_lengths(base, h), bone_lengths(style, h)
    total = max(a.sum(), b.sum(), 1e-300)
    if np.abs(b - a).sum() <= PROPORTIONS_RTOL * total:
        return None
    # the bone that differs most for its length, of those longer than 1 % of the longest (a
    # bone of no length, or a finger's few millimetres, would say nothing)
    long = a > 0.01 * a.max(initial=0.0)
    rel = np.where(long, np.abs(b - a) / np.where(long, a, 1.0), -1.0)
    k = int(np.argmax(rel))
    return base.skeleton.names[k], float((b[k] - a[k]) / a[k])


def bend_angles(motion: Motion) -> tuple[list[str], np.ndarray]:
    """How far each joint bends on every frame: the angle (degrees) between the joint's own bone
    (from its parent) and its longest child bone, looking through zero-length bones.

    Returns
    -------
    names : list of str
        The joints measured (those with a bone above and below).
    angles : ndarray of shape (F, len(names))
    """
    sk = motion.skeleton
    pos = world_positions(motion, end_sites=True)
    parents = point_parents(sk)
    lengths = np.zeros(len(parents))
    lengths[parents >= 0] = np.linalg.norm(
        pos[:, parents >= 0] - pos[:, parents[parents >= 0]], axis=-1
    ).mean(axis=0)
    size = max(float(lengths.max(initial=0.0)), 1e-12)
    has = lengths > ALIAS_RTOL * size
    canon = np.arange(len(parents))
    for p in range(len(parents)):
        if parents[p] >= 0 and not has[p]:
            canon[p] = canon[parents[p]]
    names, angles = [], []
    for j in range(sk.num_joints):
        if canon[j] != j or parents[j] < 0:
            continue
        above = canon[parents[j]]
        below = [c for c in range(len(parents)) if parents[c] >= 0 and canon[parents[c]] == j and has[c]]
        if not below:
            continue
        child = max(below, key=lambda c: lengths[c])
        u = pos[:, j] - pos[:, above]
        v = pos[:, child] - pos[:, j]
        cos = np.sum(u * v, axis=-1) / np.maximum(
            np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-300
        )
        names.append(sk.names[j])
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return names, np.stack(angles, axis=1) if angles else np.zeros((motion.num_frames, 0))
