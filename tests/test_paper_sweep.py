"""``paper sweep``: Table 1's MNF against alpha; its numbers are the code's, bad input exits 2."""

import json
from dataclasses import replace

import numpy as np
import pytest

from astrobot_mnf.cli.main import main
from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.metrics import kappa_paper
from astrobot_mnf.paper.sweep import settings
from astrobot_mnf.potentials import MNF
from astrobot_mnf.potentials.dnf import DecentralizedNF

TINY = (sc.Setup(6, 3, (12.0, 8.0), 12.0, 0.001),)
OPTS = {"max_steps": 4000}


def _direct(setup, column, alpha, seed):
    """One setting computed here, without the sweep: (completeness, kappa, plain contacts)."""
    scene, q0 = sc.make_scenario(setup, 1000 * (column + 1) + seed)
    run_d, _ = ex.run_once(scene, DecentralizedNF(sc.DNF_BASELINE), q0, "normalized", OPTS)
    if alpha is None:
        pot = ex.confined_mnf(setup, alpha="solved")
    else:
        params = replace(sc.mnf_params(setup), alpha=alpha)
        pot = MNF(params, ex.association(setup), walls=sc.MNF_WALLS)
    pot.prepare(scene, q0)
    run_m, _ = ex.run_once(scene, pot, q0, "normalized", OPTS)
    cfg = replace(sc.coordinator_config("MNF"), clearance_fraction=None)
    plain = coordinate(scene, ex.GradientOnly(pot), cfg, q0)
    return float(np.mean(run_m.reached)), kappa_paper(run_m, run_d), int(plain.collisions)


@pytest.mark.slow
def test_sweep_numbers_are_the_codes(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(sc, "TABLE1", TINY)  # in-process (one worker), so the patch holds
    fig = tmp_path / "sweep.png"
    args = ["paper", "sweep", "--json", "--seeds", "1", "--out", str(tmp_path / "r"),
            "--alphas", "2", "--figure", str(fig)]  # fmt: skip
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["seeds"] == [0] and len(data["columns"]) == 1
    assert fig.stat().st_size > 0
    for c, setup in enumerate(TINY):
        col = data["columns"][c]
        got = {str(s["setting"]): s for s in col["settings"]}
        assert [s["setting"] for s in col["settings"]] == settings((2.0,))
        assert got["paper"]["alpha_median"] == sc.TABLE1_PAPER[c][1]
        for key, alpha in (("paper", sc.TABLE1_PAPER[c][1]), ("2.0", 2.0), ("solved", None)):
            compl, kappa, plain = _direct(setup, c, alpha, 0)
            s = got[key]
            assert s["completeness"]["mean"] == compl
            diff = compl - col["dnf_completeness"]["mean"]  # one seed: the paired difference
            assert s["completeness_minus_dnf"]["mean"] == pytest.approx(diff, abs=1e-15)
            assert s["kappa_paper"]["n"] == (kappa["kind"] == "exact")
            assert s["kappa_kinds"][kappa["kind"]] == 1
            if kappa["kind"] == "exact":
                assert s["kappa_paper"]["mean"] == kappa["value"]
            assert s["plain_collisions"] == plain
    # Resume: the seed file is not rewritten, the figure is refused without --force.
    stamp = [f.stat().st_mtime_ns for f in tmp_path.rglob("seed_*.json")]
    assert main(args) == 2
    assert "--figure" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0
    assert json.loads(capsys.readouterr().out) == data
    assert [f.stat().st_mtime_ns for f in tmp_path.rglob("seed_*.json")] == stamp
    assert main([a for a in args if a != "--json"] + ["--force"]) == 0
    assert "alpha sweep" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--seeds", "0"], "--seeds"),
        (["--workers", "0"], "--workers"),
        (["--max-steps", "0"], "--max-steps"),
        (["--alphas", "1"], "--alphas"),
        (["--alphas", "nan"], "--alphas"),
        (["--figure", "out.txt"], "--figure"),
    ],
)
def test_bad_options_exit_2(capsys, tmp_path, extra, word):
    assert main(["paper", "sweep", "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err
    assert not list(tmp_path.rglob("seed_*.json"))
