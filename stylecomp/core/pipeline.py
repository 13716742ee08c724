"""The transfer pipeline: time warp, eq. 5, post-processing and the quality report.

:class:`LiveTransfer` does everything that does not depend on the amount once (the warp,
the base's data matrix and the filtered delta, the body mask, the base's foot contacts), so
the editor's slider only runs::

    X = X_base + amount * delta  ->  decode (root re-added, bone lengths)  ->  mask  ->  feet

:class:`LiveScale` is the same for scaling a clip's own style (``X + (factor - 1) * delta``),
through the same post-processing. :func:`transfer` decomposes two clips and transfers in one
call, for the command line.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Literal

import numpy as np

from .contacts import FootPlan, detect_contacts, find_legs, pin_feet, plan_feet
from .decompose import StyleDecomposition
from .dtw import Warp, time_warp
from .errors import StylecompError
from .ik import JointGuide
from .joints import (
    BendGuard,
    LegSwivel,
    PlantedLegs,
    RotationChange,
    bend_limits,
    bend_margin,
    fixed_joints,
    joint_guide,
    trust_lengths,
)
from .kinematics import world_positions
from .motion import Motion, within_channels
from .phase import UNKNOWN, phase_warp
from .postprocess import apply_mask, body_mask, lowpass, subtree
from .report import quality_report
from .resample import resample
from .trajectory import RootMotion
from .transfer import apply_change, base_matrix, change_delta, scale_delta, source_change
from .vocabulary import ALIGNMENTS, DIRECTIONS, MAX_AMOUNT, Alignment, Clip, Direction, Representation, Up


@dataclass
class TransferSettings:
    """What a transfer does besides the decomposition.

    Attributes
    ----------
    components : sequence of int or "auto"
        The style component(s); ``"auto"`` takes the decomposition's suggestion.
    amount : float
        0 is the base, 1 the full transfer, above 1 exaggerates, below 0 pushes away.
        For a :class:`LiveScale` it is the scale factor (1 leaves the clip as it is).
    direction : {"a_gets_b", "b_gets_a"}
        Which clip is the base (keeps its timing, skeleton and path) and which gives style.
    warp_dof : str
        The DOF to time-warp on (:mod:`stylecomp.core.dtw`).
    cutoff_hz : float or None
        Zero-phase low-pass of the transferred change; None turns it off.
    keep_feet : bool
        Pin the result's feet where the base's are planted.
    mask : sequence of str or None
        Joint names whose subtrees take the style, or the presets ``"upper"``/``"lower"``;
        None is the whole body.
    warp_band : float or None
        Sakoe-Chiba band of the time warp, as a fraction of the longer clip; None leaves the
        warp free (:func:`stylecomp.core.dtw.time_warp`).
    align : {"auto", "phase", "dtw"}
        How the style clip is aligned to the base (:func:`align_clips`): ``"auto"`` by gait
        phase where both clips have a clear cycle, ``warp_dof`` is ``"auto"`` and there is no
        ``warp_band``, else DTW;
        ``"phase"`` by gait phase or an error; ``"dtw"`` by DTW on ``warp_dof``.
    keep_cycle : bool
        Components that carry the gait cycle both clips share keep the base's cycle and take
        only the style's change of mean and spread (``decomp.cyclic_``); False replaces them
        frame for frame like every other component (the paper's eq. 5).
    keep_base : sequence of str or None
        Joints (with their subtrees) that keep the base's local transforms whatever the mask:
        those a style clip retargeted from another skeleton had no counterpart for.
    """

    components: Sequence[int] | Literal["auto"] = "auto"
    amount: float = 1.0
    direction: Direction = "a_gets_b"
    warp_dof: str = "auto"
    cutoff_hz: float | None = 6.0
    keep_feet: bool = True
    mask: Sequence[str] | None = None
    warp_band: float | None = None
    align: Alignment = "auto"
    keep_cycle: bool = True
    keep_base: Sequence[str] | None = None

    def to_dict(self) -> dict:
        """The settings as JSON types."""
        d = asdict(self)
        d["components"] = d["components"] if d["components"] == "auto" else [int(c) for c in d["components"]]
        d["mask"] = None if d["mask"] is None else list(d["mask"])
        d["keep_base"] = None if d["keep_base"] is None else list(d["keep_base"])
        return d


@dataclass
class TransferResult:
    """A post-processed result with its quality report."""

    motion: Motion
    report: dict
    warp: Warp | None
    settings: TransferSettings


def resolve_components(decomp: StyleDecomposition, components) -> list[int]:
    """``"auto"`` -> the decomposition's suggestion; otherwise the checked index list."""
    if isinstance(components, str):
        if components != "auto":
            raise StylecompError(f"components must be 'auto' or a list of indices, got {components!r}")
        return list(decomp.suggested_)
    return [int(i) for i in decomp.components_index(components)]


class _Live:
    """What LiveTransfer and LiveScale share: post-processing of ``X_base + t * delta``."""

    # Set by the subclass before _prepare.
    timings: dict[str, float]
    components: list[int]
    # Set by _prepare_joints: None for the rotation representations (and the leg guards
    # where no feet are pinned).
    rotation_change: RotationChange | None
    bend_limit: np.ndarray | None
    trust_length: np.ndarray | None
    bend_guard: BendGuard | None
    planted_legs: PlantedLegs | None
    leg_guard: BendGuard | None
    leg_swivel: LegSwivel | None

    def _prepare(
        self,
        decomp: StyleDecomposition,
        settings: TransferSettings,
        clip: Clip,
        X: np.ndarray,
        delta: np.ndarray,
    ) -> None:
        self.decomp = decomp
        self.settings = settings
        self.base, self.root = self._base_and_root(decomp, clip)
        self.notes: list[str] = list(decomp.notes_)
        start = time.perf_counter()
        delta, note = lowpass(delta, self.base.fps, settings.cutoff_hz)
        if note:
            self.notes.append(note)
        self.X_base, self.delta = X, delta
        self.timings["filter"] = _ms(start)
        start = time.perf_counter()
        up = decomp.up
        joint = decomp.features_.translation_joint_
        needs_legs = settings.keep_feet or _uses_preset(settings.mask)
        self.legs = _legs_or_note(self.base, up, self.notes) if needs_legs else None
        self.inside = body_mask(self.base, settings.mask, self.legs, joint)
        # Joints a retargeted style clip had no counterpart for (a list that names none keeps none).
        keep = body_mask(self.base, settings.keep_base, self.legs, joint) if settings.keep_base else None
        if keep is not None:
            self.inside = ~keep if self.inside is None else self.inside & ~keep
        self.timings["mask"] = _ms(start)
        start = time.perf_counter()
        self.contacts = (
            detect_contacts(self.base, up, self.legs) if settings.keep_feet and self.legs else None
        )
        # The hips are lowered where a leg cannot reach its pin only if the mask lets them move.
        drop = joint if self.inside is None or self.inside[joint] else None
        self.plan: FootPlan | None = (
            plan_feet(self.contacts, self.base.frame_time, root=drop) if self.contacts else None
        )
        self.timings["contacts"] = _ms(start)

    def _base_and_root(self, decomp: StyleDecomposition, clip: Clip) -> tuple[Motion, RootMotion]:
        """The clip whose skeleton and timing the result keeps, and its removed root motion."""
        return (decomp.motion_a_, decomp.root_a_) if clip == "a" else (decomp.motion_b_, decomp.root_b_)

    def _prepare_joints(
        self,
        style: Motion | None,
        style_time: np.ndarray | None,
        external_change: np.ndarray | None = None,
        others: Sequence[Motion] = (),
        change: np.ndarray | None = None,
    ) -> None:
        """What keeps a points result's joints in range (:mod:`stylecomp.core.joints`): the
        rotations the components carry, trusted on short bones, and the largest bend of every
        joint in the base and the style clip (and ``others``: a neutral clip). Nothing for the
        rotation representations. ``external_change`` is the chosen sources' change of a base
        the decomposition was not fitted on (:class:`LiveApply`)."""
        start = time.perf_counter()
        self.rotation_change = self.bend_limit = self.trust_length = self.bend_guard = None
        self.planted_legs = self.leg_guard = self.leg_swivel = None
        d = self.decomp
        joint = d.features_.translation_joint_
        if d.representation == "points" and len(self.base.skeleton.children(joint)):
            guided = subtree(self.base.skeleton, joint)
            guided[joint] = False
            clip: Clip = "a" if self.base is d.motion_a_ else "b"
            external = None if external_change is None else (self.base, external_change)
            # The rigid pelvis's zero-length joints keep the base's rotations (joints.fixed_joints).
            fixed = fixed_joints(self.base, guided, joint)
            self.rotation_change = RotationChange(
                d, self.components, clip, style_time, self.settings.cutoff_hz, guided, external, change, fixed
            )
            self.trust_length = trust_lengths(self.base, guided, d.up, style)
            self.trust_length[fixed] = np.inf
            inputs = [self.base] + ([style] if style is not None else []) + list(others)
            self.bend_limit = bend_limits(inputs, joint)
            self._prepare_guards(joint)
        self.timings["joints"] = _ms(start)

    def _prepare_guards(self, joint: int) -> None:
        """The bend limits in two passes where feet are pinned: pinning turns each leg's hip,
        knee and ankle so its foot meets the base's footprint, and easing one of those joints
        afterwards would move a planted foot again (the feet skated 1-2 % more than the base's
        on Bandai-Namco and CMU pairs). So every other joint is eased before pinning (which does
        not turn it), and those three per leg after it, each as much as its foot is free: by
        a release of the pin's weight (joints.release), so a planted leg keeps the pose that reaches its footprint
        and easing fades in smoothly as the foot lifts."""
        self.planted_legs = self.leg_guard = self.leg_swivel = None
        assert self.bend_limit is not None  # set just before, for points
        if self.plan is None:
            self.bend_guard = BendGuard(self.base, self.bend_limit, joint)
            return
        legs = self.plan.contacts.legs
        body = self.bend_limit.copy()
        body[[j for leg in legs for j in (leg.hip, leg.knee, leg.ankle)]] = np.nan
        self.bend_guard = BendGuard(self.base, body, joint)
        # Pinning, the planted legs' swivel, their guard and, where a leg still cannot reach
        # its footprint within its limits, a footprint nearer the base's (joints.PlantedLegs).
        self.planted_legs = PlantedLegs(self.base, legs, self.bend_limit, joint)
        self.leg_guard, self.leg_swivel = self.planted_legs.guard, self.planted_legs.swivel

    def _joint_guide(self, amount: float, frames: slice | None = None) -> JointGuide | None:
        if getattr(self, "rotation_change", None) is None:
            return None
        assert self.rotation_change is not None and self.trust_length is not None  # set together
        return joint_guide(self.rotation_change, self.trust_length, amount, frames)

    def matrix(self, t: float) -> np.ndarray:
        """The data matrix before post-processing, ``X_base + t * delta``, shape (F, D)."""
        return self.X_base + t * self.delta

    @staticmethod
    def _check_amount(t: float) -> None:
        if not np.isfinite(t):
            raise StylecompError(f"the amount must be a finite number, got {t}")
        if abs(t) > MAX_AMOUNT:
            raise StylecompError(f"the amount must lie between {-MAX_AMOUNT:g} and {MAX_AMOUNT:g}, got {t:g}")

    def _evaluate(self, t: float, identity: float, timings: dict | None = None) -> Motion:
        self._check_amount(t)
        if t == identity:
            return self.base
        last = getattr(self, "_last", None)
        if last is not None and last[0] == t and timings is None:
            return last[1]  # the same amount again (points after evaluate, a redraw)
        motion = self._postprocess(
            self.matrix(t - identity), {} if timings is None else timings, amount=t - identity, margin_at=t
        )
        assert motion is not None  # the whole clip always gives one
        self._last = (t, motion)
        return motion

    def _points(self, t: float, identity: float) -> np.ndarray:
        motion = self._evaluate(t, identity)
        cached = getattr(self, "_last_points", None)
        if cached is not None and cached[0] is motion:
            return cached[1]
        points = world_positions(motion, end_sites=True)
        self._last_points = (motion, points)
        return points

    def _postprocess(
        self,
        X: np.ndarray,
        timings: dict,
        frames: slice | None = None,
        amount: float = 1.0,
        margin_at: float | None = None,
    ) -> Motion | None:
        """Decode, mask and pin ``X``: the whole clip's rows, or (``frames``) those frames' only.
        ``amount`` is the multiple of ``delta`` in ``X`` (for the joints' guide); ``margin_at``
        the amount or factor the user asked for, which sets how far past the inputs' bends a
        joint may go (:func:`bend_margin`; ``amount`` where omitted): a clip's own style scaled
        by 2 may exaggerate its bends as a transfer at amount 2 may. None for ``frames`` where
        a planted leg there needs its footprint moved (only the whole clip tells how far:
        :meth:`_support`)."""
        margin = bend_margin(amount if margin_at is None else margin_at)
        start = time.perf_counter()
        guide = self._joint_guide(amount, frames)
        timings["guide"] = _ms(start)
        start = time.perf_counter()
        plan = None if self.plan is None else self.plan if frames is None else self._plan_span(frames)
        # A planted foot goes to the base's footprint: its leg need not reach the edited ankle.
        reach = (
            None
            if plan is None
            else {leg.ankle: 1.0 - plan.weight[:, i] for i, leg in enumerate(plan.contacts.legs)}
        )
        motion = self.decomp.features_.decode(
            X, like=self.base, root=self.root, frames=frames, guide=guide, leg_reach=reach
        )
        timings["decode"] = _ms(start)
        start = time.perf_counter()
        motion = apply_mask(motion, self.base if frames is None else self.base[frames], self.inside)
        timings["apply_mask"] = _ms(start)
        # Bends are eased before the feet are pinned and, on the legs, after (_prepare_guards).
        start = time.perf_counter()
        guard = getattr(self, "bend_guard", None)
        if guard is not None:
            motion = guard.apply(motion, margin)
        bends_ms = _ms(start)
        start = time.perf_counter()
        # The legs are pinned from the pose the file can hold, then held to it again.
        planted = getattr(self, "planted_legs", None)
        if plan is not None and guard is not None and planted is not None:
            pinned = planted.apply(
                within_channels(motion),
                plan,
                margin,
                swivel_smoothing(plan.ramp),
                search=frames is None,
            )
            if pinned is None:
                return None
            motion = pinned
        elif plan is not None:
            motion = pin_feet(within_channels(motion), plan)
        # The planted legs' limits are part of pinning them.
        timings["feet"] = _ms(start)
        timings["bends"] = bends_ms
        # Joints with fewer than three rotation channels keep only their own axes' part: the
        # result (and its report) is what the BVH file will hold.
        motion = within_channels(motion)
        motion = self._keep_outside(motion, frames)
        return motion

    def _keep_outside(self, motion: Motion, frames: slice | None) -> Motion:
        """The mask once more, last: pinning the feet and easing bends work on the whole body,
        and every joint outside the mask must stay exactly the base's (legs outside
        ``--mask upper`` are the base's, so its feet already are)."""
        if self.inside is None or (self.plan is None and getattr(self, "bend_guard", None) is None):
            return motion
        return apply_mask(motion, self.base if frames is None else self.base[frames], self.inside)

    # ------------------------------------------------------------------ a few frames
    def _points_at(self, t: float, identity: float, frames) -> np.ndarray:
        """World points of the result at ``frames`` only, exactly the full evaluation's there.

        Decoding, the body mask and the re-added root motion work frame by frame; only the
        feet look further (:meth:`_support`), so a few frames cost a short stretch of the
        clip instead of all of it: the editor shows the frame on screen at once.
        """
        self._check_amount(t)
        index = self._frame_index(frames)
        if t == identity:
            return world_positions(self.base[index], end_sites=True)
        if len(index) == 0:
            return np.zeros((0, self.base.skeleton.num_joints + len(self.base.skeleton.end_parents), 3))
        last, cached = getattr(self, "_last", None), getattr(self, "_last_points", None)
        if last is not None and last[0] == t:
            if cached is not None and cached[0] is last[1]:
                return cached[1][index]  # the whole clip's points at this amount are at hand
            return world_positions(last[1][index], end_sites=True)  # and its motion is
        span = self._support(index)
        if span.stop - span.start == self.base.num_frames:
            # The frames depend on the whole clip (CMU 131's feet stay planted across it): its
            # result, remembered for the whole clip the editor asks for next at this amount.
            return world_positions(self._evaluate(t, identity)[index], end_sites=True)
        X = self.X_base[span] + (t - identity) * self.delta[span]
        motion = self._postprocess(X, {}, span, amount=t - identity, margin_at=t)
        if motion is None:  # a footprint there moves: the whole clip's result, then its frames
            return world_positions(self._evaluate(t, identity)[index], end_sites=True)
        # Forward kinematics works frame by frame: only the frames asked for.
        return world_positions(motion[index - span.start], end_sites=True)

    def _plan_span(self, frames: slice) -> FootPlan:
        """The foot plan's stretch ``frames``, the same object for the same stretch: while a
        frame is on screen the editor asks for the same stretch on every slider move, and
        what pinning gathers from a plan is kept with it (``FootPlan.pinned_rows``)."""
        assert self.plan is not None  # asked only where feet are pinned
        spans = self.__dict__.setdefault("_plan_spans", {})
        key = (frames.start, frames.stop, frames.step)
        plan = spans.get(key)
        if plan is None:
            plan = spans[key] = _plan_slice(self.plan, frames)
            while len(spans) > 8:
                spans.pop(next(iter(spans)))
        return plan

    def _frame_index(self, frames) -> np.ndarray:
        index = np.asarray(frames).reshape(-1)
        n = self.base.num_frames
        if index.size and (
            not np.issubdtype(index.dtype, np.integer) or index.min() < -n or index.max() >= n
        ):
            raise StylecompError(f"frames must be integers from 0 to {n - 1}")
        return np.where(index < 0, index + n, index).astype(np.intp)

    def _support(self, index: np.ndarray) -> slice:
        """The stretch of frames whose post-processing the results at ``index`` depend on.

        Pinning a foot moves its ankle by the mean offset over the whole contact, the hips'
        drop where a leg cannot reach is smoothed over the blend length (a maximum filter of
        radius ``ramp``, then a Gaussian of sigma ``max(ramp / 2, 0.5)`` cut at 4 sigma:
        :func:`stylecomp.core.contacts.pin_feet`), and the planted legs' swivel over a few
        frames (:func:`swivel_smoothing`, the same two filters). So the stretch reaches that far
        on either side, and over every contact those frames refer to. Whether such a contact
        keeps its whole offset (:class:`~stylecomp.core.joints.PlantedLegs`) is decided on
        the legs over every frame pinned to it, so the stretch reaches that far around those
        too, and over the contacts they refer to; where one does not keep it,
        :meth:`_postprocess` says so and the whole clip is evaluated. The filters' edges then
        fall outside the frames asked for (or on the clip's own ends).
        """
        lo, hi = int(index.min()), int(index.max())
        plan = self.plan
        if plan is None:
            return slice(lo, hi + 1)
        n = self.base.num_frames
        swivel = int(4.0 * swivel_smoothing(plan.ramp) + 0.5)
        reach = plan.ramp + int(4.0 * max(plan.ramp / 2.0, 0.5) + 0.5) + 2 * swivel
        planted, pinned = self._contact_extents()

        def referred(a: int, b: int) -> np.ndarray:
            ids = plan.interval[a : b + 1]
            if plan.other is not None:  # frames between two contacts mix both offsets
                ids = np.concatenate([ids.ravel(), plan.other[a : b + 1].ravel()])
            return np.unique(ids[ids >= 0])

        near = referred(max(lo - reach, 0), min(hi + reach, n - 1))
        lo, hi = max(lo - reach, 0), min(hi + reach, n - 1)
        if len(near):
            a = max(int(pinned[0][near].min()) - reach, 0)
            b = min(int(pinned[1][near].max()) + reach, n - 1)
            ids = np.union1d(near, referred(a, b))
            lo = min(lo, a, int(planted[0][ids].min()))
            hi = max(hi, b, int(planted[1][ids].max()))
        return slice(lo, hi + 1)

    def _contact_extents(self) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """First and last frame of every contact of the plan, (n_intervals,) each: where its
        foot is planted (its offset's frames), and where the pin refers to it (its blends)."""
        extents = getattr(self, "_extents", None)
        if extents is None:
            plan = self.plan
            assert plan is not None  # asked only where feet are pinned
            out = []
            for mask in (plan.planted, plan.interval >= 0):
                first = np.full(plan.n_intervals, plan.weight.shape[0], dtype=np.intp)
                last = np.full(plan.n_intervals, -1, dtype=np.intp)
                for foot in range(mask.shape[1]):
                    frames = np.flatnonzero(mask[:, foot])
                    ids = plan.interval[frames, foot]
                    np.minimum.at(first, ids, frames)
                    np.maximum.at(last, ids, frames)
                out.append((first, last))
            self._extents = extents = (out[0], out[1])
        return extents

    def _result(
        self,
        t: float,
        identity: float,
        style: Motion | None,
        components: list[int],
        warp: Warp | None,
        neutral: Motion | None = None,
    ) -> TransferResult:
        timings = dict(self.timings)
        start = time.perf_counter()
        motion = self._evaluate(t, identity, timings)
        timings["evaluate"] = _ms(start)
        start = time.perf_counter()
        d = self.decomp
        comps = [
            {"index": i, "variance_share": float(d.variance_share_[i]), "separation": float(d.separation_[i])}
            for i in components
        ]
        warp_info = {"dof": warp.dof, "path_length": int(len(warp.path))} if warp is not None else {}
        settings = self.settings.to_dict()
        settings["amount"] = float(t)
        settings["components"] = components
        report = quality_report(
            motion,
            self.base,
            style,
            up=d.up,
            contacts=self.contacts,
            translation_joint=d.features_.translation_joint_,
            components=comps,
            warp=warp_info,
            notes=self.notes,
            settings=settings,
            neutral=neutral,
        )
        timings["report"] = _ms(start)
        report["timings_ms"] = {k: round(v, 3) for k, v in timings.items()}
        return TransferResult(motion, report, warp, self.settings)


class LiveTransfer(_Live):
    """A transfer whose amount can be changed cheaply (the editor's slider path).

    Parameters
    ----------
    decomp : StyleDecomposition
        A fitted decomposition of the two clips.
    settings : TransferSettings

    Attributes
    ----------
    warp : Warp
        The base-to-style time warp.
    components : list of int
        The style components used.
    base, style : Motion
        The base clip (whose timing, skeleton and path the result keeps) and the style clip.
    timings : dict
        Milliseconds each precomputed stage took.
    """

    # The clip the style is measured from when it is applied to a third clip (LiveApply's
    # NEUTRAL); the report measures posture against the base's plus that change.
    neutral: Motion | None = None

    def __init__(self, decomp: StyleDecomposition, settings: TransferSettings | None = None) -> None:
        settings = TransferSettings() if settings is None else settings
        if settings.direction not in DIRECTIONS:
            raise StylecompError(f"unknown direction {settings.direction!r}; choose a_gets_b or b_gets_a")
        self.timings: dict[str, float] = {}
        base_clip: Clip = "a" if settings.direction == "a_gets_b" else "b"
        base = decomp.motion_a_ if base_clip == "a" else decomp.motion_b_
        self.style = decomp.motion_b_ if base_clip == "a" else decomp.motion_a_
        self.components = resolve_components(decomp, settings.components)
        start = time.perf_counter()
        phases = (decomp.phase_a_, decomp.phase_b_)
        if base_clip == "b":
            phases = phases[::-1]
        self.warp = align_clips(base, self.style, settings, decomp.up, *phases)
        self.timings["warp"] = _ms(start)
        start = time.perf_counter()
        self.cyclic = cyclic_components(decomp, self.components, settings, base_clip)
        # The chosen sources' change, once: through the mixing matrix it is the positions'
        # change (eq. 5), and the short bones' rotations follow the same change.
        change = source_change(decomp, self.components, settings.direction, self.warp.style_time, self.cyclic)
        X, delta = base_matrix(decomp, settings.direction), change_delta(decomp, self.components, change)
        self.timings["delta"] = _ms(start)
        self._prepare(decomp, settings, base_clip, X, delta)
        self._prepare_joints(self.style, self.warp.style_time, change=change)
        if self.warp.note:
            self.notes.append(self.warp.note)

    def evaluate(self, amount: float | None = None) -> Motion:
        """The post-processed result at ``amount`` (the settings' amount when None).

        ``amount == 0`` returns the base motion itself.
        """
        return self._evaluate(self.settings.amount if amount is None else float(amount), 0.0)

    def points(self, amount: float | None = None, frames=None) -> np.ndarray:
        """World points (joints then End Sites) of the result, shape (F, J + E, 3).

        The last result is remembered, so asking again at the same amount costs nothing; the
        array is shared, do not modify it.

        ``frames`` (int indices into the base's frames) asks for those frames only, shape
        (len(frames), J + E, 3): the same values as ``points(amount)[frames]``, for a few
        frames' worth of work (the editor's slider shows the frame on screen first).
        """
        t = self.settings.amount if amount is None else float(amount)
        return self._points(t, 0.0) if frames is None else self._points_at(t, 0.0, frames)

    def result(self, amount: float | None = None) -> TransferResult:
        """The result with its quality report."""
        t = self.settings.amount if amount is None else float(amount)
        result = self._result(t, 0.0, self.style, self.components, self.warp, self.neutral)
        result.report["selection"] = selection_report(self.decomp, self.components, self.cyclic)
        return result


class LiveScale(_Live):
    """Scaling of one clip's own style components, through the transfer's post-processing.

    ``X_clip + (factor - 1) * PA(u^s e_s)``: 0 removes the components (leaving the joined
    mean's share), 1 is the clip unchanged (returned as it is), 2 exaggerates them. The clip
    keeps its own timing, so there is no warp.

    Parameters
    ----------
    decomp : StyleDecomposition
    clip : {"a", "b"}
    settings : TransferSettings
        ``components``, ``cutoff_hz``, ``keep_feet`` and ``mask`` apply; ``amount`` is the
        default factor; ``direction`` and ``warp_dof`` are ignored.
    """

    def __init__(
        self, decomp: StyleDecomposition, clip: Clip, settings: TransferSettings | None = None
    ) -> None:
        if clip not in ("a", "b"):
            raise StylecompError(f"clip must be 'a' or 'b', got {clip!r}")
        settings = TransferSettings() if settings is None else settings
        self.timings = {}
        self.clip = clip
        self.components = resolve_components(decomp, settings.components)
        start = time.perf_counter()
        X, delta = scale_delta(decomp, self.components, clip)
        self.timings["delta"] = _ms(start)
        self._prepare(decomp, settings, clip, X, delta)
        self._prepare_joints(None, None)
        self.warp = None

    def evaluate(self, factor: float | None = None) -> Motion:
        """The clip with its components scaled by ``factor``; 1 returns the clip itself."""
        return self._evaluate(self.settings.amount if factor is None else float(factor), 1.0)

    def points(self, factor: float | None = None, frames=None) -> np.ndarray:
        """World points (joints then End Sites) of the result, shape (F, J + E, 3), or of
        ``frames`` only (as :meth:`LiveTransfer.points`)."""
        t = self.settings.amount if factor is None else float(factor)
        return self._points(t, 1.0) if frames is None else self._points_at(t, 1.0, frames)

    def result(self, factor: float | None = None) -> TransferResult:
        """The scaled clip with its quality report (against the clip itself)."""
        t = self.settings.amount if factor is None else float(factor)
        return self._result(t, 1.0, None, self.components, None)


def scale_style(
    decomp: StyleDecomposition,
    components: Sequence[int] | Literal["auto"],
    clip: Clip,
    factor: float,
    settings: TransferSettings | None = None,
) -> TransferResult:
    """Scale ``clip``'s own style components by ``factor``, post-processed, with a report."""
    settings = TransferSettings() if settings is None else settings
    settings = replace(settings, components=components, amount=factor)
    return LiveScale(decomp, clip, settings).result()


def decompose_pair(
    base: Motion,
    style: Motion,
    *,
    n_components: int | None = 5,
    variance: float | None = None,
    representation: Representation = "points",
    seed: int = 0,
    up: Up = "y",
    grow: bool = True,
) -> StyleDecomposition:
    """Fit the decomposition of ``base`` (clip A) and ``style`` (clip B)."""
    return StyleDecomposition(
        n_components=n_components,
        variance=variance,
        representation=representation,
        seed=seed,
        up=up,
        grow=grow,
    ).fit(base, style)


def transfer(
    base: Motion,
    style: Motion,
    settings: TransferSettings | None = None,
    *,
    n_components=5,
    variance=None,
    representation="points",
    seed=0,
) -> TransferResult:
    """Decompose ``base`` (as clip A) with ``style`` (clip B) and transfer.

    With the default direction the result is ``base`` with ``style``'s style; with
    ``"b_gets_a"`` it is ``style`` with ``base``'s style. The report's timings include the
    decomposition.
    """
    settings = TransferSettings() if settings is None else settings
    start = time.perf_counter()
    decomp = decompose_pair(
        base, style, n_components=n_components, variance=variance, representation=representation, seed=seed
    )
    fit_ms = _ms(start)
    result = LiveTransfer(decomp, settings).result()
    result.report["timings_ms"] = {"decompose": round(fit_ms, 3), **result.report["timings_ms"]}
    return result


# ============================================================ alignment and the gait cycle
def align_clips(
    base: Motion,
    style: Motion,
    settings: TransferSettings,
    up: Up = "y",
    base_phase=UNKNOWN,
    style_phase=UNKNOWN,
) -> Warp:
    """The alignment of ``style`` to ``base`` the settings ask for.

    ``align="auto"`` with ``warp_dof="auto"`` and no warp band: by gait phase (:func:`stylecomp.core.phase.phase_warp`:
    every base frame meets the style frame at the same point of the same leg's step, the
    style's cycles looped when it has fewer) where both clips have a clear cycle; otherwise,
    and for any other warp DOF or ``align="dtw"``, DTW (:func:`stylecomp.core.dtw.time_warp`).
    ``align="phase"`` refuses clips without a clear cycle. ``base_phase`` and
    ``style_phase`` are the clips' :func:`stylecomp.core.phase.gait_phase` (None included)
    where the caller has them.
    """
    if settings.align not in ALIGNMENTS:
        raise StylecompError(f"unknown alignment {settings.align!r}; choose {', '.join(ALIGNMENTS)}")
    auto = settings.align == "auto" and settings.warp_dof == "auto" and settings.warp_band is None
    if settings.align == "phase" or auto:
        warp = phase_warp(base, style, up, base_phase, style_phase)
        if warp is not None:
            return warp
        if settings.align == "phase":
            raise StylecompError(
                "phase alignment needs a clear gait cycle in both clips (and a whole "
                "cycle in the style clip); use --align dtw"
            )
    return time_warp(base, style, settings.warp_dof, band=settings.warp_band, up=up)


def cyclic_components(
    decomp: StyleDecomposition,
    components: Sequence[int],
    settings: TransferSettings,
    base_clip: Clip | None = "a",
) -> list[int]:
    """Those of ``components`` whose cycle the base keeps, if the settings keep cycles.

    A component follows the base's gait cycle where the cycle's harmonics explain at least
    half of its variance over the base (``decomp.cycle_share_``); ``base_clip=None`` (a
    third clip) asks for components cyclic in both fitted clips (``decomp.cyclic_``).
    """
    if not settings.keep_cycle:
        return []
    share = getattr(decomp, "cycle_share_", None)
    if share is None:
        return []
    from .decompose import CYCLIC_SHARE

    cyclic = decomp.cyclic_ if base_clip is None else share[:, 0 if base_clip == "a" else 1] >= CYCLIC_SHARE
    return [int(i) for i in components if cyclic[i]]


def selection_report(decomp: StyleDecomposition, components: Sequence[int], cyclic: Sequence[int]) -> dict:
    """What the components used carry of the clips' difference, for the report."""
    return {
        "coverage": float(decomp.coverage(components)) if len(components) else 0.0,
        "suggested": [int(i) for i in decomp.suggested_],
        "suggested_coverage": float(decomp.suggested_coverage_),
        "cyclic": [int(i) for i in cyclic],
        "what": "share of the two clips' difference in posture (mean pose) and movement (amplitude "
        "per joint) that the components used carry; cyclic components keep the base's cycle",
    }


# ============================================================ a style learnt from a pair, applied to a third clip
class LiveApply(LiveTransfer):
    """The paper's clumsy run: the change from NEUTRAL to STYLE, applied to another clip.

    ``decomp`` is fitted on NEUTRAL (clip A) and STYLE (clip B), two clips with the same
    content (two walks), so its style components carry their difference in style and little
    else. BASE (any clip on the same rig: a run) is projected on those components
    (:meth:`StyleDecomposition.transform`) and gets, frame by frame, the style components'
    change from NEUTRAL to STYLE at the same point of its own step
    (:func:`stylecomp.core.transfer.apply_change`): NEUTRAL and STYLE are each aligned to BASE
    (:func:`align_clips`). With BASE = NEUTRAL this is the two-clip transfer of STYLE onto it.

    Parameters
    ----------
    decomp : StyleDecomposition
        Fitted with ``fit(neutral, style)``.
    base : Motion
        The clip that takes the style, at the decomposition's frame rate.
    settings : TransferSettings
        ``direction`` is ignored (BASE always takes the style).
    """

    def __init__(
        self, decomp: StyleDecomposition, base: Motion, settings: TransferSettings | None = None
    ) -> None:
        settings = TransferSettings() if settings is None else settings
        self.timings: dict[str, float] = {}
        self.style, self.neutral = decomp.motion_b_, decomp.motion_a_
        self.components = resolve_components(decomp, settings.components)
        start = time.perf_counter()
        u_base, X, root = decomp.transform(base)
        self._external = (base, root)
        self.timings["transform"] = _ms(start)
        start = time.perf_counter()
        from .phase import gait_phase

        base_phase = gait_phase(base, decomp.up)
        self.warp = align_clips(base, self.style, settings, decomp.up, base_phase, decomp.phase_b_)
        self.neutral_warp = align_clips(base, self.neutral, settings, decomp.up, base_phase, decomp.phase_a_)
        self.timings["warp"] = _ms(start)
        start = time.perf_counter()
        self.cyclic = cyclic_components(decomp, self.components, settings, None)
        # The chosen sources' change from NEUTRAL to STYLE at each base frame (cyclic ones on
        # BASE's own cycle): the positions' change through the mixing matrix, and the rotations
        # the same components carry for the short bones (as LiveTransfer's).
        change = apply_change(
            decomp,
            self.components,
            u_base,
            decomp.sources_a_,
            decomp.sources_b_,
            self.neutral_warp.style_time,
            self.warp.style_time,
            self.cyclic,
        )
        delta = change_delta(decomp, self.components, change)
        self.timings["delta"] = _ms(start)
        self._prepare(decomp, settings, "a", X, delta)
        self._prepare_joints(self.style, None, change, others=[self.neutral])
        for warp in (self.warp, self.neutral_warp):
            if warp.note and warp.note not in self.notes:
                self.notes.append(warp.note)

    def _base_and_root(self, decomp: StyleDecomposition, clip: Clip):
        return self._external

    def result(self, amount: float | None = None) -> TransferResult:
        """The result with its quality report (posture distances against the base's posture
        plus the change from NEUTRAL to STYLE)."""
        result = super().result(amount)
        assert self.neutral is not None  # set in __init__
        result.report["neutral"] = {"frames": self.neutral.num_frames, "warp": self.neutral_warp.dof}
        return result


def transfer_with_neutral(
    base: Motion,
    style: Motion,
    neutral: Motion,
    settings: TransferSettings | None = None,
    *,
    n_components=5,
    variance=None,
    representation="points",
    seed=0,
    up: Up = "y",
    max_iter: int = 1000,
    grow: bool = True,
) -> TransferResult:
    """Give ``base`` the change from ``neutral`` to ``style`` (:class:`LiveApply`).

    ``neutral`` and ``style`` are resampled to ``base``'s frame rate where they differ (noted)
    and decomposed; the report's timings include the decomposition.
    """
    settings = TransferSettings() if settings is None else settings
    start = time.perf_counter()
    notes = []
    clips = []
    for label, clip in (("neutral", neutral), ("style", style)):
        if abs(clip.fps - base.fps) > 1e-3 * base.fps:
            notes.append(f"{label} clip resampled from {clip.fps:.4g} to {base.fps:.4g} fps")
            clip = resample(clip, base.fps)
        clips.append(clip)
    decomp = StyleDecomposition(
        n_components=n_components,
        variance=variance,
        representation=representation,
        seed=seed,
        up=up,
        max_iter=max_iter,
        grow=grow,
    ).fit(*clips)
    fit_ms = _ms(start)
    result = LiveApply(decomp, base, settings).result()
    result.report["notes"] = notes + result.report["notes"]
    result.report["timings_ms"] = {"decompose": round(fit_ms, 3), **result.report["timings_ms"]}
    return result


def swivel_smoothing(ramp: int) -> float:
    """Sigma (frames) of the planted legs' swivel smoothing: a sixteenth of the foot blend,
    so its reach (a maximum filter and a Gaussian, 8 sigma: half the blend) stays inside the
    stretch :meth:`_Live._support` gives a few frames."""
    return max(ramp / 16.0, 0.125)


def _plan_slice(plan: FootPlan, frames: slice) -> FootPlan:
    """The foot plan of a stretch of the clip (contact ids and their count kept)."""
    c = plan.contacts
    contacts = replace(c, mask=c.mask[frames], positions=c.positions[frames])
    return replace(
        plan,
        contacts=contacts,
        weight=plan.weight[frames],
        interval=plan.interval[frames],
        other=None if plan.other is None else plan.other[frames],
        mix=None if plan.mix is None else plan.mix[frames],
        planted=plan.planted[frames],
    )


def _uses_preset(mask) -> bool:
    if mask is None:
        return False
    names = mask.split(",") if isinstance(mask, str) else mask
    return any(n.strip() in ("upper", "lower") for n in names)


def _legs_or_note(motion: Motion, up: Up, notes: list[str]):
    """The clip's legs, or None with a note saying why feet are not kept."""
    try:
        return find_legs(motion, up)
    except StylecompError as exc:
        notes.append(f"feet not kept: {exc}")
        return None


def _ms(start: float) -> float:
    return 1000.0 * (time.perf_counter() - start)
