"""From the typed models to what the compiled loop reads: the parameter record and the tables.

Each component's block of :data:`hatsim.sim.layout.PARAMS` and
:data:`hatsim.sim.layout.TABLE_GROUPS` is filled by one function here from the truck, the
driver, the options and the route; :func:`powertrain` gives the truck's part alone (what the
backward model and the strategies' set-ups reuse), :func:`loop_inputs` the whole.
Everything is checked against the layout: a field left unset or one the layout does not
declare is an error, not a silent zero.
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.params import MIN_TARGET_SPEED_MPS, Driver, SimOptions
from hatsim.physics import battery as battery_physics
from hatsim.physics import driveline as dl
from hatsim.physics.axles import axle_geometry
from hatsim.physics.engine import curve_torque, engine_curves
from hatsim.physics.fuel_lookup import fuel_tables
from hatsim.physics.gearshift import engine_characteristics
from hatsim.quasistatic import cd_area_curve
from hatsim.road import Route
from hatsim.sim import layout, tables
from hatsim.sim.components.brakes import RET_PRIMARY, RET_SECONDARY
from hatsim.sim.components.driver import brake_envelope
from hatsim.vehicle import RPM_TO_RADPS, Driveline, Engine, Truck, generic_engine

EMPTY = np.zeros(0)
"""A table a truck has nothing to put in (the code reading it checks the flag first)."""


def _fill(record, group: str, values: dict) -> None:
    declared = [f.name for f in layout.PARAMS[group]]
    missing = sorted(set(declared) - set(values))
    extra = sorted(set(values) - set(declared))
    if missing or extra:
        raise ValueError(f"parameters of {group!r}: missing {missing}, not declared {extra}")
    for k, v in values.items():
        record[group][k] = v


def engine_of(truck: Truck):
    """The truck's engine (the generic one when it has none)."""
    return truck.engine if truck.engine is not None else generic_engine()


def effective_driveline(truck: Truck, options: SimOptions) -> Driveline:
    """The driveline the loop uses: the truck's, or with the paper's constant efficiencies
    (Eq. 7's eta_cx per gear and eta_diff for the axle) under ``driveline_losses='paper'``."""
    return _effective(truck.driveline, options)


def _effective(dlin: Driveline, options: SimOptions) -> Driveline:
    if options.driveline_losses == "paper":
        dlin = dlin.model_copy(update={
            "gears": [g.model_copy(update={"efficiency": dlin.gearbox_efficiency,
                                           "loss_map": None}) for g in dlin.gears],
            "axle_efficiency": dlin.differential_efficiency, "axle_loss_map": None})
    return dlin


_LOSS_TABLE_NAMES = tuple(f"{t}_{f}" for t in ("gear", "axle") for f in dl.LossTables._fields)


def _build_loss_tables(driveline_json: str, max_rpm: float, tmax: float, dmax: float) -> dict:
    dlin = Driveline.model_validate_json(driveline_json)
    gt = dl.gear_tables(dlin, max_rpm, tmax, dmax)
    at = dl.axle_table(dlin, max_rpm, tmax, dmax)
    return {**{f"gear_{f}": a for f, a in zip(dl.LossTables._fields, gt)},
            **{f"axle_{f}": a for f, a in zip(dl.LossTables._fields, at)}}


@lru_cache(maxsize=16)
def _loss_tables(driveline_json: str, max_rpm: float, tmax: float, dmax: float):
    """Gear and axle loss tables of a driveline (read-only, cached: studies that simulate one
    truck many times build them once; on disk too (:mod:`hatsim._table_cache`), so that a
    later process reads them instead of triangulating the loss maps again)."""
    from hatsim._table_cache import cached_arrays

    inputs = " ".join([driveline_json, *(float(x).hex() for x in (max_rpm, tmax, dmax))])
    arrays = cached_arrays("loss", inputs,
                           lambda: _build_loss_tables(driveline_json, max_rpm, tmax, dmax),
                           _LOSS_TABLE_NAMES)
    gt, at = (dl.LossTables(*(arrays[f"{t}_{f}"] for f in dl.LossTables._fields))
              for t in ("gear", "axle"))
    for t in (gt, at):
        for a in t:
            a.setflags(write=False)
    return gt, at


def _vehicle(truck, options):
    mred = truck.wheel_reduced_mass_kg if options.rotating_inertia else 0.0
    return {"mass_kg": truck.mass_kg, "inertial_mass_kg": truck.mass_kg + mred,
            "gravity_mps2": truck.gravity_mps2,
            "air_density_kg_m3": truck.aero.air_density_kg_m3}


