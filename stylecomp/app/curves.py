"""The curve panel: component sources over the joined clip, and the time warp.

Left, every source u^i over the joined frames (A then B) in its component's colour, ticked
ones drawn thicker, with the A/B boundary and the current frame marked; drag the frame line
to scrub. Right, the warp DOF of the base and the style clip, one above the other, joined by
the DTW path's matched frame pairs, so the user sees what the alignment did.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QGraphicsItem, QHBoxLayout, QWidget

from stylecomp.render.palette import PALETTE
from stylecomp.session import EditSession

from .viewgrid import css

# Matched pairs drawn between the two warp curves: about this many, evenly spread.
_PATH_LINES = 60


def _pen(rgb, width: float = 1.5, style=Qt.PenStyle.SolidLine) -> pg.QtGui.QPen:
    pen = pg.mkPen(css(rgb), width=width)
    pen.setStyle(style)
    pen.setCosmetic(True)
    return pen


def _plot(title: str, tip: str) -> pg.PlotWidget:
    plot = pg.PlotWidget()
    plot.setBackground(css(PALETTE.background))
    plot.setTitle(title, color="#c8ccd4", size="9pt")
    plot.showGrid(x=True, y=True, alpha=0.15)
    plot.setMenuEnabled(False)
    plot.setToolTip(tip)
    for axis in ("left", "bottom"):
        plot.getAxis(axis).setTextPen("#9aa3b2")
        plot.getAxis(axis).setPen("#5a6070")
    return plot


class CurvesPanel(QWidget):
    """Source curves and the warp, observing the session."""

    def __init__(self, session: EditSession, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.session = session
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.sources_plot = _plot(
            "Component sources over the joined clip (A | B)",
            "Each component's source u over clip A then clip B. Drag the white line to scrub.",
        )
        self.sources_plot.setLabel("bottom", "joined frame")
        self.warp_plot = _plot(
            "Time warp",
            "The warp DOF of the base (top) and the style clip (bottom); grey lines join matched frames",
        )
        self.warp_plot.setLabel("bottom", "frame")
        self.warp_plot.getAxis("left").setStyle(showValues=False)
        layout.addWidget(self.sources_plot, 3)
        layout.addWidget(self.warp_plot, 2)
        self.sources_plot.setLabel("left", "source u")
        legend = {
            "labelTextColor": "#c8ccd4",
            "labelTextSize": "8pt",
            "brush": pg.mkBrush(35, 38, 45, 200),
            "pen": pg.mkPen("#4a4f5a"),
            "verSpacing": -6,
        }
        self.legend = self.sources_plot.addLegend(offset=(-6, 4), colCount=5, **legend)
        self.warp_legend = self.warp_plot.addLegend(offset=(-6, 4), **legend)
        self.source_curves: list[pg.PlotDataItem] = []
        self.boundary = pg.InfiniteLine(
            angle=90, movable=False, pen=_pen((0.6, 0.64, 0.7), 1, Qt.PenStyle.DashLine)
        )
        self.frame_line = pg.InfiniteLine(angle=90, movable=True, pen=_pen((1, 1, 1), 1.5))
        self.frame_line.setHoverPen(_pen((1, 1, 0.6), 3))
        self.frame_line.setToolTip("Current frame: drag to scrub")
        self.frame_line.sigPositionChanged.connect(self._dragged)
        self.warp_frame_line = pg.InfiniteLine(angle=90, movable=False, pen=_pen((1, 1, 1), 1))
        self.warp_items: list[pg.GraphicsObject] = []
        self.warp_direction: str | None = None
        self._shown_frame: tuple | None = None
        session.events.connect("decomposition", lambda _d: self.show_sources())
        session.events.connect("ticked", lambda _t: self._restyle())
        session.events.connect("frame", self.show_frame)
        self.show_sources()

    # ------------------------------------------------------------------ sources
    def show_sources(self) -> None:
        plot = self.sources_plot
        plot.clear()
        self.legend.clear()
        self.source_curves = []
        d = self.session.decomposition
        if d is not None:
            u = d.sources("ab")
            for i in range(u.shape[1]):
                self.source_curves.append(plot.plot(u[:, i], name=f"{i + 1}"))
            self._restyle()
            self.boundary.setValue(len(d.sources_a_) - 0.5)
            plot.addItem(self.boundary)
            self._boundary_labels(plot, len(d.sources_a_), len(u))
            # Headroom above the curves for the clip names and the legend. Both ranges are
            # set: a view left to auto-range measures its items again before every repaint.
            plot.setYRange(float(u.min()) - 0.1, float(u.max()) + 1.3, padding=0)
            plot.setXRange(0, len(u) - 1, padding=0.01)
        # ignoreBounds: a moving frame line must not make the view re-measure its contents
        # every frame (the auto-range pass cost more than drawing the skeletons).
        plot.addItem(self.frame_line, ignoreBounds=True)
        _cache_static(plot, self.frame_line)
        self._shown_frame = None
        self.show_frame(self.session.frame)

    def _restyle(self) -> None:
        """Ticked components' curves thick, the others thin (no rebuild: a tick is cheap)."""
        ticked = set(self.session.ticked)
        for i, curve in enumerate(self.source_curves):
            curve.setPen(_pen(PALETTE.component(i), 2.6 if i in ticked else 1.1))  # redraws its pixmap

    def _boundary_labels(self, plot: pg.PlotItem, fa: int, n: int) -> None:
        """Tint each clip's half of the joined axis in its colour and name it at the top."""
        top = float(np.max(self.session.decomposition.sources("ab")))
        for text, lo, hi, rgb in (("clip A", 0, fa, PALETTE.a), ("clip B", fa, n, PALETTE.b)):
            tint = pg.LinearRegionItem(
                (lo - 0.5, hi - 0.5), movable=False, brush=pg.mkBrush(*_rgb255(rgb), 18), pen=pg.mkPen(None)
            )
            tint.setZValue(-10)
            plot.addItem(tint)
            label = pg.TextItem(text, color=css(rgb), anchor=(0, 0))
            label.setFont(pg.QtGui.QFont("", 9, pg.QtGui.QFont.Weight.Bold))
            label.setPos(lo + 2, top + 0.45)
            plot.addItem(label)

    def show_frame(self, frame: int) -> None:
        """Move the frame lines (a line that stays put repaints nothing)."""
        local = None
        if self.warp_direction is not None:
            local = self.session.local_frame(self.session.result_timing(self.warp_direction), frame)
        if (frame, local) == self._shown_frame:
            return
        self._shown_frame = (frame, local)
        if self.frame_line.value() != frame:
            self.frame_line.blockSignals(True)
            self.frame_line.setValue(frame)
            self.frame_line.blockSignals(False)
        if local is not None and self.warp_frame_line.value() != local:
            self.warp_frame_line.setValue(local)

    def _dragged(self, line: pg.InfiniteLine) -> None:
        self.session.set_frame(int(round(line.value())))

    # ------------------------------------------------------------------ warp
    def show_warp(self, direction: str | None, warp) -> None:
        """Draw ``warp`` (a :class:`~stylecomp.core.dtw.Warp`) for ``direction``, or clear."""
        plot = self.warp_plot
        plot.clear()
        self.warp_legend.clear()
        self.warp_direction = direction if warp is not None else None
        if warp is None:
            plot.setTitle("Time warp (tick a style component)", color="#c8ccd4", size="9pt")
            return
        base_clip = self.session.result_timing(direction)
        style_clip = "b" if base_clip == "a" else "a"
        base, style = _normalise(warp.base_signal), _normalise(warp.style_signal)
        top, bottom = base + 1.3, style - 1.3
        self._path_lines(plot, warp.path, top, bottom)
        base_rgb, style_rgb = (PALETTE.a, PALETTE.b) if base_clip == "a" else (PALETTE.b, PALETTE.a)
        plot.plot(top, pen=_pen(base_rgb, 2), name=f"base {base_clip.upper()}")
        plot.plot(bottom, pen=_pen(style_rgb, 2), name=f"style {style_clip.upper()}")
        plot.setTitle(f"Time warp on {warp.dof}", color="#c8ccd4", size="9pt")
        plot.setYRange(-2.4, 3.3, padding=0)  # headroom for the legend
        plot.setXRange(0, max(len(base), len(style)) - 1, padding=0.01)  # no auto-range pass per repaint
        plot.addItem(self.warp_frame_line, ignoreBounds=True)
        _cache_static(plot, self.warp_frame_line)
        self._shown_frame = None
        self.show_frame(self.session.frame)

    @staticmethod
    def _path_lines(plot: pg.PlotItem, path: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> None:
        step = max(len(path) // _PATH_LINES, 1)
        pairs = np.asarray(path)[::step]
        x = np.stack([pairs[:, 0], pairs[:, 1]], axis=1).reshape(-1).astype(float)
        y = np.stack([top[pairs[:, 0]], bottom[pairs[:, 1]]], axis=1).reshape(-1)
        plot.plot(x, y, connect="pairs", pen=_pen((0.55, 0.58, 0.64), 0.8))


def _cache_static(plot: pg.PlotWidget, moving: pg.InfiniteLine) -> None:
    """Keep a pixmap of every item of ``plot`` but the moving frame line.

    Moving the line repaints the strip it crossed, and every item there (the curves, the
    axes with their grid, the tints, the legend) drew itself again: a large share of a
    playback frame for the two plots (docs/performance.md). From its pixmap an item is a
    copy; the cache is redrawn when the item changes or the view's range or size does.
    """
    skip = {moving, *moving.childItems()}
    for item in plot.scene().items():
        if item not in skip:
            item.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)


def _rgb255(rgb) -> tuple[int, int, int]:
    return tuple(int(round(255 * c)) for c in rgb)


def _normalise(signal: np.ndarray) -> np.ndarray:
    """Scale a DOF curve to [-1, 1] so base and style draw at the same height."""
    signal = np.asarray(signal, dtype=float)
    lo, hi = float(np.min(signal)), float(np.max(signal))
    if hi - lo < 1e-12:
        return np.zeros_like(signal)
    return 2.0 * (signal - lo) / (hi - lo) - 1.0
