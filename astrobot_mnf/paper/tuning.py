"""The same tuning budget for both methods: 9 candidate settings each, on held-out seeds.

``astrobot-mnf paper tune --seeds 3`` runs, on the tables' engine (results in
``out/tuning/seed_NNNN.json``, resumable, ``--workers``), every candidate of both
methods on the tuning scenarios: Table 1's four columns with scene seed
``900 + s`` (disjoint from the table seeds ``1000 (c + 1) + s``), under the tables'
normalized convention with their clearance-limited steps
(:func:`astrobot_mnf.paper.experiment.run_once`). The candidates are the settings the
paper leaves open:

DNF
    k in (8, 16, 32) x sensing radius in (0.25, 0.5, 1.0) (the cooperation term's
    Y = X = 0.1 fixed), 9 settings;
MNF
    the confinement factor: the paper's alpha-dagger of the column, fixed
    2 / 5 / 8 / 16 / 64 / 256 / 1024, and the per-agent solve (the tables' before issue 27)
    (:mod:`astrobot_mnf.paper.sweep`'s settings), 9 settings; lambda1-3 and beta
    are the paper's and not tuned.

Both are ranked by the same rule (:func:`rank_key`): highest mean completeness over
every (column, seed) run, then most runs with every agent home, then the shortest
mean run length (steps until the last agent arrived or stopped).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import replace

import numpy as np

from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper import sweep
from astrobot_mnf.potentials.dnf import DecentralizedNF
from astrobot_mnf.potentials.params import DecentralizedNFParams

KS = (8.0, 16.0, 32.0)
RADII = (0.25, 0.5, 1.0)
#: The MNF's candidates: as many as the DNF's (9).
MNF_SETTINGS = ("paper", 2.0, 5.0, 8.0, 16.0, 64.0, 256.0, 1024.0, "solved")
TUNING_SEED = 900
TUNING = "tuning"


def dnf_candidates() -> list[tuple[float, float]]:
    """The DNF's (k, sensing radius) candidates."""
    return list(itertools.product(KS, RADII))


def dnf_params(k: float, radius: float) -> DecentralizedNFParams:
    """The tables' DNF with another k and sensing radius."""
    return replace(sc.DNF_BASELINE, k=k, sensing_radius=radius)


def _brief(summary: dict) -> dict:
    keep = ("completeness", "reached", "agents", "collisions", "t_max", "t_end", "steps")
    return {k: summary[k] for k in keep}


def tuning_seed(seed: int, options: dict) -> dict:
    """Entry point of a worker: every candidate of both methods on tuning seed ``seed``."""
    t0 = time.perf_counter()
    columns = []
    for c, setup in enumerate(sc.TABLE1):
        scene, q0 = sc.make_scenario(setup, TUNING_SEED + seed)
        ex.memoize_distances(scene)
        dnf = []
        for k, radius in dnf_candidates():
            pot = DecentralizedNF(dnf_params(k, radius))
            dnf.append(_brief(ex.run_once(scene, pot, q0, "normalized", options)[1]))
        mnf = []
        for setting in MNF_SETTINGS:
            pot = sweep.potential(setup, c, setting)
            pot.prepare(scene, q0)
            mnf.append(_brief(ex.run_once(scene, pot, q0, "normalized", options)[1]))
        columns.append({"column": c, "dnf": dnf, "mnf": mnf})
    return {
        "table": TUNING,
        "seed": int(seed),
        "scene_seed": TUNING_SEED + int(seed),
        "columns": columns,
        "wall_s": time.perf_counter() - t0,
        "options": dict(options),
    }


def rank_key(row: dict) -> tuple:
    """The one ranking rule of both methods (smaller is better)."""
    return (-row["completeness_mean"], -row["complete_runs"], row["steps_mean"])


def _candidate(label, runs: list[dict]) -> dict:
    compl = [r["completeness"] for r in runs]
    return {
        "setting": label,
        "runs": len(runs),
        "completeness_mean": float(np.mean(compl)),
        "completeness_min": float(np.min(compl)),
        "complete_runs": int(sum(c == 1.0 for c in compl)),
        "collisions": int(sum(r["collisions"] for r in runs)),
        "steps_mean": float(np.mean([r["t_end"] for r in runs])),
    }


def aggregate(rows: list[dict]) -> dict:
    """Both methods' candidates over every (column, seed) run, ranked; the choices."""
    out = {"table": TUNING, "seeds": [r["seed"] for r in rows], "methods": {}}
    if not rows:
        return out
    labels = {
        "dnf": [{"k": k, "sensing_radius": r} for k, r in dnf_candidates()],
        "mnf": [s if isinstance(s, str) else float(s) for s in MNF_SETTINGS],
    }
    for method, names in labels.items():
        cands = [
            _candidate(name, [col[method][j] for r in rows for col in r["columns"]])
            for j, name in enumerate(names)
        ]
        out["methods"][method] = {"candidates": cands, "chosen": min(cands, key=rank_key)}
    return out


def _label(setting) -> str:
    if isinstance(setting, dict):
        return f"k {setting['k']:g}, R_s {setting['sensing_radius']:g}"
    return setting if isinstance(setting, str) else f"alpha {setting:g}"


def markdown(data: dict) -> str:
    """Both searches as one Markdown table, as in docs/paper-reproduction.md."""
    rows = [
        "| method | candidate | completeness mean / min | runs all home | mean run length "
        "(steps) | contact-steps | chosen |",
        "|---|---|---|---|---|---|---|",
    ]
    for method, m in data["methods"].items():
        for c in m["candidates"]:
            chosen = "**yes**" if c == m["chosen"] else ""
            rows.append(
                f"| {method.upper()} | {_label(c['setting'])} | {c['completeness_mean']:.4f} / "
                f"{c['completeness_min']:.3f} | {c['complete_runs']}/{c['runs']} | "
                f"{c['steps_mean']:.1f} | {c['collisions']} | {chosen} |"
            )
    return "\n".join(rows)


def format_tuning(data: dict) -> str:
    """Plain-text rendering (the Markdown table and the choices)."""
    lines = [f"tuning, Table 1 columns, tuning seeds {TUNING_SEED}+{data['seeds']}"]
    if data["methods"]:
        lines.append(markdown(data))
        for method, m in data["methods"].items():
            lines.append(f"chosen {method.upper()}: {_label(m['chosen']['setting'])}")
    return "\n".join(lines)
