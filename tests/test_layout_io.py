"""Layout JSON: round trip, presets, and a dozen kinds of malformed input."""

from __future__ import annotations

import copy
import json
import math

import pytest

from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout import (
    bundled_layout_path,
    bundled_layouts,
    layout_from_dict,
    layout_to_dict,
    load_layout,
    preset_layout,
    save_layout,
)
from tests.conftest import REPO, run_cli


def test_bundled_layouts_present_and_valid():
    names = bundled_layouts()
    for name in ("demo-19", "sdss-v-like", "moons-like", "desi-petal-like"):
        assert name in names
        layout = load_layout(bundled_layout_path(name))
        assert layout.n_robots > 0


def test_bundled_files_match_generator():
    for name in ("demo-19", "sdss-v-like", "moons-like", "desi-petal-like"):
        on_disk = json.loads(bundled_layout_path(name).read_text())
        assert on_disk == layout_to_dict(preset_layout(name)), name


def test_round_trip(tmp_path, sdss_layout):
    path = tmp_path / "l.json"
    save_layout(sdss_layout, path)
    again = load_layout(path)
    assert again.n_robots == sdss_layout.n_robots
    assert len(again.obstacles) == len(sdss_layout.obstacles)
    assert layout_to_dict(again) == layout_to_dict(sdss_layout)


def test_per_robot_override(demo_layout):
    doc = layout_to_dict(demo_layout)
    doc["robots"][3]["beta_len"] = 14.0
    doc["robots"][4]["offline"] = True
    doc["robots"][4]["offline_angles"] = [90.0, 170.0]
    lay = layout_from_dict(doc)
    assert lay.robots[3].beta_len == 14.0
    assert lay.robots[0].beta_len == 15.0
    assert lay.robots[4].offline and lay.arrays.offline.sum() == 1


def test_defaults_are_read_once_and_overrides_stay_per_robot(demo_layout):
    # values from robot_defaults are parsed once and shared; a robot's own value is its own
    doc = layout_to_dict(demo_layout)
    doc["robots"][2]["beta_collision"] = {"start": 0.0, "end": 12.0, "radius": 1.5}
    doc["robots"][6]["fold"] = [10.0, 170.0]
    lay = layout_from_dict(doc)
    caps = [r.beta_collision for r in lay.robots]
    assert caps[2].end == 12.0 and caps[2].radius == 1.5
    assert all(c is caps[0] for k, c in enumerate(caps) if k != 2)
    assert lay.robots[6].fold == pytest.approx((math.radians(10.0), math.radians(170.0)))
    assert lay.robots[5].fold == lay.robots[7].fold != lay.robots[6].fold
    # a bad override is reported at the robot, after good defaults were shared
    doc["robots"][8]["beta_collision"] = {"start": 0.0, "end": -1.0, "radius": 1.5}
    with pytest.raises(LayoutError, match=r"\$\.robots\[8\]\.beta_collision\.end"):
        layout_from_dict(doc)


def test_schema_accepts_presets():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((REPO / "astrobot_mnf/schemas/layout-v1.schema.json").read_text())
    for name in bundled_layouts():
        jsonschema.validate(json.loads(bundled_layout_path(name).read_text()), schema)


def _doc(demo_layout):
    return copy.deepcopy(layout_to_dict(demo_layout))


