"""Clearance-limited steps: a discrete run cannot step into contact, and arrivals snap safely."""

import numpy as np
import pytest

from astrobot_mnf.coordination.gradient import (
    CONTACT_EPS,
    CoordinatorConfig,
    clearance_room,
    coordinate,
    limit_to_clearance,
    safe_arrivals,
)
from astrobot_mnf.errors import InputError
from astrobot_mnf.paper.flow import FlowConfig, gradient_flow
from astrobot_mnf.scenes.points import PointScene


class Attraction:
    """phi_i = |q_i - t_i|^2 / 2: blind to every other object (the worst case for contact)."""

    name = "attraction"

    def __init__(self, targets):
        self.targets = np.asarray(targets, dtype=float)

    def value(self, q, dist):
        return 0.5 * np.sum((q - self.targets) ** 2, axis=1)

    def gradient(self, q, dist):
        return q - self.targets


def head_on():
    """Two agents (radius 0.2) swapping places along y = 1, an obstacle beside the lane."""
    scene = PointScene([[4.0, 1.0], [1.0, 1.0]], [[2.5, 2.5]], (5.0, 4.0), 0.2, 0.3)
    q0 = np.array([[1.0, 1.0], [4.0, 1.0]])
    return scene, q0


def min_gap(scene, paths):
    return min(min(d.pair.min(), d.obstacle.min()) for d in (scene.distances(q) for q in paths))


def test_nearest_clearance_by_hand():
    scene = PointScene([[1.0, 1.0], [3.0, 1.0], [1.0, 4.0]], [[1.0, 2.0]], (6.0, 6.0), 0.25, 0.25)
    q = scene.targets
    near = scene.nearest_clearance(scene.distances(q))
    # agent 0: obstacle 1 away minus radii 0.5; agent 1: agent 0 at 2 - 0.5;
    # agent 2: obstacle at 2 - 0.5
    np.testing.assert_allclose(near, [0.5, 1.5, 1.5])


def test_without_the_limit_a_blind_potential_walks_into_contact():
    scene, q0 = head_on()
    cfg = CoordinatorConfig(max_step=0.3, max_steps=60, deadlock_window=20)
    run = coordinate(scene, Attraction(scene.targets), cfg, q0)
    assert run.collisions > 0


@pytest.mark.parametrize("fraction", [0.1, 0.4, 0.49])
def test_the_limit_keeps_every_discrete_step_out_of_contact(fraction):
    scene, q0 = head_on()
    cfg = CoordinatorConfig(
        max_step=0.3, max_steps=300, deadlock_window=20, clearance_fraction=fraction
    )
    run = coordinate(scene, Attraction(scene.targets), cfg, q0)
    assert run.collisions == 0
    assert min_gap(scene, run.paths) > 0
    # the gap closes geometrically but never reaches zero: the two stall face to face
    assert not run.reached.any() and np.all(run.failure == "deadlock")


def test_the_flow_with_the_limit_stays_out_of_contact():
    scene, q0 = head_on()
    cfg = FlowConfig(s_max=0.3, max_steps=400, deadlock_window=50, clearance_fraction=0.4)
    run = gradient_flow(scene, Attraction(scene.targets), cfg, q0)
    assert run.collisions == 0
    d = scene.distances(run.paths[-1])
    assert d.pair.min() > 0 and d.obstacle.min() > 0


def test_limit_scales_only_the_rows_that_need_it():
    scene, q0 = head_on()
    dist = scene.distances(q0)  # agents 2.6 apart; the obstacle is 1.62 clear of both
    step = np.array([[2.0, 0.0], [-0.1, 0.0]])
    out = limit_to_clearance(scene, dist, step, 0.25)
    np.testing.assert_allclose(out, [[0.25 * (np.sqrt(4.5) - 0.5), 0.0], [-0.1, 0.0]])
    assert limit_to_clearance(scene, dist, step, None) is step


def test_an_arrival_next_to_another_agent_does_not_snap_into_it():
    scene = PointScene([[1.0, 1.0], [3.0, 1.0]], np.zeros((0, 2)), (5.0, 3.0), 0.2)
    q = np.array([[0.96, 1.0], [1.0, 1.41]])  # agent 0 within 0.04 of its target,
    # agent 1 only 0.0102 clear of agent 0 (centres 0.4102 apart, radii 0.4)
    arrive = np.array([True, False])
    assert not safe_arrivals(scene, q, scene.targets, arrive, 0.4).any()
    assert safe_arrivals(scene, q, scene.targets, arrive, None).tolist() == [True, False]
    far = np.array([[0.96, 1.0], [3.0, 2.5]])
    assert safe_arrivals(scene, far, scene.targets, arrive, 0.4).tolist() == [True, False]


@pytest.mark.parametrize("bad", [0, 0.0, 1, 1.5, -0.2, "0.4", float("nan")])
def test_bad_fraction_names_the_field(bad):
    with pytest.raises(InputError, match="clearance_fraction"):
        CoordinatorConfig(clearance_fraction=bad)
    with pytest.raises(InputError, match="clearance_fraction"):
        FlowConfig(clearance_fraction=bad)


def test_a_squeezed_pair_does_not_stop_the_flow_clock_for_the_others():
    # Agents 0 and 1 push head-on into each other (blind potential) and stall face to
    # face; agent 2, far away, must still follow the flow dq/dt = -(q - t), whose
    # error decays as exp(-t): it arrives at flow time ln(|e0| / tolerance).
    scene = PointScene([[4.0, 1.0], [1.0, 1.0], [8.0, 6.0]], np.zeros((0, 2)), (10.0, 8.0), 0.2)
    q0 = np.array([[1.0, 1.0], [4.0, 1.0], [5.0, 6.0]])
    cfg = FlowConfig(s_max=0.02, max_steps=5000, deadlock_window=200, clearance_fraction=0.4)
    run = gradient_flow(scene, Attraction(scene.targets), cfg, q0)
    assert run.collisions == 0 and not run.reached[:2].any() and run.reached[2]
    assert run.convergence_time()[2] == pytest.approx(np.log(3.0 / cfg.tolerance), rel=0.05)


def test_a_pair_pushing_for_hundreds_of_steps_never_reaches_round_off_contact():
    # Each step closes the gap of two agents pushing head-on by 5x; without the
    # CONTACT_EPS stop the gap reaches round-off (reads as contact) in ~20 steps.
    scene, q0 = head_on()
    cfg = CoordinatorConfig(
        max_step=0.3, max_steps=400, deadlock_window=1000, clearance_fraction=0.4
    )
    run = coordinate(scene, Attraction(scene.targets), cfg, q0)
    assert run.steps == 400 and run.collisions == 0
    assert min_gap(scene, run.paths) > 0.1 * CONTACT_EPS


def test_clearance_room_stops_at_contact_eps():
    near = np.array([1.0, 2 * CONTACT_EPS, CONTACT_EPS, 0.0, -1.0, np.inf])
    np.testing.assert_array_equal(
        clearance_room(near, 0.5), [0.5, CONTACT_EPS, 0.0, 0.0, 0.0, np.inf]
    )
