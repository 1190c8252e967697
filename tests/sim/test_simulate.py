"""Time-domain simulation: steady state against the paper's model, energy balance,
convergence, launches and shifting, axle loads, stops, traction limits and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hatsim import HatsimInputError, Route, paper_profile, preset
from hatsim.quasistatic import run_quasistatic
from hatsim.params import Driver, SimOptions
from hatsim.sim import simulate

G = 9.81
MODERN_TYRES = dict(tyres_front=dict(rr_a=0.0055, rr_b=0.0),
                    tyres_drive=dict(rr_a=0.0065, rr_b=0.0),
                    tyres_trailer=dict(rr_a=0.00555, rr_b=0.0))
PAPER_SWITCHES = dict(rotating_inertia=False, driveline_losses="paper", tyre_slip=False)


def flat(length_m=3000.0, **kw):
    s = np.array([0.0, length_m])
    return Route(s, np.zeros(2), **kw)


def ramp(grade, length_m=3000.0):
    s = np.linspace(0, length_m, 3)
    return Route.from_grade(s, np.full(3, grade))


def strong_cob2021():
    """The paper's truck with an engine strong enough for its f = 0.048 at 80 km/h."""
    t = preset("cob2021")
    fl = [(n, 3.0 * T) for n, T in t.engine.full_load]
    return preset("cob2021", engine=dict(full_load=fl))


@pytest.fixture(scope="module")
def paper_run():
    truck = strong_cob2021()
    route = paper_profile(flat_lengths_m=(3000.0, 2000.0, 2000.0))
    res = simulate(truck, route, "paper", Driver(cruise_speed_mps=80 / 3.6),
                   SimOptions(**PAPER_SWITCHES))
    qs = run_quasistatic(truck, route, 80 / 3.6)
    return truck, route, res, qs


def test_steady_state_matches_quasistatic_within_1pct(paper_run):
    truck, route, res, qs = paper_run
    df = res.df
    s_mid = df["distance_m"] - 0.5 * df["speed_mps"] * df["dt_s"]   # the step's midpoint
    p_qs = np.interp(s_mid, qs.series["distance_m"], qs.series["em_shaft_power_w"])
    steady = (np.abs(df["speed_mps"] - 80 / 3.6) < 0.01) & (df["distance_m"] > 3000)
    big = np.abs(p_qs) > 0.1 * np.max(np.abs(p_qs))      # away from the transitions
    sel = steady & big
    assert df["dt_s"][sel].sum() > 90.0       # seconds of it (long steps with adaptive steps)
    rel = np.abs(df["em_power_w"][sel] - p_qs[sel]) / np.abs(p_qs[sel])
    assert rel.max() < 0.01
    assert df["em_power_w"][steady].max() / 1e3 == pytest.approx(qs.kpis["peak_em_power_kw"],
                                                                  rel=0.01)
    # on the flats after the launch the motor gives nothing (Eqs. 16, 18, 20)
    flat2 = steady & (np.abs(df["grade"]) < 1e-12)
    assert np.abs(df["em_power_w"][flat2]).max() < 0.01 * qs.kpis["peak_em_power_kw"] * 1e3


def _independent_balance(res):
    """Sources minus sinks with kinetic and potential energy from the states themselves."""
    df, truck = res.df, res.truck
    dt = df["dt_s"].to_numpy()
    e = lambda c: float(np.sum(df[c].to_numpy() * dt))  # noqa: E731
    m = truck.mass_kg
    m_red = truck.wheel_reduced_mass_kg if res.options.rotating_inertia else 0.0
    v0, v1 = 0.0, float(df["speed_mps"].iloc[-1])
    d_kin = 0.5 * (m + m_red) * (v1 ** 2 - v0 ** 2)
    z0 = float(res.route.elevation_at(res.route.distance_m[0]))
    z1 = float(res.route.elevation_at(df["distance_m"].iloc[-1]))
    d_pot = m * truck.gravity_mps2 * (z1 - z0)
    src = e("engine_power_w") + e("em_power_w")
    sinks = (d_kin + d_pot + e("engine_inertia_power_w") + e("aero_power_w")
             + e("rolling_power_w") + e("brake_power_w") + e("gearbox_loss_w")
             + e("axle_loss_w") + e("eaxle_loss_w") + e("clutch_loss_w") + e("slip_loss_w")
             + e("retarder_loss_w") + e("aux_power_w"))
    scale = float(np.sum(np.maximum(df["engine_power_w"], 0) * dt)
                  + np.sum(np.abs(df["em_power_w"]) * dt))
    return (src - sinks) / scale


