"""Batch progress: a tqdm bar on a terminal, a plain line every few seconds elsewhere.

Logs and CI capture stderr without a terminal; there a bar is unreadable, but a
silent batch looks hung, so :class:`LineProgress` writes one line such as
``batch: 120/2000 fields (6.0 %), 41.3 fields/min, ETA 45 min`` at most every
``interval_s`` seconds.
"""

from __future__ import annotations

import sys
import threading
import time

from tqdm import tqdm


class LineProgress:
    """Progress as occasional plain lines (the tqdm subset :func:`run_batch` uses).

    A daemon thread writes the line every ``interval_s`` seconds when fields were
    finished since the last line, and every ``heartbeat_s`` seconds otherwise (a
    field of a huge layout can take minutes).

    Parameters
    ----------
    total : int
        Fields in the batch.
    initial : int
        Fields already finished (not counted in the rate).
    stream : file
        Where to write.
    interval_s, heartbeat_s : float
        Least time between two lines, with and without new finished fields.
    label : str
        Start of each line.
    """

    def __init__(self, total, initial, stream, interval_s=5.0, heartbeat_s=30.0, label="batch"):
        self.total, self.n, self.initial = int(total), int(initial), int(initial)
        self.stream, self.label = stream, label
        self.interval_s, self.heartbeat_s = float(interval_s), float(heartbeat_s)
        self.t0 = self._last = time.monotonic()
        self._shown = self.n
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="batch-progress", daemon=True)
        self._thread.start()

    def line(self) -> str:
        """The current progress line."""
        elapsed = time.monotonic() - self.t0
        done = self.n - self.initial
        pct = 100.0 * self.n / self.total if self.total else 100.0
        text = f"{self.label}: {self.n}/{self.total} fields ({pct:.1f} %)"
        if done > 0 and elapsed > 0:
            rate = done / elapsed
            eta = (self.total - self.n) / rate
            text += f", {60 * rate:.1f} fields/min, ETA {_duration(eta)}"
        return text + f", {_duration(elapsed)} elapsed"

    def update(self, k: int = 1) -> None:
        """Count ``k`` finished fields."""
        self.n += k

    def _watch(self) -> None:
        while not self._stop.wait(min(1.0, self.interval_s)):
            now = time.monotonic()
            wait = self.interval_s if self.n != self._shown else self.heartbeat_s
            if now - self._last >= wait:
                self._last, self._shown = now, self.n
                self._write(self.line())

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # a closed stderr must not stop the batch
            pass

    def close(self) -> None:
        """Stop the writer thread (the command prints its own final line)."""
        self._stop.set()


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def progress_bar(
    total: int, initial: int = 0, quiet: bool = False, stream=None, interval_s: float = 5.0
):
    """Batch progress: a tqdm bar on a terminal, :class:`LineProgress` otherwise.

    Parameters
    ----------
    total : int
        Fields in the batch.
    initial : int
        Fields already finished (a resumed run starts there).
    quiet : bool
        Show nothing.
    stream : file, optional
        Where to draw (default ``sys.stderr``).
    interval_s : float
        Least time between two lines when ``stream`` is not a terminal.

    Returns
    -------
    object
        With ``update(k)`` per finished field and ``close()``.
    """
    stream = sys.stderr if stream is None else stream
    tty = hasattr(stream, "isatty") and stream.isatty()
    if not quiet and not tty:
        return LineProgress(total, initial, stream, interval_s)
    # tqdm's rate and ETA would count the resumed fields as instantaneous; starting
    # from `initial` keeps the bar right and the rate honest (tqdm rates updates only).
    return tqdm(
        total=total,
        initial=initial,
        disable=quiet,
        file=stream,
        unit="field",
        dynamic_ncols=True,
        smoothing=0.1,
    )
