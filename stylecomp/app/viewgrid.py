"""The grid of skeleton viewports: clips, results, the sum, every component and every merge.

Each :class:`ViewTile` is a header (tick box, title, variance share and separation, a badge
for suggested style components, which half of the joined clip is playing) over one
:class:`~stylecomp.app.viewport.SkeletonViewport`. :class:`ViewGrid` keeps one tile per
:class:`ViewKey` and reflows them into the number of columns that gives the largest tiles,
so 2 to 10 components fit a 1600x1000 window without scrolling. Tiles are reused across
refits (a GL context per tile is expensive to make).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QFrame,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QMenu,
    QSizePolicy,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from stylecomp.render.decor import Decor
from stylecomp.render.palette import PALETTE, RGB

from .presenter import EXAGGERATIONS, Kind, TileText, Timing, ViewKey
from .viewport import SkeletonViewport

__all__ = ["Kind", "Timing", "ViewGrid", "ViewKey", "ViewTile", "css", "dropped_paths"]

# Tiles aim at this width:height; the reflow picks the column count that makes them largest.
TILE_ASPECT = 1.25
# Below this a tile is too small to read a pose; the grid then shrinks the header instead.
MIN_TILE = 150
DROP_SUFFIXES = (".bvh", ".stylecomp")


def dropped_paths(mime) -> list[str]:
    """The BVH and session files of a drag's data (local files only)."""
    if mime is None or not mime.hasUrls():
        return []
    paths = [u.toLocalFile() for u in mime.urls() if u.isLocalFile()]
    return [p for p in paths if Path(p).suffix.lower() in DROP_SUFFIXES]


