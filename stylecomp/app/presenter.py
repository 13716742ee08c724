"""What each viewport shows, decided without Qt: the editor's presenter.

:class:`ViewPresenter` reads an :class:`~stylecomp.session.EditSession` and answers, for every
tile of the grid (a :class:`ViewKey`), which points to draw, on which skeleton, with what
ghost, tints and decorations, under which title and caption, and when the tile must be
framed again. The window (:mod:`stylecomp.app.main_window`) only moves those answers into
widgets, so all of it is tested without a display (``tests/app/test_app_presenter.py``).

Components an animator can read
-------------------------------
A component tile plays the component *over the mean pose*: ``E{x} + N PA u_i e_i``, with the
mean pose itself as a still ghost and ``N`` the tile's exaggeration (x1, x2, ...). Each
joint is tinted and sized by how far the component moves it (root-mean-square distance from
the mean pose over the joined clip), and the caption names the body parts it moves most and
whether it is a *posture* (it tells the clips apart: the style) or a *swing* (it moves the
same way in both clips). Every tile draws left and right sides in different tints and a nose
in front of the head; result tiles with the feet kept show a pin under each planted foot.

Clips on other skeletons and other up axes
------------------------------------------
A clip B on another skeleton than A's is decomposed as a copy put onto A's skeleton
(:meth:`EditSession.compute_decomposition`); B's own tile shows B as it is, on its own
skeleton, and the results and components are on A's. Every tile is drawn upright: its
points are turned from the clip's up axis (:meth:`EditSession.clip_up`: B's own for B's tile,
A's for every other) to the viewports' Y up, the cyclic turn of the axes the retargeting uses
(:func:`stylecomp.retarget.solve.up_turn`), so a Z-up or X-up clip stands, is framed and
orbits like a Y-up one, and the camera, floor and decorations need no axis of their own.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from stylecomp.core.kinematics import point_parents, world_positions
from stylecomp.core.trajectory import UP_AXES
from stylecomp.render.decor import Decor
from stylecomp.render.geometry import display_parents
from stylecomp.render.palette import PALETTE, RGB
from stylecomp.session import APPLY, TRANSFERS, EditSession

from .anatomy import Anatomy

Kind = Literal["clip", "result", "sum", "component", "merge"]
Timing = Literal["a", "b", "ab", "c"]

TRANSFER_TITLES = {
    "a_gets_b": ("A with B's style", "Clip A's motion and timing with the ticked components of clip B"),
    "b_gets_a": ("B with A's style", "Clip B's motion and timing with the ticked components of clip A"),
}
# "B with A's style" when B is on another skeleton: B's copy on A's skeleton is its base (as
# ``stylecomp transfer --both`` writes it), and the title says so.
RETARGETED_B_TITLE = (
    "B on A's rig, A's style",
    "Clip B put onto clip A's skeleton (B's motion and timing, A's bones), with the ticked "
    "components of clip A. The result is on A's skeleton, like every result here",
)
APPLY_TITLE = (
    "C with A\u2192B's style",
    "Clip C's motion and timing with the change from clip A to clip B in the ticked components,"
    " at the same point of C's own steps",
)
EXAGGERATIONS = (1.0, 2.0, 3.0, 5.0)
MEAN_POSE_GHOST: RGB = (0.86, 0.89, 0.95)
# Separation (0 to 1) from which a component is called a posture: it tells the clips apart.
POSTURE_SEPARATION = 0.5
# Merges' points made in a worker kept at once (each a whole joined clip; the tile has its copy).
_MERGED_KEPT = 4


@dataclass(frozen=True)
class ViewKey:
    """Identifies a tile: ``ViewKey("component", 2)``, ``ViewKey("merge", (0, 1))``, ..."""

    kind: Kind
    ident: object = None


@dataclass(frozen=True)
class TileText:
    """A tile's words: title (and a short one for narrow tiles), colour, caption, tips."""

    title: str
    short_title: str
    colour: RGB
    tip: str
    stats: str = ""
    stats_tip: str = ""
    suggested: bool = False
    timing: Timing = "ab"


