"""Parameter models of the articulated truck and its presets.

Everything downstream (physics, simulation, strategies, reports) takes these typed, validated
objects; presets and file readers only build them. Values are SI unless the field name says
otherwise (engine speeds are kept in rpm, named ``*_rpm``, as every engine data sheet and VECTO
file gives them; they are converted to rad/s where the simulation is assembled).

A bad value raises :class:`hatsim.errors.HatsimInputError` naming the field, the value and the
allowed range (see :func:`build`).

Presets
-------
``cob2021``
    The seed paper (COB 2021, "Dynamic model of a hybrid articulated truck for energy
    management"), Tables 1 and 2: tractor 15 000 kg, trailer 25 000 kg, Cx 0.9, A 10 m^2,
    R_d 0.5003 m, normal tyres (a = 0.015, b = 0.052), air 1.225 kg/m^3, g 9.81 m/s^2, 80 km/h.
    Note that the paper's rolling coefficient f = a + b (V/100)^2 is 0.048 at 80 km/h, six to
    eight times that of a modern truck tyre (RRC 0.005-0.007); the preset keeps it because it is
    the paper's.
``generic_40t``
    A modern 40 t 4x2 tractor with a 3-axle semitrailer, with plausible values from public
    sources (see the comments on each field of :func:`generic_40t`).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field,
                      ValidationError, model_validator)

from hatsim.errors import HatsimInputError, from_validation_error, is_number

G_MPS2 = 9.81
"""Standard gravity used by the paper and by VECTO [m/s^2]."""

RPM_TO_RADPS = math.pi / 30.0
"""rpm -> rad/s."""
J_PER_KWH = 3.6e6
"""J per kWh."""


def _fmt(x: float | None, default: str) -> str:
    return default if x is None else f"{x:g}"


def bounded(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
            hi_open: bool = False, unit: str = ""):
    """A float type that must lie in a range; its error names the allowed range.

    ``bounded(0, 1, lo_open=True)`` is the interval (0, 1].
    """
    left = "(" if (lo_open or lo is None) else "["
    right = ")" if (hi_open or hi is None) else "]"
    rng = f"{left}{_fmt(lo, '-inf')}, {_fmt(hi, 'inf')}{right}" + (f" {unit}" if unit else "")

    def check(v: float) -> float:
        if not math.isfinite(v):
            raise ValueError(f"must be a finite number in {rng}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise ValueError(f"outside the allowed range {rng}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise ValueError(f"outside the allowed range {rng}")
        return v

    return Annotated[float, BeforeValidator(_a_number), AfterValidator(check)]


def _a_number(v):
    """Numbers only: pydantic would take True as 1 and "20" as 20.0."""
    if not is_number(v):
        raise ValueError("must be a number")
    return v


def bounded_int(lo: int, hi: int):
    """An int in [lo, hi]; True, 2.0 and "2" are refused."""
    return Annotated[int, Field(ge=lo, le=hi, strict=True)]


StrictBool = Annotated[bool, Field(strict=True)]
"""true or false; 1 and "yes" are refused."""

Positive = bounded(0, None, lo_open=True)
NonNegative = bounded(0, None)
Efficiency = bounded(0, 1, lo_open=True)
Fraction = bounded(0, 1)
Finite = bounded(None, None)


class Model(BaseModel):
    """Base of all parameter models: frozen, no unknown fields."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class Tyres(Model):
    """Tyres of one axle group.

    ``rr_a`` and ``rr_b`` are the constants of the paper's Eq. 6, f = a + b (V/100)^2 with V in
    km/h (Table 1: normal tyres 0.0150/0.052, high-hysteresis 0.0258/0.052). A modern tyre given
    as one ISO rolling-resistance coefficient is ``rr_a = RRC, rr_b = 0``.
    """

    rr_a: bounded(0, 0.1) = 0.0150
    rr_b: bounded(0, 0.5) = 0.052
    rolling_radius_m: bounded(0.2, 1.5) = 0.5003
    wheels: bounded_int(1, 24) = 2
    wheel_inertia_kgm2: bounded(0, 200) = 0.0
    slip: bounded(0, 0.5, hi_open=True) = 0.0
    """Constant longitudinal slip e of Eq. 12, used by the quasi-static model [-]."""
    slip_stiffness: bounded(1, 100) = 10.0
    """Normalised longitudinal slip stiffness C = (dFx/de)/Fz [-], for the time-domain slip
    model e = (Fx/Fz)/C (a brush-model linear range; truck tyres measure about 8-12)."""
    mu_peak: bounded(0.05, 1.5) = 0.8
    """Peak tyre-road adhesion coefficient [-] (dry asphalt 0.8; wet 0.5; snow 0.2)."""


