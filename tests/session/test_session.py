"""The editing session model, without Qt: events, undo/redo, projects, export.

The clips are the bundled walk and old man's walk, copied into a folder of the module's own (as
a user's clips would be, and so that a test of a refused export can never touch the package's
copies); the decomposition is fitted once per module and handed to each session through
``apply_decomposition``, as the editor's worker does, so the tests stay fast.
"""

from __future__ import annotations

import atexit
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from stylecomp import cli, samples
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.io import bvh
from stylecomp.session import EditSession, EditState, Events

CLIPS = Path(tempfile.mkdtemp(prefix="stylecomp-session-test-")) / "clips"
CLIPS.mkdir()
atexit.register(shutil.rmtree, CLIPS.parent, True)
CLIP_A = Path(shutil.copy(samples.sample_path("walk"), CLIPS / "walk.bvh"))
CLIP_B = Path(shutil.copy(samples.sample_path("oldwalk"), CLIPS / "oldwalk.bvh"))


class CountingIO:
    """The BVH reader and writer, counting reads (to see the motion cache work)."""

    def __init__(self) -> None:
        self.reads = 0

    def read_bvh(self, path):
        self.reads += 1
        return bvh.read_bvh(path)

    def save_motion(self, path, motion, reference=None):
        bvh.save_motion(path, motion, reference)


@pytest.fixture(scope="module")
def walks(fit_clips):
    """The module's fit of its two walks: ``(request, decomposition)``."""
    return fit_clips(CLIP_A, CLIP_B)


@pytest.fixture
def session(walks) -> EditSession:
    """A session on the two walks with the module's fit installed."""
    s = EditSession(CountingIO())
    s.open_clips(CLIP_A, CLIP_B)
    request, decomp = walks
    assert s.fit_request().key == request.key
    assert s.apply_decomposition(decomp, request)
    return s


def record(session: EditSession, *names: str) -> list[tuple]:
    log: list[tuple] = []
    for name in names:
        session.events.connect(name, lambda *args, name=name: log.append((name, *args)))
    return log


# ---------------------------------------------------------------------------- events
def test_events_call_each_callback_with_the_value_and_reject_unknown_names():
    events = Events(["a", "b"])
    got = []
    events.connect("a", got.append)
    events.connect("a", lambda v: got.append(v * 10))
    events.emit("a", 2)
    events.emit("b", 5)
    assert got == [2, 20]
    events.disconnect("a", got.append)
    events.emit("a", 3)
    assert got == [2, 20, 30]
    with pytest.raises(KeyError):
        events.connect("nope", got.append)


def test_opening_clips_announces_the_clips_and_that_a_fit_is_needed():
    s = EditSession(bvh)
    log = record(s, "clips", "fit_needed", "decomposition")
    s.open_clips(CLIP_A, CLIP_B)
    names = [entry[0] for entry in log]
    assert names == ["clips", "fit_needed"]
    assert log[0][1] == (str(CLIP_A.resolve()), str(CLIP_B.resolve()))
    assert log[1][1].motion_a.num_frames == s.motion("a").num_frames
    assert s.fit_pending and s.decomposition is None


def test_installing_a_fit_ticks_its_suggestion_and_says_so(walks):
    s = EditSession(bvh)
    s.open_clips(CLIP_A, CLIP_B)
    log = record(s, "decomposition", "ticked", "results")
    request, decomp = walks
    s.apply_decomposition(decomp, request)
    assert not s.fit_pending
    assert s.ticked == tuple(decomp.suggested_) and s.ticked
    assert ("decomposition", decomp) in log and ("ticked", s.ticked) in log and ("results",) in log
    # The suggestion completes the edit that asked for the fit: no extra undo step.
    s.undo()
    assert s.state.path_a is None


def test_each_edit_fires_its_own_event(session):
    log = record(session, "ticked", "amount", "transfer", "results", "merges", "scales")
    # Ticks that differ from the suggestion (ticking what is ticked already fires nothing).
    ticks = (1, 3) if tuple(session.decomposition.suggested_) == (0, 2) else (0, 2)
    session.set_ticked(list(ticks))
    session.set_amount(0.5)
    session.set_direction("both")
    session.merge_ticked()
    session.set_scale("a", 1, 1.5)
    names = [e[0] for e in log]
    assert ("ticked", ticks) in log and ("amount", 0.5) in log
    assert names.count("transfer") == 1 and ("merges", (ticks,)) in log
    assert ("scales", {("a", 1): 1.5}) in log
    assert names.count("results") == 4  # ticks, amount, direction, scale; a merge changes no result