# ---------------------------------------------------------------------------- colours
def component_colour(index: int) -> RGB:
    """Component ``index``'s colour (:meth:`Palette.component`): the palette's ten are distinct
    from each other and from clip A, clip B, the result, the merge and the sum
    (tests/app/test_app_presenter.py measures it), so ten components never share one."""
    return PALETTE.component(index)


def side_tints(colour: RGB, sides: list[str]) -> np.ndarray:
    """Left lighter, right darker, the middle as it is: (P, 3)."""
    c = np.asarray(colour, dtype=np.float32)
    left = c + (1.0 - c) * 0.3
    right = c * 0.72
    return np.array([left if s == "left" else right if s == "right" else c for s in sides], dtype=np.float32)


def movement_tints(colour: RGB, sides: list[str], movement: np.ndarray) -> np.ndarray:
    """Side tints, dimmed where the component barely moves a joint and glowing where it does."""
    base = side_tints(colour, sides)
    m = np.clip(np.asarray(movement, dtype=np.float32), 0.0, 1.0)[:, None]
    dim = base * (0.55 + 0.45 * m)
    return dim + (1.0 - dim) * (0.6 * m**2)


# ---------------------------------------------------------------------------- words
def result_title(name: str, amount: float, retargeted: bool = False) -> tuple[str, str]:
    """A result tile's title and tooltip; ``retargeted``: clip B was put onto A's skeleton."""
    if name == "b_gets_a" and retargeted:
        return RETARGETED_B_TITLE
    if name in TRANSFER_TITLES:
        return TRANSFER_TITLES[name]
    if name == APPLY:
        return APPLY_TITLE
    _, clip, index = name.split("_")
    component = int(index) + 1
    return (
        f"{clip.upper()}, component {component} \u00d7{amount:g}",
        f"Clip {clip.upper()} with its own component {component} scaled by {amount:g}",
    )


def export_label(session: EditSession, name: str) -> str:
    """A result as a person would name its file: "walk with sneak's style", "walk, component 2 x3",
    "run with walk-to-oldwalk style" (clip C given the change from A to B)."""
    st = session.state
    stems = {c: Path(p).stem for c, p in (("a", st.path_a), ("b", st.path_b), ("c", st.path_c)) if p}
    if name == APPLY:
        return f"{stems.get('c', 'C')} with {stems.get('a', 'A')}-to-{stems.get('b', 'B')} style"
    # B put onto A's skeleton: what is exported from B's side is on A's rig, and says so.
    on_a = f" on {stems.get('a', 'A')}'s rig" if session.retargeted is not None else ""
    if name in TRANSFERS:
        base, style = ("a", "b") if name == "a_gets_b" else ("b", "a")
        where = on_a if base == "b" else ""
        return f"{stems.get(base, base.upper())}{where} with {stems.get(style, style.upper())}'s style"
    _, clip, index = name.split("_")
    where = on_a if clip == "b" else ""
    return (
        f"{stems.get(clip, clip.upper())}{where}, component {int(index) + 1} x{session.result_amount(name):g}"
    )


def report_html(report: dict | None) -> str:
    """The quality report in an animator's words, one short line each (rich text).

    Warnings (a ``"warnings"`` list, when the engine gives one) come first, highlighted; a
    worst-joint entry (``"worst_joint"``/``"worst_joint_bend"``, or a ``"bends"``-like dict
    with ``"joint"`` and ``"degrees"``) says which joint bends furthest past the inputs.
    """
    if not report:
        return ""
    lines = [f"<span style='color:#ffb454'>\u26a0 {w}</span>" for w in report.get("warnings") or []]
    posture = report.get("posture")
    if posture and posture.get("ratio") is not None:
        ratio = float(posture["ratio"])
        closer = 100.0 * (1.0 - ratio)
        style = "the style clip's"
        if closer >= 0.5:
            lines.append(f"Posture {closer:.0f} % closer to {style}")
        elif closer <= -0.5:
            lines.append(f"Posture {-closer:.0f} % further from {style} (amount below 0?)")
        else:
            lines.append(f"Posture as far from {style} as the base's")
    skate = report.get("foot_skating")
    if skate and skate.get("base") is not None:
        base, result = float(skate["base"]), float(skate["result"])
        if result <= base * 1.1 + 1e-9:
            lines.append("Planted feet slide no more than in the base")
        else:
            lines.append(f"Planted feet slide {result / max(base, 1e-9):.1f}\u00d7 as much as in the base")
    bones = report.get("bone_length")
    if bones and bones.get("max_relative_error") is not None:
        err = 100 * float(bones["max_relative_error"])
        lines.append(
            "Bone lengths kept exactly" if err < 0.01 else f"Bone lengths change by up to {err:.2g} %"
        )
    jerk = report.get("jerk")
    if jerk and jerk.get("ratio") is not None:
        r = float(jerk["ratio"])
        smooth = "as smooth as" if r < 1.15 else f"{r:.1f}\u00d7 as jittery as"
        lines.append(f"Motion {smooth} the base")
    worst = _worst_joint(report)
    if worst:
        lines.append(worst)
    lines += [f"<i>{n}</i>" for n in report.get("notes", [])]
    return "<br>".join(lines)


