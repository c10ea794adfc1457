"""Sensitivity of the comparison: a fixed step factor gamma, the potential's factors, the radii.

One seed runs the chosen Table 1 columns on the tables' scenarios (scene seed
``1000 (column + 1) + seed``), Algorithm 1 with the tables' clearance-limited steps:

gamma sweep (both methods)
    the paper's GDC step ``-gamma grad phi_i`` with one fixed gamma shared by both
    methods (each component still clipped at the tables' 0.05 speed limit, so the
    largest gamma is the normalized convention); the DNF is the tables' tuned one,
    the MNF the tables' (:func:`astrobot_mnf.paper.experiment.confined_mnf`);
one-at-a-time variations (normalized convention)
    lambda1, lambda2, lambda3 and beta of the MNF (alpha re-solved where it depends
    on them: lambda1, lambda2), and the agent and obstacle radii of the scene (both
    methods rerun on the changed scene, the centres unchanged);
the same factor changes at a fixed gamma (:data:`FIXED_GAMMA`)
    where the gradient's size is the speed (the normalized gain clips the kernel's
    gradient ``beta e / |e|`` to the same step for any beta, so only a fixed gamma
    can show beta); against the DNF at that gamma.

kappa (the paper's definition) against the DNF run of the same scene and gamma.
The seeds run on the tables' engine (``out/sensitivity/seed_NNNN.json``) through
:func:`astrobot_mnf.paper.tables.run_sensitivity`; the table and figure are
:mod:`astrobot_mnf.paper.sensitivity_report`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.errors import InputError
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.confined_mnf import ConfinedMNF
from astrobot_mnf.paper.metrics import (
    arrival_times,
    budget_censored,
    kappa_over_seeds,
    kappa_paper,
    mean_ci,
)
from astrobot_mnf.potentials.dnf import DecentralizedNF
from astrobot_mnf.validation import numbers_above

SENSITIVITY = "sensitivity"
#: Step factors of the gamma sweep; 1e6 is the tables' normalized gain.
GAMMAS = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, sc.NORMALIZED_GAIN)
#: The fixed step factor of the factor changes that only a fixed gamma can show
#: (beta); 10 is where the shared-gamma kappa is nearest the paper's.
FIXED_GAMMA = 10.0
_FACTORS = (
    ("lambda1 x0.5", "lambda1", 0.5),
    ("lambda1 x2", "lambda1", 2.0),
    ("lambda2 x0.5", "lambda2", 0.5),
    ("lambda2 x2", "lambda2", 2.0),
    ("lambda3 = 0", "lambda3", 0.0),
    ("lambda3 x2", "lambda3", 2.0),
    ("beta x0.5", "beta", 0.5),
    ("beta x2", "beta", 2.0),
)
#: One-at-a-time variations: (name, what, value, gamma); "x" scales the paper's
#: factor; gamma None is the normalized convention.
VARIATIONS = (
    ("base", None, None, None),
    *((name, what, value, None) for name, what, value in _FACTORS),
    ("agent radius 0.15", "agent_radius", 0.15, None),
    ("agent radius 0.25", "agent_radius", 0.25, None),
    ("obstacle radius 0.3", "obstacle_radius", 0.3, None),
    ("obstacle radius 0.5", "obstacle_radius", 0.5, None),
    (f"base, gamma {FIXED_GAMMA:g}", None, None, FIXED_GAMMA),
    *((f"{name}, gamma {FIXED_GAMMA:g}", what, v, FIXED_GAMMA) for name, what, v in _FACTORS),
)
COLUMNS = (0, 1)


def check_columns(columns) -> tuple[int, ...]:
    """Table 1 column indices, or InputError naming ``--columns`` and the bad value."""
    out = []
    for c in columns:
        if c not in range(len(sc.TABLE1)):
            raise InputError(f"--columns: each must be 0-{len(sc.TABLE1) - 1}, got {c!r}")
        out.append(int(c))
    if not out:
        raise InputError("--columns: give at least one column")
    return tuple(sorted(set(out)))


def check_gammas(gammas) -> tuple[float, ...]:
    """The step factors as floats, or InputError naming ``--gammas`` and the bad value."""
    return numbers_above("--gammas", gammas, 0.0)


def check_options(opts: dict) -> dict:
    """The study's options checked (columns, gammas), with the list of changes: a seed
    file made with another list is rerun, not mixed in."""
    return {
        **opts,
        "columns": list(check_columns(opts["columns"])),
        "gammas": list(check_gammas(opts["gammas"])),
        "variations": [v[0] for v in VARIATIONS],
    }


def gamma_config(gamma: float, max_steps: int):
    """Algorithm 1 with step factor ``gamma``, otherwise the tables' settings."""
    return replace(sc.coordinator_config("MNF", "normalized", max_steps), gamma=float(gamma))


def _run(scene, pot, q0, cfg, budget: int) -> tuple[object, dict]:
    run = coordinate(scene, ex.GradientOnly(pot), cfg, q0)
    times, t_end = arrival_times(run)
    reached = np.asarray(run.reached, dtype=bool)
    out = {
        "completeness": float(reached.mean()),
        "collisions": int(run.collisions),
        "t_max": float(np.nanmax(times)) if reached.all() else None,
        "t_end": t_end,
        "steps": int(run.steps),
    }
    out["budget_censored"] = budget_censored(out, budget)
    return run, out


