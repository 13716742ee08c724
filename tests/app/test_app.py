"""The editor window: opening, viewports, refits and editing (pytest-qt, Xvfb, software GL).

See ``app_support`` for the display, the fixtures and why no test blocks on a dialog.
"""

from __future__ import annotations

import numpy as np
from app_support import BACKGROUND, colour_pixels, make_window, tile_tints, tiles, xcb  # noqa: F401
from PySide6.QtCore import Qt
from PySide6.QtTest import QTest

from stylecomp.app.viewgrid import ViewGrid, ViewKey
from stylecomp.session import EditSession


def drag_slider(slider, value: int) -> None:
    """Press, move and release the slider's handle, as a mouse drag does."""
    slider.setSliderDown(True)
    for v in np.linspace(slider.value(), value, 6).round().astype(int):
        slider.setValue(int(v))
    slider.setSliderDown(False)  # emits sliderReleased


# ---------------------------------------------------------------------------- opening
def test_the_editor_opens_on_the_samples_and_decomposes_them_in_a_worker(qtbot, tmp_path):
    w = make_window(qtbot, tmp_path)
    assert w.open_samples()
    assert not w.session.has_clips  # nothing changes until the clips are checked (decomposed)
    qtbot.waitUntil(lambda: w.runner.busy, timeout=5000)  # the fit runs off the GUI thread
    assert w.controls.groups["clips"].progress.isVisible()  # in the Clips box, where it belongs
    assert not w.controls.groups["output"].progress.isVisible()
    w.wait_for_fit()
    assert not w.errors
    keys = list(w.grid.tiles)
    assert keys[:3] == [ViewKey("clip", "a"), ViewKey("clip", "b"), ViewKey("result", "a_gets_b")]
    assert len(tiles(w, "component")) == 5 and len(tiles(w, "sum")) == 1
    assert "walk.bvh + sneak.bvh" in w.windowTitle()
    suggested = w.session.decomposition.suggested_
    assert [t.badge.isVisibleTo(t) for t in tiles(w, "component")] == [i in suggested for i in range(5)]
    assert all(t.check.isChecked() == (i in suggested) for i, t in enumerate(tiles(w, "component")))


