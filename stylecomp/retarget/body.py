"""The body parts of a skeleton, found from the hierarchy's shape and the clip's poses.

Retargeting works on *points*: every joint and every End Site, as
``world_positions(motion, end_sites=True)`` lists them. A point whose bone has no length
(CMU's ``LHipJoint``, ``lowerback``; Bandai-Namco's End Sites at zero offset) sits where its
parent is; it is an *alias* of that point and takes no part in matching. The other points
form the *canonical* tree.

:func:`analyse` names the body parts of that tree, by shape alone:

* the **hips**: the translation joint (:func:`stylecomp.core.trajectory.find_translation_joint`);
* the **legs**: the two lowest ends whose chains branch well above the ground; along each, the
  thigh and the shin are the two consecutive bones with the largest total length, which
  places the ``upleg`` (hip), ``leg`` (knee) and ``foot`` (ankle) points, then ``toe`` and
  ``toe_end`` below;
* the **head**: the highest end outside the legs; the chain from the hips to it holds the
  spine, the chest and the neck;
* the **arms**: the two farthest-reaching groups of ends branching off that chain; the hand is
  where an arm's ends (fingers) part, or its last long bone, and the forearm, upper arm and
  collar bone are the points before it; the chest is where the arms branch.

Left and right come from the joint names where both sides carry a marker, else from the
body's geometry (the left hip lies to the left of the feet's forward direction).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stylecomp.core.kinematics import point_parents, world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.trajectory import UP_AXES, facing_directions, find_translation_joint

from .names import ParsedName, parse

# A bone shorter than this fraction of the body's size has no length (an alias).
ALIAS_RTOL = 1e-6
# Frames looked at.
_SAMPLE_FRAMES = 120
# The two legs branch at least this far (a fraction of the hips' height over the lowest foot)
# above the lowest foot.
_LEG_BRANCH = 0.6
# An arm's last bones shorter than this fraction of its longest bone are the hand's (fingers).
_HAND_BONE = 0.35
# An arm reaches at least this fraction of the head's height over the hips from the chest.
_ARM_REACH = 0.25

SIDES = ("L", "R")


def point_names(skeleton) -> list[str]:
    """The names of every point: the joints', then ``"Joint (End Site)"`` for End Sites
    (numbered when a joint has several), as the decomposition names their columns."""
    counts = np.bincount(skeleton.end_parents, minlength=skeleton.num_joints)
    seen = np.zeros(skeleton.num_joints, dtype=int)
    names = list(skeleton.names)
    for p in skeleton.end_parents:
        seen[p] += 1
        suffix = f" {seen[p]}" if counts[p] > 1 else ""
        names.append(f"{skeleton.names[p]} (End Site{suffix})")
    return names


def sample(motion: Motion) -> Motion:
    """At most ``_SAMPLE_FRAMES`` frames spread over the clip."""
    if motion.num_frames <= _SAMPLE_FRAMES:
        return motion
    return motion[np.linspace(0, motion.num_frames - 1, _SAMPLE_FRAMES).round().astype(int)]


@dataclass(eq=False)
class Body:
    """A skeleton's points and its body parts.

    Attributes
    ----------
    names : list of str
        Point names (:func:`point_names`).
    parents : ndarray of int (P,)
        Each point's parent point.
    canonical : ndarray of int (P,)
        The point each point sits at: itself, or for an alias the nearest ancestor with length.
    lengths : ndarray (P,)
        Mean length of each point's bone over the clip (file units); 0 for roots.
    positions : ndarray (S, P, 3)
        World positions on the sampled frames.
    up : str
    hips : int
    roles : dict of str to int
        Body part -> canonical point: ``hips``, ``spine.1`` ... ``spine.K``, ``chest``,
        ``neck.1`` ... ``neck.N``, ``head``, ``head_end``, and per side ``L.clavicle``,
        ``L.upperarm``, ``L.forearm``, ``L.hand``, ``L.upleg``, ``L.leg``, ``L.foot``, ``L.toe``,
        ``L.toe_end`` (R likewise); only those the skeleton has.
    region : list of str (P,)
        The part of the body each point belongs to: ``"L.leg"``, ``"R.arm"``, ``"spine"``
        (hips to head, chest and neck included) or ``""``.
    parsed : list of ParsedName (P,)
        What each point's name says (an End Site: its joint's name with ``end``).
    side_from : str
        ``"names"`` or ``"shape"``: how left and right were told apart.
    notes : list of str
    """

    names: list[str]
    parents: np.ndarray
    canonical: np.ndarray
    lengths: np.ndarray
    positions: np.ndarray
    up: str
    hips: int
    roles: dict[str, int] = field(default_factory=dict)
    region: list[str] = field(default_factory=list)
    parsed: list[ParsedName] = field(default_factory=list)
    side_from: str = "names"
    notes: list[str] = field(default_factory=list)

    @property
    def num_points(self) -> int:
        return len(self.names)

    def role_of(self, point: int) -> str | None:
        """The body part of a canonical point, or None."""
        c = int(self.canonical[point])
        for role, p in self.roles.items():
            if p == c:
                return role
        return None

    def count(self, prefix: str) -> int:
        """How many ``prefix.k`` roles there are (``"spine"`` -> K)."""
        return sum(1 for r in self.roles if r.startswith(prefix + "."))


def analyse(motion: Motion, up: str = "y") -> Body:
    """Find the body parts of a clip's skeleton (module docstring)."""
    sk = motion.skeleton
    few = sample(motion)
    pos = world_positions(few, end_sites=True)
    parents = point_parents(sk)
    n = len(parents)
    h = find_translation_joint(few)
    a = UP_AXES[up]
    size = max(float(np.ptp(pos.mean(axis=0), axis=0).max()), 1e-12)
    lengths = np.zeros(n)
    has_parent = parents >= 0
    lengths[has_parent] = np.linalg.norm(pos[:, has_parent] - pos[:, parents[has_parent]], axis=-1).mean(
        axis=0
    )
    canonical = np.arange(n)
    below = np.zeros(n, bool)  # strictly below the hips
    for p in range(n):
        q = parents[p]
        if q >= 0 and (q == h or below[q]):
            below[p] = True
            if lengths[p] <= ALIAS_RTOL * size:
                canonical[p] = canonical[q]
    jn = sk.num_joints
    parsed = [parse(name) for name in sk.names]
    parsed += [ParsedName(parsed[j].side, parsed[j].key + "end", None) for j in sk.end_parents]
    body = Body(point_names(sk), parents, canonical, lengths, pos, up, h, parsed=parsed, region=[""] * n)
    # The canonical tree below the hips: parent and children of each canonical point.
    cparent = np.where(has_parent, canonical[np.maximum(parents, 0)], -1)
    is_canon = below & (canonical == np.arange(n))
    kids: dict[int, list[int]] = {h: []}
    for p in np.flatnonzero(is_canon):
        kids.setdefault(int(p), [])
        kids.setdefault(int(cparent[p]), []).append(int(p))
    leaves = [p for p in kids if p != h and not kids[p]]
    height = (pos[..., a] - pos[:, h : h + 1, a]).mean(axis=0)

    def path(p: int) -> list[int]:
        """Canonical points from the hips down to ``p``."""
        out = [p]
        while out[-1] != h:
            out.append(int(cparent[out[-1]]))
        return out[::-1]

    def subtree(top: int) -> set[int]:
        out, stack = set(), [top]
        while stack:
            p = stack.pop()
            out.add(p)
            stack += kids.get(p, [])
        return out

    body.roles["hips"] = h
    legs = _find_legs(leaves, height, path)
    leg_points: set[int] = set()
    leg_info = []
    if legs is None:
        body.notes.append("no two legs found (two low ends branching near the hips)")
    else:
        for foot, lca in legs:
            chain = path(foot)
            chain = chain[chain.index(lca) :]
            roles = _leg_roles(chain, lengths)
            if roles is None:
                body.notes.append(f"the leg ending in {body.names[foot]!r} has fewer than three bones")
                leg_info = []
                break
            top = chain[1]
            leg_info.append((roles, subtree(top)))
        for _, pts in leg_info:
            leg_points |= pts
    rest = [p for p in leaves if p not in leg_points]
    if not rest:
        body.notes.append("no head found (no end above the hips outside the legs)")
        return _finish(body, few, leg_info, [], [], [], sk, jn)
    head_leaf = max(rest, key=lambda p: height[p])
    spine_path = path(head_leaf)
    on_spine = {p: i for i, p in enumerate(spine_path)}
    groups: dict[tuple[int, int], list[int]] = {}
    for leaf in rest:
        if leaf == head_leaf:
            continue
        chain = path(leaf)
        k = max(i for i, p in enumerate(chain) if p in on_spine)
        if k + 1 >= len(chain):
            continue
        groups.setdefault((chain[k], chain[k + 1]), []).append(leaf)
    reach = max(float(height[head_leaf]), 1e-12)

    def extent(item) -> float:
        (branch, _), ends = item
        return max(float(np.linalg.norm(pos[:, e] - pos[:, branch], axis=-1).mean()) for e in ends)

    arm_groups = sorted(groups.items(), key=extent, reverse=True)[:2]
    arm_groups = [g for g in arm_groups if extent(g) >= _ARM_REACH * reach]
    arm_info = []
    for (branch, top), ends in arm_groups:
        hand = _common_ancestor(ends, path)
        chain = path(hand)
        chain = chain[chain.index(branch) :]
        if len(chain) > 2 and _is_tip(chain[-1], body, jn):
            chain.pop()  # the hand's End Site: the hand is the joint it hangs from
        longest = max(lengths[p] for p in chain[1:])
        while len(chain) > 2 and lengths[chain[-1]] < _HAND_BONE * longest:
            chain.pop()
        arm_info.append((branch, chain, subtree(top)))
    chest_index = max((on_spine[b] for b, _, _ in arm_info), default=None)
    return _finish(body, few, leg_info, arm_info, spine_path, [chest_index], sk, jn)


