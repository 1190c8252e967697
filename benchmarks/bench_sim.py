"""Benchmark: microseconds per simulated step of the compiled kernel (JSON lines).

A conventional 40 t truck (engine map, 12-speed gearbox with loss maps, two driven axles'
traction limits) over the paper's profile and over VECTO's Regional Delivery cycle, 1 m
distance steps. Only the kernel is timed (not the DataFrame built around it).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from hatsim import _kernel as K
from hatsim import paper_profile, preset
from hatsim.simulate import Driver, NoAssist, SimOptions, build_kernel_inputs

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "vecto"


def time_kernel(truck, route, driver, options, repeats=5):
    arrays, _ = build_kernel_inputs(truck, route, NoAssist(), driver, options)
    out = np.zeros((int(3 * route.length_m / options.ds_max_m) + 200_000, K.N_OUT))
    n = K.run_kernel(out=out, **arrays)  # compile / load cache
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        n = K.run_kernel(out=out, **arrays)
        best = min(best, time.perf_counter() - t0)
    dt = out[:n, K.O_DT]
    return best, n, float(np.median(dt))


def main() -> None:
    opts = SimOptions(ds_max_m=1.0, dt_max_s=0.5)
    truck = preset("generic_40t")
    sec, n, dt = time_kernel(truck, paper_profile(), Driver(cruise_speed_mps=80 / 3.6), opts)
    print(json.dumps({"name": "sim_us_per_step_paper", "value": round(sec / n * 1e6, 3),
                      "unit": "us/step", "steps": n, "median_dt_s": round(dt, 4),
                      "ds_max_m": 1.0, "kernel_seconds": round(sec, 4)}))
    job = SHARED / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cyc = SHARED / "cycles" / "Regional_Delivery.vdri"
    if job.is_file() and cyc.is_file():
        from hatsim.io.vecto import load_vecto_job
        from hatsim.vecto_run import vecto_driver

        vj = load_vecto_job(job, SHARED / "declaration", loading="reference", cycle_path=cyc)
        sec, n, dt = time_kernel(vj.truck, vj.route, vecto_driver(vj), opts)
        print(json.dumps({"name": "sim_us_per_step_regional_delivery",
                          "value": round(sec / n * 1e6, 3), "unit": "us/step", "steps": n,
                          "median_dt_s": round(dt, 4), "ds_max_m": 1.0,
                          "kernel_seconds": round(sec, 4)}))
    else:
        print(json.dumps({"name": "sim_us_per_step_regional_delivery", "value": None,
                          "unit": "us/step", "skipped": f"no VECTO data at {SHARED}"}))


if __name__ == "__main__":
    main()
