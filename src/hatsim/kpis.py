"""Every trip figure hatsim reports, computed in one place.

The time-domain KPIs come from a time series (one row per step; powers are step means, so
sum(P dt) is each term's work) and one :class:`FuelSpec` (density and CO2 factor of the fuel);
the quasi-static KPIs from the constant-speed series of :mod:`hatsim.quasistatic`; VECTO's
``.vsum`` columns are a renaming of the time-domain KPIs plus VECTO's WHTC correction.

References
----------
.. [1] Commission Regulation (EU) 2017/2400 (VECTO), Annex IV: reference diesel B7
   836 kg/m^3, 3.13 kg CO2 per kg fuel.
.. [2] VECTO 3.0.1 notes (``shared/data/vecto/VECTO-3.0.1-NOTES.md``), Sect. 5.2: the fuel
   density 0.832 kg/l and 3.16 kg CO2/kg VECTO 3.0.1 uses for its output columns, and
   FC-Final = FC-Map x the WHTC correction factor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hatsim.physics.engine import (CO2_PER_KG_DIESEL, DIESEL_DENSITY_KG_PER_L,
                                   VECTO_CO2_PER_KG_DIESEL, VECTO_DIESEL_DENSITY_KG_PER_L,
                                   co2_kg_from_fuel_kg, fuel_kg_to_litres)
from hatsim.vehicle import J_PER_KWH


@dataclass(frozen=True)
class FuelSpec:
    """What the fuel's mass turns into in litres and CO2.

    Attributes
    ----------
    name : str
    density_kg_per_l : float
        Density [kg/l].
    co2_per_kg : float
        Tank-to-wheel CO2 per kg of fuel burnt [kg/kg].
    """

    name: str
    density_kg_per_l: float
    co2_per_kg: float


DIESEL = FuelSpec("diesel B7 (EU 2017/2400)", DIESEL_DENSITY_KG_PER_L, CO2_PER_KG_DIESEL)
"""Reference diesel of [1]_: the default of every run."""
VECTO_DIESEL = FuelSpec("diesel as VECTO 3.0.1 reports it", VECTO_DIESEL_DENSITY_KG_PER_L,
                        VECTO_CO2_PER_KG_DIESEL)
"""The constants VECTO 3.0.1 uses for its l/100 km and CO2 columns ([2]_); the ``vecto``
profile runs with them so that its figures compare with VECTO's."""

ENERGY_BALANCE_SINKS = ("inertia_power_w", "engine_inertia_power_w", "grade_power_w",
                        "aero_power_w", "rolling_power_w", "brake_power_w", "gearbox_loss_w",
                        "axle_loss_w", "eaxle_loss_w", "clutch_loss_w", "slip_loss_w",
                        "retarder_loss_w", "aux_power_w", "em_loss_w", "em_dump_power_w",
                        "battery_loss_w", "dc_aux_power_w")
"""Columns whose work closes the energy balance against the sources: the kinetic energy
(wheels included), the engine's flywheel, the potential energy, every road load and every
loss from the engine's crank and the battery's store to the road."""
ENERGY_BALANCE_SOURCES = ("engine_power_w", "battery_chemical_power_w")
"""The energy that enters: the engine's (from the fuel) and the battery's store's."""


class _Column(np.ndarray):
    """One column of :class:`RecordColumns`: an array that also answers ``to_numpy()`` and
    ``iloc``, the two Series idioms the KPIs use."""

    def to_numpy(self) -> np.ndarray:
        return self.view(np.ndarray)

    @property
    def iloc(self) -> np.ndarray:
        return self.view(np.ndarray)


class RecordColumns:
    """The loop's records (``OUTPUT_DTYPE``) read as the KPIs read a time series DataFrame
    (``df["col"]`` with ``to_numpy()``, ``max()``, ``min()``, ``iloc[-1]`` and arithmetic;
    ``len(df)``), without building one: each column read is copied out once, contiguous
    as a DataFrame's, so the KPIs come out the same to the last bit."""

    def __init__(self, records: np.ndarray):
        self._records = records
        self._columns: dict[str, _Column] = {}

    def __len__(self) -> int:
        return len(self._records)

    def __getitem__(self, name: str) -> _Column:
        col = self._columns.get(name)
        if col is None:
            col = np.ascontiguousarray(self._records[name]).view(_Column)
            self._columns[name] = col
        return col


