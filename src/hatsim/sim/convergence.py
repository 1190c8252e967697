"""How a trip's fuel and time depend on the step settings (``SimOptions.ds_max_m``,
``dt_max_s``, with or without the adaptive steps' long ones where nothing changes): each
setting of a grid against a fine reference of fixed steps."""

from __future__ import annotations

from typing import Callable

from hatsim.params import SimOptions

FINE_STEP = (0.25, 0.05)
"""The reference step: ``ds_max_m`` [m], ``dt_max_s`` [s], every step of it (no adaptive
steps)."""


def step_convergence(run: Callable[..., tuple[float, float]], ds_max_m, dt_max_s,
                     reference=FINE_STEP, adaptive: bool | None = None) -> dict:
    """Fuel and trip time of ``run(ds_max_m, dt_max_s, adaptive_steps) -> (fuel, time_s)`` on
    a grid of step settings (with or without ``adaptive`` steps; None: as ``SimOptions``
    has it, on), relative to the reference step run with fixed steps.

    Returns ``{"reference": (fuel, time_s), (ds, dt): (fuel_rel, time_rel), ...}`` where
    ``fuel_rel`` = fuel / fuel_reference - 1 (and the same for time) [-].
    """
    if adaptive is None:
        adaptive = SimOptions().adaptive_steps
    f0, t0 = run(*reference, False)
    out: dict = {"reference": (f0, t0)}
    for ds in ds_max_m:
        for dt in dt_max_s:
            f, t = run(ds, dt, adaptive)
            out[ds, dt] = (f / f0 - 1.0, t / t0 - 1.0)
    return out


def regional_delivery_trip(vecto_dir) -> Callable[[float, float, bool], tuple[float, float]]:
    """``run(ds_max_m, dt_max_s, adaptive_steps) -> (FC-Map [g/km], time [s])``: the
    generic VECTO truck on Regional Delivery at reference loading with the ``vecto`` profile
    (``vecto_dir`` holds ``40t_truck/``, ``cycles/`` and ``declaration/``)."""
    from pathlib import Path

    from hatsim.vecto_run import run_vecto

    job = Path(vecto_dir) / "40t_truck" / "40t_Long_Haul_Truck.vecto"
    cyc = Path(vecto_dir) / "cycles" / "Regional_Delivery.vdri"

    def run(ds, dt, adaptive):
        _, k, _ = run_vecto(job, cyc, "reference", ds_max_m=ds, dt_max_s=dt,
                            adaptive_steps=adaptive)
        return k["fc_map_g_per_km"], k["time_s"]

    return run


def paper_road_trip() -> Callable[[float, float, bool], tuple[float, float]]:
    """``run(ds_max_m, dt_max_s, adaptive_steps) -> (fuel [g/km], time [s])``: the
    generic 40 t truck (conventional) on the paper's road with hatsim's default driver and
    options."""
    from hatsim.road import paper_profile
    from hatsim.sim.run import simulate
    from hatsim.vehicle import preset

    truck, road = preset("generic_40t"), paper_profile()

    def run(ds, dt, adaptive):
        k = simulate(truck, road, "none", None,
                     SimOptions(ds_max_m=ds, dt_max_s=dt, adaptive_steps=adaptive)).kpis
        return k["fuel_g_per_km"], k["trip_time_s"]

    return run
