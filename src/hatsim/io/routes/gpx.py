"""Routes from GPX files (GPS tracks), read with gpxpy.

- The points are the track points of every track and segment in file order (a file with no
  track points is read from its route points ``<rtept>``). Every point needs ``<ele>``.
- The distance is the geodesic between consecutive points on the WGS84 ellipsoid (pyproj,
  :func:`~hatsim.io.routes.common.geodesic_distance_m`), from 0 at the first point. Points at
  the position of the point before (a truck standing while the receiver logs) are merged into
  one, at their mean elevation.
- GPS elevation is noisy (a consumer receiver's vertical error is several metres, and a 1 m
  jump over a 5 m step reads as a 20 % grade), so the elevation is resampled to a uniform
  step (``step_m``, default :data:`GPX_STEP_M`) and smoothed with a Gaussian kernel of
  standard deviation ``smoothing_m`` (default :data:`GPX_SMOOTHING_M`) before the grade is
  taken (:func:`hatsim.road.resample_profile`); ``docs/routes.md`` shows how the default was
  chosen.
- A speed limit per point is read where a point's ``<extensions>`` holds an element named
  ``speed_limit_kmh`` or ``maxspeed`` (OpenStreetMap's tag, km/h), in any namespace and at
  any depth; it holds from that point until the next point that has one. A file without any
  has no speed limit (the driver's cruise speed governs).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.io.routes.common import check_elevation, geodesic_distance_m, route_from_points
from hatsim.road import Route

__all__ = ["GPX_SMOOTHING_M", "GPX_SPEED_LIMIT_TAGS", "GPX_STEP_M", "GpxRoute", "read_gpx_route"]

GPX_SMOOTHING_M = 100.0
"""Default standard deviation of the elevation's Gaussian smoothing for GPX routes [m]."""
GPX_STEP_M = 10.0
"""Default resampling step for GPX routes [m]."""
GPX_SPEED_LIMIT_TAGS = ("speed_limit_kmh", "maxspeed")
"""Extension elements read as a point's speed limit [km/h]."""


@dataclass(frozen=True)
class GpxRoute:
    """A GPX route as read: the points (merged where they repeat a position) and the Route a
    run uses."""

    distance_m: np.ndarray
    """Geodesic distance of each point from the first [m]."""
    elevation_m: np.ndarray
    """Elevation of each point as recorded [m]."""
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    route: Route
    smoothing_m: float
    step_m: float
    path: Path


def _speed_limit(point) -> float:
    for ext in point.extensions or ():
        for el in ext.iter():
            tag = el.tag.rsplit("}", 1)[-1].lower() if isinstance(el.tag, str) else ""
            if tag in GPX_SPEED_LIMIT_TAGS:
                try:
                    return float((el.text or "").strip())
                except ValueError:
                    return float("nan")
    return float("inf")


