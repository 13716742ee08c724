"""Foot pinning's blend length against knee pops, and a body mask against the legs.

For walk pairs of the Bandai-Namco clips (default transfer, feet kept) this prints the knees'
high-frequency energy in the result over the base's: the energy above 6 Hz (the transfer's
own low-pass cutoff, so whatever is there was added after it) of the knee bends (the angle
between thigh and shin), summed over both knees. Pinning blends each contact in and out over
a stretch of frames; a short blend turns the knee quickly where a pin starts and ends (a pop).
Rows for a 0.1 s blend (before issue 9) and the current one (``contacts.BLEND_SECONDS``).

The last table transfers with ``--mask upper`` and feet kept, and prints how far the legs'
local rotations are from the base's (degrees; "exact" where every joint outside the
mask has the base's rotations and translations to the bit).

Run from the project root::

    python benchmarks/bench_feet.py
"""

from __future__ import annotations

import sys

import numpy as np
from _harness import MOCAP, Table, print_table, sectioned
from scipy.signal import butter, sosfiltfilt

from stylecomp.core import contacts
from stylecomp.core.bends import bend_plan, joint_bends
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion

PAIRS = [
    ("walk_normal", "walk_old"),
    ("walk_normal", "walk_tired"),
    ("walk_proud", "walk_angry"),
    ("walk_old", "walk_normal"),
    ("run_normal", "run_old"),
]
HIGH_HZ = 6.0


def knee_energy(motion, plan, knees) -> float:
    """Energy above :data:`HIGH_HZ` of the knee bends (degrees squared, summed over frames)."""
    bends = joint_bends(motion, plan)[:, knees]
    sos = butter(4, HIGH_HZ / (0.5 * motion.fps), btype="highpass", output="sos")
    return float(np.sum(sosfiltfilt(sos, bends, axis=0) ** 2))


def _live(base, style, blend: float, **settings) -> LiveTransfer:
    live = LiveTransfer(decompose_pair(base, style), TransferSettings(**settings))
    if live.plan is not None and blend != contacts.BLEND_SECONDS:
        live.plan = contacts.plan_feet(
            live.contacts, base.frame_time, blend_seconds=blend, root=live.plan.root
        )
    return live


def tables() -> list[Table]:
    clips = {name: load_motion(MOCAP / f"bandai1_{name}_001.bvh") for pair in PAIRS for name in pair}
    blends = sorted({0.1, contacts.BLEND_SECONDS})

    def fill(t: Table) -> None:
        for a_name, b_name in PAIRS:
            base, style = clips[a_name], clips[b_name]
            plan = bend_plan(base)
            live0 = _live(base, style, contacts.BLEND_SECONDS)
            legs = live0.legs
            knees = [list(plan.joints).index(leg.knee) for leg in legs]
            ref = knee_energy(base, plan, knees)
            row = [f"{a_name} <- {b_name}"]
            for blend in blends:
                row.append(f"{knee_energy(_live(base, style, blend).evaluate(1.0), plan, knees) / ref:.2f}x")
            t.rows.append(row)

    knees = sectioned(
        "feet-blend",
        "Knees' energy above 6 Hz, result over base (Bandai, default transfer)",
        ["base <- style"] + [f"blend {b:g} s" for b in blends],
        fill,
    )

    def fill_mask(t: Table) -> None:
        for a_name, b_name in PAIRS[:3]:
            base, style = clips[a_name], clips[b_name]
            for feet in (True, False):
                live = _live(base, style, contacts.BLEND_SECONDS, mask=["upper"], keep_feet=feet)
                result = live.evaluate(1.0)
                legs = [j for leg in live.legs for j in (leg.hip, leg.knee, leg.ankle)]
                mine = live.base  # the decomposition's copy of the base clip
                exact = np.array_equal(
                    result.rotations[:, ~live.inside], mine.rotations[:, ~live.inside]
                ) and np.array_equal(result.translations[:, ~live.inside], mine.translations[:, ~live.inside])
                dots = np.abs(np.sum(result.rotations[:, legs] * mine.rotations[:, legs], axis=-1)).clip(0, 1)
                t.rows.append(
                    [
                        f"{a_name} <- {b_name}",
                        "kept" if feet else "not kept",
                        "0 (exact)" if exact else f"{np.degrees(2 * np.arccos(dots)).max():.3g}",
                    ]
                )

    mask = sectioned(
        "feet-mask",
        "--mask upper: the legs' largest rotation change against the base (degrees)",
        ["base <- style", "feet", "largest change"],
        fill_mask,
    )
    return [knees, mask]


def main() -> int:
    if not MOCAP.is_dir():
        print("no shared clips beside the project: nothing to measure")
        return 0
    for t in tables():
        print_table(t)
    return 0


if __name__ == "__main__":
    sys.exit(main())
