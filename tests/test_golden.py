"""Behaviour is kept: the golden fields plan exactly as recorded, bit for bit.

The records (``tests/data/goldens.json``, written by ``python -m tests.goldens --write``)
hold steps, reached and failed robots, collisions, verified minimum clearance and a
digest of the joint paths. The reproducibility promise is bit-identical plans on every
x86-64 CPU (docs/reproducibility.md), so the digests are compared exactly here and
``tests/test_reproducibility.py`` recomputes the fast cases with the CPU features
reduced. Three cases run in the default suite, all of them under ``-m slow``.
"""

from __future__ import annotations

import pytest

from tests import goldens

RECORDED = goldens.recorded()
CASES = goldens.cases()


def _param(name):
    marks = () if name in goldens.FAST else (pytest.mark.slow,)
    return pytest.param(name, id=name, marks=marks)


def test_every_case_is_recorded():
    assert sorted(RECORDED) == sorted(CASES)


@pytest.mark.parametrize("name", [_param(n) for n in sorted(CASES)])
def test_golden_case_plans_as_recorded(name):
    got, want = CASES[name](), RECORDED[name]
    if "min_clearance" in want:  # the digest below decides; this names what moved first
        assert got["steps"] == want["steps"]
        assert got["reached"] == want["reached"]
        assert got["failed"] == want["failed"]
        assert got["collisions"] == want["collisions"] == 0
        assert got["min_clearance"] == pytest.approx(want["min_clearance"], abs=1e-9)
    assert got == want
