"""Readers for VECTO's component files: one file each, returned as plain data.

Reads (formats in ``shared/data/vecto/formats/``):

- ``.vfld`` (full-load and drag curve), ``.vmap`` (fuel map), ``.vtlm`` (transmission loss
  map), ``.vrlm`` (retarder loss map), ``.vacc`` (driver acceleration limits): VECTO CSV, read
  with the rules of :mod:`hatsim.io.vecto.csvfile`. Columns are taken by position, as VECTO
  does, because the headers vary (the ``.vfld`` one is not VECTO's, the ``.vacc`` one has a
  broken character).
- ``.vecto`` (job), ``.vveh`` (vehicle), ``.veng`` (engine), ``.vgbx`` (gearbox): JSON (UTF-8,
  with or without a byte-order mark) with a ``Header`` (its ``FileVersion`` checked) and a
  ``Body``. Paths in a file are relative to that file's folder; ``<NOFILE>`` means none.

Each reader returns a frozen dataclass of numbers, numpy arrays and paths in SI or the file's
named units; nothing here builds a hatsim model (:mod:`hatsim.io.vecto.job` does).
:func:`write_job_variant` writes a copy of a job with fields of its vehicle file changed.
Every error is a :class:`HatsimInputError` naming the file, the field (or line and column),
the value and what is allowed.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hatsim.errors import HatsimInputError, is_number
from hatsim.io.vecto.csvfile import read_text, read_vecto_csv
from hatsim.io.vecto.declaration import norm_key
from hatsim.physics.loads import KMH_PER_MPS

__all__ = [
    "NOFILE", "SUPPORTED_FILE_VERSIONS", "AccelerationLimits", "AuxEntry", "EngineFile",
    "FuelMap", "FullLoadCurve", "GearEntry", "GearboxFile", "JobFile", "JobFiles", "LossMap",
    "RetarderLossMap", "VehicleAxle", "VehicleFile", "read_job", "read_job_files",
    "read_referenced", "read_vacc", "read_veng", "read_vfld", "read_vgbx", "read_vmap",
    "read_vrlm", "read_vtlm", "read_vveh", "write_job_variant",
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
# Helpers
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Csv:
    """The numeric columns of a component CSV file."""

    path: Path
    data: np.ndarray
    """The values [file's units], shape (rows, columns)."""
    lines: np.ndarray
    """The file's line number of each row (1-based)."""


def _read_csv(path: Path, ncols: int, names: tuple[str, ...], *, min_rows: int = 1,
              optional: int = 0) -> _Csv:
    """Read the first ``ncols`` columns of a component CSV file by position, as numbers.

    Parameters
    ----------
    path : path of the file
    ncols : int
        The columns every row must have.
    names : tuple of str
        What the columns hold, with units, for messages (the file's own header may name them
        otherwise).
    min_rows : int
        The fewest data rows the file may have.
    optional : int
        Up to this many further columns are read where the header has them; columns beyond
        are ignored.
    """
    path = Path(path)
    table = read_vecto_csv(path, header_hint=", ".join(names))
    if table.header:
        ncols = min(max(ncols, len(table.header)), ncols + optional)
    data = table.floats(range(ncols), names[:ncols],
                        [f"{j + 1} ({names[j]})" for j in range(ncols)])
    if table.header and len(table.header) < ncols:
        raise HatsimInputError(f"header has {len(table.header)} columns, expected at least "
                               f"{ncols} ({', '.join(names)})", source=str(path))
    if len(table) < min_rows:
        raise HatsimInputError(f"needs at least {min_rows} data rows, found {len(table)}",
                               source=str(path))
    return _Csv(path, data, table.line_numbers)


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
    text = read_text(path)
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


def _ignored_refs(base: Path, fields) -> tuple[tuple[str, Path], ...]:
    """The (field, resolved path) of file references that are strings and not <NOFILE>."""
    out = []
    for name, value in fields:
        p = _ref(base, value) if isinstance(value, str) else None
        if p is not None:
            out.append((name, p))
    return tuple(out)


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
    """Engine full-load and drag curves (``.vfld``), one point per row."""

    speed_rpm: np.ndarray
    """Engine speed, increasing [rpm]."""
    full_load_nm: np.ndarray
    """Full-load torque, >= 0 [N m]."""
    drag_nm: np.ndarray
    """Drag (motoring) torque, <= 0 [N m]."""
    pt1_s: np.ndarray | None
    """The file's 4th column, PT1 time constants [s]; VECTO's declaration mode ignores it
    (uses PT1.csv)."""
    path: Path | None = None


def read_vfld(path: str | Path) -> FullLoadCurve:
    """Read a full-load and drag curve.

    Columns by position: engine speed [rpm], full-load torque [N m], drag torque [N m] and,
    where the header has a 4th column, PT1 [s]; at least 2 rows.

    Parameters
    ----------
    path : path of the ``.vfld``

    Returns
    -------
    FullLoadCurve

    Raises
    ------
    HatsimInputError
        The file breaks the VECTO CSV rules, or the speed does not increase or is negative,
        the full load is negative or nowhere positive, or the drag is positive.
    """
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
    """Engine speed [rpm]."""
    torque_nm: np.ndarray
    """Engine torque [N m]."""
    fuel_g_per_h: np.ndarray
    """Fuel flow, >= 0 [g/h]."""
    path: Path | None = None

    def as_rows(self) -> list[tuple[float, float, float]]:
        """Rows (speed [rpm], torque [N m], fuel [g/h]) for
        :attr:`hatsim.vehicle.Engine.fuel_map`."""
        return [(float(a), float(b), float(c))
                for a, b, c in zip(self.speed_rpm, self.torque_nm, self.fuel_g_per_h)]


def read_vmap(path: str | Path) -> FuelMap:
    """Read a fuel map.

    Columns by position: engine speed [rpm], torque [N m], fuel flow [g/h]; at least 4 rows.

    Parameters
    ----------
    path : path of the ``.vmap``

    Returns
    -------
    FuelMap

    Raises
    ------
    HatsimInputError
        The file breaks the VECTO CSV rules, a fuel flow is negative, a point is given twice,
        or all points lie on one line (VECTO triangulates the map).
    """
    path = Path(path)
    names = ("engine speed [rpm]", "torque [Nm]", "fuel consumption [g/h]")
    c = _read_csv(path, 3, names, min_rows=4)
    _non_negative(c, 2, names[2], "")
    _scattered_points(c, names)
    return FuelMap(c.data[:, 0].copy(), c.data[:, 1].copy(), c.data[:, 2].copy(), path)


@dataclass(frozen=True)
class LossMap:
    """Transmission loss map (``.vtlm``), on the engine side: scattered points."""

    input_speed_rpm: np.ndarray
    """Input speed n_in [rpm]."""
    input_torque_nm: np.ndarray
    """Input torque T_in [N m]."""
    loss_torque_nm: np.ndarray
    """Torque loss T_loss, >= 0 [N m]."""
    path: Path | None = None

    def as_rows(self) -> list[tuple[float, float, float]]:
        """Rows (n_in [rpm], T_in [N m], T_loss [N m]) for :attr:`hatsim.vehicle.Gear.loss_map`."""
        return [(float(a), float(b), float(c)) for a, b, c in
                zip(self.input_speed_rpm, self.input_torque_nm, self.loss_torque_nm)]


def read_vtlm(path: str | Path) -> LossMap:
    """Read a transmission loss map.

    Columns by position: input speed [rpm], input torque [N m], torque loss [N m] (a 4th,
    efficiency column is ignored); at least 4 rows.

    Parameters
    ----------
    path : path of the ``.vtlm``

    Returns
    -------
    LossMap

    Raises
    ------
    HatsimInputError
        The file breaks the VECTO CSV rules, a loss is negative or above the map's largest
        input torque, a point is given twice, or all points lie on one line.
    """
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
    """Retarder speed, increasing [rpm]."""
    loss_torque_nm: np.ndarray
    """Drag torque, >= 0 [N m]."""
    path: Path | None = None


def read_vrlm(path: str | Path) -> RetarderLossMap:
    """Read a retarder loss map.

    Columns by position: retarder speed [rpm], loss torque [N m]; at least 2 rows.

    Parameters
    ----------
    path : path of the ``.vrlm``

    Returns
    -------
    RetarderLossMap

    Raises
    ------
    HatsimInputError
        The file breaks the VECTO CSV rules, or the speed does not increase or is negative,
        or a loss is negative.
    """
    path = Path(path)
    names = ("retarder speed [rpm]", "loss torque [Nm]")
    c = _read_csv(path, 2, names, min_rows=2)
    _increasing(c, 0, names[0])
    _non_negative(c, 0, names[0], "")
    _non_negative(c, 1, names[1], " (a retarder's drag is a positive loss)")
    return RetarderLossMap(c.data[:, 0].copy(), c.data[:, 1].copy(), path)


@dataclass(frozen=True)
class AccelerationLimits:
    """Driver acceleration limits (``.vacc``) at speeds; hatsim's driver reads them linear in
    speed and constant beyond the ends (:class:`hatsim.params.Driver`)."""

    speed_mps: np.ndarray
    """Vehicle speed, increasing [m/s]."""
    a_max_mps2: np.ndarray
    """Largest acceleration [m/s^2]."""
    a_min_mps2: np.ndarray
    """Largest deceleration, negative [m/s^2]."""
    path: Path | None = None


def read_vacc(path: str | Path) -> AccelerationLimits:
    """Read driver acceleration limits.

    Columns by position: vehicle speed [km/h], largest acceleration [m/s^2], largest
    deceleration [m/s^2] (negative); at least 2 rows. Speeds are returned in m/s.

    Parameters
    ----------
    path : path of the ``.vacc``

    Returns
    -------
    AccelerationLimits

    Raises
    ------
    HatsimInputError
        The file breaks the VECTO CSV rules, or the speed does not increase.
    """
    path = Path(path)
    names = ("vehicle speed [km/h]", "max. acceleration [m/s^2]", "max. deceleration [m/s^2]")
    c = _read_csv(path, 3, names, min_rows=2)
    _increasing(c, 0, names[0])
    return AccelerationLimits(c.data[:, 0] / KMH_PER_MPS, c.data[:, 1].copy(),
                              c.data[:, 2].copy(), path)


# --------------------------------------------------------------------------------------------
# JSON component files
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class AuxEntry:
    """An auxiliary of a job (``Aux`` entry)."""

    id: str
    """The job's ID (``FAN``, ``STP``, ...)."""
    type: str
    """``Fan``, ``Steering pump``, ``HVAC``, ``Electric System`` or ``Pneumatic System``."""
    technology: str
    tech_list: tuple[str, ...] = ()
    """Technologies of the electric system (``TechList``)."""


@dataclass(frozen=True)
class JobFile:
    """A ``.vecto`` job: component file paths (resolved) and driver settings."""

    path: Path
    vehicle_file: Path
    engine_file: Path
    gearbox_file: Path
    cycles: tuple[str, ...]
    """The job's ``Cycles`` entries as written (declaration mode ignores them)."""
    aux: tuple[AuxEntry, ...]
    declaration_mode: bool
    """``SavedInDeclMode``."""
    engine_only_mode: bool
    vacc_file: Path | None
    start_stop_enabled: bool
    lac_enabled: bool
    overspeed_mode: str
    """``OverSpeedEcoRoll.Mode``."""
    ignored_files: tuple[tuple[str, Path], ...] = ()
    """(field, path) of the file references declaration mode does not read (their files
    are never opened; ``load_vecto_job`` notes those that do not exist)."""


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
    """Copy a job's folder with fields of its ``.vveh`` Body changed.

    The same truck with, say, another retarder or other tyres, for a sensitivity study or a
    comparison with a published variant of the job. Only the files directly in the job's
    folder are copied; the job must name its vehicle file inside that folder. The change is
    checked in full, and the changed vehicle file read back, before anything is written.

    Parameters
    ----------
    job_path : path of the ``.vecto`` job
    dest_dir : path
        The folder to write the copy to (created if needed; not the job's own folder).
    vehicle : dict, optional
        Merged into the ``.vveh`` Body: objects key by key (every key must exist, e.g.
        ``{"Retarder": {"Type": "Secondary"}}``), lists of objects entry by entry
        (``{"AxleConfig": {"Axles": [{"RRCISO": 0.00555}, {"RRCISO": 0.00628}]}}``).

    Returns
    -------
    Path
        The copied job.
    """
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
    """Read a ``.vecto`` job file (FileVersion 2 or 3).

    Parameters
    ----------
    path : path of the ``.vecto``

    Returns
    -------
    JobFile
        Component paths resolved relative to the job's folder (their existence is checked
        when they are read, :func:`read_job_files`).

    Raises
    ------
    HatsimInputError
        Not valid JSON, an unsupported FileVersion, a missing or mistyped field, or a
        component file given as ``<NOFILE>``.
    """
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
        ignored_files=_ignored_refs(path, [("VACC", b.get("VACC"))] + [
            (f"Aux[{k}].Path", a.get("Path")) for k, a in enumerate(b.get("Aux") or [])]),
    )


