"""Build the ahead-of-time (AOT) extensions of the compiled kernels with ``numba.pycc``.

``python -m astrobot_mnf.native.build`` (or ``astrobot-mnf build-kernels``) compiles
each kernel module's entry points into one C extension per module, in the directory
:func:`~astrobot_mnf.native.kernels.kernel_dir` names, keyed by the module's source
(:func:`~astrobot_mnf.native.kernels.build_key`). Later processes load these and never
import numba. Building needs numba, setuptools and a C compiler; without them the
kernels stay on numba's JIT.

Each entry point is exported through a one-line function that calls the entry point's
own ``njit(error_model="numpy")`` dispatcher, so the exported code has exactly the
JIT's semantics (pycc compiles exported functions with the default error model).
"""

from __future__ import annotations

import importlib
import os
import shutil
import sys
import sysconfig
import tempfile
import time
import warnings

from astrobot_mnf.native.kernels import (
    REGISTRY,
    extension_name,
    extension_path,
    foreign_helpers,
    jit_module,
    kernel_dir,
)

#: Modules holding kernels: everything the AOT build compiles.
KERNEL_MODULES = (
    "astrobot_mnf.collision.compiled",
    "astrobot_mnf.coordination.direction",
    "astrobot_mnf.coordination.guard_kernel",
    "astrobot_mnf.potentials.compiled",
    "astrobot_mnf.numerics",
)


class BuildError(RuntimeError):
    """The AOT build could not run (no numba, setuptools or C compiler) or failed."""


def compiler_available() -> bool:
    """Whether the C compiler Python's build configuration names is on the PATH."""
    cc = (sysconfig.get_config_var("CC") or "cc").split()
    return bool(cc) and shutil.which(cc[0]) is not None


def build_all(directory: str | None = None, force: bool = False, log=None) -> dict:
    """Build the AOT extension of every kernel module that has none for its source.

    Parameters
    ----------
    directory : str, optional
        Where to write the builds (default :func:`kernel_dir`).
    force : bool
        Rebuild even where a build exists.
    log : callable, optional
        ``log(str)`` for one line per module.

    Returns
    -------
    dict
        Module name -> ``(path, seconds)``; seconds is 0.0 for a build already present.

    Raises
    ------
    BuildError
        Without numba, setuptools or a C compiler, or when pycc fails.
    """
    directory = directory or kernel_dir()
    out = {}
    for name in KERNEL_MODULES:
        importlib.import_module(name)
        path = extension_path(name, directory)
        if os.path.exists(path) and not force:
            out[name] = (path, 0.0)
            continue
        t0 = time.perf_counter()
        build_module(name, path)
        out[name] = (path, time.perf_counter() - t0)
        if log is not None:
            log(f"built {name} in {out[name][1]:.1f} s: {path}")
    return out


def build_module(module: str, path: str) -> None:
    """Compile the entry points of kernel module ``module`` into the extension ``path``."""
    try:
        with warnings.catch_warnings():
            # "The 'pycc' module is pending deprecation" (numba >= 0.57): known, and this
            # build is the only place that uses it
            warnings.simplefilter("ignore", PendingDeprecationWarning)
            from numba.pycc import CC
    except ImportError as e:  # numba or setuptools missing
        raise BuildError(f"cannot build the AOT kernels: {e}") from e
    if not compiler_available():
        raise BuildError("cannot build the AOT kernels: no C compiler found")
    mod = sys.modules[module]
    saved = _kernel_state(module)
    tmp = None
    try:
        # uncached dispatchers: pycc links the helpers' LLVM IR, which a cache load lacks
        disp = jit_module(module, cache=False)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=".build-", dir=os.path.dirname(path))
        cc = CC(extension_name(module), source_module=mod)
        cc.output_dir = tmp
        for k in REGISTRY[module]:
            if k.args is None:
                continue
            sig = _signature(disp[k.name], k.args)
            cc.export(k.name, sig)(_forwarder(disp[k.name], len(k.args)))
        try:
            cc.compile()
        except Exception as e:  # distutils / linker errors come in many types
            raise BuildError(f"cannot build the AOT kernels of {module}: {e}") from e
        built = os.path.join(tmp, os.path.basename(path))
        os.replace(built, path)  # atomic: a concurrent reader sees the whole file or none
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        _restore(saved)


def _kernel_state(module: str) -> list:
    """What building ``module`` changes: the module globals and resolutions of its own
    kernels, of the modules whose helpers it calls, and its bindings of those helpers."""
    mods = [module, *sorted({k.module for k in foreign_helpers(module).values()})]
    state = [(sys.modules[m], k.name, getattr(sys.modules[m], k.name), k, k._impl)
             for m in mods for k in REGISTRY[m]]  # fmt: skip
    state += [(sys.modules[module], n, h, None, None) for n, h in foreign_helpers(module).items()]
    return state


def _restore(state: list) -> None:
    for mod, name, value, k, impl in state:
        setattr(mod, name, value)
        if k is not None:
            k._impl = impl


def _signature(dispatcher, args):
    """``return_type(*args)`` of an entry point, its return type as numba infers it."""
    from numba import types

    scalars = {"f8": types.float64, "intp": types.intp, "b1": types.boolean}
    argtys = tuple(types.Array(scalars[t], ndim, "C") if ndim else scalars[t] for t, ndim in args)
    dispatcher.compile(argtys)
    return dispatcher.overloads[argtys].signature.return_type(*argtys)


def _forwarder(dispatcher, n: int):
    """A function of ``n`` arguments that calls ``dispatcher`` (what pycc exports)."""
    names = ", ".join(f"a{i}" for i in range(n))
    env = {"_f": dispatcher}
    exec(f"def forward({names}):\n    return _f({names})\n", env)  # noqa: S102
    return env["forward"]


def main(argv: list[str] | None = None) -> int:
    """``python -m astrobot_mnf.native.build [--force] [--dir DIR]``."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m astrobot_mnf.native.build")
    p.add_argument("--force", action="store_true", help="rebuild existing builds")
    p.add_argument("--dir", default=None, help="build directory (default: the user cache)")
    a = p.parse_args(argv)
    try:
        build_all(a.dir, a.force, log=print)
    except BuildError as e:
        print(f"{e}; the kernels stay on numba's JIT", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
