"""Assignment: conflicts against the collision model, ILP vs greedy vs brute force, loop."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import astrobot_mnf.assignment.plannability as plannability
from astrobot_mnf.assignment import (
    AssignConfig,
    Catalog,
    assign_catalog,
    build_problem,
    fill_choice,
    random_catalog,
    solve_exact,
    solve_greedy,
    solve_ilp,
    to_targets,
    violations,
)
from astrobot_mnf.assignment.assign import idle_reasons, solver_for
from astrobot_mnf.assignment.ilp import Solution
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.layout import GEOMETRIES, HexSpec, generate_hex, preset_layout
from astrobot_mnf.targets import assign_targets


@pytest.fixture(scope="module")
def demo():
    return CollisionModel(preset_layout("demo-19"))


@pytest.fixture(scope="module")
def seven():
    return CollisionModel(generate_hex(HexSpec(GEOMETRIES["sdss-v"], 22.4, rings=1)))


def _field(model, problem, cands):
    q = model.arrays.parked.copy()
    q[problem.cands.robot[cands]] = problem.cands.angles[cands]
    return q


def test_conflicts_and_blocks_agree_with_the_collision_model(demo):
    p = build_problem(demo, random_catalog(demo.layout, 50, 3), margin=0.0)
    c = p.cands
    conflicts = {tuple(e) for e in p.conflicts.tolist()}
    usable = p.usable
    checked = hits = 0
    for k, (i, j) in enumerate(demo.rr_pairs.tolist()):
        ci = np.flatnonzero(usable & (c.robot == i))
        cj = np.flatnonzero(usable & (c.robot == j))
        for a, b in itertools.product(ci, cj):
            clr = demo.clearances(_field(demo, p, [a, b]), gradients=False).rr[k]
            assert ((min(a, b), max(a, b)) in conflicts) == (clr < 0), (a, b, clr)
            checked += 1
            hits += clr < 0
    assert checked > 100 and 0 < hits < checked
    neighbours = {tuple(r) for r in demo.rr_pairs.tolist()}
    for a, b in conflicts:  # no conflict between robots that cannot touch
        assert tuple(sorted((int(c.robot[a]), int(c.robot[b])))) in neighbours
    # a candidate alone: fiducial / fold contacts of the full field
    fold_hits = {tuple(h) for h in p.fold_hits.tolist()}
    for a in range(len(c)):
        cl = demo.clearances(_field(demo, p, [a]), gradients=False)
        i = int(c.robot[a])
        fid = (cl.rf < 0) & (demo.rf_pairs[:, 0] == i)
        assert (p.block[a] == "obstacle") == bool(fid.any())
        if p.block[a] == "obstacle":
            continue
        touching = {int(r[1] if r[0] == i else r[0]) for r in demo.rr_pairs[(cl.rr < 0)].tolist()}
        assert touching == {j for (k, j) in fold_hits if k == a} or p.block[a] != ""


def _brute_force(p):
    """Best weight over every combination of one candidate (or none) per robot."""
    c = p.cands
    conflicts = {tuple(e) for e in p.conflicts.tolist()}
    needs: dict[int, set] = {}
    for a, j in p.fold_hits.tolist():
        needs.setdefault(a, set()).add(j)
    robots = [i for i in range(p.n_robots) if (p.usable & (c.robot == i)).any()]
    options = {i: np.flatnonzero(p.usable & (c.robot == i)).tolist() for i in robots}
    best = 0.0

    def search(k, chosen, targets, weight):
        nonlocal best
        if k == len(robots):
            busy = {int(c.robot[a]) for a in chosen}
            if all(needs.get(a, set()) <= busy for a in chosen):
                best = max(best, weight)
            return
        search(k + 1, chosen, targets, weight)
        for a in options[robots[k]]:
            t = int(c.target[a])
            if t in targets or any((min(a, b), max(a, b)) in conflicts for b in chosen):
                continue
            search(k + 1, [*chosen, a], targets | {t}, weight + float(c.weight[a]))

    search(0, [], frozenset(), 0.0)
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ilp_is_optimal_on_small_fields_and_beats_greedy(seven, seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-30, 30, size=(11, 2))
    cat = Catalog.from_arrays([f"t{k}" for k in range(11)], xy, rng.integers(1, 4, 11))
    p = build_problem(seven, cat)
    per_robot = np.bincount(p.cands.robot[p.usable], minlength=7)
    assert 100 < np.prod(per_robot + 1) < 400_000  # a real choice, a small brute force
    ilp, greedy = solve_ilp(p), solve_greedy(p)
    assert not violations(p, ilp.choice) and not violations(p, greedy.choice)
    assert ilp.weight == pytest.approx(_brute_force(p))
    assert ilp.weight >= greedy.weight and ilp.status == "optimal" and ilp.gap < 1e-6
    exact = solve_exact(p)
    assert exact.weight == pytest.approx(ilp.weight) and exact.status.startswith("optimal")
    assert not violations(p, exact.choice)
    assert greedy.upper_bound >= ilp.weight - 1e-9


def test_forbidden_and_fixed_are_respected(demo):
    p = build_problem(demo, random_catalog(demo.layout, 120, 5))
    best = solve_ilp(p)
    forbidden = np.zeros(len(p.cands), bool)
    forbidden[best.choice[:3]] = True
    again = solve_ilp(p, forbidden=forbidden, fixed=best.choice[3:6])
    assert not set(again.choice) & set(best.choice[:3])
    assert set(best.choice[3:6]) <= set(again.choice)
    g = solve_greedy(p, forbidden=forbidden, fixed=best.choice[3:6])
    assert not set(g.choice) & set(best.choice[:3]) and not violations(p, g.choice)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 200), method=st.sampled_from(["ilp", "g"]))
def test_any_solution_is_accepted_collision_free_by_assign_targets(demo, seed, n, method):
    p = build_problem(demo, random_catalog(demo.layout, n, seed))
    sol = solve_ilp(p, time_limit=5) if method == "ilp" else solve_greedy(p, bound=False)
    choice = fill_choice(p, sol.choice, p.usable)
    assert not violations(p, choice)
    asg = assign_targets(demo, to_targets(p, choice))
    assert not asg.problems and asg.n_targets == len(choice)
    assert not robots_in_collision(demo, asg.angles).any()
    # maximal: no idle robot could take a free target without a collision
    idle = idle_reasons(p, choice, np.zeros(len(p.cands), bool))
    assert not (idle == "unexplained").any()


def test_violations_catch_each_broken_rule(demo):
    p = build_problem(demo, random_catalog(demo.layout, 200, 1))
    c = p.cands
    a, b = p.conflicts[0]
    assert "two chosen candidates collide" in violations(p, [a, b])
    same_robot = np.flatnonzero(c.robot == c.robot[a])
    if len(same_robot) > 1:
        assert "a robot has two targets" in violations(p, same_robot[:2])
    fh = p.fold_hits[0]
    assert any("fold" in v for v in violations(p, [fh[0]]))


def test_time_limited_ilp_still_returns_a_valid_choice(demo):
    p = build_problem(demo, random_catalog(demo.layout, 300, 9))
    sol = solve_ilp(p, time_limit=1e-3)
    assert not violations(p, sol.choice) and sol.upper_bound >= sol.weight


def test_dense_catalog_every_idle_robot_is_explained(demo):
    res = assign_catalog(demo, random_catalog(demo.layout, 400, 11), AssignConfig(plan=False))
    s = res.summary()
    assert s["idle"].get("unexplained", 0) == 0
    assert s["robots_used"] + len(s["idle_robots"]) == s["robots"]
    assert s["weight"] <= s["weight_upper_bound"] + 1e-9


def test_planned_assignment_is_complete_and_collision_free(demo):
    res = assign_catalog(demo, random_catalog(demo.layout, 150, 2))
    s = res.summary()
    assert s["planned_completeness"] == 1.0 and s["collisions"] == 0 and s["rounds"] >= 1
    assert s["assigned"] > 10


def _fake_plan(fail_robots):
    """A planner stand-in: every robot reaches its target except ``fail_robots``."""

    class Out:
        def __init__(self, p, choice):
            self.reached = np.zeros(p.n_robots, bool)
            self.reached[p.cands.robot[choice]] = True
            self.failure = np.full(p.n_robots, "", dtype=object)
            bad = [r for r in fail_robots if self.reached[r]]
            self.reached[bad] = False
            self.failure[bad] = "deadlock"
            self.collisions = 0
            n = int(np.isin(p.cands.robot[choice], list(fail_robots)).sum())
            self.completeness = 1 - n / max(1, len(choice))

    return lambda p, choice, config: Out(p, choice)


def test_loop_forbids_failed_candidates_and_reassigns(demo, monkeypatch):
    p = build_problem(demo, random_catalog(demo.layout, 300, 4))
    first = solve_ilp(p)
    robot = int(p.cands.robot[first.choice[0]])
    calls = {"n": 0}
    fake = _fake_plan({robot})

    def once(prob, choice, config):  # fails only in the first round
        calls["n"] += 1
        return fake(prob, choice, config) if calls["n"] == 1 else _fake_plan(set())(prob, choice, 0)

    monkeypatch.setattr(plannability, "plan_choice", once)
    loop = plannability.plannable_assignment(p, solver_for(p, AssignConfig()), first, None)
    assert loop.rounds == 2 and loop.given_up[0]["robot"] == int(demo.arrays.ids[robot])
    assert first.choice[0] not in loop.choice and loop.forbidden[first.choice[0]]
    assert not violations(p, loop.choice)


@pytest.mark.parametrize("max_rounds", [1, 2, 3])
def test_loop_is_bounded_and_gives_up_what_keeps_failing(demo, monkeypatch, max_rounds):
    p = build_problem(demo, random_catalog(demo.layout, 300, 6))
    first = solve_ilp(p)
    bad = set(range(demo.n_robots // 2))  # half the robots always fail
    monkeypatch.setattr(plannability, "plan_choice", _fake_plan(bad))
    loop = plannability.plannable_assignment(
        p, solver_for(p, AssignConfig()), first, None, max_rounds
    )
    assert loop.rounds == max_rounds + 1
    assert not np.isin(p.cands.robot[loop.choice], list(bad)).any()
    assert not violations(p, loop.choice)
    assert {g["robot"] for g in loop.given_up} >= {
        int(demo.arrays.ids[r]) for r in p.cands.robot[first.choice] if r in bad
    }


def test_config_rejects_bad_values():
    from astrobot_mnf.errors import InputError

    for kw in ({"method": "lp"}, {"time_limit_s": 0}, {"max_rounds": 0}, {"margin_mm": -1}):
        with pytest.raises(InputError):
            AssignConfig(**kw)
    assert isinstance(Solution(np.zeros(0, int), 0, 0, 0, "x", 0).choice, np.ndarray)


def test_exact_on_a_dense_catalog_proves_optimality_by_a_bound(demo):
    p = build_problem(demo, random_catalog(demo.layout, 400, 3))
    sol = solve_exact(p)
    assert sol.status in ("optimal_robot_bound", "optimal_restricted", "optimal_lp_bound")
    assert sol.weight == pytest.approx(solve_ilp(p).weight) and sol.gap == 0.0
