"""Integrating a step, and its powers.

Each step has a constant acceleration a over dt: v2 = v1 + a dt, ds = (v1 + v2)/2 dt. Forces
are evaluated at the predicted mid-step speed; every power written out is the step's mean
(force x mean speed), so sum(P dt) is the step's work and the energy balance closes to
round-off: engine + motor = kinetic + potential + aero + rolling + brake + losses.
"""

from __future__ import annotations

from hatsim.physics.fuel_lookup import fuel_rate
from hatsim.physics.loads import linear_slip, wheel_tangential_speed
from hatsim.sim.compiled import inline
from hatsim.sim.components import battery, eaxle
from hatsim.sim.components.brakes import (RET_PRIMARY, RET_SECONDARY, retarder_torque,
                                          service_brake_force)
from hatsim.sim.components.driver import MODE_BRAKE


@inline
def integrate(p, st, sv):
    """Acceleration, end speed, mean speeds and the tyres' new slip of the step (fills the
    step record and the tyres' state; a truck that comes to rest within the step ends it
    there, and one that cannot move off is held by its brakes)."""
    m_in = p.vehicle.inertial_mass_kg
    v = st.vehicle.speed_mps
    dt = sv.dt_s
    f2 = sv.tractor_force_n
    f3 = sv.trailer_force_n
    f_res = sv.resist_force_n
    f_brake = sv.brake_force_n
    a = (f2 + f3 - f_res - f_brake) / m_in
    v2 = v + a * dt
    if v2 < 0.0:
        if v <= 1e-9:
            # at rest and unable to move off (grade, adhesion): the brakes hold the truck,
            # which does no work; time goes on
            v2 = 0.0
            a = 0.0
            f_brake = 0.0
            f_res = f2 + f3
            sv.grade_force_n = f_res - sv.aero_force_n - sv.rolling_force_n
        else:
            # the truck comes to rest within the step (brakes then hold it)
            dt = -v / a
            v2 = 0.0
            a = (v2 - v) / dt
            f_brake = service_brake_force(f2 + f3, f_res, m_in, a)
    if v2 < 1e-3 and sv.mode == MODE_BRAKE:
        v2 = 0.0
        a = (v2 - v) / dt
        f_brake = service_brake_force(f2 + f3, f_res, m_in, a)
    # slip update (explicit: the step's forces give the slip at its end); the wheels' mean
    # tangential speed is the mean of their start and end speeds, so that with the clutch
    # closed the gearbox input's mean speed is the engine's
    ty = st.tyres
    e2_0 = ty.slip2
    e3_0 = ty.slip3
    if p.axles.tyre_slip > 0:
        e2 = linear_slip(f2, sv.n2_n, p.axles.slip_stiffness2)
        e3 = linear_slip(f3, sv.n3_n * p.axles.driven_share3, p.axles.slip_stiffness3)
        ty.slip2 = min(max(e2, -0.5), 0.5)
        ty.slip3 = min(max(e3, -0.5), 0.5)
    sv.wheel2_mean_mps = 0.5 * (wheel_tangential_speed(v, e2_0)
                                + wheel_tangential_speed(v2, ty.slip2))
    sv.wheel3_mean_mps = 0.5 * (wheel_tangential_speed(v, e3_0)
                                + wheel_tangential_speed(v2, ty.slip3))
    sv.dt_s = dt
    sv.accel_mps2 = a
    sv.speed_end_mps = v2
    sv.speed_mean_mps = 0.5 * (v + v2)
    sv.resist_force_n = f_res
    sv.brake_force_n = f_brake


