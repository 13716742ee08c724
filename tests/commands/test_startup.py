"""The command line imports only what a command uses.

``stylecomp info`` and ``stylecomp transfer`` run on machines without a display or Qt, and
their start-up time is mostly imports: neither may pull in Qt, pyqtgraph, moderngl, an image
library or the editor and renderer packages; ``info`` not even scipy or scikit-learn, and
``stylecomp --version`` not even numpy.
Each command runs in a fresh interpreter, which then lists what it imported.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from paths import SAMPLE_DIR

SAMPLES = SAMPLE_DIR

# Top-level packages (and stylecomp subpackages) no command-line engine command may import.
HEAVY = ("PySide6", "shiboken6", "pyqtgraph", "moderngl", "glcontext", "PIL", "matplotlib", "imageio")
GUI_PARTS = ("stylecomp.app", "stylecomp.render")

RUNNER = """
import json, sys
from stylecomp import cli
try:
    status = cli.main(sys.argv[1:])
except SystemExit as exc:  # --version and --help exit from argparse
    status = exc.code
print(json.dumps({"status": status, "modules": sorted(sys.modules)}))
"""


def _imported(*args: str) -> tuple[int, list[str]]:
    run = subprocess.run([sys.executable, "-c", RUNNER, *args], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    return report["status"], report["modules"]


def _offending(modules: list[str]) -> list[str]:
    return sorted(
        m
        for m in modules
        if m.split(".")[0] in HEAVY or any(m == p or m.startswith(p + ".") for p in GUI_PARTS)
    )


@pytest.fixture
def walk_sneak() -> tuple[Path, Path]:
    walk, sneak = SAMPLES / "walk.bvh", SAMPLES / "sneak.bvh"
    if not (walk.exists() and sneak.exists()):
        pytest.skip("bundled samples absent")
    return walk, sneak


def test_version_imports_no_numpy():
    status, modules = _imported("--version")
    assert status == 0
    assert "numpy" not in modules and "stylecomp.core" not in modules


def test_info_imports_no_gui_or_learning(walk_sneak):
    status, modules = _imported("info", str(walk_sneak[0]))
    assert status == 0
    assert _offending(modules) == []
    # A summary needs no decomposition, and reading a clip no scipy (a quarter of a second).
    assert "sklearn" not in modules and "scipy" not in modules


def test_transfer_imports_no_gui(walk_sneak, tmp_path):
    walk, sneak = walk_sneak
    status, modules = _imported("transfer", str(walk), str(sneak), "-o", str(tmp_path / "out.bvh"))
    assert status == 0
    assert (tmp_path / "out.bvh").stat().st_size > 0
    assert _offending(modules) == []
