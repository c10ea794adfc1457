"""Coarse-to-fine screening in verify finds exactly what sample-by-sample screening finds."""

from __future__ import annotations

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.layout import preset_layout


@pytest.mark.parametrize("seed", range(4))
def test_stride_does_not_change_the_verdict(seed):
    m = CollisionModel(preset_layout("demo-19"))
    rng = np.random.default_rng(seed)
    a = m.arrays.fold
    b = a + rng.uniform(-3.0, 0.0, a.shape) * [1.0, 0.8]  # seeds 0 and 2 collide
    b = np.clip(b, [[0, 0]], [[2 * np.pi, np.pi]])
    s = np.linspace(0.0, 1.0, 61)[:, None, None]
    traj = a[None] + s * (b - a)[None]
    fine = verify(m, traj, stride=1)
    coarse = verify(m, traj, stride=8)
    assert fine.ok == coarse.ok
    key = [(c.kind, c.robot, c.other, c.step) for c in fine.collisions]
    assert key == [(c.kind, c.robot, c.other, c.step) for c in coarse.collisions]
    if fine.ok:
        assert coarse.min_clearance >= fine.min_clearance - 1e-12


def test_bad_stride():
    m = CollisionModel(preset_layout("demo-19"))
    with pytest.raises(ValueError, match="stride"):
        verify(m, m.arrays.fold[None], stride=0)


def test_screening_sees_collisions():
    m = CollisionModel(preset_layout("demo-19"))
    rng = np.random.default_rng(0)
    a = m.arrays.fold
    b = np.clip(a + rng.uniform(-3.0, 0.0, a.shape) * [1.0, 0.8], [[0, 0]], [[2 * np.pi, np.pi]])
    traj = a[None] + np.linspace(0.0, 1.0, 61)[:, None, None] * (b - a)[None]
    assert not verify(m, traj).ok
