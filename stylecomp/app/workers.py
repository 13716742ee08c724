"""Run slow work (fits, exports) off the GUI thread and hand the result back to it.

A :class:`Task` is a ``QRunnable`` on the global ``QThreadPool``; its ``done`` and ``failed``
signals live on a ``QObject`` created on the GUI thread, so Qt queues their delivery to the
GUI thread, where the session model may be touched. The function itself must not touch the
session or any widget.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, QRunnable, QThreadPool, Signal


class _Signals(QObject):
    done = Signal(object)
    failed = Signal(object)  # the exception
    finished = Signal()
    progress = Signal(str, int, int)  # stage, its number from 1, the number of stages


class Task(QRunnable):
    """``fn()`` in a worker thread; ``done(result)`` or ``failed(exception)`` on the GUI thread."""

    def __init__(self, fn: Callable[..., Any], staged: bool = False) -> None:
        super().__init__()
        self._fn = fn
        self._staged = staged
        self.signals = _Signals()
        # The pool must not delete the runnable while its signals may still be queued.
        self.setAutoDelete(False)

    def run(self) -> None:  # worker thread
        try:
            result = self._fn(self._stage) if self._staged else self._fn()
        except Exception as exc:  # noqa: BLE001 - every failure must reach the user
            exc.__traceback_text__ = traceback.format_exc()
            self.signals.failed.emit(exc)
        else:
            self.signals.done.emit(result)
        finally:
            self.signals.finished.emit()

    def _stage(self, text: str, number: int, stages: int) -> None:  # worker thread
        self.signals.progress.emit(text, number, stages)


class TaskRunner(QObject):
    """Starts tasks, keeps them alive until they finish, and hands their results on.

    Results pass through the runner's own slots, so when the runner (a child of the window)
    is destroyed Qt drops the queued deliveries with it: a fit that finishes after its window
    closed reaches nobody, instead of widgets that no longer exist.
    """

    busy_changed = Signal(bool)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._running: dict[_Signals, tuple[Task, Callable, Callable, Callable | None]] = {}
        self._pool = QThreadPool.globalInstance()

    @property
    def busy(self) -> bool:
        return bool(self._running)

    def start(
        self,
        fn: Callable[..., Any],
        done: Callable[[Any], None],
        failed: Callable[[Exception], None],
        progress: Callable[[str, int, int], None] | None = None,
    ) -> Task:
        """Run ``fn()`` in a worker; ``done(result)`` or ``failed(exc)`` on the GUI thread.

        With ``progress``, ``fn`` is called as ``fn(stage)`` and may call ``stage(text, n,
        stages)`` as it goes; ``progress(text, n, stages)`` then runs on the GUI thread.
        """
        task = Task(fn, staged=progress is not None)
        task.signals.progress.connect(self._progress)
        task.signals.done.connect(self._done)
        task.signals.failed.connect(self._failed)
        task.signals.finished.connect(self._finished)
        was_busy = self.busy
        self._running[task.signals] = (task, done, failed, progress)
        if not was_busy:
            self.busy_changed.emit(True)
        self._pool.start(task)
        return task

    def _entry(self):
        return self._running.get(self.sender())

    def _done(self, result: Any) -> None:
        entry = self._entry()
        if entry is not None:
            entry[1](result)

    def _failed(self, exc: Exception) -> None:
        entry = self._entry()
        if entry is not None:
            entry[2](exc)

    def _progress(self, text: str, number: int, stages: int) -> None:
        entry = self._entry()
        if entry is not None and entry[3] is not None:
            entry[3](text, number, stages)

    def _finished(self) -> None:
        self._running.pop(self.sender(), None)
        if not self._running:
            self.busy_changed.emit(False)

    def wait(self, msecs: int = 30000) -> bool:
        """Block until every task is done (for shutdown and tests)."""
        return self._pool.waitForDone(msecs)
