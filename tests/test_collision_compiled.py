"""The compiled pair kernel returns what the numpy reference returns (to 1e-9 mm)."""

from __future__ import annotations

import dataclasses
import gc
import weakref

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("numba")

from astrobot_mnf import kernels
from astrobot_mnf.collision import CollisionModel  # noqa: E402
from astrobot_mnf.collision import compiled as C  # noqa: E402
from astrobot_mnf.collision import pairs as P  # noqa: E402
from astrobot_mnf.collision.clearance import Clearances  # noqa: E402
from astrobot_mnf.kinematics import random_angles  # noqa: E402
from astrobot_mnf.layout import preset_layout  # noqa: E402
from astrobot_mnf.layout.hexgrid import GEOMETRIES, HexSpec, generate_hex  # noqa: E402
from astrobot_mnf.layout.model import Layout  # noqa: E402
from astrobot_mnf.segments import point_segment, segment_segment  # noqa: E402

TOL = 1e-9


def _alpha_layout(mixed: bool = False, offline: bool = False) -> Layout:
    """SDSS-V-like hex with an alpha capsule, fiducials and a field boundary."""
    geo = dataclasses.replace(GEOMETRIES["sdss-v"], alpha_collision=(0.0, 7.4, 1.5))
    spec = HexSpec(geometry=geo, pitch=22.4, rings=4, fiducial_every=2, clip_radius=80.0)
    lay = generate_hex(spec, name="alpha-test")
    robots = list(lay.robots)
    if mixed:  # every other robot without an alpha capsule (nan spans in the model)
        robots = [dataclasses.replace(r, alpha_collision=None) if k % 2 else r
                  for k, r in enumerate(robots)]  # fmt: skip
    if offline:
        robots[3] = dataclasses.replace(robots[3], offline=True, offline_angles=(1.0, 0.5))
    return dataclasses.replace(lay, robots=tuple(robots))


@pytest.fixture(scope="module")
def models():
    return {
        "demo-19": CollisionModel(preset_layout("demo-19")),
        "sdss-v-like": CollisionModel(preset_layout("sdss-v-like")),
        "alpha": CollisionModel(_alpha_layout()),
        "alpha-mixed": CollisionModel(_alpha_layout(mixed=True, offline=True), buffer=0.3),
        "desi-petal-like": CollisionModel(preset_layout("desi-petal-like")),
    }


def _assert_same(ref: Clearances, got: Clearances):
    for name in (f.name for f in dataclasses.fields(ref)):
        a, b = getattr(ref, name), getattr(got, name)
        if a is None:
            assert b is None, name
            continue
        assert b is not None and a.shape == b.shape, name
        np.testing.assert_allclose(b, a, rtol=0, atol=TOL, err_msg=name)


def _all(m: CollisionModel):
    return np.arange(len(m.rr_pairs)), np.arange(len(m.rf_pairs)), np.arange(m.n_robots)


def test_fixture_layouts_cover_the_cases(models):
    assert models["alpha"].has_alpha.all() and models["alpha"].field_radius is not None
    assert len(models["alpha"].rf_pairs) > 0
    mixed = models["alpha-mixed"]
    assert mixed.has_alpha.any() and not mixed.has_alpha.all() and not mixed.online.all()