def energy_j(df, column: str, sign: str | None = None) -> float:
    """Work of a power column over the trip, sum(P dt) [J]; ``sign`` 'pos' or 'neg' keeps only
    the positive or negative part, 'abs' takes its magnitude."""
    p = df[column].to_numpy()
    dt = df["dt_s"].to_numpy()
    if sign == "pos":
        p = np.maximum(p, 0)
    elif sign == "neg":
        p = np.minimum(p, 0)
    elif sign == "abs":
        p = np.abs(p)
    return float(np.sum(p * dt))


_TRIP_ENERGIES = (
    ("engine_power_w", "pos"), ("engine_power_w", "neg"), ("engine_inertia_power_w", None),
    ("em_power_w", "pos"), ("em_power_w", "neg"), ("em_electric_power_w", "pos"),
    ("em_electric_power_w", "neg"), ("brake_power_w", None), ("aero_power_w", None),
    ("rolling_power_w", None), ("grade_power_w", None), ("aux_power_w", None),
    ("gearbox_loss_w", None), ("axle_loss_w", None), ("eaxle_loss_w", None),
    ("clutch_loss_w", None), ("slip_loss_w", None), ("retarder_loss_w", None))
_BALANCE_ENERGIES = (tuple((c, None) for c in ENERGY_BALANCE_SOURCES + ENERGY_BALANCE_SINKS)
                     + tuple((c, "pos") for c in ENERGY_BALANCE_SOURCES))
_ELECTRIC_ENERGIES = (("em_power_w", "pos"), ("em_power_w", "neg"), ("em_loss_w", None),
                      ("em_dump_power_w", None), ("battery_power_w", "abs"),
                      ("battery_loss_w", None), ("dc_aux_power_w", None),
                      ("battery_chemical_power_w", None))
_TRIP_TIMES = ("traction_limited", "speed_not_held", "fuel_map_outside")
_TRIP_PEAKS = (("engine_power_w", "max"), ("em_power_w", "max"), ("em_power_w", "min"),
               ("em_torque_nm", "max"), ("em_torque_nm", "min"), ("speed_mps", "max"))
_ELECTRIC_PEAKS = (("em_electric_power_w", "max"), ("soc", "min"), ("soc", "max"))


def has_electric(truck) -> bool:
    """Whether a trip of ``truck`` has e-axle and battery figures (an e-axle or a battery)."""
    return truck.eaxle.enabled or truck.battery is not None


