"""Survey assignment: science fibers, types and classes, calibration minimums, exposures."""

from __future__ import annotations

import dataclasses
import itertools
import json

import numpy as np
import pytest

from astrobot_mnf.assignment import (
    Catalog,
    CatalogError,
    build_problem,
    find_candidates,
    parse_catalog_csv,
    parse_catalog_json,
    solve_exact,
    violations,
    write_targets,
)
from astrobot_mnf.assignment.mock import survey_catalog
from astrobot_mnf.assignment.survey import CalibrationError, solve_survey
from astrobot_mnf.assignment.survey_model import Requirements
from astrobot_mnf.assignment.survey_multi import (
    class_weights,
    completed_targets,
    sequential_exposures,
    solve_exposures,
)
from astrobot_mnf.assignment.survey_run import assign_survey, calibration_counts
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import Layout, load_layout, preset_layout
from astrobot_mnf.layout.presets import bundled_layout_path


@pytest.fixture(scope="module")
def wok():
    return CollisionModel(load_layout(bundled_layout_path("sdss-v-wok")))


def _regions(layout: Layout) -> Layout:
    """demo-19 with two regions: west (x < 0) and east."""
    robots = tuple(
        dataclasses.replace(r, region="west" if r.x < 0 else "east") for r in layout.robots
    )
    return dataclasses.replace(layout, robots=robots)


@pytest.fixture(scope="module")
def demo():
    return CollisionModel(_regions(preset_layout("demo-19")))


# -- fiber roles ----------------------------------------------------------------------
def test_catalog_rows_never_go_on_the_metrology_fiber(wok):
    assert wok.layout.science_fibers == ("apogee", "boss")
    cat = survey_catalog(wok.layout, 600, seed=2, mix=((1.0, "science", ""),))
    cands = find_candidates(wok, cat)
    names = {cands.fibers.names[f] for f in cands.fiber}
    assert names == {"apogee", "boss"}  # any science fiber, never metrology


def test_a_row_asking_for_metrology_or_an_unknown_fiber_names_file_and_line(wok):
    cat = parse_catalog_csv("id,x,y,fiber\na,0,0,boss\nb,10,0,metrology\n", "cat.csv")
    with pytest.raises(
        CatalogError, match=r"^cat.csv: line 3, fiber: 'metrology' is not a science"
    ):
        find_candidates(wok, cat)
    cat = parse_catalog_csv("id,x,y,fiber\na,0,0,boss\n\nb,10,0,sky\n", "cat.csv")
    with pytest.raises(CatalogError, match=r"^cat.csv: line 4, fiber: unknown fiber 'sky'"):
        find_candidates(wok, cat)


def test_the_targets_file_and_json_record_each_fiber(wok, tmp_path):
    cat = survey_catalog(wok.layout, 400, seed=4)
    res = assign_survey(wok, cat, Requirements(min_sky=2), _no_plan())
    path = tmp_path / "t.csv"
    write_targets(res.problem, res.choices[0], path)
    rows = path.read_text().splitlines()
    assert "fiber" in rows[0].split(",")
    records = res.summary()["exposures"][0]["assignments"]
    assert len(records) == len(rows) - 1
    by_id = {r["catalog_id"]: r for r in records}
    for k in range(len(cat)):
        if cat.ids[k] in by_id:
            got = by_id[cat.ids[k]]["fiber"]
            assert got != "metrology" and (not cat.fiber[k] or got == cat.fiber[k])


@pytest.mark.parametrize(
    "edit, words",
    [
        ({"science_fibers": ["sky"]}, "$.science_fibers: 'sky' is not a fiber of any robot"),
        ({"science_fibers": "boss"}, "$.science_fibers: expected a list of fiber names"),
        ({"plate_scale": 0}, "$.plate_scale: must be > 0 mm/arcsec"),
        ({"distortion": [1, "a"]}, "$.distortion[1]: expected a finite number"),
        ({"robots": ""}, "$.robots[0].region: must be a non-empty string"),
    ],
)
def test_survey_layout_keys_round_trip_and_refuse_bad_values(edit, words):
    from astrobot_mnf.layout.io import layout_from_dict, layout_to_dict

    lay = _regions(load_layout(bundled_layout_path("sdss-v-wok")))
    doc = layout_to_dict(dataclasses.replace(lay, distortion=(1e-7,)))
    back = layout_from_dict(doc)
    assert back == dataclasses.replace(lay, distortion=(1e-7,))
    assert set(back.regions) == {"east", "west"} and back.is_science_fiber("boss")
    assert not back.is_science_fiber("metrology")
    if "robots" in edit:
        doc["robots"][0]["region"] = edit["robots"]
    else:
        doc.update(edit)
    with pytest.raises(InputError) as exc:
        layout_from_dict(doc)
    assert words in str(exc.value)


