"""The API's result objects and seeds (issue 25, item 6): the short repr, load_result,
``Batch.summary()``, seeds the scikit-learn way, ``batch --json`` and ``report --json``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.cli.main import main
from astrobot_mnf.seeds import as_seed


@pytest.fixture(scope="module")
def layout():
    return am.load_layout("demo-19")


@pytest.fixture(scope="module")
def result(layout):
    return am.plan(layout, am.random_targets(layout, seed=3))


def test_repr_is_one_short_line(result):
    text = repr(result)
    assert "\n" not in text and len(text) < 150 and "array" not in text
    for part in ("method='mnf'", "robots=19", "reached=19/19", f"steps={result.steps}"):
        assert part in text
    assert "motion_time_s=" in text and "collisions=0" in text
    html = result._repr_html_()
    assert html.startswith("<table>") and "19/19" in html and "array" not in html


def test_load_result_round_trips_a_saved_plan(tmp_path, result):
    am.save(result, tmp_path / "r.h5")
    back = am.load_result(tmp_path / "r.h5")
    assert type(back) is type(result)
    assert back.summary() == result.summary()
    for name in ("robot_ids", "has_target", "reached", "convergence_step", "failure", "blocking"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    # angles are stored in degrees, the paths as float32
    np.testing.assert_allclose(back.paths, result.paths, rtol=0, atol=1e-6)
    np.testing.assert_allclose(back.target_angles, result.target_angles, rtol=0, atol=1e-12)
    assert back.dt == result.dt and back.verification == result.verification
    assert back.config == result.config and back.layout == result.layout
    assert am.verify(back).ok  # the object plan returns: the API works on it
    am.save(back, tmp_path / "again.h5")
    assert am.load_result(tmp_path / "again.h5").summary() == result.summary()


def test_load_result_refuses_other_files(tmp_path):
    with pytest.raises(am.InputError, match="no such|cannot open"):
        am.load_result(tmp_path / "missing.h5")
    (tmp_path / "x.h5").write_text("not hdf5")
    with pytest.raises(am.InputError, match="x.h5"):
        am.load_result(tmp_path / "x.h5")


def test_seed_forms(layout):
    a = am.random_targets(layout, seed=11)
    b = am.random_targets(layout, seed=np.int64(11))
    assert a.seed == b.seed == 11
    np.testing.assert_array_equal(a.xy, b.xy)  # the same int: bit for bit
    ss = np.random.SeedSequence(5)
    assert as_seed(ss) == as_seed(np.random.SeedSequence(5))  # a sequence is not consumed
    g1, g2 = np.random.default_rng(7), np.random.default_rng(7)
    first = [as_seed(g1), as_seed(g1)]
    assert first == [as_seed(g2), as_seed(g2)] and first[0] != first[1]  # a generator advances
    t = am.random_targets(layout, seed=np.random.default_rng(7))
    assert t.seed == first[0]  # the drawn field seed is kept, so the field can be repeated
    np.testing.assert_array_equal(am.random_targets(layout, seed=t.seed).xy, t.xy)
    assert 0 <= as_seed(None) < 2**32


@pytest.mark.parametrize("bad", [1.5, -1, True, "3", np.random.RandomState(0)])
def test_bad_seeds_name_seed(layout, bad):
    with pytest.raises(am.InputError, match=r"^seed: .*got "):
        am.random_targets(layout, seed=bad)


def test_run_batch_takes_seed_forms(tmp_path, layout):
    with pytest.raises(am.InputError, match="seed"):
        am.run_batch(layout, tmp_path / "x.h5", fields=1, seed=-2, workers=1)
    am.run_batch(layout, tmp_path / "a.h5", fields=2, seed=np.random.SeedSequence(4), workers=1)
    am.run_batch(
        layout, tmp_path / "b.h5", fields=2, seed=as_seed(np.random.SeedSequence(4)), workers=1
    )
    a, b = am.load_batch(tmp_path / "a.h5"), am.load_batch(tmp_path / "b.h5")
    # summary() is a method, like FieldOutcome.summary(); indexing still reads the columns
    assert a.summary() is a.summary and list(a.summary()["job"]) == [0, 1]
    np.testing.assert_array_equal(a.summary()["seed"], b.summary["seed"])
    np.testing.assert_array_equal(a.summary()["steps"], b.summary()["steps"])


def test_batch_and_report_json(tmp_path, capsys):
    out = tmp_path / "b.h5"
    batch = ["batch", "demo-19", "--fields", "2", "--workers", "1", "--out", str(out), "--json"]
    assert main(batch) == 0
    doc = json.loads(capsys.readouterr().out)  # one JSON object, nothing else
    assert doc["total"] == 2 and doc["planned"] == 2 and doc["out"] == str(out)
    assert doc["summary"]["job"] == [0, 1] and len(doc["summary"]["completeness"]) == 2
    assert main(batch) == 0  # resumed: nothing to plan, the same summary
    again = json.loads(capsys.readouterr().out)
    assert again["skipped"] == 2 and again["summary"] == doc["summary"]
    assert main(["report", str(out), "-o", str(tmp_path / "rep"), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep == json.loads((tmp_path / "rep" / "report.json").read_text())
    assert rep["fields_finished"] == 2
