"""Strategies side by side: the same truck on the same route, one row each, every saving
against the conventional truck.

The conventional baseline is the same tractor and trailer without e-axle and battery (their
masses removed, :class:`hatsim.strategies.Conventional`). Charge-sustaining, each hybrid's
fuel is taken after its battery's balance is settled (:func:`hatsim.kpis.soc_correction`);
plug-in, its fuel as burnt, with the grid energy that recharges the battery, its cost and CO2
beside it. A strategy may not save fuel by arriving later: each row gives its trip time
against the conventional one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from hatsim.errors import HatsimInputError
from hatsim.kpis import DIESEL, FuelSpec
from hatsim.params import Driver, EnergyOptions, SimOptions, check_energy_mode
from hatsim.road import Route
from hatsim.strategies import Strategy, strategy_by_name
from hatsim.vehicle import Truck

DEFAULT_STRATEGIES = ("conventional", "paper", "rules", "kingpin", "ecms", "dp")
BASELINE = "conventional"

COLUMNS = ("fuel_l_per_100km", "fuel_g_per_km", "co2_g_per_km", "co2_kg", "co2_g_per_tkm",
           "saving_pct", "fuel_raw_l_per_100km", "soc_start", "soc_end", "soc_balanced",
           "soc_correction_g", "em_energy_out_kwh", "em_energy_in_kwh",
           "battery_throughput_kwh", "battery_loss_kwh", "peak_em_power_kw",
           "peak_em_torque_nm", "trip_time_s", "trip_time_vs_conventional_s", "e_brake_kwh",
           "grid_energy_kwh", "grid_cost", "grid_co2_kg", "dp_grid_error_pct", "completed")
"""The columns of :attr:`Comparison.table`, in order (the issue's list and their
companions)."""


@dataclass
class Comparison:
    """The runs (``results``, by strategy name) and their table (``table``, a row each)."""

    results: dict
    table: pd.DataFrame
    energy: EnergyOptions

    def to_dict(self) -> dict:
        """One object per strategy name (NaN as None)."""
        out = {}
        for name, row in self.table.iterrows():
            out[name] = {k: (None if isinstance(v, float) and not np.isfinite(v) else
                             (bool(v) if isinstance(v, (bool, np.bool_)) else
                              (float(v) if isinstance(v, (np.floating, float, np.integer))
                               and not isinstance(v, bool) else v)))
                         for k, v in row.items()}
        return out


def _row(res, energy: EnergyOptions) -> dict:
    return comparison_row(res.kpis, res.truck, energy)


def comparison_row(k: dict, truck: Truck, energy: EnergyOptions) -> dict:
    """One run's figures as :func:`compare` tabulates them, from its KPIs ``k`` and the
    ``truck`` that ran: the fuel after the SOC correction (charge-sustaining) or as burnt
    (plug-in), without ``saving_pct`` and ``trip_time_vs_conventional_s``, which need the
    baseline."""
    plug_in = energy.mode == "plug_in"
    has_batt = truck.battery is not None
    corrected = (not plug_in) and ("fuel_corrected_g" in k)
    pick = (lambda name: k[f"fuel_corrected_{name[5:]}"]) if corrected else (lambda n: k[n])
    co2 = (lambda name: k[f"{name}_corrected"]) if corrected else (lambda n: k[n])
    nan = float("nan")
    row = {
        "fuel_l_per_100km": pick("fuel_l_per_100km"),
        "fuel_g_per_km": pick("fuel_g_per_km"),
        "co2_g_per_km": co2("co2_g_per_km"),
        "co2_kg": co2("co2_kg"),
        "co2_g_per_tkm": co2("co2_g_per_tkm") if "co2_g_per_tkm" in k else nan,
        "fuel_raw_l_per_100km": k["fuel_l_per_100km"],
        "soc_start": k.get("soc_start", nan) if has_batt else nan,
        "soc_end": k.get("soc_end", nan) if has_batt else nan,
        "soc_correction_g": k.get("soc_correction_g", 0.0),
        "em_energy_out_kwh": k.get("em_energy_out_kwh", 0.0),
        "em_energy_in_kwh": k.get("em_energy_in_kwh", 0.0),
        "battery_throughput_kwh": k.get("battery_throughput_kwh", 0.0),
        "battery_loss_kwh": k.get("battery_loss_kwh", 0.0),
        "peak_em_power_kw": max(k.get("peak_em_power_kw", 0.0), 0.0),
        "peak_em_torque_nm": max(k.get("peak_em_torque_nm", 0.0), 0.0),
        "trip_time_s": k["trip_time_s"],
        "e_brake_kwh": k["brake_energy_kwh"],
        "grid_energy_kwh": k.get("grid_energy_kwh", 0.0) if plug_in else 0.0,
        "grid_cost": k.get("grid_cost", 0.0) if plug_in else 0.0,
        "grid_co2_kg": k.get("grid_co2_kg", 0.0) if plug_in else 0.0,
        "dp_grid_error_pct": k.get("dp_grid_error_pct", nan) if k.get("dp_grid_error_pct")
        is not None else nan,
        "completed": bool(k["completed"]),
    }
    if has_batt and not plug_in:
        row["soc_balanced"] = bool(abs(row["soc_end"] - row["soc_start"])
                                   <= energy.soc_tolerance + 1e-12)
    elif has_batt:
        row["soc_balanced"] = True
    else:
        row["soc_balanced"] = True
    return row


def _strategy(spec) -> Strategy:
    if isinstance(spec, Strategy):
        return spec
    if isinstance(spec, str):
        return strategy_by_name(spec)
    raise HatsimInputError(f"strategies must be names or Strategy objects, not {spec!r}",
                           field="strategies")


def _strategy_list(strategies) -> list:
    """The strategies to run: a sequence of names or Strategy objects, one Strategy, or one
    string of comma-separated names (as the CLI's --strategies takes them)."""
    if isinstance(strategies, str):
        names = [n.strip() for n in strategies.split(",") if n.strip()]
        if not names:
            raise HatsimInputError(f"strategies = {strategies!r}: give at least one strategy "
                                   "name (a list, or comma-separated names)", field="strategies")
        return names
    if isinstance(strategies, Strategy):
        return [strategies]
    try:
        return list(strategies)
    except TypeError:
        raise HatsimInputError(f"strategies = {strategies!r}: allowed a list of names or "
                               "Strategy objects, or comma-separated names",
                               field="strategies") from None


def compare(truck: Truck, route: Route, strategies=DEFAULT_STRATEGIES,
            driver: Driver | dict | None = None, options: SimOptions | dict | None = None, *,
            energy: EnergyOptions | dict | None = None, fuel: FuelSpec = DIESEL) -> Comparison:
    """Run every strategy on the same truck and route and tabulate them.

    Parameters
    ----------
    truck : Truck
        The hybrid (an e-axle and, for the honest figures, a battery); the conventional
        baseline strips them.
    route : Route
    strategies : sequence of str or Strategy, or str
        Names (``hatsim.strategies.STRATEGIES``) or built strategies, or one string of
        comma-separated names (``"rules"``, ``"paper,rules"``); the conventional baseline is
        added first when it is missing.
    driver, options, energy, fuel
        As for :func:`hatsim.simulate`.

    Returns
    -------
    Comparison
        ``table``: a row per strategy (:data:`COLUMNS`); ``saving_pct`` is the fuel saving
        against ``conventional`` (after the SOC correction, charge-sustaining), and
        ``trip_time_vs_conventional_s`` the trip time beyond the conventional one.
    """
    from hatsim.sim.run import _validated, simulate

    energy = _validated(EnergyOptions, energy, "energy")
    if isinstance(truck, Truck):          # simulate names anything else
        check_energy_mode(truck, energy)
    built = [_strategy(s) for s in _strategy_list(strategies)]
    names = [s.name for s in built]
    if len(set(names)) != len(names):
        raise HatsimInputError(f"strategies named twice: {names}", field="strategies")
    if BASELINE not in names:
        built.insert(0, strategy_by_name(BASELINE))
        names.insert(0, BASELINE)
    results = {}
    for name, strat in zip(names, built):
        results[name] = simulate(truck, route, strat, driver, options, fuel=fuel,
                                 energy=energy)
    rows = {name: _row(res, energy) for name, res in results.items()}
    base = rows[BASELINE]
    for name, row in rows.items():
        row["saving_pct"] = 100.0 * (1.0 - row["fuel_g_per_km"] / base["fuel_g_per_km"])
        row["trip_time_vs_conventional_s"] = row["trip_time_s"] - base["trip_time_s"]
    table = pd.DataFrame.from_dict(rows, orient="index")[list(COLUMNS)]
    table.index.name = "strategy"
    return Comparison(results=results, table=table, energy=energy)


def text_table(c: Comparison) -> str:
    """The comparison as a plain-text table (the figures a reader asks for first)."""
    cols = [("fuel_l_per_100km", "L/100km", "{:.2f}"), ("saving_pct", "saving %", "{:+.1f}"),
            ("co2_g_per_km", "CO2 g/km", "{:.0f}"), ("soc_start", "SOC start", "{:.3f}"),
            ("soc_end", "SOC end", "{:.3f}"), ("soc_correction_g", "corr. g", "{:+.0f}"),
            ("em_energy_out_kwh", "EM out kWh", "{:.1f}"),
            ("em_energy_in_kwh", "EM in kWh", "{:.1f}"),
            ("peak_em_power_kw", "EM peak kW", "{:.0f}"),
            ("trip_time_vs_conventional_s", "time +s", "{:+.0f}"),
            ("e_brake_kwh", "brakes kWh", "{:.1f}")]
    if c.energy.mode == "plug_in":
        cols += [("grid_energy_kwh", "grid kWh", "{:.1f}"), ("grid_co2_kg", "grid CO2 kg",
                                                            "{:.1f}")]
    head = ["strategy"] + [h for _, h, _ in cols]
    lines = [head]
    for name, row in c.table.iterrows():
        cells = [name]
        for key, _, fmt in cols:
            v = row[key]
            cells.append("-" if v is None or (isinstance(v, float) and not np.isfinite(v))
                         else fmt.format(v))
        lines.append(cells)
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    return "\n".join("  ".join(cell.rjust(w) if i else cell.ljust(w)
                               for i, (cell, w) in enumerate(zip(r, widths))) for r in lines)
