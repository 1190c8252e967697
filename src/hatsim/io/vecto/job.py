"""A VECTO declaration-mode job assembled into a hatsim :class:`~hatsim.vehicle.Truck` and
:class:`~hatsim.road.Route`.

:func:`load_vecto_job` does what VECTO 3.0.1 does in declaration mode for a
tractor-semitrailer (``shared/data/vecto/VECTO-3.0.1-NOTES.md``, cited "notes §x"): it takes
the job and its component files as the readers of :mod:`hatsim.io.vecto.files` return them,
the cycle from :mod:`hatsim.io.vecto.cycle`, looks the vehicle up in the declaration tables
(:mod:`hatsim.io.vecto.declaration`) and builds the Truck plus the run parameters the
simulator needs (:class:`VectoJob`); the Route is the cycle's. This is the one module of
:mod:`hatsim.io.vecto` that builds a Truck. See ``docs/vecto.md``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.io.vecto import declaration as decl
from hatsim.io.vecto.cycle import VectoCycle, read_cycle
from hatsim.io.vecto.declaration import (AIR_DENSITY_KG_M3, CO2_PER_KG_FUEL,
                                         FUEL_DENSITY_KG_PER_L, GRAVITY_MPS2, LOADINGS,
                                         mission_from_cycle_name)
from hatsim.io.vecto.files import (AccelerationLimits, JobFile, JobFiles, RetarderLossMap,
                                   read_job, read_job_files, read_referenced, read_vacc,
                                   read_vveh)
from hatsim.io.vecto.results import VsumKey
from hatsim.physics.gearshift import EngineCharacteristics
from hatsim.physics.loads import KMH_PER_MPS
from hatsim.road import Route
from hatsim.vehicle import Truck, build, generic_40t

__all__ = ["Retarder", "VectoJob", "load_vecto_job", "load_vecto_runs"]


@dataclass(frozen=True)
class Retarder:
    """A vehicle's retarder as declaration mode takes it."""

    type: str
    """``Primary`` or ``Secondary``."""
    ratio: float
    """Read but not applied by VECTO 3.0.1 (notes §4.4) [-]."""
    loss_map: RetarderLossMap


