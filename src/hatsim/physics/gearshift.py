"""Characteristic engine speeds and gear-shift polygons from a full-load curve.

The construction is VECTO's declaration-mode one (VECTO 3.0.1, ``DeclarationData.Gearbox.
ComputeShiftPolygon`` and ``EngineFullLoadCurve``, as set down in
``shared/data/vecto/VECTO-3.0.1-NOTES.md`` §4.2 and §4.5); it gives sensible speed-and-torque
shift lines with hysteresis for any diesel truck engine, so hatsim uses it as its default.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EngineSpeeds:
    """Characteristic speeds of a full-load curve [rpm] and its maximum power [W]."""

    idle_rpm: float
    rated_rpm: float
    """Speed of maximum power."""
    n95h_rpm: float
    """Highest speed at which the full-load power is 95 % of the maximum."""
    n_lo_rpm: float
    """Lowest speed at which the full-load power is 55 % of the maximum."""
    pref_rpm: float
    """Preferred speed: the torque integral from idle reaches 51 % of that up to n95h."""
    max_power_w: float
    max_torque_nm: float


def _fine(full_load, step_rpm=0.05):
    fl = np.asarray(full_load, float)
    n = np.arange(fl[0, 0], fl[-1, 0] + step_rpm / 2, step_rpm)
    return n, np.interp(n, fl[:, 0], fl[:, 1])


def engine_speeds(full_load, idle_rpm: float) -> EngineSpeeds:
    """Characteristic speeds of a full-load curve ``[(rpm, N m), ...]``.

    P(n) = T(n) n pi/30. The curve is linear in speed between points, evaluated on a 0.05 rpm
    grid (the values land within 0.05 rpm of the analytic ones).
    """
    n, t = _fine(full_load)
    p = t * n * np.pi / 30.0
    i_max = int(np.argmax(p))
    p_max = float(p[i_max])
    above95 = np.flatnonzero(p >= 0.95 * p_max)
    above55 = np.flatnonzero(p >= 0.55 * p_max)
    n95h = float(n[above95[-1]])
    n_lo = float(n[above55[0]])
    sel = n >= idle_rpm
    ns, ts = n[sel], t[sel]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (ts[1:] + ts[:-1]) * np.diff(ns))])
    total = np.interp(n95h, ns, cum)
    pref = float(np.interp(0.51 * total, cum, ns))
    return EngineSpeeds(idle_rpm=float(idle_rpm), rated_rpm=float(n[i_max]), n95h_rpm=n95h,
                        n_lo_rpm=n_lo, pref_rpm=pref, max_power_w=p_max,
                        max_torque_nm=float(np.max(t)))


def shift_polygons(full_load, idle_rpm: float):
    """Down- and upshift polylines ``(speeds_rpm, torques_nm)`` of VECTO's declaration mode.

    down: (n_idle, 0) -> (n_idle, T_max n_idle / (n_pref + n_lo - n_idle))
          -> ((n_pref + n_lo)/2, T_max)
    up:   (n_pref, 0) -> (n_pref, T_max (n_pref - n_idle)/(n95h - n_idle)) -> (n95h, T_max)
    """
    es = engine_speeds(full_load, idle_rpm)
    tm = es.max_torque_nm
    down = (np.array([es.idle_rpm, es.idle_rpm, 0.5 * (es.pref_rpm + es.n_lo_rpm)]),
            np.array([0.0, tm * es.idle_rpm / (es.pref_rpm + es.n_lo_rpm - es.idle_rpm), tm]))
    up = (np.array([es.pref_rpm, es.pref_rpm, es.n95h_rpm]),
          np.array([0.0, tm * (es.pref_rpm - es.idle_rpm) / (es.n95h_rpm - es.idle_rpm), tm]))
    return down, up
