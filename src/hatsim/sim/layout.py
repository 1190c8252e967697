"""One declaration of what the compiled simulation holds: parameters, tables, state, the step's
working values and the output columns, each with its unit and meaning.

Everything else is derived from the lists below, nothing is kept in step by hand:

- :data:`PARAMS_DTYPE`: one numpy record of scalar parameters, nested by component
  (``p.engine.idle_speed_radps``); the compiled code reads it by field name.
- :data:`TABLE_GROUPS`: the arrays (curves, loss tables, the road), grouped by component,
  packed by :mod:`hatsim.sim.tables` into two flat buffers and unpacked inside compiled code
  into a namedtuple of namedtuples (``tb.engine.full_load_torque_nm``).
- :data:`STATE_DTYPE`: what a component carries from one step to the next.
- :data:`STEP_DTYPE`: the step's working values passed between the phases of the loop; a
  strategy sees this record when it decides.
- :data:`OUTPUT_DTYPE`: the time series, one record per step; its field names are the columns
  of :attr:`hatsim.Result.df`, its units and meanings :data:`COLUMN_UNITS` and
  :data:`COLUMN_DOCS`.

Adding a component is adding its block to each list it needs (and its module under
:mod:`hatsim.sim.components`); the other components do not change.
"""

from __future__ import annotations

from collections import namedtuple
from typing import NamedTuple

import numpy as np

from hatsim.physics import battery as battery_physics
from hatsim.physics import emotor, fuel_lookup


class Field(NamedTuple):
    """A scalar of a record: name, unit, meaning and numpy type (``f8``, ``i8``, ``i2``,
    ``?``)."""

    name: str
    unit: str
    doc: str
    dtype: str = "f8"


class Table(NamedTuple):
    """An array of a table group: name, dimensions, unit, meaning and numpy type."""

    name: str
    ndim: int
    unit: str
    doc: str
    dtype: str = "f8"


F = Field
T = Table

# --------------------------------------------------------------------------------------------
# Parameters (scalars), by component
# --------------------------------------------------------------------------------------------

