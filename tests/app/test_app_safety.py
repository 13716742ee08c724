"""The editor never loses the user's work: autosave, recovery, quitting, failed exports, errors.

In-process (pytest-qt, Xvfb, software GL); ``test_app_recovery.py`` kills a real editor
process. A window gets an autosave in the test's own state folder by :func:`autosaving`.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import sys
import time

import numpy as np
import pytest
from app_support import SNEAK, WALK, make_window, tiles, xcb  # noqa: F401
from PySide6.QtWidgets import QFileDialog, QMessageBox

from stylecomp.app import recovery
from stylecomp.app.main_window import MainWindow
from stylecomp.app.viewgrid import ViewKey
from stylecomp.app.viewport import SkeletonViewport
from stylecomp.io import bvh, files
from stylecomp.session import EditSession
from stylecomp.session.autosave import AutosaveStore

Button = QMessageBox.StandardButton


def autosaving(window: MainWindow, folder) -> recovery.Autosaver:
    window.autosave = recovery.Autosaver.for_window(window, AutosaveStore(folder))
    return window.autosave


def killed(window: MainWindow) -> None:
    """What SIGKILL does to an editor: its files stay, its lock goes, nothing else runs."""
    store = window.autosave.store
    window.autosave = None  # closeEvent's clean-up must not run
    os.close(store._lock_fd)
    store._lock_fd = None


def autosaved(folder) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(folder.glob("session-*.stylecomp"))]


# ---------------------------------------------------------------------------- autosave
def test_edits_are_autosaved_once_after_they_stop_and_a_save_removes_the_autosave(window, qtbot, tmp_path):
    saver = autosaving(window, tmp_path / "state")
    writes = []
    real_write = saver.store.write
    saver.store.write = lambda s: writes.append(s.state.amount) or real_write(s)
    slider = window.controls.amount_slider
    slider.setSliderDown(True)
    for value in range(100, 20, -5):  # a drag: sixteen moves, each an edit
        slider.setValue(value)
        qtbot.wait(20)
    slider.setSliderDown(False)
    assert writes == [] and not saver.store.exists  # not on every tick
    qtbot.waitUntil(lambda: saver.store.exists, timeout=recovery.AUTOSAVE_DELAY_MS + 3000)
    assert writes == [0.25]
    assert autosaved(tmp_path / "state")[0]["transfer"]["amount"] == 0.25
    window.session.save_project(tmp_path / "mine.stylecomp")  # nothing unsaved: no autosave
    qtbot.waitUntil(lambda: not saver.store.exists, timeout=recovery.AUTOSAVE_DELAY_MS + 3000)


def test_a_long_stream_of_edits_is_still_autosaved_on_the_clock(window, qtbot, tmp_path):
    saver = autosaving(window, tmp_path / "state")
    saver._clock.setInterval(300)  # the minute, shortened
    start = time.monotonic()
    for i in range(12):  # edits 100 ms apart: the two-second wait never runs out
        window.controls.amount_spin.setValue(0.5 + i / 100)
        qtbot.wait(100)
        if saver.store.exists:
            break
    assert saver.store.exists and time.monotonic() - start < recovery.AUTOSAVE_DELAY_MS / 1000


def test_an_autosave_that_cannot_be_written_is_said_once(window, qtbot, tmp_path, monkeypatch):
    saver = autosaving(window, tmp_path / "state")

    def full(_session):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(saver.store, "write", full)
    for amount in (0.4, 0.3):
        window.controls.amount_spin.setValue(amount)
        saver.save_now()
    assert len(window.errors) == 1 and "Autosave failed (No space left on device)" in window.errors[0]
    assert "Save the session" in window.errors[0]
    monkeypatch.undo()
    window.controls.amount_spin.setValue(0.2)
    assert saver.save_now() is not None and len(window.errors) == 1


# ---------------------------------------------------------------------------- quitting
def test_quitting_with_unsaved_changes_asks_and_cancel_keeps_everything(window, tmp_path):
    saver = autosaving(window, tmp_path / "state")
    window.controls.amount_spin.setValue(0.4)
    saver.save_now()
    asked = []
    window.ask_save = lambda: asked.append(1) or Button.Cancel
    assert not window.close()
    assert asked and window.isVisible() and window.session.modified
    assert saver.store.exists  # still there should the editor crash later


def test_quitting_and_saving_writes_the_project_then_leaves_no_autosave(window, tmp_path, monkeypatch):
    saver = autosaving(window, tmp_path / "state")
    window.controls.amount_spin.setValue(0.4)
    saver.save_now()
    target = tmp_path / "kept.stylecomp"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", staticmethod(lambda *a, **k: (str(target), "")))
    window.ask_save = lambda: Button.Save
    assert window.close()
    assert json.loads(target.read_text())["transfer"]["amount"] == 0.4
    assert list((tmp_path / "state").iterdir()) == []


def test_quitting_when_the_save_fails_or_is_cancelled_stays_open(window, tmp_path, monkeypatch):
    window.ask_save = lambda: Button.Save
    window.controls.amount_spin.setValue(0.4)
    monkeypatch.setattr(QFileDialog, "getSaveFileName", staticmethod(lambda *a, **k: ("", "")))
    assert not window.close() and window.isVisible()  # the file dialog was cancelled
    project = window.session.save_project(tmp_path / "p.stylecomp")
    window.controls.amount_spin.setValue(0.6)

    def refused(*_a):
        raise PermissionError(errno.EACCES, "Permission denied", str(project))

    monkeypatch.setattr(window.session, "save_project", refused)
    assert not window.close() and window.isVisible()
    assert "p.stylecomp: Permission denied" in window.errors[-1]
    assert json.loads(project.read_text())["transfer"]["amount"] == 0.4


def test_quitting_and_discarding_removes_the_autosave(window, tmp_path):
    saver = autosaving(window, tmp_path / "state")
    window.controls.amount_spin.setValue(0.4)
    saver.save_now()
    window.ask_save = lambda: Button.Discard
    assert window.close() and not saver.store.exists and not saver.store.lock_path.exists()


def test_quitting_an_unchanged_session_asks_nothing(window):
    window.ask_save = lambda: pytest.fail("asked to save an unchanged session")
    window.controls.amount_spin.setValue(0.4)
    window.session.undo()
    assert not window.session.modified and window.close()


# ---------------------------------------------------------------------------- recovery
def test_a_killed_editors_work_is_offered_and_restored_to_the_same_result(window, qtbot, tmp_path):
    state = tmp_path / "state"
    autosaving(window, state)
    c = window.controls
    c.direction_combo.setCurrentIndex(2)
    for tile in tiles(window, "component"):
        tile.check.setChecked(tile.key.ident in (1, 3))
    c.merge_button.click()
    c.amount_spin.setValue(1.3)
    window.session.set_frame(40)
    window.autosave.save_now()
    expected = {n: window.session.result_points(n) for n in window.session.result_names()}
    state_before = window.session.state
    killed(window)

    other = make_window(qtbot, tmp_path)
    assert other.open_samples()
    other.wait_for_fit()  # the samples are checked (decomposed) before they open
    assert not other.session.modified
    saver = autosaving(other, state)
    (offered,) = saver.offer()
    assert saver.box.isVisible() and not saver.box.isModal()  # the editor stays usable behind it
    assert "walk.bvh + sneak.bvh" in saver.box.text() and saver.buttons["restore"].isEnabled()
    saver.buttons["restore"].click()
    assert saver.box is None and saver.restoring is offered and other.opening  # read in the worker
    assert other.session.state != state_before and not other.session.modified  # nothing changed yet
    other.wait_for_fit()
    assert other.session.state == state_before and other.session.frame == 40
    assert other.session.modified and "[*]" in other.windowTitle() and other.isWindowModified()
    assert ViewKey("merge", (1, 3)) in other.grid.tiles and other.controls.amount_spin.value() == 1.3
    for name, points in expected.items():
        np.testing.assert_allclose(other.session.result_points(name), points, atol=1e-6)
        np.testing.assert_allclose(other.grid.tiles[ViewKey("result", name)].view._clip, points, atol=1e-4)
    assert not offered.path.exists() and saver.store.exists  # moved into the new editor's autosave
    assert not other.errors


def test_edits_made_before_answering_are_offered_for_saving_first(window, qtbot, tmp_path):
    state = tmp_path / "state"
    autosaving(window, state)
    window.controls.amount_spin.setValue(0.2)
    window.autosave.save_now()
    killed(window)
    other = make_window(qtbot, tmp_path)
    other.open_samples()
    other.wait_for_fit()
    saver = autosaving(other, state)
    saver.offer()
    other.controls.amount_spin.setValue(0.9)  # the prompt does not block the editor
    other.ask_save = lambda: Button.Cancel
    assert saver.answer("restore")  # read and checked first, then the question
    other.wait_for_fit()
    assert other.session.state.amount == 0.9 and saver.restoring is None
    (again,) = AutosaveStore(state).orphans()  # not lost: kept for the next start
    again.release()


def test_not_now_keeps_it_discard_deletes_it_and_each_offer_comes_in_turn(window, qtbot, tmp_path):
    state = tmp_path / "state"
    autosaving(window, state)
    window.controls.amount_spin.setValue(0.2)
    window.autosave.save_now()
    killed(window)
    second = make_window(qtbot, tmp_path)
    second.open_samples()
    second.wait_for_fit()
    autosaving(second, state)
    assert len(second.autosave.offer()) == 1
    second.autosave.buttons["later"].click()
    assert second.autosave.box is None
    (kept,) = AutosaveStore(state).orphans()
    kept.release()
    second.autosave.close()  # a clean quit of an editor with no work of its own
    third = make_window(qtbot, tmp_path)
    autosaving(third, state)
    assert len(third.autosave.offer()) == 1
    third.autosave.buttons["discard"].click()
    assert AutosaveStore(state).orphans() == [] and list(state.glob("*.stylecomp")) == []


def test_an_autosave_whose_clip_vanished_says_which_and_the_editor_starts_normally(qtbot, tmp_path, fitted):
    clip = tmp_path / "clips" / "my_walk.bvh"
    clip.parent.mkdir()
    shutil.copy(WALK, clip)
    session = EditSession(bvh)
    session.open_clips(clip, SNEAK)
    session.set_amount(0.5)
    store = AutosaveStore(tmp_path / "state")
    store.write(session)
    os.close(store._lock_fd)  # killed
    clip.unlink()

    w = make_window(qtbot, tmp_path)
    w.open_samples()
    w.wait_for_fit()
    saver = autosaving(w, tmp_path / "state")
    saver.offer()
    assert f"clip A, {clip.resolve()}, is missing" in w.errors[-1]
    assert "my_walk.bvh" in saver.box.informativeText() and not saver.buttons["restore"].isEnabled()
    w.ask_save = lambda: pytest.fail("asked to save before a restore that cannot happen")
    assert w.guard(saver.answer, "restore") is None  # refused even when asked in code
    assert "is missing" in w.errors[-1] and "autosave is kept" in w.errors[-1]
    assert w.session.state.path_a.endswith("walk.bvh") and store.path.exists()
    w.wait_for_fit()
    assert len(tiles(w, "component")) == 5


# ---------------------------------------------------------------------------- exports
def full_disk(*_a):
    raise OSError(errno.ENOSPC, "No space left on device")


def no_new_files(*_a, **_k):
    raise PermissionError(errno.EACCES, "Permission denied")


@pytest.mark.parametrize(
    "where, failure, why",
    [
        ("fsync", full_disk, "No space left on device"),
        ("mkstemp", no_new_files, "Permission denied"),
    ],
)
def test_a_failed_export_keeps_the_old_file_says_why_and_the_editor_goes_on(
    window, qtbot, tmp_path, monkeypatch, where, failure, why
):
    target = tmp_path / "result.bvh"
    target.write_text("the previous export\n")
    monkeypatch.setattr(files.os if where == "fsync" else files.tempfile, where, failure)
    assert window.export("a_gets_b", target, wait=True)
    qtbot.waitUntil(lambda: bool(window.errors), timeout=5000)
    message = f"{target}: cannot write ({why}); the existing file is unchanged"
    assert window.errors == [message] and window.statusBar().currentMessage() == message
    assert target.read_text() == "the previous export\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    monkeypatch.undo()
    window.controls.amount_spin.setValue(0.5)
    assert window.export("a_gets_b", target, wait=True)
    qtbot.waitUntil(lambda: target.read_text().startswith("HIERARCHY"), timeout=5000)


def test_an_unexpected_error_in_an_export_worker_reaches_the_user(window, qtbot, tmp_path, monkeypatch):
    def broken(*_a):
        raise ValueError("the writer broke")

    monkeypatch.setattr(bvh, "save_motion", broken)
    assert window.export("a_gets_b", tmp_path / "x.bvh", wait=True)
    qtbot.waitUntil(lambda: bool(window.errors), timeout=5000)
    assert window.errors == ["the writer broke"] and not window.runner.busy
    window.controls.k_spin.setValue(4)  # still usable: a refit runs
    window.wait_for_fit()
    assert len(tiles(window, "component")) == 4


def test_exporting_over_a_source_clip_asks_and_only_a_yes_writes(window, qtbot, tmp_path):
    source = tmp_path / "walk.bvh"
    source.write_text(WALK.read_text())
    # Export all names each file for what it is: "mine - walk, component 1 x2.bvh" for A's
    # component 1 doubled, which here is clip B's own file.
    stem_source = tmp_path / "mine - walk, component 1 x2.bvh"
    stem_source.write_text(SNEAK.read_text())
    window.open_files([source, stem_source])
    window.wait_for_fit()
    window.session.set_scale("a", 0, 2.0)
    window.wait_for_fit()
    asked = []
    window.confirm = lambda question: asked.append(question) or False
    assert not window.export_all(tmp_path / "mine.bvh", wait=True)  # one target is clip B
    assert "mine - walk, component 1 x2.bvh is a source clip" in asked[-1]
    assert stem_source.read_text() == SNEAK.read_text()
    assert sorted(p.name for p in tmp_path.glob("mine*")) == [stem_source.name]  # a No writes none of them
    window.confirm = lambda question: True
    assert window.export("a_gets_b", source, wait=True)
    qtbot.waitUntil(lambda: source.read_text() != WALK.read_text(), timeout=5000)
    assert not window.errors


# ---------------------------------------------------------------------------- no OpenGL
def test_no_usable_opengl_is_said_once_naming_what_is_missing(qtbot, tmp_path, monkeypatch):
    monkeypatch.setattr(SkeletonViewport, "required_gl", (9, 9))
    w = make_window(qtbot, tmp_path, size=(900, 600))
    w.open_samples()
    w.wait_for_fit()
    qtbot.waitUntil(lambda: bool(w.errors), timeout=5000)
    gl = [e for e in w.errors if "OpenGL" in e]
    assert len(gl) == 1 and gl[0].startswith("OpenGL 9.9 is required; this system offers OpenGL ")
    assert all(t.view.error == gl[0] for t in w.grid.tiles.values())
    w.controls.amount_spin.setValue(0.5)  # the rest of the editor works
    assert w.export("a_gets_b", tmp_path / "out.bvh", wait=True)
    qtbot.waitUntil(lambda: (tmp_path / "out.bvh").exists(), timeout=5000)


# ---------------------------------------------------------------------------- unexpected errors
def test_an_unexpected_error_is_shown_and_the_work_autosaved_at_once(window, tmp_path, monkeypatch, capsys):
    saver = autosaving(window, tmp_path / "state")
    monkeypatch.setattr(sys, "excepthook", sys.__excepthook__)
    recovery.report_unexpected_errors(window)
    window.controls.amount_spin.setValue(0.45)
    assert not saver.store.exists  # the two-second wait is running
    try:
        raise KeyError("a bug in a slot")
    except KeyError as exc:
        sys.excepthook(type(exc), exc, exc.__traceback__)  # what PySide6 does with it
    assert "Unexpected error (KeyError: 'a bug in a slot')" in window.errors[-1]
    assert "autosaved" in window.errors[-1] and saver.store.exists
    assert "a bug in a slot" in capsys.readouterr().err  # the traceback for a report
    window.controls.amount_spin.setValue(0.5)  # the editor goes on
    assert window.session.state.amount == 0.5
