"""Opening a session or restoring an autosave is checked in full before anything changes.

Through the real window (pytest-qt, Xvfb): File > Open with a damaged project, with one whose
clips are missing, damaged or cannot be decomposed, or whose settings name what its clips do
not have, is one line in the GUI with the session exactly as it was (state, undo history,
project file, labels, tiles) and no question asked; a good project replaces the session at
once, its decomposition and results with it; an autosave whose clip was damaged since is
refused the same way and kept. See ``app_support`` for the display and the questions.
"""

from __future__ import annotations

import json
import os
import shutil

import pytest
from app_support import SNEAK, WALK, make_window, tiles, xcb  # noqa: F401
from PySide6.QtWidgets import QFileDialog, QMessageBox

from stylecomp import samples
from stylecomp.app import recovery
from stylecomp.app.presenter import ViewKey
from stylecomp.session.autosave import AutosaveStore

OLD, RUN = samples.sample_path("oldwalk"), samples.sample_path("run")


def snapshot(window) -> dict:
    """What the user sees and has: compared before and after a refused open."""
    s, c = window.session, window.controls
    return {
        "state": s.state,
        "undo": list(s._undo),
        "project": s.project_path,
        "modified": s.modified,
        "decomposition": s.decomposition,
        "title": window.windowTitle(),
        "labels": [label.text() for label in c.clip_labels.values()] + [c.clip_c_label.text()],
        "tiles": list(window.grid.tiles),
        "tile_titles": [t.title.text() for t in window.grid.tiles.values()],
        "amount": c.amount_spin.value(),
    }


def open_with_dialog(window, monkeypatch, path) -> None:
    """File > Open..., the file dialog answered with ``path``."""
    monkeypatch.setattr(QFileDialog, "getOpenFileNames", lambda *a, **k: ([str(path)], ""))
    window.open_action.trigger()


def project(tmp_path, window, name, **changes):
    """A project of the window's clips copied next to it, with ``changes`` to its document
    (``clips__b`` is ``document["clips"]["b"]``)."""
    folder = tmp_path / "projects"
    folder.mkdir(exist_ok=True)
    for clip in (WALK, SNEAK, RUN):
        if not (folder / clip.name).exists():
            shutil.copy(clip, folder / clip.name)
    doc = window.session.project_data(folder)
    doc["clips"] = {"a": {"path": "walk.bvh"}, "b": {"path": "sneak.bvh"}}
    for key, value in changes.items():
        target, *path = key.split("__")
        where = doc
        for part in [target, *path][:-1]:
            where = where[part]
        where[[target, *path][-1]] = value
    out = folder / name
    out.write_text(json.dumps(doc, indent=2))
    return out


