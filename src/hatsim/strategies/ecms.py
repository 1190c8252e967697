"""Equivalent consumption minimisation (ECMS): each step, the e-axle force that minimises the
engine's fuel rate plus the battery's power weighted by an equivalence factor.

    J(F3) = m_fuel(F2 = F_demand - F3) + s P_store(F3)          [g/s]

The fuel rate comes from the tractor's chain in its present gear, through the same loss
tables, engine limits and fuel map as the loop (:func:`hatsim.sim.backward.tractor_in_gear`);
P_store, the power leaving the battery's store, from the e-axle's model and the battery's
equivalent circuit (:mod:`hatsim.sim.components.eaxle`, :mod:`hatsim.physics.battery`). The
equivalence factor s [g/J] starts from the engine's marginal consumption and follows the SOC
(adaptive ECMS: s = s0 (1 + k (SOC_target - SOC) / half window)), so that a trip ends near its
target SOC; :func:`calibrate` finds s0 by bisection over whole runs instead.

The search: the engine's torque falls as F3 grows, so the forces it can follow are those from
some F3* up to the e-axle's largest; below F3* J is a penalty (see :func:`equivalent_rate`).
F3* is found once a step, by inverting the tractor's chain at the engine's full load (only
where the engine cannot follow the e-axle's least force), and a golden-section search runs
over [max(F3_min, F3*), F3_max], against F3 = 0 (the tractor alone). Where the engine cannot
follow even F3_max, that is the force of least J. Everything that does not vary with F3 --
the loss tables' speed cells, the engine's curves at its speed, the motor's loss model at its
speed, the battery's OCV and resistances -- is found once a step (:func:`step_constants`).

References
----------
.. [1] G. Paganelli, S. Delprat, T.-M. Guerra, J. Rimaux, J.-J. Santin, "Equivalent
   consumption minimization strategy for parallel hybrid powertrains", IEEE VTC 2002.
.. [2] L. Guzzella and A. Sciarretta, *Vehicle Propulsion Systems*, 3rd ed., Springer, 2013,
   ch. 8 (ECMS, its equivalence factor and its adaptation to the SOC).
"""

from __future__ import annotations

import numpy as np

from hatsim.errors import HatsimInputError, is_number
from hatsim.physics import battery as bp
from hatsim.physics import emotor
from hatsim.physics.fuel_lookup import fuel_rate_array, fuel_rate_near
from hatsim.sim.components.brakes import RET_NONE, retarder_step
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.sim.compiled import (bilinear_in_row, curve_torque, grid_cell_clamped, inline,
                                 inverse_torque)
from hatsim.sim.components.gearbox import gearbox_input_speed
from hatsim.sim.tables import scratch_row, unpack
from hatsim.strategies.base import Strategy, StrategyData, decision, register

(E_S0, E_K_SOC, E_SOC_TARGET, E_HALF_WINDOW, E_N_CAND, E_V_MIN, E_PENALTY) = range(7)
(M_HINT_X1, M_HINT_X2, M_HINT_ZERO) = range(3)
"""Positions in ``mem`` of the fuel map's triangles of the last step's first and second
candidates and of F3 = 0 (-1: none)."""


