"""What every benchmark shares: timing with repeats, spreads, tables, the machine.

Timings are medians of several runs with their spread, because the machines these run on
are shared: other work only ever adds time, so the fastest run says what the code costs and
the median what a user gets. CPU time (``time.process_time``, all threads of this process)
is kept beside wall time: on a busy machine it says what a run cost when the wall clock only
says what it got.
"""

from __future__ import annotations

import datetime
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


@dataclass
class Stat:
    """Repeated measurements of one quantity (seconds, or whatever ``unit`` says)."""

    values: list[float]

    @property
    def median(self) -> float:
        return statistics.median(self.values)

    @property
    def low(self) -> float:
        return min(self.values)

    @property
    def high(self) -> float:
        return max(self.values)

    @property
    def iqr(self) -> tuple[float, float]:
        """First and third quartiles (the extremes with fewer than four runs)."""
        if len(self.values) < 4:
            return self.low, self.high
        q = statistics.quantiles(self.values, n=4, method="inclusive")
        return q[0], q[2]

    def ms(self, digits: int = 1) -> str:
        """``median [fastest-slowest]`` in milliseconds."""
        return _spread(self, 1e3, digits)

    def s(self, digits: int = 2) -> str:
        """``median [fastest-slowest]`` in seconds."""
        return _spread(self, 1.0, digits)


def _spread(stat: Stat, scale: float, digits: int) -> str:
    m, lo, hi = stat.median * scale, stat.low * scale, stat.high * scale
    return f"{m:.{digits}f} [{lo:.{digits}f}-{hi:.{digits}f}]"


@dataclass
class Timing:
    wall: Stat
    cpu: Stat


def measure(fn: Callable[[], object], repeat: int, warmup: int = 1) -> Timing:
    """Wall and CPU time of ``repeat`` calls of ``fn`` after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(max(1, repeat)):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return Timing(Stat(wall), Stat(cpu))


@dataclass
class Table:
    """One section's results: a Markdown table with a title and notes."""

    key: str
    title: str
    columns: Sequence[str]
    rows: list[Sequence[str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    load: tuple[float, float] | None = None  # 1-minute load average before and after

    def markdown(self) -> str:
        out = [f"### {self.title}", ""]
        if self.load is not None:
            out += [f"Load average (1 min) {self.load[0]:.2f} before, {self.load[1]:.2f} after.", ""]
        out.append("| " + " | ".join(self.columns) + " |")
        out.append("|" + "|".join(" --- " for _ in self.columns) + "|")
        out += ["| " + " | ".join(str(c) for c in row) + " |" for row in self.rows]
        if self.notes:
            out.append("")
            out += self.notes
        return "\n".join(out)


def load_average() -> float:
    return os.getloadavg()[0]


def sectioned(key: str, title: str, columns: Sequence[str], body: Callable[[Table], None]) -> Table:
    """A table filled by ``body``, with the load average before and after it ran."""
    table = Table(key, title, columns)
    before = load_average()
    body(table)
    table.load = (before, load_average())
    return table


def ratio(numerator: float, denominator: float) -> str:
    return f"{numerator / denominator:.2f}x" if denominator > 0 else "-"


def machine() -> list[tuple[str, str]]:
    """What the figures were measured on, as (field, value) pairs."""
    import numpy
    import scipy
    import sklearn

    return [
        ("date", datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")),
        ("CPU", _cpu_model()),
        (
            "cores",
            f"{os.cpu_count()} logical, {len(os.sched_getaffinity(0))} usable"
            if hasattr(os, "sched_getaffinity")
            else f"{os.cpu_count()} logical",
        ),
        ("memory", _memory()),
        ("OS", f"{platform.system()} {platform.release()}"),
        ("Python", f"{platform.python_version()} ({platform.python_implementation()})"),
        (
            "numpy / scipy / scikit-learn",
            f"{numpy.__version__} / {scipy.__version__} / {sklearn.__version__}",
        ),
        ("BLAS", _blas()),
        ("transparent huge pages", _huge_pages()),
        ("load average (1, 5, 15 min)", ", ".join(f"{x:.2f}" for x in os.getloadavg())),
    ]


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory() -> str:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return f"{int(line.split()[1]) / 2**20:.1f} GiB"
    except OSError:
        pass
    return "unknown"


def _blas() -> str:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "unknown (no threadpoolctl)"
    import numpy  # noqa: F401 - loads the BLAS threadpoolctl reports

    pools = [p for p in threadpool_info() if p.get("user_api") == "blas"]
    return (
        "; ".join(
            f"{p.get('internal_api')} {p.get('version')} ({p.get('threading_layer', '?')}, "
            f"{p.get('num_threads')} threads)"
            for p in pools
        )
        or "none found"
    )


def _huge_pages() -> str:
    """The kernel's THP mode and defrag policy: with ``madvise`` defrag and no free huge
    pages, numpy's huge-page hint for large arrays makes faulting them in stall
    (numpy issue 31590), which the long-take benchmark measures."""
    base = Path("/sys/kernel/mm/transparent_hugepage")
    try:
        enabled = base.joinpath("enabled").read_text().split("[")[1].split("]")[0]
        defrag = base.joinpath("defrag").read_text().split("[")[1].split("]")[0]
    except (OSError, IndexError):
        return "unknown"
    return f"enabled {enabled}, defrag {defrag}"


def machine_markdown() -> str:
    rows = machine()
    return "\n".join(["| | |", "| --- | --- |"] + [f"| {k} | {v} |" for k, v in rows])


def print_table(table: Table) -> None:
    print(table.markdown(), flush=True)
    print()
