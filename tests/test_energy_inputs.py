"""Bad input to the e-trailer's models and the energy options: a HatsimInputError naming the
field, the value and the allowed range, at the model or set-up, never later or silently."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from hatsim import HatsimInputError, Route, preset
from hatsim.cli import main
from hatsim.compare import _strategy_list, compare
from hatsim.params import EnergyOptions, check_energy_mode
from hatsim.physics import emotor
from hatsim.strategies import Rules, SetupContext
from hatsim.vehicle import (Battery, EAxle, Motor, Truck, build, electrify_trailer,
                            motor_ratings, with_overrides)


@pytest.fixture(scope="module")
def etrailer() -> Truck:
    return preset("eu-40t-etrailer")


@pytest.fixture(scope="module")
def plain() -> Truck:
    return preset("generic_40t")


SHORT = Route.from_grade([0, 2000], [0, 0])


def grid_map(torques=(200.0, 600.0, 1000.0), speeds=(1000.0, 3000.0, 6000.0), eta=0.92):
    return [(t, n, eta) for t in torques for n in speeds]


# ---- 1. electrify_trailer's arguments ------------------------------------------------------

@pytest.mark.parametrize("kwargs, field, text", [
    (dict(battery=5), "battery", "battery = 5: allowed a hatsim.vehicle.Battery, a dict"),
    (dict(eaxle="x"), "eaxle", "eaxle = 'x': allowed a hatsim.vehicle.EAxle, a dict"),
    (dict(battery=[1, 2]), "battery", r"battery = \[1, 2\]"),
    (dict(keep_gross_mass="yes"), "keep_gross_mass", "keep_gross_mass = 'yes'"),
])
def test_electrify_trailer_refuses_wrong_argument_types(plain, kwargs, field, text):
    with pytest.raises(HatsimInputError, match=text) as ei:
        electrify_trailer(plain, **kwargs)
    assert ei.value.field == field
    assert str(ei.value).startswith("electrify_trailer: ")


def test_electrify_trailer_refuses_a_truck_that_is_not_one():
    with pytest.raises(HatsimInputError, match="truck must be a hatsim Truck.*not NoneType") \
            as ei:
        electrify_trailer(None)
    assert ei.value.field == "truck"


def test_electrify_trailer_takes_models_dicts_and_none(plain):
    t1 = electrify_trailer(plain, eaxle=EAxle(mass_kg=300.0), battery={"capacity_kwh": 150.0})
    assert t1.eaxle.mass_kg == 300.0 and t1.battery.capacity_kwh == 150.0
    t2 = electrify_trailer(plain, battery=Battery(capacity_kwh=100.0))
    assert t2.battery.capacity_kwh == 100.0 and t2.eaxle.enabled


# ---- 2. motor ratings and efficiency map -----------------------------------------------------

def test_motor_peak_below_default_continuous_names_both_fields(plain):
    with pytest.raises(HatsimInputError) as ei:
        electrify_trailer(plain, eaxle={"motor": {"peak_power_w": 100e3}})
    msg = str(ei.value)
    assert "eaxle.motor.peak_power_w = 100000.0" in msg
    assert "continuous_power_w = 210000 W (not given: the default motor's)" in msg
    assert "cont_power_w" not in msg.replace("continuous_power_w", "")


def test_motor_continuous_above_default_peak():
    with pytest.raises(HatsimInputError,
                       match=r"motor\.continuous_power_w = 400000\.0: above peak_power_w = "
                             r"350000 W .*allowed \(1000, 350000\] W"):
        build(Motor, {"continuous_power_w": 400e3}, prefix="motor")


@pytest.mark.parametrize("data, text", [
    ({"peak_torque_nm": 500.0}, r"motor\.peak_torque_nm = 500\.0: below continuous_torque_nm "
                                r"= 810 N m"),
    ({"continuous_torque_nm": 2000.0}, r"motor\.continuous_torque_nm = 2000\.0: above "
                                       r"peak_torque_nm = 1350 N m .*allowed \[1, 1350\]"),
    ({"peak_torque_nm": 900.0, "continuous_torque_nm": 1000.0},
     r"motor\.continuous_torque_nm = 1000\.0: above peak_torque_nm = 900 N m: allowed "
     r"\[1, 900\] N m"),
])
def test_motor_torque_pair(data, text):
    with pytest.raises(HatsimInputError, match=text):
        build(Motor, data, prefix="motor")


def test_motor_peak_equal_to_continuous_is_refused_at_the_model():
    with pytest.raises(HatsimInputError, match="peak rating .*loses no more than the "
                                               "continuous one"):
        build(Motor, {"peak_torque_nm": 810.0, "peak_power_w": 210e3}, prefix="motor")


def test_motor_loss_coefficients_without_torque_losses():
    with pytest.raises(HatsimInputError,
                       match=r"motor\.loss_coefficients = \(0\.0, 0\.0, 0\.0, 1\.0, 1\.0\): "
                             r"k0 \+ k1 \+ k2 = 0"):
        build(Motor, {"loss_coefficients": (0, 0, 0, 1, 1)}, prefix="motor")


def test_direct_motor_construction_stays_a_pydantic_error_naming_the_field():
    # as for Driver, SimOptions and Truck: build() / the readers turn it into HatsimInputError
    with pytest.raises(ValidationError) as ei:
        Motor(peak_power_w=100e3)
    assert ei.value.errors()[0]["loc"] == ("peak_power_w",)


def test_motor_ratings_resolve_defaults_as_the_simulation_does():
    from hatsim.sim.build import motor_tables_of

    for m in (Motor(), Motor(peak_power_w=300e3), Motor(continuous_torque_nm=600.0),
              Motor(peak_torque_nm=1000.0, continuous_torque_nm=700.0)):
        r = motor_ratings(m)
        rt = motor_tables_of(m).ratings     # what simulate builds: must not raise
        assert rt[emotor.R_PEAK_POWER_W] == r["peak_power_w"]
        assert rt[emotor.R_CONT_POWER_W] == r["continuous_power_w"]
        assert rt[emotor.R_PEAK_TORQUE_NM] == r["peak_torque_nm"]
        assert rt[emotor.R_CONT_TORQUE_NM] == r["continuous_torque_nm"]
    assert motor_ratings(Motor())["continuous_power_w"] == emotor.DEFAULT_CONT_POWER_W


def test_efficiency_map_of_identical_points_is_refused(plain):
    with pytest.raises(HatsimInputError, match="efficiency_map is degenerate: its 8 points lie "
                                               r"at 1 distinct .*1 torque\(s\) and 1 speed"):
        electrify_trailer(plain, eaxle={"motor": {"efficiency_map": [(100, 1000, 0.9)] * 8}})


def test_efficiency_map_at_one_speed_is_refused():
    pts = [(t, 3000.0, 0.92) for t in (200, 400, 600, 800, 1000, 1200, 1300, 1350)]
    with pytest.raises(HatsimInputError, match=r"8 torque\(s\) and 1 speed\(s\), which "
                                               "determine only 3 of the loss model's 5"):
        build(Motor, {"efficiency_map": pts}, prefix="motor")


def test_efficiency_map_point_without_power_is_refused():
    pts = grid_map()
    pts[4] = (0.0, 3000.0, 0.9)
    with pytest.raises(HatsimInputError,
                       match=r"motor\.efficiency_map\.4 = \(0\.0, 3000\.0, 0\.9\): point 4 "
                             r"\(torque_nm = 0, speed_rpm = 3000\) has no mechanical power"):
        build(Motor, {"efficiency_map": pts}, prefix="motor")


def test_a_spread_efficiency_map_is_accepted_and_fits():
    from hatsim.sim.build import motor_tables_of

    m = build(Motor, {"efficiency_map": grid_map()})
    assert motor_tables_of(m).loss.shape == (emotor.N_LOSS,)


# ---- 3. direct construction and the boundaries ----------------------------------------------

@pytest.mark.parametrize("model, data, text", [
    (Battery, {"capacity_kwh": 0}, r"battery\.capacity_kwh = 0: outside the allowed range"),
    (Motor, {"peak_power_w": -1}, r"motor\.peak_power_w = -1: outside the allowed range"),
    (EAxle, {"max_power_w": -1}, r"eaxle\.max_power_w = -1: outside the allowed range"),
    (EnergyOptions, {"mode": "x"}, r"energy\.mode = 'x'"),
])
def test_building_through_the_boundary_gives_one_line(model, data, text):
    prefix = model.__name__.lower().replace("energyoptions", "energy")
    with pytest.raises(HatsimInputError, match=text) as ei:
        build(model, data, prefix=prefix)
    assert "\n" not in str(ei.value)


def test_compare_turns_a_bad_energy_dict_into_an_input_error(etrailer):
    with pytest.raises(HatsimInputError, match=r"energy: mode = 'x'") as ei:
        compare(etrailer, SHORT, ["rules"], energy={"mode": "x"})
    assert "\n" not in str(ei.value)


# ---- 4. a pack smaller than one string ------------------------------------------------------

def test_small_pack_names_the_field_path_and_value(plain):
    with pytest.raises(HatsimInputError) as ei:
        electrify_trailer(plain, battery={"capacity_kwh": 1.0})
    msg = str(ei.value)
    assert "battery.capacity_kwh = 1.0: less than half a string of 193 NMC cells" in msg
    assert "nominal_voltage_v = 700 V" in msg and "allowed >= 1.751 kWh" in msg
    assert "battery pack (NMC)" not in msg


def test_small_pack_in_an_override_names_its_location(etrailer):
    with pytest.raises(HatsimInputError, match=r"scn\.toml: truck\.battery\.capacity_kwh = "
                                               r"1\.0: less than half a string"):
        with_overrides(etrailer, {"battery": {"capacity_kwh": 1.0}}, source="scn.toml",
                       prefix="truck")


def test_a_small_pack_at_a_low_voltage_is_fine():
    from hatsim.sim.build import battery_tables

    b = Battery(capacity_kwh=1.0, nominal_voltage_v=200.0)
    assert battery_tables(b).scalars.size > 0


# ---- 6. SOC thresholds within the battery's window ------------------------------------------

def setup_ctx(truck, soc_target=0.5):
    return SetupContext(truck=truck, route=SHORT, driver=None, options=None, params=None,
                        tables=None, soc_target=soc_target)


@pytest.mark.parametrize("soc_low", [0.95, 0.05])
def test_rules_soc_low_outside_the_window(etrailer, soc_low):
    with pytest.raises(HatsimInputError, match=rf"soc_low = {soc_low} is outside the "
                                               r"battery's SOC window .*allowed \[0\.1, "
                                               r"0\.9\]") as ei:
        Rules(soc_low=soc_low).setup(setup_ctx(etrailer))
    assert ei.value.field == "soc_low"


def test_rules_soc_low_within_the_window(etrailer, plain):
    for soc_low in (None, 0.1, 0.3, 0.9):
        Rules(soc_low=soc_low).setup(setup_ctx(etrailer))
    Rules(soc_low=0.05).setup(setup_ctx(plain, soc_target=0.0))   # no battery: [0, 1]


# ---- 7. plug-in mode needs a battery --------------------------------------------------------

def test_plug_in_without_battery_is_refused(plain, etrailer):
    with pytest.raises(HatsimInputError, match="plug-in mode needs a battery") as ei:
        compare(plain, SHORT, ["rules"], energy={"mode": "plug_in"})
    assert ei.value.field == "energy.mode"
    with pytest.raises(HatsimInputError, match="plug-in mode needs a battery"):
        check_energy_mode(plain, EnergyOptions(mode="plug_in"))
    check_energy_mode(plain, EnergyOptions())
    check_energy_mode(etrailer, EnergyOptions(mode="plug_in"))


# ---- 8. compare's strategies as one string ---------------------------------------------------

def test_strategy_list_takes_a_name_or_comma_separated_names():
    assert _strategy_list("rules") == ["rules"]
    assert _strategy_list(" paper, rules ,") == ["paper", "rules"]
    assert _strategy_list(("paper", "rules")) == ["paper", "rules"]
    r = Rules()
    assert _strategy_list(r) == [r]
    for bad in ("", " , "):
        with pytest.raises(HatsimInputError, match="give at least one strategy name"):
            _strategy_list(bad)
    with pytest.raises(HatsimInputError, match="strategies = 5: allowed a list"):
        _strategy_list(5)


def test_compare_reads_a_string_as_names_not_letters(etrailer):
    with pytest.raises(HatsimInputError, match="unknown strategy 'bogus'"):
        compare(etrailer, SHORT, "rules, bogus")


def test_compare_runs_a_single_strategy_name(etrailer):
    c = compare(etrailer, SHORT, "rules")
    assert list(c.table.index) == ["conventional", "rules"]


# ---- the CLI: one stderr line, exit 2 ---------------------------------------------------------

@pytest.mark.parametrize("content, text", [
    ("[truck]\npreset = 'generic_40t'\n[energy]\nmode = 'plug_in'\n",
     "plug-in mode needs a battery"),
    ("[truck]\npreset = 'eu-40t-etrailer'\nbattery = { capacity_kwh = 1.0 }\n",
     "truck.battery.capacity_kwh = 1.0: less than half a string"),
    ("[truck]\npreset = 'eu-40t-etrailer'\neaxle = { motor = { peak_power_w = 100000 } }\n",
     "truck.eaxle.motor.peak_power_w = 100000.0: below continuous_power_w = 210000 W"),
])
def test_cli_compare_bad_energy_input_exits_2_with_one_line(tmp_path, capsys, content, text):
    scn = tmp_path / "scn.toml"
    scn.write_text(content)
    with pytest.raises(SystemExit) as ei:
        main(["compare", str(scn), "--strategies", "rules"])
    assert ei.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hatsim: error: ") and text in err[0]
