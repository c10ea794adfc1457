"""The tables show runs stopped by the step budget as censored, not as failures."""

from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.tables import budget_censored, markdown_columns, summarize_column


def _run(completeness, steps):
    return {"completeness": completeness, "steps": steps, "collisions": 0, "t_max": 5.0}


def _entry(dnf):
    run = {
        "mnf": _run(1.0, 900),
        "dnf": dnf,
        "kappa_paper": {"kind": "exact" if dnf["completeness"] == 1 else "upper", "value": 0.5},
        "kappa_common_agents": 0.5,
    }
    alpha = {"alpha_median": 8.0, "alpha_p90": 9.0, "verified": 1.0, "capped": 0.0}
    return {"alpha": alpha, "solve_s": 0.1, "runs": {c: run for c in sc.CONVENTIONS}}


def test_budget_censoring_is_counted_apart_from_failures():
    # The DNF: one run home, one stopped by the 20 000-step budget at 0.3 (censored),
    # one that ended early (deadlock) at 0.9 (a failure).
    assert budget_censored(_run(0.3, 20000), 20000)
    assert not budget_censored(_run(1.0, 20000), 20000)  # home at the last step
    assert not budget_censored(_run(0.9, 3000), 20000)
    assert not budget_censored(_run(0.3, 20000), None)  # older seed files: unknown
    entries = [_entry(_run(1.0, 1000)), _entry(_run(0.3, 20000)), _entry(_run(0.9, 3000))]
    col = summarize_column(entries, sc.TABLE1[0], (0.734, 5.396), {"flow_max_steps": 20000,
                                                                  "max_steps": 4000})  # fmt: skip
    grad = col["conventions"]["gradient"]
    assert grad["dnf_budget_censored"] == 1 and grad["mnf_budget_censored"] == 0
    assert grad["dnf_completeness_finished"]["mean"] == 0.95  # (1.0 + 0.9) / 2
    assert grad["dnf_completeness"]["mean"] == (1.0 + 0.3 + 0.9) / 3
    # Under the normalized budget (4000) the 20 000-step run is censored too.
    assert col["conventions"]["normalized"]["dnf_budget_censored"] == 1
    table = markdown_columns(1, [col])
    assert "stopped by the step budget" in table
    assert "| 0 / 1 | 1.0000 / 0.9500 |" in table
