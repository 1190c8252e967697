"""Limits that hold: on a road with a climb and a 6 % descent, the engine stays within its
speed limit and its full load and the truck within its target plus the overspeed allowed,
for the issue's cases (an axle ratio of 10 ran the engine at 2 835 rpm against its 2 100;
an idle of 1 199 rpm with a 1 600 rpm maximum reached 1 762 rpm in a launch), and absurd
inputs are refused; and the same limits hold over a hypothesis sweep of in-range driveline
and driver parameters on grades of -6..+6 % (the sweep's residual cases included: an engine
at 1 907 rpm against 1 900, torque above the full load with an axle ratio of 2.34 and a top
gear of 0.7, overspeed with kp = ki = 1)."""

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


# ---------------------------------------------------------------- the sweep over parameters
# A hypothesis sweep over in-range driveline and driver parameters on a road of four 1.5 km
# grades of -6..+6 %: whatever they are, the engine stays within its maximum speed and its
# full load and the truck within its target plus the overspeed allowed. Deterministic
# (derandomized, no example database), so that CI sees the same examples every run.
#
# Tolerances, and why:
# - engine speed: the recorded speed is the step's mean of its start and end speeds; the
#   solve ends a step at most at the maximum speed (its full load ends there) and starts none
#   above it, so the mean is at most the maximum: 1e-6 relative for round-off (measured:
#   2e-16).
# - torque: the full load is read at the step's mean speed, which the solve predicts from the
#   acceleration it solves for (re-read until it moves by < 1e-4 of itself) and the tyres'
#   slip at its force: 0.1 % + 2 N m (measured: at most 1.40 N m over).
# - speed: the driver ends a step at most at target + overspeed; in a shift's traction
#   interruption the truck rolls and is braked only beyond 0.01 m/s above it: 0.02 m/s
#   (measured: 0.0099 m/s).

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from hatsim.physics.engine import curve_torque  # noqa: E402
from hatsim.vehicle import GENERIC_DRAG, GENERIC_FULL_LOAD  # noqa: E402

N_GEARS = 12


def stretched_truck(first, top, axle_ratio, idle, n_max, scale, payload_kg):
    """The generic truck with 12 geometric gears first..top, the given axle ratio, its engine
    curves stretched from idle to the maximum speed [rpm] and its full load scaled, and the
    trailer's payload [kg]."""
    n_of = lambda n: idle + (n - 560.0) * (n_max - idle) / (2100.0 - 560.0)  # noqa: E731
    return preset("generic_40t", driveline=dict(
        axle_ratio=axle_ratio,
        gears=[dict(ratio=float(r), efficiency=0.98) for r in np.geomspace(first, top, N_GEARS)]),
        engine=dict(idle_speed_rpm=idle, max_speed_rpm=n_max,
                    full_load=[(n_of(n), t * scale) for n, t in GENERIC_FULL_LOAD],
                    drag=[(n_of(n), t) for n, t in GENERIC_DRAG]),
        trailer=dict(mass_kg=7500.0 + payload_kg, payload_kg=payload_kg))


@st.composite
def trucks_and_drivers(draw):
    first = draw(st.floats(8.0, 20.0))
    top = draw(st.floats(0.6, 1.2))
    step = (first / top) ** (1.0 / (N_GEARS - 1))
    idle = draw(st.floats(450.0, 1000.0))
    # in range: no gear step may be wider than the engine's speed range (the truck's check)
    n_max = draw(st.floats(max(1500.0, 1.01 * step * idle), 3000.0))
    scale = draw(st.floats(0.5, 1.6))
    payload = draw(st.floats(0.0, 25400.0))
    truck = stretched_truck(first, top, draw(st.floats(1.5, 10.0)), idle, n_max, scale,
                            payload)
    drv = Driver(cruise_speed_mps=draw(st.floats(20.0, 110.0)) / 3.6,
                 kp_per_s=draw(st.floats(0.01, 20.0)),
                 ki_per_s2=draw(st.one_of(st.just(0.0), st.floats(0.001, 10.0))),
                 overspeed_mps=draw(st.floats(0.0, 10.0)))
    grades = draw(st.lists(st.floats(-0.06, 0.06), min_size=4, max_size=4))
    return truck, drv, grades


def grade_road(grades):
    s = np.array([0.0, 500.0])
    g = [0.0, 0.0]
    for k, gr in enumerate(grades):
        s = np.append(s, [501.0 + 1500.0 * k, 500.0 + 1500.0 * (k + 1)])
        g += [gr, gr]
    return Route.from_grade(s, np.array(g))


