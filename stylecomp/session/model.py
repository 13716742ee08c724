"""The editing session: one Qt-free model of everything the editor shows and edits.

An :class:`EditSession` holds the two clips, the decomposition parameters and the fitted
:class:`~stylecomp.core.decompose.StyleDecomposition`, the ticked and merged components,
the transfer settings, per-component scales, the current frame and the playing state.
Widgets observe it through :attr:`EditSession.events` and change it only through its
methods, so the same model drives the editor, the tests and scripts (napari keeps its
evented models free of Qt in the same way).

Every edit replaces an immutable :class:`EditState`; undo and redo are a stack of those
states (a memento stack). A decomposition is not part of the state but a function of it:
fits are cached by their :class:`FitParams` and clip paths, so undoing a refit finds the
old decomposition in the cache, and only a state whose fit was never computed (or fell out
of the cache) needs a new fit.

Fits are slow (seconds), so they are split in two: :meth:`EditSession.fit_request`
(GUI thread) snapshots what to fit, :meth:`EditSession.compute_decomposition` (any thread)
is pure, and :meth:`EditSession.apply_decomposition` (GUI thread) installs the result. The
editor runs the middle step in a worker; scripts call :meth:`EditSession.refit`.

Clip B may be on another skeleton than A's (other joints, other names, another up axis):
the fit puts it onto A's skeleton first (:func:`stylecomp.retarget.solve.style_onto_base`,
with the automatic joint map and the mapping table's pairs over it), so the decomposition
and every result are on A's skeleton; :attr:`EditSession.retargeted` says what was mapped,
and :meth:`EditSession.clip_motion` gives clip B as it is, for its own viewport.

Clip C ("apply to") is optional: a clip on clip A's skeleton that gets the style components'
change from A (the neutral) to B (the style), phase-aligned to its own steps
(:class:`~stylecomp.core.pipeline.LiveApply`, the paper's clumsy run); its result is named
:data:`APPLY`. It is no part of the fit: setting it only adds a result, built like the others
through :meth:`EditSession.live_jobs`.

Clip files are read and written through a :class:`ClipIO` (the BVH reader and writer of
:mod:`stylecomp.io` by default), which tests may replace; project files go through
:mod:`stylecomp.io.files`' one atomic writer.

Events
------
Each callback receives the new value, unless noted.

``clips``              paths or motions changed (value: ``(path_a, path_b)``)
``apply_to``           clip C, the "apply to" clip, was set or cleared (its path or None)
``fit``                the decomposition parameters changed (:class:`FitParams`)
``fit_needed``         the state's decomposition is not computed yet (:class:`FitRequest`)
``decomposition``      a decomposition was installed (the decomposition or None)
``ticked``             the ticked components (tuple of int)
``merges``             the merged components (tuple of tuples of int)
``transfer``           warp DOF, direction, cutoff, feet or mask changed (the state)
``joint_map``          the mapping table's pairs changed (tuple of ``(A's point, B's or None)``)
``amount``             the amount slider (float)
``scales``             per-component scales (dict ``{(clip, component): factor}``)
``results``            anything a result viewport shows changed (no argument)
``frame``              the current frame on the joined timeline (int)
``playing``            playback started or stopped (bool)
``history``            undo/redo availability (``(can_undo, can_redo)``)
``modified``           the session differs from its saved file (bool)
``project``            the project file path changed (path or None)
"""

from __future__ import annotations

import json
import os
import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal, Protocol, cast, get_args

import numpy as np

from stylecomp.core.errors import StylecompError
from stylecomp.core.features import check_skeletons
from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.vocabulary import Up
from stylecomp.io.files import write_text_atomic

from .project import PROJECT_SUFFIX, project_dict, read_project, state_from_project
from .state import MASK_PRESETS, TRANSFERS, Clip, EditState, FitParams, ResultName, SessionDirection

# Cache sizes: a fit of two few-hundred-frame clips holds a few MB; a LiveTransfer a little more.
_FIT_CACHE = 8
_LIVE_CACHE = 8
# The result of clip C given the change from A to B (LiveApply).
APPLY: ResultName = "apply_c"
# Fits in workers run one at a time (a project being checked while a refit runs): on a few
# cores two at once only share them, and the newest wins anyway. (FastICA's convergence no
# longer goes through the process's warnings: stylecomp.core.decompose, _quiet_fastica.)
_ONE_FIT_AT_A_TIME = threading.Lock()


# ---------------------------------------------------------------------------- events
class Events:
    """Callbacks per event name: a minimal psygnal. Hand-written because it is 20 lines.

    Unknown names raise ``KeyError`` on connect and emit, so a typo fails loudly.
    """

    def __init__(self, names: Sequence[str]) -> None:
        self._callbacks: dict[str, list[Callable[..., Any]]] = {n: [] for n in names}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._callbacks)

    def connect(self, name: str, callback: Callable[..., Any]) -> Callable[..., Any]:
        self._callbacks[name].append(callback)
        return callback

    def disconnect(self, name: str, callback: Callable[..., Any]) -> None:
        self._callbacks[name].remove(callback)

    def emit(self, name: str, *args: Any) -> None:
        # Copy: a callback may disconnect itself.
        for callback in list(self._callbacks[name]):
            callback(*args)


EVENT_NAMES = (
    "clips",
    "fit",
    "fit_needed",
    "decomposition",
    "ticked",
    "merges",
    "transfer",
    "amount",
    "scales",
    "results",
    "frame",
    "playing",
    "history",
    "modified",
    "project",
    "joint_map",
    "apply_to",
)


# ---------------------------------------------------------------------------- state
class ClipFile(Protocol):
    """A clip as read: its motion, and the channel values (F, C) the file holds."""

    values: np.ndarray

    def to_motion(self) -> Motion: ...


class ClipIO(Protocol):
    """Reads and writes clips; :mod:`stylecomp.io.bvh` provides both.

    ``save_motion``'s ``reference`` is the channel matrix the Euler angles should stay near:
    the base clip's own file values, so an export writes the angles the file had wherever
    the style left a joint alone (as ``stylecomp transfer`` does).
    """

    def read_bvh(self, path: str | os.PathLike) -> ClipFile: ...

    def save_motion(
        self, path: str | os.PathLike, motion: Motion, reference: np.ndarray | None = None
    ) -> None: ...


# Fields whose change alters what the result viewports show.
_RESULT_FIELDS = {
    "ticked",
    "warp_dof",
    "direction",
    "amount",
    "cutoff_hz",
    "keep_feet",
    "mask",
    "scales",
    "path_c",
}
_TRANSFER_FIELDS = {"warp_dof", "direction", "cutoff_hz", "keep_feet", "mask"}


@dataclass(frozen=True)
class FitRequest:
    """A snapshot of what to fit, safe to hand to a worker thread."""

    key: tuple
    motion_a: Motion
    motion_b: Motion
    params: FitParams
    state: EditState


