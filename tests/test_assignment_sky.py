"""RA/Dec catalogs: the gnomonic projection against an independent formulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from astrobot_mnf.assignment import Catalog, CatalogError, parse_catalog_csv
from astrobot_mnf.assignment.sky import ARCSEC_PER_RAD, deproject, project, project_catalog
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import load_layout, preset_layout
from astrobot_mnf.layout.presets import bundled_layout_path

SCALE = 217.7358 / 3600.0  # mm/arcsec, the SDSS 2.5-m plate scale


def _independent(radec, center, pa, scale, distortion=()):
    """Ray-plane intersection with rotation matrices of unit vectors (not the TAN formulas).

    The target's unit vector v is expressed in the orthonormal frame of the centre
    (radial r, East e, North n, built from rotation matrices about z and y); the
    gnomonic point is where the ray through v meets the plane tangent at r:
    (v.e / v.r, v.n / v.r). Then a 2x2 rotation by PA, the scale, the distortion.
    """
    a0, d0 = np.radians(center)
    rz = np.array([[np.cos(a0), -np.sin(a0), 0], [np.sin(a0), np.cos(a0), 0], [0, 0, 1]])
    ry = np.array([[np.cos(d0), 0, -np.sin(d0)], [0, 1, 0], [np.sin(d0), 0, np.cos(d0)]])
    frame = rz @ ry  # columns: r (centre), e (East), n (North)
    a, d = np.radians(radec[:, 0]), np.radians(radec[:, 1])
    v = np.stack([np.cos(d) * np.cos(a), np.cos(d) * np.sin(a), np.sin(d)], axis=1)
    local = v @ frame
    t = local[:, 1:] / local[:, :1]
    p = np.radians(pa)
    rot = np.array([[np.cos(p), -np.sin(p)], [np.sin(p), np.cos(p)]])
    uv = (t @ rot.T) * scale * 3600 * 180 / np.pi
    r2 = (uv**2).sum(axis=1, keepdims=True)
    factor = 1 + sum(k * r2 ** (i + 1) for i, k in enumerate(distortion))
    return uv * factor


def _field(center, radius_mm, n, seed):
    """Sky positions of points uniform over a focal-plane disc (any generator will do: the
    test compares two forward projections)."""
    rng = np.random.default_rng(seed)
    r = radius_mm * np.sqrt(rng.uniform(size=n))
    t = rng.uniform(0, 2 * np.pi, n)
    return deproject(np.stack([r * np.cos(t), r * np.sin(t)], axis=1), center, 0.0, SCALE)


@pytest.mark.parametrize(
    "center, pa, distortion",
    [
        ((150.0, 2.0), 0.0, ()),
        ((359.9, -30.0), 37.5, ()),
        ((10.0, 88.5), -120.0, (1e-7,)),
        ((200.0, 60.0), 90.0, (-2e-7, 3e-13)),
    ],
)
def test_projection_agrees_with_rotation_matrices_to_1e_6_mm(center, pa, distortion):
    radec = _field(center, 340.0, 2000, seed=int(center[0]))
    ours = project(radec, center, pa, SCALE, distortion)
    ref = _independent(radec, center, pa, SCALE, distortion)
    assert np.abs(ours - ref).max() < 1e-6
    assert np.abs(ours).max() > 300  # the whole wok (about 1.5 deg) is covered


def test_axes_and_scale():
    # 1 arcsec North of the centre at PA 0 is +y by the plate scale; East is +x
    north = project(np.array([[0.0, 1 / 3600]]), (0.0, 0.0), 0.0, SCALE)[0]
    east = project(np.array([[1 / 3600, 0.0]]), (0.0, 0.0), 0.0, SCALE)[0]
    np.testing.assert_allclose(north, [0, SCALE], atol=1e-12)
    np.testing.assert_allclose(east, [SCALE, 0], atol=1e-12)
    # PA 90: North turns to -x
    turned = project(np.array([[0.0, 1 / 3600]]), (0.0, 0.0), 90.0, SCALE)[0]
    np.testing.assert_allclose(turned, [-SCALE, 0], atol=1e-12)
    assert ARCSEC_PER_RAD == pytest.approx(math.degrees(1) * 3600)


def test_deproject_inverts_project():
    xy = np.random.default_rng(3).uniform(-320, 320, (500, 2))
    for dist in ((), (1e-7, -1e-13)):
        radec = deproject(xy, (45.0, -20.0), 12.0, SCALE, dist)
        back = project(radec, (45.0, -20.0), 12.0, SCALE, dist)
        assert np.abs(back - xy).max() < 1e-7


def test_project_catalog_uses_the_layout_keys_and_refuses_bad_input():
    lay = load_layout(bundled_layout_path("sdss-v-wok"))
    assert lay.plate_scale == pytest.approx(SCALE)
    cat = parse_catalog_csv("id,ra,dec\na,150,2\nb,150.1,2.05\n", "sky.csv")
    out = project_catalog(cat, lay, (150.0, 2.0), 0.0)
    np.testing.assert_allclose(out.xy[0], [0, 0], atol=1e-9)
    assert np.isfinite(out.xy).all() and out.radec is not None
    with pytest.raises(InputError, match="no plate_scale"):
        project_catalog(cat, preset_layout("demo-19"), (150.0, 2.0))
    with pytest.raises(InputError, match="--center"):
        project_catalog(cat, lay, (150.0, 95.0))
    far = parse_catalog_csv("id,ra,dec\na,150,2\nb,330,-2\n", "sky.csv")
    with pytest.raises(CatalogError, match=r"^sky.csv: line 3, ra, dec: 90 deg or more"):
        project_catalog(far, lay, (150.0, 2.0))
    with pytest.raises(CatalogError, match="not RA/Dec"):
        project_catalog(Catalog.from_arrays(["a"], [[0.0, 0.0]]), lay, (0.0, 0.0))
