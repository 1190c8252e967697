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
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field,
                      ValidationError, model_validator)
from pydantic_core import InitErrorDetails, PydanticCustomError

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

    check.allowed_range = rng       # read by the scenario template (hatsim.io.template)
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
    """Base of all parameter models: frozen, no unknown fields.

    A field's docstring (the string below it) documents it; pydantic is not asked to copy it
    into the field's description (``use_attribute_docstrings`` parses each class's source
    on import, a sizeable share of a command's start-up):
    :func:`hatsim.io.template.attribute_docs` reads them for the scenario template."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def _field_error(model: str, loc: str | tuple, value, message: str) -> ValidationError:
    """A validation error located at field ``loc`` of ``model`` (a name, or a tuple of names
    and indices), raised from a model validator so that the error names the field's dotted
    path (e.g. ``battery.capacity_kwh``) and the value the check saw, as pydantic's own field
    errors do."""
    return ValidationError.from_exception_data(model, [InitErrorDetails(
        type=PydanticCustomError("value_error", "{message}", {"message": message}),
        loc=loc if isinstance(loc, tuple) else (loc,), input=value)])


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

    cd: bounded(0.1, 2) = 0.9
    """Drag coefficient [-]: 0.4-1.0 for tractor-semitrailers."""
    frontal_area_m2: bounded(2, 20) = 10.0
    """Frontal area [m^2]: about 10 m^2 for a 4 m high, 2.55 m wide truck."""
    air_density_kg_m3: bounded(0.5, 1.6) = 1.225
    cda_table: list[tuple[NonNegative, bounded(0.2, 40)]] | None = None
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

    mass_kg: bounded(1000, 40000) = 15000.0
    """Tractor mass [kg]: from a light 4x2 tractor's 5-6 t down to 1 t, up to 40 t."""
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

    mass_kg: bounded(1000, 60000) = 25000.0
    """Mass of the trailer including its payload [kg] (see ``payload_kg``): an empty
    semitrailer weighs 5-8 t; 1 t is the lightest accepted."""
    payload_kg: bounded(0, 40000) = 0.0
    """Share of ``mass_kg`` that is payload [kg]; only reported, never added again."""
    axles: bounded_int(1, 4) = 3
    driven_axles: bounded_int(1, 4) = 1
    """Axles of the group the e-axle drives (the market's e-trailers drive one axle of a
    tandem or tridem). The group's load is shared equally among its axles (a load-equalising
    suspension), so the driven axle's adhesion is mu N3 driven_axles / axles."""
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
        if self.driven_axles > self.axles:
            raise ValueError(f"trailer driven_axles = {self.driven_axles} must not exceed its "
                             f"axles = {self.axles}")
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
    full_load: list[tuple[bounded(0, 6000), bounded(0, 10000)]]
    """[(speed_rpm, torque_nm), ...] full-load curve; the largest truck engines give about
    3 500 N m, 10 000 N m is the most accepted."""
    drag: list[tuple[bounded(0, 6000), bounded(-3000, 0)]]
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


