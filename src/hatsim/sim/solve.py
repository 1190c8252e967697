"""The tractor's solve for one step: engine, clutch and traction together.

Given the force the driver asks of the drive axle, the engine torque follows through the
axle and gear loss tables, plus the auxiliaries and the flywheel: I k a as the truck
accelerates, the catch-up where a slipping clutch locks, and the spin-up of the drive wheels
to their new slip. Where that torque leaves the engine's range (the full load, stationary or
PT1, or the drag curve) the force is solved for the limit (:func:`solve_engine_limit`), at
the acceleration the step ends with (re-read until it settles), never above what the driver
asks for. On the drag curve the driver coasts, or brakes for the rest; with the traction
interrupted the truck rolls; with the clutch open only the brakes act. The drive axle's
force is then held within its adhesion mu N2.
"""

from __future__ import annotations

from numba import njit

from hatsim.physics.loads import wheel_tangential_speed
from hatsim.sim.compiled import curve_torque, inline
from hatsim.sim.components import eaxle
from hatsim.sim.components.axles import bounded_slip, held_slip, slip_spin_up_torque
from hatsim.sim.components.brakes import retarder_wheel_force, service_brake_force
from hatsim.sim.components.driver import MODE_BRAKE, MODE_COAST, MODE_SHIFT
from hatsim.sim.components.engine import dynamic_full_load_torque, run_down
from hatsim.sim.components.gearbox import tractor_engine_side


@inline
def limit_excess(p, gb, f, t_target, i_k, m_in, f3, f_res, v_t2, gear, t_ret_out, t_ret_in,
                 slip_k, v, dt, e0, n2, f_adh):
    """(g(F), T_in(F), axle input torque at F) of :func:`solve_engine_limit` at the drive
    axle's force ``f`` [N]."""
    t_in, t_ax = tractor_engine_side(p, gb, f, v_t2, gear, t_ret_out, t_ret_in)
    g = (t_in + i_k * (f + f3 - f_res) / m_in
         + slip_spin_up_torque(f, f_adh, slip_k, v + (f + f3 - f_res) / m_in * dt, e0, n2,
                               p.axles.slip_stiffness2)
         - t_target)
    return g, t_in, t_ax


@njit(cache=True)
def solve_engine_limit(p, gb, f_0, g_0, t_target, i_k, m_in, f3, f_res, v_t2, gear,
                       t_ret_out, t_ret_in, slip_k, v, dt, e0, n2, f_adh):
    """Drive-axle force when the engine sits on a torque limit.

    Solves g(F) = T_in(F) + I k a(F) + S(F) - t_target = 0 with a(F) = (F + f3 - f_res)/m_in,
    where T_in(F) is the gearbox input torque for wheel force F (the loss tables) and t_target
    the limit torque less the auxiliaries: the engine's flywheel (I k, k = i_axle i_gear / r)
    takes or gives I k a as the truck accelerates, and S(F) what spinning the wheels up to the
    slip of F takes (:func:`hatsim.sim.components.axles.slip_spin_up_torque`) at the speed
    v + a(F) dt the step ends with (``slip_k`` = I k / dt, zero without tyre slip) and the
    slip of F held within the adhesion ``f_adh`` (the force the traction limit leaves), on the
    drive axle's normal load ``n2``; :func:`limit_excess` evaluates g. ``f_0`` is the demanded force and ``g_0`` its excess
    over the limit. Secant steps from a lossless first guess; the tables are piecewise
    linear, so two or three evaluations of T_in suffice.

    Returns (F, T_in(F), axle input torque at F).
    """
    kk = p.gearbox.axle_ratio * gb.ratios[gear] / p.axles.radius2_m
    f_e = p.axles.slip_stiffness2 * max(n2, 1.0)       # force per unit slip [N]
    slope = 1.0 / kk + i_k / m_in + slip_k * max(v + (f_0 + f3 - f_res) / m_in * dt, 0.0) / f_e
    f_a = f_0
    g_a = g_0
    f_b = f_a - g_a / slope
    g_b, t_in, t_ax = limit_excess(p, gb, f_b, t_target, i_k, m_in, f3, f_res, v_t2, gear,
                                   t_ret_out, t_ret_in, slip_k, v, dt, e0, n2, f_adh)
    for _it in range(6):
        if abs(g_b) < 1e-6:
            break
        d = g_b - g_a
        if d == 0.0:
            break
        f_new = f_b - g_b * (f_b - f_a) / d
        f_a = f_b
        g_a = g_b
        f_b = f_new
        g_b, t_in, t_ax = limit_excess(p, gb, f_b, t_target, i_k, m_in, f3, f_res, v_t2, gear,
                                       t_ret_out, t_ret_in, slip_k, v, dt, e0, n2, f_adh)
    return f_b, t_in, t_ax


