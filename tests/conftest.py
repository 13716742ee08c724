"""Shared fixtures: where the real clips and the bundled samples are.

The real motion-capture clips live outside the project, in ``../shared/mocap`` next to the
project root (their licences keep them out of the repository); the project's own generated
clips are in ``data/samples``. Both are found by :mod:`paths`, never from the working
directory. Tests live in folders that mirror the package (``tests/core``, ``tests/app``...);
the helpers beside this file are importable from every one of them.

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
from paths import MOCAP_DIR, SAMPLE_DIR, TESTS

# Markers given by where a test lives and what it reads (``pytest -m "not slow"`` is the quick
# loop; ``-m "not gl"`` runs where no OpenGL display can be had): the editor's and the
# renderer's folders need OpenGL, and these modules start processes, clusters or long takes.
GL_FOLDERS = {"app", "render"}
SLOW_MODULES = {
    "test_app_recovery",
    "test_batch_cluster",
    "test_data_safety",
    "test_long_clips",
    "test_real_clips",
    "test_hostile_outputs",
    "test_hostile_limits",
    "test_hostile_sessions",
    "test_bvh_fuzz",
    "test_retarget_transfer",
    "test_startup",
    "test_batch_startup",
    "test_degenerate",
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        path = Path(str(item.fspath))
        folder = path.parent.relative_to(TESTS).parts[:1] if path.is_relative_to(TESTS) else ()
        if folder and folder[0] in GL_FOLDERS:
            item.add_marker(pytest.mark.gl)
        if path.stem in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
        module = getattr(item, "module", None)
        reads_mocap = "mocap_dir" in getattr(item, "fixturenames", ()) or any(
            getattr(module, name, None) == MOCAP_DIR for name in ("MOCAP", "MOCAP_DIR")
        )
        if reads_mocap:
            item.add_marker(pytest.mark.mocap)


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


@pytest.fixture(scope="module")
def fit_clips():
    """Fit pairs of clips as the editor's worker does, each pair once per module.

    ``fit_clips(path_a, path_b)`` returns ``(request, decomposition)`` for the session's
    default parameters; a session on the same clips installs it with
    ``apply_decomposition(decomposition, request)``.
    """
    from stylecomp.io import bvh
    from stylecomp.session import EditSession

    cache: dict[tuple[str, str], tuple] = {}

    def fit(path_a, path_b):
        key = (str(path_a), str(path_b))
        if key not in cache:
            session = EditSession(bvh)
            session.open_clips(path_a, path_b)
            request = session.fit_request()
            cache[key] = (request, EditSession.compute_decomposition(request))
        return cache[key]

    return fit


@pytest.fixture(scope="module")
def fitted(fit_clips):
    """The bundled walk and sneak fitted with the default parameters: ``(request, decomposition)``."""
    from stylecomp import samples

    return fit_clips(samples.sample_path("walk"), samples.sample_path("sneak"))
