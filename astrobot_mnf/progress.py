"""Stage lines for long work, through :mod:`logging`, visible in logs as on a terminal.

Library code announces what it is doing with ordinary log records::

    log = logging.getLogger("astrobot_mnf")
    log.info("planning round %d", k)

Nothing is printed unless an application installs a handler; the command line
calls :func:`configure_stderr`, whose handler writes a stage line only once the
stage has lasted ``delay_s`` seconds (quick commands, and one-line error messages,
stay one line) and repeats it with its elapsed time while the stage goes on, so that
stderr never stays silent for more than ``heartbeat_s`` seconds (10 s) during long
work: a 10^6-robot layout, a paper table or a kernel build never sits silent for
minutes. When no stage is current (code that announces none, or after
:func:`end_stages`) and the command has been silent for ``heartbeat_s``, the line
names the command (``astrobot-mnf: paper table1: working (40 s)``). Lines that other
code writes to stderr (a batch's progress line, a warning) count: the heartbeat only
fills the silences between them. Warnings and errors are written at once; with
``-vv`` debug records (the kernels in use, each stage's duration) are written at once
too.
"""

from __future__ import annotations

import logging
import sys
import threading
import time

LOGGER_NAME = "astrobot_mnf"
PREFIX = "astrobot-mnf: "
#: Longest silence on stderr during long work, seconds (docs/cli.md promises 10 s).
HEARTBEAT_S = 10.0
#: How often the watcher thread looks at the clock, seconds.
POLL_S = 0.2


class StageHandler(logging.Handler):
    """A logging handler that writes delayed stage lines and heartbeats.

    Parameters
    ----------
    stream : file, optional
        Where to write (default ``sys.stderr`` at the time of each write).
    delay_s : float
        An INFO record is written once its stage has lasted this long, and not at
        all when the next stage (or the end) comes first. A stage that begins after
        ``heartbeat_s - delay_s`` seconds of silence is written sooner: the gap
        between two lines never exceeds ``heartbeat_s``.
    heartbeat_s : float
        While work goes on, a line (the current stage with its elapsed time, or the
        command's name) is written whenever nothing was written for this long.
    clock : callable, optional
        Seconds, monotonic (default :func:`time.monotonic`; tests pass a fake one).
    watch : bool
        Start the watcher thread that calls :meth:`poll` every :data:`POLL_S`
        seconds (tests with a fake clock call :meth:`poll` themselves).
    """

    def __init__(
        self,
        stream=None,
        delay_s: float = 2.0,
        heartbeat_s: float = HEARTBEAT_S,
        clock=time.monotonic,
        watch: bool = True,
    ):
        super().__init__(logging.INFO)
        self.stream = stream
        self.delay_s = float(delay_s)
        self.heartbeat_s = float(heartbeat_s)
        self.clock = clock
        self._lock_stage = threading.Lock()
        self._stage: tuple[str, float] | None = None  # (message, started)
        self._shown_at: float | None = None  # when the current stage was written
        self._last_line: float | None = None  # when anything was last written
        self._command: tuple[str, float] | None = None  # (name, quiet since)
        self._tracked: _TrackedStream | None = None
        self._timed: tuple[str, float] | None = None  # the last stage, for -vv
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if watch:
            self._thread = threading.Thread(target=self._watch, name="astrobot-stages", daemon=True)
            self._thread.start()

    def _due(self, since: float, now: float) -> bool:
        # the watcher may wake up to a poll late on a loaded machine: keep a margin
        return now - since >= self.heartbeat_s - min(2 * POLL_S, 0.05 * self.heartbeat_s)

    def _write(self, text: str) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        if isinstance(stream, _TrackedStream):  # our own line is not a foreign one
            stream = stream.wrapped
        try:
            stream.write(PREFIX + text + "\n")
            stream.flush()
        except (OSError, ValueError):  # closed or broken stderr: progress is optional
            pass

    def emit(self, record: logging.LogRecord) -> None:
        """Queue an INFO record as the current stage; write warnings and debug records
        at once."""
        try:
            msg = record.getMessage()
        except Exception:  # a bad format string must not stop the work
            msg = str(record.msg)
        if record.levelno >= logging.WARNING or record.levelno < logging.INFO:
            self._write(f"{record.levelname.lower()}: {msg}")
            with self._lock_stage:
                self._last_line = self.clock()
            return
        now = self.clock()
        self._log_duration(now)
        self._timed = (msg, now)
        with self._lock_stage:
            self._stage = (msg, now)
            self._shown_at = None
            if self.delay_s <= 0:  # -v: every stage line at once
                self._shown_at = self._last_line = now
        if self.delay_s <= 0:
            self._write(msg)

    def begin_command(self, name: str) -> None:
        """The command ``name`` starts: while it runs, silences longer than
        ``heartbeat_s`` without a current stage are filled with ``NAME: working``."""
        with self._lock_stage:
            self._command = (name, self.clock())

    def foreign_line(self) -> None:
        """Other code wrote to the stream: that counts as a line, and it supersedes
        the current stage (a batch's own progress line now tells where the work is)."""
        with self._lock_stage:
            self._last_line = self.clock()
            if self._stage is not None:
                self._stage = None

    def poll(self) -> None:
        """Write the line that is due now, if any (the watcher thread calls this)."""
        with self._lock_stage:
            now = self.clock()
            last = self._last_line  # the silence began then (or when the command began)
            if last is None and self._command is not None:
                last = self._command[1]
            if self._stage is not None:
                msg, started = self._stage
                if self._shown_at is None:
                    if now - started < self.delay_s and (last is None or not self._due(last, now)):
                        return
                    line = msg
                elif self._due(max(self._shown_at, last or 0.0), now):
                    line = f"{msg} ({now - started:.0f} s)"
                else:
                    return
                self._shown_at = now
            elif self._command is not None:
                name, since = self._command
                if not self._due(since if last is None else last, now):
                    return
                line = f"{name}: working ({now - since:.0f} s)"
            else:
                return
            self._last_line = now
        self._write(line)

    def _watch(self) -> None:
        while not self._stop.wait(POLL_S):
            self.poll()

    def _log_duration(self, now: float) -> None:
        """With ``-vv`` (the handler's level is DEBUG): how long the last stage took."""
        timed, self._timed = self._timed, None
        if timed is not None and self.level <= logging.DEBUG:
            self._write(f"debug: {timed[0]}: {now - timed[1]:.2f} s")

    def done(self) -> None:
        """Forget the current stage (nothing more is written for it)."""
        self._log_duration(self.clock())
        with self._lock_stage:
            self._stage = None

    def end_command(self) -> None:
        """The command is over: no more lines of any kind."""
        with self._lock_stage:
            self._stage = None
            self._command = None

    def close(self) -> None:
        """Stop the watcher thread."""
        self._stop.set()
        self.end_command()
        super().close()


