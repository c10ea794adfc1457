"""``astrobot-mnf assign`` on survey fields: exposures, minimums, RA/Dec, bad input."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from astrobot_mnf.assignment import save_catalog
from astrobot_mnf.assignment.mock import survey_catalog
from astrobot_mnf.assignment.sky import deproject
from astrobot_mnf.layout import load_layout, preset_layout
from astrobot_mnf.layout.presets import bundled_layout_path
from astrobot_mnf.targets import load_targets
from tests.test_assignment_cli import cli


@pytest.fixture(scope="module")
def survey_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("cat") / "survey.csv"
    save_catalog(survey_catalog(preset_layout("demo-19"), 100, seed=3), path)
    return path


def test_exposures_write_one_targets_file_each_and_a_summary(tmp_path, survey_csv, capsys):
    plan = tmp_path / "plan"
    rc, out, err = cli(
        capsys, "assign", "demo-19", survey_csv, "-o", plan, "--exposures", "2", "--min-sky", "1",
        "--min-standards", "1", "--json",
    )  # fmt: skip
    assert rc == 0, err
    s = json.loads(out)
    assert sorted(p.name for p in plan.iterdir()) == [
        "exposure-1.csv",
        "exposure-2.csv",
        "summary.json",
    ]
    assert json.loads((plan / "summary.json").read_text())["exposures_planned"] == 2
    for e, path in zip(s["exposures"], sorted(plan.glob("exposure-*.csv")), strict=True):
        assert e["planned_completeness"] == 1.0 and e["collisions"] == 0
        assert len(load_targets(path).robot_ids) == e["assigned"]
        rows = list(csv.DictReader(path.open()))
        assert {r["catalog_id"] for r in rows} == {a["catalog_id"] for a in e["assignments"]}
    assert not s["unmet"] and all(c["status"] == "optimal" for c in s["classes"])
    # a second run needs --force only for what is not ours: our files are replaced
    rc, _, err = cli(capsys, "assign", "demo-19", survey_csv, "-o", plan, "--exposures", "2")
    assert rc == 0, err


def test_moves_between_exposures_are_planned_directly(tmp_path, survey_csv, capsys):
    plan = tmp_path / "plan"
    rc, out, err = cli(
        capsys, "assign", "demo-19", survey_csv, "-o", plan, "--exposures", "3", "--moves",
        "--json",
    )  # fmt: skip
    assert rc == 0, err
    moves = json.loads(out)["moves"]
    assert [(m["from"], m["to"]) for m in moves] == [(1, 2), (2, 3)]
    for m in moves:
        assert m["collisions"] == 0 and m["reached"] == m["assigned"]
        assert 0 < m["lower_bound_s"] <= m["direct_motion_s"] + 1e-9
        assert m["via_fold_motion_s"] > 0
    rc, out, _ = cli(capsys, "assign", "demo-19", survey_csv, "-o", plan, "--exposures", "3")
    assert rc == 0 and "move 1->2" not in out  # only asked for


def test_unmet_minimum_exits_2_naming_the_shortfall(tmp_path, survey_csv, capsys):
    rc, _, err = cli(
        capsys, "assign", "demo-19", survey_csv, "-o", tmp_path / "t.csv", "--min-sky", "40"
    )
    assert rc == 2 and "the field lacks" in err and "sky" in err and "Traceback" not in err
    assert not (tmp_path / "t.csv").exists()
    rc, out, err = cli(
        capsys, "assign", "demo-19", survey_csv, "-o", tmp_path / "t.csv", "--min-sky", "40",
        "--best-effort", "--no-plan",
    )  # fmt: skip
    assert rc == 0, err
    assert "unmet" in out


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--min-sky", "-1"], "--min-sky: must be >= 0"),
        (["--exposures", "0"], "--exposures: must be >= 1"),
        (["--moves"], "--moves: needs --exposures 2 or more"),
        (["--min-sky-per-region", "1"], "no region"),
        (["--center", "10", "20"], "not RA/Dec"),
    ],
)
def test_bad_survey_options(tmp_path, survey_csv, capsys, extra, words):
    rc, _, err = cli(capsys, "assign", "demo-19", survey_csv, "-o", tmp_path / "t.csv", *extra)
    assert rc == 2 and words in err, err


def test_bad_row_exits_2_with_file_and_line(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("id,x,y,type\na,1,2,science\nb,3,4,quasar\n")
    rc, _, err = cli(capsys, "assign", "demo-19", path, "-o", tmp_path / "t.csv")
    assert rc == 2 and f"{path}: line 3, type: expected one of science, sky, standard" in err


def test_radec_catalog_with_center(tmp_path, capsys):
    lay = load_layout(bundled_layout_path("sdss-v-wok"))
    cat = survey_catalog(lay, 300, seed=2, max_visits=1)
    radec = deproject(cat.xy, (185.0, 15.0), 30.0, lay.plate_scale)
    path = tmp_path / "sky.csv"
    lines = ["id,ra,dec,fiber,type"] + [
        f"{i},{float(r)!r},{float(d)!r},{f},{t}"
        for i, (r, d), f, t in zip(cat.ids, radec, cat.fiber, cat.type, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "t.csv"
    rc, text, err = cli(
        capsys, "assign", "sdss-v-wok", path, "-o", out, "--center", "185", "15",
        "--position-angle", "30", "--min-sky", "2", "--no-plan", "--json",
    )  # fmt: skip
    assert rc == 0, err
    s = json.loads(text)
    fibers = {a["fiber"] for a in s["exposures"][0]["assignments"]}
    assert fibers <= {"boss", "apogee"} and s["exposures"][0]["sky"] >= 2
    rows = list(csv.DictReader(out.open()))
    assert all(r["fiber"] in ("boss", "apogee") for r in rows)
    rc, _, err = cli(capsys, "assign", "sdss-v-wok", path, "-o", out, "--force")
    assert rc == 2 and "--center" in err
    assert np.isfinite(radec).all()
