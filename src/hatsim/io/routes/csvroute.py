"""Routes from CSV files: distance or latitude/longitude, elevation or grade, optional speed
limit and stops, each column's unit in its header or in the scenario.

The file follows the CSV rules of :mod:`hatsim.io.vecto.csvfile` (UTF-8, comma-separated, dot
decimal, ``#`` comments, blank lines skipped, one header line, a row with more values than
the header refused, every message naming the line), read with numpy. Columns:

=============== ===================================== ====================================
quantity        header names (case-insensitive)        units
=============== ===================================== ====================================
distance        ``distance``, ``s``                     ``m``, ``km``, ``mi``, ``ft``
latitude        ``latitude``, ``lat``                   ``deg`` (the default)
longitude       ``longitude``, ``lon``, ``lng``         ``deg`` (the default)
elevation       ``elevation``, ``altitude``, ``ele``    ``m``, ``ft``
grade           ``grade``, ``slope``                    ``pct`` (``%``), ``frac`` (``-``),
                                                        ``permille``
speed limit     ``speed_limit``, ``v_max``              ``kmh`` (``km/h``), ``mps``
                                                        (``m/s``), ``mph``
stop            ``stop``                                ``s`` (the default), ``min``
=============== ===================================== ====================================

A header names the unit as a suffix (``distance_km``, ``grade_pct``, ``speed_limit_kmh``) or
in brackets (``distance [km]``, ``grade (%)``); a plain name (``distance``) takes its unit
from the scenario (``[route] units = { distance = "km" }``). Distance and elevation need a
unit; there is no silent default.

A route needs distance or latitude and longitude (the distance is then the geodesic between
the rows, :func:`~hatsim.io.routes.common.geodesic_distance_m`), and elevation or grade (the
elevation is then integrated as VECTO does, :func:`hatsim.road.elevation_from_grade`).
Where both are given, the distance and the elevation are used and the other columns are not
read. Speed limit and stops are optional. A column hatsim does not know is refused (a
misspelt ``speed_limt_kmh`` would be ignored otherwise) unless the scenario lists it in
``ignore_columns``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.io.routes.common import check_elevation, geodesic_distance_m, route_from_points
from hatsim.road import MAX_GRADE, Route, elevation_from_grade

__all__ = ["CSV_QUANTITIES", "CSV_UNITS", "CsvRoute", "read_csv_route"]

CSV_QUANTITIES = {
    "distance": ("distance", "s"),
    "latitude": ("latitude", "lat"),
    "longitude": ("longitude", "lon", "lng"),
    "elevation": ("elevation", "altitude", "ele"),
    "grade": ("grade", "slope"),
    "speed_limit": ("speed_limit", "v_max"),
    "stop": ("stop",),
}
"""Each quantity and the header names that mean it."""

CSV_UNITS = {
    "distance": {"m": 1.0, "km": 1000.0, "mi": 1609.344, "ft": 0.3048},
    "latitude": {"deg": 1.0},
    "longitude": {"deg": 1.0},
    "elevation": {"m": 1.0, "ft": 0.3048},
    "grade": {"pct": 0.01, "%": 0.01, "frac": 1.0, "-": 1.0, "permille": 0.001},
    "speed_limit": {"kmh": 1 / 3.6, "km/h": 1 / 3.6, "mps": 1.0, "m/s": 1.0,
                    "mph": 0.44704},
    "stop": {"s": 1.0, "min": 60.0},
}
"""Each quantity's units and their factor to SI (m, fraction, m/s, s)."""

_DEFAULT_UNIT = {"latitude": "deg", "longitude": "deg", "stop": "s"}
SPEED_LIMIT_RANGE_KMH = (1.0, 150.0)
"""Allowed speed limits [km/h] (as a VECTO cycle's targets)."""
STOP_MAX_S = 86400.0
"""Longest stop [s] (a day)."""

_ALIASES = sorted(((a, q) for q, names in CSV_QUANTITIES.items() for a in names),
                  key=lambda x: -len(x[0]))
_BRACKET = re.compile(r"^(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]$")


def _parse_header(cell: str):
    """(quantity, unit or None) of a header cell, or None when it names no quantity."""
    text = cell.strip().lower()
    unit = None
    m = _BRACKET.match(text)
    if m:
        text, unit = m.group(1).strip(), m.group(2)
    text = re.sub(r"\s+", "_", text)
    for alias, q in _ALIASES:
        if text == alias:
            return q, unit
        if unit is None and text.startswith(alias + "_"):
            return q, text[len(alias) + 1:]
    return None