# ---------------------------------------------------------------------------- session
class EditSession:
    """The editor's model. See the module docstring for the events it emits.

    Parameters
    ----------
    clip_io : ClipIO
        Reads the clips and writes exports (normally :mod:`stylecomp.io.bvh`).
    """

    def __init__(self, clip_io: ClipIO) -> None:
        self.events = Events(EVENT_NAMES)
        self._io = clip_io
        self._state = EditState()
        self._undo: list[EditState] = []
        self._redo: list[EditState] = []
        self._saved_state: EditState | None = self._state
        self._project_path: Path | None = None
        self._motions: dict[str, Motion] = {}
        self._channels: dict[str, np.ndarray] = {}  # each file's own values, for exports
        self._at_rate: dict[tuple, Motion] = {}  # clip C resampled to the decomposition's rate
        self._fits: OrderedDict[tuple, Any] = OrderedDict()
        self._prepared: dict[tuple, dict] = {}  # transfers a worker built for a cached fit
        self._live: OrderedDict[tuple, Any] = OrderedDict()
        self._decomposition = None
        self._decomposition_key: tuple | None = None
        self._preview_from: EditState | None = None
        self._frame = 0
        self._playing = False
        self._own_b: tuple | None = None  # (decomposition, clip B as it is at its frame rate)
        self._ups: dict[tuple, str] = {}  # (path, up choice) -> the clip's up axis
        # What opening the last project file clamped or dropped, one sentence each (the
        # editor shows them): out-of-range values never reach the state unsaid.
        self.open_notes: list[str] = []

    # ------------------------------------------------------------------ read access
    @property
    def state(self) -> EditState:
        return self._state

    @property
    def decomposition(self):
        """The installed :class:`StyleDecomposition`, or None before the first fit.

        While a refit runs this is still the previous fit (the editor keeps showing it).
        """
        return self._decomposition

    @property
    def fit_pending(self) -> bool:
        """True when the installed decomposition is not the one the state asks for."""
        return self.has_clips and self._decomposition_key != self._state.fit_key()

    @property
    def fit_at_hand(self) -> bool:
        """True when the fit the state asks for is cached though not installed: only in the
        middle of an edit (its events are emitted before the fit is installed, at its end)."""
        return self.fit_pending and self._state.fit_key() in self._fits

    @property
    def has_clips(self) -> bool:
        return self._state.path_a is not None and self._state.path_b is not None

    def motion(self, clip: Clip | Literal["c"]) -> Motion | None:
        """A clip as read from its file ("a", "b" or "c"), None when it is not open."""
        path = self._path(clip)
        return None if path is None else self._motions.get(path)

    def _path(self, clip: str, state: EditState | None = None) -> str | None:
        s = self._state if state is None else state
        return {"a": s.path_a, "b": s.path_b, "c": s.path_c}[clip]

    @property
    def frame(self) -> int:
        return self._frame

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def project_path(self) -> Path | None:
        return self._project_path

    @property
    def modified(self) -> bool:
        """True when there is work to lose: the state differs from its saved file or, in a
        session never saved, from the clips as they were opened."""
        return self._saved_state != self._state

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    # ------------------------------------------------------------------ state machinery
    def _commit(self, new: EditState) -> None:
        """Make ``new`` the state as one undoable edit."""
        self._settle_preview()
        if new == self._state:
            return
        self._undo.append(self._state)
        self._redo.clear()
        self._install(new)

    def _settle_preview(self) -> None:
        """Turn a pending slider drag into one undo entry (the state before the drag)."""
        anchor, self._preview_from = self._preview_from, None
        if anchor is not None and anchor != self._state:
            self._undo.append(anchor)
            self._redo.clear()
            self.events.emit("history", (self.can_undo, self.can_redo))

    def _install(self, new: EditState) -> None:
        """Replace the state (no history entry) and emit what changed."""
        old, self._state = self._state, new
        was_modified = self._saved_state != old
        changed = {f.name for f in fields(EditState) if getattr(old, f.name) != getattr(new, f.name)}
        if changed & {"path_a", "path_b", "path_c"}:
            self._motions_changed()
        if changed & {"path_a", "path_b"}:
            self.events.emit("clips", (new.path_a, new.path_b))
        if "path_c" in changed:
            self.events.emit("apply_to", new.path_c)
        if "fit" in changed:
            self.events.emit("fit", new.fit)
        for name in ("ticked", "merges", "amount", "joint_map"):
            if name in changed:
                self.events.emit(name, getattr(new, name))
        if "scales" in changed:
            self.events.emit("scales", self.scales)
        if changed & _TRANSFER_FIELDS:
            self.events.emit("transfer", new)
        if changed & _RESULT_FIELDS:
            self.events.emit("results")
        self.events.emit("history", (self.can_undo, self.can_redo))
        if was_modified != self.modified:
            self.events.emit("modified", self.modified)
        if old.fit_key() != new.fit_key():
            self._use_cached_fit()

    def _motions_changed(self) -> None:
        # Keep only the motions the state and the history refer to.
        keep = {p for s in (self._state, *self._undo, *self._redo) for p in (s.path_a, s.path_b, s.path_c)}
        self._motions = {p: m for p, m in self._motions.items() if p in keep}
        self._channels = {p: v for p, v in self._channels.items() if p in keep}
        self._at_rate = {k: m for k, m in self._at_rate.items() if k[0] in keep}
        self.set_frame(self._frame)

    def _use_cached_fit(self) -> None:
        """Install the state's decomposition from the cache, or announce that one is needed."""
        key = self._state.fit_key()
        if key in self._fits:
            self._fits.move_to_end(key)
            self._set_decomposition(self._fits[key], key, self._prepared.pop(key, None))
        elif self.has_clips:
            self.events.emit("fit_needed", self.fit_request())

    def _set_decomposition(self, decomp, key: tuple | None, prepared: dict | None = None) -> None:
        self._decomposition, self._decomposition_key = decomp, key
        self._live.clear()
        self._live.update(prepared or {})
        self.events.emit("decomposition", decomp)
        self.events.emit("results")
        self.set_frame(self._frame)
        if decomp is not None:
            self._drop_missing_components(int(decomp.n_components_))
        if decomp is not None and self._state.ticked is None:
            # Complete the edit that asked for this fit rather than add one: undo steps over
            # both at once, and a session that was saved stays unmodified.
            self._amend(replace(self._state, ticked=tuple(int(i) for i in decomp.suggested_)))

    def _drop_missing_components(self, k: int) -> None:
        """Ticks, merges and scales of components a fit does not have (a session whose k
        came from a variance target, or was clipped to the data's rank) are dropped, and said."""
        new, note = _within_components(self._state, k)
        if note:
            self.open_notes.append(note)
            self._amend(new)

    def _amend(self, new: EditState) -> None:
        was_saved = self._saved_state == self._state
        if was_saved:
            self._saved_state = new
        self._install(new)

    # ------------------------------------------------------------------ undo / redo
    def undo(self) -> bool:
        """Go back one edit; False when there is nothing to undo."""
        self._settle_preview()
        if not self._undo:
            return False
        self._redo.append(self._state)
        self._install(self._undo.pop())
        return True

    def redo(self) -> bool:
        """Re-apply the last undone edit; False when there is nothing to redo."""
        self._settle_preview()
        if not self._redo:
            return False
        self._undo.append(self._state)
        self._install(self._redo.pop())
        return True

    def undo_description(self) -> str:
        """What :meth:`undo` would undo, in words ("amount change"); "" when nothing."""
        anchor = (
            self._preview_from
            if self._preview_from is not None and self._preview_from != self._state
            else None
        )
        before = anchor if anchor is not None else (self._undo[-1] if self._undo else None)
        return "" if before is None else describe_edit(before, self._state)

    def redo_description(self) -> str:
        """What :meth:`redo` would redo, in words; "" when nothing."""
        return describe_edit(self._state, self._redo[-1]) if self._redo else ""

    # ------------------------------------------------------------------ clips
    def _load(self, path: str | os.PathLike) -> str:
        """Read a clip (cached by its absolute path); returns that path."""
        key = clip_key(path)
        if key not in self._motions:
            self._remember_clip(key, read_clip(self._io, key))
        return key

    def _remember_clip(self, key: str, clip: tuple[Motion, np.ndarray | None]) -> None:
        """Keep a clip read elsewhere (a worker): ``(motion, the file's channel values)``."""
        motion, values = clip
        if key not in self._motions:
            self._motions[key] = motion
            if values is not None:
                self._channels[key] = values

    def read_job(self, paths: Sequence[str | os.PathLike]) -> Callable[[], dict] | None:
        """Reading the clips of ``paths`` not read yet, to run in a worker (a long take reads
        for seconds); None when every one is read. Hand what it returns to
        :meth:`remember_clips`; it raises, naming the file and line, on a bad one."""
        todo = [k for k in dict.fromkeys(clip_key(p) for p in paths) if k not in self._motions]
        if not todo:
            return None
        io = self._io
        return lambda: {key: read_clip(io, key) for key in todo}

    def remember_clips(self, clips: dict[str, tuple[Motion, np.ndarray | None]]) -> None:
        """Keep clips a :meth:`read_job` read: the next :meth:`check_clips` finds them."""
        for key, clip in clips.items():
            self._remember_clip(key, clip)

    def known_clips(self) -> dict[str, tuple[Motion, np.ndarray | None]]:
        """The clips read so far, ``{path: (motion, channel values)}``: a snapshot a worker may
        take so it reads no file twice (the motions are never changed in place)."""
        return {p: (m, self._channels.get(p)) for p, m in self._motions.items()}

    def _with_clips(self, path_a: str | os.PathLike | None, path_b: str | os.PathLike | None) -> EditState:
        """The state that opening these clips gives (reads them; changes nothing else)."""
        a = self._load(path_a) if path_a is not None else self._state.path_a
        b = self._load(path_b) if path_b is not None else self._state.path_b
        dof = self._state.warp_dof
        if dof != "auto" and dof not in self._shared_dofs(a, b):
            dof = "auto"
        # The mapping table's pairs name the old clips' joints: a new clip starts automatic.
        joint_map = self._state.joint_map if (a, b) == (self._state.path_a, self._state.path_b) else ()
        return replace(
            self._state,
            path_a=a,
            path_b=b,
            ticked=None,
            merges=(),
            scales=(),
            warp_dof=dof,
            joint_map=joint_map,
            path_c=self._c_on_rig_of(a),
        )

    def _c_on_rig_of(self, path_a: str | None) -> str | None:
        """Clip C where it is on clip A's skeleton (new clips keep it), else None."""
        c = self._state.path_c
        if c is None or path_a is None or self._rig_problem(path_a, c) is not None:
            return None
        return c

    def _rig_problem(self, path_a: str, path_c: str) -> str | None:
        """Why clip C cannot take clip A's decomposition (another skeleton), or None."""
        return _rig_problem_of(self._motions[path_a], self._motions[path_c])

    def check_clips(
        self, path_a: str | os.PathLike | None = None, path_b: str | os.PathLike | None = None
    ) -> FitRequest | None:
        """What opening these clips would have to fit, without opening them.

        Reads the files (a bad file raises, naming it); the session's state does not change.
        Returns the :class:`FitRequest` of the state :meth:`open_clips` would make, or None
        when that fit is cached already (or the state would still lack a clip). An editor
        fits it in a worker, hands it to :meth:`cache_fit` and then calls
        :meth:`open_clips`, so a pair that cannot be decomposed is refused with the session
        exactly as it was.
        """
        state = self._with_clips(path_a, path_b)
        if state.path_a is None or state.path_b is None or state.fit_key() in self._fits:
            return None
        motion_a, motion_b = self._motions[state.path_a], self._motions[state.path_b]
        return FitRequest(state.fit_key(), motion_a, motion_b, state.fit, state)

    def cache_fit(self, decomp, request: FitRequest, prepared: dict | None = None) -> None:
        """Keep a fit (and the transfers built for it) for a state that is not the session's
        yet: the next state asking for it installs it without a refit."""
        self._fits[request.key] = decomp
        self._fits.move_to_end(request.key)
        while len(self._fits) > _FIT_CACHE:
            self._fits.popitem(last=False)
        if prepared:
            self._prepared[request.key] = prepared

    def forget_unused_clips(self) -> None:
        """Drop clips read for a check that was refused (they hold memory, a long take GBs)."""
        self._motions_changed()

    def open_clips(
        self,
        path_a: str | os.PathLike | None = None,
        path_b: str | os.PathLike | None = None,
        *,
        new_session: bool = False,
    ) -> None:
        """Load clip A and/or clip B (one undoable edit). Raises before changing anything.

        A new pair of clips keeps the decomposition parameters and the transfer settings;
        ticks, merges and scales start afresh (they referred to the old components).
        ``new_session`` makes it a new, untitled session instead: no project file (so
        *Save* asks for a name and never overwrites the old project with unrelated clips)
        and no undo history.
        """
        new = self._with_clips(path_a, path_b)
        if new_session:
            self._preview_from = None
            self._undo.clear()
            self._redo.clear()
            self.detach_project()
            self._install(new)
        else:
            self._commit(new)
        if self._project_path is None:
            self._mark_clean()  # a session that was never saved starts afresh from its clips
        if new_session:
            self.events.emit("history", (self.can_undo, self.can_redo))

    def detach_project(self) -> None:
        """Forget the project file (the next *Save* asks for a name); the work stays as it is.

        Opening unrelated clips does this first, so saving never writes them over the
        project they have nothing to do with.
        """
        if self._project_path is not None:
            self._project_path = None
            self.events.emit("project", None)

    def _mark_clean(self) -> None:
        if self._saved_state != self._state:
            self._saved_state = self._state
            self.events.emit("modified", False)

    def _shared_dofs(self, a: str | None, b: str | None) -> set[str]:
        from stylecomp.core.dtw import warp_dof_names

        motions = [self._motions[p] for p in (a, b) if p in self._motions]
        if len(motions) == 2 and not motions[0].skeleton.same_joints(motions[1].skeleton):
            motions = motions[:1]  # B is put onto A's skeleton: the clips are aligned on A's DOFs
        names = [set(warp_dof_names(m)) for m in motions]
        return set.intersection(*names) if names else set()

    def swap_clips(self) -> None:
        """Make clip A clip B and vice versa (a new decomposition); clip C stays where it is
        on the new clip A's skeleton."""
        s = self._state
        self._commit(
            replace(
                s,
                path_a=s.path_b,
                path_b=s.path_a,
                ticked=None,
                merges=(),
                scales=(),
                joint_map=(),
                path_c=self._c_on_rig_of(s.path_b),
            )
        )

    # ------------------------------------------------------------------ clip C, "apply to"
    def clip_c_state(self, path: str | os.PathLike | None) -> EditState:
        """The state that setting clip C to ``path`` (None clears it) gives, without setting it.

        Reads the file (a bad one raises, naming it) and refuses a clip on another skeleton
        than clip A's: the decomposition of A and B is applied to it, joint for joint. The
        session's state does not change (a clip refused here is forgotten at once; one
        refused later, by a failed build, by :meth:`forget_unused_clips`).
        """
        if path is None:
            return replace(self._state, path_c=None)
        a = self._state.path_a
        if a is None or a not in self._motions:
            raise StylecompError("open clips A and B before choosing a clip to apply their style to")
        c = self._load(path)
        problem = self._rig_problem(a, c)
        if problem is not None:
            self.forget_unused_clips()  # a refused clip holds no memory
            raise StylecompError(
                f"{Path(c).name}: is not on clip A's skeleton ({Path(a).name}), so A to B's "
                f"style cannot be applied to it: {problem}"
            )
        return replace(self._state, path_c=c)

    def set_clip_c(self, path: str | os.PathLike | None) -> None:
        """Set clip C ("apply to"), or clear it with None (one undoable edit).

        Raises before changing anything (see :meth:`clip_c_state`).
        """
        self._commit(self.clip_c_state(path))

    def clip_c_job(self, path: str | os.PathLike) -> Callable[[], ClipCLoad]:
        """Choosing clip C, to run in a worker before anything changes: read the file, check
        it is on clip A's skeleton, put it at the fit's frame rate (a long take resamples for
        seconds) and build its transfer. Pure: what it needs of the session is taken now. Hand
        what it returns to :meth:`install_clip_c`; it raises, naming the file, when the clip
        cannot be clip C.

        Raises
        ------
        StylecompError
            At once, when clips A and B are not open.
        """
        a = self._state.path_a
        if a is None or a not in self._motions:
            raise StylecompError("open clips A and B before choosing a clip to apply their style to")
        key = clip_key(path)
        known, motion_a, io = self.known_clips().get(key), self._motions[a], self._io
        state = replace(self._state, path_c=key)
        decomp = self._decomposition if not self.fit_pending else None
        fit_key, ticked = self._decomposition_key, state.ticked or ()
        at_rate = self._at_rate.get((key, float(decomp.motion_a_.fps))) if decomp is not None else None

        def job() -> ClipCLoad:
            clip = known if known is not None else read_clip(io, key)
            problem = _rig_problem_of(motion_a, clip[0])
            if problem is not None:
                raise StylecompError(
                    f"{Path(key).name}: is not on clip A's skeleton ({Path(a).name}), so A to B's "
                    f"style cannot be applied to it: {problem}"
                )
            load = ClipCLoad(key, clip)
            if decomp is None:
                return load  # its transfer is built with the others once the fit is there
            fps = float(decomp.motion_a_.fps)
            motion = at_rate if at_rate is not None else _at_rate(clip[0], fps)
            if motion is not clip[0]:
                load.at_rate = ((key, fps), motion)
            if ticked:
                load.lives[_live_key(fit_key, APPLY, state, ticked)] = _build_live(
                    decomp, APPLY, state, ticked, motion, float(clip[0].fps)
                )
            return load

        return job

    def install_clip_c(self, load: ClipCLoad) -> None:
        """Make a clip C that :meth:`clip_c_job` read and built clip C (one undoable edit)."""
        self._remember_clip(load.path, load.clip)
        if load.at_rate is not None:
            self._at_rate[load.at_rate[0]] = load.at_rate[1]
        for key, live in load.lives.items():
            self.install_live(key, live)
        self.set_clip_c(load.path)

    def warp_dof_names(self) -> list[str]:
        """Every DOF both clips have (for the warp DOF chooser), in clip A's order."""
        from stylecomp.core.dtw import warp_dof_names

        a = self.motion("a")
        if a is None or self.motion("b") is None:
            return []
        shared = self._shared_dofs(self._state.path_a, self._state.path_b)
        return [n for n in warp_dof_names(a) if n in shared]

    # ------------------------------------------------------------------ fitting
    def set_fit_params(self, **changes: Any) -> None:
        """Change k, the variance target, the representation or the seed (one edit).

        ``n_components=None`` with a ``variance`` selects components by variance. The new
        fit's ticks default to its suggested style components once it is installed.
        """
        fit = replace(self._state.fit, **changes)
        if fit == self._state.fit:
            return
        self._commit(replace(self._state, fit=fit, ticked=None, merges=(), scales=()))

    def next_seed(self) -> None:
        """Rerun the decomposition from another initial guess (paper section 4.3)."""
        self.set_fit_params(seed=self._state.fit.seed + 1)

    def fit_request(self) -> FitRequest:
        """What the state asks to fit; build it on the GUI thread, fit it anywhere."""
        a, b = self.motion("a"), self.motion("b")
        if a is None or b is None:
            raise StylecompError("open two clips before decomposing")
        return FitRequest(self._state.fit_key(), a, b, self._state.fit, self._state)

    @staticmethod
    def compute_decomposition(request: FitRequest):
        """Fit a :class:`StyleDecomposition` for ``request``. Pure: touches no session state.

        Each clip's up axis is the state's choice, or found from its body ("auto"). Clip B on
        another skeleton or up axis than A's (or with the mapping table's pairs) is put onto
        A's first, as ``stylecomp transfer`` does; the decomposition then holds the
        retargeting as ``retarget_`` (a :class:`~stylecomp.retarget.solve.Retargeted`, or None
        when B was used as it is).
        """
        with _ONE_FIT_AT_A_TIME:
            return EditSession._decompose(request)

    @staticmethod
    def _decompose(request: FitRequest):
        from stylecomp.core.decompose import StyleDecomposition
        from stylecomp.retarget.solve import style_onto_base
        from stylecomp.retarget.up import resolve_up

        p = request.params
        a, b = request.motion_a, request.motion_b
        up_a, up_b = resolve_up(p.up, a), resolve_up(p.up, b)
        pairs = dict(request.state.joint_map) or None
        b, retargeted = style_onto_base(a, b, up_a, up_b, pairs=pairs)
        model = StyleDecomposition(
            n_components=p.n_components,
            variance=p.variance,
            representation=p.representation,
            seed=p.seed,
            up=cast(Up, up_a),  # resolve_up gives one of the three axes
        )
        decomp = model.fit(a, b)
        decomp.retarget_ = retargeted
        return decomp

    @staticmethod
    def prepare_results(request: FitRequest, decomp) -> dict:
        """Build the transfers a new fit will show first (its suggested components), so the
        worker that fitted it does this too and the GUI thread only installs them. Pure."""
        state = request.state
        ticked = tuple(int(i) for i in (decomp.suggested_ if state.ticked is None else state.ticked))
        names = [n for n in _result_names(state) if n in TRANSFERS] if ticked else []
        # Clip C's result is built afterwards, by the editor's live_jobs (it needs C's motion).
        return {
            _live_key(request.key, n, state, ticked): _build_live(decomp, n, state, ticked) for n in names
        }

    def apply_decomposition(
        self, decomp, request: FitRequest | None = None, prepared: dict | None = None
    ) -> bool:
        """Install a fitted decomposition (GUI thread). Returns False if it is stale.

        A fit for parameters the state no longer asks for (the user changed them while it
        ran) is cached for undo but not shown. ``prepared`` holds transfers built for it by
        :meth:`prepare_results`.
        """
        key = self._state.fit_key() if request is None else request.key
        self._fits[key] = decomp
        self._fits.move_to_end(key)
        while len(self._fits) > _FIT_CACHE:
            self._fits.popitem(last=False)
        if key != self._state.fit_key():
            return False
        self._set_decomposition(decomp, key, prepared)
        return True

    def abandon_fit(self, request: FitRequest) -> bool:
        """A fit failed: go back to the last state whose fit was not that one.

        The edits that asked for the failed fit leave the history (redo cannot bring them
        back: they cannot be shown), so the controls, the viewports and the exports all show
        the decomposition on screen again. Returns False when there is no such state (the
        session's very first fit), and changes nothing then.
        """
        if self._state.fit_key() != request.key:
            return False  # the user has moved on already
        steps = 0
        while steps < len(self._undo) and self._undo[-1 - steps].fit_key() == request.key:
            steps += 1
        if steps == len(self._undo):
            return False
        self._settle_preview()
        target = self._undo[-1 - steps]
        del self._undo[len(self._undo) - 1 - steps :]
        self._install(target)
        return True

    def abandon_edit(self, state: EditState) -> bool:
        """A result for ``state`` cannot be built (a warp DOF that never moves in the base, a
        clip C whose steps cannot be found): go back to the state before the edit that asked
        for it, which leaves the history (it cannot be shown). Returns False, changing
        nothing, when the user has moved on already or there is no edit to go back from."""
        if self._state != state or not self._undo:
            return False
        self._settle_preview()
        if not self._undo:
            return False
        self._install(self._undo.pop())
        return True

    def refit(self):
        """Fit the state's decomposition now, on this thread, and install it."""
        request = self.fit_request()
        decomp = self._fits.get(request.key)
        if decomp is None:
            decomp = self.compute_decomposition(request)
        self.apply_decomposition(decomp, request)
        return decomp

    # ------------------------------------------------------------------ components
    def _check_components(self, components: Sequence[int]) -> tuple[int, ...]:
        if self.fit_pending or self._decomposition is None:
            raise StylecompError("wait for the decomposition to finish")
        k = self.num_components
        out = tuple(sorted({int(i) for i in components}))
        bad = [i for i in out if not 0 <= i < k]
        if bad:
            raise StylecompError(f"no component {bad[0] + 1}: the decomposition has {k}")
        return out

    @property
    def num_components(self) -> int:
        return 0 if self._decomposition is None else int(self._decomposition.n_components_)

    def set_ticked(self, components: Sequence[int]) -> None:
        """Choose the style components to transfer (indices from 0)."""
        self._commit(replace(self._state, ticked=self._check_components(components)))

    @property
    def ticked(self) -> tuple[int, ...]:
        """The ticked components (empty while a new fit's suggestion is pending)."""
        return self._state.ticked or ()

    def tick(self, component: int, on: bool = True) -> None:
        """Tick or untick one component."""
        ticked = set(self.ticked)
        ticked = ticked | {component} if on else ticked - {component}
        self.set_ticked(sorted(ticked))

    def merge_ticked(self) -> tuple[int, ...]:
        """Add a merged view of the ticked components (paper eq. 4); returns the merge."""
        if len(self.ticked) < 2:
            raise StylecompError("tick two or more components to merge them")
        merge = self.ticked
        if merge not in self._state.merges:
            self._commit(replace(self._state, merges=self._state.merges + (merge,)))
        return merge

    def remove_merge(self, merge: Sequence[int]) -> None:
        merge = tuple(sorted(merge))
        self._commit(replace(self._state, merges=tuple(m for m in self._state.merges if m != merge)))

    # ------------------------------------------------------------------ transfer settings
    def set_warp_dof(self, dof: str) -> None:
        """The DOF the clips are aligned on: "auto" or a name from :meth:`warp_dof_names`."""
        dof = dof.strip() or "auto"
        if (
            dof != "auto"
            and self.has_clips
            and dof not in self._shared_dofs(self._state.path_a, self._state.path_b)
        ):
            raise StylecompError(f"no degree of freedom {dof!r} in both clips")
        self._commit(replace(self._state, warp_dof=dof))

    def set_direction(self, direction: SessionDirection) -> None:
        """Which clip gets the other's style: "a_gets_b", "b_gets_a" or "both"."""
        if direction not in get_args(SessionDirection):
            raise StylecompError(f"unknown direction {direction!r}")
        self._commit(replace(self._state, direction=direction))

    def preview_amount(self, amount: float) -> None:
        """Move the amount slider during a drag: shown at once, one undo entry per drag."""
        if self._preview_from is None:
            self._preview_from = self._state
        self._install(replace(self._state, amount=float(amount)))

    def set_amount(self, amount: float) -> None:
        """Settle the amount (typed, or the slider released) as one undoable edit."""
        if self._preview_from is None:
            self._commit(replace(self._state, amount=float(amount)))
            return
        self._install(replace(self._state, amount=float(amount)))
        self._settle_preview()

    def set_cutoff(self, cutoff_hz: float | None) -> None:
        """Low-pass cutoff of the transferred change in Hz; None or 0 switches it off."""
        cutoff = None if not cutoff_hz else float(cutoff_hz)
        if cutoff is not None and cutoff < 0:
            raise StylecompError(f"cutoff must be positive, got {cutoff_hz}")
        self._commit(replace(self._state, cutoff_hz=cutoff))

    def set_keep_feet(self, keep: bool) -> None:
        """Keep the base's foot contacts in the result."""
        self._commit(replace(self._state, keep_feet=bool(keep)))

    def set_mask(self, mask: Sequence[str] | None) -> None:
        """Joints whose subtrees get the style, a preset ``["upper"]``/``["lower"]``, or None."""
        mask = None if not mask else tuple(mask)
        motion = self.motion("a")
        if mask and motion is not None:
            bad = [m for m in mask if m not in MASK_PRESETS and m not in motion.skeleton]
            if bad:
                raise StylecompError(f"no joint named {bad[0]!r} in clip A")
        self._commit(replace(self._state, mask=mask))

    def set_scale(self, clip: Clip, component: int, factor: float) -> None:
        """Scale a component within its own clip (1 = unchanged, 0 = removed, 2 = doubled)."""
        if clip not in ("a", "b"):
            raise StylecompError(f"clip must be 'a' or 'b', got {clip!r}")
        (component,) = self._check_components([component])
        rest = tuple(s for s in self._state.scales if (s[0], s[1]) != (clip, component))
        entry = () if float(factor) == 1.0 else ((clip, component, float(factor)),)
        self._commit(replace(self._state, scales=tuple(sorted(rest + entry))))

    @property
    def scales(self) -> dict[tuple[Clip, int], float]:
        """Factors other than 1, keyed by ``(clip, component)``."""
        return {(c, i): s for c, i, s in self._state.scales}

    # ------------------------------------------------------------------ results
    def result_names(self) -> list[ResultName]:
        """The results the state produces: one per transfer direction, one per scaled component."""
        return _result_names(self._state)

    @staticmethod
    def result_timing(name: ResultName) -> Clip | Literal["c"]:
        """Whose frames a result has: a transfer keeps its base's timing, a scale its clip's,
        clip C's result clip C's."""
        if name in TRANSFERS:
            return "a" if name == "a_gets_b" else "b"
        if name == APPLY:
            return "c"
        return _scaled(name)[0]

    def result_amount(self, name: ResultName) -> float:
        """The slider amount of a transfer (clip C's result included), or the factor of a
        scaled component."""
        if _takes_ticks(name):
            return self._state.amount
        return self.scales.get(_scaled(name), 1.0)

    def transfer_settings(
        self, direction: str, components: Sequence[int] | None = None, amount: float | None = None
    ):
        """The :class:`TransferSettings` of the current state for ``direction``."""
        ticked = self.ticked if components is None else components
        return _settings(
            self._state,
            direction,
            ticked,
            self._state.amount if amount is None else amount,
            self._decomposition,
        )

    def live(self, name: ResultName, build: bool = True):
        """The :class:`LiveTransfer` (or :class:`LiveScale`) behind a result, built once per settings change.

        None before a decomposition, while a refit is pending, or for a transfer while no
        component is ticked; with ``build=False`` also while it is not built yet (an editor
        builds it in a worker: :meth:`live_jobs`). The amount is not part of the key: a
        slider move only evaluates the cached object.
        """
        if self._decomposition is None or self.fit_pending or (_takes_ticks(name) and not self.ticked):
            return None
        if name == APPLY and self._state.path_c is None:
            return None
        key = _live_key(self._decomposition_key, name, self._state, self.ticked)
        if key not in self._live:
            if not build:
                return None
            self.install_live(
                key,
                _build_live(
                    self._decomposition,
                    name,
                    self._state,
                    self.ticked,
                    self._clip_c_at_rate(),
                    self._clip_c_fps(),
                ),
            )
        self._live.move_to_end(key)
        return self._live[key]

    def live_pending(self, name: ResultName) -> bool:
        """True when the result needs a LiveTransfer/LiveScale that is not built yet."""
        return self.live(name, build=False) is None and self.live_jobs([name]) != {}

    def live_jobs(
        self, names: Sequence[ResultName] | None = None, state: EditState | None = None
    ) -> dict[tuple, Callable[[], Any]]:
        """The results' transfers still to build, as ``{key: build}``; ``build()`` is pure and
        may run in a worker, and :meth:`install_live` takes what it returns. ``state`` asks for
        another state's (one with the same fit: :meth:`clip_c_state`'s, checked before it is set)."""
        state = self._state if state is None else state
        if self._decomposition is None or (self.has_clips and self._decomposition_key != state.fit_key()):
            return {}
        decomp, ticked = self._decomposition, state.ticked or ()
        own = self._motions.get(state.path_c or "")
        # Clip C at the fit's rate as far as it is known: resampling a long take takes seconds,
        # so a job that needs it resamples it in the worker (install_live keeps it).
        known = self._clip_c_at_rate(state, build=False)
        jobs = {}
        for name in _result_names(state) if names is None else names:
            if (_takes_ticks(name) and not ticked) or (name == APPLY and own is None):
                continue
            key = _live_key(self._decomposition_key, name, state, ticked)
            if key not in self._live:
                jobs[key] = lambda n=name: _build_live(
                    decomp,
                    n,
                    state,
                    ticked,
                    None if n != APPLY else known or _at_rate(own, float(decomp.motion_a_.fps)),
                    None if own is None else float(own.fps),
                )
        return jobs

    def _clip_c_fps(self, state: EditState | None = None) -> float | None:
        """The frame rate clip C's file has (None without one)."""
        motion = self._motions.get((self._state if state is None else state).path_c or "")
        return None if motion is None else float(motion.fps)

    def _clip_c_at_rate(self, state: EditState | None = None, build: bool = True) -> Motion | None:
        """Clip C at the decomposition's frame rate (resampled once where it differs), or None.

        ``build=False``: None where it would have to be resampled first (the GUI thread's
        frame arithmetic must not resample a long take; a worker does, :meth:`live_jobs`)."""
        path = (self._state if state is None else state).path_c
        d = self._decomposition
        if path is None or path not in self._motions:
            return None
        motion = self._motions[path]
        if d is None or abs(motion.fps - d.motion_a_.fps) <= 1e-3 * d.motion_a_.fps:
            return motion
        key = (path, float(d.motion_a_.fps))
        if key not in self._at_rate:
            if not build:
                return None
            self._at_rate[key] = _at_rate(motion, float(d.motion_a_.fps))
        return self._at_rate[key]

    def install_live(self, key: tuple, live) -> None:
        """Keep a result's transfer built elsewhere (a worker); the results then use it.

        Clip C's (a :class:`LiveApply`) brings clip C at the fit's rate with it (its
        ``base``), so the GUI thread never resamples it."""
        if key[1] == APPLY and key[-1] is not None and hasattr(live, "base"):
            fps = float(live.neutral.fps)
            if abs(live.base.fps - fps) <= 1e-3 * fps and live.base is not self._motions.get(key[-1]):
                self._at_rate.setdefault((key[-1], fps), live.base)
        self._live[key] = live
        self._live.move_to_end(key)
        while len(self._live) > _LIVE_CACHE:
            self._live.popitem(last=False)

    def base_motion(self, clip: Clip | Literal["c"]) -> Motion:
        """Clip A, B or C as the decomposition sees it (B and C resampled to A's rate if needed)."""
        d = self._decomposition
        if clip == "c":
            motion = self._clip_c_at_rate()
            if motion is None:
                raise StylecompError("no clip C is chosen to apply the style to")
            return motion
        if d is not None:
            return d.motion_a_ if clip == "a" else d.motion_b_
        motion = self.motion(clip)
        if motion is None:
            raise StylecompError(f"no clip {clip.upper()} is open")
        return motion

    @property
    def retargeted(self):
        """The installed fit's retargeting of clip B onto A's skeleton
        (:class:`~stylecomp.retarget.solve.Retargeted`), or None when B is on A's skeleton."""
        return getattr(self._decomposition, "retarget_", None)

    def retarget_lines(self) -> list[str]:
        """What the retargeting mapped and how well B's copy follows B, in lines (empty when
        B was used as it is): the command line's ``stylecomp transfer`` prints the same."""
        r = self.retargeted
        if r is None:
            return []
        return r.describe(Path(self._state.path_b or "B").name, Path(self._state.path_a or "A").name)

    def clip_motion(self, clip: Clip) -> Motion:
        """Clip A or B as its own viewport shows it: on its own skeleton, at the
        decomposition's frame rate (so it plays in step with the joined timeline).

        The same as :meth:`base_motion` but for a clip B that was put onto A's skeleton: the
        decomposition and the results use that copy, B's tile shows B as it is.
        """
        d = self._decomposition
        if clip == "a" or self.retargeted is None:
            return self.base_motion(clip)
        if self._own_b is None or self._own_b[0] is not d:
            from stylecomp.core.resample import resample, resample_to_length

            own, used = self.motion("b"), self.base_motion("b")
            if own is not None and own.num_frames != used.num_frames:
                own = resample(own, used.fps)
                if own.num_frames != used.num_frames:
                    own = resample_to_length(own, used.num_frames)
            self._own_b = (d, own if own is not None else used)
        return self._own_b[1]

    def clip_up(self, clip: Clip) -> str:
        """The up axis of clip ``clip`` as its viewport shows it (:meth:`clip_motion`).

        The installed fit's (A's axis, and B's when B was put onto A's skeleton); before a fit,
        the state's choice or the axis found from the clip's body.
        """
        d = self._decomposition
        if d is not None:
            r = self.retargeted
            return r.source_up if clip == "b" and r is not None else getattr(d, "up", "y")
        motion = self.motion(clip)
        if motion is None:
            return "y"
        path = self._state.path_a if clip == "a" else self._state.path_b
        key = (path, self._state.fit.up)
        if key not in self._ups:
            from stylecomp.retarget.up import resolve_up

            self._ups[key] = resolve_up(self._state.fit.up, motion)
        return self._ups[key]

    def joint_mapping(self, automatic: bool = False):
        """The map from A's points to B's that the next fit uses: the automatic one, with
        the mapping table's pairs over it (a :class:`~stylecomp.retarget.mapping.JointMap`);
        with ``automatic``, without them.

        Raises
        ------
        StylecompError
            Without two clips, or when a pair names a joint a clip lacks.
        """
        from stylecomp.retarget.mapping import auto_map, override

        a, b = self.motion("a"), self.motion("b")
        if a is None or b is None:
            raise StylecompError("open two clips to map B's joints onto A's")
        up = self._state.fit.up
        from stylecomp.retarget.up import resolve_up

        jmap = auto_map(a, b, resolve_up(up, a), resolve_up(up, b))
        if self._state.joint_map and not automatic:
            jmap = override(jmap, dict(self._state.joint_map), "the joint mapping", how="mapping table")
        return jmap

    def set_joint_map(self, pairs: dict[str, str | None] | Sequence[tuple[str, str | None]]) -> None:
        """Replace the mapping table's pairs (A's point -> B's point or None), one edit; the
        next fit puts B onto A's skeleton with them. Empty: the automatic map.

        Pairs equal to the automatic map's are dropped, so the table holds only what the
        user changed. Raises, changing nothing, when a pair names a point a clip lacks.
        """
        from stylecomp.retarget.mapping import override

        pairs = dict(pairs)
        auto = self.joint_mapping(automatic=True)
        override(auto, pairs, "the joint mapping")  # names checked before anything changes
        changed = tuple(sorted((k, v) for k, v in pairs.items() if auto.pairs.get(k) != v))
        if changed != self._state.joint_map:
            self._commit(replace(self._state, joint_map=changed, ticked=None, merges=(), scales=()))

    def load_joint_map(self, path: str | os.PathLike) -> None:
        """Take the pairs of a joint map file (``stylecomp map -o``'s format) as the mapping
        table's (one edit); the file's pairs are checked against the clips' joints."""
        from stylecomp.retarget.mapping import load_map

        jmap = load_map(os.fspath(path), self.joint_mapping())
        self.set_joint_map(jmap.pairs)

    def save_joint_map(self, path: str | os.PathLike) -> Path:
        """Write the map the next fit uses as a joint map file (what ``stylecomp map -o``
        writes, which ``stylecomp transfer --map`` reads), atomically."""
        from stylecomp.retarget.mapping import map_text

        path = Path(path).expanduser()
        if self.is_source(path):
            raise StylecompError(f"{path}: is a source clip; save the joint map under another name")
        a, b = self._state.path_a, self._state.path_b
        if a is None or b is None:
            raise StylecompError("open two clips before saving their joint map")
        text = map_text(self.joint_mapping(), Path(a).name, Path(b).name)
        write_text_atomic(path, text)
        return path

    def result_motion(self, name: ResultName, amount: float | None = None) -> Motion:
        """The post-processed result as a motion on the base clip's skeleton.

        ``amount`` overrides the slider (a transfer) or the factor (a scaled component).
        """
        live = self.live(name)
        if live is None:  # nothing ticked: the transfer leaves the base as it was
            return self.base_motion(self.result_timing(name))
        return live.evaluate(self.result_amount(name) if amount is None else amount)

    def result_points(self, name: ResultName, amount: float | None = None, frames=None) -> np.ndarray:
        """World points (joints then End Sites) of a result for drawing, shape (F, P, 3).

        ``frames`` (indices on the result's own timeline) asks for those frames only, shape
        (len(frames), P, 3), with the same values: what a slider move needs first.
        """
        live = self.live(name)
        if live is None:
            base = self.base_motion(self.result_timing(name))
            return world_positions(
                base if frames is None else base[np.asarray(frames, dtype=np.intp)], end_sites=True
            )
        return live.points(self.result_amount(name) if amount is None else amount, frames=frames)

    def result_report(self, name: ResultName) -> dict | None:
        """The quality report of a result (None while it is the base unchanged)."""
        live = self.live(name)
        return None if live is None else live.result(self.result_amount(name)).report

    def report_job(self, name: ResultName) -> tuple[tuple, Callable[[], dict]] | None:
        """The quality report of a result as the session has it now, to compute anywhere (a
        worker): ``(what, job)``, ``what`` naming the transfer and the amount it is for
        (compare it with a later call's to know whether the report still holds). None where
        there is no report to make now: nothing ticked, a refit pending or the result's
        transfer not built yet."""
        if self.fit_pending:
            return None
        live = self.live(name, build=False)
        if live is None:
            return None
        amount = self.result_amount(name)
        return (name, live, amount), lambda: live.result(amount).report

    def component_points(self, components: Sequence[int]) -> np.ndarray:
        """Reconstruction of the joined clip from ``components`` (eq. 3/4), (Fa + Fb, P, 3)."""
        if self._decomposition is None:
            raise StylecompError("decompose the clips first")
        return self._decomposition.component_points(list(components), clip="ab")

    # ------------------------------------------------------------------ timeline
    @property
    def clip_frames(self) -> tuple[int, int]:
        """Frames of clip A and clip B on the joined timeline (B at A's rate once fitted)."""
        try:
            return self.base_motion("a").num_frames, self.base_motion("b").num_frames
        except StylecompError:
            return 0, 0

    @property
    def num_frames(self) -> int:
        """Length of the joined timeline (A then B), which the component viewports play."""
        return sum(self.clip_frames)

    def local_frame(self, timing: Literal["a", "b", "ab", "c"], frame: int | None = None) -> int:
        """The frame a viewport with ``timing`` shows at joined frame ``frame``.

        The joined viewports play ``frame`` itself. During A's half, clip A (and results with
        A's timing) play in step with it and clip B loops; during B's half the other way round.
        Clip C's result loops on its own frames throughout.
        """
        t = self._frame if frame is None else frame
        fa, fb = self.clip_frames
        if timing == "c":
            motion = self._clip_c_at_rate(build=False)  # not resampled here: on the GUI thread
            return t % motion.num_frames if motion is not None and motion.num_frames else t
        if timing == "ab" or fa == 0 or fb == 0:
            return t
        return t % fa if timing == "a" else (t - fa) % fb

    def half(self, frame: int | None = None) -> Clip:
        """Which clip's half of the joined timeline ``frame`` lies in."""
        return "a" if (self._frame if frame is None else frame) < self.clip_frames[0] else "b"

    def set_frame(self, frame: int) -> None:
        """Move the current frame (clamped to the joined timeline)."""
        frame = int(np.clip(int(frame), 0, max(self.num_frames - 1, 0)))
        if frame != self._frame:
            self._frame = frame
            self.events.emit("frame", frame)

    def step(self, frames: int = 1, loop: bool = True) -> None:
        """Advance by ``frames`` (negative goes back); wraps when ``loop``, else stops at the end."""
        n = self.num_frames
        if n == 0:
            return
        target = self._frame + int(frames)
        if loop:
            target %= n
        elif not 0 <= target < n:
            self.set_playing(False)
        self.set_frame(target)

    def set_playing(self, playing: bool) -> None:
        if bool(playing) != self._playing:
            self._playing = bool(playing)
            self.events.emit("playing", self._playing)

    # ------------------------------------------------------------------ export
    def export(self, name: ResultName, path: str | os.PathLike, *, allow_source: bool = False) -> Path:
        """Write one result as BVH (atomically, by ``ClipIO.save_motion``).

        Refuses to write over clip A or B unless ``allow_source`` (the user confirmed).
        """
        return self.export_job(name, path, allow_source=allow_source)()

    def export_job(
        self, name: ResultName, path: str | os.PathLike, *, allow_source: bool = False
    ) -> Callable[[], Path]:
        """Check an export now and take what it writes as the session has it now; return the
        evaluation and the file write, which may run in a worker.

        The snapshot is the result's transfer (built or, where it is not yet, its build), its
        amount or factor, and the base file's values and reference pose: edits made while the
        job runs change nothing it writes. Nothing of the session is read when it runs.
        """
        path = Path(path).expanduser()
        if self.fit_pending:
            raise StylecompError(
                "the results are being recomputed for the new settings; export once the decomposition is done"
            )
        if name not in self.result_names() and name not in TRANSFERS:
            raise StylecompError(f"no result named {name!r}")
        self._refuse_source(path, allow_source)
        timing = self.result_timing(name)
        evaluate = self.result_job(name)
        source = self._file_source(timing)
        save = self._io.save_motion

        def write() -> Path:
            motion = _with_reference_frames(source, evaluate())
            save(path, motion, _file_values(source, motion))
            return path

        return write

    def result_job(self, name: ResultName, amount: float | None = None) -> Callable[[], Motion]:
        """The result ``name`` at ``amount`` (the slider's or the factor now when None) as a
        pure function of what the session holds now, to run anywhere (a worker): the result's
        transfer is taken as it is, or built in the job where it is not built yet."""
        amount = self.result_amount(name) if amount is None else float(amount)
        live = self.live(name, build=False)
        if live is not None:
            return lambda: live.evaluate(amount)
        jobs = self.live_jobs([name])
        if not jobs:  # nothing ticked: the transfer leaves the base as it was
            base = self.base_motion(self.result_timing(name))
            return lambda: base
        (build,) = jobs.values()
        return lambda: build().evaluate(amount)

    def _file_source(self, clip: Clip | Literal["c"]) -> tuple | None:
        """What an export of a result on ``clip``'s frames reads of the clip's file: its motion
        as the session has it, its channel values and how many of their frames lead as a
        reference pose. None for a clip that came from no file."""
        path = self._path(clip)
        values = None if path is None else self._channels.get(path)
        motion = None if path is None else self._motions.get(path)
        if values is None or motion is None:
            return None
        return motion, values, self.reference_frames(clip)

    def reference_note(self) -> str:
        """One line naming the open clips whose files start with a reference pose ("" when
        none does)."""
        leads = {}
        for clip in ("a", "b", "c"):
            lead, path = self.reference_frames(clip), self._path(clip)
            if lead and path is not None:
                leads[Path(path).name] = lead
        if not leads:
            return ""
        names = " and ".join(leads)
        which = "frame 1 is" if set(leads.values()) == {1} else "the first frames are"
        return (
            f"{names}: {which} a reference pose, not motion: left out of the decomposition "
            "and the transfer, and written back on export"
        )

    def reference_frames(self, clip: Clip | Literal["c"]) -> int:
        """How many frames of a clip's file are a reference pose before its motion (left out
        of the clip as the session has it, written back at the front of its exports)."""
        path = self._path(clip)
        values = None if path is None else self._channels.get(path)
        motion = None if path is None else self._motions.get(path)
        return 0 if values is None or motion is None else max(0, len(values) - motion.num_frames)

    def export_all(self, stem: str | os.PathLike, *, allow_source: bool = False) -> list[Path]:
        """Write every result as ``<stem>_<result>.bvh`` (both directions at once)."""
        stem = Path(stem).expanduser()
        if stem.suffix.lower() == ".bvh":
            stem = stem.with_suffix("")
        targets = [stem.with_name(f"{stem.name}_{n}.bvh") for n in self.result_names()]
        for target in targets:
            self._refuse_source(target, allow_source)
        return [self.export(n, t, allow_source=allow_source) for n, t in zip(self.result_names(), targets)]

    def is_source(self, path: str | os.PathLike) -> bool:
        """True when ``path`` is clip A's, clip B's or clip C's file."""
        target = Path(path).expanduser().resolve()
        s = self._state
        return any(p is not None and Path(p) == target for p in (s.path_a, s.path_b, s.path_c))

    def _refuse_source(self, path: Path, allow_source: bool) -> None:
        if not allow_source and self.is_source(path):
            raise StylecompError(f"{path}: is a source clip; export under another name")

    # ------------------------------------------------------------------ project files
    def save_project(self, path: str | os.PathLike) -> Path:
        """Write the session as a JSON project file (``.stylecomp``), atomically.

        Clip paths are stored relative to the project file where possible (and absolute as
        a fallback), bundled samples by name, so a project travels with its clips.
        """
        path = Path(path).expanduser()
        if path.suffix != PROJECT_SUFFIX:
            path = path.with_name(path.name + PROJECT_SUFFIX)
        if self.is_source(path):
            raise StylecompError(f"{path}: is a source clip; save the session under another name")
        text = json.dumps(project_dict(self._state, path.resolve().parent, self._frame), indent=2)
        write_text_atomic(path, text + "\n")  # a crash mid-write never leaves half a project
        self._project_path = path
        self._mark_clean()
        self.events.emit("project", path)
        return path

    def project_data(self, folder: str | os.PathLike) -> dict:
        """What :meth:`save_project` writes, for a file in ``folder`` (autosaves add to it)."""
        return project_dict(self._state, Path(folder).resolve(), self._frame)

    def recover_project(self, path: str | os.PathLike, project_path: str | os.PathLike | None = None) -> None:
        """Open the autosave of unsaved work: as :meth:`open_project`, but the session stays
        modified, and *Save session* writes ``project_path`` (the project the work came from;
        None for a session never saved), never the autosave itself."""
        load = load_project(path, self._io, self.known_clips(), fit=False)
        self.install_project(load, recovered=True, project_path=project_path)

    def open_project(self, path: str | os.PathLike) -> None:
        """Replace the session with a saved project. Raises, changing nothing, on a bad file.

        The clips are read and checked here, on the calling thread; the fit follows (the
        ``fit_needed`` event). An editor calls :meth:`project_job` instead, which does all of
        it, the fit included, in a worker before anything changes.
        """
        self.install_project(load_project(path, self._io, self.known_clips(), fit=False))

    def project_job(self, path: str | os.PathLike) -> Callable[..., ProjectLoad]:
        """The whole opening of a project file, to run in a worker: read and validate the
        document, read every clip, decompose and build the transfers it shows first. Pure:
        what it needs of the session (the clips read and the fits made so far) is taken now.
        Call it as ``job()`` or ``job(stage)`` (``stage(text, n, stages)`` says how far it
        is); hand what it returns to :meth:`install_project`. It raises on anything wrong
        with the file, its clips or their fit, and nothing has changed then."""
        known, fits, io = self.known_clips(), dict(self._fits), self._io

        def job(stage: Callable[[str, int, int], None] | None = None) -> ProjectLoad:
            return load_project(path, io, known, fits, fit=True, stage=stage)

        return job

    def install_project(
        self,
        load: ProjectLoad,
        *,
        recovered: bool = False,
        project_path: str | os.PathLike | None = None,
    ) -> None:
        """Make a project read by :func:`load_project` the session, all at once (GUI thread).

        With its fit (:meth:`project_job`'s), the decomposition and the results are there
        with the new state: nothing of the old session stays on screen beside the new.
        ``recovered``: an autosave of unsaved work, which stays modified and whose *Save
        session* writes ``project_path`` (the project the work came from; None for a
        session never saved), never the autosave itself.
        """
        for path, clip in load.clips.items():
            self._remember_clip(path, clip)
        if load.clip_c is not None:
            self._at_rate[load.clip_c[0]] = load.clip_c[1]
        key = load.state.fit_key()
        if load.decomposition is not None:
            self._fits[key] = load.decomposition
            self._fits.move_to_end(key)
            while len(self._fits) > _FIT_CACHE:
                self._fits.popitem(last=False)
            self._prepared[key] = dict(load.prepared)
        self.open_notes = list(load.notes)
        self._preview_from = None
        self._undo.clear()
        self._redo.clear()
        self._saved_state = load.state
        self._project_path = load.path
        self._install(load.state)
        leftover = self._prepared.pop(key, None) if load.decomposition is not None else None
        if leftover and self._decomposition_key == key:  # the fit on screen already (the same project)
            for live_key, live in leftover.items():
                self.install_live(live_key, live)
        if recovered:
            self._project_path = None if project_path is None else Path(project_path)
            self._saved_state = None  # nothing on the disk holds this state but the autosave
            self.events.emit("modified", True)
        self.events.emit("project", self._project_path)
        self.set_frame(load.frame)
        if leftover:
            self.events.emit("results")


