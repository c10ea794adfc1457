"""Every CSV the package writes is a plain table: ``csv.DictReader`` and pandas read it.

Targets CSVs used to start with ``# layout:`` / ``# robots:`` comment lines, which
``pandas.read_csv`` reads as data (or refuses) and ``csv.DictReader`` takes for the
header. The layout now fills the ``layout`` and ``layout_robots`` columns; files
written with the comment lines still read as before.
"""

from __future__ import annotations

import contextlib
import csv
import io
import re

import pytest

from astrobot_mnf.assignment import random_catalog, save_catalog
from astrobot_mnf.cli.main import main
from astrobot_mnf.errors import TargetsError
from astrobot_mnf.layout import preset_layout
from astrobot_mnf.targets import load_targets, parse_csv
from tests.hardening_support import REPO, cli

#: The modules that write CSV files; a new writer's file must be added to ``every_csv``.
WRITERS = ["assignment/catalog_io.py", "targets/io.py"]


def test_the_csv_writers_are_the_ones_tested_here():
    found = sorted(
        str(p.relative_to(REPO / "astrobot_mnf"))
        for p in (REPO / "astrobot_mnf").rglob("*.py")
        if re.search(r"csv\.(writer|DictWriter)\(|\.to_csv\(", p.read_text())
    )
    assert found == WRITERS


def _cli(*argv) -> None:
    """Run the command line in this process (module fixtures have no capsys)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    assert rc == 0, err.getvalue()


@pytest.fixture(scope="module")
def every_csv(tmp_path_factory):
    """``{what: (path, its columns)}``: one file of every CSV the package writes."""
    tmp = tmp_path_factory.mktemp("csv")
    catalog, targets, assigned = tmp / "catalog.csv", tmp / "targets.csv", tmp / "assigned.csv"
    save_catalog(random_catalog(preset_layout("demo-19"), 120, 8), catalog)
    _cli("targets", "random", "demo-19", "--seed", "1", "-o", targets)
    _cli("assign", "demo-19", catalog, "-o", assigned, "--no-plan")
    layout_cols = {"robot", "x", "y", "alpha", "beta", "layout", "layout_robots"}
    return {
        "catalog": (catalog, {"id", "x", "y", "weight", "fiber"}),
        "targets random": (targets, layout_cols),
        "assign": (assigned, layout_cols | {"catalog_id"}),
    }


def test_csv_dictreader_reads_every_written_csv(every_csv):
    for what, (path, columns) in every_csv.items():
        assert not any(ln.startswith("#") for ln in path.read_text().splitlines()), what
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
        assert rows and set(rows[0]) == columns, (what, rows[:1])
        assert all(None not in r for r in rows), what  # no row longer than the header
        if "layout" in columns:
            assert {r["layout"] for r in rows} == {"demo-19"}, what
            assert {r["layout_robots"] for r in rows} == {"19"}, what
            assert [int(r["robot"]) for r in rows] == sorted(int(r["robot"]) for r in rows)


def test_pandas_reads_every_written_csv(every_csv):
    pd = pytest.importorskip("pandas")
    for what, (path, columns) in every_csv.items():
        frame = pd.read_csv(path)
        assert set(frame.columns) == columns, what
        assert len(frame) == sum(1 for _ in path.open()) - 1, what
        if "layout" in columns:
            assert set(frame["layout"]) == {"demo-19"} and set(frame["layout_robots"]) == {19}
            assert frame["robot"].dtype.kind == "i", what


def test_the_written_layout_columns_are_read_back(every_csv):
    for what in ("targets random", "assign"):
        t = load_targets(every_csv[what][0])
        assert (t.layout_name, t.layout_robots) == ("demo-19", 19), what


def test_the_layout_check_uses_the_columns(every_csv, capsys):
    rc, _, err = cli(capsys, "sdss-v-like", "--targets", every_csv["targets random"][0])
    assert rc == 2 and "made for layout 'demo-19' with 19 robots" in err, err


def test_old_files_with_comment_lines_still_read():
    t = parse_csv("# layout: demo-19\n# robots: 19\nrobot,x,y\n0,1,2\n")
    assert (t.layout_name, t.layout_robots, len(t)) == ("demo-19", 19, 1)
    # both forms at once agree; an empty '# layout:' names none
    t = parse_csv("# layout: demo-19\nrobot,x,y,layout\n0,1,2,demo-19\n")
    assert t.layout_name == "demo-19"
    t = parse_csv("# layout:\nrobot,x,y,layout\n0,1,2,demo-19\n")
    assert t.layout_name == "demo-19"


def test_a_file_without_the_layout_columns_names_none():
    t = parse_csv("robot,x,y,layout,layout_robots\n0,1,2,,\n")
    assert (t.layout_name, t.layout_robots) == ("", None)


@pytest.mark.parametrize(
    "text, needle",
    [
        (
            "robot,x,y,layout\n0,1,2,demo-19\n1,1,2,sdss-v-like\n",
            "line 3, column layout: 'sdss-v-like' differs from 'demo-19' (line 2, column layout)",
        ),
        ("# robots: 19\nrobot,x,y,layout_robots\n0,1,2,20\n", "'20' differs from '19'"),
        ("robot,x,y,layout_robots\n0,1,2,many\n", "line 2, column layout_robots: not a robot"),
        ("robot,x,y,layout_robots\n0,1,2,0\n", "must be >= 1"),
        ("# robots: many\nrobot,x,y\n0,1,2\n", "'# robots: many' comment: not a robot count"),
    ],
)
def test_bad_layout_cells(text, needle):
    with pytest.raises(TargetsError, match=re.escape(needle)):
        parse_csv(text, "t.csv")
