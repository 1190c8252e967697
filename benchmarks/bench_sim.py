"""Benchmark: microseconds per simulated step of the compiled kernel (JSON lines).

A conventional 40 t truck (engine map, 12-speed gearbox with loss maps, two driven axles'
traction limits) over the paper's profile and over VECTO's Regional Delivery cycle, 1 m
distance steps. ``sim_us_per_step_*`` time the compiled kernel alone (the loop the target
is about); ``simulate_us_per_step_*`` time the whole :func:`hatsim.simulate.simulate` call
(envelopes, kernel, DataFrame, fuel map, KPIs; the loss tables are built on the first call
for a driveline and cached) divided by the same steps, so the cost around the loop is on
record too. ``*_paper_hybrid`` runs the paper's strategy with
the trailer e-axle driving and braking.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from hatsim import _kernel as K
from hatsim import paper_profile, preset
from hatsim.simulate import (Driver, NoAssist, PaperStrategy, SimOptions, build_kernel_inputs,
                             simulate)

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "vecto"


def time_kernel(truck, route, driver, options, repeats=5, strategy=None):
    arrays, _ = build_kernel_inputs(truck, route, strategy or NoAssist(), driver, options)
    out = np.zeros((int(3 * route.length_m / options.ds_max_m) + 200_000, K.N_OUT))
    n = K.run_kernel(out=out, **arrays)  # compile / load cache
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        n = K.run_kernel(out=out, **arrays)
        best = min(best, time.perf_counter() - t0)
    dt = out[:n, K.O_DT]
    return best, n, float(np.median(dt))


def time_simulate(truck, route, strategy, driver, options, repeats=3):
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
    opts = SimOptions(ds_max_m=1.0, dt_max_s=0.5)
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
        report("sim_us_per_step_regional_delivery", sec, n, median_dt_s=round(dt, 4),
               ds_max_m=1.0, kernel_seconds=round(sec, 4))
        sec, n = time_simulate(vj.truck, vj.route, "none", vecto_driver(vj), opts)
        report("simulate_us_per_step_regional_delivery", sec, n, seconds=round(sec, 4),
               loss_tables="cached")
    else:
        print(json.dumps({"name": "sim_us_per_step_regional_delivery", "value": None,
                          "unit": "us/step", "skipped": f"no VECTO data at {SHARED}"}))


if __name__ == "__main__":
    main()