PARAMS: dict[str, tuple[Field, ...]] = {
    "vehicle": (
        F("mass_kg", "kg", "total mass of tractor and trailer m (the paper's W1 + W2)"),
        F("inertial_mass_kg", "kg", "m plus the wheels' reduced mass (0 without rotating "
          "inertia)"),
        F("gravity_mps2", "m/s^2", "g"),
        F("air_density_kg_m3", "kg/m^3", "rho"),
    ),
    "axles": (
        F("rr_a1", "-", "rolling coefficient a of axle 1 (Eq. 6)"),
        F("rr_b1", "-", "rolling coefficient b of axle 1 (Eq. 6)"),
        F("rr_a2", "-", "rolling coefficient a of axle 2"),
        F("rr_b2", "-", "rolling coefficient b of axle 2"),
        F("rr_a3", "-", "rolling coefficient a of the trailer axles"),
        F("rr_b3", "-", "rolling coefficient b of the trailer axles"),
        F("radius2_m", "m", "rolling radius of the drive axle"),
        F("radius3_m", "m", "rolling radius of the trailer axles"),
        F("mu2", "-", "peak adhesion of the drive axle"),
        F("mu3", "-", "peak adhesion of the driven trailer axle"),
        F("driven_share3", "-", "share of the trailer group's load on its driven axles"),
        F("slip_stiffness2", "-", "normalised slip stiffness of the drive tyres"),
        F("slip_stiffness3", "-", "normalised slip stiffness of the trailer tyres"),
        F("tyre_slip", "-", "1: longitudinal slip e = (Fx/Fz)/C (Eq. 12), 0: none", "i8"),
        F("aero_height_m", "m", "height at which the drag acts"),
        F("aero_trailer_share", "-", "share of the drag acting on the trailer"),
        F("m_tractor_kg", "kg", "tractor mass (physics.axles.axle_geometry)"),
        F("m_trailer_kg", "kg", "trailer mass with payload"),
        F("wheelbase_m", "m", "tractor wheelbase"),
        F("tractor_cog_x_m", "m", "tractor centre of gravity behind axle 1"),
        F("tractor_cog_h_m", "m", "tractor centre of gravity height"),
        F("fifth_wheel_x_m", "m", "fifth wheel behind axle 1"),
        F("fifth_wheel_h_m", "m", "fifth wheel height"),
        F("kingpin_to_axle_m", "m", "kingpin to the trailer axle group's centre"),
        F("trailer_cog_x_m", "m", "trailer centre of gravity behind the kingpin"),
        F("trailer_cog_h_m", "m", "trailer centre of gravity height"),
    ),
    "engine": (
        F("idle_speed_radps", "rad/s", "idle speed, where the governor holds the engine"),
        F("max_speed_radps", "rad/s", "highest engine speed"),
        F("inertia_kgm2", "kg m^2", "flywheel inertia (0 without rotating inertia)"),
        F("aux_power_w", "W", "constant auxiliary load at the crankshaft"),
        F("pt1", "-", "1: dynamic (PT1) full load, 0: stationary", "i8"),
        F("full_load_idle_power_w", "W", "stationary full-load power at idle, the floor of "
          "the dynamic full load"),
        F("torque_span_nm", "N m", "highest full-load torque less the lowest drag torque"),
    ),
    "gearbox": (
        F("axle_ratio", "-", "final drive ratio"),
        F("interruption_s", "s", "traction interruption of a shift"),
        F("min_shift_interval_s", "s", "least time between the starts of two shifts"),
        F("shift_check_interval_s", "s", "how often the shift rules run"),
        F("torque_reserve", "-", "reserve asked of early upshifts and of the launch gear"),
        F("start_gear", "-", "gear to launch in (1-based); 0 chooses it", "i8"),
        F("emergency_upshift_radps", "rad/s", "engine speed that forces an upshift"),
        F("clutch_slip_speed_radps", "rad/s", "gearbox input speed below which the clutch "
          "slips"),
        F("clutch_loss", "-", "1: a slipping clutch dissipates T (w_e - w_in)", "i8"),
    ),
    "brakes": (
        F("retarder", "-", "0 none, 1 secondary (cardan shaft), 2 primary (gearbox input)",
          "i8"),
        F("retarder_ratio", "-", "retarder rotor speed per shaft speed"),
    ),
    "eaxle": (
        F("on", "-", "1: the trailer's e-axle can act", "i8"),
        F("max_torque_nm", "N m", "motor torque limit"),
        F("max_power_w", "W", "motor power limit"),
        F("max_speed_radps", "rad/s", "motor speed limit"),
        F("ratio", "-", "reduction ratio motor to wheels"),
        F("drive_efficiency", "-", "reduction and differential efficiency"),
        F("electric_efficiency", "-", "motor and inverter efficiency (constant model)"),
        F("loss_model", "-", "1: the motor's loss model and thermal limit (tables 'motor'), "
          "0: constant efficiencies", "i8"),
        F("disconnect", "-", "1: asked for no force the motor is disconnected", "i8"),
    ),
    "driver": (
        F("kp_per_s", "1/s", "proportional gain of the speed controller"),
        F("ki_per_s2", "1/s^2", "integral gain of the speed controller"),
        F("lookahead", "-", "1: look-ahead coasting", "i8"),
        F("lookahead_decel_mps2", "m/s^2", "look-ahead coasting deceleration"),
        F("lookahead_min_speed_mps", "m/s", "lowest speed at which look-ahead coasting starts"),
        F("overspeed_mps", "m/s", "overspeed allowed downhill"),
        F("overspeed_min_speed_mps", "m/s", "lowest target at which overspeed is allowed"),
        F("overspeed_brake", "-", "1: brake back to the target where no overspeed is "
          "allowed, 0: coast back", "i8"),
        F("stop_clutch_speed_mps", "m/s", "below this speed braking opens the clutch"),
        F("top_speed_mps", "m/s", "the truck's top speed: the engine's maximum speed in the "
          "top gear; no target or overspeed above it"),
    ),
    "battery": (
        F("on", "-", "1: the e-axle draws from the battery, 0: from an unlimited store", "i8"),
        F("soc_start", "-", "state of charge at the start of the trip"),
        F("aux_power_w", "W", "constant load on the trailer's DC bus"),
    ),
    "strategy": (
        F("active", "-", "1: the strategy decides the e-axle's force each step", "i8"),
        F("blended", "-", "1: the e-axle regenerates first where the driver brakes", "i8"),
        F("store_regen", "-", "1: regenerated energy charges the battery, 0: dissipated",
          "i8"),
    ),
    "sim": (
        F("dt_max_s", "s", "longest time step"),
        F("ds_max_m", "m", "longest distance step"),
        F("adaptive", "-", "1: long steps where nothing changes (SimOptions.adaptive_steps)",
          "i8"),
        F("dt_cruise_max_s", "s", "longest time step where nothing changes"),
        F("ds_cruise_max_m", "m", "longest distance step where nothing changes"),
        F("dt_launch_max_s", "s", "longest time step of a launch (adaptive steps)"),
        F("cruise_speed_tol_mps", "m/s", "a cruise step's speed within this of the target"),
        F("cruise_accel_tol_mps2", "m/s^2", "and the last step's acceleration within this"),
        F("t_end_max_s", "s", "time budget of the trip"),
    ),
}

