"""Catalogs on the sky: RA/Dec to focal-plane millimetres (gnomonic projection).

A target at ``(ra, dec)`` (deg) is projected on the plane tangent to the sky at the
field centre ``(ra0, dec0)`` by the standard gnomonic formulas (Calabretta &
Greisen 2002, the ``TAN`` projection)::

    cos c = sin dec0 sin dec + cos dec0 cos dec cos(ra - ra0)
    xi    = cos dec sin(ra - ra0) / cos c                      (towards East)
    eta   = (cos dec0 sin dec - sin dec0 cos dec cos(ra - ra0)) / cos c   (North)

then rotated by the position angle ``PA`` (deg; North lies ``PA`` counter-clockwise
from the focal-plane ``+y`` axis, East ``PA`` from ``+x``; no parity flip)::

    u = xi cos PA - eta sin PA,   v = xi sin PA + eta cos PA   (radians)

scaled by the layout's ``plate_scale`` ``s`` (mm/arcsec): ``(x, y) = s * 206264.806...
* (u, v)``, and distorted radially by the layout's ``distortion`` ``(k1, k2, ...)``:
a point at radius ``r`` (mm) moves to ``r (1 + k1 r^2 + k2 r^4 + ...)``. Targets 90
deg or more from the centre have no projection and are refused.
"""

from __future__ import annotations

import math

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.assignment.catalog import Catalog, CatalogError
from astrobot_mnf.errors import InputError

ARCSEC_PER_RAD = 180.0 * 3600.0 / math.pi
_DEG = math.pi / 180.0


def tangent_plane(radec: np.ndarray, center: tuple[float, float]) -> tuple[np.ndarray, ...]:
    """Standard coordinates ``xi, eta`` (rad) and ``cos c`` of ``radec`` (deg, ``(K, 2)``)."""
    radec = np.asarray(radec, dtype=float).reshape(-1, 2)
    sd, cd = nm.sincos(radec[:, 1] * _DEG)
    s0, c0 = nm.sincos(np.array([center[1] * _DEG]))
    sa, ca = nm.sincos((radec[:, 0] - center[0]) * _DEG)
    cos_c = s0 * sd + c0 * cd * ca
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = cd * sa / cos_c
        eta = (c0 * sd - s0 * cd * ca) / cos_c
    return xi, eta, cos_c


def _distort(u: np.ndarray, v: np.ndarray, distortion) -> tuple[np.ndarray, np.ndarray]:
    if not distortion:
        return u, v
    r2 = u * u + v * v
    factor, power = np.ones_like(r2), np.ones_like(r2)
    for k in distortion:
        power = power * r2
        factor = factor + k * power
    return u * factor, v * factor


def project(radec, center, position_angle: float, plate_scale: float, distortion=()) -> np.ndarray:
    """Focal-plane ``(K, 2)`` mm of ``radec`` (deg); see the module docstring.

    Raises
    ------
    InputError
        A target 90 deg or more from the centre (no gnomonic projection).
    """
    xi, eta, cos_c = tangent_plane(radec, center)
    if (cos_c <= 0).any():
        k = int(np.argmax(cos_c <= 0))
        raise InputError(f"row {k}: 90 deg or more from the field centre: no projection")
    sp, cp = nm.sincos(np.array([position_angle * _DEG]))
    scale = plate_scale * ARCSEC_PER_RAD
    u = scale * (xi * cp - eta * sp)
    v = scale * (xi * sp + eta * cp)
    u, v = _distort(u, v, tuple(distortion))
    return np.stack([u, v], axis=1)


def check_center(center, position_angle) -> tuple[tuple[float, float], float]:
    """``--center RA DEC`` and ``--position-angle``: finite, ``|dec| <= 90``."""
    if center is None or len(center) != 2:
        raise InputError(f"--center: expected RA DEC in degrees, got {center!r}")
    ra, dec = (float(v) for v in center)
    if not (math.isfinite(ra) and math.isfinite(dec) and abs(dec) <= 90):
        raise InputError(f"--center: RA, Dec must be finite with |Dec| <= 90, got {ra:g} {dec:g}")
    if not math.isfinite(float(position_angle)):
        raise InputError(f"--position-angle: must be finite, got {position_angle!r}")
    return (ra, dec), float(position_angle)


def project_catalog(catalog: Catalog, layout, center, position_angle: float = 0.0) -> Catalog:
    """An RA/Dec catalog on ``layout``'s focal plane (``layout.plate_scale``, ``distortion``).

    Raises
    ------
    CatalogError
        The catalog is in x, y already, or a row is 90 deg or more from the centre
        (named by file and line).
    InputError
        The layout has no ``plate_scale``, or the centre is invalid.
    """
    if catalog.radec is None:
        raise CatalogError("--center: the catalog is in focal-plane x, y (mm), not RA/Dec")
    if layout.plate_scale is None:
        raise InputError(
            f"layout {layout.name or '?'}: no plate_scale (mm/arcsec) to project an RA/Dec catalog"
        )
    center, position_angle = check_center(center, position_angle)
    _, _, cos_c = tangent_plane(catalog.radec, center)
    if (cos_c <= 0).any():
        raise catalog.error(int(np.argmax(cos_c <= 0)), "ra, dec: 90 deg or more from --center")
    xy = project(catalog.radec, center, position_angle, layout.plate_scale, layout.distortion)
    return catalog.with_xy(xy)


def deproject(xy, center, position_angle: float, plate_scale: float, distortion=()) -> np.ndarray:
    """RA/Dec (deg) of focal-plane points (mm): the inverse of :func:`project`.

    The distortion is undone by Newton steps on the radius (to 1e-12 mm). For mock
    catalogs on the sky (tests, the survey example).
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    r_out = nm.hypot(xy[:, 0], xy[:, 1])
    r = r_out.copy()
    dist = tuple(distortion)
    for _ in range(50 if dist else 0):
        r2, power = r * r, np.ones_like(r)
        f, df = r - r_out, np.ones_like(r)
        for i, k in enumerate(dist):
            power = power * r2
            f, df = f + k * power * r, df + (2 * i + 3) * k * power
        step = f / df
        r = r - step
        if np.all(np.abs(step) < 1e-13):
            break
    shrink = np.divide(r, r_out, out=np.ones_like(r), where=r_out > 0)
    u, v = xy[:, 0] * shrink, xy[:, 1] * shrink
    sp, cp = nm.sincos(np.array([position_angle * _DEG]))
    scale = plate_scale * ARCSEC_PER_RAD
    xi = (u * cp + v * sp) / scale
    eta = (-u * sp + v * cp) / scale
    rho = nm.hypot(xi, eta)
    c = nm.arctan2(rho, np.ones_like(rho))
    sc, cc = nm.sincos(c)
    s0, c0 = nm.sincos(np.array([center[1] * _DEG]))
    ratio = np.divide(eta * sc, rho, out=np.zeros_like(rho), where=rho > 0)
    sin_dec = cc * s0 + ratio * c0
    dec = nm.arctan2(sin_dec, np.sqrt(np.maximum(0.0, 1 - sin_dec * sin_dec)))
    ra = center[0] + nm.arctan2(xi * sc, rho * c0 * cc - eta * s0 * sc) / _DEG
    ra = np.where(rho > 0, ra, center[0])
    return np.stack([np.mod(ra, 360.0), dec / _DEG], axis=1)
