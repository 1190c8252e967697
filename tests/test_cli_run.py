"""`hatsim run SCENARIO.toml`: outputs and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from hatsim.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper_80kmh.toml"


def test_run_writes_timeseries_and_kpis(tmp_path, capsys):
    with pytest.raises(SystemExit) as ei:
        main(["run", str(EXAMPLE), "--out", str(tmp_path), "--json", "--no-figure"])
    assert ei.value.code == 0
    k = json.loads(capsys.readouterr().out)
    for key in ("trip_time_s", "mean_speed_kmh", "speed_error_rms_kmh", "fuel_l_per_100km",
                "peak_em_power_kw", "brake_energy_kwh", "time_traction_limited_s",
                "time_speed_not_held_s", "engine_energy_pos_kwh", "em_energy_neg_kwh"):
        assert key in k
    df = pd.read_parquet(tmp_path / "timeseries.parquet")
    csv = pd.read_csv(tmp_path / "timeseries.csv")
    assert len(df) == len(csv) == k["steps"] > 500      # every step's row, in both files
    for col in ("time_s", "distance_m", "speed_mps", "target_speed_mps", "accel_mps2", "grade",
                "elevation_m", "gear", "engine_speed_radps", "engine_torque_nm",
                "engine_power_w", "em_torque_nm", "em_power_w", "brake_power_w", "n1_n",
                "n2_n", "n3_n", "slip_drive", "traction_limited", "fuel_rate_g_per_s"):
        assert col in df.columns
    assert json.loads((tmp_path / "kpis.json").read_text())["trip_time_s"] == k["trip_time_s"]


@pytest.mark.parametrize("content, text", [
    ("[truck]\npreset = 'nope'\n", "unknown preset 'nope'"),
    ("[truck]\ntrailer = { mass_kg = -5 }\n", "trailer.mass_kg = -5"),
    ("[driver]\ncruise_speed_kmh = 500\n", "cruise_speed_kmh = 500"),
    ("[route]\nkind = 'paper'\ngrade_limit = 0.5\n", "grade_limit = 0.5"),
    ("[options]\ndt_max_s = 0\n", "options.dt_max_s = 0"),
    ("[strategy]\nname = 'magic'\n", "unknown strategy 'magic'"),
    ("[strategy]\nname = 'paper'\nassist = true\n",
     "strategy.assist: strategy 'paper' has no parameter 'assist'"),
    ("[strategy]\nname = 'paper'\nmin_speed_fraction = 2\n", "min_speed_fraction = 2"),
    ("[strategy]\nname = 'paper'\nassist_acceleration = 'yes'\n",
     "assist_acceleration = 'yes' must be true or false"),
    ("strategy = 5\n", "strategy = 5 must be a table or a name"),
    ("[strategy]\nname = 'none'\nmin_speed_fraction = 0.5\n",
     "strategy 'none' has no parameter 'min_speed_fraction' (allowed: none)"),
    ("[strategy]\nname = 'none'\nkwargs = 1\n", "strategy 'none' has no parameter 'kwargs'"),
    ("[strategy]\nname = ['paper']\n", "unknown strategy ['paper']"),
    ("[bogus]\n", "bogus: unknown section"),
    ("truck = 'cob2021'\n", "truck = 'cob2021' must be a table ([truck])"),
    ("driver = 5\n", "driver = 5 must be a table"),
    ("[truck]\npreset = ['a']\n", "truck.preset: unknown preset ['a']"),
    ("[truck]\ntyres_drive = { wheels = true }\n", "tyres_drive.wheels = True"),
    ("[truck]\neaxle = { enabled = false }\n[strategy]\nname = 'paper'\n",
     "strategy 'paper' drives the trailer's e-axle, but the truck's e-axle is disabled"),
    ("[truck]\neaxle = { max_power_w = 0 }\n[strategy]\nname = 'paper'\n",
     "without power or torque"),
    ("[route]\nflat_lengths_m = 'abc'\n", "flat_lengths_m = 'abc' must be three lengths"),
    ("[route]\nramp_length_m = true\n", "ramp_length_m = True must be a number"),
    ("[route]\nramp_length_m = 1e12\n", "would need 2e+12 samples, more than 1e+07"),
    ("[route]\nramp_length_m = 1e-6\n", "shorter than 10 steps"),
    ("[route]\nspeed_limit_kmh = 0\n", "below 1 km/h everywhere: the truck would not move"),
    ("[route]\nkind = 'vdri'\npath = 5\n", "route.path = 5 must be a file name"),
    ("[route]\nkind = 'vdri'\npath = '.'\n", "is a folder, not a route file"),
    ("[driver]\naccel_table = []\n", "accel_table needs at least one row"),
    ("[driver]\naccel_table = [[30, 0.5, -0.5], [0, 1.0, -1.0]]\n",
     "accel_table speeds must increase"),
    ("[driver]\naccel_table = [[0, 1.0, -inf]]\n", "must be a finite number"),
    ("[driver]\ncruise_speed_kmh = 80\ncruise_speed_mps = 10\n", "not both"),
    ("[driver]\ncruise_speed_mps = '20'\n", "cruise_speed_mps = '20': must be a number"),
    ("[options]\ntyre_slip = 1\n", "tyre_slip = 1"),
    ("not toml [[[", "not valid TOML"),
])
def test_run_bad_scenarios_exit_2_one_line(tmp_path, capsys, content, text):
    sc = tmp_path / "bad.toml"
    sc.write_text(content)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as ei:
        main(["run", str(sc), "--out", str(out)])
    assert ei.value.code == 2
    err = capsys.readouterr().err.strip()
    assert text in err and str(sc) in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_strategy_parameters_reach_the_strategy(tmp_path):
    from hatsim.io.scenario import load_scenario
    from hatsim.strategies import PaperStrategy

    sc = tmp_path / "s.toml"
    sc.write_text("[strategy]\nname = 'paper'\nassist_acceleration = true\n"
                  "min_speed_fraction = 0.7\n")
    st = load_scenario(sc).strategy
    assert isinstance(st, PaperStrategy)
    assert st.assist_acceleration is True and st.min_speed_fraction == 0.7
    sc.write_text("[strategy]\nname = 'paper'\n")
    assert load_scenario(sc).strategy.assist_acceleration is False


def test_out_folder_problems_write_nothing(tmp_path, capsys):
    # a target that is a folder: refused before anything is written, the old files untouched
    out = tmp_path / "o"
    out.mkdir()
    (out / "kpis.json").write_text("{}")
    (out / "timeseries.csv").mkdir()
    with pytest.raises(SystemExit) as ei:
        main(["run", str(EXAMPLE), "--out", str(out), "--no-figure"])
    assert ei.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "timeseries.csv is a folder; nothing was written" in err and str(out) in err
    assert len(err.splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == ["kpis.json", "timeseries.csv"]
    assert (out / "kpis.json").read_text() == "{}"
    # --out below a file
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit) as ei:
        main(["run", str(EXAMPLE), "--out", str(f / "sub"), "--no-figure"])
    assert ei.value.code == 2
    assert "cannot create output folder" in capsys.readouterr().err


def test_trip_that_cannot_finish_exits_2_with_the_outputs(tmp_path, capsys):
    # a 30 % ramp the generic 40 t truck cannot climb: no trip figures, exit 2, one line
    # saying how far it got; the written time series shows where
    cyc = tmp_path / "Steep.vdri"
    cyc.write_text("<s>,<v>,<grad>,<stop>\n0,0,0,2\n100,40,0,0\n300,40,30,0\n2000,40,0,0\n"
                   "2100,0,0,2\n")
    sc = tmp_path / "steep.toml"
    sc.write_text("[route]\nkind = 'vdri'\npath = 'Steep.vdri'\n")
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as ei:
        main(["run", str(sc), "--out", str(out), "--json", "--no-figure"])
    assert ei.value.code == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    err = cap.err.strip()
    assert len(err.splitlines()) == 1 and str(sc) in err
    assert "the trip did not complete: the truck reached 0.3" in err and "of 2.100 km" in err
    df = pd.read_parquet(out / "timeseries.parquet")
    assert df["distance_m"].max() < 400


@pytest.mark.parametrize("args, text", [
    (["vecto", "job.vecto", "--cycle", "c.vdri", "--loading-kg", "heavy"],
     "Invalid value for '--loading-kg'"),
    (["run"], "Missing argument"),
    (["run", "x.toml", "--bogus"], "No such option: --bogus"),
    (["bogus"], "No such command 'bogus'"),
])
def test_usage_errors_are_one_line_exit_2(capsys, args, text):
    with pytest.raises(SystemExit) as ei:
        main(args)
    assert ei.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hatsim: error: ") and text in err and len(err.splitlines()) == 1


def test_streamed_files_are_those_of_the_whole_series(tmp_path):
    """`run` streams the time series to disk as the loop goes: the CSV is byte for byte the
    one a whole DataFrame writes, the Parquet file reads back as that DataFrame, and the
    KPIs are simulate()'s."""
    from hatsim.io.export import simulate_to_files, timeseries_writers
    from hatsim.io.scenario import load_scenario
    from hatsim.sim import simulate

    sc = load_scenario(EXAMPLE)
    args = (sc.truck, sc.route, sc.strategy, sc.driver, sc.options)
    whole = simulate(*args, energy=sc.energy)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for name, write in timeseries_writers(whole.df, whole.kpis).items():
        write(tmp_path / "a" / name)
    streamed = simulate_to_files(tmp_path / "b", *args, energy=sc.energy, preview_rows=500)
    assert (tmp_path / "b" / "timeseries.csv").read_bytes() == \
        (tmp_path / "a" / "timeseries.csv").read_bytes()
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "b" / "timeseries.parquet"),
                                  whole.df)
    assert streamed.kpis == pytest.approx(whole.kpis, nan_ok=True) or all(
        streamed.kpis[k] == whole.kpis[k] for k in whole.kpis if whole.kpis[k] == whole.kpis[k])
    # the figures' series is bounded and keeps the trip's time and fuel
    assert 250 <= len(streamed.df) <= 500 + 8
    assert streamed.df["dt_s"].sum() == pytest.approx(whole.df["dt_s"].sum(), rel=1e-12)
    fuel = (whole.df["fuel_rate_g_per_s"] * whole.df["dt_s"]).sum()
    assert (streamed.df["fuel_rate_g_per_s"] * streamed.df["dt_s"]).sum() == \
        pytest.approx(fuel, rel=1e-12)
    # the report says its figures are drawn from merged rows; not for the whole series
    from hatsim.report.html import report_html

    steps = f"{whole.kpis['steps']:,} steps of the trip, consecutive steps merged"
    assert f"the figures show {len(streamed.df):,} rows for the {steps}" in \
        report_html(streamed, title="t")
    assert "consecutive steps merged" not in report_html(whole, title="t")


