"""Ahead-of-time (AOT) kernels: resolution, staleness, fallback, and results equal to the JIT.

Fast tests use a toy kernel module written to a temporary directory (its key and
resolution need no build) and, where present, the user's build of the real kernels
(``astrobot-mnf build-kernels``, done by CI before the suite). Building from scratch
into a temporary directory is ``-m slow``.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from astrobot_mnf.cli.main import main
from astrobot_mnf.errors import InputError
from astrobot_mnf.native import build as B
from astrobot_mnf.native import kernels as K

TOY = """
from astrobot_mnf.native import kernel

SCALE = {scale}


@kernel
def _twice(x):
    return x * SCALE


@kernel(args="f8[::1] f8[::1]")
def fill(a, out):
    for i in range(a.size):
        out[i] = _twice(a[i])
"""


@pytest.fixture
def toy(tmp_path, monkeypatch):
    """A fresh toy kernel module (unique name) and a function rewriting its source."""
    name = f"toykern_{abs(hash(str(tmp_path))) % 10**8}"
    path = tmp_path / f"{name}.py"
    path.write_text(TOY.format(scale=2.0))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(K.DIR_ENV, str(tmp_path / "builds"))
    mod = importlib.import_module(name)
    yield mod, path
    K.REGISTRY.pop(name, None)
    K._EXTENSIONS.pop(name, None)
    sys.modules.pop(name, None)


def _reload(mod, path, scale):
    path.write_text(TOY.format(scale=scale))
    K.REGISTRY.pop(mod.__name__, None)
    K._EXTENSIONS.pop(mod.__name__, None)
    return importlib.reload(mod)


@pytest.mark.parametrize(
    ("raw", "mode"),
    [("", "auto"), ("compiled", "auto"), (" AOT ", "aot"), ("jit", "jit"), ("numpy", "numpy")],
)
def test_kernel_mode_reads_the_environment(monkeypatch, raw, mode):
    monkeypatch.setenv(K.KERNEL_ENV, raw)
    assert K.kernel_mode() == mode


def test_bad_kernel_choice_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setenv(K.KERNEL_ENV, "fast")
    with pytest.raises(InputError, match="expected one of auto, aot, jit, numpy"):
        K.kernel_mode()
    assert main(["demo-19", "--seed", "0", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ASTROBOT_MNF_KERNEL" in err[0] and "'fast'" in err[0]


def test_argument_specs():
    assert K._parse_args("f8[:, ::1] intp[::1] f8 b1[::1]") == (
        ("f8", 2),
        ("intp", 1),
        ("f8", 0),
        ("b1", 1),
    )
    for bad in ("f4[::1]", "f8[:, :]", "f8[::2]"):
        with pytest.raises(ValueError, match="cannot read"):
            K._parse_args(bad)


def test_key_follows_the_source_and_the_constants_it_reads(toy):
    mod, path = toy
    key = K.build_key(mod.__name__)
    assert K._constants(mod.__name__) == {"SCALE": 2.0}
    assert K.build_key(mod.__name__) == key  # stable
    mod = _reload(mod, path, 3.0)
    assert K.build_key(mod.__name__) != key


def test_absent_or_stale_build_falls_back_to_the_jit(toy, monkeypatch):
    pytest.importorskip("numba")
    mod, path = toy
    stale = K.extension_path(mod.__name__)
    mod = _reload(mod, path, 3.0)  # the source changed since "stale" was built
    os.makedirs(os.path.dirname(stale))
    with open(stale, "wb") as f:
        f.write(b"not an extension: loading it would fail")
    assert K.extension_path(mod.__name__) != stale
    assert K.load_extension(mod.__name__) is None
    monkeypatch.setenv(K.KERNEL_ENV, "aot")
    with pytest.raises(InputError, match="build-kernels"):
        mod.fill(np.arange(3.0), np.empty(3))
    monkeypatch.setenv(K.KERNEL_ENV, "auto")
    out = np.empty(3)
    mod.fill(np.arange(3.0), out)
    np.testing.assert_array_equal(out, [0.0, 3.0, 6.0])
    assert type(mod.fill).__name__ == "CPUDispatcher"  # the module global is numba's now
    assert type(mod._twice).__name__ == "CPUDispatcher"  # helpers too (jitted code calls them)


DEP = """
from astrobot_mnf.native import kernel

SCALE = {scale}


@kernel
def _scaled(x):
    return x * SCALE
"""

USER = """
from astrobot_mnf.native import kernel
from {dep} import _scaled


@kernel(args="f8[::1] f8[::1]")
def fill(a, out):
    for i in range(a.size):
        out[i] = _scaled(a[i]) + 1.0
"""


@pytest.fixture
def two_modules(tmp_path, monkeypatch):
    """A helper module and a module whose kernel calls its helper; ``load(scale)`` writes
    the helper's source and imports both afresh, as a new process would."""
    tag = abs(hash(str(tmp_path))) % 10**8
    dep, user = f"toydep_{tag}", f"toyuser_{tag}"
    (tmp_path / f"{user}.py").write_text(USER.format(dep=dep))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(K.DIR_ENV, str(tmp_path / "builds"))
    monkeypatch.setenv(K.KERNEL_ENV, "jit")

    def forget():
        for name in (dep, user):
            K.REGISTRY.pop(name, None)
            K._EXTENSIONS.pop(name, None)
            K._FOREIGN.pop(name, None)
            sys.modules.pop(name, None)

    def load(scale):
        forget()
        path = tmp_path / f"{dep}.py"
        path.write_text(DEP.format(scale=scale))
        st = os.stat(path)  # a later second: numba's stamp of the edited file must differ
        os.utime(path, (st.st_atime, st.st_mtime + scale))
        importlib.invalidate_caches()
        return importlib.import_module(dep), importlib.import_module(user)

    yield load
    forget()


