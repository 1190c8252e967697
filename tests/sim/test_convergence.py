"""Fuel and trip time do not depend on the step settings: a grid of ``ds_max_m`` x
``dt_max_s`` against a fine reference step (0.25 m, 0.05 s, fixed steps), on Regional
Delivery (VECTO truck, ``vecto`` profile) and the paper's road (generic 40 t, default
driver), with adaptive steps (the default) and fixed ones. The tables in docs/simulation.md
come from scripts/convergence.py.

Measured (docs/simulation.md): every setting within 0.2 % (the largest -0.20 % FC, Regional
Delivery at 10 m, 2 s, adaptive); the default within 0.1 % (Regional Delivery +0.08 % FC,
+0.05 % time; the paper's road +0.01 % / -0.00 %); fixed steps at the default +0.14 % /
+0.08 % and +0.01 % / -0.01 %. The bounds are the issue's (0.5 %, 0.1 %): neighbouring
settings differ by up to 0.3 % where a gear choice on a knife's edge falls the other way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hatsim.sim.convergence import paper_road_trip, regional_delivery_trip, step_convergence

DS_M = (0.5, 2.0, 5.0, 20.0)
DT_S = (0.1, 0.5, 2.0)
DEFAULT = (2.0, 0.5)


@pytest.fixture(scope="module")
def grids(vecto_dir):
    rd, paper = regional_delivery_trip(vecto_dir), paper_road_trip()
    return {(trip, adaptive): step_convergence(run, DS_M, DT_S, adaptive=adaptive)
            for trip, run in (("rd", rd), ("paper", paper)) for adaptive in (True, False)}


@pytest.mark.parametrize("adaptive", [True, False], ids=["adaptive", "fixed"])
@pytest.mark.parametrize("trip", ["rd", "paper"])
def test_every_step_setting_within_half_a_percent(grids, trip, adaptive):
    for ds in DS_M:
        for dt in DT_S:
            f, t = grids[trip, adaptive][ds, dt]
            assert abs(f) <= 0.005 and abs(t) <= 0.005, (trip, ds, dt, f, t)


@pytest.mark.parametrize("trip", ["rd", "paper"])
def test_the_default_step_within_a_tenth_of_a_percent(grids, trip):
    # the default options: adaptive steps (long ones where nothing changes, 0.1 s in a
    # launch, 2 m / 0.5 s elsewhere). Measured: Regional Delivery +0.08 % FC, +0.05 % time;
    # the paper's road +0.01 % / -0.00 %
    f, t = grids[trip, True][DEFAULT]
    assert abs(f) <= 0.001 and abs(t) <= 0.001, (trip, f, t)


@pytest.mark.parametrize("trip", ["rd", "paper"])
def test_fixed_default_step_close_to_the_fine_reference(grids, trip):
    # every step 2 m / 0.5 s (adaptive_steps=False): within 0.3 %. Measured: Regional
    # Delivery +0.14 % FC, +0.08 % time; the paper's road +0.01 % / -0.01 %
    f, t = grids[trip, False][DEFAULT]
    assert abs(f) <= 0.003 and abs(t) <= 0.003, (trip, f, t)


@pytest.mark.parametrize("adaptive", [True, False], ids=["adaptive", "fixed"])
def test_a_step_spanning_several_samples_still_serves_every_stop(vecto_dir, adaptive):
    # Regional Delivery is sampled every metre; at (2 m, 1 s) and (10 m, 2 s) steps span
    # several samples near its stops. Every stop is served for its time
    from hatsim.vecto_run import run_vecto

    for ds, dt in ((2.0, 1.0), (5.0, 1.0), (10.0, 2.0)):
        res, _, job = run_vecto(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                                vecto_dir / "cycles" / "Regional_Delivery.vdri", "reference",
                                ds_max_m=ds, dt_max_s=dt, adaptive_steps=adaptive)
        df = res.df
        stood = df["dt_s"][df["driver_mode"] == 0].sum()
        assert stood == pytest.approx(job.route.stop_s.sum(), abs=1e-6), (ds, dt)


def test_adaptive_steps_take_fewer_steps_and_keep_the_books():
    # the paper's road: most of it a cruise at the target, each of its long steps a closed
    # energy balance as any step's; the trip the same length and completed
    from hatsim.params import SimOptions
    from hatsim.road import paper_profile
    from hatsim.sim.run import simulate
    from hatsim.vehicle import preset

    truck, road = preset("generic_40t"), paper_profile()
    fixed = simulate(truck, road, "none", None, SimOptions(adaptive_steps=False))
    res = simulate(truck, road, "none", None, SimOptions())          # adaptive steps
    k, k0 = res.kpis, fixed.kpis
    assert k["completed"] and k0["completed"]
    assert k["steps"] < 0.85 * k0["steps"]        # measured 3,321 against 6,157
    assert abs(k["energy_balance_residual"]) < 1e-9
    df = res.df
    assert df["dt_s"].max() == pytest.approx(2.0)          # dt_cruise_max_s
    assert df["distance_m"].iloc[-1] == pytest.approx(road.length_m)
    assert (df["dt_s"] * df["speed_mps"]).max() <= 50.0 * 1.05  # ds_cruise_max_m (end speed)
    assert k["fuel_g_per_km"] == pytest.approx(k0["fuel_g_per_km"], rel=2e-3)


@settings(max_examples=80, deadline=None)
@given(kp=st.floats(0.01, 20.0), total_s=st.floats(0.05, 10.0), n=st.integers(1, 40),
       err0=st.floats(-5.0, 5.0), ki=st.sampled_from([0.0, 0.05, 2.0]),
       integral=st.floats(-10.0, 10.0))
def test_the_pi_command_follows_the_continuous_loop_whatever_the_step(kp, total_s, n, err0,
                                                                     ki, integral):
    # the speed controller towards a fixed target with its integral held, integrated as the
    # loop does it (v += a dt): after any number of equal steps the error is the continuous
    # loop's, decaying as exp(-kp t) towards the integral's offset -u / kp (u = ki integral),
    # and no step goes past that offset
    from types import SimpleNamespace

    from hatsim.sim.components.driver import pi_command

    dp = SimpleNamespace(kp_per_s=kp, ki_per_s2=ki)
    off = -ki * integral / kp
    dt = total_s / n
    err = err0
    for _ in range(n):
        a = pi_command.py_func(dp, err, integral, 1.0 / dt)
        step = a * dt
        assert abs(step) <= abs(err - off) * (1 + 1e-12) + 1e-12
        err -= step
    want = off + (err0 - off) * math.exp(-kp * total_s)
    assert err == pytest.approx(want, rel=1e-9, abs=1e-9)


def _rd_time_above_rpm(vecto_dir, rpm_min, **options):
    """Time [s] the engine spends above ``rpm_min`` on Regional Delivery (VECTO's truck at
    reference loading, VECTO's driver, ``SimOptions(**options)``)."""
    from hatsim.io.vecto import load_vecto_job
    from hatsim.params import SimOptions
    from hatsim.sim.run import simulate
    from hatsim.vecto_run import vecto_driver

    vj = load_vecto_job(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto",
                        vecto_dir / "declaration", loading="reference",
                        cycle_path=vecto_dir / "cycles" / "Regional_Delivery.vdri")
    df = simulate(vj.truck, vj.route, "none", vecto_driver(vj), SimOptions(**options)).df
    return float(df["dt_s"][df["engine_speed_radps"] * 30 / math.pi > rpm_min].sum())


def test_long_steps_do_not_hold_the_engine_past_its_upshift_line(vecto_dir):
    # a step ends where the shift rules first act in it (gearbox.shift_cut): at 20 m / 2 s
    # an upshift at full load is not a step late, so the engine does not spend longer
    # revving past its line than at the fine step (measured 50 s and 58 s above 1 500 rpm;
    # a step late, 103 s)
    fine = _rd_time_above_rpm(vecto_dir, 1500.0, ds_max_m=0.25, dt_max_s=0.05,
                              adaptive_steps=False)
    coarse = _rd_time_above_rpm(vecto_dir, 1500.0, ds_max_m=20.0, dt_max_s=2.0)
    assert fine > 30.0
    assert abs(coarse - fine) < 15.0, (coarse, fine)


@pytest.mark.parametrize("loading", ["empty", "reference"])
def test_stop_and_go_at_the_default_step_close_to_the_fine_reference(vecto_dir, loading):
    # VECTO's Construction cycle (stop and go, as RegionalDelivery): FC and time at the
    # default options within 0.5 % of the fine reference step. Measured +0.20 % (empty) and
    # +0.36 % (reference) FC, time within 0.1 %
    from hatsim.vecto_run import run_vecto

    job = vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cyc = vecto_dir / "cycles" / "Construction.vdri"
    _, k0, _ = run_vecto(job, cyc, loading, mission="RegionalDelivery", ds_max_m=0.25,
                         dt_max_s=0.05, adaptive_steps=False)
    _, k, _ = run_vecto(job, cyc, loading, mission="RegionalDelivery")
    assert k["fc_map_g_per_km"] == pytest.approx(k0["fc_map_g_per_km"], rel=5e-3)
    assert k["time_s"] == pytest.approx(k0["time_s"], rel=5e-3)
