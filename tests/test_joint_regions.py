"""Forbidden joint regions: format, validation, guard, planning around, verify, targets, wok."""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.assignment.candidates import find_candidates
from astrobot_mnf.assignment.catalog import Catalog
from astrobot_mnf.collision import verify
from astrobot_mnf.collision.pairs import ClearanceCache
from astrobot_mnf.coordination.guard import FALLBACKS, MotionGuard
from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout import (
    bundled_layout_path,
    layout_from_dict,
    layout_to_dict,
    load_layout,
    save_layout,
)
from astrobot_mnf.layout.importers import import_sdss_v
from astrobot_mnf.layout.importers.sdss_v import FIDUCIAL_WATCH
from astrobot_mnf.layout.model import JointRegion
from astrobot_mnf.targets import assign_targets, random_targets
from astrobot_mnf.targets.io import Targets, save_targets
from tests.conftest import REPO, run_cli

#: A square in (alpha, beta) across the straight way between robot 0's fold (0, 180)
#: and the target (120, 40) deg of the demo layout: the plain descent crosses it.
SQUARE_DEG = ((45.0, 100.0), (75.0, 100.0), (75.0, 125.0), (45.0, 125.0))
TARGET_DEG = (120.0, 40.0)


def _region(vertices_deg) -> JointRegion:
    return JointRegion(polygon=tuple((math.radians(a), math.radians(b)) for a, b in vertices_deg))


def _with_regions(layout, regions_of: dict):
    robots = tuple(
        dataclasses.replace(r, forbidden=regions_of[k]) if k in regions_of else r
        for k, r in enumerate(layout.robots)
    )
    return dataclasses.replace(layout, robots=robots)


@pytest.fixture(scope="module")
def square_layout(demo_layout):
    return _with_regions(demo_layout, {0: (_region(SQUARE_DEG),)})


def _angle_targets(ids, angles_deg) -> Targets:
    ang = np.radians(np.asarray(angles_deg, dtype=float).reshape(-1, 2))
    return Targets(robot_ids=np.asarray(ids), xy=np.full(ang.shape, np.nan), angles=ang)


# -- the format -------------------------------------------------------------------------
def test_round_trip_keeps_polygons_and_half_planes(demo_layout, tmp_path):
    half = JointRegion(half_planes=((1.3085, 1.0, math.radians(41.2853)), (0.0, -1.0, 0.0)))
    lay = _with_regions(demo_layout, {2: (_region(SQUARE_DEG), half), 5: (half,)})
    doc = layout_to_dict(lay)
    assert doc["robots"][2]["forbidden"][1] == {
        "half_planes": [[1.3085, 1.0, 41.2853], [0.0, -1.0, 0.0]]
    }
    assert doc["robots"][2]["forbidden"][0]["polygon"][1] == [75.0, 100.0]
    assert "forbidden" not in doc["robots"][0]  # robots without regions carry no key
    again = layout_from_dict(json.loads(json.dumps(doc)))
    assert again == lay
    save_layout(lay, tmp_path / "l.json")
    assert load_layout(tmp_path / "l.json") == lay
    table = again.joint_regions
    assert table.robot.tolist() == [2, 2, 5] and table.number.tolist() == [0, 1, 0]
    assert table.has.sum() == 2 and len(demo_layout.joint_regions) == 0


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("x", r"robots\[1\]\.forbidden: expected a list"),
        ([{"circle": [1, 2]}], r"robots\[1\]\.forbidden\[0\]: expected"),
        ([{"polygon": [[0, 0], [1, 0]]}], r"forbidden\[0\]\.polygon: needs at least 3"),
        ([{"polygon": [[0, 0], [9, 0], [0, 9], [9, 9]]}], r"forbidden\[0\]\.polygon: not a strict"),
        ([{"polygon": [[0, 0], [9, 0], [0]]}], r"forbidden\[0\]\.polygon: each row"),
        ([{"half_planes": [[1, 1e999, 2]]}], r"forbidden\[0\]\.half_planes: must be finite"),
        ([{"half_planes": [[0, 0, 2]]}], r"forbidden\[0\]\.half_planes: a row has a = b = 0"),
        ([{"half_planes": [[1, "b", 2]]}], r"forbidden\[0\]\.half_planes: expected numbers"),
        ([{"half_planes": []}], r"forbidden\[0\]\.half_planes: expected a non-empty"),
        # the fold (0, 180) deg inside: beta > 170 is forbidden
        ([{"half_planes": [[0, -1, -170]]}], r"robots\[1\]\.forbidden: fold \(0, 180\) deg lies"),
    ],
)
def test_bad_regions_are_refused_naming_robot_and_field(demo_layout, value, match):
    doc = copy.deepcopy(layout_to_dict(demo_layout))
    doc["robots"][1]["forbidden"] = value
    with pytest.raises(LayoutError, match=match):
        layout_from_dict(doc)