class TripSums:
    """What the trip KPIs need of a time series, gathered chunk by chunk.

    Every trip figure is a sum over the steps (a work sum(P dt), a time sum(dt) where a
    condition holds, a weighted sum of the engine line's regression), an extremum, a last
    value or a count of gear changes; :meth:`add` takes the next rows of a trip (a DataFrame
    or :class:`RecordColumns`, in order) and adds them to those sums, so a trip of any
    length is summed without holding its whole time series. :func:`trip_kpis` and the
    figures below are the same sums over one chunk, the whole trip.

    Parameters
    ----------
    drive_mode : int
        The ``driver_mode`` code of driving (the speed error is taken there).
    electric : bool
        Also sum what the e-axle's and the battery's figures need
        (:meth:`electric_kpis`, :meth:`soc_correction`).
    """

    def __init__(self, drive_mode: int = 1, electric: bool = True):
        self.drive_mode = drive_mode
        self.electric = electric
        keys = _TRIP_ENERGIES + _BALANCE_ENERGIES + (_ELECTRIC_ENERGIES if electric else ())
        self.energy = dict.fromkeys(keys, 0.0)       # (column, sign) -> sum(P dt) [J]
        peaks = _TRIP_PEAKS + (_ELECTRIC_PEAKS if electric else ())
        self.peak = {key: (-np.inf if key[1] == "max" else np.inf) for key in peaks}
        self.time_s = 0.0
        self.time_when = dict.fromkeys(_TRIP_TIMES, 0.0)
        self.fuel_g = 0.0
        self.steps = 0
        self.last_distance_m = None
        self.last_soc = None
        self.err2_dt = 0.0                 # sum((v - v_target)^2 dt) while driving
        self.drive_s = 0.0
        self.gear_shifts = 0
        self._last_moving_gear = None
        # engine line: weighted sums of the fired steps about a reference point (p0, f0)
        self._fired = 0
        self._p_range = [np.inf, -np.inf]
        self._ref = None
        self._line = np.zeros(5)           # sum w, w dp, w df, w dp^2, w dp df
        # the drivetrain's and the electric paths' efficiencies (soc_correction)
        self._paths = dict.fromkeys(("dl_loss", "dl_in", "regen_store", "regen_wheel",
                                     "motor_wheel", "motor_store"), 0.0)

    def add(self, df) -> "TripSums":
        """Add the next rows of the trip; returns ``self``."""
        n = len(df)
        if n == 0:
            return self
        dt = df["dt_s"].to_numpy()
        self.steps += n
        self.time_s += float(np.sum(dt))
        for key in self.energy:
            self.energy[key] += energy_j(df, *key)
        for (col, kind) in self.peak:
            x = df[col].to_numpy()
            self.peak[col, kind] = (max(self.peak[col, kind], float(x.max())) if kind == "max"
                                    else min(self.peak[col, kind], float(x.min())))
        for col in _TRIP_TIMES:
            self.time_when[col] += float(np.sum(dt[df[col].to_numpy()]))
        self.fuel_g += float(np.sum(df["fuel_rate_g_per_s"].to_numpy() * dt))
        self.last_distance_m = float(df["distance_m"].iloc[-1])
        v = df["speed_mps"].to_numpy()
        err = (df["speed_mps"] - df["target_speed_mps"]).to_numpy()
        drive = df["driver_mode"].to_numpy() == self.drive_mode
        self.err2_dt += float(np.sum(err[drive] ** 2 * dt[drive]))
        self.drive_s += float(np.sum(dt[drive]))
        gears = df["gear"].to_numpy()[v > 0.1]
        if gears.size:
            self.gear_shifts += int(np.sum(np.diff(gears) != 0))
            if self._last_moving_gear is not None and gears[0] != self._last_moving_gear:
                self.gear_shifts += 1
            self._last_moving_gear = gears[-1]
        self._add_engine_line(df, dt)
        if self.electric:
            self.last_soc = float(df["soc"].iloc[-1])
            self._add_paths(df, dt)
        return self

    def _add_engine_line(self, df, dt) -> None:
        p = df["engine_power_w"].to_numpy()
        f = df["fuel_rate_g_per_s"].to_numpy()
        fired = (f > 0) & (p > 0)
        if not np.any(fired):
            return
        pw, fw, ww = p[fired], f[fired], dt[fired]
        self._fired += pw.size
        self._p_range = [min(self._p_range[0], float(pw.min())),
                         max(self._p_range[1], float(pw.max()))]
        if self._ref is None:            # the first chunk's weighted means: small deviations
            self._ref = (np.sum(ww * pw) / np.sum(ww), np.sum(ww * fw) / np.sum(ww))
        dp, df_ = pw - self._ref[0], fw - self._ref[1]
        self._line += (np.sum(ww), np.sum(ww * dp), np.sum(ww * df_), np.sum(ww * dp ** 2),
                       np.sum(ww * dp * df_))

    def _add_paths(self, df, dt) -> None:
        chem = df["battery_chemical_power_w"].to_numpy()
        p_in = (df["engine_power_w"] - df["aux_power_w"]
                - df["engine_inertia_power_w"]).to_numpy()
        drive = (df["tractor_force_n"].to_numpy() > 0) & (p_in > 0)
        dl_loss = (df["gearbox_loss_w"] + df["axle_loss_w"] + df["clutch_loss_w"]).to_numpy()
        p_wheel3 = (df["em_power_w"] - df["eaxle_loss_w"]).to_numpy()
        # the e-axle's share of the store's power: the DC auxiliaries' load taken out
        chem_em = chem - df["dc_aux_power_w"].to_numpy()
        regen = p_wheel3 < 0
        motoring = p_wheel3 > 0
        a = self._paths
        a["dl_loss"] += float(np.sum(dl_loss[drive] * dt[drive]))
        a["dl_in"] += float(np.sum(p_in[drive] * dt[drive]))
        a["regen_store"] += float(-np.sum(np.minimum(chem_em[regen], 0.0) * dt[regen]))
        a["regen_wheel"] += float(-np.sum(p_wheel3[regen] * dt[regen]))
        a["motor_wheel"] += float(np.sum(p_wheel3[motoring] * dt[motoring]))
        a["motor_store"] += float(np.sum(np.maximum(chem_em[motoring], 0.0) * dt[motoring]))

    def kwh(self, column: str, sign: str | None = None) -> float:
        return self.energy[column, sign] / J_PER_KWH

    def energy_balance(self) -> dict:
        """As :func:`energy_balance`, over the rows added."""
        e = self.energy
        src = sum(e[c, None] for c in ENERGY_BALANCE_SOURCES)
        sinks = {c: e[c, None] for c in ENERGY_BALANCE_SINKS}
        total = sum(sinks.values())
        scale = max(sum(e[c, "pos"] for c in ENERGY_BALANCE_SOURCES), 1.0)
        return {"sources_j": src, "sinks_j": total, "terms_j": sinks,
                "residual_rel": (src - total) / scale}

    def engine_line_g_per_j(self) -> float:
        """As :func:`engine_line_g_per_j`, over the rows added."""
        if self._fired < 10 or self._p_range[1] - self._p_range[0] < 1e3:
            return float("nan")
        w, dp, df_, dp2, dpdf = self._line
        return float((dpdf - dp * df_ / w) / (dp2 - dp * dp / w))

    def soc_correction(self) -> dict:
        """As :func:`soc_correction`, over the rows added (``electric`` sums)."""
        a = self._paths
        e_net = self.energy["battery_chemical_power_w", None]
        k = self.engine_line_g_per_j()
        eta_drive = 1.0 - _ratio(a["dl_loss"], a["dl_in"], 0.0)
        eta_regen = _path_efficiency(a["regen_store"], a["regen_wheel"])
        eta_motor = _path_efficiency(a["motor_wheel"], a["motor_store"])
        if not np.isfinite(eta_regen):
            eta_regen = eta_motor if np.isfinite(eta_motor) else 1.0
        if not np.isfinite(eta_motor):
            eta_motor = eta_regen
        if not np.isfinite(k):
            k = 0.0
        if not 0.0 < eta_drive <= 1.0:
            eta_drive = 1.0
        if e_net > 0.0:
            corr = e_net * k / (eta_drive * eta_regen)
        else:
            corr = e_net * k * eta_motor / eta_drive
        return {"battery_net_kwh": e_net / J_PER_KWH, "soc_correction_g": corr,
                "engine_line_g_per_kwh": k * J_PER_KWH, "drivetrain_efficiency": eta_drive,
                "regen_efficiency": eta_regen, "motoring_efficiency": eta_motor,
                "soc_correction_method": "deficit: net store energy x engine line / "
                                         "(drivetrain x regeneration efficiency); surplus: x "
                                         "engine line x motoring efficiency / drivetrain "
                                         "efficiency"}

    def electric_kpis(self, truck, soc_start: float = 0.0) -> dict:
        """As :func:`electric_kpis`, over the rows added (``electric`` sums)."""
        n = self.steps
        kwh = self.kwh
        k = {
            "em_energy_out_kwh": kwh("em_power_w", "pos"),
            "em_energy_in_kwh": -kwh("em_power_w", "neg"),
            "em_loss_kwh": kwh("em_loss_w"),
            "em_dump_kwh": kwh("em_dump_power_w"),
            "battery_throughput_kwh": kwh("battery_power_w", "abs"),
            "battery_loss_kwh": kwh("battery_loss_w"),
            "dc_aux_kwh": kwh("dc_aux_power_w"),
            "battery_net_kwh": kwh("battery_chemical_power_w"),
            "peak_em_electric_power_kw": self.peak["em_electric_power_w", "max"] / 1000.0
            if n else 0.0,
        }
        if truck.battery is not None:
            k["soc_start"] = float(soc_start)
            k["soc_end"] = self.last_soc if n else float(soc_start)
            k["soc_min_reached"] = min(self.peak["soc", "min"], soc_start) if n else soc_start
            k["soc_max_reached"] = max(self.peak["soc", "max"], soc_start) if n else soc_start
        return k

    def kpis(self, truck, route, fuel: FuelSpec = DIESEL, *, energy=None,
             soc_start: float = 0.0) -> dict:
        """The trip's KPIs over the rows added (as :func:`trip_kpis`)."""
        t = self.time_s
        n = self.steps
        dist = self.last_distance_m - float(route.distance_m[0]) if n else 0.0
        kwh = self.kwh
        pk = self.peak
        k = {
            "trip_time_s": t,
            "distance_km": dist / 1000.0,
            "mean_speed_kmh": 3.6 * dist / t if t > 0 else 0.0,
            "speed_error_rms_kmh": 3.6 * float(np.sqrt(self.err2_dt / max(self.drive_s, 1e-9))),
            "engine_energy_pos_kwh": kwh("engine_power_w", "pos"),
            "engine_energy_neg_kwh": kwh("engine_power_w", "neg"),
            "engine_inertia_energy_kwh": kwh("engine_inertia_power_w"),
            "em_energy_pos_kwh": kwh("em_power_w", "pos"),
            "em_energy_neg_kwh": kwh("em_power_w", "neg"),
            "em_electric_energy_pos_kwh": kwh("em_electric_power_w", "pos"),
            "em_electric_energy_neg_kwh": kwh("em_electric_power_w", "neg"),
            "brake_energy_kwh": kwh("brake_power_w"),
            "aero_energy_kwh": kwh("aero_power_w"),
            "rolling_energy_kwh": kwh("rolling_power_w"),
            "grade_energy_kwh": kwh("grade_power_w"),
            "aux_energy_kwh": kwh("aux_power_w"),
            "gearbox_loss_kwh": kwh("gearbox_loss_w"),
            "axle_loss_kwh": kwh("axle_loss_w"),
            "eaxle_loss_kwh": kwh("eaxle_loss_w"),
            "clutch_loss_kwh": kwh("clutch_loss_w"),
            "slip_loss_kwh": kwh("slip_loss_w"),
            "retarder_loss_kwh": kwh("retarder_loss_w"),
            "peak_engine_power_kw": pk["engine_power_w", "max"] / 1000.0,
            "peak_em_power_kw": pk["em_power_w", "max"] / 1000.0,
            "min_em_power_kw": pk["em_power_w", "min"] / 1000.0,
            "peak_em_torque_nm": pk["em_torque_nm", "max"],
            "min_em_torque_nm": pk["em_torque_nm", "min"],
            "time_traction_limited_s": self.time_when["traction_limited"],
            "time_speed_not_held_s": self.time_when["speed_not_held"],
            "gear_shifts": self.gear_shifts,
            "max_speed_kmh": pk["speed_mps", "max"] * 3.6,
            "mass_kg": truck.mass_kg,
            "payload_kg": truck.trailer.payload_kg,
        }
        k.update(fuel_kpis(self.fuel_g, k["distance_km"], truck.trailer.payload_kg, fuel))
        k["fuel_map_outside_s"] = self.time_when["fuel_map_outside"]
        end_s = self.last_distance_m if n else 0.0
        k["completed"] = bool(n and end_s >= route.distance_m[-1] - 0.5)
        k["steps"] = int(n)
        k["energy_balance_residual"] = self.energy_balance()["residual_rel"]
        if has_electric(truck):
            if not self.electric:
                raise ValueError("TripSums(electric=False) cannot give a hybrid's KPIs")
            k.update(self.electric_kpis(truck, soc_start))
            k.update(hybrid_fuel_kpis(self, truck, k, fuel, energy))
        return k


