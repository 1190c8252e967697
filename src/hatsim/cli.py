"""Command line: a thin layer over the Python API.

Every bad input ends as one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import math
import signal
import sys
from pathlib import Path
from typing import Optional

import typer

from hatsim.errors import HatsimInputError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
                  help="hatsim: hybrid articulated heavy-truck simulator.")


@app.callback()
def _root() -> None:
    """hatsim: hybrid articulated heavy-truck simulator."""


_AS_PROGRAM = False
"""True when :func:`main` runs as the program (the ``hatsim`` script): the process is the
command's alone."""


def _compiler_without_blas_probe() -> None:
    """Load numba's array registries without their BLAS probe, when the process is the
    command's alone (:data:`_AS_PROGRAM`).

    On the first compilation or cache load in a process, numba imports ``numba.np.arraymath``,
    which imports ``scipy.linalg`` (0.1-0.15 s of ``hatsim vecto``, whose whole process takes
    0.7-0.9 s) only to choose, for ``np.convolve`` and ``np.correlate``, between a BLAS
    inner product and a plain loop (``np.dot`` and ``np.linalg`` check for BLAS themselves
    when they are compiled). hatsim calls neither (``tests/test_cli_tools.py`` holds it),
    so the probe is answered "no" here: ``scipy.linalg.cython_blas`` is hidden for the one
    import of ``numba.np.arraymath`` and is importable as usual afterwards. Called with
    ``argv`` (in a caller's process, whose own numba code may convolve), :func:`main`
    leaves numba as it is.
    """
    if not _AS_PROGRAM or "numba.np.arraymath" in sys.modules \
            or "scipy.linalg.cython_blas" in sys.modules:
        return
    sys.modules["scipy.linalg.cython_blas"] = None        # import raises ImportError
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        del sys.modules["scipy.linalg.cython_blas"]


def _fail(exc: Exception) -> None:
    typer.echo(f"hatsim: error: {exc}", err=True)
    raise typer.Exit(code=2)


FUEL_MAP_NOTE_SHARE = 0.01
"""Share of the trip time outside the fuel map above which the commands say so (a launch's
fraction of a second above the map is normal; the KPI fuel_map_outside_s has it exactly)."""


def _note_fuel_map(res) -> None:
    """Say on stderr when the engine ran outside its fuel map (fuel read on the map's edge)."""
    t_out = res.kpis.get("fuel_map_outside_s", 0.0)
    share = t_out / max(res.kpis["trip_time_s"], 1e-9)
    if share > FUEL_MAP_NOTE_SHARE:
        typer.echo(f"hatsim: note: the engine ran outside its fuel map for {t_out:.1f} s "
                   f"({share:.1%} of the trip); the fuel there is read on the map's edge "
                   "(column fuel_map_outside of the time series)", err=True)


def _fail_if_incomplete(res, source: str, out: Optional[Path]) -> None:
    """A trip that did not reach the end gives no trip figures: exit 2, saying how far it got
    (the time series, if written, shows where and why)."""
    if res.kpis["completed"]:
        return
    where = f"; the time series in {out}/ shows where" if out is not None else ""
    _fail(HatsimInputError(
        f"the trip did not complete: the truck reached {res.kpis['distance_km']:.3f} of "
        f"{res.route.length_m / 1000:.3f} km in {res.kpis['trip_time_s']:.0f} s, the time "
        f"limit (a grade it cannot climb, or targets too slow to finish){where}",
        source=source))


PAPER_OPTIONS = {"speed_kmh": "--speed-kmh", "grade_limit": "--grade-limit",
                 "ramp_length_m": "--ramp-length-m", "flat_lengths_m": "--flat-m",
                 "preset": "--preset"}
"""The paper command's option for each field an error may name."""


