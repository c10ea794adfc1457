"""Behaviour is kept: the bench fields plan exactly as recorded before the pipeline refactor.

``tests/data/golden_fields.json`` was recorded from main before the modules moved
(steps, reached and failed robot ids, verified min clearance, a digest of the joint
paths). Two fields run in the default suite, all of them under ``-m slow``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import RunConfig, run_random_field
from astrobot_mnf.layout import preset_layout

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_fields.json").read_text())
FAST = {("sdss-v-like", 0), ("desi-petal-like", 1)}
_MODELS: dict = {}


def _case(g):
    marks = () if (g["layout"], g["seed"]) in FAST else (pytest.mark.slow,)
    return pytest.param(g, id=f"{g['layout']}-{g['seed']}", marks=marks)


@pytest.mark.parametrize("golden", [_case(g) for g in GOLDEN])
def test_bench_field_plans_as_recorded(golden):
    name = golden["layout"]
    if name not in _MODELS:
        _MODELS[name] = CollisionModel(preset_layout(name))
    res = run_random_field(_MODELS[name], golden["seed"], RunConfig())
    assert res.steps == golden["steps"]
    assert [int(i) for i in res.robot_ids[res.reached]] == golden["reached"]
    assert [int(i) for i in res.robot_ids[res.failed]] == golden["failed"]
    assert res.collisions == golden["collisions"] == 0
    assert res.verification["min_clearance"] == pytest.approx(golden["min_clearance"], abs=1e-9)
    digest = hashlib.sha256(np.ascontiguousarray(res.paths).tobytes()).hexdigest()
    assert digest == golden["path_sha"]


OTHER = json.loads((Path(__file__).parent / "data" / "golden_other.json").read_text())


def test_forward_direction_plans_as_recorded():
    res = run_random_field(
        CollisionModel(preset_layout("sdss-v-like")), 0, RunConfig(direction="forward")
    )
    g = OTHER["forward_sdss0"]
    assert res.steps == g["steps"]
    assert [int(i) for i in res.robot_ids[res.reached]] == g["reached"]


def test_dnf_plans_as_recorded():
    res = run_random_field(CollisionModel(preset_layout("demo-19")), 3, RunConfig(method="dnf"))
    g = OTHER["dnf_demo3"]
    assert res.steps == g["steps"]
    assert [int(i) for i in res.robot_ids[res.reached]] == g["reached"]


@pytest.mark.slow
def test_paper_coordinator_plans_as_recorded():
    from astrobot_mnf.coordination import CoordinatorConfig, coordinate
    from astrobot_mnf.paper import scenarios as sc
    from astrobot_mnf.potentials import DNF, MNF, Association, DNFParams, MNFParams

    # the recorded scenario with the settings main had then (table 1, column 0, seed 1000)
    setup = sc.TABLE1[0]
    scene, q0 = sc.make_scenario(setup, 1000)
    g = OTHER["paper_t1c0_s1000"]
    cfg = dict(max_step=0.05, dt=1.0, max_steps=1500, tolerance=0.05, deadlock_window=300)
    params = MNFParams(lambda1=0.4, lambda2=setup.lambda2, lambda3=setup.lambda3, beta=10.0)
    rm = coordinate(
        scene, MNF(params, Association.total(setup.agents)), CoordinatorConfig(gamma=1.0, **cfg), q0
    )
    rd = coordinate(
        scene, DNF(DNFParams(k=2.0, sensing_radius=1.5)), CoordinatorConfig(gamma=200.0, **cfg), q0
    )
    for res, key in ((rm, "mnf"), (rd, "dnf")):
        assert res.steps == g[key]["steps"]
        assert int(res.reached.sum()) == g[key]["reached"]
        assert res.collisions == g[key]["collisions"]
