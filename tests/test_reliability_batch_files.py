"""Issue 26 item 12 and 17: edited batch files give one line and exit 2; report.md
escapes what it quotes from the file.

The bad files are a small real batch file (two demo-19 fields) edited with h5py.
"""

from __future__ import annotations

import re
import shutil

import h5py
import numpy as np
import pytest

from astrobot_mnf.store.batch_check import MAX_JOBS
from tests.hardening_support import assert_one_line_error, cli


@pytest.fixture(scope="module")
def real_batch(tmp_path_factory):
    from astrobot_mnf.cli.main import main

    out = tmp_path_factory.mktemp("batch") / "b.h5"
    assert main(["batch", "demo-19", "--fields", "2", "--workers", "1", "--quiet",
                 "--out", str(out)]) == 0  # fmt: skip
    return out


def _attr(name, value):
    def edit(f):
        if value is None:
            del f.attrs[name]
        else:
            f.attrs[name] = value

    return edit


def _del(path):
    def edit(f):
        del f[path]

    return edit


def _replace(path, data):
    def edit(f):
        del f[path]
        f[path] = data

    return edit


def _huge_summary(f):
    f["summary"].resize((10**12,))


def _nan_summary(f):
    t = f["summary"][:]
    for name in t.dtype.names:
        if t.dtype[name].kind == "f":
            t[name] = np.nan
    f["summary"][:] = t


def _float_steps(f):
    t = f["summary"][:]
    dt = [(n, "f8" if n == "steps" else t.dtype[n]) for n in t.dtype.names]
    new = np.zeros(len(t), dtype=dt)
    for n in t.dtype.names:
        new[n] = t[n]
    new["steps"] = np.nan
    del f["summary"]
    f.create_dataset("summary", data=new, maxshape=(None,), chunks=(256,))


def _group_attr(name, value):
    def edit(f):
        f["fields/000000"].attrs[name] = value

    return edit


def _huge_paths(f):
    f["fields/000000"].create_dataset("paths", shape=(10**9, 19, 2), dtype="f4", chunks=True)


CASES = {
    "no fields group": (_del("fields"), "fields"),
    "no summary": (_del("summary"), "summary"),
    "summary of wrong shape": (_replace("summary", np.zeros((2, 3))), "summary"),
    "summary declared huge": (_huge_summary, "summary"),
    "NaN summary": (_nan_summary, None),
    "steps of another dtype": (_float_steps, "steps"),
    "null spec_json": (_attr("spec_json", "null"), "spec_json"),
    "spec_json config of a number": (_attr("spec_json", '{"config": 3}'), "config"),
    "spec_json config of bad values": (
        _attr("spec_json", '{"config": {"step_deg": "x", "speed_deg_s": 0}}'),
        None,
    ),
    "bad spec_json": (_attr("spec_json", "{"), "spec_json"),
    "spec_json of a number": (_attr("spec_json", 3), "spec_json"),
    "deep spec_json": (_attr("spec_json", "[" * 100_000 + "]" * 100_000), "spec_json"),
    "no layout_json": (_attr("layout_json", None), "layout_json"),
    "bad summary_json": (_group_attr("summary_json", "[1, 2"), "summary_json"),
    "null summary_json": (_group_attr("summary_json", "null"), "summary_json"),
    "job attr of a string": (_group_attr("job", "x"), "job"),
    "wrong kind": (_attr("kind", "assignment"), "kind"),
    "unknown kind": (_attr("kind", "nope"), "kind"),
    "kind of a number": (_attr("kind", 7), "kind"),
    "format_version 99": (_attr("format_version", 99), "newer"),
    "format_version 1": (_attr("format_version", 1), "format_version"),
    "format_version a string": (_attr("format_version", "2"), "format_version"),
    "n_jobs huge": (_attr("n_jobs", 10**15), "n_jobs"),
    "robot_ids of wrong shape": (_replace("fields/000000/robot_ids", np.zeros((19, 2))), "000000"),
    "reached too short": (_replace("fields/000000/reached", np.ones(3, bool)), "reached"),
    "failure of numbers": (_replace("fields/000000/failure", np.zeros(19)), "failure"),
    "paths declared huge": (_huge_paths, "paths"),
    "field group missing": (_del("fields/000001"), None),
    "odd column name": (None, "summary"),
}


