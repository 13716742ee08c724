"""Which joint of the style clip's skeleton stands for which joint of the base's.

:func:`auto_map` matches the two skeletons' points (joints and End Sites, named as
:func:`stylecomp.retarget.body.point_names` names them):

1. **Same names.** When every base joint's normalised name (:mod:`stylecomp.retarget.names`:
   no namespace or prefix, any case or separator) names one style joint and the hierarchies
   agree, the map is one to one (``mixamorig:Hips`` is ``Hips``).
2. **Body parts by shape** (:func:`stylecomp.retarget.body.analyse`): hips, chest, head, each
   side's collar bone, upper arm, forearm, hand, thigh, shin, foot, toe, and the spine and
   neck joints in order where both skeletons have as many of them. Each pair's confidence
   says whether the names agree with the shape (1.0), say nothing (0.75), or disagree (0.5).
3. **Same names, the rest.** Points left over (fingers, a jaw) pair with a style point of the
   same normalised name in the same body part (0.8).

Base points with no counterpart are *unmapped*: inside a chain (an extra spine joint) they
share the rotation of the chain around them; at a chain's end (fingers the style clip has
not) they keep the base's motion. Style points with no counterpart are not used.

A map is written and read as JSON (:func:`map_text`, :func:`load_map`)::

    {
      "format": "stylecomp-joint-map", "version": 1,
      "base": "walk.bvh", "style": "cmu_131_01.bvh",
      "joints": {"Hips": "Hips", "UpperLeg_L": "LeftHip", "Shoulder_L": null, ...},
      "confidence": {"Hips": 1.0, ...},
      "how": {"Hips": "name and shape", ...}
    }

``joints`` maps a base point to a style point, or to ``null`` for none; only ``joints`` is
read back (``confidence`` and ``how`` are for the reader). A file given with ``--map`` may
list only some base points: those override the automatic map, the others keep it.
"""

from __future__ import annotations

import difflib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stylecomp.core.errors import StylecompError
from stylecomp.core.motion import Motion

from .body import Body, analyse, point_names
from .names import parse

FORMAT = "stylecomp-joint-map"
VERSION = 1

# Confidences (see the module docstring).
SAME_NAMES = 1.0
SHAPE_AND_NAME = 1.0
SHAPE_ONE_NAME = 0.9
SHAPE_ONLY = 0.75
NAME_ONLY = 0.8
SHAPE_NAMES_DISAGREE = 0.5
FROM_FILE = 1.0