def test_energy_balance_closes_paper_profile(paper_run):
    res = paper_run[2]
    assert abs(_independent_balance(res)) < 1e-3
    assert abs(res.kpis["energy_balance_residual"]) < 1e-9


def test_paper_strategy_sizes_the_motor_by_the_road_not_by_the_launch(paper_run):
    # P_em = P_r - P_c with P_r the road load: the engine takes the driver's accelerations
    # (from half the cruise speed on), so the motor's peak is the hill's, as quasi-static;
    # assist_acceleration=True gives the motor the accelerations too (~m a v, ~400 kW)
    from hatsim.strategies import PaperStrategy

    truck, route, res, qs = paper_run
    df = res.df
    assert df["em_power_w"].max() / 1e3 == pytest.approx(qs.kpis["peak_em_power_kw"], rel=0.01)
    accel = (df["accel_mps2"] > 0.3) & (df["speed_mps"] > 0.5 * 80 / 3.6) & (df["grade"] == 0)
    assert accel.sum() > 20
    # on the flat the motor gives P_r - P_c = 0 while the engine accelerates the truck
    assert np.abs(df["em_power_w"][accel]).max() < 2e3
    both = simulate(truck, route, PaperStrategy(assist_acceleration=True),
                    Driver(cruise_speed_mps=80 / 3.6), SimOptions(**PAPER_SWITCHES)).df
    acc2 = (both["accel_mps2"] > 0.3) & (both["speed_mps"] > 0.5 * 80 / 3.6) & \
        (both["grade"] == 0)
    f3 = both["trailer_force_n"][acc2].to_numpy()
    ma = truck.mass_kg * both["accel_mps2"][acc2].to_numpy()
    assert np.median(f3 / ma) > 0.9                   # the motor takes the acceleration
    assert both["em_power_w"].max() > 1.3 * df["em_power_w"].max()


def test_energy_balance_closes_with_all_losses_and_stops():
    truck = preset("generic_40t")
    s = np.linspace(0, 6000, 61)
    grade = 0.02 * np.sin(s / 900.0)
    stop = np.zeros_like(s)
    stop[30] = 20.0
    vl = np.full_like(s, 80 / 3.6)
    vl[40:] = 50 / 3.6
    route = Route.from_grade(s, grade, speed_limit_mps=vl, stop_s=stop)
    res = simulate(truck, route, "paper", Driver(cruise_speed_mps=80 / 3.6))
    assert res.kpis["completed"]
    assert abs(_independent_balance(res)) < 1e-3
    assert res.kpis["brake_energy_kwh"] > 0
    # the stop was served: about 20 s standing at 3000 m
    df = res.df
    standing = df["driver_mode"].to_numpy() == 0
    at = np.abs(df["distance_m"].to_numpy() - 3000.0) < 0.5
    assert np.sum(df["dt_s"].to_numpy()[standing & at]) == pytest.approx(20.0, abs=0.6)
    # a slipping clutch never gives energy back, and the truck never moves backwards
    assert df["clutch_loss_w"].min() >= -1e-9
    assert np.diff(df["distance_m"].to_numpy()).min() >= -1e-9


def test_stop_on_a_steep_climb_no_backward_jump():
    # crawling up 12 % in coarse route samples: the truck that comes to rest for a stop
    # stays where it is (it used to be put back to the stop sample, up to 7 m)
    s = np.linspace(0, 3000, 31)
    stop = np.zeros_like(s)
    stop[10] = stop[20] = 5.0
    res = simulate(preset("generic_40t"), Route.from_grade(s, np.full(31, 0.12), stop_s=stop),
                   "none", Driver(cruise_speed_mps=60 / 3.6))
    x = res.df["distance_m"].to_numpy()
    assert res.kpis["completed"]
    assert np.diff(x).min() >= -1e-9
    assert res.df["clutch_loss_w"].min() >= -1e-9


def test_halving_time_step_changes_trip_energy_less_than_half_percent():
    # every step length halved: the usual ones, the adaptive steps' long ones and a launch's
    truck = preset("generic_40t")
    route = paper_profile()
    e = []
    for k in (1.0, 0.5):
        opts = SimOptions(dt_max_s=0.5 * k, ds_max_m=2.0 * k, dt_cruise_max_s=2.0 * k,
                          ds_cruise_max_m=50.0 * k, dt_launch_max_s=0.1 * k)
        r = simulate(truck, route, "paper", options=opts)
        e.append(r.kpis["engine_energy_pos_kwh"] + r.kpis["em_energy_pos_kwh"])
    assert abs(e[1] / e[0] - 1) < 0.005


