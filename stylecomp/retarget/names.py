"""Joint names, normalised: what a name says about the body part, whatever rig it comes from.

Rigs name the same joint in many ways: ``mixamorig:LeftUpLeg``, ``LeftHip`` (CMU),
``UpperLeg_L`` (Bandai-Namco), ``Bip01 L Thigh`` (3ds Max), ``thigh.L`` (Blender),
``lhand``. :func:`parse` strips namespaces and tool prefixes, splits the name into words
(separators and camel case), takes out the side marker and returns the rest as a *key*
(``"upleg"``) and, where the key is a known synonym, the body part it names (its *role*).

The role is a hint. A name alone cannot always tell: ``LeftShoulder`` is the collar bone in
Mixamo and Bandai-Namco rigs and the upper arm in CMU's (whose collar is ``LeftCollar``);
``LeftHip`` is the thigh in CMU's rig. :mod:`stylecomp.retarget.mapping` settles such names
by the hierarchy's shape.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

# Namespaces (``mixamorig:``, ``Character1|``) end at the last colon or bar.
_NAMESPACE = re.compile(r"^.*[:|]")
# Tool prefixes followed by a separator; repeated (``Bip01_`` then nothing, ``DEF-`` ...).
_PREFIX = re.compile(
    r"^(?:mixamorig\d*|bip0*1|bip|def|org|mch|cc_base|rig|joint|jnt|j|bn|bone|skel(?:eton)?|armature|"
    r"character\d*|char\d*|model)[_\-. ]+",
    re.I,
)
_SEPARATORS = re.compile(r"[\s_\-.:|]+")
# Camel-case words, acronyms and digit runs: "LeftUpLeg" -> Left Up Leg, "LHipJoint" -> L Hip Joint.
_WORDS = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")

_LEFT = {"left", "l", "lt", "lft"}
_RIGHT = {"right", "r", "rt", "rgt"}

# key (words joined, lower case, digits kept) -> role. Keys not listed have no role.
_ROLES = {
    "hips": "hips",
    "pelvis": "hips",
    "head": "head",
    "headtopend": "head_end",
    "headtop": "head_end",
    "headend": "head_end",
    "headnub": "head_end",
    "headtip": "head_end",
    "collar": "clavicle",
    "clavicle": "clavicle",
    "collarbone": "clavicle",
    # "shoulder" is the collar bone or the upper arm, depending on the rig: settled by shape.
    "shoulder": "shoulder",
    "arm": "upperarm",
    "upperarm": "upperarm",
    "uparm": "upperarm",
    "humerus": "upperarm",
    "forearm": "forearm",
    "lowerarm": "forearm",
    "elbow": "forearm",
    "loarm": "forearm",
    "hand": "hand",
    "wrist": "hand",
    "upleg": "upleg",
    "upperleg": "upleg",
    "thigh": "upleg",
    "femur": "upleg",
    "uleg": "upleg",
    "leg": "leg",
    "lowerleg": "leg",
    "shin": "leg",
    "knee": "leg",
    "calf": "leg",
    "loleg": "leg",
    "foot": "foot",
    "ankle": "foot",
    "toe": "toe",
    "toes": "toe",
    "toebase": "toe",
    "ball": "toe",
    "toeend": "toe_end",
    "toesend": "toe_end",
    "toetip": "toe_end",
    "toebaseend": "toe_end",
    "toenub": "toe_end",
}
_SPINE = re.compile(r"^(spine|back|lowerback|upperback|torso|abdomen|waist|chest|upperchest|thorax)\d*$")
_NECK = re.compile(r"^(neck|lowerneck|upperneck)\d*$")

# Roles that belong to one side of the body.
SIDED_ROLES = {
    "clavicle",
    "shoulder",
    "upperarm",
    "forearm",
    "hand",
    "upleg",
    "leg",
    "foot",
    "toe",
    "toe_end",
}


@dataclass(frozen=True)
class ParsedName:
    """What a joint name says.

    Attributes
    ----------
    side : {"L", "R", ""}
        The side marker, if any.
    key : str
        The name without namespace, prefix and side marker: its words in lower case, joined
        (``"mixamorig:LeftUpLeg"`` -> ``"upleg"``, ``"Spine1"`` -> ``"spine1"``).
    role : str or None
        The body part the key names (``"upleg"``, ``"spine"``, ``"shoulder"`` ...), if known.
    """

    side: str
    key: str
    role: str | None

    @property
    def normal(self) -> str:
        """Side and key in one string (``"L:upleg"``): equal for names that mean the same."""
        return f"{self.side}:{self.key}" if self.side else self.key


def words(name: str) -> list[str]:
    """The words of a joint name, without namespace and tool prefix, in their own case."""
    stem = _NAMESPACE.sub("", name.strip())
    while True:
        shorter = _PREFIX.sub("", stem, count=1)
        if shorter == stem or not shorter:
            break
        stem = shorter
    out: list[str] = []
    for part in _SEPARATORS.split(stem):
        out += _WORDS.findall(part)
    return out


def parse(name: str) -> ParsedName:
    """Side, key and role of a joint name (see :class:`ParsedName`)."""
    ws = words(name)
    side = ""
    rest = []
    for w in ws:
        low = w.lower()
        if not side and low in _LEFT:
            side = "L"
        elif not side and low in _RIGHT:
            side = "R"
        else:
            rest.append(low)
    key = "".join(rest)
    if not side and len(rest) == 1:
        # A side glued to a lower-case word: "leftupleg", "lhand", "rfoot".
        for marker, letter in (("left", "L"), ("right", "R")):
            if key.startswith(marker) and len(key) > len(marker):
                side, key = letter, key[len(marker) :]
                break
        else:
            if len(key) > 2 and key[0] in "lr" and _role(key[1:]):
                side, key = key[0].upper(), key[1:]
    role = _role(key)
    if role == "hips" and side:
        role = "upleg"  # "LeftHip": the thigh, on a side (CMU)
    if key == "hipjoint":
        role = None  # CMU's LHipJoint: a zero-length pelvis bone
    return ParsedName(side, key, role)


def _role(key: str) -> str | None:
    if key in _ROLES:
        return _ROLES[key]
    if key == "hip":
        return "hips"
    if _SPINE.match(key):
        return "spine"
    if _NECK.match(key):
        return "neck"
    return None
