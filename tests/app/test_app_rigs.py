"""The editor with clips on other skeletons and other up axes (pytest-qt, Xvfb, software GL).

* A clip B on another skeleton opens: the window says what was mapped, B's tile shows B on its
  own skeleton, "B with A's style" is labelled as B on A's rig.
* The mapping table (Clips > Joint mapping...): a row edited and applied refits with it, and
  undo brings the automatic map back.
* The up-axis choice is a control of the decomposition; a Z-up clip's tile stands upright.

See ``app_support`` for the display and why no test blocks on a dialog.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from app_support import colour_pixels, make_window, tile_tints, xcb  # noqa: F401
from PySide6.QtWidgets import QDialogButtonBox
from retarget_rigs import cmu_names, z_up

from stylecomp import samples
from stylecomp.app.presenter import ViewKey
from stylecomp.core.kinematics import point_parents
from stylecomp.io import bvh


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rig-clips")
    walk = shutil.copy(samples.sample_path("walk"), folder / "walk.bvh")
    sneak = bvh.load_motion(samples.sample_path("sneak"))
    out = {
        "walk": walk,
        "cmu": folder / "sneak_cmu.bvh",
        "walk_zup": folder / "walk_zup.bvh",
        "sneak_zup": folder / "sneak_zup.bvh",
    }
    bvh.save_motion(out["cmu"], cmu_names(sneak))  # CMU's names: LeftShoulder is the upper arm
    bvh.save_motion(out["walk_zup"], z_up(bvh.load_motion(walk)))
    bvh.save_motion(out["sneak_zup"], z_up(sneak))
    return out


def opened(qtbot, tmp_path, a, b):
    w = make_window(qtbot, tmp_path)
    assert w.open_files([a, b])
    w.wait_for_fit(120000)
    assert not w.errors, w.errors
    return w


def test_a_clip_b_on_another_skeleton_opens_and_says_what_was_mapped(qtbot, tmp_path, clips):
    w = opened(qtbot, tmp_path, clips["walk"], clips["cmu"])
    s = w.session
    assert s.retargeted is not None
    assert "sneak_cmu.bvh retargeted onto walk.bvh's skeleton" in w.statusBar().currentMessage()
    assert "points mapped" in w.statusBar().currentMessage()
    label = w.controls.mapping_label
    assert label.isVisible() and "37 of 37</b> of A's points mapped" in label.text()
    assert "joint-direction error" in label.toolTip()
    # B's tile draws B's own skeleton (its own names); the results are on A's.
    b_tile = w.grid.tiles[ViewKey("clip", "b")]
    joints = s.motion("b").skeleton.names
    assert w.presenter.anatomy("b", own=True).names[: len(joints)] == joints
    np.testing.assert_array_equal(w.presenter.parents(b_tile.key), point_parents(s.motion("b").skeleton))
    assert "on its own rig" in b_tile.stats.text()
    w.controls.direction_combo.setCurrentIndex(2)  # both directions
    w.wait_for_fit(120000)
    assert s.state.direction == "both"
    assert "B on A's rig, A's style" in w.grid.tiles[ViewKey("result", "b_gets_a")].title.text()
    assert w.controls.direction_combo.itemText(1) == "B (on A's rig) gets A's style"
    choice = w.controls.export_choice
    assert [choice.itemText(i) for i in range(choice.count())] == [
        "A with B's style",
        "B on A's rig, A's style",
    ]
    assert (
        w.export_targets(tmp_path / "x")["b_gets_a"].name
        == "x - sneak_cmu on walk's rig with walk's style.bvh"
    )
    assert s.result_motion("b_gets_a").skeleton.names == s.motion("a").skeleton.names


def test_a_mapping_row_edited_in_the_table_refits_and_undo_brings_the_automatic_map_back(
    qtbot, tmp_path, clips
):
    w = opened(qtbot, tmp_path, clips["walk"], clips["cmu"])
    s = w.session
    before = s.result_points("a_gets_b")
    w.mapping_action.trigger()
    dialog = w.mapping_dialog
    assert dialog.isVisible()
    names = [dialog.table.item(r, 0).text() for r in range(dialog.table.rowCount())]
    assert names == s.motion("a").skeleton.names + [n for n in names if n.endswith("(End Site)")]
    row = names.index("LeftArm")
    combo = dialog.table.cellWidget(row, 1)
    assert combo.currentText() == "LeftShoulder"  # CMU's LeftShoulder is the upper arm: the shape says so
    assert dialog.table.item(row, 3).text() == "name and shape"
    apply = dialog.buttons.button(QDialogButtonBox.StandardButton.Apply)
    assert not apply.isEnabled()  # nothing edited yet
    # The left forearm follows B's left hand instead: a visible change of the left arm.
    forearm = dialog.table.cellWidget(names.index("LeftForeArm"), 1)
    forearm.setCurrentIndex(forearm.findText("LeftWrist"))
    assert apply.isEnabled() and "Apply to refit" in dialog.summary.text()
    apply.click()
    assert s.state.joint_map == (("LeftForeArm", "LeftWrist"),)
    w.wait_for_fit(120000)
    assert not w.errors, w.errors
    r = s.retargeted
    assert r.mapping.pairs["LeftForeArm"] == "LeftWrist" and r.mapping.how["LeftForeArm"] == "mapping table"
    after = s.result_points("a_gets_b")
    assert np.abs(after - before).max() > 1.0  # the refit's result moved
    # The table shows the applied map again; undo (the window's action) restores the automatic one.
    assert dialog.table.cellWidget(names.index("LeftForeArm"), 1).currentText() == "LeftWrist"
    assert w.undo_action.text() == "&Undo joint mapping change"
    w.undo_action.trigger()
    w.wait_for_fit(120000)
    assert s.state.joint_map == ()
    assert dialog.table.cellWidget(names.index("LeftForeArm"), 1).currentText() == "LeftElbow"
    np.testing.assert_allclose(s.result_points("a_gets_b"), before)


def test_the_table_saves_and_loads_the_map_file(qtbot, tmp_path, clips):
    import json

    w = opened(qtbot, tmp_path, clips["walk"], clips["cmu"])
    dialog = w.show_mapping()
    dialog.set_pair("Head", "Neck")
    path = dialog.save(tmp_path / "m.json")
    data = json.loads(path.read_text())
    assert data["format"] == "stylecomp-joint-map" and data["joints"]["Head"] == "Neck"
    dialog.fill(w.session.joint_mapping())  # back to what the session uses
    assert dialog.pairs()["Head"] == "Head"
    dialog.load(path)
    assert dialog.pairs()["Head"] == "Neck"
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    dialog._guard(dialog.load, bad)
    assert any("bad.json:1:2: not valid JSON" in e for e in w.errors)


def test_a_z_up_clip_stands_upright_in_its_tile(qtbot, tmp_path, clips):
    w = opened(qtbot, tmp_path, clips["walk_zup"], clips["sneak_zup"])
    s = w.session
    assert s.decomposition.up == "z"
    assert w.controls.up_combo.currentText() == "auto: Z up"
    for key in (ViewKey("clip", "a"), ViewKey("clip", "b"), ViewKey("result", "a_gets_b")):
        tile = w.grid.tiles[key]
        image = tile.view.grab_array()
        assert colour_pixels(image, tile_tints(tile)) > 150, key  # drawn
        # Where the camera puts the figure it draws: head above the feet, taller than wide,
        # filling a good part of the tile's height.
        view = tile.view
        size = (max(view.width(), 1), max(view.height(), 1))
        pose = view.camera.project(view._clip[view.frame], size)
        anatomy = w.presenter.anatomy(w.presenter.skeleton_clip(key), own=key.kind == "clip")
        head = pose[anatomy.head]
        feet = pose[[i for i, n in enumerate(anatomy.names) if "ToeBase" in n or "Toe" in n]]
        assert head[1] < feet[:, 1].min(), key  # screen y grows downwards
        height, width = np.ptp(pose[:, 1]), np.ptp(pose[:, 0])
        assert height > 1.3 * width, (key, height, width)
        assert height > 0.35 * size[1], (key, height, size)


def test_the_up_axis_control_is_an_undoable_edit(qtbot, tmp_path, clips):
    w = opened(qtbot, tmp_path, clips["walk"], clips["cmu"])
    s = w.session
    combo = w.controls.up_combo
    assert combo.currentData() == "auto" and combo.currentText() == "auto: Y up"
    combo.setCurrentIndex(combo.findData("y"))
    assert s.state.fit.up == "y"
    w.wait_for_fit(120000)
    assert not w.errors and s.decomposition.up == "y"
    assert w.undo_action.text() == "&Undo up axis change"
    w.undo_action.trigger()
    assert s.state.fit.up == "auto" and combo.currentData() == "auto"