def test_a_pentagram_is_not_convex():
    star = [(math.cos(t), math.sin(t)) for t in np.arange(5) * 4 * math.pi / 5]
    with pytest.raises(LayoutError, match="not a strictly convex"):
        JointRegion(polygon=tuple(star))


# -- the guard and the planner ------------------------------------------------------------
@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_no_guarded_move_enters_a_region(demo_layout, monkeypatch, kernel):
    monkeypatch.setenv("ASTROBOT_MNF_KERNEL", kernel)
    diamond = _region(((45.0, 112.0), (60.0, 97.0), (75.0, 112.0), (60.0, 127.0)))
    lay = _with_regions(demo_layout, {0: (diamond,), 1: (_region(SQUARE_DEG),)})
    model = am.collision_model(lay, 0.0)
    cache = ClearanceCache(model)
    guard = MotionGuard(model, cache)
    table = lay.joint_regions
    rng = np.random.default_rng(5)
    moving = np.zeros(model.n_robots, bool)
    moving[:2] = True
    shortened = careful_safe = 0
    for _ in range(300):
        q_old = model.arrays.fold.copy()
        q_old[:2] = np.radians(rng.uniform((30, 85), (90, 140), (2, 2)))
        if table.inside(q_old).any():
            continue
        cache.refresh(q_old)
        q_prop = q_old.copy()
        q_prop[:2] += np.radians(rng.uniform(-6, 6, (2, 2)))
        q_new, _ = guard(q_old, q_prop, moving)
        assert not np.isfinite(table.entry(q_old, q_new)).any()  # what the guard executes
        shortened += bool((q_new != q_prop).any())
        # a careful robot's clipped move is safe for every fallback the guard may pick
        step = guard.regions.clip(q_old, q_prop, moving, np.ones(model.n_robots, bool)) - q_old
        for fb in FALLBACKS:
            assert not np.isfinite(table.entry(q_old, q_old + fb * step)).any()
        careful_safe += 1
    assert shortened > 20 and careful_safe > 100  # the test did put moves across them
    guard = MotionGuard(model, lambda *rows: None)
    moving[1] = False
    # a robot placed inside (a start this planner did not make) is free to leave
    q_old = model.arrays.fold.copy()
    q_old[0] = np.radians((60.0, 110.0))
    q_prop = q_old.copy()
    q_prop[0] += np.radians((0.0, -2.0))
    np.testing.assert_array_equal(guard.regions.clip(q_old, q_prop, moving), q_prop)
    # robots without regions: no limit at all (the goldens hold those plans bit for bit)
    plain = am.collision_model(am.load_layout("demo-19"), 0.0)
    assert MotionGuard(plain, lambda *rows: None).regions is None


def test_a_beta_only_fallback_into_a_slanted_face_is_caught(demo_layout):
    # below the diamond's lower-right face (beta = alpha + 37 deg): a move along the face
    # stays out, its beta-only part (the guard's fallback (0, 1)) would go in
    diamond = _region(((45.0, 112.0), (60.0, 97.0), (75.0, 112.0), (60.0, 127.0)))
    lay = _with_regions(demo_layout, {0: (diamond,)})
    model = am.collision_model(lay, 0.0)
    guard = MotionGuard(model, ClearanceCache(model))
    beta_only = 3
    assert tuple(FALLBACKS[beta_only]) == (0.0, 1.0)
    picks = []

    def step(q_old, q_prop, moving):  # a guard that always falls back to beta only
        picks.append(q_prop.copy())
        return q_old + FALLBACKS[beta_only] * (q_prop - q_old), np.full(len(q_old), beta_only)

    guard._step = step
    q_old = model.arrays.fold.copy()
    q_old[0] = np.radians((70.0, 104.0))
    q_prop = q_old.copy()
    q_prop[0] = np.radians((74.0, 108.0))
    moving = np.zeros(model.n_robots, bool)
    moving[0] = True
    q_new, _ = guard(q_old, q_prop, moving)
    assert len(picks) == 2  # along the face first, then careful
    np.testing.assert_array_equal(picks[0], q_prop)
    assert not np.isfinite(lay.joint_regions.entry(q_old, q_new)).any()
    assert np.degrees(q_new[0, 1]) == pytest.approx(107.0, abs=1e-3)  # up to the face


