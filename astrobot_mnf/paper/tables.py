"""Tables 1-2 of the seed paper: aggregate the per-seed results into columns with 95% CIs."""

from __future__ import annotations

import numpy as np

from astrobot_mnf.coordination.gradient import CONTACT_EPS
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.engine import load, run_seeds
from astrobot_mnf.paper.metrics import (
    QUANTILES,
    budget_censored,
    kappa_over_seeds,
    kinds_text,
    mean_ci,
)

DEFAULT_OPTIONS = {"max_steps": 4000, "flow_max_steps": 20000, "ablation_seeds": 3}


def _censoring(entries: list[dict], method: str, budget: int | None) -> dict:
    """Runs stopped by the step budget, and completeness over the runs that finished."""
    cut = [budget_censored(e[method], budget) for e in entries]
    return {
        f"{method}_budget_censored": int(sum(cut)),
        f"{method}_completeness_finished": mean_ci(
            [e[method]["completeness"] for e, c in zip(entries, cut, strict=True) if not c]
        ),
    }


def _arrivals(entries: list[dict], method: str) -> dict:
    """The arrival-time quantiles (10/25/50/75/90 %) of one method, each averaged over
    the seeds (seed files made before issue 27 have none: n = 0)."""
    q = [e[method].get("t_quantiles") for e in entries]
    q = [x for x in q if x is not None]
    return {f"{method}_t_quantiles": [mean_ci([x[k] for x in q]) for k in range(len(QUANTILES))]}


def _convention(entries: list[dict], budget: int | None = None) -> dict:
    """Summary of one column under one convention over the seeds' entries.

    ``budget`` is that convention's step limit (censoring, :func:`budget_censored`).
    """
    upper = [e["kappa_paper"]["value"] for e in entries if e["kappa_paper"]["kind"] == "upper"]
    return {
        "mnf_completeness": mean_ci([e["mnf"]["completeness"] for e in entries]),
        "dnf_completeness": mean_ci([e["dnf"]["completeness"] for e in entries]),
        "mnf_complete_seeds": sum(e["mnf"]["completeness"] == 1.0 for e in entries),
        "dnf_complete_seeds": sum(e["dnf"]["completeness"] == 1.0 for e in entries),
        "collisions_mnf": int(sum(e["mnf"]["collisions"] for e in entries)),
        "collisions_dnf": int(sum(e["dnf"]["collisions"] for e in entries)),
        **kappa_over_seeds(entries),
        "kappa_upper_bound_median": float(np.median(upper)) if upper else None,
        "kappa_common_agents": mean_ci([e["kappa_common_agents"] for e in entries]),
        "mnf_t_max": mean_ci([e["mnf"]["t_max"] for e in entries]),
        "dnf_t_max_reached": mean_ci([e["dnf"]["t_max"] for e in entries]),
        **_arrivals(entries, "mnf"),
        **_arrivals(entries, "dnf"),
        **_censoring(entries, "mnf", budget),
        **_censoring(entries, "dnf", budget),
    }


#: The option holding each convention's step budget.
BUDGET_OPTION = {"normalized": "max_steps", "gradient": "flow_max_steps"}


def summarize_column(
    entries: list[dict], setup: sc.Setup, paper: tuple, options: dict | None = None
) -> dict:
    """One table column: setup, the paper's values, alpha-dagger and both conventions.

    ``options`` (the seeds' run options) give the step budgets of the censoring counts.
    """
    budgets = {c: (options or {}).get(BUDGET_OPTION[c]) for c in sc.CONVENTIONS}
    alpha = [e["alpha"] for e in entries]
    return {
        "agents": setup.agents,
        "obstacles": setup.obstacles,
        "area": list(setup.area),
        "coalitions": setup.coalitions,
        "lambda1": sc.LAMBDA1,
        "lambda2": setup.lambda2,
        "lambda3": setup.lambda3,
        "beta": sc.BETA,
        "seeds": len(entries),
        "paper_kappa": paper[0],
        "paper_alpha_dagger": paper[1],
        "alpha_dagger_median": float(np.median([a["alpha_median"] for a in alpha])),
        "alpha_dagger_p90": float(np.median([a["alpha_p90"] for a in alpha])),
        "alpha_dagger_verified": mean_ci([a["verified"] for a in alpha]),
        "alpha_dagger_capped": float(np.mean([a["capped"] for a in alpha])),
        "solve_s": float(np.mean([e["solve_s"] for e in entries])),
        "conventions": {
            conv: _convention([e["runs"][conv] for e in entries], budgets[conv])
            for conv in sc.CONVENTIONS
        },
    }


