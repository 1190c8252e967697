"""The e-trailer's energy: the honest comparison, the bookkeeping with the battery, the limits.

The comparisons settle every hybrid's battery balance (charge-sustaining: the SOC correction)
before they are compared, so "with equal final SOC" holds by construction; the DP's replay
must then burn no more than any causal strategy, within the grid error it states.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hatsim import HatsimInputError, Route, paper_profile, preset, simulate
from hatsim.compare import COLUMNS, compare
from hatsim.params import Driver, EnergyOptions
from hatsim.physics import battery as bp
from hatsim.physics import emotor
from hatsim.physics.loads import wheel_tangential_speed
from hatsim.sim.build import battery_tables, motor_tables_of
from hatsim.strategies import DP, PaperStrategy, Rules
from hatsim.strategies.builtin import conventional_truck
from hatsim.vehicle import battery_mass_kg, electrify_trailer

DRV80 = Driver(cruise_speed_mps=80 / 3.6)
HYBRIDS = ("paper", "rules", "kingpin", "ecms", "dp")


@pytest.fixture(scope="module")
def etrailer():
    return preset("eu-40t-etrailer")


def check_comparison(c):
    t = c.table
    assert list(t.columns) == list(COLUMNS)
    assert t["completed"].all()
    grid = float(t.loc["dp", "dp_grid_error_pct"])
    assert 0.0 <= grid <= 0.5
    dp_fuel = t.loc["dp", "fuel_g_per_km"]
    for name in t.index:
        # the DP's replay is the optimum, within its stated grid error
        assert dp_fuel <= t.loc[name, "fuel_g_per_km"] * (1.0 + grid / 100.0) + 1e-9, name
    for name in ("rules", "kingpin", "ecms", "dp"):
        assert t.loc[name, "fuel_g_per_km"] < t.loc["conventional", "fuel_g_per_km"], name
        assert t.loc[name, "saving_pct"] > 0.0
    assert t.loc["conventional", "saving_pct"] == 0.0
    # the DP ends where it started (charge-sustaining), the others close to it
    assert abs(t.loc["dp", "soc_end"] - t.loc["dp", "soc_start"]) < 0.005
    for name in HYBRIDS:
        assert abs(t.loc[name, "soc_end"] - t.loc[name, "soc_start"]) < 0.03, name
    # no strategy saves fuel by arriving much later
    assert (t["trip_time_vs_conventional_s"] < 0.01 * t.loc["conventional", "trip_time_s"]).all()


@pytest.fixture(scope="module")
def paper_comparison(etrailer):
    return compare(etrailer, paper_profile(), driver=DRV80)


def test_the_comparison_on_the_papers_road(paper_comparison):
    check_comparison(paper_comparison)


def test_the_comparison_on_regional_delivery(etrailer, vecto_dir):
    from hatsim.io.vecto import read_vdri

    c = compare(etrailer, read_vdri(vecto_dir / "cycles" / "Regional_Delivery.vdri"),
                driver=DRV80)
    check_comparison(c)
    # braking to the stops regenerates: most of the conventional truck's brake energy stays
    t = c.table
    assert t.loc["rules", "e_brake_kwh"] < 0.2 * t.loc["conventional", "e_brake_kwh"]


def test_the_json_of_a_comparison_has_the_figures_asked_for(paper_comparison):
    d = paper_comparison.to_dict()
    need = {"fuel_g_per_km", "fuel_l_per_100km", "co2_g_per_km", "saving_pct", "soc_start",
            "soc_end", "soc_correction_g", "trip_time_s", "e_brake_kwh", "em_energy_out_kwh",
            "em_energy_in_kwh", "battery_loss_kwh", "grid_energy_kwh"}
    assert set(d) == {"conventional", *HYBRIDS}
    for name, row in d.items():
        assert need <= set(row), name
        json.dumps(row)                                 # plain JSON
    assert d["conventional"]["soc_start"] is None       # no battery
    assert 0 < d["rules"]["soc_start"] < 1


def test_energy_bookkeeping_closes_with_the_battery(etrailer, paper_comparison):
    for name, res in paper_comparison.results.items():
        df = res.df
        assert abs(res.kpis["energy_balance_residual"]) < 1e-9, name
        if name == "conventional":
            continue
        dt = df["dt_s"].to_numpy()
        # the store gives its terminals their power and the ohmic loss; the terminals feed
        # the motor, the braking resistor and the DC load; the motor's losses close the rest
        np.testing.assert_allclose(df["battery_chemical_power_w"],
                                   df["battery_power_w"] + df["battery_loss_w"], atol=1e-6)
        np.testing.assert_allclose(df["battery_power_w"],
                                   df["em_electric_power_w"] + df["em_dump_power_w"]
                                   + df["dc_aux_power_w"], atol=1e-6)
        np.testing.assert_allclose(df["em_electric_power_w"] - df["em_power_w"],
                                   df["em_loss_w"], atol=1e-6)
        # the chemical energy drawn is the stored energy lost, to the explicit step's O(dt)
        tb = battery_tables(etrailer.battery)
        drawn = float(np.sum(df["battery_chemical_power_w"].to_numpy() * dt))
        lost = float(bp.stored_energy_j(tb, res.kpis["soc_start"])
                     - bp.stored_energy_j(tb, res.kpis["soc_end"]))
        moved = float(np.sum(np.abs(df["battery_chemical_power_w"].to_numpy()) * dt))
        assert abs(drawn - lost) <= 2e-3 * moved + 1.0, name


@pytest.mark.parametrize("strategy, truck_kw, road", [
    ("rules", {}, "hills"),
    ("ecms", {}, "hills"),
    ("kingpin", {"tyres_trailer": {"mu_peak": 0.2}}, "hills"),
    ("paper", {"battery": {"capacity_kwh": 20.0, "max_charge_c": 0.5}}, "hills"),
    (PaperStrategy(assist_acceleration=True),
     {"eaxle": {"motor": {"peak_duration_s": 5.0}}}, "stops"),
    ("rules", {"battery": {"chemistry": "lfp", "soc_initial": 0.15}}, "stops"),
    (PaperStrategy(assist_acceleration=True),
     {"eaxle": {"motor": {"peak_duration_s": 5.0}}}, "stops-2s"),
])
def test_limits_hold(etrailer, strategy, truck_kw, road):
    from hatsim.vehicle import with_overrides

    truck = with_overrides(etrailer, truck_kw) if truck_kw else etrailer
    if road == "hills":
        route = paper_profile(grade_limit=0.06)
    else:
        s = np.arange(0.0, 8001.0, 250.0)
        stop = np.where((s % 1000 == 0) & (s > 0) & (s < 8000), 15.0, 0.0)
        route = Route.from_grade(s, 0.02 * np.sin(s / 900.0), stop_s=stop, name="stops")
    options = {"dt_max_s": 2.0, "ds_max_m": 20.0} if road.endswith("-2s") else None
    res = simulate(truck, route, strategy, Driver(cruise_speed_mps=70 / 3.6), options)
    df = res.df
    assert res.kpis["completed"]
    b = truck.battery
    tb = battery_tables(b)
    soc = df["soc"].to_numpy()
    assert soc.min() >= b.soc_min - 1e-9 and soc.max() <= b.soc_max + 1e-9
    soc_before = np.concatenate([[res.kpis["soc_start"]], soc[:-1]])
    dt = df["dt_s"].to_numpy()
    p_term = df["battery_power_w"].to_numpy()
    current = df["battery_current_a"].to_numpy()
    sc = tb.scalars
    assert np.all(current <= sc[bp.S_I_DIS_MAX_A] * (1 + 1e-6) + 1e-6)
    assert np.all(-current <= sc[bp.S_I_CHG_MAX_A] * (1 + 1e-6) + 1e-6)
    for k in np.flatnonzero(np.abs(p_term) > 1.0):
        p_dis, p_chg = bp.power_limits(tb, soc_before[k], dt[k])
        assert -p_chg * (1 + 1e-3) - 1.0 <= p_term[k] <= p_dis * (1 + 1e-3) + 1.0, k
    # the motor within its envelope, hot or cool, and never far beyond its temperature limit
    mt = motor_tables_of(truck.eaxle.motor)
    ea = truck.eaxle
    v = df["speed_mps"].to_numpy()
    v_mean = (v + np.concatenate([[0.0], v[:-1]])) / 2
    # the rotor turns with the driven wheel, which slips against the road (the step's mean)
    e3 = df["slip_trailer"].to_numpy()
    e3_mean = (e3 + np.concatenate([[0.0], e3[:-1]])) / 2
    w = (wheel_tangential_speed(v_mean, e3_mean)
         / truck.tyres_trailer.rolling_radius_m * ea.reduction_ratio)
    t_m = df["em_torque_nm"].to_numpy()
    t_cap = np.array([max(emotor.torque_limits(mt, x, 0.0)) for x in w])
    assert np.all(np.abs(t_m) <= t_cap * 1.02 + 1.0)
    assert np.all(np.abs(df["em_power_w"]) <= mt.ratings[emotor.R_PEAK_POWER_W] * 1.02)
    assert df["em_thermal_state"].max() <= 1.0 + 1e-9
    # the driven axle's adhesion (its share of the trailer group's load)
    share = truck.trailer.driven_axles / truck.trailer.axles
    adh = truck.tyres_trailer.mu_peak * df["n3_n"].to_numpy() * share
    assert np.all(np.abs(df["trailer_force_n"].to_numpy()) <= adh * 1.001 + 1.0)


def test_the_conventional_baseline_strips_the_eaxle_and_the_battery(etrailer):
    conv = conventional_truck(etrailer)
    removed = etrailer.eaxle.mass_kg + battery_mass_kg(etrailer.battery)
    assert conv.mass_kg == pytest.approx(etrailer.mass_kg - removed)
    assert conv.trailer.payload_kg == etrailer.trailer.payload_kg
    assert not conv.eaxle.enabled and conv.battery is None
    assert conv.wheel_reduced_mass_kg < etrailer.wheel_reduced_mass_kg     # no rotor
    # the preset: 40 t gross, the added 1.7 t from the payload
    assert etrailer.mass_kg == pytest.approx(40000.0)
    assert etrailer.trailer.payload_kg == pytest.approx(25400.0 - removed)
    assert removed == pytest.approx(400.0 + 200 * 6.5)
    with pytest.raises(HatsimInputError, match="more than the trailer's payload"):
        electrify_trailer(preset("generic_40t", trailer=dict(payload_kg=500.0)))


def test_blended_braking_and_the_papers_own_case(etrailer):
    s = np.array([0.0, 1500.0, 1600.0, 3000.0])
    route = Route.from_grade(s, np.zeros(4), stop_s=np.array([0.0, 0.0, 10.0, 0.0]))
    drv = Driver(cruise_speed_mps=60 / 3.6)
    none = simulate(etrailer, route, "none", drv).kpis
    rules = simulate(etrailer, route, Rules(), drv).kpis
    # braking for the stop regenerates first: most of the brake energy goes to the battery
    assert rules["brake_energy_kwh"] < 0.3 * none["brake_energy_kwh"]
    assert rules["em_energy_in_kwh"] > 0.5 * none["brake_energy_kwh"]
    # the paper's case: the motor brakes on the downhill, nothing stored (a braking resistor)
    hill = paper_profile()
    store = simulate(etrailer, hill, PaperStrategy(), DRV80).kpis
    dump = simulate(etrailer, hill, PaperStrategy(regeneration=False), DRV80).kpis
    assert dump["em_dump_kwh"] > 4.0 and store["em_dump_kwh"] == 0.0
    assert dump["soc_end"] < store["soc_end"] - 0.01


def test_plug_in_mode_starts_full_and_reports_the_grid(etrailer):
    res = simulate(etrailer, paper_profile(), Rules(assist_above=0.2), DRV80,
                   energy=EnergyOptions(mode="plug_in"))
    k = res.kpis
    assert k["soc_start"] == etrailer.battery.soc_max
    assert k["energy_mode"] == "plug_in" and k["soc_correction_g"] == 0.0
    used = k["battery_net_kwh"]
    assert used > 1.0
    eta = EnergyOptions().charger_efficiency * k["battery_charging_efficiency"]
    assert k["grid_energy_kwh"] == pytest.approx(used / eta)
    assert k["grid_co2_kg"] == pytest.approx(k["grid_energy_kwh"] * 0.214)
    assert 0.9 < k["battery_charging_efficiency"] < 1.0


def test_the_soc_correction_charges_a_deficit_more_than_it_credits_a_surplus(etrailer):
    deplete = simulate(etrailer, paper_profile(), Rules(assist_above=0.1, charge_power_kw=0.0),
                       DRV80).kpis
    assert deplete["battery_net_kwh"] > 0 and deplete["soc_correction_g"] > 0
    charge = simulate(etrailer, paper_profile(), Rules(assist_above=1.0, charge_power_kw=60.0,
                                                       soc_band=0.0), DRV80).kpis
    assert charge["battery_net_kwh"] < 0 and charge["soc_correction_g"] < 0
    per_kwh_cost = deplete["soc_correction_g"] / deplete["battery_net_kwh"]
    per_kwh_credit = charge["soc_correction_g"] / charge["battery_net_kwh"]
    assert per_kwh_credit < per_kwh_cost
    # the deficit's rate is the engine line through the two paths' efficiencies
    k = deplete
    assert per_kwh_cost == pytest.approx(k["engine_line_g_per_kwh"]
                                         / (k["drivetrain_efficiency"] * k["regen_efficiency"]))


def test_dp_needs_a_battery():
    with pytest.raises(HatsimInputError, match="needs a battery"):
        simulate(preset("generic_40t"), paper_profile(), DP(), DRV80)


def test_cli_compare(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(textwrap.dedent("""
        name = "e-trailer on the paper's road"
        [truck]
        preset = "eu-40t-etrailer"
        [route]
        kind = "paper"
        [driver]
        cruise_speed_kmh = 80
        [strategy]
        name = "rules"
        assist_above = 0.5
    """))
    run = [sys.executable, "-m", "hatsim.cli", "compare", str(f), "--strategies",
           "conventional,rules,ecms", "--json", "--out", str(tmp_path / "out")]
    r = subprocess.run(run, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert set(d) == {"conventional", "rules", "ecms"}
    assert d["rules"]["saving_pct"] > 0
    for name in ("compare.csv", "compare.json", "compare.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0, name
    bad = subprocess.run(run[:6] + ["conventional,nope"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown strategy 'nope'" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_the_etrailer_example_runs_and_its_summary_gives_the_soc(tmp_path, capsys):
    from pathlib import Path

    from hatsim.cli import main

    example = Path(__file__).resolve().parents[1] / "examples" / "etrailer_paper_hill.toml"
    with pytest.raises(SystemExit) as ei:
        main(["run", str(example), "--out", str(tmp_path / "run")])
    assert ei.value.code == 0
    line = capsys.readouterr().out.strip()
    assert "SOC 0.500 -> " in line and "L/100km corrected to the start SOC" in line
    k = json.loads((tmp_path / "run" / "kpis.json").read_text())
    assert k["strategy"] == "ecms" and k["energy_mode"] == "charge_sustaining"
    assert k["fuel_corrected_l_per_100km"] > k["fuel_l_per_100km"] or k["soc_end"] >= 0.5
