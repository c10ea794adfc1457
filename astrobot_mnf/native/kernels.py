"""The ``@kernel`` decorator: compiled kernels that load without importing numba.

A module marks its compiled functions with :func:`kernel` instead of ``numba.njit``.
Nothing is compiled or imported at module import. On a kernel's first call from Python
it resolves, once per process, to

* the ahead-of-time (AOT) extension of its module (``numba.pycc``, built by
  :mod:`astrobot_mnf.native.build`) when one is built for the module's current source:
  numba and llvmlite are then never imported; or else
* real ``numba.njit(cache=True, error_model="numpy")`` dispatchers of every kernel of
  the module, written over the module's globals, so that jitted code calling a helper
  sees a dispatcher (numba cannot call a Python wrapper from compiled code).

``ASTROBOT_MNF_KERNEL`` chooses: ``auto`` (default, also ``compiled``): AOT if built,
else JIT; ``aot``: the AOT extension or an error; ``jit``: numba's JIT; ``numpy``:
the callers use their numpy references (a direct call of a kernel then JIT-compiles).

A kernel may call a helper kernel of another module (imported by name, ``from
astrobot_mnf.collision.compiled import _place``): that module is jitted first and the
name is bound to its dispatcher; the AOT build compiles the helper's code into this
module's extension.

An extension is keyed by a hash of its module's source file, the values of the global
constants its kernels read (they are frozen into the compiled code, and some live in
other files), the keys of the modules whose helpers it calls, and the numba, numpy and
Python versions; a build for any other key is ignored. Builds live in
``$ASTROBOT_MNF_KERNEL_DIR``, else ``$XDG_CACHE_HOME/astrobot-mnf/kernels`` (``~/.cache/...``).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import re
import sys
import types

import numpy as np

from astrobot_mnf.errors import InputError

#: Environment variable that selects the kernels (see the module docstring).
KERNEL_ENV = "ASTROBOT_MNF_KERNEL"
#: Environment variable naming the directory of the AOT builds.
DIR_ENV = "ASTROBOT_MNF_KERNEL_DIR"
MODES = ("auto", "aot", "jit", "numpy")
_ALIASES = {"": "auto", "compiled": "auto"}
#: Options of every JIT dispatcher (and of the AOT build's functions).
JIT_OPTIONS = {"error_model": "numpy"}

#: Kernels by module name, in definition order.
REGISTRY: dict[str, list[Kernel]] = {}
_EXTENSIONS: dict[str, types.ModuleType | None] = {}  # module name -> loaded AOT extension


def kernel_mode() -> str:
    """The kernel choice of ``ASTROBOT_MNF_KERNEL``: auto, aot, jit or numpy.

    Raises
    ------
    InputError
        For any other value.
    """
    raw = os.environ.get(KERNEL_ENV, "")
    mode = raw.strip().lower()
    mode = _ALIASES.get(mode, mode)
    if mode not in MODES:
        raise InputError(
            f"{KERNEL_ENV}: expected one of auto, aot, jit, numpy (or unset), got {raw!r}"
        )
    return mode


_ARG = re.compile(r"^(f8|intp|b1)(?:\[([:, 1]*)\])?$")
_DTYPES = {"f8": np.dtype(np.float64), "intp": np.dtype(np.intp), "b1": np.dtype(np.bool_)}


def _parse_args(spec: str) -> tuple[tuple[str, int], ...]:
    """``"f8[:, ::1] intp[::1] f8 b1"`` -> ((type, ndim), ...); arrays are C-contiguous."""
    out = []
    for tok in re.split(r"\s+(?![^\[]*\])", spec.strip()):
        m = _ARG.match(tok)
        if m is None or (m.group(2) is not None and not m.group(2).rstrip().endswith("::1")):
            raise ValueError(f"kernel argument spec: cannot read {tok!r} (C arrays only)")
        out.append((m.group(1), 0 if m.group(2) is None else m.group(2).count(":") - 1))
    return tuple(out)


class Kernel:
    """A compiled function, resolved on first call (see the module docstring).

    Attributes
    ----------
    py_func : function
        The Python source function.
    args : tuple of (str, int) or None
        Argument types and array ranks of an entry point (exported by the AOT build);
        None for a helper called only from compiled code.
    """

    def __init__(self, func, args: str | None):
        self.py_func, self.name, self.module = func, func.__name__, func.__module__
        self.args = None if args is None else _parse_args(args)
        self.__doc__, self.__wrapped__ = func.__doc__, func
        self._impl = None
        REGISTRY.setdefault(self.module, []).append(self)

    def __call__(self, *args):
        impl = self._impl
        if impl is None:
            impl = self.resolve()
        return impl(*args)

    def resolve(self):
        """The implementation calls go to: the AOT function or a numba dispatcher."""
        mode = kernel_mode()
        if mode in ("auto", "aot") and self.args is not None:
            ext = load_extension(self.module)
            if ext is not None:
                self._impl = _checked(getattr(ext, self.name), self)
                setattr(sys.modules[self.module], self.name, self._impl)
                return self._impl
            if mode == "aot":
                raise InputError(
                    f"{KERNEL_ENV}=aot: no ahead-of-time kernels built for {self.module} "
                    "(run 'astrobot-mnf build-kernels')"
                )
        jit_module(self.module)
        return self._impl

    def __repr__(self):
        return f"<kernel {self.module}.{self.name}>"


def kernel(func=None, *, args: str | None = None):
    """Mark a compiled function; ``args`` (numba-like types) makes it an AOT entry point.

    Use bare (``@kernel``) for helpers called only from other kernels, and
    ``@kernel(args="f8[::1] intp[:, ::1] f8 b1 ...")`` for functions called from Python.
    """
    if func is None:
        return lambda f: Kernel(f, args)
    return Kernel(func, args)


def jit_module(module: str, cache: bool = True) -> dict:
    """Numba dispatchers of every kernel of ``module``, written over its globals.

    Kernels already resolved (to the AOT extension) keep their implementation.
    Returns the dispatchers by name (all of them, also those not installed).
    """
    from numba import njit

    from astrobot_mnf.collision.warmup import without_blas_probe

    mod = sys.modules[module]
    by_module: dict[str, list] = {}
    for name, helper in foreign_helpers(module).items():
        by_module.setdefault(helper.module, []).append((name, helper))
    for dep, helpers in sorted(by_module.items()):
        # a helper of another module: its own module's dispatcher (uncached ones for a
        # build, which must link the helper's code)
        if cache and all(h._impl is not None for _, h in helpers):
            impls = {h.name: h._impl for _, h in helpers}  # that module is jitted already
        else:
            impls = jit_module(dep, cache)
        for name, helper in helpers:
            setattr(mod, name, impls[helper.name])
    out = {}
    with without_blas_probe():
        for k in REGISTRY[module]:
            out[k.name] = njit(cache=cache, **JIT_OPTIONS)(k.py_func)
    if cache and by_module and not _drop_stale_cache(module, out):
        return jit_module(module, cache=False)  # numba's cache cannot be checked: none
    for k in REGISTRY[module]:
        # an entry point already on its AOT function stays there (entry points call
        # helpers only, never another entry point, so jitted code never sees it)
        if k._impl is None:
            k._impl = out[k.name]
            setattr(mod, k.name, out[k.name])
    return out


def _drop_stale_cache(module: str, dispatchers: dict) -> bool:
    """Clear numba's on-disk cache of ``module`` when a helper it calls has changed.

    numba checks a cached function against its own source file only, so an edit of a
    helper in another file would leave this module's cached code stale. Our build key
    covers those files (:func:`build_key`); it is kept in a stamp file beside numba's
    cache, and a different key empties the cache index of every kernel of the module,
    which then compiles again. Returns False when numba's cache location cannot be read
    (its internals changed): the caller then does without the on-disk cache.
    """
    key = build_key(module)
    try:
        caches = [d._cache for d in dispatchers.values()]
        stamp = os.path.join(caches[0]._cache_path, f"{module}.deps-key")
    except AttributeError:
        return False
    try:
        with open(stamp) as f:
            if f.read() == key:
                return True
    except OSError:
        pass
    for c in caches:
        c.flush()
    try:
        with open(stamp, "w") as f:
            f.write(key)
    except OSError:  # an unwritable cache directory: numba then compiles in memory
        pass
    return True


def reset() -> None:
    """Forget every resolution (tests): kernels resolve again on their next call."""
    for module, kernels in REGISTRY.items():
        for k in kernels:
            k._impl = None
            setattr(sys.modules[module], k.name, k)
    for module, helpers in _FOREIGN.items():
        for name, helper in helpers.items():
            setattr(sys.modules[module], name, helper)
    _EXTENSIONS.clear()


_FOREIGN: dict[str, dict[str, Kernel]] = {}  # module -> {global name: other module's kernel}


def foreign_helpers(module: str) -> dict[str, Kernel]:
    """Kernels of other modules that the kernels of ``module`` call, by global name.

    Read once per module, while its globals still hold the :class:`Kernel` objects
    (jitting rebinds them to dispatchers).
    """
    if module not in _FOREIGN:
        g = vars(sys.modules[module])
        _FOREIGN[module] = {
            n: g[n]
            for n in sorted(_code_names(module))
            if isinstance(g.get(n), Kernel) and g[n].module != module
        }
    return _FOREIGN[module]


def _code_names(module: str) -> set:
    """Every global name the code of ``module``'s kernels refers to."""
    names, stack = set(), [k.py_func.__code__ for k in REGISTRY.get(module, ())]
    while stack:
        code = stack.pop()
        names.update(code.co_names)
        stack.extend(c for c in code.co_consts if isinstance(c, types.CodeType))
    return names


