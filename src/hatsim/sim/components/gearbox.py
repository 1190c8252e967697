"""Gearbox, final drive and clutch: the loss tables between engine and drive wheels, the AMT's
shift rules, the launch gear and when the clutch slips.

- Losses: per gear and for the axle a table T_in(w_in, T_out) built from a VECTO loss map or
  a constant efficiency (:mod:`hatsim.physics.driveline`), read forward with ``bilinear``
  and backward with ``inverse_torque``.
- Shifts on VECTO's declaration polygons built from the full-load curve
  (:mod:`hatsim.physics.gearshift`), with gear skipping, an early upshift where the torque
  reserve allows, a minimum time between shift starts and a traction interruption. An
  upshift is taken only where the new gear lands outside its downshift zone
  (:func:`lands_in_gear`), as an AMT controller predicts.
- Launch in the highest gear whose full load at the clutch-slip speed gives the launch force
  with the torque reserve (:func:`launch_gear`).
"""

from __future__ import annotations

import math

from numba import njit

from hatsim.sim.compiled import bilinear, curve_torque, inline, interp1, inverse_torque
from hatsim.sim.components.brakes import RET_NONE, retarder_step
from hatsim.sim.components.driver import MODE_BRAKE, MODE_DRIVE, usual_step
from hatsim.physics.loads import wheel_tangential_speed


@inline
def gear_in_torque(gb, g, w_in, t_out):
    """Gearbox input torque for gear g at input speed w_in and output torque t_out [N m]."""
    return bilinear(gb.gear_speed_radps, gb.gear_torque_nm[g], gb.gear_table_nm[g], w_in,
                    t_out)


@inline
def tractor_engine_side(p, gb, f2, v_t2, gear, t_ret_out, t_ret_in):
    """Wheel force f2 of the drive axle -> (gearbox input torque, axle input torque) [N m].

    A retarder's drag: ``t_ret_out`` on the gearbox output (secondary), ``t_ret_in[gear]``
    on its input (primary), both evaluated once per step."""
    r2 = p.axles.radius2_m
    ia = p.gearbox.axle_ratio
    w_wheel = v_t2 / r2
    t_wheel = f2 * r2
    w_ax = w_wheel * ia
    t_ax_in = bilinear(gb.axle_speed_radps, gb.axle_torque_nm, gb.axle_table_nm, w_ax,
                       t_wheel)
    t_in = gear_in_torque(gb, gear, w_ax * gb.ratios[gear], t_ax_in + t_ret_out)
    return t_in + t_ret_in[gear], t_ax_in


@inline
def tractor_wheel_force(p, gb, t_in, v_t2, gear, t_ret_out, t_ret_in):
    """Gearbox input torque -> wheel force of the drive axle (inverse of the loss maps) [N]."""
    r2 = p.axles.radius2_m
    ia = p.gearbox.axle_ratio
    w_ax = v_t2 / r2 * ia
    w_in = w_ax * gb.ratios[gear]
    t_ax_in = inverse_torque(gb.gear_speed_radps, gb.gear_torque_nm[gear],
                             gb.gear_table_nm[gear], w_in, t_in - t_ret_in[gear]) - t_ret_out
    t_wheel = inverse_torque(gb.axle_speed_radps, gb.axle_torque_nm, gb.axle_table_nm, w_ax,
                             t_ax_in)
    return t_wheel / r2


@inline
def gearbox_input_speed(p, v_t2, ratio):
    """Gearbox input (engine) speed [rad/s] at drive-wheel speed v_t2 [m/s] in a gear of
    ``ratio``."""
    return v_t2 / p.axles.radius2_m * p.gearbox.axle_ratio * ratio


@inline
def net_full_load_torque(p, w, en):
    """The stationary full-load torque at engine speed w [rad/s] less the auxiliaries' [N m]."""
    return curve_torque(w, en.full_load_speed_radps, en.full_load_torque_nm) \
        - p.engine.aux_power_w / w


@inline
def _side(w, t, wa, ta, wb, tb):
    # > 0 when (w, t) lies left of / above the directed segment a -> b
    return (wb - wa) * (t - ta) - (tb - ta) * (w - wa)


