"""The compiled time-domain loop (numba ``njit``, ``cache=True``).

Everything Python-level (validation, tables, strategies' set-up) happens in
:mod:`hatsim.simulate`; this module holds only the sequential inner loop and the few scalar
helpers it needs. The physics formulas are the shared ones of :mod:`hatsim.physics`, compiled
here unchanged (one formula, one place). Setting ``NUMBA_DISABLE_JIT=1`` runs the very same
code in pure Python.

Step scheme
-----------
Each step has a constant acceleration a over dt: v2 = v1 + a dt, ds = (v1 + v2)/2 dt. Forces
are evaluated at the predicted mid-step speed; every power written out is the step's mean
(force x mean speed), so sum(P dt) is the step's work and the energy balance closes to
round-off: engine + motor = kinetic + potential + aero + rolling + brake + losses.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from numba import njit


_HERE = Path(__file__).resolve()
_SOURCES_DIGEST = hashlib.sha256(b"".join(
    p.read_bytes() for p in [_HERE] + sorted((_HERE.parent / "physics").glob("*.py")))
).hexdigest()
"""Digest of this file and of the physics sources compiled into it, as imported."""


def _register_cache_locators() -> None:
    """Key this module's numba cache on all the sources compiled into it.

    numba stamps a cached function with its own file only. The physics helpers inlined
    here live in other files, so an edit to one of them would otherwise keep loading stale
    machine code. The locators below add the digest of those sources, taken when this
    module was imported, to the stamp; an index written under another digest (by another
    version, or by a process still holding the old sources) is ignored and rewritten. They
    cover the three places numba may cache to (``NUMBA_CACHE_DIR``, ``__pycache__``, the
    user cache), and answer only for this file. This uses numba's cache-locator hook
    (``numba.core.caching``); if that is missing the plain file stamp applies.
    """
    try:
        from numba.core import caching as nc
        bases = (nc.UserProvidedCacheLocator, nc.InTreeCacheLocator,
                 nc.UserWideCacheLocator)
        impl = getattr(nc, "CacheImpl", None) or nc._CacheImpl
    except (ImportError, AttributeError):
        return
    if any(getattr(c, "_hatsim_kernel", False) for c in impl._locator_classes):
        return

    def locator(base):
        class _Locator(base):
            _hatsim_kernel = True

            def get_source_stamp(self):
                return (base.get_source_stamp(self), _SOURCES_DIGEST)

            @classmethod
            def from_function(cls, py_func, py_file):
                if Path(py_file).resolve() != _HERE:
                    return None
                return super().from_function(py_func, py_file)

        _Locator.__name__ = f"HatsimKernel{base.__name__}"
        return _Locator

    impl._locator_classes = [locator(b) for b in bases] + list(impl._locator_classes)


_register_cache_locators()

from hatsim.physics import axles as _axles
from hatsim.physics import driveline as _dl
from hatsim.physics import engine as _eng
from hatsim.physics.loads import (aero_drag_force, linear_slip, rolling_coefficient,
                                  slope_force, wheel_tangential_speed)
from hatsim.physics.powerbalance import electric_power, em_shaft_power

# loads and powerbalance are register_jitable (their own source compiles here); the other
# physics helpers are compiled here. Small helpers are inlined into their callers at
# numba-IR level: a call between separately compiled functions passes every array as a
# struct and costs tens of ns, more than the helper's own work
_inl = njit(cache=True, inline="always")

axle_loads = _inl(_axles.axle_loads)
bilinear = _inl(_dl.bilinear)
inverse_torque = _inl(_dl.inverse_torque)
curve_torque = _inl(_eng.curve_torque)
dynamic_full_load_power = _inl(_eng.dynamic_full_load_power)

# ---- indices into the scalar parameter vector P -------------------------------------------
(P_MASS, P_MRED, P_G, P_RHO, P_RR_A1, P_RR_B1, P_RR_A2, P_RR_B2, P_RR_A3, P_RR_B3,
 P_R2, P_R3, P_MU2, P_MU3, P_CS2, P_CS3, P_SLIP_ON, P_AERO_H, P_AERO_SHARE,
 P_W_IDLE, P_I_ENG, P_P_AUX, P_AXLE_RATIO,
 P_T_INTERRUPT, P_T_MIN_SHIFT, P_RESERVE, P_START_GEAR, P_W_SLIP, P_CLUTCH_LOSS,
 P_EM_ON, P_EM_TMAX, P_EM_PMAX, P_EM_WMAX, P_EM_RATIO, P_EM_ETA_DRIVE, P_EM_ETA_ELEC,
 P_DT_MAX, P_DS_MAX, P_KP, P_KI, P_LAC_ON, P_LAC_DEC, P_LAC_VMIN, P_OVERSPEED,
 P_OVERSPEED_VMIN, P_T_END_MAX, P_STRATEGY, P_W_UP_EMERG, P_STOP_CLUTCH_V,
 P_T_SHIFT_CHECK, P_PT1_ON, P_RET, P_RET_RATIO, P_OVS_BRAKE) = range(54)
N_PARAMS = 54

# retarder positions (P_RET)
RET_NONE = 0
RET_SECONDARY = 1
RET_PRIMARY = 2

# strategy kinds
STRAT_NONE = 0
STRAT_PAPER = 1
STRAT_PLAN = 2

# driver modes written to the time series
MODE_STAND = 0
MODE_DRIVE = 1
MODE_COAST = 2
MODE_BRAKE = 3
MODE_SHIFT = 4

# output columns
(O_T, O_DT, O_S, O_V, O_VT, O_A, O_GRADE, O_Z, O_GEAR, O_CLUTCH, O_WE, O_TE, O_PE, O_PAUX,
 O_PFLY, O_TEM, O_PEM, O_PEM_EL, O_PBRAKE, O_PAERO, O_PROLL, O_PGRADE, O_PKIN, O_PLGB,
 O_PLAX, O_PLEM, O_PLCL, O_PSLIP, O_N1, O_N2, O_N3, O_E2, O_E3, O_TRAC, O_LIMITED, O_MODE,
 O_F2, O_F3, O_PLRET) = range(39)
N_OUT = 39


@_inl
def interp1(x, xs, ys):
    """Linear interpolation, constant outside (scalar)."""
    n = xs.size
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    i = np.searchsorted(xs, x) - 1
    f = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + f * (ys[i + 1] - ys[i])


@_inl
def seg_index(s, sg):
    """Index i of the route sample with sg[i] <= s < sg[i+1] (clamped)."""
    i = np.searchsorted(sg, s, side="right") - 1
    return i if i > 0 else 0


@_inl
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


@_inl
def envelope_at(s, i, sg, env, vt, stop, d0_v, d0_d, lac_dec, is_brake, stop_done):
    """Envelope speed at distance s inside segment i (see :func:`brake_envelope`); a stop at
    sample i that has been served (i <= stop_done) no longer binds."""
    if i >= sg.size - 1:
        return env[sg.size - 1] if sg.size - 1 > stop_done else vt[sg.size - 1]
    lim = vt[i]
    if stop[i] > 0 and s <= sg[i] + 1e-9 and i > stop_done:
        lim = 0.0
    return min(lim, envelope_step(env[i + 1], sg[i + 1] - s, d0_v, d0_d, lac_dec, is_brake))


@_inl
def gear_in_torque(tg, tab, g, wg, w_in, t_out):
    """Gearbox input torque for gear g at input speed w_in and output torque t_out."""
    return bilinear(wg, tg[g], tab[g], w_in, t_out)


@njit(cache=True)
def retarder_torque(P, w_shaft, ret_w, ret_t):
    """Retarder drag torque on the shaft it sits on [N m] at that shaft's speed [rad/s]: the
    rotor turns ratio times faster and its loss torque acts ratio times on the shaft.
    Compiled on its own, not inlined (see :func:`dynamic_full_load_torque`)."""
    if P[P_RET] <= 0 or w_shaft <= 0.0:
        return 0.0
    q = P[P_RET_RATIO]
    return q * interp1(q * w_shaft, ret_w, ret_t)


@_inl
def tractor_engine_side(P, f2, v_t2, gear, ratios, wg, tg, tab, awg, atg, atab, t_ret_out,
                        t_ret_in):
    """Wheel force f2 of the drive axle -> (gearbox input torque, axle input torque) [N m]."""
    r2 = P[P_R2]
    ia = P[P_AXLE_RATIO]
    w_wheel = v_t2 / r2
    t_wheel = f2 * r2
    w_ax = w_wheel * ia
    t_ax_in = bilinear(awg, atg, atab, w_ax, t_wheel)
    # a retarder's drag: t_ret_out on the gearbox output (secondary), t_ret_in[gear] on its
    # input (primary), both evaluated once per step (:func:`retarder_torque`)
    t_in = gear_in_torque(tg, tab, gear, wg, w_ax * ratios[gear], t_ax_in + t_ret_out)
    return t_in + t_ret_in[gear], t_ax_in


@_inl
def tractor_wheel_force(P, t_in, v_t2, gear, ratios, wg, tg, tab, awg, atg, atab, t_ret_out,
                        t_ret_in):
    """Gearbox input torque -> wheel force of the drive axle (inverse of the loss maps)."""
    r2 = P[P_R2]
    ia = P[P_AXLE_RATIO]
    w_ax = v_t2 / r2 * ia
    w_in = w_ax * ratios[gear]
    t_ax_in = inverse_torque(wg, tg[gear], tab[gear], w_in, t_in - t_ret_in[gear]) - t_ret_out
    t_wheel = inverse_torque(awg, atg, atab, w_ax, t_ax_in)
    return t_wheel / r2


@njit(cache=True)
def retarder_step(P, w_ax, ratios, ret_w, ret_t, t_ret):
    """Fill t_ret[:n_gears] with a primary retarder's drag on the gearbox input per gear and
    t_ret[n_gears] with a secondary one's on the gearbox output, at cardan speed w_ax [N m]."""
    ng = ratios.size
    t_ret[:] = 0.0
    if P[P_RET] == RET_PRIMARY:
        for g in range(ng):
            t_ret[g] = retarder_torque(P, w_ax * ratios[g], ret_w, ret_t)
    elif P[P_RET] == RET_SECONDARY:
        t_ret[ng] = retarder_torque(P, w_ax, ret_w, ret_t)


