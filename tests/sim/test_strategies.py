"""Strategies as plug-ins: one defined here, outside hatsim, runs through simulate and through
a scenario file; the planned-force strategy from a scenario; the registry's errors."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from hatsim import HatsimInputError, Route, preset
from hatsim.io.scenario import load_scenario
from hatsim.params import Driver
from hatsim.sim import simulate
from hatsim.sim.components.driver import MODE_DRIVE
from hatsim.strategies import (STRATEGIES, Strategy, StrategyData, decision, register,
                               strategy_by_name)


@decision
def _push_uphill(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
    """Push with sdata[0] N on grades above sdata[1]; count the steps it pushed in mem[0]."""
    if step.grade > sdata[1] and step.mode == MODE_DRIVE:
        mem[0] += 1.0
        return sdata[0]
    return 0.0


@register
class PushUphill(Strategy):
    """A strategy defined in a test file: a constant push on climbs."""

    name = "test_push_uphill"
    decide = _push_uphill

    def __init__(self, force_n: float = 4000.0, min_grade: float = 0.01):
        self.force_n = float(force_n)
        self.min_grade = float(min_grade)

    def setup(self, ctx):
        assert ctx.route.length_m > 0 and ctx.tables.road.distance_m.size == ctx.route.distance_m.size
        return StrategyData(sdata=[self.force_n, self.min_grade], mem=[0.0])


def hill() -> Route:
    s = np.array([0.0, 1000.0, 2500.0, 4000.0])
    return Route.from_grade(s, np.array([0.0, 0.03, 0.0, 0.0]), name="hill")


DRV = Driver(cruise_speed_mps=60 / 3.6)


def test_a_strategy_defined_in_a_test_file_runs_through_simulate():
    truck = preset("generic_40t")
    res = simulate(truck, hill(), PushUphill(force_n=5000.0), DRV)
    df = res.df
    on_hill = (df["grade"] > 0.01) & (df["driver_mode"] == MODE_DRIVE)
    assert on_hill.sum() > 50
    # where it pushed, the e-axle gave the planned force (within its limits)
    assert np.allclose(df.loc[on_hill, "trailer_force_n"], 5000.0)
    assert np.all(df.loc[df["grade"] < 0.005, "trailer_force_n"] == 0.0)
    assert res.kpis["strategy"] == "test_push_uphill"
    assert abs(res.kpis["energy_balance_residual"]) < 1e-9
    # the push saves engine work against the same truck without it
    base = simulate(truck, hill(), "none", DRV)
    assert res.kpis["engine_energy_pos_kwh"] < base.kpis["engine_energy_pos_kwh"]


def test_the_same_strategy_through_a_scenario_file(tmp_path):
    f = tmp_path / "push.toml"
    f.write_text(textwrap.dedent("""
        [truck]
        preset = "generic_40t"
        [route]
        kind = "paper"
        [driver]
        cruise_speed_kmh = 70
        [strategy]
        name = "test_push_uphill"
        force_n = 3000.0
        min_grade = 0.02
    """))
    sc = load_scenario(f)
    assert isinstance(sc.strategy, PushUphill) and sc.strategy.force_n == 3000.0
    res = simulate(sc.truck, sc.route, sc.strategy, sc.driver, sc.options)
    assert res.df["trailer_force_n"].max() == pytest.approx(3000.0)


def test_a_scenario_loads_strategies_from_a_user_file(tmp_path):
    (tmp_path / "mine.py").write_text(textwrap.dedent("""
        from hatsim.strategies import Strategy, StrategyData, decision, register

        @decision
        def brake_assist(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
            return -sdata[0] if step.grade < -0.01 else 0.0

        @register
        class DownhillBrake(Strategy):
            name = "test_user_file_downhill"
            decide = brake_assist
            blended_braking = False

            def setup(self, ctx):
                return StrategyData(sdata=[2000.0])
    """))
    f = tmp_path / "s.toml"
    f.write_text('[route]\nkind = "paper"\n[strategy]\nname = "test_user_file_downhill"\n'
                 'module = "mine.py"\n')
    sc = load_scenario(f)
    res = simulate(sc.truck, sc.route, sc.strategy, sc.driver, sc.options)
    assert res.df["trailer_force_n"].min() == pytest.approx(-2000.0)
    assert res.df["em_power_w"].min() < 0


def test_planned_force_from_a_scenario_csv(tmp_path):
    (tmp_path / "plan.csv").write_text("distance_m,force_n\n0,0\n4000,0\n4001,2500\n20000,2500\n")
    f = tmp_path / "plan.toml"
    f.write_text('[route]\nkind = "paper"\n[strategy]\nname = "plan"\npath = "plan.csv"\n')
    sc = load_scenario(f)
    res = simulate(sc.truck, sc.route, sc.strategy, sc.driver, sc.options)
    df = res.df
    late = (df["distance_m"] > 4500) & (df["driver_mode"] == MODE_DRIVE)
    assert np.allclose(df.loc[late, "trailer_force_n"], 2500.0)
    assert np.all(df.loc[df["distance_m"] < 3900, "trailer_force_n"] == 0.0)


@pytest.mark.parametrize("text, match", [
    ("distance_m,force\n0,1\n1,2\n", "missing column"),
    ("distance_m,force_n\n0,1\n1,x\n", "row 3, column force_n"),
    ("distance_m,force_n\n0,1\n0,2\n", "strictly increasing"),
])
def test_bad_plan_files_name_the_problem(tmp_path, text, match):
    (tmp_path / "plan.csv").write_text(text)
    f = tmp_path / "plan.toml"
    f.write_text('[strategy]\nname = "plan"\npath = "plan.csv"\n')
    with pytest.raises(HatsimInputError, match=match):
        load_scenario(f)


def test_registry_errors():
    with pytest.raises(HatsimInputError, match="unknown strategy 'nope'"):
        strategy_by_name("nope")
    with pytest.raises(HatsimInputError, match="has no parameter 'speed'"):
        strategy_by_name("test_push_uphill", speed=3)
    with pytest.raises(TypeError, match="decide must be compiled"):
        @register
        class Bad(Strategy):
            name = "test_bad"
            decide = staticmethod(lambda *a: 0.0)
    assert "test_bad" not in STRATEGIES
    assert {"none", "paper", "plan"} <= set(STRATEGIES)


def _fresh(code: str) -> str:
    """What a fresh interpreter prints after ``code``."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, timeout=900, check=True)
    return p.stdout.strip().splitlines()[-1]


def test_importing_the_registry_loads_no_compiled_decision():
    # a VECTO run uses `none` only: importing the registry must not load every strategy's
    # machine code from numba's cache (it lists names and classes all the same)
    import json

    out = json.loads(_fresh("""
        import inspect, json
        from hatsim.strategies import STRATEGIES
        from hatsim.strategies.base import Decision
        print(json.dumps({n: [type(inspect.getattr_static(c, "decide")).__name__,
                              inspect.getattr_static(c, "decide").loaded]
                          for n, c in STRATEGIES.items()}))
    """))
    assert {"none", "conventional", "paper", "plan", "rules", "kingpin", "ecms",
            "dp"} <= set(out)
    assert all(kind == "Decision" and not loaded for kind, loaded in out.values()), out


def test_a_run_loads_its_own_strategy_s_decision_only():
    import json

    out = json.loads(_fresh("""
        import inspect, json
        import numpy as np
        from hatsim import Route, preset, simulate
        from hatsim.strategies import STRATEGIES
        route = Route.from_grade(np.array([0.0, 500.0, 1000.0]), np.array([0.0, 0.02, 0.0]))
        loaded = {}
        for name in ("none", "paper"):
            simulate(preset("eu-40t-etrailer"), route, name, {"cruise_speed_mps": 15.0})
            loaded[name] = sorted(n for n, c in STRATEGIES.items()
                                  if inspect.getattr_static(c, "decide").loaded)
        print(json.dumps(loaded))
    """))
    # `none` gives no force; the loop still takes the base class's no-force decision
    assert out["none"] == ["conventional", "none"]
    assert out["paper"] == ["conventional", "none", "paper"]


def test_a_decision_compiles_on_first_use_and_reads_as_the_compiled_function():
    import pickle

    from hatsim.sim.signatures import DECIDE_SIG
    from hatsim.strategies import is_decision
    from hatsim.strategies.base import Decision

    def _half(step, state, params, fbuf, ibuf, index, sdata, mem, plan):
        return 0.5 * sdata[0]

    d = decision(_half)
    assert isinstance(d, Decision) and not d.loaded and d.__name__ == "_half"
    assert is_decision(d) and not d.loaded          # asking does not load it

    @register
    class Half(Strategy):
        name = "test_half"
        decide = d

    assert not d.loaded                              # nor does registering
    f = Half.decide
    assert d.loaded and tuple(DECIDE_SIG.args) in [tuple(s) for s in f.signatures]
    assert Half().decide is f                        # not bound as a method
    assert is_decision(f)
    # pickled by reference, as functions are (a strategy class travels to a sweep's workers)
    assert pickle.loads(pickle.dumps(_push_uphill)) is _push_uphill
    STRATEGIES.pop("test_half")
