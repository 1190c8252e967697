"""``simulate``: a truck, a route, a strategy, a driver and options in; a :class:`Result` out.

It validates the inputs, builds the loop's parameters and tables (:mod:`hatsim.sim.build`),
lets the strategy set itself up over the route, runs the compiled loop
(:mod:`hatsim.sim.loop`) and turns its records into a DataFrame and KPIs
(:mod:`hatsim.kpis`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
from pydantic import ValidationError

from hatsim.errors import HatsimInputError, from_validation_error
from hatsim.kpis import DIESEL, FuelSpec, RecordColumns, TripSums, has_electric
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


CHUNK_ROWS_MAX = 1 << 15
"""Most records a chunk holds (32,768, about 12 MB): a longer trip runs in several chunks,
so its records need bounded memory whatever the route's length when they are streamed
(:func:`record_chunks`); a call of the loop per chunk costs microseconds."""


def record_chunks(truck: Truck, route: Route, strategy: Strategy, driver: Driver,
                  options: SimOptions, energy: EnergyOptions | None = None, *,
                  chunk_rows: int | None = None) -> Iterator[np.ndarray]:
    """Run the loop and yield its records (OUTPUT_DTYPE, one per step) chunk by chunk, in
    order: the loop stops when a chunk is full and goes on from its state into the next
    one, so the records are those of a run in one piece.

    ``chunk_rows`` is the size of every chunk; by default the first is as long as the trip
    is expected to be (so most trips are one chunk) and none is longer than
    :data:`CHUNK_ROWS_MAX`. Each chunk is a new array the caller may keep.
    """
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
    if chunk_rows is None:
        # distance steps (about half of them long ones with adaptive steps: a VECTO mission
        # takes 0.6 of route / ds_max, a constant-speed road far fewer), standing time steps
        # and the slow ones of launches; a trip that needs more goes on in the next chunk
        per_m = (0.7 if options.adaptive_steps else 1.2) / options.ds_max_m
        chunk_rows = min(int(per_m * route.length_m
                             + float(np.sum(route.stop_s)) / options.dt_max_s + 2_000),
                         CHUNK_ROWS_MAX)
    state, step, mem = layout.new_state(), layout.new_step(), mem.copy()
    done_rows = 0
    while True:
        room = options.max_rows - done_rows
        if room <= 0:
            raise HatsimInputError(f"the trip needs more than options.max_rows = "
                                   f"{options.max_rows} steps; raise it or the step lengths",
                                   field="options.max_rows")
        out = np.zeros(min(chunk_rows, room), layout.OUTPUT_DTYPE)
        n = kernel(li.params, li.fbuf, li.ibuf, li.index, out, state, step, decide, sdata,
                   mem, plan)
        done_rows += n
        if n:
            yield out if n == out.size else out[:n]
        if n < out.size or state[0]["vehicle"]["at_end"]:
            return


def run_records(truck: Truck, route: Route, strategy: Strategy, driver: Driver,
                options: SimOptions, energy: EnergyOptions | None = None) -> np.ndarray:
    """Run the loop and return its records (OUTPUT_DTYPE), one per step, in one array."""
    chunks = list(record_chunks(truck, route, strategy, driver, options, energy))
    if len(chunks) == 1:
        return chunks[0]
    return np.concatenate(chunks) if chunks else np.zeros(0, layout.OUTPUT_DTYPE)


def simulate(truck: Truck, route: Route, strategy: Strategy | str = "none",
             driver: Driver | dict | None = None, options: SimOptions | dict | None = None,
             *, fuel: FuelSpec = DIESEL, energy: EnergyOptions | dict | None = None,
             output_interval: str | tuple[str, float] | None = None) -> Result:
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
    output_interval : str or (kind, value), optional
        The time series' rows: every step (None, 'step'), or one row per interval of time
        ('1s', '2min') or distance ('10m', '0.5km'), each merging its steps
        (:mod:`hatsim.timeseries`: powers as means over the row's time, states at its end).
        The KPIs are the steps' whatever the interval.

    Returns
    -------
    Result
        ``df``: one row per step or interval (SI units; power columns are means over the
        row's ``dt_s``), ``kpis``: trip KPIs.
        A truck that cannot hold the target speed slows down; ``speed_not_held`` and the KPI
        ``time_speed_not_held_s`` say so. If the trip cannot be finished (for example a grade
        the truck cannot climb), the KPI ``completed`` is False.
    """
    import pandas as pd      # here: the KPI-only path (simulate_kpis) does without it

    from hatsim.timeseries import Decimator, parse_interval

    rows = Decimator(parse_interval(output_interval, field="output_interval"))
    kept: list[np.ndarray] = []
    res = simulate_streamed(truck, route, strategy, driver, options, fuel=fuel, energy=energy,
                            sink=lambda chunk: kept.append(rows.feed(chunk)))
    kept.append(rows.flush())
    kept = [c for c in kept if c.size]
    records = (kept[0] if len(kept) == 1 else np.concatenate(kept) if kept
               else np.zeros(0, layout.OUTPUT_DTYPE))
    del kept                 # the chunks go before the frame is built from their copy
    res.df = pd.DataFrame(records)
    return res


