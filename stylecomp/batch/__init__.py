"""Batch style transfer on Dask: many bases, one style or a plan, on one machine or a cluster.

This is the engine behind ``stylecomp batch`` and the editor's File > Batch...; it imports no
Qt, and ``distributed`` only where a cluster is used. See docs/batch.md for the command.

Example
-------
In-process, one job after another (no Dask)::

    from stylecomp.batch import job_settings, run_batch, style_jobs, write_batch_report

    jobs = style_jobs("old.bvh", ["walk1.bvh", "walk2.bvh"], "out", job_settings(amount=0.8))
    result = run_batch(jobs)
    write_batch_report(result, "out")

On a cluster of your own (the client reads the files and ships their bytes; the workers
need stylecomp installed, not the files)::

    from distributed import Client

    with Client("tcp://scheduler:8786") as client:
        result = run_batch(jobs, client)

or on a local cluster of processes, one thread each (what the command does by default)::

    with local_client(workers=4) as client:
        result = run_batch(jobs, client)

``result.entries`` holds one :class:`Entry` per job, in the jobs' order: ``status`` ``ok``,
``failed`` (``message`` says why, naming the file) or ``skipped`` (its output and report
exist, and the report's hash of the inputs' bytes and the settings is unchanged; ``force=True``
redoes it). Every output is written atomically by the client, with its JSON report beside it.
"""

from __future__ import annotations

from contextlib import contextmanager

from stylecomp.batch.engine import COLUMNS, BatchResult, Entry, run_batch, write_batch_report
from stylecomp.batch.jobs import Job, check_jobs, output_name, read_plan, style_jobs
from stylecomp.batch.settings import DEFAULTS, job_settings

__all__ = [
    "COLUMNS",
    "DEFAULTS",
    "BatchResult",
    "Entry",
    "Job",
    "check_jobs",
    "job_settings",
    "local_client",
    "output_name",
    "read_plan",
    "run_batch",
    "style_jobs",
    "write_batch_report",
]


@contextmanager
def local_client(workers: int | None = None, *, quiet: bool = True):
    """A ``distributed.Client`` on a ``LocalCluster`` of ``workers`` processes (default: the
    usable cores), one thread each, listening on 127.0.0.1 only and without a dashboard;
    closed, workers and all, when the block ends.

    One thread per process because a job is numpy and scikit-learn work that holds BLAS to one
    thread (:mod:`stylecomp.core.decompose`): processes, not threads, give the parallelism.
    """
    import logging

    from distributed import Client, LocalCluster

    if workers is None:
        workers = _usable_cores()
    cluster = LocalCluster(
        n_workers=int(workers),
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR if quiet else logging.WARNING,
    )
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _usable_cores() -> int:
    import os

    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)
