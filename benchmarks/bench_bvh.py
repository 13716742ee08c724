"""How fast BVH files read, beside pybvh and bvhio reading the same files in the same run.

Target: read faster than pybvh on every shared clip.

Run from the project root::

    python benchmarks/bench_bvh.py               # every shared clip, 15 runs each
    python benchmarks/bench_bvh.py --runs 5 --no-big

The peers are optional (``pip install -e '.[bench]'``); one that is not installed, or fails
on a file, says so in its column. Runs are interleaved (each run times every reader on the
file in turn) so that a noisy machine slows all of them alike. Each cell is the median time
over the runs with the fastest and slowest run in brackets; the read column adds the median
throughput, and each peer's column the ratio of its median to stylecomp's (above 1:
stylecomp is faster).

Columns: ``stylecomp`` is :func:`stylecomp.io.bvh.read_bvh` (hierarchy and the full channel
matrix, every token validated); ``+motion`` adds :meth:`BVHFile.to_motion` (quaternions);
``write`` is :func:`stylecomp.io.bvh.write_bvh` of the clip read; ``pybvh`` is
``pybvh.read_bvh_file`` and ``bvhio`` is ``bvhio.readAsBvh``. With ``--big`` (the default)
a last row reads a synthetic file of about 35 MB: the CMU clip's frames repeated 50 times.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from _harness import MOCAP, Stat, Table, print_table, sectioned

from stylecomp.io.bvh import read_bvh, write_bvh

COLUMNS = [
    "file",
    "MB",
    "frames x channels",
    "stylecomp read ms",
    "+motion ms",
    "write ms",
    "pybvh ms (ratio)",
    "bvhio ms (ratio)",
]
KEYS = ["file", "MB", "frames x channels", "stylecomp", "+motion", "write", "pybvh", "bvhio"]
PEERS = {"pybvh": ("pybvh", "read_bvh_file"), "bvhio": ("bvhio", "readAsBvh")}


def _peer(module: str, function: str) -> Callable[[Path], object] | str:
    """The peer's read function, or why it is unavailable."""
    try:
        return getattr(importlib.import_module(module), function)
    except Exception as exc:  # noqa: BLE001 - any import failure just means the column says so
        return f"not installed ({type(exc).__name__})"


def peers() -> dict[str, Callable[[Path], object] | str]:
    return {name: _peer(*where) for name, where in PEERS.items()}


def _short(text: str, limit: int = 60) -> str:
    text = text.splitlines()[0] if text else ""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _calls(path: Path, out: Path, others: dict) -> tuple[dict[str, Callable[[], object]], dict[str, str]]:
    """What to time on ``path``, and the cells of the readers that cannot run."""
    clip = read_bvh(path)
    calls = {
        "stylecomp": lambda: read_bvh(path),
        "+motion": lambda: read_bvh(path).to_motion(),
        "write": lambda: write_bvh(out, clip),
    }
    cells = {}
    for name, fn in others.items():
        if isinstance(fn, str):
            cells[name] = fn
        else:
            calls[name] = (lambda f: lambda: f(path))(fn)
    for name, call in list(calls.items()):  # a warm-up run; a failure goes in the table
        try:
            call()
        except Exception as exc:  # noqa: BLE001 - a peer that fails is a cell that says so
            cells[name] = f"fails: {type(exc).__name__}: {_short(str(exc))}"
            del calls[name]
    cells["frames x channels"] = f"{clip.num_frames} x {clip.skeleton.num_channels}"
    return calls, cells


def bench_file(path: Path, runs: int, out: Path, others: dict) -> tuple[dict[str, str], dict[str, Stat]]:
    """The row of one file, and the read times behind it."""
    size_mb = path.stat().st_size / 1e6
    calls, cells = _calls(path, out, others)
    times: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(runs):
        for name, call in calls.items():
            start = time.perf_counter()
            call()
            times[name].append(time.perf_counter() - start)
    stats = {name: Stat(ts) for name, ts in times.items()}
    ours = stats["stylecomp"].median
    for name, stat in stats.items():
        cells[name] = stat.ms()
        if name in PEERS:
            cells[name] += f" ({stat.median / ours:.2f}x)"
    cells["stylecomp"] += f", {size_mb / ours:.0f} MB/s"
    cells["file"] = path.name
    cells["MB"] = f"{size_mb:.2f}"
    return cells, stats


def big_file(tmp: Path, source: Path, copies: int = 50) -> Path:
    data = source.read_bytes()
    head_end = re.search(rb"Frame Time:[^\n]*\n", data).end()
    rows = data[head_end:]
    frames = int(re.search(rb"Frames:\s*(\d+)", data).group(1))
    head = re.sub(rb"Frames:\s*\d+", f"Frames: {frames * copies}".encode(), data[:head_end], count=1)
    path = tmp / f"{source.stem}_x{copies}.bvh"
    path.write_bytes(head + rows.rstrip() + (b"\n" + rows.strip()) * (copies - 1) + b"\n")
    return path


def table(runs: int = 15, big: bool = True) -> Table:
    """The BVH read table over every shared clip (and the big synthetic one)."""

    def body(t: Table) -> None:
        if not MOCAP.is_dir():
            t.notes.append(f"not measured: no shared clips ({MOCAP.name} folder absent)")
            return
        slower, failed = [], []
        with tempfile.TemporaryDirectory() as tmp_name:
            tmp = Path(tmp_name)
            others = peers()
            paths = sorted(MOCAP.glob("*.bvh"))
            for path in paths:
                cells, stats = bench_file(path, runs, tmp / "written.bvh", others)
                t.rows.append([cells.get(k, "") for k in KEYS])
                if "pybvh" not in stats:
                    failed.append(path.name)
                elif stats["pybvh"].median <= stats["stylecomp"].median:
                    slower.append(path.name)
            if big and (MOCAP / "cmu_131_01.bvh").exists():
                cells, _ = bench_file(big_file(tmp, MOCAP / "cmu_131_01.bvh"), 3, tmp / "written.bvh", others)
                t.rows.append([cells.get(k, "") for k in KEYS])
        t.notes.append(
            f"Median of {runs} interleaved runs [fastest-slowest] (3 for the big file); a peer's "
            "ratio is its median over stylecomp's read (above 1: stylecomp is faster)."
        )
        verdict = f"missed on {', '.join(slower)}" if slower else "met"
        if failed:
            verdict += f" (pybvh cannot read {len(failed)} of the {len(paths)} files)"
        t.notes.append(f"Target: faster than pybvh on every shared clip: {verdict}.")

    return sectioned("bvh", "BVH read and write", COLUMNS, body)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--no-big", action="store_true", help="skip the 35 MB synthetic file")
    args = parser.parse_args(argv)
    print_table(table(args.runs, not args.no_big))
    return 0


if __name__ == "__main__":
    sys.exit(main())
