"""CPU-independent elementary functions (astrobot_mnf.numerics) and the rule that keeps
the planner's decision path on them (docs/reproducibility.md)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf import numerics as nm

RNG = np.random.default_rng(20261217)


def _ulps(got, want) -> float:
    got, want = np.asarray(got, float), np.asarray(want, float)
    return float(np.max(np.abs(got - want) / np.spacing(np.abs(want))))


def test_sincos_is_accurate_to_two_ulps():
    x = np.concatenate([RNG.uniform(-40, 40, 50_000), RNG.uniform(-1e-4, 1e-4, 500)])
    s, c = nm.sincos(x)
    assert _ulps(s, [math.sin(v) for v in x]) <= 2
    assert _ulps(c, [math.cos(v) for v in x]) <= 2
    assert nm.sin(0.0) == 0.0 and nm.cos(0.0) == 1.0


def test_arctan2_and_arccos_are_accurate():
    y, x = RNG.uniform(-10, 10, 50_000), RNG.uniform(-10, 10, 50_000)
    assert _ulps(nm.arctan2(y, x), [math.atan2(a, b) for a, b in zip(y, x, strict=True)]) <= 4
    u = RNG.uniform(-1, 1, 50_000)
    assert _ulps(nm.arccos(u), [math.acos(v) for v in u]) <= 4
    assert nm.arctan2(0.0, 0.0) == 0.0
    assert nm.arctan2(0.0, -1.0) == pytest.approx(math.pi, abs=0)
    assert nm.arctan2(1.0, 0.0) == pytest.approx(math.pi / 2, abs=1e-16)
    assert np.isnan(nm.arccos(1.5))
    assert nm.arccos(1.0) == 0.0 and nm.arccos(-1.0) == pytest.approx(math.pi, abs=0)


def test_exp_log_power_are_accurate_with_their_edge_cases():
    e = RNG.uniform(-700, 700, 50_000)
    assert _ulps(nm.exp(e), [math.exp(v) for v in e]) <= 1
    p = np.exp(RNG.uniform(-700, 700, 50_000))
    assert _ulps(nm.log(p), [math.log(v) for v in p]) <= 2
    x, y = RNG.uniform(0, 100, 50_000), RNG.uniform(-3, 3, 50_000)
    got, want = nm.power(x, y), [a**b for a, b in zip(x, y, strict=True)]
    assert np.max(np.abs(got - want) / np.abs(want)) < 1e-14
    assert list(nm.exp(np.array([-1000.0, 1000.0]))) == [0.0, np.inf]
    assert np.isnan(nm.exp(np.nan)) and np.isnan(nm.log(-1.0)) and np.isnan(nm.log(np.nan))
    assert nm.log(0.0) == -np.inf and nm.log(np.inf) == np.inf
    assert list(nm.power(0.0, np.array([2.0, 0.0, -1.0]))) == [0.0, 1.0, np.inf]
    assert np.isnan(nm.power(-1.0, 0.5))


def _scalar_sincos():
    from astrobot_mnf import numerics_compiled as nc

    return nc.sincos_scalar.py_func  # the Python form of the kernel: the same arithmetic


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_sincos_keeps_the_identity_and_the_scalar_form_equals_the_array_form(x):
    s, c = nm.sincos(x)
    assert s * s + c * c == pytest.approx(1.0, abs=4e-16)
    assert _scalar_sincos()(x) == (float(s), float(c))


def test_compiled_forms_equal_the_array_forms_bit_for_bit():
    """The kernels' scalar arithmetic gives the numpy forms' bits (numba adds no FMA)."""
    from astrobot_mnf import numerics_compiled as nc

    x = RNG.uniform(-30, 30, 20_000)
    got = np.array([nc.sincos_scalar(v) for v in x])
    s, c = nm.sincos(x)
    assert np.array_equal(got[:, 0], s) and np.array_equal(got[:, 1], c)
    b, y = RNG.uniform(0, 50, 20_000), RNG.uniform(-2, 2, 20_000)
    b[:3] = 0.0
    out = np.empty_like(b)
    nc.power_into(b, y, out)
    assert np.array_equal(out, nm.power(b, y))


# -- the rule: no CPU-dispatched maths on the decision path ---------------------
PACKAGE = Path(__file__).resolve().parents[1] / "astrobot_mnf"
#: numpy / math functions whose float64 results depend on the CPU (SIMD dispatch, BLAS
#: kernels) or on the C library; the decision path uses astrobot_mnf.numerics instead
NUMPY_BANNED = {
    "sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh",
    "arcsinh", "arccosh", "arctanh", "exp", "exp2", "expm1", "log", "log2", "log10",
    "log1p", "power", "float_power", "hypot", "cbrt", "dot", "vdot", "inner", "matmul",
    "tensordot",
}  # fmt: skip
MATH_BANNED = {
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "exp", "exp2", "expm1", "log",
    "log2", "log10", "log1p", "pow", "hypot", "sinh", "cosh", "tanh", "cbrt",
}  # fmt: skip
#: figures and terminal output do not decide anything; numerics is the implementation
EXEMPT = ("viz/", "cli/", "numerics.py")


def _offences(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for node in ast.walk(tree):
        where = f"{path.relative_to(PACKAGE)}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            if node.value.id == "np" and node.attr in NUMPY_BANNED:
                out.append(f"{where} np.{node.attr}")
            if node.value.id == "math" and node.attr in MATH_BANNED:
                out.append(f"{where} math.{node.attr}")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            f = node.func
            linalg = isinstance(f.value, ast.Attribute) and f.value.attr == "linalg"
            if linalg and f.attr == "norm" and not any(k.arg == "axis" for k in node.keywords):
                out.append(f"{where} norm without axis (BLAS dot)")
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            out.append(f"{where} @ (BLAS)")
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            r, lft = node.right, node.left
            ints = all(isinstance(v, ast.Constant) and type(v.value) is int for v in (lft, r))
            square = isinstance(r, ast.Constant) and r.value == 2
            if not (ints or square):
                out.append(f"{where} ** {ast.unparse(r)} (numpy's power)")
    return out


def test_the_decision_path_uses_no_cpu_dependent_maths():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = str(path.relative_to(PACKAGE))
        if not rel.startswith(EXEMPT):
            found += _offences(path)
    assert found == [], "use astrobot_mnf.numerics:\n" + "\n".join(found)


def test_the_rule_catches_what_it_names(tmp_path):
    bad = PACKAGE / "_probe_rule.py"
    try:
        bad.write_text("import numpy as np\nx = np.exp(1.0) + np.ones(2) ** 1.5 + a @ b\n")
        found = _offences(bad)
    finally:
        bad.unlink()
    assert len(found) == 3
