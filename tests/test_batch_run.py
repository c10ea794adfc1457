"""Batch runs end to end: the CLI, engines (pool, Dask LocalCluster), kill and resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

from astrobot_mnf.batch import BatchSpec, load_batch, run_batch
from astrobot_mnf.layout import layout_to_dict
from tests.conftest import REPO, run_cli
from tests.hardening_support import default_sigint
from tests.test_batch_support import SOLVER

# Small real runs: 19 robots, short descents.
FAST = ["--set", "max_steps=120"]


def _table(path):
    """Summary columns that must agree bit for bit (wall_s, local_wall_s: timing, excluded)."""
    s = load_batch(path).summary
    return {k: v for k, v in s.items() if k not in ("wall_s", "local_wall_s")}


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_cli_batch_resume_and_report(tmp_path):
    out = tmp_path / "b.h5"
    args = [
        "batch",
        "demo-19",
        "--fields",
        "3",
        "--seed",
        "2",
        "--sweep",
        "max_steps=60,120",
        "--out",
        out,
        "--workers",
        "2",
        "--keep-paths",
    ]
    r = run_cli(*args)
    assert r.returncode == 0, r.stderr
    # no progress bar when stderr is not a terminal: plain progress lines only
    assert all(ln.startswith("batch: ") for ln in r.stderr.splitlines()), r.stderr
    assert "6/6 fields" in r.stdout
    with h5py.File(out, "r") as f:
        assert f.attrs["format"] == "astrobot-mnf-batch"
        assert "max_steps=60,120" in f.attrs["command_line"]
        assert len(f["fields"]) == 6 and f["summary"].shape == (6,)
        assert f["fields/000000/paths"].compression == "gzip"
    r = run_cli(*args)
    assert r.returncode == 0 and "6 already done, 0 planned" in r.stdout
    rep = tmp_path / "rep"
    r = run_cli("report", out, "-o", rep)
    assert r.returncode == 0, r.stderr
    names = {p.name for p in rep.iterdir()}
    assert {
        "completeness.png",
        "convergence.png",
        "completeness_vs_max_steps.png",
        "failures.png",
        "report.md",
        "report.json",
    } <= names
    assert (rep / "completeness.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "args, message",
    [
        (["nowhere.json", "--fields", "2"], "not found"),
        (["demo-19", "--fields", "0"], "--fields"),
        (["demo-19", "--fields", "2", "--sweep", "max_steps"], "--sweep"),
        (["demo-19", "--fields", "2", "--sweep", "warp=1,2"], "unknown setting"),
        (["demo-19", "--fields", "2", "--set", "max_steps=-3"], "max_steps"),
        (["demo-19", "--fields", "2", "--targets-dir", "nodir"], "--targets-dir"),
    ],
)
def test_cli_bad_input(tmp_path, args, message):
    r = run_cli("batch", *args, "--out", tmp_path / "b.h5")
    assert r.returncode == 2
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_cli_refuses_other_configuration(tmp_path):
    out = tmp_path / "b.h5"
    assert (
        run_cli("batch", "demo-19", "--fields", "1", *FAST, "--out", out, "--quiet").returncode == 0
    )
    r = run_cli("batch", "demo-19", "--fields", "1", "--method", "dnf", *FAST, "--out", out)
    assert r.returncode == 2 and "refusing to resume" in r.stderr and "config" in r.stderr


def test_targets_dir(tmp_path):
    tdir = tmp_path / "t"
    tdir.mkdir()
    for seed in (1, 2):
        assert (
            run_cli(
                "targets", "random", "demo-19", "--seed", seed, "-o", tdir / f"f{seed}.json"
            ).returncode
            == 0
        )
    out = tmp_path / "b.h5"
    r = run_cli(
        "batch", "demo-19", "--targets-dir", tdir, *FAST, "--out", out, "--quiet", "--workers", "1"
    )
    assert r.returncode == 0, r.stderr
    s = load_batch(out).summary
    assert [os.path.basename(x) for x in s["targets_file"]] == ["f1.json", "f2.json"]


def test_pool_inline_and_dask_agree(tmp_path, demo_layout):
    """Same seeds, same summary table on every engine (real solver, loopback cluster)."""
    spec = BatchSpec(
        layout=layout_to_dict(demo_layout),
        fields=4,
        seed=3,
        config={**BatchSpec(layout={}, fields=1).config, "max_steps": 120},
    )
    run_batch(spec, tmp_path / "inline.h5", workers=1, quiet=True)
    run_batch(spec, tmp_path / "pool.h5", workers=2, quiet=True)
    run_batch(spec, tmp_path / "dask.h5", workers=2, scheduler="local", quiet=True)
    ref = _table(tmp_path / "inline.h5")
    _assert_same(ref, _table(tmp_path / "pool.h5"))
    _assert_same(ref, _table(tmp_path / "dask.h5"))


_KILL_SCRIPT = textwrap.dedent("""
    import sys
    from astrobot_mnf.batch import BatchSpec, run_batch
    from astrobot_mnf.layout import bundled_layout_path, layout_to_dict, load_layout
    spec = BatchSpec(layout=layout_to_dict(load_layout(bundled_layout_path("demo-19"))),
                     fields=int(sys.argv[2]), seed=11, solver={solver!r}, keep_paths=True)
    run_batch(spec, sys.argv[1], workers=2, quiet=True)
""").format(solver=SOLVER)


def _n_finished(path):
    try:
        with h5py.File(path, "r", locking=False) as f:
            return int(f.attrs.get("n_finished", 0))
    except (OSError, KeyError):
        return 0


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_killed_run_keeps_finished_fields_and_resumes(tmp_path, sig):
    n = 24
    out = tmp_path / "b.h5"
    env = {**os.environ, "FAKE_SOLVER_SLEEP": "0.1"}
    cmd = [sys.executable, "-c", _KILL_SCRIPT, str(out), str(n)]
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stderr=subprocess.PIPE, preexec_fn=default_sigint
    )
    deadline = time.monotonic() + 60
    while _n_finished(out) < 6 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.kill(proc.pid, sig)
    proc.wait(timeout=30)
    assert proc.returncode != 0
    kept = load_batch(out)  # readable right after the kill
    done = len(kept.summary["job"])
    assert 6 <= done < n
    subprocess.run(cmd, cwd=REPO, env={**env, "FAKE_SOLVER_SLEEP": "0"}, check=True, timeout=60)
    subprocess.run(cmd[:-2] + [str(tmp_path / "ref.h5"), str(n)], cwd=REPO, check=True, timeout=60)
    _assert_same(_table(out), _table(tmp_path / "ref.h5"))
    with h5py.File(out, "r") as f:
        assert len(f["fields"]) == n
        for job in kept.summary["job"]:  # the fields finished before the kill are intact
            assert f[f"fields/{job:06d}"].attrs["finished"]
