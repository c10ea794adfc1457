"""The batch progress bar: fields done, rate and ETA, only on a terminal."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(total: int, initial: int = 0, quiet: bool = False, stream=None):
    """A tqdm bar over fields, disabled with ``quiet`` or when ``stream`` is no TTY.

    Parameters
    ----------
    total : int
        Fields in the batch.
    initial : int
        Fields already finished (a resumed run starts there).
    quiet : bool
        Never show the bar.
    stream : file, optional
        Where to draw (default ``sys.stderr``).

    Returns
    -------
    tqdm.tqdm
        Call ``update(1)`` per finished field and ``close()`` at the end.
    """
    stream = sys.stderr if stream is None else stream
    enabled = not quiet and hasattr(stream, "isatty") and stream.isatty()
    # tqdm's rate and ETA would count the resumed fields as instantaneous; starting
    # from `initial` keeps the bar right and the rate honest (tqdm rates updates only).
    return tqdm(
        total=total,
        initial=initial,
        disable=not enabled,
        file=stream,
        unit="field",
        dynamic_ncols=True,
        smoothing=0.1,
    )
