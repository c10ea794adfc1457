"""The grid neighbour search against brute force (hypothesis), edge cases included."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf.spatial import close_pairs, cross_pairs, nearest_distance

coords = st.lists(
    st.tuples(st.integers(-40, 40), st.integers(-40, 40)), min_size=0, max_size=60
).map(lambda v: np.array(v, dtype=float).reshape(-1, 2) * 0.5)  # exact ties and duplicates
radii = st.floats(0.1, 30.0)


def _brute(a, b, r, same):
    d = np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1))
    i, k = np.nonzero(d <= r)
    if same:
        keep = i < k
        i, k = i[keep], k[keep]
    return np.stack([i, k], axis=1).reshape(-1, 2)


@settings(max_examples=150, deadline=None)
@given(pts=coords, r=radii)
def test_close_pairs_equals_brute_force(pts, r):
    np.testing.assert_array_equal(close_pairs(pts, r), _brute(pts, pts, r, True))


@settings(max_examples=150, deadline=None)
@given(a=coords, b=coords, r=radii)
def test_cross_pairs_equals_brute_force(a, b, r):
    np.testing.assert_array_equal(cross_pairs(a, b, r), _brute(a, b, r, False))


@settings(max_examples=80, deadline=None)
@given(pts=coords)
def test_nearest_distance_equals_brute_force(pts):
    got = nearest_distance(pts)
    if len(pts) < 2:
        assert np.all(np.isinf(got))
        return
    d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    np.testing.assert_allclose(got, d.min(axis=1))


def test_far_apart_clusters_and_degenerate_radius():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1e6, 1e6], [1e6 + 0.5, 1e6]])
    np.testing.assert_array_equal(close_pairs(pts, 1.0), [[0, 1], [2, 3]])
    assert close_pairs(pts, 0.0).shape == (0, 2)
    assert cross_pairs(pts, np.zeros((0, 2)), 1.0).shape == (0, 2)


@settings(max_examples=100, deadline=None)
@given(rows=st.lists(st.tuples(st.integers(0, 50), st.integers(0, 50)), min_size=1, max_size=80))
def test_sorted_unique_equals_numpy_unique_rows(rows):
    from astrobot_mnf.spatial import _sorted_unique

    pair = np.array(rows, dtype=np.intp)
    got = _sorted_unique(pair)
    assert got.dtype == np.intp
    np.testing.assert_array_equal(got, np.unique(pair, axis=0))
