"""Running a batch: read the inputs, hand the jobs out, write every output atomically.

The client (this process) reads each input file once, however many jobs use it, and ships
its bytes with the job, so workers need no shared file system; workers answer with the BVH
text and the report (:func:`stylecomp.batch.work.run_job`); the client writes both with
:func:`stylecomp.io.files.write_text_atomic`, so an output is either absent or complete
whatever is killed when. Jobs are submitted as the cluster drains them: at most
``max_in_flight`` at a time are held by the client and the scheduler, so memory follows the
cluster's size, not the plan's length.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import uuid
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from stylecomp.batch.jobs import Job, check_jobs
from stylecomp.batch.work import pack, run_job
from stylecomp.io.files import write_text_atomic

STATUSES = ("ok", "failed", "skipped")

# The table's columns (batch-report.csv) after base, style, output, status, message, worker
# and seconds: the report's headline figures (stylecomp.batch.work.headline).
HEADLINE = (
    "posture_before",
    "posture_after",
    "posture_ratio",
    "worst_joint",
    "worst_joint_bend",
    "worst_joint_inputs",
    "skating_ratio",
    "jerk_ratio",
    "bone_error",
)
COLUMNS = ("base", "style", "output", "status", "message", "worker", "seconds") + HEADLINE


@dataclass
class Entry:
    """One job's line of the batch report."""

    job: Job
    status: str
    message: str = ""
    worker: str = ""
    seconds: float = 0.0
    headline: dict = field(default_factory=dict)
    hash: str = ""

    def to_dict(self) -> dict:
        """The entry as JSON types: :data:`COLUMNS`, then ``report``, ``hash``, ``where``."""
        d = {
            "base": str(self.job.base),
            "style": str(self.job.style),
            "output": str(self.job.output),
            "status": self.status,
            "message": self.message,
            "worker": self.worker,
            "seconds": round(self.seconds, 4),
        }
        d.update({k: self.headline.get(k) for k in HEADLINE})
        d.update({"report": str(self.job.report), "hash": self.hash, "where": self.job.where})
        return d


@dataclass
class BatchResult:
    """Every job's entry, in the jobs' order, and how the batch ran."""

    entries: list[Entry]
    seconds: float
    scheduler: str
    workers: int

    @property
    def counts(self) -> dict:
        c = Counter(e.status for e in self.entries)
        return {s: c.get(s, 0) for s in STATUSES}

    @property
    def exit_status(self) -> int:
        """0 when every job is ok or skipped, 1 when any failed."""
        return 1 if self.counts["failed"] else 0

    def to_dict(self) -> dict:
        from stylecomp import __version__

        return {
            "jobs": [e.to_dict() for e in self.entries],
            "counts": self.counts,
            "seconds": round(self.seconds, 3),
            "scheduler": self.scheduler,
            "workers": self.workers,
            "stylecomp": __version__,
        }


Progress = Callable[[Entry, dict], None]


