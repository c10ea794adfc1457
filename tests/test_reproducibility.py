"""The reproducibility promise across CPUs (docs/reproducibility.md).

Plans are bit-identical on every x86-64 CPU: the decision path uses only
correctly-rounded operations (astrobot_mnf.numerics) and the compiled kernels are
IEEE-exact whatever instructions numba picks. This machine cannot be another CPU, but
it can hide its own features: numpy's ``NPY_DISABLE_CPU_FEATURES`` turns off every SIMD
target it would dispatch to, and ``NUMBA_CPU_NAME=generic`` compiles the kernels for
the baseline x86-64 instead of this host. The fast golden cases computed that way, in a
subprocess, must equal the ones computed here with every feature on, bit for bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tests import goldens
from tests.conftest import REPO


def _dispatch_targets() -> list[str]:
    """numpy's run-time SIMD targets (those above its compiled-in baseline)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__

    return list(__cpu_dispatch__)


def _run_cases(env_extra: dict, names) -> dict:
    env = dict(os.environ, **env_extra)
    proc = subprocess.run(
        [sys.executable, "-m", "tests.goldens", "--cases", ",".join(names)],
        capture_output=True, text=True, cwd=REPO, env=env, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def test_numpy_dispatch_can_be_reduced_here():
    """The reduced run below really runs other code: numpy accepts the targets."""
    targets = _dispatch_targets()
    assert targets, "this numpy has no run-time SIMD dispatch to turn off"
    code = "from numpy._core._multiarray_umath import __cpu_features__ as f; print(f[%r])"
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(targets))
    out = subprocess.run(
        [sys.executable, "-c", code % targets[0]], capture_output=True, text=True, env=env
    )
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr


def test_fast_goldens_are_the_same_bits_with_cpu_features_reduced():
    names = list(goldens.FAST)
    here = {n: goldens.cases()[n]() for n in names}
    reduced = _run_cases(
        {
            "NPY_DISABLE_CPU_FEATURES": " ".join(_dispatch_targets()),
            "NUMBA_CPU_NAME": "generic",
            "ASTROBOT_MNF_KERNEL": "jit",  # the JIT is what compiles for the host
        },
        names,
    )
    assert reduced == here


def test_same_machine_runs_are_identical_bytes(tmp_path):
    """Same inputs, same output: the summaries of two runs (times aside) and the bytes
    of every per-robot and path dataset of their result files."""
    import h5py

    from tests.conftest import run_cli

    outs, files = [], []
    for k in range(2):
        proc = run_cli("demo-19", "--seed", "5", "--json", "--out", f"r{k}.h5", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        outs.append(json.loads(proc.stdout))
        with h5py.File(tmp_path / f"r{k}.h5") as f:
            files.append({n: f[n][()].tobytes() for n in f if isinstance(f[n], h5py.Dataset)})
    assert _strip_times(outs[0]) == _strip_times(outs[1])
    assert files[0] and files[0] == files[1]


def _strip_times(d):
    if isinstance(d, dict):
        return {k: _strip_times(v) for k, v in d.items() if not k.endswith(("_s", "wall"))}
    if isinstance(d, list):
        return [_strip_times(v) for v in d]
    return d


@pytest.mark.parametrize("kernel", ["numpy"])
def test_numpy_reference_gives_the_compiled_bits(kernel):
    names = ["sdss-v-like-0"]
    assert _run_cases({"ASTROBOT_MNF_KERNEL": kernel}, names) == {
        n: goldens.recorded()[n] for n in names
    }
    assert np.isfinite(goldens.recorded()["sdss-v-like-0"]["min_clearance"])
