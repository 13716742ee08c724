"""The joint mapping table (Clips > Joint mapping...): which of B's points stands for each of A's.

One row per point of clip A's skeleton (joints, then End Sites): B's point it is mapped to,
chosen in a combo box (or none), the automatic map's confidence and how it was found. Rows the
automatic map is unsure of are marked. *Apply* hands the table to the session
(:meth:`EditSession.set_joint_map`, one undoable edit) and the next fit puts B onto A's
skeleton with it; *Load...* and *Save...* read and write the JSON joint map file that
``stylecomp map -o`` writes and ``stylecomp transfer --map`` reads
(:mod:`stylecomp.retarget.mapping`). The dialog is not modal: the editor stays usable.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtGui import QBrush, QColor
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from stylecomp.core.errors import StylecompError
from stylecomp.io.files import write_text_atomic
from stylecomp.retarget.mapping import JointMap, load_map, map_text, override
from stylecomp.retarget.solve import LOW_CONFIDENCE
from stylecomp.session import EditSession

NONE_TEXT = "\u2014 none \u2014"
MAP_FILTER = "Joint map (*.json)"
WARN = QColor("#ffb454")


class MappingDialog(QDialog):
    """The mapping table of a session's clips (see the module docstring).

    Parameters
    ----------
    session : EditSession
    on_error : callable
        Shows a refusal (a bad map file, a name a clip lacks) to the user.
    folder : callable, optional
        The folder the file dialogs start in.
    """

    COLUMNS = ("A's point", "B's point", "conf.", "how")

    def __init__(
        self,
        session: EditSession,
        on_error: Callable[[str], None],
        parent: QWidget | None = None,
        folder: Callable[[], str] | None = None,
    ) -> None:
        super().__init__(parent)
        self.session = session
        self.on_error = on_error
        self._folder = folder or (lambda: "")
        self.setWindowTitle("Joint mapping: B's joints onto A's skeleton")
        self.resize(620, 640)
        layout = QVBoxLayout(self)
        self.summary = QLabel()
        self.summary.setWordWrap(True)
        layout.addWidget(self.summary)
        self.table = QTableWidget(0, len(self.COLUMNS), self)
        self.table.setHorizontalHeaderLabels(self.COLUMNS)
        self.table.verticalHeader().hide()
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.Stretch)
        header.setSectionResizeMode(2, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(3, QHeaderView.ResizeMode.ResizeToContents)
        layout.addWidget(self.table, 1)
        self.buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Apply | QDialogButtonBox.StandardButton.Close
        )
        self.apply_button = self.buttons.button(QDialogButtonBox.StandardButton.Apply)
        self.apply_button.setToolTip("Use this table for the next fit (one undoable edit)")
        self.apply_button.clicked.connect(self.apply)
        self.buttons.rejected.connect(self.reject)
        self.load_button = QPushButton("Load\u2026")
        self.load_button.setToolTip("Read a joint map file (as 'stylecomp map -o' writes) into the table")
        self.load_button.clicked.connect(self._load_dialog)
        self.save_button = QPushButton("Save\u2026")
        self.save_button.setToolTip("Write the table as a joint map file, for 'stylecomp transfer --map'")
        self.save_button.clicked.connect(self._save_dialog)
        self.auto_button = QPushButton("Automatic")
        self.auto_button.setToolTip("Put the automatic map back in the table")
        self.auto_button.clicked.connect(lambda: self._guard(self.fill, self._auto()))
        for b in (self.load_button, self.save_button, self.auto_button):
            self.buttons.addButton(b, QDialogButtonBox.ButtonRole.ActionRole)
        layout.addWidget(self.buttons)
        self._map: JointMap | None = None
        self._applied: dict[str, str | None] = {}
        self._combos: dict[str, QComboBox] = {}
        session.events.connect("clips", self._clips_changed)
        session.events.connect("joint_map", self._refill)

    # ------------------------------------------------------------------ public
    @classmethod
    def show_for(cls, window) -> MappingDialog:
        """Open (or raise) the window's mapping table."""
        dialog = getattr(window, "mapping_dialog", None)
        if dialog is None:
            dialog = window.mapping_dialog = cls(
                window.session, window.show_error, window, window._last_folder
            )
        dialog.fill(window.session.joint_mapping())
        dialog.show()
        dialog.raise_()
        return dialog

    def fill(self, jmap: JointMap) -> None:
        """Show ``jmap``: one row per point of A's skeleton."""
        self._map = jmap
        self._applied = self.session_pairs()
        self.table.setRowCount(len(jmap.base_names))
        self._combos.clear()
        options = [NONE_TEXT, *jmap.style_names]
        for row, name in enumerate(jmap.base_names):
            item = QTableWidgetItem(name)
            item.setFlags(item.flags() & ~Qt.ItemFlag.ItemIsEditable)
            self.table.setItem(row, 0, item)
            combo = QComboBox()
            combo.addItems(options)
            mate = jmap.pairs.get(name)
            combo.setCurrentIndex(0 if mate is None else options.index(mate))
            how = jmap.how.get(name, "none")
            if how.startswith("zero-length"):
                combo.setEnabled(False)  # it sits on another point and moves with it
                combo.setToolTip(f"{name} has no length: it {how.split(': ', 1)[-1]}")
            combo.currentIndexChanged.connect(lambda _i, n=name: self._edited(n))
            self.table.setCellWidget(row, 1, combo)
            self._combos[name] = combo
            conf = jmap.confidence.get(name, 0.0)
            conf_item = QTableWidgetItem(f"{conf:.2f}" if mate is not None else "")
            how_item = QTableWidgetItem(how)
            for it in (conf_item, how_item):
                it.setFlags(it.flags() & ~Qt.ItemFlag.ItemIsEditable)
            if mate is not None and conf < LOW_CONFIDENCE:
                for it in (item, conf_item, how_item):
                    it.setForeground(QBrush(WARN))
                item.setToolTip("The names and the shape of the skeleton disagree about this pair: check it")
            self.table.setItem(row, 2, conf_item)
            self.table.setItem(row, 3, how_item)
        self._show_summary()

    def pairs(self) -> dict[str, str | None]:
        """The table: every one of A's points -> B's point or None."""
        return {
            name: (None if c.currentIndex() == 0 else c.currentText()) for name, c in self._combos.items()
        }

    def set_pair(self, base: str, style: str | None) -> None:
        """Choose B's point for A's point ``base`` in the table (as the combo box does)."""
        combo = self._combos[base]
        index = 0 if style is None else combo.findText(style)
        if index < 0:
            raise StylecompError(f"clip B has no point {style!r}")
        combo.setCurrentIndex(index)

    def table_map(self) -> JointMap:
        """The table as a joint map (the automatic one with the table's pairs over it)."""
        return override(self._auto(), self.pairs(), "the joint mapping", how="mapping table")

    def apply(self) -> bool:
        """Hand the table to the session: the next fit uses it. False when it was refused."""
        try:
            self.session.set_joint_map(self.pairs())
        except StylecompError as exc:
            self.on_error(str(exc))
            return False
        self._applied = self.session_pairs()
        self._show_summary()
        return True

    def load(self, path: str | Path) -> None:
        """Read a joint map file into the table (Apply then uses it)."""
        self.fill(load_map(path, self.table_map()))

    def save(self, path: str | Path) -> Path:
        """Write the table as a joint map file (the format ``stylecomp map -o`` writes)."""
        path = Path(path).expanduser()
        if self.session.is_source(path):
            raise StylecompError(f"{path}: is a source clip; save the joint map under another name")
        s = self.session.state
        write_text_atomic(path, map_text(self.table_map(), Path(s.path_a).name, Path(s.path_b).name))
        return path

    # ------------------------------------------------------------------ inside
    def _auto(self) -> JointMap:
        """The automatic map of the session's clips (the table without its edits)."""
        return self.session.joint_mapping(automatic=True)

    def _edited(self, name: str) -> None:
        row = self._map.base_names.index(name)
        self.table.item(row, 2).setText("")
        self.table.item(row, 3).setText("edited: Apply to use it")
        self._show_summary()

    def _show_summary(self) -> None:
        if self._map is None:
            return
        pairs = self.pairs()
        mapped = sum(v is not None for v in pairs.values())
        s = self.session
        names = [Path(p).name for p in (s.state.path_a, s.state.path_b) if p]
        pending = pairs != {n: self._applied.get(n) for n in pairs}
        text = (
            f"<b>{mapped} of {len(pairs)}</b> of A's points ({names[0] if names else 'A'}) take the motion of"
            f" a point of B ({names[1] if len(names) > 1 else 'B'}). Points with none keep A's motion at"
            " the ends of chains, or turn with their chain inside it."
        )
        if pending:
            text += " <span style='color:#ffb454'>The table has edits: Apply to refit with them.</span>"
        self.summary.setText(text)
        self.apply_button.setEnabled(pending)

    def session_pairs(self) -> dict[str, str | None]:
        """The pairs the session's next fit uses."""
        try:
            return dict(self.session.joint_mapping().pairs)
        except StylecompError:
            return {}

    def _refill(self, _pairs) -> None:
        if self.isVisible():
            self._guard(self.fill, self.session.joint_mapping())

    def _clips_changed(self, _paths) -> None:
        if self.isVisible():
            if self.session.has_clips:
                self._guard(self.fill, self.session.joint_mapping())
            else:
                self.close()

    def _guard(self, fn: Callable, *args) -> None:
        try:
            fn(*args)
        except (StylecompError, OSError) as exc:
            self.on_error(str(exc))

    def _load_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Load a joint map", self._folder(), MAP_FILTER)
        if path:
            self._guard(self.load, path)

    def _save_dialog(self) -> None:
        s = self.session.state
        default = str(Path(self._folder()) / f"{Path(s.path_a).stem}_from_{Path(s.path_b).stem}.map.json")
        path, _ = QFileDialog.getSaveFileName(self, "Save the joint map", default, MAP_FILTER)
        if path:
            self._guard(self.save, path if Path(path).suffix else path + ".json")
