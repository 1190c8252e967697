"""The compiled time-domain loop: one step in named phases, top to bottom as the physics goes.

Each step (:func:`run_loop`):

1. **locate**: the road under the truck (sample, elevation, the target); a truck at rest on
   a stop sample starts standing there. A standing step idles the engine.
2. **step length**: dt_max, or the time ds_max takes, or a long step where nothing changes
   (cut to end a shift exactly on time); the step's grade over the distance it will cover.
3. **driver demand**: envelopes, look-ahead coasting, braking, the speed controller: the
   acceleration command and the driver's mode; landing on stops and on the end of the road.
4. **resistances**: drag, axle loads with load transfer, rolling and grade resistance; the
   tractive force the command needs.
5. **e-axle limits**: the motor's and the driven trailer axle's force range.
6. **strategy split**: the strategy's compiled decision gives the e-axle's force
   (:mod:`hatsim.strategies`), held within those limits.
7. **gearbox**: retarder drag, shift rules, launch gear.
8. **solve**: engine, clutch and traction together (:mod:`hatsim.sim.solve`).
9. **integrate**: acceleration, speeds, tyre slip (:mod:`hatsim.sim.integrate`).
10. **powers**: the engine's speed and every energy term; the fuel rate.
11. **record** the step and **advance** the state.

Everything this module reads is declared in :mod:`hatsim.sim.layout`; the Python side that
fills it is :mod:`hatsim.sim.build`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from hatsim.physics.fuel_lookup import fuel_rate
from hatsim.sim.compiled import inline, interp1
from hatsim.sim.components import axles, battery, driver, eaxle, engine, gearbox, road
from hatsim.sim.components.driver import MODE_STAND
from hatsim.sim.integrate import integrate, powers
from hatsim.sim.signatures import LOOP_SIG
from hatsim.sim.solve import solve
from hatsim.sim.tables import scratch, unpack

NO_PACE = 1e9
"""``pace_accel_mps2`` before the strategy's decision: no pace of its own [m/s^2]."""


@inline
def init_state(p, tb, st):
    """The state at the start of the road: at rest, engine idling, in the start gear, standing
    first if the first sample is a stop."""
    rd = tb.road
    st.vehicle.time_s = 0.0
    st.vehicle.distance_m = rd.distance_m[0]
    st.vehicle.speed_mps = 0.0
    st.vehicle.accel_prev_mps2 = 0.0
    st.vehicle.trailer_force_prev_n = 0.0
    st.vehicle.at_end = False
    st.engine.speed_radps = p.engine.idle_speed_radps
    st.engine.power_prev_w = 0.0
    st.engine.dt_prev_s = 0.0
    st.engine.torque_prev_nm = 0.0
    g = st.gearbox
    g.gear = p.gearbox.start_gear - 1
    if g.gear < 0:
        g.gear = 0
    g.clutch = 0
    g.launch = 0
    g.shift_left_s = 0.0
    g.shift_target = g.gear
    g.shift_frac = 0.0
    g.last_shift_s = -1e9
    g.next_check_s = 0.0
    st.tyres.slip2 = 0.0
    st.tyres.slip3 = 0.0
    st.battery.soc = p.battery.soc_start
    st.eaxle.thermal = 0.0
    d = st.driver
    d.integral_m = 0.0
    d.latched = False
    d.latch_s_m = 0.0
    d.latch_v_mps = 0.0
    d.braking = False
    d.stand_left_s = rd.stop_s[0] if rd.stop_s[0] > 0 else 0.0
    d.stop_done = -1
    if d.stand_left_s > 0:
        d.stop_done = 0


