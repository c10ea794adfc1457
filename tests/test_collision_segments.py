"""The numpy segment kernel against python-fcl and against hand-made cases."""

from fractions import Fraction

import fcl
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf.segments import point_segment, segment_segment

R = 0.5  # capsule radius used to ask FCL for segment distances


def _capsule(p0, p1, r=R):
    d = np.asarray(p1, float) - np.asarray(p0, float)
    c, s = d / np.hypot(*d)
    rot = np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])
    mid = (np.asarray(p0, float) + np.asarray(p1, float)) / 2
    return fcl.CollisionObject(
        fcl.Capsule(r, float(np.hypot(*d))), fcl.Transform(rot, np.array([mid[0], mid[1], 0.0]))
    )


def fcl_segment_distance(p0, p1, q0, q1):
    """Axis distance from FCL's (signed) capsule-capsule distance plus both radii."""
    res = fcl.DistanceResult()
    d = fcl.distance(
        _capsule(p0, p1), _capsule(q0, q1), fcl.DistanceRequest(enable_nearest_points=True), res
    )
    return d + 2 * R


def exact_distance(p0, p1, q0, q1):
    """Reference in exact rational arithmetic: crossing test, else the best of the
    four endpoint-to-segment distances (where the minimum of two segments lies)."""
    P0, P1, Q0, Q1 = ([Fraction(c) for c in v] for v in (p0, p1, q0, q1))

    def orient(o, u, v):
        return (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])

    o1, o2 = orient(P0, P1, Q0), orient(P0, P1, Q1)
    o3, o4 = orient(Q0, Q1, P0), orient(Q0, Q1, P1)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return 0.0

    def pt_seg2(x, a, b):
        d = (b[0] - a[0], b[1] - a[1])
        dd = d[0] ** 2 + d[1] ** 2
        t = ((x[0] - a[0]) * d[0] + (x[1] - a[1]) * d[1]) / dd
        t = min(max(t, Fraction(0)), Fraction(1))
        return (x[0] - a[0] - t * d[0]) ** 2 + (x[1] - a[1] - t * d[1]) ** 2

    best = min(pt_seg2(P0, Q0, Q1), pt_seg2(P1, Q0, Q1), pt_seg2(Q0, P0, P1), pt_seg2(Q1, P0, P1))
    return float(best) ** 0.5


def sin2(p0, p1, q0, q1):
    u, v = np.subtract(p1, p0), np.subtract(q1, q0)
    return float((u[0] * v[1] - u[1] * v[0]) ** 2 / (u @ u) / (v @ v))


def kernel(p0, p1, q0, q1):
    d, wp, wq = segment_segment(*(np.asarray(v, float) for v in (p0, p1, q0, q1)))
    return float(d), wp, wq


CASES = {
    # name: (p0, p1, q0, q1, expected distance)
    "crossing": ((0, 0), (2, 2), (0, 2), (2, 0), 0.0),
    "crossing-shallow": ((0, 0), (10, 0.1), (0, 0.1), (10, 0), 0.0),
    "T-junction": ((0, 0), (2, 0), (1, 0), (1, 3), 0.0),
    "parallel-overlap": ((0, 0), (4, 0), (1, 1), (3, 1), 1.0),
    "parallel-offset": ((0, 0), (1, 0), (3, 1), (5, 1), np.hypot(2, 1)),
    "antiparallel": ((0, 0), (4, 0), (5, 2), (1, 2), 2.0),
    "collinear-gap": ((0, 0), (1, 0), (3, 0), (5, 0), 2.0),
    "collinear-overlap": ((0, 0), (3, 0), (1, 0), (5, 0), 0.0),
    "collinear-reversed": ((0, 0), (1, 0), (5, 0), (2, 0), 1.0),
    "touching-endpoints": ((0, 0), (1, 1), (1, 1), (3, 0), 0.0),
    "endpoint-on-interior": ((0, 0), (4, 0), (2, 0), (2, 5), 0.0),
    "skew-separate": ((0, 0), (1, 0), (2, 1), (3, 3), np.hypot(1, 1)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_special_cases_match_expected_and_fcl(name):
    p0, p1, q0, q1, expected = CASES[name]
    d, wp, wq = kernel(p0, p1, q0, q1)
    assert d == pytest.approx(expected, abs=1e-12)
    assert np.hypot(*(wq - wp)) == pytest.approx(d, abs=1e-12)
    assert d == pytest.approx(fcl_segment_distance(p0, p1, q0, q1), abs=1e-9)
    # symmetric in the order of the segments and of their end points
    assert kernel(q1, q0, p1, p0)[0] == pytest.approx(d, abs=1e-12)


def test_crossing_is_not_missed_by_endpoint_distances():
    p0, p1, q0, q1 = map(np.array, ([0.0, 0], [2, 2], [0, 2], [2, 0]))
    endpoint_min = min(point_segment(p, q0, q1)[0] for p in (p0, p1))
    assert endpoint_min > 1.0
    d, wp, wq = kernel(p0, p1, q0, q1)
    assert d == 0.0
    np.testing.assert_allclose(wp, [1, 1], atol=1e-12)


coord = st.floats(-20, 20, allow_nan=False, allow_infinity=False)
pt = st.tuples(coord, coord)


@settings(max_examples=150, deadline=None)
@given(pt, pt, pt, pt)
def test_random_segments_agree_with_fcl(p0, p1, q0, q1):
    if np.hypot(*np.subtract(p1, p0)) < 1e-3 or np.hypot(*np.subtract(q1, q0)) < 1e-3:
        return  # FCL capsules need a length
    d = kernel(p0, p1, q0, q1)[0]
    assert d == pytest.approx(exact_distance(p0, p1, q0, q1), abs=1e-9)
    if sin2(p0, p1, q0, q1) > 1e-6:  # FCL itself loses accuracy when nearly parallel
        assert d == pytest.approx(fcl_segment_distance(p0, p1, q0, q1), abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    pt,
    st.floats(0, 2 * np.pi),
    st.floats(-1e-7, 1e-7),
    st.floats(-3, 3),
    st.floats(0.1, 5),
    st.floats(-8, 8),
)
def test_nearly_parallel_segments_agree_with_fcl(p0, theta, dtheta, offset, length, shift):
    u = np.array([np.cos(theta), np.sin(theta)])
    v = np.array([np.cos(theta + dtheta), np.sin(theta + dtheta)])
    n = np.array([-u[1], u[0]])
    a0 = np.asarray(p0)
    b0 = a0 + offset * n + shift * u
    args = (a0, a0 + 4 * u, b0, b0 + length * v)
    d = kernel(*args)[0]
    assert d == pytest.approx(exact_distance(*args), abs=1e-9)
    # python-fcl's capsule-capsule routine is off by up to ~1e-8 mm in this regime
    assert d == pytest.approx(fcl_segment_distance(*args), abs=1e-7)


def test_vectorized_over_leading_dims():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-5, 5, size=(4, 7, 3, 2))
    d, wp, wq = segment_segment(*pts)
    assert d.shape == (7, 3) and wp.shape == (7, 3, 2)
    for k in range(7):
        assert d[k, 1] == pytest.approx(kernel(*pts[:, k, 1])[0], abs=1e-12)
