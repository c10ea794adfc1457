"""Stage lines for long work, through :mod:`logging`, visible in logs as on a terminal.

Library code announces what it is doing with ordinary log records::

    log = logging.getLogger("astrobot_mnf")
    log.info("planning round %d", k)

Nothing is printed unless an application installs a handler; the command line
calls :func:`configure_stderr`, whose handler writes a stage line only once the
stage has lasted ``delay_s`` seconds (quick commands, and one-line error messages,
stay one line) and repeats it every ``heartbeat_s`` seconds while the stage goes
on, so that a 10^6-robot layout never sits silent for minutes. Warnings and errors
are written at once.
"""

from __future__ import annotations

import logging
import sys
import threading
import time

LOGGER_NAME = "astrobot_mnf"
PREFIX = "astrobot-mnf: "


class StageHandler(logging.Handler):
    """A logging handler that writes delayed stage lines and heartbeats.

    Parameters
    ----------
    stream : file, optional
        Where to write (default ``sys.stderr`` at the time of each write).
    delay_s : float
        An INFO record is written once its stage has lasted this long, and not at
        all when the next stage (or the end) comes first.
    heartbeat_s : float
        While a written stage goes on, repeat it with its elapsed time this often.
    """

    def __init__(self, stream=None, delay_s: float = 2.0, heartbeat_s: float = 10.0):
        super().__init__(logging.INFO)
        self.stream = stream
        self.delay_s = float(delay_s)
        self.heartbeat_s = float(heartbeat_s)
        self._lock_stage = threading.Lock()
        self._stage: tuple[str, float] | None = None  # (message, started)
        self._shown_at: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="astrobot-stages", daemon=True)
        self._thread.start()

    def _write(self, text: str) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        try:
            stream.write(PREFIX + text + "\n")
            stream.flush()
        except (OSError, ValueError):  # closed or broken stderr: progress is optional
            pass

    def emit(self, record: logging.LogRecord) -> None:
        """Queue an INFO record as the current stage; write warnings at once."""
        try:
            msg = record.getMessage()
        except Exception:  # a bad format string must not stop the work
            msg = str(record.msg)
        if record.levelno >= logging.WARNING:
            self._write(f"{record.levelname.lower()}: {msg}")
            return
        if self.delay_s <= 0:  # -v: every stage line at once
            self._write(msg)
            with self._lock_stage:
                self._stage, self._shown_at = (msg, time.monotonic()), time.monotonic()
            return
        with self._lock_stage:
            self._stage = (msg, time.monotonic())
            self._shown_at = None

    def _watch(self) -> None:
        while not self._stop.wait(0.2):
            with self._lock_stage:
                if self._stage is None:
                    continue
                msg, started = self._stage
                now = time.monotonic()
                if self._shown_at is None and now - started >= self.delay_s:
                    self._shown_at = now
                    line = msg
                elif self._shown_at is not None and now - self._shown_at >= self.heartbeat_s:
                    self._shown_at = now
                    line = f"{msg} ({now - started:.0f} s)"
                else:
                    continue
            self._write(line)

    def done(self) -> None:
        """Forget the current stage (nothing more is written for it)."""
        with self._lock_stage:
            self._stage = None

    def close(self) -> None:
        """Stop the watcher thread."""
        self._stop.set()
        self.done()
        super().close()


_installed: StageHandler | None = None
#: The command line's ``-q`` (-1), default (0) or ``-v`` (1 or more), see :func:`set_verbosity`.
_verbosity = 0


def set_verbosity(level: int) -> None:
    """``-q`` (-1): warnings and errors only; 0: delayed stage lines; ``-v`` (>= 1): every
    stage line at once (and debug records with ``-vv``). Applies to later
    :func:`configure_stderr` calls that do not say otherwise."""
    global _verbosity
    _verbosity = int(level)


def configure_stderr(
    quiet: bool | None = None, delay_s: float | None = None, heartbeat_s: float = 10.0
) -> StageHandler | None:
    """Send the package's INFO log records to stderr as delayed stage lines.

    Called by the command line; idempotent (a second call replaces the handler).

    Parameters
    ----------
    quiet : bool, optional
        Only warnings and errors (default: from :func:`set_verbosity`).
    delay_s : float, optional
        See :class:`StageHandler` (default 2 s, 0 with ``-v``).
    heartbeat_s : float
        See :class:`StageHandler`.

    Returns
    -------
    StageHandler or None
        The installed handler (``None`` when ``quiet``).
    """
    global _installed
    quiet = _verbosity < 0 if quiet is None else quiet
    if delay_s is None:
        delay_s = 0.0 if _verbosity > 0 else 2.0
    level = logging.DEBUG if _verbosity > 1 else logging.INFO
    log = logging.getLogger(LOGGER_NAME)
    if _installed is not None:
        log.removeHandler(_installed)
        _installed.close()
        _installed = None
    log.setLevel(logging.WARNING if quiet else level)
    _installed = StageHandler(delay_s=delay_s, heartbeat_s=heartbeat_s)
    _installed.setLevel(logging.WARNING if quiet else level)
    log.addHandler(_installed)
    return None if quiet else _installed


def remove_stderr() -> None:
    """Take the handler of :func:`configure_stderr` away again (the command is over):
    a program that calls the command line in-process keeps no handler or thread."""
    global _installed
    if _installed is not None:
        logging.getLogger(LOGGER_NAME).removeHandler(_installed)
        _installed.close()
        _installed = None


def stage(message: str, *args) -> None:
    """Announce a stage of long work (an INFO record of the package logger)."""
    logging.getLogger(LOGGER_NAME).info(message, *args)


def end_stages() -> None:
    """The work is over: no stage line is pending any more."""
    if _installed is not None:
        _installed.done()
