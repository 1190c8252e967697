"""Readers for VECTO input and result files, and the declaration-mode build of a hatsim Truck.

VECTO (the EU's heavy-duty CO2 tool) keeps each component in its own file. The readers here
parse one file each and return typed data (dataclasses of numpy arrays, a :class:`Route`, a
DataFrame); nothing downstream parses files. :func:`load_vecto_job` then does what VECTO 3.0.1
does in declaration mode for a tractor-semitrailer (``shared/data/vecto/VECTO-3.0.1-NOTES.md``,
cited "notes §x"): it reads the job and its component files, looks the vehicle up in the
declaration tables and builds a :class:`hatsim.vehicle.Truck` plus the run parameters the
simulator needs (:class:`VectoJob`). See ``docs/vecto.md``.

File formats (``shared/data/vecto/formats/``):

- ``.vecto``, ``.vveh``, ``.veng``, ``.vgbx``: JSON (UTF-8 with BOM) with ``Header`` (checked
  ``FileVersion``) and ``Body``. Paths in a file are relative to that file's folder.
- ``.vfld``, ``.vmap``, ``.vtlm``, ``.vrlm``, ``.vacc``: VECTO CSV (comma, dot decimal, ``#``
  comments, one header line). Columns are read by position, as VECTO does, because headers vary
  (the ``.vfld`` one is not VECTO's, the ``.vacc`` one has a broken character).
- ``.vdri`` (distance-based): header tokens in angle brackets, ``<s>`` [m], ``<v>`` [km/h],
  ``<grad>`` [%], ``<stop>`` [s].
- ``.vsum``, ``.vmod``: result CSVs (BOM), columns named with units.

Every error is a :class:`HatsimInputError` naming the file (and the row and column, or the job
that referenced a missing file).
"""

from __future__ import annotations

import json
import math
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hatsim.errors import HatsimInputError, is_number
from hatsim.io import vecto_declaration as decl
from hatsim.io.vecto_declaration import (AIR_DENSITY_KG_M3, CO2_PER_KG_FUEL,
                                         FUEL_DENSITY_KG_PER_L, GRAVITY_MPS2, LOADINGS,
                                         mission_from_cycle_name)
from hatsim.physics.gearshift import EngineCharacteristics
from hatsim.physics.loads import KMH_PER_MPS
from hatsim.road import MAX_GRADE, Route
from hatsim.vehicle import Truck, build, generic_40t

__all__ = [
    "AccelerationLimits", "AuxEntry", "CycleStop", "EngineFile", "FullLoadCurve", "FuelMap", "GearboxFile",
    "GearEntry", "JobFile", "LossMap", "Retarder", "RetarderLossMap", "VectoCycle", "VectoJob",
    "VehicleAxle", "VehicleFile", "VsumKey", "load_vecto_job", "load_vecto_runs",
    "mission_from_cycle_name", "read_cycle", "read_job", "read_vacc", "read_vdri", "read_veng",
    "read_vfld", "read_vgbx", "read_vmap", "read_vmod", "read_vrlm", "read_vsum", "read_vtlm",
    "read_vveh", "vsum_row", "write_job_variant",
]

NOFILE = "<NOFILE>"

SUPPORTED_FILE_VERSIONS = {
    # The versions in the reference data (VECTO 2.2 GUI, read unchanged by VECTO 3.0.x) and the
    # next one, written by VECTO 3.0.x/3.1 with the same keys for the fields hatsim reads.
    # Older versions used other key names; newer ones change the structure.
    "job": (2, 3),
    "vehicle": (7, 8),
    "engine": (3, 4),
    "gearbox": (5, 6),
}


# --------------------------------------------------------------------------------------------
# Low-level helpers
# --------------------------------------------------------------------------------------------



@dataclass(frozen=True)
class _Csv:
    path: Path
    header: list[str]
    data: np.ndarray          # float, shape (rows, ncols)
    lines: list[int]          # line number in the file of each data row


def _read_csv(path: Path, ncols: int, names: tuple[str, ...], *, min_rows: int = 1,
              optional: int = 0) -> _Csv:
    """Read a numeric VECTO CSV by position: the first ``ncols`` columns, as floats.

    ``names`` are the column meanings used in error messages (the file's own header may not
    match them). Up to ``optional`` further columns are read too when the header has them;
    other extra columns are ignored.
    """
    path = Path(path)
    text = decl.read_text(path)
    header: list[str] | None = None
    rows, lines = [], []
    for no, cells in decl.csv_lines(text):
        if header is None:
            header = cells
            ncols = min(max(ncols, len(header)), ncols + optional)
            continue
        if len(cells) < ncols:
            raise HatsimInputError(f"line {no}: {len(cells)} columns, expected at least {ncols} "
                                   f"({', '.join(names)})", source=str(path))
        if len(cells) > len(header) and any(c for c in cells[len(header):]):
            raise HatsimInputError(f"line {no}: {len(cells)} values for the header's "
                                   f"{len(header)} columns (a decimal comma?)", source=str(path))
        vals = []
        for j in range(ncols):
            try:
                v = float(cells[j])
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise HatsimInputError(f"line {no}, column {j + 1} ({names[j]}): "
                                       f"{cells[j]!r} is not a finite number", source=str(path),
                                       field=names[j])
            vals.append(v)
        rows.append(vals)
        lines.append(no)
    if header is not None and len(header) < ncols:
        raise HatsimInputError(f"header has {len(header)} columns, expected at least {ncols} "
                               f"({', '.join(names)})", source=str(path))
    if len(rows) < min_rows:
        raise HatsimInputError(f"needs at least {min_rows} data rows, found {len(rows)}",
                               source=str(path))
    return _Csv(path, header or [], np.asarray(rows, float).reshape(-1, ncols), lines)


def _non_negative(csv: _Csv, col: int, name: str, why: str) -> None:
    bad = np.flatnonzero(csv.data[:, col] < 0)
    if bad.size:
        raise HatsimInputError(f"line {csv.lines[bad[0]]}, column {name}: "
                               f"{csv.data[bad[0], col]:g} is negative{why}",
                               source=str(csv.path), field=name)


def _scattered_points(csv: _Csv, names: tuple[str, ...]) -> None:
    """A map of scattered (speed, torque) points: no point twice, and not all on one line
    (VECTO triangulates them)."""
    xy = csv.data[:, :2]
    _, first, inv = np.unique(xy, axis=0, return_index=True, return_inverse=True)
    dup = np.flatnonzero(first[inv.ravel()] != np.arange(len(xy)))
    if dup.size:
        i, j = first[inv.ravel()[dup[0]]], dup[0]
        raise HatsimInputError(f"line {csv.lines[j]}: the point ({names[0]} {xy[j, 0]:g}, "
                               f"{names[1]} {xy[j, 1]:g}) is given twice (also line "
                               f"{csv.lines[i]})", source=str(csv.path))
    if np.linalg.matrix_rank(xy - xy.mean(axis=0), tol=1e-9 * max(np.ptp(xy), 1.0)) < 2:
        raise HatsimInputError("all points lie on one line: a map needs points spanning an "
                               f"area of ({names[0]}, {names[1]}) to be triangulated",
                               source=str(csv.path))


def _increasing(csv: _Csv, col: int, name: str, strict: bool = True) -> None:
    x = csv.data[:, col]
    bad = np.flatnonzero(np.diff(x) <= 0 if strict else np.diff(x) < 0)
    if bad.size:
        i = bad[0] + 1
        raise HatsimInputError(f"line {csv.lines[i]}, column {name}: {x[i]:g} does not increase "
                               f"(previous {x[i - 1]:g})", source=str(csv.path), field=name)


def _read_json(path: Path, kind: str) -> dict[str, Any]:
    """Read a VECTO JSON file, check its Header.FileVersion and return its Body."""
    return _read_doc(path, kind)["Body"]


