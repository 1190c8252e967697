"""Time-domain, forward-facing simulation of the articulated truck over a route.

``simulate(truck, route, strategy, driver, options)`` wires the parameter objects, the shared
physics and a strategy into the compiled loop of :mod:`hatsim._kernel` and returns a
:class:`Result`: a pandas DataFrame of the time series and a dict of KPIs.

What one step does (see :mod:`hatsim._kernel`):

1. **Driver.** Target speed = min(cruise, route limit). Backward braking envelopes over the
   route (the acceleration-limit deceleration, and a constant look-ahead coasting deceleration)
   make the driver start to coast or brake before every lower target and land on every stop.
   A PI controller with anti-windup (clamping) turns the speed error into an acceleration
   command inside the speed-dependent limits. Downhill the driver may coast up to a set
   overspeed before it brakes.
2. **Strategy.** The strategy hook decides the trailer e-axle's wheel force from the state
   and, for predictive strategies, a plan over the road ahead.
3. **Tractor.** The rest of the demand goes through the loss tables of axle and gear to the
   engine, limited by its full-load and drag curves, with auxiliaries and flywheel inertia;
   the gearbox shifts on speed-and-torque polygons with a minimum time between shifts, skips
   gears, upshifts early when the torque reserve allows, and interrupts traction for the
   shift time; the clutch slips at launch.
4. **Axles.** Normal loads N1..N3 from geometry with load transfer from grade, acceleration
   and drag; rolling resistance per axle; adhesion limit mu N on both driven axles; tyre slip
   from a linear slip stiffness.

The switches of :class:`SimOptions` bring back the paper's case: no rotating inertia (its
Q_i), the paper's constant driveline efficiencies (its Eq. 7 instead of gear-by-gear losses),
no tyre slip.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
import pandas as pd
from pydantic import Field, ValidationError, model_validator

from hatsim import _kernel as K
from hatsim.errors import HatsimInputError, from_validation_error, is_number
from hatsim.physics import driveline as dl
from hatsim.physics.axles import axle_geometry
from hatsim.physics.engine import (CO2_PER_KG_DIESEL, DIESEL_DENSITY_KG_PER_L,
                                   co2_kg_from_fuel_kg, engine_curves,
                                   engine_fuel_rate_g_per_s, fuel_kg_to_litres)
from hatsim.physics.gearshift import engine_characteristics
from hatsim.quasistatic import cd_area_curve
from hatsim.road import Route
from hatsim.vehicle import (J_PER_KWH, RPM_TO_RADPS, Driveline, Model, NonNegative, StrictBool,
                            Truck, bounded, bounded_int, generic_engine)

# Acceleration limits against speed of a heavy truck: VECTO's declaration-mode Truck.vacc
# (VECTO 3.0.1, EUPL; shared/data/vecto/declaration/VACC/Truck.vacc): v [km/h], a_max, a_min.
DEFAULT_ACCEL_KMH = ((0.0, 1.0, -1.0), (25.0, 1.0, -1.0), (50.0, 0.642857143, -1.0),
                     (60.0, 0.5, -0.5), (120.0, 0.5, -0.5))


MIN_TARGET_SPEED_MPS = 1.0 / 3.6
"""A route must ask for at least this speed somewhere [m/s]."""


class Driver(Model):
    """The driver: cruise speed, acceleration limits, PI gains, look-ahead and overspeed."""

    cruise_speed_mps: bounded(0, 60, lo_open=True) = 80 / 3.6
    accel_table: list[tuple[bounded(0, 100), bounded(0, 10, lo_open=True),
                            bounded(-20, 0, hi_open=True)]] = Field(
        default_factory=lambda: [(v / 3.6, a, d) for v, a, d in DEFAULT_ACCEL_KMH])
    """[(speed_mps, a_max_mps2 > 0, a_min_mps2 < 0), ...], linear in speed, constant outside;
    speeds strictly increasing."""
    kp_per_s: bounded(0, 20) = 2.0
    """Proportional gain: acceleration per speed error [1/s]."""
    ki_per_s2: bounded(0, 10) = 0.05
    """Integral gain [1/s^2]; the integrator is frozen while the command is saturated."""
    lookahead_coasting: StrictBool = True
    lookahead_decel_mps2: bounded(0.05, 3) = 0.5
    lookahead_min_speed_mps: NonNegative = 50 / 3.6
    overspeed_mps: bounded(0, 10) = 5 / 3.6
    overspeed_min_speed_mps: NonNegative = 50 / 3.6
    overspeed_return: Literal["coast", "brake"] = "coast"
    """Above the target where no overspeed is allowed (not downhill, or a low target), and
    when returning to the target needs less than the engine's drag: 'coast' back along the
    drag curve, or 'brake' back to the target at up to the deceleration limit (VECTO 3.0.1,
    whose underloaded drive action then becomes a brake action to the target). Whether
    overspeed is allowed is decided on the step's own grade, as in VECTO: with 'brake' the
    truck brakes its overspeed away at the bottom of a dip, before the climb (not while it
    coasts ahead of a lower target)."""
    stop_clutch_speed_mps: bounded(0, 10) = 10 / 3.6
    """Below this speed while braking, the clutch opens once the engine would stall."""

    @model_validator(mode="after")
    def _table(self):
        v = [row[0] for row in self.accel_table]
        if not v:
            raise ValueError("driver.accel_table needs at least one row")
        if any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("driver.accel_table speeds must increase from row to row")
        return self


class SimOptions(Model):
    """Numerical and modelling switches."""

    dt_max_s: bounded(0.001, 2) = 0.5
    """Longest time step [s]."""
    ds_max_m: bounded(0.01, 50) = 2.0
    """Longest distance step [m]: dt = min(dt_max, ds_max / v)."""
    rotating_inertia: StrictBool = True
    """Include the wheels' and engine's rotating inertia (the paper's Q_i)."""
    driveline_losses: Literal["maps", "paper"] = "maps"
    """'maps': per-gear and axle efficiencies or loss maps (the paper's Q_m); 'paper': the
    constant eta_cx (gearbox) and eta_diff (differential) of Eq. 7."""
    tyre_slip: StrictBool = True
    """Longitudinal tyre slip from the slip stiffness (Eq. 12 with a variable e)."""
    clutch_loss: StrictBool = True
    """Launch clutch slip dissipates T (w_engine - w_gearbox); False conserves power (VECTO)."""
    dynamic_full_load: StrictBool = True
    """Limit the engine to its dynamic (PT1) full load when ``engine.pt1_time_constant`` is
    given (VECTO notes, Sect. 4.2); False: the stationary full load at once."""
    aero_trailer_share: bounded(0, 1) = 0.5
    shift_check_interval_s: bounded(0, 2) = 0.1
    """How often the gearbox controller evaluates its up/downshift rules [s] (a TCU's cycle;
    emergency shifts at the engine's speed limits are checked every step)."""
    min_shift_interval_s: bounded(0, 20) | None = None
    """Overrides the driveline's minimum time between shift starts when given [s]."""
    max_rows: bounded_int(1000, 50_000_000) = 5_000_000


# -------------------------------------------------------------------------------------------
# Strategies: Python objects that prepare what the compiled hook needs
# -------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class StrategyPlan:
    """What a strategy hands the kernel: its kind, parameters and a plan over distance."""

    kind: int
    params: np.ndarray
    plan_s: np.ndarray = field(default_factory=lambda: np.zeros(2))
    plan_f: np.ndarray = field(default_factory=lambda: np.zeros(2))


class Strategy:
    """Base of energy-management strategies. ``prepare`` may look at the whole route."""

    name = "none"

    def prepare(self, truck: Truck, route: Route, driver: Driver,
                options: SimOptions) -> StrategyPlan:
        return StrategyPlan(K.STRAT_NONE, np.zeros(4))


class NoAssist(Strategy):
    """The e-axle gives no force (a conventional truck)."""

    name = "none"


class PaperStrategy(Strategy):
    """The paper's strategy (Eqs. 16-20): P_em = P_r - P_c. The engine holds the flat-road
    power P_c (Eq. 14) and the trailer motor supplies the road load P_r (air, rolling,
    grade) beyond it: traction on hills, braking assist on downhills.

    The paper defines it at constant speed only. hatsim reads it as: the engine holds the
    flat-road load at the current speed and the motor gives the rest of the road load (the
    grade's part). At the cruise speed this is P_r - P_c exactly. Away from it:

    - ``assist_acceleration`` False (default): the driver's accelerations are the engine's.
    - True: the motor also takes the accelerations. A launch from half the cruise speed then
      asks the motor for m a v, about 400 kW for 40 t at 0.5 m/s^2 and 70 km/h.
    - Below ``min_speed_fraction`` of the cruise speed (launches, stops), the e-axle gives
      nothing and the engine drives alone.
    - It acts in the driver's drive mode only: while the driver coasts ahead of a lower
      target, brakes, or shifts, the e-axle gives nothing (no regeneration in the service
      brake's place; a strategy that regenerates there is a separate one)."""

    name = "paper"

    def __init__(self, min_speed_fraction: float = 0.5, assist_acceleration: bool = False):
        if not is_number(min_speed_fraction) or not 0 < min_speed_fraction <= 1:
            raise HatsimInputError(f"min_speed_fraction = {min_speed_fraction!r} is outside "
                                   "the allowed range (0, 1]", field="min_speed_fraction")
        if not isinstance(assist_acceleration, bool):
            raise HatsimInputError(f"assist_acceleration = {assist_acceleration!r} must be "
                                   "true or false", field="assist_acceleration")
        self.min_speed_fraction = min_speed_fraction
        self.assist_acceleration = assist_acceleration

    def prepare(self, truck, route, driver, options):
        # sp[0] is unused: the flat-road load is evaluated by the kernel at each step's speed
        v = driver.cruise_speed_mps
        return StrategyPlan(K.STRAT_PAPER, np.array([0.0, self.min_speed_fraction * v,
                                                     1.0 if self.assist_acceleration else 0.0,
                                                     0.0]))


class PlannedForce(Strategy):
    """Follow a trailer wheel-force plan over distance (what predictive optimisers produce)."""

    name = "plan"

    def __init__(self, distance_m, force_n):
        s = np.asarray(distance_m, float)
        f = np.asarray(force_n, float)
        if s.ndim != 1 or s.shape != f.shape or s.size < 2 or np.any(np.diff(s) <= 0):
            raise HatsimInputError("plan needs matching 1-D distance_m (strictly increasing) "
                                   "and force_n arrays of at least 2 points", field="plan")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(f))):
            raise HatsimInputError("plan distance_m and force_n must be finite numbers",
                                   field="plan")
        self.s, self.f = s, f

    def prepare(self, truck, route, driver, options):
        return StrategyPlan(K.STRAT_PLAN, np.zeros(4), self.s, self.f)