@inline
def step_constants(p, tb, step, state, sdata, t_ret):
    """What J does not vary in over one step's forces: (force demand [N], drive radius [m],
    the axle's and the gear's loss-table speed cells (index, fraction), the retarders'
    torques on the gearbox output and input [N m], the engine's speed [rad/s], its
    full-load and drag torques and the auxiliaries' and flywheel's torque [N m], the
    penalty [g/s per N m], the equivalence factor s [g/J], the e-axle's shaft power per
    newton driving and braking [W/N], the motor's speed and its inverse [rad/s, s/rad],
    its loss model at that speed as a quadratic in |T| (a, b, c of
    :func:`hatsim.physics.emotor._torque_quadratic`), the constant model's electric
    factors motoring and generating [-], the loss model's, motor's and disconnect's flags,
    the DC auxiliaries [W], the battery's flag, its OCV and resistances at its SOC
    [V, ohm], the gear), in the order :func:`equivalent_rate` reads them."""
    soc = state.battery.soc
    s = sdata[E_S0] * (1.0 + sdata[E_K_SOC] * (sdata[E_SOC_TARGET] - soc)
                       / sdata[E_HALF_WINDOW])
    if s < 0.0:
        s = 0.0
    gb = tb.gearbox
    en = tb.engine
    v = step.speed_mid_mps
    gear = state.gearbox.gear
    ratio = gb.ratios[gear]
    w = max(gearbox_input_speed(p, v, ratio), p.gearbox.clutch_slip_speed_radps)
    t_full = curve_torque(w, en.full_load_speed_radps, en.full_load_torque_nm)
    t_drag = curve_torque(w, en.drag_speed_radps, en.drag_torque_nm)
    kr = p.gearbox.axle_ratio * ratio / p.axles.radius2_m
    t_extra = p.engine.aux_power_w / w + p.engine.inertia_kgm2 * kr * step.accel_cmd_mps2
    v_oc = r_dis = r_chg = 0.0
    if p.battery.on > 0:
        v_oc = bp.ocv(tb.battery, soc)
        r_dis = bp.resistance(tb.battery, soc, True)
        r_chg = bp.resistance(tb.battery, soc, False)
    w_ax = v / p.axles.radius2_m * p.gearbox.axle_ratio
    ia, ua = grid_cell_clamped(gb.axle_speed_radps, w_ax)
    ig, ug = grid_cell_clamped(gb.gear_speed_radps, w_ax * ratio)
    # the e-axle as eaxle.powers has it, at this speed: the shaft power of the reduction's
    # lossy transfer, the motor's torque, its losses as a quadratic in |T| at its speed
    ea = p.eaxle
    w_m = v / p.axles.radius3_m * ea.ratio
    inv_wm = 1.0 / w_m if w_m > 1e-6 else 0.0
    qa = qb = qc = 0.0
    if ea.loss_model > 0:
        _, _, qa, qb, qc = emotor._torque_quadratic(tb.motor.loss, w_m)
    return (step.demand_force_n, p.axles.radius2_m, ia, ua, ig, ug, t_ret[gb.ratios.size],
            t_ret[gear], w, t_full, t_drag, t_extra, sdata[E_PENALTY], s,
            v / ea.drive_efficiency, v * ea.drive_efficiency, w_m, inv_wm, qa, qb, qc,
            1.0 / ea.electric_efficiency, ea.electric_efficiency, ea.loss_model > 0,
            ea.on > 0, ea.disconnect > 0, p.battery.aux_power_w, p.battery.on > 0, v_oc,
            r_dis, r_chg, gear)


@inline
def engine_torque_wanted(tb, c, f3):
    """The torque the engine would give at the e-axle force f3 [N], before its drag
    clamp [N m]: the tractor's chain (gearbox.tractor_engine_side) through the loss
    tables' rows at the step's speeds (``c``: :func:`step_constants`), plus the
    auxiliaries' and the flywheel's torque. It falls as f3 grows (every loss table's
    input torque grows with its output torque)."""
    f_dem, r2, ia, ua, ig, ug, ret_out, ret_in, _, _, _, t_extra = c[:12]
    gear = c[-1]
    gb = tb.gearbox
    t_ax_in = bilinear_in_row(gb.axle_torque_nm, gb.axle_table_nm, ia, ua, (f_dem - f3) * r2)
    return bilinear_in_row(gb.gear_torque_nm[gear], gb.gear_table_nm[gear], ig, ug,
                           t_ax_in + ret_out) + ret_in + t_extra


