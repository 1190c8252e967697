"""Parameter sweeps: the sweep file, local processes and dask.distributed, resuming, failures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hatsim import HatsimInputError
from hatsim.sweeps import RESULTS, load_sweep, read_results, sweep

REPO = Path(__file__).resolve().parents[1]

BASE = """
name = "e-trailer on the paper's hill"
[truck]
preset = "eu-40t-etrailer"
[route]
kind = "paper"
ramp_length_m = 1500
flat_lengths_m = 500
[driver]
cruise_speed_kmh = 80
[strategy]
name = "rules"
"""

# 2 x 3 points; peak 300 kW with continuous 350 kW is a bad combination (each value alone is
# valid with the default motor): the point fails, the others run
SWEEP = """
scenario = "base.toml"
[vary]
"truck.battery.capacity_kwh" = [100, 300]
"truck.eaxle.motor.peak_power_w" = [300e3, 400e3]
"truck.eaxle.motor.continuous_power_w" = [200e3, 350e3]
"""
N_POINTS = 8


def _files(tmp_path, sweep_text=SWEEP, base_text=BASE, name="sweep.toml"):
    (tmp_path / "base.toml").write_text(base_text)
    f = tmp_path / name
    f.write_text(sweep_text)
    return f


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    timings = ("run_s", "cpu_s")
    cols = [c for c in a.columns if c not in timings]
    assert sorted(cols) == sorted(c for c in b.columns if c not in timings)
    pd.testing.assert_frame_equal(a[cols].reset_index(drop=True),
                                  b[cols].reset_index(drop=True), check_dtype=False)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    f = _files(tmp)
    df = sweep(f, tmp / "out", workers=2, chunk_size=3, progress=False)
    return f, tmp / "out", df


# ---------------------------------------------------------------------------- the sweep file

def test_grid_ranges_and_samples(tmp_path):
    f = _files(tmp_path, """
scenario = "base.toml"
[vary]
truck.battery.capacity_kwh = { start = 100, stop = 300, step = 100 }
"driver.cruise_speed_kmh" = { low = 60, high = 90 }
"truck.battery.chemistry" = ["nmc", "lfp"]
[sample]
method = "lhs"
n = 4
seed = 3
""")
    sw = load_sweep(f)
    assert sw.keys == ["truck.battery.capacity_kwh", "driver.cruise_speed_kmh",
                       "truck.battery.chemistry"]
    assert len(sw.points) == 3 * 2 * 4
    caps = sorted({p["truck.battery.capacity_kwh"] for p in sw.points})
    assert caps == [100, 200, 300]
    speeds = sorted({p["driver.cruise_speed_kmh"] for p in sw.points})
    assert len(speeds) == 4 and 60 <= speeds[0] and speeds[-1] <= 90
    # Latin hypercube: one sample in each quarter of the interval
    assert sorted(int((v - 60) // 7.5) for v in speeds) == [0, 1, 2, 3]
    assert load_sweep(f).points == sw.points and load_sweep(f).hash == sw.hash
    f.write_text(f.read_text().replace("seed = 3", "seed = 4"))
    other = load_sweep(f)
    assert other.hash != sw.hash
    assert {p["driver.cruise_speed_kmh"] for p in other.points} != set(speeds)


def test_range_with_num_and_log_random_samples(tmp_path):
    f = _files(tmp_path, """
