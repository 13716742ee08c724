"""The editor's files: export, bad files, sessions, drops (pytest-qt, Xvfb, software GL).

See ``app_support`` for the display, the fixtures and why no test blocks on a dialog.
"""

from __future__ import annotations

import numpy as np
import pytest
from app_support import SNEAK, WALK, make_window, xcb  # noqa: F401
from PySide6.QtCore import QMimeData, QPointF, Qt, QUrl
from PySide6.QtGui import QDropEvent

from stylecomp import (
    cli,
    samples,
)
from stylecomp.app.viewgrid import ViewKey


def test_a_bad_file_shows_its_line_and_the_window_stays_usable(window, tmp_path):
    bad = tmp_path / "broken.bvh"
    bad.write_text(WALK.read_text().replace("OFFSET", "OFFSET x", 1))
    before = window.session.state
    assert window.guard(window.open_files, [bad])  # read in the worker: a long take reads for seconds
    assert window.session.state == before and not window.errors
    window.wait_for_fit()
    message = window.errors[-1]
    assert message.startswith("broken.bvh not opened: ") and "broken.bvh" in message and "line" in message
    assert message.endswith("Nothing was changed.") and "\n" not in message
    assert window.statusBar().currentMessage() == message
    assert window.session.state == before
    window.controls.amount_spin.setValue(0.5)
    assert window.session.state.amount == 0.5


def test_export_writes_what_the_command_line_writes(window, tmp_path):
    window.controls.amount_spin.setValue(0.75)
    ours = tmp_path / "editor.bvh"
    assert window.export("a_gets_b", ours, wait=True)
    theirs = tmp_path / "cli.bvh"
    ticked = ",".join(str(i) for i in window.session.ticked)
    assert (
        cli.main(
            [
                "transfer",
                str(WALK),
                str(SNEAK),
                "-o",
                str(theirs),
                "--components",
                ticked,
                "--amount",
                "0.75",
                "-k",
                "5",
                "--seed",
                "0",
            ]
        )
        == 0
    )
    assert ours.read_text() == theirs.read_text()


def test_export_never_overwrites_a_source_clip_without_asking(window, tmp_path):
    source = tmp_path / "walk.bvh"
    source.write_text(WALK.read_text())
    window.guard(window.open_files, [source, SNEAK])
    window.wait_for_fit()
    asked = []
    window.confirm = lambda question: asked.append(question) or False
    assert not window.export("a_gets_b", source, wait=True)
    assert asked and "walk.bvh" in asked[0]
    assert source.read_text() == WALK.read_text()


def test_a_saved_session_reopens_to_the_same_result(window, qtbot, tmp_path):
    window.controls.direction_combo.setCurrentIndex(1)
    window.controls.amount_spin.setValue(1.4)
    path = window.session.save_project(tmp_path / "mine.stylecomp")
    expected = window.session.result_points("b_gets_a")
    other = make_window(qtbot, tmp_path)
    assert other.open_files([path])
    other.wait_for_fit()
    tile = other.grid.tiles[ViewKey("result", "b_gets_a")]
    np.testing.assert_allclose(tile.view._clip, expected, atol=1e-4)
    assert other.controls.amount_spin.value() == 1.4 and other.controls.direction_combo.currentIndex() == 1
    assert "mine.stylecomp" in other.windowTitle()


def test_dropping_a_clip_on_clip_a_replaces_it(window, qtbot):
    tile = window.grid.tiles[ViewKey("clip", "a")]
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(samples.sample_path("run")))])
    pos = QPointF(tile.mapTo(window, tile.rect().center()))
    event = QDropEvent(
        pos, Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier
    )
    window.dropEvent(event)
    window.wait_for_fit()  # checked (decomposed) in the worker, then opened
    assert window.session.state.path_a.endswith("run.bvh")
    assert window.session.state.path_b.endswith("sneak.bvh")
    assert window._recent()[0].endswith("run.bvh")


def test_any_viewport_exports_an_animated_gif_preview(window, tmp_path):
    from PIL import Image

    out = tmp_path / "component.gif"
    window.export_gif(ViewKey("component", 0), out, wait=True)
    window.runner.wait()
    assert not window.errors
    with Image.open(out) as gif:
        assert gif.format == "GIF" and gif.n_frames == window.session.num_frames


def test_opening_other_clips_offers_to_save_the_edits_first(window, tmp_path):
    from PySide6.QtWidgets import QMessageBox

    window.controls.amount_spin.setValue(0.3)
    asked = []
    window.ask_save = lambda: asked.append(True) or QMessageBox.StandardButton.Cancel
    window.open_files([samples.sample_path("run"), samples.sample_path("oldwalk")])
    window.wait_for_fit()  # asked once the new clips are checked
    assert asked and window.session.state.path_a.endswith("walk.bvh")
    window.ask_save = lambda: QMessageBox.StandardButton.Discard
    assert window.open_files([samples.sample_path("run"), samples.sample_path("oldwalk")])
    window.wait_for_fit()
    assert window.session.state.path_b.endswith("oldwalk.bvh") and not window.session.modified


def test_any_viewport_exports_an_mp4_preview(window, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    import re
    import subprocess

    out = tmp_path / "result.mp4"
    window.export_gif(ViewKey("component", 0), out, wait=True)
    probe = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(out), "-f", "null", "-"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert probe.returncode == 0, probe.stderr[-500:]
    assert re.search(rf"frame=\s*{window.session.num_frames}\b", probe.stderr)  # every frame
