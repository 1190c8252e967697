"""Diesel engine: full-load and drag curves, fuel rate from a map or a Willans line, units.

Speeds are angular speeds omega [rad/s] inside every function; rpm appears only in names that
say ``_rpm`` (the parameter models and map files keep rpm, as data sheets and VECTO do).

References
----------
.. [1] VECTO 3.0.1 notes (``shared/data/vecto/VECTO-3.0.1-NOTES.md``), Sect. 4.2 (full-load
   and drag curves: linear in omega, extrapolated from the end segments), 5.1 (fuel map:
   Delaunay triangulation in (torque [N m], speed [rpm]), plane of the enclosing triangle,
   no extrapolation) and 5.2 (WHTC correction factor, fuel and CO2 constants).
.. [2] VECTO manual, "Fuel Consumption Calculation" (``shared/data/vecto/manual/FC.md``) and
   the .vmap format page (``formats/VMAP.md``).
.. [3] L. Guzzella and A. Sciarretta, *Vehicle Propulsion Systems*, 3rd ed., Springer, 2013,
   ch. 3 (IC engine models): the Willans approximation, brake mean effective pressure as an
   affine function of fuel mean effective pressure, p_me = e p_mf - p_me0.
.. [4] J. B. Heywood, *Internal Combustion Engine Fundamentals*, McGraw-Hill, 1988, ch. 12
   (heat transfer: the fraction of fuel energy lost to the walls falls as speed rises) and
   ch. 13 (friction and pumping; motoring tests measure them).
.. [5] Commission Regulation (EU) 2017/2400 (VECTO), Annex IV: reference diesel (B7) 836 kg/m^3,
   42.7 MJ/kg, 3.13 kg CO2 per kg fuel.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.vehicle import (GENERIC_DRAG, GENERIC_FULL_LOAD, J_PER_KWH, RPM_TO_RADPS,  # noqa: F401
                            Engine, generic_engine)

RADPS_TO_RPM = 30.0 / np.pi

DIESEL_DENSITY_KG_PER_L = 0.836
"""Density of reference diesel B7 at 15 degC [kg/l] ([5]_)."""
CO2_PER_KG_DIESEL = 3.13
"""CO2 emitted per kg of diesel B7 burnt [kg/kg] ([5]_; 73.2 g/MJ x 42.7 MJ/kg)."""
DIESEL_LHV_J_PER_KG = 42.7e6
"""Lower heating value of diesel B7 [J/kg] ([5]_)."""
VECTO_DIESEL_DENSITY_KG_PER_L = 0.832
"""Fuel density VECTO 3.0.1 uses for its l/100 km columns [kg/l] ([1]_, Sect. 5.2)."""
VECTO_CO2_PER_KG_DIESEL = 3.16
"""CO2 factor VECTO 3.0.1 uses for its CO2 columns [kg/kg] ([1]_, Sect. 5.2)."""

WHTC_WEIGHTS = {
    "long_haul": {"urban": 0.11, "rural": 0.00, "motorway": 0.89},
    "regional_delivery": {"urban": 0.17, "rural": 0.30, "motorway": 0.53},
    "urban_delivery": {"urban": 0.69, "rural": 0.27, "motorway": 0.04},
    "municipal_utility": {"urban": 0.98, "rural": 0.00, "motorway": 0.02},
    "construction": {"urban": 0.62, "rural": 0.32, "motorway": 0.06},
}
"""WHTC weighting factors of VECTO's truck missions (``declaration/WHTC-Weighting-Factors.csv``,
there in %)."""


# --------------------------------------------------------------------------------------------
# Full-load and drag curves
# --------------------------------------------------------------------------------------------

def curve_torque(speed_radps, curve_speed_radps, curve_torque_nm):
    """Torque of a full-load or drag curve, linear between points, extrapolated beyond.

    Linear interpolation in omega, linearly extrapolated from the first and last segments,
    as VECTO does for its .vfld curves ([1]_, Sect. 4.2). Works on numpy arrays and scalars,
    and compiles with ``numba.njit`` for scalar speeds (one source for both).

    Parameters
    ----------
    speed_radps : float or array
        Engine speed omega [rad/s].
    curve_speed_radps : 1-D float array
        Strictly increasing speeds of the curve [rad/s], at least two.
    curve_torque_nm : 1-D float array
        Torques at those speeds [N m].

    Returns
    -------
    float or ndarray
        Torque [N m].
    """
    n = curve_speed_radps.shape[0]
    i = np.minimum(np.maximum(np.searchsorted(curve_speed_radps, speed_radps) - 1, 0), n - 2)
    x0 = curve_speed_radps[i]
    y0 = curve_torque_nm[i]
    return y0 + np.true_divide((speed_radps - x0) * (curve_torque_nm[i + 1] - y0),
                               curve_speed_radps[i + 1] - x0)


def dynamic_full_load_power(p_stat_w, p_prev_w, dt_prev_s, tau_s, p_floor_w):
    """Power available on the dynamic (PT1) full load [W] (VECTO notes [1]_, Sect. 4.2).

    The engine's power limit approaches the stationary full load P_stat as a first-order
    lag: from the previous step's engine power P_prev, the time already spent on the lag is
    t* = tau ln(1 / (1 - P_prev/P_stat)) + dt_prev, and P_dyn = P_stat (1 - exp(-t*/tau)).
    So the limit after a step in demand follows P_stat (1 - exp(-t/tau)) whatever the step
    length. P_dyn is at most P_stat and never below ``p_floor_w`` (VECTO: the stationary
    full-load power at idle speed). Scalar and numba-compilable.

    Parameters
    ----------
    p_stat_w : float
        Stationary full-load power at the current engine speed [W].
    p_prev_w : float
        Engine power of the previous step [W] (crankshaft, auxiliaries and inertia included).
    dt_prev_s : float
        Length of the previous step [s] (VECTO uses the previous, not the current, step).
    tau_s : float
        PT1 time constant at the current engine speed [s]; <= 0 means no lag.
    p_floor_w : float
        Lowest dynamic full-load power [W].
    """
    if tau_s <= 0.0 or p_prev_w >= p_stat_w:
        return p_stat_w
    # after motoring (P_prev < 0) t* is shorter than dt_prev, possibly negative: the limit
    # then starts from the floor, as in VECTO
    t_star = tau_s * math.log(1.0 / (1.0 - p_prev_w / p_stat_w)) + dt_prev_s
    p_dyn = p_stat_w * (1.0 - math.exp(-t_star / tau_s))
    if p_dyn < p_floor_w:
        p_dyn = p_floor_w
    if p_dyn > p_stat_w:
        p_dyn = p_stat_w
    return p_dyn


@lru_cache(maxsize=64)
def _curve_arrays(points):
    a = np.asarray(points, dtype=float)
    speed = a[:, 0] * RPM_TO_RADPS
    torque = a[:, 1].copy()
    speed.setflags(write=False)
    torque.setflags(write=False)
    return speed, torque


def engine_curves(engine: Engine):
    """Full-load and drag curves of an engine in SI units.

    Returns
    -------
    full_speed_radps, full_torque_nm, drag_speed_radps, drag_torque_nm : ndarray
        Read-only arrays for :func:`curve_torque` (and the compiled kernel).
    """
    fs, ft = _curve_arrays(tuple(engine.full_load))
    ds, dt = _curve_arrays(tuple(engine.drag))
    return fs, ft, ds, dt


def full_load_torque(engine: Engine, speed_radps):
    """Stationary full-load torque of ``engine`` at omega [N m] (:func:`curve_torque`)."""
    fs, ft, _, _ = engine_curves(engine)
    return curve_torque(np.asarray(speed_radps, dtype=float), fs, ft)


def drag_torque(engine: Engine, speed_radps):
    """Drag (motoring) torque of ``engine`` at omega, <= 0 [N m] (:func:`curve_torque`)."""
    _, _, ds, dt = engine_curves(engine)
    return curve_torque(np.asarray(speed_radps, dtype=float), ds, dt)


# --------------------------------------------------------------------------------------------
# Fuel map
# --------------------------------------------------------------------------------------------

class FuelMapRangeError(HatsimInputError):
    """An operating point lies outside the engine's fuel map (strict mode)."""


