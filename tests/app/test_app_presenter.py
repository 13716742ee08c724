"""The editor's presenter, without a display: what every viewport shows, and the words around it.

``ViewPresenter`` imports no Qt (the test asserts it), so these run anywhere: on the bundled
walk and sneak, fitted once per module.
"""

from __future__ import annotations

import itertools
import subprocess
import sys

import numpy as np
import pytest

from stylecomp import samples
from stylecomp.app.anatomy import Anatomy, readable_dof
from stylecomp.app.presenter import (
    ViewKey,
    ViewPresenter,
    component_colour,
    export_label,
    report_html,
    side_tints,
)
from stylecomp.io import bvh
from stylecomp.render.palette import PALETTE
from stylecomp.session import EditSession

WALK, SNEAK = samples.sample_path("walk"), samples.sample_path("sneak")


@pytest.fixture
def presenter(fitted) -> ViewPresenter:
    s = EditSession(bvh)
    s.open_clips(WALK, SNEAK)
    s.apply_decomposition(fitted[1], fitted[0])
    return ViewPresenter(s)


def test_the_presenter_needs_no_qt():
    code = (
        "import sys; import stylecomp.app.presenter, stylecomp.app.anatomy; print('PySide6' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_tiles_are_the_clips_results_sum_and_components_in_order(presenter):
    s = presenter.session
    s.set_direction("both")
    keys = presenter.keys()
    assert keys[:4] == [
        ViewKey("clip", "a"),
        ViewKey("clip", "b"),
        ViewKey("result", "a_gets_b"),
        ViewKey("result", "b_gets_a"),
    ]
    assert keys[4] == ViewKey("sum") and [k.ident for k in keys[5:]] == list(range(s.num_components))


def test_a_component_plays_over_the_mean_pose_which_is_its_ghost(presenter):
    key = ViewKey("component", 0)
    mean = presenter.ghost(key)
    assert mean.shape == (1,) + presenter.points(key).shape[1:]
    x1 = presenter.points(key)
    np.testing.assert_allclose(x1, presenter.session.component_points([0]), atol=1e-9)
    presenter.exaggeration[key] = 3.0
    x3 = presenter.points(key)
    # Points are linear in the component in the points representation: three times as far.
    np.testing.assert_allclose(x3 - mean, 3.0 * (x1 - mean), atol=1e-6)
    assert presenter.content_token(key) != (id(presenter.session.decomposition), 1.0)


def test_the_style_component_of_walk_and_sneak_reads_as_a_posture_of_the_arms_and_legs(presenter):
    d = presenter.session.decomposition
    (style,) = d.suggested_
    caption = presenter.caption([style])
    assert caption.endswith("posture")
    # The bundled sneak bends the elbows and the knees and hunches: its component moves the
    # arms most; every other component is a swing of the gait, the same in both clips.
    assert "arms" in caption
    for i in range(d.n_components_):
        if i != style:
            assert presenter.caption([i]).endswith("swing"), i
    text = presenter.text(ViewKey("component", style))
    assert text.suggested and "posture" in text.stats and "%" in text.stats


def test_joints_glow_where_the_component_bends_the_body(presenter):
    style = presenter.session.decomposition.suggested_[0]
    movement = presenter.movement([style])
    names = presenter.anatomy().names
    assert movement.max() == 1.0 and movement.min() >= 0.0
    top = {names[i] for i in np.argsort(movement)[-2:]}
    assert top == {"LeftForeArm", "RightForeArm"}  # the sneak's bent elbows
    decor = presenter.decor(ViewKey("component", style), component_colour(style))
    tints = decor.tints_for(component_colour(style))
    elbow, hip = names.index("LeftForeArm"), names.index("Hips")
    assert tints[elbow].sum() > tints[hip].sum()  # brighter where it bends
    assert decor.scales()[elbow] > decor.scales()[hip]


def test_left_and_right_have_their_own_tints_and_a_nose_shows_the_facing(presenter):
    anatomy = presenter.anatomy()
    tints = side_tints(PALETTE.a, anatomy.sides)
    left, right = anatomy.names.index("LeftUpLeg"), anatomy.names.index("RightUpLeg")
    assert not np.allclose(tints[left], tints[right])
    decor = presenter.decor(ViewKey("clip", "a"), PALETTE.a)
    assert decor.has_nose
    clip = presenter.clip_points("a")
    pose = clip[:1]
    shown = decor.apply(pose, size=170.0)
    nose = shown[0, -1] - pose[0, anatomy.head]
    walked = clip[-1, 0] - clip[0, 0]  # the hips' way over the clip
    walked[1] = 0.0
    # The nose points the way the walk goes, level.
    assert nose @ walked / (np.linalg.norm(nose) * np.linalg.norm(walked)) > 0.9 and abs(nose[1]) < 1e-3


def test_kept_feet_get_pins_on_the_floor_while_planted(presenter):
    s = presenter.session
    s.set_keep_feet(True)
    key = ViewKey("result", "a_gets_b")
    s.live("a_gets_b")  # built (the editor builds it in a worker)
    decor = presenter.decor(key, PALETTE.result)
    assert decor.pins >= 2
    points = s.result_points("a_gets_b")
    shown = decor.apply(points, floor=0.0, size=170.0)
    pins = shown[:, -decor.pins :]
    planted = decor.contacts
    assert planted.any() and (~planted).any()
    np.testing.assert_allclose(pins[planted][:, 1], 0.0)  # on the floor
    np.testing.assert_allclose(pins[~planted], points[:, decor.contact_points][~planted], atol=1e-5)  # folded
    s.set_keep_feet(False)
    assert presenter.decor(key, PALETTE.result).pins == 0


def test_ten_components_never_share_a_colour():
    def lab(rgb):
        c = np.where(
            np.asarray(rgb) > 0.04045, ((np.asarray(rgb) + 0.055) / 1.055) ** 2.4, np.asarray(rgb) / 12.92
        )
        xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ c
        f = np.cbrt(xyz / np.array([0.9505, 1.0, 1.089]))
        return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])

    colours = [component_colour(i) for i in range(10)] + [
        PALETTE.a,
        PALETTE.b,
        PALETTE.result,
        PALETTE.merged,
        PALETTE.sum,
    ]
    closest = min(np.linalg.norm(lab(p) - lab(q)) for p, q in itertools.combinations(colours, 2))
    assert closest > 25  # Delta E 1976: clearly different side by side
    assert len({component_colour(i) for i in range(16)}) == 16