class Motor(Model):
    """The e-axle's motor and inverter: peak and continuous ratings, a loss model and a
    thermal limit (:mod:`hatsim.physics.emotor`).

    Below its base speed the motor gives up to ``peak_torque_nm``, above it up to
    ``peak_power_w``, while its lumped temperature is below its limit; once hot, the
    continuous envelope applies, so the peak lasts ``peak_duration_s`` from cold. Losses of
    motor and inverter are P_loss = k0 + k1 |T| + k2 T^2 + k3 w + k4 w^2 (copper, inverter,
    friction and iron), from ``loss_coefficients`` or fitted to an ``efficiency_map``.
    A field left None takes the default motor's value (the constants ``DEFAULT_*`` of
    :mod:`hatsim.physics.emotor`, each with its source: 210 kW continuous, 350 kW peak), and
    is checked as that value: the continuous power and torque must not exceed the peak ones
    (:func:`motor_ratings`), and an efficiency map must determine the loss model (points with
    mechanical power at enough distinct torques and speeds).
    """

    peak_power_w: bounded(1e3, 2e6, lo_open=True) | None = None
    continuous_power_w: bounded(1e3, 2e6, lo_open=True) | None = None
    peak_torque_nm: bounded(1, 20000) | None = None
    continuous_torque_nm: bounded(1, 20000) | None = None
    max_speed_rpm: bounded(500, 30000) | None = None
    peak_duration_s: bounded(1, 3600) | None = None
    loss_coefficients: tuple[NonNegative, NonNegative, NonNegative, NonNegative,
                             NonNegative] | None = None
    """(k0 [W], k1 [W/(N m)], k2 [W/(N m)^2], k3 [W/(rad/s)], k4 [W/(rad/s)^2])."""
    efficiency_map: list[tuple[Finite, NonNegative, Efficiency]] | None = None
    """[(torque_nm, speed_rpm, efficiency), ...] of motor and inverter (negative torques:
    generating, efficiency = P_el / P_mech); fitted by least squares when given."""

    @model_validator(mode="after")
    def _one_loss_source(self):
        if self.loss_coefficients is not None and self.efficiency_map is not None:
            raise ValueError("motor: give loss_coefficients or an efficiency_map, not both")
        if self.efficiency_map is not None and len(self.efficiency_map) < 8:
            raise ValueError("motor.efficiency_map needs at least 8 points to fit the loss "
                             "model")
        if self.efficiency_map is not None:
            _check_efficiency_map(self.efficiency_map)
        if self.loss_coefficients is not None and sum(self.loss_coefficients[:3]) <= 0.0:
            raise _field_error("Motor", "loss_coefficients", self.loss_coefficients,
                               "k0 + k1 + k2 = 0: the losses must grow with torque or have a "
                               "standby part (allowed: k0 + k1 + k2 > 0)")
        _check_ratings(self)
        return self


def motor_ratings(motor: Motor) -> dict[str, float]:
    """The ratings a :class:`Motor` runs with: its fields, each None one the default motor's
    (``DEFAULT_*`` of :mod:`hatsim.physics.emotor`), as :func:`hatsim.sim.build.motor_tables_of`
    resolves them; speeds in rpm."""
    from hatsim.physics import emotor

    defaults = {"peak_power_w": emotor.DEFAULT_PEAK_POWER_W,
                "continuous_power_w": emotor.DEFAULT_CONT_POWER_W,
                "peak_torque_nm": emotor.DEFAULT_PEAK_TORQUE_NM,
                "continuous_torque_nm": emotor.DEFAULT_CONT_TORQUE_NM,
                "max_speed_rpm": emotor.DEFAULT_MAX_SPEED_RPM,
                "peak_duration_s": emotor.DEFAULT_PEAK_DURATION_S}
    return {k: float(d if getattr(motor, k) is None else getattr(motor, k))
            for k, d in defaults.items()}


