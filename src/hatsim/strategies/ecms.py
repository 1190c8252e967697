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
from hatsim.physics.fuel_lookup import fuel_rate_array, fuel_rate_near
from hatsim.sim.components import eaxle
from hatsim.sim.components.brakes import RET_NONE, retarder_step
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.sim.compiled import bilinear_in_row, curve_torque, grid_cell_clamped, inline
from hatsim.sim.components.gearbox import gearbox_input_speed
from hatsim.sim.tables import scratch_row, unpack
from hatsim.strategies.base import Strategy, StrategyData, decision, register

(E_S0, E_K_SOC, E_SOC_TARGET, E_HALF_WINDOW, E_N_CAND, E_V_MIN, E_PENALTY) = range(7)


@inline
def equivalent_rate(p, tb, t_ret, step, state, s, penalty, f3, w, t_full, t_drag, t_extra, v_oc,
                    r_dis, r_chg, cells, hint):
    """(J(F3), triangle): J = fuel rate + s x store power [g/s] at the e-axle force f3 [N]
    (see the module docstring), in the present gear at the engine speed ``w`` whose
    full-load and drag torques are ``t_full`` and ``t_drag`` and whose auxiliaries and
    flywheel take ``t_extra`` [N m]; ``v_oc`` the battery's OCV and ``r_dis``, ``r_chg`` its
    resistances at its SOC [V, ohm]; the fuel map's triangle of the last point tried
    ``hint`` and that of this one (:func:`hatsim.physics.fuel_lookup.fuel_rate_near`: the
    candidates of a step lie close together). Where the engine cannot
    give the rest (beyond its full load) J is ``penalty`` [g/s per N m] times one plus the
    torque it lacks, so that of two forces the engine cannot follow the one it is nearer to
    following wins. Below its drag the engine sits on it (the brakes take the rest)."""
    v = step.speed_mid_mps
    f2 = step.demand_force_n - f3
    gb = tb.gearbox
    gear = state.gearbox.gear
    # the tractor's chain (gearbox.tractor_engine_side) with the speed cells of the axle and
    # gear loss tables found once per step (``cells``)
    ia, ua, ig, ug = cells
    t_ax_in = bilinear_in_row(gb.axle_torque_nm, gb.axle_table_nm, ia, ua,
                              f2 * p.axles.radius2_m)
    t_in = bilinear_in_row(gb.gear_torque_nm[gear], gb.gear_table_nm[gear], ig, ug,
                           t_ax_in + t_ret[gb.ratios.size]) + t_ret[gear]
    t_e = max(t_in + t_extra, t_drag)
    if t_e > t_full:
        return penalty * (1.0 + t_e - t_full), hint
    fuel, hint = fuel_rate_near(tb.fuel, w, t_e, t_drag, t_full, hint)
    p_shaft, p_lem, p_el, t_m, w_m = eaxle.powers(p, tb, f3, v)
    p_term = p_el + p.battery.aux_power_w
    chem = p_term
    if p.battery.on > 0:
        chem = v_oc * bp.current_at(v_oc, r_dis if p_term > 0.0 else r_chg, p_term)
    return fuel + s * chem, hint


GOLDEN = 0.6180339887498949
"""(sqrt(5) - 1) / 2: the golden section's ratio."""


@decision
def ecms_decide(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
    """The e-axle force of least equivalent consumption (see the module docstring) [N]:
    a golden-section search over the e-axle's range, against F3 = 0 (the tractor alone)."""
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
    soc = state.battery.soc
    s = sdata[E_S0] * (1.0 + sdata[E_K_SOC] * (sdata[E_SOC_TARGET] - soc)
                       / sdata[E_HALF_WINDOW])
    if s < 0.0:
        s = 0.0
    pen = sdata[E_PENALTY]
    # what does not depend on the force: the engine's speed in its gear, its curves there,
    # the auxiliaries' and the flywheel's torque, the battery's OCV and resistances
    gear = state.gearbox.gear
    en = tb.engine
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
    cells = (ia, ua, ig, ug)
    k = -1
    a = step.f3_min_n
    b = step.f3_max_n
    x1 = b - GOLDEN * (b - a)
    x2 = a + GOLDEN * (b - a)
    j1, k = equivalent_rate(p, tb, t_ret, step, state, s, pen, x1, w, t_full,
                            t_drag, t_extra, v_oc, r_dis, r_chg, cells, k)
    j2, k = equivalent_rate(p, tb, t_ret, step, state, s, pen, x2, w, t_full,
                            t_drag, t_extra, v_oc, r_dis, r_chg, cells, k)
    for _ in range(int(sdata[E_N_CAND]) - 2):
        if j1 <= j2:
            b = x2
            x2 = x1
            j2 = j1
            x1 = b - GOLDEN * (b - a)
            j1, k = equivalent_rate(p, tb, t_ret, step, state, s, pen, x1, w, t_full,
                                    t_drag, t_extra, v_oc, r_dis, r_chg, cells, k)
        else:
            a = x1
            x1 = x2
            j1 = j2
            x2 = a + GOLDEN * (b - a)
            j2, k = equivalent_rate(p, tb, t_ret, step, state, s, pen, x2, w, t_full,
                                    t_drag, t_extra, v_oc, r_dis, r_chg, cells, k)
    best_f = x1 if j1 <= j2 else x2
    best_j = min(j1, j2)
    j0, _ = equivalent_rate(p, tb, t_ret, step, state, s, pen, 0.0, w, t_full, t_drag, t_extra,
                            v_oc, r_dis, r_chg, cells, k)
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
        Forces tried each step by the golden-section search over the e-axle's range (which
        narrows it to 0.618^(candidates - 1) of its width); F3 = 0 is tried as well.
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
        return StrategyData(sdata=sd, plan=np.zeros((1, n_gears + 1)))
