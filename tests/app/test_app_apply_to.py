"""Clip C, "apply to", through the editor's widgets (pytest-qt, Xvfb, software GL).

The bundled walk is clip A (the neutral), the old man's walk clip B (the style) and the run
clip C: the run gets the change from the walk to the old walk (the paper's clumsy run). See
``app_support`` for the display and why no test blocks on a dialog.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from app_support import make_window, xcb  # noqa: F401
from PySide6.QtCore import QMimeData, QPointF, Qt, QUrl
from PySide6.QtGui import QDropEvent
from PySide6.QtWidgets import QFileDialog

from stylecomp import samples
from stylecomp.app.presenter import ViewKey
from stylecomp.core.kinematics import world_positions
from stylecomp.io import bvh
from stylecomp.session import APPLY, EditSession

WALK, OLD, RUN = (samples.sample_path(n) for n in ("walk", "oldwalk", "run"))
C_TILE = ViewKey("result", APPLY)


@pytest.fixture(scope="module")
def walks():
    """One fit of the walk and the old walk: (request, decomposition)."""
    s = EditSession(bvh)
    s.open_clips(WALK, OLD)
    request = s.fit_request()
    return request, EditSession.compute_decomposition(request)


@pytest.fixture
def window(qtbot, tmp_path, walks):
    session = EditSession(bvh)
    session.open_clips(WALK, OLD)
    session.apply_decomposition(walks[1], walks[0])
    w = make_window(qtbot, tmp_path, session)
    w.wait_for_fit()
    yield w
    w.session.set_playing(False)
    w._error_box.done(0)


def choose_c(window, path, monkeypatch) -> None:
    """Clip C's Open... button, the file dialog answered with ``path``."""
    monkeypatch.setattr(QFileDialog, "getOpenFileName", lambda *a, **k: (str(path), ""))
    window.controls.clip_c_button.click()
    window.wait_for_fit()


def run_points() -> np.ndarray:
    return world_positions(bvh.load_motion(RUN), end_sites=True)


def test_choosing_c_adds_its_result_tile_in_the_results_row_built_in_the_worker(window, qtbot, monkeypatch):
    assert C_TILE not in window.grid.tiles and window.controls.clip_c_label.text().endswith("</i>")
    assert not window.controls.clear_c_button.isEnabled()
    monkeypatch.setattr(QFileDialog, "getOpenFileName", lambda *a, **k: (str(RUN), ""))
    window.controls.clip_c_button.click()
    assert window.session.state.path_c is None  # not yet: its transfer is built first, off the GUI thread
    assert window.runner.busy and window.opening and not window.controls.export_button.isEnabled()
    window.wait_for_fit()
    assert not window.errors
    keys = list(window.grid.tiles)
    assert keys[:4] == [ViewKey("clip", "a"), ViewKey("clip", "b"), ViewKey("result", "a_gets_b"), C_TILE]
    tile = window.grid.tiles[C_TILE]
    assert "C with A\u2192B's style" in tile.title.text() and "run.bvh" in tile.toolTip()
    assert "clip C's timing" in tile.stats.text()
    shown = tile.view._clip
    assert shown.shape == run_points().shape  # C's frames on C's skeleton
    assert np.abs(shown - run_points()).max() > 1.0  # a run with the old walk's carriage, not the run
    np.testing.assert_allclose(shown, window.session.result_points(APPLY), atol=1e-4)
    assert "run.bvh" in window.controls.clip_c_label.text() and window.controls.clear_c_button.isEnabled()
    window.wait_for_background()  # the report is made in the worker
    report = window.controls.report_label.text()
    assert "<b>A with B's style</b>" in report and "<b>C with A\u2192B's style</b>" in report
    assert report.count("Posture") == 2


def test_cs_result_follows_the_amount_slider_and_the_transfer_settings(window, monkeypatch):
    choose_c(window, RUN, monkeypatch)
    tile = window.grid.tiles[C_TILE]
    window.controls.amount_spin.setValue(0.0)
    window.wait_for_fit()
    np.testing.assert_allclose(tile.view._clip, run_points(), atol=1e-4)
    window.controls.amount_spin.setValue(0.5)
    window.wait_for_fit()
    half = tile.view._clip.copy()
    assert np.abs(half - run_points()).max() > 0.3
    window.controls.mask_combo.setCurrentIndex(1)
    window.controls.mask_combo.activated.emit(1)  # the upper body only
    window.wait_for_fit()
    assert window.session.state.mask == ("upper",)
    np.testing.assert_allclose(tile.view._clip, window.session.result_points(APPLY), atol=1e-4)
    assert np.abs(tile.view._clip - half).max() > 1e-3


def test_cs_result_exports_to_the_typed_name_and_export_all_names_it(window, monkeypatch, tmp_path):
    choose_c(window, RUN, monkeypatch)
    combo = window.controls.export_choice
    index = combo.findData(APPLY)
    assert index >= 0 and combo.itemText(index) == "C with A\u2192B's style"
    combo.setCurrentIndex(index)
    typed = tmp_path / "clumsy run"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *a, **k: (str(typed), ""))
    window.export_dialog()
    window.runner.wait()
    out = tmp_path / "clumsy run.bvh"
    assert out.exists() and not window.errors
    written = world_positions(bvh.load_motion(out), end_sites=True)
    np.testing.assert_allclose(written, window.grid.tiles[C_TILE].view._clip, atol=1e-3)
    targets = window.export_targets(tmp_path / "take")
    assert targets[APPLY].name == "take - run with walk-to-oldwalk style.bvh"
    assert window.export_all(tmp_path / "take", wait=True)
    assert all(p.exists() for p in targets.values())


