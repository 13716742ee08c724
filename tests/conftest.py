"""Shared fixtures: where the real clips and the bundled samples are.

The real motion-capture clips live outside the project, in ``../shared/mocap`` next to the
project root (their licences keep them out of the repository); the project's own generated
clips are in ``data/samples``. Both are found from this file, never from the working
directory.

Fixtures
--------
mocap_dir
    The folder of real clips; the test is skipped where it is absent.
sample_dir
    ``data/samples``; the test is skipped where it is absent.
private_state_dir
    Every test gets its own ``STYLECOMP_STATE_DIR`` (where the editor autosaves).
bvh_path
    A test that takes ``bvh_path`` runs once per ``*.bvh`` in both folders (whatever is
    there when the tests are collected), or is skipped when there are none.
"""

from __future__ import annotations

from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parents[1]
MOCAP_DIR = PROJECT.parent / "shared" / "mocap"
SAMPLE_DIR = PROJECT / "data" / "samples"


def all_bvh_paths() -> list[Path]:
    """Every real clip and every bundled sample, sorted by folder then name."""
    return sorted(MOCAP_DIR.glob("*.bvh")) + sorted(SAMPLE_DIR.glob("*.bvh"))


@pytest.fixture
def mocap_dir() -> Path:
    if not MOCAP_DIR.is_dir():
        pytest.skip(f"no real clips: {MOCAP_DIR.name} folder absent")
    return MOCAP_DIR


@pytest.fixture
def sample_dir() -> Path:
    if not SAMPLE_DIR.is_dir():
        pytest.skip("no data/samples folder")
    return SAMPLE_DIR


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "bvh_path" not in metafunc.fixturenames:
        return
    paths = all_bvh_paths()
    if paths:
        metafunc.parametrize("bvh_path", paths, ids=[p.name for p in paths])
    else:
        metafunc.parametrize(
            "bvh_path", [pytest.param(None, marks=pytest.mark.skip(reason="no BVH clips found"))]
        )


@pytest.fixture(autouse=True)
def private_state_dir(tmp_path_factory, monkeypatch) -> Path:
    """A state folder of the test's own: no test autosaves into the user's real one."""
    folder = tmp_path_factory.mktemp("state")
    monkeypatch.setenv("STYLECOMP_STATE_DIR", str(folder))
    return folder