def aggregate(table: int, rows: list[dict]) -> dict:
    """Columns (and Table 2's control, Table 1's S-resolved ablation) from seed results."""
    data = {"table": table, "seeds": [r["seed"] for r in rows], "columns": []}
    opts = rows[0].get("options") if rows else None  # equal in every row (engine.load)
    if table == 1:
        for c, setup in enumerate(sc.TABLE1):
            col = [r["columns"][c] for r in rows]
            data["columns"].append(summarize_column(col, setup, sc.TABLE1_PAPER[c], opts))
        data["resolved"] = []
        for c, setup in enumerate(sc.TABLE1):
            col = [r["columns"][c]["resolved"] for r in rows if "resolved" in r["columns"][c]]
            if col:
                data["resolved"].append(summarize_column(col, setup, sc.TABLE1_PAPER[c], opts))
        return data
    for key, setups in (("columns", sc.TABLE2), ("control", sc.TABLE2_CONTROL)):
        data[key] = [
            summarize_column([r[key][c] for r in rows], s, (sc.TABLE2_PAPER[c], None), opts)
            for c, s in enumerate(setups)
        ]
    return data


def run_scenario(setup: sc.Setup, seed: int, max_steps: int = 4000) -> dict:
    """MNF and DNF on one seeded scenario of ``setup``, normalized convention only.

    A small single-scenario entry point (the tables run
    :func:`astrobot_mnf.paper.experiment.run_seed`); deterministic for a seed.
    """
    from astrobot_mnf.paper.experiment import compare, confined_mnf, run_once
    from astrobot_mnf.potentials.dnf import DecentralizedNF

    scene, q0 = sc.make_scenario(setup, seed)
    opts = dict(DEFAULT_OPTIONS, max_steps=max_steps)
    mnf = confined_mnf(setup)
    mnf.prepare(scene, q0)
    dnf = {"normalized": run_once(scene, DecentralizedNF(sc.DNF_BASELINE), q0, "normalized", opts)}
    runs = compare(scene, mnf, dnf, q0, opts, conventions=("normalized",))
    for r in runs["normalized"].values():
        if isinstance(r, dict):
            r.pop("wall_s", None)
    return {"seed": int(seed), "alpha": mnf.report(), **runs["normalized"]}


def run_table(
    which: int, seeds: int = 2, workers: int = 1, out="paper-results", options=None
) -> dict:
    """Run (or resume) seeds ``0 .. seeds-1`` of Table ``which`` and aggregate them."""
    opts = dict(DEFAULT_OPTIONS, **(options or {}), **method_settings())
    run_seeds(which, range(seeds), workers, out, opts)
    return aggregate(which, load(which, range(seeds), out, opts))


def _run_study(module, name: str, seeds: int, workers: int, out, defaults: dict, options):
    """Run (or resume) seeds ``0 .. seeds-1`` of a named study and aggregate them: its
    ``defaults`` updated with ``options`` and :func:`method_settings`, checked by the
    module's ``check_options`` where it has one, on the tables' engine."""
    opts = dict(defaults)
    opts.update(options or {}, **method_settings())
    if hasattr(module, "check_options"):
        opts = module.check_options(opts)
    run_seeds(name, range(seeds), workers, out, opts)
    return module.aggregate(load(name, range(seeds), out, opts))