def test_frames_follow_the_joined_timeline(session):
    fa, fb = session.clip_frames
    assert session.num_frames == fa + fb
    log = record(session, "frame")
    session.set_frame(fa + 3)
    assert session.half() == "b"
    assert session.local_frame("ab") == fa + 3
    assert session.local_frame("b") == 3
    assert session.local_frame("a") == 3 % fa
    session.set_frame(10**6)
    assert session.frame == fa + fb - 1
    session.step(1)  # loops
    assert session.frame == 0
    session.set_playing(True)
    session.step(-1, loop=False)
    assert session.frame == 0 and not session.playing
    assert [e[1] for e in log] == [fa + 3, fa + fb - 1, 0]


# ---------------------------------------------------------------------------- undo / redo
def test_undo_and_redo_walk_back_and_forth_through_every_kind_of_edit(session):
    before = session.state
    other = next(i for i in range(session.num_components) if (i,) != session.ticked)
    session.set_ticked([other])  # not the suggestion already ticked: a change, so an undo step
    session.set_direction("b_gets_a")
    session.set_cutoff(3.0)
    session.set_keep_feet(False)
    session.set_mask(["upper"])
    session.set_warp_dof(session.warp_dof_names()[3])
    session.set_scale("b", 0, 0.0)
    after = session.state
    for _ in range(7):
        assert session.undo()
    assert session.state == before
    assert session.undo() and session.state.path_a is None  # the clips' opening was an edit too
    assert session.redo()
    for _ in range(7):
        assert session.redo()
    assert session.state == after and not session.redo()
    session.undo()
    session.set_amount(0.3)  # a new edit drops the redo branch
    assert not session.can_redo


def test_a_slider_drag_is_one_undo_step(session):
    start = session.state.amount
    log = record(session, "amount", "history")
    for v in np.linspace(0.0, 1.8, 12):
        session.preview_amount(float(v))
    session.set_amount(1.8)
    assert [e[1] for e in log if e[0] == "amount"][-1] == 1.8
    assert session.undo() and session.state.amount == start
    assert session.redo() and session.state.amount == 1.8


def test_undoing_a_refit_takes_the_cached_fit_and_redo_too(session, monkeypatch):
    k_before, decomp_before = session.num_components, session.decomposition
    session.set_fit_params(n_components=3)
    assert session.fit_pending and session.decomposition is decomp_before  # old one kept meanwhile
    session.refit()
    assert session.num_components == 3 and session.ticked  # the new fit's suggestion
    ticked_3 = session.ticked

    def no_fit(_request):
        raise AssertionError("undo and redo must not refit")

    monkeypatch.setattr(EditSession, "compute_decomposition", staticmethod(no_fit))
    session.undo()
    assert not session.fit_pending and session.decomposition is decomp_before
    assert session.num_components == k_before
    session.redo()
    assert session.num_components == 3 and session.ticked == ticked_3


def test_a_fit_that_arrives_after_the_parameters_moved_on_is_not_shown(session):
    session.set_fit_params(n_components=3)
    stale = session.fit_request()
    session.set_fit_params(n_components=4)
    decomp = EditSession.compute_decomposition(stale)
    assert not session.apply_decomposition(decomp, stale)
    assert session.fit_pending and session.num_components != 3
    session.undo()  # back to k=3: the stale fit was cached
    assert not session.fit_pending and session.decomposition is decomp


def test_refusals_raise_one_line_errors_and_change_nothing(session):
    state = session.state
    with pytest.raises(StylecompError, match="component 99"):
        session.set_ticked([98])
    with pytest.raises(StylecompError, match="tick two"):
        session.set_ticked([0])
        session.merge_ticked()
    with pytest.raises(StylecompError, match="Nose"):
        session.set_mask(["Nose"])
    with pytest.raises(StylecompError, match="degree of freedom"):
        session.set_warp_dof("Tail.Xrotation")
    with pytest.raises(StylecompError, match="variance"):
        session.set_fit_params(n_components=None, variance=1.5)
    assert session.state.mask == state.mask and session.state.fit == state.fit
    fresh = EditSession(bvh)
    with pytest.raises(OSError):
        fresh.open_clips(CLIP_A, CLIPS / "no_such_clip.bvh")
    assert fresh.state == EditState() and not fresh.can_undo


def test_reopening_a_clip_reads_it_once(session):
    reads = session._io.reads
    session.open_clips(path_b=CLIP_A)
    session.undo()
    session.redo()
    session.undo()
    assert session._io.reads == reads + 0  # CLIP_A was already read as clip A


# ---------------------------------------------------------------------------- results
def test_amount_zero_gives_the_base_and_the_result_keeps_the_base_timing(session):
    session.set_ticked(session.decomposition.suggested_)
    base = session.base_motion("a")
    zero = session.result_motion("a_gets_b", amount=0.0)
    full = session.result_motion("a_gets_b", amount=1.0)
    assert zero.num_frames == full.num_frames == base.num_frames
    pts0, pts1 = session.result_points("a_gets_b", 0.0), session.result_points("a_gets_b", 1.0)
    assert pts0.shape == pts1.shape
    assert np.abs(pts1 - pts0).max() > 1.0  # the style moves the body by centimetres


