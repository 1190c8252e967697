"""Energy-management strategies as plug-ins: a set-up over the whole route in Python, and a
compiled per-step decision.

A strategy is a subclass of :class:`Strategy`:

- ``name``: the name scenarios use (``[strategy] name = ...``); :func:`register` puts the
  class in the registry under it.
- ``__init__(**params)``: its parameters (a scenario's ``[strategy]`` keys); bad values raise
  :class:`hatsim.errors.HatsimInputError`.
- ``setup(ctx) -> StrategyData``: runs once before the loop, may look at the whole route,
  the truck, the driver and the compiled tables (``ctx``, a :class:`SetupContext`), and
  returns the arrays the decision reads: parameters ``sdata``, memory ``mem`` (writable,
  kept from step to step) and a ``plan`` (2-D, e.g. distance and force columns).
- ``decide``: a function compiled with :func:`decision` (the fixed signature
  :data:`hatsim.sim.signatures.DECIDE_SIG`): it sees the step's working values (speed,
  grade, the driver's demand and mode, the e-axle's force range, ...), the components'
  state (gear, engine speed and torque, ...), the truck's parameters and the tables, and
  returns the e-axle's wheel force [N]; the loop holds it within the e-axle's limits. A
  strategy that plans along a speed profile may also set ``step.pace_accel_mps2``: the
  driver's acceleration command is then held to it (never above the driver's own, never
  below the lesser of the driver's and zero), so that the assist relieves the engine
  instead of accelerating the truck faster than planned.
  Because the decision is called through a function pointer of that fixed type, the loop
  is compiled once for every strategy, including ones defined outside hatsim.
  :func:`decision` compiles lazily: the machine code is loaded from numba's cache (or
  compiled) the first time the decision is called or read from its class
  (``Strategy.decide``), not when the module defining it is imported, so importing the
  registry costs no strategy's code and a run loads only its own strategy's.
- ``acts``: False for a strategy whose e-axle never gives force (the loop then does not
  call it).

A strategy in a user's file::

    from hatsim.strategies import Strategy, StrategyData, decision, register

    @decision
    def push_uphill(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
        return sdata[0] if step.grade > 0.01 else 0.0

    @register
    class Uphill(Strategy):
        name = "uphill"
        decide = push_uphill

        def __init__(self, force_n: float = 5000.0):
            self.force_n = float(force_n)

        def setup(self, ctx):
            return StrategyData(sdata=[self.force_n])
"""

from __future__ import annotations

import functools
import inspect
import threading
from dataclasses import dataclass, field

import numpy as np

from hatsim.errors import HatsimInputError


class Decision:
    """A strategy's per-step decision, compiled for :data:`hatsim.sim.signatures.DECIDE_SIG`
    (numba ``njit`` with ``cache=True``) the first time it is needed.

    Read from a class (``Strategy.decide``, as the simulator does) or from an instance, it
    gives the compiled function (a numba dispatcher) itself, never a bound method; called,
    it calls that. :attr:`py_func` is the plain Python function.
    """

    def __init__(self, fn):
        if not callable(fn):
            raise TypeError("decision() takes a function")
        self.py_func = fn
        self._compiled = None
        self._lock = threading.Lock()
        functools.update_wrapper(self, fn)

    @property
    def loaded(self) -> bool:
        """Whether the machine code is loaded (from numba's cache or compiled) already."""
        return self._compiled is not None

    def compiled(self):
        """The numba dispatcher, compiled (or loaded from numba's cache) on the first call."""
        if self._compiled is None:
            with self._lock:
                if self._compiled is None:
                    from numba import njit

                    from hatsim.sim.signatures import DECIDE_SIG

                    self._compiled = njit(DECIDE_SIG, cache=True)(self.py_func)
        return self._compiled

    def __get__(self, obj, objtype=None):
        return self.compiled()

    def __call__(self, *args):
        return self.compiled()(*args)

    def __reduce__(self):
        # by reference, as a function is: the module's name for it is this object
        return self.__qualname__

    def __repr__(self) -> str:
        state = "loaded" if self.loaded else "not loaded yet"
        return f"<decision {self.py_func.__module__}.{self.py_func.__qualname__} ({state})>"


def decision(fn) -> Decision:
    """Make ``fn`` a strategy's per-step decision (signature
    :data:`hatsim.sim.signatures.DECIDE_SIG`): compiled, or loaded from numba's cache, on
    its first use (see :class:`Decision`)."""
    return Decision(fn)


def is_decision(fn) -> bool:
    """True when ``fn`` is a :func:`decision` or a function compiled for
    :data:`hatsim.sim.signatures.DECIDE_SIG` (a decision is not loaded by asking)."""
    if isinstance(fn, Decision):
        return True
    sigs = getattr(fn, "signatures", None)
    if not sigs:
        return False
    from hatsim.sim.signatures import DECIDE_SIG

    return tuple(DECIDE_SIG.args) in [tuple(s) for s in sigs]


