"""The public API is typed: mypy sees the lazily imported top-level names and their
annotations, so a user's script is checked (issue 25, item 5)."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap

import pytest

import astrobot_mnf
from tests.conftest import REPO

GOOD = """
import numpy as np

import astrobot_mnf as am

layout: am.Layout = am.load_layout("demo-19")
targets: am.Targets = am.random_targets(layout, seed=np.random.default_rng(1))
config = am.RunConfig(max_steps=800, seed=3)
result: am.FieldOutcome = am.plan(layout, targets, config)
completeness: float = result.completeness
summary: dict = result.summary()
back: am.FieldOutcome = am.load_result("r.h5")
"""

BAD = """
import astrobot_mnf as am

layout = am.load_layout("demo-19")
am.plan(layout, config=42)
am.random_targets(layout, seed=1.5)
am.plann(layout)
"""


def test_mypy_checks_a_user_script(tmp_path):
    pytest.importorskip("mypy")
    (tmp_path / "good.py").write_text(textwrap.dedent(GOOD))
    (tmp_path / "bad.py").write_text(textwrap.dedent(BAD))
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / ".mypy_cache"),
         "--no-error-summary", "--hide-error-context", "good.py", "bad.py"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    out = proc.stdout + proc.stderr
    errors = [ln for ln in out.splitlines() if ": error:" in ln]
    assert not [ln for ln in errors if not ln.startswith("bad.py:")], out
    lines = {int(ln.split(":")[1]) for ln in errors}
    assert lines == {5, 6, 7}, out  # config=42, seed=1.5, the misspelt name
    assert "RunConfig | None" in out and "plann" in out


def _type_checking_imports() -> dict[str, str]:
    tree = ast.parse((REPO / "astrobot_mnf" / "__init__.py").read_text())
    block = next(
        n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING"
    )
    return {
        a.asname or a.name: node.module
        for node in block.body
        if isinstance(node, ast.ImportFrom)
        for a in node.names
    }


def test_type_checking_imports_match_the_lazy_table():
    assert _type_checking_imports() == astrobot_mnf._API


def test_the_lazy_names_resolve_at_run_time():
    import astrobot_mnf as am

    for name in astrobot_mnf._API:
        assert getattr(am, name) is not None
    with pytest.raises(AttributeError, match="plann"):
        am.plann  # noqa: B018
    assert isinstance(am.__version__, str)


def test_the_package_import_stays_lazy():
    code = (
        "import sys, astrobot_mnf\nprint(sorted({'numpy', 'astrobot_mnf.api'} & set(sys.modules)))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stdout + proc.stderr