@inline
def equivalent_rate(tb, c, f3, hint):
    """(J(F3), triangle): J = fuel rate + s x store power [g/s] at the e-axle force f3 [N]
    (see the module docstring), with the step's constants ``c`` (:func:`step_constants`);
    the fuel map's triangle of the last point tried ``hint`` and that of this one
    (:func:`hatsim.physics.fuel_lookup.fuel_rate_near`: the candidates of a step lie close
    together). Where the engine cannot give the rest (beyond its full load) J is the
    penalty [g/s per N m] times one plus the torque it lacks, so that of two forces the
    engine cannot follow the one it is nearer to following wins. Below its drag the engine
    sits on it (the brakes take the rest). The e-axle's DC power is that of
    :func:`hatsim.sim.components.eaxle.powers`, the store's that of the battery's
    equivalent circuit (:func:`hatsim.physics.battery.current_at`)."""
    (_, _, _, _, _, _, _, _, w, t_full, t_drag, _, pen, s, k_drive, k_brake, w_m, inv_wm,
     qa, qb, qc, el_motoring, el_generating, loss_model, motor_on, disconnect, p_aux,
     battery_on, v_oc, r_dis, r_chg, _) = c
    t_e = max(engine_torque_wanted(tb, c, f3), t_drag)
    if t_e > t_full:
        return pen * (1.0 + t_e - t_full), hint
    fuel, hint = fuel_rate_near(tb.fuel, w, t_e, t_drag, t_full, hint)
    p_shaft = f3 * (k_drive if f3 > 0.0 else k_brake)      # lossy_transfer(f3 v, eta)
    if loss_model:
        p_el = 0.0
        if motor_on and not (f3 == 0.0 and disconnect):
            t_m = p_shaft * inv_wm
            t_abs = abs(t_m)
            p_el = t_m * w_m + (qa * t_abs + qb) * t_abs + qc     # emotor.electric_power
    else:
        p_el = p_shaft * (el_motoring if p_shaft > 0.0 else el_generating)
    p_term = p_el + p_aux
    chem = p_term
    if battery_on:
        chem = v_oc * bp.current_at(v_oc, r_dis if p_term > 0.0 else r_chg, p_term)
    return fuel + s * chem, hint


GOLDEN = 0.6180339887498949
"""(sqrt(5) - 1) / 2: the golden section's ratio."""


