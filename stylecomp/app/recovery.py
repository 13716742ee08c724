"""The editor's autosave and crash recovery: timers and the recovery prompt.

The files (where, atomic writes, which editors are alive) are
:mod:`stylecomp.session.autosave`'s; this module decides when to write and asks the user.
The session is autosaved :data:`AUTOSAVE_DELAY_MS` after the last edit (every change
restarts the wait, so a slider drag writes once, after it) and at most
:data:`AUTOSAVE_INTERVAL_MS` apart while edits keep coming. Only unsaved work is kept: a
session that matches its saved file has no autosave. A failed autosave is said once (not
every two seconds) and tried again at the next edit.

At start-up :meth:`Autosaver.offer` looks for the work of editors that did not quit
cleanly and offers it, newest first, in a prompt that does not block the window: Restore,
Discard, or Not now (kept for the next start).

:func:`report_unexpected_errors` is for the bugs no :meth:`MainWindow.guard` expected: an
exception escaping a Qt slot reaches ``sys.excepthook``, which PySide6 calls and then goes
on; the hook tells the user and autosaves at once, in case the next one is fatal.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, Qt, QTimer
from PySide6.QtWidgets import QMessageBox, QPushButton, QWidget

from stylecomp.core.errors import StylecompError
from stylecomp.session.autosave import AutosaveStore, Recovery, RecoveryChoice

if TYPE_CHECKING:
    from .main_window import MainWindow

AUTOSAVE_DELAY_MS = 2000
AUTOSAVE_INTERVAL_MS = 60000
# Session events after which there may be new work to keep (or none left, after a save).
_EDIT_EVENTS = ("history", "modified", "project")


class Autosaver(QObject):
    """Keeps a session's unsaved work in its :class:`AutosaveStore` and offers dead editors' work.

    It knows nothing of the window: what it needs from the editor comes as callbacks
    (:meth:`for_window` wires a :class:`~stylecomp.app.main_window.MainWindow`).

    Parameters
    ----------
    store : AutosaveStore
        This editor's autosave file.
    session : EditSession
        The session whose unsaved work is kept and into which a recovery is restored.
    parent : QWidget, optional
        The window the recovery prompt belongs to.
    show_error : callable(str)
        Tells the user of a failure (a box that does not block).
    notify : callable(str)
        Says something worth knowing without a box (the status bar).
    may_replace : callable() -> bool
        Asked before a recovery replaces the session: offers to save edits made meanwhile;
        False to keep them (the recovery is then not restored).
    guard : callable(fn, *args)
        Runs a user action so that a refusal becomes a message (the window's ``guard``).
    check : callable(path, what, done, failed), optional
        Reads, validates and decomposes an autosave off the GUI thread, then calls
        ``done(load)`` or ``failed(exc)`` (the window's ``check_project``); without it the
        autosave is read on this thread. Either way the session changes only once the
        whole of it has loaded.
    install : callable(load, recovered=True, project_path=...), optional
        Makes the checked autosave the session (the window's ``install_checked``; the
        session's ``install_project`` by default).
    """

    def __init__(
        self,
        store: AutosaveStore,
        session,
        parent: QWidget | None = None,
        *,
        show_error: Callable[[str], None],
        notify: Callable[[str], None],
        may_replace: Callable[[], bool],
        guard: Callable | None = None,
        check: Callable | None = None,
        install: Callable | None = None,
    ) -> None:
        super().__init__(parent)
        self.check = check or self._check_here
        self.install = install or session.install_project
        # The recovery being read and checked (a worker), or None.
        self.restoring: Recovery | None = None
        self.parent_widget = parent
        self.session = session
        self.store = store
        self.show_error = show_error
        self.notify = notify
        self.may_replace = may_replace
        self.guard = guard or (lambda fn, *args: fn(*args))
        self.pending = False
        self._failing = False
        self._closed = False
        self.recoveries: list[Recovery] = []
        self.box: QMessageBox | None = None
        self.buttons: dict[RecoveryChoice, QPushButton] = {}
        self._delay = QTimer(self)
        self._delay.setSingleShot(True)
        self._delay.setInterval(AUTOSAVE_DELAY_MS)
        self._delay.timeout.connect(self.save_now)
        self._clock = QTimer(self)
        self._clock.setInterval(AUTOSAVE_INTERVAL_MS)
        self._clock.timeout.connect(self._save_if_pending)
        self._clock.start()
        for name in _EDIT_EVENTS:
            session.events.connect(name, self._edited)

    @classmethod
    def for_window(cls, window: MainWindow, store: AutosaveStore) -> Autosaver:
        """An autosaver for an editor window's session, reporting through the window."""
        return cls(
            store,
            window.session,
            window,
            show_error=window.show_error,
            notify=window.notify,
            may_replace=window.keep_or_discard_changes,
            guard=window.guard,
            check=window.check_project,
            install=window.install_checked,
        )

    def _check_here(self, path, _what: str, done: Callable, failed: Callable, _cancelled=None) -> None:
        try:
            load = self.session.project_job(path)()
        except Exception as exc:  # noqa: BLE001 - handed on, as a worker would
            failed(exc)
        else:
            done(load)

    # ------------------------------------------------------------------ writing
    def notify_status(self, message: str) -> None:
        parent = self.parent_widget
        if parent is not None and hasattr(parent, "statusBar"):
            parent.statusBar().showMessage(message, 8000)

    def _edited(self, *_args) -> None:
        self.pending = True
        self._delay.start()

    def _save_if_pending(self) -> None:
        if self.pending:
            self.save_now()

    def save_now(self) -> Path | None:
        """Autosave the session now; remove the autosave when there is no unsaved work.

        Returns the autosave's path, or None when nothing was written (none needed, or the
        write failed: then the user is told once, and the previous autosave is kept).
        """
        self.pending = False
        self._delay.stop()
        session = self.session
        try:
            if not (session.modified and session.has_clips):
                self.store.discard()
                return None
            path = self.store.write(session)
        except OSError as exc:
            if not self._failing:
                self._failing = True
                self.show_error(
                    f"Autosave failed ({exc.strerror or exc}): {self.store.folder}. "
                    "Save the session to keep your changes."
                )
            return None
        self._failing = False
        return path

    def close(self) -> None:
        """A clean quit: no autosave is left, and unanswered offers wait for the next start."""
        if self._closed:
            return
        self._closed = True
        self._delay.stop()
        self._clock.stop()
        for name in _EDIT_EVENTS:
            self.session.events.disconnect(name, self._edited)
        for recovery in self.recoveries + ([self.restoring] if self.restoring is not None else []):
            recovery.release()
        self.recoveries.clear()
        self.restoring = None
        if self.box is not None:
            self.box.done(0)
            self.box = None
        try:
            self.store.close()
        except OSError:  # a state folder gone read-only must not keep the editor from quitting
            pass

    # ------------------------------------------------------------------ recovery
    def offer(self) -> list[Recovery]:
        """Find the autosaves of editors that did not quit cleanly and offer the newest.

        The prompt (:attr:`box`) does not block; each answer offers the next one. Returns
        what is offered.
        """
        try:
            self.recoveries = self.store.orphans()
        except OSError as exc:
            self.show_error(f"Cannot look for autosaved work in {self.store.folder}: {exc.strerror or exc}")
            return []
        for message in self.store.damaged:  # moved aside: the next start is clean
            self.show_error(message)
        self._prompt()
        return list(self.recoveries)

    def _prompt(self) -> None:
        self.box, self.buttons = None, {}
        if not self.recoveries:
            return
        recovery = self.recoveries[0]
        box = QMessageBox(
            QMessageBox.Icon.Question,
            "stylecomp: recover unsaved work",
            f"stylecomp did not quit cleanly. Restore its {recovery.describe()}?",
            parent=self.parent_widget,
        )
        if recovery.restorable:
            box.setInformativeText("Not now keeps it for the next start.")
        else:
            message = f"The autosaved session cannot be restored: {recovery.problem}."
            box.setInformativeText(message + " Not now keeps it for when the file is back.")
            self.notify(message)
        self.buttons = {
            "restore": box.addButton("Restore", QMessageBox.ButtonRole.AcceptRole),
            "discard": box.addButton("Discard", QMessageBox.ButtonRole.DestructiveRole),
            "later": box.addButton("Not now", QMessageBox.ButtonRole.RejectRole),
        }
        self.buttons["restore"].setEnabled(recovery.restorable)
        box.setDefaultButton(self.buttons["restore" if recovery.restorable else "later"])
        box.setEscapeButton(self.buttons["later"])
        box.buttonClicked.connect(self._clicked)
        self.box = box
        # Modeless: the editor behind it stays usable (an edit made first is offered for
        # saving before a restore replaces it).
        box.setWindowModality(Qt.WindowModality.NonModal)
        box.show()

    def _clicked(self, button) -> None:
        choice = next((c for c, b in self.buttons.items() if b is button), "later")
        self.guard(self.answer, choice)

    def answer(self, choice: RecoveryChoice) -> bool:
        """Act on the prompt's answer for the autosave it shows; True when a restore began.

        ``"restore"`` reads, validates and decomposes it (in a worker, with a window), then
        asks to save edits made meanwhile and opens it; a damaged autosave, or one whose
        clips are damaged or cannot be decomposed, is said in one line with the session and
        the autosave as they were. ``"discard"`` deletes it, ``"later"`` keeps it for the
        next start. The next autosave is offered after (after the restore, for a restore).
        """
        if not self.recoveries or self.restoring is not None:
            return False
        recovery = self.recoveries.pop(0)
        if self.box is not None:
            self.box.done(0)
            self.box, self.buttons = None, {}
        if choice == "restore":
            try:
                self._restore(recovery)  # the next offer comes once it is done
            except BaseException:
                self.restoring = None
                recovery.release()
                self._prompt()
                raise
            return True
        try:
            if choice == "discard":
                recovery.discard()
            else:
                recovery.release()
        finally:
            self._prompt()
        return False

    def _restore(self, recovery: Recovery) -> None:
        """Read, validate and decompose the autosave (a worker), then ask to save edits made
        meanwhile and replace the session; a damaged autosave or clip is said, with the
        session and the autosave as they were."""
        kept = f"; the autosave is kept in {recovery.path}"
        if not recovery.restorable:  # before asking to save anything
            raise StylecompError(f"cannot restore the autosaved session: {recovery.problem}{kept}")
        self.restoring = recovery

        def done(load) -> None:
            self.restoring = None
            try:
                if not self.may_replace():
                    recovery.release()  # kept for the next start
                    return
                self.install(load, recovered=True, project_path=recovery.project_file())
                # The restored work goes into this editor's own autosave before the dead
                # editor's goes: at no moment is it in neither.
                if self.save_now() is None:
                    recovery.release()
                else:
                    recovery.discard()
                self.notify_status(f"Restored the {recovery.describe()}")
            except BaseException:
                recovery.release()
                raise
            finally:
                self._prompt()

        def failed(exc) -> None:
            self.restoring = None
            recovery.release()
            self.show_error(f"The autosaved session was not restored: {exc}{kept}. Nothing was changed.")
            self._prompt()

        def cancelled() -> None:  # another open replaced it: as "Not now"
            self.restoring = None
            recovery.release()
            self._prompt()

        self.check(recovery.path, "Restoring the unsaved work", done, failed, cancelled)


def report_unexpected_errors(window: MainWindow) -> None:
    """Make ``sys.excepthook`` tell the user of an unexpected error and autosave at once.

    The previous hook still runs first (the traceback on stderr, for a bug report).
    """
    previous = sys.excepthook

    def hook(kind, exc, tb) -> None:
        previous(kind, exc, tb)
        if issubclass(kind, (KeyboardInterrupt, SystemExit)):
            return
        try:
            kept = window.autosave is not None and window.autosave.save_now() is not None
            window.show_error(
                f"Unexpected error ({kind.__name__}: {exc}); the editor goes on"
                + ("; your changes are autosaved" if kept else "")
                + ". Please report it with the details printed on the terminal."
            )
        except Exception:  # noqa: BLE001 - the window itself may be what broke; stderr has it
            pass

    sys.excepthook = hook
