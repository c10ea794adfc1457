"""Issue 25 items 9-10: what the commands say matches what they do.

The assignment gap names its bound, ``run`` and the report both say "blocked by",
``assign-batch`` counts catalogs, ``-v`` tells compiling from loading the kernels,
``-vv`` writes debug records, ``build-kernels`` prints its stages, and a skipped
test names nothing outside the repository.
"""

from __future__ import annotations

import io
import logging
import types

import pytest

from astrobot_mnf import kernels, progress
from astrobot_mnf.cli.main import main
from tests.conftest import REPO, run_cli


@pytest.fixture(autouse=True)
def _default_verbosity(monkeypatch):
    monkeypatch.setattr(progress, "_verbosity", 0)


def test_run_names_the_blocking_robots_as_the_report_does(capsys):
    from astrobot_mnf.cli.run_cmd import _print_summary

    s = {
        "robots": 3, "targets": 3, "rejected_targets": {}, "completeness": 2 / 3,
        "reached": 2, "failed": [7], "steps": 10, "motion_time_s": 1.0, "collisions": 0,
        "wall_s": 0.1,
        "failures": {7: {"reason": "deadlock", "blocking": [3, 5]}},
    }  # fmt: skip
    _print_summary(types.SimpleNamespace(name="x"), s, "random (seed 0)", None, None)
    out = capsys.readouterr().out
    assert "robot 7: deadlock, blocked by 3, 5" in out and "nearest" not in out


def test_assign_says_which_bound_the_gap_is_to(tmp_path, capsys):
    import astrobot_mnf.assignment as asn
    from astrobot_mnf.layout import preset_layout

    cat = tmp_path / "cat.csv"
    asn.save_catalog(asn.random_catalog(preset_layout("demo-19"), 40, seed=1), cat)
    for method, bound in (("greedy", "to the LP bound"), ("ilp", "to the proven bound")):
        argv = ["assign", "demo-19", str(cat), "-o", str(tmp_path / f"{method}.csv")]
        assert main([*argv, "--method", method, "--no-plan", "-q"]) == 0
        line = next(ln for ln in capsys.readouterr().out.splitlines() if "gap" in ln)
        assert f"% {bound}, {method}:" in line, line


def test_assign_batch_counts_catalogs(tmp_path, capsys):
    argv = ["assign-batch", "demo-19", "-o", str(tmp_path / "s.h5"), "--densities", "0.5"]
    argv += ["--methods", "greedy", "--fields", "1", "--workers", "1", "--no-plan"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "1/1 catalogs (0 already done, 1 planned" in out and "catalogs/min" in out
    assert "fields" not in out


def _kernel_lines(monkeypatch, directory, level=logging.INFO):
    monkeypatch.setattr(kernels, "cache_dir", lambda: str(directory))
    stream = io.StringIO()
    handler = progress.StageHandler(stream=stream, delay_s=0, watch=False)
    handler.setLevel(level)
    log = logging.getLogger("astrobot_mnf")
    old = log.level
    log.addHandler(handler)
    log.setLevel(level)
    try:
        kernels._announce()
    finally:
        log.removeHandler(handler)
        log.setLevel(old)
        handler.close()
    return stream.getvalue()


def test_verbose_kernel_message_tells_compiling_from_loading(monkeypatch, tmp_path):
    empty = _kernel_lines(monkeypatch, tmp_path / "none")
    assert "compiling the kernels with numba" in empty and "30-80 s" in empty
    (tmp_path / "built").mkdir()
    (tmp_path / "built" / "compiled.kernel-1.py311.nbi").write_bytes(b"\x80.")
    built = _kernel_lines(monkeypatch, tmp_path / "built", logging.DEBUG)
    assert "loading the compiled kernels from the cache" in built
    assert "compiling" not in built and "first run" not in built
    assert "debug: kernels: numba (auto), 1 cached functions" in built


def test_very_verbose_writes_debug_records():
    proc = run_cli("demo-19", "-vv", "--json")
    assert proc.returncode == 0, proc.stderr
    debug = [ln for ln in proc.stderr.splitlines() if ln.startswith("astrobot-mnf: debug: ")]
    assert any("arguments run demo-19 -vv --json" in ln for ln in debug), proc.stderr
    assert any(ln.startswith("astrobot-mnf: debug: kernels: ") for ln in debug), proc.stderr
    assert any(ln.startswith("astrobot-mnf: debug: planning round 1: ") for ln in debug)
    assert not any("debug" in ln for ln in run_cli("demo-19", "-v", "--json").stderr.split("\n"))


def test_build_kernels_names_its_stages():
    pytest.importorskip("numba")
    proc = run_cli("build-kernels", "-v")
    assert proc.returncode == 0, proc.stderr
    names = kernels.kernel_modules()
    assert f"importing {names[0]} (1/{len(names)} modules)" in proc.stderr
    assert "every kernel on a 19-robot field" in proc.stderr
    assert proc.stdout.startswith("kernels: ")


def test_kaiju_skip_message_names_nothing_outside_the_repository(tmp_path):
    from tests.test_bench_vs_kaiju import kf, skip_reason

    for folder in (REPO / ".peers" / "missing-kaiju", tmp_path):
        reason = skip_reason(kf.load_kaiju(folder)[1])
        assert reason.startswith("kaiju not built (see docs/performance.md, Versus kaiju)")
        assert "../shared" not in reason and str(REPO) not in reason, reason
