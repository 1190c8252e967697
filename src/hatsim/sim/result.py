"""A simulation's result: the time series, the KPIs and what produced them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from hatsim import kpis as _kpis
from hatsim.sim.layout import COLUMN_DOCS, COLUMN_UNITS

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class Result:
    """A simulation's time series (``df``, SI units, one row per step or per output interval;
    powers are means over a row's ``dt_s``) and its KPIs (``kpis``, always of every step),
    with the inputs that produced them. ``df`` is None from
    :func:`hatsim.sim.run.simulate_streamed`, whose rows went to its sink.

    ``units`` and ``docs`` give each column's unit and meaning
    (:data:`hatsim.sim.layout.OUTPUTS`).
    """

    df: pd.DataFrame | None
    kpis: dict
    truck: object
    route: object
    driver: object
    options: object
    strategy: str

    units = COLUMN_UNITS
    docs = COLUMN_DOCS

    def plot(self, figure: str = "speed", title: str = ""):
        """One of the run's figures (:data:`hatsim.report.figures.RESULT_FIGURES`: 'speed',
        'elevation', 'power', 'soc', 'fuel', 'axle_loads') as a matplotlib Figure, not
        attached to pyplot: ``res.plot("power").savefig("power.png")``; Jupyter shows it."""
        from hatsim.report.figures import result_figure

        return result_figure(self, figure, title=title)

    def to_html(self, path, *, title: str | None = None, scenario=None):
        """Write the self-contained HTML report of this run to ``path``
        (:func:`hatsim.report.html.report_html`): KPI tables, the figures embedded, the
        parameters, the hatsim version; with a ``scenario``
        (:func:`hatsim.load_scenario`), its file echoed back and the checksums of the files
        it read. Returns the path."""
        from hatsim.report.html import write_report

        return write_report(path, self, title=title or getattr(scenario, "name", None)
                            or f"{self.truck.name} on {self.route.name}", scenario=scenario)

    def _repr_html_(self) -> str:
        """The summary KPI table, as Jupyter shows a Result."""
        from hatsim.report.html import kpi_table_html

        return kpi_table_html(self)

    def energy_balance(self) -> dict:
        """Trip energies [J] of every source and sink and the relative residual
        (:func:`hatsim.kpis.energy_balance`)."""
        return _kpis.energy_balance(self.df)
