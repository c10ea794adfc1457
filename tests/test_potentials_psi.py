"""psi against a hand computation; the De Gennaro-Jadbabaie DNF's gradient and f term."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf.errors import InputError
from astrobot_mnf.potentials import MNF, Association, MNFParams
from astrobot_mnf.potentials.dnf import DecentralizedNF, cooperation
from astrobot_mnf.potentials.params import DecentralizedNFParams
from astrobot_mnf.scenes.points import PointScene


def test_psi_matches_hand_computation():
    # Two point agents, one point obstacle. Agent 0 at (3, 4), target (0, 0): |e0| = 5.
    # Agent 1 at (3, 0), target (3, 1): |e1| = 1. Obstacle at (6, 4).
    scene = PointScene([[0.0, 0.0], [3.0, 1.0]], [[6.0, 4.0]], (10.0, 10.0))
    q = np.array([[3.0, 4.0], [3.0, 0.0]])
    p = MNFParams(lambda1=0.4, lambda2=12.0, lambda3=0.01, alpha=2.0)
    pot = MNF(p, Association.total(2))
    pot.prepare(scene, q)
    pot.radius = np.zeros(2)  # psi everywhere (no kernel region)
    # Agent 0: d to agent 1 = 4, d to obstacle = 3.
    # psi = 0.4*25 + (12/2) * 5^(1/2) * (1/16 + 1/9) + 0.01 * 25 * 1
    hand0 = 10.0 + 6.0 * np.sqrt(5.0) * (1 / 16 + 1 / 9) + 0.25
    # Agent 1: d to agent 0 = 4, d to obstacle = 5; |e1| = 1, peer sum 25.
    hand1 = 0.4 + 6.0 * 1.0 * (1 / 16 + 1 / 25) + 0.01 * 1 * 25
    np.testing.assert_allclose(pot.value(q, scene.distances(q)), [hand0, hand1], rtol=1e-12)


def _scene(seed):
    rng = np.random.default_rng(seed)
    return (
        PointScene(rng.uniform(0.5, 4.5, (5, 2)), rng.uniform(0.5, 4.5, (3, 2)), (5, 5), 0.05, 0.1),
        rng.uniform(0.3, 4.7, (5, 2)),
    )


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([2.0, 8.0, 32.0]), st.floats(0.3, 1.5))
def test_decentralized_nf_gradient_matches_finite_differences(seed, k, radius):
    scene, q = _scene(seed)
    d = scene.distances(q)
    from hypothesis import assume

    assume(d.pair.min() > 0.05 and d.obstacle.min() > 0.05)
    pot = DecentralizedNF(DecentralizedNFParams(k=k, sensing_radius=radius, f_width=0.5))
    pot.prepare(scene, q)
    num = np.zeros((5, 2))
    for i in range(5):
        for c in range(2):
            a, b = q.copy(), q.copy()
            a[i, c] += 1e-6
            b[i, c] -= 1e-6
            num[i, c] = (
                pot.value(a, scene.distances(a))[i] - pot.value(b, scene.distances(b))[i]
            ) / 2e-6
    np.testing.assert_allclose(pot.gradient(q, d), num, rtol=1e-4, atol=1e-7)


def test_cooperation_term_is_c1_and_keeps_contacts_at_one():
    f, df = cooperation(np.array([0.0, 0.1, 0.2]), 0.1, 0.1)
    np.testing.assert_allclose(f, [0.1, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(df, [0.0, 0.0, 0.0], atol=1e-15)
    # An agent at its target with a neighbour closing in: phi rises to 1 (its maximum)
    # at contact, thanks to f (without it phi would stay 0 at the target).
    scene = PointScene([[2.0, 2.0], [2.6, 2.0]], [], (5, 5), 0.15, 0.0)
    pot = DecentralizedNF(DecentralizedNFParams(walls=False, d_floor=1e-40))
    pot.prepare(scene, None)
    phis = []
    for x in (2.6, 2.4, 2.32, 2.3):  # clearance 0.3, 0.1, 0.02, 0
        q = np.array([[2.0, 2.0], [x, 2.0]])
        phis.append(pot.value(q, scene.distances(q))[0])
    assert phis[0] == 0.0 and np.all(np.diff(phis) > 0)
    assert phis[-1] == pytest.approx(1.0)


def test_walls_repel():
    scene = PointScene([[2.5, 2.5]], [], (5, 5))
    pot = DecentralizedNF(DecentralizedNFParams(sensing_radius=0.5))
    pot.prepare(scene, None)
    q = np.array([[0.1, 2.5]])  # close to the left wall, target to the right
    g_wall = pot.gradient(q, scene.distances(q))
    pot_free = DecentralizedNF(DecentralizedNFParams(sensing_radius=0.5, walls=False))
    pot_free.prepare(scene, None)
    g_free = pot_free.gradient(q, scene.distances(q))
    assert g_wall[0, 0] < g_free[0, 0]  # a steeper descent away from the wall


def test_params_reject_bad_values():
    with pytest.raises(InputError, match="f_width"):
        DecentralizedNFParams(f_width=0)
    with pytest.raises(InputError, match="k"):
        DecentralizedNFParams(k=-1)
