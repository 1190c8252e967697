"""hatsim against VECTO's own results for the generic 40 t truck on Regional Delivery.

The stored .vsum comes from VECTO 2.2 (1 s steps); VECTO 3.0.1 lands 1-2 % away from it on the
same job, hence the tolerances. Every hatsim input comes from the VECTO files and declaration
tables; nothing is tuned to these results.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hatsim.cli import main

LOADINGS = ("empty", "reference", "full")


@pytest.fixture(scope="module")
def runs(vecto_dir):
    from hatsim.io.vecto import read_vsum, vsum_row
    from hatsim.vecto_run import run_vecto

    vs = read_vsum(vecto_dir / "results" / "40t_Long_Haul_Truck_Regional_Delivery.vsum")
    out = {}
    for ld in LOADINGS:
        _, k, _ = run_vecto(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                            vecto_dir / "cycles" / "Regional_Delivery.vdri", ld)
        out[ld] = (k, vsum_row(vs, ld))
    return out


@pytest.mark.parametrize("loading", LOADINGS)
def test_fuel_within_3pct(runs, loading):
    k, row = runs[loading]
    assert k["completed"]
    assert k["fc_map_g_per_km"] == pytest.approx(float(row["FC-Map [g/km]"]), rel=0.03)


@pytest.mark.parametrize("loading", LOADINGS)
def test_time_and_speed_within_2pct(runs, loading):
    k, row = runs[loading]
    assert k["time_s"] == pytest.approx(float(row["time [s]"]), rel=0.02)
    assert k["mean_speed_kmh"] == pytest.approx(float(row["speed [km/h]"]), rel=0.02)
    assert k["distance_km"] == pytest.approx(float(row["distance [km]"]), rel=0.002)


@pytest.mark.parametrize("loading", LOADINGS)
@pytest.mark.parametrize("ours, theirs", [("e_air_kwh", "Eair [kWh]"),
                                          ("e_roll_kwh", "Eroll [kWh]"),
                                          ("e_aux_kwh", "Eaux [kWh]"),
                                          ("e_transm_kwh", "Etransm [kWh]")])
def test_energy_terms_within_5pct(runs, loading, ours, theirs):
    k, row = runs[loading]
    assert k[ours] == pytest.approx(abs(float(row[theirs])), rel=0.05)


@pytest.mark.parametrize("loading", LOADINGS)
def test_grade_energy_near_zero_and_brake_energy_bounded(runs, loading):
    # the cycle starts and ends at the same height: Egrad is ~0 in both (VECTO 0.02-0.09 kWh)
    k, row = runs[loading]
    assert abs(k["e_grad_kwh"] - abs(float(row["Egrad [kWh]"]))) < 0.15
    # braking: within 12 % (measured +7.5 / +5.4 / +7.5 %). hatsim follows VECTO 3.0.1's
    # driver; its brakes and retarder together land within 1 % of 3.0.1's
    # (test_vecto_301_validation.py). The stored results are VECTO 2.2's, which coasts
    # through every target drop of up to 5 km/h. The 5 % is met at no loading; see
    # docs/vecto-validation.md
    assert k["e_brake_kwh"] == pytest.approx(abs(float(row["Ebrake [kWh]"])), rel=0.12)


def test_cli_vecto_json_keys(vecto_dir, capsys):
    with pytest.raises(SystemExit) as ei:
        main(["vecto", str(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"),
              "--cycle", str(vecto_dir / "cycles" / "Regional_Delivery.vdri"),
              "--loading", "reference", "--json"])
    assert ei.value.code == 0
    k = json.loads(capsys.readouterr().out)
    for key in ("distance_km", "time_s", "mean_speed_kmh", "fc_map_g_per_km",
                "fc_final_g_per_km", "fc_final_l_per_100km", "co2_g_per_km", "e_air_kwh",
                "e_roll_kwh", "e_grad_kwh", "e_acc_kwh", "e_brake_kwh", "e_transm_kwh",
                "e_aux_kwh", "mass_kg", "loading_kg"):
        assert key in k
    assert k["mass_kg"] == 14600 and k["loading_kg"] == 12900


def test_kpis_without_the_time_series_are_the_full_runs(runs, vecto_dir):
    """`hatsim vecto` without --out runs simulate_vecto(series=False), which builds no
    DataFrame: its KPIs are those of the full run, value for value."""
    from hatsim.vecto_run import TripKpis, load_vecto, simulate_vecto

    job = load_vecto(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                     vecto_dir / "cycles" / "Regional_Delivery.vdri", "reference")
    res, k = simulate_vecto(job, series=False)
    assert isinstance(res, TripKpis) and res.route is job.route
    full = runs["reference"][0]
    assert list(k) == list(full)
    for key, value in full.items():
        assert k[key] == value or (value != value and k[key] != k[key]), key


@pytest.mark.parametrize("args, text", [
    (["--loading", "half"], "--loading = 'half'"),
    (["--cycle", "/nonexistent/x.vdri"], "cycle file not found"),
    (["--loading", "full", "--loading-kg", "1000"], "give --loading or --loading-kg, not both"),
])
def test_cli_vecto_bad_input(vecto_dir, capsys, args, text):
    base = [str(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"), "--cycle",
            str(vecto_dir / "cycles" / "Regional_Delivery.vdri")]
    with pytest.raises(SystemExit) as ei:
        main(["vecto"] + base + args)
    assert ei.value.code == 2
    err = capsys.readouterr().err.strip()
    assert text in err and len(err.splitlines()) == 1


def test_other_mission_cycle_long_haul_runs_end_to_end(vecto_dir, tmp_path, capsys):
    # VECTO's Long Haul cycle is not in ../shared: a 40 km stand-in with its name (rolling
    # grades up to 4 %, 80/85 km/h, a stop) checks the mission path end to end: the mission
    # and its loading and auxiliaries come from the file name, the trip completes and the
    # energies balance
    s = np.arange(0.0, 40001.0, 1.0)
    v = np.where((s // 8000) % 2 == 0, 85.0, 80.0)
    g = 4.0 * np.sin(s / 2500.0)
    stop = np.zeros_like(s)
    v[0] = v[20000] = v[-1] = 0.0
    stop[0] = stop[-1] = 2.0
    stop[20000] = 30.0
    cyc = tmp_path / "LongHaul.vdri"
    with open(cyc, "w") as f:
        f.write("<s>,<v>,<grad>,<stop>\n")
        for row in zip(s, v, g, stop):
            f.write("%.0f,%.1f,%.4f,%.0f\n" % row)
    with pytest.raises(SystemExit) as ei:
        main(["vecto", str(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"),
              "--cycle", str(cyc), "--loading", "reference", "--json"])
    assert ei.value.code == 0
    k = json.loads(capsys.readouterr().out)
    assert k["mission"] == "LongHaul" and k["completed"]
    assert k["loading_kg"] == 19300 and k["distance_km"] == pytest.approx(40.0, abs=0.01)
    assert 70 < k["mean_speed_kmh"] < 86
    # Long Haul auxiliaries differ from Regional Delivery's (notes §2): per hour of driving
    rd_aux_kw = 2.228 / (1571 / 3600)
    assert k["e_aux_kwh"] / (k["time_s"] / 3600) != pytest.approx(rd_aux_kw, rel=0.01)
    # engine work = the sinks (air, roll, grade, brake, transmission, aux, flywheel)
    sinks = sum(k[x] for x in ("e_air_kwh", "e_roll_kwh", "e_grad_kwh", "e_brake_kwh",
                               "e_transm_kwh", "e_aux_kwh", "e_acc_kwh", "e_retarder_kwh"))
    assert k["e_pos_ice_kwh"] + k["e_neg_ice_kwh"] == pytest.approx(sinks, rel=0.01)  # neg < 0


def test_cli_engineering_mode_job_says_declaration_rules_apply(vecto_dir, tmp_path, capsys):
    # hatsim rebuilds VECTO's declaration mode; a job saved in engineering mode runs with the
    # same rules, and the user is told so on stderr and in the JSON (not silently)
    import shutil

    src = vecto_dir / "40t_truck"
    for f in src.iterdir():
        shutil.copy(f, tmp_path / f.name)
    job = tmp_path / "40t_Long_Haul_Truck.vecto"
    d = json.loads(job.read_text(encoding="utf-8-sig"))
    d["Body"]["SavedInDeclMode"] = False
    job.write_text(json.dumps(d), encoding="utf-8")
    k = {}
    cycle = vecto_dir / "cycles" / "Regional_Delivery.vdri"
    for path in (src / job.name, job):
        with pytest.raises(SystemExit) as ei:
            main(["vecto", str(path), "--cycle", str(cycle), "--loading", "empty",
                  "--declaration", str(vecto_dir / "declaration"), "--json"])
        assert ei.value.code == 0
        cap = capsys.readouterr()
        k[path] = json.loads(cap.out), cap.err
    (decl, decl_err), (eng, eng_err) = k[src / job.name], k[job]
    assert decl_err == "" and decl["job_saved_in_declaration_mode"] and decl["notes"] == []
    assert not eng["job_saved_in_declaration_mode"]
    assert "engineering mode" in eng_err and eng_err.startswith("hatsim: note: ")
    assert eng["notes"] and "declaration mode" in eng["notes"][0]
    assert eng["fc_map_g_per_km"] == decl["fc_map_g_per_km"]


def test_fuel_map_outside_is_counted_and_said(vecto_dir, tmp_path, capsys):
    # the fuel map cut to T <= 1200 N m: above it the fuel is read on the map's edge; the
    # time there is a KPI, a column, and a note on stderr, not a silently low FC
    import shutil

    for f in (vecto_dir / "40t_truck").iterdir():
        shutil.copy(f, tmp_path / f.name)
    vmap = tmp_path / "40t_Long_Haul_Truck.vmap"
    lines = vmap.read_text(encoding="utf-8-sig").splitlines()
    keep = [ln for ln in lines[1:] if float(ln.split(",")[1]) <= 1200]
    vmap.write_text("\n".join([lines[0]] + keep) + "\n", encoding="utf-8")
    out = {}
    cycle = vecto_dir / "cycles" / "Regional_Delivery.vdri"
    for job in (vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                tmp_path / "40t_Long_Haul_Truck.vecto"):
        with pytest.raises(SystemExit) as ei:
            main(["vecto", str(job), "--cycle", str(cycle),
                  "--declaration", str(vecto_dir / "declaration"), "--json"])
        assert ei.value.code == 0
        cap = capsys.readouterr()
        out[job.parent == tmp_path] = json.loads(cap.out), cap.err
    (base, base_err), (cut, cut_err) = out[False], out[True]
    assert base_err == "" and base["fuel_map_outside_s"] < 0.01 * base["time_s"]
    assert cut["fuel_map_outside_s"] > 0.05 * cut["time_s"]
    assert cut["fc_map_g_per_km"] < base["fc_map_g_per_km"]
    assert "hatsim: note: the engine ran outside its fuel map for" in cut_err


def test_clutch_slips_to_drive_only_at_launches(vecto_dir):
    # the clutch slips while the gearbox input is below the slip speed and the engine's own
    # speed, and locks where the input reaches the engine's. Before, an input below the slip
    # speed alone kept it "slipping", which blocked the downshift: at full loading the truck
    # crawled the last climb of Regional Delivery at 8 m/s in gear 11 for ~30 s
    from hatsim.vecto_run import run_vecto

    res = run_vecto(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                    vecto_dir / "cycles" / "Regional_Delivery.vdri", "full")[0]
    df = res.df
    driving_slip = (df["clutch"] == 1) & (df["engine_power_w"] > 20e3)
    assert driving_slip.any()                                  # launches do slip
    assert df.loc[driving_slip, "speed_mps"].max() < 3.0       # measured 2.0 m/s
    assert df.loc[driving_slip, "dt_s"].sum() < 15.0           # measured 7 s (was 40 s)


def test_cli_vecto_out_writes_the_report_as_run_does(vecto_dir, tmp_path, capsys):
    import hashlib

    job = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    args = ["vecto", str(job), "--cycle", str(vecto_dir / "cycles" / "Regional_Delivery.vdri"),
            "--loading", "reference"]
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as ei:
        main(args + ["--out", str(out), "--json"])
    assert ei.value.code == 0
    k = json.loads(capsys.readouterr().out)
    names = {p.name for p in out.iterdir()}
    assert {"timeseries.parquet", "timeseries.csv", "kpis.json", "timeseries.png",
            "report.html", "speed.png", "elevation.png", "power.png", "fuel.png",
            "axle_loads.png"} <= names
    assert "soc.png" not in names                   # a conventional truck: no battery
    assert json.loads((out / "kpis.json").read_text())["fc_map_g_per_km"] == k["fc_map_g_per_km"]
    html = (out / "report.html").read_text(encoding="utf-8")
    # the job file echoed back, its and its components' checksums, the figures embedded
    assert hashlib.sha256(job.read_bytes()).hexdigest() in html
    for f in ("40t_Long_Haul_Truck.vmap", "Regional_Delivery.vdri"):
        assert f in html
    assert "SavedInDeclMode" in html
    assert html.count("data:image/png;base64,") == 5
    # --no-figure: the time series and the KPIs only
    bare = tmp_path / "bare"
    with pytest.raises(SystemExit) as ei:
        main(args + ["--out", str(bare), "--no-figure"])
    assert ei.value.code == 0
    assert {p.name for p in bare.iterdir()} == {"timeseries.parquet", "timeseries.csv",
                                               "kpis.json"}
    assert capsys.readouterr().out.rstrip().endswith(f"wrote {bare}/")
