"""Issue 26 items 8 and 13: bounded ``batch --fields`` / ``--workers`` and
``build-kernels`` with a cache it cannot write."""

from __future__ import annotations

import time

import pytest

from astrobot_mnf.cli import batch_cmd
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_check import MAX_JOBS
from tests.hardening_support import assert_one_line_error, cli

# --- item 8 -------------------------------------------------------------------


@pytest.mark.parametrize("command", ["batch", "assign-batch"])
def test_huge_fields_is_refused_at_once(command, tmp_path, capsys):
    out = tmp_path / "b.h5"
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, command, "demo-19", "--fields", "99999999999", "--out", out)
    assert_one_line_error(rc, err, "--fields", str(MAX_JOBS))
    assert time.perf_counter() - t0 < 2.0
    assert not out.exists()


def test_fields_times_sweep_is_bounded(tmp_path, capsys):
    argv = ("batch", "demo-19", "--fields", MAX_JOBS // 2 + 1, "--sweep", "buffer_mm=0,0.1")
    rc, _, err = cli(capsys, *argv, "--out", tmp_path / "b.h5")
    assert_one_line_error(rc, err, "--fields", "2 --sweep combinations", str(MAX_JOBS))


def test_workers_are_capped_at_the_cpus(monkeypatch, capsys):
    monkeypatch.setattr(batch_cmd, "cpu_count", lambda: 2)
    assert batch_cmd.cap_workers(64, None) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--workers 64" in err and "using 2" in err
    assert batch_cmd.cap_workers(64, "local") == 2
    capsys.readouterr()
    assert batch_cmd.cap_workers(2, None) == 2 and batch_cmd.cap_workers(None, None) is None
    assert batch_cmd.cap_workers(64, "tcp://127.0.0.1:8786") == 64  # the cluster's workers
    assert capsys.readouterr().err == ""
    with pytest.raises(InputError, match="--workers"):
        batch_cmd.cap_workers(0, None)


def test_batch_with_too_many_workers_warns_once(tmp_path, capsys):
    # one field plans in this process: no pool is started
    out = tmp_path / "b.h5"
    rc, _, err = cli(capsys, "batch", "demo-19", "--fields", "1", "--workers", "64",
                     "--quiet", "--out", out)  # fmt: skip
    assert rc == 0, err
    lines = err.strip().splitlines()
    cpus = batch_cmd.cpu_count()
    if cpus < 64:
        assert len(lines) == 1 and f"using {cpus}" in lines[0], err


# --- item 13 ------------------------------------------------------------------


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "file"
    path.write_text("not a directory")
    return path


@pytest.mark.parametrize("where", ["cache_dir", "home"])
@pytest.mark.parametrize("strict", [False, True])
def test_build_kernels_with_an_unwritable_cache(where, strict, a_file, monkeypatch, capsys):
    pytest.importorskip("numba")
    if where == "cache_dir":  # root may write anywhere: a path under a file fails for all
        monkeypatch.setenv("ASTROBOT_MNF_CACHE_DIR", str(a_file / "cache"))
    else:
        monkeypatch.delenv("ASTROBOT_MNF_CACHE_DIR", raising=False)
        monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
        monkeypatch.setenv("HOME", str(a_file))
    rc, out, err = cli(capsys, "build-kernels", *(["--strict"] if strict else []))
    assert rc == (1 if strict else 0)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "cannot write the kernel cache" in err and str(a_file) in err
    assert "ASTROBOT_MNF_CACHE_DIR" in err and out == ""
