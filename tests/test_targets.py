"""Targets: files, validation report, random fields."""

from __future__ import annotations

import json

import numpy as np
import pytest

from astrobot_mnf import kinematics as kin
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.errors import InputError, TargetsError
from astrobot_mnf.layout import GEOMETRIES, HexSpec, generate_hex, preset_layout
from astrobot_mnf.targets import (
    Targets,
    assign_targets,
    load_targets,
    parse_csv,
    random_targets,
    save_targets,
)
from tests.conftest import run_cli


@pytest.fixture(scope="module")
def model():
    return CollisionModel(preset_layout("demo-19"))


def test_random_field_is_deterministic_and_collision_free(model):
    a = random_targets(model, 7)
    b = random_targets(model, 7)
    c = random_targets(model, 8)
    np.testing.assert_array_equal(a.xy, b.xy)
    assert not np.array_equal(a.xy, c.xy)
    asg = assign_targets(model, a)
    assert asg.n_targets == len(a) == 19 and not asg.problems
    assert not robots_in_collision(model, asg.angles).any()
    np.testing.assert_allclose(kin.fiber(model.arrays, asg.angles), a.xy, atol=1e-9)


def test_random_field_uniform_over_area():
    # robots 100 mm apart never collide, so the draw is exactly area-uniform
    lay = generate_hex(HexSpec(GEOMETRIES["sdss-v"], 100.0, rings=4))
    m = CollisionModel(lay)
    t = random_targets(m, 0)
    idx = [lay.index_of(i) for i in t.robot_ids]
    r = np.linalg.norm(t.xy - lay.arrays.base[idx], axis=1)
    # area-uniform on the annulus 7.6..22.4: P(r < x) = (x^2 - 7.6^2) / (22.4^2 - 7.6^2)
    median = np.sqrt((7.6**2 + 22.4**2) / 2)
    assert abs(np.mean(r < median) - 0.5) < 0.1


def test_round_trip_json_and_csv(model, tmp_path):
    t = random_targets(model, 1)
    for name in ("t.json", "t.csv"):
        save_targets(t, tmp_path / name)
        back = load_targets(tmp_path / name)
        np.testing.assert_array_equal(back.robot_ids, t.robot_ids)
        np.testing.assert_allclose(back.xy, t.xy, atol=1e-8)


def test_report_names_every_problem(model):
    arr = model.arrays
    fold = arr.fold
    good = kin.fiber(arr, np.array([[0.5, 2.8]] * 19))  # nearly folded: no contact
    xy = np.array(
        [
            good[0],  # robot 0 fine
            good[1],  # robot 1 fine
            arr.base[2] + [40.0, 0.0],  # robot 2 unreachable
            good[3],  # robot 3 duplicate below
            good[3],
            good[4],  # robot 999 unknown
        ]
    )
    ids = np.array([0, 1, 2, 3, 3, 999])
    t = Targets(robot_ids=ids, xy=xy, angles=np.full((6, 2), np.nan))
    t2 = Targets(
        robot_ids=np.array([5]),
        xy=np.full((1, 2), np.nan),
        angles=np.array([[0.0, np.radians(200.0)]]),
    )
    rep = assign_targets(model, t).report()
    reasons = {(p["robot"], p["reason"]) for p in rep["problems"]}
    assert {(2, "unreachable"), (3, "duplicate"), (999, "unknown_robot")} <= reasons
    assert rep["usable"] == 3
    rep2 = assign_targets(model, t2).report()
    assert rep2["problems"][0]["reason"] == "outside_limits"
    assert fold.shape == (19, 2)


def test_colliding_targets_dropped_with_reason(model):
    arr = model.arrays
    i, j = model.rr_pairs[0]
    # point both robots' fibers at the midpoint between their bases
    mid = (arr.base[i] + arr.base[j]) / 2
    t = Targets(robot_ids=arr.ids[[i, j]], xy=np.stack([mid, mid]), angles=np.full((2, 2), np.nan))
    asg = assign_targets(model, t)
    assert asg.n_targets == 1
    assert asg.problems[0].reason == "collides_robot"
    assert not robots_in_collision(model, asg.angles).any()


@pytest.mark.parametrize(
    "text, needle",
    [
        ("robot,x\n1,2\n", "y: expected a number"),
        ("robot,x,y,alpha\n1,2,3,4\n", "give either x and y"),
        ("robot,x,y\n1,abc,2\n", "not a number"),
        ("id,x,y\n1,2,3\n", "unknown column"),
        ("robot,x,y\n1.5,2,3\n", "not a number"),
        ("", "empty"),
    ],
)
def test_bad_csv(tmp_path, text, needle):
    p = tmp_path / "t.csv"
    p.write_text(text)
    with pytest.raises(TargetsError, match=needle):
        load_targets(p)


@pytest.mark.parametrize(
    "doc, needle",
    [
        (
            {"format": "astrobot-mnf-targets", "version": 1, "targets": [{"robot": 1}]},
            "give either",
        ),
        (
            {
                "format": "astrobot-mnf-targets",
                "version": 1,
                "targets": [{"robot": "a", "x": 1, "y": 2}],
            },
            "robot",
        ),
        ({"format": "nope", "version": 1, "targets": []}, "format"),
        (
            {
                "format": "astrobot-mnf-targets",
                "version": 1,
                "targets": [{"robot": 1, "x": 1, "y": 2, "z": 3}],
            },
            "z",
        ),
    ],
)
def test_bad_json(tmp_path, doc, needle):
    p = tmp_path / "t.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(TargetsError, match=needle):
        load_targets(p)


def test_csv_angles():
    t = parse_csv("# comment\nrobot,alpha,beta\n4,10,170\n")
    assert t.given_as_angles.all()
    np.testing.assert_allclose(np.degrees(t.angles[0]), [10, 170])


def test_bad_seed(model):
    with pytest.raises(InputError, match="seed"):
        random_targets(model, -1)
    with pytest.raises(InputError, match="fraction"):
        random_targets(model, 1, fraction=0.0)


def test_cli_random_and_check(tmp_path):
    out = tmp_path / "f.json"
    proc = run_cli("targets", "random", "demo-19", "--seed", "2", "-o", out)
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("targets", "check", "demo-19", out, "--json")
    assert proc.returncode == 0 and json.loads(proc.stdout)["usable"] == 19
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    proc = run_cli("targets", "check", "demo-19", bad)
    assert proc.returncode == 2 and "not valid JSON" in proc.stderr
    assert "Traceback" not in proc.stderr