def test_plain_descent_crosses_the_region_and_verify_says_so(demo_layout, square_layout):
    plain = am.plan(demo_layout, _angle_targets([0], TARGET_DEG))
    assert plain.completeness == 1.0
    rep = verify(am.collision_model(square_layout, plain.config.buffer_mm), plain.paths)
    assert not rep.ok and rep.n_collisions == 1
    hit = rep.collisions[0]
    assert (hit.kind, hit.robot, hit.other, hit.clearance) == ("joint-region", 0, 0, 0.0)
    assert hit.step <= hit.time < hit.step + 1
    # the reported time is where the segment meets the square's boundary
    seg = plain.paths[hit.step : hit.step + 2]
    at = seg[0] + (hit.time - hit.step) * (seg[1] - seg[0])
    assert square_layout.joint_regions.depth(at)[0] == pytest.approx(0.0, abs=1e-9)


#: Regions with slanted faces, across the same way (the beta-only or alpha-only part of
#: a move along such a face points into the region).
SLANTED_DEG = {
    "diamond": ((45.0, 112.0), (60.0, 97.0), (75.0, 112.0), (60.0, 127.0)),
    "triangle": ((40.0, 100.0), (80.0, 95.0), (70.0, 130.0)),
}


def test_the_plan_goes_around_the_region(square_layout):
    res = am.plan(square_layout, _angle_targets([0], TARGET_DEG))
    assert res.completeness == 1.0
    assert res.verification["ok"] and res.verification["n_collisions"] == 0
    table = square_layout.joint_regions
    assert not table.inside(res.paths).any()
    assert not np.isfinite(table.entry(res.paths[:-1], res.paths[1:])).any()
    # it went around: below the square's bottom face (beta < 100) while alpha passed 45..75
    path = np.degrees(res.paths[:, 0])
    under = (path[:, 0] > 45) & (path[:, 0] < 75)
    assert under.any() and (path[under, 1] < 100).all()


@pytest.mark.parametrize("shape", sorted(SLANTED_DEG))
def test_the_plan_goes_around_slanted_faces(demo_layout, shape):
    lay = _with_regions(demo_layout, {0: (_region(SLANTED_DEG[shape]),)})
    targets = _angle_targets([0], TARGET_DEG)
    model = am.collision_model(lay, am.RunConfig().buffer_mm)
    crossed = verify(model, am.plan(demo_layout, targets).paths).collisions
    assert [c.kind for c in crossed] == ["joint-region"]  # the plain way crosses it
    res = am.plan(lay, targets)
    assert res.completeness == 1.0 and res.verification["ok"]
    assert not np.isfinite(lay.joint_regions.entry(res.paths[:-1], res.paths[1:])).any()


def test_the_plan_equals_the_numpy_reference(square_layout, monkeypatch):
    targets = _angle_targets([0], TARGET_DEG)
    fast = am.plan(square_layout, targets)
    monkeypatch.setenv("ASTROBOT_MNF_KERNEL", "numpy")
    ref = am.plan(square_layout, targets)
    np.testing.assert_array_equal(fast.paths, ref.paths)


def test_exported_trajectories_stay_out(square_layout):
    from astrobot_mnf.trajectories.build import build_trajectories

    res = am.plan(square_layout, _angle_targets([0], TARGET_DEG))
    traj = build_trajectories(res)
    assert traj.report["verified"] and traj.report["collisions"] == 0


def test_verify_flags_a_segment_through_a_region(square_layout):
    model = am.collision_model(square_layout, 0.0)
    path = np.repeat(model.arrays.fold[None], 3, axis=0)
    path[1, 0] = np.radians((30.0, 110.0))
    path[2, 0] = np.radians((90.0, 110.0))  # straight through the square: enters at 1/4

    def regions(p):  # (the arm also meets a neighbour on the way: only regions here)
        return [(c.step, c.time) for c in verify(model, p).collisions if c.kind == "joint-region"]

    assert regions(path) == [(1, pytest.approx(1.25))]
    path[2, 0] = np.radians((30.0, 130.0))
    assert regions(path) == []
    assert regions(path[1:2]) == []  # one sample, outside
    inside = path[1:2].copy()
    inside[0, 0] = np.radians((60.0, 110.0))
    assert regions(inside) == [(0, 0.0)]