@njit(cache=True)
def retarder_wheel_force(P, v_t2, awg, atg, atab, ret_w, ret_t):
    """Drive-axle force [N, <= 0] of a secondary retarder's drag while the gearbox is in
    neutral (the cardan shaft still turns with the wheels), through the axle's losses.

    In neutral the simulation leaves the axle's own drag out (F2 = 0 without a retarder), so
    only the change the retarder's torque makes is taken: the axle's output torque at input
    -T_ret less that at input 0."""
    if P[P_RET] != RET_SECONDARY:
        return 0.0
    w_ax = v_t2 / P[P_R2] * P[P_AXLE_RATIO]
    t_r = retarder_torque(P, w_ax, ret_w, ret_t)
    if t_r <= 0.0:
        return 0.0
    return (inverse_torque(awg, atg, atab, w_ax, -t_r)
            - inverse_torque(awg, atg, atab, w_ax, 0.0)) / P[P_R2]


@_inl
def axle_loads_at(P, geom, th, accel, f_aero, x3):
    """N1, N2, N3 [N] of the truck on angle th, accelerating, with drag f_aero split by
    P_AERO_SHARE (tractor / trailer) and the net road force x3 on the trailer tyres (e-axle
    force less their rolling resistance and brake share, positive forward)."""
    d2 = P[P_AERO_SHARE] * f_aero
    nn = axle_loads(geom[0], geom[1], geom[2], geom[3], geom[4], geom[5], geom[6], geom[7],
                    geom[8], geom[9], th, accel, f_aero - d2, d2, P[P_AERO_H], P[P_G], x3)
    return nn[0], nn[1], nn[2]


@_inl
def slip_spin_up_torque(f, slip_c, e0, f_e):
    """Engine torque [N m] that spinning the drive wheels up from slip ``e0`` to the slip of
    force ``f`` [N] takes within the step: slip_c (1/(1 - e(f)) - 1/(1 - e0)), with the
    linear tyre e(f) = f / f_e (``f_e`` = C N2 [N]) limited to +-0.5 and slip_c = I k v / dt
    (zero without tyre slip)."""
    if slip_c == 0.0:
        return 0.0
    e = min(max(f / f_e, -0.5), 0.5)
    return slip_c * (1.0 / (1.0 - e) - 1.0 / (1.0 - e0))


@njit(cache=True)
def solve_engine_limit(P, f_0, g_0, t_target, i_k, m_in, f3, f_res, v_t2, gear, ratios, wg,
                       tg, tab, awg, atg, atab, t_ret_out, t_ret_in, slip_c, e0, f_e):
    """Drive-axle force when the engine sits on a torque limit.

    Solves g(F) = T_in(F) + I k a(F) + S(F) - t_target = 0 with a(F) = (F + f3 - f_res)/m_in,
    where T_in(F) is the gearbox input torque for wheel force F (the loss tables) and t_target
    the limit torque less the auxiliaries: the engine's flywheel (I k, k = i_axle i_gear / r)
    takes or gives I k a as the truck accelerates, and S(F) what spinning the wheels up to the
    slip of F takes (:func:`slip_spin_up_torque`). ``f_0`` is the demanded force and ``g_0``
    its excess over the limit. Secant steps from a lossless first guess; the tables are
    piecewise linear, so two or three evaluations of T_in suffice.

    Returns (F, T_in(F), axle input torque at F).
    """
    kk = P[P_AXLE_RATIO] * ratios[gear] / P[P_R2]
    slope = 1.0 / kk + i_k / m_in + slip_c / f_e
    f_a = f_0
    g_a = g_0
    f_b = f_a - g_a / slope
    t_in, t_ax = tractor_engine_side(P, f_b, v_t2, gear, ratios, wg, tg, tab, awg, atg, atab,
                                     t_ret_out, t_ret_in)
    g_b = (t_in + i_k * (f_b + f3 - f_res) / m_in + slip_spin_up_torque(f_b, slip_c, e0, f_e)
           - t_target)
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
        t_in, t_ax = tractor_engine_side(P, f_b, v_t2, gear, ratios, wg, tg, tab, awg, atg,
                                         atab, t_ret_out, t_ret_in)
        g_b = (t_in + i_k * (f_b + f3 - f_res) / m_in
               + slip_spin_up_torque(f_b, slip_c, e0, f_e) - t_target)
    return f_b, t_in, t_ax


@_inl
def em_limits(P, v_t3):
    """Trailer motor: (max wheel force driving, max wheel force braking >= 0) [N]."""
    if P[P_EM_ON] <= 0:
        return 0.0, 0.0
    r3 = P[P_R3]
    wm = v_t3 / r3 * P[P_EM_RATIO]
    if wm >= P[P_EM_WMAX]:
        return 0.0, 0.0
    tmax = P[P_EM_TMAX]
    if wm > 1e-6 and P[P_EM_PMAX] / wm < tmax:
        tmax = P[P_EM_PMAX] / wm
    eta = P[P_EM_ETA_DRIVE]
    f_drive = tmax * P[P_EM_RATIO] * eta / r3
    f_brake = tmax * P[P_EM_RATIO] / eta / r3
    return f_drive, f_brake


