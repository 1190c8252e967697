"""The VECTO CSV format, read the same way for every VECTO CSV file.

Every CSV file hatsim reads from VECTO (the component files ``.vfld``, ``.vmap``, ``.vtlm``,
``.vrlm``, ``.vacc``, the ``.vdri`` cycles, the declaration tables and the ``.vsum`` / ``.vmod``
results) goes through :func:`read_vecto_csv`, which applies one set of rules
(``shared/data/vecto/formats/index.md``):

- The text is UTF-8, with or without a byte-order mark; stray non-UTF-8 bytes (the Latin-1
  ``²`` in ``.vacc`` headers) are replaced. A file with a NUL byte is not text and is refused.
- Comma-separated, dot decimal, no quoting: a ``"`` is an ordinary character.
- A line whose first non-blank character is ``#`` is a comment. Blank lines, and lines whose
  cells are all empty (``,,,``), are skipped.
- The first remaining line is the header. A header whose cells are all numbers is refused:
  the file has lost its header, and its first data row would be taken for one.
- A data row whose non-empty cells reach beyond the header's columns is refused (a decimal
  comma, or a shifted row); empty cells at the end of a row are not counted.
- Cells are stripped of surrounding whitespace. Numbers are read as Python's ``float`` reads
  them; a cell that is not a number, or not finite, is refused with its line, column and
  text.
- Line numbers in messages are the file's own, counted from 1, comments and blank lines
  included.
- A file's shape (header, cells per row) is checked before its values, so a short row is
  reported before a bad cell on an earlier line.

numpy reads the rows, no data-frame library, so that a command that only reads VECTO files
and simulates (``hatsim vecto`` without ``--out``) starts quickly. Where the columns hold only
numbers in decimal notation, ``numpy.loadtxt`` reads them, as ``float`` does (correctly
rounded); any other text (a letter, a non-ASCII digit, an underscore) is converted by
``float`` itself, cell by cell.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hatsim.errors import HatsimInputError

__all__ = ["VectoCsv", "read_text", "read_vecto_csv"]

_SPACE_AROUND_COMMA = re.compile(r"\s*,\s*")
_OTHER_THAN_DIGITS = re.compile(r"[^0-9.eE+\-,\n]")
"""A character that is not part of a number in decimal notation, a comma or a line break."""


def read_text(path: str | Path, missing: str = "file not found") -> str:
    """The text of a VECTO file (CSV or JSON).

    Parameters
    ----------
    path : path of the file
    missing : str
        The error message when the file does not exist.

    Returns
    -------
    str
        The text decoded as UTF-8, a leading byte-order mark removed and stray non-UTF-8
        bytes replaced by U+FFFD.

    Raises
    ------
    HatsimInputError
        The file is missing or unreadable, or holds a NUL byte (it is not text).
    """
    path = Path(path)
    if not path.is_file():
        raise HatsimInputError(missing, source=str(path))
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise HatsimInputError(f"cannot read the file: {exc.strerror}", source=str(path)) from None
    nul = data.find(b"\x00")
    if nul >= 0:
        raise HatsimInputError(f"not a text file: byte {nul + 1} is a NUL "
                               "(a binary file, or text saved as UTF-16; save it as UTF-8 "
                               "text)", source=str(path))
    return data.decode("utf-8-sig", errors="replace")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _to_float(cell: str) -> float:
    """``float(cell)``, NaN where the cell is no number."""
    try:
        return float(cell)
    except ValueError:
        return math.nan


@dataclass(frozen=True)
class VectoCsv:
    """A VECTO CSV file as read by :func:`read_vecto_csv`: the header and the data rows.

    Attributes
    ----------
    path : Path
    header : tuple of str
        The header's cells, stripped; empty when the file has no line besides comments.
    header_line : int
        The header's line number in the file (0 when there is none).
    rows : list of str
        The data rows' text, stripped, in file order.
    line_numbers : ndarray of int
        The file's line number of each data row (1-based).
    ncells : ndarray of int
        The number of cells of each data row (a trailing comma counts one empty cell).
    """

    path: Path
    header: tuple[str, ...]
    header_line: int
    rows: list[str]
    line_numbers: np.ndarray
    ncells: np.ndarray

    def __len__(self) -> int:
        return len(self.rows)

    def _block(self) -> str:
        """The data rows as one text, without whitespace around the commas."""
        block = "\n".join(self.rows)
        if " " in block or "\t" in block:
            block = _SPACE_AROUND_COMMA.sub(",", block)
        return block

    def _split(self) -> list[list[str]]:
        """The data rows' cells, stripped (the rows are; whitespace around commas goes)."""
        return [r.split(",") for r in self._block().split("\n")]

    def _decimal(self, columns: list[int]) -> np.ndarray | None:
        """The columns read by ``numpy.loadtxt`` when the rows hold nothing but numbers in
        decimal notation and commas (which it reads as ``float`` does); None otherwise, or
        when a cell is no number (the caller then converts cell by cell)."""
        block = self._block()
        if _OTHER_THAN_DIGITS.search(block):
            return None
        try:
            values = np.loadtxt(io.StringIO(block), dtype=np.float64, delimiter=",",
                                comments=None, usecols=columns, ndmin=2)
        except ValueError:
            return None
        return values if values.shape == (len(self.rows), len(columns)) else None

    def _columns(self, columns: list[int]) -> list[list[str]]:
        """The text of each of ``columns`` (a list of cells per column, ``""`` where a row is
        shorter than the column)."""
        split = self._split()
        out = []
        for c in columns:
            try:
                out.append([r[c] for r in split])
            except IndexError:
                out.append([r[c] if c < len(r) else "" for r in split])
        return out

    def cells(self, columns: Sequence[int] | None = None) -> np.ndarray:
        """The stripped text of the given columns (by position, from 0) of every row.

        Parameters
        ----------
        columns : sequence of int, optional
            The columns to return, in that order; all columns when None.

        Returns
        -------
        ndarray of object, shape (rows, columns)
            ``str`` cells; ``""`` where a row is shorter than the column.
        """
        width = max(len(self.header), int(self.ncells.max(initial=0)))
        cols = list(range(width)) if columns is None else [int(c) for c in columns]
        table = np.empty((len(self.rows), len(cols)), dtype=object)
        if self.rows and cols:
            for j, col in enumerate(self._columns(cols)):
                table[:, j] = col
        return table

    def row_cells(self) -> list[list[str]]:
        """Every data row as its list of stripped cells (as many as the row has)."""
        table = self.cells().tolist()
        return [r[:n] for r, n in zip(table, self.ncells.tolist())]

    def require_cells(self, need: int, names: Sequence[str]) -> None:
        """Refuse a row with fewer than ``need`` cells.

        Parameters
        ----------
        need : int
            The number of cells every row must have.
        names : sequence of str
            The meaning of the columns asked for, listed in the message.
        """
        short = np.flatnonzero(self.ncells < need)
        if short.size:
            i = short[0]
            raise HatsimInputError(f"line {self.line_numbers[i]}: {self.ncells[i]} columns, "
                                   f"expected at least {need} ({', '.join(names)})",
                                   source=str(self.path))

    def floats(self, columns: Sequence[int], names: Sequence[str],
               labels: Sequence[str] | None = None) -> np.ndarray:
        """The given columns as finite numbers.

        Parameters
        ----------
        columns : sequence of int
            Column positions, from 0.
        names : sequence of str
            What each column holds, with its unit (``"torque [Nm]"``, ``"<v>"``): the error's
            field, and the list of columns when a row is too short.
        labels : sequence of str, optional
            How the column is named in ``line N, column X: ...`` messages; ``names`` if None.

        Returns
        -------
        ndarray of float, shape (rows, len(columns))
            As ``float`` reads each cell.

        Raises
        ------
        HatsimInputError
            A row has too few cells for the columns, or a cell is not a finite number (the
            first such row is named, with its column and text).
        """
        cols = [int(c) for c in columns]
        labels = names if labels is None else labels
        order = np.argsort(cols, kind="stable")
        self.require_cells(max(cols) + 1 if cols else 0, [names[k] for k in order])
        if not self.rows or not cols:
            return np.empty((len(self.rows), len(cols)))
        values = self._decimal(cols)
        if values is None:
            values = np.empty((len(self.rows), len(cols)))
            for j, col in enumerate(self._columns(cols)):
                try:
                    values[:, j] = np.fromiter(map(float, col), np.float64, len(col))
                except ValueError:           # a cell that is no number: NaN, reported below
                    values[:, j] = np.fromiter(map(_to_float, col), np.float64, len(col))
        bad = ~np.isfinite(values)
        if bad.any():
            raw = self.cells(cols)
            i = int(np.flatnonzero(bad.any(axis=1))[0])
            j = int(np.flatnonzero(bad[i])[0])
            raise HatsimInputError(f"line {self.line_numbers[i]}, column {labels[j]}: "
                                   f"{raw[i, j]!r} is not a finite number",
                                   source=str(self.path), field=names[j])
        return values