def run_batch(
    jobs: Sequence[Job],
    client=None,
    *,
    force: bool = False,
    progress: Progress | None = None,
    max_in_flight: int | None = None,
    stop: Callable[[], bool] | None = None,
) -> BatchResult:
    """Run every job and write its output and report; return the entries.

    Parameters
    ----------
    jobs : sequence of Job
        Checked first (:func:`stylecomp.batch.jobs.check_jobs`).
    client : distributed.Client, optional
        Where the jobs run. None runs them one after another in this process (no Dask
        imported), for tests and small batches.
    force : bool
        Redo jobs whose output is up to date (by default they are ``skipped``: the output and
        its report exist and the report's hash of inputs and settings is unchanged).
    progress : callable, optional
        ``progress(entry, counts)`` after each job, where counts has ``done``, ``total``,
        ``ok``, ``failed``, ``skipped`` and ``elapsed`` (seconds).
    max_in_flight : int, optional
        Jobs submitted but not yet answered; default twice the cluster's threads plus two,
        followed as workers come and go.
    stop : callable, optional
        Polled between jobs; when it returns True no more jobs are started, the running ones
        are cancelled and the jobs not done are ``failed`` with "not run: the batch was stopped".

    Returns
    -------
    BatchResult
        Failed jobs have the one-line reason, naming the file; the other jobs still ran.
    """
    check_jobs(jobs)
    start = time.perf_counter()
    inputs = _Inputs(jobs)
    entries: list[Entry | None] = [None] * len(jobs)
    counts = {"done": 0, "total": len(jobs), "ok": 0, "failed": 0, "skipped": 0, "elapsed": 0.0}

    def record(i: int, entry: Entry) -> None:
        entries[i] = entry
        counts["done"] += 1
        counts[entry.status] += 1
        counts["elapsed"] = time.perf_counter() - start
        if progress is not None:
            progress(entry, dict(counts))

    def prepare(i: int):
        """The job's submission arguments, or None when it is already recorded."""
        job = jobs[i]
        taken, error = [], None
        for path in (job.base, job.style):  # both taken, so the cache counts both uses
            try:
                taken.append(inputs.take(path))
            except OSError as exc:
                error = error or exc
        if error is not None:
            record(i, Entry(job, "failed", f"{error.filename or job.base}: {error.strerror or error}"))
            return None
        (base, base_sha), (style, style_sha) = taken
        from stylecomp.batch.settings import job_hash

        digest = job_hash(base_sha, style_sha, job.settings)
        if not force:
            done = _up_to_date(job, digest)
            if done is not None:
                record(
                    i,
                    Entry(
                        job,
                        "skipped",
                        "unchanged since the run that wrote it",
                        done.get("worker", ""),
                        0.0,
                        done.get("headline", {}),
                        digest,
                    ),
                )
                return None
        return digest, (base, style, str(job.base), str(job.style), job.settings)

    def finish(i: int, digest: str, answer: dict) -> None:
        job = jobs[i]
        entry = Entry(
            job,
            answer["status"],
            answer.get("message", ""),
            answer.get("worker", ""),
            float(answer.get("seconds", 0.0)),
            hash=digest,
        )
        if entry.status == "ok":
            report = answer["report"]
            entry.headline = report.get("headline", {})
            report["files"] = {"base": str(job.base), "style": str(job.style), "output": str(job.output)}
            report["batch"] = {
                "hash": digest,
                "worker": entry.worker,
                "seconds": round(entry.seconds, 4),
                "headline": entry.headline,
            }
            try:
                job.output.parent.mkdir(parents=True, exist_ok=True)
                # The output first, its report (holding the hash) last: a run killed between
                # the two leaves an output without its report, which the next run redoes.
                write_text_atomic(job.output, answer["bvh"])
                write_text_atomic(job.report, json.dumps(report, indent=2) + "\n")
            except OSError as exc:
                entry.status, entry.message = "failed", f"{exc.filename}: {exc.strerror or exc}"
        record(i, entry)

    stopped = (lambda: False) if stop is None else stop
    if client is None:
        for i in range(len(jobs)):
            if stopped():
                break
            prepared = prepare(i)
            if prepared is not None:
                finish(i, prepared[0], run_job(*prepared[1]))
        scheduler, workers = "in-process", 1
    else:
        _run_on(client, jobs, prepare, finish, max_in_flight, stopped)
        scheduler, workers = client.scheduler.address, len(client.nthreads())
    for i, entry in enumerate(entries):
        if entry is None:
            record(i, Entry(jobs[i], "failed", "not run: the batch was stopped"))
    return BatchResult(entries, time.perf_counter() - start, scheduler, workers)


