"""The driver and the simulation's options: typed, validated parameter models.

They sit beside :mod:`hatsim.vehicle` (the truck) and :mod:`hatsim.road` (the road), apart
from the simulator, so that readers (scenario files, VECTO jobs) build them without
importing the simulation. Values are SI; a bad value raises
:class:`hatsim.errors.HatsimInputError` naming the field, the value and the allowed range.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from hatsim.errors import HatsimInputError
from hatsim.vehicle import Model, NonNegative, StrictBool, bounded, bounded_int

DEFAULT_ACCEL_KMH = ((0.0, 1.0, -1.0), (25.0, 1.0, -1.0), (50.0, 0.642857143, -1.0),
                     (60.0, 0.5, -0.5), (120.0, 0.5, -0.5))
"""Acceleration limits against speed of a heavy truck: VECTO's declaration-mode Truck.vacc
(VECTO 3.0.1, EUPL; ``shared/data/vecto/declaration/VACC/Truck.vacc``): v [km/h], a_max,
a_min [m/s^2]."""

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
    """Numerical and modelling switches of the time-domain simulation."""

    dt_max_s: bounded(0.001, 2) = 0.5
    """Longest time step [s]."""
    ds_max_m: bounded(0.01, 50) = 2.0
    """Longest distance step [m]: dt = min(dt_max, ds_max / v)."""
    adaptive_steps: StrictBool = True
    """Long steps where nothing changes: a steady cruise at the target (clutch
    closed, no shift, no limit reached), look-ahead coasting and standing at idle take steps
    of up to ``dt_cruise_max_s`` / ``ds_cruise_max_m``, ended where the target changes, an
    envelope is crossed, the coasting ends or a stop is landed on; a launch takes steps of
    at most ``dt_launch_max_s``; everything else ``dt_max_s`` / ``ds_max_m``. False: every
    step is dt = min(dt_max, ds_max / v)."""
    dt_cruise_max_s: bounded(0.001, 5) = 2.0
    """Longest time step where nothing changes (``adaptive_steps``) [s]."""
    ds_cruise_max_m: bounded(0.01, 200) = 50.0
    """Longest distance step where nothing changes (``adaptive_steps``) [m]."""
    dt_launch_max_s: bounded(0.001, 2) = 0.1
    """Longest time step of a launch, from rest until the clutch locks (``adaptive_steps``)
    [s]: the clutch's slip, the engine's run-up and the lock are resolved in it."""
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
    """Share of the aerodynamic drag acting on the trailer, for the axle loads [-]
    (:func:`hatsim.physics.axles.aero_split`)."""
    shift_check_interval_s: bounded(0, 2) = 0.1
    """How often the gearbox controller evaluates its up/downshift rules [s] (a TCU's cycle;
    emergency shifts at the engine's speed limits are checked every step)."""
    max_rows: bounded_int(1000, 50_000_000) = 5_000_000
    """Most steps a trip may take."""


class EnergyOptions(Model):
    """How a hybrid's battery is used over a trip and how its energy is counted.

    - ``charge_sustaining`` (default): the trip starts at the battery's ``soc_initial`` and
      should end there; what it ends above or below is corrected to fuel through the engine's
      marginal consumption (:func:`hatsim.kpis.soc_correction`).
    - ``plug_in`` (charge-depleting): the trip starts full (``soc_max``) and may end at the
      window's bottom; the energy it took is recharged from the grid, whose energy, cost and
      CO2 are reported beside the fuel.
    """

    mode: Literal["charge_sustaining", "plug_in"] = "charge_sustaining"
    soc_tolerance: bounded(0, 0.2) = 0.01
    """Charge-sustaining: how far from the start SOC a trip may end and count as balanced [-];
    the correction applies either way."""
    grid_co2_g_per_kwh: bounded(0, 2000) = 214.0
    """CO2 of grid electricity [g/kWh]: the EU-27's generation in 2023, 58 % below its 1990
    intensity of 510 g CO2e/kWh (EEA indicator "Greenhouse gas emission intensity of
    electricity generation", 2020 and 2024 assessments)."""
    grid_price_per_kwh: bounded(0, 10) = 0.20
    """Price of grid electricity [currency/kWh]: EU non-household consumers, second half of
    2023, excluding VAT, about 0.20 EUR/kWh (Eurostat, nrg_pc_205)."""
    charger_efficiency: bounded(0.5, 1) = 0.95
    """Grid (AC) to the battery's terminals [-]: a depot charger's AC/DC conversion, about
    95 % for today's silicon-carbide chargers; the battery's own charging loss is added from
    its model."""


def check_energy_mode(truck, energy: EnergyOptions) -> None:
    """Refuse plug-in mode for a truck without a battery: its e-axle would draw from an
    unlimited store, and the grid energy reported would recharge nothing.

    Raises
    ------
    HatsimInputError
        ``energy.mode`` is 'plug_in' and ``truck.battery`` is None.
    """
    if energy.mode == "plug_in" and getattr(truck, "battery", None) is None:
        raise HatsimInputError(
            "energy.mode = 'plug_in': plug-in mode needs a battery, and the truck has none "
            "(truck.battery is None; its e-axle would draw from an unlimited store): give it "
            "one (e.g. hatsim.vehicle.electrify_trailer) or use mode 'charge_sustaining'",
            field="energy.mode")
