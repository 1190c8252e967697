"""What the route readers share: the geodesic distance along points, the check of the grade
the run will use, and the limits of a file's values."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.road import MAX_GRADE, Route, grade_from_elevation, resample_profile

__all__ = ["MAX_ELEVATION_M", "MIN_ELEVATION_M", "geodesic_distance_m", "route_from_points"]

MIN_ELEVATION_M = -500.0
"""Lowest elevation a route may have [m] (the Dead Sea shore is at -430 m)."""
MAX_ELEVATION_M = 9000.0
"""Highest elevation a route may have [m]."""


def geodesic_distance_m(latitude_deg, longitude_deg) -> np.ndarray:
    """Distance along a polyline of points on the WGS84 ellipsoid, from the first point [m].

    Each step is the geodesic between consecutive points (Karney's algorithm, as
    ``pyproj.Geod(ellps="WGS84").inv`` computes it: exact to a few nanometres).

    Parameters
    ----------
    latitude_deg, longitude_deg : 1-D arrays
        The points' latitudes and longitudes [deg].
    """
    from pyproj import Geod

    lat = np.asarray(latitude_deg, float)
    lon = np.asarray(longitude_deg, float)
    _, _, step = Geod(ellps="WGS84").inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    return np.concatenate([[0.0], np.cumsum(step)])


def check_elevation(z, path: Path, label: Callable[[int], str], field: str) -> None:
    """Refuse an elevation outside [MIN_ELEVATION_M, MAX_ELEVATION_M], naming the point."""
    bad = np.flatnonzero((z < MIN_ELEVATION_M) | (z > MAX_ELEVATION_M))
    if bad.size:
        i = int(bad[0])
        raise HatsimInputError(f"{label(i)}: elevation {z[i]:g} m is outside the allowed range "
                               f"[{MIN_ELEVATION_M:g}, {MAX_ELEVATION_M:g}] m (a unit in "
                               "feet, or a missing value written as a number?)",
                               source=str(path), field=field)


def route_from_points(distance_m, elevation_m, *, path: Path, label: Callable[[int], str],
                      speed_limit_mps=None, stop_s=None, step_m=None, smoothing_m=0.0,
                      name: str = "route") -> Route:
    """The Route a run uses from a file's points (:func:`hatsim.road.resample_profile`), after
    checking its grade: a slope beyond ``MAX_GRADE`` names the file and the point it starts
    at (``label(i)``, "line 12" or "track point 12"), the slope and the allowed range.

    Parameters
    ----------
    distance_m, elevation_m : 1-D arrays
        The file's points, distances strictly increasing [m].
    path : Path
        The file, for messages.
    label : callable
        Index of a point (from 0) -> how a message names it.
    speed_limit_mps, stop_s, step_m, smoothing_m, name
        As in :func:`hatsim.road.resample_profile`.
    """
    s = np.asarray(distance_m, float)
    try:
        sg, zg, vg, stg = resample_profile(s, elevation_m, speed_limit_mps=speed_limit_mps,
                                           stop_s=stop_s, step_m=step_m,
                                           smoothing_m=smoothing_m, name=name)
    except HatsimInputError as exc:
        raise HatsimInputError(str(exc).removeprefix(f"route {name!r}: "), source=str(path),
                               field=exc.field) from None
    g = grade_from_elevation(sg, zg)[:-1]
    bad = np.flatnonzero(np.abs(g) > MAX_GRADE * (1 + 1e-9))
    if bad.size:
        k = int(bad[0])
        at = sg[k]
        i = int(np.clip(np.searchsorted(s, at + 1e-6, side="right") - 1, 0, s.size - 1))
        how = (f" after smoothing over {smoothing_m:g} m (raise smoothing_m if this is "
               "GPS noise)" if smoothing_m else "")
        raise HatsimInputError(
            f"{label(i)}: the grade from {at:g} m to {sg[k + 1]:g} m is "
            f"{100 * g[k]:.1f} %{how}, outside the allowed range [-{100 * MAX_GRADE:g}, "
            f"{100 * MAX_GRADE:g}] %", source=str(path), field="grade")
    try:
        return Route(sg, zg, speed_limit_mps=vg, stop_s=stg, name=name)
    except HatsimInputError as exc:
        raise HatsimInputError(str(exc), source=str(path), field=exc.field) from None
