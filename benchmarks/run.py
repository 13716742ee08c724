"""The whole benchmark suite in one command: prints the tables and writes docs/performance.md.

Run from the project root (``make bench`` runs the first)::

    python benchmarks/run.py                       # everything, full repeats
    python benchmarks/run.py --quick               # fewer repeats, shorter long takes
    python benchmarks/run.py --only bvh,engine     # some sections
    python benchmarks/run.py --no-write            # print only

Sections (``--only`` takes any of these names):

======== ==============================================================================
bvh      BVH read and write of every shared clip, beside pybvh and bvhio (ratios)
decompose decomposition by representation, by k (2..10) and by clip length, beside a plain
         scikit-learn FastICA fit of the same matrix (overhead ratio) and the paper's figure
engine   a full transfer with post-processing and the re-evaluation after an amount change
         (2 x 300 frames), and DTW by clip length with its peak memory
cli      ``stylecomp --version``, ``info`` and ``transfer`` as processes; the import breakdown
long     two 10-minute takes at 120 fps (72,000 frames): the whole transfer, peak memory
editor   the editor's frames per second and slider latency (``bench_editor.py`` under
         ``xvfb-run``; "not measured" without an X server)
======== ==============================================================================

Every figure is the median of several runs with its spread; each table records the load
average before and after it ran, and the file starts with the machine (CPU, cores, memory,
Python and library versions, BLAS, date). The generated part of docs/performance.md lies
between ``<!-- bench:NAME -->`` markers, one block per table; a run replaces the blocks it
measured and the machine block, and leaves the rest of the file (the analysis) as it is.
"""

from __future__ import annotations

import argparse
import re
import shutil
import statistics
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _harness import ROOT, Table, machine_markdown, print_table, sectioned

DOC = ROOT / "docs" / "performance.md"
SECTIONS = ("bvh", "decompose", "engine", "cli", "long", "editor")


def run_bvh(quick: bool) -> list[Table]:
    import bench_bvh

    return [bench_bvh.table(runs=5 if quick else 15, big=not quick)]


def run_decompose(quick: bool) -> list[Table]:
    import bench_decompose

    return bench_decompose.tables(repeat=3 if quick else 9, quick=quick)


def run_engine(quick: bool) -> list[Table]:
    import bench_engine

    return bench_engine.tables(repeat=5 if quick else 15, quick=quick)


def run_cli(quick: bool) -> list[Table]:
    import bench_startup

    return bench_startup.tables(repeat=3 if quick else 9)


def run_long(quick: bool) -> list[Table]:
    import bench_long

    return [bench_long.table(frames=12_000 if quick else 72_000, runs=2 if quick else 3, io=not quick)]


def run_editor(quick: bool) -> list[Table]:
    columns = ["measure", "median [range]", "target", "CPU ms / step"]

    def body(t: Table) -> None:
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            t.notes.append("not measured: no X server (xvfb-run is not installed)")
            return
        runs = 1 if quick else 3
        args = [
            xvfb,
            "-a",
            "-s",
            "-screen 0 1920x1200x24",
            sys.executable,
            str(ROOT / "benchmarks" / "bench_editor.py"),
        ]
        outputs = []
        for _ in range(runs):
            run = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=600)
            if run.returncode != 0:
                last = (run.stderr.strip().splitlines() or ["no output"])[-1]
                t.notes.append(f"not measured: bench_editor.py failed ({last})")
                return
            outputs.append(run.stdout)
        t.rows += _editor_rows(outputs)
        t.notes.append(
            f"Median of {runs} runs of benchmarks/bench_editor.py under xvfb-run (Mesa llvmpipe); "
            + _first_line(outputs[0])
        )
        gl = [line for line in outputs[0].splitlines() if line.startswith("GL:")]
        t.notes += gl

    return [sectioned("editor", "Editor: playback and slider latency", columns, body)]


def _first_line(text: str) -> str:
    return next((line for line in text.splitlines() if line.strip()), "")


def _editor_rows(outputs: list[str]) -> list[list[str]]:
    """The rows of bench_editor's table, each value the median over the runs' outputs."""
    table: dict[str, list[list[str]]] = {}
    for text in outputs:
        for line in text.splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if (
                line.startswith("| ")
                and len(cells) >= 3
                and cells[0] not in ("measure", "---")
                and not cells[0].startswith("---")
            ):
                table.setdefault(cells[0], []).append(cells)
    rows = []
    for name, runs in table.items():
        values = [_number(r[1]) for r in runs]
        unit = "fps" if "fps" in runs[0][1] else "ms"
        known = [v for v in values if v is not None]
        value = (
            f"{statistics.median(known):.1f} {unit} [{min(known):.1f}-{max(known):.1f}]"
            if known
            else runs[0][1]
        )
        cpu = [_number(r[3]) for r in runs if len(r) > 3 and _number(r[3]) is not None]
        rows.append([name, value, runs[0][2], f"{statistics.median(cpu):.1f}" if cpu else ""])
    return rows


def _number(text: str) -> float | None:
    match = re.search(r"-?\d+(?:\.\d+)?", text)
    return float(match.group()) if match else None


RUNNERS: dict[str, Callable[[bool], list[Table]]] = {
    "bvh": run_bvh,
    "decompose": run_decompose,
    "engine": run_engine,
    "cli": run_cli,
    "long": run_long,
    "editor": run_editor,
}


# --------------------------------------------------------------------------- the document
def _block(key: str, body: str) -> str:
    return f"<!-- bench:{key} -->\n{body}\n<!-- /bench:{key} -->"


def write_doc(tables: list[Table], quick: bool, path: Path = DOC) -> None:
    """Replace the measured blocks (and the machine block) of ``path``, keeping the rest."""
    text = path.read_text(encoding="utf-8") if path.exists() else _skeleton(tables)
    run = "quick run (`--quick`: fewer repeats, shorter takes)" if quick else "full run"
    blocks = {"machine": f"Last run: {run}.\n\n{machine_markdown()}"}
    blocks.update({t.key: t.markdown() for t in tables})
    for key, body in blocks.items():
        pattern = re.compile(rf"<!-- bench:{re.escape(key)} -->.*?<!-- /bench:{re.escape(key)} -->", re.S)
        if pattern.search(text):
            text = pattern.sub(lambda _m: _block(key, body), text)
        else:
            text = text.rstrip() + "\n\n" + _block(key, body) + "\n"
    path.write_text(text, encoding="utf-8")


def _skeleton(tables: list[Table]) -> str:
    return "# Performance\n\nGenerated by `python benchmarks/run.py`.\n\n" + _block("machine", "") + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--only",
        default=",".join(SECTIONS),
        help=f"comma-separated sections to run (default all: {','.join(SECTIONS)})",
    )
    parser.add_argument("--quick", action="store_true", help="fewer repeats and shorter long takes")
    parser.add_argument(
        "--no-write", action="store_true", help=f"print only; do not update {DOC.relative_to(ROOT)}"
    )
    args = parser.parse_args(argv)
    chosen = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [s for s in chosen if s not in RUNNERS]
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)}; choose from {', '.join(SECTIONS)}")
    print(machine_markdown(), flush=True)
    print()
    tables: list[Table] = []
    for name in chosen:
        for table in RUNNERS[name](args.quick):
            print_table(table)
            tables.append(table)
    if not args.no_write:
        write_doc(tables, args.quick)
        print(f"wrote {DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
