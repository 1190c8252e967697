"""Parameter sweeps: many scenarios that differ in a few keys, on local processes or a
``dask.distributed`` cluster, each point's KPIs and its fuel saving in one table.

A sweep file (TOML) names a base scenario and what varies::

    scenario = "etrailer_regional.toml"     # the base scenario, relative to this file
    mass = "follow"                         # or "as_given" (see below)

    [vary]                                  # discrete values: their cartesian product
    "truck.battery.capacity_kwh" = [100, 200, 400]
    "truck.eaxle.motor.continuous_power_w" = { start = 100e3, stop = 300e3, num = 5 }
    "strategy.name" = ["rules", "paper"]
    "driver.cruise_speed_kmh" = { low = 70, high = 90 }      # continuous: sampled

    [sample]                                # how the continuous keys are drawn
    method = "lhs"                          # "lhs" (Latin hypercube) or "random"
    n = 20
    seed = 1

Every key is a scenario key as a dotted path (``truck.*``, ``driver.*``, ``route.*``,
``strategy.*``, ``options.*``, ``energy.*``). A value is a list, a range (``start``,
``stop`` and ``step`` or ``num``, both ends included) or, for numbers, an interval
(``low``, ``high``, optionally ``log = true``) sampled ``n`` times by
:class:`scipy.stats.qmc.LatinHypercube` or a seeded random generator. The points are the
cartesian product of the discrete keys, crossed with the samples.

Masses: with ``mass = "follow"`` (default) the trailer's mass is its tare plus its payload
plus the e-axle and the battery of the point (the tare is the base scenario's conventional
trailer less its payload), so a bigger battery weighs what it weighs and a payload swept
changes the mass. ``"as_given"`` leaves ``trailer.mass_kg`` as the scenario gives it.

Every point's fuel saving is measured against the conventional truck (the same tractor and
trailer without e-axle and battery, carrying the same payload, :mod:`hatsim.compare`) on
the same route with the same driver, options and energy mode. That baseline is run once per
distinct conventional truck and road in each worker, and kept.

Results (``out``): ``sweep.json`` (the resolved sweep and its hash), ``results.parquet/``
(a dataset of part files, each written atomically as a chunk of points finishes),
``results.csv`` and the figures when the sweep ends. A sweep started again on the same
folder runs only the points missing from it; a different sweep there is refused.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import time
import traceback
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hatsim.errors import HatsimInputError, is_number
from hatsim.io.export import write_atomically
from hatsim.progress import wanted

SWEEP_KEYS = {"scenario", "name", "mass", "vary", "sample"}
SAMPLE_KEYS = {"method", "n", "seed"}
SAMPLE_METHODS = ("lhs", "random")
MASS_MODES = ("follow", "as_given")
SECTIONS = ("truck", "route", "driver", "strategy", "options", "energy")
RANGE_KEYS = {"start", "stop", "step", "num"}
INTERVAL_KEYS = {"low", "high", "log"}
PATH_KEYS = ("route.path", "strategy.path")
"""Keys whose values are files: relative to the sweep file, made absolute."""
FORMAT = 1
"""Version of the results' layout, part of the sweep's hash."""
RESULTS = "results.parquet"
MANIFEST = "sweep.json"
MAX_POINTS = 1_000_000
CHUNKS_PER_WORKER = 16
"""Default chunking: enough chunks that the last ones leave a worker idle for little of the
sweep (a chunk is at most 1/16 of a worker's share) ..."""
CHUNK_MAX = 32
"""... and at most this many points in one, so that results come back (and are saved) every
second or two on a 30-50 ms point, while a task's scheduling costs little beside it."""
TIME_LIMIT_S = 600.0
"""Default limit of one point's run on local workers [s]: a point of a VECTO cycle takes
0.05-1 s, a dynamic-programming strategy's set-up on a long route up to a minute or two; ten
minutes is a hang. A worker compiles or loads the loop before its first point, outside it."""


@dataclass
class Sweep:
    """A resolved sweep: the base scenario's contents, the keys that vary and every point.

    ``points[i]`` maps each varied key to its value at point ``i``."""

    source: str
    base: dict
    base_dir: str
    keys: list
    points: list
    mass: str = "follow"
    name: str = "sweep"
    tare_kg: float | None = None
    """The base scenario's conventional trailer less its payload [kg] (``mass = 'follow'``)."""

    @property
    def hash(self) -> str:
        """SHA-256 of what decides the results: the base scenario's contents, the mass
        rule and every point (not the file's name or its comments)."""
        blob = json.dumps({"format": FORMAT, "base": self.base, "base_dir": self.base_dir,
                           "mass": self.mass, "keys": self.keys, "points": self.points},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()


# --------------------------------------------------------------------------------------------
# Reading and validating a sweep file
# --------------------------------------------------------------------------------------------

def _flatten(table: dict, prefix: str = "") -> dict:
    """Nested TOML tables to dotted keys; a table of range or interval fields is a value."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and v and not (set(v) <= RANGE_KEYS | INTERVAL_KEYS):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _check_model_path(model, parts: list, key: str, src: str) -> None:
    from hatsim.io.scenario import model_of

    where = model
    for i, part in enumerate(parts):
        fields = where.model_fields
        if part not in fields:
            raise HatsimInputError(f"vary.{key}: unknown key {part!r} in "
                                   f"{'.'.join([key.split('.')[0]] + parts[:i]) or key} "
                                   f"(allowed: {', '.join(sorted(fields))})", source=src,
                                   field=key)
        sub = model_of(fields[part].annotation)
        if i < len(parts) - 1 and sub is None:
            raise HatsimInputError(f"vary.{key}: {part!r} is a value, not a table",
                                   source=src, field=key)
        where = sub


def _check_key(key: str, src: str, mass: str) -> None:
    from hatsim.params import Driver, EnergyOptions, SimOptions
    from hatsim.vehicle import Truck

    parts = key.split(".")
    if parts[0] not in SECTIONS or len(parts) < 2:
        raise HatsimInputError(f"vary.{key}: a key must be a dotted scenario key under "
                               f"{', '.join(SECTIONS)} (e.g. truck.battery.capacity_kwh)",
                               source=src, field=key)
    section, rest = parts[0], parts[1:]
    if section == "truck":
        if rest == ["preset"]:
            return
        _check_model_path(Truck, rest, key, src)
        if mass == "follow" and rest == ["trailer", "mass_kg"]:
            raise HatsimInputError(f"vary.{key}: with mass = 'follow' the trailer's mass "
                                   "follows its payload, e-axle and battery; vary "
                                   "truck.trailer.payload_kg, or set mass = 'as_given'",
                                   source=src, field=key)
    elif section == "driver":
        if rest != ["cruise_speed_kmh"]:
            _check_model_path(Driver, rest, key, src)
    elif section == "options":
        _check_model_path(SimOptions, rest, key, src)
    elif section == "energy":
        _check_model_path(EnergyOptions, rest, key, src)
    elif section == "strategy" and rest == ["module"]:
        raise HatsimInputError(f"vary.{key}: the strategy module cannot vary; give it in the "
                               "base scenario", source=src, field=key)
    # route.* and strategy.*: checked when each value is built into a scenario


def _values(key: str, spec, src: str):
    """A key's discrete values (a list), or its interval (low, high, log) to sample."""
    where = f"vary.{key}"
    if isinstance(spec, list):
        if not spec:
            raise HatsimInputError(f"{where} = []: give at least one value", source=src,
                                   field=key)
        if any(isinstance(v, (dict, list)) for v in spec):
            raise HatsimInputError(f"{where} = {spec!r}: allowed a list of numbers, strings "
                                   "or booleans", source=src, field=key)
        return list(spec)
    if not isinstance(spec, dict):
        return [spec]                  # one value: every point has it
    keys = set(spec)
    if keys <= RANGE_KEYS:
        for k in ("start", "stop"):
            if k not in spec or not is_number(spec[k]):
                raise HatsimInputError(f"{where}.{k} = {spec.get(k)!r}: a range needs numbers "
                                       "start and stop, and step or num", source=src,
                                       field=key)
        start, stop = spec["start"], spec["stop"]
        if ("step" in spec) == ("num" in spec):
            raise HatsimInputError(f"{where}: give step or num (not both, not neither)",
                                   source=src, field=key)
        if "num" in spec:
            num = spec["num"]
            if not (isinstance(num, int) and not isinstance(num, bool) and 1 <= num <= 100_000):
                raise HatsimInputError(f"{where}.num = {num!r}: allowed an integer in "
                                       "[1, 100000]", source=src, field=key)
            vals = np.linspace(start, stop, num) if num > 1 else np.array([start])
        else:
            step = spec["step"]
            if not is_number(step) or step == 0 or (stop - start) / step < 0:
                raise HatsimInputError(f"{where}.step = {step!r}: allowed a non-zero number "
                                       f"with the sign of stop - start ({stop - start:g})",
                                       source=src, field=key)
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            if n > 100_000:
                raise HatsimInputError(f"{where}: {n} values; allowed at most 100000",
                                       source=src, field=key)
            vals = start + step * np.arange(n)
        ints = all(isinstance(spec[k], int) for k in ("start", "stop", "step") if k in spec)
        if ints and "num" not in spec:
            return [int(v) for v in vals]
        return [float(v) for v in vals]
    if keys <= INTERVAL_KEYS:
        lo, hi = spec.get("low"), spec.get("high")
        if not (is_number(lo) and is_number(hi)) or not lo < hi:
            raise HatsimInputError(f"{where}: an interval needs numbers low < high (got low = "
                                   f"{lo!r}, high = {hi!r})", source=src, field=key)
        log = spec.get("log", False)
        if not isinstance(log, bool):
            raise HatsimInputError(f"{where}.log = {log!r}: allowed true or false", source=src,
                                   field=key)
        if log and lo <= 0:
            raise HatsimInputError(f"{where}: log = true needs low > 0 (got {lo!r})",
                                   source=src, field=key)
        return (float(lo), float(hi), log)
    bad = sorted(keys - RANGE_KEYS - INTERVAL_KEYS) or sorted(keys)
    raise HatsimInputError(f"{where}.{bad[0]}: a value is a list, a range (start, stop, step or "
                           "num) or an interval (low, high, log)", source=src, field=key)


def _samples(intervals: dict, sample: dict | None, src: str) -> list[dict]:
    """The continuous keys' samples: ``n`` points by Latin hypercube or uniform random."""
    if not intervals:
        if sample:
            raise HatsimInputError("sample: no key of [vary] is an interval (low, high) to "
                                   "sample", source=src, field="sample")
        return [{}]
    if not isinstance(sample, dict):
        raise HatsimInputError(f"vary.{next(iter(intervals))}: an interval needs a [sample] "
                               "table (method = 'lhs' or 'random', n, seed)", source=src,
                               field="sample")
    bad = set(sample) - SAMPLE_KEYS
    if bad:
        raise HatsimInputError(f"sample.{sorted(bad)[0]}: unknown key (allowed: "
                               f"{', '.join(sorted(SAMPLE_KEYS))})", source=src, field="sample")
    method = sample.get("method", "lhs")
    if method not in SAMPLE_METHODS:
        raise HatsimInputError(f"sample.method = {method!r}: allowed "
                               f"{', '.join(SAMPLE_METHODS)}", source=src, field="sample.method")
    n = sample.get("n")
    if not (isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_POINTS):
        raise HatsimInputError(f"sample.n = {n!r}: allowed an integer in [1, {MAX_POINTS}]",
                               source=src, field="sample.n")
    seed = sample.get("seed")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        raise HatsimInputError(f"sample.seed = {seed!r}: allowed an integer >= 0 (the same seed "
                               "gives the same points)", source=src, field="sample.seed")
    d = len(intervals)
    if method == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=d, seed=seed).random(n)
    else:
        u = np.random.default_rng(seed).random((n, d))
    out = [{} for _ in range(n)]
    for j, (key, (lo, hi, log)) in enumerate(intervals.items()):
        x = (np.exp(np.log(lo) + u[:, j] * (np.log(hi) - np.log(lo))) if log
             else lo + u[:, j] * (hi - lo))
        for i in range(n):
            out[i][key] = float(x[i])
    return out


def apply_point(base: dict, point: dict) -> dict:
    """The base scenario's contents with the point's values put at their dotted keys.

    A cruise speed given in one unit replaces the base's in the other; a strategy named by
    the point drops the base strategy's parameters (they belong to that strategy)."""
    data = copy.deepcopy(base)
    if "strategy" in data and isinstance(data["strategy"], str):
        data["strategy"] = {"name": data["strategy"]}
    for key, value in point.items():
        parts = key.split(".")
        if key == "strategy.name":
            old = data.get("strategy", {})
            if old.get("name", "none") != value:
                data["strategy"] = {k: v for k, v in old.items() if k == "module"}
        if key == "driver.cruise_speed_kmh":
            data.get("driver", {}).pop("cruise_speed_mps", None)
        if key == "driver.cruise_speed_mps":
            data.get("driver", {}).pop("cruise_speed_kmh", None)
        node = data
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[parts[-1]] = value
    for key in point:                   # the strategy's parameters after its name
        if key.startswith("strategy.") and key != "strategy.name":
            data["strategy"][key.split(".", 1)[1]] = point[key]
    return data


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file into a :class:`Sweep` (every point resolved)."""
    from hatsim.io.scenario import read_toml

    path = Path(path)
    src = str(path)
    data = read_toml(path, what="sweep")
    return sweep_from_data(data, path.parent, src)


def sweep_from_data(data: dict, base_dir: Path, src: str = "sweep") -> Sweep:
    """A :class:`Sweep` from a sweep file's contents (files relative to ``base_dir``)."""
    from hatsim.io.scenario import read_toml

    base_dir = Path(base_dir)
    bad = set(data) - SWEEP_KEYS
    if bad:
        raise HatsimInputError(f"{sorted(bad)[0]}: unknown key (allowed: "
                               f"{', '.join(sorted(SWEEP_KEYS))})", source=src,
                               field=sorted(bad)[0])
    scen = data.get("scenario")
    if not isinstance(scen, str) or not scen:
        raise HatsimInputError(f"scenario = {scen!r}: the base scenario's file (a string, "
                               "relative to the sweep file)", source=src, field="scenario")
    scen_path = (base_dir / scen).resolve()
    try:
        base = read_toml(scen_path)
    except HatsimInputError as exc:
        raise HatsimInputError(f"scenario = {scen!r}: {exc}", source=src,
                               field="scenario") from None
    mass = data.get("mass", "follow")
    if mass not in MASS_MODES:
        raise HatsimInputError(f"mass = {mass!r}: allowed {', '.join(MASS_MODES)}", source=src,
                               field="mass")
    name = data.get("name", Path(src).stem)
    if not isinstance(name, str):
        raise HatsimInputError(f"name = {name!r} must be a string", source=src, field="name")
    vary = data.get("vary")
    if not isinstance(vary, dict) or not vary:
        raise HatsimInputError("vary: give a [vary] table with at least one key (e.g. "
                               "\"truck.battery.capacity_kwh\" = [100, 200])", source=src,
                               field="vary")
    flat = _flatten(vary)
    discrete: dict[str, list] = {}
    intervals: dict[str, tuple] = {}
    for key, spec in flat.items():
        _check_key(key, src, mass)
        vals = _values(key, spec, src)
        if isinstance(vals, tuple):
            intervals[key] = vals
        else:
            if key in PATH_KEYS:
                vals = [str((base_dir / v).resolve()) if isinstance(v, str) else v
                        for v in vals]
            discrete[key] = vals
    n_grid = math.prod(len(v) for v in discrete.values())
    samples = _samples(intervals, data.get("sample"), src)
    if n_grid * len(samples) > MAX_POINTS:
        raise HatsimInputError(f"vary: {n_grid * len(samples)} points; allowed at most "
                               f"{MAX_POINTS}", source=src, field="vary")
    keys = list(flat)
    points = []
    for combo in itertools.product(*discrete.values()):
        grid = dict(zip(discrete, combo))
        for s in samples:
            merged = {**grid, **s}
            points.append({k: merged[k] for k in keys})
    sw = Sweep(source=src, base=base, base_dir=str(scen_path.parent), keys=keys,
               points=points, mass=mass, name=name)
    _check_values(sw, discrete, intervals, src)
    return sw


def _check_values(sw: Sweep, discrete: dict, intervals: dict, src: str) -> None:
    """Build the base scenario, then each value of each key alone on it: a value outside its
    own range is the sweep file's error (naming the key, the value and the range); a
    combination that fails only with other keys' values is a failing point, recorded."""
    from hatsim.io.scenario import scenario_from_data
    from hatsim.strategies.builtin import conventional_truck

    cache: dict = {}
    try:
        base = scenario_from_data(sw.base, Path(sw.base_dir), "base scenario", cache=cache)
    except HatsimInputError as exc:
        raise HatsimInputError(f"scenario: {exc}", source=src, field="scenario") from None
    conv = conventional_truck(base.truck).trailer
    sw.tare_kg = conv.mass_kg - conv.payload_kg
    checks = [(k, v) for k, vals in discrete.items() for v in vals] + [
        (k, b) for k, (lo, hi, _) in intervals.items() for b in (lo, hi)]
    seen = set()
    for key, value in checks:
        if (key, repr(value)) in seen:
            continue
        seen.add((key, repr(value)))
        try:
            scenario_from_data(apply_point(sw.base, {key: value}), Path(sw.base_dir),
                               "scenario", cache=cache)
        except HatsimInputError as exc:
            msg = str(exc).removeprefix("scenario: ")
            if key.startswith(("route.", "strategy.", "truck.preset")) or key in msg:
                raise HatsimInputError(f"vary.{key} = {value!r}: {msg}", source=src,
                                       field=key) from None


# --------------------------------------------------------------------------------------------
# Running the points (in the workers)
# --------------------------------------------------------------------------------------------

_WORKER_CACHE: dict = {}
"""Per process: presets, routes and the conventional baselines already run."""


def _warm() -> None:
    """Load (or compile) the loop once in this process, with one thread for numpy's BLAS."""
    if _WORKER_CACHE.get("warm"):
        return
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except Exception:  # noqa: BLE001 - the limit is an optimisation only
        pass
    from hatsim.sim.loop import compiled_loop

    compiled_loop()
    _WORKER_CACHE["warm"] = True


def _scalar(v):
    if v is None:
        return float("nan")
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    if isinstance(v, str):
        return v
    return json.dumps(v, default=str)


def _follow_mass(truck, tare_kg: float):
    """``truck`` with its trailer's mass = tare + payload + e-axle + battery (the trailer
    validated again; nothing else of the truck depends on it)."""
    from hatsim.vehicle import Trailer, battery_mass_kg, build

    added = (truck.eaxle.mass_kg if truck.eaxle.enabled else 0.0) + (
        battery_mass_kg(truck.battery) if truck.battery is not None else 0.0)
    mass = tare_kg + truck.trailer.payload_kg + added
    if abs(mass - truck.trailer.mass_kg) < 1e-9:
        return truck
    trailer = build(Trailer, {**truck.trailer.model_dump(), "mass_kg": mass},
                    source="sweep (mass = 'follow': tare + payload + e-axle + battery)",
                    prefix="truck.trailer")
    return truck.model_copy(update={"trailer": trailer})


def _truck_facts(truck) -> dict:
    from hatsim.vehicle import battery_mass_kg, motor_ratings

    ea, b = truck.eaxle, truck.battery
    ea_mass = ea.mass_kg if ea.enabled else 0.0
    b_mass = battery_mass_kg(b) if b is not None else 0.0
    if ea.enabled and ea.motor is not None:
        r = motor_ratings(ea.motor)
        cont, peak = r["continuous_power_w"], r["peak_power_w"]
    elif ea.enabled:
        cont = peak = ea.max_power_w
    else:
        cont = peak = 0.0
    return {"battery_kwh": b.capacity_kwh if b is not None else 0.0,
            "motor_continuous_kw": cont / 1000.0, "motor_peak_kw": peak / 1000.0,
            "eaxle_mass_kg": ea_mass, "battery_mass_kg": b_mass,
            "added_mass_kg": ea_mass + b_mass, "gross_mass_kg": truck.mass_kg}


def run_point(job: dict, point: dict) -> dict:
    """One point's row: its KPIs, its saving against the conventional baseline, and its
    status (``ok``, ``incomplete`` when the trip did not finish, ``error``)."""
    from hatsim.compare import comparison_row
    from hatsim.io.scenario import scenario_from_data
    from hatsim.sim.run import simulate_kpis
    from hatsim.strategies.builtin import conventional_truck

    cache = _WORKER_CACHE.setdefault("scenarios", {})
    baselines = _WORKER_CACHE.setdefault("baselines", {})
    data = apply_point(job["base"], point)
    sc = scenario_from_data(data, Path(job["base_dir"]), "scenario", cache=cache)
    truck = _follow_mass(sc.truck, job["tare_kg"]) if job["mass"] == "follow" else sc.truck
    kpis, ran = simulate_kpis(truck, sc.route, sc.strategy, sc.driver, sc.options,
                              energy=sc.energy)
    row = {k: _scalar(v) for k, v in kpis.items()}
    row.update(_truck_facts(truck))
    cmp = comparison_row(kpis, ran, sc.energy)
    conv = conventional_truck(truck)
    key = (conv.model_dump_json(exclude={"name"}),
           json.dumps(data.get("route"), sort_keys=True, default=str), job["base_dir"],
           sc.driver.model_dump_json(), sc.options.model_dump_json(),
           sc.energy.model_dump_json())
    if key not in baselines:
        bk, bt = simulate_kpis(truck, sc.route, "conventional", sc.driver, sc.options,
                               energy=sc.energy)
        baselines[key] = comparison_row(bk, bt, sc.energy)
    base = baselines[key]
    row["fuel_net_l_per_100km"] = cmp["fuel_l_per_100km"]
    row["fuel_net_g_per_km"] = cmp["fuel_g_per_km"]
    row["co2_net_g_per_km"] = cmp["co2_g_per_km"]
    row["soc_balanced"] = cmp["soc_balanced"]
    row["baseline_fuel_l_per_100km"] = base["fuel_l_per_100km"]
    row["baseline_trip_time_s"] = base["trip_time_s"]
    row["baseline_completed"] = base["completed"]
    row["saving_pct"] = 100.0 * (1.0 - cmp["fuel_g_per_km"] / base["fuel_g_per_km"])
    row["trip_time_vs_conventional_s"] = cmp["trip_time_s"] - base["trip_time_s"]
    row["status"] = "ok" if (kpis["completed"] and base["completed"]) else "incomplete"
    row["error"] = "" if row["status"] == "ok" else (
        "the trip did not complete" if not kpis["completed"] else
        "the conventional baseline's trip did not complete")
    return row


def run_chunk(job: dict, chunk: list) -> list[dict]:
    """Rows of a chunk of ``(index, point)``: a failing point gives a row with its error."""
    _warm()
    rows = []
    for i, point in chunk:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            row = run_point(job, point)
        except Exception as exc:  # noqa: BLE001 - recorded in the row, the sweep goes on
            msg = str(exc) if isinstance(exc, HatsimInputError) else \
                f"{type(exc).__name__}: {exc} ({traceback.format_exc(limit=-1).strip()[-300:]})"
            row = {"status": "error", "error": msg}
        row["point"] = i
        row.update({k: _scalar(v) for k, v in point.items()})
        row["run_s"] = time.perf_counter() - t0
        row["cpu_s"] = time.process_time() - c0
        rows.append(row)
    return rows


# --------------------------------------------------------------------------------------------
# The results folder
# --------------------------------------------------------------------------------------------

def _open_out(out: Path, sw: Sweep) -> set:
    """Create ``out`` for ``sw`` or check it holds ``sw``'s results; the points done."""
    out = Path(out)
    manifest = out / MANIFEST
    if out.exists() and not out.is_dir():
        raise HatsimInputError("is a file, not a folder", source=str(out), field="--out")
    if manifest.is_file():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError) as exc:
            raise HatsimInputError(f"{MANIFEST} cannot be read ({exc}); use another --out",
                                   source=str(out), field="--out") from None
        if old.get("hash") != sw.hash:
            raise HatsimInputError(
                f"holds the results of a different sweep (from {old.get('source')}, hash "
                f"{str(old.get('hash'))[:12]}; this sweep's is {sw.hash[:12]}): the sweep file "
                "or its base scenario changed. Use another --out, or delete the folder to "
                "start again", source=str(out), field="--out")
        return set(read_results(out)["point"].astype(int))
    if out.exists() and any(out.iterdir()):
        raise HatsimInputError(f"is not empty and holds no {MANIFEST}: not a sweep's folder; "
                               "use another --out", source=str(out), field="--out")
    try:
        (out / RESULTS).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HatsimInputError(f"cannot create the folder: {exc.strerror}", source=str(out),
                               field="--out") from None
    from hatsim import __version__

    write_atomically(out, {MANIFEST: lambda p: p.write_text(json.dumps(
        {"hash": sw.hash, "source": sw.source, "name": sw.name, "n_points": len(sw.points),
         "keys": sw.keys, "mass": sw.mass, "hatsim": __version__, "base": sw.base,
         "base_dir": sw.base_dir, "points": sw.points}, indent=1, default=str))})
    return set()