# ---------------------------------------------------------------------------- reading off the GUI thread
def clip_key(path: str | os.PathLike) -> str:
    """The name a session keeps a clip under: its absolute path."""
    return str(Path(path).expanduser().resolve())


def read_clip(clip_io: ClipIO, path: str | os.PathLike) -> tuple[Motion, np.ndarray | None]:
    """Read one clip file: ``(motion, the file's channel values)``. Pure (any thread); a bad
    file raises, naming it.

    A reference pose before the motion (a T-pose frame, :mod:`stylecomp.core.reference`) is
    left out of the motion, as ``stylecomp transfer`` leaves it out: the values keep every
    frame of the file, so the leading rows they have beyond the motion's are that pose, and an
    export writes them back at the front (:meth:`EditSession.reference_frames`)."""
    from stylecomp.core.reference import reference_frames

    clip = clip_io.read_bvh(path)
    motion = clip.to_motion()
    lead = reference_frames(motion)
    return (motion[lead:] if lead else motion), clip.values


def _with_reference_frames(source: tuple | None, motion: Motion) -> Motion:
    """``motion`` (a result on the frames of the clip ``source`` is of, :meth:`EditSession.
    _file_source`) with the file's reference pose put back before it, where the clip's file
    has one and the result is on its skeleton."""
    if source is None:
        return motion
    clip, values, lead = source
    if not lead or motion.num_frames != clip.num_frames or not clip.skeleton.same_joints(motion.skeleton):
        return motion
    from stylecomp.core.reference import prepend

    pose = Motion.from_channels(motion.skeleton, values[:lead], motion.frame_time)
    return prepend(pose, motion)