def _check_ratings(m: Motor) -> None:
    """Continuous ratings within the peak ones (a field left None counts as the default
    motor's, as in the simulation), and a peak rating that heats the motor faster than the
    continuous one (else the thermal limit has no time constant)."""
    from hatsim.physics import emotor

    r = motor_ratings(m)
    for cont, peak, unit in (("continuous_power_w", "peak_power_w", "W"),
                             ("continuous_torque_nm", "peak_torque_nm", "N m")):
        if r[cont] <= r[peak]:
            continue

        def said(name):
            return (f"{name} = {r[name]:g} {unit}" + ("" if getattr(m, name) is not None else
                    " (not given: the default motor's)"))

        if getattr(m, cont) is None and getattr(m, peak) is not None:
            raise _field_error("Motor", peak, r[peak],
                               f"below {said(cont)}: allowed {peak} >= {cont}; give "
                               f"{cont} <= {r[peak]:g} {unit} too")
        low = "(1000" if unit == "W" else "[1"
        raise _field_error("Motor", cont, r[cont],
                           f"above {said(peak)}: allowed {low}, {r[peak]:g}] {unit} "
                           f"({cont} <= {peak})")
    if m.efficiency_map is not None:
        mp = _map_array(m.efficiency_map)
        coeffs = emotor.fit_loss_model(mp[:, 0], mp[:, 1] * RPM_TO_RADPS, mp[:, 2]).coeffs
    elif m.loss_coefficients is not None:
        coeffs = [*m.loss_coefficients, r["peak_power_w"] / r["peak_torque_nm"]]
    else:
        coeffs = emotor.DEFAULT_LOSS_COEFFS
    try:
        emotor.peak_time_constant_s(coeffs, r["peak_torque_nm"], r["peak_power_w"],
                                    r["continuous_torque_nm"], r["continuous_power_w"],
                                    r["peak_duration_s"])
    except HatsimInputError:
        base_rpm = r["peak_power_w"] / r["peak_torque_nm"] / RPM_TO_RADPS
        source = ("its efficiency_map" if m.efficiency_map is not None else
                  "its loss_coefficients" if m.loss_coefficients is not None else
                  "the default loss model")
        raise ValueError(
            f"at the peak base speed (peak_power_w / peak_torque_nm = {base_rpm:.0f} rpm)"
            f" the peak rating (peak_torque_nm = {r['peak_torque_nm']:g}, peak_power_w = "
            f"{r['peak_power_w']:g}) loses no more than the continuous one "
            f"(continuous_torque_nm = {r['continuous_torque_nm']:g}, continuous_power_w = "
            f"{r['continuous_power_w']:g}) by {source}, so the peak would last for ever: give "
            "a continuous rating below the peak one (None fields are the default motor's)"
        ) from None


def _map_array(efficiency_map):
    import numpy as np

    return np.asarray(efficiency_map, dtype=float).reshape(-1, 3)


def _check_efficiency_map(efficiency_map) -> None:
    """An efficiency map the loss model can be fitted to (:func:`hatsim.physics.emotor.
    fit_loss_model`): every point with mechanical power, and enough distinct torques and
    speeds to determine the five coefficients k0..k4."""
    import numpy as np

    from hatsim.physics import emotor

    mp = _map_array(efficiency_map)
    t, n = mp[:, 0], mp[:, 1]
    still = np.flatnonzero((t == 0.0) | (n == 0.0))
    if still.size:
        i = int(still[0])
        raise _field_error("Motor", ("efficiency_map", i), efficiency_map[i],
                           f"point {i} (torque_nm = {t[i]:g}, speed_rpm = {n[i]:g}) has no "
                           "mechanical power, so it says nothing about the losses: every point "
                           "needs torque_nm != 0 and speed_rpm > 0")
    w = n * RPM_TO_RADPS
    w_fw = float(np.max(np.abs(t * w)) / np.max(np.abs(t)))
    a = emotor.loss_design_matrix(t, w, w_fw)
    a = a / np.linalg.norm(a, axis=0)
    rank = int(np.linalg.matrix_rank(a))
    if rank < emotor.N_LOSS - 1:
        pairs = len({(abs(x), y) for x, y in zip(t.tolist(), n.tolist())})
        raise ValueError(
            f"motor.efficiency_map is degenerate: its {len(t)} points lie at {pairs} distinct "
            "(|torque_nm|, speed_rpm) pair(s), "
            f"{len(set(np.abs(t).tolist()))} torque(s) and {len(set(n.tolist()))} speed(s), "
            f"which determine only {rank} of the loss model's {emotor.N_LOSS - 1} coefficients "
            "(k0..k4): give points at >= 3 torques and >= 3 speeds spread over the "
            "torque-speed plane, or loss_coefficients instead")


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
    mass_kg: bounded(0, 3000) = 0.0
    """Mass the e-axle adds to the trailer over the plain axle it replaces (motor, inverter,
    reduction, cooling, cabling) [kg]; removed again for the conventional comparison."""
    rotor_inertia_kgm2: bounded(0, 10) = 0.0
    """Inertia of the motor's rotor [kg m^2]; it adds J i^2 / r^2 to the truck's reduced
    mass."""
    motor: Motor | None = None
    """The motor with its loss model and thermal limit; None: the constant efficiencies
    ``motor_efficiency`` and ``inverter_efficiency`` and the limits ``max_torque_nm``,
    ``max_power_w``, ``max_speed_rpm`` (which a motor, when given, replaces)."""
    disconnect_when_idle: StrictBool = True
    """Asked for no force, the motor is disconnected from the wheels and draws nothing (its
    drag and standby losses are not paid); False: it keeps turning, its no-load losses drawn
    from the DC bus."""

    @property
    def drive_efficiency(self) -> float:
        """Motor shaft to wheels [-]."""
        return self.reduction_efficiency * self.differential_efficiency

    @property
    def electric_efficiency(self) -> float:
        """DC bus to motor shaft [-]."""
        return self.motor_efficiency * self.inverter_efficiency