@app.command()
def paper(
    out: Path = typer.Option(Path("out/paper"), "--out", help="Folder for figure and CSV."),
    json_out: bool = typer.Option(False, "--json", help="Print the KPIs as one JSON object."),
    preset: str = typer.Option("cob2021", help="Truck preset."),
    speed_kmh: float = typer.Option(80.0, help="Constant speed [km/h]."),
    grade_limit: float = typer.Option(0.03, help="Steepest grade of the hill [-]."),
    ramp_length_m: float = typer.Option(math.pi * 1000.0, help="Length of hill and downhill [m]."),
    flat_m: float = typer.Option(2000.0, help="Length of each flat stretch [m]."),
    no_files: bool = typer.Option(False, "--no-files", help="Write no figure or CSV."),
):
    """Reproduce the seed paper: Fig. 4 and its table (constant-speed model, Eqs. 1-22)."""
    from hatsim.paper import reproduce

    try:
        res = reproduce(preset_name=preset, speed_kmh=speed_kmh, grade_limit=grade_limit,
                        ramp_length_m=ramp_length_m, flat_lengths_m=(flat_m,) * 3,
                        out_dir=None if no_files else out)
    except HatsimInputError as exc:
        option = PAPER_OPTIONS.get(exc.field or "")
        _fail(HatsimInputError(f"{option}: {exc}") if option else exc)
    from hatsim.paper import over_rating_note

    note = over_rating_note(res.kpis)
    if note:
        typer.echo(f"hatsim: note: {note}", err=True)
    from hatsim.io.export import dumps

    if json_out:
        typer.echo(dumps(res.kpis))
    else:
        from hatsim.paper import table

        typer.echo(table(res.kpis))
        if not no_files:
            typer.echo(f"\nwrote {out / 'paper_fig4.png'} and {out / 'paper_series.csv'}")


def _run_writers(res, kpis: dict, title: str, source, figure: bool,
                 timeseries: bool = True) -> dict:
    """The files of one run's --out: the time series (unless ``timeseries`` is False: they
    were streamed) and ``kpis``, and with ``figure`` the figures and report.html
    (``source``: the scenario or VECTO job the report echoes)."""
    from hatsim.io.export import kpis_writer, timeseries_writers

    writers = (timeseries_writers(res.df, kpis) if timeseries
               else {"kpis.json": kpis_writer(kpis)})
    if figure:
        from hatsim.report.figures import timeseries_figure
        from hatsim.report.html import report_writers

        writers["timeseries.png"] = lambda p: timeseries_figure(res.df, p, title=title)
        writers.update(report_writers(res, title=title, scenario=source))
    return writers


