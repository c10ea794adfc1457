"""``paper tune``: both methods get 9 candidates on the same tuning seeds, ranked alike."""

import json

import pytest

from astrobot_mnf.cli.main import main
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper import sweep, tuning
from astrobot_mnf.potentials.dnf import DecentralizedNF

TINY = (sc.Setup(6, 3, (12.0, 8.0), 12.0, 0.001),)


def test_both_methods_get_the_same_budget():
    assert len(tuning.dnf_candidates()) == len(tuning.MNF_SETTINGS) == 9
    p = tuning.dnf_params(8.0, 1.0)
    assert (p.k, p.sensing_radius, p.walls) == (8.0, 1.0, sc.DNF_BASELINE.walls)
    # the tuning scenarios are not the tables' (1000 (c + 1) + s, s < 30)
    assert tuning.TUNING_SEED + 29 < 1000


def _row(compl, t_end):
    return {"completeness": compl, "collisions": 0, "t_end": t_end}


def test_one_ranking_rule_for_both():
    cols = [{"column": 0, "dnf": [_row(1.0, 500)] * 9, "mnf": [_row(1.0, 500)] * 9}]
    cols[0]["dnf"] = [_row(0.9, 400)] + [_row(1.0, 600 - j) for j in range(8)]
    cols[0]["mnf"] = [_row(1.0, 300)] + [_row(0.95, 100)] * 8
    data = tuning.aggregate([{"seed": 0, "columns": cols}])
    dnf, mnf = data["methods"]["dnf"], data["methods"]["mnf"]
    # completeness first, then runs all home, then the shortest run
    assert dnf["chosen"]["setting"] == {"k": 32.0, "sensing_radius": 1.0}
    assert dnf["chosen"]["steps_mean"] == 593
    assert mnf["chosen"]["setting"] == "paper"
    assert "**yes**" in tuning.markdown(data) and "chosen DNF" in tuning.format_tuning(data)


@pytest.mark.slow
def test_tune_numbers_are_the_codes(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(sc, "TABLE1", TINY)  # in-process (one worker), so the patch holds
    monkeypatch.setattr(tuning, "MNF_SETTINGS", ("paper", 8.0, "solved"))
    monkeypatch.setattr(tuning, "KS", (16.0,))
    monkeypatch.setattr(tuning, "RADII", (0.5,))
    assert main(["paper", "tune", "--json", "--seeds", "1", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    scene, q0 = sc.make_scenario(TINY[0], tuning.TUNING_SEED)
    _, d = ex.run_once(scene, DecentralizedNF(tuning.dnf_params(16.0, 0.5)), q0, "normalized",
                       {"max_steps": 4000})  # fmt: skip
    assert data["methods"]["dnf"]["candidates"][0]["completeness_mean"] == d["completeness"]
    for j, setting in enumerate(("paper", 8.0, "solved")):
        pot = sweep.potential(TINY[0], 0, setting)
        pot.prepare(scene, q0)
        _, m = ex.run_once(scene, pot, q0, "normalized", {"max_steps": 4000})
        got = data["methods"]["mnf"]["candidates"][j]
        assert (got["completeness_mean"], got["steps_mean"]) == (m["completeness"], m["t_end"])
    assert (tmp_path / "tuning" / "seed_0000.json").exists()


@pytest.mark.parametrize("extra,word", [(["--seeds", "0"], "--seeds"),
                                        (["--max-steps", "0"], "--max-steps")])  # fmt: skip
def test_bad_options_exit_2(capsys, tmp_path, extra, word):
    assert main(["paper", "tune", "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err
