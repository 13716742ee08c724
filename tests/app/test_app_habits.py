"""A studio's habits in the editor (pytest-qt, Xvfb): drops on the 3D picture, Open recent,
linked cameras, maximised tiles, number entry, words, Help, Edit menu, progress, window sizes,
and long work off the GUI thread."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from app_support import SNEAK, WALK, make_window, tiles, xcb  # noqa: F401
from PySide6.QtCore import QEvent, QMimeData, QPoint, QPointF, Qt, QUrl
from PySide6.QtGui import QDragEnterEvent, QDropEvent, QKeySequence
from PySide6.QtTest import QTest
from PySide6.QtWidgets import (
    QAbstractButton,
    QAbstractSpinBox,
    QApplication,
    QComboBox,
    QLabel,
    QSlider,
    QWidget,
)

from stylecomp import samples
from stylecomp.app.presenter import ViewKey
from stylecomp.session.state import MAX_COMPONENTS


def mime(*paths) -> QMimeData:
    data = QMimeData()
    data.setUrls([QUrl.fromLocalFile(str(p)) for p in paths])
    return data


def test_a_bvh_dropped_on_a_clips_3d_picture_replaces_it_with_a_highlight_while_over(window):
    tile = window.grid.tiles[ViewKey("clip", "a")]
    surface = tile.view.surface  # the native GL window: drags reach it, not the tile's widgets
    data = mime(samples.sample_path("run"))
    centre = QPoint(surface.width() // 2, surface.height() // 2)
    with warnings.catch_warnings():  # PySide6 marks Qt's only public constructor deprecated
        warnings.simplefilter("ignore", DeprecationWarning)
        enter = QDragEnterEvent(
            centre, Qt.DropAction.CopyAction, data, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier
        )
    QApplication.sendEvent(surface, enter)
    assert enter.isAccepted() and tile.drop_highlighted
    drop = QDropEvent(
        QPointF(centre),
        Qt.DropAction.CopyAction,
        data,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    QApplication.sendEvent(surface, drop)
    assert not tile.drop_highlighted
    window.wait_for_fit()
    assert window.session.state.path_a.endswith("run.bvh") and window.session.state.path_b.endswith(
        "sneak.bvh"
    )
    assert not window.errors


def test_open_recent_asks_whether_a_clip_goes_to_a_or_b_and_can_remember(window):
    asked = []
    window.ask_clip_target = lambda name: asked.append(name) or ("a", True)
    window._add_recent(samples.sample_path("run"))
    assert window.open_recent(window._recent()[0])
    window.wait_for_fit()
    assert asked == ["run.bvh"] and window.session.state.path_a.endswith("run.bvh")
    window.ask_clip_target = lambda name: pytest.fail("asked again although remembered")
    window._add_recent(samples.sample_path("oldwalk"))
    window.open_recent(window._recent()[0])
    window.wait_for_fit()
    assert window.session.state.path_a.endswith("oldwalk.bvh")


def test_linked_cameras_turn_together_and_a_double_click_maximises_and_restores(window, qtbot):
    a, b = window.grid.tiles[ViewKey("clip", "a")], window.grid.tiles[ViewKey("component", 0)]
    yaw_b = b.view.camera.yaw
    a.view.camera_moved.emit(30.0, 0.0, 1.0)
    assert b.view.camera.yaw == yaw_b  # not linked: every camera is its own
    window.link_action.setChecked(True)
    a.view.camera_moved.emit(30.0, 5.0, 0.5)
    assert b.view.camera.yaw == pytest.approx((yaw_b + 30.0) % 360.0)
    window.link_action.setChecked(False)
    a.view.mouseDoubleClickEvent(_double_click(a.view))
    assert window.grid.maximised == a.key and a.isVisible() and not b.isVisible()
    qtbot.waitUntil(lambda: a.width() > 0.9 * window.grid.width(), timeout=3000)
    a.view.mouseDoubleClickEvent(_double_click(a.view))
    assert window.grid.maximised is None and b.isVisible()


def _double_click(widget):
    from PySide6.QtGui import QMouseEvent

    pos = QPointF(widget.width() / 2, widget.height() / 2)
    return QMouseEvent(
        QEvent.Type.MouseButtonDblClick,
        pos,
        widget.mapToGlobal(pos),
        Qt.MouseButton.LeftButton,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )


def test_the_component_count_refits_when_typing_is_done_and_states_its_maximum(window):
    spin = window.controls.k_spin
    assert spin.maximum() == MAX_COMPONENTS and str(MAX_COMPONENTS) in spin.toolTip()
    spin.setFocus()
    spin.selectAll()
    QTest.keyClicks(spin, "7")
    assert window.session.state.fit.n_components == 5  # not on the keystroke
    QTest.keyClick(spin, Qt.Key.Key_Return)
    assert window.session.state.fit.n_components == 7
    window.wait_for_fit()
    assert len(tiles(window, "component")) == 7


def test_the_low_pass_field_keeps_what_was_typed(window):
    spin = window.controls.cutoff_spin
    spin.setFocus()
    spin.selectAll()
    QTest.keyClicks(spin, "99")
    QTest.keyClick(spin, Qt.Key.Key_Return)
    assert window.session.state.cutoff_hz == 99.0 and spin.value() == 99.0
    window.wait_for_fit()
    assert not window.errors  # above half the frame rate: the transfer's notes say it filters nothing


def test_a_click_on_the_amount_groove_jumps_there(window):
    slider = window.controls.amount_slider
    groove_x = int(slider.width() * 0.9)
    QTest.mouseClick(
        slider,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
        QPoint(groove_x, slider.height() // 2),
    )
    expected = slider.minimum() + (slider.maximum() - slider.minimum()) * 0.9
    assert abs(slider.value() - expected) < 0.08 * (slider.maximum() - slider.minimum())
    assert window.session.state.amount == pytest.approx(slider.value() / 100)
    window.session.undo()  # one edit
    assert window.session.state.amount == 1.0


def test_by_variance_the_greyed_count_is_the_count_in_use(window):
    window.controls.variance_box.setChecked(True)
    window.wait_for_fit()
    assert not window.controls.k_spin.isEnabled()
    assert window.controls.k_spin.value() == window.session.num_components


def test_the_warp_dof_list_is_grouped_by_body_part_with_readable_names_and_auto_explained(window):
    combo = window.controls.warp_combo
    model = combo.model()
    texts = [model.item(r).text() for r in range(model.rowCount())]
    headers = [model.item(r).text() for r in range(model.rowCount()) if not model.item(r).isEnabled()]
    assert headers[:2] == ["Hips", "Spine"] and "Legs" in headers and "Arms" in headers
    assert (
        texts[0].startswith("auto: which foot is ahead")
        and "left step never meets a right" in combo.toolTip()
    )
    assert any(t.strip().startswith("left knee: rotate X  (LeftLeg.Xrotation)") for t in texts)


def test_tooltips_speak_to_animators_without_equation_numbers(window):
    import re

    kinds = (QAbstractButton, QAbstractSpinBox, QComboBox, QSlider, QLabel)
    tips = [w.toolTip() for w in window.findChildren(QWidget) if isinstance(w, kinds)]
    tips += [a.toolTip() for a in window.actions()]
    assert not [t for t in tips if re.search(r"\beq(uation)?\.?\s*\d|\(\d\)|paper eq", t)]
    assert not [t for t in tips if "FastICA" in t or "m'ab" in t]


def test_help_has_the_shortcut_sheet_and_a_walkthrough(window):
    menus = {a.text().replace("&", ""): a.menu() for a in window.menuBar().actions()}
    items = [a.text().replace("&", "") for a in menus["Help"].actions()]
    assert any("Keyboard" in i for i in items) and any("transfer a style" in i for i in items)
    window.show_shortcuts()
    text = window.help_box.text()
    assert "Ctrl+Z" in text and "Ctrl+Y" in text and "Double-click" in text
    window.help_box.close()
    window.show_walkthrough()
    assert "Tick the style components" in window.help_box.text()
    window.help_box.close()


def test_the_edit_menu_says_what_undo_will_undo_and_ctrl_y_redoes(window):
    window.controls.amount_spin.setValue(0.4)
    assert window.undo_action.text() == "&Undo amount change"
    window.controls.direction_combo.setCurrentIndex(2)
    assert window.undo_action.text() == "&Undo direction change"
    window.undo_action.trigger()
    assert window.redo_action.text() == "&Redo direction change"
    assert QKeySequence("Ctrl+Y") in window.redo_action.shortcuts()
    window.redo_action.trigger()
    assert window.session.state.direction == "both"


def test_progress_shows_in_the_box_of_the_work_with_its_stage(window, qtbot, tmp_path):
    window.controls.k_spin.setValue(4)
    window._fit_timer.stop()
    window._start_fit()
    group = window.controls.groups["decomposition"]
    assert group.progress.isVisible() and "(1 of 2)" in group.stage.text()
    assert not window.controls.groups["output"].progress.isVisible()
    window.wait_for_fit()
    assert not group.progress.isVisible()
    window.export_gif(ViewKey("component", 0), tmp_path / "c.gif")
    assert window.controls.groups["output"].progress.isVisible() and not group.progress.isVisible()
    window.runner.wait()


@pytest.mark.parametrize("size", [(1024, 700), (2560, 1440)])
def test_the_side_panel_fits_small_windows_and_large_ones_use_the_space(window, qtbot, size):
    window.resize(*size)
    qtbot.waitUntil(lambda: abs(window.width() - size[0]) < 5, timeout=3000)
    QApplication.processEvents()
    side = window.side.viewport()
    cut = []
    kinds = (QAbstractButton, QAbstractSpinBox, QComboBox, QSlider)
    for w in window.controls.findChildren(QWidget):
        if not isinstance(w, kinds) or not w.isVisibleTo(window.controls):
            continue
        left = w.mapTo(side, QPoint(0, 0)).x()
        if (
            left < 0
            or left + w.width() > side.width() + 1
            or w.width() < min(w.minimumSizeHint().width(), 60)
        ):
            cut.append(f"{type(w).__name__} {getattr(w, 'text', lambda: '')()} {w.width()} px")
    assert not cut
    grid = window.grid.width()
    if size[0] > 2000:
        assert grid > 0.7 * size[0] and window.side.width() > 400  # wider controls, more viewport
        assert min(t.width() for t in window.grid.tiles.values()) > 300


def test_a_warp_change_is_worked_out_in_the_worker_with_the_previous_result_shown(window, qtbot):
    tile = window.grid.tiles[ViewKey("result", "a_gets_b")]
    before = tile.view._clip.copy()
    window.session.set_warp_dof("LeftUpLeg.Xrotation")
    window._refresh_results()  # what the results timer runs: it starts the build and returns
    assert window.session.live_pending("a_gets_b") and window.runner.busy
    np.testing.assert_array_equal(tile.view._clip, before)  # the previous result until the new one
    assert "updating" in tile.stats.text()
    assert not window.results_up_to_date()
    window.wait_for_fit()
    # The new result is the one built on the new warp (on these clips the suggested components
    # follow the gait cycle both share, so their transfer keeps the base's cycle whatever the warp).
    assert window.session.live("a_gets_b").warp.dof.startswith("LeftUpLeg.Xrotation")
    assert window.results_up_to_date() and "updating" not in tile.stats.text()


def test_ten_components_each_have_their_own_colour_and_an_uncut_title(window, qtbot):
    window.resize(1600, 1000)
    window.controls.k_spin.setValue(10)
    window.wait_for_fit()
    comps = tiles(window, "component")
    # k is the least; a fit may grow it by up to three (see test_app.py's ten-component test)
    assert 10 <= len(comps) <= 13 and len({t.colour for t in comps}) == len(comps)
    QApplication.processEvents()
    for tile in comps:
        label = tile.title
        shown = label.text()
        # The title shown is the whole one or its short form, and it fits its label.
        assert f"Component {tile.key.ident + 1}</b>" in shown or f"<b>{tile.key.ident + 1}</b>" in shown
        assert label.sizeHint().width() <= label.width() + 2, shown
        if tile.badge.isVisibleTo(tile):
            assert tile.badge.sizeHint().width() <= tile.badge.width() + 2
