"""The editor window playing 8 viewports, and the latency from a slider move to the repaint.

Targets under Mesa's software GL (llvmpipe) on Xvfb: the whole 1600x1000 window at 30 fps
or more while playing, and under 33 ms from an amount-slider move to the repainted result.

Run from the project root (no display needed with xvfb-run)::

    xvfb-run -a -s "-screen 0 1920x1200x24" python benchmarks/bench_editor.py
    ... python benchmarks/bench_editor.py --clips A.bvh B.bvh --frames 200 --moves 40

The window holds clip A, clip B, the transfer result, the sum of the components and as
many components as make 8 viewports (the bundled walk and sneak: 285 joined frames).

``playback``: every step moves the session's frame and waits until the window has composed
and swapped (every viewport's ``frameSwapped``). ``slider``: every move sets the amount
slider (held down, as in a drag) and waits until every result viewport has swapped a frame
painted after its new points arrived; the latency runs from the slider's ``setValue`` to
that swap and includes the transfer (``LiveTransfer.points``), the window's update and the
render. ``CPU ms`` is this process's CPU time (all threads) per step: on a shared machine it
says what a step costs when the wall clock only says what it got.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("QT_QPA_PLATFORM", "xcb")

from PySide6.QtCore import QCoreApplication, QElapsedTimer, QEventLoop, QSettings, QTimer  # noqa: E402
from PySide6.QtWidgets import QApplication, QMessageBox  # noqa: E402

from stylecomp import samples  # noqa: E402
from stylecomp.app.main_window import MainWindow  # noqa: E402
from stylecomp.app.theme import apply_theme  # noqa: E402
from stylecomp.app.viewport import configure_gl  # noqa: E402
from stylecomp.io import bvh  # noqa: E402
from stylecomp.session import EditSession  # noqa: E402

VIEWPORTS = 8
SIZE = (1600, 1000)


def pump(until, timeout_ms: int = 10000) -> None:
    """Process events until ``until()``; sleeps while none are due, so CPU time is work."""
    clock = QElapsedTimer()
    clock.start()
    wake = QTimer()  # bounds each wait, so a timeout is noticed with nothing else due
    wake.start(20)
    while not until() and clock.elapsed() < timeout_ms:
        QCoreApplication.processEvents(QEventLoop.ProcessEventsFlag.WaitForMoreEvents)
    wake.stop()


class Watch:
    """Counts swaps of the window's viewports, and which views swapped since they were marked."""

    def __init__(self, window: MainWindow) -> None:
        self.window = window
        self.swapped: set = set()
        self.pending: set = set()
        self.done_at: dict = {}
        self._hooked: set = set()
        self.hook()

    def views(self) -> dict:
        return {key: tile.view for key, tile in self.window.grid.tiles.items()}

    def hook(self) -> None:
        for key, view in self.views().items():
            if id(view) in self._hooked:
                continue
            self._hooked.add(id(view))
            view.frameSwapped.connect(lambda key=key: self._swap(key))
            clip = view.set_clip
            pose = getattr(view, "set_pose", None)  # None: an older viewport (the "before" runs)

            def set_clip(points, colour=None, key=key, original=clip):
                original(points, colour)
                self.pending.add(key)  # new points: the next swap shows them

            def set_pose(points, frame=None, key=key, original=pose):
                original(points, frame)
                self.pending.add(key)  # the new result at the frame on screen

            view.set_clip = set_clip
            if pose is not None:
                view.set_pose = set_pose

    def _swap(self, key) -> None:
        self.swapped.add(key)
        if key in self.pending:
            self.pending.discard(key)
            self.done_at[key] = time.perf_counter()


def build(clips: tuple[Path, Path], settings_dir: str) -> MainWindow:
    session = EditSession(bvh)
    session.open_clips(*clips)
    window = MainWindow(
        session=session, settings=QSettings(str(Path(settings_dir) / "s.ini"), QSettings.Format.IniFormat)
    )
    window.ask_save = lambda: QMessageBox.StandardButton.Discard
    extra = 3 + len(session.result_names())  # A, B, the sum and the results
    session.set_fit_params(n_components=max(VIEWPORTS - extra, 1))
    window.resize(*SIZE)
    window.show()
    window.wait_for_fit()
    if session.num_components:
        session.set_ticked([0])  # a style component, so the result differs from its base
    window.wait_for_fit()
    pump(lambda: False, 300)
    return window


def playback(window: MainWindow, watch: Watch, frames: int) -> tuple[float, float]:
    session = window.session
    n = max(session.num_frames, 1)
    views = len(watch.views())
    t, cpu = time.perf_counter(), time.process_time()
    for _ in range(frames):
        watch.swapped.clear()
        session.set_frame((session.frame + 1) % n)
        pump(lambda: len(watch.swapped) >= views)
    elapsed, cpu = time.perf_counter() - t, time.process_time() - cpu
    return frames / elapsed, 1000 * cpu / frames


