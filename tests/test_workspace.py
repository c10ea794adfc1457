"""Workspace geometry: patrol zones and coverage."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
import shapely

from astrobot_mnf.layout import GEOMETRIES, HexSpec, generate_hex, preset_layout
from astrobot_mnf.layout.workspace import coverage, patrol_zones


def test_annulus_area():
    lay = preset_layout("demo-19")
    zones = patrol_zones(lay)
    exact = math.pi * (22.4**2 - 7.6**2)
    assert shapely.area(zones[0]) == pytest.approx(exact, rel=2e-3)


def test_partial_alpha_zone_is_a_fraction():
    geom = replace(GEOMETRIES["sdss-v"], alpha_limits=(0.0, 180.0))
    lay = generate_hex(HexSpec(geom, 22.4, rings=0))
    full = math.pi * (22.4**2 - 7.6**2)
    area = shapely.area(patrol_zones(lay)[0])
    assert 0.5 * full < area < full


def test_single_robot_coverage():
    lay = generate_hex(HexSpec(GEOMETRIES["sdss-v"], 22.4, rings=0, clip_radius=22.4))
    cov = coverage(lay, samples_per_pitch=60)
    assert cov.fractions[1] == pytest.approx((22.4**2 - 7.6**2) / 44.8**2, abs=0.01)
    assert cov.fractions[2] == 0.0


def test_sdss_like_coverage_is_dense():
    cov = coverage(preset_layout("sdss-v-like"), samples_per_pitch=12)
    assert cov.fractions[1] > 0.99 and cov.fractions[2] > 0.85 and cov.fractions[3] > 0.5
    assert cov.fractions[1] >= cov.fractions[2] >= cov.fractions[3]
    assert 6 <= cov.overlap_neighbours_mean <= 12


def test_overlaps_by_robot_equal_the_scan_of_every_pair(monkeypatch):
    # the chunked, sorted grouping must give what one scan of all pairs per robot gives
    import numpy as np
    from scipy.spatial import cKDTree

    from astrobot_mnf import kinematics as kin
    from astrobot_mnf.layout import workspace

    monkeypatch.setattr(workspace, "_CHUNK", 7)  # many chunks on a small layout
    layout = preset_layout("sdss-v-like")
    zones = patrol_zones(layout)
    areas = shapely.area(zones)
    _, rmax = kin.patrol_radii(layout.arrays)
    pairs = cKDTree(layout.arrays.base).query_pairs(2 * rmax.max(), output_type="ndarray")
    nb, shared = workspace._overlaps(zones, pairs, areas)
    for i in (0, 100, 250, 486):
        mine = pairs[(pairs[:, 0] == i) | (pairs[:, 1] == i)]
        inter = shapely.intersection(zones[mine[:, 0]], zones[mine[:, 1]])
        inter = inter[shapely.area(inter) > 1e-9]
        assert nb[i] == len(inter)
        assert shared[i] == pytest.approx(shapely.area(shapely.union_all(inter)) / areas[i])
    assert np.all((shared >= 0) & (shared <= 1 + 1e-9))


def test_the_coverage_grid_is_capped(monkeypatch):
    from astrobot_mnf.layout import workspace

    layout = preset_layout("sdss-v-like")
    full = coverage(layout)
    monkeypatch.setattr(workspace, "MAX_SAMPLES", 20_000)  # instead of ~240,000 points
    coarse = coverage(layout)
    assert coarse.fractions[1] == pytest.approx(full.fractions[1], abs=0.02)
    assert coarse.overlap_fraction_mean == full.overlap_fraction_mean  # exact, unsampled