@settings(max_examples=400, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(trucks_and_drivers())
def test_limits_hold_whatever_the_parameters(case):
    truck, drv, grades = case
    # a trip that cannot be made (a heavy truck with a short first gear on a 6 % climb) may
    # end incomplete; the limits hold all the same
    res = simulate(truck, grade_road(grades), "none", drv, SimOptions())
    df = res.df
    assert len(df) > 100
    w = df["engine_speed_radps"].to_numpy()
    e = truck.engine
    assert w.max() <= e.max_speed_rpm * np.pi / 30 * (1 + 1e-6)
    fl = np.array(e.full_load, float)
    t_full = curve_torque(w, fl[:, 0] * np.pi / 30, fl[:, 1])
    assert np.all(df["engine_torque_nm"].to_numpy() <= t_full * 1.001 + 2.0)
    v_cap = df["target_speed_mps"].to_numpy() + drv.overspeed_mps
    assert np.all(df["speed_mps"].to_numpy() <= v_cap + 0.02)


def weak_truck(payload_kg):
    """The generic truck with half its full load on an engine stretched to 754-1500 rpm (its
    full load rising 2.6 N m per rpm above idle, its emergency upshift at 1 242 rpm), 12
    gears 16..1 and an axle ratio of 4: on a 5-6 % climb it crawls, shifting."""
    return stretched_truck(16.0, 1.0, 4.0, 754.0, 1500.0, 0.5, payload_kg)


CRAWL = Driver(cruise_speed_mps=20 / 3.6, kp_per_s=1.0, ki_per_s2=0.0, overspeed_mps=0.0)


def test_landings_that_slip_their_clutch_and_their_locks_stay_within_the_full_load():
    """The weak truck with a 25 t payload crawls up 6 % shifting among low gears, and its
    landings after a shift slip the clutch (the input below the slip speed). Such a step
    starts without tyre slip (the interruption) and ends with that of its force, which
    brings the input up to the engine's speed: the lock must be judged with that slip, or
    the input drags the engine up within a step solved as slipping and the flywheel's torque
    comes on top of the full load (up to 7 %). In the step where the clutch then locks, the
    wheels' spin-up to their new slip must be taken at the speed the step ends with at the
    limited force, not at the commanded one (0.8 % over the full load)."""
    truck = weak_truck(25000.0)
    df = simulate(truck, grade_road([0.0, 0.0, 0.0, 0.06]), "none", CRAWL, SimOptions()).df
    fl = np.array(truck.engine.full_load, float)
    w = df["engine_speed_radps"].to_numpy()
    t_full = curve_torque(w, fl[:, 0] * np.pi / 30, fl[:, 1])
    clutch = df["clutch"].to_numpy()
    moving = (df["speed_mps"] > 0.3).to_numpy()
    landings = moving[1:] & (clutch[1:] == 1) & (clutch[:-1] == 0)
    locks = moving[1:] & (clutch[1:] == 2) & (clutch[:-1] == 1)
    assert landings.sum() >= 3 and locks.sum() >= 3          # the cases are there
    over = df["engine_torque_nm"].to_numpy() - (t_full * 1.001 + 2.0)
    assert over.max() <= 0.0, over.max()


def test_an_emergency_upshift_does_not_land_below_idle():
    """The weak truck with a 20 t payload on 5 %: in gear 4 at 1.8 m/s its engine reaches the
    emergency upshift speed (1 242 rpm, far below its 1 500 rpm maximum), and gear 5 would
    land after the interruption's 0.5 m/s of lost speed below idle, to be shifted down at
    once, over and over (more than 600 shifts in the trip). Every upshift lands at or above
    idle, the floor below the clutch-opening speed (10 km/h), where these landings are."""
    truck = weak_truck(20120.0)
    res = simulate(truck, grade_road([0.0, 0.0, 0.0, 0.05]), "none", CRAWL, SimOptions())
    df = res.df
    assert res.kpis["completed"]
    gear = df["gear"].to_numpy()
    ratios = np.array([g.ratio for g in truck.driveline.gears])
    kr = truck.driveline.axle_ratio / truck.tyres_drive.rolling_radius_m
    # an upshift lands where the recorded gear steps up (the interruption ends within that
    # step, which ends at the speed it left; no tyre slip with the clutch open)
    ups = np.flatnonzero((gear[1:] > gear[:-1]) & (gear[:-1] > 0)) + 1
    assert ups.size >= 10                                     # the climb is there
    w_in = df["speed_mps"].to_numpy()[ups] * kr * ratios[gear[ups] - 1]
    idle = truck.engine.idle_speed_rpm * np.pi / 30
    assert w_in.min() >= idle * (1 - 1e-9), w_in.min() / idle
    # it still shifts often (6-7-8 and back: the downshift rule reads the driver's demand,
    # the landing check the full load), but not in that loop: measured 173 shifts
    assert res.kpis["gear_shifts"] < 300
