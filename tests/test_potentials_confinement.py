"""alpha-dagger: CPs confined at alpha-dagger, not a little below; associations; params."""

import numpy as np
import pytest

from astrobot_mnf.errors import InputError
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.potentials import Association, MNFParams
from astrobot_mnf.potentials.confinement import (
    CriticalPointFinder,
    agent_field,
    solve_alpha_dagger,
)


def _finders():
    setup = sc.TABLE1[0]
    scene, q0 = sc.make_scenario(setup, 0)
    e0 = q0 - scene.targets
    peer = Association.total(setup.agents).peer_sum(np.einsum("ij,ij->i", e0, e0))
    r = scene.confinement_radius()
    for i in range(8):
        f = CriticalPointFinder(agent_field(scene, i, q0, peer[i], sc.mnf_params(setup)))
        yield f, float(r[i]), scene.targets[i]


def test_alpha_dagger_confines_and_is_tight():
    nontrivial = 0
    for finder, r, t in _finders():
        sol = solve_alpha_dagger(finder, r)
        if not sol.verified:
            continue
        cps = finder.find(sol.alpha)
        assert np.all(np.linalg.norm(cps - t, axis=1) <= r) if len(cps) else True
        if sol.alpha > 1.1:
            below = finder.find(sol.alpha * 0.95, refine=False)
            assert len(below) and np.linalg.norm(below - t, axis=1).max() > r
            nontrivial += 1
    assert nontrivial >= 2


def test_associations():
    assert Association.total(4).peer_sum(np.array([1.0, 2, 3, 4])).tolist() == [9, 8, 7, 6]
    assert Association.none(3).peer_sum(np.array([1.0, 2, 3])).tolist() == [0, 0, 0]
    a = Association.coalitions(6, [[0, 2, 4], [1, 3, 5]])
    assert a.peer_sum(np.arange(6.0)).tolist() == [6, 8, 4, 6, 2, 4]
    u = Association.uniform(100, 20)
    assert u.n_coalitions == 20 and np.all(np.bincount(u.labels) == 5)
    with pytest.raises(InputError, match="coalitions"):
        Association.coalitions(3, [[0, 1], [1, 2]])
    with pytest.raises(InputError, match="coalitions"):
        Association.uniform(3, 5)


def test_params_validation_names_field():
    with pytest.raises(InputError, match="lambda2"):
        MNFParams(lambda2=-1)
    with pytest.raises(InputError, match="alpha"):
        MNFParams(alpha=0.5)
