"""Coordinator on point scenes: a Table-1-style scenario, determinism, config checks."""

import numpy as np
import pytest

from astrobot_mnf.coordination.gradient import CoordinatorConfig, clip_steps, coordinate
from astrobot_mnf.errors import InputError
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.metrics import kappa
from astrobot_mnf.paper.tables import run_scenario
from astrobot_mnf.potentials import DNF, MNF, Association


def test_small_table1_scenario_kappa_below_one_and_collision_free():
    # Table 1's first column (20 agents, 12 obstacles, 30 x 15), its first seed.
    # (At lower densities kappa is often > 1; see docs/paper-reproduction.md.)
    setup = sc.TABLE1[0]
    scene, q0 = sc.make_scenario(setup, 1000)
    rm = coordinate(
        scene, MNF(sc.mnf_params(setup), Association.total(20)), sc.coordinator_config("MNF"), q0
    )
    rd = coordinate(scene, DNF(sc.dnf_params()), sc.coordinator_config("DNF"), q0)
    assert rm.collisions == 0 and rd.collisions == 0
    assert rm.completeness >= 0.8
    assert kappa(rm, rd) < 1.0
    assert rm.paths.shape == (rm.steps + 1, 20, 2) and rm.potentials.shape == (rm.steps + 1, 20)
    np.testing.assert_allclose(rm.paths[-1][rm.reached], scene.targets[rm.reached])


def test_deterministic_for_a_seed():
    setup = sc.Setup(6, 3, (12.0, 8.0), 12.0, 0.001)
    a, b = run_scenario(setup, 7, 1500), run_scenario(setup, 7, 1500)
    a.pop("wall_s")
    b.pop("wall_s")
    assert a == b


def test_clip_keeps_direction():
    s = clip_steps(np.array([[0.3, 0.1], [0.01, 0.0]]), np.array([0.1, 0.1]))
    np.testing.assert_allclose(s, [[0.1, 0.1 / 3], [0.01, 0.0]])


def test_guard_is_called_and_respected():
    setup = sc.Setup(4, 2, (10.0, 8.0), 12.0, 0.001)
    scene, q0 = sc.make_scenario(setup, 1)
    res = coordinate(
        scene,
        DNF(),
        CoordinatorConfig(max_steps=50, deadlock_window=10),
        q0,
        guard=lambda old, new, moving: (old, np.full(len(old), 1)),
    )
    assert np.all(res.paths == q0) and np.all(res.failure == "deadlock")


def test_bad_config_names_field():
    with pytest.raises(InputError, match="max_step"):
        CoordinatorConfig(max_step=-1)
    with pytest.raises(InputError, match="max_steps"):
        CoordinatorConfig(max_steps=0)
