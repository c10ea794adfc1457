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
