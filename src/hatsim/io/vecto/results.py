"""Readers for VECTO's result files: ``.vsum`` (one row per run) and ``.vmod`` (one row per
time step), and the lookup of one run's ``.vsum`` row.

Both are VECTO CSV files (the rules of :mod:`hatsim.io.vecto.csvfile`) with columns named with
their units (``"FC-Map [g/km]"``; ``shared/data/vecto/formats/VSUM.md``, ``VMOD.md``); they are
returned as :class:`pandas.DataFrame` with the file's column names.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.io.vecto.csvfile import read_vecto_csv
from hatsim.io.vecto.declaration import LOADINGS, mission_from_cycle_name, norm_key

if TYPE_CHECKING:       # pandas loads when a result file is read: a job's run needs none
    import pandas as pd

__all__ = ["VMOD_REQUIRED", "VSUM_REQUIRED", "VSUM_TEXT_COLUMNS", "VsumKey", "read_vmod",
           "read_vsum", "vsum_row"]

VSUM_TEXT_COLUMNS = ("Job [-]", "Input File [-]", "Cycle [-]", "Status [-]", "Status")
"""``.vsum`` columns kept as text."""
VSUM_REQUIRED = ("Cycle [-]", "distance [km]", "FC-Map [g/km]", "Mass [kg]", "Loading [kg]")
"""Columns a ``.vsum`` must have."""
VMOD_REQUIRED = ("time [s]", "dist [m]", "v_act [km/h]")
"""Columns a ``.vmod`` must have."""

_NO_VALUE = ("-", "", "NaN", "nan")
"""Cells read as NaN in a result file's number columns."""


