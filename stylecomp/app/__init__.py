"""The Qt editor: thin widgets over :class:`stylecomp.session.EditSession`.

Only this package imports Qt. :func:`run_editor` is what ``stylecomp`` (and
``stylecomp gui``) runs; :func:`open_editor` makes the window without entering the event
loop (tests and scripts).

For the end-to-end tests, :func:`run_editor` runs the Python file named by the environment
variable ``STYLECOMP_TEST_SCRIPT`` once the window is up, with ``window`` (the
:class:`~stylecomp.app.main_window.MainWindow`) in its namespace: a test drives a real editor
process that way, and can kill it (``tests/test_app_recovery.py``).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

TEST_SCRIPT_ENV = "STYLECOMP_TEST_SCRIPT"


def open_editor(paths: Sequence[str | os.PathLike] = (), settings=None, autosave: bool = True):
    """Show the editor on ``paths`` (two clips, one clip, a session) or the bundled walk and sneak.

    A QApplication must exist. If ``paths`` cannot be opened the error is shown and the
    samples are opened instead, so the user always lands in a working editor. ``settings``
    (a ``QSettings``) holds the recent files; the user's own by default. With ``autosave``
    unsaved work is autosaved into the state folder, and the work of editors that did not
    quit cleanly is offered for recovery (see :mod:`stylecomp.session.autosave`).
    """
    from stylecomp.session.autosave import AutosaveStore

    from .main_window import MainWindow
    from .theme import apply_theme

    from PySide6.QtWidgets import QApplication

    apply_theme(QApplication.instance())
    window = MainWindow(settings=settings, autosave=AutosaveStore() if autosave else None)
    window.show()
    opened = window.guard(window.open_files, list(paths)) if paths else None
    if not opened:
        window.guard(window.open_samples)
    if window.autosave is not None:
        window.autosave.offer()
    return window


def run_editor(paths: Sequence[str | os.PathLike] = ()) -> int:
    """Open the editor and run it until its window closes; returns the exit status."""
    from PySide6.QtWidgets import QApplication

    from .viewport import configure_gl

    configure_gl()  # the surface format and context sharing must precede the QApplication
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("stylecomp")
    app.setOrganizationName("stylecomp")
    window = open_editor(paths)  # kept alive by this frame while the loop runs
    from .recovery import report_unexpected_errors

    report_unexpected_errors(window)
    script = os.environ.get(TEST_SCRIPT_ENV)
    if script:
        from PySide6.QtCore import QTimer

        QTimer.singleShot(0, lambda: _run_test_script(script, window))
    return app.exec()


def _run_test_script(path: str, window) -> None:
    """Run a test's script in the running editor; a failure ends the editor with status 3."""
    import runpy
    import traceback

    from PySide6.QtWidgets import QApplication

    try:
        runpy.run_path(path, init_globals={"window": window}, run_name="__stylecomp_test__")
    except BaseException:  # noqa: BLE001 - the test reads the traceback and the status
        traceback.print_exc()
        sys.stderr.flush()
        QApplication.instance().exit(3)
