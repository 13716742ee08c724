"""The layers' import contracts (STYLE.md): core and io never touch Qt or GL, render never
touches Qt, and the headless commands work on a machine with no Qt installed at all.

The static check reads every module's imports with ``ast``; the dynamic check runs the
engine in a subprocess in which importing Qt, pyqtgraph or moderngl fails, as it would on a
render-farm node without them.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "stylecomp"

FORBIDDEN = {
    "core": {"PySide6", "pyqtgraph", "moderngl", "stylecomp.app", "stylecomp.render", "stylecomp.io"},
    "retarget": {"PySide6", "pyqtgraph", "moderngl", "stylecomp.app", "stylecomp.render", "stylecomp.io",
                 "stylecomp.commands"},
    "io": {"PySide6", "pyqtgraph", "moderngl", "stylecomp.app", "stylecomp.render"},
    "render": {"PySide6", "pyqtgraph", "stylecomp.app"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    package_parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # resolve relative imports against the module's package
                base = list(package_parts[: len(package_parts) - node.level])
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names.add(module)
    return names


def _violations(layer: str) -> list[str]:
    bad = []
    for path in sorted((PACKAGE / layer).rglob("*.py")):
        for name in _imports(path):
            for forbidden in FORBIDDEN[layer]:
                if name == forbidden or name.startswith(forbidden + "."):
                    bad.append(f"{path.relative_to(PACKAGE.parent)} imports {name}")
    return bad


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_imports_point_one_way(layer):
    assert _violations(layer) == []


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
        for layer in ("core", "io")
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
