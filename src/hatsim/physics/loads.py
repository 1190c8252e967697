"""Road loads on the truck: Eqs. 2-6 and 12 of the paper (COB 2021).

References
----------
.. [1] COB 2021, "Dynamic model of a hybrid articulated truck for energy management",
   Eqs. 2-6 and 12 (``shared/seed/000_a9eab88928232d92.txt``).

Notes
-----
Every function is plain Python over numpy (so it works on arrays) and is registered with
numba's ``register_jitable``, so the compiled simulation kernel calls the very same source.

The paper calls W_1 and W_2 weights but multiplies them by g (Eqs. 4-5): they are masses, and
the functions here take masses in kg. Its Eq. 1 puts the resistances on the right-hand side with
a plus sign; hatsim writes the balance as m a = F_traction - (Q_a + Q_s + Q_r).
"""

from __future__ import annotations

import numpy as np
from hatsim._jit import register_jitable

KMH_PER_MPS = 3.6


@register_jitable
def dynamic_pressure(speed_mps, air_density_kg_m3):
    """Dynamic pressure q = rho V_r^2 / 2, Eq. 3 [Pa].

    Parameters
    ----------
    speed_mps : float or array
        Real (ground) speed of the truck V_r [m/s].
    air_density_kg_m3 : float
        Air density rho [kg/m^3].
    """
    return 0.5 * air_density_kg_m3 * speed_mps * speed_mps


@register_jitable
def aero_drag_force(speed_mps, cd_area_m2, air_density_kg_m3):
    """Aerodynamic drag Q_a = q C_x A, Eq. 2 [N].

    Parameters
    ----------
    speed_mps : float or array
        V_r [m/s] (still air; the sign of the force follows the sign of V_r squared).
    cd_area_m2 : float or array
        Drag area C_x A [m^2].
    air_density_kg_m3 : float
        rho [kg/m^3].
    """
    return dynamic_pressure(speed_mps, air_density_kg_m3) * cd_area_m2


@register_jitable
def slope_force(mass_kg, slope_rad, gravity_mps2=9.81):
    """Slope resistance Q_s = (W_1 + W_2) g sin(theta), Eq. 4 [N].

    Parameters
    ----------
    mass_kg : float or array
        Total mass W_1 + W_2 (the paper's "weights" are masses) [kg].
    slope_rad : float or array
        Road angle theta, positive uphill [rad].
    gravity_mps2 : float
        g [m/s^2].
    """
    return mass_kg * gravity_mps2 * np.sin(slope_rad)


@register_jitable
def rolling_coefficient(speed_mps, a, b):
    """Speed-dependent rolling coefficient f = a + b (V_r/100)^2 with V_r in km/h, Eq. 6 [-].

    Table 1 of the paper: normal tyres a = 0.0150, b = 0.052; high-hysteresis a = 0.0258,
    b = 0.052. At 80 km/h normal tyres give f = 0.0483.
    """
    v_kmh = speed_mps * KMH_PER_MPS
    return a + b * (v_kmh / 100.0) ** 2


@register_jitable
def rolling_force(normal_load_n, coefficient):
    """Rolling resistance of the load an axle (or the whole truck) carries, f N [N].

    With N = (W_1 + W_2) g cos(theta) this is Eq. 5. Per axle, F_i = f_i N_i (Fig. 2).
    """
    return coefficient * normal_load_n


@register_jitable
def normal_weight(mass_kg, slope_rad, gravity_mps2=9.81):
    """Weight component normal to the road, (W_1 + W_2) g cos(theta) [N] (Eq. 5)."""
    return mass_kg * gravity_mps2 * np.cos(slope_rad)


@register_jitable
def wheel_tangential_speed(speed_mps, slip):
    """Tangential speed of the wheel V_t = V_r / (1 - e), Eq. 12 [m/s].

    Parameters
    ----------
    speed_mps : float or array
        Real speed V_r [m/s].
    slip : float or array
        Longitudinal slip e, 0 <= e < 1 when driving [-].
    """
    return speed_mps / (1.0 - slip)


@register_jitable
def linear_slip(longitudinal_force_n, normal_load_n, slip_stiffness):
    """Longitudinal slip from a linear slip-stiffness tyre model, e = (F_x/F_z)/C [-].

    The linear range of the brush tyre model: F_x = C F_z e, with C the normalised slip
    stiffness (8-12 for truck tyres). Positive when driving, negative when braking. The caller
    limits F_x to the adhesion mu F_z; near that limit the real curve is flatter, so this
    underestimates slip there.
    """
    return longitudinal_force_n / (slip_stiffness * np.maximum(normal_load_n, 1.0))
