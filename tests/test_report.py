"""The batch report: incomplete fields and their reproduce commands, timing, figures, HTML."""

from __future__ import annotations

import json
import shlex

import numpy as np
import pytest

from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.settings import parse_value
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import layout_to_dict, load_layout
from astrobot_mnf.layout.presets import bundled_layout_path
from astrobot_mnf.store.batch_file import BatchWriter, FieldRecord
from astrobot_mnf.viz import report_figures as rf
from astrobot_mnf.viz.report import make_report
from astrobot_mnf.viz.report_data import Timeline
from astrobot_mnf.viz.report_repro import config_overrides, reproduce_command
from tests.conftest import run_cli

N = 19  # demo-19
BASE = {**RunConfig().to_dict(), "retries": 1, "escape_single_joint": False}


def _record(job, n_failed=0, steps=100, start=True, paths=False, seed=None, max_steps=300):
    rng = np.random.default_rng(job)
    reached = np.ones(N, bool)
    reached[:n_failed] = False
    failure = np.array(["deadlock" if not r else "" for r in reached], dtype=object)
    if n_failed > 1:
        failure[1] = "displaced"
    blocking = -np.ones((N, 3), np.int64)
    blocking[:n_failed, :2] = [5, 6]
    conv = np.where(reached, steps, -1)
    st = np.where(reached, rng.integers(0, steps // 2, N), -1)
    arrays = {
        "robot_ids": np.arange(N, dtype=np.int64),
        "has_target": np.ones(N, bool),
        "target_angles": rng.uniform([0, 20], [360, 170], (N, 2)),
        "reached": reached,
        "convergence_step": conv,
        "failure": failure,
        "blocking": blocking,
    }
    if start:
        arrays["start_step"] = st
    if paths:
        t = np.arange(steps + 1)[:, None]
        frac = np.clip((t - st[None]) / np.maximum(conv - st, 1)[None], 0, 1)  # (T+1, N)
        frac[:, ~reached] = 0.0
        fold = np.array([0.0, 180.0])
        arrays["paths"] = fold + frac[..., None] * (arrays["target_angles"] - fold)
    c = (N - n_failed) / N
    summary = {
        "job": job,
        "field": job % 4,
        "combo": job // 4,
        "seed": 1000 + job if seed is None else seed,
        "targets_file": "",
        "robots": N,
        "targets": N,
        "reached": N - n_failed,
        "n_failed": n_failed,
        "n_deadlock": n_failed - (n_failed > 1),
        "n_displaced": int(n_failed > 1),
        "n_unreachable": 0,
        "local_solved": 0,
        "local_wall_s": 0.0,
        "completeness": c,
        "steps": steps,
        "motion_time_s": steps / 30.0,
        "wall_s": 0.1,
        "collisions": 0,
        "min_clearance": 1.0,
        "param_max_steps": max_steps,
    }
    rec = FieldRecord(job, job % 4, job // 4, summary["seed"], "", {"max_steps": max_steps}, {}, {})
    rec.arrays, rec.summary = arrays, summary
    return rec


def _batch(path, records, layout=None):
    layout = layout or layout_to_dict(load_layout(bundled_layout_path("demo-19")))
    sweep = [("max_steps", [300, 600])]
    spec = {"config": BASE, "sweep": [["max_steps", [300, 600]]], "seed": 0}
    attrs = {
        "command_line": "astrobot-mnf batch demo-19 ...",
        "spec_json": json.dumps(spec),
        "layout_json": json.dumps(layout),
        "sweep_names": json.dumps(["max_steps"]),
    }
    with BatchWriter(path, {"x": 1}, attrs, sweep, n_jobs=len(records)) as w:
        for r in records:
            w.write(r)
    return path


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    d = tmp_path_factory.mktemp("rep")
    recs = [_record(j, max_steps=300 if j < 4 else 600) for j in range(8)]
    recs[2] = _record(2, n_failed=2, max_steps=300)
    path = _batch(d / "b.h5", recs)
    return path, make_report(path, d / "out"), d / "out"


def test_incomplete_field_named_with_robots_reasons_and_command(synthetic):
    _, rep, out = synthetic
    assert rep["fields_incomplete"] == 1 and rep["fields_complete"] == 7
    (e,) = rep["incomplete"]
    assert (e["job"], e["seed"], e["reached"], e["targets"]) == (2, 1002, 17, 19)
    assert e["failed"] == [
        {"robot": 0, "reason": "deadlock", "blocking": [5, 6]},
        {"robot": 1, "reason": "displaced", "blocking": [5, 6]},
    ]
    assert e["command"] == (
        "astrobot-mnf run demo-19 --seed 1002 --set max_steps=300 "
        "--set escape_single_joint=false --set retries=1"
    )
    md = (out / "report.md").read_text()
    row = (
        "| 2 (job 2, max_steps=300) | seed 1002 | 89.47 % (17/19) | 0 deadlock (blocked by "
        f"5, 6); 1 displaced (blocked by 5, 6) | `{e['command']}` |"
    )
    assert row in md.splitlines()
    assert json.loads((out / "report.json").read_text())["incomplete"][0] == e


def test_html_is_one_self_contained_page(synthetic):
    _, rep, out = synthetic
    html = (out / "report.html").read_text()
    # the four batch figures, the failures figure and the zoom of the incomplete field
    assert html.count("data:image/png;base64,") == len(rep["figures"]) == 6
    assert "http://" not in html and "https://" not in html and "<script" not in html
    assert "Incomplete fields" in html and "displaced" in html and "--seed 1002" in html


def test_per_robot_start_and_moving_times(synthetic):
    _, rep, _ = synthetic
    assert rep["start_times_from"] == "start_step"
    assert rep["robot_start_s"]["n"] == rep["robot_moving_s"]["n"] == 8 * N - 2
    assert rep["robots_arriving_in_last_step"] == 8 * N - 2
    # start + moving time = arrival, robot by robot (arrival is the step count here)
    assert rep["robot_start_s"]["mean"] + rep["robot_moving_s"]["mean"] == pytest.approx(100 / 30.0)
    last = rep["completeness_vs_time"][-1]
    assert last["on_target_pct"] == pytest.approx(100 * (8 * N - 2) / (8 * N))


def test_paths_only_file_derives_start_steps_and_travel(tmp_path):
    recs = [_record(j, n_failed=j % 2, start=False, paths=True) for j in range(3)]
    rep = make_report(_batch(tmp_path / "b.h5", recs), tmp_path / "o")
    assert rep["start_times_from"] == "paths"
    want = np.concatenate([r.arrays["convergence_step"][r.arrays["reached"]] for r in recs])
    assert rep["robot_arrival_s"]["n"] == want.size
    curve = rep["completeness_vs_time"]
    assert all(0 <= p["travel_done_pct"] <= 100 for p in curve)
    assert curve[0]["travel_done_pct"] < curve[-2]["travel_done_pct"] <= 100


def test_file_without_start_steps_or_paths_says_so(tmp_path):
    rep = make_report(_batch(tmp_path / "b.h5", [_record(0, start=False)]), tmp_path / "o")
    assert rep["start_times_from"] == "" and rep["robot_start_s"] == {"n": 0}
    assert "--keep-paths" in (tmp_path / "o" / "report.md").read_text()


def test_custom_layout_written_beside_the_report(tmp_path):
    layout = layout_to_dict(load_layout(bundled_layout_path("demo-19")))
    layout["name"] = "my-plane"
    layout["robots"][0]["x"] += 0.001
    path = _batch(tmp_path / "b.h5", [_record(0, n_failed=1)], layout=layout)
    rep = make_report(path, tmp_path / "o")
    written = tmp_path / "o" / "layout.json"
    assert json.loads(written.read_text()) == layout
    assert shlex.split(rep["incomplete"][0]["command"])[2] == str(written)


def test_config_overrides_read_back_as_the_same_values():
    base = {**BASE, "mnf.lambda3": 0.0025, "association": "3", "method": "dnf"}
    ov = config_overrides(base, {"max_steps": 900})
    assert ov == {
        "method": "dnf",
        "max_steps": 900,
        "mnf.lambda3": 0.0025,
        "association": "3",
        "escape_single_joint": False,
        "retries": 1,
    }
    argv = shlex.split(reproduce_command("x.json", 7, "t 1.csv", ov))
    assert argv[:7] == ["astrobot-mnf", "run", "x.json", "--seed", "7", "--targets", "t 1.csv"]
    sets = [a for a in argv[7:] if a != "--set"]
    for s in sets:
        name, _, text = s.partition("=")
        assert parse_value(name, text) == ov[name]


def test_percent_axes_end_at_100_and_counts_sit_on_integers():
    s = {
        "job": np.arange(200),
        "n_failed": np.r_[np.zeros(199, int), 5],
        "completeness": np.r_[np.ones(199), 0.9897],
    }
    inc = [{"job": 199, "completeness": 0.9897}]
    fig = rf.completeness_figure(s, inc)
    hist, strip = fig.axes
    assert hist.get_yscale() == "log"  # 199 fields and 1 field both visible
    assert strip.get_ylim()[1] == 100.0 and strip.get_ylim()[0] < 98.97
    assert all(float(t).is_integer() for t in hist.get_xticks())
    col = np.r_[np.full(100, 1), np.full(100, 2)]
    ax = rf.sweep_figure("retries", [1, 2], [col == 1, col == 2], s["completeness"]).axes[0]
    assert ax.get_ylim()[1] == 100.0
    ax = rf.failures_figure({"deadlock": 3, "displaced": 1}).axes[0]
    assert all(float(t).is_integer() for t in ax.get_xticks())
    g = np.linspace(0, 10, 5)
    tl = Timeline(g, np.ones((2, 5)), np.ones((2, 5)), np.zeros((0, 5)))
    assert rf.progress_figure(tl).axes[0].get_ylim() == (0.0, 100.0)


def test_bad_input(tmp_path):
    empty = _batch(tmp_path / "e.h5", [])
    with pytest.raises(InputError, match="no finished field"):
        make_report(empty, tmp_path / "o")
    notbatch = tmp_path / "x.h5"
    notbatch.write_text("not hdf5")
    r = run_cli("report", notbatch, "-o", tmp_path / "o2")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_sweep_values_and_masks_take_a_swept_none():
    from astrobot_mnf.viz.report import sweep_mask, sweep_values

    col = np.array([np.nan, 2.0, np.nan, 1.5])
    assert sweep_values(col) == [None, 1.5, 2.0]
    assert sweep_mask(col, None).tolist() == [True, False, True, False]
    assert sweep_mask(col, 2.0).tolist() == [False, True, False, False]
    assert sweep_values(np.array(["b", "a", "b"])) == ["a", "b"]


@pytest.mark.slow
def test_reproduce_command_replans_the_same_failure(tmp_path):
    """A real batch with failing fields; each report command replans its field exactly."""
    out = tmp_path / "b.h5"
    args = ("batch", "demo-19", "--fields", "2", "--workers", "1", "--out", out)
    # the residual-cluster stage off: it would plan these few deadlocked robots home
    r = run_cli(*args, "--set", "max_steps=300", "--set", "retries=1", "--set", "local_samples=0")
    assert r.returncode == 0, r.stderr
    rep = make_report(out, tmp_path / "rep")
    assert rep["incomplete"], "these settings are chosen so that demo-19 fields fail"
    for e in rep["incomplete"]:
        argv = shlex.split(e["command"])
        one = run_cli(*argv[1:], "--json", cwd=tmp_path)
        assert one.returncode == 0, one.stderr
        s = json.loads(one.stdout)
        got = [
            {"robot": int(k), "reason": v["reason"], "blocking": v["blocking"]}
            for k, v in s["failures"].items()
        ]
        assert got == e["failed"] and s["reached"] == e["reached"]
