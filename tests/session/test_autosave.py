"""Autosave and crash recovery without Qt: where, how atomically, who is alive, what comes back.

The session is the bundled walk and sneak (fitted in well under a second). A dead editor is
either a real process killed with SIGKILL or, where the test is about the files, a store
whose lock was let go without the clean quit's clean-up (what the kernel does at a kill).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stylecomp import samples
from stylecomp.core.errors import StylecompError
from stylecomp.io import bvh
from stylecomp.session import EditSession, autosave
from stylecomp.session.autosave import AutosaveStore, state_dir

WALK, SNEAK = samples.sample_path("walk"), samples.sample_path("sneak")


@pytest.fixture
def session(fitted) -> EditSession:
    s = EditSession(bvh)
    s.open_clips(WALK, SNEAK)
    s.apply_decomposition(fitted[1], fitted[0])
    return s


def edit(session: EditSession) -> None:
    """Work worth keeping: k, ticks, a merge, a direction, the amount, a scale, the frame."""
    session.set_fit_params(n_components=4, seed=2)
    session.refit()
    session.set_ticked([0, 2])
    session.merge_ticked()
    session.set_ticked([1, 2])
    session.set_direction("both")
    session.set_amount(0.6)
    session.set_scale("b", 3, 1.5)
    session.set_frame(77)


def die(store: AutosaveStore) -> None:
    """What a kill leaves: the files stay, the kernel drops the lock."""
    os.close(store._lock_fd)
    store._lock_fd = None


# ---------------------------------------------------------------------------- where
def test_the_state_folder_follows_the_override_then_xdg_then_home(tmp_path, monkeypatch):
    assert state_dir({"STYLECOMP_STATE_DIR": str(tmp_path / "s")}) == tmp_path / "s"
    assert state_dir({"XDG_STATE_HOME": str(tmp_path)}) == tmp_path / "stylecomp"
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    home = tmp_path / "home" / ".local" / "state" / "stylecomp"
    assert state_dir({}) == home
    assert state_dir({"XDG_STATE_HOME": "relative/dir"}) == home  # invalid per XDG: ignored
    monkeypatch.setenv("STYLECOMP_STATE_DIR", str(tmp_path / "env"))
    assert AutosaveStore().folder == tmp_path / "env"


# ---------------------------------------------------------------------------- writing
def test_an_autosave_is_a_project_file_with_where_it_came_from(session, tmp_path):
    project = session.save_project(tmp_path / "mine.stylecomp")
    edit(session)
    store = AutosaveStore(tmp_path / "state")
    path = store.write(session)
    assert path.parent == tmp_path / "state" and path.name.startswith(f"session-{os.getpid()}-")
    data = json.loads(path.read_text())
    assert data["format"] == "stylecomp-session" and data["transfer"]["amount"] == 0.6
    assert data["autosave"]["project"] == str(project.resolve()) and data["autosave"]["pid"] == os.getpid()
    assert abs(data["autosave"]["saved_at"] - time.time()) < 60
    assert [p.name for p in path.parent.iterdir() if p.name.startswith(".")] == []  # no temporary left
    store.close()


def test_a_failed_autosave_keeps_the_previous_one_whole(session, tmp_path, monkeypatch):
    store = AutosaveStore(tmp_path)
    session.set_amount(0.25)
    store.write(session)
    before = store.path.read_text()
    session.set_amount(0.9)

    def full(_fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(autosave.os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        store.write(session)
    assert store.path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([store.path.name, store.lock_path.name])
    store.close()


def test_a_clean_quit_leaves_nothing_to_recover(session, tmp_path):
    store = AutosaveStore(tmp_path)
    session.set_amount(0.4)
    store.write(session)
    store.close()
    assert list(tmp_path.iterdir()) == []
    assert AutosaveStore(tmp_path).orphans() == []


# ---------------------------------------------------------------------------- who is alive
def test_two_editors_keep_separate_autosaves_and_never_recover_each_other(session, tmp_path):
    one, two = AutosaveStore(tmp_path), AutosaveStore(tmp_path)
    assert one.path != two.path  # the same process, or a pid come round again: new names
    session.set_amount(0.3)
    one.write(session)
    session.set_amount(0.7)
    two.write(session)
    assert json.loads(one.path.read_text())["transfer"]["amount"] == 0.3
    assert one.orphans() == [] and two.orphans() == []  # both alive: their locks are held
    die(one)
    (found,) = two.orphans()
    assert found.path == one.path
    assert AutosaveStore(tmp_path).orphans() == []  # claimed by two: not offered twice
    found.release()
    (again,) = AutosaveStore(tmp_path).orphans()  # "not now": offered at the next start
    again.discard()
    assert not one.path.exists() and not one.lock_path.exists()
    two.close()


def test_an_editor_killed_with_sigkill_leaves_its_work_to_the_next(tmp_path):
    script = (
        "import sys\n"
        "from stylecomp import samples\n"
        "from stylecomp.session.autosave import AutosaveStore\n"
        "from stylecomp.session import EditSession\n"
        "from stylecomp.io import bvh\n"
        "s = EditSession(bvh)\n"
        "s.open_clips(samples.sample_path('walk'), samples.sample_path('sneak'))\n"
        "s.set_amount(0.35)\n"
        "print(AutosaveStore(sys.argv[1]).write(s), flush=True)\n"
        "sys.stdin.read()\n"  # alive until killed
    )
    child = subprocess.Popen(
        [sys.executable, "-c", script, str(tmp_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        path = Path(child.stdout.readline().strip())
        assert path.is_file()
        assert AutosaveStore(tmp_path).orphans() == []  # alive: not offered
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(10)
        child.stdin.close()
        child.stdout.close()
    (found,) = AutosaveStore(tmp_path).orphans()
    assert found.path == path and found.pid == child.pid and found.restorable
    assert found.clips == ("walk.bvh", "sneak.bvh")
    restored = EditSession(bvh)
    found.restore(restored)
    assert restored.state.amount == 0.35 and restored.modified and restored.project_path is None
    found.discard()
    assert list(tmp_path.iterdir()) == []


def test_the_newest_orphan_comes_first_and_stale_lock_files_go(session, tmp_path):
    stores = [AutosaveStore(tmp_path) for _ in range(3)]
    for i, store in enumerate(stores[:2]):
        session.set_amount(0.1 * (i + 1))
        store.write(session)
        die(store)
        data = json.loads(store.path.read_text())
        data["autosave"]["saved_at"] = 1000.0 + i
        store.path.write_text(json.dumps(data))
    stores[2].claim()
    die(stores[2])  # an editor that died before its first autosave: only a lock file
    os.utime(stores[2].lock_path, (1.0, 1.0))
    fresh = tmp_path / "session-1-abc.lock"  # an editor starting now: not yet locked
    fresh.touch()
    found = AutosaveStore(tmp_path).orphans()
    assert [r.path for r in found] == [stores[1].path, stores[0].path]
    assert not stores[2].lock_path.exists() and fresh.exists()
    for r in found:
        r.release()


# ---------------------------------------------------------------------------- recovery
def test_a_restored_autosave_gives_the_same_session_and_result(session, tmp_path):
    project = session.save_project(tmp_path / "mine.stylecomp")
    edit(session)
    store = AutosaveStore(tmp_path / "state")
    store.write(session)
    die(store)

    (found,) = AutosaveStore(tmp_path / "state").orphans()
    assert found.project == str(project.resolve())
    assert "mine.stylecomp" in found.describe() and "walk.bvh + sneak.bvh" in found.describe()
    other = EditSession(bvh)
    found.restore(other)
    assert other.state == session.state and other.frame == 77
    assert other.modified and other.project_path == project.resolve()  # Save writes the project
    other.refit()  # the same parameters and seed give the same components
    assert other.result_names() == ["a_gets_b", "b_gets_a", "scaled_b_3"]
    for name in other.result_names():
        np.testing.assert_allclose(other.result_points(name), session.result_points(name), atol=1e-6)
    assert other.modified
    other.save_project(other.project_path)
    assert not other.modified and json.loads(project.read_text())["transfer"]["amount"] == 0.6
    found.discard()


def test_a_vanished_clip_is_named_and_nothing_changes(session, tmp_path):
    clip = tmp_path / "clips" / "my_walk.bvh"
    clip.parent.mkdir()
    shutil.copy(WALK, clip)
    session.open_clips(clip, SNEAK)
    session.set_amount(0.5)
    store = AutosaveStore(tmp_path / "state")
    store.write(session)
    die(store)
    clip.unlink()

    (found,) = AutosaveStore(tmp_path / "state").orphans()
    assert not found.restorable
    assert found.problem == f"clip A, {clip.resolve()}, is missing"
    other = EditSession(bvh)
    other.open_clips(WALK, SNEAK)
    before = other.state
    with pytest.raises(StylecompError, match="my_walk.bvh, is missing"):
        found.restore(other)
    assert other.state == before
    found.release()
    assert store.path.exists()  # kept: the clip may come back (a drive plugged in again)


def test_an_unreadable_autosave_is_moved_aside_naming_why(tmp_path):
    """Issue 14: a damaged autosave is not offered at every start; it goes to ``damaged/``,
    and the message names it there and says what is wrong."""
    junk = tmp_path / "session-4242-ff.stylecomp"
    junk.write_bytes(b"\xff\xfe not json")
    (tmp_path / "session-4242-ff.lock").write_text("")
    store = AutosaveStore(tmp_path)
    assert store.orphans() == []
    (message,) = store.damaged
    moved = tmp_path / "damaged" / junk.name
    assert (
        message
        == f"A damaged autosave was moved to {moved}: {junk}: not a stylecomp session (not UTF-8 text)"
    )
    assert moved.read_bytes() == b"\xff\xfe not json"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["damaged"]
    assert AutosaveStore(tmp_path).orphans() == [] and AutosaveStore(tmp_path).damaged == []