@dataclass(frozen=True)
class VehicleAxle:
    """One truck axle of a ``.vveh`` (``AxleConfig.Axles`` entry)."""

    tyre: str
    """Tyre size (``Wheels``), a row of Wheels.csv."""
    twin_tyres: bool
    rrc_iso: float
    """Rolling resistance coefficient at the ISO load [-]."""
    fz_iso_n: float
    """The tyre's ISO load [N]."""
    inertia_kgm2: float
    """The file's value [kg m^2]; declaration mode takes Wheels.csv instead."""


@dataclass(frozen=True)
class VehicleFile:
    """A ``.vveh`` vehicle file."""

    path: Path
    category: str
    """``VehCat`` (``Tractor``, ...)."""
    curb_mass_kg: float
    gvw_kg: float
    """``MassMax`` [kg] (the file gives t)."""
    cda_m2: float
    rdyn_m: float
    """The file's value [m]; declaration mode recomputes it from Wheels.csv and Rims.csv."""
    rim: str
    retarder_type: str
    """``None``, ``Primary`` or ``Secondary``."""
    retarder_ratio: float
    retarder_file: Path | None
    axle_configuration: str
    """``AxleConfig.Type`` (``4x2``, ...)."""
    axles: tuple[VehicleAxle, ...]
    ignored_files: tuple[tuple[str, Path], ...] = ()
    """(field, path) of the file references declaration mode does not read (their files
    are never opened; ``load_vecto_job`` notes those that do not exist)."""