STRATEGIES = {"none": NoAssist, "paper": PaperStrategy}


def strategy_by_name(name: str, **params) -> Strategy:
    """The strategy called ``name``, built with ``params`` (its constructor's arguments)."""
    if not isinstance(name, str) or name not in STRATEGIES:
        raise HatsimInputError(f"unknown strategy {name!r}; allowed: "
                               f"{', '.join(sorted(STRATEGIES))}", field="strategy")
    cls = STRATEGIES[name]
    allowed = [p.name for p in inspect.signature(cls).parameters.values()
               if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise HatsimInputError(f"strategy {name!r} has no parameter {unknown[0]!r} (allowed: "
                               f"{', '.join(allowed) or 'none'})", field=unknown[0])
    return cls(**params)


# -------------------------------------------------------------------------------------------
# Result
# -------------------------------------------------------------------------------------------

COLUMNS = {
    K.O_T: "time_s", K.O_DT: "dt_s", K.O_S: "distance_m", K.O_V: "speed_mps",
    K.O_VT: "target_speed_mps", K.O_A: "accel_mps2", K.O_GRADE: "grade", K.O_Z: "elevation_m",
    K.O_GEAR: "gear", K.O_CLUTCH: "clutch", K.O_WE: "engine_speed_radps",
    K.O_TE: "engine_torque_nm", K.O_PE: "engine_power_w", K.O_PAUX: "aux_power_w",
    K.O_PFLY: "engine_inertia_power_w", K.O_TEM: "em_torque_nm", K.O_PEM: "em_power_w",
    K.O_PEM_EL: "em_electric_power_w", K.O_PBRAKE: "brake_power_w",
    K.O_PAERO: "aero_power_w", K.O_PROLL: "rolling_power_w", K.O_PGRADE: "grade_power_w",
    K.O_PKIN: "inertia_power_w", K.O_PLGB: "gearbox_loss_w", K.O_PLAX: "axle_loss_w",
    K.O_PLEM: "eaxle_loss_w", K.O_PLCL: "clutch_loss_w", K.O_PSLIP: "slip_loss_w",
    K.O_PLRET: "retarder_loss_w",
    K.O_N1: "n1_n", K.O_N2: "n2_n", K.O_N3: "n3_n", K.O_E2: "slip_drive", K.O_E3: "slip_trailer",
    K.O_TRAC: "traction_limited", K.O_LIMITED: "speed_not_held", K.O_MODE: "driver_mode",
    K.O_F2: "tractor_force_n", K.O_F3: "trailer_force_n",
}
INT_COLUMNS = ("gear", "clutch", "driver_mode")
BOOL_COLUMNS = ("traction_limited", "speed_not_held")
MODE_NAMES = {K.MODE_STAND: "stand", K.MODE_DRIVE: "drive", K.MODE_COAST: "coast",
              K.MODE_BRAKE: "brake", K.MODE_SHIFT: "shift"}


@dataclass
class Result:
    """A simulation's time series (``df``, SI units) and KPIs (``kpis``)."""

    df: pd.DataFrame
    kpis: dict
    truck: Truck
    route: Route
    driver: Driver
    options: SimOptions
    strategy: str

    def energy_balance(self) -> dict:
        """Trip energies [J] of every source and sink and the relative residual."""
        return energy_balance(self.df)


def _e(df, col, sign=None):
    p = df[col].to_numpy()
    dt = df["dt_s"].to_numpy()
    if sign == "pos":
        p = np.maximum(p, 0)
    elif sign == "neg":
        p = np.minimum(p, 0)
    return float(np.sum(p * dt))


def energy_balance(df: pd.DataFrame) -> dict:
    """Sources (engine, e-axle shaft) against sinks over the trip [J].

    engine + motor = kinetic (incl. wheels) + engine flywheel + potential + aero + rolling +
    brakes + gearbox + axle + retarder + e-axle reduction + clutch + tyre slip + auxiliaries.
    """
    src = _e(df, "engine_power_w") + _e(df, "em_power_w")
    sinks = {c: _e(df, c) for c in ("inertia_power_w", "engine_inertia_power_w",
                                    "grade_power_w", "aero_power_w", "rolling_power_w",
                                    "brake_power_w", "gearbox_loss_w", "axle_loss_w",
                                    "eaxle_loss_w", "clutch_loss_w", "slip_loss_w",
                                    "retarder_loss_w", "aux_power_w")}
    total = sum(sinks.values())
    scale = max(_e(df, "engine_power_w", "pos") + _e(df, "em_power_w", "pos"), 1.0)
    return {"sources_j": src, "sinks_j": total, "terms_j": sinks,
            "residual_rel": (src - total) / scale}


def compute_kpis(df: pd.DataFrame, truck: Truck, route: Route) -> dict:
    """KPIs of a time series (energies in kWh, powers in kW, as the key names say)."""
    dt = df["dt_s"].to_numpy()
    t = float(np.sum(dt))
    dist = float(df["distance_m"].iloc[-1] - route.distance_m[0]) if len(df) else 0.0
    moving = df["speed_mps"].to_numpy() > 0.1
    err = (df["speed_mps"] - df["target_speed_mps"]).to_numpy()
    drive = df["driver_mode"].to_numpy() == K.MODE_DRIVE
    k = {
        "trip_time_s": t,
        "distance_km": dist / 1000.0,
        "mean_speed_kmh": 3.6 * dist / t if t > 0 else 0.0,
        "speed_error_rms_kmh": 3.6 * float(np.sqrt(np.sum(err[drive] ** 2 * dt[drive]) /
                                                   max(np.sum(dt[drive]), 1e-9))),
        "engine_energy_pos_kwh": _e(df, "engine_power_w", "pos") / J_PER_KWH,
        "engine_energy_neg_kwh": _e(df, "engine_power_w", "neg") / J_PER_KWH,
        "em_energy_pos_kwh": _e(df, "em_power_w", "pos") / J_PER_KWH,
        "em_energy_neg_kwh": _e(df, "em_power_w", "neg") / J_PER_KWH,
        "em_electric_energy_pos_kwh": _e(df, "em_electric_power_w", "pos") / J_PER_KWH,
        "em_electric_energy_neg_kwh": _e(df, "em_electric_power_w", "neg") / J_PER_KWH,
        "brake_energy_kwh": _e(df, "brake_power_w") / J_PER_KWH,
        "aero_energy_kwh": _e(df, "aero_power_w") / J_PER_KWH,
        "rolling_energy_kwh": _e(df, "rolling_power_w") / J_PER_KWH,
        "grade_energy_kwh": _e(df, "grade_power_w") / J_PER_KWH,
        "aux_energy_kwh": _e(df, "aux_power_w") / J_PER_KWH,
        "gearbox_loss_kwh": _e(df, "gearbox_loss_w") / J_PER_KWH,
        "axle_loss_kwh": _e(df, "axle_loss_w") / J_PER_KWH,
        "eaxle_loss_kwh": _e(df, "eaxle_loss_w") / J_PER_KWH,
        "clutch_loss_kwh": _e(df, "clutch_loss_w") / J_PER_KWH,
        "slip_loss_kwh": _e(df, "slip_loss_w") / J_PER_KWH,
        "retarder_loss_kwh": _e(df, "retarder_loss_w") / J_PER_KWH,
        "peak_engine_power_kw": float(df["engine_power_w"].max()) / 1000.0,
        "peak_em_power_kw": float(df["em_power_w"].max()) / 1000.0,
        "min_em_power_kw": float(df["em_power_w"].min()) / 1000.0,
        "peak_em_torque_nm": float(df["em_torque_nm"].max()),
        "min_em_torque_nm": float(df["em_torque_nm"].min()),
        "time_traction_limited_s": float(np.sum(dt[df["traction_limited"].to_numpy() > 0])),
        "time_speed_not_held_s": float(np.sum(dt[df["speed_not_held"].to_numpy() > 0])),
        "gear_shifts": int(np.sum(np.diff(df["gear"].to_numpy()[moving]) != 0)),
        "max_speed_kmh": float(df["speed_mps"].max()) * 3.6,
        "mass_kg": truck.mass_kg,
        "payload_kg": truck.trailer.payload_kg,
    }
    return k


# -------------------------------------------------------------------------------------------
# Assembly
# -------------------------------------------------------------------------------------------

def _validated(model, value, name):
    if value is None:
        return model()
    if isinstance(value, model):
        return value
    if isinstance(value, dict):
        try:
            return model.model_validate(value)
        except ValidationError as exc:
            raise from_validation_error(exc, source=name) from None
    raise HatsimInputError(f"{name} must be a {model.__name__} or a dict", field=name)


def kernel_route(route: Route, cruise_mps: float):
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


def _engine_arrays(truck: Truck):
    eng = truck.engine if truck.engine is not None else generic_engine()
    # writable copies: the kernel is compiled for writable arrays here
    return (eng, *(np.array(a) for a in engine_curves(eng)))


@lru_cache(maxsize=16)
def _loss_tables(driveline_json: str, max_rpm: float, tmax: float, dmax: float):
    """Gear and axle loss tables of a driveline (read-only, cached: studies that simulate
    one truck many times build them once; on a VECTO truck they cost ~35 ms)."""
    dlin = Driveline.model_validate_json(driveline_json)
    gt = dl.gear_tables(dlin, max_rpm, tmax, dmax)
    at = dl.axle_table(dlin, max_rpm, tmax, dmax)
    for t in (gt, at):
        for a in t:
            a.setflags(write=False)
    return gt, at


def build_kernel_inputs(truck: Truck, route: Route, strategy: Strategy, driver: Driver,
                        options: SimOptions):
    """All arrays and the parameter vector of :func:`hatsim._kernel.run_kernel`."""
    eng, fl_w, fl_t, dr_w, dr_t = _engine_arrays(truck)
    dlin = truck.driveline
    if options.driveline_losses == "paper":
        dlin = dlin.model_copy(update={
            "gears": [g.model_copy(update={"efficiency": dlin.gearbox_efficiency,
                                           "loss_map": None}) for g in dlin.gears],
            "axle_efficiency": dlin.differential_efficiency, "axle_loss_map": None})
    tmax = float(np.max(fl_t))
    dmax = float(np.max(np.abs(dr_t)))
    gt, at = _loss_tables(dlin.model_dump_json(), eng.max_speed_rpm * 1.25, tmax, dmax)
    fl = np.asarray(eng.full_load, float)
    ch = engine_characteristics(fl[:, 0], fl[:, 1], eng.idle_speed_rpm)
    dn_n, dn_t = np.asarray(ch.shift_down, float).T
    up_n, up_t = np.asarray(ch.shift_up, float).T

    P = np.zeros(K.N_PARAMS)
    P[K.P_MASS] = truck.mass_kg
    P[K.P_MRED] = truck.wheel_reduced_mass_kg if options.rotating_inertia else 0.0
    P[K.P_G] = truck.gravity_mps2
    P[K.P_RHO] = truck.aero.air_density_kg_m3
    for ia_, ib_, ty in ((K.P_RR_A1, K.P_RR_B1, truck.tyres_front),
                         (K.P_RR_A2, K.P_RR_B2, truck.tyres_drive),
                         (K.P_RR_A3, K.P_RR_B3, truck.tyres_trailer)):
        P[ia_], P[ib_] = ty.rr_a, ty.rr_b
    P[K.P_R2] = truck.tyres_drive.rolling_radius_m
    P[K.P_R3] = truck.tyres_trailer.rolling_radius_m
    P[K.P_MU2] = truck.tyres_drive.mu_peak
    P[K.P_MU3] = truck.tyres_trailer.mu_peak
    P[K.P_CS2] = truck.tyres_drive.slip_stiffness
    P[K.P_CS3] = truck.tyres_trailer.slip_stiffness
    P[K.P_SLIP_ON] = 1.0 if options.tyre_slip else 0.0
    P[K.P_AERO_H] = truck.aero.centre_of_pressure_height_m
    P[K.P_AERO_SHARE] = options.aero_trailer_share
    P[K.P_W_IDLE] = eng.idle_speed_rpm * RPM_TO_RADPS
    P[K.P_W_UP_EMERG] = min(ch.emergency_upshift_rpm, eng.max_speed_rpm) * RPM_TO_RADPS
    P[K.P_W_SLIP] = ch.clutch_slip_speed_rpm * RPM_TO_RADPS
    P[K.P_I_ENG] = eng.inertia_kgm2 if options.rotating_inertia else 0.0
    P[K.P_P_AUX] = eng.aux_power_w
    P[K.P_AXLE_RATIO] = dlin.axle_ratio
    P[K.P_T_INTERRUPT] = dlin.shift_interruption_s
    P[K.P_T_MIN_SHIFT] = (options.min_shift_interval_s if options.min_shift_interval_s
                          is not None else dlin.min_shift_interval_s)
    P[K.P_T_SHIFT_CHECK] = options.shift_check_interval_s
    P[K.P_RESERVE] = dlin.torque_reserve
    P[K.P_START_GEAR] = dlin.start_gear
    P[K.P_CLUTCH_LOSS] = 1.0 if options.clutch_loss else 0.0
    ea = truck.eaxle
    P[K.P_EM_ON] = 1.0 if ea.enabled else 0.0
    P[K.P_EM_TMAX] = ea.max_torque_nm
    P[K.P_EM_PMAX] = ea.max_power_w
    P[K.P_EM_WMAX] = ea.max_speed_rpm * RPM_TO_RADPS
    P[K.P_EM_RATIO] = ea.reduction_ratio
    P[K.P_EM_ETA_DRIVE] = ea.drive_efficiency
    P[K.P_EM_ETA_ELEC] = ea.electric_efficiency
    P[K.P_DT_MAX] = options.dt_max_s
    P[K.P_DS_MAX] = options.ds_max_m
    P[K.P_KP] = driver.kp_per_s
    P[K.P_KI] = driver.ki_per_s2
    P[K.P_LAC_ON] = 1.0 if driver.lookahead_coasting else 0.0
    P[K.P_LAC_DEC] = driver.lookahead_decel_mps2
    P[K.P_LAC_VMIN] = driver.lookahead_min_speed_mps
    P[K.P_OVERSPEED] = driver.overspeed_mps
    P[K.P_OVERSPEED_VMIN] = driver.overspeed_min_speed_mps
    P[K.P_OVS_BRAKE] = 1.0 if driver.overspeed_return == "brake" else 0.0
    P[K.P_STOP_CLUTCH_V] = driver.stop_clutch_speed_mps
    ret = dlin.retarder
    if ret is not None:
        P[K.P_RET] = K.RET_SECONDARY if ret.position == "secondary" else K.RET_PRIMARY
        P[K.P_RET_RATIO] = ret.ratio
        rl = np.asarray(ret.loss, float)
    else:
        rl = np.array([[0.0, 0.0], [1.0, 0.0]])
    if options.dynamic_full_load and eng.pt1_time_constant:
        pt1 = np.asarray(eng.pt1_time_constant, float)
        P[K.P_PT1_ON] = 1.0
    else:
        pt1 = np.array([[0.0, 0.0], [1.0, 0.0]])

    plan = strategy.prepare(truck, route, driver, options)
    if plan.kind != K.STRAT_NONE and not (ea.enabled and ea.max_power_w > 0
                                          and ea.max_torque_nm > 0):
        why = "disabled" if not ea.enabled else "without power or torque"
        raise HatsimInputError(f"strategy {strategy.name!r} drives the trailer's e-axle, but the "
                               f"truck's e-axle is {why} (eaxle.enabled, max_power_w, "
                               "max_torque_nm); use strategy 'none' for a conventional truck",
                               field="strategy")
    P[K.P_STRATEGY] = plan.kind

    vt, stop = kernel_route(route, driver.cruise_speed_mps)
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
    vt_env = np.ascontiguousarray(vt + np.where(downhill, driver.overspeed_mps, 0.0))
    eb, ec, bind = K.brake_envelope(route.distance_m.astype(float), vt_env, stop, d0_v, d0_d,
                                    driver.lookahead_decel_mps2)
    moving_speed = max(min(driver.cruise_speed_mps, float(np.max(vt))), 1.0)
    P[K.P_T_END_MAX] = 20.0 * route.length_m / moving_speed + float(np.sum(stop)) + 600.0

    cda_v, cda_t = cd_area_curve(truck)

    geom = np.array(axle_geometry(truck), float)
    c = np.ascontiguousarray
    arrays = dict(
        P=P, sg=c(route.distance_m, float), zg=c(route.elevation_m, float),
        grade_g=c(route.grade, float), vt_g=vt, vt_env=vt_env, stop_g=stop, eb=eb, ec=ec, bind=bind,
        d0_v=d0_v, d0_d=d0_d, acc_v=c(acc[:, 0]), acc_max=c(acc[:, 1]), acc_min=c(acc[:, 2]),
        cda_v=cda_v, cda_t=cda_t, fl_w=c(fl_w), fl_t=c(fl_t), dr_w=c(dr_w), dr_t=c(dr_t),
        ratios=np.array([g.ratio for g in dlin.gears], float),
        wg=c(gt.speed_grid_radps), tg=c(gt.torque_out_grid_nm), tab=c(gt.table_nm),
        awg=c(at.speed_grid_radps), atg=c(at.torque_out_grid_nm), atab=c(at.table_nm),
        w_up_t=c(up_n * RPM_TO_RADPS), w_up_T=c(up_t), w_dn_t=c(dn_n * RPM_TO_RADPS),
        w_dn_T=c(dn_t), sp=c(plan.params, float), plan_s=c(plan.plan_s, float),
        plan_f=c(plan.plan_f, float), geom=geom, pt1_w=c(pt1[:, 0] * RPM_TO_RADPS),
        pt1_tau=c(pt1[:, 1]), ret_w=c(rl[:, 0] * RPM_TO_RADPS), ret_t=c(rl[:, 1]))
    return arrays, eng


def simulate(truck: Truck, route: Route, strategy: Strategy | str = "none",
             driver: Driver | dict | None = None,
             options: SimOptions | dict | None = None) -> Result:
    """Simulate ``truck`` following ``driver`` over ``route`` with an e-axle ``strategy``.

    Parameters
    ----------
    truck : Truck
    route : Route
    strategy : Strategy or str
        'none', 'paper', or a :class:`Strategy` instance.
    driver : Driver or dict, optional
    options : SimOptions or dict, optional

    Returns
    -------
    Result
        ``df``: one row per step (SI units; power columns are step means), ``kpis``: trip KPIs.
        A truck that cannot hold the target speed slows down; ``speed_not_held`` and the KPI
        ``time_speed_not_held_s`` say so. If the trip cannot be finished (for example a grade
        the truck cannot climb), the KPI ``completed`` is False.
    """
    if not isinstance(truck, Truck):
        raise HatsimInputError(f"truck must be a hatsim Truck (e.g. hatsim.preset('generic_40t'))"
                               f", not {type(truck).__name__}", field="truck")
    if not isinstance(route, Route):
        raise HatsimInputError(f"route must be a hatsim Route (Route, Route.from_grade, "
                               f"paper_profile, read_vdri), not {type(route).__name__}",
                               field="route")
    driver = _validated(Driver, driver, "driver")
    options = _validated(SimOptions, options, "options")
    if isinstance(strategy, str):
        strategy = strategy_by_name(strategy)
    elif not isinstance(strategy, Strategy):
        raise HatsimInputError(f"strategy must be a name ({', '.join(sorted(STRATEGIES))}) or a "
                               f"Strategy, not {type(strategy).__name__}", field="strategy")
    arrays, eng = build_kernel_inputs(truck, route, strategy, driver, options)
    # rows: distance steps plus standing and slow time steps; grown if a trip needs more
    n_rows = min(int(2.5 * route.length_m / options.ds_max_m
                     + float(np.sum(route.stop_s)) / options.dt_max_s + 10_000),
                 options.max_rows)
    while True:
        out = np.zeros((n_rows, K.N_OUT))
        n = K.run_kernel(out=out, **arrays)
        if n < n_rows:
            break
        if n_rows >= options.max_rows:
            raise HatsimInputError(f"the trip needs more than options.max_rows = "
                                   f"{options.max_rows} steps; raise it or the step lengths",
                                   field="options.max_rows")
        n_rows = min(4 * n_rows, options.max_rows)
    data = out[:n]
    df = pd.DataFrame({name: data[:, col] for col, name in COLUMNS.items()})
    for c in INT_COLUMNS:
        df[c] = df[c].astype(np.int16)
    for c in BOOL_COLUMNS:
        df[c] = df[c] > 0.5
    fuel, outside = engine_fuel_rate_g_per_s(eng, df["engine_speed_radps"].to_numpy(),
                                             df["engine_torque_nm"].to_numpy(),
                                             return_out_of_map=True)
    df["fuel_rate_g_per_s"] = fuel
    # operating points outside the fuel map, where the fuel is read on its edge (FuelMap)
    df["fuel_map_outside"] = np.asarray(outside, dtype=bool).reshape(-1)
    kpis = compute_kpis(df, truck, route)
    kpis.update(fuel_kpis(df, truck, kpis["distance_km"]))
    kpis["fuel_map_outside_s"] = float(np.sum(df["dt_s"].to_numpy()[df["fuel_map_outside"]]))
    end_s = float(df["distance_m"].iloc[-1]) if n else 0.0
    kpis["completed"] = bool(n and end_s >= route.distance_m[-1] - 0.5)
    kpis["steps"] = int(n)
    kpis["strategy"] = strategy.name
    bal = energy_balance(df)
    kpis["energy_balance_residual"] = bal["residual_rel"]
    return Result(df=df, kpis=kpis, truck=truck, route=route, driver=driver, options=options,
                  strategy=strategy.name)


def fuel_kpis(df: pd.DataFrame, truck: Truck, distance_km: float,
              density_kg_per_l: float | None = None, co2_per_kg: float | None = None) -> dict:
    """Fuel and CO2 totals and per km / per tonne-km from ``fuel_rate_g_per_s``."""
    rho = density_kg_per_l or DIESEL_DENSITY_KG_PER_L
    co2f = co2_per_kg or CO2_PER_KG_DIESEL
    g = float(np.sum(df["fuel_rate_g_per_s"].to_numpy() * df["dt_s"].to_numpy()))
    km = max(distance_km, 1e-9)
    payload_t = truck.trailer.payload_kg / 1000.0
    litres = fuel_kg_to_litres(g / 1000.0, rho)
    co2_kg = co2_kg_from_fuel_kg(g / 1000.0, co2f)
    out = {
        "fuel_g": g, "fuel_kg": g / 1000.0, "fuel_l": litres,
        "fuel_g_per_km": g / km, "fuel_l_per_100km": litres / km * 100.0,
        "co2_kg": co2_kg, "co2_g_per_km": co2_kg * 1000.0 / km,
        "fuel_density_kg_per_l": rho, "co2_per_kg_fuel": co2f,
    }
    if payload_t > 0:
        out["fuel_g_per_tkm"] = g / km / payload_t
        out["co2_g_per_tkm"] = g * co2f / km / payload_t
    return out
