"""An X display for the Qt tests: the one we have, or a private Xvfb started here.

The viewports are native GL windows, which ``QT_QPA_PLATFORM=offscreen`` cannot give a
context, so Qt tests run on the ``xcb`` platform. ``scripts/test`` wraps pytest in
``xvfb-run`` when there is no display; this covers running pytest directly.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess

import pytest


def _start_xvfb(screen: str) -> str | None:
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        return None
    read, write = os.pipe()
    proc = subprocess.Popen(
        [xvfb, "-displayfd", str(write), "-screen", "0", screen, "-nolisten", "tcp"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    atexit.register(lambda: (proc.terminate(), proc.wait(5)))
    return f":{number}" if number else None


def require_display(screen: str = "1600x1000x24") -> None:
    """Point Qt at an X display (starting Xvfb if none), or skip the calling test module."""
    if not os.environ.get("DISPLAY"):
        display = _start_xvfb(screen)
        if display is None:
            pytest.skip("no X display and no Xvfb to start one", allow_module_level=True)
        os.environ["DISPLAY"] = display
    os.environ["QT_QPA_PLATFORM"] = "xcb"
