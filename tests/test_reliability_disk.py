"""A full disk: every output whole or absent, one line and exit 2, batches resumable.

Two ways to run out of room without filling the machine's disk: a file-size limit
(``RLIMIT_FSIZE``, as ``ulimit -f`` sets; works for any user) in a child process, and
a fault-injecting ``fsync``; where the tests run as root, also a real 8 MB tmpfs.
"""

from __future__ import annotations

import errno
import os
import resource
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

from astrobot_mnf import atomic
from astrobot_mnf.atomic import write_bytes_atomic
from astrobot_mnf.store.reserve import DiskFull, SpaceReserve, field_bytes
from tests.hardening_support import REPO, assert_one_line_error, digest


def _limited(limit: int):
    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


def _cli(args, cwd, limit: int | None = None):
    return subprocess.run(
        [sys.executable, "-m", "astrobot_mnf.cli.main", *map(str, args)],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        preexec_fn=_limited(limit) if limit else None,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _leftovers(directory) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith("."))


def test_a_failed_sync_keeps_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic.os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        write_bytes_atomic(target, b"new" * 1000)
    assert target.read_bytes() == b"old"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("output", ["--out", "--animate", "--plot"])
def test_run_outputs_on_a_full_disk_keep_the_old_file(tmp_path, output):
    name = {"--out": "r.h5", "--animate": "a.gif", "--plot": "p.png"}[output]
    first = _cli(["run", "demo-19", "--seed", "1", output, name], tmp_path)
    assert first.returncode == 0, first.stderr
    before = digest(tmp_path / name)
    size = (tmp_path / name).stat().st_size
    again = _cli(["run", "demo-19", "--seed", "2", output, name, "--force"], tmp_path, size // 2)
    lines = [ln for ln in again.stderr.splitlines() if "error" in ln]
    assert again.returncode == 2, again.stderr
    assert "Traceback" not in again.stderr and len(lines) == 1, again.stderr
    assert "cannot write" in lines[0] and "too large" in lines[0].lower(), lines
    assert digest(tmp_path / name) == before
    assert _leftovers(tmp_path) == []


def _batch(tmp_path, limit=None):
    args = ["batch", "demo-19", "--fields", "12", "--keep-paths", "--workers", "1"]
    return _cli([*args, "--out", "b.h5", "-q"], tmp_path, limit)


def test_batch_on_a_full_disk_stops_with_one_line_and_resumes(tmp_path):
    # each demo-19 field with paths reserves 1.03 MB (and takes some 40 kB): a few fit
    r = _batch(tmp_path, limit=1_200_000)
    assert_one_line_error(r.returncode, r.stderr, "file-size limit", "resume")
    with h5py.File(tmp_path / "b.h5", "r") as f:
        kept = len(f["fields"])
    assert 0 < kept < 12
    report = _cli(["report", "b.h5", "-o", "rep"], tmp_path)
    assert report.returncode == 0, report.stderr
    resumed = _batch(tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    with h5py.File(tmp_path / "b.h5", "r") as f:
        assert len(f["fields"]) == 12 and len(f["summary"]) == 12
    assert [n for n in _leftovers(tmp_path) if not n.endswith(".lock")] == []


def test_the_reserve_refuses_more_than_the_disk_holds(tmp_path):
    reserve = SpaceReserve(tmp_path / "b.h5")
    try:
        reserve.probe(1 << 16)
        assert reserve.path.exists() and reserve.path.stat().st_size == 0
        with pytest.raises(DiskFull, match="disk full"):
            reserve.hold(1 << 62)  # no filesystem has 4 EiB free
    finally:
        reserve.close()
    assert not reserve.path.exists()
    arrays = {"paths": np.zeros((10, 50, 2)), "reached": np.zeros(50, bool)}
    assert field_bytes(arrays) == (1 << 20) + 4000 + 50  # paths are stored as float32


def _tmpfs(tmp_path):
    mnt = tmp_path / "disk"
    mnt.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root (the file-size-limit tests cover the rest)")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(mnt)])
    if r.returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    return mnt


def test_a_real_full_tmpfs(tmp_path):
    mnt = _tmpfs(tmp_path)
    try:
        first = _cli(["run", "demo-19", "--seed", "1", "--animate", "a.gif"], mnt)
        assert first.returncode == 0, first.stderr
        before = digest(mnt / "a.gif")
        free = os.statvfs(mnt).f_bavail * os.statvfs(mnt).f_frsize
        (mnt / "fill").write_bytes(b"\0" * (free - 300_000))
        gif = _cli(["run", "demo-19", "--seed", "2", "--animate", "a.gif", "--force"], mnt)
        assert gif.returncode == 2 and "No space left" in gif.stderr, gif.stderr
        assert digest(mnt / "a.gif") == before  # a 0.7 MB GIF does not fit in 0.3 MB
        small = _cli(["run", "demo-19", "--seed", "2", "--out", "r.h5"], mnt)
        assert small.returncode == 0, small.stderr  # a 40 kB result does
        b = _batch(mnt)
        assert_one_line_error(b.returncode, b.stderr, "disk full", "resume")
        (mnt / "fill").unlink()
        assert _batch(mnt).returncode == 0
        with h5py.File(mnt / "b.h5", "r") as f:
            assert len(f["fields"]) == 12
    finally:
        subprocess.run(["umount", str(mnt)])
