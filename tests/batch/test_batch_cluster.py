"""``stylecomp batch`` on a real Dask cluster: a ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1, started by the tests, and the command's own LocalCluster.

What a user running overnight relies on: a worker SIGKILLed mid-run costs time, not jobs,
and the outputs are the same bytes as a run in one process; a damaged clip fails alone;
a client SIGKILLed mid-batch leaves no partial output and the re-run does only what is
missing; the client holds a bounded number of jobs, not the whole plan.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from batch_support import PROJECT, SAMPLES, Cluster, damaged_copy, project_env

from stylecomp.batch import job_settings, run_batch
from stylecomp.batch.jobs import Job
from stylecomp.io.bvh import read_bvh

pytest.importorskip("distributed")
pytestmark = pytest.mark.slow

CLIPS = [SAMPLES / f"{n}.bvh" for n in ("walk", "sneak", "run", "oldwalk")]


def _matrix(out: Path) -> list[Job]:
    """Every bundled clip onto every other, 12 jobs."""
    settings = job_settings()
    return [Job(b, s, out / f"{b.stem}__{s.stem}.bvh", settings) for s in CLIPS for b in CLIPS if b != s]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, bytes]:
    """The outputs of the same jobs run in this process: what every cluster run must write."""
    out = tmp_path_factory.mktemp("reference")
    result = run_batch(_matrix(out))
    assert result.exit_status == 0
    return {e.job.output.name: e.job.output.read_bytes() for e in result.entries}


@pytest.fixture
def cluster(tmp_path):
    (tmp_path / "cluster").mkdir()
    cluster = Cluster(tmp_path / "cluster", workers=2)
    yield cluster
    cluster.close()


def test_a_worker_killed_mid_run_costs_no_job(cluster, reference, tmp_path):
    out = tmp_path / "out"
    bad = damaged_copy(SAMPLES / "walk.bvh", tmp_path / "damaged.bvh")
    jobs = _matrix(out) + [Job(bad, SAMPLES / "sneak.bvh", out / "damaged__sneak.bvh", job_settings())]
    killed = {}
    with cluster.client(2) as client:
        pids = client.run(os.getpid)  # worker address -> process id

        def kill_one(entry, counts):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:  # a worker that holds jobs right now
                killed["address"], killed["jobs"] = busy[0], len(client.processing()[busy[0]])
                os.kill(pids[busy[0]], signal.SIGKILL)

        result = run_batch(jobs, client, progress=kill_one)
    assert killed, "no worker held a job to kill"
    victim = next(p for p in cluster.workers if p.pid == pids[killed["address"]])
    assert victim.wait(timeout=10) == -signal.SIGKILL
    statuses = {e.job.output.name: e for e in result.entries}
    bad_entry = statuses.pop("damaged__sneak.bvh")
    assert bad_entry.status == "failed" and bad_entry.message.startswith(f"{bad}:")
    assert all(e.status == "ok" for e in statuses.values()), [e.message for e in statuses.values()]
    for name, data in reference.items():
        assert (out / name).read_bytes() == data, name
    # The killed worker's jobs were done by the one left.
    survivor = next(w for w in pids if w != killed["address"])
    workers = {e.worker for e in statuses.values()}
    assert survivor in workers and workers <= set(pids)


def test_the_client_holds_a_bounded_number_of_jobs(cluster, tmp_path):
    """12 jobs with at most 3 in flight: the scheduler never holds more than 3 tasks."""
    out = tmp_path / "out"
    jobs = [
        Job(SAMPLES / "walk.bvh", SAMPLES / "sneak.bvh", out / f"walk_{i:02d}.bvh", job_settings(seed=i))
        for i in range(12)
    ]
    held = []
    with cluster.client(2) as client:

        def count(entry, counts):
            held.append(client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)))

        result = run_batch(jobs, client, max_in_flight=3, progress=count)
    assert result.counts["ok"] == 12
    assert max(held) <= 3 and len(held) == 12


def test_a_client_killed_mid_batch_leaves_no_partial_output(cluster, reference, tmp_path):
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "stylecomp",
        "batch",
        "--scheduler",
        cluster.address,
        "-o",
        str(out),
        "--style",
        str(SAMPLES / "sneak.bvh"),
    ]
    # Sixteen copies of the walk, so the batch is still running when the first reports land.
    copies = []
    for i in range(16):
        copy = tmp_path / "clips" / f"walk{i:02d}.bvh"
        copy.parent.mkdir(exist_ok=True)
        copy.write_bytes((SAMPLES / "walk.bvh").read_bytes())
        copies.append(copy)
    expected = reference["walk__sneak.bvh"]
    proc = subprocess.Popen(
        command + [str(c) for c in copies],
        cwd=PROJECT,
        env=project_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while len(list(out.glob("*.json"))) < 2:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "no job finished in time"
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    proc.stderr.close()
    written = sorted(out.glob("*.bvh"))
    assert 2 <= len(written) < 16, "the batch was not killed mid-way"
    for path in written:  # complete or absent: never half a file
        assert path.read_bytes() == expected, path.name
    complete = {p.stem for p in out.glob("*.json") if p.name != "batch-report.json"}
    assert not (out / "batch-report.json").exists()
    rerun = subprocess.run(
        command + [str(c) for c in copies],
        cwd=PROJECT,
        env=project_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert rerun.returncode == 0, rerun.stderr
    rows = list(csv.DictReader((out / "batch-report.csv").read_text().splitlines()))
    skipped = {Path(r["output"]).stem for r in rows if r["status"] == "skipped"}
    assert skipped == complete
    assert {r["status"] for r in rows if Path(r["output"]).stem not in complete} == {"ok"}
    for path in out.glob("walk*.bvh"):
        assert path.read_bytes() == expected


def test_the_command_on_its_own_local_cluster(reference, tmp_path):
    """The default: the command starts a LocalCluster of processes, runs, and closes it."""
    out = tmp_path / "out"
    bad = damaged_copy(SAMPLES / "run.bvh", tmp_path / "damaged.bvh")
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "stylecomp",
            "batch",
            "--workers",
            "2",
            "-o",
            str(out),
            "--style",
            str(SAMPLES / "sneak.bvh"),
            str(SAMPLES / "walk.bvh"),
            str(bad),
            str(SAMPLES / "run.bvh"),
        ],
        cwd=PROJECT,
        env=project_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 1, run.stderr
    assert "on the Dask cluster at tcp://127.0.0.1:" in run.stdout and "(2 workers)" in run.stdout
    assert "Traceback" not in run.stderr
    data = json.loads((out / "batch-report.json").read_text())
    assert [j["status"] for j in data["jobs"]] == ["ok", "failed", "ok"]
    assert data["jobs"][1]["message"].startswith(f"{bad}:")
    assert all(j["worker"].startswith("tcp://127.0.0.1:") for j in data["jobs"] if j["status"] == "ok")
    assert (out / "walk__sneak.bvh").read_bytes() == reference["walk__sneak.bvh"]
    assert (out / "run__sneak.bvh").read_bytes() == reference["run__sneak.bvh"]
    read_bvh(out / "walk__sneak.bvh")