def _is_tip(point: int, body: Body, jn: int) -> bool:
    """An End Site, or a leaf joint named as one (``HeadTop_End``, ``LeftHand_Nub``)."""
    key = body.parsed[point].key
    return (
        point >= jn
        or key.endswith(("end", "nub", "tip", "site"))
        or body.parsed[point].role in ("head_end", "toe_end")
    )


def _find_legs(leaves: list[int], height: np.ndarray, path) -> list[tuple[int, int]] | None:
    """The two feet (lowest ends whose chains branch well above them) and their branch point."""
    if len(leaves) < 2:
        return None
    order = sorted(leaves, key=lambda p: height[p])
    first = order[0]
    chain = path(first)
    for leaf in order[1:]:
        other = set(path(leaf))
        lca = next(p for p in reversed(chain) if p in other)
        if lca != first and height[lca] - height[first] >= _LEG_BRANCH * (0.0 - height[first]):
            return [(first, lca), (leaf, lca)]
    return None


def _leg_roles(chain: list[int], lengths: np.ndarray) -> dict[str, int] | None:
    """Roles along a leg chain that starts at its branch point: thigh and shin are the two
    consecutive bones with the largest total length."""
    if len(chain) < 4:
        return None
    bone = [lengths[p] for p in chain]  # bone[k]: from chain[k - 1] to chain[k]
    k = max(range(1, len(chain) - 2), key=lambda i: bone[i + 1] + bone[i + 2])
    roles = {}
    for name, i in zip(("upleg", "leg", "foot", "toe", "toe_end"), range(k, len(chain))):
        roles[name] = chain[i]
    return roles


