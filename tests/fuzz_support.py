"""Hypothesis strategies shared by the fuzz tests (no tests in this module)."""

from __future__ import annotations

import copy

from hypothesis import strategies as st

# -- values and documents --------------------------------------------------------
json_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0, -1, 1e308, -1e-308, 1e-12, 360.0, 720.0, 180.0]),
    st.text(max_size=8),
)
json_values = st.recursive(
    json_scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


def _paths(doc, prefix=()):
    """Every (path, value) of a JSON document."""
    yield prefix, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for k, v in enumerate(doc[:3]):
            yield from _paths(v, (*prefix, k))


@st.composite
def mutated(draw, base):
    """``base`` with one to three values replaced, deleted or scaled."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p, _ in _paths(doc) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        key = path[-1]
        action = draw(st.sampled_from(["set", "delete", "scale"]))
        if action == "delete":
            del parent[key]
        elif action == "scale" and isinstance(parent[key], int | float):
            parent[key] = parent[key] * draw(st.sampled_from([0, -1, 0.5, 2, 1e6]))
        else:
            parent[key] = draw(json_values)
    return doc