def _write_part(out: Path, rows: list[dict]) -> None:
    first = min(r["point"] for r in rows)
    name = f"part-{first:07d}-{uuid.uuid4().hex[:8]}.parquet"
    df = _ordered(pd.DataFrame(rows))
    write_atomically(Path(out) / RESULTS, {name: lambda p: df.to_parquet(p, index=False)})


def _ordered(df: pd.DataFrame, keys: list | None = None) -> pd.DataFrame:
    """Columns: point, the varied keys, status, error, then the rest as they came; a
    missing value is NaN however the points were chunked (a KPI column that a failed point
    lacks reads None beside other rows' values, NaN from a part of its own)."""
    keys = keys if keys is not None else [c for c in df.columns if "." in c]
    first = ["point"] + [k for k in keys if k in df.columns] + ["status", "error"]
    first = [c for c in first if c in df.columns]
    df = df[first + [c for c in df.columns if c not in first]].copy()
    for c in df.columns[df.dtypes == object]:
        df[c] = df[c].where(df[c].notna(), np.nan)
    return df


def read_results(out: str | Path) -> pd.DataFrame:
    """Every row a sweep's folder holds, one per point (sorted), from its part files."""
    folder = Path(out) / RESULTS
    parts = sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []
    if not parts:
        return pd.DataFrame({"point": pd.Series([], dtype="int64")})
    df = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
    return _ordered(df.sort_values("point", kind="stable").drop_duplicates("point")
                    .reset_index(drop=True))


