"""``paper sensitivity``: a fixed step factor gamma for both methods, one-at-a-time changes."""

import json
from dataclasses import replace

import numpy as np
import pytest

from astrobot_mnf.cli.main import main
from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper import sensitivity as sens
from astrobot_mnf.paper.metrics import kappa_paper
from astrobot_mnf.potentials.dnf import DecentralizedNF

TINY = (sc.Setup(6, 3, (12.0, 8.0), 12.0, 0.001),)


def test_radii_change_keep_the_centres():
    a, qa = sc.make_scenario(TINY[0], 7)
    b, qb = sc.make_scenario(TINY[0], 7, agent_radius=0.25, obstacle_radius=0.5)
    assert np.array_equal(a.targets, b.targets) and np.array_equal(qa, qb)
    assert b.agent_radius == 0.25 and np.all(b.obstacle_radius == 0.5)


def test_gamma_config_is_the_tables_but_gamma():
    cfg = sens.gamma_config(0.1, 4000)
    assert cfg.gamma == 0.1 and cfg.max_step == sc.MAX_STEP
    assert cfg.clearance_fraction == sc.CLEARANCE_FRACTION


@pytest.mark.slow
def test_sensitivity_numbers_are_the_codes(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(sc, "TABLE1", TINY)  # in-process (one worker), so the patch holds
    keep = ("base", "lambda1 x0.5", "obstacle radius 0.5", "beta x2, gamma 10")
    monkeypatch.setattr(sens, "VARIATIONS", tuple(v for v in sens.VARIATIONS if v[0] in keep))
    fig = tmp_path / "s.png"
    args = ["paper", "sensitivity", "--json", "--seeds", "1", "--columns", "0", "--gammas",
            "0.01", "1e6", "--out", str(tmp_path / "r"), "--figure", str(fig)]  # fmt: skip
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert fig.stat().st_size > 0
    col = data["columns"][0]
    scene, q0 = sc.make_scenario(TINY[0], 1000)
    mnf = ex.confined_mnf(TINY[0])
    mnf.prepare(scene, q0)
    for row, gamma in zip(col["gammas"], (0.01, 1e6), strict=True):
        cfg = sens.gamma_config(gamma, 4000)
        run_m = coordinate(scene, mnf, cfg, q0)
        run_d = coordinate(scene, DecentralizedNF(sc.DNF_BASELINE), cfg, q0)
        assert row["mnf"]["completeness"]["mean"] == float(np.mean(run_m.reached))
        assert row["dnf"]["completeness"]["mean"] == float(np.mean(run_d.reached))
        kind = kappa_paper(run_m, run_d)
        assert row["kappa_kinds"][kind["kind"]] == 1
        if kind["kind"] == "exact":
            assert row["kappa_paper"]["mean"] == pytest.approx(kind["value"])
    assert [v["name"] for v in col["variations"]] == list(keep)
    # base equals the gamma = 1e6 row (the normalized convention)
    assert col["variations"][0]["mnf"] == col["gammas"][1]["mnf"]
    # a change at a fixed gamma: the MNF with beta x2 and the DNF, both at gamma 10
    params = sc.mnf_params(TINY[0])
    mnf2 = ex.confined_mnf(TINY[0], params=replace(params, beta=2 * params.beta))
    mnf2.prepare(scene, q0)
    cfg = sens.gamma_config(sens.FIXED_GAMMA, 4000)
    run_m = coordinate(scene, mnf2, cfg, q0)
    run_d = coordinate(scene, DecentralizedNF(sc.DNF_BASELINE), cfg, q0)
    row = col["variations"][3]
    assert row["mnf"]["completeness"]["mean"] == float(np.mean(run_m.reached))
    assert row["dnf"]["completeness"]["mean"] == float(np.mean(run_d.reached))
    assert row["kappa_kinds"][kappa_paper(run_m, run_d)["kind"]] == 1


@pytest.mark.parametrize(
    "extra,word",
    [(["--columns", "4"], "--columns"), (["--gammas", "0"], "--gammas"),
     (["--gammas", "nan"], "--gammas"), (["--seeds", "0"], "--seeds")],
)  # fmt: skip
def test_bad_options_exit_2(capsys, tmp_path, extra, word):
    assert main(["paper", "sensitivity", "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err
    assert not list(tmp_path.rglob("seed_*.json"))
