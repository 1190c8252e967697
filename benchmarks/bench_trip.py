"""Benchmark: a whole trip in-process, and a long route's peak memory (JSON lines).

``trip_ms_regional_delivery``: :func:`hatsim.sim.run.simulate_kpis` (the KPIs-only path: no
DataFrame) of VECTO's 40 t job on Regional Delivery at reference loading, default options,
numba's cache and the loss tables warm, best of 9 [ms]; ``full_timeseries_ms`` beside it is
:func:`hatsim.simulate` of the same run (DataFrame and KPIs). ``trip_steps_regional_delivery``:
the steps that run takes.

``long_route_peak_rss_mb``: the peak resident memory of a fresh process that simulates the
same truck over Regional Delivery repeated 80 times end to end (about 2 070 km, built here)
with :func:`hatsim.simulate`, the time series kept in memory as a Result holds it [MB];
``seconds`` is that process's wall time.

Skipped with a message where ``../shared/data/vecto`` (or ``$HATSIM_SHARED/data/vecto``) is
absent.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HATSIM_SHARED", ROOT.parent / "shared")) / "data" / "vecto"
JOB = SHARED / "40t_truck" / "40t_Long_Haul_Truck.vecto"
CYCLE = SHARED / "cycles" / "Regional_Delivery.vdri"
REPEATS = 9
LAPS = 80


def load():
    from hatsim.io.vecto import load_vecto_job
    from hatsim.vecto_run import vecto_driver

    vj = load_vecto_job(JOB, SHARED / "declaration", loading="reference", cycle_path=CYCLE)
    return vj.truck, vj.route, vecto_driver(vj)


def laps(route, n):
    """``route`` driven ``n`` times end to end (each lap's distance and elevation carried on
    from the last; the stops and limits repeated)."""
    import numpy as np

    from hatsim import Route

    s0 = route.distance_m - route.distance_m[0]
    length = s0[-1]
    rise = route.elevation_m[-1] - route.elevation_m[0]
    s = np.concatenate([s0[:-1] + k * length for k in range(n)] + [[n * length]])
    z = np.concatenate([route.elevation_m[:-1] + k * rise for k in range(n)]
                       + [[route.elevation_m[-1] + (n - 1) * rise]])
    vl = np.concatenate([route.speed_limit_mps[:-1]] * n + [route.speed_limit_mps[-1:]])
    stop = np.concatenate([route.stop_s[:-1]] * n + [route.stop_s[-1:]])
    return Route(s, z, speed_limit_mps=vl, stop_s=stop, name=f"{route.name} x{n}")


def best_ms(f):
    f()
    best = math.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3, out


def long_route_child() -> None:
    """In the child process: simulate the long route, print nothing."""
    from hatsim import simulate

    truck, route, driver = load()
    res = simulate(truck, laps(route, LAPS), "none", driver)
    assert res.kpis["completed"]


def main() -> None:
    if not (JOB.is_file() and CYCLE.is_file()):
        for name in ("trip_ms_regional_delivery", "trip_steps_regional_delivery",
                     "long_route_peak_rss_mb"):
            print(json.dumps({"name": name, "value": None, "skipped":
                              f"no VECTO job and cycle under {SHARED}"}))
        return
    from hatsim import simulate
    from hatsim.sim.run import simulate_kpis

    truck, route, driver = load()
    ms, (kpis, _) = best_ms(lambda: simulate_kpis(truck, route, "none", driver))
    full_ms, _ = best_ms(lambda: simulate(truck, route, "none", driver))
    print(json.dumps({"name": "trip_ms_regional_delivery", "value": round(ms, 2), "unit": "ms",
                      "path": "simulate_kpis", "full_timeseries_ms": round(full_ms, 2),
                      "distance_km": round(kpis["distance_km"], 2)}))
    print(json.dumps({"name": "trip_steps_regional_delivery", "value": kpis["steps"],
                      "unit": "steps"}))
    import resource

    t0 = time.perf_counter()
    subprocess.run([sys.executable, __file__, "--long-route-child"], check=True)
    sec = time.perf_counter() - t0
    rss_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss    # Linux: kB
    print(json.dumps({"name": "long_route_peak_rss_mb", "value": round(rss_kb / 1024, 1),
                      "unit": "MB", "laps": LAPS,
                      "distance_km": round(LAPS * route.length_m / 1e3, 1),
                      "seconds": round(sec, 1), "path": "simulate (time series in memory)"}))


if __name__ == "__main__":
    if "--long-route-child" in sys.argv:
        long_route_child()
    else:
        main()
