"""Static obstacles as capsules: discs, segments, and a shape added in one place."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision import pairs as P
from astrobot_mnf.collision.fcl_backend import fcl_clearances
from astrobot_mnf.collision.verify import verify
from astrobot_mnf.coordination import RunConfig, run_random_field
from astrobot_mnf.errors import LayoutError
from astrobot_mnf.kinematics import random_angles
from astrobot_mnf.layout import Obstacle, layout_from_dict, layout_to_dict, preset_layout
from astrobot_mnf.layout import obstacles as O
from tests.conftest import run_cli


def _with_segments(kinds=("gfa", "gfa")) -> CollisionModel:
    """demo-19 with two segment obstacles between robots and one disc."""
    lay = preset_layout("demo-19")
    obs = (
        Obstacle.segment(100, (-60.0, 30.0), (-30.0, 55.0), 2.0, kind=kinds[0]),
        Obstacle.segment(101, (40.0, -58.0), (62.0, -20.0), 1.5, kind=kinds[1]),
        Obstacle.disc(102, 0.0, 70.0, 2.0),
    )
    return CollisionModel(dataclasses.replace(lay, obstacles=lay.obstacles + obs))


@pytest.fixture(scope="module")
def seg_model():
    return _with_segments()


def test_obstacle_validation_names_the_field():
    with pytest.raises(LayoutError, match="radius: must be > 0"):
        Obstacle.disc(1, 0.0, 0.0, 0.0)
    with pytest.raises(LayoutError, match="shape: expected one of"):
        Obstacle(1, "blob", (("x", 0.0),))
    with pytest.raises(LayoutError, match="x2: missing"):
        Obstacle(1, "segment", (("x", 0.0), ("y", 0.0), ("radius", 1.0)))
    with pytest.raises(LayoutError, match="x2: not a parameter of a disc"):
        Obstacle(1, "disc", (("x", 0.0), ("y", 0.0), ("radius", 1.0), ("x2", 1.0)))
    with pytest.raises(LayoutError, match="y: must be finite"):
        Obstacle.disc(1, 0.0, float("nan"), 1.0)
    with pytest.raises(LayoutError, match="kind: expected a short lower-case word"):
        Obstacle.disc(1, 0.0, 0.0, 1.0, kind="Fiducial!")
    lay = preset_layout("demo-19")
    dup = (Obstacle.disc(5, 90.0, 0.0, 1.0), Obstacle.disc(5, -90.0, 0.0, 1.0))
    with pytest.raises(LayoutError, match="duplicate obstacle id 5"):
        dataclasses.replace(lay, obstacles=dup)
    with pytest.raises(LayoutError, match="base overlaps gfa 9"):
        dataclasses.replace(lay, obstacles=(Obstacle.segment(9, (-5.0, -1.0), (5.0, 1.0), 1.0),))


def test_layout_file_obstacles_and_the_older_fiducials_list():
    doc = layout_to_dict(_with_segments().layout)
    assert "fiducials" not in doc
    seg = next(e for e in doc["obstacles"] if e["id"] == 100)
    assert seg == {"id": 100, "kind": "gfa", "shape": "segment", "x": -60.0, "y": 30.0,
                   "x2": -30.0, "y2": 55.0, "radius": 2.0}  # fmt: skip
    assert layout_from_dict(doc).obstacles[-3:] == _with_segments().layout.obstacles[-3:]
    # files written before obstacles had shapes: a "fiducials" list of discs
    old = dict(doc, obstacles=[])
    old["fiducials"] = [{"id": 7, "x": 0.0, "y": 80.0, "radius": 1.5}]
    (o,) = layout_from_dict(old).obstacles
    assert (o.kind, o.shape, o.capsules) == ("fiducial", "disc", ((0.0, 80.0, 0.0, 80.0, 1.5),))
    bad = dict(doc, obstacles=[{"id": 3, "shape": "segment", "x": 0, "y": 80, "radius": 1}])
    with pytest.raises(LayoutError, match=r"\$\.obstacles\[0\]\.x2: missing"):
        layout_from_dict(bad)
    bad = dict(doc, obstacles=[{"id": 3, "x": 0, "y": 80, "radius": 1, "width": 2}])
    with pytest.raises(LayoutError, match=r"\$\.obstacles\[0\]\.width: unknown key"):
        layout_from_dict(bad)


def test_bad_obstacle_in_a_file_is_one_line_exit_2(tmp_path):
    doc = layout_to_dict(preset_layout("demo-19"))
    doc["obstacles"] = [{"id": 1, "shape": "segment", "x": 80, "y": 0, "x2": 90, "y2": 0,
                         "radius": -1}]  # fmt: skip
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    res = run_cli("layout", "info", str(path))
    assert res.returncode == 2
    assert "$.obstacles[0].radius: must be > 0" in res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_segment_obstacles_have_pairs_and_exact_distances(seg_model):
    m = seg_model
    long = m.obstacle_long[m.rf_pairs[:, 1]]
    assert long.any() and (~long).any()
    ang = random_angles(m.arrays, np.random.default_rng(3))
    c = m.clearances(ang)
    g = m.geometry(np.arange(m.n_robots), m.prepare(ang))
    for p in np.flatnonzero(long):
        i, f = m.rf_pairs[p]
        (x0, y0), (x1, y1) = m.obstacle_seg[f]
        # brute force: densely sampled points of both axes
        t = np.linspace(0.0, 1.0, 4001)[:, None]
        obst = np.array([x0, y0]) + t * np.array([x1 - x0, y1 - y0])
        a0, a1 = g.seg[i, 1]
        arm = a0 + t * (a1 - a0)
        d = np.min(np.hypot(*(arm[:, None] - obst[None]).transpose(2, 0, 1)))
        want = d - m.radius[i, 1] - m.obstacle_radius[f]
        assert c.rf[p] == pytest.approx(want, abs=0.02)
        assert c.rf[p] <= want + 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_segment_obstacles_numpy_compiled_and_fcl_agree(seg_model, seed):
    m = seg_model
    ang = random_angles(m.arrays, np.random.default_rng(seed))
    c, f = m.clearances(ang), fcl_clearances(m, ang)
    np.testing.assert_allclose(c.rf, f.rf, atol=1e-9, rtol=0)
    ok = c.rf > 1e-3
    np.testing.assert_allclose(c.rf_grad[ok], f.rf_grad[ok], atol=1e-7)
    rows = np.arange(len(m.rr_pairs)), np.arange(len(m.rf_pairs)), np.arange(m.n_robots)
    ref = P.numpy_pair_clearances(m, m.prepare(ang), *rows, gradients=True)
    from astrobot_mnf.collision.compiled import compiled_pair_clearances

    got = compiled_pair_clearances(m, m.prepare(ang), *rows, True)
    np.testing.assert_allclose(got.rf, ref.rf, atol=1e-9, rtol=0)
    np.testing.assert_allclose(got.rf_grad, ref.rf_grad, atol=1e-9, rtol=0)


def test_segment_gradients_match_finite_differences(seg_model):
    m = seg_model
    rng = np.random.default_rng(5)
    ang = m.arrays.fold + rng.uniform(-2.0, 2.0, size=(m.n_robots, 2))
    ang[:, 1] = np.clip(ang[:, 1], 0.1, np.pi)
    c = m.clearances(ang)
    h = 1e-6
    long = m.obstacle_long[m.rf_pairs[:, 1]] & (c.rf > 1e-3)
    assert long.any()
    for p in np.flatnonzero(long):
        r = m.rf_pairs[p, 0]
        for k in range(2):
            dp, dm = ang.copy(), ang.copy()
            dp[r, k] += h
            dm[r, k] -= h
            fd = (m.clearances(dp, False).rf[p] - m.clearances(dm, False).rf[p]) / (2 * h)
            assert c.rf_grad[p, k] == pytest.approx(fd, abs=1e-5)


def test_planner_goes_round_segment_obstacles():
    m = _with_segments()
    res = run_random_field(m, 2, RunConfig())
    assert res.collisions == 0 and res.verification["ok"]
    assert res.verification["min_clearance"] >= 0
    assert res.reached.sum() == res.has_target.sum()


def test_a_new_shape_is_one_entry_in_the_shape_table(monkeypatch, tmp_path):
    """A triangular wall (three capsules) added to SHAPES alone: the loader, the
    collision engine (numpy, compiled, FCL), the checker and the plots follow."""

    def triangle(p):
        pts = [(p["x"], p["y"]), (p["x2"], p["y2"]), (p["x3"], p["y3"])]
        return tuple((*pts[k], *pts[(k + 1) % 3], p["radius"]) for k in range(3))

    keys = ("x", "y", "x2", "y2", "x3", "y3", "radius")
    monkeypatch.setitem(O.SHAPES, "triangle", O.Shape("triangle", keys, triangle))
    doc = layout_to_dict(preset_layout("demo-19"))
    tri = {"x": 40.0, "y": 30.0, "x2": 50.0, "y2": 32.0, "x3": 44.0, "y3": 40.0, "radius": 1.0}
    doc["obstacles"] = [{"id": 1, "kind": "housing", "shape": "triangle", **tri}]
    lay = layout_from_dict(doc)
    assert len(lay.obstacle_capsules.radius) == 3 and lay.obstacle_kinds == {"housing": 1}
    m = CollisionModel(lay)
    assert len(m.rf_pairs) > 0
    # some robot reaching into the housing collides with it, in every kernel
    rng = np.random.default_rng(0)
    for _ in range(50):
        ang = random_angles(m.arrays, rng)
        c = m.clearances(ang, gradients=False)
        if (c.rf < 0).any():
            break
    assert (c.rf < 0).any()
    np.testing.assert_allclose(fcl_clearances(m, ang).rf, c.rf, atol=1e-9)
    masks = P.colliding(m, ang)
    np.testing.assert_array_equal(masks.rf, c.rf < 0)
    hit = int(m.rf_pairs[np.argmin(c.rf), 0])
    traj = np.stack([m.arrays.fold, np.where(np.arange(m.n_robots)[:, None] == hit, ang,
                                             m.arrays.fold)])  # fmt: skip
    rep = verify(m, traj)
    assert not rep.ok and any(k.kind == "robot-obstacle" and k.other == 1 for k in rep.collisions)
    from astrobot_mnf.viz.draw import obstacle_path

    assert len(obstacle_path(lay).to_polygons()) == 3


def test_the_table_of_pair_kinds(seg_model):
    from astrobot_mnf.collision.kinds import BD, PAIR_KINDS, RF, RR, kinds_of

    m = seg_model
    assert kinds_of(m) == (RR, RF) and m.field_radius is None
    assert [k.name for k in PAIR_KINDS] == ["robot-robot", "robot-obstacle", "boundary"]
    c = m.clearances(m.arrays.fold, gradients=False)
    for kind in kinds_of(m):
        ri, rj = kind.robots(m)
        assert len(ri) == len(kind.values(c))
        assert (rj is None) == (kind is not RR)
    disc_row = int(np.flatnonzero(~m.obstacle_long[m.rf_pairs[:, 1]])[0])
    owner = m.layout.obstacles[m.obstacle_owner[m.rf_pairs[disc_row, 1]]]
    assert RF.other(m, disc_row) == ("fiducial", owner.id) and owner.shape == "disc"
    seg_row = int(np.flatnonzero(m.obstacle_long[m.rf_pairs[:, 1]])[0])
    assert RF.other(m, seg_row)[0] == "gfa"
    assert RR.other(m, 0) == ("robot", int(m.arrays.ids[m.rr_pairs[0, 1]]))
    assert BD.other(m, 3) == ("boundary", None)
    bounded = CollisionModel(dataclasses.replace(preset_layout("demo-19"), field_radius=200.0))
    assert kinds_of(bounded) == PAIR_KINDS and kinds_of(bounded, boundary=False) == (RR, RF)