@inline
def solve(p, tb, st, sv, t_ret_in):
    """Drive-axle force, service brake and engine operating point of the step (fills the step
    record; ends a shift that finishes within the step; opens the clutch at a stop)."""
    gb = tb.gearbox
    en = tb.engine
    rt = tb.brakes
    g = st.gearbox
    fl_w = en.full_load_speed_radps
    fl_t = en.full_load_torque_nm
    dr_w = en.drag_speed_radps
    dr_t = en.drag_torque_nm
    v = st.vehicle.speed_mps
    w_e = st.engine.speed_radps
    e2 = st.tyres.slip2
    dt = sv.dt_s
    a_cmd = sv.accel_cmd_mps2
    mode = sv.mode
    want_brake = sv.want_brake
    v_upper = sv.upper_speed_mps
    vt = sv.target_mps
    e_b = sv.brake_envelope_mps
    f3 = sv.trailer_force_n
    f_res = sv.resist_force_n
    v_t2 = sv.drive_wheel_speed_mps
    f2_req = sv.tractor_demand_n
    a_est = sv.accel_est_mps2
    t_ret_out = sv.retarder_out_nm
    n2 = sv.n2_n
    m_in = p.vehicle.inertial_mass_kg
    r2 = p.axles.radius2_m
    ia = p.gearbox.axle_ratio
    I_e = p.engine.inertia_kgm2
    p_aux = p.engine.aux_power_w
    w_idle = p.engine.idle_speed_radps
    slip_on = p.axles.tyre_slip > 0
    ratios = gb.ratios
    w_ax = v_t2 / r2 * ia
    f2 = 0.0
    f_brake = 0.0
    t_in = 0.0
    t_ax_in = 0.0
    w_e_new = w_e
    limited = 0
    lock = False
    slip_room = 0.0
    if sv.in_shift:
        mode = MODE_SHIFT
        # traction interrupted: rolling (F2 = a secondary retarder's drag only), brake only to
        # respect v_upper
        f2 = retarder_wheel_force(p, v_t2, gb.axle_speed_radps, gb.axle_torque_nm,
                                  gb.axle_table_nm, rt.retarder_speed_radps,
                                  rt.retarder_torque_nm)
        a_roll = (f2 + f3 - f_res) / m_in
        if want_brake:
            f_brake = service_brake_force(f2 + f3, f_res, m_in, a_cmd)
        elif (a_roll > 0.0 and v + a_roll * dt > max(v_upper, e_b) + 0.01) \
                or a_roll > sv.accel_max_mps2:
            a_t = min(max(v_upper, e_b) - v, 0.0) / dt if v > max(v_upper, e_b) else 0.0
            a_t = min(a_t, sv.accel_max_mps2)
            f_brake = service_brake_force(f2 + f3, f_res, m_in, a_t)
        # the engine speed moves towards the new gear's; the goal is taken at the end of the
        # step (once the step's acceleration is known)
        g.shift_frac = min(dt / g.shift_left_s, 1.0)
        g.shift_left_s -= dt
        if g.shift_left_s <= 1e-9:
            g.shift_left_s = 0.0
            g.gear = g.shift_target
    elif g.clutch == 0:
        # clutch open (stopping): brakes only (and a secondary retarder's drag)
        f2 = retarder_wheel_force(p, v_t2, gb.axle_speed_radps, gb.axle_torque_nm,
                                  gb.axle_table_nm, rt.retarder_speed_radps,
                                  rt.retarder_torque_nm)
        f_brake = service_brake_force(f2 + f3, f_res, m_in, a_cmd)
        w_e_new = run_down(w_e, dt, I_e, w_idle, dr_w, dr_t, p_aux)
    else:
        gear = g.gear
        w_in = w_ax * ratios[gear]
        kr = ia * ratios[gear] / r2           # gearbox input speed per wheel speed [1/m]
        w_gb0 = wheel_tangential_speed(v, e2) * kr
        # the clutch slips while the gearbox input is below the slip speed and below the
        # engine's speed at the step's start; it locks within the step where the input
        # reaches the engine's speed
        slipping = w_gb0 < p.gearbox.clutch_slip_speed_radps and w_gb0 < w_e
        g.clutch = 1 if slipping else 2
        if not slipping:
            g.launch = 0                  # a launch ends where the clutch has locked
        # engine limits at the step's mean engine speed (where its torque is reported),
        # minus aux and flywheel: I k a / (1 - e) as the truck accelerates (k: kr,
        # V_t = V/(1 - e)), the catch-up where the clutch has just locked (t_sync) and the
        # spin-up to the drive wheels' new slip at the speed the step ends with (inside the
        # solve, a function of the force).
        # The curve is read at the acceleration the step ends up with: the command, or what
        # the limit leaves (re-read until it settles)
        # the engine's maximum speed: its full load ends there, so the step may end at most
        # there in this gear. The drive axle gives at most the force f_gov at which the
        # gearbox input ends the step at that speed, the drive tyres' slip at that force
        # counted (V_t = V/(1 - F/f_e) at the step's end, as the integration takes it);
        # what the command asks beyond is not given
        f_e = p.axles.slip_stiffness2 * max(n2, 1.0)
        v_top = p.engine.max_speed_radps / kr          # wheels' tangential speed there
        c_slip = v_top / f_e if slip_on else 0.0
        f_gov = (v_top - v - (f3 - f_res) * dt / m_in) / (dt / m_in + c_slip)
        if f2_req > f_gov:
            a_gov = (f_gov + f3 - f_res) / m_in
            f2_req = f_gov
            a_cmd = a_gov
            a_est = min(a_est, a_gov)
        f2_adh = p.axles.mu2 * n2
        t_in_req, t_ax_req = tractor_engine_side(p, gb, f2_req, v_t2, gear, t_ret_out,
                                                 t_ret_in)
        # a lock is judged at the commanded acceleration; where the limit leaves less and the
        # input then does not reach the engine's speed, the clutch keeps slipping and the
        # step is solved again so (the engine's flywheel gives nothing then: it does not
        # slow down to the input's speed)
        lock_ok = True
        # the drive tyres' slip at the step's end at the commanded force: the input's speed
        # there is the wheels' tangential speed, which the slip raises (after a shift's
        # interruption the step starts without slip and ends with that of its force)
        e_cmd = held_slip(f2_req, f2_adh, n2, p.axles.slip_stiffness2) if slip_on else e2
        for _attempt in range(2):
            # a slipping clutch locks within the step if the input reaches the engine's speed at
            # the commanded acceleration; the engine then follows the input as with a closed
            # clutch (its speed ahead of the input's at the start gives t_sync < 0). Should the
            # limited acceleration not get there, the clutch keeps slipping (the engine ends at
            # its own speed)
            lock = lock_ok and slipping and (
                wheel_tangential_speed(max(v + a_cmd * dt, 0.0), e_cmd) * kr >= w_e)
            slip_k = 0.0
            t_sync = 0.0
            k_fly = 0.0
            if not slipping or lock:
                k_fly = kr / (1.0 - e2)
                if slip_on:
                    slip_k = I_e * kr / dt
                t_sync = I_e * (w_gb0 - w_e) / dt
            f2 = f2_req
            t_in = t_in_req
            t_ax_in = t_ax_req
            t_spin_req = slip_spin_up_torque(f2_req, f2_adh, slip_k, v + a_cmd * dt, e2, n2,
                                             p.axles.slip_stiffness2)
            at_limit = 0                      # 1: full load, -1: drag
            # first read at the acceleration the truck has had (up to the command): near full
            # load that is what the limit gives, so one solve settles; a step the limit does not
            # bind there is checked again at the command, where it ends
            a_st = a_cmd if slipping else a_est
            f_st = f2_req
            t_full = 0.0
            t_drag = 0.0
            t_aux = 0.0
            w_chk_prev = -1.0
            w_gb1 = w_gb0
            # (the read and the solve feed back on each other, the more the steeper the curve:
            # up to 20 rounds, averaged with the last read from the sixth on, so that a steep
            # curve settles instead of ending the step on a read from a round before)
            for it in range(20):
                e_st = e2
                if slip_on and (not slipping or lock):
                    e_st = held_slip(f_st, f2_adh, n2, p.axles.slip_stiffness2)
                w_gb1 = wheel_tangential_speed(max(v + a_st * dt, 0.0), e_st) * kr
                if not slipping or lock:
                    w_chk = 0.5 * (w_e + max(w_gb1, w_e if lock else 0.0))
                else:
                    # slipping throughout: read at the engine's own speed; it runs up only with
                    # what the clutch leaves it
                    w_chk = w_e
                if it >= 5:
                    w_chk = 0.5 * (w_chk + w_chk_prev)
                if at_limit != 0 and abs(w_chk - w_chk_prev) <= 1e-5 * w_chk:
                    break                      # read where it was read: settled
                w_chk_prev = w_chk
                t_f = curve_torque(w_chk, fl_w, fl_t)
                if w_chk > p.engine.max_speed_radps:
                    t_f = 0.0                  # the full-load curve ends at the maximum speed
                if p.engine.pt1 > 0:
                    t_f = dynamic_full_load_torque(t_f, w_chk, st.engine.power_prev_w,
                                                   st.engine.dt_prev_s, en.pt1_speed_radps,
                                                   en.pt1_tau_s, p.engine.full_load_idle_power_w)
                if at_limit != 0 and abs(t_f - t_full) <= 1e-4 * t_full:
                    break
                t_full = t_f
                t_drag = curve_torque(w_chk, dr_w, dr_t)
                t_aux = p_aux / max(w_chk, 1.0)
                t_e = t_in_req + t_aux + I_e * k_fly * a_cmd + t_sync + t_spin_req
                if at_limit == 0:
                    if t_e > t_full:
                        at_limit = 1
                    elif t_e < t_drag:
                        at_limit = -1
                    elif a_st != a_cmd:
                        a_st = a_cmd
                        f_st = f2_req
                        continue
                    else:
                        break
                t_lim = t_full if at_limit == 1 else t_drag
                f2, t_in, t_ax_in = solve_engine_limit(p, gb, f2_req, t_e - t_lim,
                                                       t_lim - t_aux - t_sync, I_e * k_fly,
                                                       m_in, f3, f_res, v_t2, gear, t_ret_out,
                                                       t_ret_in, slip_k, v, dt, e2, n2,
                                                       f2_adh)
                if at_limit == -1:
                    break
                if f2 > f2_req:               # never more than the driver asks for
                    f2 = f2_req
                    t_in = t_in_req
                    t_ax_in = t_ax_req
                a_st = (f2 + f3 - f_res) / m_in
                f_st = f2
            if not lock or at_limit != 1:
                break
            e_fin = bounded_slip(f2, n2, p.axles.slip_stiffness2) if slip_on else e2
            if wheel_tangential_speed(max(v + (f2 + f3 - f_res) / m_in * dt, 0.0),
                                      e_fin) * kr >= w_e:
                break
            lock_ok = False
        # what a slipping clutch leaves the engine to run up towards the slip speed with
        slip_room = max(t_full - t_in - t_aux, 0.0)
        if at_limit != 0:
            if at_limit == 1:
                limited = 1
            else:
                # engine on its drag curve: coast, or brake for the rest
                a_coast = (f2 + f3 - f_res) / m_in
                # where overspeed is allowed (downhill) the driver coasts back along the drag
                # curve and brakes only if coasting would raise the speed beyond target +
                # overspeed (VECTO notes, Sect. 3.4). Above the target where it is not
                # allowed, it brakes back to the target when overspeed_brake is set (VECTO
                # 3.0.1: the underloaded drive action becomes a brake action to the target)
                # and coasts back otherwise
                back_brake = (p.driver.overspeed_brake > 0 and not sv.overspeed_ok
                              and v > vt + 1e-3 and mode != MODE_COAST)
                # nor may coasting carry the engine beyond its maximum speed in this gear
                # (the drive tyres' slip at the drag's force counted): there it brakes, and
                # the gearbox upshifts where a gear can
                e_top = bounded_slip(f2, n2, p.axles.slip_stiffness2) if slip_on else 0.0
                a_top = (v_top * (1.0 - e_top) - v) / dt
                over_top = a_coast > a_top
                if mode == MODE_BRAKE or a_coast > a_cmd and (
                        (a_coast > 0.0 and v + a_coast * dt > v_upper + 1e-3)
                        or want_brake or back_brake or over_top):
                    # brake so that the commanded deceleration is met
                    a_goal = a_cmd
                    if not want_brake and mode != MODE_BRAKE and not back_brake:
                        a_goal = min(max((v_upper - v) / dt, a_cmd), a_coast)
                    if over_top:
                        a_goal = min(a_goal, a_top)
                    f_brake = service_brake_force(f2 + f3, f_res, m_in, a_goal)
                    mode = MODE_BRAKE
                else:
                    mode = MODE_COAST
        # clutch disengage when stopping and the engine would fall below idle
        if (mode == MODE_BRAKE or mode == MODE_COAST or a_cmd <= 0.0) and (
                v < p.driver.stop_clutch_speed_mps or gear == 0) and w_in < w_idle:
            g.clutch = 0
            f2 = retarder_wheel_force(p, v_t2, gb.axle_speed_radps, gb.axle_torque_nm,
                                      gb.axle_table_nm, rt.retarder_speed_radps,
                                      rt.retarder_torque_nm)
            t_in = 0.0
            t_ax_in = 0.0
            w_e_new = run_down(w_e, dt, I_e, w_idle, dr_w, dr_t, p_aux)
            f_brake = service_brake_force(f2 + f3, f_res, m_in, a_cmd)
    if p.strategy.blended > 0:
        # blended braking: the e-axle regenerates first, within its range for the step (the
        # motor's, the battery's and the driven axle's adhesion limits); the service brakes
        # take the rest. Coasting, the truck coasts as it would without the e-axle (what it
        # then brakes at the end of the coast is regenerated), so it arrives no later
        room = f3 - sv.f3_min_n
        if f_brake > 0.0 and room > 0.0:
            d = min(f_brake, room)
            f3_new = eaxle.hold(p, sv, f3 - d)
            f_brake -= f3 - f3_new
            f3 = f3_new
    # traction limit of the drive axle
    trac = 0
    f2_lim = p.axles.mu2 * n2
    if f2 > f2_lim:
        f2 = f2_lim
        trac = 1
        t_in, t_ax_in = tractor_engine_side(p, gb, f2, v_t2, g.gear, t_ret_out, t_ret_in)
    elif f2 < -f2_lim:
        f2 = -f2_lim
        trac = 1
    if abs(f3) >= sv.f3_adhesion_n * 0.999 and f3 != 0.0:
        trac = 1
    sv.mode = mode
    sv.trailer_force_n = f3
    sv.tractor_force_n = f2
    sv.brake_force_n = f_brake
    sv.gearbox_in_torque_nm = t_in
    sv.axle_in_torque_nm = t_ax_in
    sv.engine_speed_end_radps = w_e_new
    sv.limited = limited
    sv.lock = lock
    sv.slip_room_nm = slip_room
    sv.traction_limited = trac
