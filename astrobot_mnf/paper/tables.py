"""Tables 1-2 of the seed paper: run MNF and DNF on seeded scenarios, summarise."""

from __future__ import annotations

import time

import numpy as np

from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.metrics import kappa
from astrobot_mnf.potentials import DNF, MNF, Association


def run_scenario(setup: sc.Setup, seed: int, max_steps: int = 4000) -> dict:
    """MNF and DNF on one seeded scenario; a JSON-ready entry with ``kappa``."""
    scene, q0 = sc.make_scenario(setup, seed)
    assoc = (
        Association.total(setup.agents)
        if setup.coalitions == 1
        else Association.uniform(setup.agents, setup.coalitions)
    )
    t0 = time.perf_counter()
    mnf = MNF(sc.mnf_params(setup), assoc)
    rm = coordinate(scene, mnf, sc.coordinator_config("MNF", max_steps), q0)
    rd = coordinate(scene, DNF(sc.dnf_params()), sc.coordinator_config("DNF", max_steps), q0)
    k = kappa(rm, rd)
    return {
        "seed": int(seed),
        "kappa": None if not np.isfinite(k) else k,
        "alpha_dagger_mean": float(np.mean(mnf.alpha)),
        "alpha_dagger_median": float(np.median(mnf.alpha)),
        "alpha_dagger_verified": float(np.mean([s.verified for s in mnf.solves])),
        "mnf": rm.summary(),
        "dnf": rd.summary(),
        "wall_s": time.perf_counter() - t0,
    }


def run_table(which: int, seeds: int = 2, max_steps: int = 4000) -> dict:
    """Table ``which`` (1 or 2) over ``seeds`` random scenarios per column."""
    setups = sc.TABLE1 if which == 1 else sc.TABLE2
    columns = []
    for c, setup in enumerate(setups):
        entries = [run_scenario(setup, 1000 * (c + 1) + s, max_steps) for s in range(seeds)]
        ks = np.array([e["kappa"] for e in entries if e["kappa"] is not None], dtype=float)
        paper = sc.TABLE1_PAPER[c] if which == 1 else (sc.TABLE2_PAPER[c], None)
        columns.append(
            {
                "agents": setup.agents,
                "obstacles": setup.obstacles,
                "area": list(setup.area),
                "coalitions": setup.coalitions,
                "lambda2": setup.lambda2,
                "lambda3": setup.lambda3,
                "beta": sc.BETA,
                "lambda1": sc.LAMBDA1,
                "kappa_mean": float(ks.mean()) if ks.size else None,
                "kappa_std": float(ks.std()) if ks.size else None,
                "alpha_dagger_median": float(
                    np.median([e["alpha_dagger_median"] for e in entries])
                ),
                "mnf_completeness": float(np.mean([e["mnf"]["completeness"] for e in entries])),
                "dnf_completeness": float(np.mean([e["dnf"]["completeness"] for e in entries])),
                "collisions_mnf": int(sum(e["mnf"]["collisions"] for e in entries)),
                "collisions_dnf": int(sum(e["dnf"]["collisions"] for e in entries)),
                "paper_kappa": paper[0],
                "paper_alpha_dagger": paper[1],
                "scenarios": entries,
            }
        )
    return {"table": which, "seeds": seeds, "max_steps": max_steps, "columns": columns}


def format_table(data: dict) -> str:
    """Plain-text rendering of :func:`run_table` output."""
    head = "coalitions" if data["table"] == 2 else "agents/obst"
    lines = [
        f"Table {data['table']} ({data['seeds']} seeds per column)",
        f"{head:>12} {'kappa':>14} {'paper':>6} {'alpha-dag':>9} {'paper':>6} "
        f"{'compl MNF':>9} {'compl DNF':>9} {'coll':>5}",
    ]
    for c in data["columns"]:
        label = str(c["coalitions"]) if data["table"] == 2 else f"{c['agents']}/{c['obstacles']}"
        k = f"{c['kappa_mean']:.3f}+-{c['kappa_std']:.3f}" if c["kappa_mean"] is not None else "n/a"
        pa = c["paper_alpha_dagger"]
        lines.append(
            f"{label:>12} {k:>14} {c['paper_kappa']:>6.3f} "
            f"{c['alpha_dagger_median']:>9.2f} {pa if pa else '-':>6} "
            f"{c['mnf_completeness']:>9.2f} {c['dnf_completeness']:>9.2f} "
            f"{c['collisions_mnf'] + c['collisions_dnf']:>5}"
        )
    return "\n".join(lines)