@_inl
def strategy_force(kind, sp, plan_s, plan_f, s, v, v_ref, f_req, f_res, f_flat, f_em_max,
                   f_em_min, mode):
    """The strategy hook: trailer wheel force the e-axle should give this step [N].

    Parameters
    ----------
    kind : int
        STRAT_NONE (0: no e-axle force), STRAT_PAPER (1: Eqs. 16-20, P_em = P_r - P_c: the
        engine holds the flat-road load and the motor gives the road load beyond it, i.e.
        the grade's part, f_res - f_flat; at the cruise speed that is P_r - P_c exactly. With
        sp[2] = 0 the driver's accelerations are the engine's, with sp[2] = 1 the motor's
        (f_req - f_flat). Below the speed sp[1] the engine alone drives), STRAT_PLAN (2: a
        force planned over distance, e.g. by dynamic programming over the road ahead,
        interpolated from (plan_s, plan_f)).
    sp : array
        Strategy parameters.
    f_req : float
        Total tractive force the driver asks for at the wheels [N].
    f_res : float
        The driving resistances at the wheels (air, rolling, grade) [N]; f_req less the
        inertia force.
    f_flat : float
        What the resistances would be at this speed on the flat (air, rolling) [N].
    f_em_max, f_em_min : float
        The e-axle's current force limits (driving >= 0, braking <= 0) [N].
    mode : int
        The driver's mode this step (MODE_DRIVE, MODE_COAST, MODE_BRAKE, ...).
    """
    f = 0.0
    if kind == STRAT_PAPER:
        if v >= sp[1] and mode == MODE_DRIVE:
            f = (f_req if sp[2] > 0 else f_res) - f_flat
    elif kind == STRAT_PLAN:
        f = interp1(s, plan_s, plan_f)
    if f > f_em_max:
        f = f_em_max
    if f < f_em_min:
        f = f_em_min
    return f


@_inl
def gearbox_input_speed(P, v_t2, ratio):
    """Gearbox input (engine) speed [rad/s] at drive-wheel speed v_t2 [m/s] in a gear of
    ``ratio``."""
    return v_t2 / P[P_R2] * P[P_AXLE_RATIO] * ratio


@_inl
def net_full_load_torque(P, w, fl_w, fl_t):
    """The stationary full-load torque at engine speed w [rad/s] less the auxiliaries' [N m]."""
    return curve_torque(w, fl_w, fl_t) - P[P_P_AUX] / w


@_inl
def lands_in_gear(P, g, v_t2_end, f_dem, ratios, w_dn_t, w_dn_T, fl_w, fl_t, wg, tg, tab,
                  awg, atg, atab, t_ret_out, t_ret_in, e_land, pt1_w, pt1_tau):
    """True when gear g, at the speed the truck will have at the end of the shift's traction
    interruption, runs above idle and stays outside its downshift zone, i.e. where the
    downshift rule would not take the shift back.

    The gear is judged at the force the driver will ask for when that rule can first act,
    the minimum time between shift starts less the interruption after the landing: the
    demanded drive-axle force ``f_dem`` plus what the driver's P control (gain P_KP) still
    asks for to regain the ``e_land`` [m/s] lost in neutral, the truck (its inertial mass)
    gaining speed meanwhile with what gear g has beyond ``f_dem`` at its full load. With the
    dynamic (PT1) full load
    (P[P_PT1_ON]; time constant from ``pt1_w``, ``pt1_tau``) the engine rebuilds its power
    after the shift from the idle full load: that costs the truck (F - F_idle) tau / m of
    speed (F what is asked for), added to what is to regain; a gear that cannot even hold
    its speed is judged at its full load at the speed left after the rebuild. The torque is
    capped at the full load."""
    w = gearbox_input_speed(P, v_t2_end, ratios[g])
    if w < P[P_W_IDLE]:
        return False
    t_full = net_full_load_torque(P, w, fl_w, fl_t)
    t, _ = tractor_engine_side(P, f_dem, v_t2_end, g, ratios, wg, tg, tab, awg, atg, atab,
                               t_ret_out, t_ret_in)
    if e_land <= 0.0 and P[P_PT1_ON] <= 0:
        return not below_line(w, min(t, t_full), w_dn_t, w_dn_T)
    m_in = P[P_MASS] + P[P_MRED]
    t_wait = max(P[P_T_MIN_SHIFT] - P[P_T_INTERRUPT], 0.0)
    t_1, _ = tractor_engine_side(P, f_dem + 1000.0, v_t2_end, g, ratios, wg, tg, tab, awg,
                                 atg, atab, t_ret_out, t_ret_in)
    dt_df = max((t_1 - t) / 1000.0, 1e-9)              # gearbox input torque per wheel force
    dv_pt1 = 0.0
    if P[P_PT1_ON] > 0:
        # speed the PT1 rebuild of the engine's power costs: (F - F_idle) tau / m, F the
        # force asked for after the landing (the full load when there is speed to regain)
        t_idle_fl = curve_torque(P[P_W_IDLE], fl_w, fl_t) * P[P_W_IDLE] / w
        t_ask = t_full if e_land > 0.0 else min(t, t_full)
        dv_pt1 = (max(t_ask - t_idle_fl, 0.0) / dt_df / m_in
                  * interp1(w, pt1_w, pt1_tau))
    if t >= t_full:
        # no surplus: the gear runs at its full load, at the speed left after the rebuild
        w = gearbox_input_speed(P, v_t2_end - dv_pt1, ratios[g])
        if w < P[P_W_IDLE]:
            return False
        t = net_full_load_torque(P, w, fl_w, fl_t)
    elif e_land + dv_pt1 > 0.0:
        e = e_land + dv_pt1                            # speed to regain [m/s]
        a_sur = (t_full - t) / dt_df / m_in            # what the gear can add [m/s^2]
        kp = P[P_KP]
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
def choose_gear(P, ratios, f2_req, v_t2, v_t2_stall, gear, w_up_t, w_up_T, w_dn_t, w_dn_T,
                fl_w, fl_t, wg, tg, tab, awg, atg, atab, t_ret_out, t_ret_in, allow_normal,
                dv_shift, e_land, pt1_w, pt1_tau):
    """Shift decision (VECTO-style polygons, gear skipping, early upshift with torque reserve).

    Returns the gear to be in (0-based). ``v_t2`` is the drive wheels' speed the rules see
    (the speed now); ``v_t2_stall`` the one the stall (below idle) check sees (the step's
    predicted mid-speed, so a truck pulling away is not shifted down before it moves).
    ``allow_normal`` False allows only emergency shifts
    (engine below idle or above the upper limit). ``dv_shift`` (<= 0) is what the drive
    wheels' speed ``v_t2`` loses by the end of the traction interruption: the resistances'
    deceleration times the interruption, and the wheels' slip, gone while the clutch is
    open (the clutch closes at the vehicle's speed). An upshift must land the new gear, at
    that lower speed, outside the zone where the downshift rule would take it back
    (:func:`lands_in_gear`), as an AMT controller predicts; otherwise a truck crawling up a
    steep grade shifts up, loses its speed in neutral and shifts down again. ``e_land``
    [m/s]: the speed the driver will want back after the landing; ``pt1_w``, ``pt1_tau``:
    the PT1 time constants (see :func:`lands_in_gear`).
    """
    ng = ratios.size
    r2 = P[P_R2]
    ia = P[P_AXLE_RATIO]
    w_wheel_ax = v_t2 / r2 * ia
    w_in = w_wheel_ax * ratios[gear]
    # emergency: below idle (at the speed ``v_t2_stall``), or above the upper limit
    w_stall_ax = v_t2_stall / r2 * ia
    if w_stall_ax * ratios[gear] < P[P_W_IDLE] and gear > 0:
        g = gear - 1
        while g > 0 and w_stall_ax * ratios[g] < P[P_W_IDLE]:
            g -= 1
        return g
    if w_in >= P[P_W_UP_EMERG] and gear < ng - 1:
        g = gear + 1
        while g < ng - 1 and w_wheel_ax * ratios[g] >= P[P_W_UP_EMERG]:
            g += 1
        return g
    if not allow_normal:
        return gear
    # the current gear's operating point, shared by the down- and upshift tests
    t_cur, _ = tractor_engine_side(P, f2_req, v_t2, gear, ratios, wg, tg, tab, awg, atg,
                                      atab, t_ret_out, t_ret_in)
    # downshift while below the downshift line
    g = gear
    t = t_cur
    while g > 0:
        w = w_wheel_ax * ratios[g]
        if g != gear:
            t, _ = tractor_engine_side(P, f2_req, v_t2, g, ratios, wg, tg, tab, awg, atg,
                                          atab, t_ret_out, t_ret_in)
        if below_line(w, t, w_dn_t, w_dn_T):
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
            t, _ = tractor_engine_side(P, f2_req, v_t2, g, ratios, wg, tg, tab, awg, atg,
                                          atab, t_ret_out, t_ret_in)
        if above_line(w, t, w_up_t, w_up_T) and (
                dv_shift >= 0.0 or lands_in_gear(P, g + 1, v_t2 + dv_shift, f2_req, ratios,
                                                 w_dn_t, w_dn_T, fl_w, fl_t, wg, tg, tab, awg,
                                                 atg, atab, t_ret_out, t_ret_in, e_land,
                                                 pt1_w, pt1_tau)):
            g += 1
        else:
            break
    if g != gear:
        return g
    # early upshift: one gear, if above idle, not below its downshift line and with reserve
    if g < ng - 1:
        gn = g + 1
        w = w_wheel_ax * ratios[gn]
        if w >= P[P_W_IDLE] * 1.0:
            t, _ = tractor_engine_side(P, f2_req, v_t2, gn, ratios, wg, tg, tab, awg, atg,
                                          atab, t_ret_out, t_ret_in)
            t_e = t + P[P_P_AUX] / max(w, 1.0)
            t_full = curve_torque(w, fl_w, fl_t)
            if (not below_line(w, t, w_dn_t, w_dn_T)) and t_e <= (1.0 - P[P_RESERVE]) * t_full \
                    and (dv_shift >= 0.0 or lands_in_gear(P, gn, v_t2 + dv_shift, f2_req,
                                                          ratios, w_dn_t, w_dn_T, fl_w, fl_t,
                                                          wg, tg, tab, awg, atg, atab,
                                                          t_ret_out, t_ret_in, e_land, pt1_w,
                                                          pt1_tau)):
                return gn
    return g


