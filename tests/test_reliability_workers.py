"""Issue 26, item 10: a pool worker that dies (OOM killer, ``kill -9``) is survived.

The lost tasks run again on a fresh pool; a task whose worker dies
``pool.MAX_ATTEMPTS`` times is given up (``pool.WorkerLost``; from the command line
one line and exit code 2) once every other task is done. Workers here kill
themselves with SIGKILL, as the out-of-memory killer would: on a task's first
attempt only (a marker file remembers it) or on every attempt. Every run is a
process in its own session; the tests assert that its process group is empty
afterwards, killing the whole group in any case.

This module is also the workers' helper: its task functions and its stand-in
field solver (``run_random_field``) are imported by the pool's workers.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tests.hardening_support import FAKE_BATCH, REPO, wait_no_survivors

# ---- run in the workers ----------------------------------------------------------


def _attempt(marker_dir, key) -> int:
    """Count an attempt of ``key`` with a marker file; the number of this attempt."""
    d = Path(marker_dir)
    (d / f"{key}-{os.getpid()}-{time.monotonic_ns()}").touch()
    return len(list(d.glob(f"{key}-*")))


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(60)  # not reached


def square(x: int, marker_dir: str, victim: int, mode: str):
    """``x * x``; the worker running task ``victim`` kills itself (``once`` or ``always``)."""
    if x == victim and (_attempt(marker_dir, f"task{x}") == 1 or mode == "always"):
        _die()
    time.sleep(0.05)  # the other worker has tasks in flight when one dies
    return x, x * x


def run_random_field(model, seed, config):
    """Stand-in solver: ``KILL_SEED``'s field kills its worker (``KILL_MODE``).

    ``REAL_SOLVER=1`` plans with the real planner, else with the fast fake one of
    :mod:`tests.test_batch_support`.
    """
    if str(seed) == os.environ.get("KILL_SEED"):
        n = _attempt(os.environ["KILL_DIR"], f"seed{seed}")
        if n == 1 or os.environ.get("KILL_MODE") == "always":
            _die()
    if os.environ.get("REAL_SOLVER") == "1":
        from astrobot_mnf.coordination import run_random_field as real
    else:
        from tests.test_batch_support import run_random_field as real
    return real(model, seed, config)


def plan_field(model, assignment, config):
    """Stand-in for ``plan_field`` (not used by these tests' random fields)."""
    from tests.test_batch_support import plan_field as fake

    return fake(model, assignment, config)


# ---- the tests -------------------------------------------------------------------

#: A script: ``square`` over 8 tasks on 2 workers; prints the results or the error.
POOL_SCRIPT = """\
import json, sys
from astrobot_mnf.batch import pool
from tests.test_reliability_workers import square
out = {"results": []}
try:
    for r in pool.imap_unordered(square, [(x, sys.argv[1], 3, sys.argv[2]) for x in range(8)], 2):
        out["results"].append(r)
except pool.WorkerLost as exc:
    out.update(error=str(exc), tasks=list(exc.tasks), causes=exc.causes)
print(json.dumps(out))
"""

BATCH = FAKE_BATCH.replace("tests.test_batch_support", "tests.test_reliability_workers")


def _run(cmd, env=None, timeout=300) -> tuple[int, str, str]:
    """Run ``cmd`` in its own session; (exit code, stdout, stderr); no survivors."""
    proc = subprocess.Popen(
        cmd,
        cwd=REPO,
        env={**os.environ, **(env or {})},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        left = wait_no_survivors(proc.pid)
    assert left == [], f"survivors: {left}"
    return proc.returncode, out, err


def _pool(tmp_path, mode):
    rc, out, err = _run([sys.executable, "-c", POOL_SCRIPT, str(tmp_path), mode])
    assert rc == 0, err
    assert "Traceback" not in err, err
    return json.loads(out.strip().splitlines()[-1])


def test_a_task_that_kills_its_worker_once_is_run_again(tmp_path):
    res = _pool(tmp_path, "once")
    assert "error" not in res, res
    assert sorted(map(tuple, res["results"])) == [(x, x * x) for x in range(8)]
    assert len(list(tmp_path.glob("task3-*"))) == 2  # killed once, then done


def test_a_task_that_always_kills_its_worker_is_given_up_after_the_others(tmp_path):
    res = _pool(tmp_path, "always")
    assert res["tasks"] == [3]
    assert res["causes"] == {"3": ["killed by SIGKILL", "killed by SIGKILL"]}
    assert "1 of 8 tasks given up" in res["error"], res["error"]
    assert sorted(map(tuple, res["results"])) == [(x, x * x) for x in range(8) if x != 3]
    assert len(list(tmp_path.glob("task3-*"))) == 2  # MAX_ATTEMPTS, no more


def _args(out, fields=6, extra=()):
    args = ["batch", "demo-19", "--fields", fields, "--workers", "2", "--quiet", "--out", out]
    return [sys.executable, "-c", BATCH, *map(str, [*args, *extra])]


def _batch(tmp_path, name, extra=(), **env):
    out = tmp_path / name
    rc, _, err = _run(_args(out, extra=extra), env)
    return rc, err, out


def _same_fields(a, b, n=6) -> None:
    from astrobot_mnf.batch import load_batch

    ba, bb = load_batch(a), load_batch(b)
    assert list(ba.summary["job"]) == list(bb.summary["job"]) == list(range(n))
    for col in ba.summary:
        if col not in ("wall_s", "local_wall_s"):  # timings
            np.testing.assert_array_equal(ba.summary[col], bb.summary[col], err_msg=col)
    for job in range(n):
        fa, fb = ba.field(job), bb.field(job)
        assert sorted(fa) == sorted(fb)
        for key in fa:
            va, vb = _untimed(fa[key]), _untimed(fb[key])
            np.testing.assert_array_equal(va, vb, err_msg=f"{job} {key}")


def _untimed(value):
    """``value`` without its timings (``wall_s``, ``local_wall_s`` of a field's summary)."""
    timings = ("wall_s", "local_wall_s")
    return (
        {k: v for k, v in value.items() if k not in timings} if isinstance(value, dict) else value
    )


def _kill_env(tmp_path, field, mode, real=False):
    from astrobot_mnf.batch import field_seed

    marks = tmp_path / "marks"
    marks.mkdir(exist_ok=True)
    return {
        "KILL_SEED": str(field_seed(0, field)),
        "KILL_MODE": mode,
        "KILL_DIR": str(marks),
        "REAL_SOLVER": "1" if real else "0",
    }


def test_batch_with_a_killed_worker_equals_an_uninterrupted_run(tmp_path):
    extra = ["--set", "max_steps=200"]
    rc, err, ref = _batch(tmp_path, "ref.h5", extra, REAL_SOLVER="1")
    assert rc == 0, err
    rc, err, out = _batch(tmp_path, "b.h5", extra, **_kill_env(tmp_path, 2, "once", real=True))
    assert rc == 0, err
    assert err.strip() == "", err
    assert len(list((tmp_path / "marks").glob("seed*"))) == 2  # killed once, rerun
    _same_fields(out, ref)


def test_batch_with_a_field_that_always_kills_its_worker(tmp_path):
    rc, err, ref = _batch(tmp_path, "ref.h5")
    assert rc == 0, err
    env = _kill_env(tmp_path, 4, "always")
    rc, err, out = _batch(tmp_path, "b.h5", **env)
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert "Traceback" not in err and len(lines) == 1, err
    assert lines[0].startswith("astrobot-mnf: error: 1 of 6 fields given up (job 4, seed "), err
    assert "killed by SIGKILL, killed by SIGKILL" in lines[0], err
    from astrobot_mnf.batch import load_batch

    assert sorted(load_batch(out).summary["job"]) == [0, 1, 2, 3, 5]  # the rest kept
    # the same command resumes once the field no longer kills its worker
    rc, err, _ = _batch(tmp_path, "b.h5")
    assert rc == 0, err
    _same_fields(out, ref)


def _workers_of(pid: int) -> list[int]:
    """The pool workers of batch process ``pid``: children of its forkserver."""
    r = subprocess.run(["ps", "-o", "pid=,ppid=", "-g", str(pid)], capture_output=True, text=True)
    rows = [tuple(map(int, ln.split())) for ln in r.stdout.splitlines() if ln.strip()]
    children = {p for p, pp in rows if pp == pid}
    return [p for p, pp in rows if pp in children]


def test_kill_9_of_every_worker_mid_batch_loses_no_field(tmp_path):
    from tests.test_hardening_processes import _n_finished

    out, ref = tmp_path / "b.h5", tmp_path / "ref.h5"
    env = {**os.environ, "FAKE_SOLVER_SLEEP": "0.3"}
    proc = subprocess.Popen(
        _args(out, fields=12), cwd=REPO, env=env, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while _n_finished(out) < 2 or len(_workers_of(proc.pid)) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, "no field finished"
            time.sleep(0.05)
        for pid in _workers_of(proc.pid):  # as the out-of-memory killer would, twice over
            os.kill(pid, signal.SIGKILL)
        err = proc.communicate(timeout=120)[1]
    finally:
        left = wait_no_survivors(proc.pid)
    assert left == [], f"survivors: {left}"
    assert proc.returncode == 0, err
    assert err.strip() == "", err
    rc, _, err = _run(_args(ref, fields=12))
    assert rc == 0, err
    _same_fields(out, ref, n=12)