class FuelLookup(NamedTuple):
    """Result of :meth:`FuelMap.lookup`.

    Attributes
    ----------
    rate_g_per_s : float or ndarray
        Fuel mass flow [g/s].
    out_of_map : bool or ndarray
        True where the point lay outside the map and was moved onto its edge.
    """

    rate_g_per_s: np.ndarray | float
    out_of_map: np.ndarray | bool

    @property
    def n_out_of_map(self) -> int:
        """Number of points outside the map."""
        return int(np.count_nonzero(self.out_of_map))


def _as_output(x):
    return x.item() if np.ndim(x) == 0 else x


EDGE_TOLERANCE = 1e-4
"""A point less than this share of the map's torque range beyond its edge (an engine on its
full-load curve, to the solver's round-off) is read on the edge without being flagged."""


class FuelMap:
    """Stationary fuel map, interpolated on its Delaunay triangulation as VECTO does.

    The map points (n [rpm], T [N m], FC [g/h]) are triangulated in the coordinates
    (T [N m], n [rpm]) -- speed kept in rpm on purpose, as in VECTO ([1]_, Sect. 5.1) -- and
    the fuel rate at a point is the plane through its enclosing triangle ([2]_).

    Rules at the edges, in this order:

    1. omega <= 0: the engine stands still, fuel 0.
    2. Motoring: torque at or below the drag curve (when one is given), fuel 0 (the
       injection is cut, [1]_ Sect. 2).
    3. Inside the map (its convex hull) and not above the full-load curve (when one is
       given): the triangle plane.
    4. **Outside the map: clamped, flagged, never extrapolated.** The speed is clamped to
       the map's speed range, then the torque to the map's torque range at that speed (the
       nearest in-map point along the torque axis: the map's upper edge or the full-load
       curve, whichever is lower, above; the lowest map torque below), and the fuel is read
       there. :meth:`lookup` reports which points were clamped (beyond
       :data:`EDGE_TOLERANCE` of the torque range) so a simulation can count and report them; ``strict=True`` raises :class:`FuelMapRangeError` naming the first
       such point instead. VECTO itself returns NaN there, which makes its whole cycle
       total NaN ([1]_, Sect. 5.1).

    Why the full-load curve bounds the map from above: where that curve is slightly convex
    (the generic curve between 1800 and 2100 rpm), the convex hull bridges it with sliver
    triangles whose planes are ill-conditioned, so fuel can even fall with rising torque
    there. VECTO would read them; hatsim treats that sliver as outside the map (the engine
    cannot deliver torque above full load anyway), which keeps the fuel rate continuous
    and non-decreasing in torque.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        [(speed_rpm, torque_nm, fuel_g_per_h), ...] as in a VECTO .vmap; >= 3 points that
        span an area.
    drag_speed_radps, drag_torque_nm : 1-D arrays, optional
        The engine's drag curve for rule 2 [rad/s, N m]. Without it, points below the map
        are clamped (rule 4) rather than treated as motoring.
    full_load_speed_radps, full_load_torque_nm : 1-D arrays, optional
        The engine's full-load curve for rules 3-4 [rad/s, N m]. Without it, only the map's
        hull bounds it.
    source : str
        Name used in error messages.

    Notes
    -----
    Qhull may split cocircular rectangular cells along the other diagonal than VECTO's own
    Delaunay code does; the fuel rate inside such a cell then differs slightly ([1]_,
    Sect. 5.1 and 8.4). At the map points and on the grid lines between neighbouring points
    of one speed the values are identical.
    """

    def __init__(self, points, drag_speed_radps=None, drag_torque_nm=None, *,
                 full_load_speed_radps=None, full_load_torque_nm=None,
                 source: str = "fuel map"):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 3:
            raise HatsimInputError(f"fuel map has shape {pts.shape}: need >= 3 rows of "
                                   "(speed_rpm, torque_nm, fuel_g_per_h)", source=source,
                                   field="fuel_map")
        if not np.all(np.isfinite(pts)) or np.any(pts[:, 2] < 0):
            raise HatsimInputError("fuel map values must be finite and fuel >= 0",
                                   source=source, field="fuel_map")
        try:
            from scipy.spatial import Delaunay   # here: building a preset needs no scipy

            self._tri = Delaunay(np.column_stack([pts[:, 1], pts[:, 0]]))
        except Exception as exc:  # QhullError for degenerate point sets
            raise HatsimInputError(f"fuel map cannot be triangulated ({exc.__class__.__name__})"
                                   "; its points must span an area", source=source,
                                   field="fuel_map") from None
        self.source = source
        self.points = pts
        self._values = pts[:, 2] / 3600.0
        self.speed_min_rpm = float(pts[:, 0].min())
        self.speed_max_rpm = float(pts[:, 0].max())
        self._torque_scale = max(float(np.ptp(pts[:, 1])), 1.0)
        if (drag_speed_radps is None) != (drag_torque_nm is None):
            raise ValueError("give both drag_speed_radps and drag_torque_nm, or neither")
        self._drag = (None if drag_speed_radps is None else
                      (np.asarray(drag_speed_radps, dtype=float),
                       np.asarray(drag_torque_nm, dtype=float)))
        if (full_load_speed_radps is None) != (full_load_torque_nm is None):
            raise ValueError("give both full_load_speed_radps and full_load_torque_nm, "
                             "or neither")
        self._full = (None if full_load_speed_radps is None else
                      (np.asarray(full_load_speed_radps, dtype=float),
                       np.asarray(full_load_torque_nm, dtype=float)))

    @classmethod
    def from_engine(cls, engine: Engine) -> FuelMap:
        """The map of ``engine`` with its drag curve (cached per map and curve)."""
        if engine.fuel_map is None:
            raise HatsimInputError(f"engine {engine.name!r} has no fuel map",
                                   field="engine.fuel_map")
        return _fuel_map_cached(tuple(engine.fuel_map), tuple(engine.drag),
                                tuple(engine.full_load), engine.name)

    def torque_range_nm(self, speed_radps):
        """Torque range [lo, hi] of the map at omega (speed clamped to the map) [N m].

        ``hi`` is the lower of the map's upper edge and the full-load curve (if given).
        """
        lo, hi = self._range_at_rpm(np.clip(np.asarray(speed_radps, dtype=float) * RADPS_TO_RPM,
                                            self.speed_min_rpm, self.speed_max_rpm))
        return _as_output(lo), _as_output(hi)

    def _range_at_rpm(self, n_rpm):
        from hatsim.physics.driveline import hull_range   # here: a preset needs none

        lo, hi = hull_range(self._tri, n_rpm, axis=0)
        if self._full is not None:
            hi = np.minimum(hi, curve_torque(n_rpm * RPM_TO_RADPS, *self._full))
        return lo, hi

    def lookup(self, speed_radps, torque_nm, *, strict: bool = False) -> FuelLookup:
        """Fuel rate and out-of-map flags at (omega, T), vectorised.

        Parameters
        ----------
        speed_radps : float or array
            Engine speed omega [rad/s].
        torque_nm : float or array
            Engine torque T [N m] (broadcast against ``speed_radps``).
        strict : bool
            Raise :class:`FuelMapRangeError` if any point lies outside the map.

        Returns
        -------
        FuelLookup
            ``rate_g_per_s`` [g/s] and ``out_of_map`` (see the class notes for the rules).
        """
        from hatsim.physics.driveline import delaunay_linear

        w, t = np.broadcast_arrays(np.asarray(speed_radps, dtype=float),
                                   np.asarray(torque_nm, dtype=float))
        shape = w.shape
        w = w.ravel()
        t = t.ravel()
        n = w * RADPS_TO_RPM
        rate = np.zeros(w.shape)
        flag = np.zeros(w.shape, dtype=bool)
        active = w > 0
        if self._drag is not None:
            active &= t > curve_torque(w, *self._drag)
        idx = np.flatnonzero(active)
        if idx.size:
            q = np.column_stack([t[idx], n[idx]])
            val = delaunay_linear(self._tri, self._values, q)
            miss = np.isnan(val)
            if self._full is not None:
                miss |= t[idx] > (curve_torque(w[idx], *self._full)
                                  + 1e-9 * self._torque_scale)
            if np.any(miss):
                m = idx[miss]
                n_c = np.clip(n[m], self.speed_min_rpm, self.speed_max_rpm)
                lo, hi = self._range_at_rpm(n_c)
                pad = 1e-9 * (hi - lo)
                t_c = np.clip(t[m], lo + pad, hi - pad)
                moved = ((np.abs(n_c - n[m]) > 1e-6)
                         | (np.abs(t_c - t[m]) > EDGE_TOLERANCE * self._torque_scale))
                v2 = delaunay_linear(self._tri, self._values, np.column_stack([t_c, n_c]),
                                     tol=1e-6)
                still = np.isnan(v2)
                if np.any(still):  # numerically degenerate edge: nearest map point
                    d2 = ((self.points[None, :, 1] - t_c[still, None]) / self._torque_scale) ** 2 \
                        + ((self.points[None, :, 0] - n_c[still, None])
                           / max(self.speed_max_rpm - self.speed_min_rpm, 1.0)) ** 2
                    v2[still] = self._values[np.argmin(d2, axis=1)]
                val[miss] = v2
                flag[m] = moved
            rate[idx] = val
        if strict and np.any(flag):
            k = int(np.flatnonzero(flag)[0])
            n_c = min(max(n[k], self.speed_min_rpm), self.speed_max_rpm)
            lo, hi = self.torque_range_nm(w[k])
            raise FuelMapRangeError(
                f"engine operating point outside the fuel map: speed = {n[k]:.1f} rpm, "
                f"torque = {t[k]:.1f} N m (the map covers {self.speed_min_rpm:g}-"
                f"{self.speed_max_rpm:g} rpm and, at {n_c:.1f} rpm, {lo:.1f} to {hi:.1f} N m);"
                f" {int(flag.sum())} of {flag.size} points outside",
                source=self.source, field="fuel_map")
        return FuelLookup(_as_output(rate.reshape(shape)), _as_output(flag.reshape(shape)))

    def fuel_rate_g_per_s(self, speed_radps, torque_nm, *, strict: bool = False):
        """Fuel mass flow at (omega [rad/s], T [N m]) [g/s]; see :meth:`lookup`."""
        return self.lookup(speed_radps, torque_nm, strict=strict).rate_g_per_s

    def __repr__(self) -> str:
        return (f"FuelMap({self.points.shape[0]} points, {self.speed_min_rpm:g}-"
                f"{self.speed_max_rpm:g} rpm, source={self.source!r})")