def test_every_component_viewport_draws_its_skeleton(window):
    for i, tile in enumerate(tiles(window, "component")):
        image = tile.view.grab_array()
        assert tile.view.error is None
        assert colour_pixels(image, tile_tints(tile)) > 150, f"component {i + 1} shows no skeleton"
        np.testing.assert_allclose(image[2, image.shape[1] // 2], BACKGROUND, atol=2)  # sky above it


def test_ten_components_fit_the_window_without_scrolling(window, qtbot):
    window.resize(1600, 1000)  # the smallest screen the editor is designed for
    window.controls.k_spin.setValue(10)
    window.wait_for_fit()
    comps = tiles(window, "component")
    # k is the least: a fit whose suggestion covers too little grows it by up to three (on the
    # bundled pair 10 or 11 from one environment to another).
    assert 10 <= len(comps) <= 13 and len(comps) == window.session.decomposition.n_components_
    grid = window.grid.rect()
    for tile in window.grid.tiles.values():
        geo = tile.geometry()
        assert grid.contains(geo), "a tile lies outside the grid"
        assert geo.width() >= 150 and geo.height() >= 110
    assert ViewGrid.best_columns(2, 1200, 700) == 2 and ViewGrid.best_columns(16, 1200, 700) == 4


def test_a_refit_keeps_the_old_components_until_it_lands_and_the_window_responds(window, qtbot):
    old_tiles = tiles(window, "component")
    window.controls.k_spin.setValue(3)
    assert tiles(window, "component") == old_tiles  # still the five old ones
    qtbot.waitUntil(lambda: window.runner.busy, timeout=5000)
    window.session.set_frame(7)  # the model and the widgets work meanwhile
    assert window.timeline.slider.value() == 7
    qtbot.waitUntil(lambda: len(tiles(window, "component")) == 3, timeout=60000)
    assert not window.errors


def test_a_failed_fit_reaches_the_user_and_the_editor_stays_usable(window, qtbot, monkeypatch):
    def broken(_request):
        raise ValueError("FastICA blew up")

    monkeypatch.setattr(EditSession, "compute_decomposition", staticmethod(broken))
    window.controls.k_spin.setValue(4)
    qtbot.waitUntil(lambda: bool(window.errors), timeout=10000)
    assert "FastICA blew up" in window.errors[-1]
    window.wait_for_fit()  # returns: the failed fit is not retried until something changes
    assert len(window.errors) == 1
    assert len(tiles(window, "component")) == 5  # the previous components stay
    window.session.undo()  # back to the fit that worked
    assert not window.session.fit_pending
    assert all(t.check.isEnabled() for t in tiles(window, "component"))


# ---------------------------------------------------------------------------- editing
def test_moving_the_amount_slider_changes_the_result_pose_in_one_undo_step(window, qtbot):
    tile = window.grid.tiles[ViewKey("result", "a_gets_b")]
    window.session.set_frame(20)
    qtbot.wait(50)
    before_points = tile.view._clip.copy()
    before_image = tile.view.grab_array()
    drag_slider(window.controls.amount_slider, 0)
    qtbot.waitUntil(lambda: not np.array_equal(tile.view._clip, before_points), timeout=5000)
    assert window.session.state.amount == 0.0
    assert window.controls.amount_spin.value() == 0.0
    np.testing.assert_allclose(tile.view._clip, window.session.result_points("a_gets_b", 0.0), atol=1e-4)
    assert not np.array_equal(tile.view.grab_array(), before_image)
    window.undo_action.trigger()  # the whole drag is one edit
    assert window.session.state.amount == 1.0 and window.controls.amount_slider.value() == 100


def test_a_slider_move_shows_the_frame_on_screen_first_then_the_whole_clip(window, qtbot, monkeypatch):
    s = window.session
    tile = window.grid.tiles[ViewKey("result", "a_gets_b")]
    s.set_frame(20)
    qtbot.wait(50)
    before = tile.view._clip.copy()
    warps = []
    monkeypatch.setattr(window.curves, "show_warp", lambda *a: warps.append(a))
    slider = window.controls.amount_slider
    slider.setSliderDown(True)  # a drag
    slider.setValue(40)
    qtbot.waitUntil(tile.view.has_pose, timeout=2000)
    np.testing.assert_array_equal(tile.view._clip, before)  # the whole clip waits for a pause
    np.testing.assert_allclose(tile.view._pose[1], s.result_points("a_gets_b", 0.4)[20], atol=1e-4)
    s.set_frame(21)  # playing on during the drag: the next frame shows the new amount too
    assert tile.view.has_pose()
    np.testing.assert_allclose(tile.view._pose[1], s.result_points("a_gets_b", 0.4)[21], atol=1e-4)
    slider.setSliderDown(False)
    qtbot.waitUntil(lambda: not tile.view.has_pose(), timeout=3000)
    np.testing.assert_allclose(tile.view._clip, s.result_points("a_gets_b", 0.4), atol=1e-4)
    assert warps == []  # the warp does not depend on the amount: not redrawn


def test_playing_at_a_settled_amount_evaluates_nothing(window, qtbot, monkeypatch):
    s = window.session
    drag_slider(window.controls.amount_slider, 50)
    # Settled: the whole clip evaluated and the quality report made (once, after the drag).
    window.wait_for_fit()
    assert not window._preview and not window._report_timer.isActive() and not window.background.busy
    live = s.live("a_gets_b")
    calls = []
    for name in ("points", "evaluate", "result"):
        original = getattr(live, name)
        monkeypatch.setattr(live, name, lambda *a, _o=original, **k: (calls.append(a), _o(*a, **k))[1])
    tile = window.grid.tiles[ViewKey("result", "a_gets_b")]
    for frame in range(0, 90, 3):
        s.set_frame(frame)
        assert tile.view.frame == s.local_frame("a", frame)
    qtbot.wait(100)
    assert calls == []


def test_ticking_two_components_and_merging_adds_a_viewport(window, qtbot):
    comps = tiles(window, "component")
    for tile in comps:
        tile.check.setChecked(False)
    comps[1].check.setChecked(True)
    comps[3].check.setChecked(True)
    assert window.session.ticked == (1, 3)
    assert window.controls.merge_button.isEnabled()
    qtbot.mouseClick(window.controls.merge_button, Qt.MouseButton.LeftButton)
    merge = window.grid.tiles.get(ViewKey("merge", (1, 3)))
    assert merge is not None and merge.check.isChecked()
    window.wait_for_background()  # its points are made in the worker
    assert colour_pixels(merge.view.grab_array(), tile_tints(merge)) > 150
    window.undo_action.trigger()
    assert ViewKey("merge", (1, 3)) not in window.grid.tiles


def test_undo_and_redo_restore_the_controls_and_the_results(window):
    c = window.controls
    c.direction_combo.setCurrentIndex(2)  # both directions
    assert ViewKey("result", "b_gets_a") in window.grid.tiles
    c.cutoff_spin.setValue(3.0)
    c.feet_box.setChecked(False)
    for _ in range(3):
        window.undo_action.trigger()
    assert c.direction_combo.currentIndex() == 0 and c.cutoff_spin.value() == 6.0 and c.feet_box.isChecked()
    assert ViewKey("result", "b_gets_a") not in window.grid.tiles
    window.redo_action.trigger()
    assert c.direction_combo.currentIndex() == 2 and ViewKey("result", "b_gets_a") in window.grid.tiles


def test_keyboard_plays_steps_and_jumps(window, qtbot):
    with qtbot.waitActive(window):
        window.activateWindow()
    QTest.keyClick(window, Qt.Key.Key_End)
    assert window.session.frame == window.session.num_frames - 1
    QTest.keyClick(window, Qt.Key.Key_Home)
    QTest.keyClick(window, Qt.Key.Key_Right)
    assert window.session.frame == 1
    QTest.keyClick(window, Qt.Key.Key_Space)
    assert window.session.playing
    qtbot.waitUntil(lambda: window.session.frame > 3, timeout=5000)
    QTest.keyClick(window, Qt.Key.Key_Space)
    assert not window.session.playing


def test_the_gui_command_opens_the_samples_or_says_why_not(qtbot, tmp_path, capsys):
    from PySide6.QtCore import QSettings

    from stylecomp import cli
    from stylecomp.app import open_editor

    settings = QSettings(str(tmp_path / "s.ini"), QSettings.Format.IniFormat)
    w = open_editor([tmp_path / "missing.bvh"], settings=settings)
    qtbot.addWidget(w)
    w.ask_save = lambda: None
    w.wait_for_fit()  # the clip is read in the worker; then the samples open
    assert "missing.bvh" in w.errors[0]  # the user is told, and lands on the samples
    assert len(tiles(w, "component")) == 5
    assert cli.main(["gui", str(tmp_path / "missing.bvh")]) == 2
    assert cli.main(["gui", "a.bvh", "b.bvh", "c.bvh"]) == 2
    err = capsys.readouterr().err
    assert "missing.bvh: no such file" in err and "two BVH clips" in err


def test_every_control_explains_itself(window):
    from PySide6.QtWidgets import (
        QAbstractButton,
        QAbstractSlider,
        QAbstractSpinBox,
        QComboBox,
        QScrollBar,
        QWidget,
    )

    kinds = (QAbstractButton, QAbstractSlider, QAbstractSpinBox, QComboBox)
    silent = []
    for panel in (window.controls, window.timeline, window.grid):
        for widget in panel.findChildren(QWidget):
            if isinstance(widget, QScrollBar):  # Qt's own, inside lists and combo pop-ups
                continue
            if isinstance(widget, kinds) and not widget.toolTip() and not isinstance(widget.parent(), kinds):
                silent.append(
                    f"{type(widget).__name__} {widget.objectName() or getattr(widget, 'text', str)()}"
                )
    assert not silent
    assert all(a.toolTip() for a in window.actions())


def test_choosing_a_warp_dof_realigns_and_shows_the_new_warp(window, qtbot):
    combo = window.controls.warp_combo
    names = [combo.itemData(i) for i in range(combo.count())]
    assert names[0] == "auto" and "LeftUpLeg.Xrotation" in names
    before = window.session.live("a_gets_b").warp.path.copy()
    combo.setCurrentText("LeftUpLeg.Xrotation")
    combo.lineEdit().editingFinished.emit()
    assert window.session.state.warp_dof == "LeftUpLeg.Xrotation"
    qtbot.waitUntil(
        lambda: "LeftUpLeg.Xrotation" in window.curves.warp_plot.plotItem.titleLabel.text, timeout=5000
    )
    window.wait_for_fit()  # the transfer is rebuilt in the worker
    assert not np.array_equal(window.session.live("a_gets_b").warp.path, before)
    combo.setCurrentText("NoSuchJoint.Xrotation")
    combo.lineEdit().editingFinished.emit()
    assert "NoSuchJoint" in window.errors[-1] and "LeftUpLeg.Xrotation" in combo.currentText()


def test_scaling_a_component_in_its_clip_adds_a_result_viewport(window, qtbot):
    c = window.controls
    c.scale_component.setCurrentIndex(0)
    c.scale_clip.setCurrentIndex(1)  # in B
    c.scale_spin.setValue(0.0)
    key = ViewKey("result", "scaled_b_0")
    assert key in window.grid.tiles
    tile = window.grid.tiles[key]
    assert "B, component 1" in tile.title.text()
    qtbot.waitUntil(lambda: tile.view._clip is not None, timeout=5000)
    np.testing.assert_allclose(tile.view._clip, window.session.result_points("scaled_b_0"), atol=1e-4)
    assert colour_pixels(tile.view.grab_array(), tile_tints(tile)) > 150


def test_dragging_the_frame_line_in_the_curves_scrubs(window):
    window.curves.frame_line.setValue(200.2)
    assert window.session.frame == 200
    assert window.timeline.slider.value() == 200
    assert window.grid.tiles[ViewKey("component", 0)].view.frame == 200
    fa = window.session.clip_frames[0]
    assert window.grid.tiles[ViewKey("clip", "b")].view.frame == 200 - fa
    assert "B" in window.grid.tiles[ViewKey("component", 0)].half.text()
