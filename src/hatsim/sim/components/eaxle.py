"""The trailer's e-axle: motor and inverter, reduction and differential.

Between the motor shaft and the wheels the reduction and differential lose power both ways
(P / eta driving, P eta braking, :mod:`hatsim.physics.powerbalance`). Between the shaft and
the DC bus, either

- the motor's loss model (``loss_model`` = 1, :mod:`hatsim.physics.emotor`): losses of
  motor and inverter over torque and speed, the peak envelope while the motor is cool and
  the continuous one once its lumped temperature reaches its limit; or
- constant efficiencies (``loss_model`` = 0): torque limited to ``max_torque_nm`` up to the
  base speed and by ``max_power_w`` above it; none above ``max_speed_radps``.

Asked for no force, a motor that disconnects draws nothing.
"""

from __future__ import annotations

from hatsim.physics.emotor import electric_power as motor_electric_power
from hatsim.physics.emotor import (limit_state, thermal_step, torque_from_electric_power,
                                   torque_limits)
from hatsim.physics.loads import linear_slip, wheel_tangential_speed
from hatsim.physics.powerbalance import electric_power, em_shaft_power
from hatsim.sim.compiled import inline

UNLIMITED_N = 1e12
"""A force limit that never binds [N]."""


@inline
def force_limits(p, tb, thermal, v_t3):
    """(highest wheel force driving, highest wheel force braking >= 0) [N] at the trailer
    wheels' tangential speed v_t3 [m/s] and the motor's normalised temperature ``thermal``."""
    ea = p.eaxle
    if ea.on <= 0:
        return 0.0, 0.0
    r3 = p.axles.radius3_m
    wm = v_t3 / r3 * ea.ratio
    if ea.loss_model > 0:
        t_mot, t_gen = torque_limits(tb.motor, wm, thermal)
        return (t_mot * ea.ratio * ea.drive_efficiency / r3,
                t_gen * ea.ratio / ea.drive_efficiency / r3)
    if wm >= ea.max_speed_radps:
        return 0.0, 0.0
    tmax = ea.max_torque_nm
    if wm > 1e-6 and ea.max_power_w / wm < tmax:
        tmax = ea.max_power_w / wm
    eta = ea.drive_efficiency
    f_drive = tmax * ea.ratio * eta / r3
    f_brake = tmax * ea.ratio / eta / r3
    return f_drive, f_brake


@inline
def limits(p, tb, st, sv):
    """The e-axle's force range for the step (fills the step record): the motor's limits and
    the battery's at the fastest the trailer wheels may turn over the step (the truck may
    accelerate beyond the command, e.g. coasting downhill, but is taken no slower than it
    starts; driving, the wheels turn faster by the slip the force builds, regenerating no
    faster than without slip), so that the powers stay within them; and the adhesion of the
    driven axle alone (its share of the trailer group's load). The motor's envelope is read
    at the thermal state the step would reach at it (:func:`hatsim.physics.emotor.
    limit_state`), so that a long step does not overheat it.

    ``f3_draw_max_n`` is the highest force whose DC power the battery can supply, the motor's
    no-load losses included: below zero where a weak regenerating force would still draw
    (or where the auxiliaries need the motor to generate). A motor that disconnects when
    asked for no force may still be idle (:func:`hold`)."""
    v = st.vehicle.speed_mps
    e3 = st.tyres.slip3
    a_cmd = sv.accel_cmd_mps2
    dt = sv.dt_s
    v_hi = max(v + 0.5 * max(a_cmd, st.vehicle.accel_prev_mps2, 0.0) * dt, 0.0)
    v_t3 = wheel_tangential_speed(v_hi, e3)
    x = st.eaxle.thermal
    if p.eaxle.loss_model > 0 and p.eaxle.on > 0:
        x = limit_state(tb.motor, x, v_t3 / p.axles.radius3_m * p.eaxle.ratio, dt)
    f3_max, f3_brk = force_limits(p, tb, x, v_t3)
    n3_driven = sv.n3_n * p.axles.driven_share3
    f3_lim_trac = p.axles.mu3 * n3_driven
    v_drive = v_t3
    if p.axles.tyre_slip > 0 and f3_max > 0.0:
        # driving at its limit the motor turns faster by the slip that force builds: its
        # limits hold at the wheel's mean speed over the step
        e_hi = min(max(linear_slip(min(f3_max, f3_lim_trac), n3_driven,
                                   p.axles.slip_stiffness3), e3), 0.5)
        v_drive = v_hi / (1.0 - 0.5 * (e3 + e_hi))
        f3_max = force_limits(p, tb, x, v_drive)[0]
    # regenerating, the (negative) slip may relax to none over the step
    v_regen = wheel_tangential_speed(v_hi, max(e3, 0.0))
    if v_regen > v_t3:
        f3_brk = force_limits(p, tb, x, v_regen)[1]
    # the battery's limits on the DC power, as wheel forces at the same speeds (the power of
    # a given force grows with the speed: at the fastest the step may go, it holds)
    ea = p.eaxle
    f3_draw = UNLIMITED_N
    if v_drive > 1e-3:
        k = ea.ratio / p.axles.radius3_m
        if ea.loss_model > 0:
            t_draw = torque_from_electric_power(tb.motor.loss, sv.electric_draw_max_w,
                                                v_drive * k)
            t_return = torque_from_electric_power(tb.motor.loss, -sv.electric_return_max_w,
                                                  v_regen * k)
            f3_draw = (t_draw * k * ea.drive_efficiency if t_draw >= 0.0
                       else t_draw * k / ea.drive_efficiency)
            f3_brk = min(f3_brk, max(-t_return, 0.0) * k / ea.drive_efficiency)
        else:
            eta = ea.drive_efficiency * ea.electric_efficiency
            draw = sv.electric_draw_max_w
            f3_draw = draw * eta / v_drive if draw >= 0.0 else draw / (eta * v_regen)
            f3_brk = min(f3_brk, sv.electric_return_max_w / (eta * v_regen))
    f3_min = -min(f3_brk, f3_lim_trac)
    f3_max = min(f3_max, f3_lim_trac, f3_draw)
    if f3_max < 0.0 and ea.disconnect > 0 and sv.electric_draw_max_w >= 0.0:
        f3_max = 0.0                     # idle and disconnected, it draws nothing
    sv.trailer_wheel_speed_mps = v_t3
    sv.f3_adhesion_n = f3_lim_trac
    sv.f3_draw_max_n = f3_draw
    sv.f3_max_n = max(f3_max, f3_min)
    sv.f3_min_n = f3_min