# --------------------------------------------------------------------------------------------
# Scheduling
# --------------------------------------------------------------------------------------------

def _chunks(todo: list, workers: int, chunk_size: int | None) -> list[list]:
    if chunk_size is None:
        per_worker = CHUNKS_PER_WORKER * max(workers, 1)
        chunk_size = max(1, min(CHUNK_MAX, math.ceil(len(todo) / per_worker)))
    return [todo[i:i + chunk_size] for i in range(0, len(todo), chunk_size)]


def _lost_row(i: int, point: dict, error: str, run_s: float) -> dict:
    """The row of a point whose worker did not give one (it died, or ran past the limit)."""
    row = {"status": "error", "error": error, "point": i}
    row.update({k: _scalar(v) for k, v in point.items()})
    row["run_s"] = run_s
    row["cpu_s"] = float("nan")
    return row


def _how_it_ended(exitcode) -> str:
    import signal

    if exitcode is None:
        return "its connection closed"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        hint = {"SIGKILL": ": out of memory (the kernel's OOM killer) or kill -9",
                "SIGSEGV": ": a segmentation fault", "SIGABRT": ": an abort",
                "SIGBUS": ": a bus error"}.get(name, "")
        return f"killed by {name}{hint}"
    return f"exited with status {exitcode}"


