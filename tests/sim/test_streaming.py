"""A trip in chunks: the loop resumed from its state gives the records of a run in one
piece, the KPIs summed chunk by chunk are the whole series' KPIs, and the time series at an
output interval (and its bounded preview) keeps every energy term."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

from hatsim import Route, preset
from hatsim.kpis import RecordColumns, TripSums, trip_kpis
from hatsim.params import Driver, EnergyOptions, SimOptions
from hatsim.sim import simulate
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.sim.run import record_chunks, run_records, simulate_kpis, soc_plan
from hatsim.strategies import strategy_by_name
from hatsim.timeseries import FLAGS, Decimator, Preview, merge_rows, parse_interval
from hatsim.errors import HatsimInputError

ENERGY_COLUMNS = ("engine_power_w", "fuel_rate_g_per_s", "brake_power_w", "em_power_w",
                  "battery_chemical_power_w", "grade_power_w", "inertia_power_w")


def hilly_route():
    """4 km: a climb, a descent, a 50 km/h limit and a 20 s stop in the middle."""
    s = np.linspace(0.0, 4000.0, 81)
    grade = 0.04 * np.sin(2 * np.pi * s / 4000.0)
    limit = np.where((s > 1500) & (s < 2500), 50 / 3.6, 80 / 3.6)
    stop = np.zeros_like(s)
    stop[40] = 20.0
    return Route.from_grade(s, grade, speed_limit_mps=limit, stop_s=stop, name="hilly")


CASES = [("generic_40t", "none"), ("eu-40t-etrailer", "rules"), ("eu-40t-etrailer", "ecms")]


def _records(truck_name, strategy_name, chunk_rows=None):
    truck = preset(truck_name)
    strategy = strategy_by_name(strategy_name)
    truck = strategy.vehicle(truck)
    args = (truck, hilly_route(), strategy, Driver(), SimOptions(), EnergyOptions())
    if chunk_rows is None:
        return truck, run_records(*args)
    return truck, list(record_chunks(*args, chunk_rows=chunk_rows))


@pytest.mark.parametrize("truck_name,strategy_name", CASES)
def test_chunked_loop_gives_the_records_of_one_run(truck_name, strategy_name):
    _, whole = _records(truck_name, strategy_name)
    _, chunks = _records(truck_name, strategy_name, chunk_rows=97)
    assert len(chunks) == -(-whole.size // 97)
    assert all(c.size == 97 for c in chunks[:-1])
    joined = np.concatenate(chunks)
    # every field of every record to the last bit: the loop carried all it needs in its
    # state (the records' padding bytes are not compared)
    for name in whole.dtype.names:
        np.testing.assert_array_equal(joined[name], whole[name], err_msg=name)


@pytest.mark.parametrize("truck_name,strategy_name", CASES)
def test_kpis_summed_by_chunks_are_the_whole_series_kpis(truck_name, strategy_name):
    truck, whole = _records(truck_name, strategy_name)
    route = hilly_route()
    soc0, _ = soc_plan(truck, EnergyOptions())
    ref = trip_kpis(pd.DataFrame(whole), truck, route, drive_mode=MODE_DRIVE, soc_start=soc0)
    electric = truck.eaxle.enabled or truck.battery is not None
    sums = TripSums(MODE_DRIVE, electric)
    for i in range(0, whole.size, 61):
        sums.add(RecordColumns(whole[i:i + 61]))
    got = sums.kpis(truck, route, soc_start=soc0)
    assert got.keys() == ref.keys()
    assert got["gear_shifts"] == ref["gear_shifts"] > 0
    assert got["steps"] == ref["steps"] == whole.size
    for key, val in ref.items():
        if isinstance(val, float) and np.isfinite(val):
            assert got[key] == pytest.approx(val, rel=1e-11, abs=1e-12), key
        else:
            assert got[key] == val or (val != val and got[key] != got[key]), key


def test_simulate_and_simulate_kpis_agree_to_the_last_bit():
    truck, route = preset("eu-40t-etrailer"), hilly_route()
    res = simulate(truck, route, "rules")
    kpis, _ = simulate_kpis(truck, route, "rules")
    assert {k: v for k, v in kpis.items() if v == v} == {k: v for k, v in res.kpis.items()
                                                         if v == v}


@pytest.fixture(scope="module")
def rules_run():
    return simulate(preset("eu-40t-etrailer"), hilly_route(), "rules")


def _work(df, col):
    return float(np.sum(df[col].to_numpy() * df["dt_s"].to_numpy()))


@pytest.mark.parametrize("interval", ["1s", "7.5s", "10m", "0.25km"])
def test_output_interval_keeps_every_energy_term(rules_run, interval):
    res = simulate(preset("eu-40t-etrailer"), hilly_route(), "rules", output_interval=interval)
    df, full = res.df, rules_run.df
    assert res.kpis == rules_run.kpis or all(
        res.kpis[k] == rules_run.kpis[k] for k in res.kpis if res.kpis[k] == res.kpis[k])
    kind, x = parse_interval(interval)
    key = "time_s" if kind == "s" else "distance_m"
    span = full[key].iloc[-1] - full[key].iloc[0]
    assert len(df) <= span / x + 3
    assert len(df) >= 0.5 * span / x
    for col in ENERGY_COLUMNS:
        assert _work(df, col) == pytest.approx(_work(full, col), rel=1e-12, abs=1e-6), col
    assert df["dt_s"].sum() == pytest.approx(full["dt_s"].sum(), rel=1e-13)
    # states at the rows' ends are the steps' own, and the last row is the trip's end
    assert df["time_s"].iloc[-1] == full["time_s"].iloc[-1]
    assert df["distance_m"].iloc[-1] == full["distance_m"].iloc[-1]
    assert df["soc"].iloc[-1] == full["soc"].iloc[-1]
    assert np.all(np.diff(df["time_s"]) > 0)
    assert np.isin(df["time_s"], full["time_s"]).all()
    # each row ends the last step that ends in its interval: the next step ends beyond it
    ends = np.ceil(df[key].to_numpy()[:-1] / x - 1e-6)
    assert np.all(np.diff(ends) >= 0)
    # a flag is set when one of the row's steps had it
    for flag in FLAGS:
        assert df[flag].any() == full[flag].any()


def test_decimator_does_not_depend_on_the_chunks(rules_run):
    recs = rules_run.df.to_records(index=False)
    from hatsim.sim.layout import OUTPUT_DTYPE

    recs = np.array([tuple(r) for r in recs], OUTPUT_DTYPE)
    outs = []
    for size in (recs.size, 1, 13, 500):
        dec = Decimator(("s", 2.0))
        parts = [dec.feed(recs[i:i + size]) for i in range(0, recs.size, size)]
        parts.append(dec.flush())
        outs.append(np.concatenate(parts))
    for out in outs[1:]:
        for name in out.dtype.names:
            np.testing.assert_array_equal(out[name], outs[0][name], err_msg=name)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(hs.lists(hs.integers(1, 40), min_size=1, max_size=30),
       hs.integers(2, 64), hs.integers(1, 7))
def test_merge_and_preview_keep_the_sums(lengths, max_rows, chunk):
    from hatsim.sim.layout import OUTPUT_DTYPE

    rng = np.random.default_rng(sum(lengths))
    n = sum(lengths)
    recs = np.zeros(n, OUTPUT_DTYPE)
    recs["dt_s"] = rng.uniform(0.05, 2.0, n)
    recs["time_s"] = np.cumsum(recs["dt_s"])
    recs["engine_power_w"] = rng.normal(1e5, 5e4, n)
    recs["traction_limited"] = rng.random(n) < 0.1
    starts = np.cumsum([0] + lengths[:-1])
    merged = merge_rows(recs, starts)
    assert merged.size == len(lengths)
    np.testing.assert_allclose(np.sum(merged["engine_power_w"] * merged["dt_s"]),
                               np.sum(recs["engine_power_w"] * recs["dt_s"]), rtol=1e-12)
    assert merged["time_s"][-1] == recs["time_s"][-1]
    assert merged["traction_limited"].sum() == sum(
        recs["traction_limited"][a:a + m].any() for a, m in zip(starts, lengths))
    pv = Preview(max_rows)
    for i in range(0, n, chunk):
        pv.feed(recs[i:i + chunk])
    out = pv.records()
    assert out.size <= max_rows + pv.factor      # the rows not yet merged wait apart
    assert (out.size == n) == (not pv.reduced)
    np.testing.assert_allclose(np.sum(out["dt_s"]), np.sum(recs["dt_s"]), rtol=1e-12)
    np.testing.assert_allclose(np.sum(out["engine_power_w"] * out["dt_s"]),
                               np.sum(recs["engine_power_w"] * recs["dt_s"]), rtol=1e-12)
    assert out["time_s"][-1] == recs["time_s"][-1]


@pytest.mark.parametrize("text,expect", [("step", None), ("1s", ("s", 1.0)),
                                         ("2 min", ("s", 120.0)), ("10m", ("m", 10.0)),
                                         ("0.5km", ("m", 500.0)), ("1e1 s", ("s", 10.0))])
def test_parse_interval(text, expect):
    assert parse_interval(text) == expect


@pytest.mark.parametrize("text,words", [("fast", "not an output interval"),
                                        ("0 s", "outside"), ("-1m", "not an output"),
                                        ("2h", "not an output"), ("1e9 m", "outside")])
def test_parse_interval_refuses_bad_text(text, words):
    with pytest.raises(HatsimInputError, match=words) as exc:
        parse_interval(text)
    assert "--output-interval" in str(exc.value)


def test_max_rows_still_bounds_a_chunked_trip():
    with pytest.raises(HatsimInputError, match="max_rows"):
        simulate(preset("generic_40t"), hilly_route(), options=SimOptions(max_rows=1000))
