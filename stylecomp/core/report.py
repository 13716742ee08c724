"""The quality report of a transfer: what a user checks before trusting a result.

Every measure compares the result with the base clip whose skeleton, timing and ground path
it keeps; the report is a plain dict of JSON types (``json.dumps`` takes it as it is).

Measures
--------
bone length error
    the largest relative change of a bone's length (joint to parent, world positions) against
    the base on the same frame, over the translation joint's subtree.
root path deviation
    the largest horizontal distance between the translation joint's ground path in the
    result and in the base (file units and percent of the body height); the mean change of
    its height is reported beside it (a sneak carries the hips lower on purpose).
foot skating
    mean horizontal speed of the base's contact points (ankles, toes) over the frames the base
    has them planted, in the result and in the base (file units per second); the ratio is None
    when the base has no planted frame, the whole entry None when it has no two legs.
jerk
    mean magnitude of the third time derivative of the joint positions (file units / s^3);
    with a style clip, the style clip's own beside it (``style``, ``style_ratio``): a sharp
    style (an angry walk's snapped arm swings) brings its jerk with it.
posture distance
    the posture of a clip is the mean over its frames of its root-removed, heading-aligned
    joint positions; the distance of two postures is the root-mean-square over joints of the
    difference (file units). A transfer should bring the base's posture closer to the style's;
    ``share_of_the_way`` says how far along the way from the base's to the style's it went
    (the projection onto it: 1 all the way, above 1 past it, below 0 the other way).
joint bends
    the largest bend of each joint (the angle between its bone and its longest child bone,
    :mod:`stylecomp.core.bends`) in the result against the largest that joint has in either
    input; the worst joint, by how many degrees, and on which frames.
warnings
    one line each, for what an animator would reject: a joint folding more than
    :data:`FOLD_WARNING_DEGREES` past anything either clip does (times the amount beyond 1:
    :func:`fold_tolerance`), jerk more than
    :data:`JERK_WARNING_RATIO` times the base's (saying so when the style clip's own jerk is
    as large: then it is the style's, not noise), a posture further from the style than the
    base's (with a positive amount) that has not gone past it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .bends import bend_excess
from .contacts import Contacts, horizontal_speed
from .kinematics import forward_kinematics
from .motion import Motion
from .postprocess import subtree
from .trajectory import (
    UP_AXES,
    body_height,
    find_translation_joint,
    ground_path,
    in_place_points,
    measure_root_motion,
    remove_root_motion,
)
from .vocabulary import Up

# Frames per block of the measures that would otherwise build several (F, J, 3) temporaries.
_BLOCK = 4096
# A joint bending this many degrees past the most either input bends it is a warning.
FOLD_WARNING_DEGREES = 10.0
# Jerk above this multiple of the base's is a warning.
JERK_WARNING_RATIO = 2.0


def bone_length_error(result: Motion, base: Motion, joint: int) -> float:
    """Largest relative change of a bone length in ``joint``'s subtree (0 = exact)."""
    p_r = forward_kinematics(result)[0]
    p_b = forward_kinematics(base)[0]
    return _bone_error(p_r, p_b, result.skeleton, joint)


def _bone_error(p_r: np.ndarray, p_b: np.ndarray, skeleton, joint: int) -> float:
    inside = subtree(skeleton, joint)
    inside[joint] = False  # its "bone" to a ground node is the global translation
    kids = np.flatnonzero(inside)
    if len(kids) == 0 or len(p_r) == 0:
        return 0.0
    par = skeleton.parents[kids]
    l_r, l_b = _bone_lengths(p_r, kids, par), _bone_lengths(p_b, kids, par)
    scale = max(float(l_b.max()), 1e-12)
    real = l_b > 1e-6 * scale  # zero-length bones have no relative error
    if not real.any():
        return 0.0
    return float(np.max(np.abs(l_r[real] - l_b[real]) / l_b[real]))


