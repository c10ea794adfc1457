"""Issue 26 items 16 and 17: files created next to the user's never follow a link,
never leave the output directory and never overwrite a file we did not create;
``paper --out FILE`` and an unreachable ``--scheduler`` fail before any file is made.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pytest

from astrobot_mnf.atomic import atomic_path, write_text_atomic
from astrobot_mnf.errors import InputError
from tests.hardening_support import assert_one_line_error, cli, digest


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


# --- the atomic writer ---------------------------------------------------------------


@pytest.mark.parametrize("write", ["text", "path"])
def test_a_link_planted_at_the_temporary_name_is_never_followed(tmp_path, monkeypatch, write):
    """The temporary name is created with O_EXCL | O_NOFOLLOW: a symbolic link (or a
    file) already there is skipped, never opened, and the next name is used."""
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    target = tmp_path / "out.json"
    planted = tmp_path / f".out.json.{os.getpid()}.AAAA.tmp"
    planted.symlink_to(victim)
    names = iter(["AAAA", "BBBB"])
    monkeypatch.setattr(tempfile, "_get_candidate_names", lambda: names)
    if write == "text":
        write_text_atomic(target, "new")
    else:
        with atomic_path(target) as tmp:
            assert tmp.name == f".out.json.{os.getpid()}.BBBB.tmp"
            tmp.write_text("new")
    assert victim.read_text() == "precious"
    assert planted.is_symlink() and os.readlink(planted) == str(victim)
    assert target.read_text() == "new" and not target.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["victim.txt", "out.json", planted.name]
    )


def test_the_temporary_is_created_by_us_with_the_usual_mode(tmp_path):
    with atomic_path(tmp_path / "r.h5") as tmp:
        assert tmp.is_file() and not tmp.is_symlink() and tmp.stat().st_size == 0
        tmp.write_bytes(b"x")
    write_text_atomic(tmp_path / "t.json", "{}")
    for name in ("r.h5", "t.json"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o666 & ~_umask()


def test_the_rename_replaces_a_link_itself_never_its_target(tmp_path):
    victim = tmp_path / "victim.json"
    victim.write_text("precious")
    link = tmp_path / "out.json"
    link.symlink_to(victim)
    write_text_atomic(link, "new")
    assert victim.read_text() == "precious"
    assert not link.is_symlink() and link.read_text() == "new"


# --- output paths that are links -----------------------------------------------------


def test_an_output_link_is_refused_unless_force(tmp_path, capsys):
    victim = tmp_path / "victim.json"
    victim.write_text("precious")
    link = tmp_path / "layout.json"
    link.symlink_to(victim)
    rc, _, err = cli(capsys, "layout", "hex", "--rings", "1", "-o", link)
    assert_one_line_error(rc, err, "-o: is a symbolic link", "--force")
    assert link.is_symlink() and victim.read_text() == "precious"
    rc, _, err = cli(capsys, "layout", "hex", "--rings", "1", "-o", link, "--force")
    assert rc == 0, err
    assert victim.read_text() == "precious"  # the link was replaced, not written through
    assert not link.is_symlink() and json.loads(link.read_text())


def test_force_removes_the_link_before_any_writer_runs(tmp_path):
    """So that a writer that opens by name (a figure, an animation) creates a new file."""
    from astrobot_mnf.cli.outputs import PLOT_SUFFIXES, check_output

    victim = tmp_path / "victim.png"
    victim.write_bytes(b"precious")
    link = tmp_path / "plot.png"
    link.symlink_to(victim)
    with pytest.raises(InputError, match="is a symbolic link"):
        check_output(link, "--plot", PLOT_SUFFIXES)
    assert link.is_symlink()
    assert check_output(link, "--plot", PLOT_SUFFIXES, force=True) == link
    assert not link.exists() and not link.is_symlink() and victim.read_bytes() == b"precious"
    (tmp_path / "d").mkdir()
    (tmp_path / "dl.png").symlink_to(tmp_path / "d")
    with pytest.raises(InputError, match="is a directory"):
        check_output(tmp_path / "dl.png", "--plot", PLOT_SUFFIXES, force=True)
    assert (tmp_path / "dl.png").is_symlink()


def test_a_dangling_output_link_is_refused_and_not_created_through(tmp_path, capsys):
    link = tmp_path / "t.json"
    link.symlink_to(tmp_path / "elsewhere.json")
    rc, _, err = cli(capsys, "targets", "random", "demo-19", "-o", link)
    assert_one_line_error(rc, err, "is a symbolic link")
    assert not (tmp_path / "elsewhere.json").exists()


def test_batch_out_link_is_refused_even_with_force(tmp_path, capsys):
    """A batch file is appended to in place and locked by its name: never via a link."""
    real = tmp_path / "real.h5"
    real.write_bytes(b"")
    link = tmp_path / "b.h5"
    link.symlink_to(real)
    rc, _, err = cli(capsys, "batch", "demo-19", "--fields", "1", "--out", link, "--force")
    assert_one_line_error(rc, err, "--out: is a symbolic link")
    assert real.read_bytes() == b"" and sorted(p.name for p in tmp_path.iterdir()) == [
        "b.h5",
        "real.h5",
    ]


# --- report directories and figure names ---------------------------------------------


def test_names_from_a_file_become_plain_file_names():
    from astrobot_mnf.viz.report_common import name_part, unique_name

    for hostile in ("../../etc/x", "/abs/path", "..", ".", "", "a\0b", "sub/../..", "é ü"):
        part = name_part(hostile)
        assert part and "/" not in part and "\0" not in part and not part.startswith(".")
    assert name_part("max_steps") == "max_steps"
    assert len(name_part("x" * 500)) == 80
    taken = {"a.png"}
    assert [unique_name("a.png", taken), unique_name("a.png", taken)] == ["a_2.png", "a_3.png"]


def test_save_png_refuses_a_path_out_of_the_directory(tmp_path):
    import matplotlib.figure

    from astrobot_mnf.viz.report_common import save_png

    fig = matplotlib.figure.Figure()
    for bad in ("../x.png", "a/b.png", "..", ""):
        with pytest.raises(ValueError, match="plain file name"):
            save_png(fig, tmp_path / "out", bad)
    (tmp_path / "out").mkdir()
    assert save_png(fig, tmp_path / "out", "ok.png").read_bytes()[:4] == b"\x89PNG"


def test_report_with_a_hostile_sweep_name_and_planted_links(tmp_path):
    """A swept name from the file that reads as a path (``..``, the worst the summary's
    column rule lets through) stays a file name inside the report directory, and
    links planted in the directory are replaced, their targets untouched."""
    from astrobot_mnf.store.batch_file import BatchWriter
    from astrobot_mnf.viz.report import make_report
    from tests import test_report as tr

    name = ".."
    recs = []
    for j in range(2):
        rec = tr._record(j, n_failed=1 if j == 0 else 0)
        rec.summary[f"param_{name}"] = rec.summary.pop("param_max_steps")
        rec.params = {name: 300}
        recs.append(rec)
    path = tmp_path / "b.h5"
    attrs = {
        "command_line": "astrobot-mnf batch demo-19 ...",
        "spec_json": json.dumps({"config": tr.BASE, "sweep": [[name, [300]]], "seed": 0}),
        "layout_json": json.dumps(
            tr.layout_to_dict(tr.load_layout(tr.bundled_layout_path("demo-19")))
        ),
        "sweep_names": json.dumps([name]),
    }
    with BatchWriter(path, {"x": 1}, attrs, [(name, [300])], n_jobs=2) as w:
        for r in recs:
            w.write(r)
    out = tmp_path / "rep"
    out.mkdir()
    victims = {}
    for planted in ("report.json", "report.html", "completeness.png", "field_0.png"):
        v = tmp_path / f"victim-{planted}"
        v.write_text("precious")
        (out / planted).symlink_to(v)
        victims[planted] = v
    rep = make_report(path, out)
    assert "completeness_vs__.png" in rep["figures"]
    for f in rep["figures"]:
        assert "/" not in f and (out / f).is_file() and not (out / f).is_symlink()
    for planted, v in victims.items():
        assert v.read_text() == "precious", planted
        assert not (out / planted).is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["b.h5", "rep", *(v.name for v in victims.values())]
    )
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


# --- paper --out FILE ------------------------------------------------------------------


def test_paper_table_out_a_file_is_one_line_before_any_work(tmp_path, capsys):
    f = tmp_path / "results.txt"
    f.write_text("mine")
    rc, out, err = cli(capsys, "paper", "table1", "--seeds", "1", "--workers", "2", "--out", f)
    assert_one_line_error(rc, err, "--out: exists and is not a directory")
    assert out == "" and f.read_text() == "mine"


def test_run_seeds_refuses_a_file_where_its_folders_go(tmp_path):
    from astrobot_mnf.paper.engine import run_seeds

    f = tmp_path / "f"
    f.write_text("mine")
    with pytest.raises(InputError, match="exists and is not a directory"):
        run_seeds(1, [0], 2, f, {})
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "table1").write_text("mine")
    with pytest.raises(InputError, match="table1: --out: exists and is not a directory"):
        run_seeds(1, [0], 2, tmp_path / "d", {})
    assert f.read_text() == "mine" and (tmp_path / "d" / "table1").read_text() == "mine"


# --- an unreachable --scheduler --------------------------------------------------------


@pytest.fixture
def quick_connect(monkeypatch):
    pytest.importorskip("distributed")
    from astrobot_mnf.batch import engines

    monkeypatch.setattr(engines, "CONNECT_TIMEOUT", "1s")


def test_unreachable_scheduler_leaves_no_batch_file(tmp_path, capsys, quick_connect):
    out = tmp_path / "b.h5"
    rc, _, err = cli(capsys, "batch", "demo-19", "--fields", "2", "--quiet",
                     "--scheduler", "tcp://127.0.0.1:1", "--out", out)  # fmt: skip
    assert_one_line_error(rc, err, "--scheduler: cannot connect to 'tcp://127.0.0.1:1'")
    assert list(tmp_path.iterdir()) == []  # neither the batch file nor its lock


def test_unreachable_scheduler_keeps_an_existing_batch_file(
    tmp_path, capsys, quick_connect, monkeypatch
):
    """A partial batch file (1 of 2 fields) resumed on a scheduler that is gone."""
    import itertools

    from astrobot_mnf.batch import engines

    stream = engines.stream
    monkeypatch.setattr(engines, "stream", lambda *a: itertools.islice(stream(*a), 1))
    out = tmp_path / "b.h5"
    args = ["batch", "demo-19", "--fields", "2", "--quiet", "--workers", "1", "--out", out]
    rc, _, err = cli(capsys, *args)
    assert rc == 0, err
    monkeypatch.setattr(engines, "stream", stream)
    before = digest(out)
    rc, _, err = cli(capsys, "batch", "demo-19", "--fields", "2", "--quiet",
                     "--scheduler", "tcp://127.0.0.1:1", "--out", out)  # fmt: skip
    assert_one_line_error(rc, err, "--scheduler: cannot connect")
    assert digest(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.h5"]


def test_a_link_at_the_lock_name_is_refused_not_followed(tmp_path):
    from astrobot_mnf.batch.lock import BatchLock, lock_path

    victim = tmp_path / "victim.txt"
    victim.write_text("keep me\n")
    out = tmp_path / "b.h5"
    Path(lock_path(out)).symlink_to(victim)
    with pytest.raises(InputError, match="cannot create the lock file"):
        with BatchLock(out):
            pass
    assert victim.read_text() == "keep me\n"
