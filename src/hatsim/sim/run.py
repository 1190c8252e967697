"""``simulate``: a truck, a route, a strategy, a driver and options in; a :class:`Result` out.

It validates the inputs, builds the loop's parameters and tables (:mod:`hatsim.sim.build`),
lets the strategy set itself up over the route, runs the compiled loop
(:mod:`hatsim.sim.loop`) and turns its records into a DataFrame and KPIs
(:mod:`hatsim.kpis`).
"""

from __future__ import annotations

import numpy as np
from pydantic import ValidationError

from hatsim.errors import HatsimInputError, from_validation_error
from hatsim.kpis import DIESEL, FuelSpec, RecordColumns, trip_kpis
from hatsim.params import Driver, EnergyOptions, SimOptions, check_energy_mode
from hatsim.road import Route
from hatsim.sim import layout
from hatsim.sim.build import loop_inputs
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.sim.result import Result
from hatsim.strategies import STRATEGIES, SetupContext, Strategy, strategy_by_name
from hatsim.vehicle import Truck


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


def _strategy(strategy) -> Strategy:
    if isinstance(strategy, str):
        return strategy_by_name(strategy)
    if not isinstance(strategy, Strategy):
        raise HatsimInputError(f"strategy must be a name ({', '.join(sorted(STRATEGIES))}) or a "
                               f"Strategy, not {type(strategy).__name__}", field="strategy")
    return strategy


def _check_eaxle(truck: Truck, strategy: Strategy) -> None:
    ea = truck.eaxle
    if strategy.needs_eaxle and not (ea.enabled and ea.max_power_w > 0
                                     and ea.max_torque_nm > 0):
        why = "disabled" if not ea.enabled else "without power or torque"
        raise HatsimInputError(f"strategy {strategy.name!r} drives the trailer's e-axle, but the "
                               f"truck's e-axle is {why} (eaxle.enabled, max_power_w, "
                               "max_torque_nm); use strategy 'none' for a conventional truck",
                               field="strategy")


def soc_plan(truck: Truck, energy: EnergyOptions) -> tuple[float, float]:
    """(start SOC, target end SOC) of a trip: the battery's ``soc_initial`` and back to it
    when charge-sustaining; full and down to the window's bottom when plug-in; (0, 0)
    without a battery."""
    b = truck.battery
    if b is None:
        return 0.0, 0.0
    if energy.mode == "plug_in":
        return b.soc_max, b.soc_min
    return b.soc_initial, b.soc_initial


def run_records(truck: Truck, route: Route, strategy: Strategy, driver: Driver,
                options: SimOptions, energy: EnergyOptions | None = None) -> np.ndarray:
    """Run the loop and return its records (OUTPUT_DTYPE), one per step."""
    from hatsim.sim.loop import compiled_loop

    energy = energy if energy is not None else EnergyOptions()
    _check_eaxle(truck, strategy)
    soc_start, soc_target = soc_plan(truck, energy)
    li = loop_inputs(truck, route, driver, options, strategy, soc_start=soc_start)
    ctx = SetupContext(truck=truck, route=route, driver=driver, options=options,
                       params=li.params[0], tables=li.tables, energy=energy,
                       soc_start=soc_start, soc_target=soc_target)
    sdata, mem, plan = strategy.setup(ctx).arrays()
    kernel = compiled_loop()
    # the class's compiled function itself (on an instance it would be bound as a method)
    decide = vars(strategy).get("decide", type(strategy).decide)
    # rows: distance steps plus standing and slow time steps; grown if a trip needs more
    n_rows = min(int(2.5 * route.length_m / options.ds_max_m
                     + float(np.sum(route.stop_s)) / options.dt_max_s + 10_000),
                 options.max_rows)
    while True:
        out = np.zeros(n_rows, layout.OUTPUT_DTYPE)
        n = kernel(li.params, li.fbuf, li.ibuf, li.index, out, layout.new_state(),
                   layout.new_step(), decide, sdata, mem.copy(), plan)
        if n < n_rows:
            return out[:n]
        if n_rows >= options.max_rows:
            raise HatsimInputError(f"the trip needs more than options.max_rows = "
                                   f"{options.max_rows} steps; raise it or the step lengths",
                                   field="options.max_rows")
        n_rows = min(4 * n_rows, options.max_rows)