def _mutations(base):
    def m(fn):
        d = copy.deepcopy(base)
        fn(d)
        return json.dumps(d)

    def set_(path, value):
        def fn(d):
            obj = d
            for key in path[:-1]:
                obj = obj[key]
            obj[path[-1]] = value

        return fn

    def delete(path):
        def fn(d):
            obj = d
            for key in path[:-1]:
                obj = obj[key]
            del obj[path[-1]]

        return fn

    def dup(d):
        d["robots"][2]["id"] = d["robots"][1]["id"]

    def overlap(d):
        d["robots"][2]["x"] = d["robots"][1]["x"] + 1.0
        d["robots"][2]["y"] = d["robots"][1]["y"]

    return {
        "missing field": (m(delete(["robots", 0, "x"])), "$.robots[0].x", "missing"),
        "missing robots": (m(delete(["robots"])), "$.robots", "missing"),
        "wrong type": (m(set_(["robots", 1, "y"], "ten")), "$.robots[1].y", "'ten'"),
        "wrong type list": (m(set_(["robots"], {"a": 1})), "$.robots", "expected a list"),
        "NaN": (m(set_(["robots", 2, "x"], float("nan"))), "NaN", "non-finite"),
        "duplicate id": (m(dup), "duplicate robot id", "robots[2]"),
        "unknown key": (
            m(set_(["robots", 0, "colour"], "red")),
            "$.robots[0].colour",
            "unknown key",
        ),
        "unknown top key": (m(set_(["extra"], 1)), "$.extra", "unknown key"),
        "negative arm": (
            m(set_(["robot_defaults", "alpha_len"], -7.4)),
            "$.robot_defaults.alpha_len",
            "-7.4",
        ),
        "negative override": (
            m(set_(["robots", 5, "beta_len"], -1)),
            "$.robots[5].beta_len",
            "> 0",
        ),
        "empty joint range": (
            m(set_(["robot_defaults", "beta_limits"], [90, 90])),
            "beta_limits",
            "empty joint range",
        ),
        "fold outside limits": (
            m(set_(["robot_defaults", "fold"], [0, 200])),
            "fold",
            "outside the joint limits",
        ),
        "overlapping bases": (m(overlap), "robots[2]", "overlaps"),
        "empty robot list": (m(set_(["robots"], [])), "$.robots", "empty"),
        "bad capsule": (
            m(set_(["robot_defaults", "beta_collision", "end"], -1.0)),
            "beta_collision.end",
            "must be > start",
        ),
        "wrong format": (m(set_(["format"], "kaiju")), "$.format", "kaiju"),
        "wrong version": (m(set_(["version"], 7)), "$.version", "7"),
        "bool as number": (m(set_(["robots", 0, "x"], True)), "$.robots[0].x", "True"),
        "not an object": ("[1, 2, 3]", "$", "expected a JSON object"),
        "not JSON": ("robots: 19\n", "not valid JSON", "line 1"),
        "empty file": ("", "empty file", ""),
        "truncated file": (m(lambda d: None)[:200], "not valid JSON", "line"),
    }


BAD = _mutations(layout_to_dict(preset_layout("demo-19")))


@pytest.mark.parametrize("kind", list(BAD))
def test_malformed_layout_rejected(kind, tmp_path):
    text, must1, must2 = BAD[kind]
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(LayoutError) as info:
        load_layout(path)
    msg = str(info.value)
    assert str(path) in msg
    assert must1 in msg and must2 in msg, msg
    assert "\n" not in msg


def test_missing_file(tmp_path):
    with pytest.raises(LayoutError, match="no such file"):
        load_layout(tmp_path / "nope.json")


@pytest.mark.parametrize(
    "kind",
    [
        "missing field",
        "NaN",
        "duplicate id",
        "not JSON",
        "empty file",
        "truncated file",
        "overlapping bases",
    ],
)
def test_malformed_layout_cli_exit_2(kind, tmp_path):
    text, must1, _ = BAD[kind]
    path = tmp_path / "bad.json"
    path.write_text(text)
    proc = run_cli("layout", "info", path, "--json")
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and must1 in lines[0]


def test_missing_file_cli_exit_2(tmp_path):
    proc = run_cli("layout", "info", tmp_path / "missing.json")
    assert proc.returncode == 2
    assert "no such file" in proc.stderr and "Traceback" not in proc.stderr


def test_binary_file(tmp_path):
    path = tmp_path / "layout.h5"
    path.write_bytes(b"\x89HDF\r\n\x1a\n\x00\x00\xff\xfe")
    with pytest.raises(LayoutError, match="not a UTF-8 text file"):
        load_layout(path)
    proc = run_cli("layout", "info", path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