def _run_on(client, jobs, prepare, finish, max_in_flight, stopped) -> None:
    """Submit as the cluster drains, record answers as they come."""
    from distributed import as_completed
    from distributed.client import FutureCancelledError

    token = uuid.uuid4().hex[:8]
    pending: dict = {}
    queue = iter(range(len(jobs)))
    exhausted = False
    limit, checked = _limit(client, max_in_flight), time.monotonic()
    done = as_completed()

    def fill() -> None:
        nonlocal exhausted
        while not exhausted and len(pending) < limit and not stopped():
            i = next(queue, None)
            if i is None:
                exhausted = True
                return
            prepared = prepare(i)
            if prepared is None:
                continue
            digest, args = prepared
            future = client.submit(run_job, *args, key=f"stylecomp-job-{i}-{token}", pure=False)
            pending[future] = (i, digest)
            done.add(future)

    try:
        fill()
        for future in done:
            i, digest = pending.pop(future)
            try:
                answer = future.result()
            except FutureCancelledError:
                answer = {"status": "failed", "message": f"{jobs[i].base}: cancelled by the cluster"}
            except Exception as exc:  # noqa: BLE001 - KilledWorker and the like: this job only
                answer = {"status": "failed", "message": _cluster_failure(jobs[i], exc)}
            future.release()
            finish(i, digest, answer)
            if stopped():
                break
            if max_in_flight is None and time.monotonic() - checked > 2.0:
                limit, checked = _limit(client, None), time.monotonic()
            fill()
    finally:
        if pending:
            client.cancel(list(pending))


def _limit(client, max_in_flight: int | None) -> int:
    if max_in_flight is not None:
        return max(1, int(max_in_flight))
    return 2 * sum(client.nthreads().values()) + 2


def _cluster_failure(job: Job, exc: BaseException) -> str:
    name = type(exc).__name__
    if name == "KilledWorker":
        return (
            f"{job.base} <- {job.style}: every worker that ran this job died (killed, or out of "
            "memory); it was not retried further"
        )
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else name
    return f"{job.base} <- {job.style}: the cluster failed the job ({name}: {text})"


def _up_to_date(job: Job, digest: str) -> dict | None:
    """The job's batch record when its output exists and its report holds ``digest``."""
    try:
        if not job.output.is_file():
            return None
        with open(job.report, encoding="utf-8") as f:
            record = json.load(f).get("batch", {})
    except (OSError, ValueError, AttributeError):
        return None
    return record if isinstance(record, dict) and record.get("hash") == digest else None


class _Inputs:
    """Each input file read once: kept (compressed) while jobs still to be submitted use it,
    dropped after the last, so a long plan of distinct bases holds one at a time."""

    def __init__(self, jobs: Sequence[Job]) -> None:
        self.uses = Counter(_key(p) for job in jobs for p in (job.base, job.style))
        self.cache: dict[str, tuple[bytes, str]] = {}
        self.errors: dict[str, OSError] = {}

    def take(self, path: Path) -> tuple[bytes, str]:
        """(packed bytes, SHA-256 hex) of ``path``; OSError (the same one for every job that
        uses it) when it cannot be read."""
        key = _key(path)
        self.uses[key] -= 1
        if key in self.errors:
            raise self.errors[key]
        item = self.cache.get(key)
        if item is None:
            try:
                with open(path, "rb") as f:
                    data = f.read()
            except OSError as exc:
                self.errors[key] = exc
                raise
            item = (pack(data), hashlib.sha256(data).hexdigest())
            if self.uses[key] > 0:
                self.cache[key] = item
        if self.uses[key] <= 0:
            self.cache.pop(key, None)
        return item


def _key(path: Path) -> str:
    return os.path.normcase(os.path.abspath(path))


# ---------------------------------------------------------------------------- the batch report


def write_batch_report(result: BatchResult, folder: Path) -> tuple[Path, Path]:
    """Write ``batch-report.json`` (``{"jobs": [...], "counts", ...}``) and
    ``batch-report.csv`` (one row per job, :data:`COLUMNS`) into ``folder``, atomically."""
    import csv
    import io

    folder = Path(folder)
    data = result.to_dict()
    json_path, csv_path = folder / "batch-report.json", folder / "batch-report.csv"
    write_text_atomic(json_path, json.dumps(data, indent=2) + "\n")
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(COLUMNS)
    for job in data["jobs"]:
        writer.writerow(
            [
                "" if job[c] is None else (f"{job[c]:.6g}" if isinstance(job[c], float) else job[c])
                for c in COLUMNS
            ]
        )
    write_text_atomic(csv_path, text.getvalue())
    return json_path, csv_path
