"""Before and after: the long-take transfer (or the CLI) under an older revision and this tree.

Run from the project root::

    python benchmarks/compare.py 1fb5fa9                  # 2 x 72,000 frames, 2 runs each
    python benchmarks/compare.py 1fb5fa9 --frames 12000 --runs 3
    python benchmarks/compare.py 1fb5fa9 --cli --runs 9   # `stylecomp transfer` as a process

The revision's ``stylecomp`` package is exported with ``git archive`` into a temporary folder
and put first on ``PYTHONPATH``; the working tree's is used for "after". Runs alternate
between the two (before, after, before, ...) so a change in the machine's load hits both.
Each transfer run is a fresh process that loads the pickled takes and times
:func:`stylecomp.core.pipeline.transfer` (``bench_long.py``'s runner); ``--cli`` times the
whole ``python -m stylecomp transfer`` process on the Bandai-Namco walk pair instead.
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
    args = parser.parse_args(argv)
    if not MOCAP.is_dir():
        print("no shared clips: nothing to compare on", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        trees = {"before": export(args.revision, tmp / "before"), "after": ROOT}
        results: dict[str, list[dict]] = {name: [] for name in trees}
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
