"""Axles and tyres: normal loads with load transfer, rolling resistance, adhesion and slip.

- Normal loads N1..N3 from :func:`hatsim.physics.axles.axle_loads` (quasi-static pitch
  balance of tractor and trailer, Fig. 2 of the paper), with the previous step's acceleration,
  the drag split between tractor and trailer, and the previous step's net road force on the
  trailer tyres (e-axle force less their rolling resistance and brake share), which acts
  through the kingpin height.
- Rolling resistance per axle f_i N_i with f = a + b (V/100)^2 (Eq. 6); the grade force
  m g sin(theta) (Eq. 4); drag from the drag-area curve (Eqs. 2-3).
- Adhesion mu N on the driven axles; longitudinal slip e = (Fx/Fz)/C (the linear range of
  the brush model) feeding the wheels' tangential speed V_t = V / (1 - e) (Eq. 12).
"""

from __future__ import annotations

from hatsim.physics.loads import (aero_drag_force, linear_slip, rolling_coefficient,
                                  slope_force)
from hatsim.sim.compiled import axle_loads, inline, interp1


@inline
def axle_loads_at(p, th, accel, f_aero, x3):
    """N1, N2, N3 and the kingpin's pull Fx [N] of the truck on angle th, accelerating, with
    drag f_aero split by ``aero_trailer_share`` (tractor / trailer) and the net road force x3
    on the trailer tyres (e-axle force less their rolling resistance and brake share,
    positive forward). Fx > 0: the tractor pulls the trailer (the drawbar pull a kingpin
    sensor measures)."""
    ax = p.axles
    d2 = ax.aero_trailer_share * f_aero
    nn = axle_loads(ax.m_tractor_kg, ax.m_trailer_kg, ax.wheelbase_m, ax.tractor_cog_x_m,
                    ax.tractor_cog_h_m, ax.fifth_wheel_x_m, ax.fifth_wheel_h_m,
                    ax.kingpin_to_axle_m, ax.trailer_cog_x_m, ax.trailer_cog_h_m, th, accel,
                    f_aero - d2, d2, ax.aero_height_m, p.vehicle.gravity_mps2, x3)
    return nn[0], nn[1], nn[2], nn[4]


@inline
def resistances(p, aero, st, sv):
    """Drag, normal loads, rolling and grade resistance at the predicted mid-step speed, and
    the tractive force the driver's command needs (fills the step record)."""
    v = st.vehicle.speed_mps
    a_cmd = sv.accel_cmd_mps2
    dt = sv.dt_s
    th = sv.slope_rad
    ax = p.axles
    v_mid = max(v + 0.5 * a_cmd * dt, 0.0)
    cda = interp1(v_mid, aero.speed_mps, aero.cda_m2)
    f_aero = aero_drag_force(v_mid, cda, p.vehicle.air_density_kg_m3)
    # load transfer from the previous step's acceleration and trailer tyre force
    n1, n2, n3, fx = axle_loads_at(p, th, st.vehicle.accel_prev_mps2, f_aero,
                                   st.vehicle.trailer_force_prev_n)
    f_roll3 = rolling_coefficient(v_mid, ax.rr_a3, ax.rr_b3) * n3
    f_roll = (rolling_coefficient(v_mid, ax.rr_a1, ax.rr_b1) * n1
              + rolling_coefficient(v_mid, ax.rr_a2, ax.rr_b2) * n2 + f_roll3)
    f_grade = slope_force(p.vehicle.mass_kg, th, p.vehicle.gravity_mps2)
    f_res = f_aero + f_roll + f_grade
    sv.speed_mid_mps = v_mid
    sv.aero_force_n = f_aero
    sv.n1_n = n1
    sv.n2_n = n2
    sv.n3_n = n3
    sv.kingpin_fx_n = fx
    sv.rolling3_force_n = f_roll3
    sv.rolling_force_n = f_roll
    sv.grade_force_n = f_grade
    sv.resist_force_n = f_res
    sv.demand_force_n = p.vehicle.inertial_mass_kg * a_cmd + f_res


@inline
def slip_spin_up_torque(f, f_adh, slip_k, v_end, e0, normal_n, stiffness):
    """Engine torque [N m] that spinning the drive wheels up from slip ``e0`` to the slip of
    force ``f`` [N] takes within the step: slip_k max(v_end, 0) (1/(1 - e(f)) - 1/(1 - e0)),
    e(f) the tyre's slip at the force held within the adhesion +-``f_adh`` [N]
    (:func:`held_slip`, normal load ``normal_n``), ``slip_k`` = I k / dt (zero without tyre
    slip) and ``v_end`` the speed the step ends with at that force [m/s]."""
    slip_c = slip_k * max(v_end, 0.0)
    if slip_c == 0.0:
        return 0.0
    e = held_slip(f, f_adh, normal_n, stiffness)
    return slip_c * (1.0 / (1.0 - e) - 1.0 / (1.0 - e0))


@inline
def bounded_slip(force_n, normal_n, stiffness):
    """Linear tyre slip of a force, limited to +-0.5 [-]."""
    return min(max(linear_slip(force_n, normal_n, stiffness), -0.5), 0.5)


@inline
def held_slip(force_n, adhesion_n, normal_n, stiffness):
    """:func:`bounded_slip` of a force held within the adhesion +-``adhesion_n`` [-]."""
    return bounded_slip(min(max(force_n, -adhesion_n), adhesion_n), normal_n, stiffness)
