"""The one atomic writer: the target is replaced whole or not at all."""

from __future__ import annotations

import errno
import os

import pytest

from astrobot_mnf.atomic import atomic_path, write_text_atomic


def test_success_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    write_text_atomic(target, "new ✓")
    assert target.read_text(encoding="utf-8") == "new ✓"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_failure_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    seen = []
    with pytest.raises(OSError, match="No space"), atomic_path(target) as tmp:
        seen.append(tmp)
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert target.read_text() == "old"
    assert not seen[0].exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_any_exception_cleans_up_and_propagates(tmp_path):
    target = tmp_path / "new.h5"
    with pytest.raises(KeyError), atomic_path(target) as tmp:
        tmp.write_bytes(b"x")
        raise KeyError("bad input")
    assert list(tmp_path.iterdir()) == []


def test_temporary_is_hidden_beside_the_target_with_pid_and_random_part(tmp_path):
    target = tmp_path / "r.h5"
    with atomic_path(target) as a, atomic_path(target) as b:
        a.write_text("a")
        b.write_text("b")
        for tmp in (a, b):
            assert tmp.parent == tmp_path
            assert tmp.name.startswith(".r.h5.") and tmp.name.endswith(".tmp")
            assert f".{os.getpid()}." in tmp.name
        assert a != b  # two writers of one path in one process do not collide
    assert target.read_text() in ("a", "b") and len(list(tmp_path.iterdir())) == 1


def test_a_missing_directory_fails_without_a_trace(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_text_atomic(tmp_path / "no" / "f.txt", "x")
    assert list(tmp_path.iterdir()) == []