def energy_balance(df) -> dict:
    """Sources (engine, battery store) against sinks over the trip [J].

    engine + battery store = kinetic (incl. wheels) + engine flywheel + potential + aero +
    rolling + brakes + gearbox + axle + retarder + e-axle reduction + clutch + tyre slip +
    engine auxiliaries + motor and inverter + braking resistor + battery ohmic + the DC
    auxiliaries. ``residual_rel`` is (sources - sinks) / (positive source work).
    """
    return TripSums(electric=False).add(df).energy_balance()


def fuel_kpis(fuel_g: float, distance_km: float, payload_kg: float,
              fuel: FuelSpec = DIESEL) -> dict:
    """Fuel and CO2 totals, per km and per tonne-km (when there is payload).

    Parameters
    ----------
    fuel_g : float
        Fuel burnt [g].
    distance_km : float
        Distance driven [km].
    payload_kg : float
        Payload carried [kg]; the per tonne-km figures need it > 0.
    fuel : FuelSpec
    """
    g = fuel_g
    km = max(distance_km, 1e-9)
    payload_t = payload_kg / 1000.0
    litres = fuel_kg_to_litres(g / 1000.0, fuel.density_kg_per_l)
    co2_kg = co2_kg_from_fuel_kg(g / 1000.0, fuel.co2_per_kg)
    out = {
        "fuel_g": g, "fuel_kg": g / 1000.0, "fuel_l": litres,
        "fuel_g_per_km": g / km, "fuel_l_per_100km": litres / km * 100.0,
        "co2_kg": co2_kg, "co2_g_per_km": co2_kg * 1000.0 / km,
        "fuel_density_kg_per_l": fuel.density_kg_per_l, "co2_per_kg_fuel": fuel.co2_per_kg,
    }
    if payload_t > 0:
        out["fuel_g_per_tkm"] = g / km / payload_t
        out["co2_g_per_tkm"] = g * fuel.co2_per_kg / km / payload_t
    return out


