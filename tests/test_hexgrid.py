"""Hex generator and presets."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.spatial import cKDTree

from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import GEOMETRIES, HexSpec, generate_hex, preset_layout
from astrobot_mnf.layout.hexgrid import hex_sites


@pytest.mark.parametrize("rings", [0, 1, 2, 5, 13])
def test_ring_counts(rings):
    assert len(hex_sites(rings)) == 3 * rings * (rings + 1) + 1


def test_pitch_is_nearest_neighbour_distance():
    lay = generate_hex(HexSpec(GEOMETRIES["moons"], 25.0, rings=4, rotation=17.0))
    d, _ = cKDTree(lay.arrays.base).query(lay.arrays.base, k=2)
    np.testing.assert_allclose(d[:, 1], 25.0)


def test_fiducials_replace_sites_and_outer_ring():
    lay = generate_hex(
        HexSpec(
            GEOMETRIES["sdss-v"],
            22.4,
            rings=6,
            fiducial_every=3,
            outer_fiducials=2,
            fiducial_sites=((1, 0),),
        )
    )
    n_sites = 3 * 6 * 7 + 1
    inner_fid = len(lay.obstacles) - 42 // 2
    assert lay.n_robots + inner_fid == n_sites
    assert (1, 0) not in {tuple(map(int, r.hole[1:].split("r"))) for r in lay.robots}


def test_diameter_and_clip_and_sector():
    spec = HexSpec(GEOMETRIES["desi"], 10.4, diameter=200.0, sector=(0.0, 36.0))
    lay = generate_hex(spec)
    xy = lay.arrays.base
    assert np.all(np.hypot(*xy.T) <= 100.0 + 1e-9)
    ang = np.degrees(np.arctan2(xy[:, 1], xy[:, 0]))
    assert np.all((ang >= -1e-9) & (ang < 36.0))


def test_preset_sizes():
    sizes = {
        n: preset_layout(n).n_robots
        for n in ("demo-19", "sdss-v-like", "moons-like", "desi-petal-like", "desi-5000")
    }
    assert sizes["demo-19"] == 19
    assert 450 <= sizes["sdss-v-like"] <= 550
    assert 950 <= sizes["moons-like"] <= 1100
    assert 450 <= sizes["desi-petal-like"] <= 550
    assert 4500 <= sizes["desi-5000"] <= 5500


def test_5000_grid_is_fast():
    t0 = time.perf_counter()
    lay = preset_layout("desi-5000")
    # generous bound: the acceptance is "a few seconds at most"
    assert time.perf_counter() - t0 < 10.0 and lay.n_robots > 4500


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"rings": -1}, "rings"),
        ({"rings": 2, "diameter": 10.0}, "rings/diameter"),
        ({}, "rings/diameter"),
        ({"rings": 2, "pitch": 5.0}, "pitch"),
        ({"rings": 2, "fiducial_every": -2}, "fiducial_every"),
        ({"diameter": float("nan")}, "diameter"),
    ],
)
def test_bad_hex_spec(kwargs, field):
    kw = {"pitch": 22.4, **kwargs}
    with pytest.raises(InputError, match=field):
        HexSpec(GEOMETRIES["sdss-v"], **kw)
