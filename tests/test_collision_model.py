"""CollisionModel: neighbour pairs, numpy vs FCL, gradients, verify."""

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.fcl_backend import fcl_clearances
from astrobot_mnf.collision.pairs import colliding, robots_in_collision
from astrobot_mnf.kinematics import random_angles
from astrobot_mnf.layout import GEOMETRIES, Layout, preset_layout


@pytest.fixture(scope="module")
def sdss():
    return CollisionModel(preset_layout("sdss-v-like"))


def pair_layout(dx=22.4):
    g = GEOMETRIES["sdss-v"]
    return Layout(robots=(g.to_robot(0, 0.0, 0.0), g.to_robot(1, dx, 0.0)))


@pytest.mark.parametrize(
    "name", ["demo-19", "sdss-v-like", "moons-like", "desi-petal-like", "desi-5000"]
)
def test_folded_lattice_has_no_collision(name):
    layout = preset_layout(name)
    m = CollisionModel(layout)
    c = m.clearances(layout.arrays.fold)
    assert c.rr.min() > 0 and (c.rf.size == 0 or c.rf.min() > 0)
    assert len(m.rr_pairs) > 0


def test_desi_field_boundary_clears_the_folded_lattice():
    # the field radius lies one patrol radius beyond the outermost sites
    layout = preset_layout("desi-5000")
    c = CollisionModel(layout).clearances(layout.arrays.fold)
    assert c.boundary is not None and c.boundary.min() > 0


def test_neighbours_pointed_at_each_other_collide():
    m = CollisionModel(pair_layout())
    ang = np.array([[0.0, 0.0], [np.pi, 0.0]])
    assert colliding(m, ang).rr.all()
    assert robots_in_collision(m, ang).all()
    assert not robots_in_collision(m, m.arrays.fold).any()


def test_crossing_arms_collide():
    m = CollisionModel(pair_layout(20.0))
    # robot 0 along +x at 45 deg, robot 1 along 135 deg: the beta axes cross
    ang = np.array([[0.0, np.pi / 4], [np.pi, -np.pi / 4 + 2 * np.pi]])
    ang[1, 1] = np.pi / 4  # beta within [0, pi]
    c = m.clearances(ang)
    f = fcl_clearances(m, ang)
    assert c.rr[0] < 0
    assert c.rr[0] == pytest.approx(f.rr[0], abs=1e-9)


