"""The kernel backend (astrobot_mnf.kernels): one choice per process, discovered kernel
modules, numba's cache keyed by their sources, the numpy fallback without numba."""

from __future__ import annotations

import ast
import functools
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from astrobot_mnf import kernels
from astrobot_mnf.cli.main import main
from astrobot_mnf.errors import InputError
from tests.conftest import REPO

PACKAGE = REPO / "astrobot_mnf"
KERNEL_MODULES = [
    "astrobot_mnf.collision.compiled",
    "astrobot_mnf.coordination.direction_compiled",
    "astrobot_mnf.coordination.guard_compiled",
    "astrobot_mnf.numerics_compiled",
    "astrobot_mnf.potentials.compiled",
]
# numba is absent for the process: find_spec fails, as on a machine without it
NO_NUMBA = "import sys; sys.modules['numba'] = None\n"


@pytest.fixture(autouse=True)
def _fresh_decisions():
    kernels.reset()
    yield
    kernels.reset()


@pytest.mark.parametrize(
    ("raw", "mode"),
    [("", "auto"), ("compiled", "auto"), (" JIT ", "auto"), ("numba", "auto"), ("numpy", "numpy")],
)
def test_mode_reads_the_environment(monkeypatch, raw, mode):
    monkeypatch.setenv(kernels.KERNEL_ENV, raw)
    assert kernels.mode() == mode


def test_a_bad_mode_is_named(monkeypatch):
    monkeypatch.setenv(kernels.KERNEL_ENV, "aot")
    with pytest.raises(InputError, match="ASTROBOT_MNF_KERNEL: expected auto, compiled or numpy"):
        kernels.mode()


def test_a_bad_mode_is_one_line_and_exit_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "astrobot_mnf.cli.main", "demo-19", "--seed", "1"],
        capture_output=True, text=True, cwd=tmp_path, env={**_env(), kernels.KERNEL_ENV: "fast"},
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "ASTROBOT_MNF_KERNEL" in proc.stderr


def test_numpy_mode_decides_without_numba(monkeypatch):
    monkeypatch.setenv(kernels.KERNEL_ENV, "numpy")
    assert kernels.compiled() is False


@functools.cache
def _jit_functions() -> frozenset[tuple[Path, str, int]]:
    """Every function of the package decorated with ``jit``, read from the source:
    (file, name, line of its first decorator, the line numba names its cache files by)."""
    found = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef):
                names = {d.id for d in node.decorator_list if isinstance(d, ast.Name)}
                if "jit" in names:
                    found.add((path, node.name, min(d.lineno for d in node.decorator_list)))
    return frozenset(found)


def _module(path: Path) -> str:
    return ".".join(path.relative_to(REPO).with_suffix("").parts)


def _kernel_files() -> list[str]:
    """The package's files named ``compiled.py`` or ``*_compiled.py``, as module names."""
    paths = {*PACKAGE.glob("**/compiled.py"), *PACKAGE.glob("**/*_compiled.py")}
    return sorted(_module(p) for p in paths)


def test_kernel_modules_are_discovered():
    """The discovered list is the files of kernel-module name (a glob of the tree), the
    modules that define kernels (the source's ``@jit`` functions), and the list here."""
    found = kernels.kernel_modules()
    assert found == _kernel_files()
    assert found == sorted({_module(path) for path, _, _ in _jit_functions()})
    assert found == KERNEL_MODULES  # a new kernel module is a deliberate change


def test_every_jit_function_lives_in_a_discovered_module():
    """A kernel outside a ``compiled`` / ``*_compiled`` module would escape the cache key."""
    assert {_module(path) for path, _, _ in _jit_functions()} == set(KERNEL_MODULES)


def test_cache_key_follows_every_kernel_source(monkeypatch, tmp_path):
    mod = tmp_path / "toy_compiled.py"
    mod.write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(kernels, "kernel_modules", lambda: ["toy_compiled"])
    monkeypatch.setattr(kernels, "_KEY", [])
    first = kernels.cache_key()
    assert kernels.cache_key() == first  # computed once
    mod.write_text("X = 2\n")
    monkeypatch.setattr(kernels, "_KEY", [])
    assert kernels.cache_key() != first
    monkeypatch.setenv(kernels.CACHE_ENV, str(tmp_path / "c"))
    assert kernels.cache_dir().startswith(str(tmp_path / "c"))


def test_numpy_mode_never_imports_numba(tmp_path):
    code = (
        "import sys\nfrom astrobot_mnf.cli.main import main\n"
        "rc = main(['demo-19', '--seed', '2', '--json'])\n"
        "print('numba' in sys.modules, rc, file=sys.stderr)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
        env={**_env(), kernels.KERNEL_ENV: "numpy"},
    )  # fmt: skip
    assert proc.stderr.strip().splitlines()[-1] == "False 0", proc.stderr


def test_without_numba_a_run_notes_it_once_and_plans_the_same(tmp_path):
    runs = {}
    for name, prefix in (("numba", ""), ("none", NO_NUMBA)):
        code = (
            prefix
            + "from astrobot_mnf.cli.main import main\nmain(['demo-19', '--seed', '2', '--json'])"
        )
        proc = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=_env()
        )
        assert proc.returncode == 0, proc.stderr
        runs[name] = (json.loads(proc.stdout), proc.stderr)
    notes = [ln for ln in runs["none"][1].splitlines() if "numba is not installed" in ln]
    assert len(notes) == 1
    for key in ("steps", "reached", "failed", "min_clearance"):
        assert runs["none"][0][key] == runs["numba"][0][key]


