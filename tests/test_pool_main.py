"""The process pool never runs the caller's main module: unguarded scripts work.

A script without an ``if __name__ == "__main__":`` guard used to be run again in
every pool worker (multiprocessing re-runs ``__main__`` in forkserver children), so
``run_batch(..., workers=2)`` from it started a batch inside each worker on the same
file ("in use by another batch") and broke the pool. Each script runs in its own
session; the test asserts that its process group is empty afterwards.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from astrobot_mnf.batch import pool
from tests.hardening_support import wait_no_survivors

#: An unguarded script: the whole file is module-level code.
SCRIPT = """\
import json
import astrobot_mnf as am

layout = am.load_layout("demo-19")
done = am.run_batch(layout, "b.h5", fields=2, workers=2, config=am.RunConfig(max_steps=120))
rows = am.load_batch("b.h5").summary["job"]
print(json.dumps({"total": done.total, "planned": done.planned, "jobs": sorted(map(int, rows))}))
"""


@pytest.mark.parametrize("how", ["file", "stdin"])
def test_run_batch_from_an_unguarded_script(tmp_path, how):
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    cmd = [sys.executable, str(script)] if how == "file" else [sys.executable, "-"]
    proc = subprocess.Popen(
        cmd,
        cwd=tmp_path,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(SCRIPT if how == "stdin" else None, timeout=300)
    finally:
        left = wait_no_survivors(proc.pid)
    assert proc.returncode == 0, err
    assert "Traceback" not in err, err
    assert json.loads(out.strip().splitlines()[-1]) == {"total": 2, "planned": 2, "jobs": [0, 1]}
    assert left == [], f"survivors: {left}"


def _double(x):
    return 2 * x


def test_a_function_of_main_is_refused_before_any_worker_starts():
    def from_main(x):
        return x

    from_main.__module__ = "__main__"
    with pytest.raises(ValueError, match="from_main is defined in __main__"):
        next(pool.imap_unordered(from_main, [(1,)], 2))
    # also as an argument of a task (the paper runner passes its task function so)
    with pytest.raises(ValueError, match="__main__"):
        next(pool.imap_unordered(_double, [(from_main,)], 2))
    assert sorted(pool.imap_unordered(_double, [(1,), (2,)], 2)) == [2, 4]
