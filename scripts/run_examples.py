"""Run every scenario of examples/ with `hatsim run`, as a newcomer would, into out/examples/.

An example whose input lies outside the repository (Regional Delivery reads
../shared/data/vecto/) is skipped with a message when that input is absent. Exits non-zero
if any example that could run failed.

    .venv/bin/python scripts/run_examples.py
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    hatsim = Path(sys.executable).with_name("hatsim")
    failed = 0
    for sc in sorted((ROOT / "examples").glob("*.toml")):
        route = tomllib.loads(sc.read_text()).get("route", {})
        if "path" in route and not (sc.parent / route["path"]).is_file():
            print(f"skipped {sc.name}: its route {route['path']} is absent "
                  f"({(sc.parent / route['path']).resolve()})")
            continue
        out = ROOT / "out" / "examples" / sc.stem
        done = subprocess.run([str(hatsim), "run", str(sc), "--out", str(out)])
        failed += done.returncode != 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
