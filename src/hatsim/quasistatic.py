"""The paper's constant-speed model over a whole route (Eqs. 7-20), vectorised.

The truck holds one speed; the engine gives the flat-road power P_c (Eq. 14) everywhere and the
trailer's e-axle the difference P_e - P_c (Eq. 13): zero on the flats (Eqs. 16, 18, 20),
traction on the hill (Eq. 17), braking assist on the downhill (Eq. 19). There is no
regeneration in the paper: the negative energy is reported, not stored.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.kpis import quasistatic_kpis
from hatsim.physics import powerbalance as pb
from hatsim.physics.loads import wheel_tangential_speed
from hatsim.road import Route
from hatsim.vehicle import Truck

if TYPE_CHECKING:
    import pandas as pd


@dataclass(frozen=True)
class QuasiStaticResult:
    """Series over the route (``series``, one row per route sample) and scalar KPIs."""

    series: pd.DataFrame
    kpis: dict


def mean_rolling_constants(truck: Truck) -> tuple[float, float]:
    """Load-weighted Eq. 6 constants over the three axle groups (equal for the paper)."""
    groups = (truck.tyres_front, truck.tyres_drive, truck.tyres_trailer)
    if all(g.rr_a == groups[0].rr_a and g.rr_b == groups[0].rr_b for g in groups):
        return groups[0].rr_a, groups[0].rr_b
    from hatsim.physics.axles import static_axle_loads  # geometry only when tyres differ

    n1, n2, n3 = static_axle_loads(truck)[:3]
    w = np.array([n1, n2, n3]) / (n1 + n2 + n3)
    return (float(sum(wi * g.rr_a for wi, g in zip(w, groups))),
            float(sum(wi * g.rr_b for wi, g in zip(w, groups))))


def cd_area_curve(truck: Truck) -> tuple[np.ndarray, np.ndarray]:
    """Drag area against speed as (speed [m/s], C_x A [m^2]) arrays, held constant beyond
    the ends: the CdA table when the truck has one, else the constant cd A."""
    if truck.aero.cda_table is not None:
        t = np.asarray(truck.aero.cda_table, float)
        return t[:, 0].copy(), t[:, 1].copy()
    return np.array([0.0, 1.0]), np.full(2, truck.aero.cd * truck.aero.frontal_area_m2)


def cd_area(truck: Truck, speed_mps) -> np.ndarray:
    """Drag area C_x A [m^2] at ``speed_mps`` (:func:`cd_area_curve`)."""
    return np.interp(speed_mps, *cd_area_curve(truck))


def run_quasistatic(truck: Truck, route: Route, speed_mps: float) -> QuasiStaticResult:
    """Evaluate the paper's model at constant ``speed_mps`` over ``route``.

    Parameters
    ----------
    truck : Truck
    route : Route
    speed_mps : float
        Constant speed V_r, (0, 60] [m/s].

    Returns
    -------
    QuasiStaticResult
        ``series`` columns (SI): distance_m, elevation_m, grade, slope_rad, aero_power_w,
        slope_power_w, rolling_power_w, road_power_w (P_e), flat_power_w (P_c),
        engine_power_w (P_m, Eq. 7), em_wheel_power_w (P_e - P_c, Eq. 13),
        em_shaft_power_w, em_electric_power_w, trailer_force_n (T_3), trailer_torque_nm
        (at the wheel radius, whole trailer), trailer_torque_per_axle_nm,
        trailer_torque_per_wheel_nm, tractor_force_n (T_2), tractor_torque_nm.
    """
    if not (np.isfinite(speed_mps) and 0 < speed_mps <= 60):
        raise HatsimInputError(f"speed = {speed_mps!r} m/s is outside the allowed range "
                               "(0, 60] m/s", field="speed_mps")
    v = float(speed_mps)
    theta = route.slope_rad
    m = truck.mass_kg
    g = truck.gravity_mps2
    rho = truck.aero.air_density_kg_m3
    cda = float(cd_area(truck, v))
    a, b = mean_rolling_constants(truck)
    e = truck.tyres_drive.slip
    vt = wheel_tangential_speed(v, e)

    p_a = pb.aero_power(v, cda, rho) + 0.0 * theta
    p_s = pb.slope_power(m, theta, vt, g)
    p_r = pb.rolling_power(m, theta, v, vt, a, b, g)
    p_e = p_a + p_s + p_r
    p_c = float(pb.flat_road_power(v, m, cda, rho, a, b, e, g))
    p_em = pb.em_wheel_power(p_e, p_c)
    dl = truck.driveline
    p_m = float(pb.engine_power_from_wheel(p_c, dl.gearbox_efficiency,
                                           dl.differential_efficiency))
    p_shaft = pb.em_shaft_power(p_em, truck.eaxle.drive_efficiency)
    p_elec = pb.electric_power(p_shaft, truck.eaxle.electric_efficiency)
    vt3 = wheel_tangential_speed(v, truck.tyres_trailer.slip)
    f3 = pb.wheel_force(p_em, vt3)
    t3 = pb.wheel_torque(f3, truck.tyres_trailer.rolling_radius_m)
    f2 = float(pb.wheel_force(p_c, vt))
    t2 = pb.wheel_torque(f2, truck.tyres_drive.rolling_radius_m)

    import pandas as pd      # here: the simulator imports this module for cd_area_curve alone

    s = route.distance_m
    series = pd.DataFrame({
        "distance_m": s, "elevation_m": route.elevation_m, "grade": route.grade,
        "slope_rad": theta, "aero_power_w": p_a, "slope_power_w": p_s,
        "rolling_power_w": p_r, "road_power_w": p_e, "flat_power_w": np.full_like(s, p_c),
        "engine_power_w": np.full_like(s, p_m), "em_wheel_power_w": p_em,
        "em_shaft_power_w": p_shaft, "em_electric_power_w": p_elec,
        "trailer_force_n": f3, "trailer_torque_nm": t3,
        "trailer_torque_per_axle_nm": t3 / truck.trailer.axles,
        "trailer_torque_per_wheel_nm": t3 / truck.tyres_trailer.wheels,
        "tractor_force_n": np.full_like(s, f2), "tractor_torque_nm": np.full_like(s, t2),
    })
    kpis = quasistatic_kpis(series, truck, route, v)
    return QuasiStaticResult(series=series, kpis=kpis)
