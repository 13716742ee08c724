#!/usr/bin/env python
"""Screenshots of the editor for the docs, taken from the real window.

Opens the editor on the bundled walk and sneak, decomposes them (in the editor's worker),
ticks the suggested style component, transfers it both ways, and saves

- ``docs/screenshot-main.png``: the whole window (1600x1000);
- ``docs/screenshot-curves.png``: the curve panel (sources and time warp);
- ``docs/screenshot-components.png``: the component tiles in the sneak's half, each over the
  mean pose (its ghost), the style component (the sneak's hunch and bent arms) marked;
- ``docs/screenshot-small.png``: the whole window at 1024x700;
- ``docs/screenshot-apply.png``: the whole window on the bundled walk (A), old man's walk (B)
  and run (C, "apply to"): the run given the change from the walk to the old walk.

Run it from anywhere: ``python scripts/screenshots.py [--out DIR]``. With no display it
starts a private Xvfb (Debian package ``xvfb``); Mesa's software GL draws the viewports.
"""

from __future__ import annotations

import argparse
import atexit
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's stylecomp, not an installed one
SIZE = (1600, 1000)


def ensure_display() -> None:
    """Use the display we have, or start an Xvfb; the xcb platform either way (GL needs it)."""
    if not os.environ.get("DISPLAY"):
        xvfb = shutil.which("Xvfb")
        if xvfb is None:
            sys.exit("screenshots: no display and no Xvfb (install the xvfb package)")
        read, write = os.pipe()
        proc = subprocess.Popen(
            [xvfb, "-displayfd", str(write), "-screen", "0", f"{SIZE[0]}x{SIZE[1]}x24", "-nolisten", "tcp"],
            pass_fds=(write,),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(write)
        with os.fdopen(read) as pipe:
            os.environ["DISPLAY"] = ":" + pipe.readline().strip()
        atexit.register(proc.terminate)
    os.environ["QT_QPA_PLATFORM"] = "xcb"


def settle(app, rounds: int = 10) -> None:
    for _ in range(rounds):
        app.processEvents()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs", help="folder for the PNG files")
    parser.add_argument("--only", choices=("apply",), help="take only this shot")
    args = parser.parse_args()
    ensure_display()

    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    from stylecomp.app.viewport import configure_gl

    configure_gl()
    app = QApplication(["stylecomp"])
    from stylecomp.app.main_window import MainWindow
    from stylecomp.app.theme import apply_theme

    apply_theme(app)
    # A throw-away settings file: the screenshots must not touch the user's recent files.
    scratch = tempfile.TemporaryDirectory()
    settings = QSettings(str(Path(scratch.name) / "settings.ini"), QSettings.Format.IniFormat)
    window = MainWindow(settings=settings)
    window.resize(*SIZE)
    window.show()
    args.out.mkdir(parents=True, exist_ok=True)
    shots = {} if args.only else walk_and_sneak(app, window)
    shots["screenshot-apply.png"] = apply_to_run(app, window)
    for name, pixmap in shots.items():
        path = args.out / name
        if not pixmap.save(str(path)):
            sys.exit(f"screenshots: could not write {path}")
        print(f"wrote {path} ({pixmap.width()}x{pixmap.height()})")
    if window.errors:
        print("errors shown in the window:", *window.errors, sep="\n  ")
        return 1
    return 0


def walk_and_sneak(app, window) -> dict:
    """The walk and sneak, both directions: the main window, the curves, the components, 1024x700."""
    from stylecomp.app.viewport import grab_with_views

    window.open_samples()
    window.wait_for_fit()
    s = window.session
    s.set_ticked(s.decomposition.suggested_)
    s.set_direction("both")
    s.set_amount(1.0)
    window.wait_for_fit()
    s.set_frame(s.clip_frames[0] + 40)  # in clip B's half: the sneak and the walk-like sneak
    settle(app)
    shots = {
        # The viewports are native GL windows, which QWidget.grab leaves empty.
        "screenshot-main.png": grab_with_views(window),
        "screenshot-curves.png": window.curves.grab(),
    }
    from PySide6.QtCore import QRect

    grid = grab_with_views(window.grid)
    comps = [t.geometry() for k, t in window.grid.tiles.items() if k.kind in ("sum", "component")]
    box = comps[0]
    for rect in comps[1:]:
        box = box.united(rect)
    shots["screenshot-components.png"] = grid.copy(QRect(box))
    window.resize(1024, 700)
    settle(app, 30)
    shots["screenshot-small.png"] = grab_with_views(window)
    window.resize(*SIZE)
    settle(app, 30)
    return shots


def apply_to_run(app, window):
    """The paper's clumsy run: the walk (A) and old man's walk (B) decomposed, their style
    components' change applied to the run (C)."""
    from PySide6.QtWidgets import QMessageBox

    from stylecomp import samples
    from stylecomp.app.viewport import grab_with_views

    window.ask_save = lambda: QMessageBox.StandardButton.Discard  # the walk and sneak need no saving
    window.open_files([samples.sample_path("walk"), samples.sample_path("oldwalk")])
    window.wait_for_fit()
    s = window.session
    s.set_direction("a_gets_b")
    s.set_amount(1.0)
    window.open_files([samples.sample_path("run")], "c")
    window.wait_for_fit()
    s.set_frame(40)
    settle(app, 30)
    return grab_with_views(window)


if __name__ == "__main__":
    sys.exit(main())