@dataclass(frozen=True)
class VectoJob:
    """A VECTO declaration-mode run (one mission, one loading) as hatsim data.

    ``truck`` carries the vehicle; the other fields are the run parameters VECTO fixes in
    declaration mode (driver, shift strategy, fuel constants) and intermediate values for
    checking against the notes. SI units unless the name says otherwise.
    """

    truck: Truck
    mission: str
    loading: str
    """'empty', 'reference', 'full' or 'custom' (when ``loading_kg`` was given)."""
    loading_kg: float
    total_mass_kg: float
    curb_mass_kg: float
    trailer_mass_kg: float
    """Standard semitrailer ('MassExtra') without payload."""
    hdv_class: str
    route: Route | None
    cycle: VectoCycle | None
    accel_table: AccelerationLimits
    # fuel and CO2
    whtc_factor: float
    """Intended WHTC correction (mission-weighted engine factors), e.g. RD 1.0025, LH 1.0145."""
    whtc_factor_as_released: float
    """What VECTO 3.0.1 applies: weights of urban/rural swapped and every run of the job given
    the last mission's value (RD 0.9999 for this engine; notes §5.2)."""
    whtc_weights: dict[str, float]
    fuel_density_kg_per_l: float
    co2_per_kg_fuel: float
    # auxiliaries
    aux_power_w: float
    aux_breakdown_w: dict[str, float]
    """Power of each auxiliary by its job ID (FAN, STP, AC, ES, PS) [W]."""
    # vehicle
    air_density: float
    gravity_mps2: float
    rrc_total: float
    """VECTO's total RRC for this run's mass (notes §1.3)."""
    rrc_axles: tuple[float, ...]
    """Load-corrected RRC of each axle (truck axles, then trailer axles)."""
    axle_load_shares: tuple[float, ...]
    """Segment-table share of the mass on each axle (truck axles, then trailer axles)."""
    group_load_shares: tuple[float, float, float]
    """The same summed per hatsim axle group: front, drive, trailer."""
    reduced_wheel_mass_kg: float
    dynamic_radius_m: float
    trailer_tyre_radius_m: float
    """The trailer tyre's own r_dyn (VECTO uses the drive axle's for all wheels)."""
    cda_m2: float
    cda_table: list[tuple[float, float]]
    # engine
    engine_inertia_kgm2: float
    engine_characteristics: EngineCharacteristics
    """Rated speed, P_max, n95h, n_lo, n_pref, shift polygons, emergency upshift and
    clutch-slip speeds (notes §4.2, §4.5)."""
    pt1_table: list[tuple[float, float]]
    """Declaration PT1 time constants [(rpm, tau_s)] for the dynamic full load."""
    # gearbox and driver
    retarder: Retarder | None
    gearbox_type: str
    shift_interruption_s: float
    min_time_between_shifts_s: float
    """VECTO's declared 2 s (end of interruption to next shift); ``truck.driveline.
    min_shift_interval_s`` holds the effective 4 s from shift start (notes §4.6)."""
    torque_reserve: float
    start_torque_reserve: float
    start_speed_mps: float
    start_acceleration_mps2: float
    lac_enabled: bool
    """Look-ahead coasting: always on in declaration mode (notes §3.1)."""
    lac_deceleration_mps2: float
    lac_min_speed_mps: float
    overspeed_mps: float
    overspeed_mode: str
    """The job's OverSpeedEcoRoll mode ('OverSpeed'; 'EcoRoll' is not implemented in 3.0.1)."""
    vsum_key: VsumKey
    job_path: Path
    files: dict[str, Path] = field(default_factory=dict)
    saved_in_declaration_mode: bool = True
    """The job's SavedInDeclMode; hatsim applies the declaration rules either way."""
    notes: tuple[str, ...] = ()
    """What the run does differently from what the job asks (e.g. an engineering-mode job run
    with the declaration rules); the CLI prints them on stderr."""