class Battery(Model):
    """The trailer's traction battery: an equivalent circuit (open-circuit voltage and internal
    resistance against SOC, :mod:`hatsim.physics.battery`) scaled from a reference cell of its
    chemistry to a pack of ``capacity_kwh`` at ``nominal_voltage_v``.

    The SOC stays within [``soc_min``, ``soc_max``] (the usable window); the current within
    the C-rate limits and the terminal voltage within the cells' limits. A charge-sustaining
    trip starts at ``soc_initial``; a plug-in trip at ``soc_max``. The pack must hold at least
    one string of cells at its voltage (:func:`hatsim.physics.battery.pack_sizes`).
    """

    chemistry: Literal["nmc", "lfp"] = "nmc"
    capacity_kwh: bounded(1, 2000) = 200.0
    """Nominal energy of the pack [kWh]."""
    nominal_voltage_v: bounded(100, 1500) = 700.0
    """Nominal pack voltage [V] (sets the cells in series)."""
    soc_min: Fraction = 0.10
    soc_max: Fraction = 0.90
    soc_initial: Fraction = 0.50
    max_discharge_c: bounded(0.1, 20) = 3.0
    """Largest discharge current as a multiple of the capacity in Ah [1/h]."""
    max_charge_c: bounded(0.1, 20) = 2.0
    """Largest charge current as a multiple of the capacity in Ah [1/h]."""
    mass_per_kwh_kg: bounded(0, 50) | None = None
    """Pack mass per kWh [kg/kWh]; None: the chemistry's pack-level figure."""
    aux_power_w: bounded(0, 100e3) = 0.0
    """Constant load on the trailer's DC bus (a reefer, say) [W]."""

    @model_validator(mode="after")
    def _window(self):
        if not self.soc_min < self.soc_max:
            raise ValueError(f"battery soc_min = {self.soc_min} must be below soc_max = "
                             f"{self.soc_max}")
        if not self.soc_min <= self.soc_initial <= self.soc_max:
            raise ValueError(f"battery soc_initial = {self.soc_initial} must lie in the window "
                             f"[{self.soc_min}, {self.soc_max}]")
        _check_pack_size(self)
        return self


def _check_pack_size(b: Battery) -> None:
    """The pack must hold at least one string of cells in parallel at its voltage
    (:func:`hatsim.physics.battery.pack_sizes`, as the simulation sizes it)."""
    from hatsim.physics.battery import CHEMISTRIES, MAX_PACK_VOLTAGE_V, pack_sizes

    chem = CHEMISTRIES[b.chemistry.upper()]
    try:
        pack_sizes(chem, b.capacity_kwh, b.nominal_voltage_v)
    except HatsimInputError as exc:
        if exc.field != "capacity_kwh":
            raise ValueError(f"battery: {exc}") from None
        n_s, _ = pack_sizes(chem, 1e6, min(b.nominal_voltage_v, MAX_PACK_VOLTAGE_V))
        string_kwh = n_s * chem.nominal_energy_wh / 1000.0
        raise _field_error(
            "Battery", "capacity_kwh", b.capacity_kwh,
            f"less than half a string of {n_s} {chem.name} cells in series ({string_kwh:.4g} "
            f"kWh) at nominal_voltage_v = {b.nominal_voltage_v:g} V: allowed >= "
            f"{0.5 * string_kwh:.4g} kWh at that voltage (or a lower nominal_voltage_v)"
        ) from None


