"""Results do not depend on which thread computes them, or when (``stylecomp.core.threads``).

OpenBLAS gives a matrix product other last digits on one thread than on two. The engine held
BLAS to one thread only while it fitted, process-wide, so a result computed while another
thread fitted (the editor exports in a worker while a refit runs) took one thread or two by
timing: the editor's export and ``stylecomp transfer`` on the same files, and a batch on a
Dask cluster and in one process, differed in the last digits from run to run
(``tests/app/test_app_reference_frames.py`` failed on its own, ``tests/batch/test_batch_cluster.py``
after the editor's tests). Now every BLAS pool is held to one thread for good.
"""

from __future__ import annotations

import os
import subprocess
import sys

from stylecomp.core.threads import ENV


def _pools(env: dict) -> list[int]:
    """The BLAS pools' thread counts in a fresh process that imports the engine and scipy."""
    code = (
        "import stylecomp.core, scipy.linalg, sklearn.decomposition\n"
        "from threadpoolctl import threadpool_info\n"
        "print(*[p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'])"
    )
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    return [int(n) for n in run.stdout.split()]


def _clean_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS") and k != ENV}
    env.update(extra)
    return env


def test_every_blas_pool_is_held_to_one_thread_even_those_loaded_later():
    # numpy's OpenBLAS is loaded before the engine's import, scipy's own after it.
    pools = _pools(_clean_env())
    assert pools and all(n == 1 for n in pools), pools


def test_a_program_embedding_the_engine_can_keep_its_own_blas_threads():
    cores = len(os.sched_getaffinity(0))
    pools = _pools(_clean_env(**{ENV: "0"}))
    assert pools and all(n == cores for n in pools) or cores == 1, pools
