"""Batch kinds: one registry names them, the engine imports no kind above it, one pool."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import h5py
import pytest

from astrobot_mnf.batch import BatchSpec, kinds, run_batch
from astrobot_mnf.batch.engines import SolveContext
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import layout_to_dict
from astrobot_mnf.store.batch_file import summary_dtype
from tests.hardening_support import assert_one_line_error, cli
from tests.test_batch_support import SOLVER

PKG = Path(__file__).resolve().parents[1] / "astrobot_mnf"
#: Modules allowed to compare against kind names: the registry, and the batch file's
#: schema (store/, outside this redesign: it still picks its columns by kind name).
NAMING_KINDS = {"batch/kinds.py"}


def _sources(under: str = ""):
    return sorted((PKG / under).rglob("*.py"))


def _rel(path: Path) -> str:
    return path.relative_to(PKG).as_posix()


def _kind_constants(node) -> list[str]:
    """Kind names a comparison operand spells out (a string, or a tuple/list/set of them)."""
    items = node.elts if isinstance(node, ast.Tuple | ast.List | ast.Set) else [node]
    return [
        n.value
        for n in items
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.value in kinds.PROVIDERS
    ]


def _kind_comparisons(tree) -> list[tuple[int, str]]:
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            for operand in (node.left, *node.comparators):
                hits += [(node.lineno, name) for name in _kind_constants(operand)]
        elif isinstance(node, ast.MatchValue):
            hits += [(node.lineno, name) for name in _kind_constants(node.value)]
    return hits


def test_only_the_registry_compares_kind_names():
    found = [
        f"{_rel(p)}:{line}: {name!r}"
        for p in _sources()
        if _rel(p) not in NAMING_KINDS
        for line, name in _kind_comparisons(ast.parse(p.read_text()))
    ]
    assert found == [], "ask the JobKind (astrobot_mnf.batch.kinds) instead:\n" + "\n".join(found)


def test_the_scan_sees_a_kind_comparison():
    code = 'if spec.kind == "assignment" or k in ("field", "x"):\n    pass\n'
    assert [n for _, n in _kind_comparisons(ast.parse(code))] == ["assignment", "field"]


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at the top or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def test_the_batch_engine_imports_no_layer_above_it():
    above = ("assignment", "viz", "cli", "paper")
    bad = {
        f"{_rel(p)}: {m}"
        for p in _sources("batch")
        for m in _imports(p)
        if any(m == f"astrobot_mnf.{a}" or m.startswith(f"astrobot_mnf.{a}.") for a in above)
    }
    assert bad == set()


def test_report_modules_import_each_other_without_a_cycle():
    mods = {p.stem: p for p in (PKG / "viz").glob("report*.py")}
    graph = {
        m: {
            n
            for n in mods
            if n != m and any(re.fullmatch(rf"astrobot_mnf\.viz\.{n}", i) for i in _imports(p))
        }
        for m, p in mods.items()
    }
    done: set[str] = set()

    def visit(m, stack):
        assert m not in stack, f"import cycle: {' -> '.join([*stack, m])}"
        if m not in done:
            for n in graph[m]:
                visit(n, [*stack, m])
            done.add(m)

    for m in graph:
        visit(m, [])
    assert "report_common" in graph["report_assignment"] and graph["report_common"] == set()


def test_one_process_pool_in_the_package():
    makers = [_rel(p) for p in _sources() if "ProcessPoolExecutor(" in p.read_text()]
    assert makers == ["batch/pool.py"]
    assert "astrobot_mnf.batch.pool" in _imports(PKG / "paper" / "engine.py")


def test_every_kind_registers_under_its_name_with_the_files_columns():
    for name in kinds.PROVIDERS:
        kind = kinds.get(name)
        assert kind.name == name and kinds.get(name) is kind
        fixed = summary_dtype((), kind.columns).names
        assert fixed == tuple(n for n, _ in kind.columns)
        section = kind.report_section()
        assert callable(section.draw) and callable(section.headline)
    assert kinds.get(kinds.DEFAULT).identity(None) == {}  # field identities predate kinds


def test_a_second_kind_of_the_same_name_is_refused():
    import dataclasses

    kind = kinds.get("field")
    assert kinds.register(kind) is kind
    with pytest.raises(ValueError, match="registered already"):
        kinds.register(dataclasses.replace(kind, report="elsewhere"))


@pytest.mark.parametrize("name", ["bogus", "", "Field", None, 3])
def test_an_unknown_kind_is_one_clear_line(demo_layout, name):
    with pytest.raises(InputError) as exc:
        kinds.get(name, "x.h5")
    assert (
        str(exc.value)
        == f"x.h5: kind: expected field or assignment or transition or trajectory, got {name!r}"
    )
    with pytest.raises(
        InputError, match="^kind: expected field or assignment or transition or trajectory"
    ):
        BatchSpec(layout=layout_to_dict(demo_layout), fields=1, kind=name)


def test_solve_context_carries_the_spec_without_its_layout(demo_layout):
    spec = BatchSpec(layout=layout_to_dict(demo_layout), fields=2, seed=3, solver=SOLVER)
    ctx = SolveContext.of(spec)
    assert ctx.kind is spec.job_kind and ctx.spec.layout == {}
    assert ctx.spec.identity()["seed"] == 3 and ctx.spec.solver == SOLVER


def test_report_of_a_file_of_unknown_kind_exits_2(capsys, demo_layout, tmp_path):
    out = tmp_path / "b.h5"
    spec = BatchSpec(layout=layout_to_dict(demo_layout), fields=1, solver=SOLVER)
    run_batch(spec, out, workers=1, quiet=True)
    with h5py.File(out, "a") as f:
        f.attrs["kind"] = "bogus"
    rc, _, err = cli(capsys, "report", out, "-o", tmp_path / "rep")
    assert_one_line_error(
        rc,
        err,
        f"{out}: kind: expected field or assignment or transition or trajectory, got 'bogus'",
    )
    assert not (tmp_path / "rep" / "report.json").exists()
