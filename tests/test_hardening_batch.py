"""Issue 11: batch inputs checked before the first field, resumes, and the lock file."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import pytest

import astrobot_mnf.cli.batch_cmd as batch_cmd
from astrobot_mnf.batch import BatchSpec, load_batch, run_batch
from astrobot_mnf.batch.lock import BatchLock, lock_path
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import layout_to_dict, preset_layout
from astrobot_mnf.targets import random_targets, save_targets
from tests.hardening_support import FAKE_BATCH, assert_one_line_error, cli, popen_cli
from tests.test_batch_support import SOLVER


@pytest.fixture()
def fake_solver(monkeypatch):
    """The batch command line with the fast stand-in solver."""
    orig = batch_cmd.spec_from_args
    monkeypatch.setattr(
        batch_cmd, "spec_from_args", lambda a: dataclasses.replace(orig(a), solver=SOLVER)
    )


@pytest.fixture()
def targets_dir(tmp_path, demo_layout):
    d = tmp_path / "fields"
    d.mkdir()
    model = CollisionModel(demo_layout)
    for k in range(4):
        save_targets(random_targets(model, k), d / f"t{k}.json")
    return d


def test_one_malformed_file_stops_the_batch_before_any_field(
    capsys, fake_solver, targets_dir, tmp_path
):
    (targets_dir / "t2.json").write_text('{"format": "astrobot-mnf-targets", "version": 1,')
    out = tmp_path / "b.h5"
    args = ["batch", "demo-19", "--targets-dir", targets_dir, "--out", out, "--workers", "1"]
    rc, _, err = cli(capsys, *args)
    assert_one_line_error(rc, err, "t2.json", "not valid JSON")
    assert not out.exists()
    (targets_dir / "t3.json").write_text("robot,x\n1,2\n")  # two bad files: both counted
    rc, _, err = cli(capsys, *args)
    assert_one_line_error(rc, err, "2 of 4 targets files", "t2.json")
    model = CollisionModel(preset_layout("demo-19"))
    save_targets(random_targets(model, 2), targets_dir / "t2.json")
    save_targets(random_targets(model, 3), targets_dir / "t3.json")
    rc, _, err = cli(capsys, *args, "--quiet")
    assert rc == 0, err
    assert len(load_batch(out).summary["job"]) == 4


def test_targets_file_for_another_layout_in_the_dir(capsys, fake_solver, targets_dir, tmp_path):
    model = CollisionModel(preset_layout("sdss-v-like"))
    save_targets(random_targets(model, 0), targets_dir / "t9.json")
    out = tmp_path / "b.h5"
    args = ["batch", "demo-19", "--targets-dir", targets_dir, "--out", out, "--workers", "1"]
    rc, _, err = cli(capsys, *args)
    assert_one_line_error(rc, err, "t9.json", "sdss-v-like", "--force")
    rc, _, err = cli(capsys, *args, "--force", "--quiet")
    assert rc == 0, err


def _spec(targets_dir, demo_layout):
    files = tuple(sorted(str(p) for p in targets_dir.glob("*.json")))
    return BatchSpec(
        layout=layout_to_dict(demo_layout), fields=len(files), targets=files, solver=SOLVER
    )


class _Stop(Exception):
    pass


def test_fixing_a_file_that_never_ran_resumes(targets_dir, demo_layout, tmp_path):
    out = tmp_path / "b.h5"
    spec = _spec(targets_dir, demo_layout)

    def stop_after_two(rec):
        if rec.field == 1:
            raise _Stop

    with pytest.raises(_Stop):
        run_batch(spec, out, workers=1, quiet=True, on_field=stop_after_two)
    assert sorted(load_batch(out).summary["job"]) == [0, 1]
    # t3 never ran: a new version of it is simply planned on resume
    model = CollisionModel(demo_layout)
    save_targets(random_targets(model, 33), targets_dir / "t3.json")
    done = run_batch(_spec(targets_dir, demo_layout), out, workers=1, quiet=True)
    assert (done.skipped, done.planned) == (2, 2)
    # t0 did run: changing it afterwards is refused, naming the file and its field
    save_targets(random_targets(model, 44), targets_dir / "t0.json")
    with pytest.raises(InputError, match=r"t0.json: changed since field 0"):
        run_batch(_spec(targets_dir, demo_layout), out, workers=1, quiet=True)


def test_second_batch_on_a_locked_file_refuses(capsys, fake_solver, tmp_path, monkeypatch):
    monkeypatch.setenv("HDF5_USE_FILE_LOCKING", "FALSE")
    out = tmp_path / "b.h5"
    with BatchLock(out):
        rc, _, err = cli(
            capsys, "batch", "demo-19", "--fields", "2", "--out", out, "--workers", "1"
        )
        assert_one_line_error(rc, err, "in use by another batch", "pid")
        assert not out.exists()
    assert not Path(lock_path(out)).exists()  # removed by its holder
    rc, _, err = cli(
        capsys, "batch", "demo-19", "--fields", "2", "--out", out, "--quiet", "--workers", "1"
    )
    assert rc == 0, err


def test_two_concurrent_batches_without_hdf5_locking(tmp_path):
    out = tmp_path / "b.h5"
    env = {"HDF5_USE_FILE_LOCKING": "FALSE", "FAKE_SOLVER_SLEEP": "0.25"}
    args = ["batch", "demo-19", "--fields", "40", "--out", out, "--workers", "1", "--quiet"]
    first = popen_cli(args, env=env, script=FAKE_BATCH)
    deadline = time.monotonic() + 60
    while not Path(lock_path(out)).exists():
        assert time.monotonic() < deadline
        time.sleep(0.05)
    second = popen_cli(args, env=env, script=FAKE_BATCH, stderr=-1)
    err = second.communicate(timeout=60)[1].decode()
    assert second.returncode == 2 and "in use by another batch" in err, err
    assert first.wait(timeout=60) == 0
    assert sorted(load_batch(out).summary["job"]) == list(range(40))


def test_stale_lock_file_does_not_block(tmp_path, demo_layout):
    out = tmp_path / "b.h5"
    with open(lock_path(out), "w") as f:  # left behind by a killed run: not locked
        f.write("999999\n")
    spec = BatchSpec(layout=layout_to_dict(demo_layout), fields=2, solver=SOLVER)
    assert run_batch(spec, out, workers=1, quiet=True).planned == 2


def test_identity_names_target_files_without_hashing_them(targets_dir, demo_layout, tmp_path):
    out = tmp_path / "b.h5"
    run_batch(_spec(targets_dir, demo_layout), out, workers=1, quiet=True)
    ident = load_batch(out).attrs["identity"]
    assert ident["targets"] == ["t0.json", "t1.json", "t2.json", "t3.json"]
    import h5py

    with h5py.File(out, "r") as f:
        rows = [json.loads(g.attrs["summary_json"]) for g in f["fields"].values()]
    assert all(len(r["targets_sha256"]) == 64 for r in rows)


def test_report_of_a_batch_with_a_none_sweep_value(capsys, demo_layout, tmp_path):
    out = tmp_path / "b.h5"
    spec = BatchSpec(
        layout=layout_to_dict(demo_layout),
        fields=2,
        sweep=(("mnf.alpha", (None, 2.0)),),
        solver=SOLVER,
    )
    run_batch(spec, out, workers=1, quiet=True)
    rc, _, err = cli(capsys, "report", out, "-o", tmp_path / "rep")
    assert rc == 0, err