# --------------------------------------------------------------------------------------------
# Tables (arrays), by component
# --------------------------------------------------------------------------------------------

TABLE_GROUPS: dict[str, tuple[Table, ...]] = {
    "road": (
        T("distance_m", 1, "m", "sample distances"),
        T("elevation_m", 1, "m", "elevation at the samples"),
        T("grade", 1, "-", "grade from each sample to the next"),
        T("target_mps", 1, "m/s", "target speed from each sample on (cruise and limit)"),
        T("plan_target_mps", 1, "m/s", "target the look-ahead plans for (plus the overspeed "
          "where the road falls)"),
        T("stop_s", 1, "s", "standing time at each sample"),
        T("brake_envelope_mps", 1, "m/s", "highest speed from which every lower target "
          "ahead is met braking"),
        T("coast_envelope_mps", 1, "m/s", "the same, coasting at the look-ahead "
          "deceleration"),
        T("coast_bind", 1, "-", "sample whose target binds the coasting envelope", "i8"),
    ),
    "driver": (
        T("brake_speed_mps", 1, "m/s", "speed grid of the braking distance table"),
        T("brake_distance_m", 1, "m", "D0(v) = int v/|a_min(v)| dv"),
        T("accel_speed_mps", 1, "m/s", "speeds of the acceleration limits"),
        T("accel_max_mps2", 1, "m/s^2", "highest acceleration"),
        T("accel_min_mps2", 1, "m/s^2", "lowest acceleration (< 0)"),
    ),
    "aero": (
        T("speed_mps", 1, "m/s", "speeds of the drag area curve"),
        T("cda_m2", 1, "m^2", "drag area C_x A"),
    ),
    "engine": (
        T("full_load_speed_radps", 1, "rad/s", "full-load curve speeds"),
        T("full_load_torque_nm", 1, "N m", "full-load curve torques"),
        T("drag_speed_radps", 1, "rad/s", "drag curve speeds"),
        T("drag_torque_nm", 1, "N m", "drag curve torques (<= 0)"),
        T("pt1_speed_radps", 1, "rad/s", "speeds of the PT1 time constant"),
        T("pt1_tau_s", 1, "s", "PT1 time constant"),
    ),
    "gearbox": (
        T("ratios", 1, "-", "gear ratios, first to last"),
        T("gear_speed_radps", 1, "rad/s", "input speed grid of the gear loss tables"),
        T("gear_torque_nm", 2, "N m", "output torque grid per gear"),
        T("gear_table_nm", 3, "N m", "input torque T_in(w_in, T_out) per gear"),
        T("axle_speed_radps", 1, "rad/s", "input speed grid of the axle loss table"),
        T("axle_torque_nm", 1, "N m", "output torque grid of the axle"),
        T("axle_table_nm", 2, "N m", "axle input torque T_in(w_in, T_out)"),
        T("up_speed_radps", 1, "rad/s", "upshift line speeds"),
        T("up_torque_nm", 1, "N m", "upshift line torques"),
        T("down_speed_radps", 1, "rad/s", "downshift line speeds"),
        T("down_torque_nm", 1, "N m", "downshift line torques"),
    ),
    "brakes": (
        T("retarder_speed_radps", 1, "rad/s", "retarder rotor speeds"),
        T("retarder_torque_nm", 1, "N m", "retarder rotor drag torque"),
    ),
    # the e-axle motor's loss model, ratings and thermal constants (hatsim.physics.emotor)
    "motor": (
        T("loss", 1, "", "k0..k4 and the field-weakening speed (emotor.L_*)"),
        T("ratings", 1, "", "peak and continuous torque and power, speeds (emotor.R_*)"),
        T("thermal", 1, "", "time constant, peak duration, derating band (emotor.TH_*)"),
    ),
    # the battery's equivalent circuit, as hatsim.physics.battery reads it
    "battery": tuple(T(name, 1, "", f"hatsim.physics.battery.PACK_TABLES: {doc}")
                     for name, doc in battery_physics.PACK_TABLES),
    # the engine's fuel map or Willans line, as hatsim.physics.fuel_lookup reads them
    "fuel": tuple(T(name, ndim, "", f"hatsim.physics.fuel_lookup.FUEL_TABLES: {name}",
                    np.dtype(dtype).str[1:])
                  for name, dtype, ndim in fuel_lookup.FUEL_TABLES),
}