def _launch(grade, target_kmh=80.0):
    truck = preset("generic_40t")
    route = ramp(grade, 4000.0)
    res = simulate(truck, route, "none", Driver(cruise_speed_mps=target_kmh / 3.6))
    return res


def _assert_no_hunting(df, min_gap_s=2.0):
    g = df["gear"].to_numpy()
    t = df["time_s"].to_numpy()
    moving = g > 0
    gm, tm = g[moving], t[moving]
    ch = np.flatnonzero(np.diff(gm) != 0)
    # no shift back within min_gap_s of the previous one (up-down-up hunting)
    for a, b in zip(ch, ch[1:]):
        d1 = np.sign(gm[a + 1] - gm[a])
        d2 = np.sign(gm[b + 1] - gm[b])
        if d1 != d2:
            assert tm[b] - tm[a] >= min_gap_s


def test_launch_flat_plausible_and_upshifts_only():
    res = _launch(0.0)
    df = res.df
    t80 = df["time_s"][df["speed_mps"] >= 79.5 / 3.6].iloc[0]
    assert 35 < t80 < 90          # a 40 t truck: about 50-60 s to 80 km/h
    g = df["gear"].to_numpy()
    gm = g[g > 0]
    assert gm[0] <= 6 and gm.max() == 12
    assert np.all(np.diff(gm[: np.argmax(gm)]) >= 0)      # only upshifts while accelerating
    _assert_no_hunting(df)
    assert res.kpis["time_traction_limited_s"] == 0


def test_launch_on_3pct_slows_down_and_says_so():
    res = _launch(0.03)
    df = res.df
    assert res.kpis["completed"]
    t60 = df["time_s"][df["speed_mps"] >= 59.5 / 3.6]
    assert len(t60) and 40 < t60.iloc[0] < 200
    # 40 t at 3 % and 80 km/h needs ~375 kW at the wheels: more than the 350 kW engine
    assert df["speed_mps"].max() < 80 / 3.6
    assert res.kpis["time_speed_not_held_s"] > 10
    _assert_no_hunting(df)


def test_cruise_does_not_overshoot_the_target_after_drive_off():
    # the drive-off step commands the full acceleration; the PI integrator must not count
    # that step's speed error (it wound up, and the truck ran to 81.9 km/h on an 80 target)
    df = simulate(preset("generic_40t"), flat(4000.0), "none",
                  Driver(cruise_speed_mps=80 / 3.6, ki_per_s2=0.05)).df
    v = df["speed_mps"].to_numpy() * 3.6
    assert v.max() < 80.1
    assert v[df["distance_m"].to_numpy() > 2500].min() > 79.9


def test_traction_interruptions_last_exactly_their_time_in_even_steps():
    # the step is cut so an interruption ends on time (VECTO notes 4.6, 7.); its last part is
    # taken in one or two equal steps, so no sliver step turns the engine's speed change into
    # a spike of flywheel power
    truck = preset("generic_40t")
    df = simulate(truck, flat(3000.0), "none", Driver(cruise_speed_mps=80 / 3.6)).df
    mode = df["driver_mode"].to_numpy()
    dt = df["dt_s"].to_numpy()
    edges = np.flatnonzero(np.diff(np.r_[0, (mode == 4).astype(int), 0]))
    blocks = list(zip(edges[::2], edges[1::2]))
    assert len(blocks) >= 8
    for a, b in blocks:
        assert dt[a:b].sum() == pytest.approx(truck.driveline.shift_interruption_s, abs=1e-9)
        assert dt[a:b].min() >= 0.25 * dt[a:b].max()
    p_fly = df["engine_inertia_power_w"].to_numpy()
    assert np.abs(p_fly).max() < 150e3


def test_axle_loads_static_sum_and_rearward_transfer_on_climb():
    truck = preset("generic_40t")
    res_flat = simulate(truck, flat(2000.0), "none", Driver(cruise_speed_mps=60 / 3.6))
    res_up = simulate(truck, ramp(0.04, 2000.0), "none", Driver(cruise_speed_mps=60 / 3.6))
    df = res_flat.df
    stand = df["driver_mode"] == 0
    w = truck.mass_kg * G
    if stand.any():
        tot = (df["n1_n"] + df["n2_n"] + df["n3_n"])[stand]
        assert np.allclose(tot, w, rtol=1e-9)
    tot = df["n1_n"] + df["n2_n"] + df["n3_n"]
    assert np.allclose(tot, w, rtol=1e-9)       # flat: vertical balance in every step
    up = res_up.df
    tot_up = up["n1_n"] + up["n2_n"] + up["n3_n"]
    assert np.allclose(tot_up, w * math.cos(math.atan(0.04)), rtol=1e-9)
    # same speed, climbing vs flat: the front axle unloads, the rear takes it
    sel_f = (np.abs(df["speed_mps"] - 30 / 3.6) < 1) & (np.abs(df["accel_mps2"]) < 1e-6)
    sel_u = (np.abs(up["speed_mps"] - 30 / 3.6) < 1)
    if sel_f.any() and sel_u.any():
        assert up["n1_n"][sel_u].mean() < df["n1_n"][sel_f].mean()


