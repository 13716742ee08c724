"""*Export all* shows every file it will write and never replaces one silently.

Through the real dialog (pytest-qt, Xvfb): the folder and the start of the names are typed,
the list says what will be written and which files are there already, and Export asks once
before replacing any (No: nothing is written, the dialog stays open). See ``app_support``
for the display and why no test blocks on a question (``window.confirm`` is replaced).
"""

from __future__ import annotations

from app_support import xcb  # noqa: F401
from PySide6.QtCore import Qt

from stylecomp.io import bvh

PRECIOUS = "an animator's own file\n"


def names(dialog) -> list[str]:
    return [dialog.files.item(i).text() for i in range(dialog.files.count())]


def test_the_dialog_lists_every_file_before_writing_and_writes_exactly_those(window, tmp_path):
    window.session.set_scale("b", 1, 3.0)
    window.wait_for_fit()
    window.controls.export_all_button.click()
    dialog = window.export_all_box
    assert dialog.isVisible() and dialog.windowModality() == Qt.WindowModality.WindowModal
    dialog.folder_edit.setText(str(tmp_path))
    dialog.name_edit.setText("take")
    listed = names(dialog)
    assert listed == [
        "take - walk with sneak's style.bvh",
        "take - sneak with walk's style.bvh",
        "take - sneak, component 2 x3.bvh",
    ]
    assert dialog.summary.text() == f"Writes 3 new files into {tmp_path}."
    dialog.export_button.click()
    window.runner.wait()
    assert not dialog.isVisible()
    assert sorted(p.name for p in tmp_path.glob("*.bvh")) == sorted(listed)
    written = bvh.load_motion(tmp_path / listed[0])
    assert written.num_frames == window.session.clip_frames[0]
    assert not window.errors


def test_files_already_there_are_marked_and_replaced_only_after_a_yes(window, tmp_path):
    kept = tmp_path / "take - sneak with walk's style.bvh"
    kept.write_text(PRECIOUS)
    asked = []
    window.confirm = lambda question: asked.append(question) or False
    dialog = window.export_all_dialog()
    dialog.folder_edit.setText(str(tmp_path))
    dialog.name_edit.setText("take")
    assert names(dialog) == [
        "take - walk with sneak's style.bvh",
        "take - sneak with walk's style.bvh  \u2014 exists: asks before replacing it",
    ]
    assert "1 of the 2 files is there already" in dialog.summary.text()
    dialog.export_button.click()  # No: nothing at all is written, and the dialog stays
    window.runner.wait()
    assert asked == [
        f"1 of the files is already in {tmp_path}: take - sneak with walk's style.bvh. "
        "Replace it with the results? (No writes none of the files.)"
    ]
    assert kept.read_text() == PRECIOUS and sorted(p.name for p in tmp_path.iterdir()) == [kept.name]
    assert dialog.isVisible() and "Nothing exported" in window.statusBar().currentMessage()
    dialog.name_edit.setText("take two")  # another name: nothing there, nothing asked
    assert not any("exists" in n for n in names(dialog))
    dialog.export_button.click()
    window.runner.wait()
    assert len(asked) == 1 and kept.read_text() == PRECIOUS
    assert len(list(tmp_path.glob("take two - *.bvh"))) == 2
    # Yes replaces them with the results.
    window.confirm = lambda question: asked.append(question) or True
    again = window.export_all_dialog()
    again.folder_edit.setText(str(tmp_path))
    again.name_edit.setText("take")
    again.export_button.click()
    window.runner.wait()
    assert len(asked) == 2 and kept.read_text() != PRECIOUS
    assert bvh.load_motion(kept).num_frames == window.session.clip_frames[1]
    assert not window.errors


def test_export_all_in_code_asks_too_and_a_missing_folder_cannot_be_chosen(window, tmp_path):
    there = tmp_path / "x - walk with sneak's style.bvh"
    there.write_text(PRECIOUS)
    window.confirm = lambda question: False
    assert not window.export_all(tmp_path / "x", wait=True)
    assert there.read_text() == PRECIOUS and not (tmp_path / "x - sneak with walk's style.bvh").exists()
    dialog = window.export_all_dialog()
    dialog.folder_edit.setText(str(tmp_path / "nowhere"))
    assert not dialog.export_button.isEnabled() and "No folder" in dialog.summary.text()
    dialog.name_edit.setText("")
    assert not dialog.export_button.isEnabled()
