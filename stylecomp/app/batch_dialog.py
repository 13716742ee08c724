"""File > Batch...: the editor's current settings applied to many clips, in the background.

The dialog takes a style clip (clip B by default), the base clips the user chooses and an
output folder, and runs :func:`stylecomp.batch.run_batch` with the window's settings, in a
worker thread: the same outputs (``<base stem>__<style stem>.bvh``, each with its report),
the same ``batch-report.json``/``.csv`` and the same skipping of up-to-date jobs as
``stylecomp batch``. The components are ``auto`` whatever is ticked: component indices belong
to the decomposition of one pair, and every job is a pair of its own.

With 0 workers the jobs run one after another in the editor's process; with more, on a
local Dask cluster of that many processes. Progress arrives per job on the GUI thread; Stop
lets the running job finish and starts no other; closing the window stops the batch.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

from PySide6.QtCore import QObject, QThreadPool, Signal
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QDialog,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QListWidget,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from stylecomp.batch import job_settings, run_batch, style_jobs, write_batch_report
from stylecomp.core.errors import StylecompError

from .workers import Task

BVH_FILTER = "BVH motion (*.bvh)"


def settings_of(state) -> dict:
    """Batch settings from the editor's state (an ``EditState``), components ``auto``."""
    fit = state.fit
    return job_settings(
        k=fit.n_components if fit.n_components is not None else 5,
        variance=fit.variance,
        representation=fit.representation,
        seed=fit.seed,
        up=fit.up,
        components="auto",
        amount=state.amount,
        warp_dof=state.warp_dof,
        cutoff=state.cutoff_hz,
        keep_feet=state.keep_feet,
        mask=None if state.mask is None else list(state.mask),
    )


def describe(settings: dict) -> str:
    """The settings in one line, as the dialog shows them."""
    size = (
        f"{100 * settings['variance']:g} % variance"
        if settings["variance"] is not None
        else f"k = {settings['k']}"
    )
    cutoff = "no filter" if settings["cutoff"] is None else f"cutoff {settings['cutoff']:g} Hz"
    body = "whole body" if settings["mask"] is None else "mask " + ", ".join(settings["mask"])
    feet = "feet kept" if settings["keep_feet"] else "feet free"
    return (
        f"{settings['representation']}, {size}, seed {settings['seed']}, components auto, amount "
        f"{settings['amount']:g}, warp on {settings['warp_dof']}, {cutoff}, {feet}, {body}"
    )


class _Progress(QObject):
    """Per-job progress from the batch thread, queued to the GUI thread."""

    job = Signal(object, object)  # Entry, counts


