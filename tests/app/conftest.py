"""The editor's fixtures. A window needs a display: :mod:`app_support` finds or starts one when
a test asks for a window (the presenter's tests, which need none, never import it)."""

from __future__ import annotations

import sys

import pytest


@pytest.fixture(autouse=True)
def delete_closed_widgets():
    """After each test, delete the widgets it closed (pytest-qt closes them and calls
    ``deleteLater``, which only a running event loop carries out): otherwise the windows of
    earlier tests, their GL viewports and timers, pile up and slow every later test."""
    yield
    if "PySide6.QtCore" not in sys.modules:  # a test that never imported Qt made no widgets
        return
    from PySide6.QtCore import QCoreApplication, QEvent

    if QCoreApplication.instance() is not None:
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)


@pytest.fixture
def window(qtbot, tmp_path, fitted):
    """The editor on the bundled walk and sneak, decomposed (the module's fit)."""
    from app_support import SNEAK, WALK, make_window

    from stylecomp.io import bvh
    from stylecomp.session import EditSession

    session = EditSession(bvh)
    session.open_clips(WALK, SNEAK)
    session.apply_decomposition(fitted[1], fitted[0])
    w = make_window(qtbot, tmp_path, session)
    w.wait_for_fit()
    yield w
    w.session.set_playing(False)
    w._error_box.done(0)
