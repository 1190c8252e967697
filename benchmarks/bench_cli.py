"""Benchmark: seconds of whole `hatsim` processes, best of N (one JSON line each).

``cli_help_seconds``: ``hatsim --help``; ``cli_presets_seconds``: ``hatsim presets``;
``cli_vecto_seconds_regional_delivery``: ``hatsim vecto`` on VECTO's 40 t truck and the
Regional Delivery cycle (reference load), where ``../shared/data/vecto`` (or
``$HATSIM_SHARED/data/vecto``) holds them, after one warm-up run so that numba's cache and
hatsim's table cache (:mod:`hatsim._table_cache`: the fuel and loss tables) are warm, as
they are for a user's second run; ``make bench`` writes hatsim's bytecode first, as a
pip-installed package has it (without it each start-up also compiles the sources, about
0.1 s of ``hatsim vecto``, where ``PYTHONDONTWRITEBYTECODE`` is set). Each is timed with ``time.perf_counter`` around ``subprocess.run`` of the installed
console script: start-up, imports, work and exit, as a user waits for them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HATSIM_SHARED", ROOT.parent / "shared"))
VECTO = SHARED / "data" / "vecto"
HATSIM = Path(sys.executable).with_name("hatsim")
REPEATS = {"cli_help_seconds": 7, "cli_presets_seconds": 7,
           "cli_vecto_seconds_regional_delivery": 3}


def best_of(args: list[str], n: int) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run([str(HATSIM), *args], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    cases = {"cli_help_seconds": ["--help"], "cli_presets_seconds": ["presets"]}
    job = VECTO / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cycle = VECTO / "cycles" / "Regional_Delivery.vdri"
    if job.is_file() and cycle.is_file():
        cases["cli_vecto_seconds_regional_delivery"] = ["vecto", str(job), "--cycle",
                                                        str(cycle), "--loading", "reference"]
    for name, args in cases.items():
        best_of(args, 1)                       # warm-up: numba's cache, the OS's file cache
        value = best_of(args, REPEATS[name])
        print(json.dumps({"name": name, "value": round(value, 3), "unit": "s",
                          "repeats": REPEATS[name], "command": "hatsim " + " ".join(
                              Path(a).name if "/" in a else a for a in args)}))


if __name__ == "__main__":
    main()
