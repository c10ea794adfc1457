"""Paper metrics on hand-built runs: kappa by the paper's definition, censoring, CIs."""

from types import SimpleNamespace

import numpy as np
import pytest

from astrobot_mnf.paper.metrics import (
    arrival_times,
    completeness,
    kappa_common_agents,
    kappa_paper,
    mean_ci,
)


def steps_run(steps, reached, dt=1.0, end=None):
    """An Algorithm-1-style outcome: convergence steps, -1 where not reached."""
    from astrobot_mnf.coordination.outcome import FieldOutcome

    reached = np.asarray(reached)
    n, total = len(reached), end or max(steps)
    return FieldOutcome(
        robot_ids=np.arange(n), has_target=np.ones(n, bool), target_angles=np.zeros((n, 2)),
        reached=reached, convergence_step=np.where(reached, steps, -1),
        failure=np.where(reached, "", "deadlock"), blocking=np.full((n, 0), -1),
        paths=np.zeros((total + 1, n, 2)), dt=dt,
    )  # fmt: skip


def flow_run(times, t_end):
    t = np.asarray(times, dtype=float)
    return SimpleNamespace(reached=np.isfinite(t), convergence_time=lambda: t, motion_time_s=t_end)


def test_kappa_is_max_over_all_agents_when_both_complete():
    m = steps_run([10, 40, 20], [True, True, True], dt=0.5)  # max T = 20
    d = steps_run([50, 30, 80], [True, True, True], dt=0.5)  # max T = 40
    assert kappa_paper(m, d) == {"kind": "exact", "value": pytest.approx(0.5)}
    # The slowest agent decides, even if every other agent is faster in the MNF.
    m2 = steps_run([1, 1, 100], [True, True, True])
    d2 = steps_run([90, 90, 90], [True, True, True])
    assert kappa_paper(m2, d2)["value"] == pytest.approx(100 / 90)


def test_kappa_censored_when_one_method_misses_an_agent():
    m = flow_run([1.0, 2.0, 3.0], t_end=3.0)
    d = flow_run([10.0, np.nan, 20.0], t_end=50.0)  # one DNF agent never arrives
    k = kappa_paper(m, d)
    assert k["kind"] == "upper" and k["value"] == pytest.approx(3.0 / 50.0)
    k = kappa_paper(d, m)  # roles swapped: only the "DNF" completes
    assert k["kind"] == "lower" and k["value"] == pytest.approx(50.0 / 3.0)
    both = kappa_paper(d, flow_run([np.nan, 1.0, 1.0], t_end=9.0))
    assert both == {"kind": "undefined", "value": None}


def test_common_agents_variant_drops_agents_one_method_misses():
    m = flow_run([1.0, 2.0, 9.0], t_end=9.0)
    d = flow_run([4.0, 4.0, np.nan], t_end=100.0)
    # Over agents 0 and 1 only: 2 / 4; the paper's kappa is only bounded here.
    assert kappa_common_agents(m, d) == pytest.approx(0.5)
    assert kappa_paper(m, d)["kind"] == "upper"
    assert np.isnan(kappa_common_agents(flow_run([np.nan], 1.0), flow_run([1.0], 1.0)))


def test_arrival_times_and_completeness_from_either_run_type():
    t, end = arrival_times(steps_run([3, 7], [True, False], dt=2.0, end=10))
    assert t[0] == 6.0 and np.isnan(t[1]) and end == 20.0
    assert completeness(steps_run([3, 7, 1, 1], [True, False, True, True])) == 0.75


def test_mean_ci_matches_a_hand_computation():
    s = mean_ci([1.0, 2.0, 3.0, None, float("nan")])
    # n = 3, mean 2, sd 1, t(0.975, 2) = 4.302653: half-width 4.302653 / sqrt(3)
    assert s["n"] == 3 and s["mean"] == 2.0
    assert s["hi"] - s["mean"] == pytest.approx(4.302653 / np.sqrt(3), rel=1e-6)
    assert mean_ci([5.0])["lo"] is None and mean_ci([])["mean"] is None


def test_arrival_quantiles_leave_out_the_censored():
    from astrobot_mnf.paper.metrics import QUANTILES, arrival_quantiles

    t = np.array([10.0, np.nan, 20.0, 30.0, 40.0, 50.0])
    assert arrival_quantiles(t) == [float(v) for v in np.quantile(t[~np.isnan(t)], QUANTILES)]
    assert arrival_quantiles(np.array([np.nan])) is None
    assert arrival_quantiles(np.array([5.0]))[2] == 5.0


def test_table_arrivals_average_per_quantile_and_skip_old_files():
    from astrobot_mnf.paper.tables import _arrivals

    entries = [{"mnf": {"t_quantiles": [1, 2, 3, 4, 5]}}, {"mnf": {"t_quantiles": [3, 4, 5, 6, 7]}},
               {"mnf": {"t_quantiles": None}}, {"mnf": {}}]  # fmt: skip
    q = _arrivals(entries, "mnf")["mnf_t_quantiles"]
    assert [x["mean"] for x in q] == [2, 3, 4, 5, 6] and q[0]["n"] == 2
    assert _arrivals([{"dnf": {}}], "dnf")["dnf_t_quantiles"][0]["n"] == 0
