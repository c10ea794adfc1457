"""The ``paper`` subcommand: tables with CIs from per-seed files, bad input, figures."""

import json

import numpy as np
import pytest

from astrobot_mnf.cli.main import main
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc

TINY = (sc.Setup(6, 3, (12.0, 8.0), 12.0, 0.001), sc.Setup(8, 4, (12.0, 8.0), 13.0, 0.0005))


@pytest.mark.slow
def test_table1_json_from_seed_files(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(sc, "TABLE1", TINY)  # in-process (one worker), so the patch holds
    out = str(tmp_path)
    args = ["paper", "table1", "--json", "--seeds", "2", "--out", out, "--ablation-seeds", "1"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["seeds"] == [0, 1] and len(data["columns"]) == 2
    for col in data["columns"]:
        for conv in ("normalized", "gradient"):
            v = col["conventions"][conv]
            assert v["collisions_mnf"] == 0 and v["mnf_completeness"]["mean"] >= 0.9
            kinds = v["kappa_kinds"]
            assert sum(kinds.values()) == 2 and v["kappa_paper"]["n"] == kinds["exact"]
    assert len(data["resolved"]) == 2 and data["resolved"][0]["seeds"] == 1
    files = sorted(tmp_path.rglob("seed_*.json"))
    assert [f.name for f in files] == ["seed_0000.json", "seed_0001.json"]
    # Resume: nothing reruns, the same table comes back.
    stamp = [f.stat().st_mtime_ns for f in files]
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out) == data
    assert [f.stat().st_mtime_ns for f in files] == stamp
    assert main(["paper", "table1", "--seeds", "2", "--out", out]) == 0
    assert "kappa (paper def.)" in capsys.readouterr().out


@pytest.mark.parametrize("flag", ["--seeds", "--workers", "--max-steps"])
def test_bad_input_exits_2(capsys, flag, tmp_path):
    assert main(["paper", "table1", flag, "0", "--out", str(tmp_path)]) == 2
    assert flag.lstrip("-") in capsys.readouterr().err


def test_unknown_table_exits_2():
    with pytest.raises(SystemExit) as exc:
        main(["paper", "table3"])
    assert exc.value.code == 2


def test_figures(tmp_path, capsys):
    assert main(["paper", "figures", "-o", str(tmp_path), "--skip-dense"]) == 0
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["potentials_partial.png", "potentials_total.png",
                     "trajectories_partial.png", "trajectories_total.png"]  # fmt: skip
    # another run's figures are not replaced without --force
    assert main(["paper", "figures", "-o", str(tmp_path), "--skip-dense"]) == 2
    assert "--force" in capsys.readouterr().err


def test_figures_run_the_tables_methods(monkeypatch, tmp_path):
    from astrobot_mnf.paper import figures

    runs = figures._runs(*figures.six_agent_scene(), figures.SIX)
    assert set(runs) == {"MNF", "DNF"}
    assert all(r.collisions == 0 for r in runs.values())
    # the MNF is the tables' (walls, tuned alpha): its alpha is MNF_ALPHA for every agent
    mnf = ex.confined_mnf(figures.SIX)
    mnf.prepare(*figures.six_agent_scene())
    assert mnf.walls and np.all(mnf.alpha == sc.MNF_ALPHA)
