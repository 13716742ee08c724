"""The layers' import contracts: core and io never touch Qt or GL, render never touches Qt,
imports point one way (app, commands > session > engine and io > the motion model), and the
headless commands work on a machine with no Qt installed at all.

The static contracts are import-linter's, declared in pyproject.toml (``[tool.importlinter]``);
the test runs ``lint-imports`` on them. The dynamic check runs the engine in a subprocess in
which importing Qt, pyqtgraph or moderngl fails, as it would on a render-farm node without them.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from paths import PROJECT

PACKAGE = PROJECT / "stylecomp"


def test_the_import_contracts_in_pyproject_hold():
    lint_imports = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint_imports is None:
        pytest.skip("import-linter is not installed (pip install import-linter)")
    proc = subprocess.run(
        [lint_imports, "--no-cache"], cwd=PROJECT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "broken" in proc.stdout and " 0 broken" in proc.stdout


BLOCK_GUI = textwrap.dedent(
    """
    import importlib.abc, sys

    class _NoGui(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in {"PySide6", "pyqtgraph", "moderngl", "shiboken6"}:
                raise ImportError(f"{name} is not installed on this machine (blocked by the test)")
            return None

    sys.meta_path.insert(0, _NoGui())
    """
)


def _run_without_gui(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", BLOCK_GUI + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_every_core_and_io_module_imports_without_qt_or_gl():
    modules = sorted(
        ".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts)
        for layer in ("core", "io", "session", "samples", "retarget", "batch")
        for p in (PACKAGE / layer).rglob("*.py")
        if p.name != "__init__.py"
    )
    proc = _run_without_gui(
        f"""
        import importlib
        for name in {modules!r}:
            importlib.import_module(name)
        print("imported", len({modules!r}))
        """
    )
    assert proc.returncode == 0, proc.stderr
