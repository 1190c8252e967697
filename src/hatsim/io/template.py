"""A commented scenario template of every field, generated from the models themselves
(``hatsim scenario --template``).

Each field of :class:`hatsim.vehicle.Truck` (and its parts), :class:`hatsim.params.Driver`,
:class:`hatsim.params.SimOptions` and :class:`hatsim.params.EnergyOptions` is printed as a
commented ``key = default`` line with its allowed range and its docstring; the route's kinds
and options come from :func:`hatsim.road.paper_profile` and
:data:`hatsim.io.routes.ROUTE_OPTIONS`, the strategies and their parameters from the
registry. Only ``[truck] preset`` and ``[route] kind`` are set, so the template runs as it is.
"""

from __future__ import annotations

import ast
import functools
import inspect
import json
import math
import textwrap
import types
import typing

from pydantic import BaseModel

WIDTH = 96


def toml_value(v) -> str | None:
    """A default as TOML (None when TOML cannot write it: a None default)."""
    if v is None:
        return None
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return ("inf" if v > 0 else "-inf") if math.isinf(v) else "nan"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, BaseModel):
        return None
    if isinstance(v, (list, tuple)):
        items = [toml_value(x) for x in v]
        return None if any(x is None for x in items) else "[" + ", ".join(items) + "]"
    return None


def _allowed(info) -> str:
    """The allowed values of a field: its range (bounded floats), its literals, its type."""
    for m in info.metadata:
        rng = getattr(getattr(m, "func", None), "allowed_range", None)
        if rng:
            return rng
    ann = info.annotation
    args = typing.get_args(ann)
    for a in (ann, *args):
        if typing.get_origin(a) is typing.Literal:
            return " | ".join(json.dumps(x) for x in typing.get_args(a))
        for m in getattr(a, "__metadata__", ()):
            rng = getattr(getattr(m, "func", None), "allowed_range", None)
            if rng:
                return rng + (" or unset" if type(None) in args else "")
    if ann is bool or bool in args:
        return "true | false"
    return ""


def _doc(text: str | None) -> str:
    return " ".join((text or "").split())


@functools.cache
def attribute_docs(model: type[BaseModel]) -> dict[str, str]:
    """The docstrings of a model's fields: the string literal right below ``name: type =
    default`` in the class body, a class's own over its bases' (as pydantic's
    ``use_attribute_docstrings`` reads them).

    The models do not ask pydantic to collect them: it reads and parses every class's source
    when the class is created, a sizeable share of the start-up of every command
    (``hatsim presets``), for a text only this template prints.
    """
    docs: dict[str, str] = {}
    for cls in reversed(model.__mro__):
        if cls is BaseModel or not issubclass(cls, BaseModel):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
        except (OSError, TypeError, SyntaxError):      # no source (a frozen install)
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for field, doc in zip(body, body[1:]):
            if (isinstance(field, ast.AnnAssign) and isinstance(field.target, ast.Name)
                    and isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant)
                    and isinstance(doc.value.value, str)):
                docs[field.target.id] = inspect.cleandoc(doc.value.value)
    return docs


def _field_doc(model: type[BaseModel], name: str, info) -> str:
    """A field's description (``Field(description=...)``), else its attribute docstring."""
    return _doc(info.description or attribute_docs(model).get(name))


def _wrap(text: str, prefix: str = "# ") -> list[str]:
    import textwrap

    return textwrap.wrap(text, WIDTH - len(prefix), initial_indent=prefix,
                         subsequent_indent=prefix) if text else []


def _submodel(info):
    """The model class of a field that holds one (also ``Model | None``)."""
    ann = info.annotation
    cands = typing.get_args(ann) if typing.get_origin(ann) in (typing.Union, types.UnionType) \
        else (ann,)
    for a in cands:
        if isinstance(a, type) and issubclass(a, BaseModel):
            return a
    return None


def _list_of_models(info):
    """The model class of a field that holds a list of them (``list[Gear]``)."""
    ann = info.annotation
    for a in (ann, *typing.get_args(ann)):
        if typing.get_origin(a) is list:
            (item,) = typing.get_args(a)
            if isinstance(item, type) and issubclass(item, BaseModel):
                return item
    return None


