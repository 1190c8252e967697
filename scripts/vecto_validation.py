"""Regenerate the VECTO validation table and trace plot of ``docs/vecto-validation.md``.

Runs hatsim's ``vecto`` profile for the generic 40 t truck on Regional Delivery at the three
loadings, prints the Markdown comparison table against the stored VECTO 2.2 ``.vsum``, the
brake energy by speed band against the reference-loading ``.vmod``, and writes
``docs/img/vecto_rd_reference.png`` (speed, gear and engine power against distance).

    .venv/bin/python scripts/vecto_validation.py [--shared ../shared/data/vecto]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hatsim.io.vecto import read_vmod, read_vsum, vsum_row
from hatsim.report.figures import comparison_figure
from hatsim.vecto_run import run_vecto

ROOT = Path(__file__).resolve().parents[1]
ROWS = [("FC-Map [g/km]", "fc_map_g_per_km", "FC-Map [g/km]", 1),
        ("time [s]", "time_s", "time [s]", 0),
        ("mean speed [km/h]", "mean_speed_kmh", "speed [km/h]", 2),
        ("Eair [kWh]", "e_air_kwh", "Eair [kWh]", 2),
        ("Eroll [kWh]", "e_roll_kwh", "Eroll [kWh]", 3),
        ("Egrad [kWh]", "e_grad_kwh", "Egrad [kWh]", 3),
        ("Ebrake [kWh]", "e_brake_kwh", "Ebrake [kWh]", 2),
        ("Eaux [kWh]", "e_aux_kwh", "Eaux [kWh]", 3),
        ("Etransm [kWh]", "e_transm_kwh", "Etransm [kWh]", 3),
        ("EposICE [kWh]", "e_pos_ice_kwh", "EposICE [kWh]", 2)]
LOADINGS = ("empty", "reference", "full")
BANDS = [0, 10, 20, 30, 40, 50, 60, 70, 80, 95]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "vecto")
    args = ap.parse_args()
    v = args.shared
    job = v / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cyc = v / "cycles" / "Regional_Delivery.vdri"
    vs = read_vsum(v / "results" / "40t_Long_Haul_Truck_Regional_Delivery.vsum")
    runs = {ld: run_vecto(job, cyc, ld) for ld in LOADINGS}

    print("| quantity | empty hatsim / VECTO | ref hatsim / VECTO | full hatsim / VECTO |")
    print("| --- | --- | --- | --- |")
    for label, ours, theirs, nd in ROWS:
        cells = []
        for ld in LOADINGS:
            h = runs[ld][1][ours]
            ref = abs(float(vsum_row(vs, ld)[theirs]))
            rel = f" ({100 * (h / ref - 1):+.2f} %)" if abs(ref) > 0.2 else ""
            cells.append(f"{h:.{nd}f} / {ref:.{nd}f}{rel}")
        print(f"| {label} | " + " | ".join(cells) + " |")

    res = runs["reference"][0]
    df = res.df
    vm = read_vmod(v / "results" / "40t_Long_Haul_Truck_Regional_Delivery_Reference Loading.vmod")
    eh = np.histogram(df["speed_mps"] * 3.6, bins=BANDS,
                      weights=df["brake_power_w"] * df["dt_s"] / 3.6e6)[0]
    ev = np.histogram(vm["v_act [km/h]"], bins=BANDS, weights=-vm["Pbrake [kW]"] / 3600.0)[0]
    print("\nbrake energy by speed band, reference loading [kWh]")
    print("| band [km/h] | hatsim | VECTO 2.2 |")
    print("| --- | --- | --- |")
    for a, b, x, y in zip(BANDS[:-1], BANDS[1:], eh, ev):
        print(f"| {a}-{b} | {x:.3f} | {y:.3f} |")
    out = ROOT / "docs" / "img" / "vecto_rd_reference.png"
    comparison_figure(df["distance_m"] / 1000, [df["speed_mps"] * 3.6, df["gear"],
                                                df["engine_power_w"] / 1000],
                      vm["dist [m]"] / 1000, [vm["v_act [km/h]"], vm["Gear [-]"],
                                             vm["Pe_eng [kW]"]],
                      ["speed [km/h]", "gear", "engine power [kW]"], out,
                      names=("hatsim", "VECTO 2.2 .vmod"),
                      title="Regional Delivery, reference loading (12 900 kg)")
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
