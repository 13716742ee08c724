"""Does the editor stay responsive while it refits? The GUI thread's longest stall, measured.

Target: no stall over 100 ms while the worker fits (the window keeps playing and taking
input), and the new components on screen within a few seconds of the request.

Run from the project root (no display needed with xvfb-run)::

    xvfb-run -a -s "-screen 0 1600x1000x24" python benchmarks/bench_refit.py
    ... python benchmarks/bench_refit.py --k 3 5 10

For each k the control panel asks for a refit (k changed, or "try another guess" for the k
already shown) on the 1600x1000 window with the bundled walk and sneak. A 5 ms timer on the GUI thread records the gaps between its ticks (what a user feels
as a freeze; with ``--play`` they include drawing every viewport each frame) in two phases: while the worker fits, and while the new fit is installed (new
viewports, components, results) and drawn. Playback (``benchmarks/bench_editor.py``)
and the slider path are measured elsewhere.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("QT_QPA_PLATFORM", "xcb")

from PySide6.QtCore import QElapsedTimer, QSettings, QTimer  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402

from stylecomp.app.viewport import configure_gl  # noqa: E402


def draw(app, tiles) -> None:
    """Repaint ``tiles`` and wait until each has swapped its new frame onto the window."""
    pending = set(range(len(tiles)))
    hooks = []
    for i, tile in enumerate(tiles):

        def hook(i=i):
            pending.discard(i)

        tile.view.frameSwapped.connect(hook)
        hooks.append((tile.view, hook))
        tile.view.update()
    deadline = time.perf_counter() + 10.0
    while pending and time.perf_counter() < deadline:
        app.processEvents()
    for view, hook in hooks:
        view.frameSwapped.disconnect(hook)


def refit(app, window, k: int) -> tuple[float, float, float, float]:
    """(seconds to fit, seconds to the new components drawn, longest stall fitting, installing) in ms."""
    clock, last = QElapsedTimer(), [0]
    stalls: dict[str, list[float]] = {"fit": [], "install": []}
    phase = ["fit"]

    def tick() -> None:
        now = clock.elapsed()
        stalls[phase[0]].append(now - last[0])
        last[0] = now

    timer = QTimer()
    timer.setInterval(5)
    timer.timeout.connect(tick)
    # The worker's result is installed inside the event loop below: from then on a stall
    # belongs to installing, not to fitting.
    installing = window.session.events.connect("decomposition", lambda _d: phase.__setitem__(0, "install"))
    clock.start()
    timer.start()
    start = time.perf_counter()
    if window.session.num_components == k:
        window.controls.seed_button.click()  # same k: "try another guess" refits all the same
    else:
        window.controls.k_spin.setValue(k)
    while window.session.fit_pending or window.runner.busy:
        app.processEvents()
        time.sleep(0.002)
    fitted = time.perf_counter() - start
    for _ in range(3):
        app.processEvents()
    draw(app, list(window.grid.tiles.values()))
    timer.stop()
    window.session.events.disconnect("decomposition", installing)
    return (
        fitted,
        time.perf_counter() - start,
        max(stalls["fit"], default=0.0),
        max(stalls["install"], default=0.0),
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--k", type=int, nargs="+", default=[5, 10, 3], help="component counts to refit to")
    parser.add_argument(
        "--play",
        action="store_true",
        help="play meanwhile (the stalls then include drawing every viewport each frame)",
    )
    args = parser.parse_args()
    configure_gl()
    app = QApplication(["bench"])
    from stylecomp.app.main_window import MainWindow
    from stylecomp.app.theme import apply_theme

    apply_theme(app)
    scratch = tempfile.TemporaryDirectory()
    window = MainWindow(settings=QSettings(str(Path(scratch.name) / "s.ini"), QSettings.Format.IniFormat))
    window.ask_save = lambda: None
    window.resize(1600, 1000)
    window.show()
    window.open_samples()
    window.wait_for_fit()
    window.session.set_playing(args.play)
    fa, fb = window.session.clip_frames
    print(
        f"platform {app.platformName()}, window 1600x1000, walk + sneak ({fa} + {fb} frames)"
        + (", playing" if args.play else ", paused")
    )
    print(f"{'refit':<10} {'fit s':>7} {'drawn s':>8} {'stall fitting ms':>17} {'stall installing ms':>20}")
    for k in args.k:
        fit_s, drawn_s, fit_stall, install_stall = refit(app, window, k)
        print(f"{f'k={k}':<10} {fit_s:7.2f} {drawn_s:8.2f} {fit_stall:17.0f} {install_stall:20.0f}")
    window.session.set_playing(False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
