"""A dark Fusion theme matching the viewports' background, as animation tools use."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtGui import QColor, QPalette
from PySide6.QtWidgets import QApplication

from stylecomp.render.palette import PALETTE

from .viewgrid import css

_BASE = "#1c1e23"
_WINDOW = "#2a2d34"
_TEXT = "#d8dbe2"
_MUTED = "#8d94a3"
_ACCENT = "#4e9be8"
# Qt style sheets need a file for the tick; it ships beside this module.
_CHECK = (Path(__file__).resolve().parent / "icons" / "check.svg").as_posix()

STYLESHEET = f"""
QGroupBox {{ font-weight: bold; border: 1px solid #3b3f48; border-radius: 4px; margin-top: 8px; padding-top: 4px; }}
QGroupBox::title {{ subcontrol-origin: margin; left: 8px; padding: 0 3px; color: {_TEXT}; }}
QFrame#ViewTile {{ background: {css(PALETTE.background)}; border: 1px solid #3b3f48; border-radius: 4px; }}
QFrame#ViewTile[ticked="true"] {{ border: 2px solid #edc948; }}
QFrame#ViewTile[dropping="true"] {{ border: 2px dashed {_ACCENT}; background: #2b3442; }}
QToolButton#Exaggerate {{ color: {_MUTED}; padding: 0 2px; }}
QLabel#Badge {{ background: #edc948; color: #1c1e23; border-radius: 3px; padding: 0 4px; font-weight: bold; }}
QLabel#Stats {{ color: {_MUTED}; font-size: 8pt; padding-left: 2px; }}
QLabel#Note {{ color: {_MUTED}; }}
QLabel#Half {{ font-weight: bold; }}
QCheckBox::indicator {{ width: 13px; height: 13px; border: 1px solid #7a8190; border-radius: 2px; background: #1c1e23; }}
QCheckBox::indicator:checked {{ background: {_ACCENT}; border-color: {_ACCENT}; image: url({_CHECK}); }}
QCheckBox::indicator:disabled {{ border-color: #4a4f5a; }}
QToolTip {{ background: #30343c; color: {_TEXT}; border: 1px solid #4a4f5a; }}
QStatusBar QLabel {{ color: {_MUTED}; }}
"""


def apply_theme(app: QApplication) -> None:
    app.setStyle("Fusion")
    pal = QPalette()
    colours = {
        QPalette.ColorRole.Window: _WINDOW,
        QPalette.ColorRole.WindowText: _TEXT,
        QPalette.ColorRole.Base: _BASE,
        QPalette.ColorRole.AlternateBase: _WINDOW,
        QPalette.ColorRole.ToolTipBase: "#30343c",
        QPalette.ColorRole.ToolTipText: _TEXT,
        QPalette.ColorRole.Text: _TEXT,
        QPalette.ColorRole.Button: "#353942",
        QPalette.ColorRole.ButtonText: _TEXT,
        QPalette.ColorRole.Highlight: _ACCENT,
        QPalette.ColorRole.HighlightedText: "#ffffff",
        QPalette.ColorRole.PlaceholderText: _MUTED,
        QPalette.ColorRole.Link: _ACCENT,
    }
    for role, colour in colours.items():
        pal.setColor(role, QColor(colour))
    for role in (QPalette.ColorRole.Text, QPalette.ColorRole.ButtonText, QPalette.ColorRole.WindowText):
        pal.setColor(QPalette.ColorGroup.Disabled, role, QColor("#60656f"))
    app.setPalette(pal)
    app.setStyleSheet(STYLESHEET)
