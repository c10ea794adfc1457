"""Issue 26 items 6, 7 and 14: bounded layouts and input files, pathological text.

Every case ends in one line on stderr and exit 2 (or an ``InputError``), fast and
without reading what a device or a huge file would give.
"""

from __future__ import annotations

import gc
import json
import math
import os
import time
import tracemalloc

import numpy as np
import pytest

from astrobot_mnf import csvfile
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.hexgrid import GEOMETRIES, MAX_RINGS, PITCHES, HexSpec
from astrobot_mnf.validation import (
    MAX_INPUT_BYTES,
    numbers_above,
    parse_json,
    read_bytes,
    read_text,
)
from tests.hardening_support import assert_one_line_error, cli

# --- item 6: --diameter is bounded like --rings ---------------------------------


@pytest.mark.parametrize("diameter", [1e6, 1e5, 1e300])
def test_huge_diameter_is_refused_at_once(diameter, tmp_path, capsys):
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, "layout", "hex", "--diameter", diameter, "-o", tmp_path / "h.json")
    assert_one_line_error(rc, err, "diameter", f"at most {MAX_RINGS}", "mm at this pitch")
    assert time.perf_counter() - t0 < 1.0
    assert not (tmp_path / "h.json").exists()


def test_diameter_bound_matches_rings_bound():
    geom, pitch = GEOMETRIES["sdss-v"], PITCHES["sdss-v"]
    largest = 2 * (MAX_RINGS - 1) * pitch * math.sqrt(3) / 2
    assert HexSpec(geom, pitch, diameter=math.floor(largest)).grid_rings <= MAX_RINGS
    with pytest.raises(InputError, match="diameter"):
        HexSpec(geom, pitch, diameter=largest + 1)
    with pytest.raises(InputError, match=f"rings: at most {MAX_RINGS}"):
        HexSpec(geom, pitch, rings=MAX_RINGS + 1)
    # a tiny pitch (with tiny arms) needs many rings for a small diameter
    tiny = geom.__class__(alpha_len=1e-3, beta_len=1e-3, beta_collision=(0.0, 1e-3, 1e-4))
    with pytest.raises(InputError, match="diameter"):
        HexSpec(tiny, 2e-3, diameter=10.0)


# --- item 7: every file read is bounded -----------------------------------------


def _fifo(tmp_path):
    path = tmp_path / "pipe.json"
    os.mkfifo(path)
    return path


def _sparse(tmp_path, suffix=".json"):
    path = tmp_path / f"huge{suffix}"
    with open(path, "wb") as f:
        f.truncate(MAX_INPUT_BYTES + 1)  # sparse: no disk used
    return path


@pytest.mark.parametrize("source", ["/dev/zero", "/dev/urandom", "fifo", "sparse"])
@pytest.mark.parametrize("command", ["layout", "targets", "catalog"])
def test_devices_pipes_and_huge_files_are_refused(source, command, tmp_path, capsys):
    path = {"fifo": _fifo, "sparse": _sparse}.get(source, lambda _: source)(tmp_path)
    argv = {
        "layout": ("layout", "info", path, "--no-coverage"),
        "targets": ("targets", "check", "demo-19", path),
        "catalog": ("assign", "demo-19", path, "-o", tmp_path / "out.json"),
    }[command]
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, *argv)
    why = "limit" if source == "sparse" else "not a regular file"
    assert_one_line_error(rc, err, str(path), why)
    assert time.perf_counter() - t0 < 1.0


def test_a_growing_or_sizeless_file_is_cut_at_the_limit():
    # /proc files report size 0: read in chunks, refused once past the limit
    assert read_bytes("/proc/self/status").startswith(b"Name:")
    with pytest.raises(InputError, match="limit"):
        read_bytes("/proc/self/status", limit=10)


