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
    assert r["summary"]["steps"] == s["steps"] and r["paths"].shape[0] == s["steps"] + 1
    with h5py.File(out) as f:
        assert f["paths"].attrs["units"] == "deg"
        assert json.loads(f.attrs["config_json"])["seed"] == 4
        assert json.loads(f.attrs["summary_json"]) == s
    np.testing.assert_array_equal(r["reached"], r["has_target"])


def test_run_human_summary_states_the_json_numbers():
    args = ("run", "demo-19", "--method", "dnf", "--max-steps", "300")
    proc, js = run_cli(*args), run_cli(*args, "--json")
    assert proc.returncode == 0 and js.returncode == 0, proc.stderr
    s = json.loads(js.stdout)
    lines = {ln.split()[0]: ln for ln in proc.stdout.splitlines() if ln.strip()}
    assert f"({s['reached']}/{s['targets']} reached)" in lines["complete"]
    assert lines["steps"].split()[1] == str(s["steps"])
    assert lines["collisions"].split()[1] == "0"


def test_run_seed_reproduces_the_batch_field_of_that_seed(tmp_path):
    from astrobot_mnf.batch import field_seed
    from astrobot_mnf.store.batch_read import load_batch

    out = tmp_path / "b.h5"
    proc = run_cli(
        "batch",
        "demo-19",
        "--fields",
        "2",
        "--seed",
        "5",
        "--workers",
        "1",
        "--out",
        out,
        "--set",
        "max_steps=400",
    )
    assert proc.returncode == 0, proc.stderr
    b = load_batch(out)
    seed = field_seed(5, 1)
    assert int(b.summary["seed"][1]) == seed
    one = run_cli(
        "demo-19",
        "--seed",
        str(seed),
        "--set",
        "max_steps=400",
        "--json",
        "--out",
        tmp_path / "r.h5",
    )
    s = json.loads(one.stdout)
    field = b.field(1)
    r = read_result(tmp_path / "r.h5")
    assert s["steps"] == b.summary["steps"][1] and s["reached"] == b.summary["reached"][1]
    for name in (
        "robot_ids",
        "has_target",
        "target_angles",
        "reached",
        "convergence_step",
        "failure",
        "blocking",
    ):
        np.testing.assert_array_equal(r[name], field[name])


def test_run_set_reaches_every_setting_and_rejects_bad_ones(tmp_path):
    proc = run_cli(
        "demo-19",
        "--set",
        "retries=0",
        "--set",
        "max_rounds=1",
        "--json",
        "--out",
        tmp_path / "r.h5",
    )
    assert proc.returncode == 0, proc.stderr
    cfg = json.loads(h5py.File(tmp_path / "r.h5").attrs["config_json"])
    assert cfg["retries"] == 0 and cfg["max_rounds"] == 1
    for bad, needle in (
        (["--set", "nosuch=1"], "unknown setting"),
        (["--set", "retries=-1"], "retries"),
        (["--set", "seed=3"], "--seed"),
    ):
        p = run_cli("demo-19", *bad)
        assert p.returncode == 2 and needle in p.stderr and "Traceback" not in p.stderr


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
        (["demo-19", "--method", "astar"], "method: expected one of mnf, dnf"),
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


def test_run_animate_writes_a_gif_and_checks_the_name_first(tmp_path):
    gif = tmp_path / "a.gif"
    proc = run_cli("demo-19", "--seed", "3", "--animate", gif, "--json")
    assert proc.returncode == 0, proc.stderr
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a") and gif.stat().st_size > 50_000
    for bad in ("a.avi", "missing/a.gif"):
        p = run_cli("demo-19", "--animate", tmp_path / bad)
        assert p.returncode == 2 and "--animate" in p.stderr and "Traceback" not in p.stderr
