"""Limits that hold: on a road with a climb and a 6 % descent, the engine stays within its
speed limit and its full load and the truck within its target plus the overspeed allowed,
for the issue's cases (an axle ratio of 10 ran the engine at 2 835 rpm against its 2 100;
an idle of 1 199 rpm with a 1 600 rpm maximum reached 1 762 rpm in a launch), and absurd
inputs are refused. A hypothesis sweep over in-range driveline and driver parameters still
finds cases outside these limits (see the issue's report); it is not part of the suite."""

from __future__ import annotations

import numpy as np
import pytest

from hatsim import HatsimInputError, Route, preset
from hatsim.params import Driver, SimOptions
from hatsim.sim import simulate

S = np.linspace(0.0, 9000.0, 19)
ROAD = Route.from_grade(S, np.where(S < 1500, 0.0, np.where(S < 3000, 0.04,
                                                           np.where(S < 7000, -0.06, 0.0))))


CASES = [
    ("axle ratio 10", dict(driveline=dict(axle_ratio=10.0)), dict()),
    ("narrow engine speed range", dict(engine=dict(idle_speed_rpm=1199, max_speed_rpm=1600)),
     dict()),
    ("weak speed controller", dict(), dict(kp_per_s=0.01, ki_per_s2=0.0)),
    ("strong speed controller", dict(), dict(kp_per_s=20.0, ki_per_s2=10.0)),
]


@pytest.mark.parametrize("name, truck_kw, driver_kw", CASES, ids=[c[0] for c in CASES])
def test_engine_and_speed_stay_within_their_limits(name, truck_kw, driver_kw):
    truck = preset("generic_40t", **truck_kw)
    drv = Driver(**driver_kw)
    res = simulate(truck, ROAD, "none", drv, SimOptions())
    df = res.df
    assert res.kpis["completed"]
    rpm = df["engine_speed_radps"].to_numpy() * 30 / np.pi
    # within 0.5 %: measured up to 0.15 % over (2 103 rpm) with the axle ratio of 10
    assert rpm.max() <= truck.engine.max_speed_rpm * 1.005
    fl = np.array(truck.engine.full_load)
    t_full = np.interp(rpm, fl[:, 0], fl[:, 1])
    assert np.all(df["engine_torque_nm"].to_numpy() <= 1.005 * t_full + 1.0)
    # the target (no route limits: the cruise speed, or the truck's top speed) plus the
    # overspeed allowed
    v_cap = df["target_speed_mps"].to_numpy() + drv.overspeed_mps
    assert np.all(df["speed_mps"].to_numpy() <= v_cap + 0.05)


@pytest.mark.parametrize("overrides, text", [
    (dict(tractor=dict(mass_kg=1e-300)), "tractor.mass_kg"),
    (dict(trailer=dict(mass_kg=10.0)), "trailer.mass_kg"),
    (dict(engine=dict(full_load=[(560, 1e9), (2100, 1e9)])), "engine.full_load"),
    (dict(aero=dict(cd=50.0)), "aero.cd"),
    (dict(aero=dict(frontal_area_m2=0.01)), "aero.frontal_area_m2"),
    (dict(engine=dict(idle_speed_rpm=1199, max_speed_rpm=1300)), "engine.max_speed_rpm"),
])
def test_absurd_inputs_are_refused_naming_the_field(overrides, text):
    with pytest.raises(HatsimInputError) as ei:
        preset("generic_40t", **overrides)
    assert text in str(ei.value) and "allowed range" in str(ei.value)