def test_axle_loads_include_the_trailer_tyre_force():
    # an e-axle pushing the trailer takes drawbar pull off the kingpin, which acts at the
    # fifth-wheel height: load moves onto the trailer axle (physics.axles, N3 += h5 X3 / Lt).
    # Each step's loads are axle_loads at the previous step's acceleration and net trailer
    # tyre force (e-axle force less the trailer tyres' rolling resistance)
    from hatsim.physics.axles import axle_geometry, axle_loads_for_truck
    from hatsim.physics.loads import rolling_coefficient
    from hatsim.strategies import PlannedForce

    truck = preset("generic_40t", eaxle=dict(enabled=True))
    push = PlannedForce([0.0, 3000.0], [3e3, 3e3])
    drv = Driver(cruise_speed_mps=60 / 3.6)
    df = simulate(truck, flat(3000.0), push, drv).df
    df0 = simulate(truck, flat(3000.0), "none", drv).df
    steady = (df["distance_m"] > 1500) & (df["driver_mode"] == 1) & \
        (np.abs(df["accel_mps2"]) < 2e-4)
    assert steady.sum() > 20
    i = np.flatnonzero(steady.to_numpy())[10]
    prev, row = df.iloc[i - 1], df.iloc[i]
    assert row["trailer_force_n"] == pytest.approx(3e3, rel=1e-6)
    tt = truck.tyres_trailer
    x3 = prev["trailer_force_n"] - rolling_coefficient(prev["speed_mps"], tt.rr_a, tt.rr_b) \
        * prev["n3_n"]
    v_bar = 0.5 * (prev["speed_mps"] + row["speed_mps"])
    expect = axle_loads_for_truck(truck, 0.0, prev["accel_mps2"], row["aero_power_w"] / v_bar,
                                  0.5, x3)
    for k in ("n1_n", "n2_n", "n3_n"):
        assert row[k] == pytest.approx(getattr(expect, k), rel=1e-4)
    # against the towed trailer at the same steady speed: N3 up by h5 X3 / Lt, sum unchanged
    geom = axle_geometry(truck)
    h5, lt = geom[6], geom[7]
    n3_0 = df0["n3_n"][(df0["distance_m"] > 1500) & (np.abs(df0["accel_mps2"]) < 2e-4)].mean()
    assert row["n3_n"] - n3_0 == pytest.approx(h5 * 3e3 / lt, rel=0.02)
    assert row["n1_n"] + row["n2_n"] + row["n3_n"] == pytest.approx(truck.mass_kg * G, rel=1e-9)


def test_axle_loads_take_the_trailer_share_of_the_service_brake():
    # braking for a stop, the trailer tyres carry their load's share of the brake force
    # (load-proportional EBS), which acts through the kingpin height like a negative push
    from hatsim.physics.axles import axle_loads_for_truck
    from hatsim.physics.loads import rolling_coefficient

    truck = preset("generic_40t")
    s = np.array([0.0, 1500.0, 1501.0, 2500.0])
    route = Route(s, np.zeros(4), speed_limit_mps=np.array([60, 60, 0, 0]) / 3.6,
                  stop_s=np.array([0.0, 0.0, 10.0, 0.0]))
    df = simulate(truck, route, "none", Driver(cruise_speed_mps=60 / 3.6)).df
    brake = (df["brake_power_w"] > 50e3) & (df["speed_mps"] > 5)
    assert brake.sum() > 20
    tt = truck.tyres_trailer
    checked = 0
    for i in np.flatnonzero(brake.to_numpy())[5:15]:
        prev, row = df.iloc[i - 1], df.iloc[i]
        if prev["brake_power_w"] <= 0:
            continue
        v_bar_p = 0.5 * (df.iloc[i - 2]["speed_mps"] + prev["speed_mps"])
        f_brake = prev["brake_power_w"] / v_bar_p
        n_tot = prev["n1_n"] + prev["n2_n"] + prev["n3_n"]
        x3 = (-rolling_coefficient(prev["speed_mps"], tt.rr_a, tt.rr_b) * prev["n3_n"]
              - f_brake * prev["n3_n"] / n_tot)
        v_bar = 0.5 * (prev["speed_mps"] + row["speed_mps"])
        expect = axle_loads_for_truck(truck, 0.0, prev["accel_mps2"],
                                      row["aero_power_w"] / v_bar, 0.5, x3)
        assert row["n3_n"] == pytest.approx(expect.n3_n, rel=2e-4)
        assert row["n1_n"] == pytest.approx(expect.n1_n, rel=2e-4)
        checked += 1
    assert checked >= 5