def _odd_column(f):
    t = f["summary"][:]
    names = list(t.dtype.names)
    names[-1] = "param_../../x"
    t.dtype.names = names
    del f["summary"]
    f.create_dataset("summary", data=t, maxshape=(None,), chunks=(256,))


CASES["odd column name"] = (_odd_column, "summary")


@pytest.mark.parametrize("case", sorted(CASES))
def test_edited_batch_file_is_one_line(case, real_batch, tmp_path, capsys):
    edit, needle = CASES[case]
    bad = tmp_path / "bad.h5"
    shutil.copy(real_batch, bad)
    with h5py.File(bad, "a") as f:
        edit(f)
    before = bad.read_bytes()
    rc, _, err = cli(capsys, "report", bad, "-o", tmp_path / "rep")
    if needle is None and rc == 0:  # NaN values / a missing field are reportable
        assert "Traceback" not in err
    else:
        assert_one_line_error(rc, err, *([needle] if needle else []))
    # resuming the same batch on it: refused in one line, or a clean resume; the
    # refused file is never appended to
    rc, _, err = cli(capsys, "batch", "demo-19", "--fields", "2", "--workers", "1",
                     "--quiet", "--out", bad)  # fmt: skip
    if rc != 0:
        assert_one_line_error(rc, err)
        assert bad.read_bytes() == before


def test_newer_format_is_never_appended_to(real_batch, tmp_path, capsys):
    bad = tmp_path / "v99.h5"
    shutil.copy(real_batch, bad)
    with h5py.File(bad, "a") as f:
        f.attrs["format_version"] = 99
    before = bad.read_bytes()
    rc, _, err = cli(capsys, "batch", "demo-19", "--fields", "3", "--workers", "1",
                     "--quiet", "--out", bad)  # fmt: skip
    assert_one_line_error(rc, err, "format_version", "99", "newer")
    assert bad.read_bytes() == before


def test_max_jobs_is_the_batch_bound():
    from astrobot_mnf.cli import batch_cmd

    assert batch_cmd.MAX_JOBS == MAX_JOBS == 100_000


def test_assignment_file_without_kind_is_one_line(tmp_path, capsys):
    out = tmp_path / "a.h5"
    rc, _, err = cli(capsys, "assign-batch", "demo-19", "--fields", "1", "--workers", "1",
                     "--quiet", "--out", out)  # fmt: skip
    assert rc == 0, err
    with h5py.File(out, "a") as f:
        del f.attrs["kind"]  # now read as a field batch
    rc, _, err = cli(capsys, "report", out, "-o", tmp_path / "rep")
    assert_one_line_error(rc, err, "kind")


EVIL = "<img src=x onerror=alert(1)>|`x`"


def _pipes(line: str) -> int:
    return len(line.replace("\\|", "")) - len(line.replace("\\|", "").replace("|", ""))


def test_report_md_escapes_what_it_quotes(real_batch, tmp_path, capsys):
    bad = tmp_path / "<img src=x onerror=alert(1)>.h5"
    shutil.copy(real_batch, bad)
    with h5py.File(bad, "a") as f:
        g = f["fields/000000"]
        reached = g["reached"][()]
        reached[0] = False
        g["reached"][...] = reached
        failure = g["failure"].asstr()[()].astype(object)
        failure[0] = EVIL
        del g["failure"]
        g.create_dataset("failure", data=failure, dtype=h5py.string_dtype("utf-8"))
        t = f["summary"][:]
        row = int(np.flatnonzero(t["job"] == 0)[0])
        t["completeness"][row] = 18 / 19
        t["targets_file"][row] = "t|`1`<b>.json"
        f["summary"][:] = t
        f.attrs["command_line"] = "astrobot-mnf batch x | `y` <script>"
    rc, _, err = cli(capsys, "report", bad, "-o", tmp_path / "rep")
    assert rc == 0, err
    md = (tmp_path / "rep" / "report.md").read_text()
    # code spans show their text literally; outside them no < is left raw
    outside = re.sub(r"(`+) .*? \1|(`+)[^`].*?\2", "", md)
    assert "<" not in outside and "<img" not in md
    assert "&lt;img src=x onerror=alert(1)&gt;" in md
    rows = [ln for ln in md.splitlines() if ln.startswith("| 0 (job 0")]
    assert len(rows) == 1 and _pipes(rows[0]) == 6, rows  # 5 cells, no stray |
    html = (tmp_path / "rep" / "report.html").read_text()
    assert "<img src=x" not in html
