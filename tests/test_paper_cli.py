"""The ``paper`` subcommand."""

import json

import pytest

from astrobot_mnf.cli.main import main


def test_table1_json_smoke(capsys, monkeypatch):
    from astrobot_mnf.paper import scenarios as sc

    # Keep the smoke test fast: the two small columns only.
    monkeypatch.setattr(sc, "TABLE1", sc.TABLE1[:2])
    assert main(["paper", "table1", "--json", "--seeds", "1"]) == 0
    data = json.loads(capsys.readouterr().out)
    for col in data["columns"]:
        for entry in col["scenarios"]:
            assert isinstance(entry["kappa"], float)


def test_bad_input_exits_2(capsys):
    assert main(["paper", "table1", "--seeds", "0"]) == 2
    assert "seeds" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["paper", "table3"])
    assert exc.value.code == 2


def test_figures(tmp_path, capsys):
    assert main(["paper", "figures", "-o", str(tmp_path)]) == 0
    assert len(list(tmp_path.glob("*.png"))) == 4


@pytest.mark.slow
def test_table1_full_kappa_below_one(capsys):
    assert main(["paper", "table1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for col in data["columns"]:
        assert col["kappa_mean"] < 1.0
        assert col["collisions_mnf"] == 0 and col["collisions_dnf"] == 0