# -- catalog columns -----------------------------------------------------------------
@pytest.mark.parametrize(
    "text, words",
    [
        ("id,x,y,type\na,1,2,science\nb,1,2,galaxy\n", "line 3, type: expected one of science"),
        ("id,x,y,priority\na,1,2,1.5\n", "line 2, priority: expected an integer, got 1.5"),
        ("id,x,y,priority\na,1,2,high\n", "line 2, priority: not a number: 'high'"),
        ("id,x,y,visits\na,1,2,0\n", "line 2, visits: must be an integer >= 1"),
        ("id,x,y,visits\na,1,2,2.5\n", "line 2, visits: expected an integer"),
        ("id,ra,dec\na,10,95\n", "line 2, dec: must lie in [-90, 90] deg"),
        ("id,x,y,ra,dec\na,1,2,3,4\n", "both x, y and ra, dec"),
        ("id,ra\na,1\n", "missing column 'dec'"),
    ],
)
def test_bad_survey_columns_name_file_line_and_field(text, words):
    with pytest.raises(CatalogError) as exc:
        parse_catalog_csv(text, "cat.csv")
    assert str(exc.value).startswith("cat.csv: ") and words in str(exc.value)


def test_json_survey_columns_and_their_errors():
    cat = parse_catalog_json(
        '[{"id": 1, "x": 0, "y": 0, "type": "sky", "priority": 2, "visits": 3}]', "c.json"
    )
    assert (cat.type[0], cat.priority[0], cat.visits[0]) == ("sky", 2, 3) and cat.survey
    with pytest.raises(CatalogError, match=r"c.json: \$.targets\[0\].priority: expected an int"):
        parse_catalog_json('[{"id": 1, "x": 0, "y": 0, "priority": 1.5}]', "c.json")
    with pytest.raises(CatalogError, match=r"c.json: \$.targets\[1\], type: expected one of"):
        parse_catalog_json(
            '[{"id": 1, "x": 0, "y": 0}, {"id": 2, "x": 0, "y": 0, "type": "x"}]', "c.json"
        )


# -- priorities ----------------------------------------------------------------------
def test_a_higher_class_beats_any_weight_of_a_lower_one(demo):
    base = demo.arrays.base[0]
    cat = Catalog.from_arrays(
        ["hi", "lo"], [base + [10.0, 0.0], base + [10.0, 0.3]], [1.0, 1e6], priority=[1, 0]
    )
    p = build_problem(demo, cat)
    sol = solve_survey(p, Requirements())
    chosen = {str(cat.ids[p.cands.target[a]]) for a in sol.choices[0]}
    assert chosen == {"hi"}  # 0.3 mm apart: one fiber only; a weight sum would take "lo"
    assert [c["priority"] for c in sol.classes] == [1, 0]


def test_the_top_class_reaches_its_own_optimum(demo):
    """Independent check: class 2's weight equals the best assignment of class 2 alone."""
    cat = survey_catalog(demo.layout, 150, seed=5, max_visits=1)
    sol = solve_survey(build_problem(demo, cat), Requirements())
    top = cat.subset(cat.priority == 2)
    alone = solve_exact(build_problem(demo, top))
    assert alone.status.startswith("optimal")
    assert sol.classes[0]["weight"] == pytest.approx(alone.weight)
    assert all(c["status"] == "optimal" and c["gap"] <= 1e-6 for c in sol.classes)


# -- calibration minimums -------------------------------------------------------------
def test_minimums_hold_in_the_field_and_every_region(demo):
    cat = survey_catalog(demo.layout, 200, seed=6, max_visits=1)
    req = Requirements(min_sky=3, min_standards_per_region=1, min_sky_per_region=1)
    p = build_problem(demo, cat)
    sol = solve_survey(p, req)
    assert not violations(p, sol.choices[0])
    counts = calibration_counts(p, req, sol.choices)
    assert {(r["type"], r["region"]) for r in counts} >= {("sky", "west"), ("standard", "east")}
    assert all(r["have"] >= r["need"] for r in counts)


