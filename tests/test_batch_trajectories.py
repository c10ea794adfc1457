"""``batch --trajectories``: every field's hardware trajectories exported and verified in
the worker, their motion in the summary rows, ``--json`` and the report's motion panel;
the default batch unchanged; bad values refused in one line."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout

import h5py
import pytest

from astrobot_mnf.batch import BatchSpec
from astrobot_mnf.batch.trajectory_job import EXPORT_COLUMNS
from astrobot_mnf.cli.main import main
from astrobot_mnf.store.batch_file import SUMMARY_COLUMNS
from tests.hardening_support import assert_one_line_error, cli

ARGS = ("batch", "demo-19", "--fields", "2", "--workers", "1", "--quiet")


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """A 2-field demo-19 batch with --trajectories and its ``--json`` output."""
    out = tmp_path_factory.mktemp("traj") / "b.h5"
    buf, err = io.StringIO(), io.StringIO()
    with redirect_stdout(buf), redirect_stderr(err):
        rc = main([*ARGS, "--trajectories", "--json", "--out", str(out)])
    assert rc == 0, err.getvalue()
    return out, json.loads(buf.getvalue())


def test_rows_hold_the_exported_motion(batch):
    out, doc = batch
    s = doc["summary"]
    assert doc["planned"] == 2 and all(name in s for name, _ in EXPORT_COLUMNS)
    assert s["export_verified"] == [True, True]
    for k in range(2):
        assert s["executed_motion_s"][k] >= s["lower_bound_s"][k] > 0
        ratio = s["executed_motion_s"][k] / s["lower_bound_s"][k]
        assert s["executed_ratio"][k] == pytest.approx(ratio)
        assert s["executed_ratio"][k] <= s["raw_ratio"][k] + 1e-12
        assert 2 <= s["points_per_joint"][k] <= s["points_per_joint_max"][k]
        assert s["export_wall_s"][k] > 0 and s["export_min_clearance"][k] > 0
    with h5py.File(out) as f:
        assert f.attrs["kind"] == "trajectory"
        assert json.loads(f.attrs["spec_json"])["export"]["tolerance_deg"] == 0.1
        names = f["summary"].dtype.names
    assert names == tuple(n for n, _ in (*SUMMARY_COLUMNS, *EXPORT_COLUMNS))


def test_report_has_the_motion_panel(batch, capsys, tmp_path):
    out, _ = batch
    rc, stdout, err = cli(capsys, "report", out, "--out", tmp_path / "rep")
    assert rc == 0, err
    assert "2/2 exported motions verified" in stdout
    rep = tmp_path / "rep"
    assert (rep / "motion.png").stat().st_size > 0
    r = json.loads((rep / "report.json").read_text())
    assert r["motion"]["verified"] == 2 and "motion.png" in r["figures"]
    assert r["motion"]["executed_ratio"]["n"] == 2
    md, html = (rep / "report.md").read_text(), (rep / "report.html").read_text()
    assert "## Exported motion" in md and "exported / lower bound" in md
    assert "<h2>Exported motion" in html and html.rstrip().endswith("</html>")


def test_resume_and_refusal_of_another_kind(batch, capsys):
    out, _ = batch
    rc, stdout, err = cli(capsys, *ARGS, "--trajectories", "--json", "--out", out)
    assert rc == 0 and json.loads(stdout)["skipped"] == 2, err
    # the same file without --trajectories (or with other export settings): one line
    rc, _, err = cli(capsys, *ARGS, "--out", out)
    assert_one_line_error(rc, err, str(out))
    rc, _, err = cli(capsys, *ARGS, "--trajectories", "--tolerance", "0.2", "--out", out)
    assert_one_line_error(rc, err, "differs in: export")


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (("--trajectories", "--tolerance", "-1"), "--tolerance: must be a finite number >= 0"),
        (("--trajectories", "--accel", "0"), "--accel: must be a finite number > 0"),
        (("--trajectories", "--accel", "nan"), "--accel"),
        (("--tolerance", "0.2"), "--tolerance: only with --trajectories"),
        (("--no-shorten",), "--shorten: only with --trajectories"),
        (("--trajectories", "--transitions"), "--trajectories: not with --transitions"),
    ],
)
def test_bad_values_one_line_exit_2(capsys, tmp_path, extra, needle):
    out = tmp_path / "b.h5"
    rc, _, err = cli(capsys, *ARGS, *extra, "--out", out)
    assert_one_line_error(rc, err, needle)
    assert not out.exists()


def test_the_default_batch_is_unchanged(capsys, tmp_path):
    out = tmp_path / "d.h5"
    rc, _, err = cli(capsys, *ARGS[:3], "1", *ARGS[4:], "--out", out)
    assert rc == 0, err
    with h5py.File(out) as f:
        assert f["summary"].dtype.names == tuple(n for n, _ in SUMMARY_COLUMNS)
        spec = json.loads(f.attrs["spec_json"])
        ident = json.loads(f.attrs["identity_json"])
        assert "kind" not in f.attrs or f.attrs["kind"] == "field"
    assert "export" not in spec and "export" not in ident and "kind" not in ident
    default = BatchSpec(layout={"robots": []}, fields=1)
    assert "export" not in default.to_dict() and "export" not in default.identity()


def test_the_api_runs_a_trajectory_batch(tmp_path):
    import astrobot_mnf as am

    out = tmp_path / "api.h5"
    am.run_batch(am.load_layout("demo-19"), out, fields=1, workers=1, trajectories=True)
    s = am.load_batch(out).summary()
    assert s["export_verified"].tolist() == [True] and s["executed_ratio"][0] >= 1.0
