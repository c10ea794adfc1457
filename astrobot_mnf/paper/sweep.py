"""Table 1's MNF against its confinement factor: the paper's alpha-dagger, fixed alphas, ours.

One seed of the sweep runs every Table 1 column on the same scenario as Table 1
(scene seed ``1000 * (column + 1) + seed``) under the normalized convention
(Algorithm 1, constant speed), once per alpha setting:

``"paper"``
    the paper's alpha-dagger of that column (Table 1: 5.396 / 7.410 / 8.198 / 7.364),
    the same for every agent;
a number
    that fixed alpha for every agent (``MNFParams(alpha=...)``);
``"solved"``
    the per-agent solve (:func:`astrobot_mnf.paper.experiment.confined_mnf` with
    ``alpha="solved"``; the tables' MNF before issue 27).

Each setting runs twice: with the tables' clearance-limited steps (completeness,
kappa against the column's DNF run, contacts) and with plain clipped steps
(``clearance_fraction=None``: the contacts the potential alone lets happen). The DNF
runs once per column, as in the tables (:func:`astrobot_mnf.paper.experiment.run_once`).
The seeds run on the tables' engine (:func:`astrobot_mnf.paper.engine.run_seeds`,
results in ``out/sweep/seed_NNNN.json``) through
:func:`astrobot_mnf.paper.tables.run_sweep`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.metrics import kappa_over_seeds, kappa_paper, mean_ci
from astrobot_mnf.potentials import MNF
from astrobot_mnf.potentials.dnf import DecentralizedNF
from astrobot_mnf.validation import numbers_above

#: The issue's fixed alphas; 1 itself is refused by ``MNFParams`` (alpha > 1), so 1.01.
ALPHAS = (1.01, 2.0, 5.0, 8.0, 16.0, 64.0, 256.0, 1024.0)
SWEEP = "sweep"


def settings(alphas=ALPHAS) -> list:
    """The alpha settings in table order: the paper's, the fixed ones ascending, ours."""
    return ["paper", *sorted(float(a) for a in alphas), "solved"]


def check_alphas(alphas) -> tuple[float, ...]:
    """The fixed alphas as floats, or InputError naming ``--alphas`` and the bad value."""
    return numbers_above("--alphas", alphas, 1.0)


def check_options(opts: dict) -> dict:
    """The sweep's options with the alphas checked (:func:`check_alphas`)."""
    return {**opts, "alphas": list(check_alphas(opts["alphas"]))}


def potential(setup: sc.Setup, column: int, setting):
    """The MNF of one column for one alpha setting (unprepared)."""
    if setting == "solved":
        return ex.confined_mnf(setup, alpha="solved")
    alpha = sc.TABLE1_PAPER[column][1] if setting == "paper" else float(setting)
    params = replace(sc.mnf_params(setup), alpha=alpha)
    return MNF(params, ex.association(setup), walls=sc.MNF_WALLS)


def plain_steps(scene, pot, q0, max_steps: int) -> dict:
    """Algorithm 1 with plain clipped steps (no clearance limit): contacts, completeness."""
    cfg = replace(sc.coordinator_config("MNF", "normalized", max_steps), clearance_fraction=None)
    run = coordinate(scene, ex.GradientOnly(pot), cfg, q0)
    return {"completeness": float(np.mean(run.reached)), "collisions": int(run.collisions)}


def column_entry(column: int, seed: int, options: dict) -> dict:
    """Every alpha setting of one Table 1 column on its scenario for ``seed``."""
    setup = sc.TABLE1[column]
    scene, q0 = sc.make_scenario(setup, sc.table1_scene_seed(column, seed))
    ex.memoize_distances(scene)
    run_d, sum_d = ex.run_once(scene, DecentralizedNF(sc.DNF_BASELINE), q0, "normalized", options)
    entry = {"column": column, "dnf": sum_d, "settings": []}
    for setting in settings(options["alphas"]):
        t0 = time.perf_counter()
        pot = potential(setup, column, setting)
        pot.prepare(scene, q0)
        run_m, sum_m = ex.run_once(scene, pot, q0, "normalized", options)
        entry["settings"].append(
            {
                "setting": setting,
                "alpha_median": float(np.median(pot.alpha)),
                "mnf": sum_m,
                "kappa_paper": kappa_paper(run_m, run_d),
                "plain": plain_steps(scene, pot, q0, options["max_steps"]),
                "wall_s": time.perf_counter() - t0,
            }
        )
    return entry


def sweep_seed(seed: int, options: dict) -> dict:
    """Entry point of a worker: every column and alpha setting for one seed."""
    t0 = time.perf_counter()
    columns = [column_entry(c, seed, options) for c in range(len(sc.TABLE1))]
    return {
        "table": SWEEP,
        "seed": int(seed),
        "columns": columns,
        "wall_s": time.perf_counter() - t0,
        "options": dict(options),
    }


def _setting_summary(entries: list[dict], dnf: list[float]) -> dict:
    """One (column, setting) over the seeds; ``dnf`` the DNF's completeness per seed."""

    def bound(kind):
        vals = [e["kappa_paper"]["value"] for e in entries if e["kappa_paper"]["kind"] == kind]
        vals = [v for v in vals if v is not None]
        return float(np.median(vals)) if vals else None

    mnf = [e["mnf"]["completeness"] for e in entries]
    return {
        "setting": entries[0]["setting"],
        "alpha_median": float(np.median([e["alpha_median"] for e in entries])),
        "completeness": mean_ci(mnf),
        # paired by seed (same scenario): the MNF's lead in completeness over the DNF
        "completeness_minus_dnf": mean_ci([m - d for m, d in zip(mnf, dnf, strict=True)]),
        "complete_seeds": sum(e["mnf"]["completeness"] == 1.0 for e in entries),
        "collisions": int(sum(e["mnf"]["collisions"] for e in entries)),
        "plain_collisions": int(sum(e["plain"]["collisions"] for e in entries)),
        "plain_completeness": mean_ci([e["plain"]["completeness"] for e in entries]),
        **kappa_over_seeds(entries),
        "kappa_upper_bound_median": bound("upper"),
        "kappa_lower_bound_median": bound("lower"),
        "t_max": mean_ci([e["mnf"]["t_max"] for e in entries]),
    }


def aggregate(rows: list[dict]) -> dict:
    """Per column: the DNF's completeness and every setting's summary over the seeds."""
    data = {"table": SWEEP, "seeds": [r["seed"] for r in rows], "columns": []}
    if not rows:
        return data
    for c, setup in enumerate(sc.TABLE1):
        col = [r["columns"][c] for r in rows]
        data["columns"].append(
            {
                "label": f"{setup.agents}/{setup.obstacles}",
                "paper_kappa": sc.TABLE1_PAPER[c][0],
                "paper_alpha_dagger": sc.TABLE1_PAPER[c][1],
                "seeds": len(col),
                "dnf_completeness": mean_ci([e["dnf"]["completeness"] for e in col]),
                "dnf_complete_seeds": sum(e["dnf"]["completeness"] == 1.0 for e in col),
                "settings": [
                    _setting_summary(
                        [e["settings"][k] for e in col], [e["dnf"]["completeness"] for e in col]
                    )
                    for k in range(len(col[0]["settings"]))
                ],
            }
        )
    return data