class Truck(Model):
    """A tractor-semitrailer with an optional e-axle on the trailer and its battery."""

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
    battery: Battery | None = None
    """The e-axle's battery; None: the e-axle draws from and returns to an unlimited store
    (its electric energy is reported, no SOC)."""
    gravity_mps2: bounded(9.0, 10.0) = G_MPS2
    rotating_mass_kg: bounded(0, 5000) | None = None
    """Reduced mass of the wheels [kg]; None computes sum(n I)/r^2 from the tyres."""

    @model_validator(mode="after")
    def _speed_range_covers_the_gear_steps(self):
        # every road speed up to the top gear's must have a gear in which the engine turns
        # between idle and its maximum: max / idle must exceed each step between two gears
        if self.engine is None or len(self.driveline.gears) < 2:
            return self
        r = [g.ratio for g in self.driveline.gears]
        step = max(a / b for a, b in zip(r, r[1:]))
        e = self.engine
        if e.max_speed_rpm < step * e.idle_speed_rpm:
            raise _field_error("Truck", ("engine", "max_speed_rpm"), e.max_speed_rpm,
                               f"outside the allowed range [{step * e.idle_speed_rpm:.6g}, 4000] rpm: with "
                               f"idle at {e.idle_speed_rpm:g} rpm no gear keeps the engine "
                               f"within its speeds between two gears {step:.3g} apart")
        return self

    @property
    def mass_kg(self) -> float:
        """Total mass W1 + W2 of the paper (used as a mass, Eq. 4-5) [kg]."""
        return self.tractor.mass_kg + self.trailer.mass_kg

    @property
    def wheel_reduced_mass_kg(self) -> float:
        """Reduced mass of the rotating parts the wheels drive: the wheels, sum(n J)/r^2, and
        an enabled e-axle's rotor, J i^2 / r^2 [kg] (``rotating_mass_kg`` when given)."""
        if self.rotating_mass_kg is not None:
            return self.rotating_mass_kg
        wheels = sum(t.wheels * t.wheel_inertia_kgm2 / t.rolling_radius_m ** 2
                     for t in (self.tyres_front, self.tyres_drive, self.tyres_trailer))
        ea = self.eaxle
        rotor = (ea.rotor_inertia_kgm2 * ea.reduction_ratio ** 2
                 / self.tyres_trailer.rolling_radius_m ** 2) if ea.enabled else 0.0
        return wheels + rotor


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
    return build(Truck, merged(truck.model_dump(), overrides), source=source, prefix=prefix)


def merged(base: dict, new: dict) -> dict:
    """``base`` with ``new``'s values, nested tables merged key by key (a table of ``new``
    replaces only the keys it names)."""
    out = dict(base)
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merged(out[k], v)
        else:
            out[k] = v
    return out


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


def battery_mass_kg(battery: Battery) -> float:
    """Mass of the battery pack [kg]: ``mass_per_kwh_kg`` x capacity, or the chemistry's
    pack-level figure (:func:`hatsim.physics.battery.pack_mass_kg`)."""
    if battery.mass_per_kwh_kg is not None:
        return battery.mass_per_kwh_kg * battery.capacity_kwh
    from hatsim.physics.battery import pack_mass_kg

    return pack_mass_kg(battery.chemistry, battery.capacity_kwh)


