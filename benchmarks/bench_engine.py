"""How fast the transfer engine is: the editor's slider, a whole transfer, DTW, the CLI.

Targets (two 300-frame clips unless said otherwise):

* a full transfer with post-processing (warp, eq. 5, filter, contacts, decode, mask, feet):
  under 150 ms;
* re-evaluation after an amount change (``LiveTransfer.evaluate``): under 16 ms;
* DTW by clip length (300, 3,000 and 72,000 frames against 10 % longer): 300 in a few ms,
  72,000 in under 2 s and 500 MB;
* ``stylecomp transfer`` on the Bandai walk pair as a process, interpreter start included:
  under 1.5 s.

Run from the project root::

    python benchmarks/bench_engine.py              # median of 9 runs (5 for the slow cases)
    python benchmarks/bench_engine.py --repeat 21

Each row gives the median and the spread (fastest to slowest run) in milliseconds. The DTW
rows also give the peak memory traced by ``tracemalloc`` during one run. The clips are the real
ones in ``../shared/mocap`` (Bandai-Namco walk proud and old, cut to 300 and 285 frames; CMU
131_01 and 131_02 cut to 300 frames at 120 fps), or the bundled samples when those are absent.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT))

from stylecomp.core.dtw import dof_signal, dtw_path, warp_features  # noqa: E402
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair  # noqa: E402
from stylecomp.core.samples import generate  # noqa: E402
from stylecomp.io.bvh import load_motion  # noqa: E402

FRAMES = 300


def pairs() -> list[tuple[str, object, object]]:
    if not MOCAP.is_dir():
        return [("samples walk+sneak", generate("walk"), generate("sneak"))]
    proud = load_motion(MOCAP / "bandai1_walk_proud_001.bvh")[:FRAMES]
    old = load_motion(MOCAP / "bandai1_walk_old_001.bvh")[:FRAMES]
    cmu1 = load_motion(MOCAP / "cmu_131_01.bvh")[:FRAMES]
    cmu2 = load_motion(MOCAP / "cmu_131_02.bvh")[:FRAMES]
    return [(f"Bandai proud {proud.num_frames} + old {old.num_frames}", proud, old),
            (f"CMU 131_01 {cmu1.num_frames} + 131_02 {cmu2.num_frames}", cmu1, cmu2)]


def timed(fn, repeat: int) -> tuple[float, float, float]:
    """(median, fastest, slowest) wall time of ``fn`` in ms, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(1e3 * (time.perf_counter() - start))
    return statistics.median(times), min(times), max(times)


def row(label: str, what: str, stats: tuple[float, float, float], target: str, extra: str = "") -> str:
    median, lo, hi = stats
    return f"| {label} | {what} | {median:.1f} | {lo:.1f} - {hi:.1f} | {target} | {extra} |"


def bench_transfer(repeat: int) -> list[str]:
    out = []
    for label, a, b in pairs():
        decomp = decompose_pair(a, b)
        live = LiveTransfer(decomp, TransferSettings())
        amounts = iter(np.tile(np.linspace(0.1, 1.5, 8), 1000))
        out.append(row(label, "decomposition (k = 5)", timed(lambda: decompose_pair(a, b), repeat), "-"))
        out.append(row(label, "transfer: LiveTransfer + evaluate", timed(
            lambda: LiveTransfer(decomp, TransferSettings()).evaluate(1.0), repeat), "< 150"))
        out.append(row(label, "re-evaluate at a new amount", timed(
            lambda: live.evaluate(next(amounts)), 3 * repeat), "< 16"))
        out.append(row(label, "result with quality report", timed(lambda: live.result(0.8), repeat), "-"))
    return out


def gait_signal(n: int, stretch: float) -> np.ndarray:
    """A real gait's auto-DOF features tiled to ``n`` frames, played ``stretch`` times slower."""
    if MOCAP.is_dir():
        clip = load_motion(MOCAP / "bandai1_walk_normal_001.bvh")
        _, signal = dof_signal(clip, "auto")
    else:
        _, signal = dof_signal(generate("walk"), "auto")
    length = int(n * stretch)
    # Varying tempo: the style clip's clock runs 1 +- 20 % around its mean speed.
    clock = np.linspace(0, n - 1, length) + 0.2 * n / (8 * np.pi) * np.sin(np.linspace(0, 8 * np.pi, length))
    clock = np.clip(clock, 0, n - 1)
    tiled = np.tile(signal, n // len(signal) + 2)[:n]
    style = np.interp(clock, np.arange(n), tiled)
    return warp_features(tiled, "base", "auto"), warp_features(style, "style", "auto")


def bench_dtw(repeat: int) -> list[str]:
    out = []
    for n, target in ((300, "a few ms"), (3_000, "-"), (72_000, "< 2000, < 500 MB")):
        x, y = gait_signal(n, 1.1)
        runs = repeat if n < 10_000 else max(3, repeat // 2)
        stats = timed(lambda: dtw_path(x, y), runs)
        tracemalloc.start()
        dtw_path(x, y)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        out.append(row(f"DTW {n:,} x {len(y):,}", "dtw_path (auto DOF features)", stats, target,
                       f"peak {peak / 1e6:.0f} MB"))
    return out


def bench_cli(repeat: int) -> list[str]:
    if not MOCAP.is_dir():
        return []
    base, style = MOCAP / "bandai1_walk_normal_001.bvh", MOCAP / "bandai1_walk_old_001.bvh"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.bvh"
        command = [sys.executable, "-m", "stylecomp", "transfer", str(base), str(style), "-o", str(out)]

        def run():
            subprocess.run(command, check=True, capture_output=True, cwd=ROOT)

        stats = timed(run, max(3, repeat // 2))
    return [row("Bandai walk normal 195 + old 285", "`stylecomp transfer` as a process", stats, "< 1500")]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9, help="runs per measurement (default 9)")
    args = parser.parse_args()
    print("| clips | what | median ms | spread ms | target ms | |")
    print("| --- | --- | ---: | ---: | --- | --- |")
    for line in bench_transfer(args.repeat) + bench_dtw(args.repeat) + bench_cli(args.repeat):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
