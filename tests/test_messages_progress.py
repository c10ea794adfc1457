"""Issue 25 item 3: long commands print a line on stderr at least every 10 s (unless -q).

The mechanism (:class:`astrobot_mnf.progress.StageHandler`) is driven by a fake clock;
the command line's wiring (``paper table1`` and its stage lines, ``-q``, the command's
own heartbeat) runs in-process with a slow fake seed and a short heartbeat, and once
(slow) as a real process with the real 10 s.
"""

from __future__ import annotations

import io
import json
import logging
import os
import subprocess
import sys
import time

import pytest

from astrobot_mnf import progress
from astrobot_mnf.cli.main import main
from tests.conftest import REPO


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Recorder(io.StringIO):
    """A stream that remembers when (by ``clock``) each line was written."""

    def __init__(self, clock):
        super().__init__()
        self.clock, self.times = clock, []

    def write(self, text):
        if text.strip():
            self.times.append(self.clock())
        return super().write(text)


def _drive(handler, clock, until, events, step=0.2):
    """Advance the fake clock to ``until`` in ``step``s, polling; ``events`` maps a time to
    a callable run when the clock reaches it."""
    pending = sorted(events.items())
    while clock.now < until:
        while pending and pending[0][0] <= clock.now + 1e-9:
            pending.pop(0)[1]()
        handler.poll()
        clock.now = round(clock.now + step, 6)


def _gaps(times):
    return [b - a for a, b in zip(times, times[1:], strict=False)]


def _handler(clock, stream, **kw):
    h = progress.StageHandler(stream=stream, clock=clock, watch=False, **kw)
    log = logging.getLogger("astrobot_mnf.test_messages")
    log.addHandler(h)
    log.setLevel(logging.DEBUG)
    return h, log


def test_no_gap_longer_than_the_heartbeat_also_across_stage_changes():
    clock = FakeClock()
    out = Recorder(clock)
    h, log = _handler(clock, out)
    try:
        events = {
            0.0: lambda: log.info("stage A"),
            0.5: lambda: log.info("quick stage"),  # replaced before 2 s: never written
            1.0: lambda: log.info("stage B"),
            # a new stage just before B's heartbeat was due: written at once, not 2 s later
            12.9: lambda: log.info("stage C"),
            40.0: h.done,
        }
        h.begin_command("paper table1")
        _drive(h, clock, 100.0, events)
    finally:
        log.removeHandler(h)
        h.close()
    text = out.getvalue()
    assert "quick stage" not in text
    assert text.startswith("astrobot-mnf: stage B\n")
    assert out.times[0] == pytest.approx(3.0)  # shown once B lasted delay_s = 2 s
    assert "stage B (" in text and "stage C" in text and "stage C (" in text
    assert "paper table1: working (" in text  # after the stages ended, the command
    assert max(_gaps(out.times)) <= 10.0, out.times
    assert out.times[-1] >= 90.0  # and it went on until the end


def test_quick_work_stays_silent_and_the_end_is_the_end():
    clock = FakeClock()
    out = Recorder(clock)
    h, log = _handler(clock, out)
    try:
        h.begin_command("run")
        _drive(h, clock, 5.0, {0.0: lambda: log.info("validating"), 1.0: h.done})
        assert out.getvalue() == ""  # a 1 s stage and a 5 s command: nothing
        h.end_command()
        _drive(h, clock, 60.0, {})
        assert out.getvalue() == ""
    finally:
        log.removeHandler(h)
        h.close()


def test_other_lines_count_and_supersede_the_stage():
    """A batch's own progress line every 4 s: no heartbeat of ours in between; when it
    stops, the command's heartbeat fills the silence."""
    clock = FakeClock()
    out = Recorder(clock)
    h, log = _handler(clock, out)
    foreign = {t: h.foreign_line for t in range(3, 40, 4)}
    try:
        h.begin_command("batch")
        _drive(h, clock, 80.0, {0.0: lambda: log.info("checking 4 targets files"), **foreign})
    finally:
        log.removeHandler(h)
        h.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "astrobot-mnf: checking 4 targets files"  # at 2 s
    assert all("batch: working" in ln for ln in lines[1:]) and len(lines) >= 4
    assert out.times[1] >= 35 + 9.5  # nothing while the foreign lines came
    assert max(_gaps(out.times[1:])) <= 10.0


