"""The paper runner: per-seed files, resume, a process pool, nothing left after Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from astrobot_mnf.errors import InputError
from astrobot_mnf.paper.engine import load, pending, run_seeds, seed_path
from tests.hardening_support import default_sigint

ROOT = Path(__file__).resolve().parents[1]


def cheap_task(table, seed, options, path):
    """Writes a tiny result (module level, so a forkserver worker can import it)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    row = {"seed": seed, "pid": os.getpid(), "x": options["x"], "options": options}
    Path(path).write_text(json.dumps(row))
    return seed


def test_files_per_seed_resume_and_pool(tmp_path):
    log = open(os.devnull, "w")
    done = run_seeds(1, range(4), 2, tmp_path, {"x": 7}, log=log, task=cheap_task)
    assert done == [0, 1, 2, 3]
    rows = load(1, range(4), tmp_path)
    assert [r["seed"] for r in rows] == [0, 1, 2, 3] and all(r["x"] == 7 for r in rows)
    assert all(r["pid"] != os.getpid() for r in rows)  # ran in worker processes
    # Resume: only the missing seed runs again.
    seed_path(tmp_path, 1, 2).unlink()
    assert pending(1, range(4), tmp_path) == [2]
    assert run_seeds(1, range(4), 1, tmp_path, {"x": 7}, log=log, task=cheap_task) == [2]
    # Files made with other options are not mixed in: they are run again.
    assert pending(1, range(4), tmp_path, {"x": 8}) == [0, 1, 2, 3]
    assert load(1, range(4), tmp_path, {"x": 8}) == []
    assert run_seeds(1, range(1), 1, tmp_path, {"x": 8}, log=log, task=cheap_task) == [0]
    assert load(1, [0], tmp_path)[0]["x"] == 8 and load(1, [1], tmp_path)[0]["x"] == 7


def test_bad_table(tmp_path):
    with pytest.raises(InputError, match="table"):
        run_seeds(3, range(1), 1, tmp_path, {})


def _marked(marker):
    """Pids of live processes whose environment carries ``marker``."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if marker.encode() in (d / "environ").read_bytes():
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs /proc")
def test_ctrl_c_leaves_no_process(tmp_path):
    marker = f"PAPER_ENGINE_TEST={uuid.uuid4().hex}"
    env = dict(os.environ, PAPER_ENGINE_TEST=marker.split("=")[1])
    cmd = [sys.executable, "-m", "astrobot_mnf.cli.main", "paper", "table1"]
    cmd += ["--seeds", "4", "--workers", "2", "--out", str(tmp_path)]
    proc = subprocess.Popen(
        cmd, env=env, cwd=ROOT, stderr=subprocess.PIPE, preexec_fn=default_sigint
    )
    deadline = time.time() + 60
    while len(_marked(marker)) < 4 and time.time() < deadline:  # parent, server, 2 workers
        time.sleep(0.2)
    assert len(_marked(marker)) >= 4
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    deadline = time.time() + 30
    while _marked(marker) and time.time() < deadline:
        time.sleep(0.2)
    assert _marked(marker) == []
    assert not list(tmp_path.rglob("*.json"))  # nothing finished, nothing half-written
