"""The command line's fixed cost: whole processes, interpreter start-up and imports included.

Targets: ``stylecomp --version`` and ``stylecomp info`` on a small file under 0.5 s;
``stylecomp transfer`` on the shared Bandai-Namco walk pair (normal 195 frames, old 285)
under 1.5 s.

Run from the project root::

    python benchmarks/bench_startup.py             # 9 runs of each command
    python benchmarks/bench_startup.py --repeat 5

Each row is the median [fastest-slowest] wall time of the command as a fresh process, and its
median CPU time (user + system, of the process and its children). The second table splits the
transfer command's imports by package (``python -X importtime``, one run, cumulative
microseconds of the first import of each): on a machine this size most of the command is
imports, and scikit-learn's start with ``scipy.stats``.
"""

from __future__ import annotations

import argparse
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _harness import MOCAP, ROOT, Stat, Table, print_table, sectioned

SAMPLE = ROOT / "data" / "samples" / "walk.bvh"
# Packages whose import the breakdown reports (the first import of each, with what it pulls in).
PACKAGES = (
    "numpy",
    "scipy.spatial",
    "scipy.ndimage",
    "scipy.stats",
    "sklearn",
    "sklearn.decomposition",
    "threadpoolctl",
    "scipy.signal",
    "stylecomp.core.decompose",
    "stylecomp.core.pipeline",
    "stylecomp.io.bvh",
    "stylecomp.commands.transfer",
)


def command() -> list[str]:
    """How a user starts stylecomp here: the installed script beside this Python, else -m."""
    script = Path(sys.executable).with_name("stylecomp")
    return [str(script)] if script.exists() else [sys.executable, "-m", "stylecomp"]


def run_process(args: list[str], repeat: int) -> tuple[Stat, Stat]:
    """Wall and CPU time of ``repeat`` runs of ``args`` (after one untimed run)."""
    subprocess.run(args, check=True, capture_output=True, cwd=ROOT)
    wall, cpu = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True, cwd=ROOT)
        wall.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return Stat(wall), Stat(cpu)


def transfer_args(out: Path) -> list[str]:
    base, style = MOCAP / "bandai1_walk_normal_001.bvh", MOCAP / "bandai1_walk_old_001.bvh"
    if not MOCAP.is_dir():
        base, style = ROOT / "data" / "samples" / "walk.bvh", ROOT / "data" / "samples" / "sneak.bvh"
    return ["transfer", str(base), str(style), "-o", str(out)]


def processes(repeat: int) -> Table:
    def body(t: Table) -> None:
        cli = command()
        with tempfile.TemporaryDirectory() as tmp:
            cases = [
                ("stylecomp --version", ["--version"], 0.5),
                (f"stylecomp info {SAMPLE.name} (bundled sample)", ["info", str(SAMPLE)], 0.5),
                (
                    "stylecomp transfer (Bandai walk normal 195 + old 285)",
                    transfer_args(Path(tmp) / "o.bvh"),
                    1.5,
                ),
            ]
            for label, args, target in cases:
                wall, cpu = run_process(cli + args, repeat)
                t.rows.append(
                    [
                        label,
                        wall.s(),
                        f"{cpu.median:.2f}",
                        f"< {target:g} s",
                        "met" if wall.median < target else "missed",
                    ]
                )
        t.notes.append(
            f"Median of {repeat} fresh processes [fastest-slowest], seconds; started as "
            f"`{' '.join(Path(c).name for c in cli)}`."
        )

    return sectioned(
        "startup", "Command-line processes", ["command", "wall s [range]", "CPU s", "target", "verdict"], body
    )


def import_breakdown() -> Table:
    def body(t: Table) -> None:
        with tempfile.TemporaryDirectory() as tmp:
            args = [sys.executable, "-X", "importtime", "-m", "stylecomp"] + transfer_args(
                Path(tmp) / "o.bvh"
            )
            start = time.perf_counter()
            run = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
            total = time.perf_counter() - start
        cumulative = {}
        for line in run.stderr.splitlines():
            m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|(\s*)(\S+)", line)
            if m and m.group(4) in PACKAGES and m.group(4) not in cumulative:
                cumulative[m.group(4)] = int(m.group(2)) / 1e6
        for name in PACKAGES:
            if name in cumulative:
                t.rows.append([f"`{name}`", f"{cumulative[name]:.3f}"])
        t.notes.append(
            f"One run of `python -X importtime -m stylecomp transfer ...` ({total:.2f} s in all with "
            "the tracing); each figure is the package's first import with everything it pulls in "
            "that was not loaded yet, so a row includes the rows that it imports first."
        )

    return sectioned(
        "imports", "What `stylecomp transfer` spends importing", ["module", "cumulative s"], body
    )


def tables(repeat: int = 9, quick: bool = False) -> list[Table]:
    return [processes(repeat), import_breakdown()]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9)
    args = parser.parse_args(argv)
    for table in tables(args.repeat):
        print_table(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
