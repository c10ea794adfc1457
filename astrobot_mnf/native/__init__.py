"""Compiled kernels: ahead-of-time extensions (no numba at run time), numba's JIT otherwise.

See :mod:`astrobot_mnf.native.kernels` (the ``@kernel`` decorator and how a kernel
resolves) and :mod:`astrobot_mnf.native.build` (the ``numba.pycc`` build).
"""

from astrobot_mnf.native.kernels import KERNEL_ENV, kernel, kernel_mode

__all__ = ["KERNEL_ENV", "kernel", "kernel_mode"]