def _worst_joint(report: dict) -> str:
    joint = report.get("worst_joint")
    bend, inputs = report.get("worst_joint_bend"), report.get("worst_joint_inputs")
    if joint is None:
        for key in ("bends", "joint_bends", "worst_bend", "joint_bend"):
            entry = report.get(key)
            if isinstance(entry, dict) and entry.get("joint"):
                joint, bend, inputs = entry["joint"], entry.get("bend"), entry.get("inputs_largest")
                if bend is None and entry.get("degrees") is not None:
                    return f"Worst joint: {joint}, {float(entry['degrees']):+.0f}\u00b0 past the clips' largest bend"
                break
    if not joint:
        return ""
    if bend is None:
        return f"Worst joint: {joint}"
    text = f"Worst joint: {joint} bends {float(bend):.0f}\u00b0"
    if inputs is not None:
        text += f" (the clips at most {float(inputs):.0f}\u00b0)"
    return text


# ---------------------------------------------------------------------------- presenter
class ViewPresenter:
    """Decides what every tile shows; the window applies it. No Qt.

    Parameters
    ----------
    session : EditSession
    """

    def __init__(self, session: EditSession) -> None:
        self.session = session
        self.exaggeration: dict[ViewKey, float] = {}
        self._points: dict[str, tuple] = {}
        self._anatomy: dict[int, Anatomy] = {}
        # Every component's and merge's movement, and merges' points over the joined clip made
        # in a worker (content_job); each entry holds the decomposition it is of.
        self._movement: dict[tuple, tuple] = {}
        self._merged: dict[tuple, tuple] = {}
        self._mean: tuple | None = None

    # ------------------------------------------------------------------ which tiles
    def keys(self) -> list[ViewKey]:
        """The tiles, in order: clips, results, the sum, every component, every merge."""
        s = self.session
        keys = [ViewKey("clip", c) for c in ("a", "b") if s.motion(c) is not None]
        d = s.decomposition
        if d is None:
            return keys
        keys += [ViewKey("result", n) for n in s.result_names()]
        keys.append(ViewKey("sum"))
        keys += [ViewKey("component", i) for i in range(d.n_components_)]
        if not s.fit_pending:
            keys += [ViewKey("merge", m) for m in s.state.merges]
        return keys

    # ------------------------------------------------------------------ tokens
    def content_token(self, key: ViewKey) -> object:
        """What a tile shows; a tile is reloaded only when this changes."""
        s = self.session
        if key.kind == "clip":  # the clip as shown: the same object across refits
            r = s.retargeted if key.ident == "b" else None
            mapped = None if r is None else (len(r.mapping.mapped), len(r.mapping.base_names))  # its caption
            return (id(s.clip_motion(key.ident)), self.up(key), mapped)
        return (id(s.decomposition), self.exaggeration.get(key, 1.0))

    def frame_token(self, key: ViewKey) -> object:
        """What the tile's framing depends on: when it changes, the camera frames the tile again.

        The clips it is made of (new clips of another size: a speck or giant feet otherwise)
        and the exaggeration; not a refit of the same clips or a new amount, which keep the
        camera where the user put it.
        """
        s = self.session
        try:
            clips = (id(s.base_motion("a")), id(s.base_motion("b")))
        except Exception:  # noqa: BLE001 - no clips: nothing to frame
            clips = None
        up = self.up(key)  # another up axis turns the figure: frame it again
        if key.kind == "clip":
            return (id(s.clip_motion(key.ident)), up)
        if key.kind == "result":
            timing = s.result_timing(key.ident)
            return (clips, timing, id(s.base_motion("c")) if timing == "c" else None, up)
        return (clips, self.exaggeration.get(key, 1.0), up)

    # ------------------------------------------------------------------ words
    def text(self, key: ViewKey) -> TileText:
        s, d = self.session, self.session.decomposition
        if key.kind == "clip":
            motion = s.clip_motion(key.ident)
            path = Path(s.state.path_a if key.ident == "a" else s.state.path_b)
            colour = PALETTE.a if key.ident == "a" else PALETTE.b
            tip = f"Clip {key.ident.upper()}: {path}. Drop a BVH file here to replace it."
            stats = f"{motion.num_frames} frames \u00b7 {motion.fps:.4g} fps \u00b7 {motion.duration:.1f} s \u00b7 {path.name}"
            up = s.clip_up(key.ident)
            if up != "y":
                stats += f" \u00b7 {up.upper()} up"
            r = s.retargeted
            if key.ident == "b" and r is not None:
                stats += f" \u00b7 on its own rig, {len(r.mapping.mapped)} of {len(r.mapping.base_names)} of A's points mapped"
                tip += (
                    " It is on another skeleton than A's (or another up axis): it is shown as it is, and put onto A's"
                    " skeleton for the decomposition (Clips > Joint mapping shows which joint is which)."
                )
            return TileText(
                f"{key.ident.upper()} \u00b7 {path.stem}",
                key.ident.upper(),
                colour,
                tip,
                stats,
                timing=key.ident,
            )
        if key.kind == "result":
            amount = s.result_amount(key.ident)
            title, tip = result_title(key.ident, amount, s.retargeted is not None)
            timing = s.result_timing(key.ident)
            ticks = key.ident in TRANSFERS or key.ident == APPLY
            label = "amount" if ticks else "factor"
            unchanged = ticks and not s.ticked
            stats = (
                "unchanged: tick a style component"
                if unchanged
                else f"{label} {amount:.2f} \u00b7 clip {timing.upper()}'s timing and path"
            )
            short = {"a_gets_b": "A+B", "b_gets_a": "B+A", APPLY: "C+AB"}.get(key.ident, title.split(",")[0])
            if key.ident == APPLY:
                tip = f"{tip}: {Path(s.state.path_c).name}. Drop a BVH file here to replace clip C"
            return TileText(
                title,
                short,
                PALETTE.result,
                tip + ". Export it with File > Export.",
                stats,
                "The ghost is the base clip; yellow pins mark feet held in place",
                timing=timing,
            )
        if key.kind == "sum":
            return TileText(
                "\u03a3 all components",
                "\u03a3",
                PALETTE.sum,
                "The sum of every component: the decomposition's approximation of the joined clip",
                f"explains {100 * d.explained_variance_:.1f} % of the motion \u00b7 A then B",
            )
        if key.kind == "component":
            i = key.ident
            n = self.exaggeration.get(key, 1.0)
            caption = self.caption([i])
            return TileText(
                f"Component {i + 1}",
                f"{i + 1}",
                component_colour(i),
                f"Component {i + 1} over the mean pose (the ghost), clip A then clip B. Joints glow where it"
                f" bends the body most. {caption[0].upper() + caption[1:]}.",
                f"{caption} \u00b7 {100 * d.variance_share_[i]:.0f} %"
                + (f" \u00b7 \u00d7{n:g}" if n != 1 else ""),
                f"Moves mostly these body parts; {'posture: it tells the clips apart' if self.is_posture([i]) else 'swing: it moves alike in both clips'}."
                f" {100 * d.variance_share_[i]:.1f} % of the motion, separation {d.separation_[i]:.2f} (0 to 1).",
                suggested=i in d.suggested_,
            )
        names = "+".join(str(i + 1) for i in key.ident)
        share = sum(d.variance_share_[i] for i in key.ident)
        caption = self.caption(list(key.ident)) if self.content_ready(key) else "merging\u2026"
        return TileText(
            f"Merge {names}",
            names,
            PALETTE.merged,
            f"Components {names} together, over the mean pose",
            f"{caption} \u00b7 {100 * share:.0f} %",
        )

    # ------------------------------------------------------------------ made in a worker
    def content_ready(self, key: ViewKey) -> bool:
        """False for a merge tile whose points (at its exaggeration) or movement are not made
        yet: on a long take they take seconds (the joined clip decoded, its joints' bends), so
        the window makes them in a worker (:meth:`content_job`) and the tile waits, its
        caption saying so. Every other tile is always ready."""
        if key.kind != "merge":
            return True
        d, members = self.session.decomposition, tuple(key.ident)
        return self._merged_points(d, members, self.exaggeration.get(key, 1.0)) is not None and (
            self._movement_of(d, members) is not None
        )

    def content_job(self, key: ViewKey):
        """A merge tile's points and movement as a pure function, ``job() -> made``, of what
        the session holds now (the decomposition, its mean pose, the bones as drawn, the
        tile's exaggeration, all gathered here on the GUI thread); :meth:`install_content`
        takes ``made`` back. The job reads nothing of the session or the presenter."""
        d, members = self.session.decomposition, tuple(key.ident)
        factor = float(self.exaggeration.get(key, 1.0))
        mean = self.mean_pose()[0]
        parents = display_parents(self.clip_points("a"), self.parents(ViewKey("component", 0)))
        known = self._movement_of(d, members)

        def job():
            plain = d.component_points(list(members), clip="ab") if factor == 1.0 or known is None else None
            points = plain if factor == 1.0 else _exaggerated(d, list(members), factor)
            movement = known if known is not None else _bend_change(plain, mean, parents)
            return d, members, factor, points, movement

        return job

    def install_content(self, made) -> bool:
        """Keep what :meth:`content_job` made; False when the decomposition it was made for
        is no longer the session's (a refit landed meanwhile): then it is dropped."""
        d, members, factor, points, movement = made
        if d is not self.session.decomposition:
            return False
        # Only the current fit's, and a few: each is a whole joined clip (the tile has its copy).
        kept = [(k, v) for k, v in self._merged.items() if v[0] is d][-(_MERGED_KEPT - 1) :]
        self._merged = dict(kept)
        self._merged[(id(d), members, factor)] = (d, points)
        self._keep_movement(d, members, movement)
        return True

    def _merged_points(self, d, members: tuple, factor: float) -> np.ndarray | None:
        hit = self._merged.get((id(d), members, float(factor)))
        return hit[1] if hit is not None and hit[0] is d else None

    def _movement_of(self, d, members: tuple) -> np.ndarray | None:
        hit = self._movement.get((id(d), members))
        return hit[1] if hit is not None and hit[0] is d else None

    def _keep_movement(self, d, members: tuple, movement: np.ndarray) -> None:
        if len(self._movement) > 64:
            self._movement.clear()
        # The decomposition is kept with it: an id is unique only while its object lives.
        self._movement[(id(d), members)] = (d, movement)

    def is_posture(self, components: list[int]) -> bool:
        d = self.session.decomposition
        return max(float(d.separation_[i]) for i in components) >= POSTURE_SEPARATION

    def caption(self, components: list[int]) -> str:
        """ "mostly spine and head; posture": what a component (or a merge) moves, in words."""
        movement = self.movement(components, normalised=False)
        parts = self.anatomy().describe(movement)
        return f"mostly {parts}; {'posture' if self.is_posture(components) else 'swing'}"

    # ------------------------------------------------------------------ content
    def anatomy(self, clip: str = "a", own: bool = False) -> Anatomy:
        """The anatomy of the skeleton clip ``clip`` is decomposed on (A's, for a B put onto
        A's skeleton), or with ``own`` the clip's own skeleton (what its tile draws)."""
        s = self.session
        skeleton = (s.clip_motion(clip) if own else s.base_motion(clip)).skeleton
        cached = self._anatomy.get(id(skeleton))
        if cached is None:
            cached = self._anatomy[id(skeleton)] = Anatomy.of(skeleton)
        return cached

    def parents(self, key: ViewKey) -> np.ndarray:
        """Parents of the points a tile draws: its clip's skeleton (A's for the joined views
        and for every result; a clip's tile draws the clip's own)."""
        s = self.session
        motion = s.clip_motion(key.ident) if key.kind == "clip" else s.base_motion(self.skeleton_clip(key))
        return point_parents(motion.skeleton)

    def skeleton_clip(self, key: ViewKey) -> str:
        s = self.session
        if key.kind == "clip":
            return key.ident
        if key.kind == "result":
            return s.result_timing(key.ident)
        return "a"

    def clip_points(self, clip: str, own: bool = False) -> np.ndarray:
        """World points of a clip as decomposed (on A's skeleton), or with ``own`` as its tile
        shows it (on its own skeleton), in the clip's axes; cached per decomposition."""
        s = self.session
        motion = s.clip_motion(clip) if own else s.base_motion(clip)
        tag = (clip, own)
        cached = self._points.get(tag)
        if cached is None or cached[0] is not motion:  # identity: a refit keeps the clip's motion
            self._points[tag] = cached = (motion, world_positions(motion, end_sites=True))
        return cached[1]

    # ------------------------------------------------------------------ upright
    def up(self, key: ViewKey) -> str:
        """The up axis of what a tile draws: clip B's own for B's tile, A's for the others
        (the results, components and a B put onto A's skeleton are in A's axes)."""
        return self.session.clip_up("b" if key == ViewKey("clip", "b") else "a")

    def upright(self, key: ViewKey, points: np.ndarray | None) -> np.ndarray | None:
        """``points`` (..., 3) turned from the tile's up axis to the viewports' Y up.

        The turn is :func:`~stylecomp.retarget.solve.up_turn` (up to up, the axis after up to
        the axis after up): a cyclic permutation of the coordinates, so a roll of the last
        axis, exact and a proper rotation (no mirrored figure)."""
        if points is None:
            return None
        shift = UP_AXES["y"] - UP_AXES[self.up(key)]
        return points if shift == 0 else np.roll(points, shift, axis=-1)

    def result_points(self, name: str, amount: float | None = None, frames=None) -> np.ndarray:
        """:meth:`EditSession.result_points`, upright."""
        return self.upright(ViewKey("result", name), self.session.result_points(name, amount, frames=frames))

    def mean_pose(self) -> np.ndarray:
        """The decomposition's mean pose E{x} as points, (1, P, 3)."""
        d = self.session.decomposition
        if self._mean is None or self._mean[0] is not d:
            self._mean = (d, d.features_.points(d.mean_[None]))
        return self._mean[1]

    def component_points(self, components: list[int], factor: float = 1.0) -> np.ndarray:
        """``E{x} + factor * sum_i PA u_i e_i`` as points over the joined clip."""
        d = self.session.decomposition
        made = self._merged_points(d, tuple(components), factor)
        if made is not None:  # a merge's, made in a worker
            return made
        if factor == 1.0:
            return self.session.component_points(components)
        return _exaggerated(d, components, factor)

    def movement(self, components: list[int], normalised: bool = True) -> np.ndarray:
        """How much the components turn each joint away from the mean pose, (P,).

        For every joint, the root-mean-square over frames of the change of the angle between
        its bone and its child's (a bend), the child bones' mean; so a hunch lights the spine
        and the neck, where it bends, not the hands and the head it carries along. Points
        that end the chains (hands, End Sites) take a share of their parent's. ``normalised``:
        divided by the largest, so 1 is the joint it turns most.
        """
        d = self.session.decomposition
        rms = self._movement_of(d, tuple(components))
        if rms is None:
            # The bones as drawn: a static ground root's link to the hips is no bone to bend.
            mean = self.mean_pose()
            parents = display_parents(self.clip_points("a"), self.parents(ViewKey("component", 0)))
            rms = _bend_change(self.session.component_points(components), mean[0], parents)
            self._keep_movement(d, tuple(components), rms)
        if not normalised:
            return rms
        top = float(rms.max()) if rms.size else 0.0
        return rms / top if top > 0 else np.zeros_like(rms)

    def points(self, key: ViewKey) -> np.ndarray:
        """What a tile draws, upright (:meth:`upright`), shape (F, P, 3)."""
        return self.upright(key, self._points_of(key))

    def _points_of(self, key: ViewKey) -> np.ndarray:
        s = self.session
        if key.kind == "clip":
            return self.clip_points(key.ident, own=True)
        if key.kind == "result":
            return s.result_points(key.ident)
        if key.kind == "sum":
            return s.component_points(range(s.num_components))
        members = [key.ident] if key.kind == "component" else list(key.ident)
        return self.component_points(members, self.exaggeration.get(key, 1.0))

    def ghost(self, key: ViewKey) -> np.ndarray | None:
        """The translucent reference, upright: the base clip under a result (B's copy on A's
        skeleton under a "B on A's rig"), the mean pose under a component."""
        s = self.session
        if key.kind == "result":
            live = s.live(key.ident, build=False) is not None
            return self.upright(key, self.clip_points(s.result_timing(key.ident))) if live else None
        if key.kind in ("component", "merge"):
            return self.upright(key, self.mean_pose())
        return None

    @staticmethod
    def ghost_colour(key: ViewKey) -> RGB:
        """The mean pose behind a component is lighter than a result's base: it must read
        through the component's own bones at tile size."""
        return MEAN_POSE_GHOST if key.kind in ("component", "merge") else PALETTE.ghost

    def decor(self, key: ViewKey, colour: RGB) -> Decor:
        """Tints (sides; movement for components), the facing cue and, on results, foot pins."""
        anatomy = self.anatomy(self.skeleton_clip(key), own=key.kind == "clip")
        if key.kind in ("component", "merge"):
            members = [key.ident] if key.kind == "component" else list(key.ident)
            movement = self.movement(members)
            tints = movement_tints(colour, anatomy.sides, movement)
            scales = 1.0 + 0.9 * movement**1.5
        else:
            tints, scales = side_tints(colour, anatomy.sides), None
        contact_points = contacts = None
        if key.kind == "result" and self.session.state.keep_feet:
            live = self.session.live(key.ident, build=False)
            found = getattr(live, "contacts", None)
            if found is not None and found.mask.size:
                contact_points, contacts = np.asarray(found.points), np.asarray(found.mask)
        return Decor(
            len(anatomy.names),
            tints,
            scales,
            anatomy.head,
            anatomy.left,
            anatomy.right,
            contact_points,
            contacts,
            up="y",
        )