def read_gpx_route(path: str | Path, *, smoothing_m: float | None = None,
                   step_m: float | None = None) -> GpxRoute:
    """Read a GPX track as a route (the rules in the module's text).

    Parameters
    ----------
    path : path of the ``.gpx``
    smoothing_m : float, optional
        Standard deviation of the elevation's Gaussian smoothing, [0, 5000] m; default
        :data:`GPX_SMOOTHING_M`.
    step_m : float, optional
        Uniform resampling step, (0, 1000] m; default :data:`GPX_STEP_M`.

    Returns
    -------
    GpxRoute

    Raises
    ------
    HatsimInputError
        One line naming the file and the point (``track point 12 (47.1, 11.2)``): an empty
        file, a file that is not text or not GPX, no points or one point, a point without
        elevation or with a coordinate out of range, a track that never moves, a grade beyond
        30 % after smoothing, a speed limit that is not a number in [1, 150] km/h.
    """
    import gpxpy
    import gpxpy.gpx

    from hatsim.io.vecto.csvfile import read_text

    path = Path(path)
    src = str(path)
    smoothing_m = GPX_SMOOTHING_M if smoothing_m is None else smoothing_m
    step_m = GPX_STEP_M if step_m is None else step_m
    text = read_text(path)
    if not text.strip():
        raise HatsimInputError("empty file (a GPX route needs <trk> points with <ele>)",
                               source=src)
    try:
        gpx = gpxpy.parse(text)
    except Exception as exc:  # gpxpy's and the XML parser's many errors: one line
        msg = " ".join(str(exc).split()) or exc.__class__.__name__
        raise HatsimInputError(f"not a GPX file: {msg}", source=src) from None
    points = [p for t in gpx.tracks for seg in t.segments for p in seg.points]
    kind = "track point"
    if not points:
        points = [p for r in gpx.routes for p in r.points]
        kind = "route point"
    if not points:
        raise HatsimInputError("no track points (<trkpt>) or route points (<rtept>)", source=src)
    if len(points) < 2:
        raise HatsimInputError(f"only one {kind}: a route needs at least 2", source=src)
    lat = np.array([p.latitude for p in points], float)
    lon = np.array([p.longitude for p in points], float)
    ele = np.array([np.nan if p.elevation is None else p.elevation for p in points], float)
    vl_kmh = np.array([_speed_limit(p) for p in points], float)

    def where(i: int) -> str:
        return f"{kind} {i + 1} ({lat[i]:.6g}, {lon[i]:.6g})"

    bad = np.flatnonzero(~(np.abs(lat) <= 90) | ~(np.abs(lon) <= 180))
    if bad.size:
        i = int(bad[0])
        raise HatsimInputError(f"{kind} {i + 1}: lat {lat[i]!r}, lon {lon[i]!r} outside the "
                               "allowed range [-90, 90], [-180, 180] deg", source=src,
                               field="lat")
    missing = np.flatnonzero(~np.isfinite(ele))
    if missing.size == ele.size:
        raise HatsimInputError(f"no elevation: none of the {ele.size} {kind}s has <ele> (hatsim "
                               "needs the elevation; add it with a DEM tool, or give the route "
                               "as CSV with grades)", source=src, field="ele")
    if missing.size:
        i = int(missing[0])
        raise HatsimInputError(f"{where(i)}: no elevation (<ele> missing or not a number; "
                               f"{missing.size} of {ele.size} points lack it)", source=src,
                               field="ele")
    check_elevation(ele, path, where, "ele")
    has_limit = np.isfinite(vl_kmh)
    bad = np.flatnonzero(np.isnan(vl_kmh) | (has_limit & ((vl_kmh < 1) | (vl_kmh > 150))))
    if bad.size:
        i = int(bad[0])
        raise HatsimInputError(f"{where(i)}: speed limit {float(vl_kmh[i])!r} km/h is outside the "
                               "allowed range [1, 150] km/h", source=src, field="speed_limit_kmh")
    # a limit holds until the next point that has one
    last = np.maximum.accumulate(np.where(has_limit, np.arange(vl_kmh.size), -1))
    vl_kmh = np.where(last >= 0, vl_kmh[np.maximum(last, 0)], np.inf)

    s_all = geodesic_distance_m(lat, lon)
    s, first, inverse = np.unique(s_all, return_index=True, return_inverse=True)
    if s.size < 2:
        raise HatsimInputError(f"all {ele.size} {kind}s are at one position: the track does not "
                               "move", source=src)
    z = np.bincount(inverse, weights=ele) / np.bincount(inverse)
    kept = np.sort(first)
    route = route_from_points(s, z, path=path, label=lambda i: where(int(kept[i])),
                              speed_limit_mps=vl_kmh[kept] / 3.6, step_m=step_m,
                              smoothing_m=smoothing_m, name=path.stem)
    return GpxRoute(s, z, lat[kept], lon[kept], route, float(smoothing_m), float(step_m), path)