def _read_doc(path: Path, kind: str) -> dict[str, Any]:
    """Read a VECTO JSON file and check its Header.FileVersion; the whole document."""
    path = Path(path)
    text = decl.read_text(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise HatsimInputError(f"not valid JSON (line {exc.lineno}, column {exc.colno}: "
                               f"{exc.msg})", source=str(path)) from None
    if not isinstance(doc, dict) or "Header" not in doc or "Body" not in doc:
        raise HatsimInputError("not a VECTO file: needs 'Header' and 'Body'", source=str(path))
    version = doc["Header"].get("FileVersion") if isinstance(doc["Header"], dict) else None
    allowed = SUPPORTED_FILE_VERSIONS[kind]
    if version not in allowed:
        raise HatsimInputError(f"Header.FileVersion = {version!r} is not supported for a {kind} "
                               f"file (supported: {', '.join(map(str, allowed))})",
                               source=str(path), field="Header.FileVersion")
    if not isinstance(doc["Body"], dict):
        raise HatsimInputError("'Body' must be an object", source=str(path), field="Body")
    return doc


_MISSING = object()


def _get(body: dict, key: str, path: Path, kind=None, default=_MISSING, prefix: str = ""):
    """``body[key]`` (``key`` may be dotted), checked for type; missing keys raise. ``prefix``
    locates ``body`` in the file for messages (``"Gears[3]."``)."""
    cur: Any = body
    label = prefix + key
    for part in key.split("."):
        if not isinstance(cur, dict) or part not in cur:
            if default is not _MISSING:
                return default
            raise HatsimInputError(f"missing field {label!r}", source=str(path), field=label)
        cur = cur[part]
    if kind is float:
        if not is_number(cur) or not math.isfinite(cur):
            raise HatsimInputError(f"{label} = {cur!r} is not a finite number",
                                   source=str(path), field=label)
        return float(cur)
    if kind is not None and not isinstance(cur, kind):
        raise HatsimInputError(f"{label} = {cur!r} has the wrong type (expected "
                               f"{getattr(kind, '__name__', kind)})", source=str(path),
                               field=label)
    return cur


def _num(body: dict, key: str, path: Path, lo: float, hi: float, default=_MISSING,
         prefix: str = "", *, lo_open: bool = False, unit: str = "") -> float:
    """A finite number ``body[key]`` within [lo, hi] (``lo_open``: (lo, hi]); the message
    names the file, the field, the value and the range."""
    v = _get(body, key, path, float, default=default, prefix=prefix)
    if v < lo or v > hi or (lo_open and v == lo):
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise HatsimInputError(f"{prefix}{key} = {v:g} is outside the allowed range {rng}"
                               f"{' ' + unit if unit else ''}", source=str(path),
                               field=prefix + key)
    return v


def _ref(base: Path, value: str | None) -> Path | None:
    """Resolve a file reference relative to the referencing file's folder; None for NOFILE."""
    if value is None or not str(value).strip() or str(value).strip().upper() == NOFILE:
        return None
    p = Path(str(value).strip())
    return p if p.is_absolute() else (base.parent / p)


# --------------------------------------------------------------------------------------------
# CSV component files
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FullLoadCurve:
    """Engine full-load and drag curves (``.vfld``)."""

    speed_rpm: np.ndarray
    full_load_nm: np.ndarray
    drag_nm: np.ndarray
    pt1_s: np.ndarray | None
    """The file's 4th column; VECTO's declaration mode ignores it (uses PT1.csv)."""
    path: Path | None = None


def read_vfld(path: str | Path) -> FullLoadCurve:
    """Read a full-load/drag curve: engine speed [rpm], full-load torque [Nm], drag torque
    [Nm], optional PT1 [s], by position."""
    path = Path(path)
    names = ("engine speed [rpm]", "full load torque [Nm]", "drag torque [Nm]", "PT1 [s]")
    csv = _read_csv(path, 3, names, min_rows=2, optional=1)
    _increasing(csv, 0, names[0])
    _non_negative(csv, 0, names[0], "")
    _non_negative(csv, 1, names[1], " (the full load is a positive torque)")
    d = csv.data
    pos = np.flatnonzero(d[:, 2] > 0)
    if pos.size:
        raise HatsimInputError(f"line {csv.lines[pos[0]]}, column {names[2]}: {d[pos[0], 2]:g} "
                               "is positive (the drag torque is <= 0, VECTO's sign)",
                               source=str(path), field=names[2])
    if not np.any(d[:, 1] > 0):
        raise HatsimInputError(f"column {names[1]} is nowhere positive", source=str(path),
                               field=names[1])
    pt1 = d[:, 3].copy() if d.shape[1] > 3 else None
    return FullLoadCurve(d[:, 0].copy(), d[:, 1].copy(), d[:, 2].copy(), pt1, path)


@dataclass(frozen=True)
class FuelMap:
    """Fuel map (``.vmap``): scattered points."""

    speed_rpm: np.ndarray
    torque_nm: np.ndarray
    fuel_g_per_h: np.ndarray
    path: Path | None = None

    def as_rows(self) -> list[tuple[float, float, float]]:
        return [(float(a), float(b), float(c))
                for a, b, c in zip(self.speed_rpm, self.torque_nm, self.fuel_g_per_h)]


def read_vmap(path: str | Path) -> FuelMap:
    """Read a fuel map: engine speed [rpm], torque [Nm], fuel flow [g/h] (at least 4 rows)."""
    path = Path(path)
    names = ("engine speed [rpm]", "torque [Nm]", "fuel consumption [g/h]")
    c = _read_csv(path, 3, names, min_rows=4)
    _non_negative(c, 2, names[2], "")
    _scattered_points(c, names)
    return FuelMap(c.data[:, 0].copy(), c.data[:, 1].copy(), c.data[:, 2].copy(), path)


@dataclass(frozen=True)
class LossMap:
    """Transmission loss map (``.vtlm``), engine side: n_in [rpm], T_in [Nm], T_loss [Nm]."""

    input_speed_rpm: np.ndarray
    input_torque_nm: np.ndarray
    loss_torque_nm: np.ndarray
    path: Path | None = None

    def as_rows(self) -> list[tuple[float, float, float]]:
        """Rows for :attr:`hatsim.vehicle.Gear.loss_map`."""
        return [(float(a), float(b), float(c)) for a, b, c in
                zip(self.input_speed_rpm, self.input_torque_nm, self.loss_torque_nm)]


def read_vtlm(path: str | Path) -> LossMap:
    """Read a transmission loss map: input speed [rpm], input torque [Nm], torque loss [Nm]
    (a 4th efficiency column, if any, is ignored). Losses must be >= 0."""
    path = Path(path)
    names = ("input speed [rpm]", "input torque [Nm]", "torque loss [Nm]")
    c = _read_csv(path, 3, names, min_rows=4)
    _non_negative(c, 2, names[2], " (losses are positive)")
    _scattered_points(c, names)
    t_max = float(np.max(np.abs(c.data[:, 1])))
    bad = np.flatnonzero(c.data[:, 2] > t_max)
    if bad.size:
        raise HatsimInputError(f"line {c.lines[bad[0]]}, column {names[2]}: "
                               f"{c.data[bad[0], 2]:g} N m is more than the largest input "
                               f"torque of the map ({t_max:g} N m)", source=str(path),
                               field=names[2])
    return LossMap(c.data[:, 0].copy(), c.data[:, 1].copy(), c.data[:, 2].copy(), path)


@dataclass(frozen=True)
class RetarderLossMap:
    """Retarder idling losses (``.vrlm``)."""

    speed_rpm: np.ndarray
    loss_torque_nm: np.ndarray
    path: Path | None = None


def read_vrlm(path: str | Path) -> RetarderLossMap:
    """Read a retarder loss map: retarder speed [rpm], loss torque [Nm]."""
    path = Path(path)
    names = ("retarder speed [rpm]", "loss torque [Nm]")
    c = _read_csv(path, 2, names, min_rows=2)
    _increasing(c, 0, names[0])
    _non_negative(c, 0, names[0], "")
    _non_negative(c, 1, names[1], " (a retarder's drag is a positive loss)")
    return RetarderLossMap(c.data[:, 0].copy(), c.data[:, 1].copy(), path)


@dataclass(frozen=True)
class AccelerationLimits:
    """Driver acceleration limits (``.vacc``): linear in speed, extrapolated at the ends."""

    speed_mps: np.ndarray
    a_max_mps2: np.ndarray
    a_min_mps2: np.ndarray
    path: Path | None = None

    def at(self, speed_mps) -> tuple[np.ndarray, np.ndarray]:
        """(a_max, a_min) at ``speed_mps``, linear and extrapolated from the end segments as
        VECTO's ``AccelerationCurve`` does."""
        v = np.asarray(speed_mps, float)

        def lin(y):
            i = np.clip(np.searchsorted(self.speed_mps, v, side="right") - 1, 0,
                        self.speed_mps.size - 2)
            x0, x1 = self.speed_mps[i], self.speed_mps[i + 1]
            return y[i] + (y[i + 1] - y[i]) * (v - x0) / (x1 - x0)

        return lin(self.a_max_mps2), lin(self.a_min_mps2)


def read_vacc(path: str | Path) -> AccelerationLimits:
    """Read acceleration limits: speed [km/h], max. acceleration [m/s^2], max. deceleration
    [m/s^2] (negative), by position. Speeds are returned in m/s."""
    path = Path(path)
    names = ("vehicle speed [km/h]", "max. acceleration [m/s^2]", "max. deceleration [m/s^2]")
    c = _read_csv(path, 3, names, min_rows=2)
    _increasing(c, 0, names[0])
    return AccelerationLimits(c.data[:, 0] / KMH_PER_MPS, c.data[:, 1].copy(),
                              c.data[:, 2].copy(), path)


# --------------------------------------------------------------------------------------------
# Driving cycle
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CycleStop:
    """A stop of a distance-based cycle: stand still at ``distance_m`` for ``duration_s``, then
    drive on towards ``speed_after_mps`` (the next row's target, notes §3.6)."""

    distance_m: float
    duration_s: float
    speed_after_mps: float


@dataclass(frozen=True)
class VectoCycle:
    """A distance-based VECTO cycle as read (columns in the file's units) and as a Route."""

    distance_m: np.ndarray
    speed_kmh: np.ndarray
    grade_pct: np.ndarray
    stop_s: np.ndarray
    stops: tuple[CycleStop, ...]
    mission: str
    route: Route
    path: Path | None = None


_VDRI_REQUIRED = ("s", "v", "stop")


CYCLE_MAX_SPEED_KMH = 150.0
"""Highest target speed a cycle row may ask for [km/h] (VECTO's trucks are capped at 90)."""
CYCLE_MIN_SPEED_KMH = 1.0
"""Lowest non-zero target [km/h]; slower targets would not finish in the simulator's time
budget (options.max_rows)."""
CYCLE_MAX_GRADE_PCT = 100.0 * MAX_GRADE
"""Steepest road grade [%], the limit of :class:`hatsim.road.Route`."""
CYCLE_MAX_STOP_S = 86400.0
"""Longest stop [s] (a day)."""


def read_cycle(path: str | Path, *, compress: bool = False) -> VectoCycle:
    """Read a distance-based driving cycle (``.vdri``).

    Columns are found by their header tokens ``<s>`` [m], ``<v>`` [km/h], ``<grad>`` [%]
    (optional, 0 when absent) and ``<stop>`` [s] (case-insensitive); other columns
    (``<Aux_xxx>``, ``<Padd>``, ...) are ignored. Time-based cycles (``<t>``) are refused.

    Mapping onto :class:`Route` (``route``):

    - ``distance_m`` = ``<s>``; ``grade`` = ``<grad>``/100; the elevation is built as VECTO
      builds it, z_i = z_{i-1} + (s_i - s_{i-1}) grad_{i-1}/100 from 0 (notes §1.7,
      :meth:`Route.from_grade`).
    - ``speed_limit_mps`` = ``<v>``/3.6, the target speed held from each sample to the next.
    - ``stop_s`` = ``<stop>``. A stop row has v = 0; VECTO doubles it into the stop and a copy
      at the same distance with the next row's target (notes §3.6). A Route cannot hold two
      samples at one distance, so the stop sample carries ``stop_s`` = T and, as its
      ``speed_limit_mps``, the target *after* the stop (the next row's v): arrive at standstill
      at that sample (the limit of the samples before it governs the approach), stand for T,
      then drive on under that limit. The last row (a stop with no next row) keeps v = 0.
      The first row of a VECTO cycle (s = 0, v = 0, stop 2 s) thus becomes: stand 2 s, then
      target of row 2.

    ``stops`` lists each stop with its distance, duration and the target after it.

    Parameters
    ----------
    path : path to the ``.vdri``
    compress : bool
        Drop rows that repeat the previous row's target and grade and have no stop, as VECTO
        does after building the altitude (the elevation profile is unchanged).
    """
    path = Path(path)
    text = decl.read_text(path)
    header, rows, lines = None, [], []
    for no, cells in decl.csv_lines(text):
        if header is None:
            header = cells
            continue
        rows.append(cells)
        lines.append(no)
    if header is None:
        raise HatsimInputError("empty cycle file", source=str(path))
    tokens = [h.strip().strip("<>").strip().lower() for h in header]
    if "t" in tokens:
        raise HatsimInputError("time-based cycles (<t>) are not supported; hatsim reads "
                               "distance-based cycles (<s>, <v>, <grad>, <stop>)",
                               source=str(path))
    missing = [f"<{k}>" for k in _VDRI_REQUIRED if k not in tokens]
    if missing:
        raise HatsimInputError(f"missing column(s) {', '.join(missing)} in the header "
                               f"{','.join(header)!r} (distance-based cycles need <s>, <v>, "
                               "<stop>; <grad> is optional)", source=str(path))
    cols = {k: tokens.index(k) for k in ("s", "v", "grad", "stop") if k in tokens}
    n = len(rows)
    if n < 2:
        raise HatsimInputError(f"needs at least 2 data rows, found {n}", source=str(path))
    data = {k: np.zeros(n) for k in ("s", "v", "grad", "stop")}
    for i, (cells, no) in enumerate(zip(rows, lines)):
        for k, j in cols.items():
            if j >= len(cells):
                raise HatsimInputError(f"line {no}: missing value in column <{k}>",
                                       source=str(path), field=f"<{k}>")
            try:
                v = float(cells[j])
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise HatsimInputError(f"line {no}, column <{k}>: {cells[j]!r} is not a finite "
                                       "number", source=str(path), field=f"<{k}>")
            data[k][i] = v
    s, v, grad, stop = data["s"], data["v"], data["grad"], data["stop"]
    for k, arr, lo, hi, unit in (("v", v, 0.0, CYCLE_MAX_SPEED_KMH, "km/h"),
                                 ("grad", grad, -CYCLE_MAX_GRADE_PCT, CYCLE_MAX_GRADE_PCT, "%"),
                                 ("stop", stop, 0.0, CYCLE_MAX_STOP_S, "s")):
        bad = np.flatnonzero((arr < lo) | (arr > hi))
        if bad.size:
            raise HatsimInputError(f"line {lines[bad[0]]}, column <{k}>: {arr[bad[0]]:g} {unit} "
                                   f"is outside the allowed range [{lo:g}, {hi:g}] {unit}",
                                   source=str(path), field=f"<{k}>")
    bad = np.flatnonzero((v > 0) & (v < CYCLE_MIN_SPEED_KMH))
    if bad.size:
        raise HatsimInputError(f"line {lines[bad[0]]}, column <v>: {v[bad[0]]:g} km/h; a "
                               f"target is 0 (a stop) or at least {CYCLE_MIN_SPEED_KMH:g} km/h",
                               source=str(path), field="<v>")
    if not np.any(v > 0):
        raise HatsimInputError("no row has a target speed above 0: the truck never moves",
                               source=str(path), field="<v>")
    bad = np.flatnonzero(np.diff(s) <= 0)
    if bad.size:
        i = bad[0] + 1
        raise HatsimInputError(f"line {lines[i]}, column <s>: {s[i]:g} m does not increase "
                               f"(previous {s[i - 1]:g} m)", source=str(path), field="<s>")
    bad = np.flatnonzero((stop > 0) & (v > 0))
    if bad.size:
        raise HatsimInputError(f"line {lines[bad[0]]}: a stop (<stop> = {stop[bad[0]]:g} s) "
                               f"needs <v> = 0, found {v[bad[0]]:g} km/h", source=str(path))
    bad = np.flatnonzero((v == 0) & (stop == 0))
    bad = bad[bad < n - 1]
    if bad.size:
        raise HatsimInputError(f"line {lines[bad[0]]}: target speed 0 without a stop time; the "
                               "truck would never move on", source=str(path), field="<v>")

    limit = v / KMH_PER_MPS
    is_stop = stop > 0
    idx = np.flatnonzero(is_stop[:-1])
    limit[idx] = v[idx + 1] / KMH_PER_MPS           # target after the stop (notes §3.6)
    stops = tuple(CycleStop(float(s[i]), float(stop[i]),
                            float(limit[i]) if i < n - 1 else 0.0)
                  for i in np.flatnonzero(is_stop))
    keep = np.ones(n, bool)
    if compress:
        same = (np.diff(v) == 0) & (np.diff(grad) == 0) & (stop[1:] == 0) & (stop[:-1] == 0)
        keep[1:] = ~same
        keep[-1] = True
    mission = mission_from_cycle_name(path)
    try:
        full = Route.from_grade(s, grad / 100.0, speed_limit_mps=limit, stop_s=stop,
                                name=mission)
        route = full if not compress else Route(full.distance_m[keep], full.elevation_m[keep],
                                                full.grade[keep], full.speed_limit_mps[keep],
                                                full.stop_s[keep], name=mission)
    except HatsimInputError as exc:
        raise HatsimInputError(str(exc), source=str(path), field=exc.field) from None
    return VectoCycle(s, v, grad, stop, stops, mission, route, path)


def read_vdri(path: str | Path, *, compress: bool = False) -> Route:
    """Read a distance-based ``.vdri`` as a :class:`Route` (see :func:`read_cycle` for how
    target speeds and stops map onto it). The route's name is the mission name."""
    return read_cycle(path, compress=compress).route


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------

VSUM_TEXT_COLUMNS = ("Job [-]", "Input File [-]", "Cycle [-]", "Status [-]", "Status")
VSUM_REQUIRED = ("Cycle [-]", "distance [km]", "FC-Map [g/km]", "Mass [kg]", "Loading [kg]")
VMOD_REQUIRED = ("time [s]", "dist [m]", "v_act [km/h]")


def _read_results(path: Path, required: tuple[str, ...], text_cols=()) -> pd.DataFrame:
    path = Path(path)
    lines = list(decl.csv_lines(decl.read_text(path)))
    if not lines:
        raise HatsimInputError("empty result file", source=str(path))
    header = lines[0][1]
    missing = [c for c in required if c not in header]
    if missing:
        raise HatsimInputError(f"missing column(s) {', '.join(map(repr, missing))}",
                               source=str(path))
    cols: dict[str, list] = {h: [] for h in header}
    for no, cells in lines[1:]:
        if len(cells) != len(header):
            raise HatsimInputError(f"line {no}: {len(cells)} values for {len(header)} columns",
                                   source=str(path))
        for h, c in zip(header, cells):
            if h in text_cols:
                cols[h].append(c)
            elif c in ("-", "", "NaN", "nan"):
                cols[h].append(math.nan)
            else:
                try:
                    cols[h].append(float(c))
                except ValueError:
                    raise HatsimInputError(f"line {no}, column {h!r}: {c!r} is not a number",
                                           source=str(path), field=h) from None
    return pd.DataFrame(cols, columns=header)


def read_vsum(path: str | Path) -> pd.DataFrame:
    """Read a VECTO summary file (``.vsum``): one row per run, columns named as in the file
    (``"FC-Map [g/km]"``, ``"Loading [kg]"``, ...; formats/VSUM.md). ``-`` cells are NaN; the
    text columns (Job, Input File, Cycle, Status) stay strings. The file's sign convention is
    kept (VECTO 2.2 writes losses negative, 3.0.1 positive)."""
    return _read_results(Path(path), VSUM_REQUIRED, VSUM_TEXT_COLUMNS)


def read_vmod(path: str | Path) -> pd.DataFrame:
    """Read a VECTO modal result file (``.vmod``): one row per step, columns as in the file
    (``"time [s]"``, ``"dist [m]"``, ``"v_act [km/h]"``, ``"Gear [-]"``, ...); ``-`` is NaN."""
    return _read_results(Path(path), VMOD_REQUIRED)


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
    """
    rows = df
    if cycle is not None:
        want = decl.norm_key(mission_from_cycle_name(cycle))
        keys = df["Cycle [-]"].map(lambda c: decl.norm_key(mission_from_cycle_name(c)))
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


# --------------------------------------------------------------------------------------------
# JSON component files
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class AuxEntry:
    id: str
    type: str
    technology: str
    tech_list: tuple[str, ...] = ()


@dataclass(frozen=True)
class JobFile:
    """A ``.vecto`` job: component file paths (resolved) and driver settings."""

    path: Path
    vehicle_file: Path
    engine_file: Path
    gearbox_file: Path
    cycles: tuple[str, ...]
    aux: tuple[AuxEntry, ...]
    declaration_mode: bool
    engine_only_mode: bool
    vacc_file: Path | None
    start_stop_enabled: bool
    lac_enabled: bool
    overspeed_mode: str


def _merge(base: Any, update: Any, where: str, path: Path) -> Any:
    """``base`` with ``update`` merged in: objects key by key (keys must exist), lists of
    objects item by item (same length), anything else replaced."""
    if isinstance(update, dict):
        if not isinstance(base, dict):
            raise HatsimInputError(f"{where} is not an object here", source=str(path),
                                   field=where)
        out = dict(base)
        for k, val in update.items():
            if k not in base:
                raise HatsimInputError(f"no field {where + '.' if where else ''}{k} to change "
                                       f"(fields: {', '.join(base)})", source=str(path),
                                       field=f"{where}.{k}".lstrip("."))
            out[k] = _merge(base[k], val, f"{where}.{k}".lstrip("."), path)
        return out
    if isinstance(base, dict):
        raise HatsimInputError(f"{where} is an object; give the fields to change as one",
                               source=str(path), field=where)
    if isinstance(base, list):
        if not isinstance(update, list) or not update or \
                not all(isinstance(u, dict) for u in update):
            raise HatsimInputError(f"{where} is a list; give one object of changes per entry",
                                   source=str(path), field=where)
        if len(update) != len(base):
            raise HatsimInputError(f"{where} has {len(base)} entries, the change gives "
                                   f"{len(update)}", source=str(path), field=where)
        return [_merge(b, u, f"{where}[{i}]", path) for i, (b, u) in
                enumerate(zip(base, update))]
    if isinstance(update, list) or (isinstance(base, (int, float)) and
                                    not isinstance(update, (int, float))):
        raise HatsimInputError(f"{where} = {update!r} must be a "
                               f"{'number' if isinstance(base, (int, float)) else 'value'} like "
                               f"{base!r}", source=str(path), field=where)
    return update


def write_job_variant(job_path: str | Path, dest_dir: str | Path, *,
                      vehicle: dict[str, Any] | None = None) -> Path:
    """Copy a job's folder to ``dest_dir`` with fields of its ``.vveh`` Body changed, and
    return the new job's path: the same truck with, say, another retarder or other tyres,
    for a sensitivity study or a comparison with a published variant of the job.

    ``vehicle`` is merged into the Body: objects key by key (every key must exist, e.g.
    ``{"Retarder": {"Type": "Secondary"}}``), lists of objects entry by entry (``{"AxleConfig":
    {"Axles": [{"RRCISO": 0.00555}, {"RRCISO": 0.00628}]}}``). Only the files directly in the
    job's folder are copied; the job must name its vehicle file inside that folder."""
    job_path = Path(job_path)
    job = read_job(job_path)
    src = job_path.parent
    dest = Path(dest_dir)
    if job.vehicle_file.parent.resolve() != src.resolve():
        raise HatsimInputError(f"the vehicle file {job.vehicle_file} is not in the job's folder",
                               source=str(job_path), field="VehicleFile")
    if dest.exists() and dest.resolve() == src.resolve():
        raise HatsimInputError("the variant must go to another folder than the job's",
                               source=str(dest))
    vpath = job.vehicle_file
    text = None
    if vehicle:
        # the change is checked in full, and the changed file read back as a vehicle file,
        # before anything is written
        doc = _read_doc(vpath, "vehicle")
        doc["Body"] = _merge(doc["Body"], vehicle, "", vpath)
        text = json.dumps(doc, indent=2)
        with tempfile.TemporaryDirectory() as tmp:
            probe = Path(tmp) / vpath.name
            probe.write_text(text, encoding="utf-8")
            try:
                read_vveh(probe)
            except HatsimInputError as exc:
                raise HatsimInputError(f"the changed vehicle file is not valid: {exc}",
                                       source=str(vpath)) from None
    dest.mkdir(parents=True, exist_ok=True)
    for f in src.iterdir():
        if f.is_file() and not (text is not None and f.name == vpath.name):
            shutil.copyfile(f, dest / f.name)
    if text is not None:
        (dest / vpath.name).write_text(text, encoding="utf-8")
    return dest / job_path.name


def read_job(path: str | Path) -> JobFile:
    """Read a ``.vecto`` job file (FileVersion 2 or 3). Component paths are resolved relative
    to the job's folder (existence is checked by :func:`load_vecto_job`)."""
    path = Path(path)
    b = _read_json(path, "job")
    aux = []
    for k, a in enumerate(_get(b, "Aux", path, list, default=[])):
        if not isinstance(a, dict):
            raise HatsimInputError(f"Aux[{k}] must be an object", source=str(path))
        aux.append(AuxEntry(id=str(_get(a, "ID", path, str)), type=str(_get(a, "Type", path, str)),
                            technology=str(_get(a, "Technology", path, str, default="Default")),
                            tech_list=tuple(str(x) for x in a.get("TechList", []) or [])))

    def req(key):
        p = _ref(path, _get(b, key, path, str))
        if p is None:
            raise HatsimInputError(f"{key} is <NOFILE>; declaration mode needs it",
                                   source=str(path), field=key)
        return p

    return JobFile(
        path=path, vehicle_file=req("VehicleFile"), engine_file=req("EngineFile"),
        gearbox_file=req("GearboxFile"),
        cycles=tuple(str(c) for c in _get(b, "Cycles", path, list, default=[])),
        aux=tuple(aux),
        declaration_mode=_get(b, "SavedInDeclMode", path, bool, default=True),
        engine_only_mode=_get(b, "EngineOnlyMode", path, bool, default=False),
        vacc_file=_ref(path, _get(b, "VACC", path, default=None)),
        start_stop_enabled=_get(b, "StartStop.Enabled", path, bool, default=False),
        lac_enabled=_get(b, "LAC.Enabled", path, bool, default=True),
        overspeed_mode=str(_get(b, "OverSpeedEcoRoll.Mode", path, default="OverSpeed")),
    )


@dataclass(frozen=True)
class VehicleAxle:
    tyre: str
    twin_tyres: bool
    rrc_iso: float
    fz_iso_n: float
    inertia_kgm2: float
    """The file's value; declaration mode takes Wheels.csv instead."""


@dataclass(frozen=True)
class VehicleFile:
    path: Path
    category: str
    curb_mass_kg: float
    gvw_kg: float
    cda_m2: float
    rdyn_m: float
    """The file's value; declaration mode recomputes it from Wheels.csv and Rims.csv."""
    rim: str
    retarder_type: str
    retarder_ratio: float
    retarder_file: Path | None
    axle_configuration: str
    axles: tuple[VehicleAxle, ...]


def read_vveh(path: str | Path) -> VehicleFile:
    """Read a ``.vveh`` vehicle file (FileVersion 7 or 8)."""
    path = Path(path)
    b = _read_json(path, "vehicle")
    axles = []
    raw = _get(b, "AxleConfig.Axles", path, list)
    for k, a in enumerate(raw):
        if not isinstance(a, dict):
            raise HatsimInputError(f"AxleConfig.Axles[{k}] must be an object", source=str(path))
        pre = f"AxleConfig.Axles[{k}]."
        axles.append(VehicleAxle(
            tyre=str(_get(a, "Wheels", path, str, prefix=pre)),
            twin_tyres=bool(_get(a, "TwinTyres", path, bool, prefix=pre)),
            rrc_iso=_num(a, "RRCISO", path, 0.0, 0.05, prefix=pre, lo_open=True),
            fz_iso_n=_num(a, "FzISO", path, 0.0, 2e5, prefix=pre, lo_open=True, unit="N"),
            inertia_kgm2=_num(a, "Inertia", path, 0.0, 1e3, default=0.0, prefix=pre)))
    ret_type = str(_get(b, "Retarder.Type", path, default="None"))
    return VehicleFile(
        path=path, category=str(_get(b, "VehCat", path, str)),
        curb_mass_kg=_num(b, "CurbWeight", path, 0.0, 1e5, lo_open=True, unit="kg"),
        gvw_kg=_num(b, "MassMax", path, 0.0, 100.0, lo_open=True, unit="t") * 1000.0,
        cda_m2=_num(b, "CdA", path, 0.0, 30.0, lo_open=True, unit="m^2"),
        rdyn_m=_num(b, "rdyn", path, 0.0, 2000.0, default=0.0, unit="mm") / 1000.0,
        rim=str(_get(b, "Rim", path, str)),
        retarder_type=ret_type,
        retarder_ratio=_num(b, "Retarder.Ratio", path, 0.0, 10.0, default=1.0, lo_open=True),
        retarder_file=_ref(path, _get(b, "Retarder.File", path, default=None)),
        axle_configuration=str(_get(b, "AxleConfig.Type", path, str)),
        axles=tuple(axles))


@dataclass(frozen=True)
class EngineFile:
    path: Path
    model_name: str
    displacement_l: float
    idle_speed_rpm: float
    inertia_kgm2: float
    """The file's value; declaration mode recomputes it from the displacement."""
    full_load_file: Path
    fuel_map_file: Path
    whtc_urban: float
    whtc_rural: float
    whtc_motorway: float


def read_veng(path: str | Path) -> EngineFile:
    """Read a ``.veng`` engine file (FileVersion 3 or 4); displacement is given in cm^3."""
    path = Path(path)
    b = _read_json(path, "engine")

    def req(key):
        p = _ref(path, _get(b, key, path, str))
        if p is None:
            raise HatsimInputError(f"{key} is <NOFILE>", source=str(path), field=key)
        return p

    return EngineFile(
        path=path, model_name=str(_get(b, "ModelName", path, default="")),
        displacement_l=_num(b, "Displacement", path, 0.0, 1e5, lo_open=True,
                            unit="cm^3") / 1000.0,
        idle_speed_rpm=_num(b, "IdlingSpeed", path, 0.0, 3000.0, lo_open=True, unit="rpm"),
        inertia_kgm2=_num(b, "Inertia", path, 0.0, 100.0, default=0.0, unit="kg m^2"),
        full_load_file=req("FullLoadCurve"), fuel_map_file=req("FuelMap"),
        whtc_urban=_get(b, "WHTC-Urban", path, float),
        whtc_rural=_get(b, "WHTC-Rural", path, float),
        whtc_motorway=_get(b, "WHTC-Motorway", path, float))


@dataclass(frozen=True)
class GearEntry:
    ratio: float
    loss_map_file: Path


@dataclass(frozen=True)
class GearboxFile:
    path: Path
    model_name: str
    gearbox_type: str
    axle: GearEntry
    """The first ``Gears`` entry is the axle gear."""
    gears: tuple[GearEntry, ...]
    traction_interruption_s: float
    torque_reserve: float
    shift_time_s: float
    torque_converter: bool


def read_vgbx(path: str | Path) -> GearboxFile:
    """Read a ``.vgbx`` gearbox file (FileVersion 5 or 6). The first ``Gears`` entry is the
    axle gear; ratios and loss maps of gears 1..n follow."""
    path = Path(path)
    b = _read_json(path, "gearbox")
    raw = _get(b, "Gears", path, list)
    if len(raw) < 2:
        raise HatsimInputError("Gears needs the axle entry and at least one gear",
                               source=str(path), field="Gears")
    entries = []
    for k, g in enumerate(raw):
        if not isinstance(g, dict):
            raise HatsimInputError(f"Gears[{k}] must be an object", source=str(path))
        ratio = _num(g, "Ratio", path, 0.0, 100.0, prefix=f"Gears[{k}].", lo_open=True)
        lm = _ref(path, _get(g, "LossMap", path, str, prefix=f"Gears[{k}]."))
        if lm is None:
            raise HatsimInputError(f"Gears[{k}].LossMap is <NOFILE>; declaration mode needs a "
                                   "loss map", source=str(path), field=f"Gears[{k}].LossMap")
        entries.append(GearEntry(ratio, lm))
    return GearboxFile(
        path=path, model_name=str(_get(b, "ModelName", path, default="")),
        gearbox_type=str(_get(b, "GearboxType", path, default="AMT")),
        axle=entries[0], gears=tuple(entries[1:]),
        traction_interruption_s=_num(b, "TracInt", path, 0.0, 10.0, default=1.0, unit="s"),
        torque_reserve=_num(b, "TqReserve", path, 0.0, 100.0, default=20.0, unit="%") / 100.0,
        shift_time_s=_num(b, "ShiftTime", path, 0.0, 60.0, default=2.0, unit="s"),
        torque_converter=_get(b, "TorqueConverter.Enabled", path, bool, default=False))


# --------------------------------------------------------------------------------------------
# Declaration-mode job
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Retarder:
    type: str
    """``Primary`` or ``Secondary``."""
    ratio: float
    """Read but not applied by VECTO 3.0.1 (notes §4.4)."""
    loss_map: RetarderLossMap


@dataclass(frozen=True)
class VsumKey:
    """What identifies a run's row in a VECTO ``.vsum``."""

    input_file: str
    cycle: str | None
    mass_kg: float
    loading_kg: float
    loading: str


@dataclass(frozen=True)
class VectoJob:
    """A VECTO declaration-mode run (one mission, one loading) as hatsim data.

    ``truck`` carries the vehicle; the other fields are the run parameters VECTO fixes in
    declaration mode (driver, shift strategy, fuel constants) and intermediate values for
    checking against the notes. SI units unless the name says otherwise.
    """

    truck: Truck
    mission: str
    loading: str
    """'empty', 'reference', 'full' or 'custom' (when ``loading_kg`` was given)."""
    loading_kg: float
    total_mass_kg: float
    curb_mass_kg: float
    trailer_mass_kg: float
    """Standard semitrailer ('MassExtra') without payload."""
    hdv_class: str
    route: Route | None
    cycle: VectoCycle | None
    accel_table: AccelerationLimits
    # fuel and CO2
    whtc_factor: float
    """Intended WHTC correction (mission-weighted engine factors), e.g. RD 1.0025, LH 1.0145."""
    whtc_factor_as_released: float
    """What VECTO 3.0.1 applies: weights of urban/rural swapped and every run of the job given
    the last mission's value (RD 0.9999 for this engine; notes §5.2)."""
    whtc_weights: dict[str, float]
    fuel_density_kg_per_l: float
    co2_per_kg_fuel: float
    # auxiliaries
    aux_power_w: float
    aux_breakdown_w: dict[str, float]
    """Power of each auxiliary by its job ID (FAN, STP, AC, ES, PS) [W]."""
    # vehicle
    air_density: float
    gravity_mps2: float
    rrc_total: float
    """VECTO's total RRC for this run's mass (notes §1.3)."""
    rrc_axles: tuple[float, ...]
    """Load-corrected RRC of each axle (truck axles, then trailer axles)."""
    axle_load_shares: tuple[float, ...]
    """Segment-table share of the mass on each axle (truck axles, then trailer axles)."""
    group_load_shares: tuple[float, float, float]
    """The same summed per hatsim axle group: front, drive, trailer."""
    reduced_wheel_mass_kg: float
    dynamic_radius_m: float
    trailer_tyre_radius_m: float
    """The trailer tyre's own r_dyn (VECTO uses the drive axle's for all wheels)."""
    cda_m2: float
    cda_table: list[tuple[float, float]]
    # engine
    engine_inertia_kgm2: float
    engine_characteristics: EngineCharacteristics
    """Rated speed, P_max, n95h, n_lo, n_pref, shift polygons, emergency upshift and
    clutch-slip speeds (notes §4.2, §4.5)."""
    pt1_table: list[tuple[float, float]]
    """Declaration PT1 time constants [(rpm, tau_s)] for the dynamic full load."""
    # gearbox and driver
    retarder: Retarder | None
    gearbox_type: str
    shift_interruption_s: float
    min_time_between_shifts_s: float
    """VECTO's declared 2 s (end of interruption to next shift); ``truck.driveline.
    min_shift_interval_s`` holds the effective 4 s from shift start (notes §4.6)."""
    torque_reserve: float
    start_torque_reserve: float
    start_speed_mps: float
    start_acceleration_mps2: float
    lac_enabled: bool
    """Look-ahead coasting: always on in declaration mode (notes §3.1)."""
    lac_deceleration_mps2: float
    lac_min_speed_mps: float
    overspeed_mps: float
    overspeed_mode: str
    """The job's OverSpeedEcoRoll mode ('OverSpeed'; 'EcoRoll' is not implemented in 3.0.1)."""
    vsum_key: VsumKey
    job_path: Path
    files: dict[str, Path] = field(default_factory=dict)
    saved_in_declaration_mode: bool = True
    """The job's SavedInDeclMode; hatsim applies the declaration rules either way."""
    notes: tuple[str, ...] = ()
    """What the run does differently from what the job asks (e.g. an engineering-mode job run
    with the declaration rules); the CLI prints them on stderr."""


def _exists(job: Path, p: Path | None, what: str, via: Path | None = None) -> Path:
    if p is None or not p.is_file():
        by = f" (referenced by {via.name})" if via is not None and via != job else ""
        raise HatsimInputError(f"{what} file {str(p)!r}{by} not found", source=str(job),
                               field=what)
    return p


def _wrap(job: Path, fn, *args):
    """Run a reader; errors keep naming their own file, prefixed by the job."""
    try:
        return fn(*args)
    except HatsimInputError as exc:
        if exc.source and exc.source != str(job):
            raise HatsimInputError(f"{exc}", source=f"{job}", field=exc.field) from None
        raise


def load_vecto_job(job_path: str | Path, declaration_dir: str | Path, mission: str | None = None,
                   loading: str | None = None, loading_kg: float | None = None,
                   cycle_path: str | Path | None = None, *,
                   rrc_per_axle: bool = True, compress_cycle: bool = False) -> VectoJob:
    """Build a VECTO declaration-mode run of a tractor-semitrailer as hatsim data.

    Parameters
    ----------
    job_path : path to the ``.vecto`` job
    declaration_dir : folder with VECTO's declaration tables (SegmentTable.csv, Wheels.csv,
        Rims.csv, WHTC-Weighting-Factors.csv, PT1.csv, VAUX/, VACC/, VCDV/)
    mission : 'LongHaul', 'RegionalDelivery', ... (also 'Regional Delivery', 'RD'); None takes
        it from the cycle's file name
    loading : 'empty' | 'reference' | 'full'; None with no ``loading_kg`` means 'reference'
    loading_kg : a payload in [0, full] kg instead of a named loading
    cycle_path : the mission's ``.vdri``; None looks for ``MissionCycles/<Mission>.vdri`` (or
        ``<Mission_With_Underscores>.vdri``) in ``declaration_dir`` and leaves ``route`` None
        when there is none
    rrc_per_axle : bool
        True (default): each hatsim tyre group gets its own load-corrected RRC, so that
        sum(segment share x rr_a) equals VECTO's total RRC. False: every group gets the total
        RRC, which gives VECTO's rolling force whatever axle-load split the simulator uses.
    compress_cycle : drop redundant cycle rows (see :func:`read_cycle`)

    Returns
    -------
    VectoJob
    """
    job_path = Path(job_path)
    src = str(job_path)
    tables = decl.DeclarationTables.read(declaration_dir)
    job = _wrap(job_path, read_job, job_path)
    if job.engine_only_mode:
        raise HatsimInputError("EngineOnlyMode jobs are not supported", source=src)
    veh = _wrap(job_path, read_vveh, _exists(job_path, job.vehicle_file, "VehicleFile"))
    eng = _wrap(job_path, read_veng, _exists(job_path, job.engine_file, "EngineFile"))
    gbx = _wrap(job_path, read_vgbx, _exists(job_path, job.gearbox_file, "GearboxFile"))
    fld = _wrap(job_path, read_vfld, _exists(job_path, eng.full_load_file, "FullLoadCurve",
                                             eng.path))
    fmap = _wrap(job_path, read_vmap, _exists(job_path, eng.fuel_map_file, "FuelMap", eng.path))
    axle_map = _wrap(job_path, read_vtlm, _exists(job_path, gbx.axle.loss_map_file,
                                                  "Gears[0].LossMap", gbx.path))
    gear_maps = []
    cache: dict[Path, LossMap] = {}
    for k, g in enumerate(gbx.gears, start=1):
        p = _exists(job_path, g.loss_map_file, f"Gears[{k}].LossMap", gbx.path)
        if p not in cache:
            cache[p] = _wrap(job_path, read_vtlm, p)
        gear_maps.append(cache[p])
    retarder = None
    if decl.norm_key(veh.retarder_type) not in ("none", ""):
        if decl.norm_key(veh.retarder_type) not in ("primary", "secondary"):
            raise HatsimInputError(f"Retarder.Type {veh.retarder_type!r} unknown (None, "
                                   f"Primary, Secondary)", source=str(veh.path))
        rp = _exists(job_path, veh.retarder_file, "Retarder.File", veh.path)
        retarder = Retarder(veh.retarder_type, veh.retarder_ratio, _wrap(job_path, read_vrlm, rp))

    # --- checks on what hatsim can model
    if decl.norm_key(veh.category) != "tractor":
        raise HatsimInputError(f"VehCat {veh.category!r}: hatsim models tractor-semitrailers "
                               "(VehCat 'Tractor')", source=str(veh.path), field="VehCat")
    if len(veh.axles) != 2:
        raise HatsimInputError(f"{len(veh.axles)} truck axles: hatsim's tractor has a steer "
                               "and a drive axle (4x2)", source=str(veh.path))
    if decl.norm_key(gbx.gearbox_type) != "amt" or gbx.torque_converter:
        raise HatsimInputError(f"GearboxType {gbx.gearbox_type!r}: only AMT without torque "
                               "converter is supported", source=str(gbx.path))

    # --- segment, mission, loading (notes §1.1, §1.2)
    seg = decl.find_segment(tables, veh.category, veh.axle_configuration, veh.gvw_kg)
    cycle = None
    if mission is None:
        if cycle_path is None:
            raise HatsimInputError(f"give a mission ({', '.join(seg.mission_names)}) or a "
                                   "cycle_path to take it from", source=src, field="mission")
        mission_name = mission_from_cycle_name(cycle_path)
    else:
        mission_name = decl.canonical_mission(mission) or mission
    if mission_name not in seg.mission_names:
        raise HatsimInputError(f"mission {mission if mission is not None else mission_name!r} "
                               f"is not a mission of HDV class {seg.hdv_class} "
                               f"({seg.vehicle_category} {seg.axle_configuration}, "
                               f"{seg.gvw_kg / 1000:g} t); allowed: "
                               f"{', '.join(seg.mission_names)}"
                               + (f" (taken from the cycle file name "
                                  f"{Path(cycle_path).name!r}; pass the mission explicitly, "
                                  "e.g. --mission RegionalDelivery)" if mission is None else ""),
                               source=src, field="mission")
    mis = seg.mission(mission_name)
    if veh.curb_mass_kg + mis.mass_extra_kg > veh.gvw_kg:
        raise HatsimInputError(
            f"CurbWeight {veh.curb_mass_kg:g} kg + the standard trailer {mis.mass_extra_kg:g} kg "
            f"is above MassMax {veh.gvw_kg / 1000:g} t: no payload fits (allowed CurbWeight: up "
            f"to {veh.gvw_kg - mis.mass_extra_kg:g} kg)", source=str(veh.path),
            field="CurbWeight")
    loads = decl.loading_masses(veh.curb_mass_kg, mis.mass_extra_kg, mis.reference_load_kg,
                                veh.gvw_kg)
    load_notes = ()
    if mis.reference_load_kg > loads["full"]:
        load_notes = (f"the segment table's reference loading {mis.reference_load_kg:g} kg is "
                      f"above the full loading {loads['full']:g} kg (MassMax - trailer - "
                      "CurbWeight); hatsim runs the full loading as the reference",)
    if loading is not None and loading_kg is not None:
        raise HatsimInputError("give loading or loading_kg, not both", source=src,
                               field="loading")
    if loading_kg is not None:
        lk = float(loading_kg)
        if not (math.isfinite(lk) and 0.0 <= lk <= loads["full"]):
            raise HatsimInputError(f"loading_kg = {loading_kg!r} is outside the allowed range "
                                   f"[0, {loads['full']:g}] kg", source=src, field="loading_kg")
        loading_name = "custom"
    else:
        loading_name = "reference" if loading is None else str(loading).strip().lower()
        if loading_name not in loads:
            raise HatsimInputError(f"loading {loading!r} unknown; allowed: "
                                   f"{', '.join(LOADINGS)}", source=src, field="loading")
        lk = loads[loading_name]
    total = veh.curb_mass_kg + mis.mass_extra_kg + lk

    # --- cycle
    if cycle_path is None:
        stem = "_".join(_split_camel(mission_name))
        for cand in (Path(declaration_dir) / "MissionCycles" / f"{mission_name}.vdri",
                     Path(declaration_dir) / "MissionCycles" / f"{stem}.vdri"):
            if cand.is_file():
                cycle_path = cand
                break
    if cycle_path is not None:
        cp = Path(cycle_path)
        if not cp.is_file():
            raise HatsimInputError(f"cycle file {str(cp)!r} not found", source=src,
                                   field="cycle_path")
        cycle = read_cycle(cp, compress=compress_cycle)

    # --- wheels, RRC, reduced mass (notes §1.3-1.5)
    axles = []
    for k, (a, s) in enumerate(zip(veh.axles, mis.truck_axle_shares)):
        inertia, _, _ = decl.wheel_data(tables, a.tyre)
        axles.append(decl.AxleTyres(s, a.rrc_iso, a.fz_iso_n, a.twin_tyres, a.tyre, inertia))
    if len(mis.truck_axle_shares) != len(veh.axles):
        raise HatsimInputError(f"AxleConfig.Type {veh.axle_configuration!r} has "
                               f"{len(mis.truck_axle_shares)} axles in VECTO's segment table "
                               f"(class {seg.hdv_class}), AxleConfig.Axles lists "
                               f"{len(veh.axles)}", source=str(veh.path), field="AxleConfig")
    if not mis.trailer_axle_shares:
        raise HatsimInputError(f"mission {mission_name} of class {seg.hdv_class} has no "
                               "trailer", source=str(tables.segment.path))
    t_inertia, _, _ = decl.wheel_data(tables, decl.TRAILER_TYRE)
    for s in mis.trailer_axle_shares:
        axles.append(decl.AxleTyres(s, decl.TRAILER_RRC_ISO, decl.TRAILER_FZ_ISO_N,
                                    decl.TRAILER_TWIN_TYRES, decl.TRAILER_TYRE, t_inertia))
    rrc_each = tuple(decl.axle_rrc(a, total) for a in axles)
    rrc = decl.total_rrc(axles, total)
    r_dyn = decl.dynamic_radius_m(tables, veh.axles[1].tyre, veh.rim)   # drive axle, §1.4
    r_trailer = decl.dynamic_radius_m(tables, decl.TRAILER_TYRE, veh.rim)
    m_red = decl.reduced_wheel_mass_kg(axles, r_dyn)
    shares = tuple(a.share for a in axles)
    n_tr = len(mis.trailer_axle_shares)
    group_shares = (shares[0], shares[1], float(sum(shares[2:])))
    if rrc_per_axle:
        # Group values such that sum(group share x group rr_a) = RRC: the trailer axles share
        # one tyre and one share, so their group value is one axle's.
        rr_front, rr_drive = rrc_each[0], rrc_each[1]
        rr_trailer = float(sum(s * r for s, r in zip(shares[2:], rrc_each[2:])) / group_shares[2])
    else:
        rr_front = rr_drive = rr_trailer = rrc

    # --- air (notes §1.6)
    a123 = decl.crosswind_parameters(tables, mis.crosswind_set)
    cda_table = decl.crosswind_cda_curve(veh.cda_m2, a123)

    # --- engine (notes §4.2) and auxiliaries (notes §2)
    inertia = decl.engine_inertia_kgm2(eng.displacement_l)
    try:
        ch = decl.engine_characteristics(fld.speed_rpm, fld.full_load_nm, eng.idle_speed_rpm)
    except HatsimInputError as exc:
        raise HatsimInputError(str(exc), source=f"{job_path}: {fld.path}",
                               field=exc.field) from None
    # the fuel map must cover the speeds the engine runs at: idle to n95h (VECTO's shift
    # polygons keep it there); fuel outside it would be read on the map's edge
    lo, hi = float(np.min(fmap.speed_rpm)), float(np.max(fmap.speed_rpm))
    if lo > eng.idle_speed_rpm + 1.0 or hi < ch.n95h_rpm - 1.0:
        raise HatsimInputError(f"the fuel map covers {lo:g}-{hi:g} rpm; it must cover the "
                               f"engine's range from idle {eng.idle_speed_rpm:g} rpm to n95h "
                               f"{ch.n95h_rpm:.0f} rpm", source=f"{job_path}: {fmap.path}",
                               field="engine speed [rpm]")
    aux_w: dict[str, float] = {}
    seen = set()
    for a in job.aux:
        kind = decl.AUX_TYPES.get(decl.norm_key(a.type))
        try:
            aux_w[a.id] = decl.aux_power_w(tables, a.type, a.technology, mission_name,
                                           seg.hdv_class, list(a.tech_list))
        except HatsimInputError as exc:
            raise HatsimInputError(f"auxiliary {a.id!r}: {exc}", source=src, field="Aux") from None
        seen.add(kind)
    missing = [v for v in decl.AUX_TYPES.values() if v not in seen]
    if missing:
        raise HatsimInputError(f"declaration mode needs all five auxiliaries; missing "
                               f"{', '.join(missing)}", source=src, field="Aux")
    aux_total = float(sum(aux_w.values()))

    # --- WHTC (notes §5.2): intended, and as released (last mission of the segment)
    w = decl.whtc_weights(tables, mission_name)
    cf = decl.whtc_factor(w, eng.whtc_urban, eng.whtc_rural, eng.whtc_motorway)
    w_last = decl.whtc_weights(tables, seg.mission_names[-1])
    cf_rel = decl.whtc_factor_as_released(w_last, eng.whtc_urban, eng.whtc_rural,
                                          eng.whtc_motorway)

    # --- the Truck
    geo = generic_40t()
    tyre = dict(rr_b=0.0, rolling_radius_m=r_dyn)
    effective_shift_spacing = (decl.AMT_TRACTION_INTERRUPTION_S * 2
                               + decl.MIN_TIME_BETWEEN_SHIFTS_S)          # notes §4.6
    data = dict(
        name=f"VECTO {job_path.stem} {mission_name} {loading_name}",
        tractor=dict(geo.tractor.model_dump(), mass_kg=veh.curb_mass_kg),
        trailer=dict(geo.trailer.model_dump(), mass_kg=mis.mass_extra_kg + lk, payload_kg=lk,
                     axles=n_tr),
        aero=dict(cd=veh.cda_m2 / geo.aero.frontal_area_m2,
                  frontal_area_m2=geo.aero.frontal_area_m2, air_density_kg_m3=AIR_DENSITY_KG_M3,
                  cda_table=cda_table,
                  centre_of_pressure_height_m=geo.aero.centre_of_pressure_height_m),
        tyres_front=dict(geo.tyres_front.model_dump(), **tyre, rr_a=rr_front,
                         wheels=axles[0].tyres, wheel_inertia_kgm2=axles[0].inertia_kgm2),
        tyres_drive=dict(geo.tyres_drive.model_dump(), **tyre, rr_a=rr_drive,
                         wheels=axles[1].tyres, wheel_inertia_kgm2=axles[1].inertia_kgm2),
        tyres_trailer=dict(geo.tyres_trailer.model_dump(), **tyre, rr_a=rr_trailer,
                           wheels=sum(a.tyres for a in axles[2:]),
                           wheel_inertia_kgm2=t_inertia),
        driveline=dict(
            gears=[dict(ratio=g.ratio, loss_map=m.as_rows())
                   for g, m in zip(gbx.gears, gear_maps)],
            axle_ratio=gbx.axle.ratio, axle_loss_map=axle_map.as_rows(),
            shift_interruption_s=decl.AMT_TRACTION_INTERRUPTION_S,
            min_shift_interval_s=effective_shift_spacing,
            torque_reserve=decl.TORQUE_RESERVE, start_gear=0,
            # VECTO 3.0.1 reads the retarder ratio but does not apply it (notes §4.4)
            retarder=None if retarder is None else dict(
                position=decl.norm_key(retarder.type), ratio=1.0,
                loss=list(zip(retarder.loss_map.speed_rpm.tolist(),
                              retarder.loss_map.loss_torque_nm.tolist())))),
        engine=dict(
            name=eng.model_name or job_path.stem, displacement_l=eng.displacement_l,
            idle_speed_rpm=eng.idle_speed_rpm, max_speed_rpm=float(fld.speed_rpm[-1]),
            inertia_kgm2=inertia,
            full_load=list(zip(fld.speed_rpm.tolist(), fld.full_load_nm.tolist())),
            drag=list(zip(fld.speed_rpm.tolist(), fld.drag_nm.tolist())),
            fuel_map=fmap.as_rows(), whtc_urban=eng.whtc_urban, whtc_rural=eng.whtc_rural,
            whtc_motorway=eng.whtc_motorway, aux_power_w=aux_total,
            pt1_time_constant=decl.pt1_table(tables)),
        eaxle=dict(geo.eaxle.model_dump(), enabled=False),
        gravity_mps2=GRAVITY_MPS2,
        rotating_mass_kg=m_red,
    )
    truck = build(Truck, data, source=src)

    vacc = _wrap(job_path, read_vacc,
                 _exists(job_path, tables.root / "VACC" / seg.vacc_file, "segment .vacc file"))
    cycle_name = cycle.path.name if cycle is not None and cycle.path is not None else None
    return VectoJob(
        truck=truck, mission=mission_name, loading=loading_name, loading_kg=lk,
        total_mass_kg=total, curb_mass_kg=veh.curb_mass_kg, trailer_mass_kg=mis.mass_extra_kg,
        hdv_class=seg.hdv_class, route=cycle.route if cycle is not None else None, cycle=cycle,
        accel_table=vacc,
        whtc_factor=cf, whtc_factor_as_released=cf_rel, whtc_weights=w,
        fuel_density_kg_per_l=FUEL_DENSITY_KG_PER_L, co2_per_kg_fuel=CO2_PER_KG_FUEL,
        aux_power_w=aux_total, aux_breakdown_w=aux_w,
        air_density=AIR_DENSITY_KG_M3, gravity_mps2=GRAVITY_MPS2,
        rrc_total=rrc, rrc_axles=rrc_each, axle_load_shares=shares,
        group_load_shares=group_shares, reduced_wheel_mass_kg=m_red, dynamic_radius_m=r_dyn,
        trailer_tyre_radius_m=r_trailer, cda_m2=veh.cda_m2, cda_table=cda_table,
        engine_inertia_kgm2=inertia, engine_characteristics=ch,
        pt1_table=truck.engine.pt1_time_constant,
        retarder=retarder, gearbox_type=gbx.gearbox_type,
        shift_interruption_s=decl.AMT_TRACTION_INTERRUPTION_S,
        min_time_between_shifts_s=decl.MIN_TIME_BETWEEN_SHIFTS_S,
        torque_reserve=decl.TORQUE_RESERVE, start_torque_reserve=decl.START_TORQUE_RESERVE,
        start_speed_mps=decl.START_SPEED_MPS,
        start_acceleration_mps2=decl.START_ACCELERATION_MPS2,
        lac_enabled=True, lac_deceleration_mps2=decl.LAC_DECELERATION_MPS2,
        lac_min_speed_mps=decl.LAC_MIN_SPEED_KMH / KMH_PER_MPS,
        overspeed_mps=decl.OVERSPEED_KMH / KMH_PER_MPS, overspeed_mode=job.overspeed_mode,
        vsum_key=VsumKey(input_file=job_path.name, cycle=cycle_name,
                         mass_kg=veh.curb_mass_kg + mis.mass_extra_kg, loading_kg=lk,
                         loading=loading_name),
        job_path=job_path, saved_in_declaration_mode=job.declaration_mode,
        notes=_job_notes(job) + load_notes,
        files={"vehicle": veh.path, "engine": eng.path, "gearbox": gbx.path,
               "full_load": fld.path, "fuel_map": fmap.path, "axle_loss_map": axle_map.path,
               "vacc": vacc.path, **({"cycle": cycle.path} if cycle is not None else {})},
    )


def _job_notes(job: JobFile) -> tuple[str, ...]:
    if job.declaration_mode:
        return ()
    return (f"{job.path.name} was saved in engineering mode (SavedInDeclMode = false); hatsim "
            "runs it in declaration mode: masses, loadings, auxiliaries, the .vacc and the "
            "driver settings come from the declaration tables and VECTO's declaration rules, "
            "not from the job's Loading, VACC, LAC, OverSpeedEcoRoll or auxiliary files",)


def _split_camel(name: str) -> list[str]:
    return re.findall(r"[A-Z][a-z]*|[a-z]+|\d+", name) or [name]


def load_vecto_runs(job_path: str | Path, declaration_dir: str | Path,
                    cycles: dict[str, str | Path] | None = None, **kwargs) -> list[VectoJob]:
    """All runs VECTO makes of a declaration job: each mission of the segment (enum order)
    with empty, reference and full loading (notes §1.1). ``cycles`` maps mission names to
    ``.vdri`` paths."""
    job_path = Path(job_path)
    tables = decl.DeclarationTables.read(declaration_dir)
    veh = _wrap(job_path, read_vveh, _exists(job_path, read_job(job_path).vehicle_file,
                                             "VehicleFile"))
    seg = decl.find_segment(tables, veh.category, veh.axle_configuration, veh.gvw_kg)
    cycles = {decl.canonical_mission(k) or k: v for k, v in (cycles or {}).items()}
    return [load_vecto_job(job_path, declaration_dir, m, ld, cycle_path=cycles.get(m), **kwargs)
            for m in seg.mission_names for ld in LOADINGS]