def _exaggerated(d, components, factor: float) -> np.ndarray:
    """``E{x} + factor * sum_i PA u_i e_i`` as points over the joined clip (the features'
    decoding is not linear in general: the points are decoded from the scaled matrix)."""
    idx = d.components_index(components)
    X = d.mean_ + factor * (d.sources("ab")[:, idx] @ d.mixing_[:, idx].T)
    return d.features_.points(X)


def _bend_change(poses: np.ndarray, mean: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """RMS over frames of each joint's change of bend against ``mean`` (radians), (P,).

    A joint's bend is the angle between the bone into it (parent to joint) and each bone out
    of it (joint to child); its change is averaged over its children. A point with no child
    gets half its parent's (a hand moves with its wrist).
    """
    parents = np.asarray(parents, dtype=np.intp)
    children = np.flatnonzero(parents >= 0)
    joint = parents[children]
    grand = parents[joint]
    ok = grand >= 0
    children, joint, grand = children[ok], joint[ok], grand[ok]

    def angles(p):
        into = p[..., joint, :] - p[..., grand, :]
        out = p[..., children, :] - p[..., joint, :]
        dot = np.einsum("...k,...k->...", into, out)
        norm = np.linalg.norm(into, axis=-1) * np.linalg.norm(out, axis=-1)
        cos = np.divide(dot, norm, out=np.ones_like(dot), where=norm > 1e-9)
        return np.arccos(np.clip(cos, -1.0, 1.0))

    change = angles(poses) - angles(mean)[None]
    per_bone = np.sqrt(np.mean(change**2, axis=0))  # one value per (joint, child) pair
    out = np.zeros(len(parents))
    counts = np.zeros(len(parents))
    np.add.at(out, joint, per_bone)
    np.add.at(counts, joint, 1)
    out = np.divide(out, counts, out=np.zeros_like(out), where=counts > 0)
    leaves = np.setdiff1d(np.flatnonzero(parents >= 0), parents[parents >= 0])
    out[leaves] = 0.5 * out[parents[leaves]]
    return out