def test_run_output_interval(tmp_path, capsys):
    with pytest.raises(SystemExit) as ei:
        main(["run", str(EXAMPLE), "--out", str(tmp_path), "--json", "--no-figure",
              "--output-interval", "5s"])
    assert ei.value.code == 0
    k = json.loads(capsys.readouterr().out)
    df = pd.read_csv(tmp_path / "timeseries.csv")
    assert abs(len(df) - k["trip_time_s"] / 5.0) <= 2
    assert df["dt_s"].max() <= 5.0 + 2.0      # the interval, and at most one step (2 s) more
    assert (df["fuel_rate_g_per_s"] * df["dt_s"]).sum() == pytest.approx(k["fuel_g"],
                                                                         rel=1e-6)
    assert df["time_s"].iloc[-1] == pytest.approx(k["trip_time_s"], rel=1e-6)


@pytest.mark.parametrize("interval, text", [("fast", "--output-interval = 'fast' is not"),
                                            ("0s", "outside [0.001, 3600] s")])
def test_run_bad_output_interval_writes_nothing(tmp_path, capsys, interval, text):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as ei:
        main(["run", str(EXAMPLE), "--out", str(out), "--no-figure",
              "--output-interval", interval])
    assert ei.value.code == 2
    assert text in capsys.readouterr().err
    assert not out.exists()