def load_vecto_job(job_path: str | Path, declaration_dir: str | Path, mission: str | None = None,
                   loading: str | None = None, loading_kg: float | None = None,
                   cycle_path: str | Path | None = None, *,
                   rrc_per_axle: bool = True, compress_cycle: bool = True) -> VectoJob:
    """Build a VECTO declaration-mode run of a tractor-semitrailer as hatsim data.

    Parameters
    ----------
    job_path : path to the ``.vecto`` job
    declaration_dir : folder with VECTO's declaration tables (SegmentTable.csv, Wheels.csv,
        Rims.csv, WHTC-Weighting-Factors.csv, PT1.csv, VAUX/, VACC/, VCDV/)
    mission : 'LongHaul', 'RegionalDelivery', ... (also 'Regional Delivery', 'RD'); None takes
        it from the cycle's file name
    loading : 'empty' | 'reference' | 'full'; None with no ``loading_kg`` means 'reference'
    loading_kg : a payload in [0, full] kg instead of a named loading
    cycle_path : the mission's ``.vdri``; None looks for ``MissionCycles/<Mission>.vdri`` (or
        ``<Mission_With_Underscores>.vdri``) in ``declaration_dir`` and leaves ``route`` None
        when there is none
    rrc_per_axle : bool
        True (default): each hatsim tyre group gets its own load-corrected RRC, so that
        sum(segment share x rr_a) equals VECTO's total RRC. False: every group gets the total
        RRC, which gives VECTO's rolling force whatever axle-load split the simulator uses.
    compress_cycle : bool
        True (default): drop the cycle's rows that repeat the previous row's target and grade
        with no stop, as VECTO does (:func:`read_cycle`): the same road in fewer samples
        (Regional Delivery: 1,788 of 25,837), the same trip to rounding (KPIs within 1e-14
        on Regional Delivery and Construction at every loading), so a long cycle's road
        takes a fourteenth of the memory. False keeps every row.

    Returns
    -------
    VectoJob
    """
    job_path = Path(job_path)
    src = str(job_path)
    tables = decl.DeclarationTables.read(declaration_dir)
    job = read_job(job_path)
    if job.engine_only_mode:
        raise HatsimInputError("EngineOnlyMode jobs are not supported", source=src)
    inputs = read_job_files(job)
    veh, eng, gbx = inputs.vehicle, inputs.engine, inputs.gearbox
    fld, fmap, axle_map = inputs.full_load, inputs.fuel_map, inputs.axle_loss_map
    gear_maps = inputs.gear_loss_maps
    retarder = None
    if inputs.retarder_loss_map is not None:
        retarder = Retarder(veh.retarder_type, veh.retarder_ratio, inputs.retarder_loss_map)

    # --- checks on what hatsim can model
    if decl.norm_key(veh.category) != "tractor":
        raise HatsimInputError(f"VehCat {veh.category!r}: hatsim models tractor-semitrailers "
                               "(VehCat 'Tractor')", source=str(veh.path), field="VehCat")
    if len(veh.axles) != 2:
        raise HatsimInputError(f"{len(veh.axles)} truck axles: hatsim's tractor has a steer "
                               "and a drive axle (4x2)", source=str(veh.path))
    if decl.norm_key(gbx.gearbox_type) != "amt" or gbx.torque_converter:
        raise HatsimInputError(f"GearboxType {gbx.gearbox_type!r}: only AMT without torque "
                               "converter is supported", source=str(gbx.path))

    # --- segment, mission, loading (notes §1.1, §1.2)
    seg = decl.find_segment(tables, veh.category, veh.axle_configuration, veh.gvw_kg)
    cycle = None
    if mission is None:
        if cycle_path is None:
            raise HatsimInputError(f"give a mission ({', '.join(seg.mission_names)}) or a "
                                   "cycle_path to take it from", source=src, field="mission")
        mission_name = mission_from_cycle_name(cycle_path)
    else:
        mission_name = decl.canonical_mission(mission) or mission
    if mission_name not in seg.mission_names:
        raise HatsimInputError(f"mission {mission if mission is not None else mission_name!r} "
                               f"is not a mission of HDV class {seg.hdv_class} "
                               f"({seg.vehicle_category} {seg.axle_configuration}, "
                               f"{seg.gvw_kg / 1000:g} t); allowed: "
                               f"{', '.join(seg.mission_names)}"
                               + (f" (taken from the cycle file name "
                                  f"{Path(cycle_path).name!r}; pass the mission explicitly, "
                                  "e.g. --mission RegionalDelivery)" if mission is None else ""),
                               source=src, field="mission")
    mis = seg.mission(mission_name)
    if veh.curb_mass_kg + mis.mass_extra_kg > veh.gvw_kg:
        raise HatsimInputError(
            f"CurbWeight {veh.curb_mass_kg:g} kg + the standard trailer {mis.mass_extra_kg:g} kg "
            f"is above MassMax {veh.gvw_kg / 1000:g} t: no payload fits (allowed CurbWeight: up "
            f"to {veh.gvw_kg - mis.mass_extra_kg:g} kg)", source=str(veh.path),
            field="CurbWeight")
    loads = decl.loading_masses(veh.curb_mass_kg, mis.mass_extra_kg, mis.reference_load_kg,
                                veh.gvw_kg)
    load_notes = ()
    if mis.reference_load_kg > loads["full"]:
        load_notes = (f"the segment table's reference loading {mis.reference_load_kg:g} kg is "
                      f"above the full loading {loads['full']:g} kg (MassMax - trailer - "
                      "CurbWeight); hatsim runs the full loading as the reference",)
    if loading is not None and loading_kg is not None:
        raise HatsimInputError("give loading or loading_kg, not both", source=src,
                               field="loading")
    if loading_kg is not None:
        lk = float(loading_kg)
        if not (math.isfinite(lk) and 0.0 <= lk <= loads["full"]):
            raise HatsimInputError(f"loading_kg = {loading_kg!r} is outside the allowed range "
                                   f"[0, {loads['full']:g}] kg", source=src, field="loading_kg")
        loading_name = "custom"
    else:
        loading_name = "reference" if loading is None else str(loading).strip().lower()
        if loading_name not in loads:
            raise HatsimInputError(f"loading {loading!r} unknown; allowed: "
                                   f"{', '.join(LOADINGS)}", source=src, field="loading")
        lk = loads[loading_name]
    total = veh.curb_mass_kg + mis.mass_extra_kg + lk

    # --- cycle
    if cycle_path is None:
        stem = "_".join(_split_camel(mission_name))
        for cand in (Path(declaration_dir) / "MissionCycles" / f"{mission_name}.vdri",
                     Path(declaration_dir) / "MissionCycles" / f"{stem}.vdri"):
            if cand.is_file():
                cycle_path = cand
                break
    if cycle_path is not None:
        cp = Path(cycle_path)
        if not cp.is_file():
            raise HatsimInputError(f"cycle file {str(cp)!r} not found", source=src,
                                   field="cycle_path")
        cycle = read_cycle(cp, compress=compress_cycle)

    # --- wheels, RRC, reduced mass (notes §1.3-1.5)
    axles = []
    for k, (a, s) in enumerate(zip(veh.axles, mis.truck_axle_shares)):
        inertia, _, _ = decl.wheel_data(tables, a.tyre)
        axles.append(decl.AxleTyres(s, a.rrc_iso, a.fz_iso_n, a.twin_tyres, a.tyre, inertia))
    if len(mis.truck_axle_shares) != len(veh.axles):
        raise HatsimInputError(f"AxleConfig.Type {veh.axle_configuration!r} has "
                               f"{len(mis.truck_axle_shares)} axles in VECTO's segment table "
                               f"(class {seg.hdv_class}), AxleConfig.Axles lists "
                               f"{len(veh.axles)}", source=str(veh.path), field="AxleConfig")
    if not mis.trailer_axle_shares:
        raise HatsimInputError(f"mission {mission_name} of class {seg.hdv_class} has no "
                               "trailer", source=str(tables.segment.path))
    t_inertia, _, _ = decl.wheel_data(tables, decl.TRAILER_TYRE)
    for s in mis.trailer_axle_shares:
        axles.append(decl.AxleTyres(s, decl.TRAILER_RRC_ISO, decl.TRAILER_FZ_ISO_N,
                                    decl.TRAILER_TWIN_TYRES, decl.TRAILER_TYRE, t_inertia))
    rrc_each = tuple(decl.axle_rrc(a, total) for a in axles)
    rrc = decl.total_rrc(axles, total)
    r_dyn = decl.dynamic_radius_m(tables, veh.axles[1].tyre, veh.rim)   # drive axle, §1.4
    r_trailer = decl.dynamic_radius_m(tables, decl.TRAILER_TYRE, veh.rim)
    m_red = decl.reduced_wheel_mass_kg(axles, r_dyn)
    shares = tuple(a.share for a in axles)
    n_tr = len(mis.trailer_axle_shares)
    group_shares = (shares[0], shares[1], float(sum(shares[2:])))
    if rrc_per_axle:
        # Group values such that sum(group share x group rr_a) = RRC: the trailer axles share
        # one tyre and one share, so their group value is one axle's.
        rr_front, rr_drive = rrc_each[0], rrc_each[1]
        rr_trailer = float(sum(s * r for s, r in zip(shares[2:], rrc_each[2:])) / group_shares[2])
    else:
        rr_front = rr_drive = rr_trailer = rrc

    # --- air (notes §1.6)
    a123 = decl.crosswind_parameters(tables, mis.crosswind_set)
    cda_table = decl.crosswind_cda_curve(veh.cda_m2, a123)

    # --- engine (notes §4.2) and auxiliaries (notes §2)
    inertia = decl.engine_inertia_kgm2(eng.displacement_l)
    try:
        ch = decl.engine_characteristics(fld.speed_rpm, fld.full_load_nm, eng.idle_speed_rpm)
    except HatsimInputError as exc:
        raise HatsimInputError(str(exc), source=f"{job_path}: {fld.path}",
                               field=exc.field) from None
    # the fuel map must cover the speeds the engine runs at: idle to n95h (VECTO's shift
    # polygons keep it there); fuel outside it would be read on the map's edge
    lo, hi = float(np.min(fmap.speed_rpm)), float(np.max(fmap.speed_rpm))
    if lo > eng.idle_speed_rpm + 1.0 or hi < ch.n95h_rpm - 1.0:
        raise HatsimInputError(f"the fuel map covers {lo:g}-{hi:g} rpm; it must cover the "
                               f"engine's range from idle {eng.idle_speed_rpm:g} rpm to n95h "
                               f"{ch.n95h_rpm:.0f} rpm", source=f"{job_path}: {fmap.path}",
                               field="engine speed [rpm]")
    aux_w: dict[str, float] = {}
    seen = set()
    for a in job.aux:
        kind = decl.AUX_TYPES.get(decl.norm_key(a.type))
        try:
            aux_w[a.id] = decl.aux_power_w(tables, a.type, a.technology, mission_name,
                                           seg.hdv_class, list(a.tech_list))
        except HatsimInputError as exc:
            raise HatsimInputError(f"auxiliary {a.id!r}: {exc}", source=src, field="Aux") from None
        seen.add(kind)
    missing = [v for v in decl.AUX_TYPES.values() if v not in seen]
    if missing:
        raise HatsimInputError(f"declaration mode needs all five auxiliaries; missing "
                               f"{', '.join(missing)}", source=src, field="Aux")
    aux_total = float(sum(aux_w.values()))

    # --- WHTC (notes §5.2): intended, and as released (last mission of the segment)
    w = decl.whtc_weights(tables, mission_name)
    cf = decl.whtc_factor(w, eng.whtc_urban, eng.whtc_rural, eng.whtc_motorway)
    w_last = decl.whtc_weights(tables, seg.mission_names[-1])
    cf_rel = decl.whtc_factor_as_released(w_last, eng.whtc_urban, eng.whtc_rural,
                                          eng.whtc_motorway)

    # --- the Truck
    geo = generic_40t()
    tyre = dict(rr_b=0.0, rolling_radius_m=r_dyn)
    effective_shift_spacing = (decl.AMT_TRACTION_INTERRUPTION_S * 2
                               + decl.MIN_TIME_BETWEEN_SHIFTS_S)          # notes §4.6
    data = dict(
        name=f"VECTO {job_path.stem} {mission_name} {loading_name}",
        tractor=dict(geo.tractor.model_dump(), mass_kg=veh.curb_mass_kg),
        trailer=dict(geo.trailer.model_dump(), mass_kg=mis.mass_extra_kg + lk, payload_kg=lk,
                     axles=n_tr),
        aero=dict(cd=veh.cda_m2 / geo.aero.frontal_area_m2,
                  frontal_area_m2=geo.aero.frontal_area_m2, air_density_kg_m3=AIR_DENSITY_KG_M3,
                  cda_table=cda_table,
                  centre_of_pressure_height_m=geo.aero.centre_of_pressure_height_m),
        tyres_front=dict(geo.tyres_front.model_dump(), **tyre, rr_a=rr_front,
                         wheels=axles[0].tyres, wheel_inertia_kgm2=axles[0].inertia_kgm2),
        tyres_drive=dict(geo.tyres_drive.model_dump(), **tyre, rr_a=rr_drive,
                         wheels=axles[1].tyres, wheel_inertia_kgm2=axles[1].inertia_kgm2),
        tyres_trailer=dict(geo.tyres_trailer.model_dump(), **tyre, rr_a=rr_trailer,
                           wheels=sum(a.tyres for a in axles[2:]),
                           wheel_inertia_kgm2=t_inertia),
        driveline=dict(
            gears=[dict(ratio=g.ratio, loss_map=m.as_rows())
                   for g, m in zip(gbx.gears, gear_maps)],
            axle_ratio=gbx.axle.ratio, axle_loss_map=axle_map.as_rows(),
            shift_interruption_s=decl.AMT_TRACTION_INTERRUPTION_S,
            min_shift_interval_s=effective_shift_spacing,
            torque_reserve=decl.TORQUE_RESERVE, start_gear=0,
            # VECTO 3.0.1 reads the retarder ratio but does not apply it (notes §4.4)
            retarder=None if retarder is None else dict(
                position=decl.norm_key(retarder.type), ratio=1.0,
                loss=list(zip(retarder.loss_map.speed_rpm.tolist(),
                              retarder.loss_map.loss_torque_nm.tolist())))),
        engine=dict(
            name=eng.model_name or job_path.stem, displacement_l=eng.displacement_l,
            idle_speed_rpm=eng.idle_speed_rpm, max_speed_rpm=float(fld.speed_rpm[-1]),
            inertia_kgm2=inertia,
            full_load=list(zip(fld.speed_rpm.tolist(), fld.full_load_nm.tolist())),
            drag=list(zip(fld.speed_rpm.tolist(), fld.drag_nm.tolist())),
            fuel_map=fmap.as_rows(), whtc_urban=eng.whtc_urban, whtc_rural=eng.whtc_rural,
            whtc_motorway=eng.whtc_motorway, aux_power_w=aux_total,
            pt1_time_constant=decl.pt1_table(tables)),
        eaxle=dict(geo.eaxle.model_dump(), enabled=False),
        gravity_mps2=GRAVITY_MPS2,
        rotating_mass_kg=m_red,
    )
    truck = build(Truck, data, source=src)

    vacc = read_referenced(job_path, read_vacc, tables.root / "VACC" / seg.vacc_file,
                           "segment .vacc file")
    cycle_name = cycle.path.name if cycle is not None and cycle.path is not None else None
    return VectoJob(
        truck=truck, mission=mission_name, loading=loading_name, loading_kg=lk,
        total_mass_kg=total, curb_mass_kg=veh.curb_mass_kg, trailer_mass_kg=mis.mass_extra_kg,
        hdv_class=seg.hdv_class, route=cycle.route if cycle is not None else None, cycle=cycle,
        accel_table=vacc,
        whtc_factor=cf, whtc_factor_as_released=cf_rel, whtc_weights=w,
        fuel_density_kg_per_l=FUEL_DENSITY_KG_PER_L, co2_per_kg_fuel=CO2_PER_KG_FUEL,
        aux_power_w=aux_total, aux_breakdown_w=aux_w,
        air_density=AIR_DENSITY_KG_M3, gravity_mps2=GRAVITY_MPS2,
        rrc_total=rrc, rrc_axles=rrc_each, axle_load_shares=shares,
        group_load_shares=group_shares, reduced_wheel_mass_kg=m_red, dynamic_radius_m=r_dyn,
        trailer_tyre_radius_m=r_trailer, cda_m2=veh.cda_m2, cda_table=cda_table,
        engine_inertia_kgm2=inertia, engine_characteristics=ch,
        pt1_table=truck.engine.pt1_time_constant,
        retarder=retarder, gearbox_type=gbx.gearbox_type,
        shift_interruption_s=decl.AMT_TRACTION_INTERRUPTION_S,
        min_time_between_shifts_s=decl.MIN_TIME_BETWEEN_SHIFTS_S,
        torque_reserve=decl.TORQUE_RESERVE, start_torque_reserve=decl.START_TORQUE_RESERVE,
        start_speed_mps=decl.START_SPEED_MPS,
        start_acceleration_mps2=decl.START_ACCELERATION_MPS2,
        lac_enabled=True, lac_deceleration_mps2=decl.LAC_DECELERATION_MPS2,
        lac_min_speed_mps=decl.LAC_MIN_SPEED_KMH / KMH_PER_MPS,
        overspeed_mps=decl.OVERSPEED_KMH / KMH_PER_MPS, overspeed_mode=job.overspeed_mode,
        vsum_key=VsumKey(input_file=job_path.name, cycle=cycle_name,
                         mass_kg=veh.curb_mass_kg + mis.mass_extra_kg, loading_kg=lk,
                         loading=loading_name),
        job_path=job_path, saved_in_declaration_mode=job.declaration_mode,
        notes=_job_notes(job) + load_notes + _missing_ignored_files(inputs),
        files={"vehicle": veh.path, "engine": eng.path, "gearbox": gbx.path,
               "full_load": fld.path, "fuel_map": fmap.path, "axle_loss_map": axle_map.path,
               "vacc": vacc.path, **({"cycle": cycle.path} if cycle is not None else {})},
    )


