"""How fast the transfer engine is: the editor's slider, a whole transfer, DTW by length.

Targets (two 300-frame clips unless said otherwise):

* a full transfer with post-processing (warp, eq. 5, filter, contacts, decode, mask, feet):
  under 150 ms; the paper (section 5, 2006 hardware) reconstructs in less than 2 s;
* re-evaluation after an amount change (``LiveTransfer.evaluate``): under 16 ms;
* DTW by clip length (300 to 72,000 frames against 10 % longer): 72,000 in bounded memory.

Run from the project root::

    python benchmarks/bench_engine.py              # median of 9 runs (fewer for the slow cases)
    python benchmarks/bench_engine.py --repeat 21
    python benchmarks/bench_engine.py --stages     # where a re-evaluation's time goes

Each row gives the median [fastest-slowest] in milliseconds and the median CPU time. The DTW
rows also give the peak memory traced by ``tracemalloc`` during one run. The clips are the
real ones in ``../shared/mocap`` (Bandai-Namco walk proud and old, cut to 300 and 285 frames;
CMU 131_01 and 131_02 cut to 300 frames at 120 fps), or the bundled samples when those are
absent. ``stylecomp transfer`` as a process is in ``bench_startup.py``, the 72,000-frame
transfer in ``bench_long.py``.
"""

from __future__ import annotations

import argparse
import sys
import tracemalloc

import numpy as np
from _harness import MOCAP, Stat, Table, measure, print_table, sectioned

from stylecomp.core.dtw import dof_signal, dtw_path, warp_features
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion
from stylecomp.samples import generate

FRAMES = 300
COLUMNS = ["clips", "what", "median ms [range]", "CPU ms", "target", "verdict"]


def pairs() -> list[tuple[str, object, object]]:
    if not MOCAP.is_dir():
        return [("samples walk+sneak", generate("walk"), generate("sneak"))]
    proud = load_motion(MOCAP / "bandai1_walk_proud_001.bvh")[:FRAMES]
    old = load_motion(MOCAP / "bandai1_walk_old_001.bvh")[:FRAMES]
    cmu1 = load_motion(MOCAP / "cmu_131_01.bvh")[:FRAMES]
    cmu2 = load_motion(MOCAP / "cmu_131_02.bvh")[:FRAMES]
    return [
        (f"Bandai proud {proud.num_frames} + old {old.num_frames}", proud, old),
        (f"CMU 131_01 {cmu1.num_frames} + 131_02 {cmu2.num_frames}", cmu1, cmu2),
    ]


def _row(label: str, what: str, timing, target_ms: float | None, target: str = "") -> list[str]:
    verdict = ""
    if target_ms is not None:
        verdict = "met" if timing.wall.median * 1e3 < target_ms else "missed"
        target = target or f"< {target_ms:g} ms"
    return [label, what, timing.wall.ms(), f"{timing.cpu.median * 1e3:.1f}", target, verdict]


def transfer_table(repeat: int) -> Table:
    def body(t: Table) -> None:
        for label, a, b in pairs():
            decomp = decompose_pair(a, b)
            live = LiveTransfer(decomp, TransferSettings())
            amounts = iter(np.tile(np.linspace(0.1, 1.5, 8), 1000))
            t.rows.append(
                _row(
                    label,
                    "decomposition (k = 5, grown where it covers too little)",
                    measure(lambda: decompose_pair(a, b), repeat),
                    5000.0,
                    "paper: < 5 s",
                )
            )
            t.rows.append(
                _row(
                    label,
                    "full transfer: LiveTransfer + evaluate",
                    measure(lambda: LiveTransfer(decomp, TransferSettings()).evaluate(1.0), repeat),
                    150.0,
                )
            )
            t.rows.append(
                _row(
                    label,
                    "re-evaluate at a new amount",
                    measure(lambda: live.evaluate(next(amounts)), 3 * repeat),
                    16.0,
                )
            )
            t.rows.append(
                _row(label, "result with quality report", measure(lambda: live.result(0.8), repeat), None)
            )
        t.notes.append("The paper reconstructs (its transfer) in less than 2 s on 2006 hardware.")

    return sectioned("engine", "Transfer and re-evaluation (2 x 300 frames)", COLUMNS, body)


