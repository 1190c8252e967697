"""Regenerate the tables and the trace plot of ``docs/vecto-validation.md``.

Runs hatsim's ``vecto`` profile for the generic 40 t truck on Regional Delivery at the three
loadings and compares it with the stored VECTO 2.2 ``.vsum`` (with and without the PT1 full
load), the brake energy by speed band with the reference-loading ``.vmod``, and the job of
VECTO 3.0.1's release notes with that version's own ``.vsum`` (notes §7.3). The tables are
written into the doc between its ``<!-- BEGIN name -->`` / ``<!-- END name -->`` markers, the
figure to ``docs/img/vecto_rd_reference.png`` (speed, gear and engine power against distance).
The table of missions run adds VECTO's Construction cycle (stop-and-go; no VECTO results for
it here) at the three loadings, run as Regional Delivery (the only other mission of the
truck's segment), with FC, time and gear use.

    .venv/bin/python scripts/vecto_validation.py [--shared ../shared/data/vecto]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from hatsim.io.vecto import read_vmod, read_vsum, vsum_row, write_job_variant
from hatsim.report.figures import comparison_figure
from hatsim.vecto_run import run_vecto

from docblocks import write_blocks  # scripts/docblocks.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "vecto-validation.md"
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
# VECTO 3.0.1's own results for the job of its release notes (notes §7.3): the test-folder job
# with a secondary retarder and RRC 0.00555 / 0.00628 on the tractor's axles
ZIP_JOB_VEHICLE = {"Retarder": {"Type": "Secondary"},
                   "AxleConfig": {"Axles": [{"RRCISO": 0.00555}, {"RRCISO": 0.00628}]}}
V301_ROWS = [("FC-Map [g/km]", "fc_map_g_per_km", 2), ("time [s]", "time_s", 1),
             ("Eair [kWh]", "e_air_kwh", 3), ("Eroll [kWh]", "e_roll_kwh", 3),
             ("Ebrake [kWh]", "e_brake_kwh", 3), ("Eretarder [kWh]", "e_retarder_kwh", 3),
             ("Ebrake + Eretarder [kWh]", "e_brake_retarder", 3),
             ("Etransm [kWh]", "e_transm_kwh", 3), ("Eaux [kWh]", "e_aux_kwh", 3),
             ("EposICE [kWh]", "e_pos_ice_kwh", 2)]
# the same job with the retarder where VECTO 3.0.x's PowertrainBuilder chains a 'Secondary' one:
# between gearbox and clutch, i.e. on the gearbox input (hatsim's 'Primary')
ZIP_JOB_VEHICLE_RET_IN = {**ZIP_JOB_VEHICLE, "Retarder": {"Type": "Primary"}}
V301 = {"empty": {"fc_map_g_per_km": 224.904, "time_s": 1553.35},
        "reference": {"fc_map_g_per_km": 305.383, "time_s": 1558.56, "e_air_kwh": 13.680,
                      "e_roll_kwh": 11.543, "e_brake_kwh": 7.060, "e_retarder_kwh": 0.565,
                      "e_brake_retarder": 7.060 + 0.565, "e_transm_kwh": 3.009,
                      "e_aux_kwh": 2.211, "e_pos_ice_kwh": 40.671},
        "full": {"fc_map_g_per_km": 387.645, "time_s": 1577.79}}


def _pct(ours: float, ref: float) -> str:
    return f"{100 * (ours / ref - 1):+.2f} %"


def vsum_table(runs, vs) -> str:
    lines = ["| quantity | empty hatsim / VECTO | ref hatsim / VECTO | full hatsim / VECTO |",
             "| --- | --- | --- | --- |"]
    for label, ours, theirs, nd in ROWS:
        cells = []
        for ld in LOADINGS:
            h = runs[ld][ours]
            ref = abs(float(vsum_row(vs, ld)[theirs]))
            rel = f" ({_pct(h, ref)})" if abs(ref) > 0.2 else ""
            cells.append(f"{h:.{nd}f} / {ref:.{nd}f}{rel}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def no_pt1_table(runs, vs) -> str:
    cols = [("FC-Map", "fc_map_g_per_km", "FC-Map [g/km]"), ("time", "time_s", "time [s]"),
            ("Ebrake", "e_brake_kwh", "Ebrake [kWh]")]
    cells = [" / ".join(_pct(runs[ld][ours], abs(float(vsum_row(vs, ld)[theirs])))[:-2]
                        for ld in LOADINGS) + " %" for _, ours, theirs in cols]
    return "\n".join(["| without PT1 | " + " | ".join(c[0] for c in cols) + " |",
                      "| --- | --- | --- | --- |",
                      "| empty / ref / full | " + " | ".join(cells) + " |"])


def band_table(df, vm) -> str:
    eh = np.histogram(df["speed_mps"] * 3.6, bins=BANDS,
                      weights=df["brake_power_w"] * df["dt_s"] / 3.6e6)[0]
    ev = np.histogram(vm["v_act [km/h]"], bins=BANDS, weights=-vm["Pbrake [kW]"] / 3600.0)[0]
    head = [f"{a}-{b}" for a, b in zip(BANDS[:-1], BANDS[1:])]
    return "\n".join(["| band [km/h] | " + " | ".join(head) + " |",
                      "| --- |" + " --- |" * len(head),
                      "| hatsim | " + " | ".join(f"{x:.3f}" for x in eh) + " |",
                      "| VECTO 2.2 | " + " | ".join(f"{x:.3f}" for x in ev) + " |"])


def v301_table(zk, zk_in) -> str:
    lines = ["| quantity | empty hatsim / 3.0.1 | reference hatsim / 3.0.1 | "
             "full hatsim / 3.0.1 |", "| --- | --- | --- | --- |"]
    for label, key, nd in V301_ROWS:
        cells = []
        for ld in LOADINGS:
            ref = V301[ld].get(key)
            h = zk[ld][key]
            cells.append("" if ref is None else
                         f"{h:.{nd}f} / {ref:.{nd}f} ({100 * (h / ref - 1):+.1f} %)")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for label, key, nd in V301_ROWS:
        if key in ("fc_map_g_per_km", "e_retarder_kwh", "e_brake_retarder"):
            h, ref = zk_in[key], V301["reference"][key]
            lines.append(f"| {label}, retarder on the gearbox input |  | "
                         f"{h:.{nd}f} / {ref:.{nd}f} ({100 * (h / ref - 1):+.1f} %) |  |")
    return "\n".join(lines)


def bridge_table(runs, zk, vs) -> str:
    """VECTO 3.0.1 on the test-folder job, *estimated* (no 3.0.1 run of it exists here): its
    result on the zip job scaled by hatsim's own response to the zip job's input changes
    (secondary retarder, RRC), i.e. 3.0.1(zip) x hatsim(test) / hatsim(zip)."""
    ref = "reference"
    e301 = V301[ref]["e_brake_retarder"] * runs[ref]["e_brake_kwh"] / zk[ref]["e_brake_retarder"]
    e22 = abs(float(vsum_row(vs, ref)["Ebrake [kWh]"]))
    return "\n".join([
        "| reference loading, Ebrake [kWh] | VECTO 2.2 | VECTO 3.0.1 (estimate) | hatsim |",
        "| --- | --- | --- | --- |",
        f"| test-folder job | {e22:.2f} | {e301:.2f} ({_pct(e301, e22)}) | "
        f"{runs[ref]['e_brake_kwh']:.2f} ({_pct(runs[ref]['e_brake_kwh'], e22)}) |"])


GEAR_BANDS = ((1, 6), (7, 9), (10, 11), (12, 12))


def missions_table(runs_by_cycle) -> str:
    """FC, time, shifts and gear use per cycle and loading. Gear use: the share of the time
    moving in gear (clutch closed or slipping, not in a shift) in each band of gears, and the
    time the clutch slips outside launches (at 3 m/s and above)."""
    head = ("| cycle | loading | FC-Map [g/km] | time [s] | mean speed [km/h] | shifts | "
            + " | ".join(f"gears {a}-{b}" if a != b else f"gear {a}" for a, b in GEAR_BANDS)
            + " | clutch slipping at >= 3 m/s [s] |")
    lines = [head, "| " + " | ".join(["---"] * (7 + len(GEAR_BANDS))) + " |"]
    for cycle, runs in runs_by_cycle.items():
        for ld in LOADINGS:
            res, k, _ = runs[ld]
            df = res.df
            gear = df["gear"].to_numpy()
            dt = df["dt_s"].to_numpy()
            v = df["speed_mps"].to_numpy()
            v0 = np.concatenate([[0.0], v[:-1]])
            engaged = gear > 0
            t_eng = dt[engaged].sum()
            shares = [100 * dt[engaged & (gear >= a) & (gear <= b)].sum() / t_eng
                      for a, b in GEAR_BANDS]
            slip = dt[(df["clutch"].to_numpy() == 1) & (v0 >= 3.0) & (v >= 3.0)].sum()
            lines.append(f"| {cycle} | {ld} | {k['fc_map_g_per_km']:.1f} | {k['time_s']:.0f} | "
                         f"{k['mean_speed_kmh']:.2f} | {k['gear_shifts']} | "
                         + " | ".join(f"{x:.1f} %" for x in shares) + f" | {slip:.1f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "vecto")
    args = ap.parse_args()
    v = args.shared
    job = v / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cyc = v / "cycles" / "Regional_Delivery.vdri"
    vs = read_vsum(v / "results" / "40t_Long_Haul_Truck_Regional_Delivery.vsum")
    runs = {ld: run_vecto(job, cyc, ld) for ld in LOADINGS}
    static = {ld: run_vecto(job, cyc, ld, dynamic_full_load=False)[1] for ld in LOADINGS}
    with tempfile.TemporaryDirectory() as tmp:
        zjob = write_job_variant(job, tmp, vehicle=ZIP_JOB_VEHICLE)
        zk = {ld: run_vecto(zjob, cyc, ld, declaration_dir=v / "declaration")[1]
              for ld in LOADINGS}
    with tempfile.TemporaryDirectory() as tmp:
        zjob = write_job_variant(job, tmp, vehicle=ZIP_JOB_VEHICLE_RET_IN)
        zk_in = run_vecto(zjob, cyc, "reference", declaration_dir=v / "declaration")[1]
    for k in [*zk.values(), zk_in]:
        k["e_brake_retarder"] = k["e_brake_kwh"] + k["e_retarder_kwh"]
    df = runs["reference"][0].df
    vm = read_vmod(v / "results" / "40t_Long_Haul_Truck_Regional_Delivery_Reference Loading.vmod")
    blocks = {"vsum": vsum_table({ld: r[1] for ld, r in runs.items()}, vs),
              "no-pt1": no_pt1_table(static, vs), "bands": band_table(df, vm),
              "v301": v301_table(zk, zk_in),
              "bridge": bridge_table({ld: r[1] for ld, r in runs.items()}, zk, vs),
              "missions": missions_table({
                  "Regional Delivery": runs,
                  "Construction (as RegionalDelivery)": {
                      ld: run_vecto(job, v / "cycles" / "Construction.vdri", ld,
                                    mission="RegionalDelivery") for ld in LOADINGS}})}
    for name, body in blocks.items():
        print(f"[{name}]\n{body}\n")
    write_blocks(DOC, blocks)
    print(f"updated {DOC}")
    out = ROOT / "docs" / "img" / "vecto_rd_reference.png"
    comparison_figure(df["distance_m"] / 1000, [df["speed_mps"] * 3.6, df["gear"],
                                                df["engine_power_w"] / 1000],
                      vm["dist [m]"] / 1000, [vm["v_act [km/h]"], vm["Gear [-]"],
                                             vm["Pe_eng [kW]"]],
                      ["speed [km/h]", "gear", "engine power [kW]"], out,
                      names=("hatsim", "VECTO 2.2 .vmod"),
                      title="Regional Delivery, reference loading (12 900 kg)")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