def _file_values(source: tuple | None, motion: Motion) -> np.ndarray | None:
    """The base file's channel values, where the result has its frames (not resampled)."""
    if source is None:  # a clip that came from no file has no channel values
        return None
    clip, values, _ = source
    same = len(values) == motion.num_frames and motion.frame_time == clip.frame_time
    # A clip B put onto A's skeleton: B's file angles are for another skeleton.
    return values if same and clip.skeleton.same_joints(motion.skeleton) else None


def _rig_problem_of(a: Motion, c: Motion) -> str | None:
    """Why clip C cannot take clip A's decomposition (another skeleton), or None."""
    try:
        check_skeletons(a.skeleton, c.skeleton, "A", "C")
    except StylecompError as exc:
        return str(exc)
    return None


def _within_components(state: EditState, k: int) -> tuple[EditState, str]:
    """``state`` without the ticks, merges and scales of components a fit of ``k`` does not
    have (a session whose k came from a variance target, or was clipped to the data's rank),
    and the sentence that says so ("" when nothing was dropped)."""
    ticked = None if state.ticked is None else tuple(i for i in state.ticked if i < k)
    merges = tuple(m for m in state.merges if all(i < k for i in m))
    scales = tuple(x for x in state.scales if x[1] < k)
    if (ticked, merges, scales) == (state.ticked, state.merges, state.scales):
        return state, ""
    note = (
        f"the decomposition has {k} components: ticks, merges and scales of components past them were dropped"
    )
    return replace(state, ticked=ticked, merges=merges, scales=scales), note


