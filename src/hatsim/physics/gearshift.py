"""Characteristic engine speeds and gear-shift polygons from a full-load curve.

The construction is VECTO's declaration-mode one (VECTO 3.0.1, ``FullLoadCurve.cs``,
``EngineFullLoadCurve.cs``, ``DeclarationData.Gearbox.ComputeShiftPolygon``, as set down in
``shared/data/vecto/VECTO-3.0.1-NOTES.md`` §4.2-4.6). It gives sensible speed-and-torque shift
lines with hysteresis for any diesel truck engine, so hatsim uses it as its default gearbox
logic, not only for VECTO jobs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hatsim.errors import HatsimInputError

CLUTCH_NORM_SPEED = 0.03
"""Normalised gearbox input speed below which the clutch slips (notes §4.3), ``Constants.cs``."""
PREFERRED_SPEED_SHARE = 0.51
"""Share of the torque integral idle..n95h that defines the preferred speed (notes §4.2)."""
N95H_POWER_SHARE = 0.95
NLO_POWER_SHARE = 0.55


@dataclass(frozen=True)
class EngineCharacteristics:
    """Characteristic speeds from the full-load curve, with VECTO's definitions (notes §4.2)."""

    rated_speed_rpm: float
    """Speed of maximum power."""
    max_power_w: float
    max_torque_nm: float
    n95h_rpm: float
    """Highest speed with 95 % of the maximum power."""
    n_lo_rpm: float
    """Lowest speed with 55 % of the maximum power."""
    n_pref_rpm: float
    """Speed at which the torque integral from idle reaches 51 % of that from idle to n95h."""
    shift_down: list[tuple[float, float]] = field(default_factory=list)
    """Downshift line [(rpm, Nm), ...] (notes §4.5)."""
    shift_up: list[tuple[float, float]] = field(default_factory=list)
    """Upshift line [(rpm, Nm), ...]."""
    emergency_upshift_rpm: float = 0.0
    """1.2 n_rated - 0.2 n_idle (notes §4.6)."""
    clutch_slip_speed_rpm: float = 0.0
    """Gearbox input speed below which the clutch slips, n_idle + 0.03 (n_rated - n_idle)."""


def _segments(n, t):
    for i in range(len(n) - 1):
        n0, n1, t0, t1 = float(n[i]), float(n[i + 1]), float(t[i]), float(t[i + 1])
        k = (t1 - t0) / (n1 - n0)
        yield n0, n1, t0, k


def _speeds_at_power(n, t, p_w) -> list[float]:
    """All speeds where the full-load power T(n) n pi/30 equals ``p_w`` (T linear per segment)."""
    c = p_w * 30.0 / math.pi  # T n = c
    out = []
    for n0, n1, t0, k in _segments(n, t):
        d = t0 - k * n0  # T = k n + d
        if abs(k) < 1e-12:
            roots = [c / d] if d > 0 else []
        else:
            disc = d * d + 4 * k * c
            roots = [] if disc < 0 else [(-d + s * math.sqrt(disc)) / (2 * k) for s in (1, -1)]
        out += [r for r in roots if n0 - 1e-9 <= r <= n1 + 1e-9]
    return sorted(out)


def engine_characteristics(speed_rpm, full_load_nm, idle_rpm: float) -> EngineCharacteristics:
    """Rated speed, P_max, n95h, n_lo, n_pref and the shift polygons from a full-load curve.

    Follows VECTO's definitions (``FullLoadCurve.cs``, ``EngineFullLoadCurve.cs``,
    ``DeclarationData.cs`` ``Gearbox.ComputeShiftPolygon``; notes §4.2, §4.5): the torque is
    linear in speed between points, so the power is quadratic per segment and each level is
    solved exactly. n_pref is solved exactly also on sloped segments (VECTO's branch for those
    is wrong, notes §4.2; it gives the same result on this engine's flat segment).
    """
    n = np.asarray(speed_rpm, float)
    t = np.asarray(full_load_nm, float)
    best_p, best_n = -1.0, n[0]
    for n0, n1, t0, k in _segments(n, t):
        cand = [n0, n1]
        if k < 0:
            nstar = -(t0 - k * n0) / (2 * k)
            if n0 < nstar < n1:
                cand.append(nstar)
        for x in cand:
            p = (t0 + k * (x - n0)) * x * math.pi / 30.0
            if p > best_p:
                best_p, best_n = p, x
    if best_p <= 0.0:
        raise HatsimInputError("full-load torque is nowhere positive", field="full_load")
    hi = _speeds_at_power(n, t, N95H_POWER_SHARE * best_p)
    lo = _speeds_at_power(n, t, NLO_POWER_SHARE * best_p)
    if not lo:
        p0 = t[0] * n[0] * math.pi / 30.0
        raise HatsimInputError(
            f"full-load curve starts at {n[0]:g} rpm with {p0 / 1e3:.1f} kW, already above "
            f"{NLO_POWER_SHARE:.0%} of its maximum {best_p / 1e3:.1f} kW: the shift polygons "
            "need the speed n_lo where the power rises through that share (VECTO's "
            "FullLoadCurve; the curve must start near idle)", field="full_load")
    n95h = max(hi)
    n_lo = min(lo)
    grid = np.unique(np.concatenate([[idle_rpm, n95h], n[(n > idle_rpm) & (n < n95h)]]))
    tq = np.interp(grid, n, t)
    trapezoid = getattr(np, "trapezoid", None) or np.trapz
    target = PREFERRED_SPEED_SHARE * float(trapezoid(tq, grid))
    acc = 0.0
    n_pref = n95h
    for i in range(grid.size - 1):
        a, b, ta, tb = grid[i], grid[i + 1], tq[i], tq[i + 1]
        area = 0.5 * (ta + tb) * (b - a)
        if acc + area >= target:
            rem = target - acc
            k = (tb - ta) / (b - a)
            if abs(k) < 1e-12:
                x = rem / ta
            else:  # ta x + k x^2/2 = rem
                x = (-ta + math.sqrt(ta * ta + 2 * k * rem)) / k
            n_pref = float(a + x)
            break
        acc += area
    t_max = float(t.max())
    down = [(idle_rpm, 0.0), (idle_rpm, t_max * idle_rpm / (n_pref + n_lo - idle_rpm)),
            ((n_pref + n_lo) / 2.0, t_max)]
    up = [(n_pref, 0.0), (n_pref, t_max * (n_pref - idle_rpm) / (n95h - idle_rpm)),
          (n95h, t_max)]
    return EngineCharacteristics(
        rated_speed_rpm=float(best_n), max_power_w=float(best_p), max_torque_nm=t_max,
        n95h_rpm=float(n95h), n_lo_rpm=float(n_lo), n_pref_rpm=n_pref,
        shift_down=[(float(a), float(b)) for a, b in down],
        shift_up=[(float(a), float(b)) for a, b in up],
        emergency_upshift_rpm=1.2 * float(best_n) - 0.2 * idle_rpm,
        clutch_slip_speed_rpm=idle_rpm + CLUTCH_NORM_SPEED * (float(best_n) - idle_rpm))
