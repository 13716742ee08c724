"""The quality report, merged tiles and exports are made in a worker; the window stays live.

On a long take each of them takes seconds (the whole clip evaluated, the joined clip
decoded, a file written), so none runs on the GUI thread. Through the real widgets
(pytest-qt, Xvfb), with the engine's own functions watched or held back in the worker (not
replaced): what lands is shown only if it is still what the user chose (a report made for
an amount left since is dropped), the panel and the tiles say they are updating meanwhile,
and an export writes the amount of the moment it was asked for, whatever the slider does
while it writes. See ``app_support`` for the display.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from app_support import make_window, tiles, xcb  # noqa: F401

from stylecomp import samples
from stylecomp.app.controls import REPORT_UPDATING
from stylecomp.app.presenter import ViewKey, report_html
from stylecomp.core.decompose import StyleDecomposition
from stylecomp.core.pipeline import LiveTransfer

RESULT = "a_gets_b"


def on_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@pytest.fixture
def held(monkeypatch):
    """Hold back a watched engine call in the worker until ``release()``: ``hold(cls, name,
    when)`` makes ``cls.name`` wait (in a worker only, and where ``when(obj, args)``) and
    records every call's thread and arguments."""
    from PySide6.QtCore import QThreadPool

    pool = QThreadPool.globalInstance()
    threads = pool.maxThreadCount()
    pool.setMaxThreadCount(max(threads, 3))  # a held call keeps a thread: a fit needs another

    class Held:
        def __init__(self) -> None:
            self.gate = threading.Event()
            self.calls: list[tuple[bool, tuple]] = []
            self.waiting = threading.Event()

        def hold(self, cls, name, when=lambda obj, args: True) -> None:
            real = getattr(cls, name)

            def watched(obj, *args, **kwargs):
                main = on_main_thread()
                self.calls.append((main, args))
                if not main and when(obj, args):
                    self.waiting.set()
                    assert self.gate.wait(30), "never released"
                return real(obj, *args, **kwargs)

            monkeypatch.setattr(cls, name, watched)

        def release(self) -> None:
            self.gate.set()

    held = Held()
    yield held
    held.release()  # never leave a worker waiting
    pool.waitForDone(30000)
    pool.setMaxThreadCount(threads)


def report_text(window) -> str:
    return window.controls.report_label.text()


def expected_report(window, amount: float) -> str:
    return report_html(window.session.live(RESULT).result(amount).report)


def test_the_report_is_made_in_the_worker_and_shown_when_it_lands(window, qtbot, held):
    held.hold(LiveTransfer, "result")
    before = report_text(window)
    assert "Posture" in before
    window.controls.amount_spin.setValue(0.6)
    # At once, before the worker has anything: the numbers on screen are of another amount.
    qtbot.waitUntil(lambda: REPORT_UPDATING in report_text(window), timeout=2000)
    qtbot.waitUntil(held.waiting.is_set, timeout=5000)  # the report's evaluation, in the worker
    assert REPORT_UPDATING in report_text(window) and not window.runner.busy
    assert window.controls.amount_slider.isEnabled() and all(
        t.check.isEnabled() for t in tiles(window, "component")
    )
    held.release()
    qtbot.waitUntil(lambda: "Posture" in report_text(window), timeout=10000)
    assert report_text(window) == expected_report(window, 0.6) != before
    assert held.calls and all(not main for main, _ in held.calls[:1])  # made off the GUI thread
    assert not window.errors


def test_a_report_that_lands_for_an_amount_left_since_is_dropped(window, qtbot, held, monkeypatch):
    held.hold(LiveTransfer, "result", when=lambda live, args: args and args[0] == 0.6)
    shown = []
    show = window.controls.show_report
    monkeypatch.setattr(window.controls, "show_report", lambda text: (shown.append(text), show(text))[1])
    window.controls.amount_spin.setValue(0.6)
    qtbot.waitUntil(held.waiting.is_set, timeout=5000)  # 0.6's report is being made
    window.controls.amount_spin.setValue(0.8)  # the user moves on before it lands
    qtbot.waitUntil(lambda: REPORT_UPDATING in report_text(window), timeout=2000)
    held.release()
    qtbot.waitUntil(lambda: "Posture" in report_text(window), timeout=10000)
    window.wait_for_background()
    at_06, at_08 = expected_report(window, 0.6), expected_report(window, 0.8)
    assert at_06 != at_08
    assert report_text(window) == at_08
    assert at_06 not in shown  # never on screen, not even for a moment
    made = [args[0] for main, args in held.calls if not main]
    assert made == [0.6, 0.8]  # one at a time: 0.6's landed (and was dropped), then 0.8's
    assert not window.errors