def _at_rate(motion: Motion, fps: float) -> Motion:
    """``motion`` at ``fps`` (resampled where its own rate differs: seconds on a long take)."""
    if abs(motion.fps - fps) <= 1e-3 * fps:
        return motion
    from stylecomp.core.resample import resample

    return resample(motion, fps)


@dataclass
class ClipCLoad:
    """A clip C read and checked by :meth:`EditSession.clip_c_job`: its file, ``(motion,
    channel values)``, the motion at the fit's frame rate where it was resampled
    (``((path, fps), motion)``) and its transfer (``{live key: LiveApply}``)."""

    path: str
    clip: tuple[Motion, np.ndarray | None]
    at_rate: tuple[tuple, Motion] | None = None
    lives: dict = field(default_factory=dict)


@dataclass
class ProjectLoad:
    """A project file read and checked by :func:`load_project`: what
    :meth:`EditSession.install_project` makes the session at once.

    Attributes
    ----------
    path : Path
        The project file.
    state : EditState
        The state it describes (values clamped, a clip C on another rig left out, and with a
        fit the components past its k dropped).
    frame : int
        The timeline frame it was saved at.
    notes : list of str
        What was clamped, dropped or left out, one sentence each.
    clips : dict
        Every clip it names, ``{absolute path: (motion, channel values)}``.
    decomposition : StyleDecomposition or None
        The state's fit, when it was made (``fit=True``).
    prepared : dict
        The transfers built for that fit, clip C's included (``{live key: transfer}``).
    clip_c : tuple or None
        ``((path, fps), motion)``: clip C at the fit's frame rate, where it was resampled.
    """

    path: Path
    state: EditState
    frame: int
    notes: list[str]
    clips: dict[str, tuple[Motion, np.ndarray | None]]
    decomposition: Any = None
    prepared: dict = field(default_factory=dict)
    clip_c: tuple[tuple, Motion] | None = None