@lru_cache(maxsize=32)
def _fuel_map_cached(points, drag, full_load, name):
    ds, dt = _curve_arrays(drag)
    fs, ft = _curve_arrays(full_load)
    return FuelMap(points, ds, dt, full_load_speed_radps=fs, full_load_torque_nm=ft,
                   source=f"engine {name!r} fuel map")


# --------------------------------------------------------------------------------------------
# Willans line
# --------------------------------------------------------------------------------------------

def friction_power_w(speed_radps, displacement_l, friction_mep_bar):
    """Friction power of a four-stroke engine, P_f = p_mf V_d n / 2 [W].

    With n = omega / (2 pi) revolutions per second and one power stroke every two
    revolutions: P_f = p_mf V_d omega / (4 pi) ([3]_).

    Parameters
    ----------
    speed_radps : float or array
        omega [rad/s].
    displacement_l : float
        Displacement V_d [l].
    friction_mep_bar : float
        Friction mean effective pressure p_mf [bar].
    """
    return friction_mep_bar * 1e5 * displacement_l * 1e-3 * speed_radps / (4.0 * np.pi)


def willans_fuel_rate_g_per_s(speed_radps, torque_nm, displacement_l,
                              marginal_bsfc_g_per_kwh, friction_mep_bar):
    """Fuel mass flow of a Willans-line engine [g/s].

    The Willans approximation ([3]_): fuel power is affine in brake power,
    P_fuel = (P_e + P_f(omega)) / e, with e the marginal (indicated) efficiency and
    P_f = p_mf V_d omega / (4 pi) the friction power (:func:`friction_power_w`). With the
    marginal BSFC b_m = 3.6e6 / (e H_l) [g/kWh] this is

        m_dot = b_m (T omega + P_f) / 3.6e6,    m_dot >= 0,

    zero when T omega + P_f <= 0 (motoring: the injection is cut).

    Parameters
    ----------
    speed_radps : float or array
        omega [rad/s].
    torque_nm : float or array
        Brake torque T [N m].
    displacement_l : float
        V_d [l].
    marginal_bsfc_g_per_kwh : float
        b_m [g/kWh].
    friction_mep_bar : float
        p_mf [bar].
    """
    w = np.asarray(speed_radps, dtype=float)
    p = torque_nm * w + friction_power_w(w, displacement_l, friction_mep_bar)
    rate = marginal_bsfc_g_per_kwh * np.maximum(p, 0.0) / J_PER_KWH
    return _as_output(np.where(w > 0, rate, 0.0))


