"""Issue 11: long work is visible on stderr, also when stderr is not a terminal."""

from __future__ import annotations

import io
import logging
import time

from astrobot_mnf import progress
from astrobot_mnf.batch.progress import LineProgress, progress_bar


def _wait_for(pred, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline
        time.sleep(0.02)


def test_batch_progress_lines_without_a_terminal():
    stream = io.StringIO()
    bar = progress_bar(10, initial=2, stream=stream, interval_s=0.1)
    assert isinstance(bar, LineProgress)
    try:
        bar.update(3)
        _wait_for(lambda: "5/10 fields (50.0 %)" in stream.getvalue())
        assert "fields/min" in stream.getvalue() and "ETA" in stream.getvalue()
    finally:
        bar.close()


def test_batch_progress_heartbeat_while_a_field_runs():
    stream = io.StringIO()
    bar = LineProgress(4, 0, stream, interval_s=0.05, heartbeat_s=0.2)
    try:
        _wait_for(lambda: stream.getvalue().count("0/4 fields") >= 2)
    finally:
        bar.close()
    assert "elapsed" in stream.getvalue()


def test_quiet_batch_shows_nothing():
    stream = io.StringIO()
    bar = progress_bar(10, quiet=True, stream=stream)
    bar.update(5)
    bar.close()
    assert stream.getvalue() == ""


def test_stage_lines_are_delayed_and_repeated():
    stream = io.StringIO()
    handler = progress.StageHandler(stream=stream, delay_s=0.3, heartbeat_s=0.4)
    log = logging.getLogger("astrobot_mnf.test_stage")
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    try:
        log.info("quick stage")  # replaced before its delay: never shown
        log.info("planning round %d", 2)
        _wait_for(lambda: "planning round 2" in stream.getvalue())
        _wait_for(lambda: "planning round 2 (" in stream.getvalue())  # heartbeat with time
        handler.done()
        n = len(stream.getvalue())
        time.sleep(0.6)
        assert len(stream.getvalue()) == n  # nothing after the end
        log.warning("odd %s", "thing")
        assert "warning: odd thing" in stream.getvalue()
    finally:
        log.removeHandler(handler)
        handler.close()
    assert "quick stage" not in stream.getvalue()
    assert stream.getvalue().startswith("astrobot-mnf: planning round 2")


def test_cli_configures_the_package_logger():
    handler = progress.configure_stderr()
    try:
        log = logging.getLogger("astrobot_mnf")
        assert handler in log.handlers and log.getEffectiveLevel() == logging.INFO
        assert logging.getLogger("astrobot_mnf.coordination.field").isEnabledFor(logging.INFO)
        assert progress.configure_stderr(quiet=True) is None
        assert not logging.getLogger("astrobot_mnf").isEnabledFor(logging.INFO)
    finally:
        progress.configure_stderr()
        progress.end_stages()