@pytest.mark.parametrize(
    "name", ["demo-19", "sdss-v-like", "alpha", "alpha-mixed", "desi-petal-like"]
)
@pytest.mark.parametrize("gradients", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_all_pairs_match_numpy(models, name, gradients, seed):
    m = models[name]
    ang = m.prepare(random_angles(m.arrays, np.random.default_rng(seed)))
    ref = P.numpy_pair_clearances(m, ang, *_all(m), gradients=gradients)
    _assert_same(ref, C.compiled_pair_clearances(m, ang, *_all(m), gradients=gradients))


@pytest.mark.parametrize("name", ["sdss-v-like", "alpha-mixed"])
def test_subsets_match_numpy(models, name):
    m = models[name]
    rng = np.random.default_rng(7)
    for _ in range(5):
        ang = m.prepare(random_angles(m.arrays, rng))
        rr = np.sort(rng.choice(len(m.rr_pairs), size=rng.integers(0, 30), replace=False))
        rf = rng.choice(len(m.rf_pairs), size=rng.integers(0, len(m.rf_pairs) + 1))
        bd = rng.choice(m.n_robots, size=rng.integers(0, 10))  # repeats allowed
        ref = P.numpy_pair_clearances(m, ang, rr, rf, bd, gradients=True)
        _assert_same(ref, C.compiled_pair_clearances(m, ang, rr, rf, bd, gradients=True))


def test_folded_and_near_contact_configurations(models):
    # the fold is a lattice of parallel beta arms (near-parallel refinement path)
    m = models["alpha"]
    fold = m.prepare(m.arrays.fold)
    _assert_same(
        P.numpy_pair_clearances(m, fold, *_all(m), gradients=True),
        C.compiled_pair_clearances(m, fold, *_all(m), gradients=True),
    )
    # every robot pointed the same way: many parallel segments at all distances
    m = models["sdss-v-like"]
    same = m.prepare(np.tile([[1.0, 0.0]], (m.n_robots, 1)))
    _assert_same(
        P.numpy_pair_clearances(m, same, *_all(m), gradients=True),
        C.compiled_pair_clearances(m, same, *_all(m), gradients=True),
    )


def test_dispatch_and_numpy_override(models, monkeypatch):
    m = models["demo-19"]
    ang = m.prepare(random_angles(m.arrays, np.random.default_rng(0)))
    calls = []
    monkeypatch.setattr(P, "numpy_pair_clearances", lambda *a, **k: calls.append("np"))
    monkeypatch.setenv(kernels.KERNEL_ENV, "numpy")
    P.pair_clearances(m, ang, *_all(m))
    assert calls == ["np"]
    monkeypatch.setenv(kernels.KERNEL_ENV, "compiled")
    assert P.pair_clearances(m, ang, *_all(m)) is not None and calls == ["np"]


def test_model_cache_follows_the_model(models):
    """``kernel_arrays`` keeps one entry per live model ("built on first use and kept
    while the model lives"): the same object for the same model, another for another
    model, and the entry goes when its model is collected (weak keys)."""
    a, b = models["demo-19"], models["sdss-v-like"]
    ka, kb = C.kernel_arrays(a), C.kernel_arrays(b)
    assert C.kernel_arrays(a) is ka and C.kernel_arrays(b) is kb  # built once per model
    assert C._CACHE[a] is ka and C._CACHE[b] is kb
    assert ka is not kb
    # each entry holds its own model's arrays
    assert ka.orientation.shape == (a.n_robots,) and kb.rr_pairs.shape == b.rr_pairs.shape
    np.testing.assert_array_equal(ka.base, a.arrays.base)
    np.testing.assert_array_equal(kb.base, b.arrays.base)
    np.testing.assert_array_equal(kb.rr_pairs, b.rr_pairs)
    # another model, even of the same layout, gets its own entry
    buffered = CollisionModel(a.layout, buffer=0.5)
    kc = C.kernel_arrays(buffered)
    assert kc is not ka and C.kernel_arrays(buffered) is kc
    assert np.all(kc.radius[:, 1] == ka.radius[:, 1] + 0.5)
    twin = CollisionModel(a.layout)  # equal in every array, but another model
    kt = C.kernel_arrays(twin)
    assert kt is not ka and C.kernel_arrays(twin) is kt
    np.testing.assert_array_equal(kt.radius, ka.radius)
    # a dropped model is freed (the cache holds no strong reference to it) and so is
    # its entry; the entries of the live models stay
    n = len(C._CACHE)
    model_ref, arrays_ref = weakref.ref(twin), weakref.ref(kt)
    del twin, kt
    gc.collect()
    assert model_ref() is None and arrays_ref() is None
    assert len(C._CACHE) == n - 1
    for _ in range(3):  # a model made and dropped at once leaves nothing behind either
        C.kernel_arrays(CollisionModel(a.layout))
    gc.collect()
    assert len(C._CACHE) == n - 1
    assert C.kernel_arrays(a) is ka and C.kernel_arrays(b) is kb
    assert C.kernel_arrays(buffered) is kc


def test_empty_selection(models):
    m = models["alpha"]
    ang = m.prepare(m.arrays.fold)
    e = np.zeros(0, dtype=int)
    got = C.compiled_pair_clearances(m, ang, e, e, e, gradients=True)
    assert got.rr.shape == (0,) and got.rf_grad.shape == (0, 2) and got.boundary.shape == (0,)


# -- segment level: degenerate cases -------------------------------------------
def _seg(p0, p1, q0, q1):
    ref_d, ref_p, ref_q = segment_segment(*(np.array(v, float) for v in (p0, p1, q0, q1)))
    d, wpx, wpy, wqx, wqy = C._segment_segment(*p0, *p1, *q0, *q1)
    return (float(ref_d), ref_p, ref_q), (d, np.array([wpx, wpy]), np.array([wqx, wqy]))


CASES = {
    "parallel": ((0, 0), (1, 0), (0.2, 1), (1.2, 1), 1.0),
    "collinear-overlap": ((0, 0), (2, 0), (1, 0), (3, 0), 0.0),
    "collinear-apart": ((0, 0), (1, 0), (3, 0), (4, 0), 2.0),
    "antiparallel": ((0, 0), (1, 0), (1.5, 0.5), (0.5, 0.5), 0.5),
    "touching-ends": ((0, 0), (1, 0), (1, 0), (1, 1), 0.0),
    "t-junction": ((0, 0), (2, 0), (1, 0), (1, 1), 0.0),
    "crossing": ((0, 0), (2, 2), (0, 2), (2, 0), 0.0),
    "near-parallel-crossing": ((0, 0), (10, 1e-4), (0, 1e-4), (10, 0), 0.0),
    "point-point": ((1, 1), (1, 1), (4, 5), (4, 5), 5.0),
    "point-segment": ((0, 3), (0, 3), (-1, 0), (1, 0), 3.0),
    "skew": ((0, 0), (1, 0), (2, 1), (3, 3), np.sqrt(2.0)),
}


@pytest.mark.parametrize("case", CASES)
def test_degenerate_segments_match_reference(case):
    p0, p1, q0, q1, expect = CASES[case]
    ref, got = _seg(p0, p1, q0, q1)
    assert got[0] == pytest.approx(expect, abs=1e-12)
    assert got[0] == pytest.approx(ref[0], abs=1e-12)
    np.testing.assert_allclose(got[1], ref[1], atol=1e-12)
    np.testing.assert_allclose(got[2], ref[2], atol=1e-12)
    # witnesses lie at the reported distance
    assert np.hypot(*(got[2] - got[1])) == pytest.approx(got[0], abs=1e-12)


def test_point_segment_matches_reference():
    for p, a, b in [((0, 1), (-1, 0), (1, 0)), ((5, 0), (0, 0), (1, 0)), ((2, 2), (1, 1), (1, 1))]:
        d, _, w = point_segment(*(np.array(v, float) for v in (p, a, b)))
        dc, wx, wy = C._point_segment(*p, *a, *b)
        assert dc == pytest.approx(float(d), abs=1e-15)
        np.testing.assert_allclose([wx, wy], w, atol=1e-15)


coord = st.floats(-20, 20, allow_nan=False)
point = st.tuples(coord, coord)


@settings(max_examples=300, deadline=None)
@given(point, point, point, point)
def test_random_segments_match_reference(p0, p1, q0, q1):
    ref, got = _seg(p0, p1, q0, q1)
    assert got[0] == pytest.approx(ref[0], abs=TOL)
    np.testing.assert_allclose(got[1], ref[1], atol=1e-7)  # witnesses: ties may differ
    np.testing.assert_allclose(got[2], ref[2], atol=1e-7)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    scale=st.sampled_from([1e-3, 0.1, 1.0]),
    gradients=st.booleans(),
)
def test_random_configurations_match_numpy(models, seed, scale, gradients):
    # angles near the fold (scale small) exercise near-parallel and near-contact pairs
    m = models["alpha-mixed"]
    rng = np.random.default_rng(seed)
    ang = m.arrays.fold + scale * (random_angles(m.arrays, rng) - m.arrays.fold)
    ang = m.prepare(ang)
    ref = P.numpy_pair_clearances(m, ang, *_all(m), gradients=gradients)
    _assert_same(ref, C.compiled_pair_clearances(m, ang, *_all(m), gradients=gradients))