class Aero(Model):
    """Aerodynamic drag, Eqs. 2-3."""

    cd: bounded(0, 3, lo_open=True) = 0.9
    frontal_area_m2: bounded(0, 30, lo_open=True) = 10.0
    air_density_kg_m3: bounded(0.5, 1.6) = 1.225
    cda_table: list[tuple[NonNegative, Positive]] | None = None
    """Optional effective CdA against vehicle speed, [(speed_mps, cda_m2), ...], as VECTO's
    cross-wind correction produces; linear in speed, constant outside. Overrides cd * A."""
    centre_of_pressure_height_m: bounded(0, 6) = 2.0
    """Height at which the drag acts, for load transfer [m]."""

    @model_validator(mode="after")
    def _table_sorted(self):
        if self.cda_table is not None:
            s = [p[0] for p in self.cda_table]
            if len(s) < 1 or any(b <= a for a, b in zip(s, s[1:])):
                raise ValueError("cda_table speeds must be strictly increasing")
        return self


class Tractor(Model):
    """The tractor unit (axle 1 steer, axle 2 drive). Geometry measured from the front axle."""

    mass_kg: bounded(0, 40000, lo_open=True) = 15000.0
    wheelbase_m: bounded(1.5, 8) = 3.8
    cog_from_front_axle_m: bounded(0, 8) = 1.4
    cog_height_m: bounded(0.3, 3) = 1.0
    fifth_wheel_from_front_axle_m: bounded(0, 8) = 3.3
    fifth_wheel_height_m: bounded(0.5, 2) = 1.15

    @model_validator(mode="after")
    def _geometry(self):
        if self.cog_from_front_axle_m > self.wheelbase_m:
            raise ValueError("tractor cog_from_front_axle_m must not exceed wheelbase_m")
        if self.fifth_wheel_from_front_axle_m > self.wheelbase_m + 1.0:
            raise ValueError("tractor fifth_wheel_from_front_axle_m must lie within 1 m "
                             "behind the drive axle")
        return self


class Trailer(Model):
    """The semitrailer (axle group 3, carrying the e-axle). Geometry measured from the kingpin."""

    mass_kg: bounded(0, 60000, lo_open=True) = 25000.0
    """Mass of the trailer including its payload [kg] (see ``payload_kg``)."""
    payload_kg: bounded(0, 40000) = 0.0
    """Share of ``mass_kg`` that is payload [kg]; only reported, never added again."""
    axles: bounded_int(1, 4) = 3
    kingpin_to_axle_m: bounded(2, 15) = 7.7
    """Kingpin to the centre of the trailer's axle group [m]."""
    cog_from_kingpin_m: bounded(0, 15) = 5.8
    cog_height_m: bounded(0.5, 4) = 1.8

    @model_validator(mode="after")
    def _geometry(self):
        if self.payload_kg > self.mass_kg:
            raise ValueError("trailer payload_kg must not exceed mass_kg (mass includes payload)")
        if self.cog_from_kingpin_m > self.kingpin_to_axle_m:
            raise ValueError("trailer cog_from_kingpin_m must not lie behind the axle group")
        return self


