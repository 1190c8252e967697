"""The layout is the one declaration: the time series' columns, units and the records all come
from it, and the builders fill exactly what it declares."""

from __future__ import annotations

import numpy as np
import pytest

from hatsim import Route, paper_profile, preset
from hatsim.params import Driver, SimOptions
from hatsim.sim import layout, simulate, tables
from hatsim.sim.build import loop_inputs
from hatsim.strategies import PaperStrategy


@pytest.fixture(scope="module")
def hybrid_run():
    # an e-trailer with a battery (a DC load on it), a retarder and a slippery road
    truck = preset("eu-40t-etrailer", driveline=dict(retarder=dict(position="secondary",
                                                                    loss=[[0, 10], [3000, 80]])),
                   tyres_drive=dict(mu_peak=0.25), battery=dict(aux_power_w=2000.0))
    r = paper_profile()
    stop = np.zeros(r.distance_m.size)
    stop[-1] = 5.0
    road = Route(r.distance_m, r.elevation_m, stop_s=stop, name="paper, stop at the end")
    # the paper's own case: braking assist, nothing stored (the braking resistor takes it)
    return simulate(truck, road, PaperStrategy(regeneration=False),
                    Driver(cruise_speed_mps=80 / 3.6))


def test_columns_units_and_dtypes_come_from_the_layout(hybrid_run):
    df = hybrid_run.df
    assert tuple(df.columns) == layout.COLUMNS
    for f in layout.OUTPUTS:
        assert f.unit and f.doc, f.name
        assert df[f.name].dtype == np.dtype(f.dtype), f.name
    assert hybrid_run.units["engine_power_w"] == "W"


def test_the_loop_writes_every_column(hybrid_run):
    # a column the loop forgot would stay at its zero: every one moves in this run (a hybrid
    # with a battery and a retarder on a slippery road: launch at the adhesion limit, hill,
    # downhill, a stop at the end), but maybe the flag of points outside the fuel map
    df = hybrid_run.df
    silent = [c for c in layout.COLUMNS if not np.any(df[c].to_numpy() != 0)]
    assert set(silent) <= {"fuel_map_outside"}


def test_builders_fill_exactly_the_declared_parameters_and_tables():
    truck = preset("generic_40t")
    li = loop_inputs(truck, paper_profile(), Driver(), SimOptions(), PaperStrategy())
    assert li.params.dtype == layout.PARAMS_DTYPE
    tb = li.tables
    assert tb._fields == tuple(layout.TABLE_GROUPS)
    for group, decl in layout.TABLE_GROUPS.items():
        g = getattr(tb, group)
        for t in decl:
            a = getattr(g, t.name)
            assert a.ndim == t.ndim, (group, t.name)
    assert tb.road.distance_m.size == paper_profile().distance_m.size
    np.testing.assert_array_equal(tb.gearbox.ratios, [g.ratio for g in truck.driveline.gears])


def test_pack_refuses_a_table_the_layout_does_not_declare():
    li = loop_inputs(preset("generic_40t"), paper_profile(), Driver(), SimOptions())
    arrays = {g: dict(getattr(li.tables, g)._asdict()) for g in layout.TABLE_GROUPS}
    arrays["engine"]["surprise"] = np.zeros(3)
    with pytest.raises(ValueError, match="not declared"):
        tables.pack(arrays)
    del arrays["engine"]["surprise"]
    del arrays["engine"]["drag_torque_nm"]
    with pytest.raises(ValueError, match="missing: engine.drag_torque_nm"):
        tables.pack(arrays)