def _axles(truck, options):
    geom = dict(zip(("m_tractor_kg", "m_trailer_kg", "wheelbase_m", "tractor_cog_x_m",
                     "tractor_cog_h_m", "fifth_wheel_x_m", "fifth_wheel_h_m",
                     "kingpin_to_axle_m", "trailer_cog_x_m", "trailer_cog_h_m"),
                    axle_geometry(truck)))
    f, d, t = truck.tyres_front, truck.tyres_drive, truck.tyres_trailer
    return {"rr_a1": f.rr_a, "rr_b1": f.rr_b, "rr_a2": d.rr_a, "rr_b2": d.rr_b,
            "rr_a3": t.rr_a, "rr_b3": t.rr_b, "radius2_m": d.rolling_radius_m,
            "radius3_m": t.rolling_radius_m, "mu2": d.mu_peak, "mu3": t.mu_peak,
            "driven_share3": truck.trailer.driven_axles / truck.trailer.axles,
            "slip_stiffness2": d.slip_stiffness, "slip_stiffness3": t.slip_stiffness,
            "tyre_slip": 1 if options.tyre_slip else 0,
            "aero_height_m": truck.aero.centre_of_pressure_height_m,
            "aero_trailer_share": options.aero_trailer_share, **geom}


def _engine(eng, options):
    fl_w, fl_t, dr_w, dr_t = engine_curves(eng)
    w_idle = eng.idle_speed_rpm * RPM_TO_RADPS
    pt1_on = bool(options.dynamic_full_load and eng.pt1_time_constant)
    pt1 = (np.asarray(eng.pt1_time_constant, float) if pt1_on
           else np.array([[0.0, 0.0], [1.0, 0.0]]))
    params = {"idle_speed_radps": w_idle, "max_speed_radps": eng.max_speed_rpm * RPM_TO_RADPS,
              "inertia_kgm2": eng.inertia_kgm2 if options.rotating_inertia else 0.0,
              "aux_power_w": eng.aux_power_w, "pt1": 1 if pt1_on else 0,
              "full_load_idle_power_w": float(curve_torque(w_idle, fl_w, fl_t)) * w_idle,
              "torque_span_nm": float(np.max(fl_t) - np.min(dr_t))}
    tabs = {"full_load_speed_radps": fl_w, "full_load_torque_nm": fl_t,
            "drag_speed_radps": dr_w, "drag_torque_nm": dr_t,
            "pt1_speed_radps": pt1[:, 0] * RPM_TO_RADPS, "pt1_tau_s": pt1[:, 1]}
    return params, tabs


def _gearbox(eng, driveline, options):
    dlin = _effective(driveline, options)
    fl_w, fl_t, dr_w, dr_t = engine_curves(eng)
    tmax = float(np.max(fl_t))
    dmax = float(np.max(np.abs(dr_t)))
    gt, at = _loss_tables(dlin.model_dump_json(), eng.max_speed_rpm * 1.25, tmax, dmax)
    fl = np.asarray(eng.full_load, float)
    ch = engine_characteristics(fl[:, 0], fl[:, 1], eng.idle_speed_rpm)
    dn_n, dn_t = np.asarray(ch.shift_down, float).T
    up_n, up_t = np.asarray(ch.shift_up, float).T
    params = {"axle_ratio": dlin.axle_ratio, "interruption_s": dlin.shift_interruption_s,
              "min_shift_interval_s": dlin.min_shift_interval_s,
              "shift_check_interval_s": options.shift_check_interval_s,
              "torque_reserve": dlin.torque_reserve, "start_gear": dlin.start_gear,
              "emergency_upshift_radps": min(ch.emergency_upshift_rpm, eng.max_speed_rpm)
              * RPM_TO_RADPS,
              "clutch_slip_speed_radps": ch.clutch_slip_speed_rpm * RPM_TO_RADPS,
              "clutch_loss": 1 if options.clutch_loss else 0}
    tabs = {"ratios": np.array([g.ratio for g in dlin.gears], float),
            "gear_speed_radps": gt.speed_grid_radps, "gear_torque_nm": gt.torque_out_grid_nm,
            "gear_table_nm": gt.table_nm, "axle_speed_radps": at.speed_grid_radps,
            "axle_torque_nm": at.torque_out_grid_nm, "axle_table_nm": at.table_nm,
            "up_speed_radps": up_n * RPM_TO_RADPS, "up_torque_nm": up_t,
            "down_speed_radps": dn_n * RPM_TO_RADPS, "down_torque_nm": dn_t}
    return params, tabs