class Gear(Model):
    ratio: bounded(0.1, 30) = 1.0
    efficiency: Efficiency = 0.98
    loss_map: list[tuple[NonNegative, Finite, NonNegative]] | None = None
    """Optional loss map [(input_speed_rpm, input_torque_nm, loss_torque_nm), ...] as in a
    VECTO .vtlm; when given it replaces ``efficiency``."""


class Retarder(Model):
    """Hydrodynamic retarder, passive: only its idling (drag) losses are modelled, as VECTO
    does (notes Sect. 4.4). ``position`` 'secondary' sits on the cardan shaft between gearbox
    and axle (it turns with the wheels, also in neutral), 'primary' on the gearbox input."""

    position: Literal["secondary", "primary"] = "secondary"
    ratio: bounded(0.1, 10) = 1.0
    """Rotor speed / shaft speed [-]."""
    loss: list[tuple[NonNegative, NonNegative]]
    """[(rotor_speed_rpm, loss_torque_nm), ...] at the rotor, as in a VECTO .vrlm."""

    @model_validator(mode="after")
    def _curve(self):
        s = [p[0] for p in self.loss]
        if len(s) < 2 or any(b <= a for a, b in zip(s, s[1:])):
            raise ValueError("retarder.loss needs >= 2 points with increasing speed_rpm")
        return self


class Driveline(Model):
    """Tractor driveline: gearbox, final drive and shift settings.

    ``gearbox_efficiency`` and ``differential_efficiency`` are the paper's eta_cx and eta_diff
    (Eq. 7), used by the quasi-static model. The time-domain model uses the per-gear and axle
    efficiencies or loss maps.
    """

    gearbox_efficiency: Efficiency = 0.97
    differential_efficiency: Efficiency = 0.96
    gears: list[Gear] = Field(default_factory=lambda: [Gear(ratio=1.0, efficiency=0.97)])
    axle_ratio: bounded(1, 10) = 2.59
    axle_efficiency: Efficiency = 0.96
    axle_loss_map: list[tuple[NonNegative, Finite, NonNegative]] | None = None
    shift_interruption_s: bounded(0, 3) = 1.0
    """Traction interruption of an AMT shift [s]."""
    min_shift_interval_s: bounded(0, 20) = 3.0
    """Minimum time from the start of one shift to the start of the next [s] (not for
    emergency shifts at the engine's speed limits)."""
    torque_reserve: Fraction = 0.2
    """Torque reserve required by early upshifts and gear skipping [-]."""
    start_gear: bounded_int(0, 30) = 0
    """Gear for launch from rest; 0 chooses it from the torque reserve."""
    retarder: Retarder | None = None
    """Drag losses of a retarder; None: no retarder."""

    @model_validator(mode="after")
    def _gears(self):
        r = [g.ratio for g in self.gears]
        if len(r) == 0:
            raise ValueError("driveline.gears must hold at least one gear")
        if any(b >= a for a, b in zip(r, r[1:])):
            raise ValueError("driveline.gears ratios must decrease from first to last gear")
        if self.start_gear > len(r):
            raise ValueError(f"driveline.start_gear must be in [0, {len(r)}]")
        return self


