"""``distributed`` is imported by ``stylecomp batch`` on a cluster only: not by the command
line itself, ``info``, ``transfer`` or a batch run in-process (``--workers 0``), whose start-up
time it would add to (about half a second).
"""

from __future__ import annotations

import json
import subprocess
import sys

from paths import SAMPLE_DIR

SAMPLES = SAMPLE_DIR

RUNNER = """
import json, sys
from stylecomp import cli
status = cli.main(sys.argv[1:]) if len(sys.argv) > 1 else 0
print(json.dumps({"status": status, "modules": sorted(sys.modules)}))
"""


def _modules(*args: str) -> list[str]:
    run = subprocess.run([sys.executable, "-c", RUNNER, *args], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    assert report["status"] == 0
    return report["modules"]


def _dask(modules: list[str]) -> list[str]:
    return [m for m in modules if m.split(".")[0] in ("distributed", "dask", "tornado")]


def test_importing_the_command_line_imports_no_dask():
    assert _dask(_modules()) == []


def test_info_and_transfer_import_no_dask(tmp_path):
    walk, sneak = SAMPLES / "walk.bvh", SAMPLES / "sneak.bvh"
    assert _dask(_modules("info", str(walk))) == []
    assert _dask(_modules("transfer", str(walk), str(sneak), "-o", str(tmp_path / "o.bvh"))) == []


def test_a_batch_in_process_imports_no_dask(tmp_path):
    modules = _modules(
        "batch",
        "--workers",
        "0",
        "-q",
        "--style",
        str(SAMPLES / "sneak.bvh"),
        str(SAMPLES / "walk.bvh"),
        "-o",
        str(tmp_path / "out"),
    )
    assert _dask(modules) == []
    # The engine side of batch is headless too: no Qt, no GL, no editor or renderer.
    assert not [
        m
        for m in modules
        if m.split(".")[0] in ("PySide6", "shiboken6", "pyqtgraph", "moderngl")
        or m.startswith(("stylecomp.app", "stylecomp.render"))
    ]
    assert (tmp_path / "out" / "walk__sneak.bvh").exists()
