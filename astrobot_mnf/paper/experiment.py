"""One seed of a paper table: every column's MNF and DNF runs under both time conventions.

The unit of work of :mod:`astrobot_mnf.paper.engine`. A seed of Table 1 is one
random scenario per column (scene seed ``1000 * (column + 1) + seed``, as before).
A seed of Table 2 is *one* swarm (scene seed ``5000 + seed``) shared by every
coalition count and by the control columns, so the coalition effect is not mixed
with scenario differences; the DNF does not depend on coalitions and runs once.
"""

from __future__ import annotations

import time

import numpy as np

from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.confined_mnf import ConfinedMNF
from astrobot_mnf.paper.flow import gradient_flow
from astrobot_mnf.paper.metrics import (
    arrival_quantiles,
    arrival_times,
    completeness,
    kappa_common_agents,
    kappa_paper,
)
from astrobot_mnf.potentials import Association
from astrobot_mnf.potentials.confinement import ALPHA_MIN
from astrobot_mnf.potentials.dnf import DecentralizedNF

TABLE2_SWARM_SEED = 5000


def confined_mnf(
    setup: sc.Setup,
    peer_mode: str = "zero",
    solution=None,
    params=None,
    alpha=None,
    coalitions=None,
) -> ConfinedMNF:
    """The tables' MNF for one column: ``alpha`` (default ``sc.MNF_ALPHA``) for every agent.

    ``alpha`` is a number (the tuned fixed alpha, :mod:`astrobot_mnf.paper.tuning`;
    each agent's confinement at it is still checked) or ``"solved"``: alpha solved
    per agent on the fine grid with S_i = 0, up to ``sc.ALPHA_SEARCH_MAX`` (1024) with
    no contact cap (``sc.CONTACT_CLEARANCE`` is None): the tables' clearance-limited
    steps keep the runs contact-free instead. The walls are obstacles
    (``sc.MNF_WALLS``), as for the DNF. ``params`` replaces the column's factors,
    ``coalitions`` its association (default :func:`association`).
    """
    alpha = sc.MNF_ALPHA if alpha is None else alpha
    lo, hi = (ALPHA_MIN, sc.ALPHA_SEARCH_MAX) if alpha == "solved" else (alpha, alpha)
    return ConfinedMNF(
        params or sc.mnf_params(setup),
        coalitions or association(setup),
        peer_mode=peer_mode,
        spacing=sc.CP_SPACING,
        clearance=sc.CONTACT_CLEARANCE,
        solution=solution,
        walls=sc.MNF_WALLS,
        alpha_min=lo,
        alpha_max=hi,
    )


def association(setup: sc.Setup) -> Association:
    """Total association for one coalition, else ``Association.uniform``."""
    if setup.coalitions == 1:
        return Association.total(setup.agents)
    return Association.uniform(setup.agents, setup.coalitions)


class GradientOnly:
    """A potential seen through its gradient only: ``value`` returns zeros.

    Algorithm 1 records every agent's potential at every step, which costs as much
    as the gradient; the tables never read it.
    """

    def __init__(self, potential):
        self.potential = potential
        self.name = potential.name

    def prepare(self, scene, q0) -> None:
        """Delegate to the wrapped potential."""
        self.potential.prepare(scene, q0)

    def gradient(self, q, dist):
        """The wrapped potential's gradient."""
        return self.potential.gradient(q, dist)

    def value(self, q, dist):
        """Zeros (not recorded)."""
        return np.zeros(len(q))


def memoize_distances(scene):
    """Let ``scene.distances`` reuse its last answer for an equal configuration.

    Algorithm 1 asks for the distances of a configuration and then counts its
    contacts, which asks again; this halves that work. Keyed by the array's bytes,
    so an in-place change of ``q`` is a new configuration.
    """
    compute = type(scene).distances.__get__(scene)
    last: dict = {}

    def distances(q):
        key = np.asarray(q, dtype=float).tobytes()
        if last.get("key") != key:
            last["key"], last["value"] = key, compute(q)
        return last["value"]

    scene.distances = distances
    return scene