def damaged_bvh(folder, name, source=SNEAK) -> str:
    """A copy of ``source`` cut off in the middle of its motion (a half-copied file)."""
    text = source.read_text()
    (folder / name).write_text(text[: text.index("MOTION") + (len(text) - text.index("MOTION")) // 2 + 3])
    return name


def one_frame_bvh(folder, name) -> str:
    """A valid BVH of one frame: it reads, but a decomposition needs two."""
    head, motion = SNEAK.read_text().split("MOTION")
    lines = motion.strip().splitlines()
    (folder / name).write_text(f"{head}MOTION\nFrames: 1\n{lines[1]}\n{lines[2]}\n")
    return name


@pytest.fixture
def edited(window):
    """The window with an unsaved edit: a question to save would be asked if anything were to
    replace the session, which a refused open must never get to."""
    window.controls.amount_spin.setValue(0.7)
    window.wait_for_fit()
    window.asked = []  # every question to save: a refused open must never get to one
    window.ask_save = lambda: window.asked.append("save") or QMessageBox.StandardButton.Discard
    return window


CASES = {
    "not JSON": ("truncated.stylecomp", "line 14: not a stylecomp session"),
    "bad value": ("seed.stylecomp", "decomposition.seed"),
    "clip missing": ("missing.stylecomp", "clip 'gone.bvh' not found"),
    "clip damaged": ("damaged.stylecomp", "half.bvh"),
    "clip C damaged": ("damaged_c.stylecomp", "half_run.bvh"),
    "cannot be decomposed": (
        "one_frame.stylecomp",
        "clip B has 1 frame(s); a decomposition needs at least 2",
    ),
    "unknown warp DOF": ("dof.stylecomp", "transfer.warp_dof"),
    "unknown mask joint": ("mask.stylecomp", "transfer.mask names 'Tail'"),
}


def make_case(tmp_path, window, case):
    name, _ = CASES[case]
    folder = tmp_path / "projects"
    if case == "not JSON":
        good = project(tmp_path, window, "good.stylecomp")
        (folder / name).write_text(good.read_text()[:200])
        return folder / name
    if case == "bad value":
        return project(tmp_path, window, name, decomposition__seed="seven")
    if case == "clip missing":
        return project(tmp_path, window, name, clips__b={"path": "gone.bvh"})
    if case == "clip damaged":
        project(tmp_path, window, "tmp.stylecomp")
        return project(tmp_path, window, name, clips__b={"path": damaged_bvh(folder, "half.bvh")})
    if case == "clip C damaged":
        project(tmp_path, window, "tmp.stylecomp")
        return project(tmp_path, window, name, clips__c={"path": damaged_bvh(folder, "half_run.bvh", RUN)})
    if case == "cannot be decomposed":
        project(tmp_path, window, "tmp.stylecomp")
        return project(tmp_path, window, name, clips__b={"path": one_frame_bvh(folder, "still.bvh")})
    if case == "unknown warp DOF":
        return project(tmp_path, window, name, transfer__warp_dof="Tail.Xrotation")
    return project(tmp_path, window, name, transfer__mask=["Tail"])


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_project_is_one_line_and_the_session_is_exactly_as_it_was(edited, tmp_path, monkeypatch, case):
    path = make_case(tmp_path, edited, case)
    before = snapshot(edited)
    open_with_dialog(edited, monkeypatch, path)
    assert snapshot(edited) == before  # nothing yet: it is read in the worker
    edited.wait_for_fit()
    message = edited.errors[-1]
    assert message.startswith(f"{path.name} not opened: ") and message.endswith(". Nothing was changed.")
    assert CASES[case][1] in message and "\n" not in message and "Traceback" not in message
    assert edited.statusBar().currentMessage() == message
    assert snapshot(edited) == before and edited.asked == []
    assert not edited.opening and edited.results_up_to_date() and edited.controls.export_button.isEnabled()
    edited.controls.amount_spin.setValue(1.2)  # still the same session, still editing
    edited.wait_for_fit()
    assert edited.session.state.amount == 1.2 and edited.session.can_undo


def test_a_good_project_replaces_the_session_at_once_with_its_fit_and_results(edited, tmp_path, monkeypatch):
    path = project(
        tmp_path,
        edited,
        "old.stylecomp",
        clips__b={"path": "old.bvh"},
        decomposition__n_components=4,
        transfer__amount=1.4,
        ticked=[1],
    )
    shutil.copy(OLD, path.parent / "old.bvh")
    before = snapshot(edited)
    needed = []
    edited.session.events.connect("fit_needed", needed.append)
    open_with_dialog(edited, monkeypatch, path)
    assert snapshot(edited) == before and edited.opening and not edited.controls.export_button.isEnabled()
    edited.wait_for_fit()
    s = edited.session
    assert edited.asked == ["save"]  # the unsaved edit is offered for saving once the project is known good
    assert s.project_path == path and not s.modified and not s.can_undo
    assert s.state.path_b == str((path.parent / "old.bvh").resolve()) and s.state.amount == 1.4
    assert needed == [] and not s.fit_pending  # its fit came with it: no refit after it opened
    assert s.num_components == 4 and s.state.ticked == (1,)
    assert len(tiles(edited, "component")) == 4 and "old.bvh" in edited.controls.clip_labels["b"].text()
    assert edited.controls.amount_spin.value() == 1.4
    shown = edited.grid.tiles[ViewKey("result", "a_gets_b")].view._clip
    assert shown.shape == s.result_points("a_gets_b").shape
    assert abs(shown - s.result_points("a_gets_b")).max() < 1e-4
    assert not edited.errors


def test_the_newest_of_two_projects_opened_quickly_is_the_one_opened(edited, tmp_path, monkeypatch):
    first = project(tmp_path, edited, "first.stylecomp", transfer__amount=0.3)
    second = project(tmp_path, edited, "second.stylecomp", transfer__amount=1.9)
    open_with_dialog(edited, monkeypatch, first)
    open_with_dialog(edited, monkeypatch, second)  # before the first one's check came back
    edited.wait_for_fit()
    assert edited.session.project_path == second and edited.session.state.amount == 1.9, edited.errors
    assert edited.controls.amount_spin.value() == 1.9 and not edited.errors


def test_an_autosave_whose_clip_was_damaged_since_is_refused_and_kept(qtbot, tmp_path):
    clip = tmp_path / "clips" / "my_sneak.bvh"
    clip.parent.mkdir()
    shutil.copy(SNEAK, clip)
    from stylecomp.io import bvh
    from stylecomp.session import EditSession

    dead = EditSession(bvh)
    dead.open_clips(WALK, clip)
    dead.set_amount(0.4)
    store = AutosaveStore(tmp_path / "state")
    store.write(dead)
    os.close(store._lock_fd)  # the editor was killed
    damaged_bvh(clip.parent, clip.name)  # and the clip damaged after (it is still there)

    w = make_window(qtbot, tmp_path)
    w.open_samples()
    w.wait_for_fit()
    w.controls.amount_spin.setValue(1.6)
    w.wait_for_fit()
    asked = []
    w.ask_save = lambda: asked.append("save") or QMessageBox.StandardButton.Discard
    saver = recovery.Autosaver.for_window(w, AutosaveStore(tmp_path / "state"))
    w.autosave = saver
    (offered,) = saver.offer()
    assert saver.buttons["restore"].isEnabled()  # the file is there: only reading it tells
    before = snapshot(w)
    saver.buttons["restore"].click()
    assert saver.restoring is offered and snapshot(w) == before
    w.wait_for_fit()
    message = w.errors[-1]
    assert message.startswith("The autosaved session was not restored: ") and "my_sneak.bvh" in message
    assert f"the autosave is kept in {offered.path}" in message and message.endswith("Nothing was changed.")
    assert "\n" not in message
    assert snapshot(w) == before and w.session.state.amount == 1.6 and asked == []
    assert saver.restoring is None and saver.box is None
    (again,) = AutosaveStore(tmp_path / "state").orphans()  # kept for when the clip is mended
    assert again.path == offered.path
    again.release()
    saver.close()