def test_a_body_mask_keeps_the_style_to_the_chosen_subtree(session):
    session.set_keep_feet(False)  # pinned feet would move the legs
    session.set_mask(["Neck"])
    result = world_positions(session.result_motion("a_gets_b"))
    base = world_positions(session.base_motion("a"))
    moved = np.abs(result - base).max(axis=(0, 2)) > 1e-6
    names = session.motion("a").skeleton.names
    assert {names[j] for j in np.flatnonzero(moved)} == {"Head"}  # the neck turns, only the head moves
    session.set_mask(None)
    assert np.abs(world_positions(session.result_motion("a_gets_b")) - base).max() > 1.0


def test_nothing_ticked_leaves_the_base_unchanged(session):
    session.set_ticked([])
    base = session.base_motion("b")
    session.set_direction("b_gets_a")
    assert session.live("b_gets_a") is None
    assert session.result_motion("b_gets_a") is base


def test_scaling_a_component_gives_its_own_result_on_its_clip(session):
    assert session.result_names() == ["a_gets_b"]
    session.set_scale("b", 0, 2.0)
    session.set_scale("a", 1, 0.0)
    assert session.result_names() == ["a_gets_b", "scaled_a_1", "scaled_b_0"]
    assert session.result_timing("scaled_b_0") == "b" and session.result_amount("scaled_b_0") == 2.0
    doubled = session.result_points("scaled_b_0")
    clip_b = session.result_points("scaled_b_0", amount=1.0)
    assert len(doubled) == session.clip_frames[1]
    assert np.abs(doubled - clip_b).max() > 1.0
    assert session.result_motion("scaled_b_0", amount=1.0) is session.base_motion("b")
    session.set_scale("b", 0, 1.0)  # 1 is no scale at all
    assert session.result_names() == ["a_gets_b", "scaled_a_1"]


# ---------------------------------------------------------------------------- projects
def test_a_saved_session_reopens_to_the_same_result(session, tmp_path):
    session.set_ticked([0, 1])
    session.merge_ticked()
    session.set_ticked([session.decomposition.suggested_[0]])
    session.set_direction("both")
    session.set_amount(0.7)
    session.set_cutoff(4.0)
    session.set_scale("a", 2, 0.5)
    session.set_frame(42)
    saved = session.save_project(tmp_path / "walks")
    assert saved.name == "walks.stylecomp" and not session.modified

    other = EditSession(bvh)
    log = record(other, "fit_needed")
    other.open_project(saved)
    assert other.state == session.state and other.frame == 42 and not other.modified
    assert log  # the fit is not stored, it is recomputed (same seed, same components)
    other.refit()
    assert not other.modified
    for name in session.result_names():
        a, b = session.result_motion(name), other.result_motion(name)
        np.testing.assert_allclose(b.rotations, a.rotations, atol=1e-9)
        np.testing.assert_allclose(b.translations, a.translations, atol=1e-9)
    assert not other.can_undo


def test_project_files_name_clips_relative_to_themselves(session, tmp_path):
    folder = CLIPS.parent / "nonexistent-subfolder"
    data = session.project_data(folder)
    assert data["clips"]["a"]["path"] == "../clips/" + CLIP_A.name
    project = tmp_path / "p.stylecomp"
    session.save_project(project)
    text = json.loads(project.read_text())
    assert text["format"] == "stylecomp-session" and text["decomposition"]["n_components"] == 5
    assert text["ticked"] == list(session.ticked)


def test_bad_project_files_are_refused_naming_file_and_line(session, tmp_path):
    bad = tmp_path / "bad.stylecomp"
    bad.write_text('{"format": "stylecomp-session",\n "version": 1,\n "clips": }')
    with pytest.raises(StylecompError, match=r"bad\.stylecomp: line 3"):
        session.open_project(bad)
    bad.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(StylecompError, match="not a stylecomp session"):
        session.open_project(bad)
    good = session.save_project(tmp_path / "good.stylecomp")
    data = json.loads(good.read_text())
    data["clips"]["a"] = {"path": "missing.bvh"}
    bad.write_text(json.dumps(data))
    with pytest.raises(StylecompError, match="clips.a.*missing.bvh"):
        session.open_project(bad)
    data["clips"]["a"] = {"sample": "walk"}
    data["transfer"]["direction"] = "sideways"
    bad.write_text(json.dumps(data))
    with pytest.raises(StylecompError, match="sideways"):
        session.open_project(bad)
    assert session.project_path == good  # nothing changed


