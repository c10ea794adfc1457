"""The importers' CSV tables (read by :mod:`astrobot_mnf.csvfile`): named columns, exact errors.

Every error is a :class:`~astrobot_mnf.errors.LayoutError` naming the file, the
line and the column, so an instrument table with one bad cell gives one clear line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from astrobot_mnf import csvfile
from astrobot_mnf.errors import LayoutError


@dataclass(frozen=True)
class Row:
    """One data row: its cells by column name and its line number in the file."""

    cells: dict
    line: int
    source: str

    def has(self, column: str) -> bool:
        """Whether the row has a non-empty cell in ``column``."""
        return bool((self.cells.get(column) or "").strip())

    def text(self, column: str) -> str:
        """The stripped cell text; an error when the cell is missing or empty."""
        cell = (self.cells.get(column) or "").strip()
        if not cell:
            raise LayoutError(f"line {self.line}, column {column}: empty cell", self.source)
        return cell

    def num(self, column: str, default: float | None = None) -> float:
        """The cell as a finite number; ``default`` when empty (an error without one)."""
        if default is not None and not self.has(column):
            return float(default)
        cell = self.text(column)
        try:
            value = float(cell)
        except ValueError:
            raise LayoutError(
                f"line {self.line}, column {column}: not a number: {cell!r}", self.source
            ) from None
        if not math.isfinite(value):
            raise LayoutError(
                f"line {self.line}, column {column}: must be finite, got {cell!r}", self.source
            )
        return value

    def integer(self, column: str) -> int:
        """The cell as an integer (``12`` or ``12.0``)."""
        value = self.num(column)
        if value != int(value):
            raise LayoutError(
                f"line {self.line}, column {column}: expected an integer, got {value!r}",
                self.source,
            )
        return int(value)

    def flag(self, column: str, default: bool = False) -> bool:
        """The cell as a boolean (``1/0``, ``true/false``, ``yes/no``)."""
        if not self.has(column):
            return default
        cell = self.text(column).lower()
        if cell in ("1", "true", "yes", "y", "t"):
            return True
        if cell in ("0", "false", "no", "n", "f"):
            return False
        raise LayoutError(
            f"line {self.line}, column {column}: expected true or false, got {cell!r}",
            self.source,
        )


@dataclass(frozen=True)
class Table:
    """A CSV file as its column names and rows."""

    columns: tuple[str, ...]
    rows: tuple[Row, ...]
    source: str

    def require(self, *columns: str) -> None:
        """An error naming the first of ``columns`` that the header lacks."""
        for col in columns:
            if col not in self.columns:
                have = ", ".join(c for c in self.columns if c)
                raise LayoutError(f"header: missing column {col!r} (have: {have})", self.source)


def read_table(path: str | Path) -> Table:
    """Read a CSV file with a header line (:mod:`astrobot_mnf.csvfile`).

    Header names are stripped; an unnamed first column (a pandas index, as in the
    SDSS-V tables) is kept under the name ``""`` and ignored by the importers.

    Raises
    ------
    LayoutError
        Missing, empty or unreadable file, a header without columns, or a row with
        more cells than the header.
    """
    src = str(path)
    table = csvfile.read(path, LayoutError)
    if not table.header:
        raise LayoutError("no header line (only comments)", src)
    header = table.header
    if not any(header):
        raise LayoutError("header: no column names", src)
    dup = sorted({h for h in header if h and header.count(h) > 1})
    if dup:
        raise LayoutError(f"header: duplicate column {dup[0]!r}", src)
    rows = []
    for line, cells in table.rows:
        if len(cells) > len(header):
            raise LayoutError(f"line {line}: more cells than header columns", src)
        rows.append(Row(dict(zip(header, cells, strict=False)), line, src))
    return Table(header, tuple(rows), src)
