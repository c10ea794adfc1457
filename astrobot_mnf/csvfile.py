"""The one CSV reader of the input files: targets, catalogs and layout tables.

They share one dialect: UTF-8 with or without a byte-order mark, ``#`` comment
lines and blank lines anywhere, a header line first, then one row per line. Each
row keeps its line number in the file, so that a message about a bad cell names
the line an editor shows, whatever comments come before it. What the columns mean
and which are required is the caller's business.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import read_text


class CsvRow(NamedTuple):
    """One data row: its 1-based line number in the file and its cells as written."""

    line: int
    cells: list[str]


@dataclass(frozen=True)
class CsvTable:
    """A CSV text as its header, its data rows and its comments.

    Attributes
    ----------
    header : tuple of str
        Column names, stripped; ``()`` when the text holds no line but comments.
    rows : tuple of CsvRow
        The lines after the header, in order; the cells are not stripped and may be
        fewer or more than the header's columns.
    comments : tuple of str
        The text after the leading ``#`` characters of every comment line.
    """

    header: tuple[str, ...]
    rows: tuple[CsvRow, ...]
    comments: tuple[str, ...]


def parse(text: str, source: str = "csv", error: type[InputError] = InputError) -> CsvTable:
    """Split a CSV text into header, rows and comments.

    Parameters
    ----------
    text : str
        The whole file; a leading byte-order mark is ignored.
    source : str
        The file name, for messages.
    error : type of InputError
        The exception to raise.

    Returns
    -------
    CsvTable

    Raises
    ------
    InputError
        Of type ``error``, naming ``source`` and the line: a quoted cell that spans
        lines (comment and blank lines inside it could not be told apart from the
        file's own, nor its rows numbered), a cell longer than the csv module's
        field limit (``csv.field_size_limit()``, 131072 characters unless changed)
        or a line the csv module refuses.
    """
    numbers, lines, comments = [], [], []
    for number, line in enumerate(text.removeprefix("\ufeff").splitlines(), start=1):
        stripped = line.lstrip()
        if stripped.startswith("#"):
            comments.append(stripped.lstrip("#"))
        elif stripped:
            numbers.append(number)
            lines.append(line)
    reader = csv.reader(lines)
    rows = []
    try:
        for cells in reader:
            if reader.line_num != len(rows) + 1:
                raise error(
                    f"line {numbers[len(rows)]}: a quoted cell spans lines "
                    "(not supported in these tables)",
                    source,
                )
            rows.append(CsvRow(numbers[len(rows)], cells))
    except csv.Error as exc:
        if "field limit" in str(exc):
            raise error(
                f"line {numbers[len(rows)]}: a cell is longer than the {csv.field_size_limit()} "
                "characters a cell may hold",
                source,
            ) from None
        raise error(f"line {numbers[len(rows)]}: {exc}", source) from None
    if not rows:
        return CsvTable((), (), tuple(comments))
    header = tuple(h.strip() for h in rows[0].cells)
    return CsvTable(header, tuple(rows[1:]), tuple(comments))


def read(path: str | Path, error: type[InputError] = InputError) -> CsvTable:
    """Read and :func:`parse` a CSV file.

    Raises
    ------
    InputError
        Of type ``error``, naming the file: missing, not a regular file, over
        :data:`astrobot_mnf.validation.MAX_INPUT_BYTES`, unreadable, not UTF-8 or
        empty (:func:`astrobot_mnf.validation.read_text`), or refused by :func:`parse`.
    """
    return parse(read_text(path, error), str(path), error)