def _job_notes(job: JobFile) -> tuple[str, ...]:
    if job.declaration_mode:
        return ()
    return (f"{job.path.name} was saved in engineering mode (SavedInDeclMode = false); hatsim "
            "runs it in declaration mode: masses, loadings, auxiliaries, the .vacc and the "
            "driver settings come from the declaration tables and VECTO's declaration rules, "
            "not from the job's Loading, VACC, LAC, OverSpeedEcoRoll or auxiliary files",)


def _missing_ignored_files(inputs: JobFiles) -> tuple[str, ...]:
    """A note for each file reference declaration mode ignores that points at no file: the
    run does not need it, but a wrong path often means the job is not the one meant."""
    return tuple(
        f"{owner.path.name}: {field} = {str(p)!r} points at a file that does not exist; "
        "declaration mode does not use this field, so the run goes on without it"
        for owner in (inputs.job, inputs.vehicle, inputs.gearbox)
        for field, p in owner.ignored_files if not p.is_file())


def _split_camel(name: str) -> list[str]:
    return re.findall(r"[A-Z][a-z]*|[a-z]+|\d+", name) or [name]


def load_vecto_runs(job_path: str | Path, declaration_dir: str | Path,
                    cycles: dict[str, str | Path] | None = None, **kwargs) -> list[VectoJob]:
    """All runs VECTO makes of a declaration job.

    Each mission of the vehicle's segment (in VECTO's enum order), with empty, reference and
    full loading (notes §1.1).

    Parameters
    ----------
    job_path : path to the ``.vecto`` job
    declaration_dir : folder with VECTO's declaration tables
    cycles : dict, optional
        Mission name (any form :func:`~hatsim.io.vecto.declaration.canonical_mission`
        knows) -> ``.vdri`` path; a mission without one gets the cycle
        :func:`load_vecto_job` finds, or none.
    **kwargs
        Passed on to :func:`load_vecto_job` (``rrc_per_axle``, ``compress_cycle``).

    Returns
    -------
    list of VectoJob
    """
    job_path = Path(job_path)
    tables = decl.DeclarationTables.read(declaration_dir)
    veh = read_referenced(job_path, read_vveh, read_job(job_path).vehicle_file, "VehicleFile")
    seg = decl.find_segment(tables, veh.category, veh.axle_configuration, veh.gvw_kg)
    cycles = {decl.canonical_mission(k) or k: v for k, v in (cycles or {}).items()}
    return [load_vecto_job(job_path, declaration_dir, m, ld, cycle_path=cycles.get(m), **kwargs)
            for m in seg.mission_names for ld in LOADINGS]