def read_vveh(path: str | Path) -> VehicleFile:
    """Read a ``.vveh`` vehicle file (FileVersion 7 or 8).

    Parameters
    ----------
    path : path of the ``.vveh``

    Returns
    -------
    VehicleFile

    Raises
    ------
    HatsimInputError
        Not valid JSON, an unsupported FileVersion, a missing or mistyped field, or a number
        outside its range (CurbWeight (0, 1e5] kg, MassMax (0, 100] t, CdA (0, 30] m^2,
        rdyn [0, 2000] mm, Retarder.Ratio (0, 10], RRCISO (0, 0.05], FzISO (0, 2e5] N,
        Inertia [0, 1000] kg m^2).
    """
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
        axles=tuple(axles),
        ignored_files=_ignored_refs(path, [("CdCorrFile", b.get("CdCorrFile"))] + (
            [("Retarder.File", (b.get("Retarder") or {}).get("File"))]
            if norm_key(ret_type) in ("none", "") else [])))


@dataclass(frozen=True)
class EngineFile:
    """A ``.veng`` engine file."""

    path: Path
    model_name: str
    displacement_l: float
    """Displacement [l] (the file gives cm^3)."""
    idle_speed_rpm: float
    inertia_kgm2: float
    """The file's value [kg m^2]; declaration mode recomputes it from the displacement."""
    full_load_file: Path
    fuel_map_file: Path
    whtc_urban: float
    """WHTC correction factor of the urban part [-]."""
    whtc_rural: float
    whtc_motorway: float


