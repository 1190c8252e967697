"""Dynamic programming over the known route: the global optimum the causal strategies are
judged against.

The set-up

1. runs the same truck over the route with the e-axle idle (strategy ``none``): the speed,
   acceleration, gear and time at every distance stage of ``stage_m``, the profile the
   optimum is taken along;
2. evaluates the truck's **backward model** (:mod:`hatsim.sim.backward`, the loop's own
   loss tables, limits and fuel map) at every stage and every control: e-axle forces from
   full regeneration to full assist (``controls`` of them, 0 among them), within the motor's
   envelope and the driven axle's adhesion at that stage: the fuel each burns and the
   battery energy each stores or takes (through the motor's loss model and the battery's
   equivalent circuit at the middle of its window);
3. solves the DP (:func:`hatsim.strategies.dp_core.solve`) on ``soc_points`` stored
   energies of the SOC window, from the start SOC to the end window (charge-sustaining: back
   to the start SOC or a little above; plug-in: anywhere down to the window's bottom); then
   again on as many points over the energies that optimum uses (and half their span on
   either side), so that a trip moving a small share of a large battery gets a fine grid;
   and keeps the optimal force at every stage and grid energy.

The replay is the full simulation: each step reads the optimal force at its stage and the
battery's actual stored energy (linear between grid points), and the loop holds it within
the e-axle's limits; braking regenerates through the loop's blended braking. The replay
keeps the pace of the reference run (``pace_accel_mps2``: the acceleration that reaches the
reference speed at the stage's end), because the optimum is taken along that speed profile:
without it the driver would spend the planned assist on accelerating faster, with the
engine still at full load. What is reported is that replay, not the DP's own prediction;
the DP's grid error is estimated by solving again on a grid twice as coarse
(``grid_error_pct``).

The DP's state is the stored energy, not the motor's temperature: it plans within the cool
motor's peak envelope, and where that plan's replay heats the motor into its derating it
plans again within the continuous envelope and keeps the plan whose replay burns less
(``motor_envelope="auto"``). A plan that relies on peak power for long still loses some of
it to the derating in its replay: the DP's prediction (``dp_predicted_fuel_g``) is then
below the replay.

References
----------
.. [1] O. Sundström and L. Guzzella, "A generic dynamic programming Matlab function",
   IEEE CCA 2009.
.. [2] L. Guzzella and A. Sciarretta, *Vehicle Propulsion Systems*, 3rd ed., Springer, 2013,
   ch. 8.
"""

from __future__ import annotations

import math

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.physics import battery as bp
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.strategies import dp_core
from hatsim.strategies.base import Strategy, StrategyData, decision, register

(D_STAGE_M, D_S0, D_N_STAGES, D_E0, D_DE, D_N_POINTS, D_SOC0, D_DSOC, D_V_MIN,
 D_V_EDGES) = range(10)
"""``sdata``: its scalars, then the reference run's speed at every stage edge from
``D_V_EDGES`` on [m/s]."""


