"""Group moves of the shortening: a late robot and a held-back neighbour certified together."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.collision import verify
from astrobot_mnf.trajectories import build_trajectories
from astrobot_mnf.trajectories.group import certify_group, held, start_waiting_earlier
from astrobot_mnf.trajectories.localcheck import LocalCheck

K = 121  # samples of the synthetic field


def test_held_waits_then_follows_its_path():
    path = np.arange(10.0)[:, None] * np.ones(2)
    col = held(path, finish=6, wait=3, n=12)
    assert col.shape == (12, 2)
    # samples 1..3 at the start pose, then the path's samples 1..6, then its end
    assert np.array_equal(col[:, 0], [0, 0, 0, 1, 2, 3, 4, 5, 6, 6, 6, 6])
    assert held(path, finish=6, wait=7, n=12) is None  # does not fit
    assert np.array_equal(held(path, 6, 0, 6)[:, 0], path[1:7, 0])


def _out(fold, pose, start):
    """Samples 1 .. K-1: at ``fold`` until ``start``, then linearly to ``pose`` in 50
    samples, then at ``pose``."""
    s = np.linspace(0.0, 1.0, 51)[:, None]
    rows = np.vstack([np.repeat(fold[None], start, 0), fold + s * (pose - fold)])
    return np.vstack([rows, np.repeat(rows[-1:], K, 0)])[1:K]


@pytest.fixture(scope="module")
def crossing():
    """demo-19, every robot folded except robot ``j`` (robot 1), which stands stretched
    out at alpha 150 deg, where robot ``i`` (robot 0) going out to alpha 150 deg, beta 0
    from sample 70 on hits it; the field is collision-free. ``j`` folds by sample 50
    (then ``i`` is free), or from sample 100 (too late)."""
    layout = am.load_layout("demo-19")
    model = am.collision_model(layout)
    fold = model.arrays.parked.copy()
    i, j = (int(x) for x in model.rr_pairs[0])
    out = np.radians([150.0, 0.0])
    traj = np.repeat(fold[None], K, axis=0)
    traj[:, j] = out
    col_i = _out(fold[i], out, 70)
    col_j = _out(out, fold[j], 0)
    late_j = _out(out, fold[j], 100)
    assert verify(model, traj).ok  # the field the checks start from is collision-free
    return model, traj, i, j, col_i, col_j, late_j


def _search(model, traj):
    view = traj.copy()
    return SimpleNamespace(view=view, check=LocalCheck(model, view))


def test_group_certified_together_where_one_alone_is_not(crossing):
    model, traj, i, j, col_i, col_j, _ = crossing
    search = _search(model, traj)
    assert not certify_group(search, {i: col_i})  # i reaches its pose while j is out
    assert j in search.check.blockers
    alone = traj.copy()
    alone[1:, i] = col_i
    assert not verify(model, alone).ok  # rightly: alone, it collides
    assert certify_group(search, {j: col_j})
    assert certify_group(search, {i: col_i, j: col_j})
    assert np.array_equal(search.view, traj)  # the field is left as it was
    moved = traj.copy()
    moved[1:, i], moved[1:, j] = col_i, col_j
    assert verify(model, moved).ok


def test_group_refused_when_the_neighbour_waits_too_long(crossing):
    model, traj, i, j, col_i, _, late_j = crossing
    search = _search(model, traj)
    assert not certify_group(search, {i: col_i, j: late_j})  # j still out when i arrives
    assert not certify_group(search, {j: late_j, i: col_i})  # in either order
    assert np.array_equal(search.view, traj)
    moved = traj.copy()
    moved[1:, i], moved[1:, j] = col_i, late_j
    assert not verify(model, moved).ok  # the refusal is right: that motion collides


def _phased(model, traj, i, col_i, col_j, j):
    """The crossing field with ``j`` folding first (``col_j``) and ``i`` going out
    after it (``col_i``), as a shortcut search over it."""
    field = traj.copy()
    field[1:, i], field[1:, j] = col_i, col_j
    assert verify(model, field).ok
    search = _search(model, field)
    search.tried = search.accepted = 0
    search.version = np.zeros(model.n_robots, dtype=int)
    return search


def test_a_shared_wait_is_taken_out_where_it_is_free(crossing):
    model, traj, i, j, _, col_j, _ = crossing
    fold = model.arrays.parked
    away = _out(fold[i], np.radians([270.0, 90.0]), 70)  # i goes out away from j
    search = _phased(model, traj, i, away, col_j, j)
    late = np.zeros(model.n_robots, dtype=bool)
    late[i] = True
    assert start_waiting_earlier(search, late)
    assert np.array_equal(search.view[1:51, i], away[70:120])  # 70 samples earlier
    assert np.array_equal(search.view[:, j], np.vstack([traj[:1, j], col_j]))  # j unchanged
    assert verify(model, search.view).ok


def test_a_shared_wait_stays_where_taking_it_out_collides(crossing):
    model, traj, i, j, col_i, _, _ = crossing
    slow_j = _out(traj[0, j], model.arrays.parked[j], 20)  # j folds from sample 20 to 70
    search = _phased(model, traj, i, col_i, slow_j, j)
    before = search.view.copy()
    late = np.zeros(model.n_robots, dtype=bool)
    late[i] = True
    assert not start_waiting_earlier(search, late)  # i would go out while j is still out
    assert np.array_equal(search.view, before) and search.tried >= 1
    shifted = before.copy()
    shifted[:-70, i] = before[70:, i]
    shifted[-70:, i] = before[-1, i]
    assert not verify(model, shifted).ok  # rightly refused


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 7])
def test_worst_wok_fields_under_the_target(seed):
    """sdss-v-wok seed 7: the last robot swings alpha 358 deg (1.094 x the lower bound
    before the held neighbours); seed 1: a residual cluster solved while every other
    robot waits (1.394 before the shared wait was taken out)."""
    layout = am.load_layout("sdss-v-wok")
    res = am.plan(layout, am.random_targets(layout, seed=seed))
    r = build_trajectories(res).report
    assert r["verified"] and r["collisions"] == 0 and r["timing"]["ok"]
    assert r["ratio"] <= 1.08
