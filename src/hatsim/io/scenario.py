"""Scenario files (TOML): a truck, a route, a driver, a strategy and options.

Example::

    [truck]
    preset = "eu-40t-etrailer"      # any preset; the other keys override its fields
    trailer = { mass_kg = 30000, payload_kg = 22500 }

    [route]
    kind = "paper"                   # "paper" | "csv" | "gpx" | "vdri"
    grade_limit = 0.03               # paper: ramp_length_m, flat_lengths_m, step_m too
    # path = "pass.gpx"              a route file (relative to this file); its suffix gives
    #                                the kind: .gpx, .csv, .vdri (docs/routes.md)
    # smoothing_m = 100; step_m = 10 gpx (the defaults) and csv (default: as given)
    # units = { distance = "km" }    csv: units of columns whose header names none
    # ignore_columns = ["time"]      csv: columns not to read

    [driver]
    cruise_speed_kmh = 80            # or cruise_speed_mps; other Driver fields as they are

    [strategy]
    name = "paper"                   # a registered strategy: "none", "paper", "plan", ...
    assist_acceleration = false      # paper: the motor also takes the accelerations
    min_speed_fraction = 0.5         # paper: no e-axle below this share of the cruise speed
    # name = "plan"; path = "plan.csv"   (columns distance_m, force_n; relative to this file)
    # module = "my_strategies.py"    a Python file (relative to this file) or an importable
    #                                module that registers more strategies

    [options]
    dt_max_s = 0.5

    [energy]
    mode = "charge_sustaining"       # or "plug_in": start full, may end at the window's bottom
    grid_co2_g_per_kwh = 214         # plug-in: the grid's CO2, price, charger efficiency

Every error names the file and the field.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, get_args

from hatsim.errors import HatsimInputError, is_number
from hatsim.io.routes import ROUTE_OPTIONS
from hatsim.params import Driver, EnergyOptions, SimOptions
from hatsim.road import Route, paper_profile
from hatsim.strategies import Strategy, strategy_by_name
from hatsim.vehicle import Truck, build, merged, preset, with_overrides

TOP_KEYS = {"truck", "route", "driver", "strategy", "options", "energy", "output", "name"}


@dataclass
class Scenario:
    name: str
    truck: Truck
    route: Route
    driver: Driver
    strategy: Strategy
    options: SimOptions
    source: str
    energy: EnergyOptions = None
    inputs: tuple[Path, ...] = ()
    """Every file the scenario read: the scenario itself, its route file, a strategy's plan
    or module file (absolute paths; the report gives their checksums)."""
    output_interval: tuple[str, float] | None = None
    """``[output] interval``: the time series' rows, every step (None) or one per time
    ('s', x) or distance ('m', x) (:func:`hatsim.timeseries.parse_interval`)."""


def _route(spec: dict, base: Path, src: str, inputs: list | None = None) -> Route:
    spec = dict(spec)
    kind = spec.pop("kind", None if "path" in spec else "paper")
    if kind == "paper":
        allowed = {"ramp_length_m", "flat_lengths_m", "grade_limit", "step_m",
                   "speed_limit_kmh"}
        bad = set(spec) - allowed
        if bad:
            raise HatsimInputError(f"route.{sorted(bad)[0]}: unknown field for kind 'paper' "
                                   f"(allowed: {', '.join(sorted(allowed))})", source=src)
        if "flat_lengths_m" in spec:
            fl = spec["flat_lengths_m"]
            if is_number(fl):
                fl = (fl, fl, fl)
            spec["flat_lengths_m"] = tuple(fl) if isinstance(fl, list) else fl
        vl = spec.pop("speed_limit_kmh", None)
        if vl is not None and not is_number(vl):
            raise HatsimInputError(f"route.speed_limit_kmh = {vl!r} must be a number",
                                   source=src)
        try:
            return paper_profile(**spec, speed_limit_mps=None if vl is None else vl / 3.6)
        except HatsimInputError as exc:
            raise HatsimInputError(f"route.{exc}", source=src) from None
        except TypeError as exc:
            raise HatsimInputError(f"route: {exc}", source=src) from None
    if kind is None or kind in ROUTE_OPTIONS:
        rf = _route_file(kind, spec, base, src)
        if inputs is not None:
            inputs.append(Path(rf.path).resolve())
        return rf.route
    raise HatsimInputError(f"route.kind = {kind!r}: allowed 'paper', "
                           f"{', '.join(repr(k) for k in ROUTE_OPTIONS)} (or give route.path "
                           "alone: the kind follows from its suffix)", source=src)


def _route_file(kind: str | None, spec: dict, base: Path, src: str):
    """A route read from the file ``route.path`` (relative to the scenario's folder), with
    the kind's options (``hatsim.io.routes.ROUTE_OPTIONS``)."""
    from hatsim.io.routes import check_path, read_route_file, route_kind

    what = f"kind {kind!r}" if kind else "a route file"
    if "path" not in spec:
        raise HatsimInputError(f"route.path is required for {what}", source=src)
    raw = spec.pop("path")
    if not isinstance(raw, str):
        raise HatsimInputError(f"route.path = {raw!r} must be a file name (a string)",
                               source=src)
    if "\0" in raw:
        raise HatsimInputError(f"route.path = {raw!r} holds a NUL byte (\\0): not a file name",
                               source=src)
    path = base / raw
    try:
        kind = route_kind(path, kind)
    except HatsimInputError as exc:
        raise HatsimInputError(f"route.path = {raw!r}: {_bare(exc)}", source=src) from None
    bad = sorted(set(spec) - ROUTE_OPTIONS[kind])
    if bad:
        allowed = ", ".join(sorted(ROUTE_OPTIONS[kind] | {"kind", "path"}))
        raise HatsimInputError(f"route.{bad[0]}: unknown field for a {kind} route (allowed: "
                               f"{allowed})", source=src)
    try:
        path = check_path(path.resolve())
    except HatsimInputError as exc:
        raise HatsimInputError(f"route.path = {raw!r}: {_bare(exc)} ({path})",
                               source=src) from None
    try:
        return read_route_file(path, kind=kind, **spec)
    except HatsimInputError as exc:
        if exc.field in ROUTE_OPTIONS[kind]:       # a bad option: the scenario's field
            raise HatsimInputError(f"route.{_bare(exc)}", source=src) from None
        raise


def _bare(exc: HatsimInputError) -> str:
    """An error's message without its source."""
    return str(exc).removeprefix(f"{exc.source}: ") if exc.source else str(exc)


def read_toml(path: str | Path, what: str = "scenario") -> dict:
    """The contents of a TOML file; a missing, unreadable or malformed file raises a
    :class:`HatsimInputError` naming it."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise HatsimInputError(f"{what} file not found", source=src)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise HatsimInputError(f"not valid TOML: {exc}", source=src) from None
    except UnicodeDecodeError:
        raise HatsimInputError("not a UTF-8 text file", source=src) from None
    except OSError as exc:
        raise HatsimInputError(f"cannot read the file: {exc.strerror}", source=src) from None


def _read_scenario(path: Path) -> dict:
    """A scenario file's contents; one that sets nothing is refused."""
    data = read_toml(path)
    if not data:
        raise HatsimInputError("nothing is set: the file is empty or holds only comments and "
                               "blank lines; give at least one section, e.g. [route] and "
                               "[driver] (examples/ has scenarios to start from)",
                               source=str(path))
    return data


def load_scenario_route(path: str | Path):
    """The route of a scenario file alone, as a :class:`hatsim.io.routes.RouteFile` (for
    ``hatsim route SCENARIO.toml``): a route file with the scenario's options, or the paper's
    road."""
    from hatsim.io.routes import RouteFile

    path = Path(path)
    src = str(path)
    spec = _read_scenario(path).get("route", {"kind": "paper"})
    if not isinstance(spec, dict):
        raise HatsimInputError(f"route = {spec!r} must be a table ([route])", source=src)
    spec = dict(spec)
    kind = spec.pop("kind", None if "path" in spec else "paper")
    if kind is None or kind in ROUTE_OPTIONS:
        return _route_file(kind, spec, path.parent, src)
    r = _route({"kind": kind, **spec}, path.parent, src)
    return RouteFile(r, kind, path, r.distance_m, r.elevation_m, 0.0, None)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    A file that sets nothing (empty, blank or only comments) is refused rather than run with
    every default: it is more likely the wrong file than a wish for the defaults."""
    path = Path(path)
    return scenario_from_data(_read_scenario(path), path.parent, str(path), name=path.stem)


def scenario_from_data(data: dict, base: Path, src: str, *, name: str = "scenario",
                       cache: dict | None = None) -> Scenario:
    """Validate a scenario given as the contents of its file (``data``); files it names are
    relative to ``base``, errors name ``src``. ``cache`` (a dict kept by the caller) keeps
    the presets and routes already built, for callers that build many scenarios that share
    them (a sweep)."""
    path = Path(base) / f"{name}.toml"
    bad = set(data) - TOP_KEYS
    if bad:
        raise HatsimInputError(f"{sorted(bad)[0]}: unknown section (allowed: "
                               f"{', '.join(sorted(TOP_KEYS))})", source=src)
    for key in ("truck", "route", "driver", "options", "energy", "output"):
        if key in data and not isinstance(data[key], dict):
            raise HatsimInputError(f"{key} = {data[key]!r} must be a table ([{key}])",
                                   source=src)
    if "name" in data and not isinstance(data["name"], str):
        raise HatsimInputError(f"name = {data['name']!r} must be a string", source=src)
    tspec: dict[str, Any] = dict(data.get("truck", {}))
    preset_name = tspec.pop("preset", "generic_40t")
    try:
        key = ("preset", preset_name)
        truck = cache[key] if cache is not None and key in cache else preset(preset_name)
        if cache is not None:
            cache[key] = truck
    except (HatsimInputError, TypeError) as exc:
        raise HatsimInputError(f"truck.preset: {exc}", source=src) from None
    if tspec:
        truck = truck_with_overrides(truck, tspec, src, cache=cache,
                                     cache_key=("preset", preset_name))
    inputs = [path.resolve()] if path.is_file() else []
    rspec = data.get("route", {"kind": "paper"})
    key = ("route", repr(sorted(rspec.items())) if isinstance(rspec, dict) else repr(rspec),
           str(base))
    if cache is not None and key in cache:
        route, route_inputs = cache[key]
    else:
        route_inputs = []
        route = _route(rspec, path.parent, src, route_inputs)
        if cache is not None:
            cache[key] = (route, route_inputs)
    inputs += route_inputs
    dspec = dict(data.get("driver", {}))
    if "cruise_speed_kmh" in dspec and "cruise_speed_mps" in dspec:
        raise HatsimInputError("driver: give cruise_speed_kmh or cruise_speed_mps, not both",
                               source=src)
    if "cruise_speed_kmh" in dspec:
        v = dspec.pop("cruise_speed_kmh")
        if not is_number(v):
            raise HatsimInputError(f"driver.cruise_speed_kmh = {v!r}: must be a number",
                                   source=src)
        dspec["cruise_speed_mps"] = v / 3.6
        if not 0 < v <= 216:
            raise HatsimInputError(f"driver.cruise_speed_kmh = {v!r}: outside the allowed "
                                   "range (0, 216] km/h", source=src)
    driver = _built(Driver, dspec, src, "driver", cache)
    options = _built(SimOptions, data.get("options", {}), src, "options", cache)
    energy = _built(EnergyOptions, data.get("energy", {}), src, "energy", cache)
    sspec = data.get("strategy", {"name": "none"})
    if isinstance(sspec, str):
        sspec = {"name": sspec}
    if not isinstance(sspec, dict):
        raise HatsimInputError(f"strategy = {sspec!r} must be a table or a name", source=src)
    sparams = {k: val for k, val in sspec.items() if k not in ("name", "module")}
    sname = sspec.get("name", "none")
    if "module" in sspec:
        load_strategy_module(sspec["module"], path.parent, src)
        if sspec["module"].endswith(".py"):
            inputs.append((path.parent / sspec["module"]).resolve())
    if "path" in sparams:
        if not isinstance(sparams["path"], str):
            raise HatsimInputError(f"strategy.path = {sparams['path']!r} must be a file name "
                                   "(a string)", source=src)
        sparams["path"] = str((path.parent / sparams["path"]).resolve())
        inputs.append(Path(sparams["path"]))
    try:
        strategy = strategy_by_name(sname, **sparams)
    except HatsimInputError as exc:
        where = "strategy.name" if exc.field == "strategy" else f"strategy.{exc.field}"
        raise HatsimInputError(f"{where}: {exc}", source=src) from None
    return Scenario(name=data.get("name", name), truck=truck, route=route, driver=driver,
                    strategy=strategy, options=options, source=src, energy=energy,
                    inputs=tuple(inputs), output_interval=_output_interval(data, src))


def _output_interval(data: dict, src: str):
    """``[output] interval`` of a scenario ('step', '1s', '10m', ...), parsed."""
    from hatsim.timeseries import parse_interval

    spec = data.get("output", {})
    bad = set(spec) - {"interval"}
    if bad:
        raise HatsimInputError(f"output.{sorted(bad)[0]}: unknown field (allowed: interval)",
                               source=src)
    text = spec.get("interval", "step")
    if not isinstance(text, str):
        raise HatsimInputError(f"output.interval = {text!r} must be a string such as 'step', "
                               "'1s' or '10m'", source=src)
    try:
        return parse_interval(text, field="output.interval")
    except HatsimInputError as exc:
        raise HatsimInputError(str(exc), source=src, field=exc.field) from None


def _built(model, spec: dict, src: str, prefix: str, cache: dict | None):
    """``build(model, spec)``, kept in ``cache`` (when given) under the spec's contents."""
    if cache is None:
        return build(model, spec, source=src, prefix=prefix)
    key = (model.__name__, _frozen(spec))
    if key not in cache:
        cache[key] = build(model, spec, source=src, prefix=prefix)
    return cache[key]


def model_of(annotation):
    """The pydantic model inside an annotation (``Motor | None`` -> Motor), or None."""
    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for a in get_args(annotation):
        m = model_of(a)
        if m is not None:
            return m
    return None


def _frozen(value):
    """A hashable key of a TOML value that tells its types apart (``1``, ``1.0`` and ``True``
    are equal in Python but validate differently: a strict bool refuses ``1``)."""
    if isinstance(value, dict):
        return ("dict", tuple(sorted((str(k), _frozen(v)) for k, v in value.items())))
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(_frozen(v) for v in value))
    return (type(value).__name__, repr(value))