def load_project(
    path: str | os.PathLike,
    clip_io: ClipIO,
    known: dict[str, tuple[Motion, np.ndarray | None]] | None = None,
    fits: dict[tuple, Any] | None = None,
    *,
    fit: bool = True,
    stage: Callable[[str, int, int], None] | None = None,
) -> ProjectLoad:
    """Read, validate and (with ``fit``) decompose a project file. Pure: runs in a worker.

    Everything that can be wrong with a project is found here, before a session changes:
    the document (:mod:`stylecomp.session.schema`), every clip file (missing, damaged), the
    warp DOF and the body mask against the clips, and with ``fit`` the decomposition of A and
    B and the transfers the session shows first (clip C's included). ``known`` holds clips
    read already (by absolute path), ``fits`` fits made already (by fit key), so neither is
    done twice. ``stage(text, n, stages)`` is told how far it is.

    Raises
    ------
    StylecompError
        Naming the file (and the key, or the clip and its line) and why.
    """
    from stylecomp.core.dtw import resolve_dof

    path = Path(path).expanduser()
    say = stage or (lambda *_a: None)
    stages = 3 if fit else 1
    say("reading it and its clips", 1, stages)
    data = read_project(path)
    state = state_from_project(data, path)
    notes = list(data.get("notes", []))
    known = known or {}
    clips: dict[str, tuple[Motion, np.ndarray | None]] = {}
    for clip_path in (state.path_a, state.path_b, state.path_c):
        if clip_path is not None and clip_path not in clips:
            clips[clip_path] = known[clip_path] if clip_path in known else read_clip(clip_io, clip_path)
    a = clips[state.path_a][0] if state.path_a is not None else None
    b = clips[state.path_b][0] if state.path_b is not None else None
    if state.path_c is not None and a is not None:
        problem = _rig_problem_of(a, clips[state.path_c][0])
        if problem is not None:  # the file changed since: the rest of the session still opens
            notes.append(
                f"{path}: clip C, {Path(state.path_c).name}, is no longer on clip A's "
                f"skeleton ({problem}); it was left out"
            )
            clips.pop(state.path_c)
            state = replace(state, path_c=None)
    if a is not None and state.warp_dof != "auto":
        aligned = [a] if b is None or not a.skeleton.same_joints(b.skeleton) else [a, b]
        try:
            for motion in aligned:  # B put onto A's skeleton is aligned on A's DOFs
                resolve_dof(motion, state.warp_dof)
        except StylecompError as exc:
            raise StylecompError(f"{path}: transfer.warp_dof: {exc}") from None
    if a is not None and state.mask:
        bad = [m for m in state.mask if m not in MASK_PRESETS and m not in a.skeleton]
        if bad:
            raise StylecompError(f"{path}: transfer.mask names {bad[0]!r}, which clip A has no joint of")
    frame = data.get("frame", 0)
    load = ProjectLoad(path, state, frame if isinstance(frame, int) else 0, notes, clips)
    if fit and a is not None and b is not None:
        _fit_project(load, a, b, fits or {}, say)
    return load