@inline
def polyline_side(w, t, ws, ts):
    """:func:`_side` of (w, t) against the first non-vertical segment of the polyline
    (ws, ts) whose speed range holds w; 0 where none does."""
    for k in range(ws.size - 1):
        if ws[k] <= w <= ws[k + 1] and ws[k + 1] != ws[k]:
            return _side(w, t, ws[k], ts[k], ws[k + 1], ts[k + 1])
    return 0.0


@inline
def below_line(w, t, ws, ts):
    """True when (w, t) lies left of/above the downshift polyline or below its first speed."""
    if w < ws[0]:
        return True
    if w > ws[ws.size - 1]:
        return False
    return polyline_side(w, t, ws, ts) > 0


@inline
def above_line(w, t, ws, ts):
    """True when (w, t) lies right of/below the upshift polyline or beyond its last speed."""
    if w > ws[ws.size - 1]:
        return True
    if w < ws[0]:
        return False
    return polyline_side(w, t, ws, ts) < 0


@inline
def past_shift_line(gb, up, w, t):
    """Whether input speed w [rad/s] at torque t [N m] is past the upshift line (``up``:
    :func:`above_line`) or the downshift line (:func:`below_line`)."""
    if up:
        return above_line(w, t, gb.up_speed_radps, gb.up_torque_nm)
    return below_line(w, t, gb.down_speed_radps, gb.down_torque_nm)


@inline
def shift_cut(p, tb, st, sv, t_ret_in, dt):
    """The step's length [s] cut to end where the shift rules would first act within it,
    so that they act at the next step's start, not up to a step later (how late would
    otherwise grow with the step).

    That is where the gearbox input crosses a shift line, or, if it is already beyond one
    or crosses it first, where the minimum time between shift starts runs out. The input's
    speed is taken on at the last step's acceleration; accelerating, the upshift line is
    crossed where its rule (:func:`above_line`) starts to hold, decelerating the downshift
    line where :func:`below_line` does, both at the input torque the rules saw in the last
    step (its demanded force at its drive-wheel speed). dt unchanged where neither falls
    within the step, the clutch is not closed or a shift is under way; never cut below a
    tenth of itself."""
    g = st.gearbox
    v = st.vehicle.speed_mps
    a = st.vehicle.accel_prev_mps2
    if g.clutch != 2 or g.shift_left_s > 0.0 or v <= 1.0 or a == 0.0:
        return dt
    t_free = g.last_shift_s + p.gearbox.min_shift_interval_s - st.vehicle.time_s
    gb = tb.gearbox
    gear = g.gear
    up = a > 0.0
    if (up and gear >= gb.ratios.size - 1) or (not up and gear == 0):
        return dt
    e2 = st.tyres.slip2
    w0 = gearbox_input_speed(p, wheel_tangential_speed(v, e2), gb.ratios[gear])
    w1 = gearbox_input_speed(p, wheel_tangential_speed(max(v + a * dt, 0.0), e2),
                             gb.ratios[gear])
    # short of the upshift line's lowest speed, or beyond the downshift line's highest, the
    # rule cannot hold whatever the torque
    if (w1 < gb.up_speed_radps[0]) if up else \
            (w1 > gb.down_speed_radps[gb.down_speed_radps.size - 1]):
        return dt
    t, _ = tractor_engine_side(p, gb, sv.tractor_demand_n, sv.drive_wheel_speed_mps, gear,
                               sv.retarder_out_nm, t_ret_in)
    beyond0 = past_shift_line(gb, up, w0, t)
    beyond1 = past_shift_line(gb, up, w1, t)
    if not beyond1 or (beyond0 and t_free <= 0.0):
        return dt       # no line reached, or the rules judge it at this step's start
    hi = 0.0
    if not beyond0:
        # the crossing, by bisection on the fraction of the step (to 1/4096 of it)
        lo = 0.0
        hi = 1.0
        for _ in range(12):
            x = 0.5 * (lo + hi)
            if past_shift_line(gb, up, w0 + x * (w1 - w0), t):
                hi = x
            else:
                lo = x
    t_act = max(hi * dt, t_free)
    if t_act >= dt:
        return dt
    return max(t_act, 0.1 * dt)


