"""Route files: CSV (:mod:`~hatsim.io.routes.csvroute`), GPX (:mod:`~hatsim.io.routes.gpx`)
and VECTO ``.vdri`` cycles (:mod:`hatsim.io.vecto.cycle`), behind one entry point.

:func:`read_route_file` picks the reader from ``kind`` or the file's suffix and returns a
:class:`RouteFile`: the :class:`hatsim.road.Route` a run uses (smoothed and resampled where
the reader does so) and the points as the file gave them. Every error is a
:class:`hatsim.errors.HatsimInputError` naming the file, the row or point, the value and the
allowed range. See ``docs/routes.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hatsim.errors import HatsimInputError, is_number
from hatsim.road import Route

__all__ = ["ROUTE_KINDS", "ROUTE_OPTIONS", "RouteFile", "read_route", "read_route_file",
           "route_kind"]

ROUTE_KINDS = {".csv": "csv", ".gpx": "gpx", ".vdri": "vdri"}
"""File suffix -> route kind."""
ROUTE_OPTIONS = {"csv": {"units", "ignore_columns", "step_m", "smoothing_m"},
                 "gpx": {"step_m", "smoothing_m"},
                 "vdri": set()}
"""The options each kind of route file takes (``[route]`` keys besides kind and path)."""


@dataclass(frozen=True)
class RouteFile:
    """A route file as read."""

    route: Route
    """The road a run uses."""
    kind: str
    path: Path
    points_distance_m: np.ndarray
    """The file's own points: distance [m] ..."""
    points_elevation_m: np.ndarray
    """... and elevation [m], before smoothing and resampling."""
    smoothing_m: float
    """Standard deviation of the elevation's smoothing [m] (0: none)."""
    step_m: float | None
    """Resampling step [m] (None: the file's points)."""


def route_kind(path: str | Path, kind: str | None = None) -> str:
    """The kind of a route file: ``kind`` if given, else from the suffix (``ROUTE_KINDS``)."""
    if kind is not None:
        if kind not in ROUTE_OPTIONS:
            raise HatsimInputError(f"kind = {kind!r}: allowed {', '.join(ROUTE_OPTIONS)}",
                                   source=str(path), field="kind")
        return kind
    suffix = Path(path).suffix.lower()
    if suffix not in ROUTE_KINDS:
        raise HatsimInputError(f"cannot tell the route format from the suffix {suffix!r} "
                               f"(known: {', '.join(ROUTE_KINDS)}); give route.kind",
                               source=str(path), field="kind")
    return ROUTE_KINDS[suffix]


def check_path(path) -> Path:
    """A route file's path as given: a string or Path without NUL bytes, naming a file."""
    if not isinstance(path, (str, Path)):
        raise HatsimInputError(f"path = {path!r} must be a file name (a string)", field="path")
    if "\0" in str(path):
        raise HatsimInputError(f"path = {str(path)!r} holds a NUL byte (\\0): not a file name",
                               field="path")
    p = Path(path)
    if p.is_dir():
        raise HatsimInputError("is a folder, not a route file", source=str(p), field="path")
    if not p.is_file():
        raise HatsimInputError("route file not found", source=str(p), field="path")
    return p


def read_route_file(path: str | Path, *, kind: str | None = None, **options) -> RouteFile:
    """Read a route file.

    Parameters
    ----------
    path : path of the file (``.csv``, ``.gpx``, ``.vdri``)
    kind : {"csv", "gpx", "vdri"}, optional
        The format; from the suffix when None.
    **options
        The kind's options (``ROUTE_OPTIONS``): ``step_m``, ``smoothing_m`` (CSV and GPX),
        ``units``, ``ignore_columns`` (CSV).

    Returns
    -------
    RouteFile
    """
    path = check_path(path)
    kind = route_kind(path, kind)
    bad = sorted(set(options) - ROUTE_OPTIONS[kind])
    if bad:
        allowed = ", ".join(sorted(ROUTE_OPTIONS[kind])) or "none"
        raise HatsimInputError(f"{bad[0]}: not an option of a {kind} route (allowed: "
                               f"{allowed})", source=str(path), field=bad[0])
    for key in ("step_m", "smoothing_m"):
        v = options.get(key)
        if v is not None and not is_number(v):
            raise HatsimInputError(f"{key} = {v!r} must be a number [m]", source=str(path),
                                   field=key)
    if kind == "vdri":
        from hatsim.io.vecto import read_cycle

        c = read_cycle(path)
        return RouteFile(c.route, kind, path, c.route.distance_m, c.route.elevation_m, 0.0,
                         None)
    if kind == "gpx":
        from hatsim.io.routes.gpx import read_gpx_route

        g = read_gpx_route(path, **options)
        return RouteFile(g.route, kind, path, g.distance_m, g.elevation_m, g.smoothing_m,
                         g.step_m)
    from hatsim.io.routes.csvroute import read_csv_route

    units = options.get("units")
    if units is not None and not isinstance(units, dict):
        raise HatsimInputError(f"units = {units!r} must be a table (units = {{ distance = "
                               "\"km\" }})", source=str(path), field="units")
    ign = options.get("ignore_columns", ())
    if isinstance(ign, str) or not all(isinstance(c, str) for c in ign):
        raise HatsimInputError(f"ignore_columns = {ign!r} must be a list of column names",
                               source=str(path), field="ignore_columns")
    c = read_csv_route(path, **options)
    return RouteFile(c.route, kind, path, c.distance_m, c.elevation_m,
                     float(options.get("smoothing_m") or 0.0), options.get("step_m"))


def read_route(path: str | Path, *, kind: str | None = None, **options) -> Route:
    """The :class:`Route` of a route file (:func:`read_route_file`)."""
    return read_route_file(path, kind=kind, **options).route
