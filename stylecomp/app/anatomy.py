"""Body parts and sides of a skeleton's points, from joint names: words and tints for animators.

No Qt and no GL: numpy and the skeleton only, so the presenter that uses it is tested without
a display. Rigs name their joints in many ways (``LeftUpLeg``, ``UpperLeg_L``, ``LHipJoint``,
``lhand``, ``thigh.L``); :func:`side_of` and :func:`part_of` read the usual spellings, and a
point whose name says nothing takes its parent's part and side (End Sites, fingers).

Readable names for degrees of freedom (``LeftLeg.Xrotation`` -> "left knee, bend") are here
too, for the warp DOF chooser.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

Side = str  # "left", "right" or "centre"
# Body parts in the order captions name them when they tie.
PARTS = ("spine", "head", "arms", "legs", "hips")

# "Left..." anywhere, "_L", ".L", "-L" at the end or between parts. A leading capital L or R
# starting a CamelCase name (LHipJoint, RThumb) and a lowercase l/r before a body word
# (lhand, rfoot) are read in side_of, case-sensitively: "LowerArm" is no left.
_LEFT = re.compile(r"left|[_.\-]l$|[_.\-]l[_.\-]", re.IGNORECASE)
_RIGHT = re.compile(r"right|[_.\-]r$|[_.\-]r[_.\-]", re.IGNORECASE)
_PREFIXED = r"(hand|foot|fingers|thumb|hip|up|shoulder|arm|leg|toe|collar|clavicle|elbow|wrist|knee|ankle)"
_ARM = (
    "shoulder",
    "collar",
    "clavicle",
    "arm",
    "elbow",
    "wrist",
    "hand",
    "finger",
    "thumb",
    "index",
    "middle",
    "ring",
    "pinky",
)
_LEG = ("upleg", "thigh", "leg", "knee", "shin", "calf", "ankle", "foot", "toe", "hipjoint", "heel")
_HEAD = ("head", "neck", "nose", "eye", "jaw", "skull")
_SPINE = ("spine", "chest", "back", "torso", "abdomen", "waist", "lowerback", "upperback", "pelvis")


def _lower_tokens(name: str) -> str:
    return re.sub(r"[^a-z]", "", name.lower())


def side_of(name: str) -> Side | None:
    """ "left" or "right" when the name says so, else None."""
    base = name.split(" (End Site")[0]
    # A capital L or R starting a CamelCase name (LHipJoint, RThumb) is a side, "Leg" is not.
    if re.match(r"^L[A-Z]", base) or re.match(rf"^l{_PREFIXED}", base) or _LEFT.search(base):
        return "left"
    if re.match(r"^R[A-Z]", base) or re.match(rf"^r{_PREFIXED}", base) or _RIGHT.search(base):
        return "right"
    return None


def part_of(name: str) -> str | None:
    """The body part a joint name belongs to ("arms", "legs", "spine", "head", "hips"), or None."""
    t = _lower_tokens(name.split(" (End Site")[0])
    if any(k in t for k in _HEAD):
        return "head"
    # Arms before legs: "UpperArm" holds "arm"; legs before spine: "LeftUpLeg".
    if any(k in t for k in _ARM) and "leg" not in t:
        return "arms"
    if any(k in t for k in _LEG) or t in ("lhip", "rhip", "lefthip", "righthip"):
        return "legs"
    if any(k in t for k in _SPINE):
        return "spine"
    if "hip" in t or "root" in t:
        return "hips"
    return None


@dataclass(frozen=True)
class Anatomy:
    """Part and side of every point (joints then End Sites) of a skeleton.

    Attributes
    ----------
    names : list of str
    parts : list of str
        One of :data:`PARTS` per point ("hips" when nothing better is known).
    sides : list of str
        "left", "right" or "centre" per point.
    head : int or None
        The head's point (the facing cue sits in front of it).
    left, right : int or None
        A left and a right point of the same kind (upper legs, else shoulders), whose line
        across the body gives the way the character faces.
    """

    names: list[str]
    parts: list[str]
    sides: list[str]
    head: int | None
    left: int | None
    right: int | None

    @classmethod
    def of(cls, skeleton) -> Anatomy:
        names = list(skeleton.names) + _end_site_names(skeleton)
        parents = np.concatenate([skeleton.parents, skeleton.end_parents]).astype(int)
        parts: list[str | None] = [part_of(n) for n in names]
        sides: list[str | None] = [side_of(n) for n in names]
        for i, p in enumerate(parents):  # parents come first: inherit what the name does not say
            if p >= 0:
                if parts[i] is None or (parts[p] in ("arms", "legs") and parts[i] in ("spine", "hips")):
                    parts[i] = parts[p]
                if sides[i] is None and sides[p] in ("left", "right"):
                    sides[i] = sides[p]
        parts_f = [p or "hips" for p in parts]
        sides_f = [s or "centre" for s in sides]
        head = _first(names, parts_f, lambda n: "head" in n.lower() and "end site" not in n.lower())
        if head is None:
            head = _first(names, parts_f, lambda n: "neck" in n.lower())
        left = right = None
        for kind in (("upleg", "thigh", "upperleg", "hip"), ("arm", "shoulder")):
            left = _first(
                names,
                parts_f,
                lambda n, k=kind: sides_f[names.index(n)] == "left" and any(x in _lower_tokens(n) for x in k),
            )
            right = _first(
                names,
                parts_f,
                lambda n, k=kind: (
                    sides_f[names.index(n)] == "right" and any(x in _lower_tokens(n) for x in k)
                ),
            )
            if left is not None and right is not None:
                break
        else:
            left = right = None
        return cls(names, parts_f, sides_f, head, left, right)

    def part_shares(self, weights: np.ndarray) -> dict[str, float]:
        """Share of ``weights`` (one per point, e.g. squared movement) per body part, with
        left and right apart ("left arm") and together ("arms")."""
        w = np.asarray(weights, dtype=float)
        total = float(w.sum())
        if total <= 0:
            return {}
        shares: dict[str, float] = {}
        for i, (part, side) in enumerate(zip(self.parts, self.sides)):
            shares[part] = shares.get(part, 0.0) + w[i] / total
            if part in ("arms", "legs") and side in ("left", "right"):
                key = f"{side} {part[:-1]}"
                shares[key] = shares.get(key, 0.0) + w[i] / total
        return shares

    def describe(self, weights: np.ndarray) -> str:
        """ "spine and arms": the one or two body parts that carry most of ``weights``."""
        shares = self.part_shares(weights)
        if not shares:
            return "nothing"
        chosen: list[str] = []
        covered = 0.0
        for part in sorted(PARTS, key=lambda p: -shares.get(p, 0.0)):
            share = shares.get(part, 0.0)
            if share < 0.15 or len(chosen) == 2 or covered >= 0.7:
                break
            name = part
            if part in ("arms", "legs"):  # one side doing most of it: say which
                left, right = shares.get(f"left {part[:-1]}", 0.0), shares.get(f"right {part[:-1]}", 0.0)
                if max(left, right) > 2.5 * max(min(left, right), 1e-12):
                    name = f"{'left' if left > right else 'right'} {part[:-1]}"
            chosen.append(name)
            covered += share
        if not chosen:
            chosen = [max(shares, key=shares.get)]
        return " and ".join(chosen)

    def facing(self, poses: np.ndarray, up_axis: int = 1) -> np.ndarray | None:
        """Unit forward direction of each pose (F, P, 3) -> (F, 3), or None when the rig has no
        left and right points. Forward is across-the-body (left minus right) crossed with up."""
        if self.left is None or self.right is None:
            return None
        across = poses[:, self.left] - poses[:, self.right]
        up = np.zeros(3)
        up[up_axis] = 1.0
        forward = np.cross(across, up)
        forward[:, up_axis] = 0.0
        norm = np.linalg.norm(forward, axis=1, keepdims=True)
        return np.divide(forward, norm, out=np.zeros_like(forward), where=norm > 1e-12)


def _first(names, parts, test) -> int | None:
    for i, n in enumerate(names):
        if test(n):
            return i
    return None


def _end_site_names(skeleton) -> list[str]:
    return [f"{skeleton.names[p]} (End Site)" for p in skeleton.end_parents]


# ---------------------------------------------------------------------------- DOF names
_JOINT_WORDS = (
    # (name tokens, readable joint) in the order tried: the most specific first.
    (("upleg", "thigh", "upperleg", "hip"), "hip"),
    (("lowerleg", "knee", "shin", "calf"), "knee"),
    (("foot", "ankle"), "ankle"),
    (("toe",), "toes"),
    (("forearm", "lowerarm", "elbow"), "elbow"),
    (("upperarm", "arm"), "shoulder"),
    (("shoulder", "collar", "clavicle"), "collarbone"),
    (("hand", "wrist"), "wrist"),
    (("neck",), "neck"),
    (("head",), "head"),
    (("chest", "spine2", "spine1", "upperback"), "chest"),
    (("spine", "back", "abdomen", "waist"), "spine"),
    (("hips", "pelvis", "root"), "hips"),
)


def readable_joint(name: str) -> str:
    """``LeftUpLeg`` -> "left hip", ``LowerLeg_R`` -> "right knee", ``Spine1`` -> "chest"."""
    side = side_of(name)
    t = _lower_tokens(name)
    if t.startswith(("left", "right")):
        t = t[4:] if t.startswith("left") else t[5:]
    joint = "hips" if t.startswith(("hips", "pelvis", "root")) or t == "hip" and side is None else None
    if joint is None and "leg" in t and not any(k in t for k in ("upleg", "upperleg", "lowerleg")):
        joint = "knee"  # LeftLeg is the shin in the Biovision/CMU naming
    for tokens, word in _JOINT_WORDS:
        if joint is None and any(k in t for k in tokens):
            joint = word
    joint = joint or name
    return f"{side} {joint}" if side in ("left", "right") else joint


def readable_dof(dof: str) -> tuple[str, str]:
    """A warp DOF name as (body part group, readable name).

    ``LeftLeg.Xrotation`` -> ("Legs", "left knee: rotate X"); ``LeftFoot.y`` -> ("Legs",
    "left ankle: up and down in the body's frame"). Rigs point their joint axes every which
    way, so a channel keeps its axis letter rather than a guess such as "bend"; coordinates
    are in the body's own frame (up, forward), so they get words. The chooser shows the
    file's own name beside it (two spine joints both read "spine").
    """
    joint, _, channel = dof.partition(".")
    part = part_of(joint) or "hips"
    group = {"spine": "Spine", "head": "Head and neck", "arms": "Arms", "legs": "Legs", "hips": "Hips"}[part]
    word = readable_joint(joint)
    c = channel.lower()
    if c.endswith("position"):
        return group, f"{word}: move {channel[:1].upper()}"
    if c.endswith("rotation"):
        return group, f"{word}: rotate {channel[:1].upper()}"
    what = {"x": "sideways", "y": "up and down", "z": "forward and back"}.get(c)
    return group, f"{word}: {what} in the body's frame" if what else f"{word}: {channel}"