def test_undo_clears_c_and_redo_brings_it_back(window, monkeypatch):
    choose_c(window, RUN, monkeypatch)
    assert window.undo_action.text() == "&Undo apply to run.bvh"
    window.undo_action.trigger()
    window.wait_for_fit()
    assert window.session.state.path_c is None and C_TILE not in window.grid.tiles
    assert window.controls.export_choice.findData(APPLY) < 0
    window.redo_action.trigger()
    window.wait_for_fit()
    assert C_TILE in window.grid.tiles
    window.controls.clear_c_button.click()
    window.wait_for_fit()
    assert C_TILE not in window.grid.tiles and window.undo_action.text() == "&Undo clear clip C"


def test_a_saved_session_reopens_with_c_and_its_result(window, qtbot, monkeypatch, tmp_path):
    choose_c(window, RUN, monkeypatch)
    window.controls.amount_spin.setValue(1.3)
    window.wait_for_fit()
    expected = window.session.result_points(APPLY)
    path = window.session.save_project(tmp_path / "clumsy.stylecomp")
    assert "c" in json.loads(path.read_text())["clips"]
    other = make_window(qtbot, tmp_path)
    assert other.open_files([path])
    other.wait_for_fit()
    assert not other.errors and "run.bvh" in other.controls.clip_c_label.text()
    np.testing.assert_allclose(other.grid.tiles[C_TILE].view._clip, expected, atol=1e-4)
    other._error_box.done(0)


def test_a_c_on_another_rig_is_refused_and_nothing_changes(window, monkeypatch, tmp_path):
    choose_c(window, RUN, monkeypatch)
    other = tmp_path / "robot_run.bvh"
    other.write_text(Path(RUN).read_text().replace("LeftForeArm", "LeftElbowJoint"))
    before_state, before_undo = window.session.state, list(window.session._undo)
    before_points = window.grid.tiles[C_TILE].view._clip.copy()
    before_label = window.controls.clip_c_label.text()
    choose_c(window, other, monkeypatch)
    message = window.errors[-1]
    assert "robot_run.bvh" in message and "clip A's skeleton" in message and "LeftElbowJoint" in message
    assert window.session.state == before_state and window.session._undo == before_undo
    assert window.controls.clip_c_label.text() == before_label
    np.testing.assert_array_equal(window.grid.tiles[C_TILE].view._clip, before_points)
    assert not any("robot_run" in p for p in window.session._motions)


def test_dropping_a_clip_on_cs_row_or_its_tile_sets_c(window, tmp_path):
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(RUN))])
    label = window.controls.clip_c_label
    event = QDropEvent(
        QPointF(label.rect().center()),
        Qt.DropAction.CopyAction,
        mime,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    label.dropEvent(event)
    window.wait_for_fit()
    assert window.session.state.path_c == str(Path(RUN).resolve()) and C_TILE in window.grid.tiles
    copy = tmp_path / "my_run.bvh"
    copy.write_text(Path(RUN).read_text())
    window._dropped(C_TILE, [str(copy)])  # what a drop on the tile's caption or picture does
    window.wait_for_fit()
    assert window.session.state.path_c == str(copy.resolve())
    assert window.session.state.path_a == str(Path(WALK).resolve())


def test_a_c_whose_transfer_fails_in_the_worker_is_not_opened_and_nothing_changes(window, monkeypatch):
    import stylecomp.core.pipeline as pipeline

    def broken(*_a, **_k):
        raise ValueError("no steps found")

    monkeypatch.setattr(pipeline, "LiveApply", broken)
    before_state, before_undo = window.session.state, list(window.session._undo)
    choose_c(window, RUN, monkeypatch)
    assert window.errors[-1] == "run.bvh not opened as clip C: no steps found. Nothing was changed."
    assert window.session.state == before_state and window.session._undo == before_undo
    assert C_TILE not in window.grid.tiles and not window.opening
    assert window.controls.export_button.isEnabled()


@pytest.mark.parametrize("size", [(1280, 800), (1600, 1000)])
def test_a_long_clip_c_name_is_elided_in_the_middle_never_cut(window, monkeypatch, tmp_path, qtbot, size):
    long_name = "old_mans_run_take_03_cleaned_for_retarget.bvh"
    path = tmp_path / long_name
    path.write_text(RUN.read_text())
    window.resize(*size)
    choose_c(window, path, monkeypatch)
    qtbot.wait(50)  # laid out at that size
    label = window.controls.clip_c_label
    metrics = label.fontMetrics()
    room = label.contentsRect().width() - metrics.horizontalAdvance("\u25cf ")
    shown = label.shown_name()
    assert room > 80  # the row's buttons leave the name room to say something
    assert "\u2026" in shown and shown.startswith("old_") and shown.endswith(".bvh")
    assert metrics.horizontalAdvance(shown) <= room  # drawn whole: nothing cut at the edge
    assert long_name in label.text() and long_name in label.toolTip()  # the whole name is kept
    # The buttons beside it are whole too.
    for button in (window.controls.clip_c_button, window.controls.clear_c_button):
        assert button.fontMetrics().horizontalAdvance(button.text()) < button.width()