def engine_line_g_per_j(df) -> float:
    """The engine's marginal fuel over a trip [g/J]: the slope of its fuel rate against its
    power on the fired steps, by least squares weighted with the steps' lengths (VECTO's
    "engine line" of a run); NaN where too few fired steps vary in power."""
    return TripSums(electric=False).add(df).engine_line_g_per_j()


def _ratio(num, den, default):
    return num / den if den > 1.0 else default


def _path_efficiency(e_out_j, e_in_j) -> float:
    """e_out / e_in of an electric path over a trip, NaN where the path carried no energy or
    delivered none (nothing stored when regenerating into a braking resistor): the trip
    then says nothing of that path's efficiency."""
    e_out_j, e_in_j = float(e_out_j), float(e_in_j)
    if not (e_in_j > 0.0 and e_out_j > 0.0):
        return float("nan")
    return min(e_out_j / e_in_j, 1.0)


def soc_correction(df, truck) -> dict:
    """Fuel that settles the battery's net energy over a charge-sustaining trip [g].

    ``battery_net_kwh`` E_net (> 0: the store gave more than it took) is what the trip
    borrowed or saved up:

    - a **deficit** would have to come from the engine, through the drivetrain to the wheels
      and back through the e-axle generating into the battery:
      correction = E_net k_eng / (eta_drive eta_regen) (added);
    - a **surplus** is worth only what it would save when used, from the store through the
      e-axle motoring to the wheels in the engine's place:
      correction = E_net k_eng eta_motoring / eta_drive (negative: credited).

    k_eng is the trip's engine line (:func:`engine_line_g_per_j`), eta_drive the trip's
    drivetrain efficiency from the engine's clutch to the drive wheels (1 - gearbox, axle and
    clutch losses / clutch work, over the driving steps), eta_regen its regenerating
    efficiency from the trailer wheels into the store (store energy in / wheel energy in) and
    eta_motoring its motoring efficiency (wheel energy out / store energy out). This follows
    VECTO's correction of a hybrid's balance with the engine line and the average
    efficiencies of the electric path; the two directions differ so that no strategy is
    credited more for energy it leaves in the battery than that energy can save. The store's
    energy counted for the e-axle's paths is its own (the DC auxiliaries' load taken out).
    Where the trip never stored regenerated energy (a braking resistor took it all) or never
    drove the e-axle, the other direction's efficiency stands in, and 1 where the e-axle
    never ran.
    """
    return TripSums().add(df).soc_correction()


