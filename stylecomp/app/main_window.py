"""The editor window: the paper's Figure 2 as a tool.

Viewports (clips, results, the sum of the components, every component, every merge) fill a
reflowing grid; the side panel holds the controls; below are the timeline and the curves.
The window owns no editing state: everything lives in the :class:`EditSession`, which the
widgets observe and change through its methods. Fits and file writes run in workers
(:mod:`stylecomp.app.workers`); their results are applied here on the GUI thread.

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
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QScrollArea,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from stylecomp import samples
from stylecomp.session.autosave import AutosaveStore
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import point_parents, world_positions
from stylecomp.session import PROJECT_SUFFIX, EditSession
from stylecomp.io import bvh
from stylecomp.render.palette import PALETTE

from .controls import ControlPanel
from .curves import CurvesPanel
from .recovery import Autosaver
from .timeline import Player, TimelineBar
from .viewgrid import ViewGrid, ViewKey, ViewTile
from .workers import TaskRunner

RECENT_KEY = "recent_files"
MAX_RECENT = 10
# A burst of parameter edits (spin box arrows) starts one fit, after this pause (ms).
FIT_DEBOUNCE_MS = 250
TRANSFER_TITLES = {
    "a_gets_b": ("A with B's style", "Clip A's motion and timing with the ticked components of clip B"),
    "b_gets_a": ("B with A's style", "Clip B's motion and timing with the ticked components of clip A"),
}
# The quality report is computed once the slider settles, not on every drag step (ms).
REPORT_DELAY_MS = 200
# A slider move shows the result at the frame on screen at once; the whole clip at the new
# amount is evaluated when the drag pauses this long (ms), or at once when it is released.
COMPLETE_DELAY_MS = 150
GIF_FPS = 30
FILE_FILTER = "Motion capture or session (*.bvh *.stylecomp);;BVH motion (*.bvh);;stylecomp session (*.stylecomp)"


class MainWindow(QMainWindow):
    """The stylecomp editor.

    Parameters
    ----------
    session : EditSession, optional
        The model to edit (a new one reading and writing BVH by default).
    settings : QSettings, optional
        Where recent files are kept (the user's stylecomp settings by default).
    autosave : AutosaveStore, optional
        Where unsaved work is autosaved (:mod:`stylecomp.app.recovery`); None: nowhere.
    """

    def __init__(self, session: EditSession | None = None, settings: QSettings | None = None,
                 autosave: AutosaveStore | None = None) -> None:
        super().__init__()
        self.session = session or EditSession(bvh)
        self.settings = settings or QSettings("stylecomp", "stylecomp")
        self.errors: list[str] = []
        self.runner = TaskRunner(self)
        self.player = Player(self.session, self)
        self._filled: dict[ViewKey, object] = {}
        self._points_cache: dict[str, tuple] = {}
        # Per result: the LiveTransfer/LiveScale and amount whose whole clip its tile holds,
        # and, while the slider moves, the amount shown with the poses computed so far.
        self._shown: dict[str, tuple[object, float]] = {}
        self._preview: dict[str, tuple[float, dict[int, np.ndarray]]] = {}
        self._warp_shown: tuple = (None, None)
        self._fit_again = False
        self._failed_key: tuple | None = None
        self._results_timer = self._single_shot(0, self._refresh_results)
        self._fit_timer = self._single_shot(FIT_DEBOUNCE_MS, self._start_fit)
        self._report_timer = self._single_shot(REPORT_DELAY_MS, self._show_report)
        self._complete_timer = self._single_shot(COMPLETE_DELAY_MS, self._complete_results)
        self._build_ui()
        self._build_actions()
        self._observe()
        self.autosave = None if autosave is None else Autosaver(self, autosave)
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
            lambda every: self.guard(self.export_all_dialog if every else self.export_dialog))
        self.controls.save_requested.connect(lambda: self.guard(self.save))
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
        side = QScrollArea()
        side.setWidget(self.controls)
        side.setWidgetResizable(True)
        side.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        side.setMinimumWidth(350)
        side.setMaximumWidth(420)
        main = QSplitter(Qt.Orientation.Horizontal)
        main.addWidget(left)
        main.addWidget(side)
        main.setStretchFactor(0, 1)
        main.setStretchFactor(1, 0)
        self.setCentralWidget(main)
        self.busy_bar = QProgressBar()
        self.busy_bar.setRange(0, 0)
        self.busy_bar.setMaximumWidth(140)
        self.busy_bar.setMaximumHeight(12)
        self.busy_bar.hide()
        self.status_label = QLabel()
        self.statusBar().addPermanentWidget(self.status_label)
        self.statusBar().addPermanentWidget(self.busy_bar)
        self._error_box = QMessageBox(QMessageBox.Icon.Warning, "stylecomp", "", QMessageBox.StandardButton.Ok, self)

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
        file = menu.addMenu("&File")
        self.open_action = self._action("&Open\u2026", self.open_dialog, QKeySequence.StandardKey.Open,
                                        "Open two BVH clips (A and B), one clip (replaces B) or a session")
        file.addAction(self.open_action)
        file.addAction(self._action("Open clip &A\u2026", lambda: self.open_dialog("a"), tip="Replace clip A"))
        file.addAction(self._action("Open clip &B\u2026", lambda: self.open_dialog("b"), tip="Replace clip B"))
        self.recent_menu = file.addMenu("Open &recent")
        self._fill_recent()
        file.addAction(self._action("Open bundled &samples", self.open_samples,
                                    tip="The bundled walk and sneak"))
        file.addSeparator()
        self.save_action = self._action("&Save session", self.save, QKeySequence.StandardKey.Save,
                                        "Save every parameter and selection as a .stylecomp project")
        file.addAction(self.save_action)
        file.addAction(self._action("Save session &as\u2026", self.save_as, QKeySequence.StandardKey.SaveAs))
        file.addSeparator()
        self.export_action = self._action("&Export result as BVH\u2026", self.export_dialog, "Ctrl+E",
                                          "Write the result (or every result) as BVH")
        file.addAction(self.export_action)
        file.addAction(self._action("Export &all results\u2026", self.export_all_dialog, "Ctrl+Shift+E",
                                    "Write both directions (and scaled clips) at once"))
        file.addSeparator()
        file.addAction(self._action("&Quit", self.close, QKeySequence.StandardKey.Quit))
        edit = menu.addMenu("&Edit")
        self.undo_action = self._action("&Undo", s.undo, QKeySequence.StandardKey.Undo, "Undo the last edit")
        self.redo_action = self._action("&Redo", s.redo, ["Ctrl+Shift+Z", "Ctrl+Y"], "Redo the undone edit")
        edit.addAction(self.undo_action)
        edit.addAction(self.redo_action)
        edit.addSeparator()
        edit.addAction(self._action("&Swap clips A and B", s.swap_clips, tip="Make clip A clip B and refit"))
        edit.addAction(self._action("&Merge ticked components", s.merge_ticked, "Ctrl+M",
                                    "Show the ticked components together in a new viewport"))
        view = menu.addMenu("&View")
        view.addAction(self._action("&Play / pause", lambda: s.set_playing(not s.playing), "Space"))
        view.addAction(self._action("Previous frame", lambda: s.step(-1), "Left"))
        view.addAction(self._action("Next frame", lambda: s.step(1), "Right"))
        view.addAction(self._action("First frame", lambda: s.set_frame(0), "Home"))
        view.addAction(self._action("Last frame", lambda: s.set_frame(s.num_frames - 1), "End"))
        view.addSeparator()
        view.addAction(self._action("&Fit every view", self._fit_all, "F", "Frame every skeleton again"))
        self._update_history((False, False))

    def _observe(self) -> None:
        ev = self.session.events
        for name in ("clips", "decomposition", "merges", "scales", "transfer"):
            ev.connect(name, lambda *_a: self.guard(self.refresh_views))
        ev.connect("ticked", lambda _t: self._show_ticks())
        ev.connect("results", self._results_timer.start)
        ev.connect("frame", self._show_frame)
        ev.connect("fit_needed", lambda _r: self._fit_timer.start())
        ev.connect("history", self._update_history)
        ev.connect("modified", lambda _m: self._update_title())
        ev.connect("project", lambda _p: self._update_title())
        ev.connect("clips", lambda _c: self._update_title())
        self.runner.busy_changed.connect(self._set_busy)
        # A release settles the amount the drag already shows: no "results" event follows,
        # so the whole clips are evaluated now rather than after the drag's pause.
        self.controls.amount_slider.sliderReleased.connect(
            lambda: self._complete_timer.start(0) if self._preview else None)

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

    def confirm(self, question: str) -> bool:
        """Ask a yes/no question (blocking; tests replace it)."""
        answer = QMessageBox.question(self, "stylecomp", question)
        return answer == QMessageBox.StandardButton.Yes

    def ask_save(self) -> QMessageBox.StandardButton:
        """Save, Discard or Cancel before the session is closed (blocking; tests replace it)."""
        buttons = (QMessageBox.StandardButton.Save | QMessageBox.StandardButton.Discard
                   | QMessageBox.StandardButton.Cancel)
        return QMessageBox.question(self, "stylecomp", "Save the changes to this session?", buttons)

    def _set_busy(self, busy: bool) -> None:
        self.busy_bar.setVisible(busy)
        self.controls.set_busy(busy)
        self._show_ticks()

    # ------------------------------------------------------------------ opening
    def open_files(self, paths: list[str | os.PathLike], clip: str | None = None) -> bool:
        """Open a session, two clips (A then B), or one clip (as ``clip``, default B)."""
        paths = [Path(p) for p in paths]
        projects = [p for p in paths if p.suffix == PROJECT_SUFFIX]
        if projects:
            return self.open_project(projects[0])
        if len(paths) > 2:
            raise StylecompError(f"open one or two clips at a time, not {len(paths)}")
        if not self._keep_or_discard_changes():
            return False
        if len(paths) == 2:
            self.session.open_clips(paths[0], paths[1])
        elif clip == "a":
            self.session.open_clips(path_a=paths[0])
        else:
            self.session.open_clips(path_b=paths[0])
        for p in paths:
            self._add_recent(p)
        self.statusBar().showMessage("Opened " + " and ".join(p.name for p in paths), 5000)
        return True

    def open_samples(self) -> bool:
        return self.open_files([samples.sample_path("walk"), samples.sample_path("sneak")])

    def open_project(self, path: str | os.PathLike) -> bool:
        if not self._keep_or_discard_changes():
            return False
        self.session.open_project(path)
        self._add_recent(Path(path))
        self.statusBar().showMessage(f"Opened session {Path(path).name}", 5000)
        for note in self.session.open_notes:  # values clamped to the controls' ranges
            self.show_error(note)
        return True

    def _keep_or_discard_changes(self) -> bool:
        """Before other clips or a session replace these: offer to save the edits made."""
        if not self.session.modified:
            return True
        answer = self.ask_save()
        if answer == QMessageBox.StandardButton.Cancel:
            return False
        if answer == QMessageBox.StandardButton.Save:
            return self.save() is not None
        return True

    def open_dialog(self, clip: str | None = None) -> None:
        title = {"a": "Open clip A", "b": "Open clip B"}.get(clip, "Open clips or a session")
        paths, _ = QFileDialog.getOpenFileNames(self, title, self._last_folder(), FILE_FILTER)
        if paths:
            self.open_files(paths, clip)

    def _last_folder(self) -> str:
        recent = self._recent()
        return str(Path(recent[0]).parent) if recent else str(Path.home())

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
            clip = None if entry.endswith(PROJECT_SUFFIX) else "b"
            action.triggered.connect(lambda _c=False, e=entry, c=clip: self.guard(self.open_files, [e], c))
        self.recent_menu.setEnabled(bool(self._recent()))

    def dragEnterEvent(self, event) -> None:  # noqa: N802 - Qt override
        if _dropped_paths(event):
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:  # noqa: N802 - Qt override
        paths = _dropped_paths(event)
        tile = self._tile_at(event.position().toPoint())
        clip = tile.key.ident if tile is not None and tile.key.kind == "clip" else None
        self.guard(self.open_files, paths, clip)
        event.acceptProposedAction()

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
        path, _ = QFileDialog.getSaveFileName(self, "Save session", self._default_name(PROJECT_SUFFIX),
                                              "stylecomp session (*.stylecomp)")
        if not path:
            return None
        saved = self.session.save_project(path)
        self._add_recent(saved)
        return saved

    def _default_name(self, suffix: str, tag: str = "") -> str:
        s = self.session.state
        stems = [Path(p).stem for p in (s.path_a, s.path_b) if p]
        name = "_".join(stems) + (f"_{tag}" if tag else "") + suffix
        return str(Path(self._last_folder()) / name)

    def export_dialog(self) -> None:
        names = self.session.result_names()
        if len(names) > 1:
            self.export_all_dialog()
            return
        path, _ = QFileDialog.getSaveFileName(self, "Export result as BVH", self._default_name(".bvh", names[0]),
                                              "BVH motion (*.bvh)")
        if path:
            self.export(names[0], path)

    def export_all_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export every result: choose a base name",
                                              self._default_name(".bvh"), "BVH motion (*.bvh)")
        if path:
            self.export_all(path)

    def export(self, name: str, path: str | os.PathLike, wait: bool = False) -> bool:
        """Export one result; a write over a source clip needs the user's confirmation."""
        allow = self._allow_source([path])
        if allow is None:
            return False
        job = self.session.export_job(name, path, allow_source=allow)
        self._write(job, wait)
        return True

    def export_all(self, stem: str | os.PathLike, wait: bool = False) -> bool:
        """Export every result as ``<stem>_<result>.bvh``."""
        stem = Path(stem)
        stem = stem.with_suffix("") if stem.suffix.lower() == ".bvh" else stem
        targets = {n: stem.with_name(f"{stem.name}_{n}.bvh") for n in self.session.result_names()}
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

    def _write(self, job: Callable, wait: bool) -> None:
        def done(result) -> None:
            written = result if isinstance(result, list) else [result]
            self.statusBar().showMessage("Wrote " + ", ".join(Path(p).name for p in written), 8000)

        self.runner.start(job, done, lambda exc: self.show_error(_message(exc)))
        if wait:
            self.runner.wait()

    def export_gif(self, key: ViewKey, path: str | os.PathLike, wait: bool = False) -> None:
        """Write an animated preview of one viewport's clip, GIF or MP4 by the suffix of
        ``path`` (rendered in a worker; MP4 needs the optional imageio-ffmpeg)."""
        tile = self.grid.tiles[key]
        points, parents, colour = self._tile_points(key), self._parents(key), tile.colour
        # A GIF plays at most 50 fps: keep every n-th frame of a 120 fps clip.
        fps = self.session.base_motion("a").fps
        step = max(1, int(np.ceil(fps / GIF_FPS)))
        self._write(lambda: self._write_gif(points[::step], parents, path, fps / step, colour), wait)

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
        tag = tile.title.text().split("</b>")[0].split("<b>")[-1].replace(" ", "_").replace("'", "")
        path, chosen = QFileDialog.getSaveFileName(self, "Export preview", self._default_name(".gif", tag),
                                                   "Animated GIF (*.gif);;MP4 video (*.mp4)")
        if path:
            if Path(path).suffix.lower() not in (".gif", ".mp4"):
                path += ".mp4" if "mp4" in chosen else ".gif"
            self.export_gif(key, path)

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
        self.runner.start(lambda: _fit_and_prepare(request),
                          lambda done: self._fit_done(done, request), lambda exc: self._fit_failed(exc, request))

    def _fit_done(self, done, request) -> None:
        decomp, prepared = done
        applied = self.session.apply_decomposition(decomp, request, prepared)
        if applied:
            self.statusBar().showMessage(f"Decomposed into {decomp.n_components_} components", 5000)
        if self._fit_again or self.session.fit_pending:
            self._fit_again = False
            self._fit_timer.start()

    def _fit_failed(self, exc: Exception, request) -> None:
        self._fit_again = False
        self._failed_key = request.key
        self.show_error(f"Decomposition failed: {_message(exc)}. The previous components are kept; undo to go back.")
        self.controls.show_decomposition()

    def wait_for_fit(self, timeout_ms: int = 60000) -> None:
        """Start a pending fit now and wait for it (tests and scripts)."""
        clock = QElapsedTimer()
        clock.start()

        def waiting() -> bool:
            failed = self.session.state.fit_key() == self._failed_key
            return self.runner.busy or (self.session.fit_pending and not failed)

        while waiting() and clock.elapsed() < timeout_ms:
            if self.session.fit_pending and not self.runner.busy:
                self._fit_timer.stop()
                self._start_fit()
            self.runner.wait(50)
            QCoreApplication.processEvents()
        QCoreApplication.processEvents()
        self._results_timer.stop()
        self.guard(self._refresh_results)

    # ------------------------------------------------------------------ viewports
    def _view_keys(self) -> list[ViewKey]:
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

    def refresh_views(self) -> None:
        """Make the grid show the session's viewports and load what changed into them."""
        if self.session.fit_pending and self.session.decomposition is not None:
            return  # the old components stay until the new fit lands
        new, removed = self.grid.sync(self._view_keys())
        for tile in new:
            tile.ticked.connect(self._tile_ticked)
            tile.gif_requested.connect(lambda key: self.guard(self._gif_dialog, key))
            tile.remove_requested.connect(lambda key: self.guard(self.session.remove_merge, key.ident))
            tile.view.gl_failed.connect(self._gl_failed)
        for key in removed:
            self._filled.pop(key, None)
            if key.kind == "result":
                self._shown.pop(key.ident, None)
                self._preview.pop(key.ident, None)
        for key, tile in self.grid.tiles.items():
            self._fill(key, tile)
        self._show_ticks()
        self._results_timer.start()
        self._show_frame(self.session.frame)

    def _content_token(self, key: ViewKey) -> object:
        """What a tile shows; a tile is reloaded only when this changes."""
        s = self.session
        if key.kind == "clip":  # the clip as decomposed: the same object across refits
            return id(s.base_motion(key.ident))
        return id(s.decomposition)

    def _fill(self, key: ViewKey, tile: ViewTile) -> None:
        token = self._content_token(key)
        if self._filled.get(key) == token and key.kind != "result":
            return
        self._describe(key, tile)
        if key.kind == "result":
            return  # results load in _refresh_results
        first = key not in self._filled
        self._filled[key] = token
        tile.set_points(self._tile_points(key), self._parents(key), follow=key.kind == "clip", fit=first or key.kind == "clip")

    def _parents(self, key: ViewKey) -> np.ndarray:
        """Parents of the points a tile draws: its clip's skeleton (A's for the joined views)."""
        s = self.session
        if key.kind == "clip":
            clip = key.ident
        elif key.kind == "result":
            clip = s.result_timing(key.ident)
        else:
            clip = "a"
        return point_parents(s.base_motion(clip).skeleton)

    def _tile_points(self, key: ViewKey) -> np.ndarray:
        s = self.session
        if key.kind == "clip":
            return self._clip_points(key.ident)
        if key.kind == "result":
            return s.result_points(key.ident)
        if key.kind == "sum":
            return s.component_points(range(s.num_components))
        if key.kind == "component":
            return s.component_points([key.ident])
        return s.component_points(key.ident)

    def _describe(self, key: ViewKey, tile: ViewTile) -> None:
        s, d = self.session, self.session.decomposition
        if key.kind == "clip":
            motion = s.base_motion(key.ident)
            path = Path(s.state.path_a if key.ident == "a" else s.state.path_b)
            tile.timing = key.ident
            tile.set_title(f"{key.ident.upper()} \u00b7 {path.stem}", PALETTE.a if key.ident == "a" else PALETTE.b,
                           f"Clip {key.ident.upper()}: {path}. Drop a BVH file here to replace it.")
            tile.set_stats(f"{motion.num_frames} frames \u00b7 {motion.fps:.4g} fps \u00b7 {motion.duration:.1f} s"
                           f" \u00b7 {path.name}")
        elif key.kind == "result":
            title, tip = _result_title(key.ident, s.result_amount(key.ident))
            tile.timing = s.result_timing(key.ident)
            tile.set_title(title, PALETTE.result, tip + ". Export it with File > Export.")
        elif key.kind == "sum":
            tile.set_title("\u03a3 all components", PALETTE.sum,
                           "The sum of every component: the decomposition's approximation m'ab of the joined clip")
            tile.set_stats(f"explains {100 * d.explained_variance_:.1f} % of the variance \u00b7 A then B")
        elif key.kind == "component":
            i = key.ident
            tile.set_title(f"Component {i + 1}", PALETTE.component(i),
                           f"Style component {i + 1}: E{{x}} + PA u{i + 1} e{i + 1}, over clip A then clip B")
            tile.set_stats(f"variance {100 * d.variance_share_[i]:.1f} % \u00b7 separation {d.separation_[i]:.2f}",
                           "Share of the variance it explains, and how clearly it separates the clips (0 to 1)")
            tile.set_suggested(i in d.suggested_)
        else:
            names = "+".join(str(i + 1) for i in key.ident)
            tile.set_title(f"Merge {names}", PALETTE.merged, f"Components {names} together (paper eq. 4)")
            share = sum(d.variance_share_[i] for i in key.ident)
            tile.set_stats(f"variance {100 * share:.1f} % \u00b7 components {names}")
        if key.kind in ("sum", "component", "merge"):
            tile.timing = "ab"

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

    def _refresh_results(self) -> None:
        s = self.session
        if s.decomposition is None or s.fit_pending:
            return
        for name in s.result_names():
            key = ViewKey("result", name)
            tile = self.grid.tiles.get(key)
            if tile is None:
                continue
            self._describe(key, tile)
            live, amount = s.live(name), s.result_amount(name)
            shown = self._shown.get(name)
            if key not in self._filled or shown is None or shown[0] is not live:
                self._load_result(key, tile, live, amount)
            elif live is not None and shown[1] != amount:
                self._preview_result(name, amount)
            label = "amount" if name in TRANSFER_TITLES else "factor"
            timing = f"clip {tile.timing.upper()}'s timing and path"
            tile.set_stats(f"{label} {amount:.2f} \u00b7 {timing}" if live is not None
                           else "unchanged: tick a style component")
        self._show_warp()
        self._show_frame(s.frame)
        self._report_timer.start()

    def _load_result(self, key: ViewKey, tile: ViewTile, live, amount: float) -> None:
        """Load a result's whole clip: new settings, components or decomposition."""
        first = key not in self._filled
        self._filled[key] = self._content_token(key)
        tile.set_points(self.session.result_points(key.ident), self._parents(key), follow=True, fit=first)
        tile.view.set_ghost(self._clip_points(tile.timing) if live is not None else None)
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
            if tile is None:
                continue
            frame = min(tile.view.frame, s.base_motion(s.result_timing(name)).num_frames - 1)
            pose = poses.get(frame)
            if pose is None:
                pose = poses[frame] = s.result_points(name, amount, frames=[frame])[0]
            tile.view.set_pose(pose, frame)

    def _complete_results(self) -> None:
        """Evaluate the previewed results' whole clips, so playback needs no engine work."""
        s = self.session
        if s.decomposition is None or s.fit_pending:
            return
        for name, (amount, _) in list(self._preview.items()):
            tile = self.grid.tiles.get(ViewKey("result", name))
            live = s.live(name)
            if tile is not None and live is not None and s.result_amount(name) == amount:
                tile.set_points(s.result_points(name), self._parents(tile.key), follow=True, fit=False)
                self._shown[name] = (live, amount)
        self._preview.clear()

    def _clip_points(self, clip: str) -> np.ndarray:
        """World points of a clip as decomposed, cached per decomposition."""
        motion = self.session.base_motion(clip)
        cached = self._points_cache.get(clip)
        if cached is None or cached[0] is not motion:  # identity: a refit keeps the clip's motion
            self._points_cache[clip] = cached = (motion, world_positions(motion, end_sites=True))
        return cached[1]

    def _transfer_shown(self) -> str | None:
        """The transfer whose warp and report the panels show (the first direction)."""
        names = [n for n in self.session.result_names() if n in TRANSFER_TITLES]
        return names[0] if names else None

    def _show_warp(self) -> None:
        """Draw the warp when it changed (it does not depend on the amount)."""
        name = self._transfer_shown()
        live = self.session.live(name) if name else None
        shown = (name if live else None, live.warp if live else None)
        if shown[0] != self._warp_shown[0] or shown[1] is not self._warp_shown[1]:
            self._warp_shown = shown
            self.curves.show_warp(*shown)

    def _show_report(self) -> None:
        s = self.session
        if self.controls.amount_slider.isSliderDown():
            self._report_timer.start()  # not during a drag: it evaluates the whole clip
            return
        name = self._transfer_shown()
        report = s.result_report(name) if name and not s.fit_pending else None
        self.controls.show_report(_report_text(report) if report else "")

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

    # ------------------------------------------------------------------ chrome
    def _update_history(self, state) -> None:
        can_undo, can_redo = state
        self.undo_action.setEnabled(can_undo)
        self.redo_action.setEnabled(can_redo)

    def _update_title(self) -> None:
        s = self.session
        names = [Path(p).name for p in (s.state.path_a, s.state.path_b) if p]
        title = " + ".join(names) or "no clips"
        if s.project_path is not None:
            title = f"{s.project_path.name} ({title})"
        self.setWindowTitle(f"{title}[*] \u2014 stylecomp")
        self.setWindowModified(s.modified)
        self.status_label.setText(title)


def _fit_and_prepare(request):
    """The worker's job: the fit, and the transfers it will show first (off the GUI thread)."""
    decomp = EditSession.compute_decomposition(request)
    return decomp, EditSession.prepare_results(request, decomp)


def _message(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror or exc}"
    return str(exc) or type(exc).__name__


def _dropped_paths(event) -> list[str]:
    mime = event.mimeData()
    if not mime.hasUrls():
        return []
    paths = [u.toLocalFile() for u in mime.urls() if u.isLocalFile()]
    return [p for p in paths if Path(p).suffix.lower() in (".bvh", PROJECT_SUFFIX)]


def _result_title(name: str, amount: float) -> tuple[str, str]:
    if name in TRANSFER_TITLES:
        return TRANSFER_TITLES[name]
    _, clip, index = name.split("_")
    component = int(index) + 1
    return (f"{clip.upper()}, component {component} \u00d7{amount:g}",
            f"Clip {clip.upper()} with its own component {component} scaled by {amount:g}")


def _report_text(report: dict) -> str:
    """The quality report's key measures, one short line each (rich text)."""
    lines = []
    posture = report.get("posture")
    if posture:
        lines.append(f"Posture to style: {posture['base_to_style']:.1f} \u2192 {posture['result_to_style']:.1f}"
                     f" ({100 * (1 - posture['ratio']):.0f} % closer)")
    skate = report.get("foot_skating")
    if skate:
        lines.append(f"Foot skating: {skate['result']:.1f} (base {skate['base']:.1f}) units/s")
    bones = report.get("bone_length")
    if bones:
        lines.append(f"Bone lengths: within {100 * bones['max_relative_error']:.2g} %")
    jerk = report.get("jerk")
    if jerk:
        lines.append(f"Jerk: {jerk['ratio']:.2f}\u00d7 the base's")
    lines += [f"<i>{n}</i>" for n in report.get("notes", [])]
    return "<br>".join(lines)