def run_once(scene, potential, q0, convention: str, options: dict):
    """One run of ``potential`` under ``convention``; returns (run, JSON summary)."""
    t0 = time.perf_counter()
    if convention == "normalized":
        cfg = sc.coordinator_config(potential.name, "normalized", options["max_steps"])
        run = coordinate(scene, GradientOnly(potential), cfg, q0)
    else:
        run = gradient_flow(scene, potential, sc.flow_config(options["flow_max_steps"]), q0)
    times, t_end = arrival_times(run)
    reached = np.asarray(run.reached, dtype=bool)
    summary = {
        "completeness": completeness(run),
        "reached": int(reached.sum()),
        "agents": int(reached.size),
        "collisions": int(run.collisions),
        "t_max": float(np.nanmax(times)) if reached.any() else None,
        "t_quantiles": arrival_quantiles(times),
        "t_end": t_end,
        "steps": int(run.steps),
        "censored_agents": int((~reached).sum()),
        "wall_s": time.perf_counter() - t0,
    }
    return run, summary


def compare(scene, mnf, dnf_runs: dict, q0, options: dict, conventions=sc.CONVENTIONS) -> dict:
    """MNF under each convention next to the given DNF runs, with both kappas."""
    out = {}
    for conv in conventions:
        run_m, sum_m = run_once(scene, mnf, q0, conv, options)
        run_d, sum_d = dnf_runs[conv]
        k_common = kappa_common_agents(run_m, run_d)
        out[conv] = {
            "mnf": sum_m,
            "dnf": sum_d,
            "kappa_paper": kappa_paper(run_m, run_d),
            "kappa_common_agents": k_common if np.isfinite(k_common) else None,
        }
    return out


def dnf_runs(scene, q0, options: dict) -> dict:
    """The DNF baseline under both conventions."""
    return {
        conv: run_once(scene, DecentralizedNF(sc.DNF_BASELINE), q0, conv, options)
        for conv in sc.CONVENTIONS
    }


def table1_seed(seed: int, options: dict) -> dict:
    """Every Table 1 column for one seed (plus the S_i-resolved ablation on early seeds)."""
    columns = []
    for c, setup in enumerate(sc.TABLE1):
        scene, q0 = sc.make_scenario(setup, sc.table1_scene_seed(c, seed))
        memoize_distances(scene)
        t0 = time.perf_counter()
        mnf = confined_mnf(setup)
        mnf.prepare(scene, q0)
        entry = {"column": c, "alpha": mnf.report(), "solve_s": time.perf_counter() - t0}
        dnf = dnf_runs(scene, q0, options)
        entry["runs"] = compare(scene, mnf, dnf, q0, options)
        if seed < options.get("ablation_seeds", 0):
            t0 = time.perf_counter()
            res = confined_mnf(setup, "resolved", alpha="solved")
            res.prepare(scene, q0)
            entry["resolved"] = {
                "alpha": res.report(),
                "solve_s": time.perf_counter() - t0,
                "runs": compare(scene, res, dnf, q0, options),
            }
        columns.append(entry)
    return {"table": 1, "seed": int(seed), "columns": columns}


def table2_seed(seed: int, options: dict) -> dict:
    """Every Table 2 column and control column on one shared swarm."""
    base = sc.TABLE2[0]
    scene, q0 = sc.make_scenario(base, TABLE2_SWARM_SEED + seed)
    memoize_distances(scene)
    dnf = dnf_runs(scene, q0, options)
    solved: dict[float, ConfinedMNF] = {}
    out = {"table": 2, "seed": int(seed), "columns": [], "control": []}
    for key, setups in (("columns", sc.TABLE2), ("control", sc.TABLE2_CONTROL)):
        for c, setup in enumerate(setups):
            t0 = time.perf_counter()
            same = [e for e in out["columns"] if sc.TABLE2[e["column"]] == setup]
            if key == "control" and same:  # a control column equal to a main column
                out[key].append(dict(same[0], column=c))
                continue
            mnf = confined_mnf(setup, solution=solved.get(setup.lambda2))
            mnf.prepare(scene, q0)
            solved.setdefault(setup.lambda2, mnf)
            entry = {"column": c, "alpha": mnf.report(), "solve_s": time.perf_counter() - t0}
            entry["runs"] = compare(scene, mnf, dnf, q0, options)
            out[key].append(entry)
    return out


def run_seed(table: int, seed: int, options: dict) -> dict:
    """Entry point of a worker: one seed of ``table`` (1 or 2)."""
    t0 = time.perf_counter()
    out = table1_seed(seed, options) if table == 1 else table2_seed(seed, options)
    out["wall_s"] = time.perf_counter() - t0
    out["options"] = dict(options)
    return out