def slider(window: MainWindow, watch: Watch, moves: int) -> tuple[list[float], float, float]:
    s = window.controls.amount_slider
    results = [k for k in watch.views() if k.kind == "result"]
    s.setSliderDown(True)
    latencies, cpu = [], time.process_time()
    for m in range(moves):
        watch.pending.clear()
        watch.done_at.clear()
        target = s.minimum() + (m * 37) % (s.maximum() - s.minimum())  # jumps, as a fast drag
        t0 = time.perf_counter()
        s.setValue(target if target != s.value() else target + 1)
        pump(lambda: all(k in watch.done_at for k in results))
        latencies.append(1000 * (max(watch.done_at.values(), default=t0) - t0))
    cpu = 1000 * (time.process_time() - cpu) / moves
    # Released: the editor evaluates the results' whole clips (so playback costs no engine
    # work); how long until they are in the viewports.
    pending = (lambda: bool(window._preview)) if hasattr(window, "_preview") else (lambda: False)
    t0 = time.perf_counter()
    s.setSliderDown(False)
    pump(lambda: not pending())
    return latencies, cpu, 1000 * (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--clips", nargs=2, type=Path, default=(samples.sample_path("walk"), samples.sample_path("sneak"))
    )
    parser.add_argument("--frames", type=int, default=150, help="frames to play")
    parser.add_argument("--moves", type=int, default=30, help="slider moves")
    parser.add_argument(
        "--profile",
        type=int,
        default=0,
        metavar="N",
        help="also profile the playback (Python functions, by own time) and print the top N",
    )
    args = parser.parse_args()
    configure_gl()
    app = QApplication.instance() or QApplication(sys.argv[:1])
    apply_theme(app)
    with tempfile.TemporaryDirectory() as settings_dir:
        window = build(tuple(args.clips), settings_dir)
        watch = Watch(window)
        playback(window, watch, 10)  # warm up
        fps, play_cpu = playback(window, watch, args.frames)
        load_play = os.getloadavg()[0]
        # The same with the curves panel hidden: what the raster widgets around the
        # viewports (the plots' moving cursor) add to a frame.
        window.curves.hide()
        pump(lambda: False, 200)
        fps_bare, bare_cpu = playback(window, watch, args.frames)
        load_bare = os.getloadavg()[0]
        window.curves.show()
        pump(lambda: False, 200)
        slider(window, watch, 5)
        latencies, slide_cpu, release = slider(window, watch, args.moves)
        load_slide = os.getloadavg()[0]
        views = watch.views()
        if args.profile:
            profile_playback(window, watch, args.frames, args.profile)
        # Both directions: two results to evaluate per move (and a ninth viewport).
        window.session.set_direction("both")
        window.wait_for_fit()
        pump(lambda: False, 300)
        watch.hook()
        slider(window, watch, 5)
        both, both_cpu, both_release = slider(window, watch, args.moves)
        load_both = os.getloadavg()[0]
        kinds = ", ".join(sorted({k.kind for k in views}))
        session = window.session
        ctx = next(iter(views.values()))._ctx
        print(
            f"{len(views)} viewports ({kinds}) in a {SIZE[0]}x{SIZE[1]} window; clips "
            f"{args.clips[0].name} + {args.clips[1].name}, {session.num_frames} joined frames"
        )
        print()
        print("| measure | value | target | CPU ms / step | load average |")
        print("| --- | ---: | ---: | ---: | ---: |")
        print(
            f"| playback, whole window | {fps:.1f} fps ({1000 / fps:.1f} ms a frame) | >= 30 fps | {play_cpu:.1f} | {load_play:.1f} |"
        )
        print(
            f"| playback, curves panel hidden | {fps_bare:.1f} fps ({1000 / fps_bare:.1f} ms a frame) | | {bare_cpu:.1f} | {load_bare:.1f} |"
        )
        print(
            f"| slider move to repainted result, median | {statistics.median(latencies):.1f} ms | < 33 ms | {slide_cpu:.1f} | {load_slide:.1f} |"
        )
        print(
            f"| slider move to repainted result, 90th percentile | {statistics.quantiles(latencies, n=10)[-1]:.1f} ms | | | |"
        )
        print(f"| slider released to whole result clip shown | {release:.1f} ms | | | |")
        print(
            f"| both directions (9 viewports): slider move to repainted results, median | {statistics.median(both):.1f} ms | < 33 ms | {both_cpu:.1f} | {load_both:.1f} |"
        )
        print(f"| both directions: 90th percentile | {statistics.quantiles(both, n=10)[-1]:.1f} ms | | | |")
        print(
            f"| both directions: slider released to whole result clips shown | {both_release:.1f} ms | | | |"
        )
        if ctx is not None:
            print()
            print(
                f"GL: {ctx.info['GL_RENDERER']}, {ctx.info['GL_VERSION']}; Qt platform {app.platformName()}; "
                f"{os.cpu_count()} CPUs"
            )
        window.session.set_playing(False)
        window.close()


def profile_playback(window: MainWindow, watch: Watch, frames: int, top: int) -> None:
    """Where a playback frame's Python time goes: the paint pass, pyqtgraph's items, ..."""
    import cProfile
    import pstats

    profiler = cProfile.Profile()
    profiler.enable()
    playback(window, watch, frames)
    profiler.disable()
    print()
    print(f"Profile of {frames} playback frames (ms per frame, own time; C++ work shows in its caller):")
    stats = pstats.Stats(profiler)
    rows = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
    for (path, line, name), (_cc, calls, own, cumulative, _callers) in rows:
        where = f"{Path(path).name}:{line}" if line else path
        print(
            f"  {1000 * own / frames:7.2f} own {1000 * cumulative / frames:7.2f} cum  {calls / frames:6.1f} calls  {name}  {where}"
        )


if __name__ == "__main__":
    main()
