"""``astrobot-mnf build-kernels``: compile the per-step kernels into numba's cache now."""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path

from astrobot_mnf import kernels


def register(sub) -> None:
    """Add the ``build-kernels`` command."""
    p = sub.add_parser(
        "build-kernels",
        help="compile the per-step kernels now, so that the first run does not wait",
        description="Compile every kernel module (numba, cache=True) into numba's on-disk "
        "cache (ASTROBOT_MNF_CACHE_DIR, else $XDG_CACHE_HOME/astrobot-mnf/numba), in a "
        "directory keyed by the kernels' source and the numba, numpy and Python versions. "
        "Later runs load the cache. Without numba this prints a note and exits 0: the "
        "numpy reference kernels run (slower, the same results). When the cache directory "
        "cannot be written (an unwritable HOME, a read-only ASTROBOT_MNF_CACHE_DIR) it "
        "prints one line and exits 0: runs compile the kernels in each process instead.",
    )
    p.add_argument("--force", action="store_true", help="drop this version's cache first")
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 when numba is not installed or the cache directory cannot be written",
    )
    p.set_defaults(func=_build)


def _build(args: argparse.Namespace) -> int:
    import time

    if not kernels._numba_installed():
        print(
            "astrobot-mnf: numba is not installed; the numpy reference kernels run instead",
            file=sys.stderr,
        )
        return 1 if args.strict else 0
    directory = kernels.cache_dir()
    if args.force:
        shutil.rmtree(directory, ignore_errors=True)
    problem = _unwritable(directory)
    if problem:
        return _no_cache(directory, problem, args.strict)
    t0 = time.perf_counter()
    try:
        names = _compile_all()
    except OSError as exc:  # the disk filled up, the directory went away
        return _no_cache(directory, exc.strerror or str(exc), args.strict)
    except RuntimeError as exc:  # numba found no cache location it can write
        if "cannot cache" not in str(exc):
            raise
        return _no_cache(directory, str(exc), args.strict)
    print(
        f"kernels: {len(names)} modules compiled or loaded in {time.perf_counter() - t0:.1f} s, "
        f"cache {directory}"
    )
    return 0


def _compile_all() -> list[str]:
    """Import every kernel module and run one small field; the modules' names."""
    from astrobot_mnf import progress
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.coordination import RunConfig, run_random_field
    from astrobot_mnf.layout import preset_layout

    names = kernels.kernel_modules()
    for k, name in enumerate(names):
        progress.stage("build-kernels: importing %s (%d/%d modules)", name, k + 1, len(names))
        importlib.import_module(name)
    if kernels.compiled():
        cached = sum(1 for _ in Path(kernels.cache_dir()).rglob("*.nbi"))
        if cached:
            progress.stage(
                "build-kernels: running every kernel on a 19-robot field (%d cached "
                "functions load, any missing one compiles)",
                cached,
            )
        else:
            progress.stage("build-kernels: compiling every kernel on a 19-robot field (30-80 s)")
        # one small planned and verified field calls every kernel with the types a run
        # passes (each dispatcher compiles per argument types); its stage lines would
        # only talk about a field nobody asked for
        log = logging.getLogger("astrobot_mnf")
        level = log.level
        log.setLevel(logging.WARNING)
        try:
            run_random_field(CollisionModel(preset_layout("demo-19")), 0, RunConfig())
        finally:
            log.setLevel(level)
            progress.end_stages()
    return names


def _no_cache(directory: str, problem: str, strict: bool) -> int:
    """One line saying that the cache cannot be written; exit 1 with ``--strict``, else 0."""
    print(
        f"astrobot-mnf: cannot write the kernel cache {directory} ({problem}); nothing "
        f"was cached (set {kernels.CACHE_ENV} to a writable directory)",
        file=sys.stderr,
    )
    return 1 if strict else 0


def _unwritable(directory: str) -> str:
    """Why a file cannot be created in ``directory`` (made if missing), or ``""``."""
    try:
        os.makedirs(directory, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return ""
