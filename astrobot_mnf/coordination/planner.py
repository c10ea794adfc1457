"""The planner interface: a problem goes in, one :class:`FieldOutcome` comes out.

In the spirit of OMPL's ``Planner`` / ``ProblemDefinition`` / ``PlannerStatus``: a
planner is built once on its space -- a collision model or a point scene, with its
obstacles and settings -- and :meth:`Planner.solve` takes a :class:`Problem` (start
configuration, goal configuration, which agents move). The outcome says per agent
whether it reached its goal and, if not, why (:class:`~astrobot_mnf.coordination.outcome.Failure`).

Three planners implement it:

- :class:`GuardedDescent` (``guarded.py``): the astrobot planner's inner loop, MNF or
  DNF descent in joint space under the motion guard, with escapes;
- :class:`Algorithm1` (``gradient.py``): the seed paper's Algorithm 1, fixed steps of
  the negative gradient, on any scene;
- ``GradientFlow`` (``astrobot_mnf.paper.flow``): the paper's continuous gradient
  flow, integrated with adaptive Euler steps (times are flow times).

The field planner :func:`~astrobot_mnf.coordination.field.plan_field` composes
:class:`GuardedDescent` (retries, re-planning rounds, fold-to-target or the reverse).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from astrobot_mnf.coordination.outcome import FieldOutcome
from astrobot_mnf.errors import InputError


def _configuration(value, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    q = np.array(value, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2 or (shape is not None and q.shape != shape):
        want = f"({shape[0]}, 2)" if shape is not None else "(N, 2)"
        raise InputError(f"{name}: expected an array of shape {want}, got {q.shape}")
    if not np.isfinite(q).all():
        bad = int(np.argwhere(~np.isfinite(q))[0, 0])
        raise InputError(f"{name}: non-finite value for agent index {bad}")
    q.setflags(write=False)
    return q


@dataclass(frozen=True)
class Problem:
    """What to plan: from ``start`` to ``goal``, moving the ``active`` agents.

    Parameters
    ----------
    start : array_like, shape (N, 2)
        Start configuration (joint angles in rad for astrobots, positions for
        point scenes); collision-free.
    goal : array_like, shape (N, 2)
        Goal configuration; rows of inactive agents are ignored (they stay at
        their start).
    active : array_like of bool, shape (N,), optional
        The agents that move; default all.
    """

    start: np.ndarray
    goal: np.ndarray
    active: np.ndarray | None = None

    def __post_init__(self):
        start = _configuration(self.start, "start")
        goal = _configuration(self.goal, "goal", start.shape)
        n = len(start)
        active = np.ones(n, bool) if self.active is None else np.array(self.active)
        if active.shape != (n,) or active.dtype != bool:
            raise InputError(
                f"active: expected a boolean array of shape ({n},), got "
                f"{active.dtype} {active.shape}"
            )
        active.setflags(write=False)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "active", active)

    @property
    def n_agents(self) -> int:
        """Number of agents (robots)."""
        return len(self.start)


@runtime_checkable
class Planner(Protocol):
    """Anything that solves a :class:`Problem` on the space it was built for."""

    #: Short name for reports (``"guarded-descent"``, ``"algorithm-1"``, ...).
    name: str

    def solve(self, problem: Problem) -> FieldOutcome:
        """Plan ``problem``; per agent, ``reached`` or a ``failure`` reason."""
        ...


def check_agents(problem: Problem, n: int) -> None:
    """Refuse a problem whose agent count is not the planner's ``n``."""
    if problem.n_agents != n:
        raise InputError(
            f"start: the problem has {problem.n_agents} agents, the planner's space has {n}"
        )


def check_fixed_goal(problem: Problem, targets: np.ndarray) -> None:
    """Point scenes carry their targets: refuse a problem with another goal."""
    if not np.array_equal(problem.goal, np.asarray(targets, float)):
        raise InputError(
            "goal: a point scene's targets are fixed when the scene is built; "
            "build the scene with this goal as its targets"
        )
