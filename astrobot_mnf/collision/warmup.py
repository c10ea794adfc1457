"""Loading the compiled kernels at the start of a process, as cheaply as possible.

Kept apart from :mod:`astrobot_mnf.collision.compiled` (the kernels themselves):
this is about what numba does on its first kernel load in a process.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager

import numpy as np

from astrobot_mnf.collision.compiled import compiled_pair_clearances
from astrobot_mnf.collision.model import CollisionModel


def warm_up() -> float:
    """Compile (or load from the on-disk cache) the kernel now; returns the seconds taken.

    Meant for an install step or a worker's start-up, so that the first planning step
    does not pay the compile time (seconds, once per install) or the load time.
    """
    import time

    from astrobot_mnf.layout.hexgrid import preset_layout

    t0 = time.perf_counter()
    model = CollisionModel(preset_layout("demo-19"))
    rows = (np.arange(len(model.rr_pairs)), np.arange(len(model.rf_pairs)), np.arange(2))
    with without_blas_probe():
        compiled_pair_clearances(model, model.prepare(model.arrays.fold), *rows, gradients=True)
    return time.perf_counter() - t0


#: The module numba imports to learn whether BLAS is available.
_BLAS_PROBE = "scipy.linalg.cython_blas"


@contextmanager
def without_blas_probe():
    """Let numba's first kernel load skip its BLAS probe (an import of all of scipy.linalg).

    On its first compile or cache load in a process numba imports ``numba.np.arraymath``,
    which imports ``scipy.linalg`` only to learn whether BLAS exists: 0.18 s of a 0.5 s
    start. Our kernels call no BLAS. While this context is active that import fails
    fast, so numba records "no BLAS", which only makes ``np.dot``-like inner products
    in *other* jitted code fall back to a plain loop (the same values). Nothing changes
    when scipy.linalg is already imported, and the import works again afterwards.
    """
    if _BLAS_PROBE in sys.modules or "numba.np.arraymath" in sys.modules:
        yield
        return
    sys.modules[_BLAS_PROBE] = None  # makes ``import`` raise ImportError at once
    try:
        yield
    finally:
        if sys.modules.get(_BLAS_PROBE, 0) is None:
            del sys.modules[_BLAS_PROBE]
