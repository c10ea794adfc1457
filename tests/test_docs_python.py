"""Python examples in the docs run as doctests (``>>>`` blocks in README.md and docs/*.md)."""

from __future__ import annotations

import doctest
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAGES = [
    p
    for p in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    if ">>> " in p.read_text()
]


def test_some_page_has_python_examples():
    assert any(p.name == "api.md" for p in PAGES)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_python_examples_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    res = doctest.testfile(str(page), module_relative=False, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0
