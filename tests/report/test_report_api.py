"""Result.plot, Result.to_html and Result._repr_html_ (the Python side of the report)."""

from __future__ import annotations

import base64
import re

import pytest

from hatsim import HatsimInputError, paper_profile, preset, simulate
from hatsim.report.figures import RESULT_FIGURES, _thin
from hatsim.report.html import fmt


@pytest.fixture(scope="module")
def res():
    route = paper_profile(ramp_length_m=600.0, flat_lengths_m=(300.0, 200.0, 300.0))
    return simulate(preset("eu-40t-etrailer"), route, "rules")


def test_repr_html_is_the_kpi_table(res):
    html = res._repr_html_()
    assert html.lstrip().startswith("<table")
    for key in ("fuel_l_per_100km", "soc_end", "peak_em_power_kw"):
        assert f"<td>{fmt(res.kpis[key])}</td>" in html


def test_to_html_embeds_every_figure(res, tmp_path):
    path = res.to_html(tmp_path / "r.html", title="a <b> test")
    html = path.read_text()
    assert "a &lt;b&gt; test" in html                       # escaped, not markup
    pngs = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert len(pngs) == len(RESULT_FIGURES)                  # a battery: the SOC figure too
    assert all(base64.b64decode(p).startswith(b"\x89PNG\r\n\x1a\n") for p in pngs)
    assert "No scenario file" in html and "src=\"http" not in html


def test_plot_gives_a_figure_and_names_the_allowed_ones(res):
    fig = res.plot("axle_loads")
    assert len(fig.axes) == 3 and all(ax.lines for ax in fig.axes)
    with pytest.raises(HatsimInputError, match="unknown figure 'nope'; allowed: speed"):
        res.plot("nope")


def test_thinning_keeps_every_extreme():
    import numpy as np

    x = np.arange(100_000, dtype=float)
    y = np.sin(x / 300.0) + (x == 12_345) * 5.0 - (x == 77_777) * 4.0
    tx, ty = _thin(x, y, n=500)
    assert tx.size < 2_500 and np.all(np.diff(tx) > 0)
    assert ty.max() == y.max() and ty.min() == y.min()
    assert tx[0] == x[0] and tx[-1] == x[-1]
