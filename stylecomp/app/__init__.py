"""The Qt editor: thin widgets over :class:`stylecomp.session.EditSession`.

Only this package imports Qt. :func:`run_editor` is what ``stylecomp`` (and
``stylecomp gui``) runs; :func:`open_editor` makes the window without entering the event
loop (tests and scripts). The end-to-end tests drive a real editor process through
``tests/editor_launcher.py``, which calls :func:`run_editor` with a ``ready`` callback; the
released editor itself runs no outside code.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence


def open_editor(paths: Sequence[str | os.PathLike] = (), settings=None, autosave: bool = True):
    """Show the editor on ``paths`` (two clips, one clip, a session) or the bundled walk and sneak.

    A QApplication must exist. If ``paths`` cannot be opened the error is shown and the
    samples are opened instead, so the user always lands in a working editor. ``settings``
    (a ``QSettings``) holds the recent files; the user's own by default. With ``autosave``
    unsaved work is autosaved into the state folder, and the work of editors that did not
    quit cleanly is offered for recovery (see :mod:`stylecomp.session.autosave`).
    """
    from PySide6.QtWidgets import QApplication

    from stylecomp.session.autosave import AutosaveStore

    from .main_window import MainWindow
    from .theme import apply_theme

    apply_theme(QApplication.instance())
    window = MainWindow(settings=settings, autosave=AutosaveStore() if autosave else None)
    window.show()
    # A pair that cannot be decomposed is refused in the worker; the window then opens the
    # samples itself, so the user always lands in a working editor.
    opened = window.guard(window.open_files, list(paths)) if paths else None
    if not opened:
        window.guard(window.open_samples)
    if window.autosave is not None:
        window.autosave.offer()
    return window


def run_editor(paths: Sequence[str | os.PathLike] = (), ready: Callable | None = None) -> int:
    """Open the editor and run it until its window closes; returns the exit status.

    ``ready(window)``, when given, runs once the window is up, inside the event loop (the
    test launcher passes one); the exit status is 3 when it raises.
    """
    from PySide6.QtWidgets import QApplication

    from .viewport import configure_gl

    configure_gl()  # the surface format and context sharing must precede the QApplication
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("stylecomp")
    app.setOrganizationName("stylecomp")
    window = open_editor(paths)  # kept alive by this frame while the loop runs
    from .recovery import report_unexpected_errors

    report_unexpected_errors(window)
    if ready is not None:
        from PySide6.QtCore import QTimer

        QTimer.singleShot(0, lambda: _call_ready(ready, window))
    return app.exec()


def _call_ready(ready: Callable, window) -> None:
    import traceback

    from PySide6.QtWidgets import QApplication

    try:
        ready(window)
    except BaseException:  # noqa: BLE001 - the caller reads the traceback and the status
        traceback.print_exc()
        sys.stderr.flush()
        QApplication.instance().exit(3)