def _brakes(driveline, options):
    ret = _effective(driveline, options).retarder
    if ret is None:
        return ({"retarder": 0, "retarder_ratio": 0.0},
                {"retarder_speed_radps": np.array([0.0, 1.0]),
                 "retarder_torque_nm": np.zeros(2)})
    rl = np.asarray(ret.loss, float)
    return ({"retarder": RET_SECONDARY if ret.position == "secondary" else RET_PRIMARY,
             "retarder_ratio": ret.ratio},
            {"retarder_speed_radps": rl[:, 0] * RPM_TO_RADPS, "retarder_torque_nm": rl[:, 1]})


def motor_tables_of(motor):
    """The :class:`hatsim.physics.emotor.MotorTables` of a :class:`hatsim.vehicle.Motor`
    (its None fields the default motor's; an efficiency map fitted), or the default motor's
    for None (a placeholder for the constant-efficiency model)."""
    return _motor_tables_cached(None if motor is None else motor.model_dump_json())


@lru_cache(maxsize=32)
def _motor_tables_cached(motor_json):
    from hatsim.physics import emotor
    from hatsim.vehicle import Motor

    m = Motor() if motor_json is None else Motor.model_validate_json(motor_json)

    def pick(value, default):
        return default if value is None else value

    if m.efficiency_map is not None:
        mp = np.asarray(m.efficiency_map, float)
        coeffs = emotor.fit_loss_model(mp[:, 0], mp[:, 1] * RPM_TO_RADPS, mp[:, 2]).coeffs
    elif m.loss_coefficients is not None:
        coeffs = m.loss_coefficients
    else:
        coeffs = emotor.DEFAULT_LOSS_COEFFS
    return emotor.motor_tables(
        pick(m.peak_torque_nm, emotor.DEFAULT_PEAK_TORQUE_NM),
        pick(m.peak_power_w, emotor.DEFAULT_PEAK_POWER_W),
        pick(m.continuous_torque_nm, emotor.DEFAULT_CONT_TORQUE_NM),
        pick(m.continuous_power_w, emotor.DEFAULT_CONT_POWER_W),
        pick(m.max_speed_rpm, emotor.DEFAULT_MAX_SPEED_RPM) * RPM_TO_RADPS,
        pick(m.peak_duration_s, emotor.DEFAULT_PEAK_DURATION_S), coeffs)


def _eaxle(truck):
    ea = truck.eaxle
    params = {"on": 1 if ea.enabled else 0, "max_torque_nm": ea.max_torque_nm,
              "max_power_w": ea.max_power_w,
              "max_speed_radps": ea.max_speed_rpm * RPM_TO_RADPS,
              "ratio": ea.reduction_ratio, "drive_efficiency": ea.drive_efficiency,
              "electric_efficiency": ea.electric_efficiency,
              "loss_model": 0 if ea.motor is None else 1,
              "disconnect": 1 if ea.disconnect_when_idle else 0}
    return params, motor_tables_of(ea.motor)._asdict()


TOP_SPEED_MARGIN = 0.01
"""The targets stay this share below the engine's maximum speed in the top gear [-]: the
speed controller's regulation about its target (and the drive tyres' slip) stay within it."""


def top_speed_mps(truck: Truck) -> float:
    """The highest speed the driver aims at [m/s]: the engine's maximum speed in the top gear,
    at the drive wheels' rolling radius, less :data:`TOP_SPEED_MARGIN`."""
    eng, dl = truck.engine, truck.driveline
    w_max = eng.max_speed_rpm * RPM_TO_RADPS
    return ((1.0 - TOP_SPEED_MARGIN) * w_max * truck.tyres_drive.rolling_radius_m
            / (dl.axle_ratio * dl.gears[-1].ratio))


def _driver(driver, top_mps=math.inf):
    return {"top_speed_mps": min(top_mps, 1e6),
            "kp_per_s": driver.kp_per_s, "ki_per_s2": driver.ki_per_s2,
            "lookahead": 1 if driver.lookahead_coasting else 0,
            "lookahead_decel_mps2": driver.lookahead_decel_mps2,
            "lookahead_min_speed_mps": driver.lookahead_min_speed_mps,
            "overspeed_mps": driver.overspeed_mps,
            "overspeed_min_speed_mps": driver.overspeed_min_speed_mps,
            "overspeed_brake": 1 if driver.overspeed_return == "brake" else 0,
            "stop_clutch_speed_mps": driver.stop_clutch_speed_mps}