@inline
def lands_in_gear(p, gb, en, g, v_t2_end, f_dem, t_ret_out, t_ret_in, e_land):
    """True when gear g, at the speed the truck will have at the end of the shift's traction
    interruption, runs above idle and stays outside its downshift zone, i.e. where the
    downshift rule would not take the shift back.

    The gear is judged at the force the driver will ask for when that rule can first act,
    the minimum time between shift starts less the interruption after the landing: the
    demanded drive-axle force ``f_dem`` plus what the driver's P control (gain kp_per_s)
    still asks for to regain the ``e_land`` [m/s] lost in neutral, the truck (its inertial
    mass) gaining speed meanwhile with what gear g has beyond ``f_dem`` at its full load.
    With the dynamic (PT1) full load the engine rebuilds its power after the shift from the
    idle full load: that costs the truck (F - F_idle) tau / m of speed (F what is asked
    for), added to what is to regain; a gear that cannot even hold its speed is judged at
    its full load at the speed left after the rebuild. The torque is capped at the full
    load."""
    w_dn_t = gb.down_speed_radps
    w_dn_T = gb.down_torque_nm
    w = gearbox_input_speed(p, v_t2_end, gb.ratios[g])
    if w < p.engine.idle_speed_radps:
        return False
    t_full = net_full_load_torque(p, w, en)
    t, _ = tractor_engine_side(p, gb, f_dem, v_t2_end, g, t_ret_out, t_ret_in)
    if e_land <= 0.0 and p.engine.pt1 <= 0:
        return not below_line(w, min(t, t_full), w_dn_t, w_dn_T)
    m_in = p.vehicle.inertial_mass_kg
    t_wait = max(p.gearbox.min_shift_interval_s - p.gearbox.interruption_s, 0.0)
    t_1, _ = tractor_engine_side(p, gb, f_dem + 1000.0, v_t2_end, g, t_ret_out, t_ret_in)
    dt_df = max((t_1 - t) / 1000.0, 1e-9)              # gearbox input torque per wheel force
    dv_pt1 = 0.0
    if p.engine.pt1 > 0:
        # speed the PT1 rebuild of the engine's power costs: (F - F_idle) tau / m, F the
        # force asked for after the landing (the full load when there is speed to regain)
        w_idle = p.engine.idle_speed_radps
        t_idle_fl = curve_torque(w_idle, en.full_load_speed_radps,
                                 en.full_load_torque_nm) * w_idle / w
        t_ask = t_full if e_land > 0.0 else min(t, t_full)
        dv_pt1 = (max(t_ask - t_idle_fl, 0.0) / dt_df / m_in
                  * interp1(w, en.pt1_speed_radps, en.pt1_tau_s))
    if t >= t_full:
        # no surplus: the gear runs at its full load, at the speed left after the rebuild
        w = gearbox_input_speed(p, v_t2_end - dv_pt1, gb.ratios[g])
        if w < p.engine.idle_speed_radps:
            return False
        t = net_full_load_torque(p, w, en)
    elif e_land + dv_pt1 > 0.0:
        e = e_land + dv_pt1                            # speed to regain [m/s]
        a_sur = (t_full - t) / dt_df / m_in            # what the gear can add [m/s^2]
        kp = p.driver.kp_per_s
        # speed still to regain after t_wait: at a_sur while the P command exceeds it, then
        # exponentially with the gain kp
        if kp <= 0.0:
            a_t = 0.0                                  # no P control: nothing is asked for
        else:
            t_sat = (e - a_sur / kp) / a_sur if kp * e > a_sur else 0.0
            if t_wait <= t_sat:
                e = e - a_sur * t_wait
            else:
                e = min(e, a_sur / kp) * math.exp(-kp * (t_wait - t_sat))
            a_t = min(kp * e, a_sur)
        t = min(t + m_in * a_t * dt_df, t_full)
    return not below_line(w, t, w_dn_t, w_dn_T)