@inline
def stand(p, tb, st, sv, row):
    """A step standing still (at a stop, or waiting at the end for a last stop to be served):
    the engine idles with the auxiliaries' load and the clutch open (fills ``row``)."""
    d = st.driver
    I_e = p.engine.inertia_kgm2
    p_aux = p.engine.aux_power_w
    w_prev = st.engine.speed_radps
    w_e = p.engine.idle_speed_radps
    # at idle, standing changes nothing: a long step (adaptive steps)
    dt = min(p.sim.dt_cruise_max_s if p.sim.adaptive > 0 and w_prev == w_e
             else p.sim.dt_max_s, d.stand_left_s)
    d.stand_left_s -= dt
    if d.stand_left_s < 1e-9:
        d.stand_left_s = 0.0
    p_fly = 0.5 * I_e * (w_e * w_e - w_prev * w_prev) / dt
    t_e = (p_aux + p_fly) / w_e
    st.gearbox.clutch = 0
    st.vehicle.time_s += dt
    row.time_s = st.vehicle.time_s
    row.dt_s = dt
    row.distance_m = st.vehicle.distance_m
    row.target_speed_mps = 0.0
    row.grade = sv.grade
    row.elevation_m = sv.elevation_m
    row.gear = 0
    row.engine_speed_radps = w_e
    row.engine_torque_nm = t_e
    row.engine_power_w = t_e * w_e
    row.aux_power_w = p_aux
    row.engine_inertia_power_w = p_fly
    row.driver_mode = MODE_STAND
    row.n1_n, row.n2_n, row.n3_n, _ = axles.axle_loads_at(p, sv.slope_rad, 0.0, 0.0, 0.0)
    row.fuel_rate_g_per_s, row.fuel_map_outside = fuel_rate(tb.fuel, w_e, t_e)
    (row.battery_power_w, row.battery_current_a, row.battery_loss_w,
     row.battery_chemical_power_w, _, row.dc_aux_power_w) = battery.step(p, tb, st, 0.0, dt)
    row.soc = st.battery.soc
    eaxle.rest(p, tb, st, dt)
    row.em_thermal_state = st.eaxle.thermal
    st.engine.speed_radps = w_e
    st.engine.power_prev_w = t_e * w_e
    st.engine.torque_prev_nm = t_e
    st.engine.dt_prev_s = dt
    st.vehicle.accel_prev_mps2 = 0.0
    st.vehicle.trailer_force_prev_n = 0.0


