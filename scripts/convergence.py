"""Regenerate the step-convergence table of ``docs/simulation.md``.

Fuel and trip time of two trips over a grid of step settings (``ds_max_m`` x ``dt_max_s``),
relative to a fine reference step (0.25 m, 0.05 s, fixed steps): the VECTO truck on Regional
Delivery at reference loading with the ``vecto`` profile, and the generic 40 t truck
(conventional) on the paper's road with hatsim's default driver; each with adaptive steps
(the default) and with fixed ones. The tables go between the doc's
``<!-- BEGIN convergence -->`` / ``<!-- END convergence -->`` markers.

    .venv/bin/python scripts/convergence.py [--shared ../shared/data/vecto]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from hatsim.params import SimOptions
from hatsim.sim.convergence import (FINE_STEP, paper_road_trip, regional_delivery_trip,
                                    step_convergence)
from hatsim.vecto_run import vecto_options

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "simulation.md"
DS_M = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
DT_S = (0.1, 0.25, 0.5, 1.0, 2.0)


def trips(vecto: Path) -> dict:
    vo = vecto_options()
    so = SimOptions()
    return {"Regional Delivery, VECTO truck, reference loading, `vecto` profile":
            (regional_delivery_trip(vecto), (vo.ds_max_m, vo.dt_max_s)),
            "the paper's road, generic 40 t, default driver":
            (paper_road_trip(), (so.ds_max_m, so.dt_max_s))}


def table(name, conv, default, adaptive) -> str:
    f0, t0 = conv["reference"]
    how = "adaptive steps (the default)" if adaptive else "fixed steps (`adaptive_steps=False`)"
    lines = [f"{name}, {how}: reference ({FINE_STEP[0]:g} m, {FINE_STEP[1]:g} s, fixed) "
             f"{f0:.2f} g/km, {t0:.1f} s; the default step ({default[0]:g} m, "
             f"{default[1]:g} s) in bold. FC / time against the reference [%]:", "",
             "| ds_max_m \\ dt_max_s | " + " | ".join(f"{dt:g} s" for dt in DT_S) + " |",
             "| --- | " + " | ".join("---" for _ in DT_S) + " |"]
    for ds in DS_M:
        cells = []
        for dt in DT_S:
            f, t = conv[ds, dt]
            c = f"{100 * f:+.2f} / {100 * t:+.2f}"
            cells.append(f"**{c}**" if (ds, dt) == default else c)
        lines.append(f"| {ds:g} m | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "vecto")
    args = ap.parse_args()
    blocks = []
    for name, (run, default) in trips(args.shared).items():
        for adaptive in (True, False):
            grid = step_convergence(run, sorted(set(DS_M) | {default[0]}),
                                    sorted(set(DT_S) | {default[1]}), adaptive=adaptive)
            blocks.append(table(name, grid, default, adaptive))
    body = "\n\n".join(blocks)
    print(body)
    text = DOC.read_text(encoding="utf-8")
    pat = re.compile(r"(<!-- BEGIN convergence -->\n)(?:.*?\n)?(<!-- END convergence -->)", re.S)
    if not pat.search(text):
        raise SystemExit(f"{DOC}: no <!-- BEGIN convergence --> block")
    DOC.write_text(pat.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text),
                   encoding="utf-8")
    print(f"updated {DOC}")


if __name__ == "__main__":
    main()
