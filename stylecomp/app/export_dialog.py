"""File > Export all results...: every result at once, each file shown before it is written.

*Export all* writes one file per result (both directions always, clip C's result and every
scaled component), named for what it is: ``<name> - walk with sneak's style.bvh``. A save
dialog cannot show that: it asks for one file name, which is not a file it writes, and its
question about replacing a file is about that name, not about the files written. So this
dialog asks for the folder and the start of the names, and lists every file it will write
as the user types, marking those that are there already; Export asks once before replacing
any of them (No by default, nothing written; the dialog stays open to change the name), and
a source clip among them is asked about as for any export
(:meth:`~stylecomp.app.main_window.MainWindow.export_all`).
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtGui import QBrush, QColor
from PySide6.QtWidgets import (
    QDialog,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

DEFAULT_NAME = "transfer"
EXISTS_COLOUR = QColor("#ffb454")


class ExportAllDialog(QDialog):
    """The *Export all* dialog of a :class:`~stylecomp.app.main_window.MainWindow`.

    Not modal to the application: :meth:`show_for` opens it over the window (window-modal,
    without blocking the caller). Attributes ``folder_edit``, ``name_edit``, ``files`` (the
    list of what will be written), ``summary`` and ``export_button`` are its widgets.
    """

    def __init__(self, window, folder: str) -> None:
        super().__init__(window)
        self.window_ = window
        self.setWindowTitle("Export every result")
        layout = QVBoxLayout(self)
        intro = QLabel(
            "Every result is written as its own BVH file, both directions always, named for what it is."
        )
        intro.setWordWrap(True)
        layout.addWidget(intro)
        form = QFormLayout()
        self.folder_edit = QLineEdit(folder)
        holder = QWidget()
        row = QHBoxLayout(holder)
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(self.folder_edit, 1)
        self.choose_button = QPushButton("Choose\u2026")
        self.choose_button.clicked.connect(self.choose_folder)
        row.addWidget(self.choose_button)
        form.addRow("Folder", holder)
        self.name_edit = QLineEdit(DEFAULT_NAME)
        self.name_edit.setToolTip(
            "Every file's name starts with this, then \u201c - \u201d and what it holds"
        )
        form.addRow("Names start with", self.name_edit)
        layout.addLayout(form)
        layout.addWidget(QLabel("Files it will write:"))
        self.files = QListWidget()
        self.files.setSelectionMode(QListWidget.SelectionMode.NoSelection)
        self.files.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        layout.addWidget(self.files, 1)
        self.summary = QLabel()
        self.summary.setWordWrap(True)
        layout.addWidget(self.summary)
        buttons = QHBoxLayout()
        buttons.addStretch(1)
        self.export_button = QPushButton("Export")
        self.export_button.setDefault(True)
        self.export_button.clicked.connect(self.export)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.clicked.connect(self.reject)
        buttons.addWidget(self.export_button)
        buttons.addWidget(self.cancel_button)
        layout.addLayout(buttons)
        self.folder_edit.textChanged.connect(self.refresh)
        self.name_edit.textChanged.connect(self.refresh)
        self.resize(640, 360)
        self.refresh()

    @classmethod
    def show_for(cls, window) -> ExportAllDialog:
        """Open the dialog over ``window`` in the last folder used (a new one each time: the
        results and the files in the folder may have changed)."""
        old = getattr(window, "export_all_box", None)
        if old is not None:
            old.done(0)
        dialog = window.export_all_box = cls(window, window._last_folder())
        dialog.open()
        return dialog

    # ------------------------------------------------------------------ what it writes
    def stem(self) -> Path | None:
        """The folder and the start of the names as one path (None while either is empty)."""
        folder, name = self.folder_edit.text().strip(), self.name_edit.text().strip()
        if not folder or not name:
            return None
        return Path(folder).expanduser() / name

    def targets(self) -> dict[str, Path]:
        stem = self.stem()
        return {} if stem is None else self.window_.export_targets(stem)

    def refresh(self) -> None:
        """List the files, marking those that exist (and source clips), and say what Export does."""
        self.files.clear()
        targets = self.targets()
        folder = Path(self.folder_edit.text().strip()).expanduser()
        existing = []
        for path in targets.values():
            text = path.name
            if self.window_.session.is_source(path):
                text += "  \u2014 is a source clip: asks before replacing it"
                existing.append(path)
            elif path.exists():
                text += "  \u2014 exists: asks before replacing it"
                existing.append(path)
            item = QListWidgetItem(text)
            item.setToolTip(str(path))
            if path in existing:
                item.setForeground(QBrush(EXISTS_COLOUR))
            self.files.addItem(item)
        ok = bool(targets) and folder.is_dir()
        if not targets:
            self.summary.setText("Give a folder and the start of the names.")
        elif not folder.is_dir():
            self.summary.setText(f"No folder {folder}: choose one that exists.")
        elif existing:
            one = len(existing) == 1
            self.summary.setText(
                f"<span style='color:{EXISTS_COLOUR.name()}'>{len(existing)} of the {len(targets)} files"
                f" {'is' if one else 'are'} there already; Export asks before replacing"
                f" {'it' if one else 'them'} (No writes none).</span>"
            )
        else:
            self.summary.setText(f"Writes {len(targets)} new files into {folder}.")
        self.export_button.setEnabled(ok)

    # ------------------------------------------------------------------ actions
    def choose_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Export every result into", self.folder_edit.text())
        if folder:
            self.folder_edit.setText(folder)

    def export(self) -> bool:
        """Write every file (asking first where one exists); True when the writing began.
        A refusal or a No keeps the dialog open with nothing written."""
        stem = self.stem()
        if stem is None:
            return False
        started = self.window_.guard(self.window_.export_all, stem)
        if started:
            self.window_._remember_folder(stem)
            self.accept()
            return True
        self.refresh()
        return False


def existing_targets(targets: dict[str, Path]) -> list[Path]:
    """The files among ``targets`` that are there already."""
    return [p for p in targets.values() if p.exists()]


def replace_question(existing: list[Path]) -> str:
    """The question asked before *Export all* replaces files: which, where, and that No writes none."""
    names = ", ".join(p.name for p in existing[:4])
    if len(existing) > 4:
        names += f" and {len(existing) - 4} more"
    one = len(existing) == 1
    return (
        f"{len(existing)} of the files {'is' if one else 'are'} already in {existing[0].parent}: {names}. "
        f"Replace {'it' if one else 'them'} with the results? (No writes none of the files.)"
    )