@dataclass(frozen=True)
class CsvRoute:
    """A CSV route as read: the rows in SI units and the Route a run uses."""

    distance_m: np.ndarray
    """Distance of each row [m] (from the file, or geodesic from its coordinates)."""
    elevation_m: np.ndarray
    """Elevation of each row [m] (from the file, or integrated from its grades)."""
    route: Route
    columns: dict
    """quantity -> (header cell, unit) of each column used."""
    path: Path


def read_csv_route(path: str | Path, *, units: dict | None = None,
                   ignore_columns=(), step_m: float | None = None,
                   smoothing_m: float = 0.0) -> CsvRoute:
    """Read a CSV route (the columns and rules in the module's text).

    Parameters
    ----------
    path : path of the CSV file
    units : dict, optional
        Quantity -> unit for the columns whose header gives none (``{"distance": "km"}``).
    ignore_columns : sequence of str
        Header cells of columns not to read.
    step_m : float, optional
        Resample to this uniform step [m]; the rows are kept as they are if None.
    smoothing_m : float
        Standard deviation of the Gaussian smoothing of the elevation [m]; 0, the default,
        takes the elevation as given (:func:`hatsim.road.resample_profile`).

    Returns
    -------
    CsvRoute

    Raises
    ------
    HatsimInputError
        One line naming the file, the line and column, the value and the allowed range:
        an empty file, a file that is not text, a header of numbers, an unknown column, a
        column without unit, a missing required column, a missing or non-numeric cell,
        distances that do not increase, a grade beyond 30 %, a speed limit or stop out of
        range.
    """
    from hatsim.io.vecto.csvfile import read_vecto_csv

    path = Path(path)
    src = str(path)
    units = dict(units or {})
    for q, u in units.items():
        if q not in CSV_UNITS:
            raise HatsimInputError(f"units.{q}: unknown quantity (allowed: "
                                   f"{', '.join(CSV_UNITS)})", source=src, field="units")
        if u not in CSV_UNITS[q]:
            raise HatsimInputError(f"units.{q} = {u!r}: allowed {', '.join(CSV_UNITS[q])}",
                                   source=src, field="units")
    table = read_vecto_csv(path, header_hint="distance_km, elevation_m")
    if not table.header:
        raise HatsimInputError("empty file: no header line and no rows (a CSV route needs a "
                               "header such as 'distance_km,elevation_m' and rows)", source=src)
    line = table.header_line
    if len(table.header) == 1 and ";" in table.header[0]:
        raise HatsimInputError(f"line {line}: the header is separated by semicolons; hatsim "
                               "reads comma-separated files with a dot decimal", source=src)
    ignored = {c.strip().lower() for c in ignore_columns}
    cols: dict[str, tuple[int, str, str]] = {}
    for j, cell in enumerate(table.header):
        if cell.strip().lower() in ignored:
            continue
        parsed = _parse_header(cell)
        if parsed is None:
            raise HatsimInputError(
                f"line {line}, column {j + 1}: {cell!r} is not a route column (known: "
                "distance, latitude, longitude, elevation, grade, speed_limit, stop, each with "
                "its unit such as distance_km; list other columns in route.ignore_columns)",
                source=src, field=cell)
        q, unit = parsed
        if q in cols:
            raise HatsimInputError(f"line {line}: {cell!r} and {cols[q][1]!r} both give the "
                                   f"{q}", source=src, field=cell)
        given = units.get(q)
        if unit is not None and given is not None and unit != given:
            raise HatsimInputError(f"line {line}, column {cell!r}: the header's unit {unit!r} "
                                   f"differs from route.units.{q} = {given!r}", source=src,
                                   field=cell)
        unit = unit or given or _DEFAULT_UNIT.get(q)
        if unit is None:
            raise HatsimInputError(f"line {line}, column {cell!r}: no unit for the {q}; name "
                                   f"it in the header ({q}_{next(iter(CSV_UNITS[q]))}) or in "
                                   f"the scenario (route.units.{q}); allowed "
                                   f"{', '.join(CSV_UNITS[q])}", source=src, field=cell)
        if unit not in CSV_UNITS[q]:
            raise HatsimInputError(f"line {line}, column {cell!r}: unknown unit {unit!r} for the "
                                   f"{q} (allowed: {', '.join(CSV_UNITS[q])})", source=src,
                                   field=cell)
        cols[q] = (j, cell, unit)
    has_xy = "latitude" in cols and "longitude" in cols
    if "distance" not in cols and not has_xy:
        raise HatsimInputError(f"line {line}: no distance column (distance_m, distance_km, ...) "
                               "and no latitude and longitude columns in the header "
                               f"{','.join(table.header)!r}", source=src, field="distance")
    if "elevation" not in cols and "grade" not in cols:
        raise HatsimInputError(f"line {line}: no elevation column (elevation_m, ...) and no "
                               f"grade column (grade_pct, ...) in the header "
                               f"{','.join(table.header)!r}", source=src, field="elevation")
    use = ["distance"] if "distance" in cols else ["latitude", "longitude"]
    use += ["elevation"] if "elevation" in cols else ["grade"]
    use += [q for q in ("speed_limit", "stop") if q in cols]
    n = len(table)
    if n < 2:
        raise HatsimInputError(f"needs at least 2 rows of data, found {n}", source=src)
    raw = table.floats([cols[q][0] for q in use], [cols[q][1] for q in use])
    lines = table.line_numbers
    v = {q: raw[:, k] * CSV_UNITS[q][cols[q][2]] for k, q in enumerate(use)}

    def label(i: int) -> str:
        return f"line {lines[i]}"

    def refuse(q, bad, what):
        i = int(bad[0])
        j, cell, unit = cols[q]
        raise HatsimInputError(f"line {lines[i]}, column {cell}: {raw[i, use.index(q)]:g} "
                               f"{what}", source=src, field=cell)

    if "distance" in v:
        s = v["distance"]
        bad = np.flatnonzero(np.diff(s) <= 0)
        if bad.size:
            i = bad[0] + 1
            refuse("distance", [i], f"does not increase (previous row "
                   f"{raw[i - 1, use.index('distance')]:g}); distances must increase "
                   "strictly")
    else:
        for q, lim in (("latitude", 90.0), ("longitude", 180.0)):
            bad = np.flatnonzero(np.abs(v[q]) > lim)
            if bad.size:
                refuse(q, bad, f"deg is outside the allowed range [-{lim:g}, {lim:g}] deg")
        s = geodesic_distance_m(v["latitude"], v["longitude"])
        bad = np.flatnonzero(np.diff(s) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise HatsimInputError(f"line {lines[i]}: the same position as the row before "
                                   f"({v['latitude'][i]:g}, {v['longitude'][i]:g}): the "
                                   "distance does not increase", source=src,
                                   field=cols["latitude"][1])
    if "elevation" in v:
        z = v["elevation"]
        check_elevation(z, path, label, cols["elevation"][1])
    else:
        g = v["grade"]
        bad = np.flatnonzero(np.abs(g) > MAX_GRADE)
        if bad.size:
            unit = cols["grade"][2]
            lim = MAX_GRADE / CSV_UNITS["grade"][unit]
            refuse("grade", bad, f"{unit} is outside the allowed range [-{lim:g}, {lim:g}] "
                   f"{unit}")
        z = elevation_from_grade(s, g)
    vl = None
    if "speed_limit" in v:
        vl = v["speed_limit"]
        kmh = vl * 3.6
        lo, hi = SPEED_LIMIT_RANGE_KMH
        bad = np.flatnonzero((kmh < lo - 1e-9) | (kmh > hi + 1e-9))
        if bad.size:
            refuse("speed_limit", bad, f"{cols['speed_limit'][2]} is outside the allowed range "
                   f"[{lo:g}, {hi:g}] km/h")
    st = None
    if "stop" in v:
        st = v["stop"]
        bad = np.flatnonzero((st < 0) | (st > STOP_MAX_S))
        if bad.size:
            refuse("stop", bad, f"{cols['stop'][2]} is outside the allowed range "
                   f"[0, {STOP_MAX_S:g}] s")
    route = route_from_points(s, z, path=path, label=label, speed_limit_mps=vl, stop_s=st,
                              step_m=step_m, smoothing_m=smoothing_m, name=path.stem)
    return CsvRoute(s, z, route, {q: cols[q][1:] for q in use}, path)
