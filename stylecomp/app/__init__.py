"""The Qt editor: thin widgets over :class:`stylecomp.core.session.EditSession`.

Only this package imports Qt. :func:`run_editor` is what ``stylecomp`` (and
``stylecomp gui``) runs.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence


def run_editor(paths: Sequence[str | os.PathLike] = ()) -> int:
    """Open the editor on ``paths`` (two clips, one session) or on the bundled walk and sneak."""
    from PySide6.QtWidgets import QApplication

    from .viewport import configure_gl

    configure_gl()  # the surface format and context sharing must precede the QApplication
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("stylecomp")
    app.setOrganizationName("stylecomp")

    from .main_window import MainWindow
    from .theme import apply_theme

    apply_theme(app)
    window = MainWindow()
    window.show()
    opened = window.guard(window.open_files, list(paths)) if paths else window.guard(window.open_samples)
    if paths and not opened:
        window.guard(window.open_samples)
    return app.exec()
