"""Benchmark: the quasi-static paper model over a million route points. Prints JSON lines."""

from __future__ import annotations

import json
import math
import time

from hatsim import paper_profile, preset
from hatsim.quasistatic import run_quasistatic


def main() -> None:
    truck = preset("cob2021")
    n_target = 1_000_000
    total = 3 * 2000.0 + 2 * math.pi * 1000.0
    route = paper_profile(step_m=total / (n_target - 1))
    run_quasistatic(truck, route, 80 / 3.6)  # warm-up
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        run_quasistatic(truck, route, 80 / 3.6)
        best = min(best, time.perf_counter() - t0)
    print(json.dumps({"name": "paper_profile_seconds_1e6_points", "value": round(best, 4),
                      "unit": "s", "points": int(route.distance_m.size), "repeats": 5,
                      "statistic": "min"}))


if __name__ == "__main__":
    main()