# -- targets and assignment ---------------------------------------------------------------
def test_targets_inside_a_region_are_rejected(square_layout, tmp_path):
    model = am.collision_model(square_layout, 0.0)
    a = assign_targets(model, _angle_targets([0, 1], [(60.0, 110.0), (60.0, 110.0)]))
    assert a.has_target.tolist()[:2] == [False, True]
    assert [(p.robot, p.reason) for p in a.problems] == [(0, "forbidden_region")]
    # an x/y target whose inverse kinematics lands in the square
    xy = am.collision_model(square_layout, 0.0)
    from astrobot_mnf import kinematics as kin

    q = model.arrays.fold.copy()
    q[0] = np.radians((60.0, 110.0))
    fiber = kin.fiber(xy.arrays, q)[:1]
    a = assign_targets(model, Targets(np.array([0]), fiber, np.full((1, 2), np.nan)))
    assert [p.reason for p in a.problems] == ["forbidden_region"]
    lay_path, tgt_path = tmp_path / "l.json", tmp_path / "t.json"
    save_layout(square_layout, lay_path)
    save_targets(_angle_targets([0], [(60.0, 110.0)]), tgt_path)
    proc = run_cli("targets", "check", lay_path, tgt_path)
    assert proc.returncode == 0 and "robot 0: forbidden_region (region 0" in proc.stdout


def test_random_targets_and_candidates_avoid_regions(demo_layout):
    # a region covering most of robot 0's joint space: beta < 170 deg for alpha < 300 deg
    big = _region(((-60.0, -60.0), (300.0, -60.0), (300.0, 170.0), (-60.0, 170.0)))
    lay = _with_regions(demo_layout, {0: (big,)})
    model = am.collision_model(lay, 0.0)
    for seed in range(5):
        t = random_targets(model, seed)
        a = assign_targets(model, t)
        assert not lay.joint_regions.inside(a.angles).any()
        assert 0 not in t.robot_ids.tolist() or a.has_target[0]
    base = demo_layout.arrays.base[0]
    xy = base + np.random.default_rng(1).uniform(-25, 25, (300, 2))
    cat = Catalog.from_arrays(np.arange(300), xy)
    plain = find_candidates(am.collision_model(demo_layout, 0.0), cat)
    c = find_candidates(model, cat)
    assert (plain.robot == 0).sum() > 50
    assert (c.robot == 0).sum() < (plain.robot == 0).sum() / 2
    assert ((c.robot != 0).sum()) == (plain.robot != 0).sum()
    assert not lay.joint_regions.inside_rows(c.robot, c.angles).any()
    assert lay.joint_regions.inside_rows(plain.robot, plain.angles).any()


# -- the SDSS-V wok: kaiju's fiducial watch ------------------------------------------------
#: The holes kaiju 1.4.1 tags ``fiducialWatch``: recorded by running the tagging loop of
#: its ``RobotGrid._load_from_tables`` (python/kaiju/robotGrid.py, with pandas) on the
#: bundled tables (tests/data/sdss-kaiju-1.4.1) and keeping the holes of the positioner
#: table; its 42nd tag, R+7C0, is no robot hole.
KAIJU_WATCHED = (
    "R+11C12 R+11C2 R+11C5 R+11C9 R+13C6 R+1C10 R+1C14 R+1C18 R+1C2 R+1C22 R+1C6 R+3C10 "
    "R+3C12 R+4C19 R+4C2 R+5C16 R+5C4 R+7C12 R+7C18 R+7C6 R+8C15 R+8C2 R+9C8 R-11C7 R-1C11 "
    "R-1C13 R-2C20 R-2C3 R-3C17 R-3C5 R-5C1 R-5C13 R-5C19 R-5C7 R-6C16 R-6C3 R-7C9 R-9C10 "
    "R-9C13 R-9C3 R-9C6"
).split()


def test_wok_import_tags_the_robots_kaiju_tags():
    kaiju = REPO / "tests/data/sdss-kaiju-1.4.1"
    tables = [kaiju / f for f in ("positionerTable.csv", "wokCoords.csv", "fiducialCoords.csv")]
    wok = import_sdss_v(*tables)
    tagged = sorted(r.hole for r in wok.robots if r.forbidden)
    assert tagged == sorted(KAIJU_WATCHED)
    assert all(r.forbidden == (FIDUCIAL_WATCH,) for r in wok.robots if r.forbidden)
    assert not any(r.forbidden for r in import_sdss_v(*tables, fiducial_watch=False).robots)
    bundled = load_layout(bundled_layout_path("sdss-v-wok"))
    assert sorted(r.hole for r in bundled.robots if r.forbidden) == tagged
    # kaiju's rule, beta < 41.2853 - 1.3085 alpha (deg), on both sides of the line
    region = FIDUCIAL_WATCH
    for alpha, beta in [(0.0, 41.0), (10.0, 28.0), (31.0, 0.5)]:
        assert region.contains(math.radians(alpha), math.radians(beta))
    for alpha, beta in [(0.0, 41.5), (10.0, 28.5), (32.0, 0.0), (0.0, 180.0)]:
        assert not region.contains(math.radians(alpha), math.radians(beta))