def test_debug_and_warning_records_are_written_at_once_and_keep_the_stage():
    clock = FakeClock()
    out = Recorder(clock)
    h, log = _handler(clock, out)
    h.setLevel(logging.DEBUG)
    try:
        log.info("planning round %d", 1)
        clock.now = 3.0
        log.debug("kernels: numba")
        log.info("verifying")  # -vv: the previous stage's duration
        log.warning("odd")
        clock.now = 6.0
        h.poll()
    finally:
        log.removeHandler(h)
        h.close()
    text = out.getvalue()
    assert "astrobot-mnf: debug: kernels: numba\n" in text
    assert "astrobot-mnf: debug: planning round 1: 3.00 s\n" in text
    assert "astrobot-mnf: warning: odd\n" in text
    assert text.endswith("astrobot-mnf: verifying\n")


def _slow_seed(table, seed, options, path):
    from pathlib import Path

    time.sleep(float(os.environ.get("SLOW_SEED_S", "1.2")))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps({"seed": seed, "options": options}))
    return seed


class Clocked(io.StringIO):
    """``sys.stderr`` for the in-process runs: the wall time of every line."""

    def __init__(self):
        super().__init__()
        self.times = []

    def write(self, text):
        if text.strip():
            self.times.append(time.monotonic())
        return super().write(text)

    def isatty(self):
        return False


def _paper(monkeypatch, tmp_path, *flags):
    from astrobot_mnf.paper import engine, tables

    monkeypatch.setattr(progress, "HEARTBEAT_S", 0.6)
    monkeypatch.setattr(progress, "POLL_S", 0.02)
    monkeypatch.setattr(engine, "_task", _slow_seed)
    monkeypatch.setattr(tables, "aggregate", lambda which, rows: {"rows": len(rows)})
    err = Clocked()
    monkeypatch.setattr(sys, "stderr", err)
    t0 = time.monotonic()
    rc = main(["paper", "table1", "--seeds", "2", "--out", str(tmp_path), "--json", *flags])
    assert sys.stderr is err  # the command gave stderr back
    return rc, err, [t0, *err.times, time.monotonic()]


def test_paper_table_names_its_seeds_and_is_never_silent(monkeypatch, tmp_path, capsys):
    rc, err, times = _paper(monkeypatch, tmp_path)
    assert rc == 0 and json.loads(capsys.readouterr().out) == {"rows": 2}
    lines = err.getvalue().splitlines()
    assert any(ln.startswith("astrobot-mnf: table 1: seed 0 running (0/2") for ln in lines)
    assert any(ln.startswith("astrobot-mnf: table 1: seed 1 running (1/2") for ln in lines)
    assert any(ln.endswith(" s)") for ln in lines), lines  # a heartbeat with the time
    # 0.6 s heartbeat; a generous allowance for a loaded machine's thread scheduling
    assert max(_gaps(times)) < 0.6 + 0.5, (lines, _gaps(times))


def test_paper_table_quiet_prints_nothing_on_stderr(monkeypatch, tmp_path, capsys):
    rc, err, _ = _paper(monkeypatch, tmp_path, "-q")
    assert rc == 0 and err.getvalue() == ""
    assert json.loads(capsys.readouterr().out) == {"rows": 2}


SCRIPT = """
import sys
from astrobot_mnf.paper import engine, tables
from tests.test_messages_progress import _slow_seed
engine._task = _slow_seed
tables.aggregate = lambda which, rows: {"rows": len(rows)}
from astrobot_mnf.cli.main import main
sys.exit(main(["paper", "table1", "--seeds", "1", "--out", sys.argv[1], "--json"]))
"""


@pytest.mark.slow
def test_a_real_process_prints_a_line_at_least_every_10_s(tmp_path):
    """The real 10 s heartbeat, stderr a pipe (not a terminal): a 23 s seed."""
    env = dict(os.environ, SLOW_SEED_S="23")
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(tmp_path)],
        cwd=REPO,
        env=env,
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    t0, times, lines = time.monotonic(), [], []
    for line in proc.stderr:
        times.append(time.monotonic())
        lines.append(line)
    assert proc.wait(timeout=60) == 0
    times.append(time.monotonic())
    assert len(lines) >= 3, lines
    assert max(_gaps([t0, *times])) <= 10.5, (lines, _gaps([t0, *times]))