def read_veng(path: str | Path) -> EngineFile:
    """Read a ``.veng`` engine file (FileVersion 3 or 4).

    Parameters
    ----------
    path : path of the ``.veng``

    Returns
    -------
    EngineFile

    Raises
    ------
    HatsimInputError
        Not valid JSON, an unsupported FileVersion, a missing or mistyped field, a number
        outside its range (Displacement (0, 1e5] cm^3, IdlingSpeed (0, 3000] rpm, Inertia
        [0, 100] kg m^2), or the full-load curve or fuel map given as ``<NOFILE>``.
    """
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
    """A ``Gears`` entry of a ``.vgbx``."""

    ratio: float
    """Speed ratio, input over output [-]."""
    loss_map_file: Path


@dataclass(frozen=True)
class GearboxFile:
    """A ``.vgbx`` gearbox file."""

    path: Path
    model_name: str
    gearbox_type: str
    axle: GearEntry
    """The first ``Gears`` entry is the axle gear."""
    gears: tuple[GearEntry, ...]
    """Gears 1..n."""
    traction_interruption_s: float
    torque_reserve: float
    """``TqReserve`` as a fraction [-] (the file gives %)."""
    shift_time_s: float
    torque_converter: bool
    ignored_files: tuple[tuple[str, Path], ...] = ()
    """(field, path) of the file references declaration mode does not read (their files
    are never opened; ``load_vecto_job`` notes those that do not exist)."""