@decision
def dp_decide(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
    """The optimal force at this step's stage and the battery's stored energy [N]."""
    if step.mode != MODE_DRIVE or step.speed_mid_mps < sdata[D_V_MIN]:
        return 0.0
    n_stages = int(sdata[D_N_STAGES])
    n_pts = int(sdata[D_N_POINTS])
    s = state.vehicle.distance_m
    k = int((s - sdata[D_S0]) / sdata[D_STAGE_M])
    k = min(max(k, 0), n_stages - 1)
    # the pace of the profile the optimum is taken along: reach the reference speed at the
    # stage's end (the optimum spends its assist on relieving the engine, not on
    # accelerating faster than that profile)
    ds = sdata[D_S0] + (k + 1) * sdata[D_STAGE_M] - s
    v_next = sdata[D_V_EDGES + k + 1]
    if ds < 0.25 * sdata[D_STAGE_M] and k + 2 <= n_stages:
        ds += sdata[D_STAGE_M]
        v_next = sdata[D_V_EDGES + k + 2]
    v = state.vehicle.speed_mps
    step.pace_accel_mps2 = (v_next * v_next - v * v) / (2.0 * max(ds, 1e-3))
    # stored energy at the SOC (the last row of the plan: E at an even SOC grid)
    x = (state.battery.soc - sdata[D_SOC0]) / sdata[D_DSOC]
    i = min(max(int(math.floor(x)), 0), n_pts - 2)
    u = min(max(x - i, 0.0), 1.0)
    e_row = plan[n_stages]
    e = e_row[i] + u * (e_row[i + 1] - e_row[i])
    y = (e - sdata[D_E0]) / sdata[D_DE]
    j = min(max(int(math.floor(y)), 0), n_pts - 2)
    w = min(max(y - j, 0.0), 1.0)
    f_a = plan[k, j]
    f_b = plan[k, j + 1]
    if np.isnan(f_a):
        f_a = f_b
    if np.isnan(f_b):
        f_b = f_a
    if np.isnan(f_a):
        return 0.0
    return f_a + w * (f_b - f_a)


def _edge_speeds(ref, edges):
    """The reference run's speed where it passes each stage edge [m/s] (moving rows: the
    distance is monotone there)."""
    df = ref.df
    moving = df["speed_mps"].to_numpy() > 0.0
    return np.interp(edges, df["distance_m"].to_numpy()[moving],
                     df["speed_mps"].to_numpy()[moving])


def _stage_profile(ref, route, stage_m):
    """Stage edges, moving time, standing time, speeds and gear of the reference run."""
    df = ref.df
    s0 = float(route.distance_m[0])
    length = float(route.distance_m[-1]) - s0
    n = max(int(math.ceil(length / stage_m)), 1)
    edges = s0 + np.minimum(np.arange(n + 1) * stage_m, length)
    dist = df["distance_m"].to_numpy()
    time = df["time_s"].to_numpy()
    speed = df["speed_mps"].to_numpy()
    dt = df["dt_s"].to_numpy()
    standing = speed <= 0.0
    # time at which the truck passes each edge (moving rows; the distance is monotone)
    moving = ~standing
    t_edge = np.interp(edges, dist[moving], time[moving])
    v_edge = _edge_speeds(ref, edges)
    stage_of_row = np.clip(np.searchsorted(edges, dist, side="right") - 1, 0, n - 1)
    stand_t = np.bincount(stage_of_row[standing], weights=dt[standing], minlength=n)
    t_move = np.maximum(np.diff(t_edge) - stand_t, 1e-6)
    ds = np.diff(edges)
    v = ds / t_move
    accel = (v_edge[1:] ** 2 - v_edge[:-1] ** 2) / (2.0 * np.maximum(ds, 1e-9))
    mid = 0.5 * (edges[1:] + edges[:-1])
    # the gear engaged at the stage's middle (the next engaged one where the gearbox was in
    # neutral there: a shift, or the clutch open)
    gear_rows = df["gear"].to_numpy()
    idx = np.clip(np.searchsorted(dist, mid), 0, len(df) - 1)
    engaged = np.flatnonzero(gear_rows > 0)
    nxt = np.clip(np.searchsorted(engaged, idx), 0, engaged.size - 1)
    gear = gear_rows[np.where(gear_rows[idx] > 0, idx, engaged[nxt])]
    grade = route.grade_at(mid)
    return edges, t_move, stand_t, v, accel, grade, gear


def build_problem(ctx, ref, stage_m, n_controls, envelope="peak"):
    """The DP's stages and controls: (edges, forces (N, M), fuel (N, M), delta_e (N, M),
    feasible (N, M)) from the reference run and the backward model, within the motor's
    ``envelope`` ("peak" or "continuous")."""
    from hatsim.sim.backward import evaluate
    from hatsim.sim.build import battery_tables, powertrain

    truck = ctx.truck
    edges, t_move, stand_t, v, accel, grade, gear = _stage_profile(ref, ctx.route, stage_m)
    pt = powertrain(truck, ctx.options)
    # the e-axle's force range per stage: the motor's envelope, the driven axle's adhesion
    f_drive, f_regen = _force_range(truck, pt, v, grade, envelope)
    half = n_controls // 2
    u = np.concatenate([np.linspace(-1.0, 0.0, half + 1), np.linspace(0.0, 1.0,
                                                                        n_controls - half)[1:]])
    f3 = np.where(u[None, :] >= 0, u[None, :] * f_drive[:, None], u[None, :] * f_regen[:, None])
    b = evaluate(pt, v[:, None], accel[:, None], grade[:, None], f3, gear=gear[:, None])
    idle_fuel = _idle_fuel_g_per_s(truck)
    fuel = b.fuel_rate_g_per_s * t_move[:, None] + idle_fuel * stand_t[:, None]
    # battery: terminal power -> power leaving the store, at the window's middle
    tb = battery_tables(truck.battery)
    bt = truck.battery
    soc_mid = 0.5 * (bt.soc_min + bt.soc_max)
    aux = bt.aux_power_w
    p_term = b.em_electric_power_w + aux
    chem = _chemical_power(tb, soc_mid, p_term)
    delta_e = -(chem * t_move[:, None] + aux * stand_t[:, None])
    p_dis, p_chg = bp.power_limits(tb, soc_mid, 1.0)
    feasible = b.feasible & (p_term <= p_dis * 1.001) & (-p_term <= p_chg * 1.001)
    feasible[:, half] = True                 # the e-axle idle is always possible
    fuel = np.where(feasible, fuel, np.inf)
    return edges, f3, fuel, delta_e, feasible


def _idle_fuel_g_per_s(truck):
    from hatsim.physics.fuel_lookup import fuel_rate_array, fuel_tables
    from hatsim.sim.build import engine_of
    from hatsim.vehicle import RPM_TO_RADPS

    eng = engine_of(truck)
    w = eng.idle_speed_rpm * RPM_TO_RADPS
    rate, _ = fuel_rate_array(fuel_tables(eng), np.array([w]),
                              np.array([eng.aux_power_w / w]))
    return float(rate[0])


def _chemical_power(tb, soc, p_term):
    """Power leaving the store for terminal powers ``p_term`` [W] at ``soc``, vectorised
    (:func:`hatsim.physics.battery.current_at`)."""
    v = bp.ocv(tb, soc)
    r = np.where(p_term > 0, bp.resistance(tb, soc, True), bp.resistance(tb, soc, False))
    return v * bp.current_at(v, r, p_term)


def _force_range(truck, pt, v, grade, envelope="peak"):
    """Highest driving and regenerating force per stage [N]: the motor's envelope (the cool
    motor's peak, or the continuous one) at the stage's speed and the driven axle's static
    adhesion on its grade."""
    from hatsim.physics.axles import axle_loads_for_truck

    from hatsim.physics import emotor
    from hatsim.sim.build import motor_tables_of

    ea = truck.eaxle
    r3 = truck.tyres_trailer.rolling_radius_m
    wm = v / r3 * ea.reduction_ratio
    if ea.motor is not None:
        rt = motor_tables_of(ea.motor).ratings
        if envelope == "continuous":
            t_peak, p_peak = rt[emotor.R_CONT_TORQUE_NM], rt[emotor.R_CONT_POWER_W]
        else:
            t_peak, p_peak = rt[emotor.R_PEAK_TORQUE_NM], rt[emotor.R_PEAK_POWER_W]
        w_max = rt[emotor.R_MAX_SPEED_RADPS]
    else:
        t_peak, p_peak = ea.max_torque_nm, ea.max_power_w
        w_max = ea.max_speed_rpm * np.pi / 30.0
    t_mot = np.where(wm > w_max, 0.0, np.minimum(t_peak, p_peak / np.maximum(wm, 1e-6)))
    t_gen = t_mot
    f_drive = t_mot * ea.reduction_ratio * ea.drive_efficiency / r3
    f_regen = t_gen * ea.reduction_ratio / ea.drive_efficiency / r3
    n3 = axle_loads_for_truck(truck, np.arctan(grade), 0.0, 0.0).n3_n
    adh = truck.tyres_trailer.mu_peak * n3 * truck.trailer.driven_axles / truck.trailer.axles
    return np.minimum(f_drive, adh), np.minimum(f_regen, adh)


@register
class DP(Strategy):
    """Dynamic programming over the known route (see :mod:`hatsim.strategies.dp`).

    Parameters
    ----------
    stage_m : float
        Length of a stage [m].
    soc_points : int
        Points of the stored-energy grid over the SOC window.
    controls : int
        e-axle forces per stage, from full regeneration to full assist (odd: 0 among them).
    grid_error : bool
        Also solve on a grid of half the points, to state the grid's error.
    motor_envelope : {"auto", "peak", "continuous"}
        The e-axle's force range the DP plans within: the cool motor's peak envelope, the
        continuous one, or ``auto``: the peak plan, unless its replay drives the motor into
        its thermal derating and the continuous plan's replay burns less.
    """

    name = "dp"
    decide = dp_decide

    def __init__(self, stage_m: float = 10.0, soc_points: int = 201, controls: int = 41,
                 grid_error: bool = True, motor_envelope: str = "auto"):
        if motor_envelope not in ENVELOPES:
            raise HatsimInputError(f"motor_envelope = {motor_envelope!r}: one of "
                                   f"{', '.join(ENVELOPES)}", field="motor_envelope")
        for name, val, lo, hi in (("soc_points", soc_points, 11, 5001),
                                  ("controls", controls, 3, 401)):
            if isinstance(val, bool) or not isinstance(val, int) or not lo <= val <= hi:
                raise HatsimInputError(f"{name} = {val!r}: an integer in [{lo}, {hi}]",
                                       field=name)
        if not (isinstance(stage_m, (int, float)) and not isinstance(stage_m, bool)
                and 0.5 <= stage_m <= 1000):
            raise HatsimInputError(f"stage_m = {stage_m!r} is outside the allowed range "
                                   "[0.5, 1000] m", field="stage_m")
        if not isinstance(grid_error, bool):
            raise HatsimInputError(f"grid_error = {grid_error!r} must be True or False",
                                   field="grid_error")
        if controls % 2 == 0:
            raise HatsimInputError(f"controls = {controls}: must be odd (0 is one of them)",
                                   field="controls")
        self.stage_m = float(stage_m)
        self.soc_points = soc_points
        self.controls = controls
        self.grid_error = grid_error
        self.motor_envelope = motor_envelope
        self.envelope = None
        self.result = None
        self.grid_error_pct = None

    def setup(self, ctx):
        from hatsim.sim.run import simulate

        truck = ctx.truck
        if truck.battery is None:
            raise HatsimInputError("strategy 'dp' needs a battery (truck.battery): its state "
                                   "is the battery's stored energy", field="strategy")
        ref = simulate(truck, ctx.route, "none", ctx.driver, ctx.options, energy=ctx.energy)
        plan = self._solve(ctx, ref, "peak")
        self.envelope = "peak"
        if self.motor_envelope == "continuous":
            plan = self._solve(ctx, ref, "continuous")
            self.envelope = "continuous"
        elif self.motor_envelope == "auto" and truck.eaxle.motor is not None:
            # the DP's state is the stored energy alone, not the motor's temperature: where
            # the peak plan's replay heats the motor into its derating, plan again on the
            # continuous envelope (which the motor holds indefinitely) and keep the plan
            # whose replay burns less
            rep = simulate(truck, ctx.route, _Replay(plan), ctx.driver, ctx.options,
                           energy=ctx.energy)
            if _derated(truck, rep):
                alt = self._solve(ctx, ref, "continuous")
                rep_alt = simulate(truck, ctx.route, _Replay(alt), ctx.driver, ctx.options,
                                   energy=ctx.energy)
                if _fuel_of(rep_alt) < _fuel_of(rep):
                    plan, self.envelope = alt, "continuous"
        data, self.result, self.grid_error_pct = plan
        return data

    def _solve(self, ctx, ref, envelope):
        """The DP on the motor's ``envelope`` ("peak" or "continuous"): (the decision's data,
        the DP's result, its grid error [%] or None)."""
        truck = ctx.truck
        edges, f3, fuel, delta_e, feasible = build_problem(ctx, ref, self.stage_m,
                                                           self.controls, envelope)
        from hatsim.sim.build import battery_tables

        tb = battery_tables(truck.battery)
        b = truck.battery
        e_lo = float(bp.stored_energy_j(tb, b.soc_min))
        e_hi = float(bp.stored_energy_j(tb, b.soc_max))
        e_start = float(bp.stored_energy_j(tb, ctx.soc_start))
        if ctx.energy is not None and ctx.energy.mode == "plug_in":
            e_end = (e_lo, e_hi)
        else:
            # back to the start, or up to a quarter cell above it (below it at the top)
            quarter = 0.25 * (e_hi - e_lo) / (self.soc_points - 1)
            e_end = (min(e_start, e_hi - quarter), min(e_start + quarter, e_hi))
        # first over the whole window, then zoomed on the energies that path uses (with half
        # its span again on either side), so that a trip that moves a small share of a large
        # battery still gets a fine grid
        first = dp_core.solve(fuel, delta_e, feasible, np.linspace(e_lo, e_hi, self.soc_points),
                              e_start, *e_end)
        if not first.feasible:
            raise HatsimInputError(
                f"strategy 'dp': no e-axle control over the route reaches the end SOC window "
                f"from SOC {ctx.soc_start:.3f} (battery window {b.soc_min}-{b.soc_max}): "
                f"{first.message}", field="strategy")
        span = max(float(np.nanmax(first.energy_j) - np.nanmin(first.energy_j)),
                   10.0 * (e_hi - e_lo) / (self.soc_points - 1))
        z_lo = max(e_lo, min(float(np.nanmin(first.energy_j)), e_end[0]) - 0.5 * span)
        z_hi = min(e_hi, max(float(np.nanmax(first.energy_j)), e_end[1]) + 0.5 * span)
        res = dp_core.solve(fuel, delta_e, feasible, np.linspace(z_lo, z_hi, self.soc_points),
                            e_start, *e_end)
        if not res.feasible or res.fuel_g > first.fuel_g:
            res, z_lo, z_hi = first, e_lo, e_hi
        grid_error_pct = None
        if self.grid_error:
            coarse = dp_core.solve(fuel, delta_e, feasible,
                                   np.linspace(z_lo, z_hi, (self.soc_points + 1) // 2),
                                   e_start, *e_end)
            if coarse.feasible and res.fuel_g > 0:
                grid_error_pct = 100.0 * abs(coarse.fuel_g - res.fuel_g) / res.fuel_g
        # the optimal force per stage and grid energy (NaN where no control is admissible)
        pol = res.policy.astype(np.int64)
        n = f3.shape[0]
        force = np.where(pol >= 0, f3[np.arange(n)[:, None], np.maximum(pol, 0)], np.nan)
        soc_grid = np.linspace(b.soc_min, b.soc_max, self.soc_points)
        e_of_soc = np.asarray(bp.stored_energy_j(tb, soc_grid), float)
        plan = np.vstack([force, e_of_soc[None, :]])
        sd = np.zeros(D_V_EDGES + edges.size)
        sd[D_STAGE_M] = self.stage_m
        sd[D_S0] = float(edges[0])
        sd[D_N_STAGES] = n
        sd[D_E0] = z_lo                           # the grid the policy is on
        sd[D_DE] = (z_hi - z_lo) / (self.soc_points - 1)
        sd[D_N_POINTS] = self.soc_points
        sd[D_SOC0] = b.soc_min
        sd[D_DSOC] = (b.soc_max - b.soc_min) / (self.soc_points - 1)
        sd[D_V_MIN] = 2.0
        sd[D_V_EDGES:] = _edge_speeds(ref, edges)
        return StrategyData(sdata=sd, plan=plan), res, grid_error_pct

    def report(self):
        out = {"dp_grid_error_pct": self.grid_error_pct}
        if self.result is not None:
            out["dp_predicted_fuel_g"] = float(self.result.fuel_g)
        return out

    def params(self):
        return {"stage_m": self.stage_m, "soc_points": self.soc_points,
                "controls": self.controls, "motor_envelope": self.motor_envelope,
                "envelope_used": self.envelope, "grid_error_pct": self.grid_error_pct,
                "predicted_fuel_g": None if self.result is None else self.result.fuel_g}


ENVELOPES = ("auto", "peak", "continuous")
"""The motor envelopes the DP may plan within (:class:`DP`, ``motor_envelope``)."""


class _Replay(Strategy):
    """A DP plan already solved, replayed (the set-up's trial runs)."""

    name = "dp"
    decide = dp_decide

    def __init__(self, plan):
        self.data = plan[0]

    def setup(self, ctx):
        return self.data


def _derated(truck, res) -> bool:
    """Whether the run heated the motor into its derating band."""
    from hatsim.physics import emotor
    from hatsim.sim.build import motor_tables_of

    band = motor_tables_of(truck.eaxle.motor).thermal[emotor.TH_DERATE_BAND]
    return bool(res.df["em_thermal_state"].max() > 1.0 - band)


def _fuel_of(res) -> float:
    """The run's fuel [g], after the SOC correction where the trip is charge-sustaining."""
    return float(res.kpis.get("fuel_corrected_g", res.kpis["fuel_g"]))
