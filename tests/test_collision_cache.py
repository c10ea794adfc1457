"""The one collision-model cache: keyed by layout and buffer, models held until evicted."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.collision.cache import MODELS, ModelCache
from astrobot_mnf.layout import GEOMETRIES, HexSpec, generate_hex, preset_layout


def _hex(rings: int):
    return generate_hex(HexSpec(GEOMETRIES["sdss-v"], 22.4, rings=rings))


def test_each_layout_and_buffer_has_its_own_model():
    cache = ModelCache()
    small, demo = _hex(1), preset_layout("demo-19")
    a, b = cache.get(small), cache.get(demo)
    assert a.layout is small and b.layout is demo
    assert len(a.rr_pairs) < len(b.rr_pairs)  # built from each layout's own neighbours
    wide = cache.get(demo, 1.0)
    assert wide.buffer == 1.0 and b.buffer == 0.0
    np.testing.assert_array_equal(wide.radius[:, 1], b.radius[:, 1] + 1.0)  # beta capsules
    assert len(cache) == 3


def test_the_same_layout_gives_the_same_model_even_when_read_twice():
    cache = ModelCache()
    first = preset_layout("demo-19")
    again = preset_layout("demo-19")  # an equal layout, another object
    assert again is not first
    model = cache.get(first)
    assert cache.get(first) is model and cache.get(again) is model
    assert len(cache) == 1


def test_the_least_recently_used_model_is_evicted_and_rebuilt():
    cache = ModelCache(size=2)
    one, two, three = _hex(1), _hex(2), _hex(3)
    m1, m2 = cache.get(one), cache.get(two)
    assert cache.get(one) is m1  # a hit makes `one` the most recent
    cache.get(three)  # evicts `two`
    assert cache.get(one) is m1
    rebuilt = cache.get(two)
    assert rebuilt is not m2 and rebuilt.layout is two
    np.testing.assert_array_equal(rebuilt.rr_pairs, m2.rr_pairs)
    assert len(cache) == 2


def test_models_are_held_until_evicted():
    cache = ModelCache(size=1)
    ref = weakref.ref(cache.get(_hex(1)))  # neither model nor layout kept here
    gc.collect()
    assert ref() is not None  # held by the cache alone
    cache.get(_hex(2))
    gc.collect()
    assert ref() is None  # evicted: let go


def test_the_api_uses_the_package_cache():
    layout = _hex(1)
    model = am.collision_model(layout, 0.5)
    assert MODELS.get(layout, 0.5) is model and model.buffer == 0.5


def test_size_must_be_positive():
    with pytest.raises(ValueError, match="size"):
        ModelCache(0)