def _cache_entries(directory) -> dict[tuple[str, str, str, int], Path]:
    """numba's index files under ``directory``, by (source folder, module file stem,
    function, line); numba names its folders ``<source folder>_<hash of its path>``."""
    out = {}
    for p in Path(directory).rglob("*.nbi"):
        m = re.fullmatch(r"(\w+)\.(\w+)-(\d+)\.py\d+\.nbi", p.name)
        assert m, p
        out[(p.parent.name.rsplit("_", 1)[0], m[1], m[2], int(m[3]))] = p
    return out


def _whole(path: Path) -> bool:
    data = path.read_bytes()  # a pickle: the protocol opcode first, STOP last
    return data[:1] == b"\x80" and data[-1:] == b"."


def _jit_keys() -> set[tuple[str, str, str, int]]:
    return {(p.parent.name, p.stem, name, line) for p, name, line in _jit_functions()}


def test_build_kernels_fills_the_cache(capsys):
    assert main(["build-kernels"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"kernels: {len(_kernel_files())} modules compiled or loaded in ")
    directory = kernels.cache_dir()
    assert out.rstrip().endswith(f"cache {directory}") and Path(directory).is_dir()
    # every kernel of the source has a whole index in this version's cache (compiled now
    # or by an earlier process of the same sources)
    entries = _cache_entries(directory)
    missing = _jit_keys() - set(entries)
    assert not missing, sorted(missing)
    assert all(_whole(entries[k]) for k in _jit_keys())


@pytest.mark.slow
def test_a_fresh_build_compiles_every_kernel_and_the_next_run_loads_them(tmp_path):
    """build-kernels into an empty cache (measured: 46 s on 2 shared cores) leaves an
    index for exactly the source's 28 ``@jit`` functions; a second run (1 s) adds or
    changes nothing: it loads them."""
    env = {**_env(), kernels.CACHE_ENV: str(tmp_path / "cache")}

    def build():
        return subprocess.run(
            [sys.executable, "-m", "astrobot_mnf.cli.main", "build-kernels"],
            capture_output=True, text=True, cwd=REPO, env=env, timeout=600,
        )  # fmt: skip

    first = build()
    assert first.returncode == 0, first.stderr
    assert first.stdout.startswith(f"kernels: {len(_kernel_files())} modules compiled or loaded")
    directory = first.stdout.rstrip().rsplit("cache ", 1)[1]
    assert Path(directory).parent == tmp_path / "cache"
    entries = _cache_entries(directory)
    assert set(entries) == _jit_keys()  # no kernel left out, nothing else compiled
    assert all(_whole(p) for p in Path(directory).rglob("*.nb[ic]"))
    files = {p: p.read_bytes() for p in Path(directory).rglob("*") if p.is_file()}
    again = build()
    assert again.returncode == 0, again.stderr
    assert again.stdout.rstrip().endswith(f"cache {directory}")
    assert {p: p.read_bytes() for p in Path(directory).rglob("*") if p.is_file()} == files


def test_build_kernels_without_numba_is_a_note_or_strict_failure(tmp_path):
    for args, rc in (([], 0), (["--strict"], 1)):
        code = (
            NO_NUMBA
            + "from astrobot_mnf.cli.main import main\n"
            + f"raise SystemExit(main(['build-kernels', *{args!r}]))"
        )
        proc = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=_env()
        )
        assert proc.returncode == rc
        assert "numba is not installed" in proc.stderr and proc.stderr.count("\n") == 1


def _env():
    import os

    return {k: v for k, v in os.environ.items() if k != kernels.KERNEL_ENV}


def test_a_damaged_cache_entry_is_removed_and_the_rest_kept(tmp_path, caplog):
    """numba raises from inside a call on a truncated index or code file; such an entry
    (and only it) is deleted before numba loads anything, with one warning."""
    import pickle

    d = tmp_path / "key" / "collision_abc"
    d.mkdir(parents=True)
    good, bad = "compiled._place-226.py311", "compiled._grad-244.py311"
    for name in (good, bad):
        with open(d / f"{name}.nbi", "wb") as f:
            pickle.dump("0.68.1", f)
            f.write(pickle.dumps(("stamp", {})))
        (d / f"{name}.1.nbc").write_bytes(pickle.dumps(("code", b"x" * 100)))
    whole = (d / f"{bad}.1.nbc").read_bytes()
    (d / f"{bad}.1.nbc").write_bytes(whole[: len(whole) // 2])  # a killed writer's file
    removed = kernels.repair_cache(str(tmp_path / "key"))
    assert sorted(Path(p).name for p in removed) == [f"{bad}.1.nbc", f"{bad}.nbi"]
    assert sorted(p.name for p in d.iterdir()) == [f"{good}.1.nbc", f"{good}.nbi"]
    assert "1 damaged" not in caplog.text and "2 damaged file(s)" in caplog.text
    (d / f"{good}.nbi").write_bytes(b"")  # an empty index: numba's EOFError
    assert len(kernels.repair_cache(str(tmp_path / "key"))) == 2
    assert kernels.repair_cache(str(tmp_path / "missing")) == []
