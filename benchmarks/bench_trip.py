"""Benchmark: a whole trip in-process, and a long route's peak memory (JSON lines).

``trip_ms_regional_delivery``: :func:`hatsim.sim.run.simulate_kpis` (the KPIs-only path: no
DataFrame) of VECTO's 40 t job on Regional Delivery at reference loading, default options,
numba's cache and the loss tables warm, best of 9 [ms]; ``full_timeseries_ms`` beside it is
:func:`hatsim.simulate` of the same run (DataFrame and KPIs). ``trip_steps_regional_delivery``:
the steps that run takes (the default options take adaptive steps); ``fixed_steps`` beside
each, the same with ``SimOptions(adaptive_steps=False)``.

``kernel_ms`` beside it is the compiled loop alone on the same run (best of 9), so
``value - kernel_ms`` is what the call spends around it (the inputs, the strategy's set-up,
the KPI sums), and ``kernel_us_per_step`` the loop's cost per step. ``coarse_*``: the same
with the coarsest step of the convergence grid, ``SimOptions(ds_max_m=20, dt_max_s=2)``,
and ``*_fc_rel`` / ``*_time_rel`` the default's and the coarse run's fuel and trip time
against the fine reference step (0.25 m, 0.05 s, fixed steps): what a trip costs, and how
far from the fine step, as the steps grow.

``long_route_peak_rss_mb``: the peak resident memory of a fresh process that simulates the
same truck over Regional Delivery repeated 80 times end to end (about 2 070 km, built here
from the cycle as ``load_vecto_job`` reads it: VECTO's rows that repeat target and grade
dropped) with :func:`hatsim.io.export.simulate_to_files`, as ``hatsim run`` does: every
step's row streamed to ``timeseries.parquet`` and ``timeseries.csv`` in a temporary folder
[MB]; ``seconds`` is that process's wall time, ``before_trip_mb`` what it held before the
trip (the libraries, the loaded code, the route), ``csv_mb`` the CSV's size. ``rows_*``: the
same from every 1 m row of the cycle (``compress_cycle=False``, 2 million samples): streamed,
streamed at ``output_interval='1s'``, and through :func:`hatsim.simulate` with the whole time
series in memory as a Result holds it (not bounded: for comparison); ``rows_fuel_rel`` its
fuel against the compressed route's.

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


def load(compress: bool = True):
    from hatsim.io.vecto import load_vecto_job
    from hatsim.vecto_run import vecto_driver

    vj = load_vecto_job(JOB, SHARED / "declaration", loading="reference", cycle_path=CYCLE,
                        compress_cycle=compress)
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


def long_route_child(how: str) -> None:
    """In the child process: simulate the long route ``how`` ('stream', 'stream-rows',
    'stream-1s-rows', 'memory-rows'; '-rows': the cycle's every row); print what it held
    before the trip and, streamed, the route's samples, the fuel and the CSV's size
    (JSON)."""
    import resource
    import tempfile

    truck, route, driver = load(compress=not how.endswith("-rows"))
    route = laps(route, LAPS)
    # what the process holds before the trip: the libraries and the route's own samples
    before_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if how.startswith("memory"):
        from hatsim import simulate

        assert simulate(truck, route, "none", driver).kpis["completed"]
        print(json.dumps({"before_mb": before_mb}))
        return
    from hatsim.io.export import simulate_to_files

    with tempfile.TemporaryDirectory() as tmp:
        res = simulate_to_files(Path(tmp), truck, route, "none", driver,
                                output_interval="1s" if how.startswith("stream-1s") else None)
        assert res.kpis["completed"]
        print(json.dumps({"before_mb": before_mb, "samples": int(route.distance_m.size),
                          "fuel_g": res.kpis["fuel_g"],
                          "csv_mb": (Path(tmp) / "timeseries.csv").stat().st_size / 2**20}))


def child_run(how: str) -> tuple[float, float, dict]:
    """Peak RSS [MB], wall time [s] and what one child process printed."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, __file__, "--long-route-child", how],
                            stdout=subprocess.PIPE, text=True)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = status
    proc.stdout.close()
    sec = time.perf_counter() - t0
    if status != 0:
        raise RuntimeError(f"long-route child {how!r} failed ({status})")
    return usage.ru_maxrss / 1024, sec, json.loads(out)   # ru_maxrss: kB on Linux