def _fit_project(load: ProjectLoad, a: Motion, b: Motion, fits: dict, say: Callable) -> None:
    """Decompose a project's clips and build what it shows first (a worker's part of
    :func:`load_project`)."""
    state, key = load.state, load.state.fit_key()
    decomp = fits.get(key)
    if decomp is None:
        say("decomposing", 2, 3)
        decomp = EditSession.compute_decomposition(FitRequest(key, a, b, state.fit, state))
    state, note = _within_components(state, int(decomp.n_components_))
    if note:
        load.notes.append(note)
    say("preparing the transfer", 3, 3)
    prepared = EditSession.prepare_results(FitRequest(key, a, b, state.fit, state), decomp)
    ticked = tuple(int(i) for i in (decomp.suggested_ if state.ticked is None else state.ticked))
    if state.path_c is not None:
        own = load.clips[state.path_c][0]
        clip_c = _at_rate(own, float(decomp.motion_a_.fps))
        if clip_c is not own:
            load.clip_c = ((state.path_c, float(decomp.motion_a_.fps)), clip_c)
        if ticked:
            prepared[_live_key(key, APPLY, state, ticked)] = _build_live(
                decomp, APPLY, replace(state, ticked=ticked), ticked, clip_c, float(own.fps)
            )
    load.state, load.decomposition, load.prepared = state, decomp, prepared