@_inl
def _side(w, t, wa, ta, wb, tb):
    # > 0 when (w, t) lies left of / above the directed segment a -> b
    return (wb - wa) * (t - ta) - (tb - ta) * (w - wa)


@_inl
def polyline_side(w, t, ws, ts):
    """:func:`_side` of (w, t) against the first non-vertical segment of the polyline
    (ws, ts) whose speed range holds w; 0 where none does."""
    for k in range(ws.size - 1):
        if ws[k] <= w <= ws[k + 1] and ws[k + 1] != ws[k]:
            return _side(w, t, ws[k], ts[k], ws[k + 1], ts[k + 1])
    return 0.0


@_inl
def below_line(w, t, ws, ts):
    """True when (w, t) lies left of/above the downshift polyline or below its first speed."""
    if w < ws[0]:
        return True
    if w > ws[ws.size - 1]:
        return False
    return polyline_side(w, t, ws, ts) > 0


@_inl
def above_line(w, t, ws, ts):
    """True when (w, t) lies right of/below the upshift polyline or beyond its last speed."""
    if w > ws[ws.size - 1]:
        return True
    if w < ws[0]:
        return False
    return polyline_side(w, t, ws, ts) < 0


@njit(cache=True)
def launch_gear(P, ratios, f_need, fl_w, fl_t, wg, tg, tab, awg, atg, atab, t_ret_out, t_ret_in):
    """Highest gear whose full load at the clutch-slip speed gives f_need with reserve."""
    ng = ratios.size
    w_slip = P[P_W_SLIP]
    for g in range(ng - 1, -1, -1):
        t_avail = (curve_torque(w_slip, fl_w, fl_t) - P[P_P_AUX] / w_slip) * (1.0 - P[P_RESERVE])
        f = tractor_wheel_force(P, t_avail, 0.01, g, ratios, wg, tg, tab, awg, atg, atab,
                                t_ret_out, t_ret_in)
        # require the launch speed 2 m/s to be reachable above the slip threshold in this gear
        w_at_2 = 2.0 / P[P_R2] * P[P_AXLE_RATIO] * ratios[g]
        if f >= f_need and w_at_2 >= w_slip:
            return g
    return 0


@njit(cache=True)
def service_brake_force(f_drive, f_res, m_in, a):
    """Service-brake force [N, >= 0] that leaves the truck the acceleration ``a`` [m/s^2]:
    what the drive forces ``f_drive`` [N] give beyond the resistances ``f_res`` [N] and the
    inertial force m_in a (Newton's second law, m_in [kg] with the rotating masses); zero
    where they give less (the brake cannot push)."""
    return max(0.0, f_drive - f_res - m_in * a)


@_inl
def engine_run_down(w_e, dt, I_e, w_idle, dr_w, dr_t, p_aux):
    """Speed [rad/s] an engine at ``w_e`` with the clutch open reaches after ``dt``: it runs
    down on its drag torque and the auxiliaries' load towards idle, where its governor holds
    it (not at once: that would be an unbounded flywheel power in a short step)."""
    if w_e <= w_idle or I_e <= 0.0:
        return w_idle
    t_down = curve_torque(w_e, dr_w, dr_t) - p_aux / max(w_e, 1.0)    # < 0
    return max(w_idle, w_e + t_down * dt / I_e)


@njit(cache=True)
def dynamic_full_load_torque(t_full, w, p_prev, dt_prev, pt1_w, pt1_tau, p_floor):
    """Full-load torque [N m] at speed w on the dynamic (PT1) full load, from the stationary
    ``t_full`` (see :func:`hatsim.physics.engine.dynamic_full_load_power`). Compiled as its
    own function, not inlined: the loop runs faster when code it rarely needs stays out."""
    return dynamic_full_load_power(t_full * w, p_prev, dt_prev, interp1(w, pt1_w, pt1_tau),
                                   p_floor) / w