def main() -> None:
    if not (JOB.is_file() and CYCLE.is_file()):
        for name in ("trip_ms_regional_delivery", "trip_steps_regional_delivery",
                     "long_route_peak_rss_mb"):
            print(json.dumps({"name": name, "value": None, "skipped":
                              f"no VECTO job and cycle under {SHARED}"}))
        return
    from hatsim import simulate
    from hatsim.params import SimOptions
    from hatsim.sim.run import simulate_kpis

    truck, route, driver = load()
    ms, (kpis, _) = best_ms(lambda: simulate_kpis(truck, route, "none", driver))
    full_ms, _ = best_ms(lambda: simulate(truck, route, "none", driver))
    fixed = SimOptions(adaptive_steps=False)
    fx_ms, (fx_kpis, _) = best_ms(lambda: simulate_kpis(truck, route, "none", driver, fixed))
    from bench_sim import time_kernel     # the loop alone, as bench_sim times it

    k_sec, k_steps, _ = time_kernel(truck, route, driver, SimOptions())
    k_ms = k_sec * 1e3
    coarse = SimOptions(ds_max_m=20.0, dt_max_s=2.0)
    c_ms, (c_kpis, _) = best_ms(lambda: simulate_kpis(truck, route, "none", driver, coarse))
    fine, _ = simulate_kpis(truck, route, "none", driver,
                            SimOptions(ds_max_m=0.25, dt_max_s=0.05, adaptive_steps=False))

    def rel(k, key):
        return round(k[key] / fine[key] - 1.0, 5)

    print(json.dumps({"name": "trip_ms_regional_delivery", "value": round(ms, 2), "unit": "ms",
                      "path": "simulate_kpis", "full_timeseries_ms": round(full_ms, 2),
                      "fixed_steps_ms": round(fx_ms, 2), "kernel_ms": round(k_ms, 2),
                      "kernel_us_per_step": round(k_ms * 1e3 / k_steps, 3),
                      "default_fc_rel": rel(kpis, "fuel_g"),
                      "default_time_rel": rel(kpis, "trip_time_s"),
                      "coarse_ms": round(c_ms, 2), "coarse_steps": c_kpis["steps"],
                      "coarse_fc_rel": rel(c_kpis, "fuel_g"),
                      "coarse_time_rel": rel(c_kpis, "trip_time_s"),
                      "distance_km": round(kpis["distance_km"], 2)}))
    print(json.dumps({"name": "trip_steps_regional_delivery", "value": kpis["steps"],
                      "unit": "steps", "fixed_steps": fx_kpis["steps"]}))
    rss, sec, info = child_run("stream")
    rss_r, sec_r, info_r = child_run("stream-rows")
    rss_1s, sec_1s, info_1s = child_run("stream-1s-rows")
    rss_mem, sec_mem, info_mem = child_run("memory-rows")
    print(json.dumps({"name": "long_route_peak_rss_mb", "value": round(rss, 1),
                      "unit": "MB", "laps": LAPS,
                      "distance_km": round(LAPS * route.length_m / 1e3, 1),
                      "route_samples": info["samples"], "seconds": round(sec, 1),
                      "before_trip_mb": round(info["before_mb"], 1),
                      "csv_mb": round(info["csv_mb"], 1),
                      "path": "simulate_to_files, every step",
                      "rows_samples": info_r["samples"],
                      "rows_peak_rss_mb": round(rss_r, 1), "rows_seconds": round(sec_r, 1),
                      "rows_before_trip_mb": round(info_r["before_mb"], 1),
                      "rows_fuel_rel": info_r["fuel_g"] / info["fuel_g"] - 1.0,
                      "rows_interval_1s_peak_rss_mb": round(rss_1s, 1),
                      "rows_interval_1s_seconds": round(sec_1s, 1),
                      "rows_interval_1s_csv_mb": round(info_1s["csv_mb"], 1),
                      "rows_in_memory_peak_rss_mb": round(rss_mem, 1),
                      "rows_in_memory_seconds": round(sec_mem, 1)}))


if __name__ == "__main__":
    if "--long-route-child" in sys.argv:
        long_route_child(sys.argv[-1])
    else:
        main()