def route_targets(route: Route, cruise_mps: float):
    """Target speed per sample (min of cruise and limit; a stop sample carries the limit after
    it) and the stop durations."""
    vl = np.minimum(route.speed_limit_mps, cruise_mps)
    stop = route.stop_s.copy()
    n = vl.size
    # a stop sample with limit 0: the truck stands there, then leaves with the next limit
    for i in np.flatnonzero((stop > 0) | (vl <= 0)):
        if vl[i] <= 0:
            j = i + 1
            while j < n and vl[j] <= 0:
                j += 1
            vl[i] = vl[j] if j < n else 0.0
            if stop[i] <= 0 and i not in (0, n - 1):
                stop[i] = 1e-6  # a zero-duration stop: pass through standing still
    return np.ascontiguousarray(vl, float), np.ascontiguousarray(stop, float)


def brake_distance_table(accel_table, v_max=70.0, dv=0.05):
    """D0(v) = int_0^v v/|a_min(v)| dv on a fine speed grid [m] (exact to O(dv^2))."""
    at = np.asarray(accel_table, float)
    v = np.arange(0.0, v_max + dv, dv)
    amin = np.abs(np.interp(v, at[:, 0], at[:, 2]))
    f = v / amin
    d = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * dv)])
    return v, d


ROAD_CACHE_SIZE = 8
"""Road and driver blocks kept (:func:`_road_and_driver`): a sweep over trucks on one road
with one driver builds them once; each holds some ten arrays of the route's length."""
ROAD_CACHE_MAX_SAMPLES = 200_000
"""Routes with more samples are not cached: their blocks (about 80 bytes a sample) would be
held twice beside the packed tables, and building them is short beside their run."""
_ROAD_CACHE: OrderedDict = OrderedDict()
_ROUTE_TOKENS: dict = {}
_TOKENS = itertools.count()


def route_token(route: Route) -> int | None:
    """A key for the contents of ``route`` while it lives: a number of its own for each
    :class:`hatsim.road.Route` object, dropped when the object is.

    A Route is a frozen dataclass whose arrays it made read-only, so the same object has
    the same road; a new or rebuilt route is another object with another token (hashing
    the arrays would cost about as much as what the cache saves). None (do not cache) when
    an array has been made writeable again."""
    arrays = (route.distance_m, route.elevation_m, route.speed_limit_mps, route.stop_s,
              route.grade)
    if any(a.flags.writeable for a in arrays):
        return None
    rid = id(route)
    token = _ROUTE_TOKENS.get(rid)
    if token is None:
        token = _ROUTE_TOKENS[rid] = next(_TOKENS)
        weakref.finalize(route, _ROUTE_TOKENS.pop, rid, None)
    return token


def _road_and_driver(route: Route, driver: Driver, top_mps=math.inf):
    """The road and driver table groups and the time limit of a run (cached per route
    object, driver and top speed; the arrays read-only, the dicts the caller's own)."""
    token = route_token(route) if route.distance_m.size <= ROAD_CACHE_MAX_SAMPLES else None
    key = None if token is None else (token, driver.model_dump_json(), float(top_mps))
    hit = _ROAD_CACHE.get(key) if key is not None else None
    if hit is None:
        hit = _road_and_driver_uncached(route, driver, top_mps)
        for group in hit[:2]:
            for a in group.values():
                if a.flags.writeable:
                    a.setflags(write=False)
        if key is not None:
            _ROAD_CACHE[key] = hit
            while len(_ROAD_CACHE) > ROAD_CACHE_SIZE:
                _ROAD_CACHE.popitem(last=False)
    else:
        _ROAD_CACHE.move_to_end(key)
    road, drv, t_end_max = hit
    return dict(road), dict(drv), t_end_max


