"""Distance-indexed routes and the paper's road profile (Eqs. 21-22).

A :class:`Route` samples a road at increasing distances: elevation, an optional speed limit and
stops. The elevation is the road's single source: it is linear between samples, and the grade
(dz/ds as a fraction, ``tan`` of the road angle) is its chord slope, holding from the left
sample to the next as in VECTO's distance cycles.
"""

from __future__ import annotations

import math
from dataclasses import KW_ONLY, dataclass, field

import numpy as np

from hatsim.errors import HatsimInputError, is_number

MAX_GRADE = 0.30
"""Largest grade hatsim accepts anywhere (30 %)."""
MAX_SAMPLES = 10_000_000
"""Most samples a generated road may have (10 000 km at 1 m)."""


def grade_from_elevation(distance_m, elevation_m) -> np.ndarray:
    """Grade at each sample of a road, held to the next sample: the chord slope
    (z_{i+1} - z_i) / (s_{i+1} - s_i) [-]; the last sample keeps the slope before it.

    This is the grade a :class:`Route` reports: the elevation is the road's single source and
    the grade, as in VECTO's distance cycles, holds from the left sample.

    Parameters
    ----------
    distance_m : 1-D array
        Strictly increasing distances, at least two [m].
    elevation_m : 1-D array
        Elevation at each distance [m].
    """
    s = np.asarray(distance_m, dtype=float)
    z = np.asarray(elevation_m, dtype=float)
    g = np.diff(z) / np.diff(s)
    return np.concatenate([g, g[-1:]])


def elevation_from_grade(distance_m, grade, z0_m: float = 0.0) -> np.ndarray:
    """Elevation integrated from grades held from each sample, as VECTO builds it:
    z_i = z_{i-1} + (s_i - s_{i-1}) grade_{i-1}, z_0 = ``z0_m`` [m] (the last sample's grade
    only continues the road beyond its end).

    Parameters
    ----------
    distance_m : 1-D array
        Increasing distances [m].
    grade : 1-D array
        Grade from each sample to the next [-].
    z0_m : float
        Elevation of the first sample [m].
    """
    s = np.asarray(distance_m, float)
    g = np.asarray(grade, float)
    if not s.size:
        return s
    return z0_m + np.concatenate([[0.0], np.cumsum(np.diff(s) * g[:-1])])