def run_loop(par, fbuf, ibuf, index, out, state, step, decide, sdata, mem, plan):
    """Simulate the route; fill ``out`` (zeroed, OUTPUT_DTYPE) record by record and return
    the number of steps.

    The loop stops at the end of the trip or when ``out`` is full. Everything a step carries
    to the next is in ``state``, ``step`` and ``mem``, so a call with the same three and a
    fresh ``out`` goes on where the last one stopped: a trip runs in chunks of any size with
    the same records as in one (``state`` zeroed starts the trip).

    Parameters
    ----------
    par : 1-element array of PARAMS_DTYPE
    fbuf, ibuf, index : the packed tables (:mod:`hatsim.sim.tables`)
    out : array of OUTPUT_DTYPE, zeroed; its length bounds the number of steps
    state : 1-element array of STATE_DTYPE (zeroed: initialised here; else resumed)
    step : 1-element array of STEP_DTYPE (scratch; what the strategy sees)
    decide : the strategy's compiled decision (:data:`hatsim.strategies.base.DECIDE_SIG`)
    sdata, mem, plan : the strategy's parameters, memory and plan
    """
    p = par[0]
    st = state[0]
    sv = step[0]
    tb = unpack(fbuf, ibuf, index)
    rd = tb.road
    sg = rd.distance_m
    zg = rd.elevation_m
    n_seg = sg.size
    s_end = sg[n_seg - 1]
    n_max = out.shape[0]
    # retarder drag of the step: per gear on the gearbox input (primary), the last on its
    # output (secondary); zero without a retarder
    t_ret_buf = np.zeros(tb.gearbox.ratios.size + 1)
    t_ret_in = scratch(t_ret_buf)
    if st.vehicle.started == 0:
        init_state(p, tb, st)
        st.vehicle.started = 1
    k = 0
    while k < n_max and not st.vehicle.at_end:
        # ------------------------------------------------------------ locate
        road.locate(rd, st, sv)
        driver.arrive_at_stop(rd, st, sv)
        row = out[k]
        d = st.driver
        # ------------------------------------------------------------ standing
        if d.stand_left_s > 0 or (st.vehicle.speed_mps <= 0.0
                                  and st.vehicle.distance_m >= s_end - 1e-6):
            if st.vehicle.distance_m >= s_end - 1e-6 and d.stand_left_s <= 0:
                st.vehicle.at_end = True
                break
            stand(p, tb, st, sv, row)
            k += 1
            continue
        # ------------------------------------------------------------ step length
        dt = driver.step_length(p, tb, st, sv)
        dt = gearbox.shift_cut(p, tb, st, sv, t_ret_in, dt)
        road.step_grade(rd, st, sv, st.vehicle.speed_mps * dt)
        shift_left = st.gearbox.shift_left_s
        if shift_left > 0.0:
            # a traction interruption ends exactly on time (VECTO too); what is left of it is
            # taken in one step, or in two equal ones, so no step is a sliver
            if dt >= shift_left:
                dt = shift_left
            elif shift_left < 2.0 * dt:
                dt = 0.5 * shift_left
        if st.vehicle.time_s + dt > p.sim.t_end_max_s:
            break
        sv.dt_s = dt
        # ------------------------------------------------------------ driver demand
        driver.demand(p, tb.driver, rd, st, sv)
        # ------------------------------------------------------------ resistances
        axles.resistances(p, tb.aero, st, sv)
        # ------------------------------------------------------------ e-axle limits
        battery.limits(p, tb, st, sv)
        eaxle.limits(p, tb, st, sv)
        # ------------------------------------------------------------ strategy split
        if p.strategy.active > 0:
            sv.flat_force_n = sv.aero_force_n + sv.rolling_force_n / math.cos(sv.slope_rad)
            sv.pace_accel_mps2 = NO_PACE
            f3 = decide(sv, st, p, fbuf, ibuf, index, sdata, mem, plan)
            a_drv = sv.accel_cmd_mps2
            if sv.pace_accel_mps2 < a_drv:
                # the strategy holds the driver to its planned pace: the demand and the
                # limits at the slower command
                sv.accel_cmd_mps2 = max(sv.pace_accel_mps2, min(a_drv, 0.0))
                axles.resistances(p, tb.aero, st, sv)
                battery.limits(p, tb, st, sv)
                eaxle.limits(p, tb, st, sv)
            sv.trailer_force_n = eaxle.hold(p, sv, f3)
        else:
            sv.trailer_force_n = 0.0
        # ------------------------------------------------------------ gearbox
        gearbox.decide(p, tb, st, sv, t_ret_in)
        # ------------------------------------------------------------ solve
        solve(p, tb, st, sv, t_ret_in)
        # ------------------------------------------------------------ integrate
        integrate(p, st, sv)
        # ------------------------------------------------------------ powers
        powers(p, tb, st, sv, row)
        # ------------------------------------------------------------ record
        dt = sv.dt_s
        v2 = sv.speed_end_mps
        st.vehicle.time_s += dt
        s_new = st.vehicle.distance_m + sv.speed_mean_mps * dt
        if st.vehicle.at_end:
            s_new = s_end
        row.time_s = st.vehicle.time_s
        row.dt_s = dt
        row.distance_m = s_new
        row.speed_mps = v2
        row.target_speed_mps = sv.target_mps
        row.accel_mps2 = sv.accel_mps2
        row.grade = sv.grade
        row.elevation_m = interp1(s_new, sg, zg)
        row.n1_n = sv.n1_n
        row.n2_n = sv.n2_n
        row.n3_n = sv.n3_n
        row.slip_drive = st.tyres.slip2
        row.slip_trailer = st.tyres.slip3
        row.traction_limited = sv.traction_limited > 0
        row.speed_not_held = sv.limited == 1 and v2 < sv.target_mps - 0.3
        row.driver_mode = sv.mode
        row.tractor_force_n = sv.tractor_force_n
        row.trailer_force_n = sv.trailer_force_n
        k += 1
        # ------------------------------------------------------------ advance
        st.vehicle.distance_m = s_new
        st.vehicle.speed_mps = v2
        st.engine.speed_radps = sv.engine_speed_end_radps
        st.vehicle.accel_prev_mps2 = sv.accel_mps2
        # net road force on the trailer tyres: e-axle force, less their rolling resistance
        # and their share of the service brake, taken in proportion to the axle loads (a
        # load-proportional EBS distribution)
        st.vehicle.trailer_force_prev_n = (sv.trailer_force_n - sv.rolling3_force_n
                                           - sv.brake_force_n * sv.n3_n
                                           / max(sv.n1_n + sv.n2_n + sv.n3_n, 1.0))
        st.engine.power_prev_w = row.engine_power_w
        st.engine.torque_prev_nm = row.engine_torque_nm
        st.engine.dt_prev_s = dt
        v = v2
        if v <= 0.0 and not sv.in_shift:
            st.gearbox.clutch = 0
            d.latched = False
            d.braking = False
        if st.vehicle.distance_m >= s_end - 1e-6 and v <= 0.05:
            st.vehicle.at_end = d.stand_left_s <= 0 and not (rd.stop_s[n_seg - 1] > 0 and
                                                             d.stop_done < n_seg - 1)
            if not st.vehicle.at_end:
                st.vehicle.speed_mps = 0.0
                st.vehicle.distance_m = s_end
        if st.vehicle.at_end and rd.stop_s[n_seg - 1] > 0 and d.stop_done < n_seg - 1:
            st.vehicle.at_end = False
            st.vehicle.speed_mps = 0.0
            st.vehicle.distance_m = s_end
    return k


@functools.cache
def compiled_loop():
    """:func:`run_loop` compiled for :data:`hatsim.sim.signatures.LOOP_SIG` (loaded from
    numba's cache when it is there): one machine code for every strategy."""
    return njit(LOOP_SIG, cache=True)(run_loop)
