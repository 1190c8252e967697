"""The HTML report of a run or of runs side by side: one self-contained file.

The report holds the KPI tables, the figures of :data:`hatsim.report.figures.RESULT_FIGURES`
embedded as base64 PNG (no other file, no network), the scenario echoed back, the
parameters the run used, the hatsim version and the SHA-256 of every input file. It is
rendered from the Jinja2 template ``templates/report.html.j2`` with autoescaping, so a value
that holds ``<`` or ``&`` shows as it is.
"""

from __future__ import annotations

import base64
import datetime as _dt
import hashlib
import json
import math
from pathlib import Path

SUMMARY_KPIS = (
    ("distance_km", "distance [km]"),
    ("trip_time_s", "trip time [s]"),
    ("mean_speed_kmh", "mean speed [km/h]"),
    ("fuel_l_per_100km", "fuel [L/100km]"),
    ("fuel_corrected_l_per_100km", "fuel corrected to the start SOC [L/100km]"),
    ("co2_g_per_km", "CO2 [g/km]"),
    ("soc_start", "SOC at the start [-]"),
    ("soc_end", "SOC at the end [-]"),
    ("grid_energy_kwh", "energy from the grid [kWh]"),
    ("peak_engine_power_kw", "peak engine power [kW]"),
    ("peak_em_power_kw", "peak e-axle motor power [kW]"),
    ("brake_energy_kwh", "energy into the brakes [kWh]"),
    ("completed", "trip completed"),
)
"""The KPIs of the report's first table (those a run has), with their labels."""

ELIDE_AFTER = 12
"""Lists longer than this are shortened in the report's parameter listing."""