def _common_ancestor(points: list[int], path) -> int:
    paths = [path(p) for p in points]
    common = paths[0]
    for other in paths[1:]:
        k = 0
        while k < min(len(common), len(other)) and common[k] == other[k]:
            k += 1
        common = common[:k]
    return common[-1]


def _finish(body: Body, few: Motion, leg_info, arm_info, spine_path, chest, sk, jn) -> Body:
    """Sides, spine, neck and head roles, and regions."""
    pos = body.positions
    up_vec = np.eye(3)[UP_AXES[body.up]]
    leg_sides = _sides(
        [roles["upleg"] for roles, _ in leg_info], [pts for _, pts in leg_info], body, few, leg_info
    )
    for (roles, pts), side in zip(leg_info, leg_sides):
        for name, p in roles.items():
            body.roles[f"{side}.{name}"] = p
        for p in pts:
            body.region[p] = f"{side}.leg"
    if arm_info:
        arm_sides = _sides(
            [chain[-3] if len(chain) >= 3 else chain[-1] for _, chain, _ in arm_info],
            [pts for _, _, pts in arm_info],
            body,
            few,
            leg_info,
        )
        for (_branch, chain, pts), side in zip(arm_info, arm_sides):
            names = ("hand", "forearm", "upperarm", "clavicle")
            for name, p in zip(names, reversed(chain[1:])):
                body.roles[f"{side}.{name}"] = p
            for p in pts:
                body.region[p] = f"{side}.arm"
    if spine_path:
        ci = chest[0]
        head_leaf = spine_path[-1]
        head_end = None
        if _is_tip(head_leaf, body, jn) or body.parsed[head_leaf].key.endswith("top"):
            head_end = head_leaf
        head = spine_path[-2] if head_end is not None and len(spine_path) >= 3 else head_leaf
        if head == head_leaf:
            head_end = None
        hi = spine_path.index(head)
        if ci is None or ci >= hi:
            ci = None
        spine = spine_path[1:ci] if ci is not None else spine_path[1:hi]
        neck = spine_path[ci + 1 : hi] if ci is not None else []
        for k, p in enumerate(spine, 1):
            body.roles[f"spine.{k}"] = p
        if ci is not None:
            body.roles["chest"] = spine_path[ci]
        for k, p in enumerate(neck, 1):
            body.roles[f"neck.{k}"] = p
        body.roles["head"] = head
        if head_end is not None:
            body.roles["head_end"] = head_end
        for p in spine_path:
            body.region[p] = "spine"
    # Aliases and points below a region's canonical points take its region.
    for p in range(body.num_points):
        c = body.canonical[p]
        if c != p:
            body.region[p] = body.region[c]
    del up_vec, pos
    return body