def test_buffer_reduces_clearance_and_grows_pairs():
    layout = preset_layout("demo-19")
    m0, m1 = CollisionModel(layout), CollisionModel(layout, buffer=1.0)
    c0 = m0.clearances(layout.arrays.fold).rr
    c1 = m1.clearances(layout.arrays.fold).rr[: len(c0)]
    assert len(m1.rr_pairs) >= len(m0.rr_pairs)
    np.testing.assert_allclose(c0 - c1, 2.0, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_numpy_agrees_with_fcl(sdss, seed):
    ang = random_angles(sdss.arrays, np.random.default_rng(seed))
    c, f = sdss.clearances(ang), fcl_clearances(sdss, ang)
    np.testing.assert_allclose(c.rr, f.rr, atol=1e-9, rtol=0)
    np.testing.assert_allclose(c.rf, f.rf, atol=1e-9, rtol=0)
    assert (c.rr < 0).any()  # the random configurations do include collisions
    ok = c.rr > 1e-3  # witnesses are unique away from contact
    for name in ("rr_witness_i", "rr_witness_j", "rr_grad_i", "rr_grad_j"):
        np.testing.assert_allclose(getattr(c, name)[ok], getattr(f, name)[ok], atol=1e-7)
    okf = c.rf > 1e-3
    np.testing.assert_allclose(c.rf_grad[okf], f.rf_grad[okf], atol=1e-7)


def test_fcl_cylinder_fiducials_agree(sdss):
    from astrobot_mnf.collision.fcl_backend import FCLBackend

    ang = random_angles(sdss.arrays, np.random.default_rng(9))
    f = FCLBackend(sdss, fiducial_shape="cylinder").clearances(sdss.prepare(ang))
    c = sdss.clearances(ang)
    pos = c.rf > 0
    # FCL's GJK path for cylinders is only good to ~1e-3 mm (1.3e-3 seen on one of 429
    # pairs here, moving with the last bits of the input pose): why spheres are the default
    np.testing.assert_allclose(c.rf[pos], f.rf[pos], atol=2e-3)


def test_gradients_match_finite_differences():
    layout = preset_layout("desi-petal-like")
    m = CollisionModel(layout)
    rng = np.random.default_rng(4)
    ang = m.arrays.fold + rng.uniform(-0.3, 0.3, size=(m.n_robots, 2))
    ang[:, 1] = np.clip(ang[:, 1], 0, np.pi)
    c = m.clearances(ang)
    h = 1e-6
    for r in rng.choice(m.n_robots, 5, replace=False):
        for k in range(2):
            dp, dm = ang.copy(), ang.copy()
            dp[r, k] += h
            dm[r, k] -= h
            cp, cm = m.clearances(dp, False), m.clearances(dm, False)
            for field, pairs, gi, gj in (
                ("rr", m.rr_pairs, c.rr_grad_i, c.rr_grad_j),
                ("rf", m.rf_pairs, c.rf_grad, None),
            ):
                fd = (getattr(cp, field) - getattr(cm, field)) / (2 * h)
                sel = getattr(c, field) > 1e-3
                an = np.where(pairs[:, 0] == r, gi[:, k], 0.0)
                if gj is not None:
                    an = an + np.where(pairs[:, 1] == r, gj[:, k], 0.0)
                np.testing.assert_allclose(an[sel], fd[sel], atol=1e-5)
            if c.boundary is None:
                continue
            fd = (cp.boundary - cm.boundary) / (2 * h)
            np.testing.assert_allclose(
                c.boundary_grad[:, k] * (np.arange(m.n_robots) == r), fd, atol=1e-5
            )


def test_offline_robots_use_parked_angles_and_zero_gradients():
    g = GEOMETRIES["sdss-v"]
    r0 = g.to_robot(0, 0.0, 0.0)
    import dataclasses

    r1 = dataclasses.replace(g.to_robot(1, 22.4, 0.0), offline=True)
    m = CollisionModel(Layout(robots=(r0, r1)))
    a = np.array([[0.0, 1.0], [np.pi, 0.0]])
    c = m.clearances(a)
    ref = m.clearances(np.array([[0.0, 1.0], m.arrays.parked[1]]))
    assert c.rr[0] == ref.rr[0]
    assert np.all(c.rr_grad_j == 0) and np.any(c.rr_grad_i != 0)
    # prepare parks the offline robot without touching the caller's array, and passes the
    # angles of an all-online layout through unchanged
    before = a.copy()
    np.testing.assert_array_equal(m.prepare(a), [[0.0, 1.0], m.arrays.parked[1]])
    np.testing.assert_array_equal(a, before)
    online = CollisionModel(Layout(robots=(r0, g.to_robot(1, 22.4, 0.0))))
    np.testing.assert_array_equal(online.prepare(a), a)
    assert colliding(online, a).rr.tolist() == (online.clearances(a).rr < 0).tolist()


def test_bad_input_raises(sdss):
    with pytest.raises(ValueError, match="angles: expected shape"):
        sdss.clearances(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        a = np.zeros((sdss.n_robots, 2))
        a[5, 1] = np.nan
        sdss.clearances(a)
    with pytest.raises(ValueError, match="trajectory: expected shape"):
        verify(sdss, np.zeros((sdss.n_robots, 2)))
    with pytest.raises(ValueError, match="buffer"):
        CollisionModel(preset_layout("demo-19"), buffer=-1)


def test_verify_catches_collision_between_samples():
    m = CollisionModel(pair_layout())
    # robot 1 points at robot 0; robot 0 swings its extended arm from +90 to -90 deg
    traj = np.array([[[np.pi / 2, 0.0], [np.pi, 0.0]], [[-np.pi / 2, 0.0], [np.pi, 0.0]]])
    assert all(m.clearances(t).rr.min() > 0 for t in traj)
    rep = verify(m, traj)
    assert not rep.ok and rep.n_collisions == 1
    col = rep.collisions[0]
    assert col.kind == "robot-robot" and (col.robot, col.other) == (0, 1)
    assert col.step == 0 and 0 < col.time < 1 and col.clearance < 1e-6
    assert rep.to_dict()["collisions"][0]["kind"] == "robot-robot"


def test_verify_clean_certificate_for_slow_trajectory():
    layout = preset_layout("demo-19")
    m = CollisionModel(layout)
    T = 40
    traj = np.repeat(layout.arrays.fold[None], T, axis=0)
    traj[:, :, 0] += np.linspace(0, 2.0, T)[:, None]
    traj[:, :, 1] -= np.linspace(0, 0.8, T)[:, None]
    rep = verify(m, traj)
    assert rep.ok and rep.n_collisions == 0 and rep.min_clearance > 0


def test_verify_fast_near_contact_needs_fcl_and_stays_clean():
    m = CollisionModel(pair_layout())
    # robot 0 swings past robot 1's extended arm with a small but positive gap
    ang1 = np.pi
    traj = np.array([[[0.6, 0.0], [ang1, 0.0]], [[1.2, 0.0], [ang1, 0.0]]])
    rep = verify(m, traj)
    assert rep.ok and rep.n_checks > 0