# --------------------------------------------------------------------------------------------
# State carried from step to step, by component
# --------------------------------------------------------------------------------------------

STATE: dict[str, tuple[Field, ...]] = {
    "vehicle": (
        F("time_s", "s", "time at the end of the last step"),
        F("distance_m", "m", "distance travelled"),
        F("speed_mps", "m/s", "speed"),
        F("accel_prev_mps2", "m/s^2", "acceleration of the last step (load transfer)"),
        F("trailer_force_prev_n", "N", "net road force on the trailer tyres of the last "
          "step (load transfer)"),
        F("at_end", "-", "1: the trip is over", "i8"),
        F("started", "-", "1: the loop has begun the trip, so a call with this state goes "
          "on from where the last one stopped", "i8"),
    ),
    "engine": (
        F("speed_radps", "rad/s", "engine speed at the end of the last step"),
        F("power_prev_w", "W", "engine power of the last step (PT1 full load)"),
        F("dt_prev_s", "s", "length of the last step (PT1 full load)"),
        F("torque_prev_nm", "N m", "engine torque of the last step"),
    ),
    "gearbox": (
        F("gear", "-", "gear engaged or being shifted from (0-based)", "i8"),
        F("clutch", "-", "0 open, 1 slipping, 2 closed", "i8"),
        F("launch", "-", "1: the clutch slips in a launch from rest (until it locks)", "i8"),
        F("shift_left_s", "s", "time left of the traction interruption"),
        F("shift_target", "-", "gear being shifted into (0-based)", "i8"),
        F("shift_frac", "-", "share of the interruption left that this step takes"),
        F("last_shift_s", "s", "time the last shift or launch engagement started"),
        F("next_check_s", "s", "time the shift rules next run"),
    ),
    "battery": (
        F("soc", "-", "state of charge"),
    ),
    "eaxle": (
        F("thermal", "-", "the motor's normalised temperature (1: at its limit)"),
    ),
    "tyres": (
        F("slip2", "-", "longitudinal slip of the drive tyres"),
        F("slip3", "-", "longitudinal slip of the trailer tyres"),
    ),
    "driver": (
        F("integral_m", "m", "integral of the speed error"),
        F("latched", "-", "1: look-ahead coasting towards a lower target", "i8"),
        F("latch_s_m", "m", "where the look-ahead coasting ends"),
        F("latch_v_mps", "m/s", "target it coasts towards"),
        F("braking", "-", "1: braking along the braking envelope", "i8"),
        F("stand_left_s", "s", "time left standing at a stop"),
        F("stop_done", "-", "index of the last stop served", "i8"),
    ),
}

