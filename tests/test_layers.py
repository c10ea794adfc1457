"""The package's import graph: no cycle, and no import from a lower layer to a higher one.

The graph is read from the source (AST), imports inside functions included, so a lazy
import is a dependency like any other. The layer order is written once, here, and
copied into docs/architecture.md (a test below keeps the two equal). A module belongs
to the layer of the longest prefix that names it; a module may import its own layer
and the layers below.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "astrobot_mnf"

#: lowest first; names are module prefixes relative to ``astrobot_mnf``
LAYERS = [
    (
        "base",
        "errors validation numerics spatial segments progress threads orphans atomic csvfile seeds "
        "version kernels",
    ),
    ("compiled elementary functions", "numerics_compiled"),
    (
        "layout model",
        "layout.model layout.parts layout.obstacles layout.regions layout.json_values layout.io "
        "layout.survey_keys",
    ),
    ("kinematics", "kinematics"),
    ("collision", "collision"),
    (
        "layouts",
        "layout layout.checks layout.hexgrid layout.presets layout.workspace layout.importers",
    ),
    ("targets", "targets"),
    ("scenes and potentials", "scenes potentials"),
    (
        "motion shortening",
        "trajectories.shortcut trajectories.localcheck trajectories.profiles "
        "trajectories.polyline trajectories.group trajectories.timing",
    ),
    ("planning", "coordination"),
    ("trajectories", "trajectories"),
    ("files", "store"),
    ("batches", "batch"),
    ("assignment", "assignment"),
    ("figures and reports", "viz"),
    ("the paper", "paper"),
    ("API", "api"),
    ("command line", "cli __main__ __init__"),
]


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, mods) -> str | None:
    while name:
        if name in mods:
            return name
        name = name.rpartition(".")[0]
    return None


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (relative names, ``__init__`` for the root)."""
    mods = modules()
    graph = {}
    for name, path in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                targets = [f"{node.module}.{a.name}" for a in node.names] or [node.module]
            for t in targets:
                if t == "astrobot_mnf" or (t.startswith("astrobot_mnf.") and t.count(".") == 1
                                           and t[13:] not in mods):  # fmt: skip
                    deps.add("__init__")  # the package root (its lazy API, __version__)
                elif t.startswith("astrobot_mnf."):
                    hit = _resolve(t[len("astrobot_mnf.") :], mods)
                    if hit is not None:
                        deps.add(hit)
        deps.discard(name)
        graph[name] = deps
    return graph


def layer_of(module: str) -> int:
    best, level = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes.split():
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, level = len(p), i
    assert level is not None, f"{module}: in no layer of LAYERS"
    return level


def _cycles(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_has_a_layer():
    for name in modules():
        layer_of(name)


def test_no_import_cycle():
    assert _cycles(import_graph()) == []


def test_no_import_from_a_lower_layer_to_a_higher_one():
    up = [
        f"{a} ({LAYERS[layer_of(a)][0]}) imports {b} ({LAYERS[layer_of(b)][0]})"
        for a, deps in sorted(import_graph().items())
        for b in sorted(deps)
        if layer_of(b) > layer_of(a)
    ]
    assert up == [], "\n".join(up)


def test_the_checks_see_a_cycle_and_an_upward_import():
    graph = {"a": {"b"}, "b": {"a"}, "c": set()}
    assert _cycles(graph) == [["a", "b"]]
    assert layer_of("kinematics") > layer_of("layout.model")
    assert layer_of("layout.hexgrid") > layer_of("collision.model") > layer_of("kinematics")


def test_architecture_doc_lists_the_same_layers():
    text = (REPO / "docs" / "architecture.md").read_text()
    block = re.search(r"<!-- layers -->\n```text\n(.*?)```", text, re.S)
    assert block, "docs/architecture.md: no <!-- layers --> block"
    rows = [ln.split("|") for ln in block.group(1).strip().splitlines()]
    assert [(r[0].strip(), r[1].strip()) for r in rows] == [
        (name, prefixes) for name, prefixes in reversed(LAYERS)
    ]