scenario = "base.toml"
[vary]
"truck.eaxle.motor.continuous_power_w" = { start = 100e3, stop = 300e3, num = 3 }
"truck.trailer.payload_kg" = { low = 5000, high = 20000, log = true }
[sample]
method = "random"
n = 5
seed = 0
""")
    sw = load_sweep(f)
    assert sorted({p["truck.eaxle.motor.continuous_power_w"] for p in sw.points}) == \
        [100e3, 200e3, 300e3]
    pay = np.array([p["truck.trailer.payload_kg"] for p in sw.points])
    assert pay.size == 15 and np.all((pay >= 5000) & (pay <= 20000))


@pytest.mark.parametrize("vary, text", [
    ('"truck.battery.capacty_kwh" = [100]', "unknown key 'capacty_kwh'"),
    ('"truck.battery.capacity_kwh" = [100, 0.5]', "vary.truck.battery.capacity_kwh = 0.5"),
    ('"truck.battery.chemistry" = ["nmc", "lead"]', "vary.truck.battery.chemistry = 'lead'"),
    ('"truck.trailer.mass_kg" = [30000]', "mass = 'follow'"),
    ('"cabin.colour" = ["red"]', "dotted scenario key under truck"),
    ('"truck.battery.capacity_kwh" = []', "at least one value"),
    ('"truck.battery.capacity_kwh" = { start = 100, stop = 50, step = 10 }',
     "sign of stop - start"),
    ('"truck.battery.capacity_kwh" = { low = 100, high = 200 }', "[sample]"),
    ('"strategy.name" = ["rules", "telepathy"]', "vary.strategy.name = 'telepathy'"),
    ('"driver.cruise_speed_kmh" = [80, 300]', "(0, 216]"),
])
def test_bad_sweep_files_name_file_key_and_value(tmp_path, vary, text):
    f = _files(tmp_path, f'scenario = "base.toml"\n[vary]\n{vary}\n')
    with pytest.raises(HatsimInputError) as exc:
        load_sweep(f)
    assert str(exc.value).startswith(str(f)) and text in str(exc.value)


def test_cli_refuses_a_bad_sweep_file_in_one_line_exit_2(tmp_path):
    f = _files(tmp_path, 'scenario = "base.toml"\n[vary]\n"truck.battery.capacity_kwh" = '
                         '[100, 5000]\n')
    r = subprocess.run([sys.executable, "-m", "hatsim.cli", "sweep", str(f), "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "vary.truck.battery.capacity_kwh = 5000" in lines[0]
    assert "2000" in lines[0]                     # the allowed range
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------- running

def test_local_sweep_a_row_per_point_failures_recorded(local_run):
    f, out, df = local_run
    assert list(df["point"]) == list(range(N_POINTS))
    bad = (df["truck.eaxle.motor.peak_power_w"] == 300e3) & (
        df["truck.eaxle.motor.continuous_power_w"] == 350e3)
    assert set(df.loc[bad, "status"]) == {"error"}
    assert df.loc[bad, "error"].str.contains("continuous_power_w").all()
    ok = df[~bad]
    assert set(ok["status"]) == {"ok"} and (ok["error"] == "").all()
    assert ok["saving_pct"].notna().all() and ok["fuel_l_per_100km"].notna().all()
    # one baseline for all: the same conventional truck carrying the same payload
    assert ok["baseline_fuel_l_per_100km"].nunique() == 1
    # the battery's mass follows its size: 200 kWh more weigh what the preset says
    from hatsim.vehicle import Battery, battery_mass_kg

    heavier = battery_mass_kg(Battery(capacity_kwh=300)) - battery_mass_kg(
        Battery(capacity_kwh=100))
    m = ok.groupby("truck.battery.capacity_kwh")["gross_mass_kg"].unique()
    assert len(m[100]) == len(m[300]) == 1
    assert m[300][0] - m[100][0] == pytest.approx(heavier)
    # files: the dataset's parts, the CSV beside it, the figures
    on_disk = read_results(out)
    _same(df, on_disk)
    csv = pd.read_csv(out / "results.csv")
    assert len(csv) == N_POINTS and list(csv["point"]) == list(range(N_POINTS))
    assert (out / "pareto_saving_mass.png").is_file()
    assert (out / "saving_vs_battery_motor.png").is_file()
    assert json.loads((out / "sweep.json").read_text())["n_points"] == N_POINTS


def test_a_sweep_matches_single_runs(local_run):
    """A point's KPIs are those of the same scenario simulated on its own."""
    from hatsim import load_scenario, simulate
    from hatsim.vehicle import with_overrides

    f, _, df = local_run
    row = df[df["status"] == "ok"].iloc[0]
    sc = load_scenario(f.parent / "base.toml")
    truck = with_overrides(sc.truck, {
        "battery": {"capacity_kwh": row["truck.battery.capacity_kwh"]},
        "eaxle": {"motor": {"peak_power_w": row["truck.eaxle.motor.peak_power_w"],
                            "continuous_power_w": row["truck.eaxle.motor.continuous_power_w"]}},
        "trailer": {"mass_kg": row["gross_mass_kg"] - sc.truck.tractor.mass_kg}})
    res = simulate(truck, sc.route, sc.strategy, sc.driver, sc.options, energy=sc.energy)
    assert res.kpis["fuel_g"] == pytest.approx(row["fuel_g"], rel=1e-12)
    assert res.kpis["soc_end"] == pytest.approx(row["soc_end"], rel=1e-12)


