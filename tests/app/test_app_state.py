"""The editor never shows or exports something other than what the user chose (pytest-qt, Xvfb).

A load that fails leaves every label, tile, result, the undo history and the export names as
they were; export writes exactly the typed name; opening other clips starts an untitled
session; dialogs never default to the package's samples; tiles frame new content.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from app_support import SNEAK, WALK, make_window, tiles, xcb  # noqa: F401
from PySide6.QtWidgets import QFileDialog, QMessageBox

from stylecomp import samples
from stylecomp.app.presenter import ViewKey
from stylecomp.io import bvh

Button = QMessageBox.StandardButton


def other_rig(tmp_path: Path) -> Path:
    """The walk on a skeleton with a joint of another name (B is put onto A's skeleton for it)."""
    path = tmp_path / "other_rig.bvh"
    path.write_text(WALK.read_text().replace("LeftForeArm", "LeftElbowJoint"))
    return path


def one_frame(tmp_path: Path) -> Path:
    """The walk cut to its first frame: it reads fine, but it cannot be decomposed."""
    head, _, motion = WALK.read_text().partition("MOTION")
    lines = motion.strip().splitlines()
    frame_time = next(line for line in lines if line.startswith("Frame Time"))
    first = next(line for line in lines if re.match(r"^\s*-?\d", line))
    path = tmp_path / "one_frame.bvh"
    path.write_text(f"{head}MOTION\nFrames: 1\n{frame_time}\n{first}\n")
    return path


def scaled(tmp_path: Path, factor: float) -> Path:
    """The walk in other units (offsets and the root's path times ``factor``)."""
    lines = WALK.read_text().splitlines()
    out, motion = [], False
    for line in lines:
        if line.strip().startswith("OFFSET"):
            head, *nums = line.split()
            indent = line[: len(line) - len(line.lstrip())]
            line = indent + " ".join([head] + [f"{float(n) * factor:.6g}" for n in nums])
        elif motion and re.match(r"^\s*-?\d", line):
            nums = line.split()
            nums[:3] = [f"{float(n) * factor:.6g}" for n in nums[:3]]
            line = " ".join(nums)
        elif line.startswith("Frame Time"):
            motion = True
        out.append(line)
    path = tmp_path / f"walk_x{factor:g}.bvh"
    path.write_text("\n".join(out) + "\n")
    return path


def snapshot(window) -> dict:
    """Everything a user sees of the session and what export would write."""
    s, c = window.session, window.controls
    return {
        "state": s.state,
        "undo": list(s._undo),
        "title": window.windowTitle(),
        "labels": {k: label.text() for k, label in c.clip_labels.items()},
        "tiles": {k: (t.title.text(), t.stats.text()) for k, t in window.grid.tiles.items()},
        "points": {k: t.view._clip.copy() for k, t in window.grid.tiles.items() if t.view._clip is not None},
        "exports": {n: str(p.name) for n, p in window.export_targets("x").items()},
        "result": s.result_points("a_gets_b"),
    }


def assert_same(before: dict, after: dict) -> None:
    for key in ("state", "undo", "title", "labels", "tiles", "exports"):
        assert after[key] == before[key], key
    assert after["points"].keys() == before["points"].keys()
    for key, points in before["points"].items():
        np.testing.assert_array_equal(after["points"][key], points, err_msg=str(key))
    np.testing.assert_array_equal(after["result"], before["result"])


def test_a_clip_that_cannot_be_decomposed_changes_nothing_and_export_writes_the_result_on_screen(
    window, tmp_path
):
    window.controls.amount_spin.setValue(0.8)  # some history
    window.wait_for_fit()
    before = snapshot(window)
    bad = one_frame(tmp_path)
    assert window.open_files([bad], "a")  # read fine: checked in the worker
    window.wait_for_fit()
    assert "one_frame.bvh not opened" in window.errors[-1] and "Nothing was changed" in window.errors[-1]
    assert "1 frame(s)" in window.errors[-1]
    assert_same(before, snapshot(window))
    assert window.session.undo() and window.session.state.amount == 1.0  # the history is intact
    window.session.redo()
    out = tmp_path / "out.bvh"
    assert window.export(window.selected_result(), out, wait=True)
    shown = window.grid.tiles[ViewKey("result", "a_gets_b")].view._clip
    from stylecomp.core.kinematics import world_positions

    np.testing.assert_allclose(world_positions(bvh.load_motion(out), end_sites=True), shown, atol=1e-3)


def test_a_bundled_clip_dropped_on_a_session_of_another_rig_opens_onto_its_rig(qtbot, tmp_path):
    import shutil

    a, b = other_rig(tmp_path), tmp_path / "other_b.bvh"
    shutil.copy(a, b)
    b.write_text(a.read_text().replace("0.0", "0.5", 3))
    w = make_window(qtbot, tmp_path)
    w.open_files([a, b])
    w.wait_for_fit()
    assert not w.errors and w.session.state.path_b.endswith("other_b.bvh")
    assert w.session.retargeted is None
    w._dropped(ViewKey("clip", "b"), [str(samples.sample_path("sneak"))])
    w.wait_for_fit()
    assert not w.errors, w.errors
    assert Path(w.session.state.path_b).name == "sneak.bvh"
    assert w.session.retargeted is not None  # put onto A's skeleton (LeftElbowJoint is the forearm)
    assert w.session.retargeted.mapping.pairs["LeftElbowJoint"] == "LeftForeArm"
    assert w.session.result_motion("a_gets_b").skeleton.names == w.session.motion("a").skeleton.names
    failing = one_frame(tmp_path)
    before = snapshot(w)
    w._dropped(ViewKey("clip", "b"), [str(failing)])
    w.wait_for_fit()
    assert "not opened" in w.errors[-1]
    assert_same(before, snapshot(w))


def test_a_failed_refit_goes_back_to_the_settings_on_screen(window, monkeypatch):
    import stylecomp.session.model as model

    def broken(_request):
        raise model.StylecompError("FastICA fell over")

    monkeypatch.setattr(model.EditSession, "compute_decomposition", staticmethod(broken))
    window.controls.k_spin.setValue(3)
    window.wait_for_fit()
    assert "The previous settings are back" in window.errors[-1]
    assert window.session.state.fit.n_components == 5 and window.controls.k_spin.value() == 5
    assert not window.session.fit_pending and window.results_up_to_date()


def test_export_writes_exactly_the_name_typed_and_export_all_readable_names_both_ways(
    window, tmp_path, monkeypatch
):
    typed = tmp_path / "sneaky_walk.bvh"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *a, **k: (str(typed), ""))
    window.session.set_direction("both")
    window.wait_for_fit()
    window.controls.export_choice.setCurrentIndex(1)  # B with A's style
    window.export_dialog()
    window.runner.wait()
    assert [p.name for p in tmp_path.glob("*.bvh")] == ["sneaky_walk.bvh"]
    assert bvh.load_motion(typed).num_frames == window.session.clip_frames[1]  # the B-based one chosen
    typed.unlink()
    window.session.set_direction("a_gets_b")  # one direction shown: Export all still writes both
    window.session.set_scale("b", 1, 3.0)
    window.wait_for_fit()
    dialog = window.export_all_dialog()  # the folder and the start of the names, every file listed
    dialog.folder_edit.setText(str(tmp_path))
    dialog.name_edit.setText("sneaky_walk")
    dialog.export_button.click()
    window.runner.wait()
    assert sorted(p.name for p in tmp_path.glob("*.bvh")) == [
        "sneaky_walk - sneak with walk's style.bvh",
        "sneaky_walk - sneak, component 2 x3.bvh",
        "sneaky_walk - walk with sneak's style.bvh",
    ]
    assert not window.errors


