"""Completeness regression: the MNF brings every agent home in the paper's scenarios.

The default suite checks Table 1's first column on two seeds under both time
conventions; the slow test covers every Table 1 column and one Table 2 swarm.
The full 30-seed tables are `astrobot-mnf paper table1|table2 --seeds 30`.
"""

import numpy as np
import pytest

from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc

OPTIONS = {"max_steps": 4000, "flow_max_steps": 20000}


def _check(setup, seed, conventions=sc.CONVENTIONS):
    scene, q0 = sc.make_scenario(setup, seed)
    ex.memoize_distances(scene)
    mnf = ex.confined_mnf(setup)
    mnf.prepare(scene, q0)
    out = []
    for conv in conventions:
        _, s = ex.run_once(scene, mnf, q0, conv, OPTIONS)
        assert s["collisions"] == 0, (setup, seed, conv)
        out.append(s["completeness"])
    return out


def test_table1_first_column_completes():
    got = [c for seed in (1000, 1001) for c in _check(sc.TABLE1[0], seed)]
    assert np.mean(got) >= 0.99 and min(got) >= 0.95


@pytest.mark.slow
@pytest.mark.parametrize("column", range(4))
def test_table1_columns_complete(column):
    got = [c for s in range(3) for c in _check(sc.TABLE1[column], 1000 * (column + 1) + s)]
    assert np.mean(got) >= 0.99


@pytest.mark.slow
def test_table2_swarm_completes_for_every_coalition_count():
    got = [
        c
        for setup in sc.TABLE2
        for c in _check(setup, ex.TABLE2_SWARM_SEED, conventions=("normalized",))
    ]
    assert np.mean(got) >= 0.99
