"""How far the default transfer folds joints past anything either clip does.

For every ordered pair of clips on one rig (each Bandai-Namco clip against every other, the
two CMU clips, the bundled samples, and the Bandai-Namco walks and runs on a rig with full
hands, ``benchmarks/_hands.py``) this runs the default transfer (``stylecomp transfer BASE
STYLE -o OUT``: points, five components, the suggested ones, feet kept) at amounts 0.25, 0.5,
0.75 and 1, and reports the worst joint: its largest bend (the angle between its bone and its
longest child bone) minus the largest bend that joint has in either input
(:func:`stylecomp.core.bends.bend_excess`). The target is at most 10 degrees at every amount
in [0, 1]; the 2x column shows the growth rule beyond 1 (at most 20 degrees at amount 2).

Run from the project root::

    python benchmarks/bench_joints.py               # every pair, one row each, and a summary
    python benchmarks/bench_joints.py --rig samples # one rig only (bandai, cmu, samples, hands)
    python benchmarks/bench_joints.py --rig cross   # styles from another rig, put onto the base's
    python benchmarks/bench_joints.py --summary     # the per-rig summary only

The shared clips are read from ``../shared/mocap`` beside the project; rigs whose files are
absent are skipped. ``cross`` is every pair of clips on different rigs among a walk and a run
(or what there is) of each rig, the style put onto the base's skeleton first as ``stylecomp
transfer`` does. On the hands rig a third table says whether the fingers take the style:
their mean curl in the base, the style and the result at amount 1, and the share of the way
from the base's to the style's that the result goes.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

import _hands
import numpy as np
from _harness import MOCAP, ROOT, Table, print_table, sectioned

from stylecomp.core.bends import bend_excess, bend_plan
from stylecomp.core.motion import Motion
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.solve import style_onto_base
from stylecomp.retarget.up import resolve_up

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


def rigs(only: str | None = None) -> dict[str, list[tuple[str, object]]]:
    """Clips by rig: name -> [(label, motion)] (``only`` skips making the hands rig's clips)."""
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
        hands = _hands.clips() if only in (None, "hands", "cross") else []
        if len(hands) >= 2 and only in (None, "hands"):
            out["hands"] = hands
        if only in (None, "cross"):
            out["cross"] = _cross_clips(out, hands)
    return out


def _cross_clips(rigs_: dict, hands: list) -> list[tuple[str, object]]:
    """A walk and a run (or what there is) of every rig, for the pairs across rigs."""
    chosen = {
        "bandai": ("walk_normal", "run_old", "walk_angry"),
        "cmu": ("131_01", "131_02"),
        "samples": ("oldwalk", "run", "sneak", "walk"),
    }
    out = []
    for rig, names in chosen.items():
        out += [(f"{rig}:{n}", m) for n, m in rigs_.get(rig, []) if n in names]
    out += [(f"hands:{n}", m) for n, m in hands if n in ("walk_old", "run_tired")]
    return out


def worst(base, style) -> tuple[dict, float, float, Motion]:
    """The worst excess over AMOUNTS (its report and amount), the excess at amount 2 and the
    result at amount 1. A style on another skeleton is put onto the base's first, as
    ``stylecomp transfer`` does (each clip's up axis found from its body)."""
    settings = TransferSettings()
    up = resolve_up("auto", base)
    if not base.skeleton.same_joints(style.skeleton):
        style, moved = style_onto_base(base, style, up, resolve_up("auto", style))
        if moved is not None:
            settings.keep_base = [n for n in moved.free if n in base.skeleton.names] or None
    decomp = decompose_pair(base, style, up=up)
    live = LiveTransfer(decomp, settings)
    plan = bend_plan(base)
    best, at, full = None, None, None
    for t in AMOUNTS:
        result = live.evaluate(t)
        ex = bend_excess(result, [base, style], plan=plan)
        if best is None or ex["degrees"] > best["degrees"]:
            best, at = ex, t
        if t == 1.0:
            full = result
    double = bend_excess(live.evaluate(2.0), [base, style], plan=plan)["degrees"]
    return best, at, double, full


def table(only: str | None = None, summary_only: bool = False) -> list[Table]:
    clips = rigs(only)
    per_rig: dict[str, list[float]] = {}
    doubles: dict[str, list[float]] = {}
    fingers = Table(
        "joints-fingers",
        "Do the fingers take the style? (hands rig, amount 1)",
        ["pair", "base curl (deg)", "style curl (deg)", "result curl (deg)", "share of the way"],
    )
    started = time.perf_counter()

    def fill(t: Table) -> None:
        for rig, members in clips.items():
            if only and rig != only:
                continue
            for (a_label, a), (b_label, b) in itertools.permutations(members, 2):
                if rig == "cross" and a.skeleton.same_joints(b.skeleton):
                    continue  # the pairs within a rig are the rig's own rows
                ex, at, double, full = worst(a, b)
                per_rig.setdefault(rig, []).append(ex["degrees"])
                doubles.setdefault(rig, []).append(double)
                if rig == "hands":
                    ca, cb, cr = (_hands.finger_curl(m) for m in (a, b, full))
                    if abs(cb - ca) >= 5.0:  # styles whose hands differ
                        fingers.rows.append(
                            [
                                f"{a_label} <- {b_label}",
                                f"{ca:.0f}",
                                f"{cb:.0f}",
                                f"{cr:.0f}",
                                f"{(cr - ca) / (cb - ca):.2f}",
                            ]
                        )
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
    if fingers.rows:
        shares = [float(r[-1]) for r in fingers.rows]
        fingers.notes.append(
            f"{len(shares)} pairs whose styles' hands differ by 5 degrees or more: share of the way "
            f"median {np.median(shares):.2f}, least {min(shares):.2f}."
        )
    if summary_only:
        return [summary]
    return [pairs, summary] + ([fingers] if fingers.rows else [])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", choices=("samples", "bandai", "cmu", "hands", "cross"), default=None)
    parser.add_argument("--summary", action="store_true", help="print the per-rig summary only")
    args = parser.parse_args(argv)
    for t in table(args.rig, args.summary):
        print_table(t)
    return 0


if __name__ == "__main__":
    sys.exit(main())
