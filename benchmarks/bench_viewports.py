"""Frames per second of 8 skeleton viewports playing a 300-frame clip in a 1600x1000 window.

Target: at least 30 fps for the whole window under Mesa's software GL (llvmpipe) on Xvfb.

Run from the project root (no display needed with xvfb-run)::

    xvfb-run -a -s "-screen 0 1920x1200x24" python benchmarks/bench_viewports.py
    ... python benchmarks/bench_viewports.py --frames 200 --size 1600x1000 --views 8

Each step sets the next frame on every viewport and waits until the window has composed
and swapped (every viewport's ``frameSwapped``), so a row's fps is the whole pipeline:
uploading the poses, drawing, and presenting each view's native GL window (the viewports
are native windows sharing one context, so Qt composes no framebuffers; see
``stylecomp/app/viewport.py``). ``paint ms`` is the mean time spent inside one viewport's
``paintGL`` (GL calls are queued there; llvmpipe rasterises when the frame is flushed).
``CPU ms / frame`` is this process's CPU time (all its threads, llvmpipe's included; not the
X server's) per frame: on a machine shared with other work it says what a frame costs
when fps only says what it got. Rows vary what is drawn, to show what the frame costs.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT))
os.environ.setdefault("QT_QPA_PLATFORM", "xcb")

from PySide6.QtCore import QCoreApplication, QElapsedTimer  # noqa: E402
from PySide6.QtWidgets import QApplication, QGridLayout, QWidget  # noqa: E402

from stylecomp.app.viewport import SkeletonViewport, configure_gl  # noqa: E402
from stylecomp.core.kinematics import point_parents, world_positions  # noqa: E402
from stylecomp.render import PALETTE  # noqa: E402

FRAMES = 300


def clip() -> tuple[np.ndarray, np.ndarray, str]:
    """300 frames of a real walk (looped) if the shared clips are there, else a sample."""
    if MOCAP.is_dir():
        from stylecomp.io.bvh import load_motion

        motion, name = load_motion(MOCAP / "bandai1_walk_normal_001.bvh"), "Bandai walk (27 points)"
    else:
        from stylecomp.samples import generate

        motion, name = generate("walk"), "sample walk"
    pts = world_positions(motion, end_sites=True)
    idx = np.arange(FRAMES) % len(pts)
    return pts[idx], point_parents(motion.skeleton), name


class Bench:
    def __init__(self, views: int, size: tuple[int, int]) -> None:
        self.window = QWidget()
        self.window.setWindowTitle("bench_viewports")
        grid = QGridLayout(self.window)
        grid.setContentsMargins(2, 2, 2, 2)
        grid.setSpacing(2)
        cols = int(np.ceil(np.sqrt(views * size[0] / size[1] * 0.8)))
        self.views = [SkeletonViewport(self.window, title=f"view {i + 1}") for i in range(views)]
        for i, view in enumerate(self.views):
            grid.addWidget(view, i // cols, i % cols)
            view.frameSwapped.connect(self._swapped)
        self.window.resize(*size)
        self.window.show()
        self._pending = 0
        self.paint_ns = 0
        self.paints = 0
        for view in self.views:
            self._time_paint(view)

    def _time_paint(self, view: SkeletonViewport) -> None:
        original = view.paintGL

        def timed() -> None:
            t = time.perf_counter_ns()
            original()
            self.paint_ns += time.perf_counter_ns() - t
            self.paints += 1

        view.paintGL = timed

    def _swapped(self) -> None:
        self._pending -= 1

    def load(self, points, parents, ghost: bool) -> None:
        for i, view in enumerate(self.views):
            view.set_skeleton(parents)
            view.set_clip(points, PALETTE.cycle(i))
            view.set_ghost(points[::-1] if ghost else None)
            view.set_follow(True)
            view.fit()
        self.step(0)

    def configure(self, floor: bool, shadows: bool, skeletons: bool = True) -> None:
        for view in self.views:
            if view.renderer is not None:
                view.renderer.floor = floor
                view.renderer.shadows = shadows
                if not skeletons:
                    view.renderer.clear()  # an empty scene: the views are only cleared

    def step(self, frame: int) -> None:
        self._pending = len(self.views)
        for view in self.views:
            view.set_frame(frame)
        clock = QElapsedTimer()
        clock.start()
        while self._pending > 0 and clock.elapsed() < 5000:
            QCoreApplication.processEvents()

    def run(self, frames: int) -> tuple[float, float, float]:
        """(fps, CPU ms a frame of this process, mean paintGL ms of one view)."""
        self.paint_ns = self.paints = 0
        t, cpu = time.perf_counter(), time.process_time()
        for f in range(frames):
            self.step(f % FRAMES)
        elapsed, cpu = time.perf_counter() - t, time.process_time() - cpu
        return frames / elapsed, 1000 * cpu / frames, self.paint_ns / max(self.paints, 1) / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=150, help="frames to play per row")
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--size", default="1600x1000", help="window size WIDTHxHEIGHT")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.lower().split("x"))
    configure_gl()
    app = QApplication.instance() or QApplication(sys.argv[:1])
    bench = Bench(args.views, size)
    points, parents, name = clip()
    rows = [
        ("clip, floor, shadows (the editor's default)", False, True, True),
        ("clip + ghost, floor, shadows", True, True, True),
        ("clip, floor, no shadows", False, True, False),
        ("clip only, no floor", False, False, False),
        ("nothing: cleared views (Qt's composition and swap)", False, False, False),
        ("clip, floor, shadows (again: how noisy is this machine?)", False, True, True),
    ]
    renderer = None
    print(
        f"{args.views} viewports in a {size[0]}x{size[1]} window, {name}, {FRAMES}-frame clip, {args.frames} frames a row"
    )
    print()
    print("| scene | fps | ms / frame | CPU ms / frame | paint ms (one view) | load average |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for label, ghost, floor, shadows in rows:
        bench.load(points, parents, ghost)
        bench.configure(floor, shadows, skeletons=not label.startswith("nothing"))
        bench.run(10)  # warm up: programs compiled, buffers made
        fps, cpu, paint = bench.run(args.frames)
        load = os.getloadavg()[0]
        print(
            f"| {label} | {fps:.1f} | {1000 / fps:.1f} | {cpu:.1f} | {paint:.2f} | {load:.1f} |", flush=True
        )
        renderer = renderer or bench.views[0].renderer
    ctx = bench.views[0]._ctx
    if ctx is not None:
        print()
        print(f"GL: {ctx.info['GL_RENDERER']}, {ctx.info['GL_VERSION']}; Qt platform {app.platformName()}")
    bench.window.close()


if __name__ == "__main__":
    main()