def _worker_main(conn, job: dict) -> None:
    """A local worker process: load the loop, say so, then run the chunks it is sent,
    sending each point's row as soon as it is done (so that the parent knows which point
    runs, and since when). Ends on None, or when the parent is gone."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)     # Ctrl-C is the parent's to act on
    try:
        try:
            _warm()
        except Exception as exc:  # noqa: BLE001 - told to the parent, which stops
            conn.send(("failed", f"{type(exc).__name__}: {exc}"))
            return
        conn.send(("ready", os.getpid()))
        while True:
            chunk = conn.recv()
            if chunk is None:
                return
            for i, point in chunk:
                conn.send(("row", run_chunk(job, [(i, point)])[0]))
    except (EOFError, OSError):                      # the parent is gone
        return


@dataclass
class _Worker:
    proc: object
    conn: object
    ready: bool = False
    chunk: list | None = None
    rows: list | None = None
    since: float = 0.0
    """When its current point started (time.monotonic)."""


START_FAILURES = 3
"""Workers in a row that die before they are ready: then the sweep stops (a worker that
cannot load the loop will not do so on the next try)."""


def _local(job, todo, workers, chunk_size, time_limit_s=None):
    """Chunks' rows as they finish, on ``workers`` local processes (spawned, each loading
    the compiled loop once).

    A point that runs longer than ``time_limit_s`` has its worker killed; a worker that dies
    (a segfault, SIGKILL, ``os._exit``) loses the point it was running. Either way that
    point gets a row with the error, the rest of its chunk goes back to the queue and a
    fresh worker takes the place of the lost one."""
    import multiprocessing as mp
    from collections import deque
    from multiprocessing.connection import wait

    ctx = mp.get_context("spawn")
    queue = deque(_chunks(todo, workers, chunk_size))
    pool: list[_Worker] = []
    start_failures = 0
    finished = False

    def start() -> _Worker:
        ours, theirs = ctx.Pipe(duplex=True)
        proc = ctx.Process(target=_worker_main, args=(theirs, job), daemon=True,
                           name="hatsim-sweep-worker")
        proc.start()
        theirs.close()
        return _Worker(proc, ours)

    def drain(w: _Worker):
        """Read what ``w`` sent; rows of chunks it finished. False when its pipe closed."""
        nonlocal start_failures
        done = []
        try:
            while w.conn.poll():
                kind, value = w.conn.recv()
                if kind == "ready":
                    w.ready, start_failures = True, 0
                elif kind == "failed":
                    raise RuntimeError(f"a sweep worker could not load the simulation: {value}")
                elif kind == "row":
                    w.rows.append(value)
                    w.since = time.monotonic()
                    if len(w.rows) == len(w.chunk):
                        done.append(w.rows)
                        w.chunk, w.rows = None, None
        except (EOFError, OSError):
            return done, False
        return done, True

    def lose(w: _Worker, why: str) -> list:
        """``w`` is gone: its current point's error row after the rows it gave, the rest of
        its chunk queued again first."""
        if w.chunk is None:
            return []
        n = len(w.rows)
        i, point = w.chunk[n]
        rows = w.rows + [_lost_row(i, point, why, time.monotonic() - w.since)]
        if w.chunk[n + 1:]:
            queue.appendleft(w.chunk[n + 1:])
        w.chunk, w.rows = None, None
        return [rows]

    try:
        pool = [start() for _ in range(min(workers, len(queue)))]
        while pool:
            for w in pool:
                if w.ready and w.chunk is None and queue:
                    w.chunk, w.rows, w.since = queue.popleft(), [], time.monotonic()
                    try:
                        w.conn.send(w.chunk)
                    except OSError:             # it died idle: the chunk is not its loss
                        queue.appendleft(w.chunk)
                        w.chunk = w.rows = None
            busy = [w for w in pool if w.chunk is not None]
            if not busy and not queue:
                break
            timeout = None
            if time_limit_s is not None and busy:
                timeout = max(0.0, min(w.since for w in busy) + time_limit_s
                              - time.monotonic())
            wait([w.conn for w in pool] + [w.proc.sentinel for w in pool], timeout)
            for k, w in enumerate(pool):
                done, open_ = drain(w)
                yield from done
                over = (time_limit_s is not None and w.chunk is not None
                        and time.monotonic() - w.since > time_limit_s)
                if open_ and w.proc.is_alive() and not over:
                    continue
                if over and open_ and w.proc.is_alive():
                    n = len(w.rows)
                    w.proc.kill()
                    w.proc.join()
                    done, _ = drain(w)              # a row sent as it was stopped
                    yield from done
                    if w.chunk is not None and len(w.rows) > n:
                        queue.appendleft(w.chunk[len(w.rows):])   # not that point's doing
                        w.chunk = None
                    yield from lose(w, f"ran past the time limit of {time_limit_s:g} s "
                                       "(time_limit_s); its worker was stopped")
                else:
                    w.proc.join(5)
                    if w.proc.is_alive():
                        w.proc.kill()
                        w.proc.join()
                    if not w.ready:
                        start_failures += 1
                        if start_failures >= START_FAILURES:
                            raise RuntimeError(
                                f"{START_FAILURES} sweep workers in a row died as they started "
                                f"(the last {_how_it_ended(w.proc.exitcode)})")
                    yield from lose(w, "the worker process running this point died "
                                       f"({_how_it_ended(w.proc.exitcode)}); the sweep went "
                                       "on with a new worker")
                w.conn.close()
                pool[k] = start() if queue else None      # a fresh one for what is left
            pool = [w for w in pool if w is not None]
        finished = True
    finally:
        pool = [w for w in pool if w is not None]
        for w in pool:                  # done: let them end; interrupted: stop them now
            try:
                if finished:
                    w.conn.send(None)
                else:
                    w.proc.kill()
            except OSError:
                pass
        for w in pool:
            w.proc.join(5)
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join()
            w.conn.close()


def _dask(job, todo, workers, chunk_size, scheduler):
    """Chunks' rows as they finish, on the ``dask.distributed`` cluster at ``scheduler``
    (chunked for its threads when ``workers`` is None)."""
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - a dependency
        raise HatsimInputError("--scheduler needs dask.distributed (pip install "
                               "'dask[distributed]')", field="--scheduler") from None
    try:
        client = Client(scheduler, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise HatsimInputError(f"cannot connect to the dask scheduler at {scheduler!r}: {exc}",
                               field="--scheduler") from None
    try:
        if workers is None:
            info = client.scheduler_info().get("workers", {})
            workers = max(1, sum(int(w.get("nthreads", 1)) for w in info.values()))
        chunks = _chunks(todo, workers, chunk_size)
        [job_f] = client.scatter([job], broadcast=True)
        tasks = {}
        for c in chunks:
            tasks[client.submit(run_chunk, job_f, c, pure=False)] = c
        try:
            with client.as_current():
                running = as_completed(list(tasks))
                for f in running:
                    c = tasks.pop(f)
                    try:
                        rows = f.result()
                    except Exception as exc:  # noqa: BLE001 - KilledWorker: workers died on it
                        if len(c) > 1:        # find the point: each on its own
                            for one in c:
                                g = client.submit(run_chunk, job_f, [one], pure=False)
                                tasks[g] = [one]
                                running.add(g)
                            continue
                        (i, point), = c
                        rows = [_lost_row(i, point, "the dask worker running this point died "
                                          f"({type(exc).__name__}: {exc})", float("nan"))]
                    yield rows
        finally:
            client.cancel(list(tasks))
    finally:
        client.close()


def _n_workers(workers, scheduler) -> int | None:
    if workers is not None:
        if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
            raise HatsimInputError(f"--workers = {workers!r}: allowed an integer >= 1",
                                   field="--workers")
        return workers
    if scheduler is not None:
        return None                      # the cluster's threads, once connected
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
        os.cpu_count() or 1)


def _time_limit(value) -> float | None:
    if value is None or (is_number(value) and value == math.inf):
        return None
    if not (is_number(value) and math.isfinite(value) and value > 0):
        raise HatsimInputError(f"time_limit_s (--time-limit) = {value!r}: allowed a number of "
                               "seconds > 0 (no limit: None, or 0 on the command line)",
                               field="time_limit_s")
    return float(value)


def _progress(enabled):
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    if enabled is None:
        enabled = wanted()
    return Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[rate]} points/s"), TimeElapsedColumn(),
                    TextColumn("left"), TimeRemainingColumn(), disable=not enabled,
                    transient=False)


def sweep(spec, out: str | Path | None = None, *, workers: int | None = None,
          scheduler: str | None = None, chunk_size: int | None = None,
          progress: bool | None = None, figures: bool = True,
          time_limit_s: float | None = TIME_LIMIT_S) -> pd.DataFrame:
    """Run every point of a sweep and return its table, a row per point.

    Parameters
    ----------
    spec : str, Path or Sweep
        A sweep file (see :mod:`hatsim.sweeps`) or a :class:`Sweep` from :func:`load_sweep`.
    out : str or Path, optional
        Folder for the results (``results.parquet/``, ``results.csv``, figures). An existing
        folder of the same sweep is resumed: only its missing points run. None: nothing is
        written (and nothing can be resumed).
    workers : int, optional
        Local processes (default: every core this process may use); with ``scheduler``, the
        number of workers the points are chunked for (default: the cluster's threads).
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler (``tcp://host:8786``) to run on instead.
    chunk_size : int, optional
        Points per task (default: about :data:`CHUNKS_PER_WORKER` tasks a worker, at most
        :data:`CHUNK_MAX` points).
    progress : bool, optional
        A progress bar on stderr; default: when stderr is a terminal.
    figures : bool
        With ``out``, draw the figures when the sweep ends.
    time_limit_s : float, optional
        Longest run of one point on local workers [s] (default :data:`TIME_LIMIT_S`; None:
        no limit). A point past it has its worker stopped and a row with the error; so has a
        point whose worker process dies (a crash, SIGKILL); the sweep goes on with a fresh
        worker. Not applied with ``scheduler`` (dask cannot stop a running task; a dask
        worker that dies has its points recorded as failed the same way).

    Returns
    -------
    pandas.DataFrame
        A row per point (sorted by ``point``): the varied keys (dotted names), ``status``
        (``ok``, ``incomplete``, ``error``) and ``error``, every KPI of
        :func:`hatsim.simulate`, the truck's battery, motor and added masses, and
        ``saving_pct`` against the conventional baseline.
    """
    sw = spec if isinstance(spec, Sweep) else load_sweep(spec)
    if chunk_size is not None and not (isinstance(chunk_size, int) and chunk_size >= 1):
        raise HatsimInputError(f"chunk_size = {chunk_size!r}: allowed an integer >= 1",
                               field="chunk_size")
    n_workers = _n_workers(workers, scheduler)
    time_limit_s = _time_limit(time_limit_s)
    done = _open_out(Path(out), sw) if out is not None else set()
    todo = [(i, p) for i, p in enumerate(sw.points) if i not in done]
    job = {"base": sw.base, "base_dir": sw.base_dir, "mass": sw.mass, "tare_kg": sw.tare_kg}
    rows: list[dict] = []
    if todo:
        gen = (_dask(job, todo, n_workers, chunk_size, scheduler) if scheduler is not None
               else _local(job, todo, n_workers, chunk_size, time_limit_s))
        t0 = time.perf_counter()
        with _progress(progress) as bar:
            task = bar.add_task("sweep", total=len(sw.points), completed=len(done), rate="-")
            n = 0
            for chunk_rows in gen:
                if out is not None:
                    _write_part(Path(out), chunk_rows)
                else:
                    rows.extend(chunk_rows)
                n += len(chunk_rows)
                bar.update(task, advance=len(chunk_rows),
                           rate=f"{n / max(time.perf_counter() - t0, 1e-9):.1f}")
    if out is None:
        df = _ordered(pd.DataFrame(rows), sw.keys).sort_values("point").reset_index(drop=True)
    else:
        df = _ordered(read_results(out), sw.keys)
        write_atomically(Path(out), {"results.csv": lambda p: df.to_csv(
            p, index=False, float_format="%.6g")})
        if figures and len(df):
            from hatsim.report.sweep import sweep_figures

            sweep_figures(df, Path(out), title=sw.name)
    return df
