"""The editor window: the paper's Figure 2 as a tool.

Viewports (clips, results, the sum of the components, every component, every merge) fill a
reflowing grid; the side panel holds the controls; below are the timeline and the curves.
The window owns no editing state: everything lives in the :class:`EditSession`, which the
widgets observe and change through its methods, and what each viewport shows is decided by
the :class:`~stylecomp.app.presenter.ViewPresenter` (no Qt; tested without a display). Fits,
transfer rebuilds, the quality report, merged tiles' content and file writes run in workers
(:mod:`stylecomp.app.workers`); their results are applied here on the GUI thread, and until
they land the previous ones stay on screen, which is what an export then refuses to write.
The report, the merges and the writes do not hold the controls (:attr:`MainWindow.background`):
the slider stays live while they run, and what lands for settings the user has left since
is dropped, never shown.

State that never lies
---------------------
- Opening clips reads them and decomposes them in a worker *before* anything changes: a pair
  that cannot be decomposed is refused with the labels, tiles, results, undo history and
  export names exactly as they were. Then, and only then, unsaved edits are offered for
  saving (once), and the clips open as a new, untitled session. A project file or an
  autosave is read, validated and decomposed in a worker in the same way, and replaces the
  session at once (its fit and first results with it) or not at all. Clip C is read,
  resampled to clip A's rate and built in a worker; the newest choice wins.
- A transfer setting whose result cannot be built is refused, with the previous one back.
- A refit that fails goes back to the last settings whose fit is on screen.
- Export writes the result on screen to exactly the name typed, and refuses while a result
  is being recomputed; *Export all* lists every file it writes and asks before replacing one.
  What an export writes is taken when it is asked for: moving the slider while it writes
  changes nothing in the file.
- The quality report says it is updating as soon as the amount, the ticks or the fit move
  on, and a merged tile says it is merging until its content lands.

Errors never escape as tracebacks: every user action runs through :meth:`MainWindow.guard`,
which shows a refusal or a bad file (naming its line) in the status bar and a non-blocking
message box, and keeps it in :attr:`MainWindow.errors`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PySide6.QtCore import QCoreApplication, QElapsedTimer, QSettings, Qt, QTimer
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QCheckBox,
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QScrollArea,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from stylecomp import samples
from stylecomp.core.errors import StylecompError
from stylecomp.io import bvh
from stylecomp.session import APPLY, PROJECT_SUFFIX, TRANSFERS, EditSession
from stylecomp.session.autosave import AutosaveStore

from . import help as help_pages
from .batch_dialog import BatchDialog
from .controls import ControlPanel
from .curves import CurvesPanel
from .export_dialog import ExportAllDialog, existing_targets, replace_question
from .mapping_dialog import MappingDialog
from .presenter import TRANSFER_TITLES, ViewKey, ViewPresenter, export_label, report_html, result_title
from .recovery import Autosaver
from .timeline import Player, TimelineBar
from .viewgrid import ViewGrid, ViewTile, dropped_paths
from .workers import TaskRunner

__all__ = ["MainWindow", "TRANSFER_TITLES", "ViewKey"]

RECENT_KEY = "recent_files"
FOLDER_KEY = "last_folder"
RECENT_TARGET_KEY = "recent_clip"  # "a" or "b": where a recent BVH goes, once remembered
LINK_KEY = "link_cameras"
MAX_RECENT = 10
# The side panel's width range: every control fits at the narrowest (a 1024 px window keeps
# 690 px of viewports); a wide screen gives it up to the widest.
SIDE_MIN_WIDTH = 330
SIDE_MAX_WIDTH = 520
# A burst of parameter edits (spin box arrows) starts one fit, after this pause (ms).
FIT_DEBOUNCE_MS = 250
# The quality report is computed once the slider settles, not on every drag step (ms).
REPORT_DELAY_MS = 200
# A slider move shows the result at the frame on screen at once; the whole clip at the new
# amount is evaluated when the drag pauses this long (ms), or at once when it is released.
COMPLETE_DELAY_MS = 150
GIF_FPS = 30
FILE_FILTER = (
    "Motion capture or session (*.bvh *.stylecomp);;BVH motion (*.bvh);;stylecomp session (*.stylecomp)"
)


class MainWindow(QMainWindow):
    """The stylecomp editor.

    Parameters
    ----------
    session : EditSession, optional
        The model to edit (a new one reading and writing BVH by default).
    settings : QSettings, optional
        Where recent files, the last folder and view options are kept (the user's
        stylecomp settings by default).
    autosave : AutosaveStore, optional
        Where unsaved work is autosaved (:mod:`stylecomp.app.recovery`); None: nowhere.
    """

    def __init__(
        self,
        session: EditSession | None = None,
        settings: QSettings | None = None,
        autosave: AutosaveStore | None = None,
    ) -> None:
        super().__init__()
        self.session = session or EditSession(bvh)
        self.settings = settings or QSettings("stylecomp", "stylecomp")
        self.presenter = ViewPresenter(self.session)
        self.errors: list[str] = []
        self.runner = TaskRunner(self)
        # Work that must not hold the controls while it runs (the quality report, merged
        # tiles' content, file writes): the window stays live, and what lands for a state
        # the user has since left is dropped.
        self.background = TaskRunner(self)
        self.player = Player(self.session, self)
        self._filled: dict[ViewKey, object] = {}
        self._framed: dict[ViewKey, object] = {}
        # Per result: the LiveTransfer/LiveScale and amount whose whole clip its tile holds,
        # and, while the slider moves, the amount shown with the poses computed so far.
        self._shown: dict[str, tuple[object, float]] = {}
        self._preview: dict[str, tuple[float, dict[int, np.ndarray]]] = {}
        self._warp_shown: tuple = (None, None)
        self._fit_again = False
        self._failed_key: tuple | None = None
        self._opening: tuple | None = None  # (paths, clip, request) of a check in the worker
        self._building: set[tuple] = set()  # transfers being built in the worker
        self._failed_builds: set[tuple] = set()  # transfers whose build failed: not retried
        self._opening_c: object | None = None  # the clip C being checked in the worker
        self._opening_project: _Pending | None = None  # the project being checked in the worker
        self._report_shown: tuple | None = None  # what the report panel shows a report of
        self._reporting: tuple | None = None  # what the worker is making a report of
        self._merging: set[tuple] = set()  # merged tiles' content being made in the worker
        self._failed_merges: dict[tuple, object] = {}  # said once; not made again
        self._writing = 0  # exports and previews being written
        self._completing = False  # previewed results' whole clips being evaluated in the worker
        self._complete_again = False
        self.autosave: Autosaver | None = None
        self._results_timer = self._single_shot(0, self._refresh_results)
        self._fit_timer = self._single_shot(FIT_DEBOUNCE_MS, self._start_fit)
        self._report_timer = self._single_shot(REPORT_DELAY_MS, self._show_report)
        self._complete_timer = self._single_shot(COMPLETE_DELAY_MS, self._complete_results)
        self._build_ui()
        self._build_actions()
        self._observe()
        self.autosave = None if autosave is None else Autosaver.for_window(self, autosave)
        self.setAcceptDrops(True)
        self.resize(1600, 1000)
        self._update_title()
        self.refresh_views()

    def _single_shot(self, msecs: int, slot: Callable) -> QTimer:
        timer = QTimer(self)
        timer.setSingleShot(True)
        timer.setInterval(msecs)
        timer.timeout.connect(lambda: self.guard(slot))
        return timer

    # ------------------------------------------------------------------ layout
    def _build_ui(self) -> None:
        s = self.session
        self.grid = ViewGrid()
        self.timeline = TimelineBar(s, self.player)
        self.curves = CurvesPanel(s)
        self.controls = ControlPanel(s, self.show_error)
        self.controls.open_requested.connect(lambda clip: self.guard(self.open_dialog, clip))
        self.controls.export_requested.connect(
            lambda every: self.guard(self.export_all_dialog if every else self.export_dialog)
        )
        self.controls.save_requested.connect(lambda: self.guard(self.save))
        self.controls.mapping_requested.connect(lambda: self.guard(self.show_mapping))
        self.controls.clip_c_dropped.connect(lambda paths: self.guard(self.open_files, paths, "c"))
        left = QSplitter(Qt.Orientation.Vertical)
        top = QWidget()
        top_layout = QVBoxLayout(top)
        top_layout.setContentsMargins(4, 4, 0, 0)
        top_layout.setSpacing(2)
        top_layout.addWidget(self.grid, 1)
        top_layout.addWidget(self.timeline)
        left.addWidget(top)
        left.addWidget(self.curves)
        left.setStretchFactor(0, 4)
        left.setStretchFactor(1, 1)
        left.setSizes([760, 200])
        self.side = side = QScrollArea()
        side.setWidget(self.controls)
        side.setWidgetResizable(True)
        side.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        side.setMinimumWidth(SIDE_MIN_WIDTH)
        side.setMaximumWidth(SIDE_MAX_WIDTH)
        main = QSplitter(Qt.Orientation.Horizontal)
        main.addWidget(left)
        main.addWidget(side)
        main.setStretchFactor(0, 1)
        main.setStretchFactor(1, 0)
        self.splitter = main
        self.setCentralWidget(main)
        self.status_label = QLabel()
        self.statusBar().addPermanentWidget(self.status_label)
        self._error_box = QMessageBox(
            QMessageBox.Icon.Warning, "stylecomp", "", QMessageBox.StandardButton.Ok, self
        )

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().resizeEvent(event)
        # The side panel takes about a quarter of a wide window (a 2560 px screen gets
        # wider controls and longer report lines), the viewports the rest.
        width = self.width()
        side = int(np.clip(0.24 * width, self.side.minimumWidth(), self.side.maximumWidth()))
        self.splitter.setSizes([max(width - side, 1), side])

    def _action(self, text: str, slot: Callable, shortcut=None, tip: str = "") -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            shortcuts = shortcut if isinstance(shortcut, list) else [shortcut]
            action.setShortcuts([QKeySequence(k) for k in shortcuts])
        action.setToolTip(tip or text)
        action.setStatusTip(tip or text)
        action.triggered.connect(lambda _checked=False: self.guard(slot))
        self.addAction(action)  # shortcuts work with the menu bar hidden too
        return action

    def _build_actions(self) -> None:
        s = self.session
        menu = self.menuBar()
        file = self.file_menu = menu.addMenu("&File")
        self.open_action = self._action(
            "&Open\u2026",
            self.open_dialog,
            QKeySequence.StandardKey.Open,
            "Open two BVH clips (A and B), one clip (replaces B) or a session",
        )
        file.addAction(self.open_action)
        file.addAction(
            self._action("Open clip &A\u2026", lambda: self.open_dialog("a"), tip="Replace clip A")
        )
        file.addAction(
            self._action("Open clip &B\u2026", lambda: self.open_dialog("b"), tip="Replace clip B")
        )
        file.addAction(
            self._action(
                "Apply style &to clip C\u2026",
                lambda: self.open_dialog("c"),
                tip="Give a third clip on clip A's skeleton (a run) the change from A to B",
            )
        )
        self.clear_c_action = self._action(
            "C&lear clip C", self.clear_clip_c, tip="Remove clip C and its result"
        )
        self.clear_c_action.setEnabled(s.state.path_c is not None)
        file.addAction(self.clear_c_action)
        self.recent_menu = file.addMenu("Open &recent")
        self._fill_recent()
        file.addAction(
            self._action("Open bundled &samples", self.open_samples, tip="The bundled walk and sneak")
        )
        file.addSeparator()
        self.save_action = self._action(
            "&Save session",
            self.save,
            QKeySequence.StandardKey.Save,
            "Save every parameter and selection as a .stylecomp project",
        )
        file.addAction(self.save_action)
        file.addAction(self._action("Save session &as\u2026", self.save_as, QKeySequence.StandardKey.SaveAs))
        file.addSeparator()
        self.export_action = self._action(
            "&Export result as BVH\u2026",
            self.export_dialog,
            "Ctrl+E",
            "Write the result chosen under Output as BVH, to the name you type",
        )
        file.addAction(self.export_action)
        self.export_all_action = self._action(
            "Export &all results\u2026",
            self.export_all_dialog,
            "Ctrl+Shift+E",
            "Write both directions (and scaled components) at once, named after what they are",
        )
        file.addAction(self.export_all_action)
        file.addAction(
            self._action(
                "&Batch\u2026",
                lambda: BatchDialog.show_for(self),
                tip="Apply the current settings to many clips (as stylecomp batch)",
            )
        )
        file.addSeparator()
        self.quit_separator = file.addSeparator()
        file.addAction(self._action("&Quit", self.close, QKeySequence.StandardKey.Quit))
        edit = menu.addMenu("&Edit")
        self.undo_action = self._action("&Undo", s.undo, QKeySequence.StandardKey.Undo, "Undo the last edit")
        self.redo_action = self._action("&Redo", s.redo, ["Ctrl+Shift+Z", "Ctrl+Y"], "Redo the undone edit")
        edit.addAction(self.undo_action)
        edit.addAction(self.redo_action)
        edit.addSeparator()
        edit.addAction(self._action("&Swap clips A and B", s.swap_clips, tip="Make clip A clip B and refit"))
        edit.addAction(
            self._action(
                "&Merge ticked components",
                s.merge_ticked,
                "Ctrl+M",
                "Show the ticked components together in a new viewport",
            )
        )
        clips = self.clips_menu = menu.addMenu("&Clips")
        self.mapping_action = self._action(
            "&Joint mapping\u2026",
            self.show_mapping,
            "Ctrl+J",
            "Which of B's joints stands for which of A's when B is on another skeleton: see and edit the map",
        )
        clips.addAction(self.mapping_action)
        view = menu.addMenu("&View")
        view.addAction(self._action("&Play / pause", lambda: s.set_playing(not s.playing), "Space"))
        view.addAction(self._action("Previous frame", lambda: s.step(-1), "Left"))
        view.addAction(self._action("Next frame", lambda: s.step(1), "Right"))
        view.addAction(self._action("First frame", lambda: s.set_frame(0), "Home"))
        view.addAction(self._action("Last frame", lambda: s.set_frame(s.num_frames - 1), "End"))
        view.addSeparator()
        view.addAction(self._action("&Fit every view", self._fit_all, "F", "Frame every skeleton again"))
        self.link_action = self._action(
            "&Link cameras", lambda: None, "L", "Orbit and zoom every view together with the one you move"
        )
        self.link_action.setCheckable(True)
        self.link_action.setChecked(self.settings.value(LINK_KEY, False, type=bool))
        self.link_action.toggled.connect(lambda on: self.settings.setValue(LINK_KEY, bool(on)))
        view.addAction(self.link_action)
        view.addAction(
            self._action(
                "&Maximise the view under the mouse / restore",
                self._toggle_maximise_here,
                "Ctrl+Return",
                "Show one view over the whole grid, or every view again (or double-click a view)",
            )
        )
        help_menu = menu.addMenu("&Help")
        help_menu.addAction(
            self._action(
                "&Keyboard and mouse\u2026",
                self.show_shortcuts,
                "F1",
                "Every shortcut and mouse gesture of the editor",
            )
        )
        help_menu.addAction(
            self._action(
                "&How to transfer a style\u2026",
                self.show_walkthrough,
                tip="A short walkthrough: from two clips to an exported BVH",
            )
        )
        help_menu.addAction(self._action("&About stylecomp", self.show_about, tip="Version and licence"))
        self._update_history((False, False))

    def _observe(self) -> None:
        ev = self.session.events
        for name in ("clips", "decomposition", "merges", "scales", "transfer", "apply_to"):
            ev.connect(name, lambda *_a: self.guard(self.refresh_views))
        ev.connect("ticked", lambda _t: self._show_ticks())
        ev.connect("results", self._results_timer.start)
        ev.connect("frame", self._show_frame)
        ev.connect("fit_needed", lambda _r: (self._fit_timer.start(), self._show_exports()))
        ev.connect("history", self._update_history)
        ev.connect("amount", lambda _a: self._update_history((self.session.can_undo, self.session.can_redo)))
        ev.connect("modified", lambda _m: self._update_title())
        ev.connect("project", lambda _p: self._update_title())
        ev.connect("clips", lambda _c: self._update_title())
        ev.connect("apply_to", lambda c: self.clear_c_action.setEnabled(c is not None))
        self.runner.busy_changed.connect(self._set_busy)
        # A release settles the amount the drag already shows: no "results" event follows,
        # so the whole clips are evaluated now rather than after the drag's pause.
        self.controls.amount_slider.sliderReleased.connect(
            lambda: self._complete_timer.start(0) if self._preview else None
        )

    # ------------------------------------------------------------------ errors
    def guard(self, fn: Callable, *args):
        """Run a user action; a refusal or a bad file becomes a message, never a crash."""
        try:
            return fn(*args)
        except (StylecompError, OSError) as exc:
            self.show_error(_message(exc))
        return None

    def show_error(self, message: str) -> None:
        """Tell the user, without blocking: status bar, a non-modal box, and :attr:`errors`."""
        self.errors.append(message)
        self.statusBar().showMessage(message, 15000)
        self._error_box.setText(message)
        self._error_box.open()

    def notify(self, message: str) -> None:
        """A problem worth knowing that needs no box: the status bar and :attr:`errors`."""
        self.errors.append(message)
        self.statusBar().showMessage(message, 15000)

    def confirm(self, question: str) -> bool:
        """Ask a yes/no question, No by default (blocking; tests replace it)."""
        return self.question_box(question).exec() == QMessageBox.StandardButton.Yes

    def question_box(self, question: str) -> QMessageBox:
        """The box :meth:`confirm` asks with: Yes or No, No the default (Enter keeps the file)."""
        box = QMessageBox(
            QMessageBox.Icon.Question,
            "stylecomp",
            question,
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            self,
        )
        box.setDefaultButton(QMessageBox.StandardButton.No)
        box.setEscapeButton(QMessageBox.StandardButton.No)
        return box

    def ask_save(self) -> QMessageBox.StandardButton:
        """Save, Discard or Cancel before the session is closed (blocking; tests replace it)."""
        buttons = (
            QMessageBox.StandardButton.Save
            | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel
        )
        name = self.session.project_path.name if self.session.project_path else "this untitled session"
        return QMessageBox.question(self, "stylecomp", f"Save the changes to {name}?", buttons)

    def ask_clip_target(self, name: str) -> tuple[str | None, bool]:
        """Which clip a recent BVH replaces: ("a" | "b" | None to cancel, remember the answer)."""
        box = QMessageBox(
            QMessageBox.Icon.Question,
            "stylecomp",
            f"Open {name} as clip A or as clip B?",
            QMessageBox.StandardButton.Cancel,
            self,
        )
        a = box.addButton("Clip A", QMessageBox.ButtonRole.AcceptRole)
        b = box.addButton("Clip B", QMessageBox.ButtonRole.AcceptRole)
        box.setDefaultButton(b)
        remember = QCheckBox("Always open recent clips there")
        box.setCheckBox(remember)
        box.exec()
        clicked = box.clickedButton()
        return ("a" if clicked is a else "b" if clicked is b else None), remember.isChecked()

    def _set_busy(self, busy: bool) -> None:
        self.controls.set_busy(busy)
        self._show_ticks()
        self._show_exports()
        if not busy:
            for group in ("clips", "decomposition", "transfer"):  # writes: _write
                self.controls.hide_progress(group)
            if any(self.session.live_pending(n) for n in self.session.result_names()):
                self._results_timer.start()

    # ------------------------------------------------------------------ opening
    def open_files(self, paths: list[str | os.PathLike], clip: str | None = None) -> bool:
        """Open a session, two clips (A then B), or one clip (as ``clip``, default B).

        Clips are read and decomposed in a worker (a long take reads for seconds); a bad file
        or a pair that cannot be decomposed is one line, changing nothing. Only when both
        succeed are unsaved edits offered for saving and the clips opened, as a new untitled
        session. Returns True when the clips are being opened.
        """
        paths = [Path(p) for p in paths]
        projects = [p for p in paths if p.suffix == PROJECT_SUFFIX]
        if projects:
            return self.open_project(projects[0])
        if clip == "c":
            if len(paths) != 1:
                raise StylecompError(f"clip C is one clip: drop or open one BVH file, not {len(paths)}")
            return self.open_clip_c(paths[0])
        if len(paths) > 2:
            raise StylecompError(f"open one or two clips at a time, not {len(paths)}")
        if not paths:
            return False
        if len(paths) == 2:
            pair: tuple = (paths[0], paths[1])
        else:
            pair = (paths[0], None) if clip == "a" else (None, paths[0])
        if self._opening_project is not None:  # the newest open wins: that project is not opened
            self._cancel_open()
        token = self._opening = (paths, pair, None)
        reads = self.session.read_job([p for p in pair if p is not None])
        if reads is None:  # read already
            try:
                return self._check_opened(token)
            except BaseException:
                self._opening = None
                raise
        names = " and ".join(p.name for p in paths)
        self.statusBar().showMessage(f"Reading {names}\u2026")
        self.controls.set_progress("clips", f"Reading {names}", 0, 0)

        def done(clips) -> None:
            if token is not self._opening:
                return  # another open replaced this one
            self.session.remember_clips(clips)
            if self.guard(self._check_opened, token) is None:
                self._opening = None
                self.controls.hide_progress("clips")
                self.session.forget_unused_clips()

        self.runner.start(reads, done, lambda exc: self._open_failed(token, exc))
        return True

    def _check_opened(self, token) -> bool:
        """The clips of an open are read: decompose them in the worker (unless that fit is
        cached), then open them."""
        paths, pair, _ = token
        request = self.session.check_clips(*pair)  # the clips are read: no file is read here
        self._opening = (paths, pair, request)
        if request is None:
            self._finish_open()
            return True
        names = " and ".join(p.name for p in paths)
        self.statusBar().showMessage(f"Checking {names}\u2026")
        token = self._opening
        self.controls.set_progress("clips", f"Checking {names}: decomposing", 1, 2)

        def stages(stage):
            decomp = EditSession.compute_decomposition(request)
            stage(f"Checking {names}: preparing the transfer", 2, 2)
            return decomp, EditSession.prepare_results(request, decomp)

        self.runner.start(
            stages,
            lambda done: self._open_checked(token, done),
            lambda exc: self._open_failed(token, exc),
            lambda text, n, total: self.controls.set_progress("clips", text, n, total),
        )
        return True

    def _open_checked(self, token, done) -> None:
        if token is not self._opening:
            return  # another open replaced this one
        decomp, prepared = done
        self.session.cache_fit(decomp, token[2], prepared)
        self._finish_open()

    def _open_failed(self, token, exc: Exception) -> None:
        if token is not self._opening:
            return
        self._opening = None
        self.controls.hide_progress("clips")
        self.session.forget_unused_clips()
        names = " and ".join(p.name for p in token[0])
        self.show_error(f"{names} not opened: {_message(exc)}. Nothing was changed.")
        if not self.session.has_clips:
            self.guard(self.open_samples)  # a first start always lands in a working editor

    def _finish_open(self) -> None:
        paths, pair, _ = self._opening
        again = self.session.check_clips(*pair)
        if again is not None:  # the parameters moved on while it was checked: check those
            self._opening = None
            self.open_files(paths, "a" if pair[0] is not None and pair[1] is None else None)
            return
        self._opening = None
        if not self._keep_or_discard_changes():
            self.session.forget_unused_clips()
            self.statusBar().showMessage("Kept the session as it was", 5000)
            return
        self.session.detach_project()  # a new, untitled session: Save never writes the old project
        clip_c = self.session.state.path_c
        self.session.open_clips(*pair, new_session=len(paths) == 2)
        if clip_c is not None and self.session.state.path_c is None:
            self.notify(f"Clip C, {Path(clip_c).name}, is not on the new clip A's skeleton: it was cleared")
        for p in paths:
            self._add_recent(p)
        self.statusBar().showMessage("Opened " + " and ".join(p.name for p in paths), 5000)
        self._say_retarget()
        self._say_reference()

    @property
    def opening(self) -> bool:
        """True while clips are being checked before they open."""
        restoring = self.autosave is not None and self.autosave.restoring is not None
        return (
            self._opening is not None
            or self._opening_c is not None
            or self._opening_project is not None
            or restoring
        )

    def open_clip_c(self, path: str | os.PathLike) -> bool:
        """Choose clip C ("apply to"): it gets the change from clip A to clip B.

        The file is read and its skeleton checked now (another rig than clip A's is refused,
        changing nothing); its transfer is built in the worker, and only when that succeeds
        does clip C become part of the session (one undoable edit). Returns True when it is
        being opened.
        """
        path = Path(path)
        s = self.session
        job = s.clip_c_job(path)  # raises at once only without clips A and B
        # The newest choice wins: a clip C still being checked is not opened after this one.
        token = self._opening_c = object()
        self.controls.set_progress("clips", f"Applying the style to {path.name}", 0, 0)

        def done(load) -> None:
            if token is not self._opening_c:
                return  # superseded by a newer choice (or a new session): never shown
            self._opening_c = None
            self.controls.hide_progress("clips")
            self.guard(s.install_clip_c, load)  # a refusal (clips changed meanwhile) is said
            if s.state.path_c == load.path:
                self.statusBar().showMessage(f"Clip C: {path.name}", 5000)

        def failed(exc) -> None:
            if token is not self._opening_c:
                return
            self._opening_c = None
            self.controls.hide_progress("clips")
            self.show_error(f"{path.name} not opened as clip C: {_message(exc)}. Nothing was changed.")

        self.runner.start(job, done, failed)
        return True

    def clear_clip_c(self) -> None:
        """Remove clip C and its result (one undoable edit)."""
        self.session.set_clip_c(None)

    def open_samples(self) -> bool:
        return self.open_files([samples.sample_path("walk"), samples.sample_path("sneak")])

    def open_project(self, path: str | os.PathLike) -> bool:
        """Open a ``.stylecomp`` session: checked in full before anything changes.

        The document, every clip it names, their decomposition and the transfers it shows
        first are read and made in a worker (:meth:`EditSession.project_job`); the window
        keeps the session it has until then. A bad or damaged project (or a clip of it
        missing, damaged or that cannot be decomposed) is refused in one line with nothing
        changed; only a project that opens in full offers unsaved edits for saving and
        replaces the session, at once. Returns True when it is being opened.
        """
        path = Path(path)
        self._cancel_open()  # the newest open wins: clips being checked are not opened after it
        return self.check_project(
            path,
            f"Opening {path.name}",
            lambda load: self._project_checked(path, load),
            lambda exc: self._project_failed(path, exc),
        )

    def _project_failed(self, path: Path, exc: Exception) -> None:
        self.show_error(f"{path.name} not opened: {_message(exc)}. Nothing was changed.")
        if not self.session.has_clips:
            self.guard(self.open_samples)  # a first start always lands in a working editor

    def check_project(
        self,
        path: str | os.PathLike,
        what: str,
        done: Callable[[object], None],
        failed: Callable[[Exception], None],
        cancelled: Callable[[], None] | None = None,
    ) -> bool:
        """Read, validate and decompose a project file (or an autosave) in the worker, then
        ``done(load)`` (a :class:`~stylecomp.session.model.ProjectLoad` to install) or
        ``failed(exc)`` on the GUI thread; ``cancelled()`` instead when a newer open
        superseded it. The session does not change here."""
        job = self.session.project_job(path)
        if self._opening_project is not None:  # the newest project wins
            pending, self._opening_project = self._opening_project, None
            if pending.cancelled is not None:
                pending.cancelled()
        token = self._opening_project = _Pending(cancelled)
        self.statusBar().showMessage(f"{what}\u2026")
        self.controls.set_progress("clips", what, 0, 0)

        def finish(fn, arg) -> None:
            if token is not self._opening_project:
                return  # another open replaced this one: its result is never shown
            self._opening_project = None
            self.controls.hide_progress("clips")
            self.guard(fn, arg)

        self.runner.start(
            job,
            lambda load: finish(done, load),
            lambda exc: finish(failed, exc),
            lambda text, n, total: self.controls.set_progress("clips", f"{what}: {text}", n, total),
        )
        return True

    def _project_checked(self, path: Path, load) -> None:
        if not self._keep_or_discard_changes():
            self.statusBar().showMessage("Kept the session as it was", 5000)
            return
        self.install_checked(load)
        self._add_recent(path)
        self.statusBar().showMessage(f"Opened session {path.name}", 5000)

    def install_checked(self, load, **recovery) -> None:
        """Make a checked project the session (:meth:`EditSession.install_project`) and say
        what opening it clamped, dropped or left out."""
        self._cancel_open()
        self.session.install_project(load, **recovery)
        for note in self.session.open_notes:  # values clamped to the controls' ranges
            self.show_error(note)
        self._say_retarget()
        self._say_reference()

    def keep_or_discard_changes(self) -> bool:
        """Before something replaces the session (a recovery): offer to save the edits made.
        False when the user cancels (or the save did not happen). Clips still being checked
        are not opened after it."""
        if not self._keep_or_discard_changes():
            return False
        self._cancel_open()
        return True

    def _cancel_open(self) -> None:
        if self._opening_project is not None:
            pending, self._opening_project = self._opening_project, None
            self.controls.hide_progress("clips")
            if pending.cancelled is not None:
                pending.cancelled()
        if self._opening_c is not None:
            self._opening_c = None
            self.controls.hide_progress("clips")
            self.session.forget_unused_clips()
        if self._opening is not None:
            self._opening = None
            self.controls.hide_progress("clips")
            self.session.forget_unused_clips()

    def _keep_or_discard_changes(self) -> bool:
        if not (self.session.modified and self.session.has_clips):
            return True
        answer = self.ask_save()
        if answer == QMessageBox.StandardButton.Cancel:
            return False
        if answer == QMessageBox.StandardButton.Save:
            return self.save() is not None
        return True

    def open_dialog(self, clip: str | None = None) -> None:
        title = {"a": "Open clip A", "b": "Open clip B", "c": "Apply the style to clip C"}.get(
            clip, "Open clips or a session"
        )
        if clip == "c":
            path, _ = QFileDialog.getOpenFileName(self, title, self._last_folder(), "BVH motion (*.bvh)")
            paths = [path] if path else []
        else:
            paths, _ = QFileDialog.getOpenFileNames(self, title, self._last_folder(), FILE_FILTER)
        if paths:
            self._remember_folder(paths[0])
            self.open_files(paths, clip)

    def _last_folder(self) -> str:
        """The folder of the last file chosen in a dialog; never the package's own samples."""
        folder = self.settings.value(FOLDER_KEY, "")
        if folder and Path(folder).is_dir() and not _is_samples_folder(Path(folder)):
            return str(folder)
        for entry in self._recent():
            parent = Path(entry).parent
            if parent.is_dir() and not _is_samples_folder(parent):
                return str(parent)
        return str(Path.home())

    def _remember_folder(self, path: str | os.PathLike) -> None:
        folder = Path(path).expanduser().resolve().parent
        if not _is_samples_folder(folder):
            self.settings.setValue(FOLDER_KEY, str(folder))

    def _recent(self) -> list[str]:
        value = self.settings.value(RECENT_KEY, [])
        return [value] if isinstance(value, str) else list(value or [])

    def _add_recent(self, path: Path) -> None:
        entry = str(path.resolve())
        recent = [entry] + [r for r in self._recent() if r != entry]
        self.settings.setValue(RECENT_KEY, recent[:MAX_RECENT])
        self._fill_recent()

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        for entry in self._recent():
            action = self.recent_menu.addAction(Path(entry).name)
            action.setToolTip(entry)
            action.triggered.connect(lambda _c=False, e=entry: self.guard(self.open_recent, e))
        self.recent_menu.setEnabled(bool(self._recent()))

    def open_recent(self, entry: str) -> bool:
        """Open a recent file: a session as itself; a clip as A or B, asked (or remembered)."""
        if entry.endswith(PROJECT_SUFFIX):
            return self.open_files([entry])
        target = self.settings.value(RECENT_TARGET_KEY, "")
        if target not in ("a", "b"):
            target, remember = self.ask_clip_target(Path(entry).name)
            if target is None:
                return False
            if remember:
                self.settings.setValue(RECENT_TARGET_KEY, target)
        return self.open_files([entry], target)

    def dragEnterEvent(self, event) -> None:  # noqa: N802 - Qt override
        if dropped_paths(event.mimeData()):
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802 - Qt override
        paths = dropped_paths(event.mimeData())
        tile = self._tile_at(event.position().toPoint())
        self._dropped(tile.key if tile is not None else None, paths)
        event.acceptProposedAction()

    def _dropped(self, key: ViewKey | None, paths: list[str]) -> None:
        """Files dropped on a tile (its caption or picture) or elsewhere on the window."""
        clip = key.ident if key is not None and key.kind == "clip" else None
        if key is not None and key == ViewKey("result", APPLY):
            clip = "c"  # clip C's result tile takes a new clip C
        self.guard(self.open_files, paths, clip)

    def _tile_at(self, pos) -> ViewTile | None:
        widget = self.childAt(pos)
        while widget is not None and not isinstance(widget, ViewTile):
            widget = widget.parentWidget()
        return widget

    # ------------------------------------------------------------------ saving and export
    def save(self) -> Path | None:
        if self.session.project_path is None:
            return self.save_as()
        return self.session.save_project(self.session.project_path)

    def save_as(self) -> Path | None:
        s = self.session.state
        stems = [Path(p).stem for p in (s.path_a, s.path_b) if p]
        default = str(Path(self._last_folder()) / (" and ".join(stems) + PROJECT_SUFFIX))
        path, _ = QFileDialog.getSaveFileName(
            self, "Save session", default, "stylecomp session (*.stylecomp)"
        )
        if not path:
            return None
        self._remember_folder(path)
        saved = self.session.save_project(path)
        self._add_recent(saved)
        return saved

    def selected_result(self) -> str | None:
        """The result *Export BVH* writes: the one chosen under Output (the first by default)."""
        names = self.session.result_names()
        chosen = self.controls.export_choice.currentData()
        return chosen if chosen in names else (names[0] if names else None)

    def results_up_to_date(self) -> bool:
        """True when every result tile shows what the current settings give."""
        s = self.session
        return (
            s.decomposition is not None
            and not s.fit_pending
            and not self.opening
            and not any(s.live_pending(n) for n in s.result_names())
        )

    def _refuse_stale(self) -> None:
        if not self.results_up_to_date():
            raise StylecompError(
                "the results are being recomputed for the new settings; export once they are on screen"
            )

    def export_dialog(self) -> None:
        self._refuse_stale()
        name = self.selected_result()
        if name is None:
            raise StylecompError("open two clips first")
        default = str(Path(self._last_folder()) / f"{export_label(self.session, name)}.bvh")
        path, _ = QFileDialog.getSaveFileName(
            self,
            f"Export {result_title(name, self.session.result_amount(name), self.session.retargeted is not None)[0]}"
            " as BVH",
            default,
            "BVH motion (*.bvh)",
        )
        if path:
            self._remember_folder(path)
            self.export(name, _with_suffix(path))

    def export_all_dialog(self) -> ExportAllDialog:
        """*Export all*: a folder and the start of the names, every file listed before it is
        written (:class:`~stylecomp.app.export_dialog.ExportAllDialog`)."""
        self._refuse_stale()
        return ExportAllDialog.show_for(self)

    def export(self, name: str, path: str | os.PathLike, wait: bool = False) -> bool:
        """Export one result to exactly ``path``; over a source clip only when the user says so."""
        self._refuse_stale()
        allow = self._allow_source([path])
        if allow is None:
            return False
        job = self.session.export_job(name, path, allow_source=allow)
        self._write(job, wait)
        return True

    def export_all_names(self) -> list[str]:
        """What *Export all* writes: both directions, whatever is shown, and every scaled component."""
        return list(TRANSFERS) + [n for n in self.session.result_names() if n not in TRANSFERS]

    def export_targets(self, stem: str | os.PathLike) -> dict[str, Path]:
        """Every result's file for *Export all*: ``<stem> - walk with sneak's style.bvh``, ..."""
        stem = Path(stem).expanduser()
        stem = stem.with_suffix("") if stem.suffix.lower() == ".bvh" else stem
        return {
            n: stem.with_name(f"{stem.name} - {export_label(self.session, n)}.bvh")
            for n in self.export_all_names()
        }

    def export_all(self, stem: str | os.PathLike, wait: bool = False) -> bool:
        """Export every result (both directions always) with names that say what each one is.

        Files that are there already are replaced only when the user says so (one question
        for all of them, No by default: then none is written); a source clip among them is
        asked about as for any export. Returns True when the writing began."""
        self._refuse_stale()
        targets = self.export_targets(stem)
        existing = [p for p in existing_targets(targets) if not self.session.is_source(p)]
        if existing and not self.confirm(replace_question(existing)):
            self.statusBar().showMessage("Nothing exported: the files there were kept", 8000)
            return False
        allow = self._allow_source(list(targets.values()))
        if allow is None:
            return False
        jobs = [self.session.export_job(n, t, allow_source=allow) for n, t in targets.items()]
        self._write(lambda: [job() for job in jobs], wait)
        return True

    def _allow_source(self, paths) -> bool | None:
        """False when no path is a source clip, True when the user allows it, None to cancel."""
        sources = [Path(p).name for p in paths if self.session.is_source(p)]
        if not sources:
            return False
        if self.confirm(f"{', '.join(sources)} is a source clip. Overwrite it with the result?"):
            return True
        return None

    def _write(self, job: Callable, wait: bool, what: str = "Writing") -> None:
        """Run a file write in the worker, the controls live meanwhile: ``job`` holds what it
        writes already (taken when the user asked), so moving the slider changes nothing of it."""

        def finished() -> None:
            self._writing -= 1
            if not self._writing:
                self.controls.hide_progress("output")

        def done(result) -> None:
            finished()
            written = result if isinstance(result, list) else [result]
            self.statusBar().showMessage("Wrote " + ", ".join(Path(p).name for p in written), 8000)

        def failed(exc) -> None:
            finished()
            self.show_error(_line(exc))

        self._writing += 1
        self.controls.set_progress("output", f"{what}\u2026", 0, 0)
        self.background.start(job, done, failed)
        if wait:
            self.background.wait()

    def export_gif(self, key: ViewKey, path: str | os.PathLike, wait: bool = False) -> None:
        """Write an animated preview of one viewport's clip, GIF or MP4 by the suffix of
        ``path`` (rendered in a worker; MP4 needs the optional imageio-ffmpeg)."""
        tile = self.grid.tiles[key]
        points, parents, colour = self.presenter.points(key), self.presenter.parents(key), tile.colour
        # A GIF plays at most 50 fps: keep every n-th frame of a 120 fps clip.
        fps = self.session.base_motion("a").fps
        step = max(1, int(np.ceil(fps / GIF_FPS)))
        self._write(
            lambda: self._write_gif(points[::step], parents, path, fps / step, colour),
            wait,
            f"Rendering the preview {Path(path).name}",
        )

    @staticmethod
    def _write_gif(points, parents, path, fps, colour):
        """Render to a hidden file beside ``path`` and rename it over, so a failed or killed
        export leaves an existing preview as it was."""
        from stylecomp.io.files import replacing
        from stylecomp.render import export_animation

        with replacing(path, keep_suffix=True) as tmp:
            export_animation(points, parents, tmp, fps, colour=colour)
        return path

    def _gif_dialog(self, key: ViewKey) -> None:
        tile = self.grid.tiles[key]
        tag = self.presenter.text(key).title.replace("\u03a3", "sum").replace("'", "")
        default = str(Path(self._last_folder()) / f"{tag}.gif")
        path, chosen = QFileDialog.getSaveFileName(
            self, "Export preview", default, "Animated GIF (*.gif);;MP4 video (*.mp4)"
        )
        if path:
            self._remember_folder(path)
            if Path(path).suffix.lower() not in (".gif", ".mp4"):
                path += ".mp4" if "mp4" in chosen else ".gif"
            self.export_gif(tile.key, path)

    def closeEvent(self, event) -> None:  # noqa: N802 - Qt override
        if self.session.modified and self.session.has_clips:
            answer = self.ask_save()
            if answer == QMessageBox.StandardButton.Cancel or (
                answer == QMessageBox.StandardButton.Save and self.guard(self.save) is None
            ):
                event.ignore()
                return
        self.player.stop()
        self.runner.wait()
        if self.autosave is not None:
            self.autosave.close()  # a clean quit: nothing to recover at the next start
        event.accept()

    # ------------------------------------------------------------------ fitting
    def _start_fit(self) -> None:
        s = self.session
        if not s.fit_pending or s.state.fit_key() == self._failed_key:
            return  # nothing to fit, or this very fit just failed: wait for another edit
        if self.runner.busy:
            self._fit_again = True  # one fit at a time; the newest parameters go next
            return
        request = s.fit_request()
        self.statusBar().showMessage("Decomposing\u2026")
        self.controls.set_progress("decomposition", "Decomposing (independent components)", 1, 2)

        def stages(stage):
            decomp = EditSession.compute_decomposition(request)
            stage("Preparing the transfer", 2, 2)
            return decomp, EditSession.prepare_results(request, decomp)

        self.runner.start(
            stages,
            lambda done: self._fit_done(done, request),
            lambda exc: self._fit_failed(exc, request),
            lambda text, n, total: self.controls.set_progress("decomposition", text, n, total),
        )

    def _fit_done(self, done, request) -> None:
        decomp, prepared = done
        applied = self.session.apply_decomposition(decomp, request, prepared)
        if applied:
            self.statusBar().showMessage(f"Decomposed into {decomp.n_components_} components", 5000)
            self._say_retarget()
        if self._fit_again or self.session.fit_pending:
            self._fit_again = False
            self._fit_timer.start()

    def _fit_failed(self, exc: Exception, request) -> None:
        self._fit_again = False
        if self.session.abandon_fit(request):
            self.show_error(f"Decomposition failed: {_message(exc)}. The previous settings are back.")
        else:
            self._failed_key = request.key
            self.show_error(f"Decomposition failed: {_message(exc)}. Change a setting to try again.")
        self.controls.show_decomposition()

    def show_mapping(self) -> MappingDialog:
        """Open the joint mapping table (Clips > Joint mapping...)."""
        if not self.session.has_clips:
            raise StylecompError("open two clips to map B's joints onto A's")
        return MappingDialog.show_for(self)

    def _say_reference(self) -> None:
        """A clip whose file starts with a reference pose (a T-pose frame): that it is left
        out, and written back on export, in the status bar."""
        line = self.session.reference_note()
        if line:
            self.notify(line)

    def _say_retarget(self) -> None:
        """After a fit that put B onto A's skeleton: what was mapped, in the status bar."""
        lines = self.session.retarget_lines()
        if lines:
            low = self.session.retargeted.low_confidence()
            extra = f"; check {len(low)} low-confidence pair(s) in Clips > Joint mapping" if low else ""
            self.statusBar().showMessage(lines[0] + extra, 15000)

    def wait_for_fit(self, timeout_ms: int = 60000) -> None:
        """Start a pending fit now and wait for it, for the checks and transfer builds in the
        worker, and for what the worker makes after them: the merged tiles' content and the
        quality report of the results on screen (tests and scripts)."""
        clock = QElapsedTimer()
        clock.start()

        def waiting() -> bool:
            s = self.session
            failed = s.state.fit_key() == self._failed_key
            building = any(s.live_pending(n) for n in s.result_names()) if not s.fit_pending else False
            return self.runner.busy or self.opening or (s.fit_pending and not failed) or building

        while waiting() and clock.elapsed() < timeout_ms:
            if self.session.fit_pending and not self.runner.busy:
                self._fit_timer.stop()
                self._start_fit()
            elif not self.session.fit_pending and not self._building:
                self._results_timer.stop()
                self.guard(self._refresh_results)
            self.runner.wait(50)
            QCoreApplication.processEvents()
        QCoreApplication.processEvents()
        self._results_timer.stop()
        self.guard(self._refresh_results)
        if self._preview:  # the whole clips at the amount shown, not only the frame on screen
            self._complete_timer.stop()
            self.guard(self._complete_results)
        self.wait_for_background(max(timeout_ms - clock.elapsed(), 0))

    def wait_for_background(self, timeout_ms: int = 60000) -> None:
        """Make the quality report now (not after the slider's pause) and wait until it, the
        results' whole clips, the merged tiles' content and the files being written have
        landed (tests and scripts)."""
        clock = QElapsedTimer()
        clock.start()
        self._report_timer.stop()
        self.guard(self._show_report)
        dragging = self.controls.amount_slider.isSliderDown  # the report waits for the release

        timers = ((self._complete_timer, self._complete_results), (self._report_timer, self._show_report))

        def due() -> bool:
            return not dragging() and any(timer.isActive() for timer, _ in timers)

        while (self.background.busy or due()) and clock.elapsed() < timeout_ms:
            for timer, slot in timers if not dragging() else ():
                if timer.isActive():
                    timer.stop()
                    self.guard(slot)
            self.background.wait(50)
            QCoreApplication.processEvents()
        QCoreApplication.processEvents()

    # ------------------------------------------------------------------ viewports
    def refresh_views(self) -> None:
        """Make the grid show the session's viewports and load what changed into them."""
        s = self.session
        if s.fit_pending and (s.decomposition is not None or s.fit_at_hand):
            # The old components stay until the new fit lands; and an edit that brings its
            # fit (clips or a project opened, checked first) installs it at its end: the
            # tiles are refreshed then, once, not first with the clips alone.
            return
        new, removed = self.grid.sync(self.presenter.keys())
        for tile in new:
            tile.ticked.connect(self._tile_ticked)
            tile.gif_requested.connect(lambda key: self.guard(self._gif_dialog, key))
            tile.remove_requested.connect(lambda key: self.guard(self.session.remove_merge, key.ident))
            tile.files_dropped.connect(self._dropped)
            tile.maximise_requested.connect(self.grid.toggle_maximise)
            tile.exaggeration_chosen.connect(self._exaggerate)
            tile.view.gl_failed.connect(self._gl_failed)
            tile.view.camera_moved.connect(lambda *d, t=tile: self._camera_moved(t, *d))
        for key in removed:
            self._filled.pop(key, None)
            self._framed.pop(key, None)
            self.presenter.exaggeration.pop(key, None)
            if key.kind == "result":
                self._shown.pop(key.ident, None)
                self._preview.pop(key.ident, None)
        for key, tile in self.grid.tiles.items():
            self._fill(key, tile)
        self._show_ticks()
        self._show_exports()
        self._results_timer.start()
        self._show_frame(self.session.frame)

    def _fill(self, key: ViewKey, tile: ViewTile) -> None:
        token = self.presenter.content_token(key)
        if self._filled.get(key) == token and key.kind != "result":
            return
        tile.set_text(self.presenter.text(key))
        if key.kind == "result":
            return  # results load in _refresh_results
        if not self.presenter.content_ready(key):
            # A merge over a long take takes seconds to make: in the worker. Until it lands
            # the tile shows nothing (not another fit's or exaggeration's merge) and says so.
            if self._filled.pop(key, None) is not None:
                tile.view.clear()
            self._make_content(key)
            return
        self._filled[key] = token
        self._load(key, tile, self.presenter.points(key), follow=key.kind == "clip")

    def _make_content(self, key: ViewKey) -> None:
        """Make a merge tile's points and movement in the worker, then fill the tile (if it
        still shows that merge of that fit at that exaggeration)."""
        p, d = self.presenter, self.session.decomposition
        tag = (id(d), key.ident, p.exaggeration.get(key, 1.0))
        # Failures are said once per fit (each entry holds its decomposition: ids are reused).
        self._failed_merges = {t: f for t, f in self._failed_merges.items() if f is d}
        if tag in self._merging or tag in self._failed_merges:
            return
        self._merging.add(tag)

        def done(made) -> None:
            self._merging.discard(tag)
            p.install_content(made)  # another fit's is dropped
            tile = self.grid.tiles.get(key)
            if tile is not None:  # shown if it is the tile's; made again if not
                self.guard(self._fill, key, tile)
                self._show_frame(self.session.frame)

        def failed(exc) -> None:
            self._merging.discard(tag)
            self._failed_merges[tag] = d
            names = "+".join(str(i + 1) for i in key.ident)
            self.show_error(f"Merge {names} could not be made: {_line(exc)}")

        self.background.start(p.content_job(key), done, failed)

    def _load(self, key: ViewKey, tile: ViewTile, points: np.ndarray, follow: bool) -> None:
        """Put new content in a tile, framing it when what it is made of changed."""
        frame = self.presenter.frame_token(key)
        fit = self._framed.get(key) != frame
        self._framed[key] = frame
        p = self.presenter
        tile.set_points(points, p.parents(key), follow=follow, fit=fit, decor=p.decor(key, tile.colour))
        tile.view.set_ghost(p.ghost(key), p.ghost_colour(key))

    def _exaggerate(self, key: ViewKey, factor: float) -> None:
        self.presenter.exaggeration[key] = float(factor)
        tile = self.grid.tiles.get(key)
        if tile is not None:
            tile.set_exaggeration(factor)
            self.guard(self._fill, key, tile)
            self._show_frame(self.session.frame)

    def _camera_moved(self, source: ViewTile, d_yaw: float, d_pitch: float, zoom: float) -> None:
        if not self.link_action.isChecked():
            return
        for tile in self.grid.tiles.values():
            if tile is not source:
                tile.view.follow_camera(d_yaw, d_pitch, zoom)

    def _toggle_maximise_here(self) -> None:
        tile = self._tile_at(self.mapFromGlobal(self.cursor().pos()))
        key = tile.key if tile is not None else self.grid.maximised
        if key is None and self.grid.tiles:
            key = next(iter(self.grid.tiles))
        if key is not None:
            self.grid.toggle_maximise(key)

    def _tile_ticked(self, key: ViewKey, on: bool) -> None:
        s = self.session
        members = {key.ident} if key.kind == "component" else set(key.ident)
        ticked = set(s.ticked) | members if on else set(s.ticked) - members
        self.guard(s.set_ticked, sorted(ticked))
        self._show_ticks()

    def _show_ticks(self) -> None:
        s = self.session
        ticked = set(s.ticked)
        editable = not s.fit_pending and not self.runner.busy
        for key, tile in self.grid.tiles.items():
            if key.kind == "component":
                tile.set_checked(key.ident in ticked)
            elif key.kind == "merge":
                tile.set_checked(set(key.ident) <= ticked)
            tile.check.setEnabled(editable)

    def _show_exports(self) -> None:
        s = self.session
        names = s.result_names() if s.decomposition is not None else []
        on_a = s.retargeted is not None
        self.controls.show_exports(
            [(n, result_title(n, s.result_amount(n), on_a)[0]) for n in names],
            ready=self.results_up_to_date(),
        )

    def _refresh_results(self) -> None:
        s = self.session
        if s.decomposition is None or s.fit_pending:
            return
        self._build_pending()
        for name in s.result_names():
            key = ViewKey("result", name)
            tile = self.grid.tiles.get(key)
            if tile is None:
                continue
            text = self.presenter.text(key)
            if s.live_pending(name):  # being built: the previous result stays until it lands
                tile.set_text(text)
                tile.set_stats("updating\u2026 (the previous result is shown)")
                continue
            tile.set_text(text)
            live, amount = s.live(name), s.result_amount(name)
            shown = self._shown.get(name)
            if key not in self._filled or shown is None or shown[0] is not live:
                self._load_result(key, tile, live, amount)
            elif live is not None and shown[1] != amount:
                self._preview_result(name, amount)
        self._show_warp()
        self._show_exports()
        self._show_frame(s.frame)
        self._report_stale()
        self._report_timer.start()

    def _build_pending(self) -> None:
        """Build the transfers the settings ask for in the worker (a warp on a long take takes
        seconds); the tiles keep the previous results until they land."""
        jobs = {
            k: f
            for k, f in self.session.live_jobs().items()
            if k not in self._building and k not in self._failed_builds
        }
        if not jobs:
            return
        self._building |= set(jobs)
        state = self.session.state
        self.controls.set_progress("transfer", "Rebuilding the transfer (time warp, filter, feet)", 0, 0)

        amounts = {key: self.session.result_amount(key[1]) for key in jobs}  # key[1]: the result

        def build():
            built = {key: make() for key, make in jobs.items()}
            for key, live in built.items():
                # The whole clip at the amount on screen, remembered by the transfer: the
                # tile that loads it next finds it made (a long take's takes seconds).
                live.points(amounts[key])
            return built

        def done(built) -> None:
            self._building -= set(jobs)
            for key, live in built.items():
                self.session.install_live(key, live)
            self._results_timer.start()

        def failed(exc) -> None:
            self._building -= set(jobs)
            self._failed_builds |= set(jobs)  # said once; another setting tries again
            # The edit that asked for it is refused: the tiles, the controls and an export
            # show the settings of the results on screen, not ones that cannot be built.
            if self.session.abandon_edit(state):
                self.show_error(f"The transfer failed: {_message(exc)}. The previous settings are back.")
            else:
                self.show_error(f"The transfer failed: {_message(exc)}. Change a setting to try again.")

        self.runner.start(build, done, failed)

    def _load_result(self, key: ViewKey, tile: ViewTile, live, amount: float) -> None:
        """Load a result's whole clip: new settings, components or decomposition."""
        self._filled[key] = self.presenter.content_token(key)
        self._load(key, tile, self.presenter.result_points(key.ident), follow=True)
        self._shown[key.ident] = (live, amount)
        self._preview.pop(key.ident, None)

    def _preview_result(self, name: str, amount: float) -> None:
        """A slider move: the new amount at the frame on screen now, the whole clip later."""
        if self._preview.get(name, (None,))[0] != amount:
            self._preview[name] = (amount, {})
        dragging = self.controls.amount_slider.isSliderDown()
        self._complete_timer.start(COMPLETE_DELAY_MS if dragging else 0)
        # The pose itself is set by _show_frame, which _refresh_results calls next.

    def _show_preview_poses(self) -> None:
        """Give every previewed result's tile its pose at the frame it shows (cached per frame)."""
        s = self.session
        for name, (amount, poses) in self._preview.items():
            tile = self.grid.tiles.get(ViewKey("result", name))
            if tile is None or s.live(name, build=False) is None:
                continue
            frame = min(tile.view.frame, s.base_motion(s.result_timing(name)).num_frames - 1)
            pose = poses.get(frame)
            if pose is None:
                pose = poses[frame] = self.presenter.result_points(name, amount, frames=[frame])[0]
            tile.view.set_pose(pose, frame)

    def _complete_results(self) -> None:
        """Evaluate the previewed results' whole clips in the worker, so playback needs no
        engine work; one at a time. The tiles show the frame on screen at the new amount
        meanwhile, and take the whole clip when it lands if it is still that amount's."""
        s = self.session
        if s.decomposition is None or s.fit_pending or not self._preview:
            return
        if self._completing:
            self._complete_again = True  # the newest amount goes next
            return
        wanted = {}
        for name, (amount, _) in list(self._preview.items()):
            live = s.live(name, build=False)
            if (
                ViewKey("result", name) in self.grid.tiles
                and live is not None
                and s.result_amount(name) == amount
            ):
                wanted[name] = (live, amount)
            else:  # gone, not built, or another amount's on its way: not previewed any more
                del self._preview[name]
        if not wanted:
            return
        self._completing = True

        def evaluate():
            for live, amount in wanted.values():
                live.points(amount)  # remembered by the transfer for the GUI thread's look

        def landed(_result=None) -> None:
            self._completing = False
            for name, (live, amount) in wanted.items():
                tile = self.grid.tiles.get(ViewKey("result", name))
                preview = self._preview.get(name)
                if (
                    tile is None
                    or preview is None
                    or preview[0] != amount
                    or s.live(name, build=False) is not live
                ):
                    continue  # the user moved on: another amount's (or transfer's) is on its way
                tile.set_points(
                    self.presenter.result_points(name),
                    self.presenter.parents(tile.key),
                    follow=True,
                    fit=False,
                    decor=self.presenter.decor(tile.key, tile.colour),
                )
                self._shown[name] = (live, amount)
                del self._preview[name]
            if self._complete_again or self._preview:
                self._complete_again = False
                dragging = self.controls.amount_slider.isSliderDown()
                self._complete_timer.start(COMPLETE_DELAY_MS if dragging else 0)

        def failed(exc) -> None:
            self.guard(landed)  # evaluated on the GUI thread then: a refusal is said

        self.background.start(evaluate, landed, failed)

    def _clip_points(self, clip: str) -> np.ndarray:
        return self.presenter.clip_points(clip)

    def _tile_points(self, key: ViewKey) -> np.ndarray:
        return self.presenter.points(key)

    def _transfer_shown(self) -> str | None:
        """The transfer whose warp the curves panel shows (the first direction)."""
        names = [n for n in self.session.result_names() if n in TRANSFER_TITLES]
        return names[0] if names else None

    def _reported(self) -> list[str]:
        """The results whose quality reports the report panel shows: the first direction, and
        clip C's result beside it."""
        first = self._transfer_shown()
        return ([first] if first else []) + [n for n in self.session.result_names() if n == APPLY]

    def _show_warp(self) -> None:
        """Draw the warp when it changed (it does not depend on the amount)."""
        name = self._transfer_shown()
        live = self.session.live(name, build=False) if name else None
        shown = (name if live else None, live.warp if live else None)
        if shown[0] != self._warp_shown[0] or shown[1] is not self._warp_shown[1]:
            self._warp_shown = shown
            self.curves.show_warp(*shown)

    def _report_wanted(self) -> tuple[tuple, list]:
        """What the report panel should show a report of now, ``(what, jobs)``: per reported
        result ``(name, transfer, amount)`` (None where there is none to make: nothing ticked,
        a refit or a build under way), and the jobs that make them (:meth:`EditSession.report_job`)."""
        whats, jobs = [], []
        for name in self._reported():
            made = self.session.report_job(name)
            whats.append(None if made is None else made[0])
            jobs.append(None if made is None else made[1])
        return tuple(whats), jobs

    def _report_stale(self) -> None:
        """The settings moved on from the report on screen: say it is being updated (its
        numbers are of another amount, other ticks or another fit) until the new one lands."""
        wanted, _ = self._report_wanted()
        if wanted != self._report_shown and self._report_shown != ("updating",):
            self._report_shown = ("updating",)
            self.controls.show_report_updating()

    def _show_report(self) -> None:
        """Make the quality report of the results on screen in the worker (it evaluates the
        whole clip: seconds on a long take), one at a time; a report that lands for settings
        the user has since changed is dropped and the newest asked for."""
        if self.controls.amount_slider.isSliderDown():
            self._report_timer.start()  # not during a drag
            return
        wanted, jobs = self._report_wanted()
        if wanted == self._report_shown or wanted == self._reporting:
            return  # on screen, or on its way
        if not any(jobs):
            if any(self.session.live_pending(n) for n in self._reported()):
                self._report_stale()  # its transfer is being built: the report comes after it
                return
            self._report_shown = wanted
            self.controls.show_report("")
            return
        self._report_stale()
        if self._reporting is not None:
            return  # one at a time: the newest is asked for when this one lands
        self._reporting = wanted
        self.background.start(
            lambda: [None if job is None else job() for job in jobs],
            lambda reports: self._report_landed(wanted, reports, None),
            lambda exc: self._report_landed(wanted, None, exc),
        )

    def _report_landed(self, wanted: tuple, reports: list | None, exc: Exception | None) -> None:
        self._reporting = None
        if wanted != self._report_wanted()[0]:
            self.guard(self._show_report)  # made for settings left since: dropped
            return
        self._report_shown = wanted
        if exc is not None:
            self.controls.show_report("")
            self.notify(f"The quality report could not be made: {_line(exc)}")
            return
        parts = []
        for what, report in zip(wanted, reports or []):
            if what is None or not report:
                continue
            name, _, amount = what
            html = report_html(report)
            parts.append(f"<b>{result_title(name, amount)[0]}</b><br>{html}" if len(wanted) > 1 else html)
        self.controls.show_report("<br>".join(parts))

    def _show_frame(self, frame: int) -> None:
        s = self.session
        half = s.half(frame)
        for tile in self.grid.tiles.values():
            tile.set_frame(s.local_frame(tile.timing, frame), half if tile.timing == "ab" else None)
        if self._preview:
            self._show_preview_poses()

    def _gl_failed(self, message: str) -> None:
        """Say once that the viewports cannot draw (each shows the reason in place too)."""
        if message not in self.errors:
            self.show_error(message)

    def _fit_all(self) -> None:
        for tile in self.grid.tiles.values():
            tile.view.fit()

    # ------------------------------------------------------------------ help
    def show_shortcuts(self) -> None:
        self._help_box("Keyboard and mouse", help_pages.shortcuts_html(self.actions()))

    def show_walkthrough(self) -> None:
        self._help_box("How to transfer a style", help_pages.WALKTHROUGH)

    def show_about(self) -> None:
        self._help_box("About stylecomp", help_pages.about_html())

    def _help_box(self, title: str, html: str) -> None:
        box = QMessageBox(
            QMessageBox.Icon.NoIcon, f"stylecomp: {title}", html, QMessageBox.StandardButton.Close, self
        )
        box.setTextFormat(Qt.TextFormat.RichText)
        box.setWindowModality(Qt.WindowModality.NonModal)
        box.show()
        self.help_box = box

    # ------------------------------------------------------------------ chrome
    def _update_history(self, state) -> None:
        can_undo, can_redo = state
        s = self.session
        undo, redo = s.undo_description(), s.redo_description()
        self.undo_action.setEnabled(can_undo or bool(undo))
        self.redo_action.setEnabled(can_redo)
        self.undo_action.setText(f"&Undo {undo}" if undo else "&Undo")
        self.redo_action.setText(f"&Redo {redo}" if redo else "&Redo")

    def _update_title(self) -> None:
        s = self.session
        names = [Path(p).name for p in (s.state.path_a, s.state.path_b) if p]
        title = " + ".join(names) or "no clips"
        if s.project_path is not None:
            title = f"{s.project_path.name} ({title})"
        elif names:
            title = f"untitled ({title})"
        self.setWindowTitle(f"{title}[*] \u2014 stylecomp")
        self.setWindowModified(s.modified)
        self.status_label.setText(title)


class _Pending:
    """A project being checked in the worker; ``cancelled()`` when a newer open replaces it."""

    def __init__(self, cancelled: Callable[[], None] | None) -> None:
        self.cancelled = cancelled


def _is_samples_folder(folder: Path) -> bool:
    """True for the package's bundled samples (and the source tree's copy): never a default."""
    try:
        bundled = {Path(samples.sample_path(n)).resolve().parent for n in samples.SAMPLES}
    except Exception:  # noqa: BLE001 - no samples found: nothing to avoid
        return False
    folder = folder.resolve()
    return folder in bundled or (folder.name == "samples" and (folder.parent.name in ("data", "stylecomp")))


def _with_suffix(path: str) -> str:
    """The name as typed, with ``.bvh`` only when it has no suffix at all."""
    return path if Path(path).suffix else path + ".bvh"


def _message(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror or exc}"
    return str(exc) or type(exc).__name__


def _line(exc: BaseException) -> str:
    """:func:`_message` as one line (a worker's failure in the status bar): its first."""
    lines = _message(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__