def model_lines(model: type[BaseModel], table: str, instance: BaseModel | None = None,
                header: bool = True) -> list[str]:
    """``[table]`` with one commented line per field of ``model``; sub-models become
    ``[table.field]`` tables after it, their headers commented out too (an empty
    ``[truck.battery]`` would give the truck a battery). Defaults come from ``instance``
    when given."""
    lines = [f"[{table}]" if header else f"# [{table}]"]
    subs = []
    for name, info in model.model_fields.items():
        sub = _submodel(info)
        if sub is not None:
            value = getattr(instance, name, None) if instance is not None else None
            if value is None and info.default_factory is not None:
                value = info.default_factory()
            subs.append((name, sub, value, info))
            continue
        default = getattr(instance, name) if instance is not None else (
            info.get_default(call_default_factory=True) if not info.is_required() else None)
        items = _list_of_models(info)
        if items is not None:
            fields = ", ".join(items.model_fields)
            value = toml_value([m.model_dump() for m in default]) if default else None
            lines.append(f"# {name} = [{{ {fields} }}, ...]")
            lines += _wrap(_field_doc(model, name, info) or f"a list of {items.__name__} tables",
                           "#     ")
            continue
        value = toml_value(default)
        allowed = _allowed(info)
        doc = _field_doc(model, name, info)
        note = "; ".join(x for x in (allowed and f"allowed {allowed}", doc) if x)
        if value is None:
            what = "required" if info.is_required() else "not set by default"
            lines.append(f"# {name} = ...  ({what})")
        else:
            lines.append(f"# {name} = {value}")
        lines += _wrap(note, "#     ")
    for name, sub, value, info in subs:
        lines.append("")
        doc = _field_doc(model, name, info) or (sub.__doc__ or "").strip().splitlines()[0]
        lines += _wrap(f"{table}.{name}: {doc}")
        lines += model_lines(sub, f"{table}.{name}", value, header=False)
    return lines


def _route_lines() -> list[str]:
    from hatsim.io.routes import ROUTE_OPTIONS
    from hatsim.road import paper_profile

    lines = ["[route]", 'kind = "paper"',
             f"#     allowed \"paper\" | {' | '.join(json.dumps(k) for k in ROUTE_OPTIONS)}; "
             "a route file's kind follows from path's suffix"]
    for name, par in inspect.signature(paper_profile).parameters.items():
        if name == "speed_limit_mps":
            lines.append("# speed_limit_kmh = ...  (paper: a speed limit over the whole road "
                         "[km/h]; not set by default)")
            continue
        value = toml_value(list(par.default) if isinstance(par.default, tuple)
                           else par.default)
        lines.append(f"# {name} = {value}  (paper)")
    lines.append('# path = "road.gpx"  (a route file, relative to this file: .gpx, .csv, .vdri)')
    for kind, opts in ROUTE_OPTIONS.items():
        if opts:
            lines.append(f"#     {kind} options: {', '.join(sorted(opts))} "
                         "(docs/routes.md)")
    return lines


def _strategy_lines() -> list[str]:
    from hatsim.strategies import STRATEGIES

    lines = ["[strategy]", '# name = "none"', "#     one of the registered strategies, "
             "with its parameters and their defaults:"]
    for name in sorted(STRATEGIES):
        params = []
        for pname, par in inspect.signature(STRATEGIES[name].__init__).parameters.items():
            if pname == "self" or par.kind in (par.VAR_KEYWORD, par.VAR_POSITIONAL):
                continue
            v = toml_value(par.default) if par.default is not inspect.Parameter.empty else None
            params.append(f"{pname} = {v if v is not None else '...'}")
        lines += _wrap(f"{json.dumps(name)}: {', '.join(params) or 'no parameters'}",
                       "#     ")
    lines.append('# module = "my_strategies.py"')
    lines.append("#     a Python file (relative to this file) or a module that registers more "
                 "strategies")
    return lines


def _output_lines() -> list[str]:
    """The ``[output]`` section: the time series' interval."""
    return ["[output]",
            '# interval = "step"',
            "#     the time series' rows: every step, or one per time (\"1s\", \"2min\") or",
            "#     distance (\"10m\", \"0.5km\"), powers as means over the row; the KPIs are",
            "#     every step's (hatsim run --output-interval overrides it)"]



def scenario_template() -> str:
    """The template's text (TOML; it loads as it is, with the default preset and the
    paper's road)."""
    from hatsim.params import Driver, EnergyOptions, SimOptions
    from hatsim.vehicle import PRESETS, Truck

    head = ["# hatsim scenario: every field, commented out with its default (generated by",
            "# `hatsim scenario --template` from the models). Uncomment what you change;",
            "# units are in the names (SI unless a name says otherwise).", "",
            '# name = "my run"  (default: the file name)', ""]
    truck = model_lines(Truck, "truck")
    truck.insert(1, 'preset = "generic_40t"')
    truck[2:2] = _wrap(f"allowed {' | '.join(json.dumps(n) for n in PRESETS)} (hatsim "
                       "presets); the fields below override the preset's, whose own values "
                       "differ from the defaults shown", "#     ")
    driver = model_lines(Driver, "driver")
    driver.insert(1, "# cruise_speed_kmh = ...  (instead of cruise_speed_mps)")
    parts = [head, truck, [""], _route_lines(), [""], driver, [""], _strategy_lines(), [""],
             model_lines(SimOptions, "options"), [""], model_lines(EnergyOptions, "energy"),
             [""], _output_lines()]
    return "\n".join(line for part in parts for line in part) + "\n"
