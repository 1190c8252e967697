"""Benchmarks of the energy strategies (JSON lines).

``dp_seconds_100km``: the DP strategy over 100 km at 10 m stages, 201 SOC points x 41 controls:
the backward model over every stage and control plus the DP's solve, best of 3 (the
reference run the DP reads its speed profile from is timed apart, ``reference_seconds``).
The route is a synthetic 100 km regional road: rolling hills of +-3 % every 1-4 km, three
speed limits and a stop every 10 km.

``ecms_time_ratio``: a whole ``simulate()`` of the ``eu-40t-etrailer`` preset with ``ecms``
over the same with ``rules``, on VECTO's Regional Delivery (the synthetic road where that is
absent), default options (adaptive steps), best of 7 each; ``fixed_steps_ratio`` the same
with ``adaptive_steps=False`` (``steps`` and ``fixed_steps``: the ECMS runs' steps).

``ecms_decision_ns``: ECMS's decision alone, as the loop calls it (through its function
pointer) for one driving step at 80 km/h in top gear taken from that run, its demand varied
from call to call; best of 5 runs of 200,000 calls, with ``rules_decision_ns`` the same for
``rules`` and ``harness_ns`` the calling loop's own cost (subtracted from both).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from hatsim import Route, preset, simulate
from hatsim.params import Driver, EnergyOptions, SimOptions
from hatsim.sim.run import soc_plan
from hatsim.strategies import DP, ECMS, Rules, SetupContext
from hatsim.strategies import dp as dpmod
from hatsim.strategies import dp_core

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "vecto"


def synthetic_road(length_m: float = 100_000.0, step_m: float = 50.0) -> Route:
    """Rolling hills of +-3 % (half-periods of 1-4 km), limits 50/70/80 km/h, a 30 s stop
    every 10 km (seeded)."""
    rng = np.random.default_rng(7)
    s = np.arange(0.0, length_m + step_m, step_m)
    grade = np.zeros_like(s)
    x = 0.0
    while x < length_m:
        half = rng.uniform(1000.0, 4000.0)
        amp = rng.uniform(0.005, 0.03) * rng.choice([-1.0, 1.0])
        sel = (s >= x) & (s < x + half)
        grade[sel] = amp * np.sin(np.pi * (s[sel] - x) / half)
        x += half
    limit = np.full_like(s, 80 / 3.6)
    limit[(s % 20000) < 3000] = 50 / 3.6
    limit[((s % 20000) >= 3000) & ((s % 20000) < 6000)] = 70 / 3.6
    stop = np.zeros_like(s)
    stop[(np.arange(s.size) % int(10000 / step_m) == 0) & (s > 0) & (s < length_m)] = 30.0
    return Route.from_grade(s, grade, speed_limit_mps=limit, stop_s=stop, name="synthetic")


def best(f, repeats):
    f()
    t = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - t0)
    return t


def bench_dp(truck, route, driver, options, energy) -> None:
    t0 = time.perf_counter()
    ref = simulate(truck, route, "none", driver, options, energy=energy)
    t_ref = time.perf_counter() - t0
    soc0, soc_t = soc_plan(truck, energy)
    ctx = SetupContext(truck, route, driver, options, None, None, energy, soc0, soc_t)
    strat = DP(stage_m=10.0, soc_points=201, controls=41, grid_error=False)
    from hatsim.physics import battery as bp
    from hatsim.sim.build import battery_tables

    tb = battery_tables(truck.battery)
    b = truck.battery
    grid = np.linspace(float(bp.stored_energy_j(tb, b.soc_min)),
                       float(bp.stored_energy_j(tb, b.soc_max)), strat.soc_points)
    e0 = float(bp.stored_energy_j(tb, soc0))

    def run():
        edges, f3, fuel, de, ok = dpmod.build_problem(ctx, ref, strat.stage_m, strat.controls)
        return dp_core.solve(fuel, de, ok, grid, e0, e0, e0 + 0.25 * (grid[1] - grid[0]))

    t = best(run, 3)
    edges, f3, fuel, de, ok = dpmod.build_problem(ctx, ref, strat.stage_m, strat.controls)
    t_build = best(lambda: dpmod.build_problem(ctx, ref, strat.stage_m, strat.controls), 3)
    print(json.dumps({"name": "dp_seconds_100km", "value": round(t, 4), "unit": "s",
                      "stages": int(fuel.shape[0]), "soc_points": strat.soc_points,
                      "controls": strat.controls, "length_km": round(route.length_m / 1e3, 1),
                      "backward_model_seconds": round(t_build, 4),
                      "reference_seconds": round(t_ref, 4)}))


def bench_ecms(truck, route, driver, options) -> None:
    def timed(opts):
        """(ECMS seconds, rules seconds, the ECMS run's steps) at ``opts``."""
        last = {}

        def ecms():
            last["kpis"] = simulate(truck, route, ECMS(), driver, opts).kpis

        t_rules = best(lambda: simulate(truck, route, Rules(), driver, opts), 7)
        return best(ecms, 7), t_rules, last["kpis"]["steps"]

    t_ecms, t_rules, steps = timed(options)
    # beside it, the same at fixed steps (every step min(dt_max, ds_max / v)): more steps,
    # each one's decision the same
    f_ecms, f_rules, f_steps = timed(options.model_copy(update={"adaptive_steps": False}))
    print(json.dumps({"name": "ecms_time_ratio", "value": round(t_ecms / t_rules, 3),
                      "unit": "-", "ecms_seconds": round(t_ecms, 4),
                      "rules_seconds": round(t_rules, 4), "steps": steps,
                      "fixed_steps_ratio": round(f_ecms / f_rules, 3), "fixed_steps": f_steps,
                      "route": route.name}))


def _decision_harness():
    import numba
    from numba import types

    from hatsim.sim.signatures import DECIDE_SIG, DECIDE_T, F8, F8_2D, I8, I8_2D

    rec = [types.Array(t, 1, "C") for t in DECIDE_SIG.args[:3]]
    sig = types.float64(DECIDE_T, *rec, F8, I8, I8_2D, F8, F8, F8_2D, types.int64,
                        types.boolean)

    # typed with DECIDE_T, ``decide`` is called through its function pointer, as the loop
    # calls it, not inlined
    @numba.njit(sig)
    def calls(decide, step, state, params, fbuf, ibuf, index, sdata, mem, plan, n, call):
        sv = step[0]
        st = state[0]
        p = params[0]
        acc = 0.0
        base = sv.demand_force_n
        for i in range(n):
            sv.demand_force_n = base + 3000.0 * ((i * 0.618034) % 1.0)
            if call:
                acc += decide(sv, st, p, fbuf, ibuf, index, sdata, mem, plan)
            else:
                acc += sv.demand_force_n
        return acc

    return calls


def bench_decisions(truck, route, driver, options, energy) -> None:
    from hatsim.sim import layout
    from hatsim.sim.build import loop_inputs
    from hatsim.sim.components.driver import MODE_DRIVE
    from hatsim.sim.loop import compiled_loop

    calls = _decision_harness()
    n_calls = 200_000
    ns = {}
    for strat in (Rules(), ECMS()):
        li = loop_inputs(truck, route, driver, options, strat)
        soc0, soc_t = soc_plan(truck, energy)
        ctx = SetupContext(truck, route, driver, options, li.params[0], li.tables, energy,
                           soc0, soc_t)
        sdata, mem, plan = strat.setup(ctx).arrays()
        state, step = layout.new_state(), layout.new_step()
        out = np.zeros(200_000, layout.OUTPUT_DTYPE)
        decide = type(strat).decide
        n = compiled_loop()(li.params, li.fbuf, li.ibuf, li.index, out, state, step, decide,
                            sdata, mem, plan)
        rec = out[:n]
        cruise = np.flatnonzero((np.abs(rec["speed_mps"] - 80 / 3.6) < 0.3)
                                & (rec["driver_mode"] == MODE_DRIVE))
        if cruise.size == 0:
            raise SystemExit(f"bench_decisions: no driving step at 80 km/h on {route.name}")
        k = int(cruise[cruise.size // 2])
        sv = step[0]
        sv["mode"] = MODE_DRIVE
        sv["speed_mid_mps"] = rec["speed_mps"][k]
        sv["demand_force_n"] = rec["tractor_force_n"][k] + rec["trailer_force_n"][k]
        sv["f3_min_n"], sv["f3_max_n"] = -15_000.0, 15_000.0
        sv["accel_cmd_mps2"] = 0.0
        state[0]["gearbox"]["gear"] = int(rec["gear"][k]) - 1
        state[0]["battery"]["soc"] = float(rec["soc"][k])
        args = (step, state, li.params, li.fbuf, li.ibuf, li.index, sdata, mem, plan)
        t = {}
        for call in (False, True):
            calls(decide, *args, 10, call)
            t[call] = best(lambda: calls(decide, *args, n_calls, call), 5) / n_calls * 1e9
        ns[strat.name] = (t[True] - t[False], t[False])
    print(json.dumps({"name": "ecms_decision_ns", "value": round(ns["ecms"][0], 1), "unit": "ns",
                      "rules_decision_ns": round(ns["rules"][0], 1),
                      "harness_ns": round(ns["ecms"][1], 1), "calls": n_calls,
                      "route": route.name}))


def main() -> None:
    truck = preset("eu-40t-etrailer")
    options = SimOptions()
    energy = EnergyOptions()
    road = synthetic_road()
    bench_dp(truck, road, Driver(cruise_speed_mps=80 / 3.6), options, energy)
    cyc = SHARED / "cycles" / "Regional_Delivery.vdri"
    if cyc.is_file():
        from hatsim.io.vecto import read_vdri

        route = read_vdri(cyc)
    else:
        route = synthetic_road(26_000.0)
    bench_ecms(truck, route, Driver(cruise_speed_mps=80 / 3.6), options)
    bench_decisions(truck, route, Driver(cruise_speed_mps=80 / 3.6), options, energy)


if __name__ == "__main__":
    main()
