"""Benchmark: seconds to read a route as a run does (one JSON line per file).

``hatsim.io.routes.read_route_file``, best of 5 after a warm-up call, on the examples' GPX
track (2 743 points, smoothed and resampled every 10 m) and CSV (661 rows), and on VECTO's
Regional Delivery cycle (25 837 rows) where ``../shared/data/vecto`` (or
``$HATSIM_SHARED/data/vecto``) holds it.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from hatsim.io.routes import read_route_file

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HATSIM_SHARED", ROOT.parent / "shared"))
FILES = {"gpx_mountain_pass": ROOT / "examples" / "routes" / "mountain_pass.gpx",
         "csv_mountain_pass": ROOT / "examples" / "routes" / "mountain_pass.csv",
         "vdri_regional_delivery": SHARED / "data" / "vecto" / "cycles" / "Regional_Delivery.vdri"}
REPEATS = 5


def main() -> None:
    for name, path in FILES.items():
        if not path.is_file():
            continue
        rf = read_route_file(path)
        best = float("inf")
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            read_route_file(path)
            best = min(best, time.perf_counter() - t0)
        print(json.dumps({"name": f"route_read_seconds_{name}", "value": round(best, 5),
                          "unit": "s", "points": int(rf.points_distance_m.size),
                          "samples": int(rf.route.distance_m.size)}))


if __name__ == "__main__":
    main()
