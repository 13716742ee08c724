"""How fast BVH files read, beside pybvh and bvhio reading the same files in the same run.

Target: read faster than pybvh (about 8 ms for the 0.7 MB CMU clip on the reference machine).

Run from the project root::

    python benchmarks/bench_bvh.py               # every shared clip, 15 runs each
    python benchmarks/bench_bvh.py --runs 5 --no-big

The peers are optional (``pip install -e '.[bench]'``); one that is not installed, or fails
on a file, says so in its column. Runs are interleaved (each run times every reader on the
file in turn) so that a noisy machine slows all of them alike. Each cell is the median time
over the runs with the fastest and slowest run in brackets, and the median throughput.

Columns: ``stylecomp`` is :func:`stylecomp.io.bvh.read_bvh` (hierarchy and the full channel
matrix, every token validated); ``+motion`` adds :meth:`BVHFile.to_motion` (quaternions);
``write`` is :func:`stylecomp.io.bvh.write_bvh` of the clip read; ``pybvh`` is
``pybvh.read_bvh_file`` and ``bvhio`` is ``bvhio.readAsBvh``. With ``--big`` (the default)
a last row reads a synthetic file of about 35 MB: the CMU clip's frames repeated 50 times.
"""

from __future__ import annotations

import argparse
import importlib
import platform
import re
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from stylecomp.io.bvh import read_bvh, write_bvh  # noqa: E402


def _peer(module: str, function: str) -> Callable[[Path], object] | str:
    """The peer's read function, or why it is unavailable."""
    try:
        mod = importlib.import_module(module)
        return getattr(mod, function)
    except Exception as exc:  # any import failure just means the column says so
        return f"not installed ({type(exc).__name__})"


def peers() -> dict[str, Callable[[Path], object] | str]:
    return {"pybvh": _peer("pybvh", "read_bvh_file"), "bvhio": _peer("bvhio", "readAsBvh")}


def _time(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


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
        except Exception as exc:
            cells[name] = f"fails: {type(exc).__name__}: {_short(str(exc))}"
            del calls[name]
    cells["frames x channels"] = f"{clip.num_frames} x {clip.skeleton.num_channels}"
    return calls, cells


def bench_file(path: Path, runs: int, out: Path, others: dict) -> dict[str, str]:
    size_mb = path.stat().st_size / 1e6
    calls, cells = _calls(path, out, others)
    times: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(runs):
        for name, call in calls.items():
            times[name].append(_time(call))
    for name, ts in times.items():
        med = statistics.median(ts)
        cells[name] = (f"{med * 1e3:.1f} ms [{min(ts) * 1e3:.1f}-{max(ts) * 1e3:.1f}] "
                       f"{size_mb / med:.0f} MB/s")
    cells["file"] = path.name
    cells["MB"] = f"{size_mb:.2f}"
    return cells


def _short(text: str, limit: int = 60) -> str:
    text = text.splitlines()[0] if text else ""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def big_file(tmp: Path, source: Path, copies: int = 50) -> Path:
    data = source.read_bytes()
    head_end = re.search(rb"Frame Time:[^\n]*\n", data).end()
    rows = data[head_end:]
    frames = int(re.search(rb"Frames:\s*(\d+)", data).group(1))
    head = re.sub(rb"Frames:\s*\d+", f"Frames: {frames * copies}".encode(), data[:head_end], 1)
    path = tmp / f"{source.stem}_x{copies}.bvh"
    path.write_bytes(head + rows.rstrip() + (b"\n" + rows.strip()) * (copies - 1) + b"\n")
    return path


COLUMNS = ["file", "MB", "frames x channels", "stylecomp", "+motion", "write", "pybvh", "bvhio"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--no-big", action="store_true", help="skip the 35 MB synthetic file")
    args = parser.parse_args(argv)
    if not MOCAP.is_dir():
        print(f"no clips: {MOCAP} is absent", file=sys.stderr)
        return 1
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        others = peers()
        for path in sorted(MOCAP.glob("*.bvh")):
            rows.append(bench_file(path, args.runs, tmp / "written.bvh", others))
        if not args.no_big and (MOCAP / "cmu_131_01.bvh").exists():
            big = big_file(tmp, MOCAP / "cmu_131_01.bvh")
            rows.append(bench_file(big, 3, tmp / "written.bvh", others))
    print(f"BVH read times, median of {args.runs} runs (3 for the big file) [fastest-slowest] and median throughput; "
          f"Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}\n")
    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "|".join(" --- " for _ in COLUMNS) + "|")
    for row in rows:
        print("| " + " | ".join(row.get(c, "") for c in COLUMNS) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