# --------------------------------------------------------------------------------------------
# The step's working values, passed from phase to phase (what a strategy sees)
# --------------------------------------------------------------------------------------------

STEP: tuple[Field, ...] = (
    # where the truck is
    F("seg", "-", "route sample the step starts in", "i8"),
    F("elevation_m", "m", "elevation at the step's start"),
    F("grade", "-", "grade of the step (mean slope of the elevation over it)"),
    F("slope_rad", "rad", "road angle atan(grade)"),
    F("target_mps", "m/s", "target speed here"),
    F("dt_s", "s", "step length"),
    # the driver
    F("mode", "-", "driver mode (MODE_* of hatsim.sim.components.driver)", "i8"),
    F("accel_cmd_mps2", "m/s^2", "acceleration the driver asks for"),
    F("accel_max_mps2", "m/s^2", "acceleration limit at this speed"),
    F("ref_speed_mps", "m/s", "speed the driver aims at"),
    F("upper_speed_mps", "m/s", "target plus the overspeed allowed here"),
    F("brake_envelope_mps", "m/s", "braking envelope here"),
    F("want_brake", "-", "1: braking towards a lower target", "i8"),
    F("overspeed_ok", "-", "1: overspeed allowed here (downhill)", "i8"),
    F("stop_ahead", "-", "sample of the stop being landed on, -1 none", "i8"),
    # road loads
    F("speed_mid_mps", "m/s", "predicted mid-step speed at the command"),
    F("aero_force_n", "N", "aerodynamic drag"),
    F("n1_n", "N", "normal load, axle 1"),
    F("n2_n", "N", "normal load, axle 2"),
    F("n3_n", "N", "normal load, trailer axles"),
    F("kingpin_fx_n", "N", "the tractor's pull on the trailer at the kingpin (> 0 pulling), "
      "from the last step's acceleration and trailer force: what a kingpin sensor reads"),
    F("rolling3_force_n", "N", "rolling resistance of the trailer axles"),
    F("rolling_force_n", "N", "rolling resistance of all axles"),
    F("grade_force_n", "N", "grade resistance"),
    F("resist_force_n", "N", "driving resistances (air, rolling, grade)"),
    F("flat_force_n", "N", "what the resistances would be on the flat at this speed"),
    F("demand_force_n", "N", "tractive force the driver asks for: m_in a_cmd + resistances"),
    # the e-axle and the split
    F("electric_draw_max_w", "W", "DC power the motor may draw (the battery's limits)"),
    F("electric_return_max_w", "W", "DC power the motor may return (the battery's limits)"),
    F("trailer_wheel_speed_mps", "m/s", "trailer wheels' tangential speed for the limits"),
    F("f3_max_n", "N", "highest e-axle wheel force (motor, adhesion)"),
    F("f3_min_n", "N", "lowest e-axle wheel force (<= 0: regenerating)"),
    F("f3_adhesion_n", "N", "adhesion limit of the driven trailer axle"),
    F("f3_draw_max_n", "N", "highest e-axle force whose DC power the battery can supply, the "
      "motor's no-load losses included (< 0: the motor must generate)"),
    F("trailer_force_n", "N", "e-axle wheel force"),
    F("pace_accel_mps2", "m/s^2", "acceleration a strategy that plans along a speed profile "
      "holds the driver to (set by its decision; no limit unless set): the command becomes "
      "min(driver's, this), never below min(driver's, 0)"),
    # the tractor
    F("drive_wheel_speed_mps", "m/s", "drive wheels' tangential speed at the mid-step"),
    F("tractor_demand_n", "N", "drive-axle force asked for: demand less the e-axle's"),
    F("accel_est_mps2", "m/s^2", "acceleration the truck has had, up to the command"),
    F("retarder_out_nm", "N m", "secondary retarder drag on the gearbox output"),
    F("in_shift", "-", "1: traction interrupted by a shift", "i8"),
    F("tractor_force_n", "N", "drive-axle force"),
    F("brake_force_n", "N", "service brake force"),
    F("gearbox_in_torque_nm", "N m", "gearbox input torque"),
    F("axle_in_torque_nm", "N m", "axle input torque"),
    F("engine_speed_end_radps", "rad/s", "engine speed at the step's end"),
    F("lock", "-", "1: a slipping clutch locks within the step", "i8"),
    F("slip_room_nm", "N m", "torque a slipping clutch leaves the engine to run up with"),
    F("limited", "-", "1: the engine's full load limits the step", "i8"),
    F("traction_limited", "-", "1: an axle is at its adhesion limit", "i8"),
    # integration
    F("accel_mps2", "m/s^2", "acceleration over the step"),
    F("speed_end_mps", "m/s", "speed at the step's end"),
    F("speed_mean_mps", "m/s", "mean speed over the step"),
    F("wheel2_mean_mps", "m/s", "drive wheels' mean tangential speed"),
    F("wheel3_mean_mps", "m/s", "trailer wheels' mean tangential speed"),
)

