"""``FieldOutcome``: the one result type of every planner, and its summary.

Every planner of the :class:`~astrobot_mnf.coordination.planner.Planner` interface (the
guarded astrobot descent, the paper's Algorithm 1, the paper's gradient flow) and the
field planner ``plan_field`` return a :class:`FieldOutcome`. Its :meth:`~FieldOutcome.summary`
is the single source of the CLI's ``--json`` output, the result file's attributes and
the batch summary row; :meth:`~FieldOutcome.arrays` gives the per-robot datasets that
the result file and the batch file store under the same names.

Failure vocabulary (:class:`Failure`; its values, :data:`FAILURES`, are what files and
reports store):

``deadlock``
    The robot stalled and gave up after its escape manoeuvres (or, in the paper's
    coordinator, made no progress over the deadlock window).
``displaced``
    Its target overlaps the fold of a robot that had to give up its own target and
    waits folded for the whole move.
``unreachable``
    Proven impossible: at its target the robot's arm lies in a pocket of fixed
    obstacles (fiducials, GFAs, offline robots, the boundary) that no joint path
    leaves, whatever its neighbours do (``collision/reachability.py``; the
    certificate, with its lattice resolution and region, is in
    ``strategy["local"]["certificates"]``, for a direct plan's start in
    ``strategy["start_boxed_in"]``, and in the summary's ``failures``).
``round-limit``
    Re-planning stopped at ``RunConfig.max_rounds`` before every kept robot folded;
    the robots still in play wait folded.
``step-limit``
    The step limit ran out before the agent reached its target (paper coordinator).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class Failure(enum.StrEnum):
    """Why a robot with a target missed it (see the module docstring).

    A :class:`str` enum: its members are the strings the per-robot ``failure`` arrays,
    the files and the reports hold, and compare equal to them.
    """

    DEADLOCK = "deadlock"
    DISPLACED = "displaced"
    UNREACHABLE = "unreachable"
    ROUND_LIMIT = "round-limit"
    STEP_LIMIT = "step-limit"


#: Every reason a robot with a target can miss it, as stored.
FAILURES = tuple(f.value for f in Failure)
#: Per-robot arrays stored in result and batch files, in this order.
ARRAY_NAMES = (
    "robot_ids",
    "has_target",
    "target_angles",
    "reached",
    "convergence_step",
    "start_step",
    "failure",
    "blocking",
)
#: Scalar summary keys: the batch summary table's columns come from these.
SCALARS = (
    "robots",
    "targets",
    "reached",
    "n_failed",
    "n_deadlock",
    "n_displaced",
    "n_unreachable",
    "local_solved",
    "local_wall_s",
    "completeness",
    "steps",
    "motion_time_s",
    "wall_s",
    "collisions",
    "min_clearance",
)


@dataclass
class FieldOutcome:
    """Trajectories and per-robot (per-agent) status of one planned field.

    Attributes
    ----------
    robot_ids : ndarray of int, shape (N,)
        Robot ids (agent indices for point scenes).
    has_target : ndarray of bool, shape (N,)
        The robot had a usable target.
    target_angles : ndarray, shape (N, 2)
        Targets in the scene's configuration space (joint angles in rad for
        astrobots; fold rows for robots without a target).
    reached : ndarray of bool, shape (N,)
        The robot ends exactly on its target.
    convergence_step : ndarray of int, shape (N,)
        Step after which the robot no longer moves (reached robots); -1 otherwise.
    failure : ndarray of str, shape (N,)
        ``""`` (reached or no target) or one of :data:`FAILURES`.
    blocking : ndarray of int, shape (N, K)
        Ids of the nearest neighbours of each failed robot where it stalled, -1 padded.
    paths : ndarray, shape (T+1, N, 2)
        Configuration of every robot at every step, starting at the start.
    dt : float
        Seconds (or time units) per step.
    wall_s : float
        Planning plus verification wall time.
    collisions : int
        Collisions found by verification (must be 0).
    method : str
        The potential that steered the robots (``"mnf"``, ``"dnf"``).
    verification : dict
        ``VerifyReport.to_dict()`` (empty when not verified).
    strategy : dict
        What the planner did: rounds, retries, escapes, guard levels.
    rejected : list of dict
        Target validation problems.
    potentials : ndarray or None, shape (T+1, N)
        Each agent's potential at every step (the paper's coordinator records it).
    clock : ndarray or None, shape (T+1,)
        Time of every recorded configuration, for planners whose steps differ in
        length (the gradient flow); ``None`` means step ``k`` is at ``k * dt``.
    layout : Layout or None
        The layout planned on (astrobot fields), used by :meth:`save` and :meth:`plot`.
    config : RunConfig or None
        The configuration planned with.
    executed : Trajectories or None
        The executed motion, when it was exported (``api.plan(...,
        trajectories=True)``, a result file with a ``trajectories`` group): per-joint
        points verified as executed; ``paths`` stays the raw plan.
    """

    robot_ids: np.ndarray
    has_target: np.ndarray
    target_angles: np.ndarray
    reached: np.ndarray
    convergence_step: np.ndarray
    failure: np.ndarray
    blocking: np.ndarray
    paths: np.ndarray
    dt: float
    wall_s: float = 0.0
    collisions: int = 0
    method: str = ""
    verification: dict = field(default_factory=dict)
    strategy: dict = field(default_factory=dict)
    rejected: list = field(default_factory=list)
    potentials: np.ndarray | None = None
    clock: np.ndarray | None = None
    layout: object = field(default=None, repr=False, compare=False)
    config: object = field(default=None, repr=False, compare=False)
    executed: object = field(default=None, repr=False, compare=False)

    @property
    def steps(self) -> int:
        """Number of steps T."""
        return len(self.paths) - 1

    @property
    def motion_time_s(self) -> float:
        """Duration of the motion: steps times dt (the clock's last time if it has one)."""
        if self.clock is not None:
            return float(self.clock[-1])
        return self.steps * self.dt

    @property
    def failed(self) -> np.ndarray:
        """Indices of robots that had a target and missed it."""
        return np.flatnonzero(self.has_target & ~self.reached)

    @property
    def completeness(self) -> float:
        """Fraction of robots with a usable target that reach it.

        A field without any usable target has no completeness: NaN, never 100 %.
        """
        n = int(self.has_target.sum())
        return float((self.reached & self.has_target).sum()) / n if n else float("nan")

    @property
    def start_step(self) -> np.ndarray:
        """Per robot, the first step of its motion (the robot leaves ``paths[0]`` at the
        end of it, so it moves from time ``start_step * dt``); -1 for robots that never move."""
        moved = np.any(self.paths != self.paths[0], axis=2)  # (T+1, N)
        return np.where(moved.any(axis=0), np.argmax(moved, axis=0) - 1, -1)

    def convergence_time(self) -> np.ndarray:
        """Per-robot convergence time (steps times dt, or the clock's time of that step),
        NaN for robots that never reached."""
        if self.clock is not None:
            at = np.asarray(self.clock, float)[np.maximum(self.convergence_step, 0)]
            return np.where(self.reached, at, np.nan)
        return np.where(self.reached, self.convergence_step * self.dt, np.nan)

    def summary(self) -> dict:
        """JSON-ready summary: the CLI's ``--json``, the result file's and batch row's source."""
        failed = self.failed
        ids = self.robot_ids
        reasons = self.failure[failed]
        min_c = self.verification.get("min_clearance")
        local = self.strategy.get("local") or {}
        # proven at the target (the residual stage) or at the start (a direct plan)
        certificates = {**local.get("certificates", {}), **self.strategy.get("start_boxed_in", {})}
        return {
            "method": self.method,
            "robots": int(len(ids)),
            "targets": int(self.has_target.sum()),
            "reached": int((self.reached & self.has_target).sum()),
            "completeness": _finite_or_none(self.completeness),
            "failed": [int(ids[i]) for i in failed],
            "deadlocked": [int(ids[i]) for i in failed[reasons == Failure.DEADLOCK]],
            "n_failed": int(failed.size),
            "n_deadlock": int(np.count_nonzero(reasons == Failure.DEADLOCK)),
            "n_displaced": int(np.count_nonzero(reasons == Failure.DISPLACED)),
            "n_unreachable": int(np.count_nonzero(reasons == Failure.UNREACHABLE)),
            "local_solved": len(local.get("solved", [])),
            "local_wall_s": float(local.get("wall_s", 0.0)),
            "failures": {
                str(int(ids[i])): {
                    "reason": str(self.failure[i]),
                    "blocking": [int(b) for b in self.blocking[i] if b >= 0],
                    **_certificate(certificates, str(int(ids[i]))),
                }
                for i in failed
            },
            "rejected_targets": self.rejected,
            "collisions": int(self.collisions),
            "min_clearance": _finite_or_none(min_c),
            "steps": int(self.steps),
            "motion_time_s": float(self.motion_time_s),
            "max_convergence_time": _finite_or_none(
                float(np.nanmax(self.convergence_time())) if self.reached.any() else None
            ),
            "wall_s": float(self.wall_s),
            "strategy": self.strategy,
        }

    def __repr__(self) -> str:
        """One line: method, robots, reached/targets, steps, motion time, collisions.

        The arrays are left out (a notebook cell shows this line, not every path);
        ``result.paths`` and the other attributes hold them.
        """
        return (
            f"FieldOutcome(method={self.method!r}, robots={len(self.robot_ids)}, "
            f"reached={self._reached_of_targets()}, steps={self.steps}, "
            f"motion_time_s={self.motion_time_s:.3g}, collisions={int(self.collisions)})"
        )

    def _repr_html_(self) -> str:
        """A small table of the summary's headline numbers (Jupyter's rich display)."""
        from html import escape

        c = self.completeness
        failed = [int(i) for i in self.robot_ids[self.failed]]
        shown = ", ".join(map(str, failed[:20])) + (" ..." if len(failed) > 20 else "")
        rows = [
            ("method", self.method or "-"),
            ("robots", str(len(self.robot_ids))),
            ("reached / targets", self._reached_of_targets()),
            ("completeness", "-" if not np.isfinite(c) else f"{100 * c:.1f} %"),
            ("failed robots", shown or "none"),
            ("steps", str(self.steps)),
            ("motion time", f"{self.motion_time_s:.3g} s"),
            ("collisions", str(int(self.collisions))),
            ("wall time", f"{self.wall_s:.3g} s"),
        ]
        body = "".join(
            f"<tr><th style='text-align:left'>{escape(k)}</th><td>{escape(v)}</td></tr>"
            for k, v in rows
        )
        return f"<table><caption>FieldOutcome</caption>{body}</table>"

    def _reached_of_targets(self) -> str:
        return f"{int((self.reached & self.has_target).sum())}/{int(self.has_target.sum())}"

    def arrays(self, degrees: bool = True) -> dict:
        """Per-robot arrays under their file names (:data:`ARRAY_NAMES`).

        Angles are converted to degrees when ``degrees`` (files carry degrees).
        """
        out = {k: np.asarray(getattr(self, k)) for k in ARRAY_NAMES}
        out["failure"] = np.asarray([str(x) for x in out["failure"]], dtype=object)
        if degrees:
            out["target_angles"] = np.degrees(out["target_angles"])
        return out

    def planned_layout(self):
        """The layout the outcome was planned on (an :class:`InputError` if none)."""
        if self.layout is None:
            from astrobot_mnf.errors import InputError

            raise InputError("this outcome has no layout (it was not planned on one)")
        return self.layout


def _certificate(certificates: dict, rid: str) -> dict:
    """``{"certificate": ...}`` for a robot proven unreachable, else nothing."""
    return {"certificate": certificates[rid]} if rid in certificates else {}


def _finite_or_none(x):
    return float(x) if x is not None and np.isfinite(x) else None