def test_export_refuses_while_the_result_on_screen_is_being_recomputed(window, tmp_path):
    window.controls.k_spin.setValue(3)
    assert not window.results_up_to_date()
    assert window.guard(window.export, "a_gets_b", tmp_path / "x.bvh") is None
    assert "being recomputed" in window.errors[-1] and not (tmp_path / "x.bvh").exists()
    assert not window.controls.export_button.isEnabled()
    window.wait_for_fit()
    assert window.controls.export_button.isEnabled()


def test_opening_other_clips_starts_an_untitled_session_and_asks_once(window, tmp_path, monkeypatch):
    project = window.session.save_project(tmp_path / "mine.stylecomp")
    saved = project.read_text()
    window.controls.amount_spin.setValue(0.4)
    assert "mine.stylecomp" in window.windowTitle()
    asked = []
    window.ask_save = lambda: asked.append(window.session.project_path) or Button.Discard
    window.open_files([samples.sample_path("run"), samples.sample_path("oldwalk")])
    assert not asked  # not before the new clips were checked
    window.wait_for_fit()
    assert asked == [project]  # once, naming the old session
    assert "untitled" in window.windowTitle() and "mine.stylecomp" not in window.windowTitle()
    assert window.session.project_path is None and not window.session.can_undo
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *a, **k: ("", ""))
    assert window.save() is None  # Save asks for a name: it never writes the old project
    assert project.read_text() == saved


def test_dialogs_start_in_the_last_folder_never_the_samples(window, tmp_path, monkeypatch):
    window.open_samples()
    window.wait_for_fit()
    assert Path(window._last_folder()).resolve() != Path(samples.sample_path("walk")).resolve().parent
    seen = []
    monkeypatch.setattr(
        QFileDialog,
        "getSaveFileName",
        lambda _w, _t, start, _f: seen.append(start) or (str(tmp_path / "chosen" / "a.bvh"), ""),
    )
    (tmp_path / "chosen").mkdir()
    window.export_dialog()
    window.runner.wait()
    window.export_dialog()
    window.runner.wait()
    assert Path(seen[-1]).parent == tmp_path / "chosen"
    assert Path(seen[-1]).name == "walk with sneak's style.bvh"


def test_overwriting_a_source_clip_defaults_to_no(window):
    box = window.question_box("walk.bvh is a source clip. Overwrite it with the result?")
    assert box.defaultButton() is box.button(Button.No) and box.escapeButton() is box.button(Button.No)


def test_every_tile_frames_its_content_when_the_clips_change_size(window, tmp_path):
    def drawn(tile):
        image = tile.view.grab_array().astype(float)
        return int((np.linalg.norm(image - image[2, 2], axis=-1) > 40).sum())

    before = {
        k.kind: drawn(t) for k, t in window.grid.tiles.items() if k.kind in ("result", "sum", "component")
    }
    big = scaled(tmp_path, 10.0)
    other = tmp_path / "walk_x10_copy.bvh"
    other.write_text(big.read_text())
    window.open_files([big, other])
    window.wait_for_fit()
    assert not window.errors
    for key, tile in window.grid.tiles.items():
        if key.kind in before:
            # Ten times larger clips fill the view as the old ones did: no giant feet.
            assert 0.5 * before[key.kind] < drawn(tile) < 2.0 * before[key.kind], key
