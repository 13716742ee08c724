"""How far the default transfer folds joints past anything either clip does.

For every ordered pair of clips on one rig (each Bandai-Namco clip against every other, the
two CMU clips, the bundled samples) this runs the default transfer (``stylecomp transfer BASE
STYLE -o OUT``: points, five components, the suggested ones, feet kept) at amounts 0.25, 0.5,
0.75 and 1, and reports the worst joint: its largest bend (the angle between its bone and its
longest child bone) minus the largest bend that joint has in either input
(:func:`stylecomp.core.bends.bend_excess`). The target is at most 10 degrees at every amount
in [0, 1]; the 2x column shows the growth rule beyond 1 (at most 20 degrees at amount 2).

Run from the project root::

    python benchmarks/bench_joints.py               # every pair, one row each, and a summary
    python benchmarks/bench_joints.py --rig samples # one rig only (bandai, cmu, samples)
    python benchmarks/bench_joints.py --summary     # the per-rig summary only

The shared clips are read from ``../shared/mocap`` beside the project; rigs whose files are
absent are skipped.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

import numpy as np
from _harness import MOCAP, ROOT, Table, print_table, sectioned

from stylecomp.core.bends import bend_excess, bend_plan
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion

AMOUNTS = (0.25, 0.5, 0.75, 1.0)
TARGET_DEG = 10.0
COLUMNS = [
    "rig",
    "base <- style",
    "worst joint (amount <= 1)",
    "past inputs (deg)",
    "at amount",
    "amount 2 (deg)",
    "verdict",
]


def rigs() -> dict[str, list[tuple[str, object]]]:
    """Clips by rig: name -> [(label, motion)]."""
    out: dict[str, list[tuple[str, object]]] = {}
    samples = sorted((ROOT / "data" / "samples").glob("*.bvh"))
    if samples:
        out["samples"] = [(p.stem, load_motion(p)) for p in samples]
    if MOCAP.is_dir():
        bandai = sorted(MOCAP.glob("bandai1_*.bvh"))
        if bandai:
            out["bandai"] = [
                (p.stem.removeprefix("bandai1_").removesuffix("_001"), load_motion(p)) for p in bandai
            ]
        cmu = sorted(MOCAP.glob("cmu_*.bvh"))
        if len(cmu) >= 2:
            out["cmu"] = [(p.stem.removeprefix("cmu_"), load_motion(p)) for p in cmu]
    return out


def worst(base, style) -> tuple[dict, float, float]:
    """The worst excess over AMOUNTS (its report and amount) and the excess at amount 2."""
    decomp = decompose_pair(base, style)
    live = LiveTransfer(decomp, TransferSettings())
    plan = bend_plan(base)
    best, at = None, None
    for t in AMOUNTS:
        ex = bend_excess(live.evaluate(t), [base, style], plan=plan)
        if best is None or ex["degrees"] > best["degrees"]:
            best, at = ex, t
    double = bend_excess(live.evaluate(2.0), [base, style], plan=plan)["degrees"]
    return best, at, double


def table(only: str | None = None, summary_only: bool = False) -> list[Table]:
    clips = rigs()
    per_rig: dict[str, list[float]] = {}
    doubles: dict[str, list[float]] = {}
    started = time.perf_counter()

    def fill(t: Table) -> None:
        for rig, members in clips.items():
            if only and rig != only:
                continue
            for (a_label, a), (b_label, b) in itertools.permutations(members, 2):
                ex, at, double = worst(a, b)
                per_rig.setdefault(rig, []).append(ex["degrees"])
                doubles.setdefault(rig, []).append(double)
                if summary_only:
                    continue
                verdict = "met" if ex["degrees"] <= TARGET_DEG else "missed"
                t.rows.append(
                    [
                        rig,
                        f"{a_label} <- {b_label}",
                        f"{ex['joint']} {ex['bend']:.0f} (inputs {ex['inputs_largest']:.0f})",
                        f"{ex['degrees']:+.1f}",
                        f"{at:g}",
                        f"{double:+.1f}",
                        verdict,
                    ]
                )

    pairs = sectioned(
        "joints", "Worst joint past the inputs, default transfer, every same-rig pair", COLUMNS, fill
    )
    summary = Table(
        "joints-summary",
        "Per rig",
        ["rig", "pairs", "worst (deg)", "median (deg)", "pairs over 10 deg", "worst at amount 2 (deg)"],
    )
    for rig, values in per_rig.items():
        v = np.array(values)
        summary.rows.append(
            [
                rig,
                len(v),
                f"{v.max():+.1f}",
                f"{np.median(v):+.1f}",
                int(np.sum(v > TARGET_DEG)),
                f"{max(doubles[rig]):+.1f}",
            ]
        )
    summary.notes.append(
        f"{sum(len(v) for v in per_rig.values())} pairs in {time.perf_counter() - started:.0f} s."
    )
    return [summary] if summary_only else [pairs, summary]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", choices=("samples", "bandai", "cmu"), default=None)
    parser.add_argument("--summary", action="store_true", help="print the per-rig summary only")
    args = parser.parse_args(argv)
    for t in table(args.rig, args.summary):
        print_table(t)
    return 0


if __name__ == "__main__":
    sys.exit(main())
