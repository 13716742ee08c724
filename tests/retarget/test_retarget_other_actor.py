"""A style clip from another actor on the studio's rig: the same joints, other bones.

Decomposed with the base as they were, the two clips' difference in proportions passed for
style: a style actor with 12 % longer legs put the base's feet lower under its hips, and on
the Bandai-Namco walks the foot timing fell to r 0.73 (0.33 at worst) and the style was named
in 55 % of the pairs instead of 85 %. The style is now put onto the base's proportions first,
as a clip on another rig is.

* One actor's takes are never retargeted (every shared rig, every pair of its clips).
* Another actor's (bones scaled, all or some) are, and the command line says so.
* The transfer from another actor's take is the one-actor transfer, nearly: the same
  components, the feet's timing kept, the posture within a small distance.
"""

from __future__ import annotations

import itertools
import subprocess
import sys

import numpy as np
import pytest
from retarget_rigs import other_actor

from stylecomp.core.kinematics import world_positions
from stylecomp.core.motion import Motion
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.report import posture
from stylecomp.core.trajectory import body_height
from stylecomp.io.bvh import load_motion, save_motion
from stylecomp.retarget.solve import proportions_differ, style_onto_base


def _rigs(mocap_dir, sample_dir) -> dict[str, list[Motion]]:
    return {
        "bandai": [load_motion(p) for p in sorted(mocap_dir.glob("bandai1_*.bvh"))],
        "cmu": [load_motion(p) for p in sorted(mocap_dir.glob("cmu_*.bvh"))],
        "samples": [load_motion(p) for p in sorted(sample_dir.glob("*.bvh"))],
    }


def test_one_actors_takes_are_one_body(mocap_dir, sample_dir):
    for rig, clips in _rigs(mocap_dir, sample_dir).items():
        assert len(clips) >= 2, rig
        for a, b in itertools.permutations(clips, 2):
            assert proportions_differ(a, b) is None, rig
            same, retargeted = style_onto_base(a, b)
            assert same is b and retargeted is None, rig


@pytest.mark.parametrize(
    "legs, rest, joint",
    [(1.12, 1.04, "Foot"), (1.1, 1.1, None), (1.0, 0.97, None), (1.03, 1.0, "Leg")],
    ids=["longer legs", "taller", "smaller above the legs", "legs 3 % longer"],
)
def test_another_actor_is_put_onto_the_bases_proportions(mocap_dir, legs, rest, joint):
    base = load_motion(mocap_dir / "bandai1_walk_normal_001.bvh")
    style = other_actor(load_motion(mocap_dir / "bandai1_walk_old_001.bvh"), legs, rest)
    differ = proportions_differ(base, style)
    assert differ is not None
    if joint is not None:
        assert joint in differ[0]
    moved, retargeted = style_onto_base(base, style)
    assert retargeted is not None
    assert any("other bone lengths" in n for n in retargeted.notes)
    # on the base's skeleton, its bones' lengths exactly, the style's frames
    assert moved.skeleton is base.skeleton and moved.num_frames == style.num_frames
    bones = np.arange(2, base.skeleton.num_joints)  # below Bandai-Namco's ground node and hips
    lengths = np.linalg.norm(
        world_positions(moved)[:, bones] - world_positions(moved)[:, base.skeleton.parents[bones]], axis=-1
    )
    want = np.linalg.norm(base.skeleton.offsets[bones], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(want, lengths.shape), atol=1e-6 * body_height(base))


def test_the_transfer_from_another_actor_is_the_one_actor_transfer(mocap_dir):
    base = load_motion(mocap_dir / "bandai1_walk_normal_001.bvh")
    style = load_motion(mocap_dir / "bandai1_walk_old_001.bvh")
    one = LiveTransfer(decompose_pair(base, style), TransferSettings()).result()
    moved, _ = style_onto_base(base, other_actor(style))
    two = LiveTransfer(decompose_pair(base, moved), TransferSettings()).result()
    assert [c["index"] for c in one.report["components"]] == [c["index"] for c in two.report["components"]]
    height = body_height(base)
    # the posture the style gives (mean pose) within 1 % of the body's height of the one-actor one
    assert np.abs(posture(one.motion) - posture(two.motion)).max() < 0.01 * height
    # the feet step when the base's do
    feet = [base.skeleton.index(n) for n in ("Foot_L", "Foot_R")]
    for a, b in ((world_positions(base), world_positions(two.motion)),):
        r = [np.corrcoef(a[:, f, 1], b[:, f, 1])[0, 1] for f in feet]
        assert min(r) > 0.95


def test_cli_says_the_style_was_put_onto_the_bases_proportions(mocap_dir, tmp_path):
    style = tmp_path / "old_other_actor.bvh"
    save_motion(style, other_actor(load_motion(mocap_dir / "bandai1_walk_old_001.bvh")))
    out = tmp_path / "out.bvh"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "stylecomp",
            "transfer",
            str(mocap_dir / "bandai1_walk_normal_001.bvh"),
            str(style),
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "other bone lengths" in done.stdout
    assert "put onto the base's proportions" in done.stdout
    assert load_motion(out).skeleton.same_joints(
        load_motion(mocap_dir / "bandai1_walk_normal_001.bvh").skeleton
    )