@dataclass(frozen=True)
class Route:
    """A road sampled at increasing distances; its elevation is the single source of the road.

    Build one from elevations (``Route(distance_m, elevation_m)`` or
    :meth:`from_elevation`) or from grades (:meth:`from_grade`, which integrates the
    elevation as VECTO does). The grade is derived from the elevation
    (:func:`grade_from_elevation`), so the quasi-static model, the driver's look-ahead and
    the time-domain loop all read one road.

    Attributes
    ----------
    distance_m : ndarray
        Sample distances along the road, strictly increasing [m].
    elevation_m : ndarray
        Elevation at each sample, linear between samples [m].
    speed_limit_mps : ndarray
        Speed limit from each sample on [m/s]; ``inf`` where there is none.
    stop_s : ndarray
        Time to stand still at each sample [s]; 0 where the truck does not stop.
    name : str
    grade : ndarray
        Grade dz/ds from each sample to the next (fraction; 0.03 is 3 %) [-], derived.
    """

    distance_m: np.ndarray
    elevation_m: np.ndarray
    _: KW_ONLY
    speed_limit_mps: np.ndarray = field(default=None)
    stop_s: np.ndarray = field(default=None)
    name: str = "route"

    def __post_init__(self):
        src = f"route {self.name!r}"

        def floats(name, value):
            try:
                a = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise HatsimInputError(f"{name} must be numbers", source=src,
                                       field=name) from None
            if a.ndim != 1:
                raise HatsimInputError(f"{name} must be a 1-D array, not of shape {a.shape}",
                                       source=src, field=name)
            return a

        s = floats("distance_m", self.distance_m)
        n = s.size
        if n < 2:
            raise HatsimInputError("needs at least 2 samples", source=src, field="distance_m")

        def arr(name, value, default):
            a = np.full(n, default, dtype=float) if value is None else floats(name, value)
            if a.shape != (n,):
                raise HatsimInputError(f"{name} has {a.size} values for {n} distances",
                                       source=src, field=name)
            return a

        z = arr("elevation_m", self.elevation_m, 0.0)
        vl = arr("speed_limit_mps", self.speed_limit_mps, np.inf)
        st = arr("stop_s", self.stop_s, 0.0)
        if not np.all(np.isfinite(s)) or np.any(np.diff(s) <= 0):
            i = int(np.argmax(~(np.diff(s) > 0))) if n > 1 else 0
            raise HatsimInputError(f"distance_m must be finite and strictly increasing "
                                   f"(sample {i + 1}: {s[min(i + 1, n - 1)]!r})",
                                   source=src, field="distance_m")
        bad = np.flatnonzero(~np.isfinite(z))
        if bad.size:
            raise HatsimInputError(f"elevation_m = {float(z[bad[0]])!r} at {s[bad[0]]:g} m is "
                                   "not a finite number", source=src, field="elevation_m")
        gr = grade_from_elevation(s, z)
        bad = np.flatnonzero(np.abs(gr[:-1]) > MAX_GRADE * (1 + 1e-9))
        if bad.size:
            raise HatsimInputError(f"elevation_m rises {z[bad[0] + 1] - z[bad[0]]:g} m over the "
                                   f"{s[bad[0] + 1] - s[bad[0]]:g} m from {s[bad[0]]:g} m, a slope "
                                   f"of {gr[bad[0]]:.3g}, outside the allowed range "
                                   f"[-{MAX_GRADE:g}, {MAX_GRADE:g}]", source=src,
                                   field="elevation_m")
        bad = np.flatnonzero(np.isnan(vl) | (vl < 0))
        if bad.size:
            raise HatsimInputError(f"speed_limit_mps = {float(vl[bad[0]])!r} at {s[bad[0]]:g} m is "
                                   "outside the allowed range [0, inf]", source=src,
                                   field="speed_limit_mps")
        bad = np.flatnonzero(~np.isfinite(st) | (st < 0))
        if bad.size:
            raise HatsimInputError(f"stop_s = {float(st[bad[0]])!r} at {s[bad[0]]:g} m is outside "
                                   "the allowed range [0, inf)", source=src, field="stop_s")
        for name, a in (("distance_m", s), ("elevation_m", z), ("speed_limit_mps", vl),
                        ("stop_s", st)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        gr.setflags(write=False)
        object.__setattr__(self, "_grade", gr)

    @property
    def grade(self) -> np.ndarray:
        """Grade dz/ds from each sample to the next [-] (:func:`grade_from_elevation`)."""
        return self._grade

    @property
    def length_m(self) -> float:
        return float(self.distance_m[-1] - self.distance_m[0])

    @property
    def slope_rad(self) -> np.ndarray:
        """Road angle theta = atan(grade) [rad]."""
        return np.arctan(self.grade)

    def grade_at(self, s_m) -> np.ndarray:
        """Grade at distances ``s_m``, held from the left sample [-]."""
        i = np.clip(np.searchsorted(self.distance_m, s_m, side="right") - 1, 0,
                    self.distance_m.size - 1)
        return self.grade[i]

    def elevation_at(self, s_m) -> np.ndarray:
        """Elevation at ``s_m``, linear between samples [m]."""
        return np.interp(s_m, self.distance_m, self.elevation_m)

    def subset(self, keep) -> "Route":
        """The route at the samples where the boolean mask ``keep`` is true (the elevation
        kept, so the grade between kept samples is their chord slope)."""
        keep = np.asarray(keep, dtype=bool)
        return Route(self.distance_m[keep], self.elevation_m[keep],
                     speed_limit_mps=self.speed_limit_mps[keep], stop_s=self.stop_s[keep],
                     name=self.name)

    @classmethod
    def from_elevation(cls, distance_m, elevation_m, *, speed_limit_mps=None, stop_s=None,
                       name: str = "route") -> "Route":
        """A route from elevations (the same as the constructor)."""
        return cls(distance_m, elevation_m, speed_limit_mps=speed_limit_mps, stop_s=stop_s,
                   name=name)

    @classmethod
    def from_grade(cls, distance_m, grade, *, speed_limit_mps=None, stop_s=None,
                   name: str = "route", z0_m: float = 0.0) -> "Route":
        """A route from grades, integrating the elevation as VECTO does
        (:func:`elevation_from_grade`)."""
        src = f"route {name!r}"
        try:
            s = np.asarray(distance_m, float)
            g = np.asarray(grade, float)
        except (TypeError, ValueError):
            raise HatsimInputError("distance_m and grade must be numbers", source=src,
                                   field="grade") from None
        if s.ndim != 1 or g.shape != s.shape:
            raise HatsimInputError(f"grade has shape {g.shape} for distances of shape "
                                   f"{s.shape}: give one grade per distance", source=src,
                                   field="grade")
        bad = np.flatnonzero(~np.isfinite(g) | (np.abs(g) > MAX_GRADE))
        if bad.size:
            raise HatsimInputError(f"grade = {float(g[bad[0]])!r} at {s[bad[0]]:g} m is outside "
                                   f"the allowed range [-{MAX_GRADE:g}, {MAX_GRADE:g}]",
                                   source=src, field="grade")
        return cls(s, elevation_from_grade(s, g, z0_m), speed_limit_mps=speed_limit_mps,
                   stop_s=stop_s, name=name)


def paper_profile(*, ramp_length_m: float = math.pi * 1000.0,
                  flat_lengths_m: tuple[float, float, float] = (2000.0, 2000.0, 2000.0),
                  grade_limit: float = 0.03, step_m: float = 1.0,
                  speed_limit_mps: float | None = None) -> Route:
    """The paper's road (Section 3): flat, hill, flat, downhill, flat.

    The hill follows Eq. 21, h = A (cos gamma + 1) with pi <= gamma <= 2 pi, and the downhill
    Eq. 22 with 0 <= gamma <= pi, gamma running linearly over a ramp of length L. The paper
    writes A = 0.3 but gives neither its unit nor L (its Fig. 3 is not in the text), so hatsim
    scales A so that the steepest grade equals ``grade_limit`` (the DNIT rule: 3 % for type III
    roads at 80 km/h): dh/ds = A pi / L sin(gamma), hence A = grade_limit L / pi and the hill
    height is 2 A. The default L = pi km gives a 60 m hill; the other reading of the paper,
    A = 0.3 km, needs L = 31.4 km for the same 3 % (a 600 m hill). The peak power depends only on
    the grade limit; the energies scale with the height.

    Parameters
    ----------
    ramp_length_m : float
        Length L of the hill and of the downhill [m].
    flat_lengths_m : (float, float, float)
        Lengths of flat stretches 1, 2 and 3 [m].
    grade_limit : float
        Steepest grade, (0, 0.3] [-].
    step_m : float
        Sample spacing [m].
    """
    for name, v in (("ramp_length_m", ramp_length_m), ("grade_limit", grade_limit),
                    ("step_m", step_m)):
        if not is_number(v):
            raise HatsimInputError(f"{name} = {v!r} must be a number", field=name)
    if isinstance(flat_lengths_m, (str, bytes)) or not hasattr(flat_lengths_m, "__len__") or \
            not all(is_number(f) for f in flat_lengths_m):
        raise HatsimInputError(f"flat_lengths_m = {flat_lengths_m!r} must be three lengths in "
                               "[0, inf)", field="flat_lengths_m")
    if speed_limit_mps is not None and not is_number(speed_limit_mps):
        raise HatsimInputError(f"speed_limit_mps = {speed_limit_mps!r} must be a number",
                               field="speed_limit_mps")
    if not (0 < grade_limit <= MAX_GRADE):
        raise HatsimInputError(f"grade_limit = {grade_limit!r} is outside the allowed range "
                               f"(0, {MAX_GRADE:g}]", field="grade_limit")
    if not (ramp_length_m > 0 and math.isfinite(ramp_length_m)):
        raise HatsimInputError(f"ramp_length_m = {ramp_length_m!r} is outside the allowed range "
                               "(0, inf)", field="ramp_length_m")
    if len(flat_lengths_m) != 3 or any(not (f >= 0 and math.isfinite(f)) for f in flat_lengths_m):
        raise HatsimInputError(f"flat_lengths_m = {flat_lengths_m!r} must be three lengths in "
                               "[0, inf)", field="flat_lengths_m")
    if not (0 < step_m <= 100):
        raise HatsimInputError(f"step_m = {step_m!r} is outside the allowed range (0, 100]",
                               field="step_m")
    if ramp_length_m < 10 * step_m:
        raise HatsimInputError(f"ramp_length_m = {ramp_length_m!r} is shorter than 10 steps of "
                               f"step_m = {step_m!r}: the hill would not be resolved",
                               field="ramp_length_m")
    total_m = sum(flat_lengths_m) + 2 * ramp_length_m
    if total_m / step_m > MAX_SAMPLES:
        raise HatsimInputError(f"the road ({total_m:g} m at step_m = {step_m:g}) would need "
                               f"{total_m / step_m:.3g} samples, more than {MAX_SAMPLES:g}: "
                               "shorten it or raise step_m", field="ramp_length_m")
    f1, f2, f3 = flat_lengths_m
    L = ramp_length_m
    amp = grade_limit * L / math.pi
    total = f1 + L + f2 + L + f3
    n = int(math.ceil(total / step_m)) + 1
    s = np.linspace(0.0, total, n)
    z = np.zeros(n)
    hill = (s >= f1) & (s <= f1 + L)
    gam = math.pi + math.pi * (s[hill] - f1) / L          # pi .. 2 pi, Eq. 21
    z[hill] = amp * (np.cos(gam) + 1.0)
    top = (s > f1 + L) & (s < f1 + L + f2)
    z[top] = 2 * amp
    d0 = f1 + L + f2
    down = (s >= d0) & (s <= d0 + L)
    gam = math.pi * (s[down] - d0) / L                     # 0 .. pi, Eq. 22
    z[down] = amp * (np.cos(gam) + 1.0)
    vl = None if speed_limit_mps is None else np.full(n, float(speed_limit_mps))
    return Route(s, z, speed_limit_mps=vl, name="paper")


def paper_segments(route: Route, ramp_length_m: float, flat_lengths_m) -> np.ndarray:
    """Label each sample of :func:`paper_profile` with its stretch: 0 flat 1, 1 hill, 2 flat 2,
    3 downhill, 4 flat 3 (the five cases of Eqs. 16-20)."""
    f1, f2, _ = flat_lengths_m
    edges = np.array([f1, f1 + ramp_length_m, f1 + ramp_length_m + f2,
                      f1 + 2 * ramp_length_m + f2])
    return np.searchsorted(edges, route.distance_m, side="left").astype(int)


# --- profiles from measured points: smoothing, resampling, summary ---------------------------

MAX_SMOOTHING_M = 5000.0
"""Largest smoothing length a route may ask for [m]."""
MAX_STEP_M = 1000.0
"""Largest resampling step [m]."""


def smooth_elevation(elevation_m, step_m: float, smoothing_m: float) -> np.ndarray:
    """Elevation on a uniform distance grid smoothed by a Gaussian kernel [m].

    The kernel's standard deviation is ``smoothing_m`` in distance (``smoothing_m / step_m``
    samples); the ends are extended with their own value (``scipy.ndimage.gaussian_filter1d``,
    ``mode="nearest"``), so a road does not bend down or up at its ends. A Gaussian has no
    side lobes: unlike a moving average it does not let short-wave noise through with its sign
    flipped, and the grade of the result (its derivative) is smooth as well. The kernel is
    cut at 4 standard deviations.

    Parameters
    ----------
    elevation_m : 1-D array
        Elevation at uniformly spaced distances [m].
    step_m : float
        The grid's spacing, > 0 [m].
    smoothing_m : float
        Standard deviation of the kernel [m]; 0 returns the elevation unchanged.
    """
    z = np.asarray(elevation_m, dtype=float)
    if smoothing_m <= 0 or z.size < 3:
        return z.copy()
    from scipy.ndimage import gaussian_filter1d

    return gaussian_filter1d(z, smoothing_m / step_m, mode="nearest", truncate=4.0)


def uniform_grid(distance_m, step_m: float, keep_m=()) -> np.ndarray:
    """Distances from the first to the last of ``distance_m`` every ``step_m``, the last
    distance included (the last step is between half a step and one and a half), plus the
    distances ``keep_m`` (stops) [m]."""
    s = np.asarray(distance_m, dtype=float)
    n = int(np.floor((s[-1] - s[0]) / step_m + 1e-9))
    grid = s[0] + step_m * np.arange(n + 1)
    grid = np.concatenate([grid[grid < s[-1] - 0.5 * step_m], [s[-1]],
                           np.asarray(keep_m, dtype=float)])
    return np.unique(grid)


def held_minimum(distance_m, values, grid_m) -> np.ndarray:
    """The smallest of step-wise values (each holding from its distance to the next) over
    each interval of a new grid, held from each grid point [-].

    A speed limit resampled this way is never raised: a short stretch with a lower limit
    between two grid points keeps its limit on the whole interval.

    Parameters
    ----------
    distance_m : 1-D array
        Strictly increasing distances of the values [m].
    values : 1-D array
        Value from each distance to the next.
    grid_m : 1-D array
        Strictly increasing distances of the result, within ``distance_m``'s range [m].
    """
    s = np.asarray(distance_m, float)
    v = np.asarray(values, float)
    g = np.asarray(grid_m, float)
    start = np.clip(np.searchsorted(s, g, side="right") - 1, 0, s.size - 1)
    end = np.maximum(np.searchsorted(s, np.append(g[1:], np.inf), side="left"), start + 1)
    padded = np.append(v, np.inf)
    pairs = np.column_stack([start, np.minimum(end, s.size)]).ravel()
    return np.minimum.reduceat(padded, pairs)[::2]


def resample_profile(distance_m, elevation_m, *, speed_limit_mps=None, stop_s=None,
                     step_m: float | None = None, smoothing_m: float = 0.0, name: str = "route"):
    """A road's measured points resampled to a uniform step and their elevation smoothed.

    The elevation is interpolated linearly onto the grid (:func:`uniform_grid`, the stops'
    distances kept), then smoothed (:func:`smooth_elevation`); speed limits take the lowest
    limit over each new interval (:func:`held_minimum`); stops stay at their distances.
    Without ``step_m`` the points are kept as they are, and a smoothing, if asked for, is
    applied on a 1 m grid and read back at the points.

    Parameters
    ----------
    distance_m, elevation_m : 1-D arrays
        Strictly increasing distances and their elevations [m].
    speed_limit_mps, stop_s : 1-D arrays, optional
        As in :class:`Route`.
    step_m : float, optional
        Spacing of the resampled road, (0, MAX_STEP_M] [m].
    smoothing_m : float
        Standard deviation of the Gaussian smoothing, [0, MAX_SMOOTHING_M] [m].
    name : str
        The road's name, for messages.

    Returns
    -------
    (distance_m, elevation_m, speed_limit_mps, stop_s) : four 1-D arrays
    """
    src = f"route {name!r}"
    for key, v, hi, lo_open in (("step_m", step_m, MAX_STEP_M, True),
                                ("smoothing_m", smoothing_m, MAX_SMOOTHING_M, False)):
        if v is None:
            continue
        if not is_number(v) or not (v > 0 if lo_open else v >= 0) or not v <= hi:
            rng = f"(0, {hi:g}]" if lo_open else f"[0, {hi:g}]"
            raise HatsimInputError(f"{key} = {v!r} is outside the allowed range {rng} m",
                                   source=src, field=key)
    s = np.asarray(distance_m, float)
    z = np.asarray(elevation_m, float)
    n = s.size
    vl = np.full(n, np.inf) if speed_limit_mps is None else np.asarray(speed_limit_mps, float)
    st = np.zeros(n) if stop_s is None else np.asarray(stop_s, float)
    if step_m is None and not smoothing_m:
        return s, z, vl, st
    stops_at = s[st > 0]
    fine = step_m if step_m is not None else 1.0
    # smoothed on a grid of equal steps that covers the road (the kernel counts samples),
    # then read at the route's samples: the uniform step, the end and the stops
    n = int(np.ceil((s[-1] - s[0]) / fine - 1e-9))
    u = s[0] + fine * np.arange(n + 1)
    zu = smooth_elevation(np.interp(u, s, z), fine, float(smoothing_m or 0.0))
    if step_m is None:
        return s, np.interp(s, u, zu), vl, st
    grid = uniform_grid(s, fine, stops_at)
    zg = np.interp(grid, u, zu)
    stg = np.zeros(grid.size)
    stg[np.searchsorted(grid, stops_at)] = st[st > 0]
    return grid, zg, held_minimum(s, vl, grid), stg


SUSTAINED_M = 500.0
"""Length over which ``route_summary`` reports the steepest sustained grade [m]."""
GRADE_BINS_PCT = (-np.inf, -8.0, -6.0, -4.0, -2.0, -0.5, 0.5, 2.0, 4.0, 6.0, 8.0, np.inf)
"""Edges of the grade histogram of ``route_summary`` [%]."""


def sustained_grade(distance_m, elevation_m, window_m: float = SUSTAINED_M):
    """The steepest rise and fall over any ``window_m`` of a road: max and min over s of
    (z(s + w) - z(s)) / w, with z linear between samples [-].

    On a piecewise-linear elevation the chord over a sliding window is piecewise linear in
    s, so its extremes lie where one end of the window sits on a sample: both families of
    positions are evaluated, exactly.

    Returns
    -------
    (float, float)
        Steepest sustained rise and fall (fractions; the fall is negative on a descent);
        NaN for both when the road is shorter than ``window_m``.
    """
    s = np.asarray(distance_m, float)
    z = np.asarray(elevation_m, float)
    if s[-1] - s[0] < window_m:
        return float("nan"), float("nan")
    starts = np.concatenate([s, s - window_m])
    starts = starts[(starts >= s[0]) & (starts <= s[-1] - window_m)]
    chord = (np.interp(starts + window_m, s, z) - np.interp(starts, s, z)) / window_m
    return float(chord.max()), float(chord.min())


def route_summary(route: Route, *, window_m: float = SUSTAINED_M) -> dict:
    """Length, climb, descent, grade histogram and steepest sustained grades of a route.

    Parameters
    ----------
    route : Route
        The profile a run uses (smoothed and resampled by its reader).
    window_m : float
        Length of the sustained grade [m].

    Returns
    -------
    dict
        ``length_m``; ``climb_m`` and ``descent_m`` (sums of the rises and falls between
        samples, both >= 0); ``max_grade_500m`` and ``min_grade_500m`` (fractions, NaN when
        the road is shorter than the window); ``max_grade`` and ``min_grade`` between
        samples; ``elevation_min_m``, ``elevation_max_m``; ``grade_histogram``: one entry per
        bin of :data:`GRADE_BINS_PCT` with ``from_pct``, ``to_pct``, ``length_m`` and
        ``share`` of the length; ``samples``.
    """
    s, z = route.distance_m, route.elevation_m
    dz = np.diff(z)
    ds = np.diff(s)
    g = route.grade[:-1]
    up, down = sustained_grade(s, z, window_m)
    length = route.length_m
    edges = np.asarray(GRADE_BINS_PCT)
    which = np.clip(np.searchsorted(edges, 100 * g, side="right") - 1, 0, edges.size - 2)
    per_bin = np.bincount(which, weights=ds, minlength=edges.size - 1)
    key = f"{window_m:g}m"
    return {
        "name": route.name,
        "length_m": length,
        "climb_m": float(dz[dz > 0].sum()),
        "descent_m": float(np.abs(dz[dz < 0]).sum()),
        f"max_grade_{key}": up,
        f"min_grade_{key}": down,
        "max_grade": float(g.max()),
        "min_grade": float(g.min()),
        "elevation_min_m": float(z.min()),
        "elevation_max_m": float(z.max()),
        "samples": int(s.size),
        "grade_histogram": [
            {"from_pct": float(lo), "to_pct": float(hi), "length_m": float(m),
             "share": float(m / length) if length > 0 else 0.0}
            for lo, hi, m in zip(edges[:-1], edges[1:], per_bin)],
    }
