"""Benchmarks of parameter sweeps (JSON lines).

``sweep_points_per_second_1w`` and ``sweep_points_per_second_2w``: a whole
``hatsim.sweep()`` of the ``eu-40t-etrailer`` preset on VECTO's Regional Delivery with the
``rules`` strategy, 1,000 points (a Latin hypercube over battery capacity 50-400 kWh, motor
continuous power 100-300 kW and cruise speed 70-85 km/h, seed 1), on one and on two local
worker processes. The time is the wall time of the call: starting the processes and loading
the compiled loop in each, building every point's scenario, the runs, their conventional
baseline (one per worker), and writing the Parquet parts and the CSV (no figures).
``sweep_speedup_2w`` is the ratio. ``HATSIM_BENCH_SWEEP_POINTS`` changes the number of
points. The machine's other load shows in these figures: each line also gives the mean wall
and CPU time of a point in the workers (their ratio is the share of a core a worker got),
the CPU seconds of the calling process itself (scheduling, writing; it shares the cores with
the workers) and the 1-minute load average as it started and as it ended; run it on a quiet machine
(on this 2-core machine a load above about 1 at the start means another process holds a
core, and the 2-worker figure then measures that, not the sweep).
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "vecto"
CYCLE = SHARED / "cycles" / "Regional_Delivery.vdri"

BASE = """
name = "bench: e-trailer, Regional Delivery, rules"
[truck]
preset = "eu-40t-etrailer"
[route]
kind = "vdri"
path = "{cycle}"
[strategy]
name = "rules"
"""

SWEEP = """
scenario = "base.toml"
[vary]
"truck.battery.capacity_kwh" = {{ low = 50, high = 400 }}
"truck.eaxle.motor.continuous_power_w" = {{ low = 100e3, high = 300e3 }}
"driver.cruise_speed_kmh" = {{ low = 70, high = 85 }}
[sample]
method = "lhs"
n = {n}
seed = 1
"""


def main() -> None:
    from hatsim.sweeps import sweep

    n = int(os.environ.get("HATSIM_BENCH_SWEEP_POINTS", "1000"))
    if not CYCLE.is_file():
        print(json.dumps({"name": "sweep_points_per_second_1w", "value": None,
                          "unit": "points/s", "note": f"{CYCLE} not found"}))
        return
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "base.toml").write_text(BASE.format(cycle=CYCLE))
        (tmp / "sweep.toml").write_text(SWEEP.format(n=n))
        rates = {}
        for workers in (1, 2):
            load0 = os.getloadavg()[0]
            cpu0 = time.process_time()
            t0 = time.perf_counter()
            df = sweep(tmp / "sweep.toml", tmp / f"out{workers}", workers=workers,
                       progress=False, figures=False)
            dt = time.perf_counter() - t0
            parent_cpu = time.process_time() - cpu0
            ok = int((df["status"] == "ok").sum())
            rates[workers] = n / dt
            print(json.dumps({"name": f"sweep_points_per_second_{workers}w",
                              "value": round(n / dt, 2), "unit": "points/s", "points": n,
                              "seconds": round(dt, 2), "ok": ok,
                              "mean_point_s": round(float(df["run_s"].mean()), 4),
                              "mean_point_cpu_s": round(float(df["cpu_s"].mean()), 4),
                              "parent_cpu_s": round(parent_cpu, 2),
                              "load_average_start": round(load0, 2),
                              "load_average": round(os.getloadavg()[0], 2)}))
        print(json.dumps({"name": "sweep_speedup_2w", "value": round(rates[2] / rates[1], 3),
                          "unit": "x"}))


if __name__ == "__main__":
    main()
