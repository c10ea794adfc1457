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
    methods rerun on the changed scene, the centres unchanged).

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
from astrobot_mnf.paper.metrics import arrival_times, kappa_paper, mean_ci
from astrobot_mnf.potentials.dnf import DecentralizedNF

SENSITIVITY = "sensitivity"
#: Step factors of the gamma sweep; 1e6 is the tables' normalized gain.
GAMMAS = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, sc.NORMALIZED_GAIN)
#: One-at-a-time variations: (name, what, value); "x" scales the paper's factor.
VARIATIONS = (
    ("base", None, None),
    ("lambda1 x0.5", "lambda1", 0.5),
    ("lambda1 x2", "lambda1", 2.0),
    ("lambda2 x0.5", "lambda2", 0.5),
    ("lambda2 x2", "lambda2", 2.0),
    ("lambda3 = 0", "lambda3", 0.0),
    ("lambda3 x2", "lambda3", 2.0),
    ("beta x0.5", "beta", 0.5),
    ("beta x2", "beta", 2.0),
    ("agent radius 0.15", "agent_radius", 0.15),
    ("agent radius 0.25", "agent_radius", 0.25),
    ("obstacle radius 0.3", "obstacle_radius", 0.3),
    ("obstacle radius 0.5", "obstacle_radius", 0.5),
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
    out = []
    for g in gammas:
        if not (np.isfinite(g) and g > 0):
            raise InputError(f"--gammas: every gamma must be a finite number > 0, got {g!r}")
        out.append(float(g))
    if not out:
        raise InputError("--gammas: give at least one gamma")
    return tuple(out)


def gamma_config(gamma: float, max_steps: int):
    """Algorithm 1 with step factor ``gamma``, otherwise the tables' settings."""
    return replace(sc.coordinator_config("MNF", "normalized", max_steps), gamma=float(gamma))


def _run(scene, pot, q0, cfg, budget: int) -> tuple[object, dict]:
    run = coordinate(scene, ex.GradientOnly(pot), cfg, q0)
    times, t_end = arrival_times(run)
    reached = np.asarray(run.reached, dtype=bool)
    return run, {
        "completeness": float(reached.mean()),
        "collisions": int(run.collisions),
        "t_max": float(np.nanmax(times)) if reached.all() else None,
        "t_end": t_end,
        "steps": int(run.steps),
        "budget_censored": bool(run.steps >= budget and not reached.all()),
    }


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


def column_entry(column: int, seed: int, options: dict) -> dict:
    """The gamma sweep and every variation of one Table 1 column for ``seed``.

    Long because it is the two studies' loops over one scenario, kept together so
    that both reuse the column's scene, DNF runs and alpha solve.
    """
    setup = sc.TABLE1[column]
    budget = options["max_steps"]
    scene, q0 = sc.make_scenario(setup, 1000 * (column + 1) + seed)
    ex.memoize_distances(scene)
    base = ex.confined_mnf(setup)
    base.prepare(scene, q0)
    cfg = gamma_config(sc.NORMALIZED_GAIN, budget)
    dnf_base = _run(scene, DecentralizedNF(sc.DNF_BASELINE), q0, cfg, budget)
    gammas = []
    for gamma in options["gammas"]:
        gcfg = gamma_config(gamma, budget)
        dnf = dnf_base if gcfg == cfg else _run(scene, DecentralizedNF(sc.DNF_BASELINE), q0,
                                                gcfg, budget)  # fmt: skip
        gammas.append({"gamma": float(gamma), **_pair(scene, base, dnf, q0, gcfg, budget)})
    variations = []
    for name, what, value in VARIATIONS:
        t0 = time.perf_counter()
        if what in ("agent_radius", "obstacle_radius"):
            vscene, _ = sc.make_scenario(setup, 1000 * (column + 1) + seed, **{what: value})
            ex.memoize_distances(vscene)
            dnf = _run(vscene, DecentralizedNF(sc.DNF_BASELINE), q0, cfg, budget)
        else:
            vscene, dnf = scene, dnf_base
        mnf = base if what is None else _mnf(setup, what, value)
        mnf.prepare(vscene, q0)
        entry = _pair(vscene, mnf, dnf, q0, cfg, budget)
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
    kinds = [e["kappa_paper"]["kind"] for e in entries]
    exact = [e["kappa_paper"]["value"] for e in entries if e["kappa_paper"]["kind"] == "exact"]
    out = {"kappa_paper": mean_ci(exact)}
    out["kappa_kinds"] = {k: kinds.count(k) for k in ("exact", "upper", "lower", "undefined")}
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
