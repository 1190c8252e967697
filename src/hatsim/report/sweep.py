"""Figures of a sweep's table (:func:`hatsim.sweeps.sweep`): the fuel saving against the
battery's size and the motor's power, and the Pareto front of saving against added mass."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hatsim.report.figures import _plt, _save


def pareto_front(added_mass_kg, saving_pct) -> np.ndarray:
    """Indices of the points no other point beats: none has as little added mass or less and
    as much saving or more, with one of the two strictly better. Sorted by mass.

    Parameters
    ----------
    added_mass_kg : array_like
        Mass each design adds (e-axle and battery) [kg].
    saving_pct : array_like
        Its fuel saving against the conventional truck [%].
    """
    m = np.asarray(added_mass_kg, float)
    s = np.asarray(saving_pct, float)
    order = np.lexsort((-s, m))          # by mass, then by saving, best first
    front, best = [], -np.inf
    for i in order:
        if s[i] > best:
            front.append(i)
            best = s[i]
    return np.asarray(front, dtype=int)


def sweep_figures(df: pd.DataFrame, out_dir: Path, title: str = "") -> list[Path]:
    """Write ``saving_vs_battery_motor.png`` and ``pareto_saving_mass.png`` into
    ``out_dir`` from the rows whose status is ``ok``; return the files written."""
    plt = _plt()
    ok = df[df.get("status", pd.Series(dtype=str)) == "ok"] if "status" in df else df
    if "saving_pct" not in ok or ok["saving_pct"].notna().sum() == 0:
        return []
    ok = ok[ok["saving_pct"].notna()]
    out_dir = Path(out_dir)
    written = []

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    sc = a1.scatter(ok["battery_kwh"], ok["saving_pct"], c=ok["motor_continuous_kw"],
                    cmap="viridis", s=18)
    fig.colorbar(sc, ax=a1, label="motor continuous power [kW]")
    a1.set_xlabel("battery capacity [kWh]")
    a1.set_ylabel("fuel saving vs conventional [%]")
    sc = a2.scatter(ok["motor_continuous_kw"], ok["saving_pct"], c=ok["battery_kwh"],
                    cmap="plasma", s=18)
    fig.colorbar(sc, ax=a2, label="battery capacity [kWh]")
    a2.set_xlabel("motor continuous power [kW]")
    a2.set_ylabel("fuel saving vs conventional [%]")
    for a in (a1, a2):
        a.axhline(0.0, color="0.5", lw=0.8)
    fig.suptitle(title or "Fuel saving against battery size and motor power")
    written.append(_save(plt, fig, (a1, a2), out_dir / "saving_vs_battery_motor.png"))

    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.scatter(ok["added_mass_kg"], ok["saving_pct"], s=14, color="0.6", label="points")
    idx = pareto_front(ok["added_mass_kg"], ok["saving_pct"])
    front = ok.iloc[idx]
    ax.step(front["added_mass_kg"], front["saving_pct"], where="post", color="tab:red")
    ax.scatter(front["added_mass_kg"], front["saving_pct"], color="tab:red", s=24,
               label="Pareto front")
    ax.set_xlabel("added mass: e-axle + battery [kg]")
    ax.set_ylabel("fuel saving vs conventional [%]")
    ax.legend()
    ax.set_title(title or "Fuel saving against added mass")
    written.append(_save(plt, fig, (ax,), out_dir / "pareto_saving_mass.png"))
    return written