def _bone_lengths(p: np.ndarray, kids: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Lengths (F, K) of the bones from ``parents`` to ``kids`` in positions ``p`` (F, J, 3).

    A block of frames at a time: the (F, K, 3) differences of a long take would be a few
    full-size temporaries, each tens of megabytes to fault in.
    """
    out = np.empty((len(p), len(kids)))
    for start in range(0, len(p), _BLOCK):
        rows = slice(start, start + _BLOCK)
        d = p[rows, kids] - p[rows, parents]
        out[rows] = np.sqrt(np.einsum("fkc,fkc->fk", d, d))
    return out


def jerk(positions: np.ndarray, frame_time: float) -> float:
    """Mean magnitude of the third derivative of positions (F, P, 3), units / s^3."""
    if len(positions) < 4:
        return 0.0
    n = len(positions) - 3
    if n * positions.shape[1] == 0:
        return 0.0
    total = 0.0
    for start in range(0, n, _BLOCK):  # blocks of frames, overlapping by the three a difference needs
        d3 = np.diff(positions[start : min(start + _BLOCK, n) + 3], n=3, axis=0)
        total += float(np.sqrt(np.einsum("fpc,fpc->fp", d3, d3)).sum())
    return total / (n * positions.shape[1]) / frame_time**3


def foot_skating(positions: np.ndarray, mask: np.ndarray, frame_time: float, up: Up = "y") -> float:
    """Mean horizontal speed of contact points (F, n, 3) over their contact frames (F, n)."""
    if not mask.any():
        return 0.0
    return float(horizontal_speed(positions, frame_time, up)[mask].mean())


def posture(
    motion: Motion, up: Up = "y", *, fk: tuple[np.ndarray, np.ndarray] | None = None, joint: int | None = None
) -> np.ndarray:
    """Mean root-removed, heading-aligned joint positions over the clip, shape (J, 3).

    ``fk`` is ``forward_kinematics(motion)`` and ``joint`` the translation joint, if the
    caller has them already.
    """
    fk = forward_kinematics(motion) if fk is None else fk
    root = measure_root_motion(motion, joint, up, fk=fk)
    try:
        # Without building the root-removed motion (two copies of the clip) where it can.
        return in_place_points(motion.skeleton, root, fk[0]).mean(axis=0)
    except ValueError:
        local, root = remove_root_motion(motion, joint=root.joint, up=up, fk=fk)
        return in_place_points(local, root, fk[0]).mean(axis=0)


def posture_distance(p: np.ndarray, q: np.ndarray, joints: np.ndarray | None = None) -> float:
    """Root-mean-square distance between two postures (J, 3) over ``joints`` (all if None)."""
    d = p - q if joints is None else p[joints] - q[joints]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=-1))))


def _ratio(value: float, reference: float, floor: float) -> float:
    return float(value / max(reference, floor))


def quality_report(
    result: Motion,
    base: Motion,
    style: Motion | None = None,
    *,
    up: Up = "y",
    contacts: Contacts | None = None,
    translation_joint: int | None = None,
    components: Sequence[dict] | None = None,
    warp: dict | None = None,
    notes: Sequence[str] = (),
    timings_ms: dict | None = None,
    settings: dict | None = None,
    neutral: Motion | None = None,
) -> dict:
    """The quality report of ``result`` against its ``base`` (module docstring).

    Parameters
    ----------
    result, base : Motion
        The transfer and the clip whose skeleton and timing it keeps.
    style : Motion, optional
        The clip whose style was transferred, for the posture distances.
    up : {"x", "y", "z"}
    contacts : Contacts, optional
        The base's contacts (found when omitted).
    translation_joint : int, optional
    components : sequence of dict, optional
        ``{"index", "variance_share", "separation"}`` of the components used.
    warp : dict, optional
        ``{"dof": ...}`` and whatever else describes the time warp.
    notes : sequence of str
    timings_ms : dict, optional
        Milliseconds per stage.
    settings : dict, optional
        The transfer settings, JSON-able.
    neutral : Motion, optional
        The clip the style was measured from when it is applied to a third clip
        (``--neutral``): the posture distances are then those of the base's change of posture
        to the change from ``neutral`` to ``style`` (a run does not take a walk's posture, it
        takes the walk's change of it), and the joints' limits include it.

    Returns
    -------
    dict
    """
    joint = find_translation_joint(base) if translation_joint is None else translation_joint
    height = float(body_height(base, up=up))
    fk_r, fk_b = forward_kinematics(result), forward_kinematics(base)
    same = result.num_frames == base.num_frames
    report: dict = {
        "frames": {"base": base.num_frames, "result": result.num_frames, "kept": same},
        "frame_time": {
            "base": base.frame_time,
            "result": result.frame_time,
            "kept": result.frame_time == base.frame_time,
        },
        "body_height": height,
    }
    if same:
        if contacts is None:
            contacts = _contacts_if_legs(base, up)
        report.update(_shape_measures(result, base, fk_r, fk_b, joint, height, up, contacts))
    if style is not None:
        fk_s = forward_kinematics(style)
        report["posture"] = _posture_measures(
            result, base, style, joint, height, up, fk_r, fk_b, neutral, fk_s
        )
        if same and style.skeleton.num_joints == base.skeleton.num_joints:
            jerk_s = jerk(fk_s[0], style.frame_time)
            report["jerk"]["style"] = jerk_s
            report["jerk"]["style_ratio"] = _ratio(jerk_s, report["jerk"]["base"], 1e-9 * height)
    amount = float((settings or {}).get("amount", 1.0))
    report["joint_bends"] = bend_excess(
        result,
        [base] + [m for m in (style, neutral) if m is not None],
        translation_joint=joint,
        tolerance=fold_tolerance(amount),
        fk=fk_r,
    )
    report["components"] = [dict(c) for c in components or []]
    report["warp"] = dict(warp or {})
    report["notes"] = list(notes)
    report["timings_ms"] = {k: round(float(v), 3) for k, v in (timings_ms or {}).items()}
    if settings is not None:
        report["settings"] = settings
    report["warnings"] = report_warnings(report)
    return report


def fold_tolerance(amount: float) -> float:
    """Degrees past the inputs' bends that count as a fold at ``amount``: 10 up to an amount
    of 1, growing with it beyond (an exaggeration may exaggerate bends, in proportion)."""
    return FOLD_WARNING_DEGREES * max(1.0, abs(float(amount)))


def report_warnings(report: dict) -> list[str]:
    """The report's warnings, one line each (module docstring): what makes a result one an
    animator would not ship, said so that the command line and the editor can show it."""
    out = []
    bends = report.get("joint_bends") or {}
    amount = (report.get("settings") or {}).get("amount", 1.0)
    tolerance = fold_tolerance(amount)
    if bends.get("joint") is not None and bends["degrees"] > tolerance:
        runs = bends["frames"]
        where = ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in runs[:3]) + (
            ", ..." if len(runs) > 3 else ""
        )
        others = bends["joints_past"] - 1
        out.append(
            f"{bends['joint']} bends {bends['degrees']:.0f} degrees past the most either clip bends it "
            f"({bends['bend']:.0f} against {bends['inputs_largest']:.0f}; frames {where})"
            + (
                f"; {others} more joint{'s' if others > 1 else ''} past by over {tolerance:g} degrees"
                if others > 0
                else ""
            )
        )
    jerk_ = report.get("jerk") or {}
    # A base that does not move (a held pose) has no jerk to compare with: any motion the
    # style brings is "infinitely" more, and saying so would not help anyone.
    moving = jerk_.get("base", 1.0) > 1e-6 * report.get("body_height", 1.0)
    if jerk_.get("ratio") is not None and jerk_["ratio"] > JERK_WARNING_RATIO and moving:
        own = jerk_.get("style_ratio")
        if own is not None and own >= jerk_["ratio"]:
            out.append(
                f"jerk is {jerk_['ratio']:.1f} times the base's (over {JERK_WARNING_RATIO:g}), as the "
                f"style clip's own is ({own:.1f} times): its sharp movements come with the style; a "
                "lower amount or --cutoff softens them"
            )
        else:
            out.append(
                f"jerk is {jerk_['ratio']:.1f} times the base's (over {JERK_WARNING_RATIO:g}): the result "
                "shakes; try a lower --cutoff or fewer components"
            )
    posture_ = report.get("posture") or {}
    # Further from the style's posture than the base, and not because it went past it (the
    # neutral's change in the base's own measure may take a run beyond the walks' change).
    share = posture_.get("share_of_the_way") if posture_ else None
    if (
        posture_
        and amount > 0
        and posture_["result_to_style"] > posture_["base_to_style"] + 1e-6 * report["body_height"]
        and (share is None or share < 1.0)
    ):
        out.append(
            f"the posture moves away from the style: {posture_['result_to_style']:.3g} from it against "
            f"the base's {posture_['base_to_style']:.3g} (file units); try other components"
        )
    return out


def _contacts_if_legs(base: Motion, up: Up) -> Contacts | None:
    """The base's foot contacts, or None for a body without two legs (a single joint, two
    separate roots): the other measures still apply."""
    from .contacts import detect_contacts
    from .errors import StylecompError

    try:
        return detect_contacts(base, up)
    except StylecompError:
        return None


def _skating_measures(p_r, p_b, contacts: Contacts | None, ft: float, up: Up, height: float) -> dict | None:
    if contacts is None:
        return None
    skate_b = foot_skating(p_b[:, contacts.points], contacts.mask, ft, up)
    skate_r = foot_skating(p_r[:, contacts.points], contacts.mask, ft, up)
    return {
        "result": skate_r,
        "base": skate_b,
        # No planted frame in the base: nothing to compare (None, JSON null).
        "ratio": _ratio(skate_r, skate_b, 1e-3 * height) if contacts.mask.any() else None,
        "contact_fraction": float(contacts.mask.mean()) if contacts.mask.size else 0.0,
        "units": "file units per second",
    }


def _shape_measures(result, base, fk_r, fk_b, joint, height, up, contacts: Contacts | None) -> dict:
    ft = base.frame_time
    p_r, p_b = fk_r[0], fk_b[0]
    path_r = ground_path(result, joint, up, fk=fk_r)
    path_b = ground_path(base, joint, up, fk=fk_b)
    dev = float(np.max(np.linalg.norm(path_r - path_b, axis=-1))) if len(path_r) else 0.0
    u = UP_AXES[up]
    jerk_b, jerk_r = jerk(p_b, ft), jerk(p_r, ft)
    # Floors for the ratios: a base whose feet never slide (a synthetic clip) would divide by
    # zero; a millimetre per second per metre of body is far below what anyone can see.
    return {
        "bone_length": {"max_relative_error": _bone_error(p_r, p_b, base.skeleton, joint)},
        "root_path": {
            "max_deviation": dev,
            "max_deviation_percent_height": 100.0 * dev / max(height, 1e-12),
            "height_change_mean": float(np.mean(p_r[:, joint, u] - p_b[:, joint, u])),
        },
        "foot_skating": _skating_measures(p_r, p_b, contacts, ft, up, height),
        "jerk": {
            "result": jerk_r,
            "base": jerk_b,
            "ratio": _ratio(jerk_r, jerk_b, 1e-9 * height),
            "units": "file units per second cubed",
        },
    }


def _posture_measures(
    result, base, style, joint, height, up, fk_r=None, fk_b=None, neutral=None, fk_s=None
) -> dict:
    joints = np.flatnonzero(subtree(base.skeleton, joint))
    p_style, p_base = posture(style, up, fk=fk_s), posture(base, up, fk=fk_b)
    p_result = posture(result, up, fk=fk_r)
    if neutral is not None:
        # The style is the change from the neutral clip to the style clip: the base's posture
        # plus that change is where the result should go.
        p_style = p_base + (p_style - posture(neutral, up))
    d_base = posture_distance(p_base, p_style, joints)
    d_result = posture_distance(p_result, p_style, joints)
    # How far along the way from the base's posture to the style's the result went (1: all
    # of it, above 1: past it, below 0: the other way), by projection onto that way.
    way = (p_style - p_base)[joints].ravel()
    moved = (p_result - p_base)[joints].ravel()
    share = float(moved @ way / (way @ way)) if way @ way > (1e-9 * height) ** 2 else None
    return {
        "base_to_style": d_base,
        "result_to_style": d_result,
        "ratio": _ratio(d_result, d_base, 1e-9 * height),
        "share_of_the_way": share,
        "units": "file units (RMS over joints)",
        "style": "the base's posture plus the neutral-to-style change"
        if neutral is not None
        else "the style clip's",
    }