def electric_kpis(df, truck, energy=None, soc_start: float = 0.0) -> dict:
    """The e-axle's and the battery's figures of a trip (energies in kWh)."""
    return TripSums().add(df).electric_kpis(truck, soc_start)


def trip_kpis(df, truck, route, fuel: FuelSpec = DIESEL, *, drive_mode: int = 1,
              energy=None, soc_start: float = 0.0) -> dict:
    """KPIs of a time-domain run (energies in kWh, powers in kW, as the key names say).

    Parameters
    ----------
    df : pandas.DataFrame
        The time series of :func:`hatsim.simulate` (SI units, one row per step).
    truck : hatsim.vehicle.Truck
    route : hatsim.road.Route
    fuel : FuelSpec
        How fuel mass becomes litres and CO2.
    drive_mode : int
        The ``driver_mode`` code of driving (the speed error is taken there).
    """
    return (TripSums(drive_mode, has_electric(truck)).add(df)
            .kpis(truck, route, fuel, energy=energy, soc_start=soc_start))


def hybrid_fuel_kpis(sums: TripSums, truck, k: dict, fuel: FuelSpec = DIESEL,
                     energy=None) -> dict:
    """A hybrid's fuel figures after its battery's balance: charge-sustaining, the fuel
    corrected by :func:`soc_correction` (``fuel_corrected_*``); plug-in, the grid energy that
    recharges the battery, its cost and CO2 (``grid_*``). ``sums`` are the trip's, ``k`` its
    KPIs so far."""
    mode = "charge_sustaining" if energy is None else energy.mode
    out = {"energy_mode": mode}
    if mode == "plug_in":
        e_net = max(k["battery_net_kwh"], 0.0)
        eta_batt = battery_charging_efficiency(truck.battery)
        grid = e_net / (energy.charger_efficiency * eta_batt)
        out.update({"grid_energy_kwh": grid, "battery_charging_efficiency": eta_batt,
                    "grid_cost": grid * energy.grid_price_per_kwh,
                    "grid_co2_kg": grid * energy.grid_co2_g_per_kwh / 1000.0,
                    "soc_correction_g": 0.0})
        corrected = k["fuel_g"]
    else:
        c = sums.soc_correction()
        out.update({key: val for key, val in c.items() if key != "battery_net_kwh"})
        corrected = k["fuel_g"] + c["soc_correction_g"]
    f = fuel_kpis(corrected, k["distance_km"], truck.trailer.payload_kg, fuel)
    out.update({f"fuel_corrected_{name[5:]}" if name.startswith("fuel_") else
                f"{name}_corrected": val for name, val in f.items()
                if name not in ("fuel_density_kg_per_l", "co2_per_kg_fuel")})
    return out