def read_vgbx(path: str | Path) -> GearboxFile:
    """Read a ``.vgbx`` gearbox file (FileVersion 5 or 6).

    The first ``Gears`` entry is the axle gear; ratios and loss maps of gears 1..n follow.

    Parameters
    ----------
    path : path of the ``.vgbx``

    Returns
    -------
    GearboxFile

    Raises
    ------
    HatsimInputError
        Not valid JSON, an unsupported FileVersion, a missing or mistyped field, fewer than
        two ``Gears`` entries, a ratio outside (0, 100], a loss map given as ``<NOFILE>``,
        or TracInt [0, 10] s, TqReserve [0, 100] %, ShiftTime [0, 60] s out of range.
    """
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
        torque_converter=_get(b, "TorqueConverter.Enabled", path, bool, default=False),
        ignored_files=_ignored_refs(path, [("TorqueConverter.File",
                                            (b.get("TorqueConverter") or {}).get("File"))]))


# --------------------------------------------------------------------------------------------
# A job and the files it references
# --------------------------------------------------------------------------------------------

def read_referenced(job_path: str | Path, reader, path: Path | None, what: str,
                    via: Path | None = None):
    """Read a file a job refers to; errors name the job first.

    Parameters
    ----------
    job_path : path of the ``.vecto`` job
    reader : callable
        The reader for the file (:func:`read_vfld`, ...).
    path : Path or None
        The referenced file (None for ``<NOFILE>``).
    what : str
        The field that names the file (``"FullLoadCurve"``, ``"Gears[3].LossMap"``).
    via : Path, optional
        The file holding that field when it is not the job (the ``.veng``, ``.vgbx``, ...).

    Returns
    -------
    What ``reader`` returns.

    Raises
    ------
    HatsimInputError
        The file is missing (naming the job, the field and the path), or the reader refuses
        it (its message, prefixed by the job).
    """
    job_path = Path(job_path)
    if path is None or not path.is_file():
        by = f" (referenced by {via.name})" if via is not None and via != job_path else ""
        raise HatsimInputError(f"{what} file {str(path)!r}{by} not found", source=str(job_path),
                               field=what)
    try:
        return reader(path)
    except HatsimInputError as exc:
        if exc.source and exc.source != str(job_path):
            raise HatsimInputError(f"{exc}", source=f"{job_path}", field=exc.field) from None
        raise


@dataclass(frozen=True)
class JobFiles:
    """A job's component files, each as its reader returns it."""

    job: JobFile
    vehicle: VehicleFile
    engine: EngineFile
    gearbox: GearboxFile
    full_load: FullLoadCurve
    fuel_map: FuelMap
    axle_loss_map: LossMap
    gear_loss_maps: tuple[LossMap, ...]
    """One per gear, 1..n (a file shared by several gears is read once)."""
    retarder_loss_map: RetarderLossMap | None
    """The ``.vrlm`` of a ``Primary`` or ``Secondary`` retarder; None without a retarder."""


def read_job_files(job: JobFile) -> JobFiles:
    """Read every component file a job refers to.

    Parameters
    ----------
    job : JobFile
        The job, from :func:`read_job`.

    Returns
    -------
    JobFiles

    Raises
    ------
    HatsimInputError
        A file is missing or refused (see :func:`read_referenced`), or the vehicle's
        ``Retarder.Type`` is not None, Primary or Secondary.
    """
    jp = job.path
    veh = read_referenced(jp, read_vveh, job.vehicle_file, "VehicleFile")
    eng = read_referenced(jp, read_veng, job.engine_file, "EngineFile")
    gbx = read_referenced(jp, read_vgbx, job.gearbox_file, "GearboxFile")
    fld = read_referenced(jp, read_vfld, eng.full_load_file, "FullLoadCurve", eng.path)
    fmap = read_referenced(jp, read_vmap, eng.fuel_map_file, "FuelMap", eng.path)
    axle_map = read_referenced(jp, read_vtlm, gbx.axle.loss_map_file, "Gears[0].LossMap",
                               gbx.path)
    cache: dict[Path, LossMap] = {}
    for k, g in enumerate(gbx.gears, start=1):
        if g.loss_map_file not in cache:
            cache[g.loss_map_file] = read_referenced(jp, read_vtlm, g.loss_map_file,
                                                     f"Gears[{k}].LossMap", gbx.path)
    kind = norm_key(veh.retarder_type)
    vrlm = None
    if kind not in ("none", ""):
        if kind not in ("primary", "secondary"):
            raise HatsimInputError(f"Retarder.Type {veh.retarder_type!r} unknown (None, "
                                   f"Primary, Secondary)", source=str(veh.path))
        vrlm = read_referenced(jp, read_vrlm, veh.retarder_file, "Retarder.File", veh.path)
    return JobFiles(job, veh, eng, gbx, fld, fmap, axle_map,
                    tuple(cache[g.loss_map_file] for g in gbx.gears), vrlm)
