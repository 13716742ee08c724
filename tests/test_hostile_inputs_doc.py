"""docs/hostile-inputs.md points only to tests that exist, and every row
names at least one."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from paths import PROJECT

DOC = PROJECT / "docs" / "hostile-inputs.md"
REFERENCE = re.compile(r"`(tests/[\w/]+\.py)::(test_\w+)`")


def _rows() -> list[str]:
    rows = [line for line in DOC.read_text(encoding="utf-8").splitlines() if line.startswith("| ")]
    return [r for r in rows if not r.startswith(("| input |", "| --- |"))]


def _tests_in(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}


def test_every_row_names_a_test():
    rows = _rows()
    assert len(rows) > 40
    for row in rows:
        assert REFERENCE.search(row), row


@pytest.mark.parametrize("path, name", sorted(set(REFERENCE.findall(DOC.read_text(encoding="utf-8")))))
def test_every_named_test_exists(path, name):
    assert name in _tests_in(PROJECT / path), f"{path}::{name} is not a test"
