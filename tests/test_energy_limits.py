"""The battery's window and the DP's edge cases: the auxiliaries shed rather than drain an
empty battery, the paper's no-regeneration case gets a finite SOC correction, the DP works
from a full battery, refuses an impossible one, holds the reference pace and is the best
plug-in strategy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hatsim import HatsimInputError, Route, paper_profile, preset, simulate
from hatsim.compare import compare
from hatsim.params import Driver, EnergyOptions
from hatsim.strategies import DP, PaperStrategy
from hatsim.vehicle import with_overrides

DRV80 = Driver(cruise_speed_mps=80 / 3.6)


@pytest.fixture(scope="module")
def etrailer():
    return preset("eu-40t-etrailer")


@pytest.mark.parametrize("strategy", ["none", "rules"])
def test_auxiliaries_are_shed_at_the_bottom_of_the_window(etrailer, strategy):
    # a small pack near empty feeding 20 kW of trailer load (a reefer) through a 10 min stop
    truck = with_overrides(etrailer, {"battery": {"capacity_kwh": 20.0, "soc_initial": 0.12,
                                                  "aux_power_w": 20e3}})
    route = Route.from_grade([0.0, 1500.0, 3000.0], [0.0, 0.0, 0.0],
                             stop_s=np.array([0.0, 600.0, 0.0]))
    res = simulate(truck, route, strategy, Driver(cruise_speed_mps=60 / 3.6))
    df, b = res.df, truck.battery
    assert res.kpis["completed"]
    assert df["soc"].min() >= b.soc_min - 1e-9
    aux = df["dc_aux_power_w"].to_numpy()
    assert aux.max() <= 20e3 + 1e-9 and aux.min() >= 0.0
    assert aux.min() < 1e3                  # shed: the window was reached at the stop
    # served as far as the battery could: full while above the bottom of the window
    above = df["soc"].to_numpy() > b.soc_min + 0.005
    assert np.all(aux[above] == pytest.approx(20e3))
    # the battery's power is the motor's, the resistor's and the load served
    np.testing.assert_allclose(df["battery_power_w"], df["em_electric_power_w"]
                               + df["em_dump_power_w"] + df["dc_aux_power_w"], atol=1e-6)


def test_the_papers_dumping_case_has_a_finite_soc_correction(etrailer):
    k = simulate(etrailer, paper_profile(), PaperStrategy(regeneration=False), DRV80).kpis
    assert k["battery_net_kwh"] > 1.0
    corr = k["soc_correction_g"]
    assert math.isfinite(corr) and corr > 0.0
    # the energy drawn, made by the engine at its line's rate through the drive paths: at
    # least the engine line's rate, at most its rate through paths no worse than 50 %
    rate = corr / k["battery_net_kwh"]
    assert k["engine_line_g_per_kwh"] <= rate <= k["engine_line_g_per_kwh"] / 0.5


def test_dp_from_a_full_battery_sustains_it(etrailer):
    truck = with_overrides(etrailer, {"battery": {"soc_initial": 0.9}})
    k = simulate(truck, paper_profile(), DP(), DRV80).kpis
    assert k["completed"] and k["soc_start"] == pytest.approx(0.9)
    assert 0.89 <= k["soc_end"] <= 0.9 + 1e-6


def test_dp_that_cannot_sustain_the_charge_says_so(etrailer):
    # 50 kW of load on a pack that takes 2 kW of charge, starting empty: nothing closes
    truck = with_overrides(etrailer, {"battery": {"capacity_kwh": 20.0, "max_charge_c": 0.1,
                                                  "soc_initial": 0.1, "aux_power_w": 50e3}})
    with pytest.raises(HatsimInputError, match="strategy 'dp': no e-axle control over the "
                                               "route reaches the end SOC window") as ei:
        simulate(truck, Route.from_grade([0, 3000], [0, 0]), DP(), DRV80)
    assert ei.value.field == "strategy"
    with pytest.raises(HatsimInputError, match="grid_error = 'yes' must be True or False"):
        DP(grid_error="yes")
    with pytest.raises(HatsimInputError, match="motor_envelope = 'warm'"):
        DP(motor_envelope="warm")


def test_plug_in_dp_is_the_best_and_keeps_the_pace(etrailer, vecto_dir):
    from hatsim.io.vecto import read_vdri

    route = read_vdri(vecto_dir / "cycles" / "Regional_Delivery.vdri")
    c = compare(etrailer, route, ["ecms", "dp"], driver=DRV80,
                energy=EnergyOptions(mode="plug_in"))
    t = c.table
    assert t["completed"].all()
    assert t.loc["dp", "fuel_g_per_km"] <= t.loc["ecms", "fuel_g_per_km"]
    assert t.loc["dp", "saving_pct"] > 50.0      # a full 200 kWh over 26 km
    # planned on the baseline's speed profile: the replay holds the driver to it
    assert abs(t.loc["dp", "trip_time_vs_conventional_s"]) < 0.01 * t.loc["conventional",
                                                                         "trip_time_s"]
    assert c.results["dp"].kpis["soc_end"] >= etrailer.battery.soc_min - 1e-6
