"""The one CSV reader and the three formats that use it: true line numbers, BOM, comments."""

from __future__ import annotations

import pytest

from astrobot_mnf import csvfile
from astrobot_mnf.assignment.catalog import CatalogError
from astrobot_mnf.assignment.catalog_io import load_catalog, parse_catalog_csv
from astrobot_mnf.errors import InputError, LayoutError, TargetsError
from astrobot_mnf.layout.importers.table import read_table
from astrobot_mnf.targets import load_targets, parse_csv

HEADED = "# made by hand\n\n# layout: demo-19\nrobot,x,y\n\n1,2,3\n# a note\n4,5,6\n"


def test_rows_keep_their_line_in_the_file():
    t = csvfile.parse(HEADED)
    assert t.header == ("robot", "x", "y")
    assert [(r.line, r.cells) for r in t.rows] == [(6, ["1", "2", "3"]), (8, ["4", "5", "6"])]
    assert t.comments == (" made by hand", " layout: demo-19", " a note")


def test_byte_order_mark_and_crlf_are_accepted(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"\xef\xbb\xbf# c\r\n id , x\r\na,1\r\n")
    t = csvfile.read(path)
    assert t.header == ("id", "x") and t.rows == (csvfile.CsvRow(3, ["a", "1"]),)
    path.write_bytes(b"\xef\xbb\xbfrobot,x,y\n7,1,2\n")
    assert load_targets(path).robot_ids.tolist() == [7]


def test_only_comments_gives_an_empty_header():
    t = csvfile.parse("# nothing\n\n#\n")
    assert t.header == () and t.rows == ()


def test_a_quoted_cell_across_lines_is_refused_with_its_line():
    with pytest.raises(TargetsError, match=r"^f\.csv: line 3: a quoted cell spans lines"):
        csvfile.parse('# c\na,b\n"x\ny",1\n', "f.csv", TargetsError)


def test_read_names_the_file(tmp_path):
    with pytest.raises(InputError, match="missing.csv: no such file"):
        csvfile.read(tmp_path / "missing.csv")


@pytest.mark.parametrize(
    ("parse", "error", "text", "message"),
    [
        (parse_csv, TargetsError, "robot,x,y\n1,a,2\n", "line 5, column x: not a number"),
        (parse_csv, TargetsError, "robot,x,y\n1,2,3,4\n", "line 5: more cells than header"),
        (parse_catalog_csv, CatalogError, "id,x,y\na,1,b\n", "line 5, y: not a number"),
        (parse_catalog_csv, CatalogError, "id,x,y\na,1\n", "line 5: 2 cells, header has 3"),
        (parse_catalog_csv, CatalogError, "id,x,y\na,1,2\na,3,4\n", "line 6, id: duplicate"),
    ],
)
def test_comment_lines_before_the_header_shift_the_line_numbers(parse, error, text, message):
    with pytest.raises(error, match=f"^cat.csv: {message}"):
        parse("# one\n# two\n\n" + text, "cat.csv")


def test_layout_tables_count_comment_lines_too(tmp_path):
    path = tmp_path / "robots.csv"
    path.write_text("# exported\nid,x\n# skipped\n1,abc\n")
    row = read_table(path).rows[0]
    assert row.line == 4
    with pytest.raises(LayoutError, match=f"^{path}: line 4, column x: not a number"):
        row.num("x")


def test_catalog_file_with_bom_and_comments(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("\ufeff# pointing 1\nid,x,y,weight\nt1,1.5,-2,3\n", encoding="utf-8")
    cat = load_catalog(path)
    assert cat.ids.tolist() == ["t1"] and cat.weight.tolist() == [3.0]
