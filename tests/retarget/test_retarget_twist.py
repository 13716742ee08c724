"""A retargeted clip turns its joints no faster than the source turns their counterparts.

Positions fix a bone's direction, not its twist about itself: the retargeting carries each
joint's rotation over from the source joint that orients the same bone, and the solve swings
from there. A CMU collar bone (zero-length from the chest, then to the upper arm) stands for
the Bandai-Namco chord from the chest through its collar to the upper arm. Carried by the
collar's rotation over that chord, the reference pointed the collar 137 degrees from where it
goes; on the angry walk, whose shoulders lift, the chest and collars then turned by up to 177
degrees between two frames, so a mesh skinned to an exported ``stylecomp retarget`` would have
spun its chest and upper arms.
"""

from __future__ import annotations

import numpy as np

from stylecomp.io.bvh import load_motion
from stylecomp.retarget.mapping import auto_map
from stylecomp.retarget.solve import retarget
from stylecomp.retarget.up import resolve_up


def largest_turns(motion) -> np.ndarray:
    """Each joint's largest change of local rotation between two frames, degrees (J,)."""
    q = motion.rotations
    dot = np.abs(np.einsum("fjc,fjc->fj", q[1:], q[:-1]))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0))).max(axis=0)


def retargeted(mocap_dir, source_name: str, target_name: str, frames: slice):
    source = load_motion(mocap_dir / source_name)[frames]
    target = load_motion(mocap_dir / target_name)
    sup, tup = resolve_up("auto", source), resolve_up("auto", target)
    return source, target, retarget(source, target, auto_map(target, source, tup, sup), sup, tup)


def test_joints_turn_between_frames_as_the_sources_do(mocap_dir):
    # frames 40-110 hold the three moments the chest used to spin (52, 57 and 99)
    source, target, result = retargeted(
        mocap_dir, "bandai1_walk_angry_001.bvh", "cmu_131_01.bvh", slice(40, 110)
    )
    got = largest_turns(result.motion)
    src = largest_turns(source)
    names, snames = target.skeleton.names, source.skeleton.names
    for j, name in enumerate(names):
        pair = result.mapping.pairs.get(name)
        if pair in snames:
            # a mapped joint: within a few degrees of its counterpart's largest turn
            assert got[j] <= src[snames.index(pair)] + 5.0, (name, got[j], pair, src[snames.index(pair)])
    # the joints with no counterpart (CMU's chest, collars, neck) turn no faster than the
    # source's whole upper body does
    bound = src[
        [snames.index(n) for n in ("Chest", "Shoulder_L", "Shoulder_R", "UpperArm_L", "UpperArm_R")]
    ].max()
    for name in ("Chest2", "LeftCollar", "RightCollar", "lowerneck"):
        assert got[names.index(name)] <= bound + 5.0, (name, got[names.index(name)], bound)