def truck_with_overrides(truck: Truck, overrides: dict, src: str, *, cache: dict | None = None,
                         cache_key=None) -> Truck:
    """``truck`` with a scenario's ``[truck]`` overrides, as
    :func:`hatsim.vehicle.with_overrides` gives it, validating only what they touch.

    ``with_overrides`` dumps the whole truck and validates it again (on a VECTO engine with
    its fuel map some 6 ms); here each part named (``battery``, ``eaxle``, ...) is its old
    fields merged with the new ones and validated as its own model, and the truck is then
    validated from its parts, the untouched ones as they are (pydantic does not validate a
    model instance again). The truck's own checks (its model validator) run all the same. On
    any error the whole truck is validated the old way, so that the message, its field and
    its value are those of ``with_overrides``.

    ``cache`` (with ``cache_key``, naming ``truck`` in it, e.g. its preset) keeps each part
    built from the same overrides, for callers that build many trucks from one preset.
    """
    from pydantic import ValidationError

    fields = Truck.model_fields
    parts = {name: getattr(truck, name) for name in fields}
    try:
        for name, value in overrides.items():
            model = model_of(fields[name].annotation) if name in fields else None
            if model is None or not isinstance(value, dict):
                parts[name] = value          # a plain field, or a value the truck refuses
                continue
            key = (cache_key, "part", name, _frozen(value)) if cache_key is not None else None
            if cache is not None and key is not None and key in cache:
                parts[name] = cache[key]
                continue
            old = parts[name]
            spec = merged(old.model_dump(), value) if isinstance(old, model) else value
            parts[name] = model.model_validate(spec)
            if cache is not None and key is not None:
                cache[key] = parts[name]
        return Truck.model_validate(parts)
    except ValidationError:
        return with_overrides(truck, overrides, source=src, prefix="truck")


def load_strategy_module(spec, base: Path, src: str) -> None:
    """Import the module that registers a scenario's strategies: a Python file (``*.py``,
    relative to the scenario's folder) or the name of an importable module."""
    import importlib
    import importlib.util
    import sys

    if not isinstance(spec, str) or not spec:
        raise HatsimInputError(f"strategy.module = {spec!r} must be a Python file or module "
                               "name (a string)", source=src)
    try:
        if spec.endswith(".py"):
            file = (base / spec).resolve()
            if not file.is_file():
                raise HatsimInputError(f"strategy.module = {spec!r}: file not found "
                                       f"({file})", source=src)
            name = f"hatsim_user_strategies_{abs(hash(str(file)))}"
            if name in sys.modules:
                return
            mod_spec = importlib.util.spec_from_file_location(name, file)
            module = importlib.util.module_from_spec(mod_spec)
            sys.modules[name] = module
            try:
                mod_spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]
                raise
        else:
            importlib.import_module(spec)
    except HatsimInputError:
        raise
    except Exception as exc:  # the user's code: say what failed, in one line
        raise HatsimInputError(f"strategy.module = {spec!r} could not be loaded: "
                               f"{exc.__class__.__name__}: {exc}", source=src) from None
