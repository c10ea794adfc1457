"""Issue 11: no process outlives a killed batch; SIGTERM is exit 143; quiet Ctrl-C.

Each batch runs in its own session; only its parent is signalled (as a crash or
``kill`` would), and the test asserts that its process group is empty within 5 s,
killing the whole group in any case.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import pytest

from astrobot_mnf.batch import load_batch
from astrobot_mnf.orphans import exit_with_parent, process_alive
from tests.hardening_support import FAKE_BATCH, popen_cli, wait_no_survivors


def _n_finished(path) -> int:
    try:
        with h5py.File(path, "r", locking=False) as f:
            return int(f.attrs.get("n_finished", 0))
    except (OSError, KeyError):
        return 0


def _start(tmp_path, n=60, workers=2, extra=(), sleep="0.2", stderr=None):
    out = tmp_path / "b.h5"
    args = ["batch", "demo-19", "--fields", n, "--out", out, "--workers", workers, *extra]
    proc = popen_cli(args, env={"FAKE_SOLVER_SLEEP": sleep}, script=FAKE_BATCH, stderr=stderr)
    deadline = time.monotonic() + 90
    while _n_finished(out) < 2:
        assert proc.poll() is None, "the batch ended early"
        assert time.monotonic() < deadline, "no field finished"
        time.sleep(0.05)
    return proc, out


def test_sigkill_of_the_batch_leaves_no_process(tmp_path):
    proc, out = _start(tmp_path)
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        left = wait_no_survivors(proc.pid)
    assert left == [], f"survivors: {left}"
    assert len(load_batch(out).summary["job"]) >= 2  # readable, finished fields kept


def test_sigterm_is_exit_143_and_the_file_stays_readable(tmp_path):
    proc, out = _start(tmp_path, stderr=subprocess.PIPE)
    try:
        os.kill(proc.pid, signal.SIGTERM)
        err = proc.communicate(timeout=30)[1].decode()
    finally:
        left = wait_no_survivors(proc.pid)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and "terminated" in err
    assert left == []
    kept = load_batch(out)
    assert 2 <= len(kept.summary["job"]) < 60


def test_ctrl_c_of_the_group_is_one_line(tmp_path):
    proc, _ = _start(tmp_path, extra=["--quiet"], stderr=subprocess.PIPE)
    try:
        os.killpg(proc.pid, signal.SIGINT)
        err = proc.communicate(timeout=30)[1].decode()
    finally:
        left = wait_no_survivors(proc.pid)
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["astrobot-mnf: interrupted"], err
    assert left == []


@pytest.mark.slow
@pytest.mark.parametrize("how", ["sigint-group", "sigkill-parent"])
def test_dask_local_cluster(tmp_path, how):
    pytest.importorskip("distributed")
    proc, _ = _start(
        tmp_path, extra=["--scheduler", "local", "--quiet"], stderr=subprocess.PIPE, sleep="0.5"
    )
    try:
        if how == "sigint-group":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, signal.SIGKILL)
        err = proc.communicate(timeout=60)[1].decode()
    finally:
        left = wait_no_survivors(proc.pid)
    assert left == []
    if how == "sigint-group":
        assert proc.returncode == 130
        assert err.strip().splitlines() == ["astrobot-mnf: interrupted"], err


def test_process_alive():
    assert process_alive(os.getpid())
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    deadline = time.monotonic() + 30
    while process_alive(child.pid):  # an unreaped zombie counts as dead
        assert time.monotonic() < deadline
        time.sleep(0.05)
    child.wait()
    assert not process_alive(child.pid)


def test_watchdog_ends_a_process_whose_parent_is_gone():
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    script = (
        "import sys, time\n"
        "from astrobot_mnf.orphans import exit_with_parent\n"
        "exit_with_parent(int(sys.argv[1]), poll_s=0.05)\n"
        "time.sleep(60)\n"
    )
    watched = subprocess.Popen([sys.executable, "-c", script, str(sleeper.pid)])
    try:
        time.sleep(1.0)
        assert watched.poll() is None
        sleeper.kill()
        sleeper.wait()
        assert watched.wait(timeout=10) == 1
    finally:
        for p in (sleeper, watched):
            if p.poll() is None:
                p.kill()
    assert callable(exit_with_parent)
