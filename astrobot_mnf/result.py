"""Outcome of one coordination run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Result:
    """Paths and per-agent status of a coordination run.

    Attributes
    ----------
    paths : ndarray, shape (T+1, N, 2)
        Configuration of every agent at every recorded step (row 0 is q0).
    reached : ndarray, shape (N,), bool
        Whether each agent reached its target.
    convergence_step : ndarray, shape (N,), int
        Step at which each agent reached its target, -1 if never.
    deadlocked : ndarray, shape (N,), bool
        Agents stopped by the deadlock detector.
    potentials : ndarray, shape (T+1, N)
        Each agent's potential value at every recorded step.
    steps : int
        Number of steps T taken.
    collisions : int
        Sum over recorded steps of ``scene.collisions`` (contacts counted per step).
    method : str
        Name of the potential ("MNF", "DNF", ...).
    dt : float
        Time per step.
    """

    paths: np.ndarray
    reached: np.ndarray
    convergence_step: np.ndarray
    deadlocked: np.ndarray
    potentials: np.ndarray
    steps: int
    collisions: int
    method: str
    dt: float = 1.0

    def completeness(self) -> float:
        """Fraction of agents that reached their target."""
        return float(np.mean(self.reached)) if self.reached.size else 1.0

    def convergence_time(self, dt: float | None = None) -> np.ndarray:
        """Per-agent convergence time (steps times ``dt``), NaN for agents that never reached."""
        dt = self.dt if dt is None else dt
        return np.where(self.reached, self.convergence_step * dt, np.nan)

    def max_convergence_time(self, dt: float | None = None) -> float:
        """Largest convergence time over agents that reached (NaN if none did)."""
        t = self.convergence_time(dt)
        return float(np.nanmax(t)) if np.any(self.reached) else float("nan")

    def to_summary(self) -> dict:
        """JSON-ready summary (no paths)."""
        return {
            "method": self.method,
            "agents": int(self.reached.size),
            "steps": int(self.steps),
            "reached": int(np.count_nonzero(self.reached)),
            "deadlocked": int(np.count_nonzero(self.deadlocked)),
            "completeness": self.completeness(),
            "max_convergence_time": _num(self.max_convergence_time()),
            "collisions": int(self.collisions),
        }


def _num(x: float):
    return None if not np.isfinite(x) else float(x)
