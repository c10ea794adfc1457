"""``astrobot-mnf assign``: output file, JSON report, bad input, and the targets reader."""

from __future__ import annotations

import csv
import json

import pytest

from astrobot_mnf.assignment import random_catalog, save_catalog
from astrobot_mnf.cli.main import main
from astrobot_mnf.layout import preset_layout
from astrobot_mnf.targets import load_targets, parse_csv, parse_json
from tests.conftest import run_cli

KEYS = (
    "catalog",
    "reachable",
    "assigned",
    "weight",
    "weight_upper_bound",
    "robots_used",
    "planned_completeness",
    "rounds",
    "wall_s",
    "idle",
    "idle_robots",
    "given_up",
)


def cli(capsys, *args):
    """Run the command line in this process: ``(exit code, stdout, stderr)``."""
    try:
        rc = main([str(a) for a in args])
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def catalog_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("cat") / "cat.csv"
    save_catalog(random_catalog(preset_layout("demo-19"), 120, 8), path)
    return path


def test_assign_writes_plannable_targets_with_catalog_ids(tmp_path, catalog_csv, capsys):
    out = tmp_path / "t.csv"
    png = tmp_path / "a.png"
    rc, stdout, err = cli(
        capsys, "assign", "demo-19", catalog_csv, "-o", out, "--json", "--plot", png
    )
    assert rc == 0, err
    s = json.loads(stdout)
    assert all(k in s for k in KEYS)
    assert s["planned_completeness"] == 1.0 and s["collisions"] == 0
    assert s["weight"] <= s["weight_upper_bound"] + 1e-9 and s["assigned"] == s["robots_used"]
    assert png.stat().st_size > 10_000
    rows = list(csv.DictReader(ln for ln in out.open() if not ln.startswith("#")))
    assert len(rows) == s["assigned"] and all(r["catalog_id"].startswith("t") for r in rows)
    assert len({r["catalog_id"] for r in rows}) == len(rows)
    assert len(load_targets(out)) == s["assigned"]
    rc, stdout, err = cli(capsys, "demo-19", "--targets", out, "--json")
    assert rc == 0, err
    r = json.loads(stdout)
    assert r["targets"] == s["assigned"] and r["completeness"] == 1.0 and r["collisions"] == 0


def test_greedy_json_output_and_no_plan(tmp_path, catalog_csv, capsys):
    out = tmp_path / "t.json"
    rc, stdout, err = cli(
        capsys,
        "assign",
        "demo-19",
        catalog_csv,
        "-o",
        out,
        "--method",
        "greedy",
        "--no-plan",
        "--json",
    )
    assert rc == 0, err
    s = json.loads(stdout)
    assert s["method"] == "greedy" and s["planned_completeness"] is None and s["rounds"] == 0
    doc = json.loads(out.read_text())
    assert doc["format"] == "astrobot-mnf-targets" and len(doc["targets"]) == s["assigned"]
    assert all("catalog_id" in t for t in doc["targets"])


@pytest.mark.parametrize(
    "content, extra, words",
    [
        ("id,x,y\na,1\n", [], "line 2: 2 cells"),
        ("id,x,y,weight\na,1,2,-3\n", [], "weight"),
        ("id,x,y,fiber\na,1,2,boss\n", [], "unknown fiber 'boss'"),
        ("id,x,y\na,1,2\n", ["--time-limit", "0"], "time_limit_s"),
        ("id,x,y\na,1,2\n", ["--seed", "-1"], "seed"),
        ("id,x,y\na,1,2\n", ["--method", "lp"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, content, extra, words):
    cat = tmp_path / "bad.csv"
    cat.write_text(content)
    rc, _, err = cli(capsys, "assign", "demo-19", cat, "-o", tmp_path / "t.csv", *extra)
    assert rc == 2 and err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "t.csv").exists()


def test_subprocess_bad_catalog_exits_2_without_traceback(tmp_path):
    cat = tmp_path / "bad.json"
    cat.write_text('[{"id": "a", "x": 1}]')
    proc = run_cli("assign", "demo-19", cat, "-o", tmp_path / "t.csv")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().endswith("$.targets[0]: missing 'y'"), proc.stderr


def test_targets_reader_accepts_and_ignores_catalog_id():
    t = parse_csv("robot,x,y,alpha,beta,catalog_id\n3,1.0,2.0,,,Gaia 123\n4,,,10,20,x\n")
    assert list(t.robot_ids) == [3, 4] and t.xy[0, 1] == 2.0
    j = parse_json('[{"robot": 3, "x": 1, "y": 2, "catalog_id": "g1"}]')
    assert list(j.robot_ids) == [3]
    with pytest.raises(Exception, match="unknown column 'catalog'"):
        parse_csv("robot,x,y,catalog\n3,1,2,a\n")


def test_output_paths_are_checked_before_any_work(capsys, tmp_path):
    """-o never replaces an input or a file that is not a targets file (without --force),
    needs .csv/.json, and a bad --plot fails before -o is written."""
    cat = tmp_path / "c.csv"
    save_catalog(random_catalog(preset_layout("demo-19"), 40, seed=2), cat)
    before = cat.read_bytes()
    notes = tmp_path / "notes.csv"
    notes.write_text("not a targets file\n")
    cases = [
        (["-o", cat], "is an input of this command"),
        (["-o", tmp_path / "t.txt"], "unsupported file type"),
        (["-o", notes], "use --force to replace it"),
        (["-o", tmp_path / "t.csv", "--plot", tmp_path / "p.csv"], "--plot: unsupported"),
    ]
    for extra, message in cases:
        rc, _, err = cli(capsys, "assign", "demo-19", cat, *extra, "--no-plan")
        assert rc == 2 and message in err and err.strip().count("\n") == 0, err
    assert cat.read_bytes() == before and notes.read_text() == "not a targets file\n"
    assert not (tmp_path / "t.csv").exists()
    out = tmp_path / "t.csv"
    for _ in range(2):  # its own output is a targets file: replaced without --force
        rc, _, err = cli(capsys, "assign", "demo-19", cat, "-o", out, "--no-plan")
        assert rc == 0, err
    rc, _, err = cli(capsys, "assign", "demo-19", cat, "-o", notes, "--no-plan", "--force")
    assert rc == 0 and load_targets(notes) is not None
