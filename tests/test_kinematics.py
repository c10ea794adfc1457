"""Kinematics: FK/IK identities, Jacobians against finite differences, limits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf import kinematics as kin
from astrobot_mnf.layout import GEOMETRIES, HexSpec, generate_hex, preset_layout

LAYOUTS = {name: preset_layout(name) for name in ("demo-19", "moons-like")}
angle = st.floats(0.0, 2 * math.pi, allow_nan=False)
beta = st.floats(1e-3, math.pi - 1e-3, allow_nan=False)


def _one(layout, a, b):
    ang = np.tile([a, b], (layout.n_robots, 1))
    return layout.arrays, ang


@settings(max_examples=60, deadline=None)
@given(a=angle, b=beta, name=st.sampled_from(sorted(LAYOUTS)))
def test_ik_of_fk_is_identity(a, b, name):
    arr, ang = _one(LAYOUTS[name], a, b)
    xy = kin.fiber(arr, ang)
    back, ok = kin.inverse(arr, xy)
    assert ok.all()
    np.testing.assert_allclose(kin.fiber(arr, back), xy, atol=1e-9)
    np.testing.assert_allclose(back[:, 1], b, atol=1e-6)
    da = np.angle(np.exp(1j * (back[:, 0] - a)))
    np.testing.assert_allclose(da, 0.0, atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(r=st.floats(0.0, 1.0), t=angle, branch=st.sampled_from([1, -1]))
def test_fk_of_ik_is_identity_both_branches(r, t, branch):
    layout = LAYOUTS["moons-like"]
    arr = layout.arrays
    rmin, rmax = np.abs(arr.alpha_len - arr.beta_len), arr.alpha_len + arr.beta_len
    rad = rmin + r * (rmax - rmin)
    xy = arr.base + rad[:, None] * np.stack([np.cos(t), np.sin(t)])[None, :]
    ang, ok = kin.inverse(arr, xy, branch=branch)
    assert ok.all()
    np.testing.assert_allclose(kin.fiber(arr, ang), xy, atol=1e-8)
    assert np.all(branch * ang[:, 1] >= -1e-12)


def test_ik_picks_branch_the_limits_allow():
    layout = LAYOUTS["demo-19"]
    arr = layout.arrays
    # beta in [0, pi] only: a point reached with beta = -1 rad must come back as +1 rad
    ang = np.tile([0.3, -1.0], (layout.n_robots, 1))
    ang_ok, ok = kin.inverse(arr, kin.fiber(arr, ang))
    assert ok.all() and np.all(ang_ok[:, 1] > 0)
    assert kin.within_limits(arr, ang_ok).all()


def test_unreachable_targets_flagged():
    arr = LAYOUTS["demo-19"].arrays
    far = arr.base + [[30.0, 0.0]]
    near = arr.base + [[1.0, 0.0]]  # inside the inner radius |15 - 7.4|
    for xy in (far, near):
        ang, ok = kin.inverse(arr, xy)
        assert not ok.any() and np.isnan(ang).all()


@settings(max_examples=40, deadline=None)
@given(
    a=angle,
    b=st.floats(-math.pi, math.pi),
    s=st.floats(0.0, 20.0),
    arm=st.sampled_from([kin.ALPHA_ARM, kin.BETA_ARM]),
)
def test_point_jacobian_matches_finite_differences(a, b, s, arm):
    arr, ang = _one(LAYOUTS["demo-19"], a, b)
    jac = kin.point_jacobian(arr, ang, arm, s)
    h = 1e-6
    for k in range(2):
        dq = np.zeros(2)
        dq[k] = h
        fd = (kin.arm_point(arr, ang + dq, arm, s) - kin.arm_point(arr, ang - dq, arm, s)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, k], fd, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(a=angle, b=st.floats(-math.pi, math.pi), name=st.sampled_from(sorted(LAYOUTS)))
def test_collision_capsules_sit_where_kinematics_puts_the_arms(a, b, name):
    from astrobot_mnf.collision import CollisionModel

    layout = LAYOUTS[name]
    arr, ang = _one(layout, a, b)
    g = CollisionModel(layout).geometry(np.arange(layout.n_robots), ang)
    p0, p1 = kin.beta_segment(arr, ang)
    np.testing.assert_allclose(g.seg[:, 1, 0], p0, atol=1e-12)
    np.testing.assert_allclose(g.seg[:, 1, 1], p1, atol=1e-12)
    np.testing.assert_allclose(g.elbow, kin.elbow(arr, ang), atol=1e-12)


def test_fold_geometry_sdss():
    layout = LAYOUTS["demo-19"]
    arr = layout.arrays
    fold = arr.fold
    np.testing.assert_allclose(kin.fiber(arr, fold), arr.base + [[7.4 - 15.0, 0.0]], atol=1e-9)
    p0, p1 = kin.beta_segment(arr, fold)
    np.testing.assert_allclose(p0, kin.elbow(arr, fold))
    np.testing.assert_allclose(np.hypot(*(p1 - p0).T), 14.73)


def test_limits_and_wrap():
    arr = LAYOUTS["demo-19"].arrays
    ang = np.tile([7.0, 3.5], (len(arr.ids), 1))
    assert not kin.within_limits(arr, ang).any()
    assert kin.within_limits(arr, arr.fold).all()
    lo, hi = arr.alpha_limits[:, 0], arr.alpha_limits[:, 1]
    np.testing.assert_allclose(kin.wrap(np.full(len(arr.ids), -0.5), lo, hi), 2 * math.pi - 0.5)
    np.testing.assert_allclose(kin.wrap(np.full(len(arr.ids), 7.0), lo, hi), 7.0 - 2 * math.pi)
    # a value at a limit, rounded just past it, stays there instead of turning a whole turn
    at_limit = np.array([-1e-13, 2 * math.pi + 1e-13, 1.0])
    assert kin.wrap(at_limit, 0.0, 2 * math.pi).tolist() == at_limit.tolist()


def test_a_target_on_the_beta_limit_is_reachable_with_an_offset_fiber():
    # limits beta in [0, 150 deg]: a whole turn up from -1e-13 would leave them
    geom = dataclasses.replace(GEOMETRIES["sdss-v"], beta_limits=(0.0, 150.0), fold=(0.0, 150.0))
    arr = generate_hex(HexSpec(geom, 22.4, rings=1)).arrays
    n = len(arr.ids)
    off = np.tile([14.0, 2.0], (n, 1))
    ang = np.tile([1.0, 0.0], (n, 1))
    back, ok = kin.inverse_fiber(arr, kin.fiber_xy(arr, ang, off), off)
    assert ok.all() and np.allclose(back, ang, atol=1e-7)


def test_branches_of_any_rows_equal_those_of_all_robots():
    arr = LAYOUTS["demo-19"].arrays
    rng = np.random.default_rng(1)
    xy = arr.base + rng.uniform(-20, 20, arr.base.shape)
    off = np.stack([arr.beta_len, rng.uniform(-2, 2, len(arr.ids))], axis=1)
    every = kin.inverse_branches(arr, xy, off)
    rows = np.array([4, 0, 4, 11])
    some = kin.inverse_branches(arr, xy[rows], off[rows], robots=rows)
    for a, b in zip(every, some, strict=True):
        np.testing.assert_array_equal(a[rows], b)
    # inverse and inverse_fiber are the branches picked by the joint limits
    ang, reach, fits = every
    back, ok = kin.inverse_fiber(arr, xy, off)
    assert np.array_equal(ok, reach & fits.any(axis=1))
    np.testing.assert_array_equal(back[ok], np.where(fits[:, :1], ang[:, 0], ang[:, 1])[ok])


def test_patrol_radii_with_limited_beta():
    geom = GEOMETRIES["sdss-v"]
    from dataclasses import replace

    lay = generate_hex(
        HexSpec(replace(geom, beta_limits=(30.0, 150.0), fold=(0.0, 150.0)), 22.4, rings=1)
    )
    rmin, rmax = kin.patrol_radii(lay.arrays)
    a, b = 7.4, 15.0
    exp_max = math.sqrt(a * a + b * b + 2 * a * b * math.cos(math.radians(30)))
    exp_min = math.sqrt(a * a + b * b + 2 * a * b * math.cos(math.radians(150)))
    assert rmax[0] == pytest.approx(exp_max) and rmin[0] == pytest.approx(exp_min)


def test_bad_branch():
    arr = LAYOUTS["demo-19"].arrays
    with pytest.raises(ValueError, match="branch"):
        kin.inverse(arr, arr.base, branch=2)


def test_random_angles_within_limits():
    arr = LAYOUTS["demo-19"].arrays
    ang = kin.random_angles(arr, np.random.default_rng(0))
    assert ang.shape == (len(arr.ids), 2) and kin.within_limits(arr, ang).all()
    np.testing.assert_array_equal(ang, kin.random_angles(arr, np.random.default_rng(0)))