@njit(cache=True)
def choose_gear(p, gb, en, f2_req, v_t2, v_t2_stall, gear, t_ret_out, t_ret_in,
                allow_normal, dv_shift, e_land, v_t2_land, v_t2_hold, w_floor):
    """Shift decision (VECTO-style polygons, gear skipping, early upshift with torque reserve).

    Returns the gear to be in (0-based). ``v_t2`` is the drive wheels' speed the rules see
    (the speed now); ``v_t2_stall`` the one the stall (below idle) check sees (the step's
    predicted mid-speed, so a truck pulling away is not shifted down before it moves).
    ``allow_normal`` False allows only emergency shifts (gearbox input below ``w_floor`` or
    the engine above its upper limit). ``dv_shift`` (<= 0) is what the drive wheels' speed ``v_t2`` loses by the
    end of the traction interruption: the resistances' deceleration times the interruption,
    and the wheels' slip, gone while the clutch is open (the clutch closes at the vehicle's
    speed). An upshift must land the new gear, at that lower speed, outside the zone where
    the downshift rule would take it back (:func:`lands_in_gear`), as an AMT controller
    predicts; otherwise a truck crawling up a steep grade shifts up, loses its speed in
    neutral and shifts down again. ``e_land`` [m/s]: the speed the driver will want back
    after the landing.

    The clutch must stay locked in a gear outside a launch: a gear whose input is below the
    clutch-slip speed slips its clutch (:func:`hatsim.sim.solve.solve`), and the truck would
    crawl in it. ``w_floor`` [rad/s] is the lowest input speed a gear may run at (the idle
    speed, or the clutch-slip speed where the clutch must not slip): below it at
    ``v_t2_stall`` the gearbox shifts down at once, into the highest gear at or above it at
    ``v_t2_land`` (the drive wheels' speed at the end of the interruption); an emergency
    upshift (above the upper limit) only into a gear at or above it at ``v_t2_land``, else
    the gear is held. An upshift (normal or early) is taken only into a gear whose input at
    ``v_t2_hold`` (the speed after the minimum time between shift starts, at the commanded
    deceleration while the driver slows down) is at or above the clutch-slip speed: no
    upshift while braking into a gear the braking takes below it.
    """
    ratios = gb.ratios
    w_up_t = gb.up_speed_radps
    w_up_T = gb.up_torque_nm
    w_dn_t = gb.down_speed_radps
    w_dn_T = gb.down_torque_nm
    ng = ratios.size
    r2 = p.axles.radius2_m
    ia = p.gearbox.axle_ratio
    w_idle = p.engine.idle_speed_radps
    w_emerg = p.gearbox.emergency_upshift_radps
    w_slip = p.gearbox.clutch_slip_speed_radps
    w_hold_ax = v_t2_hold / r2 * ia
    w_wheel_ax = v_t2 / r2 * ia
    w_in = w_wheel_ax * ratios[gear]
    # emergency: below the floor (at the speed ``v_t2_stall``), or above the upper limit
    w_stall_ax = v_t2_stall / r2 * ia
    if w_stall_ax * ratios[gear] < w_floor and gear > 0:
        w_land_ax = min(v_t2_stall, v_t2_land) / r2 * ia
        g = gear - 1
        while g > 0 and w_land_ax * ratios[g] < w_floor:
            g -= 1
        # never into a gear that would run the engine beyond its maximum speed at the speed
        # the truck has now (unless the driver brakes, it rolls on through the interruption
        # rather than slowing down as the landing assumed): the lowest gear below it, or
        # the gear held, its clutch slipping, rather than the engine over-revved
        w_now_ax = max(v_t2, v_t2_stall) / r2 * ia
        while g < gear and w_now_ax * ratios[g] > p.engine.max_speed_radps:
            g += 1
        return g
    if w_in >= w_emerg and gear < ng - 1:
        g = gear + 1
        while g < ng - 1 and w_wheel_ax * ratios[g] >= w_emerg:
            g += 1
        # never into a gear whose input falls below the floor where it lands: it would be
        # shifted down at once after the interruption (on a steep climb, over and over). The
        # gear is held instead; its full load ends at the engine's maximum speed, so the
        # truck goes no faster in it
        w_land_ax = v_t2_land / r2 * ia
        while g > gear and w_land_ax * ratios[g] < w_floor:
            g -= 1
        return g
    if not allow_normal:
        return gear
    # the current gear's operating point, shared by the down- and upshift tests
    t_cur, _ = tractor_engine_side(p, gb, f2_req, v_t2, gear, t_ret_out, t_ret_in)
    # downshift while below the downshift line, never into a gear that would run the engine
    # beyond its maximum speed
    g = gear
    t = t_cur
    w_max = p.engine.max_speed_radps
    while g > 0:
        w = w_wheel_ax * ratios[g]
        if g != gear:
            t, _ = tractor_engine_side(p, gb, f2_req, v_t2, g, t_ret_out, t_ret_in)
        if below_line(w, t, w_dn_t, w_dn_T) and w_wheel_ax * ratios[g - 1] <= w_max:
            g -= 1
        else:
            break
    if g != gear:
        return g
    # upshift while above the upshift line
    t = t_cur
    while g < ng - 1:
        w = w_wheel_ax * ratios[g]
        if g != gear:
            t, _ = tractor_engine_side(p, gb, f2_req, v_t2, g, t_ret_out, t_ret_in)
        if above_line(w, t, w_up_t, w_up_T) and w_hold_ax * ratios[g + 1] >= w_slip and (
                dv_shift >= 0.0 or lands_in_gear(p, gb, en, g + 1, v_t2 + dv_shift, f2_req,
                                                 t_ret_out, t_ret_in, e_land)):
            g += 1
        else:
            break
    if g != gear:
        return g
    # early upshift: one gear, if above idle, not below its downshift line and with reserve
    if g < ng - 1:
        gn = g + 1
        w = w_wheel_ax * ratios[gn]
        if w >= w_idle and w_hold_ax * ratios[gn] >= w_slip:
            t, _ = tractor_engine_side(p, gb, f2_req, v_t2, gn, t_ret_out, t_ret_in)
            t_e = t + p.engine.aux_power_w / max(w, 1.0)
            t_full = curve_torque(w, en.full_load_speed_radps, en.full_load_torque_nm)
            if (not below_line(w, t, w_dn_t, w_dn_T)) \
                    and t_e <= (1.0 - p.gearbox.torque_reserve) * t_full \
                    and (dv_shift >= 0.0 or lands_in_gear(p, gb, en, gn, v_t2 + dv_shift,
                                                          f2_req, t_ret_out, t_ret_in,
                                                          e_land)):
                return gn
    return g