@inline
def powers(p, tb, st, sv, row):
    """The engine's speed at the step's end and every power of the step, written to ``row``
    (the engine's speed state is its end-of-step speed, so that its step mean is the gearbox
    input's mean speed with the clutch closed and the flywheel power
    I (w_end^2 - w_start^2)/(2 dt) is I w a k, as the limits assumed)."""
    g = st.gearbox
    gb = tb.gearbox
    rt = tb.brakes
    ratios = gb.ratios
    dt = sv.dt_s
    vbar = sv.speed_mean_mps
    vb_t2 = sv.wheel2_mean_mps
    vb_t3 = sv.wheel3_mean_mps
    f2 = sv.tractor_force_n
    f3 = sv.trailer_force_n
    t_in = sv.gearbox_in_torque_nm
    t_ax_in = sv.axle_in_torque_nm
    w_e = st.engine.speed_radps
    w_e_new = sv.engine_speed_end_radps
    r2 = p.axles.radius2_m
    ia = p.gearbox.axle_ratio
    I_e = p.engine.inertia_kgm2
    p_aux = p.engine.aux_power_w
    w_idle = p.engine.idle_speed_radps
    in_shift = sv.in_shift
    clutch = g.clutch
    gear = g.gear
    # powers over the step (at the step-mean speed)
    w_wheel2 = vb_t2 / r2
    w_axin = w_wheel2 * ia
    w_in_m = w_axin * ratios[gear]
    w_ax_end = wheel_tangential_speed(sv.speed_end_mps, st.tyres.slip2) / r2 * ia
    if in_shift:
        w_e_new = max(w_e + (w_ax_end * ratios[g.shift_target] - w_e) * g.shift_frac, w_idle)
    if clutch == 0 or in_shift:
        # only a secondary retarder turns: the wheels drive it through the axle
        t_r = retarder_torque(p, w_axin, rt.retarder_speed_radps,
                              rt.retarder_torque_nm) if f2 < 0.0 else 0.0
        p_lret = t_r * w_axin
        p_lax = -f2 * r2 * w_wheel2 - p_lret
        p_lgb = 0.0
        p_clutch_in = 0.0
        p_lcl = 0.0
    else:
        p_lax = t_ax_in * w_axin - f2 * r2 * w_wheel2
        if p.brakes.retarder == RET_SECONDARY:
            p_lret = retarder_torque(p, w_axin, rt.retarder_speed_radps,
                                     rt.retarder_torque_nm) * w_axin
        elif p.brakes.retarder == RET_PRIMARY:
            p_lret = retarder_torque(p, w_in_m, rt.retarder_speed_radps,
                                     rt.retarder_torque_nm) * w_in_m
        else:
            p_lret = 0.0
        p_lgb = t_in * w_in_m - t_ax_in * w_axin - p_lret
        if clutch == 1:
            # the engine runs up towards the slip speed with what the clutch leaves it, and
            # turns with the gearbox input once that reaches it (the clutch locks)
            w_run = max(p.gearbox.clutch_slip_speed_radps, w_e)
            if sv.lock:                            # the limit was read for the lock
                w_run = w_e
            elif I_e > 0.0:
                w_run = min(w_run, w_e + sv.slip_room_nm * dt / I_e)
            w_e_new = max(w_run, w_ax_end * ratios[gear])
            # a slipping clutch dissipates T (w_engine - w_gearbox) while it drives; with drag
            # torque (braking towards a stop) it is taken as power-conserving, as in VECTO,
            # rather than as a negative loss
            if p.gearbox.clutch_loss > 0 and t_in > 0.0:
                # at the engine's mean speed (no loss where it ran below the gearbox's)
                p_clutch_in = t_in * max(0.5 * (w_e + w_e_new), w_in_m)
                p_lcl = p_clutch_in - t_in * w_in_m
            else:
                p_clutch_in = t_in * w_in_m
                p_lcl = 0.0
        else:
            # (never below idle: where the input falls below it, e.g. the truck coming to
            # rest within the step, the clutch opens)
            w_e_new = max(w_ax_end * ratios[gear], w_idle)
            p_clutch_in = t_in * w_in_m
            p_lcl = 0.0
    if I_e > 0.0:
        # the engine's speed changes no faster than its torque range allows (a jump, as at a
        # short step that ends at rest, would be an unbounded flywheel power)
        dw_max = p.engine.torque_span_nm * dt / I_e
        w_e_new = min(max(w_e_new, w_e - dw_max), w_e + dw_max)
    w_bar_e = 0.5 * (w_e + w_e_new)
    p_fly = 0.5 * I_e * (w_e_new * w_e_new - w_e * w_e) / dt
    p_eng = p_clutch_in + p_aux + p_fly
    t_e = p_eng / max(w_bar_e, 1.0)
    p_shaft, p_lem, p_elec, t_m = eaxle.step_powers(p, tb, st, f3, vb_t3, dt)
    row.em_thermal_state = st.eaxle.thermal
    (row.battery_power_w, row.battery_current_a, row.battery_loss_w,
     row.battery_chemical_power_w, row.em_dump_power_w,
     row.dc_aux_power_w) = battery.step(p, tb, st, p_elec, dt)
    row.soc = st.battery.soc
    row.em_loss_w = p_elec - p_shaft
    p_slip = f2 * (vb_t2 - vbar) + f3 * (vb_t3 - vbar)
    sv.engine_speed_end_radps = w_e_new
    row.gear = gear + 1 if clutch > 0 or in_shift else 0
    row.clutch = clutch if not in_shift else 0
    row.engine_speed_radps = w_bar_e
    row.engine_torque_nm = t_e
    row.engine_power_w = p_eng
    row.aux_power_w = p_aux
    row.engine_inertia_power_w = p_fly
    row.em_torque_nm = t_m
    row.em_power_w = p_shaft
    row.em_electric_power_w = p_elec
    row.brake_power_w = sv.brake_force_n * vbar
    row.aero_power_w = sv.aero_force_n * vbar
    row.rolling_power_w = sv.rolling_force_n * vbar
    row.grade_power_w = sv.grade_force_n * vbar
    row.inertia_power_w = p.vehicle.inertial_mass_kg * sv.accel_mps2 * vbar
    row.gearbox_loss_w = p_lgb
    row.axle_loss_w = p_lax
    row.eaxle_loss_w = p_lem
    row.clutch_loss_w = p_lcl
    row.retarder_loss_w = p_lret
    row.slip_loss_w = p_slip
    row.fuel_rate_g_per_s, row.fuel_map_outside = fuel_rate(tb.fuel, w_bar_e, t_e)