def _pair(scene, mnf, dnf_run, q0, cfg, budget) -> dict:
    run_m, sum_m = _run(scene, mnf, q0, cfg, budget)
    run_d, sum_d = dnf_run
    return {"mnf": sum_m, "dnf": sum_d, "kappa_paper": kappa_paper(run_m, run_d)}


def _mnf(setup: sc.Setup, what: str | None, value) -> ConfinedMNF:
    """The tables' MNF, with one factor of the column scaled when ``what`` names one."""
    if what in ("lambda1", "lambda2", "lambda3", "beta"):
        params = sc.mnf_params(setup)
        return ex.confined_mnf(
            setup, params=replace(params, **{what: getattr(params, what) * value})
        )
    return ex.confined_mnf(setup)


class _Column:
    """One column's scenario for one seed, with its DNF runs cached per (scene, gamma)."""

    def __init__(self, column: int, seed: int, budget: int):
        self.setup = sc.TABLE1[column]
        self.seed = sc.table1_scene_seed(column, seed)
        self.budget = budget
        self.scene, self.q0 = sc.make_scenario(self.setup, self.seed)
        ex.memoize_distances(self.scene)
        self.scenes = {None: self.scene}
        self.dnf_runs = {}

    def variant(self, what: str | None, value):
        """The scene with one radius changed (``what``), or the column's own scene."""
        key = (what, value) if what in ("agent_radius", "obstacle_radius") else None
        if key not in self.scenes:
            scene, _ = sc.make_scenario(self.setup, self.seed, **{what: value})
            ex.memoize_distances(scene)
            self.scenes[key] = scene
        return key, self.scenes[key]

    def pair(self, key, mnf, gamma: float) -> dict:
        """The MNF on scene ``key`` at ``gamma`` against the DNF there (run once)."""
        scene, cfg = self.scenes[key], gamma_config(gamma, self.budget)
        if (key, cfg.gamma) not in self.dnf_runs:
            dnf = DecentralizedNF(sc.DNF_BASELINE)
            self.dnf_runs[(key, cfg.gamma)] = _run(scene, dnf, self.q0, cfg, self.budget)
        return _pair(scene, mnf, self.dnf_runs[(key, cfg.gamma)], self.q0, cfg, self.budget)


def column_entry(column: int, seed: int, options: dict) -> dict:
    """The gamma sweep and every variation of one Table 1 column for ``seed``."""
    col = _Column(column, seed, options["max_steps"])
    base = ex.confined_mnf(col.setup)
    base.prepare(col.scene, col.q0)
    gammas = [{"gamma": float(g), **col.pair(None, base, g)} for g in options["gammas"]]
    variations = []
    for name, what, value, gamma in VARIATIONS:
        t0 = time.perf_counter()
        key, scene = col.variant(what, value)
        mnf = base if what is None else _mnf(col.setup, what, value)
        mnf.prepare(scene, col.q0)
        entry = col.pair(key, mnf, sc.NORMALIZED_GAIN if gamma is None else gamma)
        entry.update(name=name, alpha_median=float(np.median(mnf.alpha)),
                     wall_s=time.perf_counter() - t0)  # fmt: skip
        variations.append(entry)
    return {"column": column, "gammas": gammas, "variations": variations}


def sensitivity_seed(seed: int, options: dict) -> dict:
    """Entry point of a worker: every study of the chosen columns for one seed."""
    t0 = time.perf_counter()
    columns = [column_entry(c, seed, options) for c in options["columns"]]
    return {
        "table": SENSITIVITY,
        "seed": int(seed),
        "columns": columns,
        "wall_s": time.perf_counter() - t0,
        "options": dict(options),
    }


def summarize(entries: list[dict]) -> dict:
    """One (column, gamma or variation) over the seeds: completeness, censoring, kappa."""
    out = kappa_over_seeds(entries)
    for m in ("mnf", "dnf"):
        out[m] = {
            "completeness": mean_ci([e[m]["completeness"] for e in entries]),
            "complete_seeds": sum(e[m]["completeness"] == 1.0 for e in entries),
            "budget_censored": sum(e[m]["budget_censored"] for e in entries),
            "collisions": int(sum(e[m]["collisions"] for e in entries)),
        }
    return out


def aggregate(rows: list[dict]) -> dict:
    """Per column: the gamma sweep and the variations, each summarized over the seeds."""
    data = {"table": SENSITIVITY, "seeds": [r["seed"] for r in rows], "columns": []}
    if not rows:
        return data
    for k, first in enumerate(rows[0]["columns"]):
        setup = sc.TABLE1[first["column"]]
        col = [r["columns"][k] for r in rows]
        data["columns"].append(
            {
                "label": f"{setup.agents}/{setup.obstacles}",
                "paper_kappa": sc.TABLE1_PAPER[first["column"]][0],
                "seeds": len(col),
                "gammas": [
                    dict(summarize([e["gammas"][j] for e in col]), gamma=g["gamma"])
                    for j, g in enumerate(first["gammas"])
                ],
                "variations": [
                    dict(
                        summarize([e["variations"][j] for e in col]),
                        name=v["name"],
                        alpha_median=float(
                            np.median([e["variations"][j]["alpha_median"] for e in col])
                        ),
                    )  # fmt: skip
                    for j, v in enumerate(first["variations"])
                ],
            }
        )
    return data
