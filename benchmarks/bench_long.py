"""Two 10-minute takes at 120 fps (72,000 frames each): decompose, warp, transfer, report.

Targets on the 2-core development machine: the whole transfer under 10 s and the process's
peak memory under 2 GB.

Run from the project root::

    python benchmarks/bench_long.py                # 72,000 frames, 3 runs
    python benchmarks/bench_long.py --frames 12000 --runs 3

The takes are the CMU 131 clips (131_01 as the base, 131_02 as the style, both 120 fps)
repeated with each repeat's tempo, amplitude and heading perturbed (``tests/long_takes.py``),
so the time warp has real work. They are built once and pickled; every run is then a fresh
process that loads them and calls :func:`stylecomp.core.pipeline.transfer` (decomposition with
k = 5, the warp on the auto DOF, eq. 5, the low-pass filter, decoding with inverse kinematics,
foot pinning and the quality report). ``peak RSS`` is the process's high-water mark
(``resource.getrusage``), the loaded takes (two 72,000-frame motions, about 250 MB) and the
interpreter included; ``inputs RSS`` is the mark before the transfer starts.

The second row set runs the same with ``NUMPY_MADVISE_HUGEPAGE=0``: numpy marks large arrays
for transparent huge pages, and on a kernel whose huge-page defrag policy is ``madvise`` with
no free huge pages, faulting such an array in stalls on compaction (numpy issue 31590).
The last rows time reading and writing one take as a BVH file.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _harness import MOCAP, ROOT, Stat, Table, print_table, sectioned

STAGES = ("decompose", "warp", "delta", "filter", "contacts", "decode", "feet", "report")

RUNNER = r"""
import json, pickle, resource, sys, time
from stylecomp.core.pipeline import transfer
with open(sys.argv[1], "rb") as f:
    base, style = pickle.load(f)
inputs = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t, c = time.perf_counter(), time.process_time()
result = transfer(base, style)
wall, cpu = time.perf_counter() - t, time.process_time() - c
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"wall": wall, "cpu": cpu, "peak_kb": peak, "inputs_kb": inputs,
                  "timings_ms": result.report["timings_ms"], "frames": result.motion.num_frames}))
"""


def build_takes(frames: int, path: Path) -> tuple[int, int]:
    """Pickle the two takes to ``path``; their frame counts."""
    sys.path.insert(0, str(ROOT / "tests"))
    from long_takes import long_take

    from stylecomp.io.bvh import load_motion

    base = long_take(load_motion(MOCAP / "cmu_131_01.bvh"), frames, seed=1)
    style = long_take(load_motion(MOCAP / "cmu_131_02.bvh"), frames, seed=2)
    with open(path, "wb") as f:
        pickle.dump((base, style), f, protocol=pickle.HIGHEST_PROTOCOL)
    return base.num_frames, style.num_frames


def run_once(takes: Path, env: dict | None = None) -> dict:
    run = subprocess.run(
        [sys.executable, "-c", RUNNER, str(takes)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        timeout=600,
    )
    if run.returncode != 0:
        raise RuntimeError(f"long transfer failed: {run.stderr.strip().splitlines()[-1:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def _rows(label: str, runs: list[dict], target_s: float) -> list[list[str]]:
    wall = Stat([r["wall"] for r in runs])
    cpu = Stat([r["cpu"] for r in runs])
    peak = Stat([r["peak_kb"] / 1e3 for r in runs])
    inputs = Stat([r["inputs_kb"] / 1e3 for r in runs])
    stages = ", ".join(
        f"{s} {Stat([r['timings_ms'].get(s, 0.0) / 1e3 for r in runs]).median:.2f}" for s in STAGES
    )
    verdict = (
        ("met" if wall.median < target_s else "missed") + " / " + ("met" if peak.high < 2000 else "missed")
    )
    return [
        [
            label,
            wall.s(),
            f"{cpu.median:.2f}",
            f"{peak.median:.0f} [{peak.low:.0f}-{peak.high:.0f}]",
            f"{inputs.median:.0f}",
            stages,
            verdict,
        ]
    ]


def io_rows(takes: Path) -> list[list[str]]:
    """Reading and writing the base take as BVH (one run each)."""
    from stylecomp.io.bvh import load_motion, save_motion

    with open(takes, "rb") as f:
        base, _ = pickle.load(f)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "take.bvh"
        start = time.perf_counter()
        save_motion(path, base)
        write = time.perf_counter() - start
        size = path.stat().st_size / 1e6
        start = time.perf_counter()
        load_motion(path)
        read = time.perf_counter() - start
    return [
        [f"write the base take as BVH ({size:.0f} MB)", f"{write:.2f}", "", "", "", "", ""],
        ["read it back (read_bvh + to_motion)", f"{read:.2f}", "", "", "", "", ""],
    ]


def table(frames: int = 72_000, runs: int = 3, io: bool = True) -> Table:
    def body(t: Table) -> None:
        if not MOCAP.is_dir():
            t.notes.append("not measured: no shared clips (the takes are built from CMU 131)")
            return
        with tempfile.TemporaryDirectory() as tmp:
            takes = Path(tmp) / "takes.pkl"
            n_base, n_style = build_takes(frames, takes)
            default = [run_once(takes) for _ in range(runs)]
            t.rows += _rows(f"2 x {frames:,} frames", default, 10.0)
            no_thp = [run_once(takes, {"NUMPY_MADVISE_HUGEPAGE": "0"}) for _ in range(runs)]
            t.rows += _rows(f"2 x {frames:,} frames, NUMPY_MADVISE_HUGEPAGE=0", no_thp, 10.0)
            if io:
                t.rows += io_rows(takes)
        t.notes.append(
            f"Base {n_base:,} and style {n_style:,} frames at 120 fps; median of {runs} fresh "
            "processes [fastest-slowest]; stage medians in seconds from the report's timings. "
            "Targets: < 10 s and < 2 GB (verdict: time / memory, memory on the worst run)."
        )

    return sectioned(
        "long",
        "Long takes: the whole transfer of two 10-minute takes",
        ["case", "wall s [range]", "CPU s", "peak RSS MB [range]", "inputs RSS MB", "stages (s)", "verdict"],
        body,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=72_000)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--no-io", action="store_true", help="skip the BVH read and write rows")
    args = parser.parse_args(argv)
    print_table(table(args.frames, args.runs, not args.no_io))
    return 0


if __name__ == "__main__":
    sys.exit(main())
