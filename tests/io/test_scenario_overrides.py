"""A scenario's [truck] overrides validate only the parts they name, with the same truck and
the same errors as hatsim.vehicle.with_overrides, and a cache that tells values apart."""

from __future__ import annotations

import pytest

from hatsim.errors import HatsimInputError
from hatsim.io.scenario import scenario_from_data, truck_with_overrides
from hatsim.vehicle import PRESETS, preset, with_overrides

CASES = [
    {"battery": {"capacity_kwh": 300}},
    {"battery": {"capacity_kwh": 300, "chemistry": "lfp"},
     "eaxle": {"motor": {"continuous_power_w": 150e3}}},
    {"eaxle": {"motor": {"peak_power_w": 300e3, "continuous_power_w": 350e3}}},
    {"battery": {"capacity_kwh": 0.5}},
    {"battery": {"capacity_kwh": "x"}},
    {"battery": {"soc_initial": 0.95}},
    {"battery": {"foo": 1}},
    {"foo": {"bar": 1}},
    {"name": "x", "gravity_mps2": 9.7},
    {"gravity_mps2": 11},
    {"trailer": {"mass_kg": 20000, "payload_kg": 12000}},
    {"trailer": {"payload_kg": 1e9}},
    {"eaxle": {"enabled": 1}},
    {"eaxle": {"enabled": False}},
    {"engine": {"max_speed_rpm": 1100}},          # a gear step the engine's speeds miss
    {"engine": {"idle_speed_rpm": 700}},
    {"driveline": {"gears": [{"ratio": 3.0}, {"ratio": 1.0}]}},
    {"driveline": {"gears": [{"ratio": 1.0}, {"ratio": 3.0}]}},
    {"battery": 5},
    {"battery": {}},
    {"tyres_drive": {"rr_a": 0.006}, "aero": {"cd": 0.5}},
    {"rotating_mass_kg": 100},
]


def _outcome(fn):
    try:
        t = fn()
    except HatsimInputError as exc:
        return None, (str(exc), exc.field, exc.source)
    return t, None


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_same_truck_and_same_errors_as_with_overrides(name):
    base = preset(name)
    cache: dict = {}
    for overrides in CASES * 2:                   # the second time from the cache
        want, want_err = _outcome(lambda: with_overrides(base, overrides, source="s.toml",
                                                         prefix="truck"))
        got, got_err = _outcome(lambda: truck_with_overrides(
            base, overrides, "s.toml", cache=cache, cache_key=("preset", name)))
        assert got_err == want_err, overrides
        assert got == want, overrides
        if want is not None:
            assert got.model_dump() == want.model_dump()


def test_the_cache_tells_values_of_other_types_apart():
    base = preset("eu-40t-etrailer")
    cache: dict = {}
    key = ("preset", "eu-40t-etrailer")
    ok = truck_with_overrides(base, {"eaxle": {"enabled": True}}, "s", cache=cache,
                              cache_key=key)
    assert ok.eaxle.enabled is True
    # 1 == True in Python; a strict bool refuses 1: no cached part may answer for it
    with pytest.raises(HatsimInputError, match="truck.eaxle.enabled = 1"):
        truck_with_overrides(base, {"eaxle": {"enabled": 1}}, "s", cache=cache, cache_key=key)
    a = truck_with_overrides(base, {"battery": {"capacity_kwh": 300}}, "s", cache=cache,
                             cache_key=key)
    b = truck_with_overrides(base, {"battery": {"capacity_kwh": 300.5}}, "s", cache=cache,
                             cache_key=key)
    assert (a.battery.capacity_kwh, b.battery.capacity_kwh) == (300, 300.5)


def test_scenarios_sharing_a_cache_get_their_own_trucks(tmp_path):
    cache: dict = {}
    trucks = []
    for kwh, motor in ((100, 150e3), (300, 150e3), (100, 250e3), (100, 150e3)):
        data = {"truck": {"preset": "eu-40t-etrailer", "battery": {"capacity_kwh": kwh},
                          "eaxle": {"motor": {"continuous_power_w": motor}}}}
        sc = scenario_from_data(data, tmp_path, "s", cache=cache)
        alone = scenario_from_data(data, tmp_path, "s")
        assert sc.truck == alone.truck
        trucks.append(sc.truck)
    assert trucks[0] == trucks[3] and trucks[0] != trucks[1] and trucks[0] != trucks[2]
    assert trucks[1].eaxle == trucks[0].eaxle and trucks[1].battery != trucks[0].battery
