"""The bound of several exposures: the exposure-averaged LP is the joint LP, and holds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from astrobot_mnf.assignment import build_problem
from astrobot_mnf.assignment.mock import survey_catalog
from astrobot_mnf.assignment.survey import HOLD_TOL, _bounds, solve_survey
from astrobot_mnf.assignment.survey_model import Requirements, averaged_model, build_model
from astrobot_mnf.assignment.survey_multi import _lp_bound, class_weights, solve_exposures
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.layout import preset_layout


@pytest.fixture(scope="module")
def demo():
    layout = preset_layout("demo-19")
    robots = tuple(
        dataclasses.replace(r, region="west" if r.x < 0 else "east") for r in layout.robots
    )
    return CollisionModel(dataclasses.replace(layout, robots=robots))


def _lp_per_class(model, problem, weights):
    lb, ub = _bounds(model, None, None, relaxed=False)
    held, out = [], []
    for pri, w in weights.items():
        obj = model.class_objective(pri)
        out.append(_lp_bound(model, obj, lb, ub, held, 60.0))
        held.append((-obj, -(w * (1 - HOLD_TOL)) + HOLD_TOL))
    return out


@pytest.mark.parametrize(("seed", "k"), [(9, 3), (11, 2), (12, 3)])
def test_the_averaged_lp_is_the_joint_lp(demo, seed, k):
    cat = survey_catalog(demo.layout, 120, seed=seed)
    req = Requirements(exposures=k, min_sky=1, min_standards_per_region=1)
    p = build_problem(demo, cat)
    weights = class_weights(p, solve_exposures(p, req, 10.0).choices)
    joint = build_model(p, req, p.usable)
    avg = averaged_model(p, req)
    assert avg.n_x * k == joint.n_x  # a K-th of the x columns
    full = _lp_per_class(joint, p, weights)
    small = _lp_per_class(avg, p, weights)
    assert np.isfinite(full).all()
    assert small == pytest.approx(full, rel=1e-7, abs=1e-7)


@pytest.mark.parametrize("seed", [9, 13])
def test_the_bound_holds_for_the_exact_optimum_and_gaps_are_never_negative(demo, seed):
    cat = survey_catalog(demo.layout, 100, seed=seed)
    req = Requirements(exposures=3, min_sky=1)
    p = build_problem(demo, cat)
    seq = solve_exposures(p, req, 10.0)
    exact = solve_survey(p, req)  # the joint program, proven (a small field)
    assert exact.status == "optimal"
    top_s, top_e = seq.classes[0], exact.classes[0]
    # the top class bound is the unconditioned joint LP: above the proven optimum
    assert top_e["weight"] <= top_s["upper_bound"] + 1e-6
    assert top_s["weight"] <= top_e["weight"] + 1e-9
    for c in seq.classes:
        assert c["gap"] >= 0 and c["weight"] <= c["upper_bound"] + 1e-9


@pytest.mark.parametrize("seed", [26, 27])
def test_the_second_pass_never_loses_and_stays_below_the_exact_optimum(demo, seed):
    from astrobot_mnf.assignment import violations
    from astrobot_mnf.assignment.survey_multi import _lex, improve_exposures, sequential_exposures
    from astrobot_mnf.assignment.survey_run import calibration_counts

    cat = survey_catalog(demo.layout, 100, seed=seed)
    req = Requirements(exposures=3, min_sky=1, min_standards_per_region=1)
    p = build_problem(demo, cat)
    seq = sequential_exposures(p, req, 10.0)
    better = improve_exposures(p, req, seq, 10.0)
    exact = solve_survey(p, req)
    assert exact.status == "optimal"
    before, after = _lex(class_weights(p, seq)), _lex(class_weights(p, better))
    assert after > before  # these seeds gain (most do: 10 of 12 seeds tried)
    assert after <= _lex(class_weights(p, exact.choices))
    for ch in better:
        assert not violations(p, ch)
    assert all(r["have"] >= r["need"] for r in calibration_counts(p, req, better))