@dataclass(eq=False)
class JointMap:
    """A map from the base skeleton's points to the style skeleton's.

    Attributes
    ----------
    base_names, style_names : list of str
        Point names of each skeleton (joints, then End Sites).
    pairs : dict of str to str or None
        Every base point -> its style point, or None.
    confidence : dict of str to float
        How sure the automatic map is of each base point's pair (0 for none; 1 for a pair a
        map file gave).
    how : dict of str to str
        How each pair was found: ``"same name"``, ``"name and shape"``, ``"shape"``,
        ``"name"``, ``"shape (names disagree)"``, ``"map file"``, ``"zero-length: moves with
        X"``, ``"none"``.
    notes : list of str
    """

    base_names: list[str]
    style_names: list[str]
    pairs: dict[str, str | None]
    confidence: dict[str, float]
    how: dict[str, str]
    notes: list[str] = field(default_factory=list)

    def index_pairs(self) -> dict[int, int]:
        """Base point index -> style point index, for the mapped points."""
        b = {n: i for i, n in enumerate(self.base_names)}
        s = {n: i for i, n in enumerate(self.style_names)}
        return {b[k]: s[v] for k, v in self.pairs.items() if v is not None}

    @property
    def mapped(self) -> list[str]:
        return [n for n in self.base_names if self.pairs.get(n) is not None]

    @property
    def unmapped(self) -> list[str]:
        return [n for n in self.base_names if self.pairs.get(n) is None]

    def to_dict(self, base: str | None = None, style: str | None = None) -> dict:
        """The JSON form (module docstring)."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "base": base,
            "style": style,
            "joints": {n: self.pairs.get(n) for n in self.base_names},
            "confidence": {n: round(float(self.confidence.get(n, 0.0)), 3) for n in self.base_names},
            "how": {n: self.how.get(n, "none") for n in self.base_names},
        }

    def table(self) -> str:
        """A readable table: base point, style point, confidence, how."""
        width = max((len(n) for n in self.base_names), default=4)
        swidth = max([len(v) for v in self.pairs.values() if v] + [5])
        lines = [f"{'base':<{width}}  {'style':<{swidth}}  conf.  how"]
        for n in self.base_names:
            v = self.pairs.get(n)
            lines.append(
                f"{n:<{width}}  {(v or '-'):<{swidth}}  {self.confidence.get(n, 0.0):5.2f}  "
                f"{self.how.get(n, 'none')}"
            )
        return "\n".join(lines)


def _same_names(base: Motion, style: Motion) -> dict[int, int] | None:
    """Joint -> joint when the normalised names match one to one and the hierarchies agree."""
    bs, ss = base.skeleton, style.skeleton
    if bs.num_joints != ss.num_joints:
        return None
    bn = [parse(n).normal for n in bs.names]
    sn = [parse(n).normal for n in ss.names]
    if len(set(bn)) != len(bn) or len(set(sn)) != len(sn) or set(bn) != set(sn):
        return None
    where = {n: i for i, n in enumerate(sn)}
    pairs = {j: where[n] for j, n in enumerate(bn)}
    for j, p in enumerate(bs.parents):
        sp = ss.parents[pairs[j]]
        if (p < 0) != (sp < 0) or (p >= 0 and pairs[int(p)] != sp):
            return None
    return pairs


def _role_agrees(body: Body, point: int, role: str) -> bool | None:
    """Whether the name of ``point`` agrees with its body part ``role``; None if it says nothing."""
    parsed = body.parsed[point]
    if parsed.role is None:
        return None
    side, _, part = role.rpartition(".")
    if part.isdigit():  # spine.2, neck.1
        side, part = "", side
    if side in ("L", "R"):
        if parsed.side and parsed.side != side:
            return False
    names = {
        "clavicle": {"clavicle", "shoulder"},
        "upperarm": {"upperarm", "shoulder"},
        "chest": {"spine"},
        "spine": {"spine"},
        "neck": {"neck"},
    }.get(part, {part})
    return parsed.role in names


def auto_map(base: Motion, style: Motion, base_up: str = "y", style_up: str = "y") -> JointMap:
    """The automatic map from ``base``'s points to ``style``'s (module docstring)."""
    bnames, snames = point_names(base.skeleton), point_names(style.skeleton)
    pairs: dict[str, str | None] = {n: None for n in bnames}
    conf = {n: 0.0 for n in bnames}
    how = {n: "none" for n in bnames}
    notes: list[str] = []
    same = _same_names(base, style)
    bb = analyse(base, base_up)
    sb = analyse(style, style_up)
    if same is not None:
        bsk, ssk = base.skeleton, style.skeleton
        for j, s in same.items():
            pairs[bnames[j]], conf[bnames[j]], how[bnames[j]] = snames[s], SAME_NAMES, "same name"
        # End Sites: the k-th End Site of a joint is the k-th of its counterpart.
        for e, j in enumerate(bsk.end_parents):
            k = int(np.sum(bsk.end_parents[:e] == j))
            theirs = np.flatnonzero(ssk.end_parents == same[int(j)])
            if k < len(theirs):
                name = bnames[bsk.num_joints + e]
                pairs[name], conf[name], how[name] = (
                    snames[ssk.num_joints + int(theirs[k])],
                    SAME_NAMES,
                    "same name",
                )
    else:
        notes += [f"base: {n}" for n in bb.notes] + [f"style: {n}" for n in sb.notes]
        used: set[int] = set()
        for role, bp in bb.roles.items():
            sp = sb.roles.get(role)
            if sp is None:
                continue
            prefix = role.split(".")[0]
            if prefix in ("spine", "neck") and bb.count(prefix) != sb.count(prefix):
                continue  # different counts: these joints share the chain's rotation
            agree = [_role_agrees(bb, bp, role), _role_agrees(sb, sp, role)]
            if False in agree:
                c, h = SHAPE_NAMES_DISAGREE, "shape (names disagree)"
            elif agree == [True, True]:
                c, h = SHAPE_AND_NAME, "name and shape"
            elif True in agree:
                c, h = SHAPE_ONE_NAME, "shape and one name"
            else:
                c, h = SHAPE_ONLY, "shape"
            pairs[bnames[bp]], conf[bnames[bp]], how[bnames[bp]] = snames[sp], c, h
            used.add(sp)
        # Leftover points with the same normalised name in the same body part.
        free_style: dict[tuple[str, str], list[int]] = {}
        for p in range(sb.num_points):
            if sb.canonical[p] == p and p not in used and p != sb.hips:
                free_style.setdefault((sb.parsed[p].normal, sb.region[p]), []).append(p)
        for p in range(bb.num_points):
            name = bnames[p]
            if pairs[name] is not None or bb.canonical[p] != p or p == bb.hips:
                continue
            if bb.parents[p] < 0 or not _below(bb, p):
                continue
            options = free_style.get((bb.parsed[p].normal, bb.region[p]), [])
            if len(options) == 1:
                pairs[name], conf[name], how[name] = snames[options[0]], NAME_ONLY, "name"
                used.add(options[0])
                free_style.pop((bb.parsed[p].normal, bb.region[p]))
    # An End Site paired with its joint's counterpart's End Site is as sure as that pair.
    bj, sj = base.skeleton.num_joints, style.skeleton.num_joints
    s_index = {n: i for i, n in enumerate(snames)}
    taken = {v for v in pairs.values() if v is not None}
    for e, j in enumerate(base.skeleton.end_parents):
        name, jmate = bnames[bj + e], pairs[bnames[int(j)]]
        if pairs[name] is not None or jmate is None or bb.canonical[bj + e] != bj + e:
            continue
        theirs = [
            sj + int(k)
            for k in np.flatnonzero(style.skeleton.end_parents == s_index[jmate])
            if sb.canonical[sj + int(k)] == sj + int(k)
        ]
        if len(theirs) == 1 and snames[theirs[0]] not in taken:
            pairs[name], how[name] = snames[theirs[0]], "End Site of the joint's counterpart"
            taken.add(snames[theirs[0]])
    for e, j in enumerate(base.skeleton.end_parents):
        name, joint = bnames[bj + e], bnames[int(j)]
        mate, jmate = pairs[name], pairs[joint]
        if (
            mate is not None
            and jmate is not None
            and s_index[mate] >= sj
            and snames[int(style.skeleton.end_parents[s_index[mate] - sj])] == jmate
        ):
            conf[name] = max(conf[name], conf[joint])
    # Zero-length base points move with the point they sit on.
    for p in range(bb.num_points):
        c = int(bb.canonical[p])
        if c != p:
            pairs[bnames[p]] = None
            conf[bnames[p]] = 0.0
            how[bnames[p]] = f"zero-length: moves with {bnames[c]}"
    if pairs[bnames[bb.hips]] is None:
        notes.append(f"the base's translation joint {bnames[bb.hips]!r} has no counterpart")
    return JointMap(bnames, snames, pairs, conf, how, notes)


def _below(body: Body, p: int) -> bool:
    q = p
    while q >= 0:
        if q == body.hips:
            return True
        q = int(body.parents[q])
    return False


# ---------------------------------------------------------------------------- files


def map_text(jmap: JointMap, base: str | None = None, style: str | None = None) -> str:
    """The JSON text of ``jmap`` (module docstring), for a file."""
    return json.dumps(jmap.to_dict(base, style), indent=2, ensure_ascii=False) + "\n"


def load_map(path: str | Path, onto: JointMap) -> JointMap:
    """``onto`` with the pairs a map file gives replacing its own.

    Raises
    ------
    StylecompError
        Naming the file (and line for bad JSON): not a joint map, a point that neither
        skeleton has (with the closest names), a value that is not a name or null.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise StylecompError(f"{path}: not a UTF-8 text file") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise StylecompError(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from None
    if not isinstance(data, dict) or not isinstance(data.get("joints"), dict):
        raise StylecompError(
            f'{path}: not a joint map: expected an object with a "joints" object '
            "of base joint -> style joint or null"
        )
    if data.get("format", FORMAT) != FORMAT:
        raise StylecompError(f"{path}: not a joint map (format {data.get('format')!r}, expected {FORMAT!r})")
    return override(onto, data["joints"], str(path))


def override(onto: JointMap, joints: dict, where: str, how: str = "map file") -> JointMap:
    """``onto`` with ``joints`` (base point -> style point or None) replacing its pairs.

    What a map file does (:func:`load_map`) and what the editor's mapping table does; pairs
    given are marked ``how`` with confidence 1 (0 for None).

    Raises
    ------
    StylecompError
        Prefixed with ``where``: a point that neither skeleton has (with the closest names),
        a value that is not a name or null.
    """
    pairs, conf, hows = dict(onto.pairs), dict(onto.confidence), dict(onto.how)
    bset, sset = set(onto.base_names), set(onto.style_names)
    for b, s in joints.items():
        if b not in bset:
            raise StylecompError(f"{where}: no joint {b!r} in the base clip{_close(b, onto.base_names)}")
        if s is not None and not isinstance(s, str):
            raise StylecompError(f"{where}: joint {b!r}: expected a style joint name or null, got {s!r}")
        if s is not None and s not in sset:
            raise StylecompError(
                f"{where}: joint {b!r}: no joint {s!r} in the style clip{_close(s, onto.style_names)}"
            )
        if pairs.get(b) != s or hows.get(b, "").startswith("zero-length"):
            pairs[b], conf[b], hows[b] = s, FROM_FILE if s is not None else 0.0, how
    return JointMap(onto.base_names, onto.style_names, pairs, conf, hows, list(onto.notes))


def _close(name: str, names: list[str]) -> str:
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
    return f"; close matches: {', '.join(close)}" if close else ""
