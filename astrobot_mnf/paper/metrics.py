"""Comparison metrics between coordination runs, and confidence intervals over seeds.

A run is a :class:`~astrobot_mnf.coordination.outcome.FieldOutcome` (of Algorithm 1
or of the gradient flow, whose ``clock`` holds its flow times), or anything with
``reached`` (N,), ``convergence_time()`` and ``motion_time_s``. :func:`arrival_times`
gives per-agent times, NaN for agents that never arrived.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats


def arrival_times(run) -> tuple[np.ndarray, float]:
    """Per-agent arrival times (NaN if never) and the time at which the run ended."""
    reached = np.asarray(run.reached, dtype=bool)
    times = np.where(reached, np.asarray(run.convergence_time(), dtype=float), np.nan)
    return times, float(run.motion_time_s)


#: The quantiles of :func:`arrival_quantiles`.
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def arrival_quantiles(times: np.ndarray) -> list[float] | None:
    """The 10/25/50/75/90 % quantiles of the arrival times of the agents that arrived.

    The distribution, not only its maximum (kappa's): None when no agent arrived.
    Censored agents (NaN) are left out, so read it beside the completeness.
    """
    t = np.asarray(times, dtype=float)
    t = t[np.isfinite(t)]
    return [float(v) for v in np.quantile(t, QUANTILES)] if t.size else None


def completeness(run) -> float:
    """Fraction of agents that reached their target (computed from ``reached``)."""
    reached = np.asarray(run.reached, dtype=bool)
    return float(np.mean(reached)) if reached.size else 1.0


#: The kinds of :func:`kappa_paper`, in the order the tables count them.
KAPPA_KINDS = ("exact", "upper", "lower", "undefined")


def kappa_over_seeds(entries: list[dict]) -> dict:
    """kappa over the seeds' entries (each with ``kappa_paper``): the mean and 95 % CI
    of the exact values (the seeds where both methods complete) and the count of each
    kind (:data:`KAPPA_KINDS`)."""
    kinds = [e["kappa_paper"]["kind"] for e in entries]
    exact = [e["kappa_paper"]["value"] for e in entries if e["kappa_paper"]["kind"] == "exact"]
    return {"kappa_paper": mean_ci(exact), "kappa_kinds": {k: kinds.count(k) for k in KAPPA_KINDS}}


def kinds_text(kinds: dict) -> str:
    """The kind counts as the tables print them: ``exact/upper/lower/undefined``."""
    return "/".join(str(kinds[k]) for k in KAPPA_KINDS)


def budget_censored(summary: dict, budget: int | None) -> bool:
    """Whether a run was stopped by its step budget with an agent still on its way.

    Both runners stop early once every agent has arrived or is deadlocked, so a run
    that used the whole budget without bringing every agent home still had an agent
    moving: its unreached agents are censored (arrival later than the run's end, or
    never), not failures. ``budget`` None (older seed files) counts none.
    """
    return budget is not None and summary["steps"] >= budget and summary["completeness"] < 1.0


def kappa_paper(run_mnf, run_dnf) -> dict:
    """The paper's convergence factor ``max_i T_MNF(i) / max_i T_DNF(i)`` over *all* agents.

    Defined only when both runs bring every agent home. Otherwise the maxima are
    censored: an agent that never arrives has T = infinity, and ``T > t_end`` for
    the run's end time ``t_end``. The result says which case holds:

    ``"exact"``       both complete: ``value`` is kappa;
    ``"upper"``       only the MNF completes: kappa < ``value`` = T_MNF / t_end(DNF);
    ``"lower"``       only the DNF completes: kappa > ``value`` = t_end(MNF) / T_DNF;
    ``"undefined"``   neither completes; ``value`` is None.

    Returns
    -------
    dict
        ``{"kind": ..., "value": float or None}``.
    """
    tm, end_m = arrival_times(run_mnf)
    td, end_d = arrival_times(run_dnf)
    done_m, done_d = bool(np.all(np.isfinite(tm))), bool(np.all(np.isfinite(td)))
    max_m = float(np.max(tm)) if done_m and tm.size else 0.0
    max_d = float(np.max(td)) if done_d and td.size else 0.0
    if done_m and done_d:
        return {"kind": "exact", "value": max_m / max_d if max_d > 0 else None}
    if done_m:
        return {"kind": "upper", "value": max_m / end_d if end_d > 0 else None}
    if done_d:
        return {"kind": "lower", "value": end_m / max_d if max_d > 0 else None}
    return {"kind": "undefined", "value": None}


def kappa_common_agents(run_mnf, run_dnf) -> float:
    """The earlier variant: both maxima over the agents that reached in *both* runs.

    Not the paper's definition (an agent one method never brings home is simply
    dropped); kept as a clearly named extra column. NaN if no agent reached in both.
    """
    tm, _ = arrival_times(run_mnf)
    td, _ = arrival_times(run_dnf)
    both = np.isfinite(tm) & np.isfinite(td)
    if not np.any(both):
        return float("nan")
    t_d = float(np.max(td[both]))
    return float(np.max(tm[both]) / t_d) if t_d > 0 else float("nan")


def collisions(run) -> int:
    """Contacts counted over the recorded steps of ``run``."""
    return int(run.collisions)


def mean_ci(values, level: float = 0.95) -> dict:
    """Mean and Student-t confidence interval of the finite entries of ``values``.

    Returns ``{"n", "mean", "lo", "hi", "median"}``; with fewer than two values
    the interval is ``None`` (and everything is ``None`` with none).
    """
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    out = {"n": int(x.size), "mean": None, "lo": None, "hi": None, "median": None}
    if x.size == 0:
        return out
    out["mean"] = float(x.mean())
    out["median"] = float(np.median(x))
    if x.size >= 2:
        half = float(stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
        out["lo"], out["hi"] = out["mean"] - half, out["mean"] + half
    return out