def test_a_new_amount_shows_the_frame_on_screen_at_once_and_the_whole_clip_from_the_worker(
    window, qtbot, held, monkeypatch
):
    s = window.session
    # Without pinned feet a frame needs only itself (pinned, a walk's frame depends on contacts
    # spanning the clip, and the engine evaluates the whole of it for that frame).
    window.controls.feet_box.setChecked(False)
    window.wait_for_fit()
    tile = window.grid.tiles[ViewKey("result", RESULT)]
    s.set_frame(40)
    whole = []  # (on the GUI thread?) for every whole-clip evaluation
    real = LiveTransfer._postprocess

    def watched(live, X, timings, frames=None, *args, **kwargs):
        if frames is None:
            whole.append(on_main_thread())
        return real(live, X, timings, frames, *args, **kwargs)

    monkeypatch.setattr(LiveTransfer, "_postprocess", watched)
    held.hold(LiveTransfer, "points", when=lambda live, args: args == (0.4,))
    before = tile.view._clip.copy()
    window.controls.amount_spin.setValue(0.4)
    qtbot.waitUntil(held.waiting.is_set, timeout=5000)  # the whole clip at 0.4, in the worker
    assert tile.view.has_pose()  # the frame on screen shows 0.4 already
    np.testing.assert_allclose(tile.view._pose[1], s.result_points(RESULT, 0.4, frames=[40])[0], atol=1e-4)
    np.testing.assert_array_equal(tile.view._clip, before)
    held.release()
    qtbot.waitUntil(lambda: not tile.view.has_pose(), timeout=10000)
    np.testing.assert_allclose(tile.view._clip, s.result_points(RESULT, 0.4), atol=1e-4)
    assert whole and not any(whole)  # never on the GUI thread
    assert not window.errors


def test_an_export_writes_the_amount_it_was_asked_for_while_the_slider_moves(window, qtbot, held, tmp_path):
    s = window.session
    window.controls.amount_spin.setValue(1.0)
    window.wait_for_fit()
    expected = tmp_path / "expected.bvh"
    s.export(RESULT, expected)  # the same export, written at once at amount 1
    held.hold(LiveTransfer, "evaluate")  # the export's evaluation waits in the worker
    out = tmp_path / "out.bvh"
    assert window.export(RESULT, out)
    qtbot.waitUntil(held.waiting.is_set, timeout=5000)
    # The window stays live while it writes: the slider moves, the result follows it.
    slider = window.controls.amount_slider
    assert slider.isEnabled() and not window.runner.busy
    slider.setSliderDown(True)
    for value in (80, 55, 30):
        slider.setValue(value)
        qtbot.wait(20)
    slider.setSliderDown(False)
    assert s.state.amount == 0.3 and not out.exists()
    held.release()
    qtbot.waitUntil(out.exists, timeout=10000)
    window.wait_for_fit()
    assert out.read_text() == expected.read_text()  # amount 1, as when Export was pressed
    now = tmp_path / "now.bvh"
    s.export(RESULT, now)
    assert now.read_text() != expected.read_text()  # (the slider's amount writes another file)
    assert "Wrote out.bvh" in window.statusBar().currentMessage() and not window.errors
    assert not window.controls.groups["output"].progress.isVisible()


def test_a_failed_write_is_one_line_and_the_editor_goes_on(window, qtbot, tmp_path):
    assert window.export(RESULT, tmp_path / "no folder" / "out.bvh", wait=True)
    qtbot.waitUntil(lambda: bool(window.errors), timeout=5000)
    assert len(window.errors) == 1 and "\n" not in window.errors[0]
    assert window.statusBar().currentMessage() == window.errors[0]
    assert not window.controls.groups["output"].progress.isVisible()
    window.controls.amount_spin.setValue(0.4)
    window.wait_for_fit()
    assert "Posture" in report_text(window)


