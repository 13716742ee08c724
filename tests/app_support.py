"""What the editor tests share: a display, the window fixtures and pixel probes.

The editor's viewports are native GL windows, and ``QT_QPA_PLATFORM=offscreen`` cannot
make a GL context for them, so the app tests run on the ``xcb`` platform: under
``xvfb-run`` (``scripts/test`` does that when there is no display) or, with no display at
all, on an Xvfb started here. Importing this module sets that up (or skips the importing
test module when no display can be had), so a test module imports it before anything else
from Qt, and imports the fixtures it uses by name.

Most tests start from the bundled walk and sneak with a decomposition fitted once per
module (the ``fitted`` fixture of ``tests/conftest.py``; the worker's fit path is tested on
its own); the ``window`` fixture is in ``tests/app/conftest.py``. No test opens a blocking dialog:
errors go to ``window.errors`` and the status bar, and the questions the window asks
(``confirm``, ``ask_save``) are replaced.
"""

from __future__ import annotations

import numpy as np
import pytest
from xdisplay import require_display

require_display("1600x1000x24")

from PySide6.QtCore import QSettings  # noqa: E402
from PySide6.QtWidgets import QMessageBox  # noqa: E402

from stylecomp import samples  # noqa: E402
from stylecomp.app.main_window import MainWindow  # noqa: E402
from stylecomp.app.theme import apply_theme  # noqa: E402
from stylecomp.app.viewport import configure_gl  # noqa: E402
from stylecomp.render import PALETTE  # noqa: E402
from stylecomp.session import EditSession  # noqa: E402

configure_gl()  # before pytest-qt makes the QApplication
BACKGROUND = np.array(PALETTE.background) * 255
WALK, SNEAK = samples.sample_path("walk"), samples.sample_path("sneak")


@pytest.fixture(autouse=True)
def xcb(qapp):
    if qapp.platformName() != "xcb":
        pytest.skip(f"the QApplication runs on {qapp.platformName()!r}; GL widgets need xcb")
    apply_theme(qapp)


def make_window(qtbot, tmp_path, session: EditSession | None = None, size=(1200, 760)) -> MainWindow:
    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    window = MainWindow(session=session, settings=settings)
    window.ask_save = lambda: QMessageBox.StandardButton.Discard  # never block on a question
    window.resize(*size)  # software GL pays per pixel: tests that need no full window use less
    qtbot.addWidget(window)
    window.show()
    qtbot.waitExposed(window)
    return window


def tiles(window: MainWindow, kind: str) -> list:
    return [t for k, t in window.grid.tiles.items() if k.kind == kind]


def colour_pixels(image: np.ndarray, colour) -> int:
    """Pixels of ``image`` (H, W, 3) that are shades of ``colour`` (or of any row of an
    (n, 3) array of colours: a tile's tints) and not the background."""
    rgb = image.astype(float)
    colours = np.atleast_2d(np.asarray(colour, dtype=float)) * 255
    norm = np.linalg.norm(rgb, axis=-1, keepdims=True)
    cos = (rgb @ colours.T) / (norm * np.linalg.norm(colours, axis=1) + 1e-9)
    return int(((cos.max(axis=-1) > 0.98) & (np.linalg.norm(rgb - BACKGROUND, axis=-1) > 40)).sum())


def tile_tints(tile) -> np.ndarray:
    """Every colour a tile's skeleton is drawn in (its side and movement tints)."""
    decor = tile.view._decor
    return (
        np.unique(decor.tints_for(tile.colour), axis=0) if decor is not None else np.atleast_2d(tile.colour)
    )