def test_refusal_reads_nothing(tmp_path):
    huge = _sparse(tmp_path, ".csv")
    tracemalloc.start()
    try:
        for path in ("/dev/zero", huge, _fifo(tmp_path)):
            with pytest.raises(InputError):
                csvfile.read(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2**20


def test_limit_fits_a_large_catalog():
    # 1 000 000 catalog rows are about 95 MiB of JSON (see validation.MAX_INPUT_BYTES)
    assert MAX_INPUT_BYTES >= 2 * 100 * 2**20


def test_line_ends_read_as_text_mode(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"a,b\r\n1,2\r3,4\n")
    assert read_text(path) == "a,b\n1,2\n3,4\n"


# --- item 14: pathological but well-formed text ---------------------------------


def test_deeply_nested_json_is_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    for argv in (("layout", "info", deep), ("targets", "check", "demo-19", deep)):
        rc, _, err = cli(capsys, *argv)
        assert_one_line_error(rc, err, "nested deeper")
    with pytest.raises(InputError, match="nested deeper"):
        parse_json('{"a":' * 50_000 + "1" + "}" * 50_000, "x")


def test_no_garbage_collection_at_the_parsers_deepest_recursion(monkeypatch):
    """A collection while the parser is nested deepest would run other objects'
    finalizers with no stack left; their errors reached stderr beside the one-line
    message (seen once in a full test run). The parser runs with the collector off,
    and leaves it as it found it."""
    phases, inside = [], []
    loads = json.loads

    def parsing(*args, **kwargs):
        inside.append(True)
        try:
            return loads(*args, **kwargs)
        finally:
            inside.pop()

    def seen(phase, info):
        if inside:
            phases.append(phase)

    monkeypatch.setattr(json, "loads", parsing)

    threshold = gc.get_threshold()
    gc.callbacks.append(seen)
    gc.set_threshold(1)  # a collection at every allocation, were the collector on
    try:
        with pytest.raises(InputError, match="nested deeper"):
            parse_json("[" * 100_000 + "]" * 100_000, "x")
        assert parse_json("[[1], {}]", "x") == [[1], {}]
    finally:
        gc.set_threshold(*threshold)
        gc.callbacks.remove(seen)
    assert phases == [] and gc.isenabled()
    gc.disable()
    try:
        parse_json("[]", "x")
        assert not gc.isenabled()  # off stays off
    finally:
        gc.enable()


def test_very_long_csv_cell_is_one_line(tmp_path, capsys):
    long = tmp_path / "long.csv"
    long.write_text("robot,x,y\n0," + "1" * 200_000 + ",2\n")
    rc, _, err = cli(capsys, "targets", "check", "demo-19", long)
    assert_one_line_error(rc, err, "line 2", "longer than")
    cat = tmp_path / "cat.csv"
    cat.write_text("id,x,y\nt0," + "1" * 200_000 + ",1\n")
    rc, _, err = cli(capsys, "assign", "demo-19", cat, "-o", tmp_path / "a.json")
    assert_one_line_error(rc, err, "line 2", "longer than")


def _brute_conflicts(model, robot, g, usable, margin):
    """Every usable pair of candidates of two neighbouring robots, tested exactly."""
    from astrobot_mnf.assignment.conflicts import take

    idx = np.flatnonzero(usable)
    a, b = np.triu_indices(len(idx), 1)
    a, b = idx[a], idx[b]
    a, b = a[robot[a] != robot[b]], b[robot[a] != robot[b]]
    swap = robot[a] > robot[b]
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    rows = {(int(i), int(j)): r for r, (i, j) in enumerate(model.rr_pairs)}
    known = np.array([(int(robot[x]), int(robot[y])) in rows for x, y in zip(a, b, strict=True)])
    a, b = a[known], b[known]
    prow = np.array([rows[(int(robot[x]), int(robot[y]))] for x, y in zip(a, b, strict=True)])
    c, *_ = model.rr_eval(prow, take(g, a), take(g, b), gradients=False)
    hit = c < margin
    return {(int(min(x, y)), int(max(x, y))) for x, y in zip(a[hit], b[hit], strict=True)}


def test_candidate_conflicts_are_every_touching_pair_of_neighbours():
    from astrobot_mnf.assignment import random_catalog
    from astrobot_mnf.assignment.candidates import find_candidates
    from astrobot_mnf.assignment.conflicts import candidate_conflicts
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.layout import preset_layout

    model = CollisionModel(preset_layout("demo-19"))
    cands = find_candidates(model, random_catalog(model.layout, 150, seed=4))
    g = model.geometry(cands.robot, cands.angles)
    usable = np.ones(len(cands.robot), bool)
    usable[::7] = False
    got = candidate_conflicts(model, cands.robot, g, usable, 0.1)
    want = _brute_conflicts(model, cands.robot, g, usable, 0.1)
    assert len(want) > 50
    assert {tuple(map(int, p)) for p in got} == want


def test_a_catalog_denser_than_any_pointing_is_refused_quickly(tmp_path, capsys, monkeypatch):
    # a real limit would need a 20,000-target catalog on 19 robots (12.7 GB before the
    # bound); the same refusal is reached with a low bound on a small one
    import astrobot_mnf.assignment.conflicts as conflicts
    from astrobot_mnf.assignment import random_catalog, save_catalog
    from astrobot_mnf.layout import preset_layout

    monkeypatch.setattr(conflicts, "MAX_NEAR_PAIRS", 1000)
    save_catalog(random_catalog(preset_layout("demo-19"), 2000, seed=1), tmp_path / "c.csv")
    rc, _, err = cli(capsys, "assign", "demo-19", tmp_path / "c.csv", "-o", tmp_path / "o.csv")
    assert_one_line_error(rc, err, "more than 1,000 pairs of candidates", "thin it")
    assert not (tmp_path / "o.csv").exists()


@pytest.mark.parametrize(
    "values,bound,expect",
    [([2, 3.5], 1.0, (2.0, 3.5)), ([1e-3], 0.0, (1e-3,))],
)
def test_numbers_above_accepts_finite_numbers_past_the_bound(values, bound, expect):
    assert numbers_above("--x", values, bound) == expect


@pytest.mark.parametrize(
    "values,needle",
    [([1.0], "got 1.0"), ([float("nan")], "got nan"), (["2"], "got '2'"), ([True], "got True"),
     ([], "at least one")],
)  # fmt: skip
def test_numbers_above_names_the_option_and_the_bad_value(values, needle):
    with pytest.raises(InputError, match="--alphas") as err:
        numbers_above("--alphas", values, 1.0)
    assert needle in str(err.value)