def battery_charging_efficiency(battery, c_rate: float = 0.5) -> float:
    """Store energy gained per terminal energy when the battery is recharged at ``c_rate``
    from the middle of its window (its ohmic loss at that current) [-]; 1 without one."""
    if battery is None:
        return 1.0
    from hatsim.physics import battery as bp
    from hatsim.sim.build import battery_tables

    tb = battery_tables(battery)
    soc = 0.5 * (battery.soc_min + battery.soc_max)
    p = -c_rate * battery.capacity_kwh * 1e3           # charging [W]
    chem = bp.step(tb, soc, p, 1.0)[3]
    return float(chem / p)


def vecto_summary(kpis: dict, *, mass_kg: float, loading_kg: float, whtc_factor: float,
                  mission: str) -> dict:
    """A run's KPIs as VECTO's ``.vsum`` columns (energies positive as losses, kWh).

    ``kpis`` are :func:`trip_kpis` of a run made with :data:`VECTO_DIESEL`; FC-Final is
    FC-Map times the WHTC correction factor ``whtc_factor`` ([2]_).
    """
    k = kpis
    out = {
        "distance_km": k["distance_km"],
        "time_s": k["trip_time_s"],
        "mean_speed_kmh": k["mean_speed_kmh"],
        "fc_map_g_per_km": k["fuel_g_per_km"],
        "fc_map_g_per_h": k["fuel_g"] / (k["trip_time_s"] / 3600.0),
        "fc_final_g_per_km": k["fuel_g_per_km"] * whtc_factor,
        "fc_final_l_per_100km": k["fuel_l_per_100km"] * whtc_factor,
        "co2_g_per_km": k["co2_g_per_km"],
        "e_pos_ice_kwh": k["engine_energy_pos_kwh"],
        "e_neg_ice_kwh": k["engine_energy_neg_kwh"],
        "e_air_kwh": k["aero_energy_kwh"],
        "e_roll_kwh": k["rolling_energy_kwh"],
        "e_grad_kwh": k["grade_energy_kwh"],
        "e_acc_kwh": k["engine_inertia_energy_kwh"],
        "e_brake_kwh": k["brake_energy_kwh"],
        "e_transm_kwh": k["gearbox_loss_kwh"] + k["axle_loss_kwh"],
        "e_retarder_kwh": k["retarder_loss_kwh"],
        "e_aux_kwh": k["aux_energy_kwh"],
        "mass_kg": mass_kg,
        "loading_kg": loading_kg,
        "whtc_factor": whtc_factor,
        "mission": mission,
        "gear_shifts": k["gear_shifts"],
        "fuel_map_outside_s": k["fuel_map_outside_s"],
        "completed": k["completed"],
    }
    if loading_kg > 0:
        out["fc_final_l_per_100tkm"] = out["fc_final_l_per_100km"] / (loading_kg / 1000.0)
        out["co2_g_per_tkm"] = out["co2_g_per_km"] / (loading_kg / 1000.0)
    return out


