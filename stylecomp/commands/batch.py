"""``stylecomp batch``: many transfers at once, on a local Dask cluster or an existing one.

Every base with one style (``--style STYLE.bvh BASE...``) or the jobs of a plan file
(``--plan plan.csv``), each written to ``DIR/<base stem>__<style stem>.bvh`` (unless the plan
names the output) with its JSON report beside it, and a table of every job in
``DIR/batch-report.json`` and ``DIR/batch-report.csv``. Exit status 0 when every job is ok or
skipped, 1 when any failed (the others still complete), 2 for bad usage. See docs/batch.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from stylecomp.commands._engine import add_transfer_arguments, decomposition_options, transfer_settings
from stylecomp.core.errors import StylecompError

HELP = "transfer a style onto many clips (or a plan of pairs) on a Dask cluster"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "bases", nargs="*", type=Path, metavar="BASE.bvh", help="the clips that get the style (with --style)"
    )
    parser.add_argument(
        "--style", type=Path, default=None, metavar="STYLE.bvh", help="the clip whose style every BASE gets"
    )
    parser.add_argument(
        "--plan",
        type=Path,
        default=None,
        metavar="PLAN.csv",
        help="instead of --style and BASEs: a CSV of jobs with columns base,style and "
        "optionally output and any transfer option (amount, components, mask, ...)",
    )
    parser.add_argument(
        "-o",
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="the folder of the outputs, their reports and batch-report.json/.csv (made if missing)",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:8786",
        help="run on this existing Dask cluster instead of a local one",
    )
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes of the local cluster (default: the cores); 0 runs every job in "
        "this process, one after another",
    )
    parser.add_argument(
        "--force", action="store_true", help="redo every job, even those whose output is up to date"
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="print no progress, only failures")
    add_transfer_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from stylecomp.batch import job_settings, read_plan, run_batch, style_jobs, write_batch_report
    from stylecomp.batch.jobs import check_jobs

    settings = _settings(args, job_settings)
    out = args.out
    if out.exists() and not out.is_dir():
        raise StylecompError(f"{out}: --out must be a folder, and this is a file")
    if args.plan is not None:
        if args.style is not None or args.bases:
            raise StylecompError("give either --plan or --style with BASE files, not both")
        jobs = read_plan(args.plan, out, settings)
    else:
        if args.style is None or not args.bases:
            raise StylecompError("give --style STYLE.bvh and at least one BASE.bvh, or --plan PLAN.csv")
        jobs = style_jobs(args.style, args.bases, out, settings)
    if not jobs:
        raise StylecompError(f"{args.plan}: the plan has no jobs")
    check_jobs(jobs)
    if args.workers is not None and args.workers < 0:
        raise StylecompError(f"--workers must be 0 or more, got {args.workers}")
    out.mkdir(parents=True, exist_ok=True)
    shown = Progress(len(jobs), quiet=args.quiet)
    if args.workers == 0:
        result = run_batch(jobs, None, force=args.force, progress=shown)
    else:
        with _client(args) as client:
            shown.where(client)
            result = run_batch(jobs, client, force=args.force, progress=shown)
    json_path, csv_path = write_batch_report(result, out)
    shown.close(result, csv_path)
    return result.exit_status


def _settings(args: argparse.Namespace, job_settings) -> dict:
    transfer_settings(args)  # the options' own checks, with their names (--amount, ...)
    decomposition_options(args)
    return job_settings(
        k=args.k,
        exact_k=args.exact_k,
        variance=args.variance,
        representation=args.representation,
        seed=args.seed,
        up=args.up,
        max_iter=args.max_iter,
        components=args.components,
        amount=args.amount,
        warp_dof=args.warp_dof,
        warp_band=args.warp_band,
        align=args.align,
        cutoff=args.cutoff,
        keep_feet=args.keep_feet,
        mask=args.mask,
    )


def _client(args: argparse.Namespace):
    from stylecomp.batch import local_client

    if args.scheduler is None:
        return local_client(args.workers)
    from distributed import Client

    try:
        return Client(args.scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise StylecompError(
            f"cannot reach the Dask scheduler at {args.scheduler}: "
            f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None


class Progress:
    """What the user sees while a batch runs: a bar with jobs done, failed and the time left on
    a terminal, a plain line per job otherwise, nothing but failures with ``--quiet``.

    Written here rather than with a progress-bar library: one status line on stderr is a few
    lines of code, and the command must say per job what a library's bar does not (which job
    failed, why, on which worker).
    """

    WIDTH = 24

    def __init__(self, total: int, *, quiet: bool = False, stream=None, out=None) -> None:
        self.total, self.quiet = total, quiet
        self.err = sys.stderr if stream is None else stream
        self.out = sys.stdout if out is None else out
        self.bar = not quiet and self.err.isatty()
        self.start = time.perf_counter()
        self.drawn = False

    def where(self, client) -> None:
        if not self.quiet:
            self.out.write(
                f"{_count(self.total, 'job')} on the Dask cluster at {client.scheduler.address} "
                f"({_count(len(client.nthreads()), 'worker')})\n"
            )
            self.out.flush()

    def __call__(self, entry, counts: dict) -> None:
        name = entry.job.output.name
        if entry.status == "failed" and (self.quiet or self.bar):
            self._clear()
            print(f"stylecomp: failed: {entry.message}", file=self.err)
        if self.quiet:
            return
        if self.bar:
            self._draw(counts)
            return
        tail = f"{entry.seconds:.2f} s on {entry.worker}" if entry.status == "ok" else entry.message
        self.out.write(f"[{counts['done']}/{self.total}] {entry.status:7} {name}: {tail}\n")
        self.out.flush()

    def _draw(self, c: dict) -> None:
        filled = int(self.WIDTH * c["done"] / max(self.total, 1))
        ran = c["ok"] + c["failed"]
        left = ""
        if ran and c["done"] < self.total:
            per_job = c["elapsed"] / max(c["done"], 1)
            left = f", {_clock(per_job * (self.total - c['done']))} left"
        self.err.write(
            f"\r[{'#' * filled}{'.' * (self.WIDTH - filled)}] {c['done']}/{self.total} done: "
            f"{c['ok']} ok, {c['failed']} failed, {c['skipped']} skipped{left}\x1b[K"
        )
        self.err.flush()
        self.drawn = True

    def _clear(self) -> None:
        if self.drawn:
            self.err.write("\r\x1b[K")
            self.drawn = False

    def close(self, result, csv_path: Path) -> None:
        if self.drawn:
            self.err.write("\n")
        if self.quiet:
            return
        c = result.counts
        self.out.write(
            f"{c['ok']} ok, {c['failed']} failed, {c['skipped']} skipped in {result.seconds:.1f} s; "
            f"table: {csv_path}\n"
        )


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"
