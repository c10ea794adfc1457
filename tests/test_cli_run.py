"""End-to-end tests of the run command on small layouts."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from astrobot_mnf.store.result_file import read_result
from tests.conftest import run_cli

KEYS = (
    "robots",
    "targets",
    "completeness",
    "reached",
    "deadlocked",
    "collisions",
    "steps",
    "motion_time_s",
    "wall_s",
)


def test_run_json_out_plot(tmp_path):
    out, png = tmp_path / "r.h5", tmp_path / "r.png"
    proc = run_cli("demo-19", "--seed", "4", "--json", "--out", out, "--plot", png)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    for k in KEYS:
        assert k in s
    assert s["robots"] == 19 and s["collisions"] == 0 and isinstance(s["deadlocked"], list)
    assert png.stat().st_size > 10_000
    r = read_result(out)
    assert r["format"] == "astrobot-mnf-result" and r["paths"].shape[1:] == (19, 2)
    assert r["steps"] == s["steps"] and r["paths"].shape[0] == s["steps"] + 1
    with h5py.File(out) as f:
        assert f["paths"].attrs["units"] == "deg"
        assert json.loads(f.attrs["config"])["seed"] == 4
    np.testing.assert_array_equal(r["reached"], r["has_target"])


def test_run_human_summary():
    proc = run_cli("run", "demo-19", "--method", "dnf", "--max-steps", "300")
    assert proc.returncode == 0, proc.stderr
    for word in ("complete", "collisions", "wall time", "steps"):
        assert word in proc.stdout


def test_run_with_targets_file_and_bad_targets(tmp_path):
    t = tmp_path / "t.csv"
    t.write_text("robot,x,y\n0,5,-8\n1,400,0\n77,1,1\n")
    proc = run_cli("demo-19", "--targets", t, "--json")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    reasons = {(p["robot"], p["reason"]) for p in s["rejected_targets"]}
    assert (1, "unreachable") in reasons and (77, "unknown_robot") in reasons
    assert s["targets"] == 1 and s["collisions"] == 0


def test_field_to_field(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert run_cli("targets", "random", "demo-19", "--seed", "1", "-o", a).returncode == 0
    assert run_cli("targets", "random", "demo-19", "--seed", "2", "-o", b).returncode == 0
    proc = run_cli("demo-19", "--from-targets", a, "--targets", b, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["collisions"] == 0


@pytest.mark.parametrize(
    "args, needle",
    [
        (["demo-19", "--targets", "missing.csv"], "no such file"),
        (["no-such-layout.json"], "no such file"),
        (["demo-19", "--association", "partial"], "association"),
        (["demo-19", "--step", "-1"], "step_deg"),
        (["demo-19", "--method", "astar"], "invalid choice"),
        (["demo-19", "--seed", "-3"], "seed"),
    ],
)
def test_run_bad_input_exit_2(args, needle, tmp_path):
    proc = run_cli(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_run_malformed_targets_exit_2(tmp_path):
    t = tmp_path / "t.json"
    t.write_text('{"format": "astrobot-mnf-targets", "version": 1, "targets": [{"robot": 1')
    proc = run_cli("demo-19", "--targets", t)
    assert proc.returncode == 2 and "not valid JSON" in proc.stderr


def test_run_unwritable_out_keeps_nothing_half_written(tmp_path):
    proc = run_cli("demo-19", "--out", tmp_path / "missing-dir" / "r.h5")
    assert proc.returncode == 2 and "cannot write" in proc.stderr


def test_default_run_without_arguments():
    proc = run_cli("--json", timeout=600)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["robots"] == 487 and s["collisions"] == 0