def quasistatic_kpis(series, truck, route, speed_mps: float) -> dict:
    """KPIs of the paper's constant-speed model (:func:`hatsim.quasistatic.run_quasistatic`).

    Energies integrate power over time at the constant speed, dt = ds / V, with the trapezoid
    over the route's samples; peaks are read at the samples.
    """
    s = route.distance_m
    v = float(speed_mps)
    dt = np.diff(s) / v
    p_shaft = series["em_shaft_power_w"].to_numpy()
    p_elec = series["em_electric_power_w"].to_numpy()
    p_em = series["em_wheel_power_w"].to_numpy()
    f3 = series["trailer_force_n"].to_numpy()
    t3 = series["trailer_torque_nm"].to_numpy()
    p_m = float(series["engine_power_w"].iloc[0])
    p_c = float(series["flat_power_w"].iloc[0])

    def energy_kwh(p, mask=None):
        pm = 0.5 * (p[1:] + p[:-1])
        if mask is not None:
            pm = np.where(mask, pm, 0.0)
        return float(np.sum(pm * dt) / J_PER_KWH)

    pos = 0.5 * (p_shaft[1:] + p_shaft[:-1]) > 0
    i_pk = int(np.argmax(p_shaft))
    i_mn = int(np.argmin(p_shaft))
    return {
        "speed_kmh": v * 3.6,
        "mass_kg": truck.mass_kg,
        "max_grade": float(np.max(route.grade)),
        "min_grade": float(np.min(route.grade)),
        "hill_height_m": float(np.max(route.elevation_m) - np.min(route.elevation_m)),
        "length_km": route.length_m / 1000.0,
        "engine_power_kw": p_m / 1000.0,
        "flat_wheel_power_kw": p_c / 1000.0,
        "peak_em_wheel_power_kw": float(np.max(p_em)) / 1000.0,
        "peak_em_power_kw": float(p_shaft[i_pk]) / 1000.0,
        "peak_em_power_at_km": float(s[i_pk]) / 1000.0,
        "min_em_power_kw": float(p_shaft[i_mn]) / 1000.0,
        "min_em_power_at_km": float(s[i_mn]) / 1000.0,
        "peak_em_electric_power_kw": float(np.max(p_elec)) / 1000.0,
        "peak_trailer_force_n": float(np.max(f3)),
        "peak_trailer_torque_nm": float(np.max(t3)),
        "peak_trailer_torque_per_wheel_nm": float(np.max(t3)) / truck.tyres_trailer.wheels,
        "min_trailer_torque_nm": float(np.min(t3)),
        "tractor_torque_nm": float(series["tractor_torque_nm"].iloc[0]),
        "em_energy_hill_kwh": energy_kwh(p_shaft, pos),
        "em_energy_downhill_kwh": energy_kwh(p_shaft, ~pos),
        "em_electric_energy_hill_kwh": energy_kwh(p_elec, pos),
        "engine_energy_kwh": p_m * float(np.sum(dt)) / J_PER_KWH,
        "trip_time_s": float(np.sum(dt)),
        "em_drive_efficiency": truck.eaxle.drive_efficiency,
    }
