"""The Qt editor: thin widgets over :class:`stylecomp.core.session.EditSession`.

Only this package imports Qt. :func:`run_editor` is what ``stylecomp`` (and
``stylecomp gui``) runs; :func:`open_editor` makes the window without entering the event
loop (tests and scripts).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence


def open_editor(paths: Sequence[str | os.PathLike] = (), settings=None):
    """Show the editor on ``paths`` (two clips, one clip, a session) or the bundled walk and sneak.

    A QApplication must exist. If ``paths`` cannot be opened the error is shown and the
    samples are opened instead, so the user always lands in a working editor. ``settings``
    (a ``QSettings``) holds the recent files; the user's own by default.
    """
    from .main_window import MainWindow
    from .theme import apply_theme

    from PySide6.QtWidgets import QApplication

    apply_theme(QApplication.instance())
    window = MainWindow(settings=settings)
    window.show()
    opened = window.guard(window.open_files, list(paths)) if paths else None
    if not opened:
        window.guard(window.open_samples)
    return window


def run_editor(paths: Sequence[str | os.PathLike] = ()) -> int:
    """Open the editor and run it until its window closes; returns the exit status."""
    from PySide6.QtWidgets import QApplication

    from .viewport import configure_gl

    configure_gl()  # the surface format and context sharing must precede the QApplication
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("stylecomp")
    app.setOrganizationName("stylecomp")
    window = open_editor(paths)  # noqa: F841 - kept alive by this frame while the loop runs
    return app.exec()
