"""The driver: braking and coasting envelopes over the road ahead, stops, and the speed
controller that turns the target into an acceleration command.

- Two backward envelopes over the route (:func:`brake_envelope`) give the highest speed from
  which every lower target ahead is still met: braking along the acceleration-limit
  deceleration (distance table D0(v) = int_0^v v/|a_min(v)| dv) and coasting at the
  look-ahead deceleration. Above the look-ahead's minimum speed, crossing the coasting
  envelope latches look-ahead coasting (engine on its drag curve) until the binding point;
  crossing the braking envelope latches braking along it (VECTO notes §3.3).
- Otherwise a PI controller with clamping anti-windup tracks the target within the
  acceleration limits a_min(v)..a_max(v); a drive-off asks for the full acceleration.
- Downhill above ``overspeed_min_speed_mps`` the driver may exceed the target by
  ``overspeed_mps`` before it brakes (VECTO notes §3.4).
- A stop is landed on with the constant deceleration that ends exactly there.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hatsim.sim.compiled import inline, interp1
from hatsim.sim.components import eaxle
from hatsim.sim.components.road import seg_index

MODE_STAND = 0
"""Standing still (a stop, or the end of the road)."""
MODE_DRIVE = 1
"""Following the target with the speed controller."""
MODE_COAST = 2
"""Engine on its drag curve: look-ahead coasting, or coasting back after an overspeed."""
MODE_BRAKE = 3
"""Service brakes."""
MODE_SHIFT = 4
"""Traction interrupted by a gear shift."""


@inline
def envelope_step(v_next, ds, d0_v, d0_d, lac_dec, is_brake):
    """Highest speed ds before a point where the speed must be v_next: braking along the
    acceleration-limit curve (D0(v) = D0(v_next) + ds) or coasting at ``lac_dec``."""
    if is_brake:
        return interp1(interp1(v_next, d0_v, d0_d) + ds, d0_d, d0_v)
    return math.sqrt(v_next * v_next + 2.0 * lac_dec * ds)


@njit(cache=True)
def brake_envelope(sg, vt, stop, d0_v, d0_d, lac_dec):
    """Backward passes: the highest speed at each sample from which the driver can still meet
    every lower target ahead, braking along the acceleration-limit curve (distance table
    D0(v) = int_0^v v/|a_min(v)| dv) and coasting at a constant ``lac_dec``.

    Returns (E_brake, E_coast, bind) where bind[i] is the sample whose target binds E_coast[i].
    """
    n = sg.size
    eb = np.empty(n)
    ec = np.empty(n)
    bind = np.empty(n, dtype=np.int64)
    last = vt[n - 1] if stop[n - 1] <= 0 else 0.0
    eb[n - 1] = last
    ec[n - 1] = last
    bind[n - 1] = n - 1
    for i in range(n - 2, -1, -1):
        ds = sg[i + 1] - sg[i]
        lim = vt[i]
        if stop[i] > 0:
            lim = 0.0
        eb[i] = min(lim, envelope_step(eb[i + 1], ds, d0_v, d0_d, lac_dec, True))
        vc = envelope_step(ec[i + 1], ds, d0_v, d0_d, lac_dec, False)
        if lim <= vc:
            ec[i] = lim
            bind[i] = i
        else:
            ec[i] = vc
            bind[i] = bind[i + 1]
    return eb, ec, bind


@inline
def envelope_at(s, i, sg, env, vt, stop, d0_v, d0_d, lac_dec, is_brake, stop_done):
    """Envelope speed at distance s inside segment i (see :func:`brake_envelope`); a stop at
    sample i that has been served (i <= stop_done) no longer binds."""
    if i >= sg.size - 1:
        return env[sg.size - 1] if sg.size - 1 > stop_done else vt[sg.size - 1]
    lim = vt[i]
    if stop[i] > 0 and s <= sg[i] + 1e-9 and i > stop_done:
        lim = 0.0
    return min(lim, envelope_step(env[i + 1], sg[i + 1] - s, d0_v, d0_d, lac_dec, is_brake))


@inline
def envelope_cut(v, v1, dt, s0, s1, e0, e1, vt):
    """The step's length [s] cut to end just past where the truck, its speed going from v to
    v1 [m/s] over the step from s0 to s1 [m], starts to be bound by an envelope that is e0
    at s0 and e1 at s1 (both linear between): where the envelope falls below both the speed
    and the target (only an envelope below the target binds), as :func:`demand` judges it,
    with 1e-3 m/s to spare. dt unchanged where that is not within the step, and never cut
    below a tenth of itself (a step that ends short of the crossing is followed by one that
    reaches it)."""
    lo0 = min(v - 2e-3, vt - 2e-6)
    lo1 = min(v1 - 2e-3, vt - 2e-6)
    if e0 <= lo0 or e1 > lo1:
        return dt
    # the envelope meets the speed's line and the target's: bound once below both
    x = 0.0
    if (e0 - e1) - (v - v1) > 0.0:
        x = (e0 - v + 2e-3) / ((e0 - e1) - (v - v1))
    if e0 > e1:
        x = max(x, (e0 - vt + 2e-6) / (e0 - e1))
    x = min(max(x, 0.0), 1.0)
    return min(dt, max(x * dt, 0.1 * dt))


STOP_REACHED_M = 0.01
"""A truck at rest this close short of a stop [m] is at it (on a steep climb a landing's
deceleration can end a few millimetres short, and the truck would creep on to it)."""


@inline
def arrive_at_stop(road, st, sv):
    """At a stop sample, at rest: start standing there for its time (a truck at rest up to
    ``STOP_REACHED_M`` short of the stop's sample is moved onto it; one that came to rest
    beyond stays where it is)."""
    i = sv.seg
    sg = road.distance_m
    d = st.driver
    s = st.vehicle.distance_m
    if i + 1 < sg.size and s >= sg[i + 1] - STOP_REACHED_M and road.stop_s[i + 1] > 0:
        i = i + 1
    if road.stop_s[i] > 0 and i > d.stop_done and s >= sg[i] - STOP_REACHED_M \
            and st.vehicle.speed_mps < 0.05:
        d.stand_left_s = road.stop_s[i]
        d.stop_done = i
        st.vehicle.speed_mps = 0.0
        if s < sg[i]:
            st.vehicle.distance_m = sg[i]


@inline
def step_length(p, tb, st, sv):
    """The step's length [s]: dt_max, or the time ds_max takes at the current speed (at rest,
    what the launch acceleration needs for ds_max). With adaptive steps, at most
    ``dt_launch_max_s`` from rest until the clutch locks, and a longer one where nothing
    changes (:func:`cruise_length`)."""
    dtab = tb.driver
    v = st.vehicle.speed_mps
    if v <= 0.0:
        dt = min(p.sim.dt_max_s, math.sqrt(2.0 * p.sim.ds_max_m
                                           / max(interp1(0.0, dtab.accel_speed_mps,
                                                         dtab.accel_max_mps2), 0.1)))
    else:
        dt = usual_step(p, v)
    if p.sim.adaptive > 0:
        if v <= 0.0 or st.gearbox.clutch == 1:
            # a launch: the clutch slips, the engine runs up, the clutch locks
            dt = min(dt, p.sim.dt_launch_max_s)
        else:
            dt = max(dt, cruise_length(p, tb, st, sv))
    return dt


@inline
def usual_step(p, v):
    """The step's length at speed v > 0 [s] where nothing calls for another:
    min(dt_max, ds_max / v)."""
    return min(p.sim.dt_max_s, p.sim.ds_max_m / v)


@inline
def pi_command(dp, err, integral_m, inv_dt):
    """The speed controller's acceleration command [m/s^2] for the speed error ``err``
    [m/s] and its integral [m], over a step of 1 / ``inv_dt`` [s].

    Over the step the command is the continuous loop's, dv/dt = kp (v_ref - v) + u with the
    integral's push u = ki integral held: the error decays by exp(-kp dt) towards the offset
    u / kp within the step, so the command is (1 - exp(-kp dt)) / dt (err + u / kp)
    (kp err + u for a short step; u alone without a proportional gain), whatever the
    step's length. (kp err + u held over the step would do more, the more the longer the
    step: 58 % more at kp dt = 1, and beyond kp dt = 2 the speed would oscillate ever
    wider.)"""
    kp = dp.kp_per_s
    u = dp.ki_per_s2 * integral_m
    if kp <= 0.0:
        return u
    return -math.expm1(-kp / inv_dt) * inv_dt * (err + u / kp)


@inline
def cruise_length(p, tb, st, sv):
    """The long step [s] of a stretch where nothing changes, or 0 where something may.

    Nothing changes (judged at the state and the last step's record, which ``sv`` still
    holds): the clutch closed, no shift under way, neither the engine's full load, an
    axle's adhesion nor the e-axle's force range reached in the last step nor the motor's
    derating within this one, and either a steady cruise (the driver in
    speed control, the speed within ``cruise_speed_tol_mps`` of the target at the step's
    start and at its end at the controller's command, the last acceleration within
    ``cruise_accel_tol_mps2``) or look-ahead coasting. Such a step lasts
    up to ``dt_cruise_max_s`` or ``ds_cruise_max_m`` and ends, at the speed held, at the
    next sample whose target differs; coasting also ends where its latch does (its binding
    point, or its speed reached at the last step's deceleration). Crossing an envelope and
    landing on a stop or on the end of the road cut it as they cut any step
    (:func:`demand`); the grade is the mean over the step (:func:`road.step_grade`).
    """
    v = st.vehicle.speed_mps
    g = st.gearbox
    d = st.driver
    if g.clutch != 2 or g.shift_left_s > 0.0 or sv.in_shift or sv.limited != 0 \
            or sv.traction_limited != 0 or d.braking or v < 1.0:
        return 0.0
    f3 = sv.trailer_force_n
    if f3 != 0.0 and (f3 >= sv.f3_max_n - 1.0 or f3 <= sv.f3_min_n + 1.0):
        return 0.0                   # the e-axle at a limit (motor, battery or adhesion)
    a_prev = st.vehicle.accel_prev_mps2
    coasting = d.latched and sv.mode == MODE_COAST
    ds = min(v * p.sim.dt_cruise_max_s, p.sim.ds_cruise_max_m)
    if not coasting:
        # a cruise: the speed controller's command over the long step (its P gain acting
        # at most as 1 / dt, as in demand) ends it within the tolerance of the target too
        err = sv.target_mps - v
        a_long = pi_command(p.driver, err, d.integral_m, v / ds)
        if not (sv.mode == MODE_DRIVE and not d.latched
                and abs(err) <= p.sim.cruise_speed_tol_mps
                and abs(a_prev) <= p.sim.cruise_accel_tol_mps2
                and abs(a_long * ds / v - err) <= p.sim.cruise_speed_tol_mps):
            return 0.0
    if not eaxle.envelope_holds(p, tb, st, v, ds / v):
        return 0.0                   # the motor would derate within the step
    s = st.vehicle.distance_m
    sg = tb.road.distance_m
    vt = tb.road.target_mps
    i = sv.seg
    j = i + 1
    while j < sg.size and sg[j] < s + ds:
        if vt[j] != vt[i]:
            ds = sg[j] - s
            break
        j += 1
    if coasting:
        ds = min(ds, d.latch_s_m - s)
        if a_prev < 0.0:
            ds = min(ds, v * (v - d.latch_v_mps) / -a_prev)
    return max(ds, 0.0) / v


@inline
def demand(p, dtab, road, st, sv):
    """The driver's acceleration command and mode for the step (fills the step record;
    may shorten the step to land on a stop or on the end of the road)."""
    dp = p.driver
    d = st.driver
    s = st.vehicle.distance_m
    v = st.vehicle.speed_mps
    i = sv.seg
    vt = sv.target_mps
    dt = sv.dt_s
    sg = road.distance_m
    vt_env = road.plan_target_mps
    stop_g = road.stop_s
    d0_v = dtab.brake_speed_mps
    d0_d = dtab.brake_distance_m
    s_end = sg[sg.size - 1]
    mode = MODE_DRIVE
    e_b = envelope_at(s, i, sg, road.brake_envelope_mps, vt_env, stop_g, d0_v, d0_d,
                      dp.lookahead_decel_mps2, True, d.stop_done)
    a_hi = interp1(v, dtab.accel_speed_mps, dtab.accel_max_mps2)
    a_lo = interp1(v, dtab.accel_speed_mps, dtab.accel_min_mps2)
    # look-ahead coasting latch
    if d.latched and s >= d.latch_s_m - 1e-6:
        d.latched = False
    e_c = math.inf
    if (not d.latched) and dp.lookahead > 0 and v >= dp.lookahead_min_speed_mps:
        e_c = envelope_at(s, i, sg, road.coast_envelope_mps, vt_env, stop_g, d0_v, d0_d,
                          dp.lookahead_decel_mps2, False, d.stop_done)
        if v > e_c + 1e-3 and e_c < vt - 1e-6:
            j = road.coast_bind[min(i + 1, sg.size - 1)]
            d.latched = True
            d.latch_s_m = sg[j]
            d.latch_v_mps = vt_env[j] if stop_g[j] <= 0 else 0.0
    # brake phase: starts on the braking curve, holds until no lower target binds (only an
    # envelope below the target binds: above the target is the overspeed rule's)
    if v > e_b + 1e-3 and e_b < vt - 1e-6:
        d.braking = True
    elif d.braking and (e_b >= vt - 1e-6 or v <= 0.0):
        d.braking = False
    want_brake = d.braking
    if want_brake:
        mode = MODE_BRAKE
    elif d.latched and v > d.latch_v_mps + 1e-3:
        mode = MODE_COAST       # look-ahead coasting
    # a long step (adaptive steps) lasts only while the driver goes on as in the last step:
    # where it starts to brake, to coast or to drive, the step is of the usual length
    if v > 0.0 and mode != sv.mode:
        dt = min(dt, usual_step(p, v))
    # the step ends where the truck would cross an envelope it has not yet crossed, so that
    # coasting or braking starts at the crossing and not up to a step after it (how late
    # would otherwise grow with the step length); the speed is taken on at the last step's
    # acceleration
    if v > 0.0 and not want_brake:
        a_on = st.vehicle.accel_prev_mps2
        s1 = min(s + max(v + 0.5 * a_on * dt, 0.0) * dt, s_end)
        v1 = max(v + a_on * dt, 0.0)
        i1 = seg_index(s1, sg)
        dt = envelope_cut(v, v1, dt, s, s1, e_b, envelope_at(
            s1, i1, sg, road.brake_envelope_mps, vt_env, stop_g, d0_v, d0_d,
            dp.lookahead_decel_mps2, True, d.stop_done), vt)
        if (not d.latched) and dp.lookahead > 0 and v >= dp.lookahead_min_speed_mps:
            dt = envelope_cut(v, v1, dt, s, s1, e_c, envelope_at(
                s1, i1, sg, road.coast_envelope_mps, vt_env, stop_g, d0_v, d0_d,
                dp.lookahead_decel_mps2, False, d.stop_done), vt)
    v_ref = min(vt, e_b)
    if d.latched:
        v_ref = min(v_ref, d.latch_v_mps)
    overspeed_ok = sv.grade < 0.0 and vt > dp.overspeed_min_speed_mps
    v_upper = min(vt + (dp.overspeed_mps if overspeed_ok else 0.0), max(dp.top_speed_mps, vt))
    # acceleration command
    if mode == MODE_BRAKE:
        ds_p = max(v * dt, 1e-3)
        e_next = envelope_at(min(s + ds_p, s_end), seg_index(min(s + ds_p, s_end), sg),
                             sg, road.brake_envelope_mps, vt_env, stop_g, d0_v, d0_d,
                             dp.lookahead_decel_mps2, True, d.stop_done)
        a_cmd = (e_next * e_next - v * v) / (2.0 * ds_p)
        a_cmd = min(max(a_cmd, 3.0 * a_lo), 0.0)
        d.integral_m = 0.0
    elif mode == MODE_COAST:
        # look-ahead coasting: engine on its drag curve, deceleration at most lac_dec
        a_cmd = -dp.lookahead_decel_mps2
        d.integral_m = 0.0
    else:
        err = v_ref - v
        a_cmd = pi_command(dp, err, d.integral_m, 1.0 / dt)
        # whatever the gains, the command never takes the speed beyond the most the driver
        # may be above its target, the target plus the overspeed (or the truck's top speed):
        # it ends the step there at most, and brakes back to it from above (the solve brakes
        # where the engine's drag is not enough).
        # Clamping anti-windup: where the command saturates (a limit or that cap) the
        # integrator is frozen, except that it still unwinds (the error of the other sign):
        # a weak P with a strong I would otherwise hold the command at a limit for good
        a_cap = (min(vt + dp.overspeed_mps, max(dp.top_speed_mps, vt)) - v) / dt
        grow = False
        if v < 0.5 and v_ref > 0.5:
            a_cmd = a_hi         # drive-off: full acceleration, integrator frozen
        elif a_cmd > a_hi:
            a_cmd = a_hi
            grow = err < 0.0
        elif a_cmd < a_lo:
            a_cmd = a_lo
            grow = err > 0.0
        else:
            grow = True
        if a_cmd > a_cap:
            a_cmd = max(a_cap, a_lo)
            grow = err < 0.0
        if grow:
            d.integral_m += err * dt
    # final approach to a stop: land on it. The stop is the first one not yet served at or
    # ahead of the truck within the step's reach (or the next sample's): a step may span
    # several samples of a finely sampled route, and a stop it stepped over would be lost
    j_stop = -1
    if stop_g[i] > 0 and i > d.stop_done and s < sg[i] + 1e-9:
        j_stop = i
    else:
        reach = s + max(v * dt, 2.0) + 1e-9
        j = i + 1
        while j < sg.size:
            if stop_g[j] > 0 and j > d.stop_done:
                j_stop = j
                break
            if sg[j] > reach:
                break
            j += 1
    if j_stop >= 0 and v > 0.0:
        d_rem = sg[j_stop] - s
        if d_rem <= v * dt + 1e-9 or (d_rem < 2.0 and v < 1.0):
            # constant deceleration that stops exactly at the stop
            a_cmd = -v * v / (2.0 * max(d_rem, 1e-6))
            dt = 2.0 * max(d_rem, 1e-6) / v
            mode = MODE_BRAKE
            want_brake = True             # the brakes land it, in a shift's interruption too
    if s_end - s <= v * dt and j_stop < 0 and v > 0:
        dt = max((s_end - s) / v, 1e-4)
        st.vehicle.at_end = True
    sv.dt_s = dt
    sv.mode = mode
    sv.accel_cmd_mps2 = a_cmd
    sv.accel_max_mps2 = a_hi
    sv.ref_speed_mps = v_ref
    sv.upper_speed_mps = v_upper
    sv.brake_envelope_mps = e_b
    sv.want_brake = want_brake
    sv.overspeed_ok = overspeed_ok
    sv.stop_ahead = j_stop