STAGES = ("guide", "decode", "feet", "bends")


def stages_table(repeat: int) -> Table:
    """The re-evaluation's stages as the pipeline times them (``result().report["timings_ms"]``:
    the joint guide's rotations, decoding (the legs' reach, positions to rotations, the root
    motion), pinning the feet, easing and swivelling the bends), the fastest and the median
    of ``repeat`` evaluations at new amounts. On a machine whose speed varies, the fastest says
    what each stage costs."""

    def body(t: Table) -> None:
        for label, a, b in pairs():
            live = LiveTransfer(decompose_pair(a, b), TransferSettings())
            runs = [live.result(float(x)).report["timings_ms"] for x in np.linspace(0.1, 1.5, repeat)]
            cells = []
            for stage in (*STAGES, "evaluate"):
                values = Stat([r[stage] for r in runs])
                cells.append(f"{values.low:.2f} ({values.median:.2f})")
            t.rows.append([label, *cells])
        t.notes.append(
            "Fastest (median) ms; evaluate is the whole re-evaluation, the four stages and the rest."
        )

    return sectioned(
        "engine_stages",
        f"Where a re-evaluation's time goes ({repeat} amounts, 2 x 300 frames)",
        ["clips", *STAGES, "evaluate"],
        body,
    )


def gait_signal(n: int, stretch: float) -> tuple[np.ndarray, np.ndarray]:
    """A real gait's auto-DOF features tiled to ``n`` frames, played ``stretch`` times slower."""
    clip = load_motion(MOCAP / "bandai1_walk_normal_001.bvh") if MOCAP.is_dir() else generate("walk")
    _, signal = dof_signal(clip, "auto")
    length = int(n * stretch)
    # Varying tempo: the style clip's clock runs 1 +- 20 % around its mean speed.
    clock = np.linspace(0, n - 1, length) + 0.2 * n / (8 * np.pi) * np.sin(np.linspace(0, 8 * np.pi, length))
    clock = np.clip(clock, 0, n - 1)
    tiled = np.tile(signal, n // len(signal) + 2)[:n]
    style = np.interp(clock, np.arange(n), tiled)
    return warp_features(tiled, "base", "auto"), warp_features(style, "style", "auto")


def dtw_table(repeat: int, lengths: tuple[int, ...]) -> Table:
    def body(t: Table) -> None:
        for n in lengths:
            x, y = gait_signal(n, 1.1)
            runs = repeat if n < 10_000 else max(3, repeat // 3)
            timing = measure(lambda: dtw_path(x, y), runs)
            tracemalloc.start()
            dtw_path(x, y)
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            full = n * len(y)  # cells of the whole cost matrix
            t.rows.append(
                [
                    f"{n:,} x {len(y):,}",
                    timing.wall.ms(),
                    f"{timing.cpu.median * 1e3:.1f}",
                    f"{peak / 1e6:.1f}",
                    f"{full * 8 / 1e9:.3g}",
                ]
            )
        t.notes.append(
            "The full cost matrix column is what an O(N M) float64 solver would hold; the solver "
            "stays within a band and coarse-to-fine windows (docs/engine.md)."
        )

    return sectioned(
        "dtw",
        "DTW by clip length (auto DOF features of a tiled real walk, 10 % longer style)",
        ["frames", "median ms [range]", "CPU ms", "peak traced MB", "full matrix GB"],
        body,
    )


def tables(repeat: int = 9, quick: bool = False) -> list[Table]:
    lengths = (300, 3_000, 12_000) if quick else (300, 3_000, 12_000, 72_000)
    return [transfer_table(repeat), dtw_table(repeat, lengths)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9, help="runs per measurement (default 9)")
    parser.add_argument("--quick", action="store_true", help="DTW up to 12,000 frames only")
    parser.add_argument("--stages", action="store_true", help="only the re-evaluation's stages (31 amounts)")
    args = parser.parse_args()
    for table in [stages_table(31)] if args.stages else tables(args.repeat, args.quick):
        print_table(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
