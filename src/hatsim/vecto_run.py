"""Run a VECTO job's truck as a conventional vehicle with hatsim's ``vecto`` driver profile.

The behaviours VECTO's declaration mode has (notes: ``shared/data/vecto/VECTO-3.0.1-NOTES.md``)
are options of hatsim's own driver, gearbox and simulator, not a second simulator:

* driver: the mission's acceleration limits (.vacc), look-ahead coasting at -0.5 m/s^2 above
  50 km/h, overspeed +5 km/h downhill above 50 km/h, braking on the .vacc deceleration curve;
* gearbox: VECTO's declaration shift polygons (built from the full-load curve), skip gears,
  early upshift with 20 % reserve, 1 s traction interruption, 4 s between shift starts;
* clutch: power-conserving slip at launch (VECTO's clutch efficiency is 1);
* no tyre slip (VECTO has none); rolling resistance with VECTO's load correction;
* auxiliaries: constant mechanical power at the crankshaft;
* fuel: the .vmap triangulated in (torque, rpm) as VECTO does; FC-Final applies the WHTC
  factor (the intended weighting; VECTO 3.0.1 as released applies 0.9999, see the notes);
  CO2 = 3.16 x FC-Map (3.0.1's rule), fuel density 0.832 kg/L (``hatsim.kpis.VECTO_DIESEL``:
  the run's own KPIs use them, so it carries one fuel figure).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pydantic import ValidationError

from hatsim.errors import HatsimInputError, from_validation_error
from hatsim.kpis import VECTO_DIESEL, FuelSpec, vecto_summary
from hatsim.params import Driver, SimOptions
from hatsim.road import Route
from hatsim.vehicle import Truck

if TYPE_CHECKING:      # the simulator (and numba) loads when a job is simulated, so that a
    from hatsim.sim import Result    # job or cycle with an error is refused without it


def vecto_driver(job) -> Driver:
    acc = job.accel_table
    table = [(float(v), float(a), float(d)) for v, a, d in
             zip(acc.speed_mps, acc.a_max_mps2, acc.a_min_mps2)]
    vmax = float(np.nanmax(job.route.speed_limit_mps[np.isfinite(job.route.speed_limit_mps)]))
    return Driver(cruise_speed_mps=vmax, accel_table=table, kp_per_s=2.0, ki_per_s2=0.0,
                  lookahead_coasting=job.lac_enabled,
                  lookahead_decel_mps2=abs(job.lac_deceleration_mps2),
                  lookahead_min_speed_mps=job.lac_min_speed_mps,
                  overspeed_mps=job.overspeed_mps, overspeed_min_speed_mps=50 / 3.6,
                  overspeed_return="brake",
                  stop_clutch_speed_mps=10 / 3.6)


def vecto_options(**overrides) -> SimOptions:
    """VECTO's integration settings as :class:`SimOptions`; ``overrides`` are SimOptions
    fields (a bad name or value is an input error)."""
    data = dict(dt_max_s=0.5, ds_max_m=2.0, rotating_inertia=True, driveline_losses="maps",
                tyre_slip=False, clutch_loss=False, aero_trailer_share=0.5)
    data.update(overrides)
    try:
        return SimOptions(**data)
    except ValidationError as exc:
        raise from_validation_error(exc, source="run_vecto options") from None


def vsum_kpis(res: Result | TripKpis, job) -> dict:
    """The trip as VECTO's .vsum columns (:func:`hatsim.kpis.vecto_summary`), with the job's
    masses, WHTC factor and notes."""
    out = vecto_summary(res.kpis, mass_kg=job.curb_mass_kg + job.trailer_mass_kg,
                        loading_kg=job.loading_kg, whtc_factor=job.whtc_factor,
                        mission=job.mission)
    out["job_saved_in_declaration_mode"] = job.saved_in_declaration_mode
    out["notes"] = list(job.notes)
    return out


def load_vecto(job_path, cycle_path, loading: str | None = None,
               loading_kg: float | None = None, mission: str | None = None,
               declaration_dir=None):
    """Load the job (declaration mode) with the cycle as its route: a
    :class:`hatsim.io.vecto.VectoJob`. Arguments as for :func:`run_vecto`."""
    from hatsim.io.vecto import load_vecto_job

    for what, pth in (("job", job_path), ("cycle", cycle_path)):
        if not isinstance(pth, (str, Path)):
            raise HatsimInputError(f"{what}_path = {pth!r}: give the {what} file's path",
                                   field=f"{what}_path")
        if not Path(pth).is_file():
            raise HatsimInputError(f"{what} file not found", source=str(pth), field=what)
    job_path = Path(job_path)
    if mission is not None and not isinstance(mission, str):
        raise HatsimInputError(f"mission = {mission!r} must be a mission name",
                               source=str(job_path), field="mission")
    if loading_kg is not None:
        try:
            loading_kg = float(loading_kg)
        except (TypeError, ValueError):
            raise HatsimInputError(f"loading_kg = {loading_kg!r} is not a number",
                                   source=str(job_path), field="loading_kg") from None
    if declaration_dir is None:
        declaration_dir = _find_declaration(job_path)
    return load_vecto_job(job_path, declaration_dir, mission=mission, loading=loading,
                          loading_kg=loading_kg, cycle_path=cycle_path, rrc_per_axle=False)


@dataclass(frozen=True)
class TripKpis:
    """A run's KPIs without its time series (:func:`simulate_vecto` with ``series=False``):
    ``kpis`` as ``Result.kpis``, with the truck and route that ran."""

    kpis: dict
    truck: Truck
    route: Route


def simulate_vecto(job, options: SimOptions | None = None, *, series: bool = True):
    """Simulate a loaded job (:func:`load_vecto`) on its cycle with VECTO's driver and
    ``options`` (default :func:`vecto_options`); returns ``(result, vsum_kpis)``.

    ``result`` is a :class:`hatsim.sim.Result` (the time series and the KPIs), or with
    ``series=False`` a :class:`TripKpis`: the same run and the same KPIs, without building
    the time series (:func:`hatsim.sim.run.simulate_kpis`, which needs no pandas)."""
    from hatsim.sim.run import simulate, simulate_kpis

    options = vecto_options() if options is None else options
    fuel = FuelSpec(VECTO_DIESEL.name, job.fuel_density_kg_per_l, job.co2_per_kg_fuel)
    if series:
        res = simulate(job.truck, job.route, "none", vecto_driver(job), options, fuel=fuel)
    else:
        kpis, truck = simulate_kpis(job.truck, job.route, "none", vecto_driver(job), options,
                                    fuel=fuel)
        res = TripKpis(kpis=kpis, truck=truck, route=job.route)
    return res, vsum_kpis(res, job)


def run_vecto(job_path, cycle_path, loading: str | None = None,
              loading_kg: float | None = None, mission: str | None = None,
              declaration_dir=None, **option_overrides):
    """Load the job (declaration mode) and simulate it on the cycle.

    ``loading`` is 'empty', 'reference' (the default) or 'full'; ``loading_kg`` a payload
    instead (not both). ``option_overrides`` are :class:`SimOptions` fields.

    Returns ``(result, vsum_kpis, job)``.
    """
    options = vecto_options(**option_overrides)
    job = load_vecto(job_path, cycle_path, loading, loading_kg, mission, declaration_dir)
    res, kpis = simulate_vecto(job, options)
    return res, kpis, job


@dataclass(frozen=True)
class JobSource:
    """What the HTML report echoes of a VECTO run (in place of a scenario): the job file's
    text (``source``) and the checksums of every file listed in ``inputs``."""

    source: str
    inputs: tuple[Path, ...]


def job_source(job) -> JobSource:
    """The job file and the component files it read (vehicle, engine, gearbox, full-load
    curve, fuel map, axle loss map, acceleration limits, cycle), for the report."""
    files = [Path(job.job_path).resolve()]
    for p in job.files.values():
        p = Path(p).resolve()
        if p not in files and p.is_file():
            files.append(p)
    return JobSource(source=str(job.job_path), inputs=tuple(files))


def _find_declaration(job_path: Path) -> Path:
    for base in [job_path.parent, *job_path.parents]:
        cand = base / "declaration"
        if (cand / "SegmentTable.csv").is_file():
            return cand
    raise HatsimInputError("cannot find VECTO's declaration tables (a folder 'declaration' "
                           "with SegmentTable.csv beside or above the job); pass "
                           "--declaration DIR", source=str(job_path))