def simulate_kpis(truck: Truck, route: Route, strategy: Strategy | str = "none",
                  driver: Driver | dict | None = None, options: SimOptions | dict | None = None,
                  *, fuel: FuelSpec = DIESEL,
                  energy: EnergyOptions | dict | None = None) -> tuple[dict, Truck]:
    """The KPIs of :func:`simulate` without its time series: the same run, its KPIs summed
    chunk by chunk from the loop's records (:class:`hatsim.kpis.TripSums`), no DataFrame,
    each chunk dropped when summed (for sweeps of many runs).

    Returns
    -------
    kpis : dict
        As ``simulate(...).kpis``.
    truck : Truck
        The truck that ran (the strategy's vehicle: the conventional one strips the e-axle).
    """
    kpis, truck, _, _, _ = _run(truck, route, strategy, driver, options, fuel, energy, None)
    return kpis, truck


def simulate_streamed(truck: Truck, route: Route, strategy: Strategy | str = "none",
                      driver: Driver | dict | None = None,
                      options: SimOptions | dict | None = None, *,
                      sink: Callable[[np.ndarray], object], fuel: FuelSpec = DIESEL,
                      energy: EnergyOptions | dict | None = None) -> Result:
    """:func:`simulate` with its records given to ``sink`` chunk by chunk (OUTPUT_DTYPE, the
    trip's steps in order) as the loop makes them, none kept: memory stays bounded whatever
    the route's length (:func:`hatsim.io.export.simulate_to_files` streams them to disk).

    Returns
    -------
    Result
        With ``df`` None.
    """
    kpis, truck, strategy, driver, options = _run(truck, route, strategy, driver, options,
                                                  fuel, energy, sink)
    return Result(df=None, kpis=kpis, truck=truck, route=route, driver=driver,
                  options=options, strategy=strategy.name)


def _run(truck, route, strategy, driver, options, fuel, energy, sink):
    """The run behind :func:`simulate_streamed` and :func:`simulate_kpis`: the KPIs summed
    over the record chunks, each chunk then given to ``sink`` (if any)."""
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
    sums = TripSums(MODE_DRIVE, electric=has_electric(truck))
    for chunk in record_chunks(truck, route, strategy, driver, options, energy):
        sums.add(RecordColumns(chunk))
        if sink is not None:
            sink(chunk)
    soc_start, _ = soc_plan(truck, energy)
    kpis = sums.kpis(truck, route, fuel, energy=energy, soc_start=soc_start)
    kpis["strategy"] = strategy.name
    kpis.update(strategy.report())
    return kpis, truck, strategy, driver, options