@decision
def no_force(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
    """The e-axle gives no force."""
    return 0.0


@dataclass
class StrategyData:
    """What a strategy's set-up hands its compiled decision.

    Attributes
    ----------
    sdata : array of float
        Parameters (read-only by convention).
    mem : array of float
        Memory kept from step to step (the decision may write it).
    plan : 2-D array of float
        A plan over the route (e.g. rows of distance and force).
    """

    sdata: np.ndarray = field(default_factory=lambda: np.zeros(1))
    mem: np.ndarray = field(default_factory=lambda: np.zeros(1))
    plan: np.ndarray = field(default_factory=lambda: np.zeros((1, 1)))

    def arrays(self):
        """(sdata, mem, plan) as C-contiguous float arrays of the loop's types (a fresh copy
        of ``mem``, so a run never changes the set-up's)."""
        sd = np.ascontiguousarray(np.atleast_1d(np.asarray(self.sdata, dtype=float)))
        mem = np.array(np.atleast_1d(np.asarray(self.mem, dtype=float)), order="C")
        plan = np.asarray(self.plan, dtype=float)
        if plan.ndim == 1:
            plan = plan.reshape(1, -1)
        plan = np.ascontiguousarray(plan)
        for name, a in (("sdata", sd), ("mem", mem), ("plan", plan)):
            if a.size == 0:
                raise HatsimInputError(f"strategy set-up returned an empty {name}; give at "
                                       "least one value", field="strategy")
        return sd, mem, plan


@dataclass(frozen=True)
class SetupContext:
    """What a strategy's set-up may look at.

    Attributes
    ----------
    truck : hatsim.vehicle.Truck
    route : hatsim.road.Route
    driver : hatsim.params.Driver
    options : hatsim.params.SimOptions
    params : numpy record
        The loop's parameter record (:data:`hatsim.sim.layout.PARAMS`).
    tables : hatsim.sim.layout.Tables
        The loop's tables, as numpy views (the road's target speed, the envelopes, ...).
    energy : hatsim.params.EnergyOptions
        Charge-sustaining or plug-in, and the grid's figures.
    soc_start, soc_target : float
        The battery's SOC at the start, and where the trip should end (the start SOC when
        charge-sustaining, the window's bottom when plug-in) [-].
    """

    truck: object
    route: object
    driver: object
    options: object
    params: object
    tables: object
    energy: object = None
    soc_start: float = 0.0
    soc_target: float = 0.0


class Strategy:
    """Base of energy-management strategies (see the module docstring)."""

    name = "none"
    acts = True
    decide = no_force
    needs_eaxle = True
    """The strategy drives the e-axle, so the truck must have one that works."""
    blended_braking = True
    """When the driver brakes (or coasts ahead of a lower target), the e-axle regenerates
    first, within the motor's, the battery's and the driven axle's limits; the service brakes
    take the rest (:mod:`hatsim.sim.solve`)."""
    stores_regen = True
    """Regenerated electric energy charges the battery; False: it is dissipated (a braking
    resistor: the paper's braking assist, nothing stored)."""

    def vehicle(self, truck):
        """The truck this strategy runs (the same one; the conventional baseline strips the
        e-axle and the battery)."""
        return truck

    def setup(self, ctx: SetupContext) -> StrategyData:
        return StrategyData()

    def report(self) -> dict:
        """KPIs of the strategy's own, added to a run's (e.g. the DP's grid error)."""
        return {}

    def params(self) -> dict:
        """The strategy's parameters, for reports."""
        return {k: v for k, v in vars(self).items() if not k.startswith("_")}


STRATEGIES: dict[str, type[Strategy]] = {}
"""The registry: name -> strategy class."""


def register(cls: type[Strategy]) -> type[Strategy]:
    """Class decorator: make ``cls`` available under ``cls.name`` to scenarios and
    :func:`strategy_by_name`. A name registered again is replaced (a user may override a
    built-in)."""
    if not (isinstance(cls, type) and issubclass(cls, Strategy)):
        raise TypeError("register() takes a Strategy subclass")
    if not isinstance(cls.name, str) or not cls.name:
        raise TypeError(f"strategy class {cls.__name__} needs a name")
    # the attribute as stored: reading it through the class would load the decision
    if cls.acts and not is_decision(inspect.getattr_static(cls, "decide")):
        raise TypeError(f"strategy {cls.name!r}: decide must be compiled with "
                        "hatsim.strategies.decision")
    STRATEGIES[cls.name] = cls
    return cls


def strategy_by_name(name: str, **params) -> Strategy:
    """The strategy called ``name``, built with ``params`` (its constructor's arguments)."""
    if not isinstance(name, str) or name not in STRATEGIES:
        raise HatsimInputError(f"unknown strategy {name!r}; allowed: "
                               f"{', '.join(sorted(STRATEGIES))}", field="strategy")
    cls = STRATEGIES[name]
    if not params:
        return cls()
    allowed = [p.name for p in inspect.signature(cls).parameters.values()
               if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise HatsimInputError(f"strategy {name!r} has no parameter {unknown[0]!r} (allowed: "
                               f"{', '.join(allowed) or 'none'})", field=unknown[0])
    return cls(**params)