def test_traction_limit_on_ice():
    truck = preset("generic_40t", tyres_drive=dict(mu_peak=0.1))
    res = simulate(truck, ramp(0.05, 1500.0), "none", Driver(cruise_speed_mps=50 / 3.6))
    assert res.kpis["time_traction_limited_s"] > 0
    df = res.df
    assert np.all(df["tractor_force_n"] <= 0.1 * df["n2_n"] + 1e-6)


def test_unclimbable_grade_does_not_crash():
    truck = preset("generic_40t", tyres_drive=dict(mu_peak=0.15))
    res = simulate(truck, ramp(0.25, 500.0), "none", Driver(cruise_speed_mps=30 / 3.6))
    assert not res.kpis["completed"]
    assert res.kpis["time_speed_not_held_s"] > 0 or res.kpis["time_traction_limited_s"] > 0


def test_bad_options_and_driver_name_field():
    with pytest.raises(HatsimInputError, match=r"dt_max_s = -1.0"):
        simulate(preset("generic_40t"), flat(), "none", options={"dt_max_s": -1.0})
    with pytest.raises(HatsimInputError, match=r"cruise_speed_mps = 0.0"):
        simulate(preset("generic_40t"), flat(), "none", driver={"cruise_speed_mps": 0.0})
    with pytest.raises(HatsimInputError, match="unknown strategy 'ecms2'"):
        simulate(preset("generic_40t"), flat(), "ecms2")


def _overspeed_run(overspeed_return):
    truck = preset("generic_40t")
    s = np.arange(0.0, 7001.0, 10.0)
    grade = np.where((s >= 2000) & (s < 3500), -0.03, 0.0)
    route = Route.from_grade(s, grade)
    drv = Driver(cruise_speed_mps=80 / 3.6, overspeed_return=overspeed_return)
    return simulate(truck, route, "none", drv).df


def test_downhill_overspeed_capped_then_coasts_back_without_braking():
    # VECTO notes 3.4: downhill the truck may run to target + 5 km/h (brakes hold that cap);
    # back on the flat it aims at the target again and, as that asks for less than the drag
    # power, coasts back along the drag curve instead of braking (the default driver)
    df = _overspeed_run("coast")
    v = df["speed_mps"].to_numpy() * 3.6
    x = df["distance_m"].to_numpy()
    e_brake = df["brake_power_w"].to_numpy() * df["dt_s"].to_numpy()
    down = (x > 2000) & (x < 3500)
    assert v[down].max() == pytest.approx(85.0, abs=0.3)
    assert e_brake[down].sum() > 1e5                  # the cap is held by the brakes
    after = (x > 3510) & (x < 6900)
    assert v[after][0] > 83.0                          # still above the target...
    assert e_brake[after].sum() == pytest.approx(0.0, abs=1.0)   # ...but no braking
    back = np.flatnonzero(after & (v < 80.05))
    assert back.size and x[back[0]] < 6000            # back at the target by coasting
    mode = df["driver_mode"].to_numpy()
    assert np.all(mode[after & (v > 81.0)] == 2)       # coasting (engine on drag) meanwhile


def test_overspeed_return_brake_brakes_back_to_target_on_the_flat():
    # VECTO 3.0.1 (DriverModeDrive): where overspeed is not allowed, an underloaded drive
    # action becomes a brake action to the target, at up to the .vacc deceleration
    df = _overspeed_run("brake")
    v = df["speed_mps"].to_numpy() * 3.6
    x = df["distance_m"].to_numpy()
    a = df["accel_mps2"].to_numpy()
    e_brake = df["brake_power_w"].to_numpy() * df["dt_s"].to_numpy()
    after = (x > 3500) & (x < 6900)
    assert e_brake[after].sum() > 2e5                   # braked back...
    back = np.flatnonzero(after & (v < 80.5))
    assert back.size and x[back[0]] < 3600              # ...within ~100 m (85 -> 80 km/h)
    assert a[after].min() >= -0.5 - 1e-6                # at no more than the .vacc limit
    coast = _overspeed_run("coast")
    xc = coast["distance_m"].to_numpy()
    # the coasting driver keeps the kinetic energy: it is later back at the target
    assert xc[np.flatnonzero((xc > 3500) & (coast["speed_mps"].to_numpy() * 3.6 < 80.5))[0]] \
        > x[back[0]] + 100