class Engine(Model):
    """Diesel engine: full-load and drag curves, idle and limits, fuel model."""

    name: str = "hatsim generic 12.7 L"
    displacement_l: bounded(0.5, 30) = 12.7
    idle_speed_rpm: bounded(300, 1200) = 560.0
    max_speed_rpm: bounded(1000, 4000) = 2100.0
    inertia_kgm2: bounded(0, 20) = 5.15
    full_load: list[tuple[NonNegative, NonNegative]]
    """[(speed_rpm, torque_nm), ...] full-load curve."""
    drag: list[tuple[NonNegative, Finite]]
    """[(speed_rpm, torque_nm), ...] drag (motoring) curve, torques <= 0."""
    fuel_map: list[tuple[NonNegative, Finite, NonNegative]] | None = None
    """[(speed_rpm, torque_nm, fuel_g_per_h), ...] scattered points as in a VECTO .vmap."""
    willans_bsfc_g_per_kwh: bounded(150, 400) = 195.0
    """Marginal fuel of the Willans-line model, used when there is no map [g/kWh]."""
    willans_friction_mep_bar: bounded(0, 5) = 1.0
    """Friction mean effective pressure of the Willans-line model [bar]."""
    whtc_urban: bounded(0.8, 1.2) = 1.0
    whtc_rural: bounded(0.8, 1.2) = 1.0
    whtc_motorway: bounded(0.8, 1.2) = 1.0
    aux_power_w: bounded(0, 50000) = 0.0
    """Constant mechanical auxiliary power at the crankshaft [W]."""
    pt1_time_constant: list[tuple[NonNegative, bounded(0, 10)]] | None = None
    """[(speed_rpm, tau_s), ...] time constant of the dynamic (PT1) full load: after a step
    in demand the available power rises as 1 - exp(-t/tau) towards the full-load curve
    (VECTO's transient full load). None: the full load is available at once."""

    @model_validator(mode="after")
    def _curves(self):
        names = ("full_load", "drag") + (("pt1_time_constant",) if self.pt1_time_constant
                                          else ())
        for name in names:
            s = [p[0] for p in getattr(self, name)]
            if len(s) < 2 or any(b <= a for a, b in zip(s, s[1:])):
                raise ValueError(f"engine.{name} needs >= 2 points with increasing speed_rpm")
        if any(t > 0 for _, t in self.drag):
            raise ValueError("engine.drag torques must be <= 0")
        if not any(t > 0 for _, t in self.full_load):
            raise ValueError("engine.full_load torques are nowhere positive")
        if self.idle_speed_rpm >= self.max_speed_rpm:
            raise ValueError("engine.idle_speed_rpm must be below max_speed_rpm")
        return self


class EAxle(Model):
    """Electric drive on the trailer axle: motor, inverter and reduction.

    Torque is limited to ``max_torque_nm`` up to the base speed and by ``max_power_w`` above
    (base speed = max_power / max_torque), for motoring and generating alike.
    ``reduction_efficiency`` and ``differential_efficiency`` are the losses between motor shaft
    and wheels, the trailer's counterpart of the paper's Eq. 7.
    """

    enabled: StrictBool = True
    max_torque_nm: bounded(0, 20000) = 2500.0
    max_power_w: bounded(0, 2e6) = 400e3
    max_speed_rpm: bounded(500, 30000) = 12000.0
    reduction_ratio: bounded(1, 60) = 16.0
    reduction_efficiency: Efficiency = 0.97
    differential_efficiency: Efficiency = 0.96
    motor_efficiency: Efficiency = 0.95
    inverter_efficiency: Efficiency = 0.98

    @property
    def drive_efficiency(self) -> float:
        """Motor shaft to wheels [-]."""
        return self.reduction_efficiency * self.differential_efficiency

    @property
    def electric_efficiency(self) -> float:
        """DC bus to motor shaft [-]."""
        return self.motor_efficiency * self.inverter_efficiency


class Truck(Model):
    """A tractor-semitrailer with an optional e-axle on the trailer."""

    name: str = "truck"
    tractor: Tractor = Field(default_factory=Tractor)
    trailer: Trailer = Field(default_factory=Trailer)
    aero: Aero = Field(default_factory=Aero)
    tyres_front: Tyres = Field(default_factory=Tyres)
    tyres_drive: Tyres = Field(default_factory=lambda: Tyres(wheels=4))
    tyres_trailer: Tyres = Field(default_factory=lambda: Tyres(wheels=6))
    driveline: Driveline = Field(default_factory=Driveline)
    engine: Engine | None = None
    eaxle: EAxle = Field(default_factory=EAxle)
    gravity_mps2: bounded(9.0, 10.0) = G_MPS2
    rotating_mass_kg: bounded(0, 5000) | None = None
    """Reduced mass of the wheels [kg]; None computes sum(n I)/r^2 from the tyres."""

    @property
    def mass_kg(self) -> float:
        """Total mass W1 + W2 of the paper (used as a mass, Eq. 4-5) [kg]."""
        return self.tractor.mass_kg + self.trailer.mass_kg

    @property
    def wheel_reduced_mass_kg(self) -> float:
        if self.rotating_mass_kg is not None:
            return self.rotating_mass_kg
        return sum(t.wheels * t.wheel_inertia_kgm2 / t.rolling_radius_m ** 2
                   for t in (self.tyres_front, self.tyres_drive, self.tyres_trailer))


