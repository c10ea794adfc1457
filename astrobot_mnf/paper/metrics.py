"""Comparison metrics between coordination runs."""

from __future__ import annotations

import numpy as np

from astrobot_mnf.coordination.outcome import FieldOutcome as Result


def kappa(result_mnf: Result, result_dnf: Result) -> float:
    """Convergence factor kappa = max_i T_MNF(i) / max_i T_DNF(i) (paper, Sec. Simulations).

    Both maxima are taken over the agents that reached their target in *both*
    runs, so an agent the DNF never brings home does not make kappa look better
    (completeness is reported separately). NaN if no agent reached in both.
    """
    both = result_mnf.reached & result_dnf.reached
    if not np.any(both):
        return float("nan")
    t_m = np.max(result_mnf.convergence_step[both] * result_mnf.dt)
    t_d = np.max(result_dnf.convergence_step[both] * result_dnf.dt)
    return float(t_m / t_d) if t_d > 0 else float("nan")


def completeness(result: Result) -> float:
    """Fraction of agents that reached their target."""
    return result.completeness


def collisions(result: Result) -> int:
    """Contacts counted over the recorded steps of ``result``."""
    return int(result.collisions)