PT1_VECTO = [(400, 0.0), (800, 0.47), (1000, 0.58), (1200, 0.53), (1400, 0.46), (1500, 0.43),
             (1750, 0.22), (1800, 0.2), (2000, 0.11), (2500, 0.11)]   # declaration PT1.csv


def test_dynamic_full_load_slows_the_launch_and_bounds_engine_power():
    from hatsim.physics.engine import curve_torque, dynamic_full_load_power

    base = preset("generic_40t")
    pt1 = preset("generic_40t", engine=dict(pt1_time_constant=PT1_VECTO))
    route = flat(3000.0)
    drv = Driver(cruise_speed_mps=80 / 3.6)
    df0 = simulate(base, route, "none", drv).df
    df1 = simulate(pt1, route, "none", drv).df
    off = simulate(pt1, route, "none", drv, SimOptions(dynamic_full_load=False)).df

    def t80(df):
        return df["time_s"][df["speed_mps"] >= 79.5 / 3.6].iloc[0]

    assert t80(off) == pytest.approx(t80(df0), abs=1e-9)   # the switch restores the static case
    assert t80(df0) + 1.0 < t80(df1) < t80(df0) + 15.0    # each shift: ~0.5 s to build up
    # the engine never exceeds the lag's limit from the previous step's power
    w = df1["engine_speed_radps"].to_numpy()
    p = df1["engine_power_w"].to_numpy()
    dt = df1["dt_s"].to_numpy()
    closed = df1["clutch"].to_numpy() == 2
    fl = np.asarray(pt1.engine.full_load, float)
    pt = np.asarray(PT1_VECTO, float)
    w_idle = 560 * np.pi / 30
    p_idle = float(curve_torque(w_idle, fl[:, 0] * np.pi / 30, fl[:, 1])) * w_idle
    # (steps whose engine speed barely moves: the kernel sets the limit at the step's
    # predicted speed, the time series holds the step mean)
    steady = closed[1:] & closed[:-1] & (np.abs(np.diff(w)) < 0.01 * w[1:])
    assert steady.sum() > 300
    binding = 0
    for k in np.flatnonzero(steady) + 1:
        p_stat = float(curve_torque(w[k], fl[:, 0] * np.pi / 30, fl[:, 1])) * w[k]
        lim = dynamic_full_load_power(p_stat, p[k - 1], dt[k - 1],
                                      float(np.interp(w[k] * 30 / np.pi, pt[:, 0], pt[:, 1])),
                                      p_idle)
        assert p[k] <= lim * 1.03
        binding += lim < 0.9 * p_stat and p[k] > 0.95 * lim
    assert binding >= 5          # after shifts the engine rides the lag, below its full load


VRLM = [(0, 10.0), (1000, 12.0), (2000, 18.0), (2300, 20.58)]   # the VECTO test job's .vrlm


@pytest.mark.parametrize("position", ["secondary", "primary"])
def test_retarder_drag_losses_balance_and_follow_the_map(position):
    truck = preset("generic_40t")
    dl = truck.driveline.model_dump()
    dl["retarder"] = dict(position=position, ratio=1.5, loss=VRLM)
    rt = preset("generic_40t", driveline=dl)
    s = np.linspace(0, 6000, 61)
    route = Route.from_grade(s, 0.02 * np.sin(s / 900.0))
    drv = Driver(cruise_speed_mps=70 / 3.6)
    base = simulate(truck, route, "none", drv)
    res = simulate(rt, route, "none", drv)
    assert res.kpis["completed"]
    assert abs(_independent_balance(res)) < 1e-3
    assert abs(res.kpis["energy_balance_residual"]) < 1e-9
    df = res.df
    # the loss is the map's torque at the rotor speed (ratio x shaft speed), times ratio, x w
    from hatsim.physics.loads import wheel_tangential_speed

    v = df["speed_mps"].to_numpy()
    e = df["slip_drive"].to_numpy()
    # the wheels' step-mean tangential speed: the mean of its start and end (end slip e)
    v_t_end = wheel_tangential_speed(v, e)
    v_t = 0.5 * (np.concatenate([[0.0], v_t_end[:-1]]) + v_t_end)
    r = rt.tyres_drive.rolling_radius_m
    w_cardan = v_t / r * rt.driveline.axle_ratio
    ratios = np.array([g.ratio for g in rt.driveline.gears])
    gear = df["gear"].to_numpy()
    engaged = (df["clutch"].to_numpy() == 2) & (df["driver_mode"].to_numpy() != 4)
    w_shaft = w_cardan if position == "secondary" else w_cardan * ratios[np.maximum(gear, 1) - 1]
    tab = np.asarray(VRLM, float)
    expect = 1.5 * np.interp(1.5 * w_shaft * 30 / np.pi, tab[:, 0], tab[:, 1]) * w_shaft
    got = df["retarder_loss_w"].to_numpy()
    sel = engaged & (v > 5.0)
    assert sel.sum() > 1000
    np.testing.assert_allclose(got[sel], expect[sel], rtol=1e-5)
    # in neutral only the secondary retarder still turns with the wheels
    neutral = (df["driver_mode"].to_numpy() == 4) & (v > 5.0)
    assert neutral.sum() > 10
    if position == "secondary":
        assert np.all(got[neutral] > 0)
    else:
        assert np.all(got[neutral] == 0)
    # it costs fuel: about its energy over the engine's efficiency
    e_ret = res.kpis["retarder_loss_kwh"]
    assert 0.05 < e_ret < 1.0
    extra = res.kpis["engine_energy_pos_kwh"] - base.kpis["engine_energy_pos_kwh"]
    assert extra == pytest.approx(e_ret, rel=0.35)
    assert res.kpis["fuel_g"] > base.kpis["fuel_g"]


