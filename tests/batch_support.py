"""A real Dask cluster on localhost for the batch tests: a ``dask scheduler`` and ``dask
worker`` processes, started as a user starts them, listening on 127.0.0.1 only.

Workers run without a nanny, so a SIGKILLed worker stays dead (a nanny would restart it) and
its jobs must be rerun on the others. Every process gets this project on PYTHONPATH, so the
workers import the stylecomp under test, as an installed one would be imported on a cluster.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from paths import PROJECT

SAMPLES = PROJECT / "data" / "samples"
START_TIMEOUT = 90.0


def project_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(PROJECT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    )
    return env


def damaged_copy(source: Path, target: Path) -> Path:
    """``source`` cut off in the middle of its motion data: a truncated take."""
    lines = source.read_text().splitlines(keepends=True)
    target.write_text("".join(lines[: len(lines) - 40]))
    return target


class Cluster:
    """``dask scheduler`` plus ``workers`` ``dask worker`` processes; :meth:`close` ends them all."""

    def __init__(self, folder: Path, workers: int = 2) -> None:
        self.folder = Path(folder)
        self.file = self.folder / "scheduler.json"
        self.log = open(self.folder / "cluster.log", "ab")
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.scheduler = self._start(
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(self.file),
        )
        deadline = time.monotonic() + START_TIMEOUT
        while not self.file.exists():
            if time.monotonic() > deadline or self.scheduler.poll() is not None:
                self.close()
                raise RuntimeError("the dask scheduler did not start: " + self.log_text())
            time.sleep(0.1)
        time.sleep(0.2)  # the file is written in one go, but let its writer finish
        self.address = json.loads(self.file.read_text())["address"]
        for _ in range(workers):
            self.add_worker()

    def _start(self, module: str, *args: str) -> subprocess.Popen:
        proc = subprocess.Popen(
            [sys.executable, "-m", module, *args],
            cwd=self.folder,
            env=project_env(),
            stdout=self.log,
            stderr=self.log,
            start_new_session=True,
        )
        self.procs.append(proc)
        return proc

    def add_worker(self) -> subprocess.Popen:
        proc = self._start(
            "distributed.cli.dask_worker",
            "--scheduler-file",
            str(self.file),
            "--nthreads",
            "1",
            "--no-nanny",
            "--host",
            "127.0.0.1",
            "--no-dashboard",
            "--death-timeout",
            "60",
        )
        self.workers.append(proc)
        return proc

    def client(self, workers: int | None = None):
        from distributed import Client

        client = Client(self.address, timeout="30s")
        alive = sum(p.poll() is None for p in self.workers)
        client.wait_for_workers(alive if workers is None else workers, timeout=START_TIMEOUT)
        return client

    def log_text(self) -> str:
        self.log.flush()
        return (self.folder / "cluster.log").read_text(errors="replace")[-3000:]

    def close(self) -> None:
        """Workers first, then the scheduler (a worker told to stop while its scheduler is
        going away waits for it); whatever has not stopped in 5 s is killed."""
        workers = [p for p in self.procs if p is not self.scheduler]
        for group in (workers, [self.scheduler]):
            for proc in group:
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGTERM)
            for proc in group:
                try:
                    proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait(timeout=15)
        self.log.close()