def test_a_merged_tile_says_merging_until_its_content_lands(window, qtbot, held):
    held.hold(StyleDecomposition, "component_points")
    s = window.session
    s.set_ticked([0, 1])
    s.merge_ticked()
    key = ViewKey("merge", (0, 1))
    tile = window.grid.tiles[key]
    assert "merging\u2026" in tile.stats.text() and tile.view._clip is None
    qtbot.waitUntil(held.waiting.is_set, timeout=5000)  # the joined clip decoded in the worker
    assert window.background.busy and "merging\u2026" in tile.stats.text()
    held.release()
    qtbot.waitUntil(lambda: tile.view._clip is not None, timeout=10000)
    merged = [main for main, args in held.calls if list(args[0]) == [0, 1]]
    assert merged == [False]  # once, in the worker
    assert "merging" not in tile.stats.text() and "mostly" in tile.stats.text()
    np.testing.assert_allclose(tile.view._clip, s.component_points([0, 1]), atol=1e-5)
    # An exaggeration is made there too, and shows the merge at that factor.
    window._exaggerate(key, 2.0)
    assert tile.view._clip is None and "merging\u2026" in tile.stats.text()
    window.wait_for_background()
    d = s.decomposition
    idx = d.components_index([0, 1])
    scaled = d.features_.points(d.mean_ + 2.0 * (d.sources("ab")[:, idx] @ d.mixing_[:, idx].T))
    np.testing.assert_allclose(tile.view._clip, scaled, atol=1e-5)
    assert not window.errors


def test_a_merge_made_for_a_fit_replaced_meanwhile_is_never_shown(window, qtbot, held):
    s = window.session
    old = s.decomposition
    s.set_ticked([0, 1])
    held.hold(StyleDecomposition, "component_points", when=lambda d, args: d is old)
    s.merge_ticked()
    qtbot.waitUntil(held.waiting.is_set, timeout=5000)  # the old fit's merge, held
    window.controls.seed_spin.setValue(window.controls.seed_spin.value() + 1)  # a refit
    qtbot.waitUntil(lambda: s.decomposition is not old and not s.fit_pending, timeout=30000)
    assert not s.state.merges  # a refit starts the merges afresh: its components are others
    s.set_ticked([0, 1])
    s.merge_ticked()  # the new fit's merge of its components 1 and 2, not held
    key = ViewKey("merge", (0, 1))
    tile = window.grid.tiles[key]
    qtbot.waitUntil(lambda: tile.view._clip is not None, timeout=10000)
    shown = tile.view._clip.copy()
    np.testing.assert_allclose(shown, s.component_points([0, 1]), atol=1e-5)
    held.release()  # the old fit's merge lands now: dropped
    window.wait_for_fit()
    assert all(v[0] is s.decomposition for v in window.presenter._merged.values())
    np.testing.assert_array_equal(tile.view._clip, shown)
    assert not window.errors


def test_opening_clips_refreshes_the_tiles_once(qtbot, tmp_path, monkeypatch):
    """A fresh window opening clips: the grid is built once (not first with the clips alone,
    then again with the fit), and each tile is loaded once and reads its framing once."""
    import stylecomp.app.viewport as viewport

    w = make_window(qtbot, tmp_path)
    built, loads, bounds = [], [], []
    sync = w.grid.sync

    def counted_sync(keys):
        new, removed = sync(keys)
        if new or removed:
            built.append(list(keys))
        return new, removed

    monkeypatch.setattr(w.grid, "sync", counted_sync)
    load = w._load
    monkeypatch.setattr(w, "_load", lambda key, *a, **k: (loads.append(key), load(key, *a, **k))[1])
    real_bounds = viewport.clip_bounds
    monkeypatch.setattr(viewport, "clip_bounds", lambda *a: (bounds.append(1), real_bounds(*a))[1])
    w.open_samples()
    w.wait_for_fit()
    qtbot.wait(100)  # the layout settles, the views paint
    assert built == [list(w.grid.tiles)]  # once, with every tile
    assert sorted(loads, key=str) == sorted(w.grid.tiles, key=str)  # each loaded once
    assert len(bounds) == len(w.grid.tiles)  # each framed from its points once
    # A new shape frames every tile again, from what it read of its points already.
    w.resize(1000, 700)
    qtbot.wait(100)
    assert len(bounds) == len(w.grid.tiles)
    # Other clips into the tiles there (the grid reflows after they are loaded): still once.
    bounds.clear()
    loads.clear()
    w.open_files([samples.sample_path("walk"), samples.sample_path("oldwalk")])
    w.wait_for_fit()
    qtbot.wait(100)
    assert sorted(loads, key=str) == sorted((k for k in w.grid.tiles if k != ViewKey("clip", "a")), key=str)
    assert len(bounds) == len(loads)  # (clip A, the same walk, is not loaded again)
    assert not w.errors