def _parses(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


_parse_mask = np.frompyfunc(_parses, 1, 1)


def _read_results(path: Path, required: tuple[str, ...], text_cols=()) -> pd.DataFrame:
    """A result file as a DataFrame: ``text_cols`` as strings, every other column as numbers
    (NaN for ``-`` and empty cells); every row must have a value for every column."""
    path = Path(path)
    table = read_vecto_csv(path)
    if not table.header:
        raise HatsimInputError("empty result file", source=str(path))
    header = list(table.header)
    missing = [c for c in required if c not in header]
    if missing:
        raise HatsimInputError(f"missing column(s) {', '.join(map(repr, missing))}",
                               source=str(path))
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise HatsimInputError(f"column(s) {', '.join(map(repr, twice))} appear more than once "
                               "in the header", source=str(path))
    bad = np.flatnonzero(table.ncells != len(header))
    if bad.size:
        i = bad[0]
        raise HatsimInputError(f"line {table.line_numbers[i]}: {table.ncells[i]} values for "
                               f"{len(header)} columns", source=str(path))
    cells = table.cells(range(len(header)))
    numeric = [j for j, h in enumerate(header) if h not in text_cols]
    raw = cells[:, numeric]
    raw = np.where(np.isin(raw, _NO_VALUE), "nan", raw)
    try:
        values = raw.astype(np.float64)
    except ValueError:
        wrong = ~_parse_mask(raw).astype(bool)
        i = int(np.flatnonzero(wrong.any(axis=1))[0])
        k = int(np.flatnonzero(wrong[i])[0])
        h = header[numeric[k]]
        raise HatsimInputError(f"line {table.line_numbers[i]}, column {h!r}: {raw[i, k]!r} is "
                               "not a number", source=str(path), field=h) from None
    columns = {h: cells[:, j].tolist() for j, h in enumerate(header) if h in text_cols}
    columns.update({header[j]: values[:, k] for k, j in enumerate(numeric)})
    import pandas as pd

    return pd.DataFrame(columns, columns=header)


def read_vsum(path: str | Path) -> pd.DataFrame:
    """Read a VECTO summary file (``.vsum``).

    Parameters
    ----------
    path : path of the ``.vsum``

    Returns
    -------
    DataFrame
        One row per run, columns named as in the file (``"FC-Map [g/km]"``,
        ``"Loading [kg]"``, ...; formats/VSUM.md) in the file's units. ``-`` and empty cells
        are NaN; the text columns (:data:`VSUM_TEXT_COLUMNS`) stay strings. The file's sign
        convention is kept (VECTO 2.2 writes losses negative, 3.0.1 positive).

    Raises
    ------
    HatsimInputError
        The file breaks the VECTO CSV rules, lacks a column of :data:`VSUM_REQUIRED`, names
        a column twice, a row has another number of values than the header, or a cell of a
        number column is no number.
    """
    return _read_results(Path(path), VSUM_REQUIRED, VSUM_TEXT_COLUMNS)


def read_vmod(path: str | Path) -> pd.DataFrame:
    """Read a VECTO modal result file (``.vmod``).

    Parameters
    ----------
    path : path of the ``.vmod``

    Returns
    -------
    DataFrame
        One row per time step, columns as in the file (``"time [s]"``, ``"dist [m]"``,
        ``"v_act [km/h]"``, ``"Gear [-]"``, ...), all numbers; ``-`` and empty cells are NaN.

    Raises
    ------
    HatsimInputError
        As :func:`read_vsum`, with :data:`VMOD_REQUIRED` the columns it must have.
    """
    return _read_results(Path(path), VMOD_REQUIRED)


@dataclass(frozen=True)
class VsumKey:
    """What identifies a run's row in a VECTO ``.vsum``."""

    input_file: str
    """The job's file name (``Input File [-]``)."""
    cycle: str | None
    """The cycle's file name (``Cycle [-]``)."""
    mass_kg: float
    """Vehicle mass without the loading (``Mass [kg]``) [kg]."""
    loading_kg: float
    """``Loading [kg]`` [kg]."""
    loading: str
    """'empty', 'reference', 'full' or 'custom'."""


def vsum_row(df: pd.DataFrame, loading: str | float, cycle: str | None = None) -> pd.Series:
    """The ``.vsum`` row of one run.

    Parameters
    ----------
    df : DataFrame from :func:`read_vsum`
    loading : 'empty' | 'reference' | 'full' or a loading in kg
        Names are resolved among the rows of ``cycle``: empty is the smallest loading, full the
        largest, reference the one in between (a .vsum has no loading-name column).
    cycle : str, optional
        Cycle file name (``"Regional_Delivery.vdri"``), stem or mission name; needed when the
        file holds several cycles.

    Returns
    -------
    Series
        The row, indexed by column name.
    """
    rows = df
    if cycle is not None:
        want = norm_key(mission_from_cycle_name(cycle))
        keys = df["Cycle [-]"].map(lambda c: norm_key(mission_from_cycle_name(c)))
        rows = df[keys == want]
        if rows.empty:
            raise HatsimInputError(f"no .vsum row for cycle {cycle!r} (cycles: "
                                   f"{', '.join(sorted(set(df['Cycle [-]'])))})")
    elif df["Cycle [-]"].nunique() > 1:
        raise HatsimInputError(f"the .vsum holds several cycles "
                               f"({', '.join(sorted(set(df['Cycle [-]'])))}); give cycle=")
    loads = rows["Loading [kg]"].to_numpy(float)
    if isinstance(loading, str):
        name = loading.strip().lower()
        if name not in LOADINGS:
            raise HatsimInputError(f"loading {loading!r} unknown; allowed: "
                                   f"{', '.join(LOADINGS)} or a mass in kg", field="loading")
        u = np.unique(loads)
        if name == "empty":
            target = u[0]
        elif name == "full":
            target = u[-1]
        else:
            if u.size < 3:
                raise HatsimInputError("cannot tell the reference row: the .vsum needs three "
                                       "loadings for this cycle", field="loading")
            target = u[1]
    else:
        target = float(loading)
    hit = np.flatnonzero(np.isclose(loads, target, rtol=0, atol=0.5))
    if hit.size != 1:
        raise HatsimInputError(f"{hit.size} .vsum rows with loading {target:g} kg",
                               field="loading")
    return rows.iloc[int(hit[0])]