def run_sweep(seeds: int = 2, workers: int = 1, out="paper-results", options=None) -> dict:
    """Run (or resume) seeds ``0 .. seeds-1`` of the alpha sweep and aggregate them.

    See :mod:`astrobot_mnf.paper.sweep`; ``options`` may set ``max_steps`` and
    ``alphas`` (the fixed alphas, each > 1).
    """
    from astrobot_mnf.paper import sweep

    defaults = {"max_steps": DEFAULT_OPTIONS["max_steps"], "alphas": list(sweep.ALPHAS)}
    return _run_study(sweep, sweep.SWEEP, seeds, workers, out, defaults, options)


def run_tuning(seeds: int = 3, workers: int = 1, out="paper-results", options=None) -> dict:
    """Run (or resume) tuning seeds ``0 .. seeds-1`` (scene seeds 900+) and rank both methods.

    See :mod:`astrobot_mnf.paper.tuning`; ``options`` may set ``max_steps``.
    """
    from astrobot_mnf.paper import tuning

    defaults = {"max_steps": DEFAULT_OPTIONS["max_steps"]}
    return _run_study(tuning, tuning.TUNING, seeds, workers, out, defaults, options)


def run_sensitivity(seeds: int = 3, workers: int = 1, out="paper-results", options=None) -> dict:
    """Run (or resume) seeds ``0 .. seeds-1`` of the sensitivity study and aggregate them.

    See :mod:`astrobot_mnf.paper.sensitivity`; ``options`` may set ``max_steps``,
    ``columns`` (Table 1 column indices) and ``gammas`` (step factors, each > 0).
    """
    from astrobot_mnf.paper import sensitivity as sens

    defaults = {"max_steps": DEFAULT_OPTIONS["max_steps"], "columns": list(sens.COLUMNS),
                "gammas": list(sens.GAMMAS)}  # fmt: skip
    return _run_study(sens, sens.SENSITIVITY, seeds, workers, out, defaults, options)


def method_settings() -> dict:
    """The scenario settings a seed's result depends on besides its options.

    Stored with every seed file, so a results folder made with other settings is
    rerun rather than mixed in.
    """
    return {
        "clearance_fraction": sc.CLEARANCE_FRACTION,
        "flow_clearance_rule": "per-agent",
        "contact_eps": CONTACT_EPS,
        "contact_clearance": sc.CONTACT_CLEARANCE,
        "cp_spacing": sc.CP_SPACING,
        "mnf_walls": sc.MNF_WALLS,
        "mnf_alpha": sc.MNF_ALPHA,
        "dnf": [sc.DNF_BASELINE.k, sc.DNF_BASELINE.sensing_radius],
    }


def _ci(s: dict, digits: int = 3) -> str:
    if s["mean"] is None:
        return "n/a"
    if s["lo"] is None:
        return f"{s['mean']:.{digits}f}"
    return f"{s['mean']:.{digits}f} [{s['lo']:.{digits}f}, {s['hi']:.{digits}f}]"


def _mean(s: dict) -> str:
    return "n/a" if s["mean"] is None else f"{s['mean']:.4f}"


def _label(table: int, col: dict) -> str:
    if table == 2:
        return f"K={col['coalitions']}"
    return f"{col['agents']}/{col['obstacles']}"


def format_columns(table: int, columns: list[dict], title: str) -> list[str]:
    """Text lines for one block of columns (both conventions)."""
    lines = [title]
    for conv in sc.CONVENTIONS:
        lines.append(f"  convention: {conv}")
        lines.append(
            f"  {'column':>8} {'kappa (paper def.) 95% CI':>27} {'n':>3} {'paper':>6} "
            f"{'compl MNF':>9} {'compl DNF':>9} {'kappa common':>13} {'coll':>5} "
            f"{'alpha-dag':>9} {'verif':>5} {'budget-censored M/D':>19}"
        )
        for col in columns:
            v = col["conventions"][conv]
            common = _ci(v["kappa_common_agents"], 2)
            lines.append(
                f"  {_label(table, col):>8} {_ci(v['kappa_paper']):>27} "
                f"{v['kappa_paper']['n']:>3} {col['paper_kappa']:>6.3f} "
                f"{v['mnf_completeness']['mean']:>9.4f} {v['dnf_completeness']['mean']:>9.4f} "
                f"{common:>13} "
                f"{v['collisions_mnf'] + v['collisions_dnf']:>5} "
                f"{col['alpha_dagger_median']:>9.1f} {col['alpha_dagger_verified']['mean']:>5.2f} "
                f"{v['mnf_budget_censored']:>9} / {v['dnf_budget_censored']:<7}"
            )
    return lines