@inline
def envelope_holds(p, tb, st, v, dt):
    """True where the motor's motoring envelope at speed v [m/s] is the same at the start of
    a step of dt [s] as at the thermal state it would be read at (:func:`hatsim.physics.
    emotor.limit_state`): the step does not reach into the derating band."""
    if p.eaxle.loss_model == 0 or p.eaxle.on == 0:
        return True
    x = st.eaxle.thermal
    omega = v / p.axles.radius3_m * p.eaxle.ratio
    t_now = torque_limits(tb.motor, omega, x)[0]
    return torque_limits(tb.motor, omega, limit_state(tb.motor, x, omega, dt))[0] \
        >= t_now * (1.0 - 1e-9)


@inline
def hold(p, sv, f3):
    """The force the e-axle gives for a requested ``f3`` within its range [N]: a
    regenerating force too weak to cover the motor's no-load losses where the battery cannot
    supply them is not given (the motor disconnects) when it may disconnect."""
    f3 = min(max(f3, sv.f3_min_n), sv.f3_max_n)
    if sv.f3_draw_max_n < f3 < 0.0 and p.eaxle.disconnect > 0:
        return 0.0
    return f3


@inline
def powers(p, tb, f3, vb_t3):
    """Powers at wheel force f3 [N] and the wheels' mean tangential speed vb_t3 [m/s]:
    (shaft power, reduction loss, DC power, motor torque, motor speed) [W, W, W, N m, rad/s]."""
    ea = p.eaxle
    p_w3 = f3 * vb_t3
    p_shaft = em_shaft_power(p_w3, ea.drive_efficiency)
    p_lem = p_shaft - p_w3
    w_m_bar = vb_t3 / p.axles.radius3_m * ea.ratio
    t_m = p_shaft / w_m_bar if w_m_bar > 1e-6 else 0.0
    if ea.loss_model > 0:
        p_elec = 0.0
        if ea.on > 0 and not (f3 == 0.0 and ea.disconnect > 0):
            p_elec = motor_electric_power(tb.motor.loss, t_m, w_m_bar)
    else:
        p_elec = electric_power(p_shaft, ea.electric_efficiency)
    return p_shaft, p_lem, p_elec, t_m, w_m_bar


@inline
def step_powers(p, tb, st, f3, vb_t3, dt):
    """:func:`powers` of the step; with the loss model, the motor's temperature moves with
    its losses over ``dt`` (:func:`hatsim.physics.emotor.thermal_step`)."""
    p_shaft, p_lem, p_elec, t_m, w_m = powers(p, tb, f3, vb_t3)
    if p.eaxle.loss_model > 0:
        st.eaxle.thermal = thermal_step(tb.motor, st.eaxle.thermal, p_elec - p_shaft, w_m,
                                        dt)
    return p_shaft, p_lem, p_elec, t_m


@inline
def rest(p, tb, st, dt):
    """The motor at rest for ``dt``: it cools."""
    if p.eaxle.loss_model > 0:
        st.eaxle.thermal = thermal_step(tb.motor, st.eaxle.thermal, 0.0, 0.0, dt)
