"""Benchmark: seconds of whole `hatsim` processes, best of N (one JSON line each).

``cli_help_seconds``: ``hatsim --help``; ``cli_presets_seconds``: ``hatsim presets``;
``cli_vecto_seconds_regional_delivery``: ``hatsim vecto`` on VECTO's 40 t truck and the
Regional Delivery cycle (reference load), and ``cli_vecto_seconds_100km`` on that cycle
driven four times in a row (103 km, written to a temporary folder), where ``../shared/data/vecto`` (or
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
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HATSIM_SHARED", ROOT.parent / "shared"))
VECTO = SHARED / "data" / "vecto"
HATSIM = Path(sys.executable).with_name("hatsim")
REPEATS = {"cli_help_seconds": 7, "cli_presets_seconds": 7,
           "cli_vecto_seconds_regional_delivery": 3, "cli_vecto_seconds_100km": 3}


def best_of(args: list[str], n: int) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run([str(HATSIM), *args], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


def laps(cycle: Path, n: int, folder: Path) -> Path:
    """``cycle`` driven ``n`` times in a row: each lap's rows after its first (the start at
    s = 0, where the last lap ended) shifted by the laps before it."""
    header, *rows = cycle.read_text().splitlines()
    rows = [r.split(",") for r in rows if r.strip()]
    length = float(rows[-1][0])
    out = [header] + [",".join(r) for r in rows]
    for k in range(1, n):
        out += [",".join([repr(float(r[0]) + k * length), *r[1:]]) for r in rows[1:]]
    path = folder / cycle.name              # the name gives the mission
    path.write_text("\n".join(out) + "\n")
    return path


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="hatsim-bench-") as tmp:
        run_cases(Path(tmp))


def run_cases(tmp: Path) -> None:
    cases = {"cli_help_seconds": ["--help"], "cli_presets_seconds": ["presets"]}
    job = VECTO / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cycle = VECTO / "cycles" / "Regional_Delivery.vdri"
    if job.is_file() and cycle.is_file():
        cases["cli_vecto_seconds_regional_delivery"] = ["vecto", str(job), "--cycle",
                                                        str(cycle), "--loading", "reference"]
        cases["cli_vecto_seconds_100km"] = ["vecto", str(job), "--cycle",
                                            str(laps(cycle, 4, tmp)), "--loading", "reference"]
    for name, args in cases.items():
        best_of(args, 1)                       # warm-up: numba's cache, the OS's file cache
        value = best_of(args, REPEATS[name])
        print(json.dumps({"name": name, "value": round(value, 3), "unit": "s",
                          "repeats": REPEATS[name], "command": "hatsim " + " ".join(
                              Path(a).name if "/" in a else a for a in args)
                          + (" (4 laps)" if name.endswith("100km") else "")}))


if __name__ == "__main__":
    main()