# --------------------------------------------------------------------------------------------
# Dispatch
# --------------------------------------------------------------------------------------------

def engine_fuel_rate_g_per_s(engine: Engine, speed_radps, torque_nm, *, strict: bool = False,
                             return_out_of_map: bool = False):
    """Fuel mass flow of ``engine`` at (omega, T) [g/s], from its map or its Willans line.

    With a ``fuel_map`` the rules of :class:`FuelMap` apply (motoring 0, out-of-map points
    clamped and flagged, or an error with ``strict``). Without one, the Willans line
    :func:`willans_fuel_rate_g_per_s` with ``willans_bsfc_g_per_kwh`` and
    ``willans_friction_mep_bar``, zero at or below the drag curve.

    Parameters
    ----------
    engine : hatsim.vehicle.Engine
    speed_radps : float or array
        omega [rad/s].
    torque_nm : float or array
        Engine (crankshaft) torque, including auxiliaries and inertia [N m].
    strict : bool
        Raise :class:`FuelMapRangeError` for points outside the map.
    return_out_of_map : bool
        Return ``(rate, out_of_map)`` instead of the rate alone (all False for Willans).

    Returns
    -------
    float or ndarray, or (rate, out_of_map)
    """
    if engine.fuel_map is not None:
        res = FuelMap.from_engine(engine).lookup(speed_radps, torque_nm, strict=strict)
        return (res.rate_g_per_s, res.out_of_map) if return_out_of_map else res.rate_g_per_s
    w, t = np.broadcast_arrays(np.asarray(speed_radps, dtype=float),
                               np.asarray(torque_nm, dtype=float))
    rate = willans_fuel_rate_g_per_s(w, t, engine.displacement_l,
                                     engine.willans_bsfc_g_per_kwh,
                                     engine.willans_friction_mep_bar)
    rate = _as_output(np.where(t > drag_torque(engine, w), rate, 0.0))
    if return_out_of_map:
        return rate, _as_output(np.zeros(np.shape(rate), dtype=bool))
    return rate


