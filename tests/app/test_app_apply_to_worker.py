"""Clip C ("apply to") is read, resampled and built in the worker; the newest choice wins.

A clip C at another frame rate than clip A's is resampled to A's: on a long take that takes
seconds (1.3 s for 72,000 frames at 120 fps to 30), so it must never run on the GUI thread.
Through the real widgets (pytest-qt, Xvfb): the C slot changes only once the worker's result
arrives, the resampling runs on a worker thread (the engine's own ``resample``, watched, not
replaced), and a newer choice made while an older one is still being checked is the only one
ever shown or committed. See ``app_support`` for the display.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from app_support import make_window, xcb  # noqa: F401
from PySide6.QtWidgets import QFileDialog

import stylecomp.core.resample as resample_module
from stylecomp import samples
from stylecomp.app.presenter import ViewKey
from stylecomp.core.kinematics import world_positions
from stylecomp.io import bvh
from stylecomp.session import APPLY, EditSession

WALK, OLD, RUN = (samples.sample_path(n) for n in ("walk", "oldwalk", "run"))
C_TILE = ViewKey("result", APPLY)


@pytest.fixture(scope="module")
def walks():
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


@pytest.fixture
def run_60(tmp_path):
    """The bundled run at 60 fps (clip A runs at 30): clip C must be resampled to 30."""
    path = tmp_path / "run60.bvh"
    bvh.save_motion(path, resample_module.resample(bvh.load_motion(RUN), 60.0))
    return path


@pytest.fixture
def watched(monkeypatch):
    """Every call of the engine's resample, with the thread it ran on (it still resamples)."""
    calls = []
    real = resample_module.resample

    def resample(motion, fps):
        calls.append((threading.current_thread() is threading.main_thread(), motion.num_frames, fps))
        return real(motion, fps)

    monkeypatch.setattr(resample_module, "resample", resample)
    return calls


def choose(window, monkeypatch, path) -> None:
    """The Apply to row's Open... button, the file dialog answered with ``path``."""
    monkeypatch.setattr(QFileDialog, "getOpenFileName", lambda *a, **k: (str(path), ""))
    window.controls.clip_c_button.click()


def test_a_c_at_another_rate_is_resampled_in_the_worker_and_shown_only_when_ready(
    window, monkeypatch, run_60, watched
):
    label = window.controls.clip_c_label.text()
    choose(window, monkeypatch, run_60)
    # Nothing has changed yet and the GUI thread has not read or resampled anything.
    assert window.session.state.path_c is None and C_TILE not in window.grid.tiles
    assert window.controls.clip_c_label.text() == label and window.opening
    assert window.session.motion("c") is None and not any(main for main, *_ in watched)
    window.wait_for_fit()
    assert not window.errors
    assert (
        window.session.state.path_c == str(run_60.resolve())
        and "run60.bvh" in window.controls.clip_c_label.text()
    )
    own = bvh.load_motion(run_60)
    assert [(main, fps) for main, frames, fps in watched if frames == own.num_frames] == [(False, 30.0)]
    tile = window.grid.tiles[C_TILE]
    shown = tile.view._clip
    assert abs(shown.shape[0] - own.num_frames / 2) <= 1  # at clip A's 30 fps
    np.testing.assert_allclose(shown, window.session.result_points(APPLY), atol=1e-4)
    assert (
        "clip C resampled from 60 to 30 fps (clip A's rate)" in window.session.live(APPLY, build=False).notes
    )
    # Playing it, stepping and moving the amount never resample on the GUI thread either.
    for _ in range(5):
        window.session.step(7)
    window.controls.amount_spin.setValue(0.5)
    window.wait_for_fit()
    assert not any(main for main, *_ in watched)


def test_a_newer_choice_supersedes_an_older_one_still_being_checked(window, monkeypatch, run_60, tmp_path):
    newer = tmp_path / "my_run.bvh"
    newer.write_text(RUN.read_text())
    choose(window, monkeypatch, run_60)
    choose(window, monkeypatch, newer)  # before the first one's result has come back
    window.wait_for_fit()
    s = window.session
    assert not window.errors and s.state.path_c == str(newer.resolve())
    tile = window.grid.tiles[C_TILE]
    assert "my_run.bvh" in tile.toolTip() and "my_run.bvh" in window.controls.clip_c_label.text()
    run = world_positions(bvh.load_motion(newer), end_sites=True)
    assert tile.view._clip.shape == run.shape  # the newer clip's frames, never the 60 fps one's
    np.testing.assert_allclose(tile.view._clip, s.result_points(APPLY), atol=1e-4)
    # The older choice never became an edit: one undo clears C.
    assert s.undo_description() == "apply to my_run.bvh"
    s.undo()
    assert s.state.path_c is None and C_TILE not in window.grid.tiles
    assert s.motion("c") is None and str(run_60.resolve()) not in s._motions  # nor kept in memory


def test_a_c_on_another_rig_is_refused_in_the_worker_and_nothing_changes(window, monkeypatch, tmp_path):
    other = tmp_path / "renamed.bvh"
    other.write_text(RUN.read_text().replace("LeftForeArm", "LeftElbowJoint"))
    before, undo = window.session.state, list(window.session._undo)
    choose(window, monkeypatch, other)
    assert window.opening and not window.errors  # read and checked in the worker
    window.wait_for_fit()
    message = window.errors[-1]
    assert message.startswith("renamed.bvh not opened as clip C: renamed.bvh: is not on clip A's skeleton")
    assert message.endswith("Nothing was changed.") and "\n" not in message
    assert window.session.state == before and window.session._undo == undo and C_TILE not in window.grid.tiles