def test_loss_tables_cached_per_driveline_and_read_only():
    from hatsim.sim.build import _loss_tables

    t = preset("generic_40t")
    d = t.driveline
    gt, at = _loss_tables(d.model_dump_json(), 2625.0, 2300.0, 300.0)
    assert _loss_tables(d.model_dump_json(), 2625.0, 2300.0, 300.0)[0] is gt
    with pytest.raises(ValueError):
        gt.table_nm[0, 0, 0] = 1.0
    d2 = d.model_copy(update={"axle_efficiency": 0.9})
    at2 = _loss_tables(d2.model_dump_json(), 2625.0, 2300.0, 300.0)[1]
    assert not np.array_equal(at2.table_nm, at.table_nm)
    # the same truck twice gives the same trip; another axle efficiency another one
    r1 = simulate(t, flat(2000.0), "none", Driver(cruise_speed_mps=20.0))
    r2 = simulate(t, flat(2000.0), "none", Driver(cruise_speed_mps=20.0))
    r3 = simulate(preset("generic_40t", driveline=dict(axle_efficiency=0.9)), flat(2000.0),
                  "none", Driver(cruise_speed_mps=20.0))
    assert r1.kpis["fuel_g"] == r2.kpis["fuel_g"]
    assert r3.kpis["axle_loss_kwh"] > 1.5 * r1.kpis["axle_loss_kwh"]


@pytest.mark.parametrize("grade, kmh, top", [(0.0, 50, 12), (0.0, 60, 12), (0.0, 70, 12),
                                             (0.01, 60, 11), (0.01, 70, 12), (0.02, 80, 11),
                                             (0.03, 50, 10)])
def test_no_hunting_between_the_top_gears_at_a_steady_speed(grade, kmh, top):
    # an early upshift is judged with what the driver asks for, when the downshift rule can
    # first act, to regain the speed lost in neutral: at 60 km/h on 1 % the truck went
    # 11-12-11-12 every 3 s (56 shifts in 3 km) because gear 12 then needed more than its
    # downshift line allows; where gear 12 can regain the speed it is kept (on the flat at
    # 50-70 km/h and on 1 % at 70 km/h, ~5 % less fuel than in 11)
    res = simulate(preset("generic_40t"), Route.from_grade(np.linspace(0, 3000, 3),
                                                          np.full(3, grade)),
                   "none", Driver(cruise_speed_mps=kmh / 3.6))
    assert res.kpis["completed"]
    assert res.kpis["gear_shifts"] <= 12
    _assert_no_hunting(res.df)
    assert res.df["gear"].iloc[-1] == top


