"""Before and after: the long-take transfer, the CLI or the slider under an older revision and this tree.

Run from the project root::

    python benchmarks/compare.py 1fb5fa9                  # 2 x 72,000 frames, 2 runs each
    python benchmarks/compare.py 1fb5fa9 --frames 12000 --runs 3
    python benchmarks/compare.py 1fb5fa9 --cli --runs 9   # `stylecomp transfer` as a process
    python benchmarks/compare.py 34782ff --slider --runs 12   # the slider's re-evaluation

The revision's ``stylecomp`` package is exported with ``git archive`` into a temporary folder
and put first on ``PYTHONPATH``; the working tree's is used for "after". Runs alternate
between the two (before, after, before, ...) so a change in the machine's load hits both.
Each transfer run is a fresh process that loads the pickled takes and times
:func:`stylecomp.core.pipeline.transfer` (``bench_long.py``'s runner); ``--cli`` times the
whole ``python -m stylecomp transfer`` process on the Bandai-Namco walk pair instead.

``--slider`` times what the editor's slider asks of the engine, on ``bench_engine.py``'s two
pairs (2 x 300 frames): ``LiveTransfer.evaluate`` at a new amount, and the points of one frame
at a new amount (``LiveTransfer.points(frames=...)``, what the editor shows first). One
process per tree stays up (its transfers prepared once) and the two are asked in turn for a
few calls at a time, the same amounts and frames in both, so that a busy machine slows both
alike: on a machine shared with other work, runs of whole processes a few seconds apart saw
loads different enough to swamp a 20 % change. Both processes are pinned to the same CPU
(where the system allows it): the development machine's two virtual CPUs ran at speeds up to
40 % apart at times, so two processes on different CPUs could differ by that much whatever
they ran.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from _harness import MOCAP, ROOT, Stat
from bench_long import RUNNER, build_takes


def export(revision: str, folder: Path) -> Path:
    """The revision's ``stylecomp`` package under ``folder``; the folder for PYTHONPATH."""
    data = subprocess.run(
        ["git", "archive", revision, "stylecomp"], cwd=ROOT, check=True, capture_output=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def transfer_run(tree: Path, takes: Path) -> dict:
    run = subprocess.run(
        [sys.executable, "-c", RUNNER, str(takes)],
        capture_output=True,
        text=True,
        cwd=tree,
        env={**os.environ, "PYTHONPATH": str(tree)},
        timeout=900,
    )
    if run.returncode != 0:
        raise RuntimeError(run.stderr.strip().splitlines()[-1:])
    out = json.loads(run.stdout.strip().splitlines()[-1])
    return {"wall": out["wall"], "cpu": out["cpu"], "peak_mb": out["peak_kb"] / 1e3}


SLIDER = r"""
import json, sys, time
import numpy as np
from stylecomp.core.pipeline import LiveTransfer, TransferSettings, decompose_pair
from stylecomp.io.bvh import load_motion
mocap = sys.argv[1]
pairs = {"Bandai proud 300 + old 285": ("bandai1_walk_proud_001.bvh", "bandai1_walk_old_001.bvh"),
         "CMU 131_01 300 + 131_02 300": ("cmu_131_01.bvh", "cmu_131_02.bvh")}
lives = {name: LiveTransfer(decompose_pair(load_motion(f"{mocap}/{a}")[:300], load_motion(f"{mocap}/{b}")[:300]),
                            TransferSettings()) for name, (a, b) in pairs.items()}
rng = np.random.default_rng(0)
for live in lives.values():
    live.evaluate(0.9), live.points(1.1, frames=[10])
print("ready", flush=True)
for line in sys.stdin:
    name, what, n = line.rstrip("\n").rsplit(" ", 2)
    live, times = lives[name], []
    for _ in range(int(n)):
        amount = float(rng.uniform(0.1, 1.5))  # a new amount every call: nothing remembered
        frame = int(rng.integers(0, live.base.num_frames))
        t, c = time.perf_counter(), time.process_time()
        live.evaluate(amount) if what == "evaluate" else live.points(amount, frames=[frame])
        times.append((time.perf_counter() - t, time.process_time() - c))
    print(json.dumps(times), flush=True)
"""
SLIDER_CASES = ("evaluate", "one frame")
SLIDER_PAIRS = ("Bandai proud 300 + old 285", "CMU 131_01 300 + 131_02 300")


def slider(trees: dict[str, Path], runs: int, calls: int = 7) -> dict[tuple[str, str, str], list[tuple]]:
    """Per (tree, pair, case), the wall and CPU seconds of ``runs`` x ``calls`` slider calls,
    the trees asked in turn (the first tree first on even runs)."""
    pin = None
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        pin = lambda: os.sched_setaffinity(0, {cpu})  # noqa: E731
    workers = {
        name: subprocess.Popen(
            [sys.executable, "-c", SLIDER, str(MOCAP)],
            cwd=tree,
            env={**os.environ, "PYTHONPATH": str(tree)},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            preexec_fn=pin,
        )
        for name, tree in trees.items()
    }
    try:
        for worker in workers.values():
            if worker.stdout.readline().strip() != "ready":
                raise RuntimeError("a slider worker did not start")
        times: dict[tuple[str, str, str], list[tuple]] = {}
        for run in range(runs):
            for pair in SLIDER_PAIRS:
                for case in SLIDER_CASES:
                    order = list(workers) if run % 2 == 0 else list(workers)[::-1]
                    for name in order:
                        workers[name].stdin.write(f"{pair} {case.split()[0]} {calls}\n")
                        workers[name].stdin.flush()
                        times.setdefault((name, pair, case), []).extend(
                            json.loads(workers[name].stdout.readline())
                        )
    finally:
        for worker in workers.values():
            worker.stdin.close()
            worker.wait(timeout=60)
    return times


def cli_run(tree: Path, out: Path) -> dict:
    base, style = MOCAP / "bandai1_walk_normal_001.bvh", MOCAP / "bandai1_walk_old_001.bvh"
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "stylecomp", "transfer", str(base), str(style), "-o", str(out)],
        cwd=tree,
        env={**os.environ, "PYTHONPATH": str(tree)},
        check=True,
        capture_output=True,
    )
    return {"wall": time.perf_counter() - start}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision", help="the 'before' revision (anything git archive takes)")
    parser.add_argument("--frames", type=int, default=72_000)
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--cli", action="store_true", help="time `stylecomp transfer` as a process instead")
    parser.add_argument(
        "--slider", action="store_true", help="time the slider's calls (2 x 300 frames) instead"
    )
    args = parser.parse_args(argv)
    if not MOCAP.is_dir():
        print("no shared clips: nothing to compare on", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        trees = {"before": export(args.revision, tmp / "before"), "after": ROOT}
        results: dict[str, list[dict]] = {name: [] for name in trees}
        if args.slider:
            load = os.getloadavg()[0]
            times = slider(trees, args.runs)
            print(
                f"The slider's calls, {args.runs} rounds of 7 calls per tree, the trees in turn; "
                f"before = {args.revision}, after = working tree; load average (1 min) {load:.2f} "
                f"before, {os.getloadavg()[0]:.2f} after\n"
            )
            print(
                "| clips | what | before ms [range] | after ms [range] | CPU ms before, after | after / before |"
            )
            print("| --- | --- | --- | --- | --- | --- |")
            for pair in SLIDER_PAIRS:
                for case in SLIDER_CASES:
                    wall = {name: Stat([t[0] for t in times[(name, pair, case)]]) for name in trees}
                    cpu = {
                        name: Stat([t[1] for t in times[(name, pair, case)]]).median * 1e3 for name in trees
                    }
                    print(
                        f"| {pair} | {case} | {wall['before'].ms()} | {wall['after'].ms()} | "
                        f"{cpu['before']:.1f}, {cpu['after']:.1f} | "
                        f"{wall['after'].median / wall['before'].median:.2f} |"
                    )
            return 0
        if args.cli:
            work = lambda tree: cli_run(tree, tmp / "out.bvh")  # noqa: E731
            what = "`stylecomp transfer` (Bandai walk normal + old) as a process"
        else:
            takes = tmp / "takes.pkl"
            build_takes(args.frames, takes)
            work = lambda tree: transfer_run(tree, takes)  # noqa: E731
            what = f"transfer of two {args.frames:,}-frame takes, fresh process"
        for _ in range(args.runs):
            for name, tree in trees.items():
                results[name].append(work(tree))
    print(f"{what}; {args.runs} alternating runs each; before = {args.revision}, after = working tree\n")
    print("| tree | wall s [range] | CPU s | peak RSS MB |")
    print("| --- | --- | --- | --- |")
    for name, runs in results.items():
        wall = Stat([r["wall"] for r in runs])
        cpu = f"{Stat([r['cpu'] for r in runs]).median:.2f}" if "cpu" in runs[0] else ""
        peak = f"{max(r['peak_mb'] for r in runs):.0f}" if "peak_mb" in runs[0] else ""
        print(f"| {name} | {wall.s()} | {cpu} | {peak} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