def _road_and_driver_uncached(route: Route, driver: Driver, top_mps=math.inf):
    vt, stop = route_targets(route, min(driver.cruise_speed_mps, top_mps))
    if not np.any(vt >= MIN_TARGET_SPEED_MPS):
        raise HatsimInputError(f"the target speed (the driver's cruise speed "
                               f"{driver.cruise_speed_mps * 3.6:g} km/h and the route's speed "
                               f"limits) is below {MIN_TARGET_SPEED_MPS * 3.6:g} km/h everywhere:"
                               " the truck would not move", source=f"route {route.name!r}",
                               field="speed_limit_mps")
    acc = np.asarray(driver.accel_table, float)
    d0_v, d0_d = brake_distance_table(acc)
    # the look-ahead plans for a lower target plus the overspeed the driver may keep where the
    # road falls at that point (VECTO's LookAhead, notes §3.3 step 2)
    downhill = (route.grade < 0) & (vt > driver.overspeed_min_speed_mps) & (stop <= 0)
    vt_env = np.ascontiguousarray(np.minimum(vt + np.where(downhill, driver.overspeed_mps, 0.0),
                                             np.maximum(vt, top_mps)))
    sg = np.ascontiguousarray(route.distance_m, float)
    eb, ec, bind = brake_envelope(sg, vt_env, stop, d0_v, d0_d, driver.lookahead_decel_mps2)
    road = {"distance_m": sg, "elevation_m": route.elevation_m, "grade": route.grade,
            "target_mps": vt, "plan_target_mps": vt_env, "stop_s": stop,
            "brake_envelope_mps": eb, "coast_envelope_mps": ec, "coast_bind": bind}
    drv = {"brake_speed_mps": d0_v, "brake_distance_m": d0_d, "accel_speed_mps": acc[:, 0],
           "accel_max_mps2": acc[:, 1], "accel_min_mps2": acc[:, 2]}
    moving_speed = max(min(driver.cruise_speed_mps, float(np.max(vt))), 1.0)
    t_end_max = 20.0 * route.length_m / moving_speed + float(np.sum(stop)) + 600.0
    return road, drv, t_end_max


@dataclass(frozen=True)
class LoopInputs:
    """Everything :func:`hatsim.sim.loop.run_loop` reads but the strategy's arrays."""

    params: np.ndarray
    fbuf: np.ndarray
    ibuf: np.ndarray
    index: np.ndarray

    @property
    def tables(self) -> layout.Tables:
        """The tables as numpy views."""
        return tables.views(self.fbuf, self.ibuf, self.index)