def test_tiles_are_framed_again_when_their_clips_change_not_when_the_amount_does(presenter, fitted):
    s = presenter.session
    tokens = {k: presenter.frame_token(k) for k in presenter.keys()}
    s.set_amount(0.3)
    assert {k: presenter.frame_token(k) for k in presenter.keys()} == tokens
    s.open_clips(samples.sample_path("run"), samples.sample_path("oldwalk"))
    s.refit()
    changed = {k: presenter.frame_token(k) for k in presenter.keys() if k in tokens}
    assert all(changed[k] != tokens[k] for k in changed)


def test_names_for_files_and_warp_dofs_are_readable(presenter):
    s = presenter.session
    assert export_label(s, "a_gets_b") == "walk with sneak's style"
    assert export_label(s, "b_gets_a") == "sneak with walk's style"
    s.set_scale("a", 1, 3.0)
    assert export_label(s, "scaled_a_1") == "walk, component 2 x3"
    assert readable_dof("LeftLeg.Xrotation") == ("Legs", "left knee: rotate X")
    assert readable_dof("UpperArm_R.Zrotation") == ("Arms", "right shoulder: rotate Z")
    assert readable_dof("Hips.Yposition") == ("Hips", "hips: move Y")
    assert readable_dof("LeftFoot.y")[1] == "left ankle: up and down in the body's frame"


@pytest.mark.parametrize(
    "names, sides",
    [
        (["Hips", "LeftUpLeg", "RightUpLeg", "Spine"], ["centre", "left", "right", "centre"]),
        (["joint_Root", "UpperLeg_L", "LowerArm_R", "Chest"], ["centre", "left", "right", "centre"]),
        (
            ["Hips", "LHipJoint", "rhand", "lowerback", "LowerLeg_L"],
            ["centre", "left", "right", "centre", "left"],
        ),
    ],
)
def test_sides_are_read_from_every_rigs_names(names, sides):
    class Sk:
        pass

    sk = Sk()
    sk.names = names
    sk.parents = np.array([-1] + [0] * (len(names) - 1))
    sk.end_parents = np.zeros(0, dtype=int)
    assert Anatomy.of(sk).sides == sides


def test_the_report_is_in_plain_words_with_warnings_first_and_the_worst_joint():
    report = {
        "posture": {"base_to_style": 37.1, "result_to_style": 1.6, "ratio": 0.04},
        "foot_skating": {"base": 8.3, "result": 8.3},
        "bone_length": {"max_relative_error": 2.6e-14},
        "jerk": {"ratio": 1.05},
        "warnings": ["the left knee bends 40\u00b0 past both clips"],
        "worst_joint": "LeftLeg",
        "worst_joint_bend": 151.0,
        "worst_joint_inputs": 111.0,
        "notes": [],
    }
    html = report_html(report)
    lines = html.split("<br>")
    assert "40\u00b0 past both clips" in lines[0] and "color" in lines[0]  # highlighted, first
    assert "Posture 96 % closer to the style clip's" in html
    assert "-" not in lines[1]  # never "-66 % closer"
    assert "Worst joint: LeftLeg bends 151\u00b0 (the clips at most 111\u00b0)" in html
    away = report_html({"posture": {"ratio": 1.66}})
    assert "66 % further from" in away and "closer" not in away
    nested = report_html({"bends": {"joint": "RightForeArm", "degrees": 12.5, "bend": None}})
    assert "RightForeArm" in nested and "+12\u00b0" in nested or "+13\u00b0" in nested
    assert report_html(None) == "" and "Worst" not in report_html({"posture": {"ratio": 0.5}})