def simulate(truck: Truck, route: Route, strategy: Strategy | str = "none",
             driver: Driver | dict | None = None, options: SimOptions | dict | None = None,
             *, fuel: FuelSpec = DIESEL, energy: EnergyOptions | dict | None = None) -> Result:
    """Simulate ``truck`` following ``driver`` over ``route`` with an e-axle ``strategy``.

    Parameters
    ----------
    truck : Truck
    route : Route
    strategy : Strategy or str
        A registered name (``hatsim.strategies.STRATEGIES``: 'none', 'paper', ...) or a
        :class:`hatsim.strategies.Strategy` instance.
    driver : Driver or dict, optional
    options : SimOptions or dict, optional
    fuel : FuelSpec
        How fuel mass becomes litres and CO2 in the KPIs (default reference diesel B7).
    energy : EnergyOptions or dict, optional
        Charge-sustaining (default) or plug-in, and the grid's figures.

    Returns
    -------
    Result
        ``df``: one row per step (SI units; power columns are step means), ``kpis``: trip KPIs.
        A truck that cannot hold the target speed slows down; ``speed_not_held`` and the KPI
        ``time_speed_not_held_s`` say so. If the trip cannot be finished (for example a grade
        the truck cannot climb), the KPI ``completed`` is False.
    """
    import pandas as pd      # here: the KPI-only path (simulate_kpis) does without it

    df, kpis, truck, strategy, driver, options = _run(truck, route, strategy, driver, options,
                                                      fuel, energy, pd.DataFrame)
    return Result(df=df, kpis=kpis, truck=truck, route=route, driver=driver, options=options,
                  strategy=strategy.name)


def simulate_kpis(truck: Truck, route: Route, strategy: Strategy | str = "none",
                  driver: Driver | dict | None = None, options: SimOptions | dict | None = None,
                  *, fuel: FuelSpec = DIESEL,
                  energy: EnergyOptions | dict | None = None) -> tuple[dict, Truck]:
    """The KPIs of :func:`simulate` without its time series: the same run, its KPIs read
    from the loop's records (:class:`hatsim.kpis.RecordColumns`) without building a
    DataFrame, the records dropped then (for sweeps of many runs).

    Returns
    -------
    kpis : dict
        As ``simulate(...).kpis``.
    truck : Truck
        The truck that ran (the strategy's vehicle: the conventional one strips the e-axle).
    """
    _, kpis, truck, _, _, _ = _run(truck, route, strategy, driver, options, fuel, energy,
                                   RecordColumns)
    return kpis, truck


def _run(truck, route, strategy, driver, options, fuel, energy, frame):
    """The run behind :func:`simulate` and :func:`simulate_kpis`; ``frame`` turns the
    records into what the KPIs read (a DataFrame, or :class:`hatsim.kpis.RecordColumns`)."""
    if not isinstance(truck, Truck):
        raise HatsimInputError(f"truck must be a hatsim Truck (e.g. hatsim.preset('generic_40t'))"
                               f", not {type(truck).__name__}", field="truck")
    if not isinstance(route, Route):
        raise HatsimInputError(f"route must be a hatsim Route (Route, Route.from_grade, "
                               f"paper_profile, read_vdri), not {type(route).__name__}",
                               field="route")
    driver = _validated(Driver, driver, "driver")
    options = _validated(SimOptions, options, "options")
    energy = _validated(EnergyOptions, energy, "energy")
    check_energy_mode(truck, energy)
    strategy = _strategy(strategy)
    truck = strategy.vehicle(truck)
    records = run_records(truck, route, strategy, driver, options, energy)
    df = frame(records)
    soc_start, soc_target = soc_plan(truck, energy)
    kpis = trip_kpis(df, truck, route, fuel, drive_mode=MODE_DRIVE, energy=energy,
                     soc_start=soc_start)
    kpis["strategy"] = strategy.name
    kpis.update(strategy.report())
    return df, kpis, truck, strategy, driver, options