def format_table(data: dict) -> str:
    """Plain-text rendering of :func:`run_table` output."""
    t = data["table"]
    lines = format_columns(t, data["columns"], f"Table {t} ({len(data['seeds'])} seeds)")
    if t == 2:
        lines += format_columns(t, data["control"], "Control: lambda2 = 12, lambda3 = 0.001")
    elif data.get("resolved"):
        n = data["resolved"][0]["seeds"]
        lines += format_columns(
            t, data["resolved"], f"Ablation: alpha re-solved as S_i falls ({n} seeds)"
        )
    lines += format_arrivals(t, data)
    lines.append(
        "kappa (paper def.) = max_i T_MNF / max_i T_DNF over all agents, on the seeds where "
        "both complete (n); 'kappa common' is the earlier variant over agents reached by both; "
        "budget-censored: runs stopped by the step limit with an agent still moving (censored, "
        "not failed)."
    )
    return "\n".join(lines)


def _quantiles(qs: list[dict]) -> str:
    return " / ".join("n/a" if q["mean"] is None else f"{q['mean']:.4g}" for q in qs)


def format_arrivals(table: int, data: dict) -> list[str]:
    """Arrival-time quantiles (10/25/50/75/90 %, seed means) per column, method and
    convention, and for Table 2 the MNF's last arrival against K."""
    lines = ["Arrival times of the agents that arrived, quantiles 10/25/50/75/90 % (seed means):"]
    for col in data["columns"]:
        for conv in sc.CONVENTIONS:
            v = col["conventions"][conv]
            lines.append(
                f"  {_label(table, col):>8} {conv:>10}  MNF {_quantiles(v['mnf_t_quantiles'])}"
                f"  DNF {_quantiles(v['dnf_t_quantiles'])}"
            )
    if table == 2:
        for key in ("columns", "control"):
            for conv in sc.CONVENTIONS:
                last = ", ".join(
                    f"K={c['coalitions']}: {_ci(c['conventions'][conv]['mnf_t_max'], 2)}"
                    for c in data[key]
                )
                lines.append(f"  last MNF arrival against K ({key}, {conv}): {last}")
    return lines


def markdown_columns(table: int, columns: list[dict]) -> str:
    """A Markdown table of ``columns`` (both conventions), as in docs/paper-reproduction.md."""
    head = (
        "| column | paper kappa | convention | kappa (paper def.), mean [95% CI] | seeds both "
        "complete | kappa kinds exact/upper/lower/undef. | completeness MNF / DNF | "
        "kappa over common agents | collisions MNF / DNF | alpha-dagger median (verified) | "
        "runs stopped by the step budget (censored) MNF / DNF | completeness of the other "
        "runs MNF / DNF |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    rows = [head]
    for col in columns:
        for conv in sc.CONVENTIONS:
            v = col["conventions"][conv]
            rows.append(
                f"| {_label(table, col)} | {col['paper_kappa']:.3f} | {conv} | "
                f"{_ci(v['kappa_paper'])} | {v['kappa_paper']['n']}/{col['seeds']} | "
                f"{kinds_text(v['kappa_kinds'])} | "
                f"{v['mnf_completeness']['mean']:.4f} / {v['dnf_completeness']['mean']:.4f} | "
                f"{_ci(v['kappa_common_agents'])} | "
                f"{v['collisions_mnf']} / {v['collisions_dnf']} | "
                f"{col['alpha_dagger_median']:.1f} ({col['alpha_dagger_verified']['mean']:.2f}) | "
                f"{v['mnf_budget_censored']} / {v['dnf_budget_censored']} | "
                f"{_mean(v['mnf_completeness_finished'])} / "
                f"{_mean(v['dnf_completeness_finished'])} |"
            )
    return "\n".join(rows)