class BatchDialog(QDialog):
    """The batch dialog of a :class:`~stylecomp.app.main_window.MainWindow`.

    Attributes
    ----------
    result : BatchResult or None
        The last batch's result, once it finished.
    """

    COLUMNS = ("base", "status", "message")

    def __init__(self, window) -> None:
        super().__init__(window)
        self.window_ = window
        self.setWindowTitle("Batch: apply the current settings to many clips")
        self.result = None
        self._task: Task | None = None
        self._stop = threading.Event()
        self._rows: dict[str, int] = {}
        self._progress = _Progress(self)
        self._progress.job.connect(self._job_done)
        stop = self._stop  # not self: the window's end must reach the batch thread after the dialog's
        window.destroyed.connect(lambda *_: stop.set())
        self._build()
        state = window.session.state
        if state.path_b:
            self.style_edit.setText(str(state.path_b))
        self.refresh_settings()

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        layout = QVBoxLayout(self)
        form = QFormLayout()
        self.style_edit = QLineEdit()
        self.style_edit.setPlaceholderText("the clip whose style every base gets")
        form.addRow("Style clip", self._with_button(self.style_edit, "Choose\u2026", self.choose_style))
        self.bases = QListWidget()
        self.bases.setSelectionMode(QAbstractItemView.SelectionMode.ExtendedSelection)
        self.bases.setMinimumHeight(90)
        self.bases.setMaximumHeight(150)
        buttons = QVBoxLayout()
        self.add_button = QPushButton("Add clips\u2026")
        self.add_button.clicked.connect(self.choose_bases)
        self.remove_button = QPushButton("Remove")
        self.remove_button.clicked.connect(self.remove_selected)
        buttons.addWidget(self.add_button)
        buttons.addWidget(self.remove_button)
        buttons.addStretch(1)
        row = QHBoxLayout()
        row.addWidget(self.bases, 1)
        row.addLayout(buttons)
        holder = QWidget()
        holder.setLayout(row)
        row.setContentsMargins(0, 0, 0, 0)
        form.addRow("Base clips", holder)
        self.out_edit = QLineEdit()
        self.out_edit.setPlaceholderText("where the results, their reports and batch-report.csv go")
        form.addRow("Output folder", self._with_button(self.out_edit, "Choose\u2026", self.choose_folder))
        self.settings_label = QLabel()
        self.settings_label.setWordWrap(True)
        form.addRow("Settings", self.settings_label)
        self.workers_spin = QSpinBox()
        self.workers_spin.setRange(0, 256)
        self.workers_spin.setValue(_cores())
        self.workers_spin.setSpecialValueText("0 (in the editor, one at a time)")
        self.workers_spin.setToolTip(
            "Processes of a local Dask cluster; 0 runs the jobs in the editor's process"
        )
        form.addRow("Workers", self.workers_spin)
        self.force_check = QCheckBox("Redo results that are up to date")
        form.addRow("", self.force_check)
        layout.addLayout(form, 0)
        self.bar = QProgressBar()
        self.bar.setFormat("%v of %m jobs")
        self.bar.setValue(0)
        layout.addWidget(self.bar)
        self.status = QLabel("Choose the base clips and an output folder.")
        self.status.setWordWrap(True)
        layout.addWidget(self.status)
        self.table = QTableWidget(0, len(self.COLUMNS))
        self.table.setHorizontalHeaderLabels([c.capitalize() for c in self.COLUMNS])
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(2, QHeaderView.ResizeMode.Stretch)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.verticalHeader().setVisible(False)
        layout.addWidget(self.table, 1)
        row = QHBoxLayout()
        row.addStretch(1)
        self.run_button = QPushButton("Run")
        self.run_button.setDefault(True)
        self.run_button.clicked.connect(self.start)
        self.stop_button = QPushButton("Stop")
        self.stop_button.setEnabled(False)
        self.stop_button.clicked.connect(self.stop)
        self.close_button = QPushButton("Close")
        self.close_button.clicked.connect(self.close)
        for b in (self.run_button, self.stop_button, self.close_button):
            row.addWidget(b)
        layout.addLayout(row)
        self.resize(720, 560)

    @staticmethod
    def _with_button(edit: QLineEdit, text: str, slot) -> QWidget:
        holder = QWidget()
        row = QHBoxLayout(holder)
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(edit, 1)
        button = QPushButton(text)
        button.clicked.connect(slot)
        row.addWidget(button)
        return holder

    # ------------------------------------------------------------------ choosing
    def _folder(self) -> str:
        return str(Path(self.style_edit.text()).parent) if self.style_edit.text() else ""

    def choose_style(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Style clip", self._folder(), BVH_FILTER)
        if path:
            self.style_edit.setText(path)

    def choose_bases(self) -> None:
        paths, _ = QFileDialog.getOpenFileNames(self, "Base clips", self._folder(), BVH_FILTER)
        self.add_bases(paths)

    def choose_folder(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Output folder", self._folder())
        if path:
            self.out_edit.setText(path)

    def add_bases(self, paths) -> None:
        have = {self.bases.item(i).text() for i in range(self.bases.count())}
        for p in map(str, paths):
            if p not in have:
                self.bases.addItem(p)
                have.add(p)

    def remove_selected(self) -> None:
        for item in self.bases.selectedItems():
            self.bases.takeItem(self.bases.row(item))

    def base_paths(self) -> list[Path]:
        return [Path(self.bases.item(i).text()) for i in range(self.bases.count())]

    def refresh_settings(self) -> dict:
        """The window's current settings (components auto), shown in the dialog."""
        settings = settings_of(self.window_.session.state)
        self.settings_label.setText(describe(settings))
        return settings

    # ------------------------------------------------------------------ running
    @property
    def running(self) -> bool:
        return self._task is not None

    def start(self) -> bool:
        """Start the batch; False (with the reason in the dialog) when it cannot start."""
        if self.running:
            return False
        try:
            jobs, out = self._jobs()
        except (StylecompError, OSError) as exc:
            self._say(str(exc) if not isinstance(exc, OSError) else f"{exc.filename}: {exc.strerror or exc}")
            return False
        self._stop.clear()
        self.result = None
        self._rows = {}
        self.table.setRowCount(len(jobs))
        for i, job in enumerate(jobs):
            self._rows[str(job.output)] = i
            for c, text in enumerate((job.base.name, "waiting", "")):
                self.table.setItem(i, c, QTableWidgetItem(text))
        self.bar.setRange(0, len(jobs))
        self.bar.setValue(0)
        workers, force = self.workers_spin.value(), self.force_check.isChecked()
        self._say(
            f"Running {len(jobs)} jobs" + (f" on {workers} local workers\u2026" if workers else "\u2026")
        )
        progress, stop = self._progress.job.emit, self._stop.is_set

        def work():
            if workers == 0:
                result = run_batch(jobs, None, force=force, progress=progress, stop=stop)
            else:
                from stylecomp.batch import local_client

                with local_client(workers) as client:
                    result = run_batch(jobs, client, force=force, progress=progress, stop=stop)
            write_batch_report(result, out)
            return result

        self._task = Task(work)
        self._task.signals.done.connect(self._finished)
        self._task.signals.failed.connect(self._failed)
        self._set_running(True)
        QThreadPool.globalInstance().start(self._task)
        return True

    def _jobs(self):
        style = self.style_edit.text().strip()
        if not style:
            raise StylecompError("Choose the style clip.")
        bases = self.base_paths()
        if not bases:
            raise StylecompError("Add at least one base clip.")
        out = self.out_edit.text().strip()
        if not out:
            raise StylecompError("Choose the output folder.")
        out = Path(out)
        jobs = style_jobs(Path(style), bases, out, self.refresh_settings())
        from stylecomp.batch import check_jobs

        check_jobs(jobs)
        out.mkdir(parents=True, exist_ok=True)
        return jobs, out

    def stop(self) -> None:
        if self.running:
            self._stop.set()
            self._say("Stopping after the jobs that are running\u2026")

    def _job_done(self, entry, counts: dict) -> None:
        row = self._rows.get(str(entry.job.output))
        if row is not None:
            self.table.item(row, 1).setText(entry.status)
            self.table.item(row, 2).setText(
                entry.message
                if entry.status == "failed"
                else f"{entry.job.output.name} ({entry.seconds:.2f} s)"
            )
        self.bar.setValue(counts["done"])
        self._say(
            f"{counts['done']} of {counts['total']} done: {counts['ok']} ok, {counts['failed']} failed, "
            f"{counts['skipped']} skipped"
        )

    def _finished(self, result) -> None:
        self._task = None
        self.result = result
        self._set_running(False)
        c = result.counts
        out = Path(self.out_edit.text())
        self._say(
            f"Done: {c['ok']} ok, {c['failed']} failed, {c['skipped']} skipped in {result.seconds:.1f} s. "
            f"Table: {out / 'batch-report.csv'}"
        )

    def _failed(self, exc: Exception) -> None:
        self._task = None
        self._set_running(False)
        text = (
            f"{exc.filename}: {exc.strerror or exc}"
            if isinstance(exc, OSError) and exc.filename
            else str(exc)
        )
        self._say(f"The batch stopped: {text or type(exc).__name__}")

    def _set_running(self, running: bool) -> None:
        self.run_button.setEnabled(not running)
        self.stop_button.setEnabled(running)
        for w in (
            self.style_edit,
            self.bases,
            self.out_edit,
            self.add_button,
            self.remove_button,
            self.workers_spin,
            self.force_check,
        ):
            w.setEnabled(not running)

    def _say(self, text: str) -> None:
        self.status.setText(text)

    def wait(self, msecs: int = 60000) -> bool:
        """Block until the batch is done (tests, closing); True when it is."""
        from PySide6.QtCore import QCoreApplication, QElapsedTimer

        clock = QElapsedTimer()
        clock.start()
        while self.running and clock.elapsed() < msecs:
            QThreadPool.globalInstance().waitForDone(20)
            QCoreApplication.processEvents()
        return not self.running

    def closeEvent(self, event) -> None:  # noqa: N802 - Qt override
        if self.running:
            self.stop()
            self.wait()
        super().closeEvent(event)

    @classmethod
    def show_for(cls, window) -> BatchDialog:
        """The window's batch dialog (made once, kept), shown and raised with fresh settings."""
        dialog = getattr(window, "_batch_dialog", None)
        if dialog is None:
            dialog = window._batch_dialog = cls(window)
        dialog.refresh_settings()
        dialog.show()
        dialog.raise_()
        return dialog


def _cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)