# -- AOT extensions -------------------------------------------------------------
def kernel_dir() -> str:
    """Directory of the AOT builds (``$ASTROBOT_MNF_KERNEL_DIR`` or the user cache)."""
    if os.environ.get(DIR_ENV):
        return os.environ[DIR_ENV]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "astrobot-mnf", "kernels")


def extension_name(module: str) -> str:
    """Name of the AOT extension module of kernel module ``module``."""
    return "_aot_" + module.replace(".", "_")


def extension_path(module: str, directory: str | None = None) -> str:
    """Where the AOT extension of ``module`` for its current source lives."""
    key = build_key(module)
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    sub = f"{module}-{key[:20]}"
    return os.path.join(directory or kernel_dir(), sub, extension_name(module) + suffix)


def numba_version() -> str:
    """numba's installed version, read from its metadata directory without importing it."""
    for path in sys.path:
        try:
            names = os.listdir(path or ".")
        except OSError:
            continue
        for name in names:
            if name.startswith("numba-") and name.endswith((".dist-info", ".egg-info")):
                return name[len("numba-") :].rsplit(".", 1)[0]
    return "none"


def build_key(module: str) -> str:
    """Hash of everything the compiled code of ``module`` depends on (hex)."""
    mod = sys.modules[module]
    h = hashlib.sha256()
    with open(mod.__file__, "rb") as f:
        h.update(f.read())
    for name, value in sorted(_constants(module).items()):
        h.update(f"{name}={value!r};".encode())
    for dep in sorted({k.module for k in foreign_helpers(module).values()}):
        h.update(f"{dep}={build_key(dep)};".encode())  # its helpers are compiled in
    h.update(f"numba={numba_version()};numpy={np.__version__};".encode())
    h.update(f"python={sys.implementation.cache_tag};{sys.platform};".encode())
    h.update(importlib.machinery.EXTENSION_SUFFIXES[0].encode())
    return h.hexdigest()


