"""The editing session with clips on other skeletons and other up axes, without Qt.

* Clip B on another skeleton (a renamed or prefixed copy of a bundled clip) is put onto A's
  skeleton in the fit: the results equal the same-skeleton pair's, on A's skeleton, and B's
  own tile shows B as it is.
* The up-axis choice (auto, y, z, x) is part of the state: undoable, saved, validated; a
  Z-up copy is found to be Z up and its tile stands upright.
* The mapping table: its pairs reach the next fit, are undoable, saved with the session, and
  read and written as the JSON file ``stylecomp map -o`` writes.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from retarget_rigs import renamed, z_up

from stylecomp import cli, samples
from stylecomp.app.presenter import ViewKey, ViewPresenter, export_label
from stylecomp.core.errors import StylecompError
from stylecomp.core.kinematics import world_positions
from stylecomp.core.trajectory import body_height
from stylecomp.io import bvh
from stylecomp.session import EditSession, FitParams
from stylecomp.session.schema import SessionError


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> dict[str, Path]:
    """The bundled walk and sneak, and copies of the sneak on other skeletons (written as BVH)."""
    folder = tmp_path_factory.mktemp("clips")
    walk = Path(shutil.copy(samples.sample_path("walk"), folder / "walk.bvh"))
    sneak = Path(shutil.copy(samples.sample_path("sneak"), folder / "sneak.bvh"))
    motion = bvh.load_motion(sneak)
    out = {"walk": walk, "sneak": sneak}
    for name, copy in (
        ("prefixed", lambda m: renamed(m, lambda n: "mixamorig:" + n)),
        ("renamed", lambda m: renamed(m, lambda n: n.replace("Left", "L_").replace("Right", "R_"))),
        ("zup", z_up),
    ):
        out[name] = folder / f"sneak_{name}.bvh"
        bvh.save_motion(out[name], copy(motion))
    out["walk_zup"] = folder / "walk_zup.bvh"
    bvh.save_motion(out["walk_zup"], z_up(bvh.load_motion(walk)))
    return out


def fitted(a: Path, b: Path, **fit) -> EditSession:
    s = EditSession(bvh)
    s.open_clips(a, b)
    if fit:
        s.set_fit_params(**fit)
    s.refit()
    return s


@pytest.fixture(scope="module")
def same(clips) -> EditSession:
    s = fitted(clips["walk"], clips["sneak"])
    s.set_direction("both")
    return s


def test_the_same_pair_is_not_retargeted(same):
    assert same.retargeted is None and same.retarget_lines() == []
    assert same.clip_up("a") == same.clip_up("b") == "y"


@pytest.mark.parametrize("copy", ["prefixed", "renamed"])
def test_b_on_a_renamed_skeleton_gives_the_same_pair_result(clips, same, copy):
    s = fitted(clips["walk"], clips[copy])
    s.set_direction("both")
    height = body_height(same.motion("a"))
    assert s.ticked == same.ticked
    for name in ("a_gets_b", "b_gets_a"):
        got, want = s.result_points(name), same.result_points(name)
        assert got.shape == want.shape
        assert np.abs(got - want).max() < 1e-6 * height, name
        # Every result is on A's skeleton, B's from its copy on A's skeleton.
        assert s.result_motion(name).skeleton.names == same.motion("a").skeleton.names
    # B's own tile shows B as it is: its own names, its own points.
    assert s.clip_motion("b").skeleton.names == s.motion("b").skeleton.names != s.motion("a").skeleton.names
    np.testing.assert_allclose(
        world_positions(s.clip_motion("b"), end_sites=True),
        world_positions(same.clip_motion("b"), end_sites=True),
        atol=1e-9 * height,
    )
    assert s.base_motion("b").skeleton.names == s.motion("a").skeleton.names
    lines = s.retarget_lines()
    assert lines[0].startswith(f"{clips[copy].name} retargeted onto walk.bvh's skeleton")
    assert "37 of 37 points mapped" in lines[0]
    assert any("joint-direction error, degrees" in line for line in lines)
    # What the results are called says which rig B's side is on.
    assert export_label(s, "b_gets_a") == f"{clips[copy].stem} on walk's rig with walk's style"


def test_an_export_from_b_on_a_rig_writes_a_skeleton(clips, tmp_path):
    s = fitted(clips["walk"], clips["prefixed"])
    s.set_direction("b_gets_a")
    out = s.export("b_gets_a", tmp_path / "b.bvh")
    written = bvh.read_bvh(out)
    assert written.skeleton.names == s.motion("a").skeleton.names
    assert written.num_frames == s.motion("b").num_frames


def test_a_z_up_copy_is_found_z_up_and_shown_standing(clips, same):
    s = fitted(clips["walk_zup"], clips["zup"])
    assert s.decomposition.up == "z" and s.clip_up("a") == s.clip_up("b") == "z"
    assert s.retargeted is None  # one skeleton, one up axis: B as it is
    presenter = ViewPresenter(s)
    height = body_height(same.motion("a"))
    for key in (
        ViewKey("clip", "a"),
        ViewKey("clip", "b"),
        ViewKey("result", "a_gets_b"),
        ViewKey("component", 0),
    ):
        points = presenter.points(key)
        extent = np.ptp(points[0], axis=0)
        assert np.argmax(extent) == 1, (key, extent)  # upright: tallest along the viewports' Y
        assert np.ptp(points[0, :, 1]) > 0.8 * height
    # The upright Z-up result is the Y-up pair's result, turned (the same motion).
    np.testing.assert_allclose(
        presenter.points(ViewKey("result", "a_gets_b")),
        ViewPresenter(same).points(ViewKey("result", "a_gets_b")),
        atol=1e-6 * height,
    )


def test_a_z_up_b_against_a_y_up_a_is_turned_onto_a(clips, same):
    s = fitted(clips["walk"], clips["zup"])
    r = s.retargeted
    assert r is not None and (r.source_up, r.target_up) == ("z", "y")
    assert s.clip_up("a") == "y" and s.clip_up("b") == "z"
    presenter = ViewPresenter(s)
    b = presenter.points(ViewKey("clip", "b"))
    assert np.argmax(np.ptp(b[0], axis=0)) == 1  # B's own tile, Z up, stands
    # The copy on A's skeleton is the Y-up sneak.
    height = body_height(same.motion("a"))
    np.testing.assert_allclose(
        world_positions(s.base_motion("b"), end_sites=True),
        world_positions(same.base_motion("b"), end_sites=True),
        atol=1e-6 * height,
    )


def test_the_up_choice_is_undoable_saved_and_checked(clips, tmp_path):
    s = EditSession(bvh)
    s.open_clips(clips["walk"], clips["sneak"])
    assert s.state.fit.up == "auto"
    s.set_fit_params(up="z")
    assert s.state.fit.up == "z" and s.fit_pending
    assert s.undo_description() == "up axis change"
    assert s.fit_request().params.up == "z"
    project = s.save_project(tmp_path / "up.stylecomp")
    assert json.loads(project.read_text())["decomposition"]["up"] == "z"
    assert s.project_data(tmp_path)["decomposition"]["up"] == "z"  # what an autosave writes
    s.undo()
    assert s.state.fit.up == "auto"
    s.redo()
    assert s.state.fit.up == "z"
    again = EditSession(bvh)
    again.open_project(project)
    assert again.state.fit.up == "z"
    with pytest.raises(StylecompError, match="up axis 'w'"):
        FitParams(up="w")
    data = json.loads(project.read_text())
    data["decomposition"]["up"] = "down"
    bad = tmp_path / "bad.stylecomp"
    bad.write_text(json.dumps(data))
    with pytest.raises(
        SessionError, match=r"bad.stylecomp: decomposition.up is 'down'; it must be one of auto"
    ):
        EditSession(bvh).open_project(bad)


def test_a_forced_up_axis_reaches_the_fit(clips):
    s = fitted(clips["walk"], clips["sneak"], up="y")
    assert s.decomposition.up == "y" and s.retargeted is None


def test_the_mapping_table_reaches_the_fit_and_is_saved(clips, tmp_path):
    s = fitted(clips["walk"], clips["prefixed"])
    auto = s.joint_mapping()
    assert auto.pairs["LeftHand"] == "mixamorig:LeftHand" and auto.how["LeftHand"] == "same name"
    # Unmap the left index finger: no counterpart and none below, it keeps A's motion.
    s.set_joint_map({"LeftHandIndex1": None, "LeftHandIndex2": None, "LeftHandIndex2 (End Site)": None})
    assert s.state.joint_map == (
        ("LeftHandIndex1", None),
        ("LeftHandIndex2", None),
        ("LeftHandIndex2 (End Site)", None),
    )
    assert s.fit_pending and s.undo_description() == "joint mapping change"
    s.refit()
    r = s.retargeted
    assert r.mapping.pairs["LeftHandIndex1"] is None and r.mapping.how["LeftHandIndex1"] == "mapping table"
    assert "LeftHandIndex1" in r.free
    assert "keep the base's motion (no counterpart): LeftHandIndex1" in "\n".join(s.retarget_lines())
    assert "LeftHandIndex1" in s.live("a_gets_b").settings.keep_base
    assert "34 of 37 points mapped" in s.retarget_lines()[0]  # three unmapped
    # Saved with the session and back.
    project = s.save_project(tmp_path / "map.stylecomp")
    assert json.loads(project.read_text())["joint_map"]["LeftHandIndex1"] is None
    again = EditSession(bvh)
    again.open_project(project)
    assert again.state.joint_map == s.state.joint_map
    # A pair equal to the automatic map's is not a change; undo brings the automatic map back.
    s.set_joint_map({"LeftHand": "mixamorig:LeftHand"})
    assert s.state.joint_map == ()
    s.undo()
    assert s.state.joint_map[0][0] == "LeftHandIndex1"
    # A name the clips lack is refused, naming the closest, and nothing changes.
    before = s.state
    with pytest.raises(StylecompError, match="no joint 'mixamorig:LeftHnd' in the style clip; close matches"):
        s.set_joint_map({"LeftHand": "mixamorig:LeftHnd"})
    assert s.state == before
    # Opening another clip B starts from the automatic map.
    s.open_clips(path_b=clips["renamed"])
    assert s.state.joint_map == ()


def test_the_mapping_table_reads_and_writes_the_map_command_file(clips, tmp_path, capsys):
    written = tmp_path / "cli.json"
    assert cli.main(["map", str(clips["walk"]), str(clips["renamed"]), "-o", str(written)]) == 0
    data = json.loads(written.read_text())
    data["joints"]["Head"] = "Neck"  # an edit in a text editor
    written.write_text(json.dumps(data))
    s = EditSession(bvh)
    s.open_clips(clips["walk"], clips["renamed"])
    s.load_joint_map(written)
    assert s.state.joint_map == (("Head", "Neck"),)
    out = s.save_joint_map(tmp_path / "editor.json")
    saved = json.loads(out.read_text())
    assert saved["format"] == "stylecomp-joint-map" and saved["joints"]["Head"] == "Neck"
    assert saved["base"] == "walk.bvh" and saved["style"] == clips["renamed"].name
    assert saved["how"]["Head"] == "mapping table"
    # The command line reads what the editor wrote.
    assert cli.main(["map", str(clips["walk"]), str(clips["renamed"]), "--map", str(out)]) == 0
    assert "Head " in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text('{"joints": {"Hed": "Head"}}')
    with pytest.raises(StylecompError, match=r"bad.json: no joint 'Hed' in the base clip"):
        s.load_joint_map(bad)
    assert s.state.joint_map == (("Head", "Neck"),)


def test_the_schema_checks_the_joint_map(clips, tmp_path):
    s = EditSession(bvh)
    s.open_clips(clips["walk"], clips["renamed"])
    project = s.save_project(tmp_path / "m.stylecomp")
    data = json.loads(project.read_text())
    data["joint_map"] = {"Head": 3}
    project.write_text(json.dumps(data))
    with pytest.raises(SessionError, match=r"joint_map\['Head'\] must be text, not a number"):
        EditSession(bvh).open_project(project)
    data["joint_map"] = ["Head"]
    project.write_text(json.dumps(data))
    with pytest.raises(SessionError, match="joint_map must be an object"):
        EditSession(bvh).open_project(project)
