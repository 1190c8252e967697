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

import tempfile

from hatsim.io.vecto import read_vmod, read_vsum, vsum_row, write_job_variant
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
# VECTO 3.0.1's own results for the job of its release notes (notes §7.3): the test-folder job
# with a secondary retarder and RRC 0.00555 / 0.00628 on the tractor's axles
ZIP_JOB_VEHICLE = {"Retarder": {"Type": "Secondary"},
                   "AxleConfig": {"Axles": [{"RRCISO": 0.00555}, {"RRCISO": 0.00628}]}}
V301 = {"empty": {"fc_map_g_per_km": 224.904, "time_s": 1553.35},
        "reference": {"fc_map_g_per_km": 305.383, "time_s": 1558.56, "e_air_kwh": 13.680,
                      "e_roll_kwh": 11.543, "e_brake_kwh": 7.060, "e_retarder_kwh": 0.565,
                      "e_transm_kwh": 3.009, "e_aux_kwh": 2.211, "e_pos_ice_kwh": 40.671},
        "full": {"fc_map_g_per_km": 387.645, "time_s": 1577.79}}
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
    with tempfile.TemporaryDirectory() as tmp:
        zjob = write_job_variant(job, tmp, vehicle=ZIP_JOB_VEHICLE)
        zk = {ld: run_vecto(zjob, cyc, ld, declaration_dir=v / "declaration")[1]
              for ld in LOADINGS}
    print("\nagainst VECTO 3.0.1 (release-notes job)")
    print("| quantity | " + " | ".join(f"{ld} hatsim / 3.0.1" for ld in LOADINGS) + " |")
    print("| --- | --- | --- | --- |")
    for key in V301["reference"]:
        cells = []
        for ld in LOADINGS:
            ref = V301[ld].get(key)
            cells.append("" if ref is None else
                         f"{zk[ld][key]:.3f} / {ref:.3f} ({100 * (zk[ld][key] / ref - 1):+.1f} %)")
        print(f"| {key} | " + " | ".join(cells) + " |")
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