def electrify_trailer(truck: Truck, eaxle: EAxle | dict | None = None,
                      battery: Battery | dict | None = None, *, keep_gross_mass: bool = True,
                      source: str = "electrify_trailer") -> Truck:
    """``truck`` with an e-axle on one of its trailer's axles and a battery.

    With ``keep_gross_mass`` (default) the mass they add comes off the payload, so the
    combination keeps its gross mass (a 40 t truck stays at 40 t); otherwise it is added to
    the trailer. The defaults are the e-trailer of :func:`eu_40t_etrailer`.

    Raises
    ------
    HatsimInputError
        ``truck`` is not a :class:`Truck`, ``eaxle`` or ``battery`` is neither a model, a
        dict of its fields nor None, or one of their values is out of range.
    """
    if not isinstance(truck, Truck):
        raise HatsimInputError(f"truck must be a hatsim Truck (e.g. hatsim.preset("
                               f"'generic_40t')), not {type(truck).__name__}", source=source,
                               field="truck")
    for name, value, model, default in (("eaxle", eaxle, EAxle, "ETRAILER_EAXLE"),
                                        ("battery", battery, Battery, "ETRAILER_BATTERY")):
        if not (value is None or isinstance(value, (model, Mapping))):
            raise HatsimInputError(f"{name} = {value!r}: allowed a hatsim.vehicle.{model.__name__}"
                                   f", a dict of its fields or None (the e-trailer's default, "
                                   f"{default})", source=source, field=name)
    if not isinstance(keep_gross_mass, bool):
        raise HatsimInputError(f"keep_gross_mass = {keep_gross_mass!r} must be True or False",
                               source=source, field="keep_gross_mass")
    ea = build(EAxle, dict(ETRAILER_EAXLE) if eaxle is None else
               (eaxle.model_dump() if isinstance(eaxle, EAxle) else dict(eaxle)),
               source=source, prefix="eaxle")
    bat = build(Battery, dict(ETRAILER_BATTERY) if battery is None else
                (battery.model_dump() if isinstance(battery, Battery) else dict(battery)),
                source=source, prefix="battery")
    added = ea.mass_kg + battery_mass_kg(bat)
    tl = truck.trailer
    update = {"driven_axles": min(tl.driven_axles, tl.axles)}
    if keep_gross_mass:
        if added > tl.payload_kg:
            raise HatsimInputError(f"the e-axle and battery weigh {added:.0f} kg, more than the "
                                   f"trailer's payload of {tl.payload_kg:.0f} kg they would come "
                                   "from (keep_gross_mass)", source=source, field="battery")
        update["payload_kg"] = tl.payload_kg - added
    else:
        update["mass_kg"] = tl.mass_kg + added
    data = truck.model_dump()
    data["trailer"].update(update)
    data["eaxle"] = ea.model_dump()
    data["battery"] = bat.model_dump()
    return build(Truck, data, source=source)


ETRAILER_EAXLE = dict(
    enabled=True, reduction_ratio=16.0, reduction_efficiency=0.97, differential_efficiency=0.96,
    motor=dict(), mass_kg=400.0, rotor_inertia_kgm2=0.5, disconnect_when_idle=True)
"""The e-trailer's e-axle: the default motor (210 kW continuous, 350 kW peak,
:mod:`hatsim.physics.emotor`) on a 16:1 reduction (the wheel at 90 km/h turns the motor at
7 800 rpm, below its 11 000 rpm). It adds 400 kg: a drive axle of ZF's AxTrax 2 class weighs
640 kg against about 400 kg for the plain 9 t trailer axle it replaces, plus about 150 kg of
inverter, high-voltage cabling and cooling. Its rotor's inertia, 0.5 kg m^2, follows from the
shear-stress rule of machine sizing, T = 2 sigma V_rotor with sigma about 60 kPa for a
liquid-cooled traction PMSM at its peak (J. R. Hendershot and T. J. E. Miller, *Design of
Brushless Permanent-Magnet Machines*, 2010, ch. 2): 1 350 N m need a rotor of 0.24 m diameter
and length, about 85 kg, J = m r^2 / 2 = 0.6 kg m^2 solid, 0.5 with its shaft bore. Through
the reduction it adds 0.5 x 16^2 / 0.488^2 = 540 kg of reduced mass."""
ETRAILER_BATTERY = dict(chemistry="nmc", capacity_kwh=200.0, nominal_voltage_v=700.0,
                        soc_min=0.10, soc_max=0.90, soc_initial=0.50, max_discharge_c=3.0,
                        max_charge_c=2.0)