def test_read_only_and_strided_inputs(models):
    m = models["sdss-v-like"]
    ang = m.prepare(random_angles(m.arrays, np.random.default_rng(3)))
    rr, rf, bd = _all(m)
    ref = P.numpy_pair_clearances(m, ang, rr, rf, bd, gradients=True)
    wide = np.zeros((m.n_robots, 4))
    wide[:, ::2] = ang  # a strided view
    ro = ang.copy()
    ro.flags.writeable = False
    rr_ro = rr.copy()
    rr_ro.flags.writeable = False
    for a, r in ((wide[:, ::2], rr), (ro, rr_ro), (ang.astype(np.float32).astype(float), rr)):
        got = C.compiled_pair_clearances(m, a, r, rf.astype(np.int32), bd, gradients=True)
        np.testing.assert_allclose(got.rr, ref.rr, atol=1e-5)
    _assert_same(ref, C.compiled_pair_clearances(m, ro, rr_ro, rf, bd, gradients=True))


BLAS_PROBE_SCRIPT = """
import sys
import numpy as np
from astrobot_mnf import kernels
assert kernels.compiled()
skipped = "scipy.linalg" not in sys.modules
import scipy.linalg  # the probe's block is lifted afterwards
from numba import njit
dot = njit(lambda a, b: np.dot(a, b))  # other jitted code still has BLAS
ok = abs(dot(np.ones(3), np.arange(3.0)) - 3.0) < 1e-12
print(skipped, ok, scipy.linalg.norm(np.ones(4)))
"""


def test_first_kernel_load_skips_the_blas_probe_without_side_effects():
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", BLAS_PROBE_SCRIPT], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True", "2.0"]