# --------------------------------------------------------------------------------------------
# Output columns (one record per step)
# --------------------------------------------------------------------------------------------

OUTPUTS: tuple[Field, ...] = (
    F("time_s", "s", "time at the end of the step"),
    F("dt_s", "s", "step length"),
    F("distance_m", "m", "distance at the end of the step"),
    F("speed_mps", "m/s", "speed at the end of the step"),
    F("target_speed_mps", "m/s", "target speed"),
    F("accel_mps2", "m/s^2", "acceleration over the step"),
    F("grade", "-", "grade of the step"),
    F("elevation_m", "m", "elevation at the end of the step"),
    F("gear", "-", "gear engaged (1-based), 0 in neutral or with the clutch open", "i2"),
    F("clutch", "-", "0 open, 1 slipping, 2 closed", "i2"),
    F("engine_speed_radps", "rad/s", "mean engine speed"),
    F("engine_torque_nm", "N m", "engine torque: clutch, auxiliaries and flywheel"),
    F("engine_power_w", "W", "engine power"),
    F("aux_power_w", "W", "auxiliary power"),
    F("engine_inertia_power_w", "W", "power into the engine's flywheel"),
    F("em_torque_nm", "N m", "e-axle motor torque"),
    F("em_power_w", "W", "e-axle motor shaft power"),
    F("em_electric_power_w", "W", "e-axle electric power (DC)"),
    F("em_loss_w", "W", "e-axle motor and inverter losses"),
    F("em_dump_power_w", "W", "regenerated power dissipated in a braking resistor"),
    F("em_thermal_state", "-", "the motor's normalised temperature (1: at its limit, the "
      "continuous rating applies)"),
    F("soc", "-", "battery state of charge at the end of the step"),
    F("battery_power_w", "W", "battery terminal power (> 0 discharging)"),
    F("battery_current_a", "A", "battery current (> 0 discharging)"),
    F("battery_loss_w", "W", "battery ohmic loss"),
    F("dc_aux_power_w", "W", "the trailer's auxiliary load on the DC bus, as served (shed "
      "where the battery cannot give it)"),
    F("battery_chemical_power_w", "W", "power leaving the battery's store, OCV I (the "
      "unlimited store's draw without a battery)"),
    F("brake_power_w", "W", "service brake power"),
    F("aero_power_w", "W", "aerodynamic drag power"),
    F("rolling_power_w", "W", "rolling resistance power"),
    F("grade_power_w", "W", "grade power (potential energy rate)"),
    F("inertia_power_w", "W", "kinetic energy rate, wheels included"),
    F("gearbox_loss_w", "W", "gearbox losses"),
    F("axle_loss_w", "W", "final drive losses"),
    F("eaxle_loss_w", "W", "e-axle reduction and differential losses"),
    F("clutch_loss_w", "W", "clutch slip losses"),
    F("slip_loss_w", "W", "tyre slip losses"),
    F("retarder_loss_w", "W", "retarder drag losses"),
    F("n1_n", "N", "normal load, axle 1"),
    F("n2_n", "N", "normal load, axle 2"),
    F("n3_n", "N", "normal load, trailer axles"),
    F("slip_drive", "-", "longitudinal slip of the drive tyres"),
    F("slip_trailer", "-", "longitudinal slip of the trailer tyres"),
    F("traction_limited", "-", "an axle is at its adhesion limit", "?"),
    F("speed_not_held", "-", "the engine's full load keeps the truck below its target", "?"),
    F("driver_mode", "-", "0 stand, 1 drive, 2 coast, 3 brake, 4 shift", "i2"),
    F("tractor_force_n", "N", "drive-axle force"),
    F("trailer_force_n", "N", "e-axle wheel force"),
    F("fuel_rate_g_per_s", "g/s", "fuel rate, from the engine's map or Willans line"),
    F("fuel_map_outside", "-", "the operating point lay outside the fuel map (read on its "
      "edge)", "?"),
)