@app.command()
def run(
    scenario: Path = typer.Argument(..., help="Scenario TOML file."),
    out: Path = typer.Option(Path("out/run"), "--out", help="Folder for the outputs."),
    json_out: bool = typer.Option(False, "--json", help="Also print the KPIs as JSON."),
    figure: bool = typer.Option(True, "--figure/--no-figure", help="Write the figures "
                                "(PNG) and report.html."),
    output_interval: Optional[str] = typer.Option(None, "--output-interval", help="Rows of "
                                                  "the time series: every step ('step'), or "
                                                  "one per time ('1s', '2min') or distance "
                                                  "('10m', '0.5km'), its powers the means over "
                                                  "the row; default the scenario's [output] "
                                                  "interval, else every step. The KPIs are "
                                                  "the steps' whatever it is."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar (there is none "
                               "either when stderr is not a terminal)."),
):
    """Run one time-domain simulation from a scenario file.

    Writes timeseries.parquet, timeseries.csv and kpis.json into --out, and the figures
    (timeseries.png, speed.png, elevation.png, power.png, soc.png with a battery, fuel.png,
    axle_loads.png) and report.html, a self-contained report (KPIs, figures, the scenario,
    the checksums of its files). The time series is written as the simulation goes, so a
    route of any length runs in bounded memory; the figures of a series longer than 20,000
    rows are drawn from it merged to at most that many rows.
    """
    from hatsim.progress import Phases, wanted

    with Phases(2, wanted(quiet)) as phases:
        phases.start("reading the scenario")
        from hatsim.io.export import (TIMESERIES_FORMATS, atomic_output, dumps,
                                      simulate_to_files, write_files)
        from hatsim.io.scenario import load_scenario
        from hatsim.timeseries import parse_interval

        try:
            sc = load_scenario(scenario)
            interval = (sc.output_interval if output_interval is None
                        else parse_interval(output_interval))
            with atomic_output(out, tuple(TIMESERIES_FORMATS.values()) + ("kpis.json",)) as box:
                phases.start("simulating, writing the time series")
                _compiler_without_blas_probe()
                try:
                    res = simulate_to_files(box.tmp, sc.truck, sc.route, sc.strategy,
                                            sc.driver, sc.options, energy=sc.energy,
                                            output_interval=interval)
                except HatsimInputError as exc:       # what only the whole scenario shows
                    raise HatsimInputError(str(exc), source=str(scenario),
                                           field=exc.field) from None
                writers = _run_writers(res, res.kpis, sc.name, sc, figure, timeseries=False)
                phases.add(len(writers))
                write_files(box.tmp, writers, on_file=lambda n: phases.start(f"writing {n}"))
        except HatsimInputError as exc:
            _fail(exc)
    _fail_if_incomplete(res, str(scenario), out)
    _note_fuel_map(res)
    if json_out:
        typer.echo(dumps(res.kpis))
    else:
        k = res.kpis
        fuel = f"fuel {k['fuel_l_per_100km']:.1f} L/100km"
        if k.get("soc_start") is not None:
            fuel += f", SOC {k['soc_start']:.3f} -> {k['soc_end']:.3f}"
            if k.get("energy_mode") == "plug_in":
                fuel += f", {k['grid_energy_kwh']:.1f} kWh from the grid"
            elif "fuel_corrected_l_per_100km" in k:
                fuel += (f" ({k['fuel_corrected_l_per_100km']:.1f} L/100km corrected to the "
                         "start SOC)")
        typer.echo(f"{sc.name}: {k['distance_km']:.2f} km in {k['trip_time_s']:.0f} s "
                   f"({k['mean_speed_kmh']:.1f} km/h), {fuel}, "
                   f"peak e-axle {k['peak_em_power_kw']:.0f} kW; wrote {out}/")


@app.command()
def compare(
    scenario: Path = typer.Argument(..., help="Scenario TOML file (truck, route, driver)."),
    strategies: str = typer.Option("conventional,paper,rules,kingpin,ecms,dp", "--strategies",
                                   help="Comma-separated strategy names."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for compare.json, "
                                       "compare.csv, compare.png, the figures and "
                                       "report.html (the runs side by side)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object keyed by "
                                  "strategy."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar (there is none "
                               "either when stderr is not a terminal)."),
):
    """Run several strategies on the scenario's truck and route and tabulate them: fuel and
    CO2, the saving against the conventional truck (after the SOC correction), the e-axle's
    and the battery's energies, trip times."""
    from hatsim.progress import Phases, wanted

    with Phases(2, wanted(quiet)) as phases:
        phases.start("reading the scenario")
        from hatsim.compare import compare as run_compare
        from hatsim.compare import text_table
        from hatsim.io.export import dumps, write_atomically
        from hatsim.io.scenario import load_scenario
        from hatsim.strategies import strategy_by_name

        try:
            sc = load_scenario(scenario)
            names = [n.strip() for n in strategies.split(",") if n.strip()]
            if not names:
                raise HatsimInputError("--strategies: give at least one strategy name")
            built = []
            for n in names:
                try:
                    # the scenario's own [strategy] keeps its parameters
                    built.append(sc.strategy if n == sc.strategy.name
                                 else strategy_by_name(n))
                except HatsimInputError as exc:
                    raise HatsimInputError(f"--strategies: {exc}") from None
            try:
                phases.start(f"simulating {', '.join(names)}")
                _compiler_without_blas_probe()
                c = run_compare(sc.truck, sc.route, built, sc.driver, sc.options,
                                energy=sc.energy)
            except HatsimInputError as exc:
                raise HatsimInputError(str(exc), source=str(scenario),
                                       field=exc.field) from None
            table = c.to_dict()
            if out is not None:
                from hatsim.report.figures import strategies_figure
                from hatsim.report.html import report_writers

                writers = {
                    "compare.json": lambda p: p.write_text(dumps(table) + "\n"),
                    "compare.csv": lambda p: c.table.to_csv(p, float_format="%.6g"),
                    "compare.png": lambda p: strategies_figure(c.results, p, sc.name),
                    **report_writers(c.results, title=f"{sc.name}: strategies compared",
                                     scenario=sc, comparison=c.table)}
                phases.add(len(writers))
                write_atomically(out, writers, on_file=lambda n: phases.start(f"writing {n}"))
        except HatsimInputError as exc:
            _fail(exc)
    incomplete = [n for n, r in table.items() if not r["completed"]]
    if incomplete:
        _fail(HatsimInputError(f"the trip did not complete with {', '.join(incomplete)}",
                               source=str(scenario)))
    if json_out:
        typer.echo(dumps(table))
    else:
        typer.echo(f"{sc.name}: {sc.route.length_m / 1000:.2f} km, {c.energy.mode}")
        typer.echo(text_table(c))
        if out is not None:
            typer.echo(f"wrote {out / 'compare.json'}, {out / 'compare.csv'}, "
                       f"{out / 'compare.png'}, the figures and {out / 'report.html'}")


@app.command()
def vecto(
    job: Path = typer.Argument(..., help="VECTO job file (.vecto)."),
    cycle: Path = typer.Option(..., "--cycle", help="VECTO distance cycle (.vdri)."),
    loading: Optional[str] = typer.Option(None, help="empty, reference (default) or full."),
    loading_kg: Optional[float] = typer.Option(None, "--loading-kg", help="Payload [kg]."),
    mission: Optional[str] = typer.Option(None, help="Mission (default: from the cycle name)."),
    declaration: Optional[Path] = typer.Option(None, help="VECTO declaration tables folder."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for the time series, "
                                       "kpis.json (the .vsum-like KPIs), the figures and "
                                       "report.html."),
    json_out: bool = typer.Option(False, "--json", help="Print the .vsum-like KPIs as JSON."),
    figure: bool = typer.Option(True, "--figure/--no-figure", help="With --out: write the "
                                "figures (PNG) and report.html."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar (there is none "
                               "either when stderr is not a terminal)."),
):
    """Run a VECTO job's truck as a conventional vehicle on a VECTO cycle (declaration mode).

    With --out, writes timeseries.parquet, timeseries.csv and kpis.json, and (unless
    --no-figure) the figures and report.html, a self-contained report (KPIs, figures, the
    job file, the checksums of the job's files), as `hatsim run` does.
    """
    from hatsim.progress import Phases, wanted

    if loading is not None and loading not in ("empty", "reference", "full"):
        _fail(HatsimInputError(f"--loading = {loading!r}: allowed empty, reference, full"))
    if loading is not None and loading_kg is not None:
        _fail(HatsimInputError("give --loading or --loading-kg, not both"))
    with Phases(2, wanted(quiet)) as phases:
        phases.start("reading the job and the cycle")
        from hatsim.io.export import dumps, write_atomically
        from hatsim.vecto_run import load_vecto, simulate_vecto

        try:
            vjob = load_vecto(job, cycle, loading, loading_kg, mission, declaration)
            for note in vjob.notes:
                typer.echo(f"hatsim: note: {note}", err=True)
            phases.start("simulating")
            _compiler_without_blas_probe()
            # without --out only the KPIs are printed: no time series, so no pandas to import
            res, k = simulate_vecto(vjob, series=out is not None)
            if out is not None:
                from hatsim.vecto_run import job_source

                writers = _run_writers(res, k, f"{vjob.truck.name} on {cycle.name}",
                                       job_source(vjob), figure)
                phases.add(len(writers))
                write_atomically(out, writers, on_file=lambda n: phases.start(f"writing {n}"))
        except HatsimInputError as exc:
            _fail(exc)
    _fail_if_incomplete(res, str(cycle), out)
    _note_fuel_map(res)
    if json_out:
        typer.echo(dumps(k))
    else:
        typer.echo(f"{k['mission']} {k['loading_kg']:.0f} kg: {k['distance_km']:.2f} km, "
                   f"{k['time_s']:.0f} s, FC-Map {k['fc_map_g_per_km']:.1f} g/km, "
                   f"FC-Final {k['fc_final_l_per_100km']:.2f} L/100km, "
                   f"CO2 {k['co2_g_per_km']:.0f} g/km" + (f"; wrote {out}/" if out else ""))


@app.command()
def route(
    file: Path = typer.Argument(..., help="Route file (.gpx, .csv, .vdri) or a scenario "
                                "(.toml: its route, with its options)."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as one JSON "
                                  "object."),
    out: Optional[Path] = typer.Option(None, "--out", help="Folder for route.png and "
                                       "route.json."),
    smoothing_m: Optional[float] = typer.Option(None, "--smoothing-m", help="Standard "
                                                "deviation of the elevation's Gaussian "
                                                "smoothing [m] (GPX default 100, CSV 0)."),
    step_m: Optional[float] = typer.Option(None, "--step-m", help="Resampling step [m] (GPX "
                                           "default 10; CSV: the file's rows)."),
):
    """Describe a route as a run would use it: length, climb and descent, grade histogram,
    the steepest grade sustained over 500 m, and a profile figure with --out."""
    from hatsim.io.export import dumps, write_atomically
    from hatsim.road import route_summary

    try:
        if file.suffix.lower() == ".toml":
            if smoothing_m is not None or step_m is not None:
                raise HatsimInputError("--smoothing-m and --step-m are for route files; a "
                                       "scenario sets them in [route]", source=str(file))
            from hatsim.io.scenario import load_scenario_route

            rf = load_scenario_route(file)
        else:
            from hatsim.io.routes import read_route_file

            opts = {k: v for k, v in (("smoothing_m", smoothing_m), ("step_m", step_m))
                    if v is not None}
            try:
                rf = read_route_file(file, **opts)
            except HatsimInputError as exc:
                if exc.field in opts:                 # name the option the user typed
                    option = "--" + exc.field.replace("_", "-")
                    raise HatsimInputError(f"{option}: {exc}") from None
                raise
        summary = route_summary(rf.route)
        summary.update(kind=rf.kind, file=str(rf.path), smoothing_m=rf.smoothing_m,
                       step_m=rf.step_m, points=int(rf.points_distance_m.size))
        if out is not None:
            from hatsim.report.figures import route_figure

            write_atomically(out, {
                "route.json": lambda p: p.write_text(dumps(summary) + "\n"),
                "route.png": lambda p: route_figure(rf, summary, p)})
    except HatsimInputError as exc:
        _fail(exc)
    if json_out:
        typer.echo(dumps(summary))
        return
    typer.echo(route_text(summary))
    if out is not None:
        typer.echo(f"wrote {out / 'route.png'} and {out / 'route.json'}")


@app.command()
def presets(
    json_out: bool = typer.Option(False, "--json", help="Print the ratings as one JSON "
                                  "object keyed by preset."),
):
    """List the truck presets with their main ratings (a scenario names one in [truck]
    preset)."""
    from hatsim.vehicle import PRESETS, ratings

    table = {name: ratings(build()) for name, build in PRESETS.items()}
    if json_out:
        from hatsim.io.export import dumps

        typer.echo(dumps(table))
        return
    typer.echo(presets_text(table))


def presets_text(table: dict) -> str:
    """The presets command's table."""
    def num(v, fmt="{:.0f}"):
        return "-" if v is None else fmt.format(v)

    head = ("preset", "mass t", "payload t", "engine kW", "engine N m", "e-axle kW peak/cont",
            "e-axle N m", "battery")
    rows = [head]
    for name, r in table.items():
        ea = ("-" if r["eaxle_peak_power_kw"] is None else
              f"{r['eaxle_peak_power_kw']:.0f}/{r['eaxle_continuous_power_kw']:.0f}")
        batt = ("-" if r["battery_kwh"] is None else
                f"{r['battery_kwh']:.0f} kWh {r['battery_chemistry'].upper()} "
                f"{r['battery_voltage_v']:.0f} V")
        rows.append((name, num(r["mass_kg"] / 1000, "{:.1f}"),
                     num(r["payload_kg"] / 1000, "{:.1f}"), num(r["engine_peak_power_kw"]),
                     num(r["engine_peak_torque_nm"]), ea, num(r["eaxle_peak_torque_nm"]), batt))
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) if i in (0, 7) else c.rjust(w)
                               for i, (c, w) in enumerate(zip(row, widths))).rstrip()
                     for row in rows)


