"""The sensitivity study's tables (text and Markdown) and its figure.

:mod:`astrobot_mnf.paper.sensitivity` makes the data; this module only renders it.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from astrobot_mnf.atomic import save_figure_atomic
from astrobot_mnf.paper.metrics import kinds_text
from astrobot_mnf.paper.tables import _ci


def _method(s: dict, seeds: int) -> str:
    """``0.9833 (2/3 all home, 1 censored)``."""
    cens = f", {s['budget_censored']} censored" if s["budget_censored"] else ""
    return f"{s['completeness']['mean']:.4f} ({s['complete_seeds']}/{seeds} all home{cens})"


def _row(col: dict, first: str, s: dict) -> str:
    seeds = col["seeds"]
    return (
        f"| {col['label']} | {first} | {_method(s['mnf'], seeds)} | "
        f"{_method(s['dnf'], seeds)} | {_ci(s['kappa_paper'])} | {col['paper_kappa']:.3f} | "
        f"{kinds_text(s['kappa_kinds'])} | "
        f"{s['mnf']['collisions']} / {s['dnf']['collisions']} |"
    )


HEAD = (
    "| column | {what} | completeness MNF (seeds all home, budget-censored) | completeness "
    "DNF (same) | kappa (paper def.), mean [95% CI] | kappa, the paper's Table 1 | kappa kinds "
    "exact/upper/lower/undef. | contact-steps MNF / DNF |\n|---|---|---|---|---|---|---|---|"
)


def markdown_gammas(data: dict) -> str:
    """The gamma sweep: one row per column and gamma."""
    rows = [HEAD.format(what="gamma (step factor, both methods)")]
    for col in data["columns"]:
        for s in col["gammas"]:
            rows.append(_row(col, f"{s['gamma']:g}", s))
    return "\n".join(rows)


def markdown_variations(data: dict) -> str:
    """The one-at-a-time variations: one row per column and change.

    Normalized convention unless the change names a gamma.
    """
    rows = [HEAD.format(what="change (alpha median)")]
    for col in data["columns"]:
        for s in col["variations"]:
            first = f"{s['name']} ({s['alpha_median']:.1f})"
            rows.append(_row(col, first, s))
    return "\n".join(rows)


def format_sensitivity(data: dict) -> str:
    """Plain text: both Markdown tables under a title."""
    n = len(data["seeds"])
    return "\n".join(
        [
            f"sensitivity, Table 1 columns, seeds {data['seeds']} ({n} seeds)",
            "gamma sweep (Algorithm 1, step -gamma grad phi clipped at 0.05, clearance-limited):",
            markdown_gammas(data),
            "one-at-a-time changes (normalized convention unless a gamma is named):",
            markdown_variations(data),
        ]
    )


def figure(data: dict, path: str | Path) -> Path:
    """Completeness against gamma (both methods), kappa against gamma, and the variations.

    Left: mean completeness, solid MNF, dashed DNF, a colour per column. Middle:
    kappa (paper definition) where exact. Right: each variation's MNF completeness
    (dot) and kappa (cross), a row per variation.
    """
    fig = Figure(figsize=(13, 4.2))
    ax_c, ax_k, ax_v = fig.subplots(1, 3)
    for n, col in enumerate(data["columns"]):
        g = [s["gamma"] for s in col["gammas"]]
        colour = f"C{n}"
        ax_c.plot(g, [s["mnf"]["completeness"]["mean"] for s in col["gammas"]], "o-",
                  color=colour, ms=3, label=f"{col['label']} MNF")  # fmt: skip
        ax_c.plot(g, [s["dnf"]["completeness"]["mean"] for s in col["gammas"]], "s--",
                  color=colour, ms=3, label=f"{col['label']} DNF")  # fmt: skip
        k = [s["kappa_paper"]["mean"] for s in col["gammas"]]
        ax_k.plot(g, [float("nan") if v is None else v for v in k], "o-", color=colour, ms=3,
                  label=col["label"])  # fmt: skip
        names = [s["name"] for s in col["variations"]]
        ys = range(len(names))
        ax_v.plot([s["mnf"]["completeness"]["mean"] for s in col["variations"]], ys, "o",
                  color=colour, label=f"{col['label']} completeness MNF")  # fmt: skip
        kv = [s["kappa_paper"]["mean"] for s in col["variations"]]
        ax_v.plot([float("nan") if v is None else v for v in kv], ys, "x", color=colour,
                  label=f"{col['label']} kappa")  # fmt: skip
        ax_v.set_yticks(list(ys), names, fontsize=7)
    for ax in (ax_c, ax_k):
        ax.set_xscale("log")
        ax.set_xlabel("gamma (step factor; 1e6 = normalized)")
    ax_c.set_title("completeness (mean)", fontsize=9)
    ax_k.set_title("kappa (paper def., mean where exact)", fontsize=9)
    ax_v.set_title("one-at-a-time changes (normalized unless a gamma is named)", fontsize=9)
    ax_v.invert_yaxis()
    ax_c.legend(fontsize=6)
    ax_v.legend(fontsize=6)
    fig.suptitle(f"Sensitivity, Table 1 columns, {len(data['seeds'])} seeds")
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=110)
    return Path(path)
