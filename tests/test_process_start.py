"""What a process of the run command loads: only what planning one field needs.

Process start is a large part of a 500-robot field's whole-process time (see
docs/performance.md), so the run path must not import the heavy optional libraries,
and it runs numpy's BLAS single-threaded unless the user says otherwise.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

PROBE = """
import json, os, sys
from astrobot_mnf.cli.main import main
try:
    rc = main(sys.argv[1:])
except SystemExit as e:
    rc = e.code
mods = ("numpy", "numpy.ma", "scipy", "scipy.linalg", "scipy.spatial", "scipy.optimize",
        "matplotlib", "dask", "fcl", "h5py", "importlib.metadata", "numba")
sys.stderr.write(json.dumps({
    "rc": rc,
    "loaded": [m for m in mods if m in sys.modules],
    "threads": os.environ.get("OPENBLAS_NUM_THREADS"),
}) + "\\n")
"""


def _probe(*args, env=None):
    env = {k: v for k, v in (env or os.environ).items()}
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, *args], capture_output=True, text=True, env=env, timeout=300
    )
    return json.loads(proc.stderr.strip().splitlines()[-1])


def test_help_imports_no_numerical_library():
    state = _probe("--help")
    assert state["rc"] == 0
    assert state["loaded"] == []


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
@pytest.mark.parametrize("layout", ["demo-19", "sdss-v-like"])
def test_run_command_imports_numpy_alone(layout, kernel):
    state = _probe(
        layout, "--seed", "1", "--json", env={**os.environ, "ASTROBOT_MNF_KERNEL": kernel}
    )
    assert state["rc"] == 0
    if "numba" in state["loaded"]:
        # the compiled kernels: numba brings numpy.ma, scipy's top level and
        # importlib.metadata, but the BLAS probe is skipped (scipy.linalg) and nothing
        # else heavy comes in
        heavy = {"scipy.linalg", "scipy.spatial", "scipy.optimize", "matplotlib", "dask", "fcl"}
        assert kernel == "auto" and not (heavy | {"h5py"}) & set(state["loaded"])
        return
    # numpy.ma comes in through np.unique(axis=0) and 1-d np.unique: a tenth of numpy's import
    assert state["loaded"] == ["numpy"]


def test_blas_threads_default_to_one_and_keep_the_users_choice():
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    assert _probe("--help", env=env)["threads"] == "1"
    assert _probe("--help", env={**env, "OPENBLAS_NUM_THREADS": "3"})["threads"] == "3"