def battery_tables(battery):
    """The battery's pack tables (:func:`hatsim.physics.battery.pack_tables`), or a
    placeholder the loop never reads for a truck without one."""
    if battery is None:
        return battery_physics.tables_from_arrays(
            [0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [0.0, 0.0], capacity_c=1.0, v_min_v=0.0,
            v_max_v=2.0, i_dis_max_a=1.0, i_chg_max_a=1.0, source="no battery")
    return _pack_tables_cached(battery.model_dump_json())


@lru_cache(maxsize=32)
def _pack_tables_cached(battery_json: str):
    from hatsim.vehicle import Battery

    b = Battery.model_validate_json(battery_json)
    return battery_physics.pack_tables(b.chemistry, b.capacity_kwh, b.nominal_voltage_v,
                                       b.soc_min, b.soc_max, b.max_discharge_c,
                                       b.max_charge_c)


def _battery(truck: Truck, soc_start: float | None):
    b = truck.battery
    params = {"on": 0 if b is None else 1,
              "soc_start": 0.0 if b is None else (b.soc_initial if soc_start is None
                                                  else soc_start),
              "aux_power_w": 0.0 if b is None else b.aux_power_w}
    return params, battery_tables(b)._asdict()


def _strategy_flags(strategy) -> dict:
    if strategy is None:
        return {"active": 0, "blended": 0, "store_regen": 1}
    return {"active": 1 if strategy.acts else 0,
            "blended": 1 if strategy.blended_braking else 0,
            "store_regen": 1 if strategy.stores_regen else 0}


def _powertrain_groups(truck: Truck, options: SimOptions, soc_start: float | None = None):
    """The truck's parameter blocks and table groups (everything but road, driver and sim)."""
    (eng_p, eng_t), (gb_p, gb_t), (br_p, br_t), fuel = _engine_driveline_cached(
        engine_of(truck).model_dump_json(), truck.driveline.model_dump_json(),
        options.model_dump_json())
    eng_p, eng_t, gb_p, gb_t, br_p, br_t = map(dict, (eng_p, eng_t, gb_p, gb_t, br_p, br_t))
    bat_p, bat_t = _battery(truck, soc_start)
    ea_p, ea_t = _eaxle(truck)
    cda_v, cda_t = cd_area_curve(truck)
    params = {"vehicle": _vehicle(truck, options), "axles": _axles(truck, options),
              "engine": eng_p, "gearbox": gb_p, "brakes": br_p, "eaxle": ea_p,
              "battery": bat_p}
    tabs = {"aero": {"speed_mps": cda_v, "cda_m2": cda_t}, "engine": eng_t,
            "gearbox": gb_t, "brakes": br_t, "battery": bat_t, "motor": ea_t,
            "fuel": fuel._asdict()}
    return params, tabs


@lru_cache(maxsize=16)
def _engine_driveline_cached(engine_json: str, driveline_json: str, options_json: str):
    """The engine's, gearbox's and brakes' blocks and the fuel tables of a truck's engine
    and driveline under ``options`` (cached on their contents: a sweep over e-axles and
    batteries builds them once; the arrays read-only)."""
    eng = Engine.model_validate_json(engine_json)
    dlin = Driveline.model_validate_json(driveline_json)
    options = SimOptions.model_validate_json(options_json)
    blocks = (_engine(eng, options), _gearbox(eng, dlin, options), _brakes(dlin, options))
    for _, tabs in blocks:
        for a in tabs.values():
            if a.flags.writeable:
                a.setflags(write=False)
    return (*blocks, fuel_tables(eng))


CRUISE_SPEED_TOL_MPS = 0.02
"""A step may be long (``SimOptions.adaptive_steps``) when the speed is within this of the
target at its start and, at the speed controller's command, at its end [m/s] (0.07 km/h: a
cruise the controller holds) ..."""
CRUISE_ACCEL_TOL_MPS2 = 0.02
"""... and the last step's acceleration within this [m/s^2] (0.02 m/s^2 changes the speed
by 0.04 m/s over a 2 s step)."""


def _sim(options: SimOptions, t_end_max_s: float) -> dict:
    return {"dt_max_s": options.dt_max_s, "ds_max_m": options.ds_max_m,
            "adaptive": int(options.adaptive_steps),
            "dt_cruise_max_s": max(options.dt_cruise_max_s, options.dt_max_s),
            "ds_cruise_max_m": max(options.ds_cruise_max_m, options.ds_max_m),
            "dt_launch_max_s": min(options.dt_launch_max_s, options.dt_max_s),
            "cruise_speed_tol_mps": CRUISE_SPEED_TOL_MPS,
            "cruise_accel_tol_mps2": CRUISE_ACCEL_TOL_MPS2,
            "t_end_max_s": t_end_max_s}


def _inputs(params: dict, tabs: dict) -> LoopInputs:
    par = layout.new_params()
    for group, values in params.items():
        _fill(par[0], group, values)
    fbuf, ibuf, index = tables.pack(tabs)
    return LoopInputs(par, fbuf, ibuf, index)


def loop_inputs(truck: Truck, route: Route, driver: Driver, options: SimOptions,
                strategy=None, soc_start: float | None = None) -> LoopInputs:
    """The parameter record and the packed tables of one simulation (``strategy``: its
    flags, or None for a strategy that gives no force; ``soc_start``: the battery's SOC at
    the start, default its ``soc_initial``)."""
    params, tabs = _powertrain_groups(truck, options, soc_start)
    # no target above the truck's top speed: the driver cannot ask for what the engine's
    # maximum speed does not allow in the top gear
    top = top_speed_mps(truck)
    road, drv, t_end_max = _road_and_driver(route, driver, top)
    params["driver"] = _driver(driver, top)
    params["strategy"] = _strategy_flags(strategy)
    params["sim"] = _sim(options, t_end_max)
    tabs["road"] = road
    tabs["driver"] = drv
    return _inputs(params, tabs)


def powertrain(truck: Truck, options: SimOptions | None = None) -> LoopInputs:
    """The truck's parameters and tables alone, for the backward model: the same loss tables,
    limits and fuel map as a simulation of this truck, without a road or a driver (their
    blocks are zero and their tables empty)."""
    options = options if options is not None else SimOptions()
    params, tabs = _powertrain_groups(truck, options)
    params["driver"] = _driver(Driver())
    params["strategy"] = _strategy_flags(None)
    params["sim"] = _sim(options, 0.0)
    for group in ("road", "driver"):
        tabs[group] = {t.name: np.zeros((0,) * t.ndim, dtype=t.dtype)
                       for t in layout.TABLE_GROUPS[group]}
    return _inputs(params, tabs)