def _sides(anchors: list[int], members: list[set[int]], body: Body, few: Motion, leg_info) -> list[str]:
    """Which of two limbs is left: by names when both carry opposite markers, else by shape."""
    if len(anchors) < 2:
        if len(anchors) == 1:
            side = _side_by_name(members[0], body)
            return [side or "L"]
        return []
    by_name = [_side_by_name(m, body) for m in members]
    if set(by_name) == {"L", "R"}:
        return by_name
    body.side_from = "shape"
    left = _left_vector(body, few, leg_info)
    pos = body.positions
    d = np.sum((pos[:, anchors[0]] - pos[:, anchors[1]]) * left, axis=-1).mean()
    return ["L", "R"] if d >= 0 else ["R", "L"]


def _side_by_name(points: set[int], body: Body) -> str | None:
    sides = [body.parsed[p].side for p in points if body.parsed[p].side]
    if not sides:
        return None
    left = sides.count("L")
    right = len(sides) - left
    return "L" if left > right else "R" if right > left else None


def _left_vector(body: Body, few: Motion, leg_info) -> np.ndarray:
    """The body's right-to-left direction on every frame (S, 3): the up axis crossed with the
    feet's forward direction (ankle to toe), or with the facing of the hips' frame."""
    pos = body.positions
    a = UP_AXES[body.up]
    forward = np.zeros((len(pos), 3))
    for roles, _ in leg_info:
        if "toe" in roles:
            forward += pos[:, roles["toe"]] - pos[:, roles["foot"]]
    forward[:, a] = 0.0
    if not np.all(np.linalg.norm(forward, axis=-1) > 0):
        forward = facing_directions(few, body.hips, body.up)
    up_vec = np.broadcast_to(np.eye(3)[a], forward.shape)
    return np.cross(up_vec, forward)
