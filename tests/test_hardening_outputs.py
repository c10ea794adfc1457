"""Issue 11: every output path is checked before the work; inputs are never replaced."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import uuid
from pathlib import Path

import pytest

from astrobot_mnf.atomic import atomic_path
from astrobot_mnf.cli import outputs
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import bundled_layout_path
from tests.hardening_support import assert_one_line_error, cli, digest

QUICK = ("--max-steps", "5")


@pytest.fixture()
def layout_copy(tmp_path):
    path = tmp_path / "my.json"
    shutil.copy(bundled_layout_path("demo-19"), path)
    return path


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--plot", "{d}/out.xyz", "--out", "{d}/r.h5"], ["unsupported file type", ".xyz"]),
        (["--plot", "{d}/missing_dir/p.png"], ["cannot write", "missing_dir"]),
        (["--out", "{d}/missing_dir/r.h5"], ["cannot write", "missing_dir"]),
        (["--out", "{d}/r.txt"], ["unsupported file type"]),
        (["--out", "{d}"], ["unsupported file type"]),
    ],
)
def test_bad_output_paths_fail_before_planning(capsys, tmp_path, args, needles):
    rc, out, err = cli(capsys, "demo-19", *QUICK, *(a.format(d=tmp_path) for a in args))
    assert_one_line_error(rc, err, *needles)
    assert out == ""
    assert not (tmp_path / "r.h5").exists()  # nothing written before the check


def test_out_onto_an_input_is_refused_even_with_force(capsys, layout_copy):
    before = digest(layout_copy)
    for extra in ([], ["--force"]):
        rc, _, err = cli(capsys, layout_copy, "--out", layout_copy, *extra)
        assert_one_line_error(rc, err, "is an input")
    assert digest(layout_copy) == before


def test_out_onto_a_non_hdf5_file_needs_force(capsys, tmp_path):
    notes = tmp_path / "notes.h5"
    notes.write_text("my notes\n")
    rc, _, err = cli(capsys, "demo-19", *QUICK, "--out", notes)
    assert_one_line_error(rc, err, "--force")
    assert notes.read_text() == "my notes\n"
    rc, _, err = cli(capsys, "demo-19", *QUICK, "--out", notes, "--force")
    assert rc == 0, err
    assert outputs.is_hdf5(notes)
    rc, _, err = cli(capsys, "demo-19", *QUICK, "--out", notes)  # a result: replaced freely
    assert rc == 0, err


def test_targets_random_onto_its_layout(capsys, layout_copy):
    before = digest(layout_copy)
    rc, _, err = cli(capsys, "targets", "random", layout_copy, "-o", layout_copy)
    assert_one_line_error(rc, err, "is an input")
    assert digest(layout_copy) == before


def test_targets_random_onto_another_kind_of_file(capsys, tmp_path):
    other = tmp_path / "config.json"
    other.write_text('{"mine": 1}\n')
    rc, _, err = cli(capsys, "targets", "random", "demo-19", "-o", other)
    assert_one_line_error(rc, err, "--force")
    assert other.read_text() == '{"mine": 1}\n'
    rc, _, err = cli(capsys, "targets", "random", "demo-19", "-o", other, "--force")
    assert rc == 0, err
    rc, _, err = cli(capsys, "targets", "random", "demo-19", "-o", other)  # now a targets file
    assert rc == 0, err


def test_layout_hex_onto_another_kind_of_file(capsys, tmp_path):
    other = tmp_path / "x.json"
    other.write_text("[]\n")
    rc, _, err = cli(capsys, "layout", "hex", "--rings", "1", "-o", other)
    assert_one_line_error(rc, err, "--force")
    rc, _, err = cli(capsys, "layout", "hex", "--rings", "1", "-o", other, "--force")
    assert rc == 0, err


def test_report_and_paper_figures_onto_a_file(capsys, tmp_path):
    existing = tmp_path / "existing_file"
    existing.write_text("x")
    batch = tmp_path / "b.h5"
    batch.write_bytes(b"\x89HDF\r\n\x1a\n")  # the output check comes first
    rc, _, err = cli(capsys, "report", batch, "-o", existing)
    assert_one_line_error(rc, err, "not a directory")
    rc, _, err = cli(capsys, "paper", "figures", "-o", existing)
    assert_one_line_error(rc, err, "not a directory")
    assert existing.read_text() == "x"


def test_atomic_write_cleanup_never_raises(tmp_path, monkeypatch):
    def failing_unlink(self, *a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    def write():
        with atomic_path(tmp_path / "f.json") as tmp:
            tmp.write_text("half")
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "unlink", failing_unlink)
    with pytest.raises(InputError, match="No space left"):  # the first error, not unlink's
        outputs.guarded_write(tmp_path / "f.json", write)
    assert not (tmp_path / "f.json").exists()


def test_guarded_write_turns_errors_into_one_line(tmp_path):
    def boom():
        raise OSError(errno.EROFS, "Read-only file system")

    with pytest.raises(InputError, match="Read-only"):
        outputs.guarded_write(tmp_path / "r.h5", boom)
    with pytest.raises(InputError, match="not supported"):
        outputs.guarded_write(
            tmp_path / "r.xyz", lambda: (_ for _ in ()).throw(ValueError("not supported"))
        )


@pytest.fixture()
def readonly_dir(tmp_path):
    """A read-only tmpfs mount (root only; skipped where mounting is not allowed)."""
    d = tmp_path / f"ro-{uuid.uuid4().hex[:6]}"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro", "tmpfs", str(d)], capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a read-only filesystem here")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], capture_output=True)


def test_read_only_filesystem(capsys, readonly_dir):
    cases = [
        ["demo-19", *QUICK, "--out", readonly_dir / "r.h5"],
        ["demo-19", *QUICK, "--plot", readonly_dir / "r.png"],
        ["layout", "hex", "--rings", "1", "-o", readonly_dir / "l.json"],
        ["targets", "random", "demo-19", "-o", readonly_dir / "t.json"],
        ["batch", "demo-19", "--fields", "1", "--out", readonly_dir / "b.h5"],
        ["paper", "figures", "-o", readonly_dir / "figs"],
    ]
    for argv in cases:
        rc, _, err = cli(capsys, *argv)
        assert_one_line_error(rc, err, "Read-only file system")
    assert os.listdir(readonly_dir) == []


def test_run_replaces_only_its_own_result_and_animation(tmp_path):
    """``--out`` replaces a result file but not a batch file (any HDF5 used to count);
    ``--animate`` replaces its own GIF/HTML (they carry a mark) but not another page."""
    from tests.conftest import run_cli

    batch = run_cli("batch", "demo-19", "--fields", "1", "--out", "b.h5", "-q", cwd=tmp_path)
    assert batch.returncode == 0, batch.stderr
    before = (tmp_path / "b.h5").read_bytes()
    proc = run_cli("demo-19", "--seed", "1", "--out", "b.h5", "-q", cwd=tmp_path)
    assert proc.returncode == 2 and "use --force to replace it" in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and (tmp_path / "b.h5").read_bytes() == before
    for _ in range(2):  # a result file is the command's own output: replaced
        assert (
            run_cli("demo-19", "--seed", "1", "--out", "r.h5", "-q", cwd=tmp_path).returncode == 0
        )
    (tmp_path / "report.html").write_text("<html>a batch report</html>")
    proc = run_cli("demo-19", "--seed", "1", "--animate", "report.html", "-q", cwd=tmp_path)
    assert proc.returncode == 2 and (tmp_path / "report.html").read_text().endswith("</html>")
    for name in ("a.gif", "a.html"):
        for _ in range(2):
            got = run_cli("demo-19", "--seed", "1", "--animate", name, "-q", cwd=tmp_path)
            assert got.returncode == 0, got.stderr
    forced = run_cli(
        "demo-19", "--seed", "1", "--animate", "report.html", "--force", "-q", cwd=tmp_path
    )
    assert (
        forced.returncode == 0
        and "astrobot-mnf animation" in (tmp_path / "report.html").read_text()
    )
