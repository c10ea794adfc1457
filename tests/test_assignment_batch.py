"""Assignment statistics through the batch engine: jobs, engines, resume, CLI, report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from astrobot_mnf.assignment.assign import IDLE_REASONS
from astrobot_mnf.assignment.batch_job import ASSIGNMENT_COLUMNS, catalog_size, make_spec
from astrobot_mnf.batch import load_batch, run_batch
from astrobot_mnf.errors import InputError
from tests.conftest import run_cli

#: Columns that are wall times: not reproducible, left out of engine comparisons.
TIMES = ("build_s", "solve_s", "plan_s", "wall_s")


@pytest.fixture(scope="module")
def spec(demo_layout):
    return make_spec(demo_layout, (0.5, 2.0), ("ilp", "greedy"), 2, seed=3)


@pytest.fixture(scope="module")
def inline_file(spec, tmp_path_factory):
    path = tmp_path_factory.mktemp("ab") / "inline.h5"
    out = run_batch(spec, path, workers=1, quiet=True)
    assert (out.total, out.planned, out.skipped) == (8, 8, 0)
    return path


def _table(path) -> dict:
    s = load_batch(path).summary
    return {k: v for k, v in s.items() if k not in TIMES}


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_jobs_are_catalogs_of_each_density_and_method_on_shared_seeds(inline_file, demo_layout):
    b = load_batch(inline_file)
    s = b.summary
    assert b.kind == "assignment" and b.sweep_names == ["density", "method"]
    assert list(s["catalog"]) == [catalog_size(d, 19) for d in s["param_density"]]
    assert list(s["catalog"][:2]) == [10, 10] and list(s["catalog"][4:6]) == [38, 38]
    # every combination runs the same two field seeds: ILP and greedy see one catalog
    assert len(set(s["seed"])) == 2 and list(s["seed"][:2]) == list(s["seed"][2:4])
    assert set(s["param_method"]) == {"ilp", "greedy"}
    assert (s["planned_completeness"] == 1.0).all() and (s["collisions"] == 0).all()
    assert (s["idle_unexplained"] == 0).all()
    # the idle counts add up, by reason, to the idle robots
    by_reason = sum(s[f"idle_{r}"] for r in IDLE_REASONS)
    np.testing.assert_array_equal(by_reason, s["idle"])
    np.testing.assert_array_equal(s["assigned"] + s["idle"], s["robots"])
    np.testing.assert_allclose(s["assigned_fraction"], s["assigned"] / 19)
    assert (s["weight"] <= s["weight_upper_bound"] + 1e-9).all()


def test_summary_columns_are_the_declared_ones_and_reasons_match(inline_file):
    s = load_batch(inline_file).summary
    assert list(s) == [n for n, _ in ASSIGNMENT_COLUMNS] + ["param_density", "param_method"]
    assert {n[5:] for n, _ in ASSIGNMENT_COLUMNS if n.startswith("idle_")} == set(IDLE_REASONS)


def test_ilp_weight_is_at_least_greedy_on_every_catalog(inline_file):
    s = load_batch(inline_file).summary
    w = {
        (d, seed, m): x
        for d, seed, m, x in zip(
            *(s[k] for k in ("param_density", "seed", "param_method", "weight")), strict=True
        )
    }
    pairs = [(w[d, seed, "ilp"], w[d, seed, "greedy"]) for d, seed, m in w if m == "ilp"]
    assert len(pairs) == 4 and all(i >= g - 1e-9 for i, g in pairs)
    assert any(i > g for i, g in pairs)  # the comparison has something to see


def test_field_groups_hold_the_planned_field_and_the_idle_reasons(inline_file):
    b = load_batch(inline_file)
    data = b.field(5)
    s = {k: v[5] for k, v in b.summary.items()}
    idx, reason = data["catalog_index"], data["idle_reason"].astype(str)
    assert len(idx) == 19 and (idx >= 0).sum() == s["assigned"]
    assert ((reason == "") == (idx >= 0)).all()
    assert data["has_target"].sum() == s["assigned"]
    assert data["reached"][data["has_target"]].all()  # planned at 100 %
    assert data["params"] == {"density": 2.0, "method": "ilp"}


def test_two_workers_give_the_same_records_as_inline(spec, inline_file, tmp_path):
    run_batch(spec, tmp_path / "pool.h5", workers=2, quiet=True)
    _same(_table(inline_file), _table(tmp_path / "pool.h5"))


def test_a_stopped_batch_resumes_and_ends_with_the_same_records(spec, inline_file, tmp_path):
    path = tmp_path / "part.h5"

    def stop_after_three(rec, seen=[]):  # noqa: B006 - counts calls of this run
        seen.append(rec.job)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_batch(spec, path, workers=1, quiet=True, on_field=stop_after_three)
    assert len(load_batch(path).summary["job"]) == 3
    out = run_batch(spec, path, workers=1, quiet=True)
    assert (out.skipped, out.planned) == (3, 5)
    _same(_table(inline_file), _table(path))
    again = run_batch(spec, path, workers=1, quiet=True)
    assert (again.skipped, again.planned) == (8, 0)


def test_resume_with_other_settings_is_refused(spec, inline_file, demo_layout):
    other = make_spec(demo_layout, (0.5, 2.0), ("ilp", "greedy"), 2, seed=3, time_limit_s=5.0)
    with pytest.raises(InputError, match="different configuration.*assign"):
        run_batch(other, inline_file, workers=1, quiet=True)


@pytest.mark.parametrize(
    "densities, methods, assign, match",
    [
        ((0.5,), ("lp",), {}, "--methods"),
        ((-1.0,), ("ilp",), {}, "--densities"),
        ((0.0,), ("ilp",), {}, "--densities"),
        ((float("inf"),), ("ilp",), {}, "--densities"),
        ((), ("ilp",), {}, "at least one"),
        ((1.0,), ("ilp",), {"method": "ilp"}, "swept"),
        ((1.0,), ("ilp",), {"bogus": 1}, "bogus"),
        ((1.0,), ("ilp",), {"time_limit_s": -1}, "time_limit_s"),
    ],
)
def test_bad_specs_are_refused(demo_layout, densities, methods, assign, match):
    with pytest.raises(InputError, match=match):
        make_spec(demo_layout, densities, methods, 1, **assign)


def test_field_batches_keep_their_identity(demo_layout):
    from astrobot_mnf.batch import BatchSpec
    from astrobot_mnf.layout import layout_to_dict

    spec = BatchSpec(layout=layout_to_dict(demo_layout), fields=2)
    assert "kind" not in spec.identity() and spec.run_params({"a": 1}) == {"a": 1}
    with pytest.raises(InputError, match="kind"):
        BatchSpec(layout=layout_to_dict(demo_layout), fields=2, kind="other")


@pytest.mark.parametrize(
    "args, match",
    [
        (["--methods", "ilp,foo"], "--methods: expected ilp or greedy, got 'foo'"),
        (["--densities", "-1"], "--densities: each must be a number > 0"),
        (["--densities", "0"], "--densities: each must be a number > 0"),
        (["--densities", "1,x"], "--densities: not a number"),
        (["--densities", "1,,2"], "--densities: expected a comma-separated list"),
        (["--densities", "1,1"], "--densities: repeated value"),
        (["--fields", "0"], "--fields"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, args, match):
    proc = run_cli("assign-batch", "demo-19", "-o", tmp_path / "x.h5", *args, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.h5").exists()


def test_cli_runs_resumes_and_reports(tmp_path):
    out = tmp_path / "ab.h5"
    argv = ["assign-batch", "demo-19", "-o", out, "--densities", "0.5,2", "--fields", "1"]
    first = run_cli(*argv, "--workers", "1", timeout=120)
    assert first.returncode == 0, first.stderr
    assert "4/4 catalogs (0 already done, 4 planned" in first.stdout
    again = run_cli(*argv, "--workers", "1", timeout=120)
    assert again.returncode == 0 and "(4 already done, 0 planned" in again.stdout
    rep = run_cli("report", out, "-o", tmp_path / "rep", timeout=120)
    assert rep.returncode == 0, rep.stderr
    assert "ILP >= greedy on 2 of 2 pairs" in rep.stdout
    r = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert r["kind"] == "assignment" and len(r["groups"]) == 4
    assert "assign-batch demo-19" in r["command_line"]
    for fig in ("assigned_fraction.png", "assignment_quality.png"):
        assert (tmp_path / "rep" / fig).stat().st_size > 10_000
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "| 0.5 | 10 | ilp | 1 |" in md and "Idle robots and why" in md
    html = (tmp_path / "rep" / "report.html").read_text()
    assert html.count("data:image/png;base64") == 2 and "greedy" in html


def test_report_of_an_unplanned_batch_says_so(demo_layout, tmp_path):
    from astrobot_mnf.viz.report import make_report

    spec = make_spec(demo_layout, (1.0,), ("greedy",), 2, seed=1, plan=False)
    run_batch(spec, tmp_path / "u.h5", workers=1, quiet=True)
    s = load_batch(tmp_path / "u.h5").summary
    assert np.isnan(s["planned_completeness"]).all() and (s["collisions"] == -1).all()
    assert load_batch(tmp_path / "u.h5").failures() == {}
    r = make_report(tmp_path / "u.h5", tmp_path / "rep")
    assert r["paired"]["pairs"] == 0 and r["groups"][0]["planned"] == 0
    assert "not planned" in (tmp_path / "rep" / "report.md").read_text()