# --------------------------------------------------------------------------------------------
# Derived: dtypes, names, units
# --------------------------------------------------------------------------------------------

def _record(fields) -> np.dtype:
    return np.dtype([(f.name, f.dtype) for f in fields], align=True)


def _nested(groups: dict[str, tuple[Field, ...]]) -> np.dtype:
    return np.dtype([(name, _record(fields)) for name, fields in groups.items()], align=True)


PARAMS_DTYPE = _nested(PARAMS)
STATE_DTYPE = _nested(STATE)
STEP_DTYPE = _record(STEP)
OUTPUT_DTYPE = _record(OUTPUTS)

COLUMNS = tuple(f.name for f in OUTPUTS)
COLUMN_UNITS = {f.name: f.unit for f in OUTPUTS}
COLUMN_DOCS = {f.name: f.doc for f in OUTPUTS}

TABLE_TUPLES = {group: namedtuple(f"{group.capitalize()}Tables", [t.name for t in tables])
                for group, tables in TABLE_GROUPS.items()}
TABLE_TUPLES["fuel"] = fuel_lookup.FuelTables
TABLE_TUPLES["battery"] = battery_physics.PackTables
TABLE_TUPLES["motor"] = emotor.MotorTables
"""One namedtuple class per table group."""
Tables = namedtuple("Tables", list(TABLE_GROUPS))
"""The unpacked tables: one namedtuple per group, ``tb.engine.full_load_torque_nm``."""


def table_list() -> list[tuple[str, str, Table]]:
    """Every table as (group, name, Table), in packing order."""
    return [(g, t.name, t) for g, tables in TABLE_GROUPS.items() for t in tables]


def new_params() -> np.ndarray:
    """A zeroed parameter record (a 1-element structured array)."""
    return np.zeros(1, PARAMS_DTYPE)


def new_state() -> np.ndarray:
    """A zeroed state record (a 1-element structured array)."""
    return np.zeros(1, STATE_DTYPE)


def new_step() -> np.ndarray:
    """A zeroed step record (a 1-element structured array)."""
    return np.zeros(1, STEP_DTYPE)
