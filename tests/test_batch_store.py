"""Batch specs, seeds, sweeps and the HDF5 store (writer, repair, load_batch)."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from astrobot_mnf.batch import BatchSpec, BatchWriter, field_seed, load_batch, parse_assignment
from astrobot_mnf.batch.field_job import record_from_result
from astrobot_mnf.batch.progress import progress_bar
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import layout_to_dict
from tests.test_batch_support import fake_result


@pytest.fixture
def spec(demo_layout):
    return BatchSpec(
        layout=layout_to_dict(demo_layout), fields=3, seed=5, sweep=(("max_steps", (50, 100)),)
    )


def _records(spec, jobs=None):
    for job in spec.jobs():
        if jobs is None or job.job in jobs:
            res = fake_result(19, job.seed, job.params.get("max_steps", 100))
            yield record_from_result(res, job, keep_paths=True)


def _writer(spec, path):
    return BatchWriter(
        path,
        spec.identity(),
        {"spec_json": json.dumps(spec.to_dict()), "layout_json": json.dumps(spec.layout)},
        spec.sweep,
        len(spec.jobs()),
    )


def test_seeds_are_deterministic_and_paired(spec):
    assert field_seed(5, 2) == field_seed(5, 2) != field_seed(5, 3) != field_seed(6, 3)
    jobs = spec.jobs()
    assert [j.job for j in jobs] == list(range(6))
    assert [j.seed for j in jobs[:3]] == [j.seed for j in jobs[3:]]
    assert [j.params["max_steps"] for j in jobs] == [50, 50, 50, 100, 100, 100]


@pytest.mark.parametrize(
    "text",
    [
        "max_steps",
        "max_steps=",
        "=1,2",
        "max_steps=1,,2",
        "nope=1,2",
        "max_steps=a,b",
        "max_steps=0",
        "method=mnf,xyz",
        "max_steps=3,3",
    ],
)
def test_bad_sweeps_are_input_errors(text):
    with pytest.raises(InputError):
        parse_assignment(text, many=True)


def test_sweep_values_take_the_setting_type():
    assert parse_assignment("mnf.alpha=1.5,none", True) == ("mnf.alpha", [1.5, None])
    assert parse_assignment("method=mnf,dnf", True) == ("method", ["mnf", "dnf"])
    assert parse_assignment("max_steps=10", False) == ("max_steps", [10])
    assert parse_assignment("dnf.sensing_radius=2,4", True) == ("dnf.sensing_radius", [2.0, 4.0])
    with pytest.raises(InputError, match=r"unknown setting 'lambda2' \(it is 'mnf.lambda2'\)"):
        parse_assignment("lambda2=3", False)
    with pytest.raises(InputError, match=r"mnf\.alpha: the confinement factor must be > 1"):
        parse_assignment("mnf.alpha=0.9", False)


def test_spec_validation(demo_layout):
    with pytest.raises(InputError, match="--fields"):
        BatchSpec(layout=layout_to_dict(demo_layout), fields=0)
    with pytest.raises(InputError, match="--seed"):
        BatchSpec(layout=layout_to_dict(demo_layout), fields=1, seed=-1)


def test_write_then_load(spec, tmp_path):
    path = tmp_path / "b.h5"
    with _writer(spec, path) as w:
        for rec in reversed(list(_records(spec))):  # completion order differs from job order
            w.write(rec)
    b = load_batch(path)
    assert list(b.summary["job"]) == list(range(6))
    assert b.sweep_names == ["max_steps"]
    assert list(b.summary["param_max_steps"]) == [50] * 3 + [100] * 3
    assert b.attrs["format_version"] == 2 and b.attrs["spec"]["fields"] == 3
    f0 = b.field(4)
    ref = fake_result(19, spec.jobs()[4].seed, 100)
    np.testing.assert_array_equal(f0["reached"], ref.reached)
    np.testing.assert_array_equal(f0["failure"], ref.failure)
    assert f0["paths"].dtype == np.float32 and f0["params"] == {"max_steps": 100}
    assert set(b.failures()) == {"deadlock", "displaced"}
    with h5py.File(path, "r") as f:  # plain h5py is enough
        assert f["summary"].shape == (6,)
        assert f["fields/000004/target_angles"].attrs["units"] == "deg"


def test_resume_drops_incomplete_groups(spec, tmp_path):
    path = tmp_path / "b.h5"
    recs = list(_records(spec))
    with _writer(spec, path) as w:
        for rec in recs[:3]:
            w.write(rec)
        w.write(recs[3])
    with h5py.File(path, "a") as f:  # as if killed after the row, before 'finished'
        del f["fields/000003"].attrs["finished"]
    assert list(load_batch(path).summary["job"]) == [0, 1, 2]
    with _writer(spec, path) as w:
        assert w.resumed and w.finished == {0, 1, 2}
        for rec in recs[3:]:
            w.write(rec)
    b = load_batch(path)
    assert list(b.summary["job"]) == list(range(6))


def test_resume_refuses_other_configuration(spec, tmp_path, demo_layout):
    path = tmp_path / "b.h5"
    with _writer(spec, path) as w:
        w.write(next(_records(spec)))
    other = BatchSpec(layout=layout_to_dict(demo_layout), fields=3, seed=6, sweep=spec.sweep)
    with pytest.raises(InputError, match="different configuration.*seed"):
        _writer(other, path)
    (tmp_path / "x.h5").write_text("not hdf5")
    with pytest.raises(InputError):
        _writer(spec, tmp_path / "x.h5")


def test_progress_bar_silent_without_tty(tmp_path):
    with open(tmp_path / "log", "w") as stream:
        bar = progress_bar(10, quiet=False, stream=stream)
        bar.update(3)
        bar.close()
    assert (tmp_path / "log").read_text() == ""
    assert progress_bar(10, quiet=True).disable


def test_a_batch_begun_under_the_old_seed_streams_is_not_resumed(spec, tmp_path):
    """Fields of a file begun before seeds.FIELD_RULE drew other targets: resuming it
    would mix two rules in one file, so the identity names the rule and resume refuses."""
    path = tmp_path / "old.h5"
    old = {k: v for k, v in spec.identity().items() if k != "field_streams"}
    attrs = {"spec_json": json.dumps(spec.to_dict()), "layout_json": json.dumps(spec.layout)}
    with BatchWriter(path, old, attrs, spec.sweep, len(spec.jobs())) as w:
        w.write(next(_records(spec)))
    with pytest.raises(InputError, match=r"differs in: field_streams\)"):
        _writer(spec, path)
    assert spec.identity()["field_streams"] == spec.to_dict()["field_streams"]