class _TrackedStream:
    """``sys.stderr`` while a command runs: every write reaches the real stream and
    tells the :class:`StageHandler` that something was written (so its heartbeat
    does not repeat what a batch's progress line or a warning just said)."""

    def __init__(self, wrapped, handler: StageHandler):
        self.wrapped = wrapped
        self._handler = handler

    def write(self, text):
        n = self.wrapped.write(text)
        if text:
            self._handler.foreign_line()
        return n

    def __getattr__(self, name):  # flush, isatty, fileno, encoding, ...
        return getattr(self.wrapped, name)


_installed: StageHandler | None = None
#: The command line's ``-q`` (-1), default (0) or ``-v`` (1 or more), see :func:`set_verbosity`.
_verbosity = 0


def set_verbosity(level: int) -> None:
    """``-q`` (-1): warnings and errors only; 0: delayed stage lines; ``-v`` (1): every
    stage line at once; ``-vv`` (>= 2): debug records too (the kernels in use, the
    duration of every stage). Applies to later :func:`configure_stderr` calls that do
    not say otherwise."""
    global _verbosity
    _verbosity = int(level)


def configure_stderr(
    quiet: bool | None = None,
    delay_s: float | None = None,
    heartbeat_s: float | None = None,
    command: str | None = None,
) -> StageHandler | None:
    """Send the package's INFO log records to stderr as delayed stage lines.

    Called by the command line; idempotent (a second call replaces the handler).

    Parameters
    ----------
    quiet : bool, optional
        Only warnings and errors (default: from :func:`set_verbosity`).
    delay_s : float, optional
        See :class:`StageHandler` (default 2 s, 0 with ``-v``).
    heartbeat_s : float, optional
        See :class:`StageHandler` (default :data:`HEARTBEAT_S`).
    command : str, optional
        The command being run (``paper table1``): named by the heartbeat while no
        stage is current; ``sys.stderr`` is then watched until :func:`remove_stderr`,
        so that other code's lines count as lines.

    Returns
    -------
    StageHandler or None
        The installed handler (``None`` when ``quiet``).
    """
    global _installed
    quiet = _verbosity < 0 if quiet is None else quiet
    if delay_s is None:
        delay_s = 0.0 if _verbosity > 0 else 2.0
    level = logging.DEBUG if _verbosity > 1 and not quiet else logging.INFO
    log = logging.getLogger(LOGGER_NAME)
    remove_stderr()
    log.setLevel(logging.WARNING if quiet else level)
    heartbeat_s = HEARTBEAT_S if heartbeat_s is None else heartbeat_s
    _installed = StageHandler(delay_s=delay_s, heartbeat_s=heartbeat_s)
    _installed.setLevel(logging.WARNING if quiet else level)
    log.addHandler(_installed)
    if command and not quiet:
        _installed.begin_command(command)
        _installed._tracked = _TrackedStream(sys.stderr, _installed)
        sys.stderr = _installed._tracked
    return None if quiet else _installed


def remove_stderr() -> None:
    """Take the handler of :func:`configure_stderr` away again (the command is over):
    a program that calls the command line in-process keeps no handler or thread."""
    global _installed
    if _installed is not None:
        tracked = _installed._tracked
        if tracked is not None and sys.stderr is tracked:
            sys.stderr = tracked.wrapped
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
