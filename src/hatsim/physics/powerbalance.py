"""Power balance of the constant-speed (quasi-static) model: Eqs. 7-15 of the paper.

References
----------
.. [1] COB 2021, "Dynamic model of a hybrid articulated truck for energy management",
   Eqs. 7-15 (``shared/seed/000_a9eab88928232d92.txt``).

Notes
-----
Slips in the paper's text, handled here on purpose:

* ``P_r`` names both the rolling-resistance power (Eq. 11) and the power the trailer motor
  must give (Eq. 13). hatsim calls the first :func:`rolling_power` and the second
  :func:`em_wheel_power` (the e-axle's power at the trailer wheels).
* In Eqs. 14-15 the slope term (W_1 + W_2) g sin(theta) appears without a speed factor, so it
  would be a force added to powers. Eq. 10 defines P_s = Q_s V_t, which is what hatsim uses.
* Eq. 7 gives the power at the wheels from the engine through gearbox and differential; the
  same chain (a reduction gear and a differential) lies between the trailer motor and its
  wheels, so the motor's shaft power is the wheel power divided by that efficiency when it
  drives and multiplied by it when it brakes (:func:`em_shaft_power`).

Every function is plain numpy arithmetic registered with numba's ``register_jitable``: it works
on arrays over a whole route and compiles unchanged into the time-domain kernel.
"""

from __future__ import annotations

import numpy as np
from hatsim._jit import register_jitable

from hatsim.physics.loads import (aero_drag_force, normal_weight, rolling_coefficient,
                                  rolling_force, slope_force, wheel_tangential_speed)


@register_jitable
def aero_power(speed_mps, cd_area_m2, air_density_kg_m3):
    """P_a = Q_a V_r, Eq. 9 [W]."""
    return aero_drag_force(speed_mps, cd_area_m2, air_density_kg_m3) * speed_mps


@register_jitable
def slope_power(mass_kg, slope_rad, wheel_speed_mps, gravity_mps2=9.81):
    """P_s = Q_s V_t, Eq. 10 [W] (V_t the wheel's tangential speed, Eq. 12)."""
    return slope_force(mass_kg, slope_rad, gravity_mps2) * wheel_speed_mps


@register_jitable
def rolling_power(mass_kg, slope_rad, speed_mps, wheel_speed_mps, rr_a, rr_b,
                  gravity_mps2=9.81):
    """P_roll = Q_r V_t, Eq. 11 (the paper's first "P_r") [W]."""
    f = rolling_coefficient(speed_mps, rr_a, rr_b)
    return rolling_force(normal_weight(mass_kg, slope_rad, gravity_mps2), f) * wheel_speed_mps


@register_jitable
def road_power(speed_mps, slope_rad, mass_kg, cd_area_m2, air_density_kg_m3, rr_a, rr_b,
               slip=0.0, gravity_mps2=9.81):
    """Effective power at the wheels on a road of angle theta, P_e (Eq. 15 with Eq. 10) [W].

    P_e = Q_a V_r + Q_s V_t + Q_r V_t, V_t = V_r / (1 - e).
    """
    vt = wheel_tangential_speed(speed_mps, slip)
    return (aero_power(speed_mps, cd_area_m2, air_density_kg_m3)
            + slope_power(mass_kg, slope_rad, vt, gravity_mps2)
            + rolling_power(mass_kg, slope_rad, speed_mps, vt, rr_a, rr_b, gravity_mps2))


@register_jitable
def flat_road_power(speed_mps, mass_kg, cd_area_m2, air_density_kg_m3, rr_a, rr_b,
                    slip=0.0, gravity_mps2=9.81):
    """Power at the wheels on a flat road, P_c (Eq. 14: Eq. 15 at theta = 0) [W]."""
    return road_power(speed_mps, 0.0 * speed_mps, mass_kg, cd_area_m2, air_density_kg_m3,
                      rr_a, rr_b, slip, gravity_mps2)


@register_jitable
def em_wheel_power(road_power_w, flat_power_w):
    """Power the trailer axle must give at its wheels, P_e - P_c (the paper's Eq. 13 "P_r") [W].

    Positive on climbs (traction), negative on descents (braking assist).
    """
    return road_power_w - flat_power_w


@register_jitable
def lossy_transfer(power_w, efficiency):
    """Power on the source side of a lossy link for ``power_w`` on the sink side [W].

    A gear, a differential or a motor loses power whichever way it flows: P / eta when the
    power flows forward (P >= 0), P eta when it flows back (P < 0). Written without branches so
    that it works on arrays and, compiled, on scalars.
    """
    return np.maximum(power_w, 0.0) / efficiency + np.minimum(power_w, 0.0) * efficiency


@register_jitable
def engine_power_from_wheel(wheel_power_w, gearbox_efficiency, differential_efficiency):
    """Engine power P_m that gives ``wheel_power_w`` at the wheels, inverse of Eq. 7 [W].

    P_c = P_m eta_cx eta_diff  =>  P_m = P_c / (eta_cx eta_diff) for traction; when the wheels
    drive the engine (negative power) the losses act the other way, P_m = P_c eta_cx eta_diff.
    """
    return lossy_transfer(wheel_power_w, gearbox_efficiency * differential_efficiency)


@register_jitable
def em_shaft_power(wheel_power_w, drive_efficiency):
    """Motor shaft power for a given trailer-wheel power [W].

    The reduction gear and differential of the e-axle (efficiency ``drive_efficiency``) lose
    power both ways: P_shaft = P_wheel / eta when driving, P_wheel eta when braking.
    """
    return lossy_transfer(wheel_power_w, drive_efficiency)


@register_jitable
def electric_power(shaft_power_w, electric_efficiency):
    """DC power of motor and inverter for a shaft power [W]: P/eta motoring, P eta generating."""
    return lossy_transfer(shaft_power_w, electric_efficiency)


@register_jitable
def wheel_force(wheel_power_w, wheel_speed_mps):
    """Longitudinal tyre force from power at the wheel, T = P / V_t [N] (the paper's T_2, T_3
    are forces, Fig. 2)."""
    return wheel_power_w / wheel_speed_mps


@register_jitable
def wheel_torque(force_n, rolling_radius_m):
    """Torque at the wheel radius that gives a tyre force, T = F r [N m]."""
    return force_n * rolling_radius_m