@njit(cache=True)
def launch_gear(p, gb, en, f_need, t_ret_out, t_ret_in):
    """Highest gear whose full load at the clutch-slip speed gives f_need [N] with the torque
    reserve, and in which the launch speed 2 m/s lies above the slip speed (0-based)."""
    ratios = gb.ratios
    ng = ratios.size
    w_slip = p.gearbox.clutch_slip_speed_radps
    for g in range(ng - 1, -1, -1):
        t_avail = (curve_torque(w_slip, en.full_load_speed_radps, en.full_load_torque_nm)
                   - p.engine.aux_power_w / w_slip) * (1.0 - p.gearbox.torque_reserve)
        f = tractor_wheel_force(p, gb, t_avail, 0.01, g, t_ret_out, t_ret_in)
        w_at_2 = 2.0 / p.axles.radius2_m * p.gearbox.axle_ratio * ratios[g]
        if f >= f_need and w_at_2 >= w_slip:
            return g
    return 0


@inline
def decide(p, tb, st, sv, t_ret_in):
    """The gearbox's decision before the step: the retarder's drag at this speed, the shift
    rules (every ``shift_check_interval_s``; emergency shifts every step) and, from rest,
    the launch gear with the clutch starting to slip (fills the step record)."""
    gb = tb.gearbox
    en = tb.engine
    g = st.gearbox
    v = st.vehicle.speed_mps
    t = st.vehicle.time_s
    dt = sv.dt_s
    a_cmd = sv.accel_cmd_mps2
    mode = sv.mode
    e2 = st.tyres.slip2
    m_in = p.vehicle.inertial_mass_kg
    r2 = p.axles.radius2_m
    ia = p.gearbox.axle_ratio
    f3 = sv.trailer_force_n
    f_res = sv.resist_force_n
    v_t2 = wheel_tangential_speed(sv.speed_mid_mps, e2)
    f2_req = sv.demand_force_n - f3
    # the acceleration the truck has had (the last step's, between 0 and the command):
    # where the command is more than the engine gives at its full load, what the step will
    # come close to
    a_prev = st.vehicle.accel_prev_mps2
    a_est = min(max(a_prev, 0.0), a_cmd) if a_cmd > 0.0 else a_cmd
    t_ret_out = 0.0
    if p.brakes.retarder != RET_NONE:
        retarder_step(p, v_t2 / r2 * ia, gb.ratios, tb.brakes.retarder_speed_radps,
                      tb.brakes.retarder_torque_nm, t_ret_in)
        t_ret_out = t_ret_in[gb.ratios.size]
    in_shift = g.shift_left_s > 0.0
    # the shift rules run every shift_check_interval_s seconds (emergency shifts every step)
    allow = (t - g.last_shift_s) >= p.gearbox.min_shift_interval_s and t >= g.next_check_s
    if allow:
        g.next_check_s = t + p.gearbox.shift_check_interval_s
    # the rules run with the clutch closed, and with it slipping except in a launch from rest
    # that the driver drives on (the launch gear is held until the clutch locks); a clutch
    # that slips outside a launch must not block the downshift out of its gear
    if (not in_shift) and v > 1.0 and (g.clutch == 2 or (
            g.clutch == 1 and (a_cmd <= 0.0 or g.launch == 0))):
        # an upshift is judged where it lands: at the speed left after the interruption,
        # and (driving) with what the driver asks for to regain it by the time the
        # downshift rule can first act (the minimum time between shift starts)
        t_int = p.gearbox.interruption_s
        dv_roll = min((f3 - f_res) / m_in, 0.0) * t_int
        e_land = -dv_roll if (mode == MODE_DRIVE and not st.driver.latched) else 0.0
        # the controller sees the drive wheels' mid-step speed at the acceleration the
        # truck has (a_est), not at the commanded one; the stall check keeps the commanded
        # mid-speed
        v_t2_now = wheel_tangential_speed(max(v + 0.5 * a_est * dt, 0.0), e2)
        # where the clutch must not slip (outside a launch, above the speed at which braking
        # opens it) a gear's input may not fall below the clutch-slip speed; it is judged at
        # the speed left after the interruption (braking on through it) and, for an
        # upshift, after the minimum time between shift starts at the commanded deceleration
        dv_wheel = min(v - v_t2_now, 0.0)
        a_dec = min(a_cmd, 0.0)
        dv_land = min(dv_roll, a_dec * t_int) + dv_wheel
        dv_hold = min(dv_land, a_dec * p.gearbox.min_shift_interval_s + dv_wheel)
        w_floor = p.engine.idle_speed_radps
        if g.launch == 0 and v >= p.driver.stop_clutch_speed_mps:
            w_floor = p.gearbox.clutch_slip_speed_radps
        g_new = choose_gear(p, gb, en, f2_req, v_t2_now, v_t2, g.gear, t_ret_out, t_ret_in,
                            allow, dv_roll + dv_wheel, e_land, max(v_t2_now + dv_land, 0.0),
                            max(v_t2_now + dv_hold, 0.0), w_floor)
        if g_new != g.gear:
            g.shift_target = g_new
            g.shift_left_s = p.gearbox.interruption_s
            g.last_shift_s = t
            in_shift = g.shift_left_s > 0.0
            if not in_shift:
                g.gear = g_new
            elif sv.stop_ahead < 0 and not st.vehicle.at_end:
                # the interruption starts with a step of the usual length (a long step
                # where nothing changed ends here), and its end is in no step but its last
                # (the driver's landings on a stop or on the road's end keep their steps)
                sv.dt_s = min(dt, usual_step(p, v), g.shift_left_s)
    if g.clutch == 0 and not in_shift and sv.ref_speed_mps > 0.0 and mode != MODE_BRAKE:
        # launch: choose the gear, close the clutch (slipping)
        if p.gearbox.start_gear > 0:
            g.gear = p.gearbox.start_gear - 1
        else:
            f_need = m_in * min(sv.accel_max_mps2, 0.6) + f_res
            g.gear = launch_gear(p, gb, en, f_need, t_ret_out, t_ret_in)
        g.clutch = 1
        g.launch = 1
        # engaging the launch gear is a gear change: the minimum time between shifts counts
        # from it, so the launch keeps its gear while the clutch closes and the truck pulls
        # away, whatever the step
        g.last_shift_s = t
    sv.drive_wheel_speed_mps = v_t2
    sv.tractor_demand_n = f2_req
    sv.accel_est_mps2 = a_est
    sv.retarder_out_nm = t_ret_out
    sv.in_shift = in_shift