def test_run_interrupted_while_streaming_leaves_out_as_it_was(tmp_path, monkeypatch):
    """A failure in the middle of the streamed simulation (here the CSV writer's) leaves
    --out as it was: the earlier files kept, no half-written series."""
    from hatsim.io import export

    out = tmp_path / "out"
    out.mkdir()
    (out / "timeseries.csv").write_text("old\n")
    calls = []
    real = export.TimeseriesFiles.write

    def failing(self, records):
        calls.append(len(records))
        if len(calls) > 1:
            raise OSError(28, "No space left on device")
        real(self, records)

    monkeypatch.setattr(export.TimeseriesFiles, "write", failing)
    monkeypatch.setattr("hatsim.sim.run.CHUNK_ROWS_MAX", 1000)
    with pytest.raises(SystemExit) as ei:
        main(["run", str(EXAMPLE), "--out", str(out), "--no-figure"])
    assert ei.value.code == 2
    assert len(calls) == 2
    assert sorted(p.name for p in out.iterdir()) == ["timeseries.csv"]
    assert (out / "timeseries.csv").read_text() == "old\n"


def test_scenario_output_interval_and_the_option_over_it(tmp_path, capsys):
    """A scenario's [output] interval sets the rows; --output-interval overrides it."""
    sc = tmp_path / "sc.toml"
    sc.write_text(EXAMPLE.read_text() + '\n[output]\ninterval = "100m"\n')
    with pytest.raises(SystemExit) as ei:
        main(["run", str(sc), "--out", str(tmp_path / "a"), "--json", "--no-figure"])
    assert ei.value.code == 0
    k = json.loads(capsys.readouterr().out)
    df = pd.read_csv(tmp_path / "a" / "timeseries.csv")
    assert abs(len(df) - k["distance_km"] * 10) <= 2
    with pytest.raises(SystemExit) as ei:
        main(["run", str(sc), "--out", str(tmp_path / "b"), "--no-figure",
              "--output-interval", "step"])
    assert ei.value.code == 0
    assert len(pd.read_csv(tmp_path / "b" / "timeseries.csv")) == k["steps"]


@pytest.mark.parametrize("section, text", [
    ('[output]\ninterval = "soon"\n', "output.interval = 'soon' is not an output interval"),
    ("[output]\ninterval = 5\n", "output.interval = 5 must be a string"),
    ('[output]\nevery = "1s"\n', "output.every: unknown field (allowed: interval)"),
    ('output = "1s"\n', "output = '1s' must be a table ([output])")])
def test_scenario_bad_output_section(tmp_path, capsys, section, text):
    sc = tmp_path / "sc.toml"
    # a table at the end, a bare key before the file's first table
    sc.write_text(EXAMPLE.read_text() + "\n" + section if section.startswith("[")
                  else section + EXAMPLE.read_text())
    with pytest.raises(SystemExit) as ei:
        main(["run", str(sc), "--out", str(tmp_path / "o"), "--no-figure"])
    assert ei.value.code == 2
    err = capsys.readouterr().err
    assert text in err and str(sc) in err
    assert not (tmp_path / "o").exists()
