"""The one place that decides how the per-step kernels run: numba, or the numpy references.

Every hot loop has a numpy reference (in the module of its concept) and a compiled form
in a *kernel module*: a module of this package named ``compiled`` or ``*_compiled``
(:func:`kernel_modules` finds them; nobody keeps a list). Kernel modules decorate their
functions with :func:`jit` and import numba when they are imported, so nothing imports
them unless :func:`compiled` said yes: a numpy-only run never loads numba.

``ASTROBOT_MNF_KERNEL`` chooses: ``auto`` (default, also ``compiled``, ``numba`` or
``jit``): numba's compiled kernels when numba imports, else the numpy references with a
one-line note; ``numpy``: the references. The choice is made once per process for each
value of the variable (tests switch it); both give the same results bit for bit.

The compiled code is cached by numba on disk, in a directory keyed by a hash of every
kernel module's source and the numba, numpy and Python versions (:func:`cache_dir`):
numba checks a cached function only against its own file, and kernels call helpers of
other kernel modules, so a per-version directory keeps an edited helper from reaching a
stale caller. The first run after an install compiles (tens of seconds; ``astrobot-mnf
build-kernels`` does it ahead), later processes load the cache. numba needs no C
compiler.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import sys
from contextlib import contextmanager
from pathlib import Path

from astrobot_mnf.errors import InputError

#: Environment variable that selects the kernels (see the module docstring).
KERNEL_ENV = "ASTROBOT_MNF_KERNEL"
#: Environment variable naming the directory of numba's cache (default: the user cache).
CACHE_ENV = "ASTROBOT_MNF_CACHE_DIR"
MODES = ("auto", "numpy")
_ALIASES = {"": "auto", "compiled": "auto", "numba": "auto", "jit": "auto"}
#: Options of every compiled function.
JIT_OPTIONS = {"cache": True, "error_model": "numpy"}

_DECIDED: dict[str, bool] = {}  # mode -> whether the compiled kernels run
_KEY: list[str] = []  # the cache key, computed once


def mode() -> str:
    """The kernel choice of ``ASTROBOT_MNF_KERNEL``: ``auto`` or ``numpy``.

    Raises
    ------
    InputError
        For any other value.
    """
    raw = os.environ.get(KERNEL_ENV, "")
    value = _ALIASES.get(raw.strip().lower(), raw.strip().lower())
    if value not in MODES:
        raise InputError(f"{KERNEL_ENV}: expected auto, compiled or numpy (or unset), got {raw!r}")
    return value


def compiled() -> bool:
    """Whether the compiled kernels run (decided once per process and value of the variable)."""
    m = mode()
    if m not in _DECIDED:
        ok = m == "auto" and _numba_installed()
        if ok:
            repair_cache()
            _announce()
            with without_blas_probe():  # numba's first compile or cache load imports it
                import numba.np.arraymath  # noqa: F401
        if m == "numpy":
            logging.getLogger("astrobot_mnf").debug(
                "kernels: the numpy references (%s=numpy)", KERNEL_ENV
            )
        if m == "auto" and not ok:
            logging.getLogger("astrobot_mnf").warning(
                "numba is not installed; running the numpy reference kernels (slower)"
            )
        _DECIDED[m] = ok
    return _DECIDED[m]


def _announce() -> None:
    """The stage line (``-v``) and debug record (``-vv``) of the kernels' first use:
    compiling them (an empty cache: the first run after an install or an upgrade) or
    loading them from numba's cache."""
    log = logging.getLogger("astrobot_mnf")
    if not log.isEnabledFor(logging.INFO):
        return
    directory = cache_dir()
    cached = sum(1 for _ in Path(directory).rglob("*.nbi")) if os.path.isdir(directory) else 0
    if cached:
        log.info("loading the compiled kernels from the cache %s", directory)
    else:
        log.info(
            "compiling the kernels with numba into %s (30-80 s, once per install; "
            "'astrobot-mnf build-kernels' does it ahead)",
            directory,
        )
    log.debug("kernels: numba (%s), %d cached functions in %s", mode(), cached, directory)


def _numba_installed() -> bool:
    try:
        return importlib.util.find_spec("numba") is not None
    except ValueError:  # sys.modules["numba"] is None: imports of it are blocked
        return False


