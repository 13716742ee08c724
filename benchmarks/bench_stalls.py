"""Does the editor keep up on long takes? The GUI thread's longest stall per user action.

Run from the project root (no display needed with xvfb-run)::

    xvfb-run -a -s "-screen 0 1600x1000x24" python benchmarks/bench_stalls.py
    ... python benchmarks/bench_stalls.py --frames 24000

Two long takes of CMU 131 (``tests/long_takes.py``, seeds 1 and 2, ``--frames`` each) open
in a 1280x800 window and are decomposed; then, one at a time and each until the window has
nothing left to do (no worker busy): the amount typed (0.5: the quality report and the
result's whole clip at the new amount), components 1 and 2 ticked and merged (the transfer
rebuilt and the merge tile made), the result exported, and another guess asked for (a
refit: new component tiles). A 10 ms timer on the GUI thread records the gaps between its
ticks: what a user feels as a freeze (the slider and the viewports do not move). The
numbers are the longest gap of each action and the seconds until it was done.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from _harness import MOCAP, ROOT

sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
os.environ.setdefault("QT_QPA_PLATFORM", "xcb")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=12_000, help="frames of each take")
    parser.add_argument("--mocap", type=Path, default=MOCAP, help="the folder of the CMU 131 clips")
    args = parser.parse_args(argv)

    from long_takes import long_take
    from PySide6.QtCore import QElapsedTimer, QSettings, QTimer
    from PySide6.QtWidgets import QApplication, QMessageBox

    from stylecomp.app.viewport import configure_gl

    configure_gl()
    app = QApplication(["stylecomp"])
    from stylecomp.app.main_window import MainWindow
    from stylecomp.io.bvh import load_motion, save_motion

    scratch = tempfile.TemporaryDirectory()
    folder = Path(scratch.name)
    for seed, name in ((1, "a"), (2, "b")):
        take = long_take(load_motion(args.mocap / f"cmu_131_0{seed}.bvh"), args.frames, seed=seed)
        save_motion(folder / f"{name}.bvh", take)
    window = MainWindow(settings=QSettings(str(folder / "settings.ini"), QSettings.Format.IniFormat))
    window.ask_save = lambda: QMessageBox.StandardButton.Discard
    window.resize(1280, 800)
    window.show()
    start = time.perf_counter()
    window.open_files([folder / "a.bvh", folder / "b.bvh"])
    window.wait_for_fit(600_000)
    print(f"{args.frames} frames a take: opened and decomposed in {time.perf_counter() - start:.1f} s")

    clock = QElapsedTimer()
    clock.start()
    gaps: list[int] = []
    last = [clock.elapsed()]

    def tick() -> None:
        now = clock.elapsed()
        gaps.append(now - last[0])
        last[0] = now

    timer = QTimer()
    timer.timeout.connect(tick)
    timer.start(10)
    runners = [window.runner] + [getattr(window, "background", window.runner)]

    def busy() -> bool:
        pending = window.session.fit_pending or window._fit_timer.isActive()
        return (
            pending
            or any(r.busy for r in runners)
            or window._report_timer.isActive()
            or bool(window._preview)
        )

    def action(what: str, fn) -> None:
        gaps.clear()
        last[0] = clock.elapsed()
        begun = time.perf_counter()
        fn()
        settle = time.perf_counter() + 0.5  # the report waits for the slider to settle
        while busy() or time.perf_counter() < settle:
            app.processEvents()
            time.sleep(0.002)
        print(f"{what:<34} longest stall {max(gaps):>5} ms, done in {time.perf_counter() - begun:5.1f} s")

    def merge() -> None:
        window.session.set_ticked([0, 1])
        window.session.merge_ticked()

    action("amount typed (0.5)", lambda: window.controls.amount_spin.setValue(0.5))
    action("components 1 and 2 ticked, merged", merge)
    action("result exported", lambda: window.export("a_gets_b", folder / "out.bvh"))
    action("another guess (a refit)", window.controls.seed_button.click)
    if not (folder / "out.bvh").exists() or window.errors:
        print("not done:", window.errors or "no file written")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
