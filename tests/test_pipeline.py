"""The pipeline's contracts: bounded re-planning, the public API, no global state on import,
module and function sizes."""

from __future__ import annotations

import ast
import doctest
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.coordination import FAILURES, RunConfig, run_random_field
from astrobot_mnf.layout import preset_layout

PKG = Path(am.__file__).parent
#: A planner that gives up fast: several robots deadlock in the first round.
IMPATIENT = dict(retries=0, max_escapes=0, deadlock_window=2)


@pytest.fixture(scope="module")
def model():
    return CollisionModel(preset_layout("demo-19"))


def test_replanning_stops_at_max_rounds_and_the_plan_stays_valid(model):
    free = run_random_field(model, 0, RunConfig(**IMPATIENT))
    assert free.strategy["rounds"] >= 2  # the setup needs re-planning at all
    for limit in range(1, free.strategy["rounds"]):
        res = run_random_field(model, 0, RunConfig(**IMPATIENT, max_rounds=limit))
        assert res.strategy["rounds"] == limit
        assert "round-limit" in set(res.failure)
        assert set(res.failure) <= {"", *FAILURES}
        np.testing.assert_array_equal(res.paths[0], model.arrays.parked)
        assert verify(model, res.paths).ok and res.collisions == 0
        # every robot that is reported as reached is on its target at the end
        np.testing.assert_allclose(res.paths[-1][res.reached], res.target_angles[res.reached])


def test_max_rounds_is_validated():
    with pytest.raises(am.InputError, match="max_rounds"):
        RunConfig(max_rounds=0)


def test_completeness_is_undefined_without_targets(model):
    from astrobot_mnf.coordination import plan_field
    from astrobot_mnf.targets import Targets, assign_targets

    empty = Targets(np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)))
    res = plan_field(model, assign_targets(model, empty), RunConfig())
    assert np.isnan(res.completeness) and res.summary()["completeness"] is None


def test_api_doctests_run():
    import astrobot_mnf.api

    for mod in (am, astrobot_mnf.api):
        failed, tried = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
        assert tried > 0 and failed == 0


def test_api_session_saves_plots_and_verifies(tmp_path):
    layout = am.load_layout("demo-19")
    result = am.plan(layout, am.random_targets(layout, seed=3))
    am.save(result, tmp_path / "r.h5")
    am.plot(result, tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 10_000
    assert am.verify(result).ok
    from astrobot_mnf.store.result_file import read_result

    assert read_result(tmp_path / "r.h5")["summary"] == result.summary()
    # the API's random field with its seed is the command line's field of that seed
    again = run_random_field(am.collision_model(layout), 3, RunConfig())
    np.testing.assert_array_equal(again.paths, result.paths)


def test_plan_rejects_a_config_of_the_wrong_type():
    layout = am.load_layout("demo-19")
    with pytest.raises(am.InputError, match="RunConfig"):
        am.plan(layout, config={"seed": 1})


def test_python_dash_m_and_version():
    proc = subprocess.run(
        [sys.executable, "-m", "astrobot_mnf", "--version"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and proc.stdout.startswith("astrobot-mnf ")


def test_importing_every_module_changes_no_global_state():
    code = (
        "import importlib, pkgutil, sys, matplotlib\n"
        # the raw setting: get_backend() itself may import pyplot to resolve it
        "raw = lambda: dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "before = raw()\n"
        "import astrobot_mnf\n"
        "for m in pkgutil.walk_packages(astrobot_mnf.__path__, 'astrobot_mnf.'):\n"
        "    if m.name != 'astrobot_mnf.__main__':\n"
        "        importlib.import_module(m.name)\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "assert raw() == before, (before, raw())\n"
        "b = matplotlib.get_backend()\n"
        "import astrobot_mnf.viz.field\n"
        "assert matplotlib.get_backend() == b\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def _sources():
    return sorted(p for p in PKG.rglob("*.py"))


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(PKG)))
def test_modules_stay_small(path):
    assert len(path.read_text().splitlines()) <= 420, "split this module (see docs/architecture.md)"


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(PKG)))
def test_functions_stay_short_or_say_why(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            doc = ast.get_docstring(node) or ""
            body = node.body[1:] if doc else node.body  # code lines, docstring excluded
            length = body[-1].end_lineno - body[0].lineno + 1 if body else 0
            assert length <= 80 or "Long because" in doc, f"{node.name}: {length} lines"


def test_blocking_neighbours_are_the_nearest_pairs(model):
    from astrobot_mnf.collision.pairs import all_clearances
    from astrobot_mnf.coordination.field import N_BLOCKING, _blocking

    rng = np.random.default_rng(0)
    q = model.arrays.parked + rng.normal(size=(model.n_robots, 2)) * 0.3
    robots = rng.choice(model.n_robots, 7, replace=False)
    got = _blocking(model, q, robots)
    c = all_clearances(model, q)
    for i in range(model.n_robots):
        if i not in robots:
            assert (got[i] == -1).all()
            continue
        rows = np.flatnonzero((model.rr_pairs == i).any(axis=1))
        other = np.where(
            model.rr_pairs[rows, 0] == i, model.rr_pairs[rows, 1], model.rr_pairs[rows, 0]
        )
        near = other[np.argsort(c.rr[rows], kind="stable")[:N_BLOCKING]]
        np.testing.assert_array_equal(got[i, : near.size], model.arrays.ids[near])