def _constants(module: str) -> dict:
    """Global numbers the module's kernels read (frozen into the compiled code)."""
    g = vars(sys.modules[module])
    return {n: g[n] for n in _code_names(module) if isinstance(g.get(n), bool | int | float)}


def aot_loaded(module: str) -> bool:
    """Whether calls to ``module``'s entry points go to its AOT extension (loading it).

    True when ``ASTROBOT_MNF_KERNEL`` allows the AOT build (auto or aot) and a build
    for the module's current source exists.
    """
    return kernel_mode() in ("auto", "aot") and load_extension(module) is not None


def load_extension(module: str):
    """The AOT extension of ``module`` for its current source, or None (absent or stale)."""
    if module in _EXTENSIONS:
        return _EXTENSIONS[module]
    path, ext = extension_path(module), None
    if os.path.exists(path):
        spec = importlib.util.spec_from_file_location(extension_name(module), path)
        ext = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(ext)
    _EXTENSIONS[module] = ext
    return ext


def _checked(fn, k: Kernel):
    """``fn`` behind a check of its array arguments: an AOT function trusts its caller.

    The AOT wrapper reads an array's buffer as the exported type whatever it is, so an
    array of another dtype or layout is converted first (``np.ascontiguousarray``: no
    copy when it already fits), as the JIT would compile a specialisation for it. Output
    arrays must therefore already be C-contiguous of the right dtype (they are: the
    callers allocate them).
    """
    names = [f"a{i}" for i in range(len(k.args))]
    lines = [f"def {k.name}({', '.join(names)}):"]
    env = {"_fn": fn, "_fix": _fix, "_nd": np.ndarray}
    for i, (t, ndim) in enumerate(k.args):
        if ndim:
            env[f"_d{i}"] = _DTYPES[t]
            a = names[i]
            lines.append(
                f"    if {a}.__class__ is not _nd or {a}.dtype is not _d{i} or {a}.ndim != {ndim}"
                f" or not {a}.flags.c_contiguous: {a} = _fix({a}, _d{i}, {ndim}, {i})"
            )
    lines.append(f"    return _fn({', '.join(names)})")
    exec(compile("\n".join(lines), f"<aot {k.module}.{k.name}>", "exec"), env)  # noqa: S102
    out = env[k.name]
    out.__doc__, out.__wrapped__ = k.py_func.__doc__, k.py_func
    return out


def _fix(a, dtype, ndim: int, pos: int):
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.ndim != ndim:
        raise TypeError(f"kernel argument {pos}: expected {ndim} dimensions, got {a.ndim}")
    return a