@decision
def ecms_decide(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
    """The e-axle force of least equivalent consumption (see the module docstring) [N]:
    a golden-section search over the forces the engine can follow, against F3 = 0 (the
    tractor alone)."""
    if step.mode != MODE_DRIVE or step.speed_mid_mps < sdata[E_V_MIN]:
        return 0.0
    tb = unpack(fbuf, ibuf, index)
    p = params
    gb = tb.gearbox
    v = step.speed_mid_mps
    t_ret = scratch_row(plan, gb.ratios.size + 1)
    t_ret[:] = 0.0
    if p.brakes.retarder != RET_NONE:
        retarder_step(p, v / p.axles.radius2_m * p.gearbox.axle_ratio, gb.ratios,
                      tb.brakes.retarder_speed_radps, tb.brakes.retarder_torque_nm, t_ret)
    c = step_constants(p, tb, step, state, sdata, t_ret)
    t_full = c[9]
    a = step.f3_min_n
    b = step.f3_max_n
    # The engine follows the forces from some F3* up (its torque falls as F3 grows); below
    # F3* every J is the penalty, above any J the engine can follow. Where it cannot follow
    # the least force, F3* is the chain inverted at the full load (inverse_torque: the
    # same tables' rows); where it cannot follow even the largest, that one is J's least.
    lo = a
    if engine_torque_wanted(tb, c, a) > t_full:
        lo = b
        if engine_torque_wanted(tb, c, b) <= t_full:
            gear = state.gearbox.gear
            w_ax = v / p.axles.radius2_m * p.gearbox.axle_ratio
            t_gear_out = inverse_torque(gb.gear_speed_radps, gb.gear_torque_nm[gear],
                                        gb.gear_table_nm[gear], w_ax * gb.ratios[gear],
                                        t_full - c[11] - c[7])
            t_axle_out = inverse_torque(gb.axle_speed_radps, gb.axle_torque_nm,
                                        gb.axle_table_nm, w_ax, t_gear_out - c[6])
            lo = min(max(a, step.demand_force_n - t_axle_out / p.axles.radius2_m), b)
    if lo >= b:
        return b
    f3_least = lo
    x1 = b - GOLDEN * (b - lo)
    x2 = lo + GOLDEN * (b - lo)
    # the first two candidates' and F3 = 0's triangles of the fuel map are tried first where
    # the last step's lay (kept in mem: the operating points move little from step to step)
    j1, k = equivalent_rate(tb, c, x1, int(mem[M_HINT_X1]))
    mem[M_HINT_X1] = k
    j2, k = equivalent_rate(tb, c, x2, int(mem[M_HINT_X2]))
    mem[M_HINT_X2] = k
    for _ in range(int(sdata[E_N_CAND]) - 2):
        if j1 <= j2:
            b = x2
            x2 = x1
            j2 = j1
            x1 = b - GOLDEN * (b - lo)
            j1, k = equivalent_rate(tb, c, x1, k)
        else:
            lo = x1
            x1 = x2
            j1 = j2
            x2 = lo + GOLDEN * (b - lo)
            j2, k = equivalent_rate(tb, c, x2, k)
    best_f = x1 if j1 <= j2 else x2
    best_j = min(j1, j2)
    if f3_least <= 0.0:           # (below F3*, J(0) is the penalty: more than any J here)
        j0, k = equivalent_rate(tb, c, 0.0, int(mem[M_HINT_ZERO]))
        mem[M_HINT_ZERO] = k
        if j0 <= best_j:
            return 0.0
    return best_f


def engine_marginal_g_per_j(truck) -> float:
    """The engine's marginal fuel at a typical cruise point [g/J]: the slope of its fuel rate
    between 40 % and 70 % of the full-load torque at 1 200 rpm (the middle of a truck engine's
    best island), from the same compiled map the loop reads."""
    from hatsim.physics.engine import full_load_torque
    from hatsim.physics.fuel_lookup import fuel_tables
    from hatsim.sim.build import engine_of
    from hatsim.vehicle import RPM_TO_RADPS

    eng = engine_of(truck)
    w = 1200.0 * RPM_TO_RADPS
    t_full = float(full_load_torque(eng, w))
    t = np.array([0.4, 0.7]) * t_full
    rate, _ = fuel_rate_array(fuel_tables(eng), np.full(2, w), t)
    return float((rate[1] - rate[0]) / (w * (t[1] - t[0])))


@register
class ECMS(Strategy):
    """Equivalent consumption minimisation (see :mod:`hatsim.strategies.ecms`).

    Parameters
    ----------
    s0 : float, optional
        The equivalence factor at the target SOC [g/J]; default the engine's marginal fuel
        at a typical cruise point (:func:`engine_marginal_g_per_j`): a J from the store is
        worth what the engine burns for a J at its crank.
    k_soc : float
        How strongly s follows the SOC: s = s0 (1 + k_soc (SOC_target - SOC) / half the
        window) [-].
    candidates : int
        Forces tried each step by the golden-section search over the forces of the e-axle's
        range that the engine can follow (which narrows it to 0.618^(candidates - 1) of its
        width); F3 = 0 is tried as well.
    """

    name = "ecms"
    decide = ecms_decide

    def __init__(self, s0: float | None = None, k_soc: float = 3.0, candidates: int = 6):
        if s0 is not None and (not is_number(s0) or not 0 < s0 < 1e-2):
            raise HatsimInputError(f"s0 = {s0!r} is outside the allowed range (0, 0.01) g/J",
                                   field="s0")
        if not is_number(k_soc) or not 0 <= k_soc <= 100:
            raise HatsimInputError(f"k_soc = {k_soc!r} is outside the allowed range [0, 100]",
                                   field="k_soc")
        if isinstance(candidates, bool) or not isinstance(candidates, int) \
                or not 2 <= candidates <= 101:
            raise HatsimInputError(f"candidates = {candidates!r}: an integer in [2, 101]",
                                   field="candidates")
        self.s0 = None if s0 is None else float(s0)
        self.k_soc = float(k_soc)
        self.candidates = candidates

    def setup(self, ctx):
        b = ctx.truck.battery
        lo, hi = (b.soc_min, b.soc_max) if b is not None else (0.0, 1.0)
        s0 = self.s0 if self.s0 is not None else engine_marginal_g_per_j(ctx.truck)
        sd = np.zeros(7)
        sd[E_S0] = s0
        sd[E_K_SOC] = self.k_soc if b is not None else 0.0
        sd[E_SOC_TARGET] = ctx.soc_target
        sd[E_HALF_WINDOW] = 0.5 * (hi - lo)
        sd[E_N_CAND] = self.candidates
        sd[E_V_MIN] = 2.0
        sd[E_PENALTY] = 1e3          # g/s per N m beyond the engine's full load
        n_gears = len(ctx.truck.driveline.gears)
        return StrategyData(sdata=sd, mem=np.full(3, -1.0), plan=np.zeros((1, n_gears + 1)))
