"""How a retargeted clip turns its joints: the fastest turn of each joint between two frames,
against the source's.

Run from the project root::

    python benchmarks/bench_retarget.py

Every ordered pair of clips on different rigs among a walk and a run of each rig (the pairs
of ``bench_joints.py --rig cross``): the source is put onto the target's skeleton with
``stylecomp.retarget.solve.retarget``, each clip's up axis found from its body. Positions fix
a bone's direction, not its twist about itself, so a retargeting can be exact in every bone's
direction and still spin a bone about itself between two frames: a mesh skinned to the
exported clip would then twist. Columns: for the mapped joints, the largest of (the joint's
fastest turn between two frames minus its counterpart's fastest turn), with the joint; for
the joints with no counterpart that turn with their chain (a collar, an extra spine joint),
their fastest turn minus the fastest turn of any source joint that has a counterpart.
Target: within 5 degrees of the source's.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

import _hands
import bench_joints
import numpy as np
from _harness import print_table, sectioned

from stylecomp.retarget.mapping import auto_map
from stylecomp.retarget.solve import retarget
from stylecomp.retarget.up import resolve_up

TARGET_DEG = 5.0


def largest_turns(motion) -> np.ndarray:
    """Each joint's largest change of local rotation between two frames, degrees (J,)."""
    q = motion.rotations
    dot = np.abs(np.einsum("fjc,fjc->fj", q[1:], q[:-1]))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0))).max(axis=0)


def measure(source, target) -> tuple[tuple[str, float], tuple[str, float]]:
    """The worst mapped and unmapped joint turns, past the source's (joint, degrees)."""
    sup, tup = resolve_up("auto", source), resolve_up("auto", target)
    result = retarget(source, target, auto_map(target, source, tup, sup), sup, tup)
    got, src = largest_turns(result.motion), largest_turns(source)
    names, snames = target.skeleton.names, source.skeleton.names
    mapped, unmapped = ("-", -np.inf), ("-", -np.inf)
    counterparts = [snames.index(p) for p in result.mapping.pairs.values() if p in snames]
    # Joints with no counterpart turn with their chain: bound by the fastest mapped joint (not
    # by every source joint: CMU's own clips flip a finger joint by 180 degrees between frames).
    bound = src[counterparts].max() if counterparts else 0.0
    for j, name in enumerate(names):
        pair = result.mapping.pairs.get(name)
        if pair in snames:
            excess = got[j] - src[snames.index(pair)]
            if excess > mapped[1]:
                mapped = (name, excess)
        elif name in result.shared:
            excess = got[j] - bound
            if excess > unmapped[1]:
                unmapped = (name, excess)
    return mapped, unmapped


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    clips = bench_joints._cross_clips(
        bench_joints.rigs("bandai"), _hands.clips()
    )  # the samples', Bandai-Namco's and CMU's rigs, and the hands rig
    started = time.perf_counter()
    worst = []

    def fill(t) -> None:
        for (a_label, a), (b_label, b) in itertools.permutations(clips, 2):
            if a.skeleton.same_joints(b.skeleton):
                continue
            mapped, unmapped = measure(b, a)
            over = max(mapped[1], unmapped[1])
            worst.append(over)
            t.rows.append(
                [
                    f"{b_label} -> {a_label}",
                    f"{mapped[0]} {mapped[1]:+.1f}",
                    "-" if unmapped[0] == "-" else f"{unmapped[0]} {unmapped[1]:+.1f}",
                    "met" if over <= TARGET_DEG else "missed",
                ]
            )

    table = sectioned(
        "retarget-turns",
        "Joints' fastest turn between frames, retargeted against the source's",
        [
            "source -> target rig",
            "mapped joint, past its counterpart (deg)",
            "no counterpart, past the source's fastest (deg)",
            "verdict",
        ],
        fill,
    )
    if worst:
        table.notes.append(
            f"{len(worst)} pairs in {time.perf_counter() - started:.0f} s; "
            f"worst {max(worst):+.1f} deg, {sum(w > TARGET_DEG for w in worst)} over {TARGET_DEG:g}."
        )
    print_table(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
