"""Coordinator on point scenes: a Table-1-style scenario, determinism, config checks."""

import numpy as np
import pytest

from astrobot_mnf.coordination.gradient import CoordinatorConfig, clip_steps, coordinate
from astrobot_mnf.errors import InputError
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.experiment import confined_mnf
from astrobot_mnf.paper.metrics import completeness, kappa_paper
from astrobot_mnf.paper.tables import run_scenario
from astrobot_mnf.potentials import DNF
from astrobot_mnf.potentials.dnf import DecentralizedNF


def test_small_table1_scenario_complete_and_collision_free():
    # Table 1's first column (20 agents, 12 obstacles, 30 x 15), its first seed. Whether
    # kappa is below 1 is a question over many seeds (docs/paper-reproduction.md); what
    # one scenario must show is that both methods finish without a contact.
    setup = sc.TABLE1[0]
    scene, q0 = sc.make_scenario(setup, 1000)
    rm = coordinate(scene, confined_mnf(setup), sc.coordinator_config("MNF"), q0)
    rd = coordinate(scene, DecentralizedNF(sc.DNF_BASELINE), sc.coordinator_config("DNF"), q0)
    assert rm.collisions == 0 and rd.collisions == 0
    assert completeness(rm) == 1.0 and completeness(rd) >= 0.9
    k = kappa_paper(rm, rd)
    t_m = rm.convergence_step.max() * rm.dt
    if completeness(rd) == 1.0:
        assert k["kind"] == "exact"
        assert k["value"] == pytest.approx(t_m / (rd.convergence_step.max() * rd.dt))
    else:  # the DNF's slowest agent never arrives: kappa is below T_MNF / t_end(DNF)
        assert k["kind"] == "upper"
        assert k["value"] == pytest.approx(t_m / (rd.steps * rd.dt))
    assert rm.paths.shape == (rm.steps + 1, 20, 2) and rm.potentials.shape == (rm.steps + 1, 20)
    # an arrival snaps onto its target unless the snap is longer than the clearance limit
    # allows (then it counts as arrived where it stands, within the tolerance)
    err = np.linalg.norm(rm.paths[-1][rm.reached] - scene.targets[rm.reached], axis=1)
    assert np.all(err <= sc.TOLERANCE) and np.count_nonzero(err) <= 2


def test_deterministic_for_a_seed():
    setup = sc.Setup(6, 3, (12.0, 8.0), 12.0, 0.001)
    a, b = run_scenario(setup, 7, 1500), run_scenario(setup, 7, 1500)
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