@app.command()
def scenario(
    template: bool = typer.Option(False, "--template", help="Print a commented scenario "
                                  "template of every field, with defaults and ranges."),
):
    """Scenario files: --template prints one with every field (generated from the models;
    it runs as it is: `hatsim scenario --template > my.toml && hatsim run my.toml`)."""
    if not template:
        _fail(HatsimInputError("say what to do: --template (see: hatsim scenario --help)"))
    from hatsim.io.template import scenario_template

    typer.echo(scenario_template(), nl=False)


def route_text(summary: dict) -> str:
    """The route command's table."""
    s = summary
    how = (f"Gaussian smoothing {s['smoothing_m']:g} m" if s["smoothing_m"] else "no smoothing")
    how += f", step {s['step_m']:g} m" if s["step_m"] else ", the file's points"
    up, down = s["max_grade_500m"], s["min_grade_500m"]
    sustained = ("shorter than 500 m" if math.isnan(up)
                 else f"{100 * up:+.1f} % up, {100 * down:+.1f} % down")
    lines = [f"{s['name']} ({s['kind']}): {s['length_m'] / 1000:.2f} km, {s['samples']} samples "
             f"from {s['points']} points ({how})",
             f"climb {s['climb_m']:.0f} m, descent {s['descent_m']:.0f} m, elevation "
             f"{s['elevation_min_m']:.0f} to {s['elevation_max_m']:.0f} m",
             f"steepest over 500 m: {sustained}; between samples {100 * s['max_grade']:+.1f} %, "
             f"{100 * s['min_grade']:+.1f} %",
             "grade [%]        share of the length"]
    for b in s["grade_histogram"]:
        lo, hi = b["from_pct"], b["to_pct"]
        label = (f"below {hi:g}" if math.isinf(lo) else f"above {lo:g}" if math.isinf(hi)
                 else f"{lo:g} to {hi:g}")
        lines.append(f"  {label:<14} {100 * b['share']:5.1f} %  {'#' * round(40 * b['share'])}")
    return "\n".join(lines)


