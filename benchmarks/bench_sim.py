"""Benchmark: microseconds per simulated step of the compiled loop (JSON lines).

A conventional 40 t truck (engine map, 12-speed gearbox with loss maps, two driven axles'
traction limits) over the paper's profile and over VECTO's Regional Delivery cycle, 1 m
distance steps, fixed (``adaptive_steps=False``: every step the same work, so that the
figure follows the kernel's cost; ``adaptive_us_per_step`` beside the Regional Delivery one
is the same trip at the default adaptive steps, fewer and longer, each a little dearer).
``sim_us_per_step_*`` time the compiled loop alone; ``simulate_us_per_step_*``
time the whole :func:`hatsim.simulate` call (inputs, envelopes, strategy set-up, loop,
DataFrame, KPIs; the loss tables are built on the first call for a driveline and cached)
divided by the same steps. ``*_paper_hybrid`` runs the paper's strategy with the trailer
e-axle driving and braking (its decision called every step).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from hatsim import paper_profile, preset
from hatsim.params import Driver, SimOptions
from hatsim.sim import layout, simulate
from hatsim.sim.build import loop_inputs
from hatsim.sim.loop import compiled_loop
from hatsim.strategies import NoAssist, PaperStrategy, SetupContext

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "vecto"
REPEATS = 9


def time_kernel(truck, route, driver, options, strategy=None, repeats=REPEATS):
    strategy = strategy or NoAssist()
    li = loop_inputs(truck, route, driver, options, strategy)
    ctx = SetupContext(truck, route, driver, options, li.params[0], li.tables)
    sdata, mem, plan = strategy.setup(ctx).arrays()
    kernel = compiled_loop()
    decide = type(strategy).decide
    out = np.zeros(int(3 * route.length_m / options.ds_max_m) + 200_000, layout.OUTPUT_DTYPE)
    args = (li.params, li.fbuf, li.ibuf, li.index, out)
    n = kernel(*args, layout.new_state(), layout.new_step(), decide, sdata, mem.copy(), plan)
    best = math.inf
    for _ in range(repeats):
        st, sv, m = layout.new_state(), layout.new_step(), mem.copy()
        t0 = time.perf_counter()
        n = kernel(*args, st, sv, decide, sdata, m, plan)
        best = min(best, time.perf_counter() - t0)
    return best, n, float(np.median(out["dt_s"][:n]))


def time_simulate(truck, route, strategy, driver, options, repeats=REPEATS):
    simulate(truck, route, strategy, driver, options)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate(truck, route, strategy, driver, options)
        best = min(best, time.perf_counter() - t0)
    return best, res.kpis["steps"]   # repeat calls: the loss tables come from the cache


def report(name, sec, n, **extra):
    print(json.dumps({"name": name, "value": round(sec / n * 1e6, 3), "unit": "us/step",
                      "steps": n, **extra}))


def main() -> None:
    opts = SimOptions(ds_max_m=1.0, dt_max_s=0.5, adaptive_steps=False)
    truck = preset("generic_40t")
    drv = Driver(cruise_speed_mps=80 / 3.6)
    sec, n, dt = time_kernel(truck, paper_profile(), drv, opts)
    report("sim_us_per_step_paper", sec, n, median_dt_s=round(dt, 4), ds_max_m=1.0,
           kernel_seconds=round(sec, 4))
    sec, n, dt = time_kernel(truck, paper_profile(), drv, opts, strategy=PaperStrategy())
    report("sim_us_per_step_paper_hybrid", sec, n, median_dt_s=round(dt, 4), ds_max_m=1.0,
           kernel_seconds=round(sec, 4))
    sec, n = time_simulate(truck, paper_profile(), "paper", drv, opts)
    report("simulate_us_per_step_paper_hybrid", sec, n, seconds=round(sec, 4),
           loss_tables="cached")
    job = SHARED / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cyc = SHARED / "cycles" / "Regional_Delivery.vdri"
    if job.is_file() and cyc.is_file():
        from hatsim.io.vecto import load_vecto_job
        from hatsim.vecto_run import vecto_driver

        vj = load_vecto_job(job, SHARED / "declaration", loading="reference", cycle_path=cyc)
        sec, n, dt = time_kernel(vj.truck, vj.route, vecto_driver(vj), opts)
        sec_a, n_a, _ = time_kernel(vj.truck, vj.route, vecto_driver(vj),
                                    SimOptions(ds_max_m=1.0, dt_max_s=0.5))
        report("sim_us_per_step_regional_delivery", sec, n, median_dt_s=round(dt, 4),
               ds_max_m=1.0, kernel_seconds=round(sec, 4),
               adaptive_us_per_step=round(sec_a / n_a * 1e6, 3), adaptive_steps=n_a)
        sec, n = time_simulate(vj.truck, vj.route, "none", vecto_driver(vj), opts)
        report("simulate_us_per_step_regional_delivery", sec, n, seconds=round(sec, 4),
               loss_tables="cached")
    else:
        print(json.dumps({"name": "sim_us_per_step_regional_delivery", "value": None,
                          "unit": "us/step", "skipped": f"no VECTO data at {SHARED}"}))


if __name__ == "__main__":
    main()