"""The e-trailer's battery: 200 kWh of NMC at 700 V. The size is the smallest that lets the
350 kW peak run both ways below 2 C (1.75 C here; within the 3 C discharge and 2 C charge the
pack allows) while keeping 160 kWh usable in its 10-90 % window for plug-in use; it is the
size of the first market e-trailer's pack (Range Energy's RA-01: 200 kWh) and half of the
smaller one Trailer Dynamics offers (400 kWh). At 6.5 kg/kWh (NMC packs,
:mod:`hatsim.physics.battery`) it weighs 1.3 t, taken from the payload. Charge-sustaining
trips use a fraction of it (the paper's hill needs about 7 kWh)."""


def eu_40t_etrailer(**overrides) -> Truck:
    """The 40 t tractor-semitrailer of :func:`generic_40t` (VECTO's generic class-5 masses,
    tyres, drag and gearbox ratios) with hatsim's generic 12.7 l engine map, and a three-axle
    semitrailer whose middle axle carries an e-axle (210 kW continuous, 350 kW peak) fed by a
    200 kWh battery: :data:`ETRAILER_EAXLE`, :data:`ETRAILER_BATTERY`. Their 1.7 t come off
    the payload (25.4 t -> 23.7 t), so the combination stays at 40 t."""
    from hatsim.physics.engine import generic_40t_fuel_map

    base = generic_40t()
    data = base.model_dump()
    data["name"] = "eu-40t-etrailer"
    data["engine"]["fuel_map"] = generic_40t_fuel_map()
    truck = electrify_trailer(build(Truck, data, source="preset eu-40t-etrailer"),
                              source="preset eu-40t-etrailer")
    return with_overrides(truck, overrides, source="preset eu-40t-etrailer") \
        if overrides else truck


PRESETS = {"cob2021": cob2021, "generic_40t": generic_40t, "eu-40t-etrailer": eu_40t_etrailer}


def ratings(truck: Truck) -> dict:
    """A truck's main ratings (``hatsim presets``): masses [kg], the engine's peak power
    [kW] and torque [N m], the e-axle's peak and continuous power [kW] and peak torque
    [N m] (None without an enabled e-axle), the battery's energy [kWh], chemistry and
    voltage [V] (None without one)."""
    e = truck.engine
    ea = truck.eaxle
    b = truck.battery
    out = {"name": truck.name, "mass_kg": truck.mass_kg,
           "payload_kg": truck.trailer.payload_kg,
           "engine_peak_power_kw": None if e is None else
           max(s * t for s, t in e.full_load) * RPM_TO_RADPS / 1000.0,
           "engine_peak_torque_nm": None if e is None else max(t for _, t in e.full_load),
           "eaxle_peak_power_kw": None, "eaxle_continuous_power_kw": None,
           "eaxle_peak_torque_nm": None,
           "battery_kwh": None if b is None else b.capacity_kwh,
           "battery_chemistry": None if b is None else b.chemistry,
           "battery_voltage_v": None if b is None else b.nominal_voltage_v}
    if ea.enabled and ea.max_power_w > 0:
        if ea.motor is not None:
            r = motor_ratings(ea.motor)
            peak, cont, torque = r["peak_power_w"], r["continuous_power_w"], r["peak_torque_nm"]
        else:
            peak, cont, torque = ea.max_power_w, ea.max_power_w, ea.max_torque_nm
        out.update(eaxle_peak_power_kw=peak / 1000.0, eaxle_continuous_power_kw=cont / 1000.0,
                   eaxle_peak_torque_nm=torque)
    return out


def preset(name: str, **overrides) -> Truck:
    """Build a preset truck by name."""
    if not isinstance(name, str) or name not in PRESETS:
        raise HatsimInputError(f"unknown preset {name!r}; allowed: {', '.join(sorted(PRESETS))}",
                               field="preset")
    return PRESETS[name](**overrides)