@app.command()
def sweep(
    sweep_file: Path = typer.Argument(..., help="Sweep TOML file (a base scenario and what "
                                      "varies)."),
    out: Path = typer.Option(..., "--out", help="Folder for the results; a folder of the "
                             "same sweep is resumed (only missing points run)."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Local processes (default: "
                                          "all cores)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a "
                                            "dask.distributed scheduler to run on."),
    chunk_size: Optional[int] = typer.Option(None, "--chunk-size", help="Points per task "
                                             "(default: about 16 tasks a worker, at most 32)."),
    figure: bool = typer.Option(True, "--figure/--no-figure", help="Draw the figures."),
    time_limit: float = typer.Option(600.0, "--time-limit", help="Longest run of one point "
                                     "on local workers, in seconds (0: no limit); a point "
                                     "past it is recorded as failed and the sweep goes on."),
):
    """Run every point of a parameter sweep: a row per point (the varied keys, every KPI,
    the saving against the conventional truck, status and error) in DIR/results.parquet/
    and DIR/results.csv, and the figures."""
    from hatsim.signals import Interrupted
    from hatsim.sweeps import sweep as run_sweep

    try:
        df = run_sweep(sweep_file, out, workers=workers, scheduler=scheduler,
                       chunk_size=chunk_size, figures=figure,
                       time_limit_s=None if time_limit == 0 else time_limit)
    except HatsimInputError as exc:
        _fail(exc)
    except (KeyboardInterrupt, Interrupted):
        typer.echo(f"hatsim: the points done are kept in {out}/: run the same command to "
                   "finish the sweep", err=True)
        raise
    counts = df["status"].value_counts().to_dict() if "status" in df else {}
    said = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    typer.echo(f"{len(df)} points ({said}); wrote {out / 'results.parquet'}/ and "
               f"{out / 'results.csv'}")
    failed = df[df["status"] == "error"] if "status" in df else df.iloc[:0]
    for _, row in failed.head(3).iterrows():
        typer.echo(f"hatsim: note: point {int(row['point'])} failed: {row['error']}", err=True)


def _exit_at_once(code) -> None:
    """End the process now with status ``code``, as ``sys.exit(code)`` would, but without
    the interpreter's teardown.

    Tearing down the modules a simulation loads (numba's registries, llvmlite, scipy) costs
    a noticeable share of a second after the command has finished, with nothing left to do
    (mypy ends its runs the same way). Here the command is done: its files are written and
    closed, its output is flushed below and the ``atexit`` functions run as usual. Returns
    (and leaves the ending to Python) when anything could still need the teardown: another
    thread, a child process, a tracer or profiler (coverage, cProfile, a debugger), an
    exit status that is not a number, or output that cannot be flushed (a closed pipe,
    which Python then reports as usual).
    """
    import atexit
    import os
    import threading

    if code is None:
        code = 0
    if not isinstance(code, int) or isinstance(code, bool):
        return
    if threading.active_count() > 1 or sys.gettrace() is not None \
            or sys.getprofile() is not None:
        return
    mp = sys.modules.get("multiprocessing")
    if mp is not None and mp.active_children():
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        return
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    os._exit(code & 0xFF)


def main(argv: Optional[list[str]] = None) -> None:
    """Console entry point. A usage error (an unknown option, a value of the wrong type)
    is one line on stderr and exit status 2, like every other bad input. SIGINT and SIGTERM
    end the command with one line on stderr and exit status 130 or 143, the outputs of
    --out left as they were (:func:`hatsim.io.export.write_atomically`).

    As the program (``argv`` None: the ``hatsim`` script, ``python -m hatsim.cli``) it
    ends the process at once when the command is done (:func:`_exit_at_once`); called with
    ``argv`` it raises ``SystemExit`` as ``sys.exit`` does."""
    global _AS_PROGRAM
    _AS_PROGRAM = argv is None
    try:
        _main(argv)
    except SystemExit as exc:
        if argv is None:
            _exit_at_once(exc.code)
        raise
    finally:
        _AS_PROGRAM = False


def _main(argv: Optional[list[str]]) -> None:
    from hatsim.signals import Interrupted, install, restore

    # click's UsageError (typer vendors click in recent versions; BadParameter derives from it)
    usage_error = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
    previous = install()
    try:
        code = app(args=argv, standalone_mode=False)
    except (Interrupted, KeyboardInterrupt) as exc:
        if not isinstance(exc, Interrupted):          # raised before install() took effect
            exc = Interrupted(signal.SIGINT)
        typer.echo(f"hatsim: interrupted by {exc} (nothing half-written is left)", err=True)
        sys.exit(exc.exit_status)
    except usage_error as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":      # plain `hatsim`: the help
            typer.echo(exc.format_message(), err=True)
            sys.exit(2)
        cmd = exc.ctx.command_path if exc.ctx is not None else "hatsim"
        typer.echo(f"hatsim: error: {exc.format_message()} (see: {cmd} --help)", err=True)
        sys.exit(2)
    except typer.Abort:
        typer.echo("hatsim: aborted", err=True)
        sys.exit(1)
    except HatsimInputError as exc:  # pragma: no cover - commands catch their own
        typer.echo(f"hatsim: error: {exc}", err=True)
        sys.exit(2)
    finally:
        restore(previous)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