@njit(cache=True)
def run_kernel(P, sg, zg, grade_g, vt_g, vt_env, stop_g, eb, ec, bind, d0_v, d0_d, acc_v, acc_max,
               acc_min, cda_v, cda_t, fl_w, fl_t, dr_w, dr_t, ratios, wg, tg, tab, awg, atg,
               atab, w_up_t, w_up_T, w_dn_t, w_dn_T, sp, plan_s, plan_f, geom, pt1_w, pt1_tau,
               ret_w, ret_t, out):
    """Simulate the whole route; fill ``out`` row by row and return the number of rows.

    ``vt_g`` is the target speed per sample; ``vt_env`` the target the look-ahead plans for
    (the target plus the allowed overspeed where the road falls there), from which the
    envelopes ``eb``, ``ec`` were built. ``pt1_w`` [rad/s], ``pt1_tau`` [s]: the PT1 time
    constant of the dynamic full load (used when P[P_PT1_ON] > 0). ``ret_w`` [rad/s],
    ``ret_t`` [N m]: the retarder's rotor loss curve (used when P[P_RET] > 0)."""
    n_max = out.shape[0]
    s_end = sg[sg.size - 1]
    m = P[P_MASS]
    m_in = m + P[P_MRED]
    g_acc = P[P_G]
    rho = P[P_RHO]
    r2 = P[P_R2]
    r3 = P[P_R3]
    I_e = P[P_I_ENG]
    p_aux = P[P_P_AUX]
    ia = P[P_AXLE_RATIO]
    kind = int(P[P_STRATEGY])
    slip_on = P[P_SLIP_ON] > 0
    pt1_on = P[P_PT1_ON] > 0
    # retarder drag of the step: per gear on the gearbox input (primary, t_ret_in[g]) or on
    # its output (secondary, t_ret_out); zero without a retarder
    ret_kind = int(P[P_RET])
    t_ret_in = np.zeros(ratios.size + 1)
    t_ret_out = 0.0
    # floor of the dynamic full load: the stationary full-load power at idle (VECTO)
    p_fl_idle = curve_torque(P[P_W_IDLE], fl_w, fl_t) * P[P_W_IDLE]
    t_eng_span = np.max(fl_t) - np.min(dr_t)      # full load to drag [N m]
    p_prev = 0.0         # engine power and length of the previous step (PT1 full load)
    dt_prev = 0.0

    t = 0.0
    s = sg[0]
    v = 0.0
    gear = int(P[P_START_GEAR]) - 1
    if gear < 0:
        gear = 0
    clutch = 0           # 0 open, 1 slipping, 2 closed
    w_e = P[P_W_IDLE]
    a_prev = 0.0
    x3_prev = 0.0        # net road force on the trailer tyres, previous step [N]
    integ = 0.0
    t_last_shift = -1e9
    t_next_check = 0.0
    shift_left = 0.0
    shift_target = gear
    shift_frac = 0.0
    slip_room = 0.0
    lock = False
    stand_left = stop_g[0] if stop_g[0] > 0 else 0.0
    stop_done = -1       # index of the last stop served
    if stand_left > 0:
        stop_done = 0
    latched = False
    braking = False
    lat_s = 0.0
    lat_v = 0.0
    e2 = 0.0
    e3 = 0.0
    n1 = 0.0
    n2 = 0.0
    n3 = 0.0
    k = 0
    at_end = False
    while k < n_max and not at_end:
        i = seg_index(s, sg)
        z = interp1(s, sg, zg)
        # grade of the step: mean slope of the elevation over the predicted step (VECTO's
        # theta = atan(dz/ds)); at rest, the grade of the sample
        ds_look = max(v, 0.0) * min(P[P_DT_MAX], P[P_DS_MAX] / max(v, 1e-3))
        if ds_look > 1e-3 and s + ds_look <= s_end:
            grade = (interp1(s + ds_look, sg, zg) - z) / ds_look
        else:
            grade = grade_g[i]
        th = math.atan(grade)
        vt = vt_g[i]
        if stop_g[i] > 0 and i > stop_done and s >= sg[i] - 1e-6 and v < 0.05:
            # arrived at a stop sample
            stand_left = stop_g[i]
            stop_done = i
            v = 0.0
            if s - sg[i] < 1e-3:
                s = sg[i]     # round-off only: a truck that came to rest beyond stays there
        row = out[k]
        mode = MODE_DRIVE
        # ---------------------------------------------------------------- standing
        if stand_left > 0 or (v <= 0.0 and s >= s_end - 1e-6):
            if s >= s_end - 1e-6 and stand_left <= 0:
                at_end = True
                break
            dt = min(P[P_DT_MAX], stand_left)
            stand_left -= dt
            if stand_left < 1e-9:
                stand_left = 0.0
            w_prev = w_e
            w_e = P[P_W_IDLE]
            p_fly = 0.5 * I_e * (w_e * w_e - w_prev * w_prev) / dt
            t_e = (p_aux + p_fly) / w_e
            clutch = 0
            t += dt
            row[:] = 0.0
            row[O_T] = t
            row[O_DT] = dt
            row[O_S] = s
            row[O_VT] = 0.0
            row[O_GRADE] = grade
            row[O_Z] = z
            row[O_GEAR] = 0
            row[O_WE] = w_e
            row[O_TE] = t_e
            row[O_PE] = t_e * w_e
            row[O_PAUX] = p_aux
            row[O_PFLY] = p_fly
            row[O_MODE] = MODE_STAND
            row[O_N1], row[O_N2], row[O_N3] = axle_loads_at(P, geom, th, 0.0, 0.0, 0.0)
            p_prev = t_e * w_e
            dt_prev = dt
            a_prev = 0.0
            x3_prev = 0.0
            k += 1
            continue

        # ---------------------------------------------------------------- step length
        if v > 0.0:
            dt = min(P[P_DT_MAX], P[P_DS_MAX] / v)
        else:
            dt = min(P[P_DT_MAX], math.sqrt(2.0 * P[P_DS_MAX] / max(interp1(0.0, acc_v, acc_max),
                                                                    0.1)))
        if shift_left > 0.0:
            # a traction interruption ends exactly on time (VECTO too); what is left of it is
            # taken in one step, or in two equal ones, so no step is a sliver
            if dt >= shift_left:
                dt = shift_left
            elif shift_left < 2.0 * dt:
                dt = 0.5 * shift_left
        if t + dt > P[P_T_END_MAX]:
            break
        # ---------------------------------------------------------------- driver
        e_b = envelope_at(s, i, sg, eb, vt_env, stop_g, d0_v, d0_d, P[P_LAC_DEC], True,
                          stop_done)
        a_hi = interp1(v, acc_v, acc_max)
        a_lo = interp1(v, acc_v, acc_min)
        # look-ahead coasting latch
        if latched and s >= lat_s - 1e-6:
            latched = False
        if (not latched) and P[P_LAC_ON] > 0 and v >= P[P_LAC_VMIN]:
            e_c = envelope_at(s, i, sg, ec, vt_env, stop_g, d0_v, d0_d, P[P_LAC_DEC], False,
                              stop_done)
            if v > e_c + 1e-3 and e_c < vt - 1e-6:
                j = bind[min(i + 1, sg.size - 1)]
                latched = True
                lat_s = sg[j]
                lat_v = vt_env[j] if stop_g[j] <= 0 else 0.0
        # brake phase: starts on the braking curve, holds until no lower target binds
        # (only an envelope below the target binds: above the target is the overspeed rule's)
        if v > e_b + 1e-3 and e_b < vt - 1e-6:
            braking = True
        elif braking and (e_b >= vt - 1e-6 or v <= 0.0):
            braking = False
        want_brake = braking
        v_ref = min(vt, e_b)
        if latched:
            v_ref = min(v_ref, lat_v)
        overspeed_ok = grade < 0.0 and vt > P[P_OVERSPEED_VMIN]
        v_upper = vt + (P[P_OVERSPEED] if overspeed_ok else 0.0)
        # acceleration command
        if want_brake:
            mode = MODE_BRAKE
            ds_p = max(v * dt, 1e-3)
            e_next = envelope_at(min(s + ds_p, s_end), seg_index(min(s + ds_p, s_end), sg),
                                 sg, eb, vt_env, stop_g, d0_v, d0_d, P[P_LAC_DEC], True,
                                 stop_done)
            a_cmd = (e_next * e_next - v * v) / (2.0 * ds_p)
            a_cmd = min(max(a_cmd, 3.0 * a_lo), 0.0)
            integ = 0.0
        elif latched and v > lat_v + 1e-3:
            # look-ahead coasting: engine on its drag curve, deceleration at most lac_dec
            mode = MODE_COAST
            a_cmd = -P[P_LAC_DEC]
            integ = 0.0
        else:
            err = v_ref - v
            a_cmd = P[P_KP] * err + P[P_KI] * integ
            if v < 0.5 and v_ref > 0.5:
                a_cmd = a_hi         # drive-off: full acceleration, integrator frozen
            elif a_cmd > a_hi:
                a_cmd = a_hi
            elif a_cmd < a_lo:
                a_cmd = a_lo
            else:
                integ += err * dt
        # final approach to a stop: land on it
        j_stop = -1
        if i + 1 < sg.size and stop_g[i + 1] > 0 and i + 1 > stop_done:
            j_stop = i + 1
        elif stop_g[i] > 0 and i > stop_done and s < sg[i] + 1e-9:
            j_stop = i
        if j_stop >= 0 and v > 0.0:
            d_rem = sg[j_stop] - s
            if d_rem <= v * dt + 1e-9 or (d_rem < 2.0 and v < 1.0):
                # constant deceleration that stops exactly at the stop
                a_cmd = -v * v / (2.0 * max(d_rem, 1e-6))
                dt = 2.0 * max(d_rem, 1e-6) / v
                mode = MODE_BRAKE
        if s_end - s <= v * dt and j_stop < 0 and v > 0:
            dt = max((s_end - s) / v, 1e-4)
            at_end = True

        # ---------------------------------------------------------------- resistances
        v_mid = max(v + 0.5 * a_cmd * dt, 0.0)
        cda = interp1(v_mid, cda_v, cda_t)
        f_aero = aero_drag_force(v_mid, cda, rho)
        # load transfer from the previous step's acceleration and trailer tyre force
        n1, n2, n3 = axle_loads_at(P, geom, th, a_prev, f_aero, x3_prev)
        f_roll3 = rolling_coefficient(v_mid, P[P_RR_A3], P[P_RR_B3]) * n3
        f_roll = (rolling_coefficient(v_mid, P[P_RR_A1], P[P_RR_B1]) * n1
                  + rolling_coefficient(v_mid, P[P_RR_A2], P[P_RR_B2]) * n2 + f_roll3)
        f_grade = slope_force(m, th, g_acc)
        f_res = f_aero + f_roll + f_grade
        f_req = m_in * a_cmd + f_res

        # ---------------------------------------------------------------- e-axle (strategy)
        # the motor's limits at the fastest the step may go (the truck may accelerate beyond
        # the command, e.g. coasting downhill), so its power stays within the rating
        v_t3 = wheel_tangential_speed(max(v + 0.5 * max(a_cmd, a_prev) * dt, 0.0), e3)
        f3_max, f3_brk = em_limits(P, v_t3)
        f3_lim_trac = P[P_MU3] * n3
        if slip_on and f3_max > 0.0:
            # driving at its limit the motor turns faster by the slip that force builds: its
            # power limit holds at the wheel's mean speed over the step
            e_hi = min(max(linear_slip(min(f3_max, f3_lim_trac), n3, P[P_CS3]), e3), 0.5)
            f3_max = em_limits(P, v_t3 * (1.0 - e3) / (1.0 - 0.5 * (e3 + e_hi)))[0]
        trac = 0
        f3_hi = min(f3_max, f3_lim_trac)
        f3_lo = -min(f3_brk, f3_lim_trac)
        f3 = strategy_force(kind, sp, plan_s, plan_f, s, v_mid, v_ref, f_req, f_res,
                            f_aero + f_roll / math.cos(th), f3_hi, f3_lo, mode)

        # ---------------------------------------------------------------- tractor
        v_t2 = wheel_tangential_speed(v_mid, e2)
        f2_req = f_req - f3
        # the acceleration the truck has had (the last step's, between 0 and the command):
        # where the command is more than the engine gives at its full load, what the step
        # will come close to
        a_est = min(max(a_prev, 0.0), a_cmd) if a_cmd > 0.0 else a_cmd
        if ret_kind != RET_NONE:
            retarder_step(P, v_t2 / r2 * ia, ratios, ret_w, ret_t, t_ret_in)
            t_ret_out = t_ret_in[ratios.size]
        in_shift = shift_left > 0.0
        # gear choice before the step (not while standing still or shifting)
        # the shift rules run every P_T_SHIFT_CHECK seconds (emergency shifts every step)
        allow = (t - t_last_shift) >= P[P_T_MIN_SHIFT] and t >= t_next_check
        if allow:
            t_next_check = t + P[P_T_SHIFT_CHECK]
        if (not in_shift) and v > 1.0 and (clutch == 2 or (clutch == 1 and a_cmd <= 0.0)):
            # an upshift is judged where it lands: at the speed left after the interruption,
            # and (driving) with what the driver asks for to regain it by the time the
            # downshift rule can first act (the minimum time between shift starts)
            dv_roll = min((f3 - f_res) / m_in, 0.0) * P[P_T_INTERRUPT]
            e_land = -dv_roll if (mode == MODE_DRIVE and not latched) else 0.0
            # the controller sees the drive wheels' mid-step speed at the acceleration the
            # truck has (a_est), not at the commanded one; the stall check keeps the
            # commanded mid-speed
            v_t2_now = wheel_tangential_speed(max(v + 0.5 * a_est * dt, 0.0), e2)
            g_new = choose_gear(P, ratios, f2_req, v_t2_now, v_t2, gear, w_up_t, w_up_T,
                                w_dn_t, w_dn_T, fl_w, fl_t, wg, tg, tab, awg, atg, atab,
                                t_ret_out, t_ret_in, allow, dv_roll + min(v - v_t2_now, 0.0),
                                e_land, pt1_w, pt1_tau)
            if g_new != gear:
                shift_target = g_new
                shift_left = P[P_T_INTERRUPT]
                t_last_shift = t
                in_shift = shift_left > 0.0
                if not in_shift:
                    gear = g_new
        if clutch == 0 and not in_shift and v_ref > 0.0 and mode != MODE_BRAKE:
            # launch: choose the gear, close the clutch (slipping)
            if P[P_START_GEAR] > 0:
                gear = int(P[P_START_GEAR]) - 1
            else:
                f_need = m_in * min(a_hi, 0.6) + f_res
                gear = launch_gear(P, ratios, f_need, fl_w, fl_t, wg, tg, tab, awg, atg, atab,
                                   t_ret_out, t_ret_in)
            clutch = 1
        w_ax = v_t2 / r2 * ia
        f2 = 0.0
        f_brake = 0.0
        t_in = 0.0
        t_ax_in = 0.0
        t_e = 0.0
        w_e_new = w_e
        limited = 0
        if in_shift:
            mode = MODE_SHIFT
            # traction interrupted: rolling (F2 = a secondary retarder's drag only), brake
            # only to respect v_upper
            f2 = retarder_wheel_force(P, v_t2, awg, atg, atab, ret_w, ret_t)
            a_roll = (f2 + f3 - f_res) / m_in
            if want_brake:
                f_brake = service_brake_force(f2 + f3, f_res, m_in, a_cmd)
            elif (a_roll > 0.0 and v + a_roll * dt > max(v_upper, e_b) + 0.01) or a_roll > a_hi:
                a_t = min(max(v_upper, e_b) - v, 0.0) / dt if v > max(v_upper, e_b) else 0.0
                a_t = min(a_t, a_hi)
                f_brake = service_brake_force(f2 + f3, f_res, m_in, a_t)
            # the engine speed moves towards the new gear's; the goal is taken at the end of
            # the step (below, once the step's acceleration is known)
            shift_frac = min(dt / shift_left, 1.0)
            shift_left -= dt
            if shift_left <= 1e-9:
                shift_left = 0.0
                gear = shift_target
        elif clutch == 0:
            # clutch open (stopping): brakes only (and a secondary retarder's drag)
            f2 = retarder_wheel_force(P, v_t2, awg, atg, atab, ret_w, ret_t)
            f_brake = service_brake_force(f2 + f3, f_res, m_in, a_cmd)
            w_e_new = engine_run_down(w_e, dt, I_e, P[P_W_IDLE], dr_w, dr_t, p_aux)
        else:
            w_in = w_ax * ratios[gear]
            kr = ia * ratios[gear] / r2           # gearbox input speed per wheel speed [1/m]
            w_gb0 = wheel_tangential_speed(v, e2) * kr
            # the clutch slips while the gearbox input is below the slip speed and below the
            # engine's speed at the step's start; it locks within the step where the input
            # reaches the engine's speed
            slipping = w_gb0 < P[P_W_SLIP] and w_gb0 < w_e
            clutch = 1 if slipping else 2
            # engine limits at the step's mean engine speed (where its torque is reported),
            # minus aux and flywheel: I k a / (1 - e) as the truck accelerates (k: kr,
            # V_t = V/(1 - e)), the catch-up where the clutch has just locked (t_sync) and the
            # spin-up to the drive wheels' new slip (inside the solve, a function of the force).
            # The curve is read at the acceleration the step ends up with: the command, or
            # what the limit leaves (re-read until it settles)
            f_e = P[P_CS2] * max(n2, 1.0)
            f2_adh = P[P_MU2] * n2
            t_in_req, t_ax_req = tractor_engine_side(P, f2_req, v_t2, gear, ratios, wg, tg, tab,
                                                     awg, atg, atab, t_ret_out, t_ret_in)
            # a slipping clutch locks within the step if the input reaches the engine's speed
            # at the commanded acceleration; the engine then follows the input as with a
            # closed clutch (its speed ahead of the input's at the start gives t_sync < 0).
            # Should the limited acceleration not get there, the clutch keeps slipping (the
            # engine ends at its own speed; below)
            lock = slipping and (wheel_tangential_speed(max(v + a_cmd * dt, 0.0), e2) * kr
                                 >= w_e)
            slip_c = 0.0
            t_sync = 0.0
            k_fly = 0.0
            if not slipping or lock:
                k_fly = kr / (1.0 - e2)
                if slip_on:
                    slip_c = I_e * kr * max(v + a_cmd * dt, 0.0) / dt
                t_sync = I_e * (w_gb0 - w_e) / dt
            f2 = f2_req
            t_in = t_in_req
            t_ax_in = t_ax_req
            t_spin_req = slip_spin_up_torque(min(max(f2_req, -f2_adh), f2_adh), slip_c, e2,
                                             f_e)
            at_limit = 0                      # 1: full load, -1: drag
            # first read at the acceleration the truck has had (up to the command): near
            # full load that is what the limit gives, so one solve settles; a step the
            # limit does not bind there is checked again at the command, where it ends
            a_st = a_cmd if slipping else a_est
            f_st = f2_req
            t_full = 0.0
            t_drag = 0.0
            t_aux = 0.0
            w_chk_prev = -1.0
            w_gb1 = w_gb0
            for it in range(5):
                e_st = e2
                if slip_on and (not slipping or lock):
                    e_st = min(max(linear_slip(min(max(f_st, -f2_adh), f2_adh), n2,
                                               P[P_CS2]), -0.5), 0.5)
                w_gb1 = wheel_tangential_speed(max(v + a_st * dt, 0.0), e_st) * kr
                if not slipping or lock:
                    w_chk = 0.5 * (w_e + max(w_gb1, w_e if lock else 0.0))
                else:
                    # slipping throughout: read at the engine's own speed; it runs up only
                    # with what the clutch leaves it (below)
                    w_chk = w_e
                if at_limit != 0 and abs(w_chk - w_chk_prev) <= 1e-5 * w_chk:
                    break                      # read where it was read: settled
                w_chk_prev = w_chk
                t_f = curve_torque(w_chk, fl_w, fl_t)
                if pt1_on:
                    t_f = dynamic_full_load_torque(t_f, w_chk, p_prev, dt_prev, pt1_w,
                                                   pt1_tau, p_fl_idle)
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
                f2, t_in, t_ax_in = solve_engine_limit(P, f2_req, t_e - t_lim,
                                                       t_lim - t_aux - t_sync, I_e * k_fly,
                                                       m_in, f3, f_res, v_t2, gear, ratios,
                                                       wg, tg, tab, awg, atg, atab,
                                                       t_ret_out, t_ret_in, slip_c, e2, f_e)
                if at_limit == -1:
                    break
                if f2 > f2_req:               # never more than the driver asks for
                    f2 = f2_req
                    t_in = t_in_req
                    t_ax_in = t_ax_req
                a_st = (f2 + f3 - f_res) / m_in
                f_st = f2
            # what a slipping clutch leaves the engine to run up towards the slip speed with
            slip_room = max(t_full - t_in - t_aux, 0.0)
            if at_limit != 0:
                if at_limit == 1:
                    limited = 1
                else:
                    # engine on its drag curve: coast, or brake for the rest
                    a_coast = (f2 + f3 - f_res) / m_in
                    # where overspeed is allowed (downhill) the driver coasts back along the
                    # drag curve and brakes only if coasting would raise the speed beyond
                    # target + overspeed (VECTO notes, Sect. 3.4). Above the target where it
                    # is not allowed, it brakes back to the target when P_OVS_BRAKE is set
                    # (VECTO 3.0.1: the underloaded drive action becomes a brake action to
                    # the target) and coasts back otherwise
                    back_brake = (P[P_OVS_BRAKE] > 0 and not overspeed_ok
                                  and v > vt + 1e-3 and mode != MODE_COAST)
                    if mode == MODE_BRAKE or a_coast > a_cmd and (
                            (a_coast > 0.0 and v + a_coast * dt > v_upper + 1e-3)
                            or want_brake or back_brake):
                        # brake so that the commanded deceleration is met
                        a_goal = a_cmd
                        if not want_brake and mode != MODE_BRAKE and not back_brake:
                            a_goal = min(max((v_upper - v) / dt, a_cmd), a_coast)
                        f_brake = service_brake_force(f2 + f3, f_res, m_in, a_goal)
                        mode = MODE_BRAKE
                    else:
                        mode = MODE_COAST
            # clutch disengage when stopping and the engine would fall below idle
            if (mode == MODE_BRAKE or mode == MODE_COAST or a_cmd <= 0.0) and (
                    v < P[P_STOP_CLUTCH_V] or gear == 0) and w_in < P[P_W_IDLE]:
                clutch = 0
                f2 = retarder_wheel_force(P, v_t2, awg, atg, atab, ret_w, ret_t)
                t_in = 0.0
                t_ax_in = 0.0
                w_e_new = engine_run_down(w_e, dt, I_e, P[P_W_IDLE], dr_w, dr_t, p_aux)
                f_brake = service_brake_force(f2 + f3, f_res, m_in, a_cmd)
        # traction limit of the drive axle
        f2_lim = P[P_MU2] * n2
        if f2 > f2_lim:
            f2 = f2_lim
            trac = 1
            t_in, t_ax_in = tractor_engine_side(P, f2, v_t2, gear, ratios, wg, tg, tab,
                                                awg, atg, atab, t_ret_out, t_ret_in)
        elif f2 < -f2_lim:
            f2 = -f2_lim
            trac = 1
        if f3 >= f3_lim_trac * 0.999 and f3 > 0:
            trac = 1

        # ---------------------------------------------------------------- integrate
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
                f_grade = f_res - f_aero - f_roll
            else:
                # the truck comes to rest within the step (brakes then hold it)
                dt = -v / a
                v2 = 0.0
                a = (v2 - v) / dt
                f_brake = service_brake_force(f2 + f3, f_res, m_in, a)
        if v2 < 1e-3 and mode == MODE_BRAKE:
            v2 = 0.0
            a = (v2 - v) / dt
            f_brake = service_brake_force(f2 + f3, f_res, m_in, a)
        vbar = 0.5 * (v + v2)
        ds = vbar * dt

        # slip update (explicit: the step's forces give the slip at its end); the wheels'
        # mean tangential speed is the mean of their start and end speeds, so that with the
        # clutch closed the gearbox input's mean speed is the engine's
        e2_0 = e2
        e3_0 = e3
        if slip_on:
            e2 = linear_slip(f2, n2, P[P_CS2])
            e3 = linear_slip(f3, n3, P[P_CS3])
            e2 = min(max(e2, -0.5), 0.5)
            e3 = min(max(e3, -0.5), 0.5)
        vb_t2 = 0.5 * (wheel_tangential_speed(v, e2_0) + wheel_tangential_speed(v2, e2))
        vb_t3 = 0.5 * (wheel_tangential_speed(v, e3_0) + wheel_tangential_speed(v2, e3))
        # powers over the step (at the step-mean speed)
        w_wheel2 = vb_t2 / r2
        w_axin = w_wheel2 * ia
        w_in_m = w_axin * ratios[gear]
        # the engine's speed state is its end-of-step speed, so that its step mean
        # (w_e + w_e_new)/2 is the gearbox input's mean speed with the clutch closed and the
        # flywheel power I (w_e_new^2 - w_e^2)/(2 dt) is I w a k, as the limits assumed
        w_ax_end = wheel_tangential_speed(v2, e2) / r2 * ia
        if in_shift:
            w_e_new = max(w_e + (w_ax_end * ratios[shift_target] - w_e) * shift_frac,
                          P[P_W_IDLE])
        if clutch == 0 or in_shift:
            # only a secondary retarder turns: the wheels drive it through the axle
            t_r = retarder_torque(P, w_axin, ret_w, ret_t) if f2 < 0.0 else 0.0
            p_lret = t_r * w_axin
            p_lax = -f2 * r2 * w_wheel2 - p_lret
            p_lgb = 0.0
            p_clutch_in = 0.0
            p_lcl = 0.0
        else:
            p_lax = t_ax_in * w_axin - f2 * r2 * w_wheel2
            if P[P_RET] == RET_SECONDARY:
                p_lret = retarder_torque(P, w_axin, ret_w, ret_t) * w_axin
            elif P[P_RET] == RET_PRIMARY:
                p_lret = retarder_torque(P, w_in_m, ret_w, ret_t) * w_in_m
            else:
                p_lret = 0.0
            p_lgb = t_in * w_in_m - t_ax_in * w_axin - p_lret
            if clutch == 1:
                # towards the slip speed, or the gearbox input's once that passes it (the
                # clutch locks), as fast as the torque the clutch leaves the engine allows
                # the engine runs up towards the slip speed with what the clutch leaves it, and
                # turns with the gearbox input once that reaches it (the clutch locks)
                w_run = max(P[P_W_SLIP], w_e)
                if lock:                            # the limit was read for the lock
                    w_run = w_e
                elif I_e > 0.0:
                    w_run = min(w_run, w_e + slip_room * dt / I_e)
                w_e_new = max(w_run, w_ax_end * ratios[gear])
                # a slipping clutch dissipates T (w_engine - w_gearbox) while it drives; with
                # drag torque (braking towards a stop) it is taken as power-conserving, as in
                # VECTO, rather than as a negative loss
                if P[P_CLUTCH_LOSS] > 0 and t_in > 0.0:
                    # at the engine's mean speed (no loss where it ran below the gearbox's)
                    p_clutch_in = t_in * max(0.5 * (w_e + w_e_new), w_in_m)
                    p_lcl = p_clutch_in - t_in * w_in_m
                else:
                    p_clutch_in = t_in * w_in_m
                    p_lcl = 0.0
            else:
                # (never below idle: where the input falls below it, e.g. the truck coming to
                # rest within the step, the clutch opens)
                w_e_new = max(w_ax_end * ratios[gear], P[P_W_IDLE])
                p_clutch_in = t_in * w_in_m
                p_lcl = 0.0
        if I_e > 0.0:
            # the engine's speed changes no faster than its torque range allows (a jump, as
            # at a short step that ends at rest, would be an unbounded flywheel power)
            dw_max = t_eng_span * dt / I_e
            w_e_new = min(max(w_e_new, w_e - dw_max), w_e + dw_max)
        w_bar_e = 0.5 * (w_e + w_e_new)
        p_fly = 0.5 * I_e * (w_e_new * w_e_new - w_e * w_e) / dt
        p_eng = p_clutch_in + p_aux + p_fly
        t_e = p_eng / max(w_bar_e, 1.0)
        # e-axle
        p_w3 = f3 * vb_t3
        p_shaft = em_shaft_power(p_w3, P[P_EM_ETA_DRIVE])
        p_lem = p_shaft - p_w3
        p_elec = electric_power(p_shaft, P[P_EM_ETA_ELEC])
        w_m_bar = vb_t3 / r3 * P[P_EM_RATIO]
        t_m = p_shaft / w_m_bar if w_m_bar > 1e-6 else 0.0
        p_slip = f2 * (vb_t2 - vbar) + f3 * (vb_t3 - vbar)

        t += dt
        s_new = s + ds
        if at_end:
            s_new = s_end
        row[O_T] = t
        row[O_DT] = dt
        row[O_S] = s_new
        row[O_V] = v2
        row[O_VT] = vt
        row[O_A] = a
        row[O_GRADE] = grade
        row[O_Z] = interp1(s_new, sg, zg)
        row[O_GEAR] = gear + 1 if clutch > 0 or in_shift else 0
        row[O_CLUTCH] = clutch if not in_shift else 0
        row[O_WE] = w_bar_e
        row[O_TE] = t_e
        row[O_PE] = p_eng
        row[O_PAUX] = p_aux
        row[O_PFLY] = p_fly
        row[O_TEM] = t_m
        row[O_PEM] = p_shaft
        row[O_PEM_EL] = p_elec
        row[O_PBRAKE] = f_brake * vbar
        row[O_PAERO] = f_aero * vbar
        row[O_PROLL] = f_roll * vbar
        row[O_PGRADE] = f_grade * vbar
        row[O_PKIN] = m_in * a * vbar
        row[O_PLGB] = p_lgb
        row[O_PLAX] = p_lax
        row[O_PLEM] = p_lem
        row[O_PLCL] = p_lcl
        row[O_PLRET] = p_lret
        row[O_PSLIP] = p_slip
        row[O_N1] = n1
        row[O_N2] = n2
        row[O_N3] = n3
        row[O_E2] = e2
        row[O_E3] = e3
        row[O_TRAC] = trac
        row[O_LIMITED] = 1.0 if (limited == 1 and v2 < vt - 0.3) else 0.0
        row[O_MODE] = mode
        row[O_F2] = f2
        row[O_F3] = f3
        k += 1
        s = s_new
        v = v2
        w_e = w_e_new
        a_prev = a
        # net road force on the trailer tyres: e-axle force, less their rolling resistance
        # and their share of the service brake, taken in proportion to the axle loads (a
        # load-proportional EBS distribution)
        x3_prev = f3 - f_roll3 - f_brake * n3 / max(n1 + n2 + n3, 1.0)
        p_prev = p_eng
        dt_prev = dt
        if v <= 0.0 and not in_shift:
            clutch = 0
            latched = False
            braking = False
        if s >= s_end - 1e-6 and v <= 0.05:
            at_end = stand_left <= 0 and not (stop_g[sg.size - 1] > 0 and
                                               stop_done < sg.size - 1)
            if not at_end:
                v = 0.0
                s = s_end
        if at_end and stop_g[sg.size - 1] > 0 and stop_done < sg.size - 1:
            at_end = False
            v = 0.0
            s = s_end
    return k