def test_an_unmet_minimum_names_the_region_and_the_shortfall(demo):
    cat = survey_catalog(demo.layout, 200, seed=6, max_visits=1)
    p = build_problem(demo, cat)
    with pytest.raises(CalibrationError, match=r"region '(east|west)' lacks \d+ sky"):
        solve_survey(p, Requirements(min_sky_per_region=9))
    sol = solve_survey(p, Requirements(min_sky_per_region=9, best_effort=True))
    assert sol.shortfall > 0 and len(sol.choices[0])
    assert not violations(p, sol.choices[0])


def test_per_region_minimums_need_regions():
    model = CollisionModel(preset_layout("demo-19"))
    cat = survey_catalog(model.layout, 50, seed=1)
    with pytest.raises(InputError, match="have no region"):
        solve_survey(build_problem(model, cat), Requirements(min_sky_per_region=1))
    with pytest.raises(InputError, match="exposures"):
        Requirements(exposures=0)


# -- exposures -----------------------------------------------------------------------
def _no_plan():
    from astrobot_mnf.assignment import AssignConfig

    return AssignConfig(plan=False)


def test_joint_exposures_complete_multi_visit_targets(demo):
    cat = survey_catalog(demo.layout, 80, seed=8)
    req = Requirements(exposures=3, min_sky=1, min_standards=1)
    p = build_problem(demo, cat)
    sol = solve_survey(p, req)
    assert sol.status == "optimal" and len(sol.choices) == 3
    for ch in sol.choices:
        assert not violations(p, ch)
    w = class_weights(p, sol.choices)
    assert [w[c["priority"]] for c in sol.classes] == pytest.approx(
        [c["weight"] for c in sol.classes]
    )
    done = completed_targets(p, sol.choices)
    assert (cat.visits[done] <= 3).all() and done.any()
    assert all(r["have"] >= r["need"] for r in calibration_counts(p, req, sol.choices))


def test_the_exposure_sequence_is_valid_and_below_its_bound(demo):
    cat = survey_catalog(demo.layout, 120, seed=9)
    req = Requirements(exposures=3, min_sky=1)
    p = build_problem(demo, cat)
    seq = solve_exposures(p, req, 10.0)
    exact = solve_survey(p, req)
    for ch in seq.choices:
        assert not violations(p, ch)
    for s, e in zip(seq.classes, exact.classes, strict=True):
        assert s["weight"] <= s["upper_bound"] + 1e-9
        assert e["weight"] <= s["upper_bound"] + 1e-6  # the LP bound holds for the optimum
    assert seq.classes[0]["weight"] <= exact.classes[0]["weight"] + 1e-9
    # in the committed sequence a started multi-visit target is always completed (the
    # second pass may drop a visit: that costs a fiber, never weight)
    seen = np.zeros(len(cat), int)
    for ch in sequential_exposures(p, req, 10.0):
        np.add.at(seen, p.cands.target[ch], 1)
    started = (seen > 0) & (cat.type == "science") & (seen < cat.visits)
    assert not started.any()


def test_assign_survey_plans_every_exposure(demo):
    cat = survey_catalog(demo.layout, 80, seed=10)
    res = assign_survey(demo, cat, Requirements(exposures=2, min_sky=1))
    s = res.summary()
    assert [e["planned_completeness"] for e in s["exposures"]] == [1.0, 1.0]
    assert all(e["collisions"] == 0 for e in s["exposures"]) and not s["unmet"]
    json.dumps(s, default=float)


def test_mock_catalog_mix():
    lay = load_layout(bundled_layout_path("sdss-v-wok"))
    cat = survey_catalog(lay, 1000, seed=1)
    kinds = {
        (t, f): 0 for t, f in itertools.product(("science", "sky", "standard"), ("boss", "apogee"))
    }
    for t, f in zip(cat.type, cat.fiber, strict=True):
        kinds[(t, f)] += 1
    assert kinds[("science", "boss")] == 700 and kinds[("science", "apogee")] == 200
    assert kinds[("sky", "boss")] == 50 and kinds[("standard", "boss")] == 50
    assert set(cat.priority[cat.type == "science"].tolist()) == {0, 1, 2}
    assert set(cat.visits[cat.type == "science"].tolist()) == {1, 2, 3}
