"""Clip C, "apply to", in the session model without Qt: the paper's clumsy run.

Clip A is the bundled walk (the neutral), clip B the old man's walk (the style), clip C the
run: C gets the style components' change from A to B (the engine's LiveApply). The clips are
copied into a folder of the module's own, as a user's clips would be; the decomposition is
fitted once per module and installed as the editor's worker installs it.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from stylecomp import samples
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.pipeline import LiveApply, TransferSettings
from stylecomp.io import bvh
from stylecomp.session import APPLY, EditSession
from stylecomp.session.autosave import AutosaveStore

CLIPS = Path(tempfile.mkdtemp(prefix="stylecomp-apply-test-")) / "clips"
CLIPS.mkdir()
atexit.register(shutil.rmtree, CLIPS.parent, True)
WALK = Path(shutil.copy(samples.sample_path("walk"), CLIPS / "walk.bvh"))
OLD = Path(shutil.copy(samples.sample_path("oldwalk"), CLIPS / "oldwalk.bvh"))
RUN = Path(shutil.copy(samples.sample_path("run"), CLIPS / "run.bvh"))


def other_rig(folder: Path) -> Path:
    """The run on a skeleton with a joint of another name."""
    path = folder / "run_other_rig.bvh"
    path.write_text(RUN.read_text().replace("LeftForeArm", "LeftElbowJoint"))
    return path


@pytest.fixture(scope="module")
def fitted():
    s = EditSession(bvh)
    s.open_clips(WALK, OLD)
    request = s.fit_request()
    return request, EditSession.compute_decomposition(request)


@pytest.fixture
def session(fitted) -> EditSession:
    s = EditSession(bvh)
    s.open_clips(WALK, OLD)
    assert s.apply_decomposition(fitted[1], fitted[0])
    return s


def engine(session: EditSession, amount: float = 1.0, **settings) -> LiveApply:
    """The engine's own LiveApply for the session's fit and ticks, for comparison."""
    options = dict(components=list(session.ticked), amount=amount)
    options.update(settings)
    return LiveApply(session.decomposition, bvh.load_motion(RUN), TransferSettings(**options))


def test_clip_c_gets_a_result_that_is_the_engines_clumsy_run(session):
    events = []
    session.events.connect("apply_to", events.append)
    session.events.connect("results", lambda: events.append("results"))
    assert APPLY not in session.result_names()
    session.set_clip_c(RUN)
    assert session.state.path_c == str(RUN.resolve())
    assert events == [str(RUN.resolve()), "results"]
    assert session.result_names() == ["a_gets_b", APPLY]
    assert session.result_timing(APPLY) == "c"
    points = session.result_points(APPLY)
    run = world_positions(bvh.load_motion(RUN), end_sites=True)
    assert points.shape == run.shape  # C's frames, C's skeleton
    assert np.abs(points - run).max() > 1.0  # it moved: the old walk's carriage
    np.testing.assert_allclose(points, engine(session).points(), atol=1e-9)
    report = session.result_report(APPLY)
    assert report["neutral"]["frames"] == session.base_motion("a").num_frames
    assert "warnings" in report and report["settings"]["amount"] == 1.0


def test_clip_cs_result_follows_the_amount_and_the_transfer_settings(session):
    session.set_clip_c(RUN)
    session.set_amount(0.5)
    np.testing.assert_allclose(session.result_points(APPLY), engine(session).points(0.5), atol=1e-9)
    session.set_amount(0.0)
    np.testing.assert_allclose(
        session.result_points(APPLY), world_positions(bvh.load_motion(RUN), end_sites=True), atol=1e-9
    )
    session.set_amount(1.0)
    whole = session.result_points(APPLY)
    session.set_mask(["upper"])
    upper = session.result_points(APPLY)
    np.testing.assert_allclose(upper, engine(session, mask=["upper"]).points(), atol=1e-9)
    assert np.abs(upper - whole).max() > 1e-3
    session.set_cutoff(None)
    np.testing.assert_allclose(
        session.result_points(APPLY), engine(session, mask=["upper"], cutoff_hz=None).points(), atol=1e-9
    )
    session.set_ticked([])  # nothing ticked: C as it is, as the transfers give their bases
    np.testing.assert_array_equal(
        session.result_points(APPLY), world_positions(bvh.load_motion(RUN), end_sites=True)
    )


def test_clip_cs_transfer_is_built_by_a_job_that_can_run_in_a_worker(session):
    session.set_clip_c(RUN)
    assert session.live_pending(APPLY)
    jobs = session.live_jobs()
    assert len(jobs) == 2  # the transfer and clip C's result
    ((key, build),) = [(k, f) for k, f in jobs.items() if APPLY in k]
    built = build()
    assert isinstance(built, LiveApply)
    session.install_live(key, built)
    assert not session.live_pending(APPLY) and session.live(APPLY, build=False) is built


def test_setting_and_clearing_c_are_undone_and_redone(session):
    before = session.state
    session.set_clip_c(RUN)
    assert session.undo_description() == "apply to run.bvh"
    session.set_clip_c(None)
    assert session.undo_description() == "clear clip C" and APPLY not in session.result_names()
    session.undo()
    assert session.state.path_c == str(RUN.resolve()) and APPLY in session.result_names()
    session.undo()
    assert session.state == before
    session.redo()
    assert session.state.path_c == str(RUN.resolve())


def test_a_clip_c_on_another_rig_is_refused_and_nothing_changes(session, tmp_path):
    session.set_amount(0.7)
    before, undo = session.state, list(session._undo)
    events = []
    for name in session.events.names:
        session.events.connect(name, lambda *a, n=name: events.append(n))
    with pytest.raises(StylecompError) as refused:
        session.set_clip_c(other_rig(tmp_path))
    message = str(refused.value)
    assert "run_other_rig.bvh" in message and "clip A's skeleton" in message and "LeftElbowJoint" in message
    assert "\n" not in message
    assert session.state == before and session._undo == undo and events == []
    assert not any("other_rig" in p for p in session._motions)


def test_clip_c_needs_clips_a_and_b_first():
    with pytest.raises(StylecompError, match="open clips A and B"):
        EditSession(bvh).set_clip_c(RUN)


def test_new_clips_keep_c_on_their_rig_and_drop_it_on_another(session, tmp_path):
    session.set_clip_c(RUN)
    session.swap_clips()  # B on A's skeleton: C stays
    assert session.state.path_c == str(RUN.resolve())
    foreign = tmp_path / "walk_other_rig.bvh"
    foreign.write_text(WALK.read_text().replace("LeftForeArm", "LeftElbowJoint"))
    session.open_clips(foreign, foreign)
    assert session.state.path_c is None
    session.undo()
    assert session.state.path_c == str(RUN.resolve())


def test_a_saved_session_keeps_c_relative_to_itself_and_reopens_to_the_same_result(session, tmp_path, fitted):
    session.set_clip_c(RUN)
    session.set_amount(1.3)
    expected = session.result_points(APPLY)
    folder = CLIPS.parent / "projects"
    folder.mkdir(exist_ok=True)
    path = session.save_project(folder / "clumsy.stylecomp")
    data = json.loads(path.read_text())
    assert data["clips"]["c"]["path"] == "../clips/run.bvh"
    other = EditSession(bvh)
    other.open_project(path)
    assert other.state.path_c == str(RUN.resolve()) and not other.open_notes
    other.apply_decomposition(fitted[1], fitted[0])
    np.testing.assert_allclose(other.result_points(APPLY), expected, atol=1e-9)
    assert not other.modified


def test_projects_without_c_still_open_and_a_bad_c_entry_is_refused(session, tmp_path):
    path = session.save_project(tmp_path / "plain.stylecomp")
    data = json.loads(path.read_text())
    assert "c" not in data["clips"]  # an older stylecomp reads it as before
    other = EditSession(bvh)
    other.open_project(path)
    assert other.state.path_c is None and other.result_names() == ["a_gets_b"]
    for bad, why in (
        ([1, 2], "clips.c must be an object"),
        ({"file": "x"}, "clips.c has an unknown entry"),
        ({"path": ""}, "clips.c.path is empty"),
        ({"path": "gone.bvh"}, "clips.c: clip 'gone.bvh' not found"),
    ):
        data["clips"]["c"] = bad
        path.write_text(json.dumps(data))
        fresh = EditSession(bvh)
        with pytest.raises(StylecompError, match=why):
            fresh.open_project(path)
        assert fresh.state.path_a is None


def test_a_project_whose_c_moved_to_another_rig_opens_without_it_and_says_so(session, tmp_path):
    c = tmp_path / "mine.bvh"
    shutil.copy(RUN, c)
    session.set_clip_c(c)
    path = session.save_project(tmp_path / "s.stylecomp")
    c.write_text(c.read_text().replace("LeftForeArm", "LeftElbowJoint"))
    other = EditSession(bvh)
    other.open_project(path)
    assert other.state.path_c is None and other.state.path_a == str(WALK.resolve())
    assert (
        len(other.open_notes) == 1 and "mine.bvh" in other.open_notes[0] and "left out" in other.open_notes[0]
    )


def test_clip_cs_result_exports_and_c_is_never_overwritten(session, tmp_path):
    session.set_clip_c(RUN)
    out = session.export(APPLY, tmp_path / "old_run.bvh")
    written = bvh.load_motion(out)
    assert written.num_frames == bvh.load_motion(RUN).num_frames
    np.testing.assert_allclose(
        world_positions(written, end_sites=True), session.result_points(APPLY), atol=1e-3
    )
    with pytest.raises(StylecompError, match="is a source clip"):
        session.export(APPLY, RUN)
    names = [p.name for p in session.export_all(tmp_path / "all")]
    assert names == ["all_a_gets_b.bvh", f"all_{APPLY}.bvh"]


def test_an_autosave_whose_clip_c_vanished_says_so(session, tmp_path):
    c = tmp_path / "my_run.bvh"
    shutil.copy(RUN, c)
    session.set_clip_c(c)
    store = AutosaveStore(tmp_path / "state")
    store.write(session)
    os.close(store._lock_fd)  # what a kill leaves: the files stay, the lock goes
    store._lock_fd = None
    c.unlink()
    (found,) = AutosaveStore(tmp_path / "state").orphans()
    assert found.problem == f"clip C, {c.resolve()}, is missing"
    found.release()


def test_a_clip_c_at_another_frame_rate_is_resampled_to_as_and_says_so(session, tmp_path):
    from stylecomp.core.resample import resample

    fast = tmp_path / "run_60.bvh"
    bvh.save_motion(fast, resample(bvh.load_motion(RUN), 60.0))
    session.set_clip_c(fast)
    points = session.result_points(APPLY)
    assert session.base_motion("c").fps == session.base_motion("a").fps == 30.0
    assert points.shape[0] == session.base_motion("c").num_frames
    assert any("resampled from 60 to 30 fps" in n for n in session.result_report(APPLY)["notes"])


def test_clip_cs_export_is_what_transfer_with_neutral_writes(session, tmp_path):
    from stylecomp import cli

    session.set_clip_c(RUN)
    session.set_amount(0.8)
    ours = session.export(APPLY, tmp_path / "editor.bvh")
    theirs = tmp_path / "cli.bvh"
    ticked = ",".join(str(i) for i in session.ticked)
    assert (
        cli.main(
            [
                "transfer",
                str(RUN),
                str(OLD),
                "--neutral",
                str(WALK),
                "-o",
                str(theirs),
                "--components",
                ticked,
                "--amount",
                "0.8",
                "-k",
                "5",
                "--seed",
                "0",
            ]
        )
        == 0
    )
    assert ours.read_text() == theirs.read_text()