def test_a_helper_of_another_module_is_linked_keyed_and_never_stale(two_modules):
    pytest.importorskip("numba")
    dep, user = two_modules(2.0)
    assert K.foreign_helpers(user.__name__) == {"_scaled": dep._scaled}
    key = K.build_key(user.__name__)
    out = np.empty(3)
    user.fill(np.arange(3.0), out)
    np.testing.assert_array_equal(out, [1.0, 3.0, 5.0])
    assert type(user._scaled).__name__ == "CPUDispatcher"  # bound to the helper's dispatcher
    K.reset()
    assert user._scaled is dep._scaled  # reset restores the foreign binding too
    # the helper's file changes, this module's file does not: its key and its results follow
    # (numba's own cache would have served the code compiled with the old helper)
    dep, user = two_modules(3.0)
    assert K.build_key(user.__name__) != key
    user.fill(np.arange(3.0), out)
    np.testing.assert_array_equal(out, [1.0, 4.0, 7.0])


def test_without_a_readable_numba_cache_a_helper_user_compiles_in_memory(two_modules, monkeypatch):
    pytest.importorskip("numba")
    dep, user = two_modules(2.0)
    monkeypatch.setattr(K, "_drop_stale_cache", lambda module, dispatchers: False)
    disp = K.jit_module(user.__name__)
    assert type(disp["fill"]._cache).__name__ == "NullCache"  # never a stale disk entry
    out = np.empty(2)
    user.fill(np.arange(2.0), out)
    np.testing.assert_array_equal(out, [1.0, 3.0])


def test_checked_call_converts_arrays_the_aot_function_would_misread():
    seen = []
    k = K.Kernel.__new__(K.Kernel)
    k.name, k.module, k.py_func = "f", "m", test_argument_specs
    k.args = K._parse_args("f8[::1] intp[:, ::1] f8")
    f = K._checked(lambda *a: seen.append(a), k)
    a, b = np.arange(6.0), np.zeros((2, 2), np.intp)
    f(a, b, 1.0)
    assert seen[-1][0] is a and seen[-1][1] is b  # no copy when the types fit
    f(np.arange(6)[::2], b.T, 1.0)
    got = seen[-1]
    assert got[0].dtype == np.float64 and got[0].flags.c_contiguous
    np.testing.assert_array_equal(got[0], [0.0, 2.0, 4.0])
    assert got[1].flags.c_contiguous
    with pytest.raises(TypeError, match="expected 2 dimensions"):
        f(a, np.zeros(3, np.intp), 1.0)


def test_build_kernels_without_a_compiler_keeps_the_jit(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(B, "compiler_available", lambda: False)
    monkeypatch.setenv(K.DIR_ENV, str(tmp_path))
    monkeypatch.setattr(B, "KERNEL_MODULES", ("astrobot_mnf.coordination.direction",))
    assert main(["build-kernels"]) == 0
    err = capsys.readouterr().err
    assert "no C compiler" in err and "JIT" in err and len(err.strip().splitlines()) == 1
    assert main(["build-kernels", "--strict"]) == 1
    assert not any(tmp_path.rglob("*.so"))


# -- with the real kernels built ---------------------------------------------------
def _built(directory=None) -> bool:
    for name in B.KERNEL_MODULES:
        importlib.import_module(name)
        if not os.path.exists(K.extension_path(name, directory)):
            return False
    return True


needs_build = pytest.mark.skipif(
    not _built(), reason="no AOT build of the kernels (astrobot-mnf build-kernels)"
)

RUN = """
import json, sys
from astrobot_mnf.cli.main import main
rc = main(sys.argv[1:])
print(json.dumps({"rc": rc, "numba": "numba" in sys.modules, "llvm": "llvmlite" in sys.modules}))
"""


def _run(args, mode, directory=None):
    env = dict(os.environ, ASTROBOT_MNF_KERNEL=mode)
    if directory is not None:
        env[K.DIR_ENV] = str(directory)
    out = subprocess.run(
        [sys.executable, "-c", RUN, *args], capture_output=True, text=True, env=env, timeout=600
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    state = json.loads(lines[-1])
    result = json.loads("\n".join(lines[:-1]))
    result.pop("wall_s")
    return state, result


def _aot_equals_jit(args, directory=None):
    aot_state, aot = _run(args, "aot", directory)
    jit_state, jit = _run(args, "jit", directory)
    assert aot_state == {"rc": 0, "numba": False, "llvm": False}
    assert jit_state["numba"] is True
    assert aot == jit


@needs_build
def test_run_with_aot_imports_no_numba_and_equals_the_jit():
    _aot_equals_jit(["demo-19", "--seed", "3", "--json"])


@needs_build
def test_build_is_reused(capsys):
    assert main(["build-kernels"]) == 0
    assert "0 built, 4 already built" in capsys.readouterr().out


@pytest.mark.slow
def test_fresh_build_in_a_directory_and_golden_fields_equal_the_jit(tmp_path):
    t = B.build_all(str(tmp_path))
    assert set(t) == set(B.KERNEL_MODULES) and all(s > 0 for _, s in t.values())
    assert _built(str(tmp_path))
    for layout, seed in (("demo-19", 3), ("sdss-v-like", 0), ("desi-petal-like", 1)):
        _aot_equals_jit([layout, "--seed", str(seed), "--json"], tmp_path)
