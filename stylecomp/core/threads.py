"""The engine's BLAS threads: one, for every computation in the process.

OpenBLAS gives a matrix product different last digits on one thread and on two (a
500 x 76 by 76 x 76 product differs by 1.4e-14 on the development machine). The engine used
to hold BLAS to one thread only while a decomposition was fitted, process-wide, so anything
computed at the same moment in another thread (the editor evaluates and exports in workers
while a refit runs; a test suite runs what an earlier test's worker left going) took one
thread or two by timing: the editor's export of a transfer and ``stylecomp transfer`` on the
same files, and a batch on a Dask cluster and the same batch in one process, wrote different
last digits from one run to the next. One thread throughout makes every result the same
wherever and whenever it is computed. It costs nothing measurable: the engine's matrices are a
few hundred frames by ~100 columns, far below the size where BLAS threads pay, and on busy
cores spinning BLAS threads made a fit several times slower (``docs/performance.md``).

``STYLECOMP_BLAS_THREADS`` sets another count (``0`` leaves the process's own): for a program
that embeds the engine and wants its BLAS threads for its own work, at the price of results
that may differ in the last digits between runs.
"""

from __future__ import annotations

import os
import warnings

#: The environment variable that overrides the engine's BLAS thread count.
ENV = "STYLECOMP_BLAS_THREADS"


def blas_threads() -> int | None:
    """The count asked for: 1 unless :data:`ENV` says otherwise; None leaves BLAS alone."""
    value = os.environ.get(ENV, "").strip()
    if not value:
        return 1
    try:
        n = int(value)
    except ValueError:
        warnings.warn(f"{ENV}={value!r} is not a whole number; using 1", RuntimeWarning, stacklevel=2)
        return 1
    return None if n <= 0 else n


#: What BLAS libraries read when they load (scipy's own OpenBLAS loads with scipy.linalg,
#: after the engine's import; numpy's is loaded already and is limited directly).
_LOAD_TIME_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")


def limit_blas() -> None:
    """Hold the process's BLAS pools to :func:`blas_threads` (at the engine's import): those
    loaded now through threadpoolctl, those loaded later through the variables they read
    when they load (which child processes, a batch's local Dask workers, inherit)."""
    n = blas_threads()
    if n is None:
        return
    for name in _LOAD_TIME_VARIABLES:
        os.environ[name] = str(n)
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n, user_api="blas")