def bsfc_g_per_kwh(fuel_rate_g_per_s, speed_radps, torque_nm):
    """Brake-specific fuel consumption b = m_dot / (T omega) [g/kWh] (NaN where T omega <= 0)."""
    p = np.asarray(torque_nm, dtype=float) * np.asarray(speed_radps, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(p > 0, np.asarray(fuel_rate_g_per_s) * J_PER_KWH / p, np.nan)
    return _as_output(b)


# --------------------------------------------------------------------------------------------
# The generic 40 t engine's fuel map
# --------------------------------------------------------------------------------------------

GENERIC_ETA_INDICATED_LIMIT = 0.595
"""Gross indicated efficiency of the generic model without wall heat loss or high-load
penalty [-]."""
GENERIC_HEAT_LOSS = 0.115
"""Share of the indicated efficiency lost to the walls at 1200 rpm [-]."""
GENERIC_HEAT_LOSS_SPEED_RPM = 1200.0
GENERIC_HEAT_LOSS_EXPONENT = 0.5
GENERIC_HIGH_LOAD_TORQUE_NM = 4600.0
"""Indicated torque scale of the high-load efficiency penalty (u / u_k)^4 [N m]."""
GENERIC_MAP_SPEEDS_RPM = (560.0, 600.0) + tuple(float(n) for n in range(700, 2101, 100))
GENERIC_MAP_TORQUE_STEP_NM = 100.0


def generic_40t_fuel_model_g_per_s(speed_radps, torque_nm):
    """Fuel rate of the generic 12.7 L engine's efficiency model [g/s].

    A Willans-type model ([3]_) whose friction and pumping torque is the engine's own
    motoring (drag) curve ([4]_, ch. 13), and whose gross indicated efficiency falls at low
    speed (wall heat loss per cycle, [4]_ ch. 12) and at high load (combustion phased late
    to respect peak pressure and NOx, lower air-fuel ratio):

        T_f(omega)  = -T_drag(omega)                  (hatsim.vehicle.GENERIC_DRAG)
        u           = max(T + T_f, 0)                 indicated torque [N m]
        eta_i       = eta_0 (1 - h (n_h / n)^0.5) (1 - (u / u_k)^4)
        m_dot       = u omega / (eta_i H_l)

    with eta_0 = 0.595, h = 0.115, n_h = 1200 rpm, u_k = 4600 N m, H_l = 42.7 MJ/kg. The
    constants were set, not fitted to any one engine, so that the model has the public
    traits of a 2015-2020 12-13 l Euro VI engine: best BSFC 182 g/kWh near 1150-1200 rpm
    and 1650-1700 N m (72 % load), about 196 g/kWh at 100 kW and 1200 rpm, 188 g/kWh at
    full load and 1200 rpm, 1.5 kg/h at idle. Fuel is 0 on the drag curve and below it,
    so the map meets VECTO's convention (drag torque -> 0 g/h).
    """
    w = np.asarray(speed_radps, dtype=float)
    n = np.maximum(w * RADPS_TO_RPM, 1e-9)
    ds, dt = _curve_arrays(tuple(GENERIC_DRAG))
    u = np.maximum(np.asarray(torque_nm, dtype=float) - curve_torque(w, ds, dt), 0.0)
    eta = (GENERIC_ETA_INDICATED_LIMIT
           * (1.0 - GENERIC_HEAT_LOSS
              * (GENERIC_HEAT_LOSS_SPEED_RPM / n) ** GENERIC_HEAT_LOSS_EXPONENT)
           * (1.0 - (u / GENERIC_HIGH_LOAD_TORQUE_NM) ** 4))
    rate = u * w / (eta * DIESEL_LHV_J_PER_KG) * 1e3
    return _as_output(np.where(w > 0, rate, 0.0))


def generic_40t_fuel_map():
    """A fuel map for the generic 40 t engine (12.7 l, 2300 N m, ~350 kW), from public facts.

    Sampled from :func:`generic_40t_fuel_model_g_per_s` at the speeds 560, 600, 700, ...,
    2100 rpm and, at each speed, at the drag torque (0 g/h), 0 N m, every 100 N m, and the
    full-load torque of ``hatsim.vehicle.GENERIC_FULL_LOAD`` (dropping a 100 N m node within
    25 N m below it). The result has the shape of a VECTO .vmap and is interpolated the same
    way (:class:`FuelMap`).

    Returns
    -------
    list of (speed_rpm, torque_nm, fuel_g_per_h)
    """
    fs, ft = _curve_arrays(tuple(GENERIC_FULL_LOAD))
    ds, dt = _curve_arrays(tuple(GENERIC_DRAG))
    pts = []
    for n in GENERIC_MAP_SPEEDS_RPM:
        w = n * RPM_TO_RADPS
        t_full = float(curve_torque(w, fs, ft))
        t_drag = float(curve_torque(w, ds, dt))
        torques = [t_drag]
        k = 0.0
        while k < t_full - 25.0:
            torques.append(k)
            k += GENERIC_MAP_TORQUE_STEP_NM
        torques.append(t_full)
        for t in torques:
            fc = 0.0 if t <= t_drag else float(generic_40t_fuel_model_g_per_s(w, t)) * 3600.0
            pts.append((n, round(t, 3), round(fc, 3)))
    return pts


def generic_40t_engine(**overrides) -> Engine:
    """The generic 12.7 l engine of ``hatsim.vehicle`` with :func:`generic_40t_fuel_map`."""
    data = dict(fuel_map=generic_40t_fuel_map())
    data.update(overrides)
    return generic_engine(**data)


# --------------------------------------------------------------------------------------------
# Units and corrections
# --------------------------------------------------------------------------------------------

def fuel_kg_to_litres(fuel_kg, density_kg_per_l=DIESEL_DENSITY_KG_PER_L):
    """Fuel volume V = m / rho [l].

    Parameters
    ----------
    fuel_kg : float or array
        Fuel mass [kg].
    density_kg_per_l : float
        Density [kg/l]; default B7 diesel 0.836 ([5]_); VECTO 3.0.1 uses 0.832
        (:data:`VECTO_DIESEL_DENSITY_KG_PER_L`).
    """
    return fuel_kg / density_kg_per_l


def co2_kg_from_fuel_kg(fuel_kg, factor=CO2_PER_KG_DIESEL):
    """Tank-to-wheel CO2 of burnt diesel, m_CO2 = f m_fuel [kg].

    Parameters
    ----------
    fuel_kg : float or array
        Fuel mass [kg].
    factor : float
        kg CO2 per kg fuel; default 3.13 (B7, [5]_); VECTO 3.0.1 uses 3.16
        (:data:`VECTO_CO2_PER_KG_DIESEL`).
    """
    return fuel_kg * factor


def whtc_weighted_factor(weights, urban: float, rural: float, motorway: float, *,
                         vecto_3_0_1_swap: bool = False) -> float:
    """CF = w_u WHTC_u + w_r WHTC_r + w_m WHTC_m from the mission's weights
    ({"urban", "rural", "motorway"}: fractions summing to 1, missing keys 0) and the three
    WHTC factors; ``vecto_3_0_1_swap`` swaps the urban and rural weights as VECTO 3.0.1 does
    (see :func:`whtc_correction_factor`) [-]."""
    allowed = {"urban", "rural", "motorway"}
    unknown = set(weights) - allowed
    if unknown:
        raise HatsimInputError(f"unknown WHTC weight(s) {sorted(unknown)}; allowed: "
                               "urban, rural, motorway", field="weights")
    w = {k: float(weights.get(k, 0.0)) for k in allowed}
    if any(not (0.0 <= v <= 1.0) for v in w.values()) or abs(sum(w.values()) - 1.0) > 1e-6:
        raise HatsimInputError(f"WHTC weights {w} must lie in [0, 1] and sum to 1",
                               field="weights")
    if vecto_3_0_1_swap:
        w["urban"], w["rural"] = w["rural"], w["urban"]
    return w["urban"] * urban + w["rural"] * rural + w["motorway"] * motorway


def whtc_correction_factor(engine: Engine, weights, *, vecto_3_0_1_swap: bool = False):
    """WHTC correction factor CF = sum_i w_i WHTC_i over urban, rural, motorway [-].

    The intended VECTO formula ([1]_, Sect. 5.2; [2]_): the mission's weights w_i (for
    example :data:`WHTC_WEIGHTS` ``["regional_delivery"]``) times the engine's WHTC factors
    ``whtc_urban``, ``whtc_rural``, ``whtc_motorway``. For the generic engine (0.97, 0.99,
    1.02) this is 1.0145 on Long Haul and 1.0025 on Regional Delivery, as VECTO 2.2 applied.

    VECTO 3.0.1 as released has two defects: it swaps the urban and rural weights when
    reading its table (``vecto_3_0_1_swap=True`` reproduces that: RD 0.9999, LH 1.0167),
    and it then applies the factor of the last mission built (RD) to every mission, so all
    its runs use 0.9999 for this engine. Fuel multiplied by this factor is VECTO's
    "FC-Final"; VECTO 3.0.1 computes CO2 from the uncorrected map fuel.

    Parameters
    ----------
    engine : hatsim.vehicle.Engine
    weights : dict
        {"urban": w_u, "rural": w_r, "motorway": w_m}, fractions summing to 1 (missing
        keys count as 0).
    vecto_3_0_1_swap : bool
        Reproduce VECTO 3.0.1's urban/rural swap.
    """
    return whtc_weighted_factor(weights, engine.whtc_urban, engine.whtc_rural,
                                engine.whtc_motorway, vecto_3_0_1_swap=vecto_3_0_1_swap)