def css(rgb: RGB) -> str:
    r, g, b = (int(round(255 * c)) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


class ViewTile(QFrame):
    """One viewport with its header. Signals carry the tile's key.

    Files dropped anywhere on the tile (its caption or its 3D picture) are offered through
    :attr:`files_dropped`, with the tile outlined while they hover; a double-click on the
    picture asks the grid to maximise the tile (:attr:`maximise_requested`).
    """

    ticked = Signal(object, bool)
    gif_requested = Signal(object)
    remove_requested = Signal(object)
    files_dropped = Signal(object, list)  # key, paths
    maximise_requested = Signal(object)
    exaggeration_chosen = Signal(object, float)

    def __init__(self, key: ViewKey, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.key = key
        self.timing: Timing = "ab"
        self.colour: RGB = PALETTE.sum
        self._text: TileText | None = None
        self.setObjectName("ViewTile")
        self.setFrameShape(QFrame.Shape.StyledPanel)
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Ignored)
        self.setAcceptDrops(True)
        self._build()

    def _build(self) -> None:
        self.view = SkeletonViewport(self)
        self.view.setMinimumSize(60, 60)
        self.view.double_click_fits = False
        self.view.double_clicked.connect(lambda: self.maximise_requested.emit(self.key))
        self.view.drag_hover.connect(self._set_drop_highlight)
        self.view.files_dropped.connect(lambda paths: self.files_dropped.emit(self.key, paths))
        layout = QVBoxLayout(self)
        layout.setContentsMargins(3, 3, 3, 3)
        layout.setSpacing(2)
        header = QHBoxLayout()
        header.setSpacing(4)
        self._header = header
        self.check = QCheckBox(self)
        self.check.setToolTip("Tick to transfer this component (its style) between the clips")
        self.check.toggled.connect(lambda on: self.ticked.emit(self.key, on))
        self.check.setVisible(self.key.kind in ("component", "merge"))
        header.addWidget(self.check)
        self.title = QLabel(self)
        self.title.setTextFormat(Qt.TextFormat.RichText)
        self.title.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.title.setMinimumWidth(24)
        header.addWidget(self.title, 1)
        self.badge = QLabel("\u2605 style", self)
        self.badge.setObjectName("Badge")
        self.badge.setToolTip("Suggested style component: it separates the two clips most clearly")
        self.badge.hide()
        header.addWidget(self.badge)
        self.exaggerate = QToolButton(self)
        self.exaggerate.setObjectName("Exaggerate")
        self.exaggerate.setAutoRaise(True)
        self.exaggerate.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        self.exaggerate.setToolTip(
            "Exaggerate the component over the mean pose (x1 is the component as fitted)"
        )
        menu = QMenu(self.exaggerate)
        for factor in EXAGGERATIONS:
            menu.addAction(
                f"exaggerate \u00d7{factor:g}", lambda f=factor: self.exaggeration_chosen.emit(self.key, f)
            )
        self.exaggerate.setMenu(menu)
        self.exaggerate.setVisible(self.key.kind in ("component", "merge"))
        self.set_exaggeration(1.0)
        header.addWidget(self.exaggerate)
        self.half = QLabel(self)
        self.half.setObjectName("Half")
        self._half_shown: str | None = None
        self.half.setToolTip("Which clip's half of the joined motion is playing")
        self.half.setVisible(self.key.kind in ("component", "merge", "sum"))
        header.addWidget(self.half)
        self.menu_button = QToolButton(self)
        self.menu_button.setText("\u22ef")
        self.menu_button.setAutoRaise(True)
        self.menu_button.setToolTip("View options: fit, follow, maximise, export a GIF or MP4 preview")
        self.menu_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        self.menu_button.setMenu(self._menu())
        header.addWidget(self.menu_button)
        layout.addLayout(header)
        # Numbers go on their own line: beside the title they overflow a tile 250 px wide.
        self.stats = QLabel(self)
        self.stats.setObjectName("Stats")
        self.stats.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
        # One line of fixed height: a result's numbers change on every slider move, and a
        # label that may change height asks the window to lay itself out again.
        self.stats.setFixedHeight(self.stats.fontMetrics().height() + 2)
        layout.addWidget(self.stats)
        layout.addWidget(self.view, 1)

    def _menu(self) -> QMenu:
        menu = QMenu(self)
        menu.addAction("Fit view", lambda: self.view.fit()).setToolTip(
            "Frame the whole clip (F frames every view)"
        )
        self.follow_action = menu.addAction("Follow the character")
        self.follow_action.setCheckable(True)
        self.follow_action.toggled.connect(self.view.set_follow)
        menu.addAction("Maximise / restore (double-click)", lambda: self.maximise_requested.emit(self.key))
        menu.addAction("Export preview (GIF, MP4)\u2026", lambda: self.gif_requested.emit(self.key))
        if self.key.kind == "merge":
            menu.addAction("Remove this merge", lambda: self.remove_requested.emit(self.key))
        return menu

    # ------------------------------------------------------------------ content
    def set_text(self, text: TileText) -> None:
        """Title, colour, caption, badge and tips from the presenter."""
        self.colour = text.colour
        self.timing = text.timing
        if text != self._text:
            self._text = text
            self.setToolTip(text.tip)
            self.title.setToolTip(text.tip)
            self.badge.setVisible(text.suggested)
            self._fit_title()
        self.set_stats(text.stats, text.stats_tip)

    def set_title(self, text: str, colour: RGB, tip: str) -> None:
        self.set_text(
            TileText(
                text,
                text,
                colour,
                tip,
                self.stats.text(),
                self.stats.toolTip(),
                self.badge.isVisibleTo(self),
                self.timing,
            )
        )

    def _fit_title(self) -> None:
        """The longest title and badge that fit the header: never "Compone \u2605 style".

        Measured as the labels will draw them (their size hints, rich text and the badge's
        style included) against the header's width less its margins, spacing and the other
        widgets: estimated from font metrics instead, "Component 10" was chosen where it
        needed 113 px and got 107."""
        text = self._text
        if text is None:
            return
        spacing = self._header.spacing()
        margins = self.layout().contentsMargins()
        others = sum(
            w.sizeHint().width() + spacing
            for w in (self.check, self.exaggerate, self.half, self.menu_button)
            if w.isVisibleTo(self)
        )
        room = self.width() - margins.left() - margins.right() - others
        for title, badge in (
            (text.title, "\u2605 style"),
            (text.title, "\u2605"),
            (text.short_title, "\u2605"),
        ):
            self.title.setText(f"<span style='color:{css(text.colour)}'>\u25cf</span> <b>{title}</b>")
            need = self.title.sizeHint().width()
            if text.suggested:
                self.badge.setText(badge)
                need += self.badge.sizeHint().width() + spacing
            if need <= room:
                break

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().resizeEvent(event)
        self._fit_title()

    def set_stats(self, text: str, tip: str = "") -> None:
        if text != self.stats.text():
            self.stats.setText(text)
        self.stats.setToolTip(tip)

    def set_exaggeration(self, factor: float) -> None:
        self.exaggerate.setText(f"\u00d7{factor:g}")

    def set_checked(self, on: bool) -> None:
        """Show the model's tick without echoing it back."""
        self.check.blockSignals(True)
        self.check.setChecked(on)
        self.check.blockSignals(False)
        self._restyle("ticked", on)

    def set_suggested(self, on: bool) -> None:
        self.badge.setVisible(on)

    def _restyle(self, name: str, on: bool) -> None:
        if bool(self.property(name)) != on:
            self.setProperty(name, on)
            self.style().unpolish(self)
            self.style().polish(self)

    def set_points(
        self, points: np.ndarray, parents: np.ndarray, follow: bool, fit: bool, decor: Decor | None = None
    ) -> None:
        self.view.set_skeleton(parents)
        self.view.set_decor(decor)
        self.view.set_clip(points, self.colour, fit=False if fit else None)  # framed once, below
        self.follow_action.blockSignals(True)
        self.follow_action.setChecked(follow)
        self.follow_action.blockSignals(False)
        self.view.set_follow(follow)
        if fit:
            self.view.fit()

    def set_frame(self, frame: int, half: str | None) -> None:
        self.view.set_frame(frame)
        if half is not None and half != self._half_shown:  # it changes twice a loop, not every frame
            self._half_shown = half
            colour = PALETTE.a if half == "a" else PALETTE.b
            before = self.half.sizeHint().width()
            self.half.setText(f"<span style='color:{css(colour)}'>\u25b6 {half.upper()}</span>")
            if self.half.sizeHint().width() != before:  # the first time: the title's room shrinks
                self._fit_title()

    # ------------------------------------------------------------------ drops
    @property
    def drop_highlighted(self) -> bool:
        return bool(self.property("dropping"))

    def _set_drop_highlight(self, on: bool) -> None:
        self._restyle("dropping", on)

    def dragEnterEvent(self, event) -> None:  # noqa: N802 - Qt override
        if dropped_paths(event.mimeData()):
            event.acceptProposedAction()
            self._set_drop_highlight(True)

    def dragLeaveEvent(self, event) -> None:  # noqa: N802 - Qt override
        self._set_drop_highlight(False)

    def dropEvent(self, event) -> None:  # noqa: N802 - Qt override
        self._set_drop_highlight(False)
        paths = dropped_paths(event.mimeData())
        if paths:
            event.acceptProposedAction()
            self.files_dropped.emit(self.key, paths)


class ViewGrid(QWidget):
    """Tiles in a grid that reflows to the space it has."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._layout = QGridLayout(self)
        self._layout.setContentsMargins(0, 0, 0, 0)
        self._layout.setSpacing(4)
        self.tiles: dict[ViewKey, ViewTile] = {}
        self._order: list[ViewKey] = []
        self._columns = 0
        self.maximised: ViewKey | None = None

    def sync(self, keys: list[ViewKey]) -> tuple[list[ViewTile], list[ViewKey]]:
        """Show exactly ``keys`` in this order; returns (new tiles, removed keys)."""
        new = []
        for key in keys:
            if key not in self.tiles:
                self.tiles[key] = ViewTile(key, self)
                new.append(self.tiles[key])
        removed = [k for k in self.tiles if k not in keys]
        for key in removed:
            tile = self.tiles.pop(key)
            self._layout.removeWidget(tile)
            tile.hide()
            tile.deleteLater()
        self.tiles = {key: self.tiles[key] for key in keys}  # in display order
        if self.maximised is not None and self.maximised not in self.tiles:
            self.maximised = None
        if keys != self._order or new or removed:
            self._order = list(keys)
            self._columns = 0
            self._reflow()
            # Size the tiles now, before they are filled: a tile framed at its first size and
            # resized by the next layout pass is framed twice (a long take's framing reads
            # every frame).
            self._layout.activate()
        return new, removed

    @staticmethod
    def best_columns(n: int, width: float, height: float, aspect: float = TILE_ASPECT) -> int:
        """Column count giving the largest tiles of ``aspect`` for ``n`` tiles in width x height."""
        best, best_size = 1, -1.0
        if n <= 0:
            return 1
        for cols in range(1, n + 1):
            rows = math.ceil(n / cols)
            size = min(width / cols / aspect, height / rows)
            if size > best_size + 1e-9:
                best, best_size = cols, size
        return best

    def toggle_maximise(self, key: ViewKey) -> None:
        """Show ``key``'s tile alone over the whole grid, or (again) every tile as before."""
        self.maximised = None if self.maximised == key or key not in self.tiles else key
        self._columns = 0
        self._reflow()

    def _reflow(self) -> None:
        if self.maximised is not None:
            if self._columns == -1:
                return
            self._columns = -1
            for key, tile in self.tiles.items():
                self._layout.removeWidget(tile)
                tile.setVisible(key == self.maximised)
            for i in range(self._layout.columnCount()):
                self._layout.setColumnStretch(i, 0)
            for i in range(self._layout.rowCount()):
                self._layout.setRowStretch(i, 0)
            self._layout.addWidget(self.tiles[self.maximised], 0, 0)
            self._layout.setColumnStretch(0, 1)
            self._layout.setRowStretch(0, 1)
            return
        n = len(self._order)
        cols = self.best_columns(n, max(self.width(), 1), max(self.height(), 1))
        if cols == self._columns:
            return
        self._columns = cols
        for tile in self.tiles.values():
            self._layout.removeWidget(tile)
        for i in range(self._layout.columnCount()):
            self._layout.setColumnStretch(i, 0)
        for i in range(self._layout.rowCount()):
            self._layout.setRowStretch(i, 0)
        for i, key in enumerate(self._order):
            r, c = divmod(i, cols)
            self._layout.addWidget(self.tiles[key], r, c)
            self.tiles[key].show()
        for c in range(cols):
            self._layout.setColumnStretch(c, 1)
        for r in range(math.ceil(n / cols) if n else 0):
            self._layout.setRowStretch(r, 1)

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().resizeEvent(event)
        self._reflow()

    @property
    def columns(self) -> int:
        return self._columns