def build(model: type[Model], data: dict[str, Any], source: str | None = None,
          prefix: str = ""):
    """Validate ``data`` into ``model``, raising a :class:`HatsimInputError` on bad input.

    ``prefix`` is the dotted location of ``data`` in its file (e.g. ``driver``)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise from_validation_error(exc, source=source, prefix=prefix) from None


def with_overrides(truck: Truck, overrides: dict[str, Any], source: str | None = None,
                   prefix: str = "") -> Truck:
    """Return ``truck`` with nested fields replaced, e.g. ``{"trailer": {"mass_kg": 20000}}``.

    Unknown fields and out-of-range values raise :class:`HatsimInputError` naming ``source``
    and the field under ``prefix`` (its dotted location in that source).
    """
    def merge(base: dict, new: dict) -> dict:
        out = dict(base)
        for k, v in new.items():
            if isinstance(v, dict) and isinstance(out.get(k), dict):
                out[k] = merge(out[k], v)
            else:
                out[k] = v
        return out

    return build(Truck, merge(truck.model_dump(), overrides), source=source, prefix=prefix)


# --------------------------------------------------------------------------------------------
# Presets
# --------------------------------------------------------------------------------------------

# Full-load and drag curves of a generic 12.7 L Euro VI engine: 2300 N m from 1000 to 1400 rpm,
# about 350 kW near 1700 rpm, idle 560 rpm, cut-off 2100 rpm. Shape after the public data sheets
# of 12-13 L truck engines; the drag curve grows with speed as friction does.
GENERIC_FULL_LOAD = [(560, 1180), (600, 1282), (800, 1791), (1000, 2300), (1200, 2300),
                     (1400, 2300), (1600, 2079), (1800, 1857), (2000, 1352), (2100, 1100)]
GENERIC_DRAG = [(560, -149), (600, -148), (800, -149), (1000, -160), (1200, -179),
                (1400, -203), (1600, -235), (1800, -264), (2000, -301), (2100, -320)]

# 12-speed AMT of a 40 t long-haul tractor (the ratios of VECTO's generic 40 t gearbox, which
# match the common 12-speed direct-drive boxes), final drive 2.59.
GENERIC_GEAR_RATIOS = [14.93, 11.64, 9.02, 7.04, 5.64, 4.40, 3.39, 2.65, 2.05, 1.60, 1.28, 1.00]


def generic_engine(**overrides) -> Engine:
    data = dict(full_load=GENERIC_FULL_LOAD, drag=GENERIC_DRAG)
    data.update(overrides)
    return build(Engine, data, source="preset generic engine")


def cob2021(**overrides) -> Truck:
    """The seed paper's truck (Tables 1-2), with the documented e-axle drive efficiency.

    The paper's 280 kW peak on the 3 % hill is the wheel power 261 kW divided by the efficiency
    between motor and trailer wheels: reduction 0.97 x differential 0.96 = 0.931, the same
    gearbox-and-differential chain that Eq. 7 applies to the engine (see docs/paper.md).
    """
    tyres = dict(rr_a=0.0150, rr_b=0.052, rolling_radius_m=0.5003)
    data = dict(
        name="cob2021",
        tractor=dict(mass_kg=15000.0),
        trailer=dict(mass_kg=25000.0),
        aero=dict(cd=0.9, frontal_area_m2=10.0, air_density_kg_m3=1.225),
        tyres_front=dict(tyres, wheels=2),
        tyres_drive=dict(tyres, wheels=4),
        tyres_trailer=dict(tyres, wheels=6),
        driveline=dict(gearbox_efficiency=0.97, differential_efficiency=0.96,
                       gears=[dict(ratio=r, efficiency=0.97) for r in GENERIC_GEAR_RATIOS],
                       axle_ratio=2.59, axle_efficiency=0.96),
        engine=dict(full_load=GENERIC_FULL_LOAD, drag=GENERIC_DRAG),
        eaxle=dict(reduction_efficiency=0.97, differential_efficiency=0.96),
        gravity_mps2=G_MPS2,
        rotating_mass_kg=0.0,
    )
    truck = build(Truck, data, source="preset cob2021")
    return with_overrides(truck, overrides, source="preset cob2021") if overrides else truck


def generic_40t(**overrides) -> Truck:
    """A modern 40 t 4x2 tractor + 3-axle semitrailer with a trailer e-axle.

    Sources of the numbers: masses and tyres as in the EU's generic class-5 truck (tractor 7 100 kg,
    standard semitrailer 7 500 kg, full payload 25 400 kg; RRC 0.0055 steer, 0.0065 drive,
    0.00555 trailer; r_dyn 0.488 m; wheel inertia 14.9 / 19.2 kg m^2); CdA 6.3 m^2 (declared
    value of that truck); geometry of a typical 4x2 tractor (wheelbase 3.8 m, fifth wheel
    0.7 m ahead of the drive axle, empty tractor about 4.9 t front / 2.2 t rear) and a 13.6 m
    semitrailer (kingpin to axle-group centre 7.7 m, payload centred 5.1 m behind the kingpin
    so that the axles stay within EU limits): static loads 6.9 / 11.3 / 21.8 t at 40 t.
    """
    data = dict(
        name="generic_40t",
        tractor=dict(mass_kg=7100.0, wheelbase_m=3.8, cog_from_front_axle_m=1.2,
                     cog_height_m=1.0, fifth_wheel_from_front_axle_m=3.1,
                     fifth_wheel_height_m=1.15),
        trailer=dict(mass_kg=7500.0 + 25400.0, payload_kg=25400.0, kingpin_to_axle_m=7.7,
                     cog_from_kingpin_m=5.1, cog_height_m=1.9),
        aero=dict(cd=0.63, frontal_area_m2=10.0, air_density_kg_m3=1.188),
        tyres_front=dict(rr_a=0.0055, rr_b=0.0, rolling_radius_m=0.4883, wheels=2,
                         wheel_inertia_kgm2=14.9),
        tyres_drive=dict(rr_a=0.0065, rr_b=0.0, rolling_radius_m=0.4883, wheels=4,
                         wheel_inertia_kgm2=14.9),
        tyres_trailer=dict(rr_a=0.00555, rr_b=0.0, rolling_radius_m=0.4883, wheels=6,
                           wheel_inertia_kgm2=19.2),
        driveline=dict(gears=[dict(ratio=r, efficiency=0.98 if r != 1.0 else 0.995)
                              for r in GENERIC_GEAR_RATIOS],
                       axle_ratio=2.59, axle_efficiency=0.96),
        engine=dict(full_load=GENERIC_FULL_LOAD, drag=GENERIC_DRAG, aux_power_w=5000.0),
        eaxle=dict(max_torque_nm=2000.0, max_power_w=300e3, reduction_ratio=16.0),
    )
    truck = build(Truck, data, source="preset generic_40t")
    return with_overrides(truck, overrides, source="preset generic_40t") if overrides else truck


PRESETS = {"cob2021": cob2021, "generic_40t": generic_40t}


def preset(name: str, **overrides) -> Truck:
    """Build a preset truck by name."""
    if not isinstance(name, str) or name not in PRESETS:
        raise HatsimInputError(f"unknown preset {name!r}; allowed: {', '.join(sorted(PRESETS))}",
                               field="preset")
    return PRESETS[name](**overrides)
