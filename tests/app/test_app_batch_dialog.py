"""File > Batch...: the editor's settings applied to chosen clips, in the background, writing
what ``stylecomp batch`` writes (pytest-qt on Xvfb; see ``app_support``)."""

from __future__ import annotations

import csv
import json

from app_support import SNEAK, WALK, make_window, xcb  # noqa: F401
from PySide6.QtWidgets import QMenu

from stylecomp import (
    cli,
    samples,
)
from stylecomp.app.batch_dialog import BatchDialog

RUN, OLD = samples.sample_path("run"), samples.sample_path("oldwalk")


def _menu_action(window, text: str):
    file = next(a.menu() for a in window.menuBar().actions() if a.text() == "&File")
    assert isinstance(file, QMenu)
    return next(a for a in file.actions() if a.text() == text)


def test_the_batch_writes_what_the_command_writes(window, qtbot, tmp_path):
    window.controls.amount_spin.setValue(0.6)
    _menu_action(window, "&Batch\u2026").trigger()
    dialog = window._batch_dialog
    assert isinstance(dialog, BatchDialog) and dialog.isVisible()
    assert dialog.style_edit.text() == str(SNEAK)  # clip B by default
    assert "amount 0.6" in dialog.settings_label.text() and "components auto" in dialog.settings_label.text()
    bad = tmp_path / "broken.bvh"
    bad.write_text(WALK.read_text()[:-2000])
    dialog.add_bases([WALK, bad, RUN, WALK])  # the second walk is the same file: added once
    assert dialog.bases.count() == 3
    dialog.out_edit.setText(str(tmp_path / "gui"))
    dialog.workers_spin.setValue(0)
    qtbot.mouseClick(dialog.run_button, qtbot_button())
    assert dialog.running and not dialog.run_button.isEnabled()
    assert dialog.wait(120000)
    assert dialog.result.counts == {"ok": 2, "failed": 1, "skipped": 0}
    assert dialog.bar.value() == dialog.bar.maximum() == 3
    assert [dialog.table.item(r, 1).text() for r in range(3)] == ["ok", "failed", "ok"]
    assert dialog.table.item(1, 2).text().startswith(f"{bad}:")
    assert "2 ok, 1 failed" in dialog.status.text()
    # The same outputs and table as the command with the same settings.
    cli_out = tmp_path / "cli"
    assert (
        cli.main(
            [
                "batch",
                "--workers",
                "0",
                "-q",
                "--style",
                str(SNEAK),
                str(WALK),
                str(bad),
                str(RUN),
                "-o",
                str(cli_out),
                "--amount",
                "0.6",
            ]
        )
        == 1
    )
    for name in ("walk__sneak.bvh", "run__sneak.bvh"):
        assert (tmp_path / "gui" / name).read_bytes() == (cli_out / name).read_bytes()
    rows = list(csv.DictReader((tmp_path / "gui" / "batch-report.csv").read_text().splitlines()))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert json.loads((tmp_path / "gui" / "walk__sneak.json").read_text())["settings"]["amount"] == 0.6
    # Again: nothing to redo.
    assert dialog.start() and dialog.wait(60000)
    assert dialog.result.counts == {"ok": 0, "failed": 1, "skipped": 2}
    assert window.errors == []


def test_stop_ends_the_batch_and_says_what_was_not_run(window, tmp_path):
    dialog = BatchDialog.show_for(window)
    copies = []
    for i in range(6):
        copy = tmp_path / f"walk{i}.bvh"
        copy.write_bytes(WALK.read_bytes())
        copies.append(copy)
    dialog.add_bases(copies)
    dialog.out_edit.setText(str(tmp_path / "out"))
    dialog.workers_spin.setValue(0)
    dialog._progress.job.connect(lambda entry, counts: dialog.stop())  # stop after the first job
    assert dialog.start() and dialog.wait(120000)
    counts = dialog.result.counts
    assert counts["ok"] >= 1 and counts["ok"] + counts["failed"] == 6 and counts["failed"] >= 1
    messages = [e.message for e in dialog.result.entries if e.status == "failed"]
    assert set(messages) == {"not run: the batch was stopped"}
    assert len(list((tmp_path / "out").glob("walk*__sneak.bvh"))) == counts["ok"]


def test_what_is_missing_is_said_in_the_dialog(window, tmp_path):
    dialog = BatchDialog.show_for(window)
    dialog.style_edit.setText("")
    assert not dialog.start() and dialog.status.text() == "Choose the style clip."
    dialog.style_edit.setText(str(SNEAK))
    assert not dialog.start() and dialog.status.text() == "Add at least one base clip."
    dialog.add_bases([WALK])
    assert not dialog.start() and dialog.status.text() == "Choose the output folder."
    dialog.out_edit.setText(str(WALK))  # a file, not a folder
    assert not dialog.start() and str(WALK) in dialog.status.text()
    dialog.bases.setCurrentRow(0)
    dialog.remove_selected()
    assert dialog.base_paths() == []
    assert window.errors == []


def qtbot_button():
    from PySide6.QtCore import Qt

    return Qt.MouseButton.LeftButton
