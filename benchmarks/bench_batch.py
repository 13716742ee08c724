"""``stylecomp batch`` throughput: jobs per second in-process and on a local Dask cluster of 1
and 2 worker processes, and how a job's cost grows with the clip's length.

Run from the project root::

    python benchmarks/bench_batch.py              # 3 timed passes per configuration
    python benchmarks/bench_batch.py --runs 5

Throughput: the shared Bandai-Namco walks (normal, angry, old, proud, tired), every walk
given every other's style: 20 jobs per pass, through :func:`stylecomp.batch.run_batch` as the
command runs them (the client reads and ships the files, workers transfer, the client writes
every output and report atomically). A warm-up pass first (the workers import scikit-learn,
about a second each), then ``--runs`` timed passes with ``force=True``; jobs per second is 20
over a pass's wall time. "cluster start" is the LocalCluster's start-up, paid once per command.

Clip length: the normal walk repeated 1, 4 and 16 times (its ground path continued, so the
long clip walks on) given the old walk's style, in-process; the job's own time (reading
excluded, writing included) as a median over ``--runs``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from _harness import MOCAP, Stat, print_table, sectioned

WALKS = [MOCAP / f"bandai1_walk_{style}_001.bvh" for style in ("normal", "angry", "old", "proud", "tired")]


def matrix(out: Path):
    from stylecomp.batch import Job, job_settings

    settings = job_settings()
    return [Job(b, s, out / f"{b.stem}__{s.stem}.bvh", settings) for s in WALKS for b in WALKS if b != s]


def passes(jobs, client, runs: int) -> tuple[float, Stat]:
    from stylecomp.batch import run_batch

    start = time.perf_counter()
    result = run_batch(jobs, client, force=True)
    first = time.perf_counter() - start
    assert result.exit_status == 0, [e.message for e in result.entries if e.status == "failed"]
    walls = []
    for _ in range(runs):
        start = time.perf_counter()
        result = run_batch(jobs, client, force=True)
        walls.append(time.perf_counter() - start)
        assert result.exit_status == 0
    return first, Stat([len(jobs) / w for w in walls])


def throughput(table, runs: int) -> None:
    from stylecomp.batch import local_client

    with tempfile.TemporaryDirectory() as folder:
        jobs = matrix(Path(folder))
        first, rate = passes(jobs, None, runs)
        table.rows.append(["in-process (`--workers 0`)", "-", f"{first:.2f}", _rate(rate)])
        for workers in (1, 2):
            start = time.perf_counter()
            with local_client(workers) as client:
                started = time.perf_counter() - start
                first, rate = passes(jobs, client, runs)
            table.rows.append(
                [
                    f"LocalCluster, {workers} worker{'s' if workers > 1 else ''}",
                    f"{started:.2f}",
                    f"{first:.2f}",
                    _rate(rate),
                ]
            )
    table.notes.append(
        f"{len(jobs)} jobs per pass (the 5 walks, each given the other 4's styles); "
        f"jobs/s: median [slowest-fastest] of {runs} passes after the warm-up pass."
    )


def _rate(stat: Stat) -> str:
    return f"{stat.median:.1f} [{stat.low:.1f}-{stat.high:.1f}]"


def repeated(source: Path, times: int, target: Path) -> int:
    """``source`` played ``times`` times in a row, the ground path continued; its frames."""
    from stylecomp.io.bvh import BVHFile, format_bvh, read_bvh

    clip = read_bvh(source)
    values = clip.values
    names = clip.skeleton.channel_names()
    ground = np.array([n.endswith(("Xposition", "Zposition")) for n in names])
    step = np.where(ground, values[-1] - values[0], 0.0)
    tiled = np.concatenate([values + i * step for i in range(times)])
    target.write_text(format_bvh(BVHFile(clip.skeleton, clip.frame_time, tiled)))
    return len(tiled)


def lengths(table, runs: int) -> None:
    from stylecomp.batch import Job, job_settings, run_batch

    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        run_batch([Job(WALKS[0], WALKS[2], folder / "warm.bvh", job_settings())])  # imports
        base_cost = None
        for times in (1, 4, 16):
            clip = folder / f"walk_x{times}.bvh"
            frames = repeated(WALKS[0], times, clip)
            job = Job(clip, WALKS[2], folder / f"out_x{times}.bvh", job_settings())
            seconds = Stat([run_batch([job], force=True).entries[0].seconds for _ in range(runs)])
            base_cost = seconds.median if base_cost is None else base_cost
            table.rows.append(
                [
                    f"{frames} ({frames / 30:.0f} s)",
                    f"x{times}",
                    seconds.s(3),
                    f"{1e3 * seconds.median / frames:.3f}",
                    f"{seconds.median / base_cost:.1f}x",
                ]
            )
    table.notes.append(
        "The style clip is the old walk (285 frames) throughout; the job's time on the worker "
        f"(transfer, report and BVH text), median [fastest-slowest] of {runs}."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    missing = [p.name for p in WALKS if not p.exists()]
    if missing:
        raise SystemExit(f"the shared Bandai-Namco walks are absent ({', '.join(missing)})")
    print_table(
        sectioned(
            "batch",
            "stylecomp batch: jobs per second on the shared Bandai walks",
            ["where", "cluster start (s)", "warm-up pass (s)", "jobs/s"],
            lambda t: throughput(t, args.runs),
        )
    )
    print_table(
        sectioned(
            "batch-length",
            "One batch job against the base clip's length (Bandai walk, 30 fps)",
            ["base frames", "repeats", "seconds per job", "ms per frame", "vs 1 repeat"],
            lambda t: lengths(t, args.runs),
        )
    )


if __name__ == "__main__":
    main()