# What each field's change is called in the Edit menu ("Undo amount change").
_EDIT_WORDS = {
    "fit": "decomposition change",
    "ticked": "component ticks",
    "merges": "merge",
    "warp_dof": "time-warp change",
    "direction": "direction change",
    "amount": "amount change",
    "cutoff_hz": "low-pass change",
    "keep_feet": "foot contacts change",
    "mask": "body part change",
    "scales": "component scaling",
    "joint_map": "joint mapping change",
}


def describe_edit(old: EditState, new: EditState) -> str:
    """The edit from ``old`` to ``new`` in a few words, for "Undo ..." and "Redo ..."."""
    if old.path_c != new.path_c and (old.path_a, old.path_b) == (new.path_a, new.path_b):
        return f"apply to {Path(new.path_c).name}" if new.path_c else "clear clip C"
    if (old.path_a, old.path_b) != (new.path_a, new.path_b):
        if (old.path_a, old.path_b) == (new.path_b, new.path_a):
            return "swap of A and B"
        opened = [
            Path(q).name for p, q in ((old.path_a, new.path_a), (old.path_b, new.path_b)) if p != q and q
        ]
        return "open " + " and ".join(opened) if opened else "open clips"
    if old.joint_map != new.joint_map:
        return "joint mapping change"
    if old.fit != new.fit:
        a, b = old.fit, new.fit
        if a.n_components != b.n_components or a.variance != b.variance:
            return "component count change"
        if a.representation != b.representation:
            return "representation change"
        if a.up != b.up:
            return "up axis change"
        return "new initial guess"
    names = [f.name for f in fields(EditState) if getattr(old, f.name) != getattr(new, f.name)]
    words = [_EDIT_WORDS[n] for n in names if n in _EDIT_WORDS]
    return ", ".join(words[:2]) if words else "edit"


def _result_names(state: EditState) -> list[ResultName]:
    names: list[ResultName] = [n for n in TRANSFERS if state.direction in (n, "both")]
    if state.path_c is not None:
        names.append(APPLY)
    return names + [f"scaled_{c}_{i}" for c, i, _ in state.scales]


def _takes_ticks(name: ResultName) -> bool:
    """Results made of the ticked components at the slider's amount: transfers and clip C's."""
    return name in TRANSFERS or name == APPLY


def _settings(state: EditState, direction: str, components: Sequence[int], amount: float, decomp=None):
    from stylecomp.core.pipeline import TransferSettings

    return TransferSettings(
        components=list(components),
        amount=amount,
        direction=direction if direction in TRANSFERS else "a_gets_b",
        warp_dof=state.warp_dof,
        cutoff_hz=state.cutoff_hz,
        keep_feet=state.keep_feet,
        mask=None if state.mask is None else list(state.mask),
        keep_base=_keep_base(decomp),
    )


def _keep_base(decomp) -> list[str] | None:
    """A's joints that B's retargeted copy leaves free (no counterpart, none below: CMU's
    fingers against a rig without them): they keep the base's motion, as in ``stylecomp
    transfer``."""
    retargeted = getattr(decomp, "retarget_", None)
    if retargeted is None:
        return None
    joints = set(decomp.motion_a_.skeleton.names)
    return [n for n in retargeted.free if n in joints] or None


def _live_key(fit_key: tuple | None, name: ResultName, state: EditState, ticked: tuple[int, ...]) -> tuple:
    """What a result's LiveTransfer/LiveScale depends on, besides the amount."""
    if name in TRANSFERS:
        return (fit_key, name, ticked, state.warp_dof, state.cutoff_hz, state.keep_feet, state.mask)
    if name == APPLY:
        return (
            fit_key,
            name,
            ticked,
            state.warp_dof,
            state.cutoff_hz,
            state.keep_feet,
            state.mask,
            state.path_c,
        )
    return (fit_key, name, (), None, state.cutoff_hz, state.keep_feet, state.mask)


def _build_live(
    decomp,
    name: ResultName,
    state: EditState,
    ticked: tuple[int, ...],
    clip_c: Motion | None = None,
    file_fps: float | None = None,
):
    """The LiveTransfer (a direction), LiveApply (clip C at the decomposition's rate; its file
    ran at ``file_fps``) or LiveScale (a scaled component) of a result. Pure."""
    from stylecomp.core.pipeline import LiveApply, LiveScale, LiveTransfer

    if name in TRANSFERS:
        return LiveTransfer(decomp, _settings(state, name, ticked, state.amount, decomp))
    if name == APPLY:
        if clip_c is None:
            raise StylecompError("no clip C is chosen to apply the style to")
        live = LiveApply(decomp, clip_c, _settings(state, "a_gets_b", ticked, state.amount, decomp))
        if file_fps is not None and abs(file_fps - clip_c.fps) > 1e-3 * clip_c.fps:
            live.notes.insert(
                0, f"clip C resampled from {file_fps:.4g} to {clip_c.fps:.4g} fps (clip A's rate)"
            )
        return live
    clip, component = _scaled(name)
    factor = dict(((c, i), f) for c, i, f in state.scales).get((clip, component), 1.0)
    return LiveScale(decomp, clip, _settings(state, "a_gets_b", [component], factor, decomp))


def _scaled(name: str) -> tuple[Clip, int]:
    """``"scaled_b_2"`` -> ``("b", 2)``."""
    try:
        _, clip, index = name.split("_")
        if clip in ("a", "b"):
            return clip, int(index)  # type: ignore[return-value]
    except ValueError:
        pass
    raise StylecompError(f"no result named {name!r}")
