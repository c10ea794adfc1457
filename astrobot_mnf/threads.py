"""Thread limits of the numerical libraries, set before numpy is first imported.

Every process of the toolkit computes on one core: the per-step kernels are serial,
and batches scale by running one worker process per core. A multi-threaded BLAS
gains nothing here but costs its thread pool's start in every process (a sixth of
numpy's import on a 2-core machine) and oversubscribes the cores under a batch.
Values the user has set are kept.
"""

from __future__ import annotations

import os

#: The variables that cap OpenBLAS, MKL and OpenMP thread pools.
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def limit_threads() -> None:
    """Set each of :data:`THREAD_VARS` to 1 unless the environment already sets it.

    Takes effect only before numpy is imported (the libraries read them once), and is
    inherited by the processes started afterwards.
    """
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")