def test_dask_local_cluster_gives_identical_results(local_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    f, _, df = local_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        # chunked for the cluster's two threads (one point a chunk here), not as local_run
        got = sweep(f, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert len(list((tmp_path / "dask" / RESULTS).glob("part-*"))) == N_POINTS
    _same(df, got)


def test_changed_sweep_is_refused_on_the_same_folder(local_run):
    f, out, _ = local_run
    changed = f.parent / "changed.toml"        # beside it: the same base scenario
    changed.write_text(SWEEP.replace("[100, 300]", "[100, 200]"))
    with pytest.raises(HatsimInputError, match="different sweep"):
        sweep(changed, out, workers=1, progress=False)
    # the same sweep again: nothing is missing, nothing runs, the table is the same
    parts = sorted((out / RESULTS).glob("part-*.parquet"))
    again = sweep(f, out, workers=1, progress=False)
    assert sorted((out / RESULTS).glob("part-*.parquet")) == parts
    assert len(again) == N_POINTS


def test_killed_sweep_resumes_only_missing_points(tmp_path):
    f = _files(tmp_path, SWEEP.replace('[200e3, 350e3]', '[150e3, 200e3, 250e3]'))
    out = tmp_path / "out"
    n = 2 * 2 * 3
    cmd = [sys.executable, "-m", "hatsim.cli", "sweep", str(f), "--out", str(out),
           "--workers", "1", "--chunk-size", "1", "--no-figure"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    parts_dir = out / RESULTS
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if parts_dir.is_dir() and len(list(parts_dir.glob("part-*.parquet"))) >= 3:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: set(pd.read_parquet(p)["point"]) for p in parts_dir.glob("part-*")}
    done = set().union(*before.values())
    assert 3 <= len(done) < n
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "points/s" not in r.stderr            # no progress bar where stderr is no terminal
    after = {p.name: set(pd.read_parquet(p)["point"]) for p in parts_dir.glob("part-*")}
    new = {k: v for k, v in after.items() if k not in before}
    ran = set().union(*new.values())
    assert ran == set(range(n)) - done                  # only the missing points ran
    assert sum(len(v) for v in after.values()) == n     # each point in exactly one part
    df = read_results(out)
    assert list(df["point"]) == list(range(n))
    assert len(pd.read_csv(out / "results.csv")) == n


def test_in_memory_sweep_and_kpis_only_path(tmp_path):
    from hatsim import load_scenario, simulate
    from hatsim.sim.run import simulate_kpis

    import hatsim

    f = _files(tmp_path, 'scenario = "base.toml"\n[vary]\n"strategy.assist_above" = [0.6]\n'
                         '"truck.trailer.payload_kg" = [10000, 23700]\n')
    assert hatsim.sweep is sweep
    df = sweep(f, None, workers=1, progress=False)
    assert list(df["status"]) == ["ok", "ok"]
    assert not (tmp_path / RESULTS).exists()
    # the payload is driven (the mass follows it) and each payload has its own baseline
    assert df["gross_mass_kg"].diff().iloc[1] == pytest.approx(13700)
    assert df["baseline_fuel_l_per_100km"].iloc[1] > df["baseline_fuel_l_per_100km"].iloc[0]
    sc = load_scenario(tmp_path / "base.toml")       # payload 23 700 kg: the preset's
    k, truck = simulate_kpis(sc.truck, sc.route, sc.strategy, sc.driver, sc.options)
    full = simulate(sc.truck, sc.route, sc.strategy, sc.driver, sc.options)
    assert k == full.kpis and truck == full.truck
    assert df["fuel_g"].iloc[1] == pytest.approx(k["fuel_g"], rel=1e-12)


def test_pareto_front():
    from hatsim.report.sweep import pareto_front

    mass = [100, 200, 200, 300, 400, 50]
    saving = [2.0, 3.0, 1.0, 2.5, 4.0, -1.0]
    assert list(pareto_front(mass, saving)) == [5, 0, 1, 4]


# ------------------------------------------------------------- time limit and lost workers

MISBEHAVING = '''
import os
import signal
import time

from hatsim.errors import HatsimInputError
from hatsim.strategies import register
from hatsim.strategies.builtin import NoAssist


@register
class Misbehaving(NoAssist):
    """No force; its set-up (in the worker, inside the run) first does ``action``."""
    name = "misbehaving"

    def __init__(self, action: str = "none"):
        if action not in ("none", "sleep", "exit", "sigkill", "segv"):
            raise HatsimInputError(f"action = {action!r}", field="action")
        self.action = action

    def setup(self, ctx):
        if self.action == "sleep":
            time.sleep(600)
        elif self.action == "exit":
            os._exit(3)
        elif self.action == "sigkill":
            os.kill(os.getpid(), signal.SIGKILL)
        elif self.action == "segv":
            os.kill(os.getpid(), signal.SIGSEGV)
        return super().setup(ctx)
'''


def _misbehaving(tmp_path, actions):
    (tmp_path / "misbehaving.py").write_text(MISBEHAVING)
    base = BASE.replace('name = "rules"', 'name = "misbehaving"\nmodule = "misbehaving.py"')
    return _files(tmp_path, f'scenario = "base.toml"\n[vary]\n"strategy.action" = '
                            f'{json.dumps(actions)}\n', base)


def test_a_point_past_the_time_limit_is_recorded_and_the_sweep_goes_on(tmp_path):
    f = _misbehaving(tmp_path, ["none", "sleep", "none"])
    t0 = time.monotonic()
    df = sweep(f, tmp_path / "out", workers=1, chunk_size=3, time_limit_s=15, progress=False,
               figures=False)
    took = time.monotonic() - t0
    assert took < 300, took                      # the 600 s sleep was not waited out
    assert list(df["point"]) == [0, 1, 2]
    assert list(df["status"]) == ["ok", "error", "ok"]
    assert df.loc[1, "error"].startswith("ran past the time limit of 15 s")
    assert df.loc[1, "run_s"] >= 15
    assert df.loc[0, "fuel_g"] == df.loc[2, "fuel_g"]        # the point after it ran anew
    # the error is the point's row: a resumed sweep runs nothing again
    again = sweep(f, tmp_path / "out", workers=1, progress=False, figures=False)
    _same(df, again)


def test_a_crashed_or_killed_worker_loses_only_its_point(tmp_path):
    f = _misbehaving(tmp_path, ["none", "exit", "none", "sigkill", "none", "segv", "none"])
    out = tmp_path / "out"
    df = sweep(f, out, workers=1, chunk_size=7, progress=False, figures=False)
    assert list(df["point"]) == list(range(7))
    assert list(df["status"]) == ["ok", "error", "ok", "error", "ok", "error", "ok"]
    err = df["error"]
    assert "died (exited with status 3)" in err[1]
    assert "died (killed by SIGKILL" in err[3]
    assert "died (killed by SIGSEGV: a segmentation fault)" in err[5]
    assert err[1].endswith("the sweep went on with a new worker")
    assert df.loc[[0, 2, 4, 6], "fuel_g"].nunique() == 1
    # each point in exactly one part: what the lost worker had done is kept, the rest of
    # its chunk ran on the next worker
    parts = [set(pd.read_parquet(p)["point"]) for p in (out / RESULTS).glob("part-*")]
    assert sorted(p for s in parts for p in s) == list(range(7))
    assert len(parts) == 4


def test_time_limit_is_checked(tmp_path):
    f = _files(tmp_path)
    for bad in (0, -1, "10", True, float("nan")):
        with pytest.raises(HatsimInputError, match="time_limit_s"):
            sweep(f, None, workers=1, time_limit_s=bad, progress=False)
    r = subprocess.run([sys.executable, "-m", "hatsim.cli", "sweep", str(f), "--out",
                        str(tmp_path / "out"), "--time-limit", "-1"], cwd=REPO,
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "hatsim: error: time_limit_s (--time-limit) = -1.0: allowed a number of seconds > 0 "
        "(no limit: None, or 0 on the command line)"]
    assert not (tmp_path / "out").exists()