def reset() -> None:
    """Forget the decisions (tests that change what numba's import finds)."""
    _DECIDED.clear()


def kernel_modules() -> list[str]:
    """Names of every kernel module of the package (``compiled`` / ``*_compiled``), sorted.

    Found on disk, without importing anything (importing the subpackages would load
    h5py, matplotlib and the rest).
    """
    root = Path(__file__).resolve().parent
    out = []
    for path in root.rglob("*.py"):
        if path.stem == "compiled" or path.stem.endswith("_compiled"):
            rel = path.relative_to(root.parent).with_suffix("")
            out.append(".".join(rel.parts))
    return sorted(out)


def cache_key() -> str:
    """Hash (hex) of every kernel module's source and the numba, numpy, Python versions."""
    if not _KEY:
        import numba
        import numpy

        h = hashlib.sha256()
        for name in kernel_modules():
            h.update(name.encode())
            with open(importlib.util.find_spec(name).origin, "rb") as f:
                h.update(f.read())
        h.update(f"numba={numba.__version__};numpy={numpy.__version__};".encode())
        h.update(f"{sys.implementation.cache_tag};{sys.platform}".encode())
        _KEY.append(h.hexdigest())
    return _KEY[0]


def cache_dir() -> str:
    """numba's cache directory of the current kernel sources (see the module docstring)."""
    if os.environ.get(CACHE_ENV):
        base = os.environ[CACHE_ENV]
    else:
        user = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = os.path.join(user, "astrobot-mnf", "numba")
    return os.path.join(base, cache_key()[:20])


def repair_cache(directory: str | None = None) -> list[str]:
    """Delete damaged entries of numba's cache (an index or code file cut short by a
    full disk or a killed writer) so that numba compiles them again.

    numba raises from deep inside a call on such a file (``EOFError``, an unpickling
    error), so every run would fail. Each file is a pickle, which starts with the
    protocol opcode and ends with the STOP opcode: a file that does not (an empty or a
    truncated one) is removed with its function's other files, and one line says so.
    Only two bytes of each file are read (unpickling them all would cost a second).
    Returns the removed paths.
    """
    root = Path(directory or cache_dir())
    if not root.is_dir():
        return []
    files = sorted(root.rglob("*.nb[ic]"))
    bad = {p.name.split(".py", 1)[0] for p in files if not _whole_pickle(p)}
    removed = []
    for path in files:
        if path.name.split(".py", 1)[0] in bad:  # "module.function-line"
            path.unlink(missing_ok=True)
            removed.append(str(path))
    if removed:
        logging.getLogger("astrobot_mnf").warning(
            "%d damaged file(s) in the kernel cache %s were removed; they compile again",
            len(removed), root,
        )  # fmt: skip
    return removed


def _whole_pickle(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            first = f.read(1)
            f.seek(-1, os.SEEK_END)
            return first == b"\x80" and f.read(1) == b"."
    except OSError:
        return False


def jit(func):
    """``numba.njit`` with the toolkit's options and cache directory; for kernel modules.

    Dispatchers compile lazily, one specialisation per argument types, on the first
    call with those types (then from the on-disk cache); callers pass C-contiguous
    float64 / intp / bool arrays so that a run needs one specialisation of each.
    """
    import numba

    with _numba_cache_dir(numba):  # the cache locator reads it when the dispatcher is made
        return numba.njit(**JIT_OPTIONS)(func)


@contextmanager
def _numba_cache_dir(numba):
    old = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = cache_dir()
    try:
        yield
    finally:
        numba.config.CACHE_DIR = old


def load_all() -> list[str]:
    """Import every kernel module (their dispatchers compile on first call); their names."""
    names = kernel_modules()
    for name in names:
        importlib.import_module(name)
    return names


#: The module numba imports to learn whether BLAS is available.
_BLAS_PROBE = "scipy.linalg.cython_blas"


@contextmanager
def without_blas_probe():
    """Let numba's first compile or cache load skip its BLAS probe (all of scipy.linalg).

    On its first compile or cache load in a process numba imports ``numba.np.arraymath``,
    which imports ``scipy.linalg`` only to learn whether BLAS exists: 0.18 s of a 0.5 s
    start. The kernels call no BLAS. While this context is active that import fails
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
