"""Stop-and-go: launches, short cruises at 20-50 km/h, braking to a stop or to a lower target,
on grades of -4 to +6 %, empty and full, with the VECTO truck and its driver profile.

Each trip must complete; outside launches (at 3 m/s and above) the clutch never slips in
gear 6 or higher (a top gear with a slipping clutch is how a truck crawls); and no trip takes
more than 5 % longer than its target profile allows at the acceleration limits (the driver's
.vacc limits, capped by what the truck's full load gives on the grade, from the backward
model), plus the traction interruption of every upshift the trip takes (no limit can be
reached without traction). Before the gearbox kept the clutch locked outside launches, a full
truck crawled the +6 % trips at 20 km/h in gear 10-11 (14 % over) and slipped its clutch in
gears 9-11 at 35-50 km/h.
"""

from __future__ import annotations

import numpy as np
import pytest

from hatsim.road import Route
from hatsim.sim import simulate
from hatsim.sim.backward import evaluate
from hatsim.sim.build import powertrain

GRADES = (-0.04, 0.0, 0.03, 0.06)
CRUISE_KMH = (20.0, 35.0, 50.0)
ENDS = ("stop", "lower")
LOADINGS = ("empty", "full")
LEG_M = 400.0
"""Length of each leg: launch and cruise, then the stop or the lower target."""


@pytest.fixture(scope="module")
def jobs(vecto_dir):
    from hatsim.io.vecto import load_vecto_job

    return {ld: load_vecto_job(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                               vecto_dir / "declaration", mission="RegionalDelivery",
                               loading=ld, cycle_path=vecto_dir / "cycles" / "Construction.vdri",
                               rrc_per_axle=False)
            for ld in LOADINGS}


def stop_and_go_route(grade, cruise_kmh, end):
    """Launch from a stop and cruise at ``cruise_kmh`` for a leg; then stop for 10 s and do it
    again ('stop'), or brake to half the speed for a leg ('lower'); a stop at the end."""
    s = np.arange(0.0, 2 * LEG_M + 1.0, 10.0)
    v = np.full(s.size, cruise_kmh / 3.6)
    stop = np.zeros(s.size)
    stop[0] = stop[-1] = 1.0
    i_mid = int(round(LEG_M / 10.0))
    if end == "stop":
        stop[i_mid] = 10.0
    else:
        v[i_mid:] = 0.5 * cruise_kmh / 3.6
    return Route.from_grade(s, np.full(s.size, grade), speed_limit_mps=v, stop_s=stop,
                            name=f"{end} {cruise_kmh:g} km/h {100 * grade:+g} %")


def truck_accel_limit(truck, options, grade, v_grid, a_max):
    """The highest acceleration the truck reaches at each speed on the grade: the driver's
    limit ``a_max`` where a gear's full load allows it, else the highest feasible one
    (the backward model over an acceleration grid)."""
    a = np.linspace(0.0, 1.0, 101)[None, :] * a_max[:, None]
    pt = evaluate(powertrain(truck, options), v_grid[:, None], a, grade)
    ok = pt.feasible
    return np.where(ok.any(axis=1), np.max(np.where(ok, a, 0.0), axis=1), 0.0)


def fastest_time_s(route, driver, truck, options, grade):
    """The trip's time at the acceleration limits: forward at the lower of the driver's a_max
    and the truck's, backward at the driver's a_min, never above the target, through every
    stop; plus the stops' time [s]."""
    tab = np.array(driver.accel_table)
    ds = 0.5
    s = np.arange(route.distance_m[0], route.distance_m[-1] + 1e-9, ds)
    idx = np.clip(np.searchsorted(route.distance_m, s, side="right") - 1, 0,
                  route.distance_m.size - 1)
    vt = np.minimum(route.speed_limit_mps[idx], driver.cruise_speed_mps)
    stops = np.flatnonzero(route.stop_s > 0)
    v_grid = np.linspace(0.1, 20.0, 60)
    a_drv = np.interp(v_grid, tab[:, 0], tab[:, 1])
    a_up = truck_accel_limit(truck, options, grade, v_grid, a_drv)
    v = vt.copy()
    at_stop = np.searchsorted(s, route.distance_m[stops] - 1e-9)
    v[at_stop] = 0.0
    for i in range(s.size - 1):
        a = np.interp(v[i], v_grid, a_up)
        v[i + 1] = min(v[i + 1], np.sqrt(v[i] ** 2 + 2 * a * ds))
    for i in range(s.size - 2, -1, -1):
        d = -np.interp(v[i + 1], tab[:, 0], tab[:, 2])
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * d * ds))
    vm = 0.5 * (v[1:] + v[:-1])
    t = float(np.sum(ds / np.maximum(vm, 1e-3)))
    return t + float(route.stop_s.sum())


CASES = [(g, kmh, end, ld) for g in GRADES for kmh in CRUISE_KMH for end in ENDS
         for ld in LOADINGS]


@pytest.fixture(scope="module")
def trips(jobs):
    from hatsim.vecto_run import vecto_driver, vecto_options

    out = {}
    opts = vecto_options()
    for g, kmh, end, ld in CASES:
        job = jobs[ld]
        drv = vecto_driver(job).model_copy(update={"cruise_speed_mps": 90 / 3.6})
        route = stop_and_go_route(g, kmh, end)
        res = simulate(job.truck, route, "none", drv, opts)
        out[g, kmh, end, ld] = res, route, drv, job.truck, opts
    return out


@pytest.mark.parametrize("grade", GRADES)
def test_stop_and_go_completes_without_slipping_in_high_gears(trips, grade):
    for (g, kmh, end, ld), (res, route, *_) in trips.items():
        if g != grade:
            continue
        df = res.df
        assert res.kpis["completed"], route.name
        v0 = np.concatenate([[0.0], df["speed_mps"].to_numpy()[:-1]])
        moving = (v0 >= 3.0) & (df["speed_mps"].to_numpy() >= 3.0)
        bad = moving & (df["clutch"].to_numpy() == 1) & (df["gear"].to_numpy() >= 6)
        assert not bad.any(), (
            f"{route.name}, {ld}: the clutch slips in gear {df['gear'][bad].max()} at "
            f"{df['speed_mps'][bad].min():.2f} m/s for {df['dt_s'][bad].sum():.1f} s")


@pytest.mark.parametrize("grade", GRADES)
def test_stop_and_go_takes_at_most_5pct_longer_than_the_limits_allow(trips, grade):
    for (g, kmh, end, ld), (res, route, drv, truck, opts) in trips.items():
        if g != grade:
            continue
        gears = res.df["gear"].to_numpy()
        gears = gears[gears > 0]                       # 0: neutral, in a shift or at rest
        upshifts = int(np.sum(np.diff(gears) > 0))
        t_min = (fastest_time_s(route, drv, truck, opts, g)
                 + upshifts * truck.driveline.shift_interruption_s)
        assert res.kpis["trip_time_s"] <= 1.05 * t_min, (
            f"{route.name}, {ld}: {res.kpis['trip_time_s']:.1f} s against {t_min:.1f} s "
            f"({upshifts} upshifts)")