def fmt(value) -> str:
    """A KPI value as the report prints it: numbers to 6 significant digits, booleans as
    yes/no, missing or non-finite values as a dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else "–"
    if hasattr(value, "item"):                  # a numpy scalar
        return fmt(value.item())
    if isinstance(value, (list, tuple)):
        return "; ".join(fmt(v) for v in value) or "–"
    return str(value)


def sha256_file(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _elide(obj):
    """A model dump with long lists (curves, maps) shortened to their length."""
    if isinstance(obj, dict):
        return {k: _elide(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        if len(obj) > ELIDE_AFTER:
            return f"[{len(obj)} values]"
        return [_elide(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def _parameters(res) -> str:
    """The truck, driver and options a run used, as indented JSON."""
    data = {"truck": res.truck.model_dump(mode="json"),
            "driver": res.driver.model_dump(mode="json"),
            "options": res.options.model_dump(mode="json"),
            "strategy": res.strategy}
    return json.dumps(_elide(data), indent=2)


def _kpi_rows(runs: dict, keys) -> list[dict]:
    rows = []
    for key, label in keys:
        if not any(key in r.kpis for r in runs.values()):
            continue
        rows.append({"key": key, "label": label,
                     "values": [fmt(r.kpis.get(key)) for r in runs.values()]})
    return rows


def _all_keys(runs: dict) -> list[tuple[str, str]]:
    seen: dict[str, None] = {}
    for r in runs.values():
        for k in r.kpis:
            seen.setdefault(k)
    return [(k, k) for k in seen]


def _environment():
    import jinja2

    return jinja2.Environment(
        loader=jinja2.PackageLoader("hatsim.report", "templates"),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)


def kpi_table_html(results) -> str:
    """The summary KPI table alone (a Result's ``_repr_html_`` in Jupyter)."""
    from hatsim.report.figures import _runs

    runs = _runs(results)
    template = _environment().get_template("kpis.html.j2")
    return template.render(runs=list(runs), rows=_kpi_rows(runs, SUMMARY_KPIS))


def report_html(results, *, title: str, scenario=None, comparison=None,
                figures: dict | None = None) -> str:
    """Render the report.

    Parameters
    ----------
    results : Result or dict
        One run, or run name -> Result (side by side, a column each).
    title : str
    scenario : hatsim.io.scenario.Scenario, optional
        Echoed back (its file's text) with the checksums of its input files.
    comparison : pandas.DataFrame, optional
        ``hatsim.compare.Comparison.table`` (a row per strategy), shown transposed.
    figures : dict, optional
        Figure name -> PNG bytes; default: every figure of the runs
        (:func:`hatsim.report.figures.result_figure`).

    Returns
    -------
    str
        The HTML document.
    """
    import hatsim
    from hatsim.report.figures import (RESULT_FIGURES, _runs, png_bytes, result_figure,
                                       result_figure_names)

    runs = _runs(results)
    if figures is None:
        figures = {n: png_bytes(result_figure(runs, n)) for n in result_figure_names(runs)}
    images = [{"name": n, "caption": RESULT_FIGURES.get(n, n),
               "data": base64.b64encode(png).decode("ascii")} for n, png in figures.items()]
    inputs = []
    scenario_text = None
    if scenario is not None:
        for p in scenario.inputs:
            p = Path(p)
            inputs.append({"path": str(p), "bytes": p.stat().st_size,
                           "sha256": sha256_file(p)})
        scenario_text = Path(scenario.source).read_text(encoding="utf-8")
    comp = None
    if comparison is not None:
        cols = [c for c in comparison.columns]
        comp = {"runs": [str(i) for i in comparison.index],
                "rows": [{"key": c, "values": [fmt(comparison.loc[i, c])
                                               for i in comparison.index]} for c in cols]}
    # a series streamed to disk or written at an output interval has fewer rows than the
    # trip has steps: say what the figures show
    series_notes = [f"{name}: the figures show {len(r.df):,} rows for the {r.kpis['steps']:,}"
                    " steps of the trip, consecutive steps merged (powers as means over the "
                    "time of each row, states at its end); the KPIs are those of every step."
                    for name, r in runs.items()
                    if r.df is not None and "steps" in r.kpis and len(r.df) != r.kpis["steps"]]
    first = next(iter(runs.values()))
    template = _environment().get_template("report.html.j2")
    return template.render(
        title=title, version=hatsim.__version__,
        generated=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        runs=list(runs), summary=_kpi_rows(runs, SUMMARY_KPIS),
        all_kpis=_kpi_rows(runs, _all_keys(runs)), comparison=comp, images=images,
        series_notes=series_notes,
        route={"name": first.route.name, "length_km": fmt(first.route.length_m / 1000.0)},
        scenario_text=scenario_text,
        scenario_path=None if scenario is None else str(scenario.source),
        inputs=inputs, parameters=[(n, _parameters(r)) for n, r in runs.items()])


def write_report(path: Path, results, **kwargs) -> Path:
    """Write :func:`report_html` to ``path`` (UTF-8)."""
    path = Path(path)
    path.write_text(report_html(results, **kwargs), encoding="utf-8")
    return path


def report_writers(results, *, title: str, scenario=None, comparison=None) -> dict:
    """Writers (file name -> function of the path) for the figures ``NAME.png`` of
    :data:`hatsim.report.figures.RESULT_FIGURES` and ``report.html``, for
    :func:`hatsim.io.export.write_atomically`. Each figure is drawn once: its PNG is both
    the file and the report's image."""
    from hatsim.report.figures import _runs, png_bytes, result_figure, result_figure_names

    runs = _runs(results)
    names = result_figure_names(runs)
    pngs: dict[str, bytes] = {}

    def png(name: str) -> bytes:
        if name not in pngs:
            pngs[name] = png_bytes(result_figure(runs, name))
        return pngs[name]

    writers = {f"{n}.png": (lambda p, n=n: p.write_bytes(png(n))) for n in names}
    writers["report.html"] = lambda p: write_report(
        p, runs, title=title, scenario=scenario, comparison=comparison,
        figures={n: png(n) for n in names})
    return writers