def read_vecto_csv(path: str | Path, *, missing: str = "file not found",
                   header_hint: str = "") -> VectoCsv:
    """Read a VECTO CSV file into its header and data rows (the rules in the module's text).

    Parameters
    ----------
    path : path of the file
    missing : str
        The error message when the file does not exist.
    header_hint : str
        The columns the header should name, for the message when the header is a row of
        numbers (``"<s>, <v>, <grad>, <stop>"``).

    Returns
    -------
    VectoCsv

    Raises
    ------
    HatsimInputError
        The file is missing or unreadable, its header is a row of numbers, or a row has more
        values than the header has columns.
    """
    path = Path(path)
    stripped = [line.strip() for line in read_text(path, missing).splitlines()]
    kept = [i for i, t in enumerate(stripped)
            if t and t[0] != "#" and (t[0] != "," or t.strip(", \t"))]
    if not kept:
        return VectoCsv(path, (), 0, [], np.zeros(0, np.int64), np.zeros(0, np.int64))
    header_text = stripped[kept[0]]
    header = tuple(c.strip() for c in header_text.split(","))
    if all(_is_number(c) for c in header):
        hint = f" ({header_hint})" if header_hint else ""
        raise HatsimInputError(f"line {kept[0] + 1}: the header line {header_text!r} is all "
                               "numbers: the file has no header line, and its first data row "
                               f"would be taken for one; add the header line{hint} above the "
                               "data", source=str(path), field="header")
    rows = [stripped[i] for i in kept[1:]]
    numbers = np.asarray(kept[1:], dtype=np.int64) + 1
    ncells = np.fromiter((r.count(",") for r in rows), np.int64, len(rows)) + 1
    for i in np.flatnonzero(ncells > len(header)):
        n = rows[i].rstrip(", \t").count(",") + 1
        if n > len(header):
            raise HatsimInputError(f"line {numbers[i]}: {n} values for the header's "
                                   f"{len(header)} columns (a decimal comma?)",
                                   source=str(path))
    return VectoCsv(path, header, kept[0] + 1, rows, numbers, ncells)