def test_modified_tracks_edits_against_the_saved_file(session, tmp_path):
    assert not session.modified  # freshly opened clips are no work to lose
    log = record(session, "modified")
    session.set_amount(0.4)
    session.save_project(tmp_path / "m.stylecomp")
    session.set_amount(0.2)
    assert session.modified
    session.undo()
    assert not session.modified
    session.open_clips(path_b=CLIP_A)  # with a project file, a new clip is an edit of it
    assert session.modified
    assert [e[1] for e in log] == [True, False, True, False, True]


# ---------------------------------------------------------------------------- export
def test_export_refuses_to_write_over_a_source_clip(session, tmp_path):
    with pytest.raises(StylecompError, match="source clip"):
        session.export("a_gets_b", CLIP_A)
    out = session.export("a_gets_b", tmp_path / "out.bvh")
    assert bvh.load_motion(out).num_frames == session.clip_frames[0]


def test_export_all_writes_both_directions(session, tmp_path):
    session.set_direction("both")
    written = session.export_all(tmp_path / "walks.bvh")
    assert [p.name for p in written] == ["walks_a_gets_b.bvh", "walks_b_gets_a.bvh"]
    fa, fb = session.clip_frames
    assert [bvh.load_motion(p).num_frames for p in written] == [fa, fb]


def test_export_equals_the_command_line_transfer(session, tmp_path):
    """Both directions, as ``stylecomp transfer A B -o X --both Y`` writes them."""
    d = session.decomposition
    session.set_ticked(d.suggested_)
    session.set_direction("both")
    session.set_amount(0.8)
    session.set_cutoff(5.0)
    ours = session.export_all(tmp_path / "editor")
    theirs = [tmp_path / "cli_a_gets_b.bvh", tmp_path / "cli_b_gets_a.bvh"]
    args = [
        "transfer",
        str(CLIP_A),
        str(CLIP_B),
        "-o",
        str(theirs[0]),
        "--both",
        str(theirs[1]),
        "--components",
        ",".join(str(i) for i in session.ticked),
        "--amount",
        "0.8",
        "--cutoff",
        "5",
        "-k",
        "5",
        "--seed",
        "0",
    ]
    assert cli.main(args) == 0
    for mine, cli_file in zip(ours, theirs):
        assert mine.read_text() == cli_file.read_text(), mine.name


def test_an_export_job_writes_what_the_session_held_when_it_was_taken(session, tmp_path):
    """The editor takes the job on the GUI thread and runs it in a worker: edits made
    meanwhile (the slider, the ticks, a new transfer setting) change nothing it writes."""
    session.set_direction("both")
    session.set_amount(0.9)
    expected = [session.export(n, tmp_path / f"now_{n}.bvh") for n in ("a_gets_b", "b_gets_a")]
    # b_gets_a's transfer not built yet: the job builds it where it runs.
    session._live.clear()
    jobs = [session.export_job(n, tmp_path / f"job_{n}.bvh") for n in ("a_gets_b", "b_gets_a")]
    session.set_amount(0.2)
    session.set_cutoff(2.0)
    session.set_ticked([0])
    written = [job() for job in jobs]
    assert [p.read_text() for p in written] == [p.read_text() for p in expected]


def test_a_report_job_names_the_transfer_and_amount_it_is_for(session):
    session.set_ticked(session.decomposition.suggested_)
    session.set_amount(0.7)
    assert session.report_job("a_gets_b") is None  # its transfer is not built: nothing to report yet
    session.live("a_gets_b")
    what, job = session.report_job("a_gets_b")
    session.set_amount(0.4)  # the job still makes 0.7's report
    assert what == ("a_gets_b", session.live("a_gets_b"), 0.7) != session.report_job("a_gets_b")[0]
    report = job()
    assert report["settings"]["amount"] == 0.7
    assert report["posture"] == session.live("a_gets_b").result(0.7).report["posture"]
    session.set_ticked([])
    assert session.report_job("a_gets_b") is None  # nothing ticked: the base, no report


def test_a_worker_can_build_the_new_fits_transfers_for_the_gui_thread(walks, monkeypatch):
    s = EditSession(bvh)
    s.set_direction("both")
    s.open_clips(CLIP_A, CLIP_B)
    decomp = walks[1]  # fitted for the same clips and parameters
    request = s.fit_request()
    prepared = EditSession.prepare_results(request, decomp)
    assert len(prepared) == 2  # both directions, with the suggested components
    import stylecomp.session.model as module

    def no_build(*_args):
        raise AssertionError("the GUI thread rebuilt a prepared transfer")

    monkeypatch.setattr(module, "_build_live", no_build)
    s.apply_decomposition(decomp, request, prepared)
    assert s.live("a_gets_b") is not None and s.live("b_gets_a") is not None
