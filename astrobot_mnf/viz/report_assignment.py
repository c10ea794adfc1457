"""What the report of an assignment batch says (numbers and table cells; no drawing).

An assignment batch (``astrobot-mnf assign-batch``) holds one row per catalog
density, method and field seed. The report groups the rows by density and method:
robots with a target, weight against its upper bound (gap), planned completeness,
collisions, rounds and wall time; and it pairs the ILP and greedy rows of the same
density and seed (the same catalog) to compare their weights.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.viz.report import stats
from astrobot_mnf.viz.report_md import pct


def _idle_reasons(s: dict) -> list[str]:
    """The idle reasons the file counts (columns ``idle_<reason>``), in column order."""
    return [n[len("idle_") :] for n in s if n.startswith("idle_")]


def _counts(values) -> dict:
    keys, n = np.unique(values, return_counts=True)
    return {str(k): int(c) for k, c in zip(keys, n, strict=True)}


def _groups(s: dict):
    """``(density, method, mask)`` per density (ascending) and method (batch order)."""
    dens, meth = s["param_density"], s["param_method"]
    methods = list(dict.fromkeys(str(m) for m in meth))
    for d in sorted(set(dens.tolist())):
        for m in methods:
            sel = (dens == d) & (meth == m)
            if sel.any():
                yield float(d), m, sel


def _group_row(s: dict, d: float, m: str, sel: np.ndarray) -> dict:
    comp = s["planned_completeness"][sel]
    return {
        "density": d,
        "method": m,
        "catalogs": int(sel.sum()),
        "catalog": int(np.median(s["catalog"][sel])),
        "assigned_fraction": stats(s["assigned_fraction"][sel]),
        "assigned": stats(s["assigned"][sel]),
        "weight": stats(s["weight"][sel]),
        "weight_upper_bound": stats(s["weight_upper_bound"][sel]),
        "gap": stats(s["gap"][sel]),
        "planned_completeness": stats(comp),
        "planned": int(np.isfinite(comp).sum()),
        "collisions": int(np.maximum(s["collisions"][sel], 0).sum()),
        "rounds_max": int(s["rounds"][sel].max()),
        "given_up": int(s["given_up"][sel].sum()),
        "wall_s": stats(s["wall_s"][sel]),
        "status": _counts(s["status"][sel]),
        "idle": {
            r: int(s[f"idle_{r}"][sel].sum()) for r in _idle_reasons(s) if s[f"idle_{r}"][sel].any()
        },
    }


def paired(s: dict) -> dict:
    """ILP against greedy on the same catalogs (same density and field seed).

    Returns
    -------
    dict
        ``pairs``, ``ilp_ge_greedy`` (pairs where the ILP weight is at least
        greedy's, to 1e-9) and per density the greedy/ILP weight ratios.
    """
    by: dict = {}
    for i in range(len(s["job"])):
        key = (float(s["param_density"][i]), int(s["seed"][i]))
        by.setdefault(key, {})[str(s["param_method"][i])] = float(s["weight"][i])
    both = {k: v for k, v in by.items() if "ilp" in v and "greedy" in v}
    ratios: dict = {}
    for (d, _), v in sorted(both.items()):
        ratios.setdefault(d, []).append(v["greedy"] / v["ilp"] if v["ilp"] > 0 else np.nan)
    return {
        "pairs": len(both),
        "ilp_ge_greedy": sum(v["ilp"] >= v["greedy"] - 1e-9 for v in both.values()),
        "ratio": [{"density": d, **stats(r)} for d, r in ratios.items()],
    }


def assignment_facts(batch) -> dict:
    """The numbers of an assignment batch's report (JSON-ready).

    Parameters
    ----------
    batch : astrobot_mnf.store.batch_file.Batch
        An assignment batch (``batch.kind == "assignment"``) with finished jobs.
    """
    s = batch.summary
    spec = batch.attrs.get("spec", {})
    return {
        "kind": "assignment",
        "robots": int(s["robots"][0]),
        "assign": spec.get("assign", {}),
        "groups": [_group_row(s, d, m, sel) for d, m, sel in _groups(s)],
        "paired": paired(s),
        "collisions": int(np.maximum(s["collisions"], 0).sum()),
        "unexplained_idle": int(s["idle_unexplained"].sum()),
        "wall_s_per_job": stats(s["wall_s"]),
    }


GROUP_HEADER = (
    "targets / robot",
    "catalog",
    "method",
    "catalogs",
    "robots with a target",
    "weight (mean)",
    "gap (max)",
    "planned completeness (min)",
    "collisions",
    "rounds (max)",
    "wall s (median)",
)


def _range(st: dict, scale=100.0) -> str:
    if not st.get("n"):
        return "n/a"
    lo, hi = st["min"] * scale, st["max"] * scale
    span = f" ({lo:.1f}-{hi:.1f})" if hi - lo >= 0.05 else ""
    return f"{st['mean'] * scale:.1f} %{span}"


def group_cells(g: dict) -> tuple:
    """One row of the density x method table, as text cells (:data:`GROUP_HEADER`)."""
    comp = g["planned_completeness"]
    return (
        f"{g['density']:g}",
        str(g["catalog"]),
        g["method"],
        str(g["catalogs"]),
        _range(g["assigned_fraction"]),
        f"{g['weight']['mean']:.1f}",
        pct(g["gap"]["max"]),
        pct(comp["min"]) if comp.get("n") else "not planned",
        str(g["collisions"]),
        str(g["rounds_max"]),
        f"{g['wall_s']['median']:.2f}",
    )


def paired_text(r: dict) -> str:
    """One sentence on ILP versus greedy over the paired catalogs."""
    p = r["paired"]
    if not p["pairs"]:
        return "No catalog was solved by both methods."
    worst = min((x["min"] for x in p["ratio"] if x.get("n")), default=float("nan"))
    return (
        f"ILP weight >= greedy weight on {p['ilp_ge_greedy']} of {p['pairs']} catalogs "
        f"solved by both; greedy reaches {100 * worst:.1f} % of the ILP weight at worst."
    )


def idle_rows(r: dict) -> list[tuple]:
    """``(targets / robot, method, idle robots by reason)`` per group with idle robots."""
    return [
        (f"{g['density']:g}", g["method"], ", ".join(f"{k} {v}" for k, v in g["idle"].items()))
        for g in r["groups"]
        if g["idle"]
    ]