@pytest.mark.parametrize("grade, pt1", [(0.12, False), (0.08, True), (0.12, True)])
def test_no_shift_hunting_crawling_up_a_steep_grade(grade, pt1):
    # a shift's 1 s interruption costs ~1.2 m/s on 12 %: an upshift that would land in the
    # new gear's downshift zone at that lower speed is not taken (on 12 % it used to take
    # 28 shifts and 586 s). The landing speed is the vehicle's: the drive wheels' slip
    # (~5 % here, at the adhesion limit) is gone while the clutch is open. Taking the slipping
    # wheel speed instead, the truck with the PT1 full load hunted 5-4-3-2 on 12 %, nearly
    # stopping in every cycle (196 shifts, 1026 s against 553 s)
    s = np.linspace(0, 3000, 31)
    stop = np.zeros_like(s)
    stop[10] = stop[20] = 5.0
    eng = dict(pt1_time_constant=PT1_VECTO) if pt1 else {}
    truck = preset("generic_40t", engine=eng)
    res = simulate(truck, Route.from_grade(s, np.full(31, grade), stop_s=stop), "none",
                   Driver(cruise_speed_mps=60 / 3.6))
    assert res.kpis["completed"]
    assert res.kpis["gear_shifts"] <= 30
    # 12 %: static full load 537 s, with the PT1 full load 564 s (mostly in gear 5; 630 s in
    # gear 4 before the engine limits were read at the step's mean speed)
    assert res.kpis["trip_time_s"] < 700
    _assert_no_hunting(res.df)


@pytest.mark.parametrize("slip", [True, False])
@pytest.mark.parametrize("dt_max", [0.5, 2.0])
def test_engine_and_motor_stay_within_their_limits(slip, dt_max):
    # the engine's torque at its step-mean speed never rises above the full-load curve and
    # the motor's shaft power never above its rating: the limits are read where the step
    # ends up (the mean speed the limited acceleration gives) and include what spinning the
    # engine up (to the slip speed at launch, to the drive wheels' new slip) takes. Before,
    # the step after each upshift showed up to +8 % (358 kW on a 350 kW engine) and the motor
    # 304 kW of 300. Launches, shifts, stops and hills; motor assisting accelerations too
    from hatsim.physics.engine import full_load_torque
    from hatsim.strategies import PaperStrategy

    truck = preset("generic_40t")
    s = np.linspace(0.0, 12000.0, 121)
    stop = np.zeros_like(s)
    stop[40] = stop[80] = 10.0
    route = Route.from_grade(s, 0.04 * np.sin(s / 700.0), stop_s=stop)
    res = simulate(truck, route, PaperStrategy(assist_acceleration=True),
                   Driver(cruise_speed_mps=80 / 3.6),
                   SimOptions(tyre_slip=slip, dt_max_s=dt_max))
    assert res.kpis["completed"]
    assert abs(res.kpis["energy_balance_residual"]) < 1e-9
    df = res.df
    on = df["clutch"].to_numpy() > 0
    ratio = (df["engine_torque_nm"].to_numpy()
             / full_load_torque(truck.engine, df["engine_speed_radps"].to_numpy()))
    # measured max: 1.0000 without slip, 1.0001 with it (before: 1.08 without, 1.10 with)
    assert np.max(ratio[on]) < (1.005 if slip else 1.001)
    assert np.mean(ratio[on] > 1.001) < 1e-3
    p_em = np.abs(df["em_power_w"].to_numpy())
    assert p_em.max() <= truck.eaxle.max_power_w * 1.0005
    assert p_em.max() > 0.9 * truck.eaxle.max_power_w          # the motor did reach its limit


@pytest.mark.parametrize("call, text", [
    (lambda t, r: simulate({"mass": 1}, r), "truck must be a hatsim Truck"),
    (lambda t, r: simulate(t, [0, 1000]), "route must be a hatsim Route"),
    (lambda t, r: simulate(t, r, 5), "strategy must be a name"),
    (lambda t, r: preset(["x"]), "unknown preset ['x']"),
    (lambda t, r: paper_profile(grade_limit="x"), "grade_limit = 'x' must be a number"),
    (lambda t, r: Route(["a", "b"], [0, 0]), "distance_m must be numbers"),
    (lambda t, r: Route(np.zeros((2, 2)), None), "must be a 1-D array"),
    (lambda t, r: Route([0, 10], [0, np.nan]), "elevation_m = nan at 10 m"),
    (lambda t, r: Route([0, 10], [0, 10]), "elevation_m rises 10 m over the 10 m"),
    (lambda t, r: __import__("hatsim.strategies", fromlist=["PlannedForce"]).PlannedForce(
        [0, 20000], [np.nan, np.nan]), "must be finite"),
    (lambda t, r: simulate(t, Route.from_grade([0, 1000], [0, 0], speed_limit_mps=[0.1, 0.1])),
     "below 1 km/h everywhere"),
])
def test_api_bad_arguments_are_input_errors(call, text):
    truck = preset("generic_40t")
    route = Route.from_grade([0.0, 1000.0], [0.0, 0.0])
    with pytest.raises(HatsimInputError) as ei:
        call(truck, route)
    assert text in str(ei.value)
