"""A pelvis the base holds rigid stays rigid (``joints.fixed_joints``).

CMU's skeleton has a zero-length joint between the hips' centre and each hip (``LHipJoint``,
``RHipJoint``) whose rotation only orients the pelvis bone; the captures never turn it. Solved
from positions, a style put onto that skeleton from another rig turned them by 20-30 degrees,
an amount of 2 doubled it, and a planted hip or knee folded up to 27 degrees past both clips
(the growth rule allows 20 at amount 2). The result now keeps the base's rotation there, and
only there: the collars and palms, zero-length too, still take a style's shrug and hands.
"""

from __future__ import annotations

import numpy as np

from stylecomp.core.joints import fixed_joints
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.core.postprocess import subtree
from stylecomp.core.trajectory import find_translation_joint
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.solve import style_onto_base
from stylecomp.retarget.up import resolve_up


def _guided(motion):
    joint = find_translation_joint(motion)
    guided = subtree(motion.skeleton, joint)
    guided[joint] = False
    return guided, joint


def test_only_the_pelvis_zero_length_joints_are_fixed(mocap_dir):
    base = load_motion(mocap_dir / "cmu_131_01.bvh")
    guided, joint = _guided(base)
    fixed = fixed_joints(base, guided, joint)
    assert [base.skeleton.names[j] for j in np.flatnonzero(fixed)] == ["LHipJoint", "RHipJoint"]


def test_a_joint_the_base_turns_is_not_fixed(mocap_dir):
    base = load_motion(mocap_dir / "cmu_131_01.bvh")
    j = base.skeleton.index("LHipJoint")
    rotations = base.rotations.copy()
    rotations[1:, j] = [0.0, np.sin(0.05), 0.0, np.cos(0.05)]  # turned a little after frame 0
    turned = base.with_arrays(rotations=rotations)
    guided, joint = _guided(turned)
    assert not fixed_joints(turned, guided, joint)[j]


def test_a_style_from_another_rig_keeps_the_base_pelvis_at_amount_two(mocap_dir, sample_dir):
    base = load_motion(mocap_dir / "cmu_131_01.bvh")
    style = load_motion(sample_dir / "sneak.bvh")
    style, moved = style_onto_base(base, style, resolve_up("auto", base), resolve_up("auto", style))
    keep = [n for n in moved.free if n in base.skeleton.names] or None
    live = LiveTransfer(decompose_pair(base, style), TransferSettings(keep_base=keep))
    for amount in (1.0, 2.0):
        result = live.result(amount)
        for name in ("LHipJoint", "RHipJoint"):
            j = base.skeleton.index(name)
            # q and -q are the same turn
            dots = np.abs(np.einsum("fc,fc->f", result.motion.rotations[:, j], base.rotations[:, j]))
            assert np.all(dots > 1.0 - 1e-9), (amount, name)
    bends = live.result(2.0).report["joint_bends"]
    # at most twice the 10 degrees allowed at amount 1 (25.6 past with the pelvis solved)
    assert bends["degrees"] <= 20.0, (bends["joint"], bends["degrees"])
