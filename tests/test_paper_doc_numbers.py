"""The acceptance test of issue 27: docs/paper-reproduction.md's numbers are the code's.

The document quotes the 3-seed sensitivity study (``paper sensitivity --seeds 3``,
seeds 0-2) between ``<!-- paper-block: NAME -->`` and ``<!-- /paper-block -->``
markers. A column's rows do not depend on the other columns (its seeds are its own
scenarios), so a fresh run of the first column (20/12) alone must print exactly the
document's 20/12 rows: every variation, and the gamma = 1e6 row of the gamma sweep.
"""

import re
from pathlib import Path

import pytest

from astrobot_mnf.paper.sensitivity_report import markdown_gammas, markdown_variations
from astrobot_mnf.paper.tables import run_sensitivity

DOC = Path(__file__).resolve().parents[1] / "docs" / "paper-reproduction.md"


def block(name: str) -> str:
    """The text between a named block's markers in the document."""
    text = DOC.read_text()
    m = re.search(rf"<!-- paper-block: {name} -->\n(.*?)<!-- /paper-block -->", text, re.S)
    assert m, f"docs/paper-reproduction.md has no paper-block {name!r}"
    return m.group(1)


def rows(table: str, prefix: str) -> list[str]:
    """The Markdown rows of ``table`` that start with ``prefix``."""
    return [line for line in table.splitlines() if line.startswith(prefix)]


def test_the_document_has_both_blocks():
    assert len(rows(block("sensitivity-gammas"), "| 20/12 | 1e+06 |")) == 1
    assert len(rows(block("sensitivity-variations"), "| 20/12 |")) == 22


@pytest.mark.slow
def test_document_rows_equal_a_fresh_three_seed_run(tmp_path):
    data = run_sensitivity(3, 1, tmp_path, {"columns": [0], "gammas": [1e6]})
    assert data["seeds"] == [0, 1, 2]
    fresh_g = rows(markdown_gammas(data), "| 20/12 |")
    assert fresh_g == rows(block("sensitivity-gammas"), "| 20/12 | 1e+06 |")
    fresh_v = rows(markdown_variations(data), "| 20/12 |")
    assert fresh_v == rows(block("sensitivity-variations"), "| 20/12 |")
