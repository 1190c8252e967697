"""Figures made from results (never inside the simulation). Matplotlib, Agg backend."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def paper_figure(series, path: Path, title: str = "") -> Path:
    """Fig. 4 of the paper: road profile and trailer-axle electric power against distance.

    Parameters
    ----------
    series : pandas.DataFrame
        ``QuasiStaticResult.series``.
    path : Path
        PNG to write.
    """
    plt = _plt()
    km = series["distance_m"].to_numpy() / 1000.0
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
    ax1.plot(km, series["elevation_m"], color="tab:brown")
    ax1.set_ylabel("elevation [m]")
    ax1b = ax1.twinx()
    ax1b.plot(km, 100 * series["grade"], color="tab:gray", lw=0.8, ls="--")
    ax1b.set_ylabel("grade [%]")
    ax1.set_title(title or "Road profile and electric power from the trailer axle")
    ax2.plot(km, series["em_shaft_power_w"] / 1000.0, label="e-axle motor (shaft)")
    ax2.plot(km, series["em_wheel_power_w"] / 1000.0, lw=0.8, ls="--",
             label="at the trailer wheels (P_e - P_c)")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_xlabel("distance [km]")
    ax2.set_ylabel("power [kW]")
    ax2.legend(loc="best")
    ax2.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _save(plt, fig, axs, path) -> Path:
    """Grid every panel, write the figure to ``path`` (PNG) and close it."""
    for ax in axs:
        ax.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def timeseries_figure(df, path: Path, title: str = "") -> Path:
    """Speed, gear, engine and e-axle power, and elevation against distance of a simulation."""
    plt = _plt()
    km = df["distance_m"].to_numpy() / 1000.0
    fig, axs = plt.subplots(4, 1, sharex=True, figsize=(9, 9), constrained_layout=True)
    axs[0].plot(km, df["speed_mps"] * 3.6, label="speed")
    axs[0].plot(km, df["target_speed_mps"] * 3.6, lw=0.8, ls="--", label="target")
    axs[0].set_ylabel("km/h")
    axs[0].legend(loc="best")
    axs[0].set_title(title)
    axs[1].step(km, df["gear"], where="post")
    axs[1].set_ylabel("gear")
    axs[2].plot(km, df["engine_power_w"] / 1000.0, label="engine")
    axs[2].plot(km, df["em_power_w"] / 1000.0, label="e-axle motor")
    axs[2].plot(km, -df["brake_power_w"] / 1000.0, lw=0.8, label="brakes")
    axs[2].set_ylabel("kW")
    axs[2].legend(loc="best")
    axs[3].plot(km, df["elevation_m"], color="tab:brown")
    axs[3].set_ylabel("elevation [m]")
    axs[3].set_xlabel("distance [km]")
    return _save(plt, fig, axs, path)


def comparison_figure(x_a, ys_a, x_b, ys_b, labels, path: Path, names=("hatsim", "VECTO"),
                      xlabel="distance [km]", title="") -> Path:
    """Side-by-side traces of two runs (e.g. hatsim and VECTO) on shared axes."""
    plt = _plt()
    n = len(labels)
    fig, axs = plt.subplots(n, 1, sharex=True, figsize=(10, 2.4 * n), constrained_layout=True)
    axs = np.atleast_1d(axs)
    for ax, ya, yb, lab in zip(axs, ys_a, ys_b, labels):
        ax.plot(x_b, yb, lw=1.0, label=names[1], color="tab:orange")
        ax.plot(x_a, ya, lw=0.8, label=names[0], color="tab:blue")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axs[0].legend(loc="best")
    axs[0].set_title(title)
    axs[-1].set_xlabel(xlabel)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _binned_mean(km, values, weights, width_km):
    """Means of ``values`` weighted by ``weights`` (the steps' durations: time means of a
    power) over distance bins ``width_km`` wide: (bin centres [km], means)."""
    edges = np.arange(km.min(), km.max() + width_km, width_km)
    if edges.size < 2:
        return km, values
    idx = np.clip(np.digitize(km, edges) - 1, 0, edges.size - 2)
    w = np.bincount(idx, weights, edges.size - 1)
    v = np.bincount(idx, weights * values, edges.size - 1)
    keep = w > 0
    return 0.5 * (edges[:-1] + edges[1:])[keep], v[keep] / w[keep]


def strategies_figure(results, path: Path, title: str = "") -> Path:
    """What each strategy does on one route: speed, e-axle motor power and SOC against
    distance (one line per strategy, the same colour in every panel), over the road's
    elevation. On routes longer than 5 km the motor power is the time mean over 100 m, so
    that the strategies can be told apart.

    Parameters
    ----------
    results : dict
        Strategy name -> :class:`hatsim.sim.result.SimResult` (``Comparison.results``).
    path : Path
        PNG to write.
    """
    plt = _plt()
    fig, axs = plt.subplots(4, 1, sharex=True, figsize=(9, 10), constrained_layout=True,
                            gridspec_kw={"height_ratios": [1, 2, 2, 2]})
    first = next(iter(results.values())).df
    km0 = first["distance_m"].to_numpy() / 1000.0
    axs[0].fill_between(km0, first["elevation_m"], first["elevation_m"].min(),
                        color="tab:brown", alpha=0.3, lw=0)
    axs[0].set_ylabel("elevation [m]")
    axs[0].set_title(title)
    binned = km0[-1] - km0[0] > 5.0
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, res) in enumerate(results.items()):
        df = res.df
        c = colours[i % len(colours)]
        km = df["distance_m"].to_numpy() / 1000.0
        axs[1].plot(km, df["speed_mps"] * 3.6, lw=0.9, color=c, label=name)
        p_kw = df["em_power_w"].to_numpy() / 1000.0
        if binned:
            axs[2].plot(*_binned_mean(km, p_kw, df["dt_s"].to_numpy(), 0.1), lw=0.8,
                        color=c, label=name)
        else:
            axs[2].plot(km, p_kw, lw=0.8, color=c, label=name)
        if res.truck.battery is not None:
            axs[3].plot(km, df["soc"], lw=0.9, color=c, label=name)
    axs[1].set_ylabel("speed [km/h]")
    axs[1].legend(loc="lower right", ncol=3, fontsize=8)
    axs[2].axhline(0.0, color="k", lw=0.5)
    axs[2].set_ylabel("e-axle motor [kW]\n(< 0 regenerating)"
                      + ("\nmean over 100 m" if binned else ""))
    axs[3].set_ylabel("SOC [-]")
    axs[3].set_xlabel("distance [km]")
    if axs[3].lines:
        axs[3].legend(loc="best", ncol=3, fontsize=8)
    return _save(plt, fig, axs, path)


def route_figure(rf, summary: dict, path: Path, title: str = "") -> Path:
    """A route's profile: the file's points and the smoothed elevation a run uses, and its
    grade, against distance.

    Parameters
    ----------
    rf : hatsim.io.routes.RouteFile
    summary : dict
        :func:`hatsim.road.route_summary` of ``rf.route``.
    path : Path
        PNG to write.
    """
    plt = _plt()
    r = rf.route
    km = r.distance_m / 1000.0
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6), constrained_layout=True)
    if rf.smoothing_m or rf.step_m:
        ax1.plot(rf.points_distance_m / 1000.0, rf.points_elevation_m, ".", ms=2,
                 color="tab:gray", alpha=0.6, label="file's points")
    how = (f"smoothed (Gaussian, {rf.smoothing_m:g} m), every {rf.step_m:g} m"
           if rf.smoothing_m and rf.step_m else "as used by a run")
    ax1.plot(km, r.elevation_m, color="tab:brown", label=how)
    ax1.set_ylabel("elevation [m]")
    ax1.legend(loc="best")
    ax1.set_title(title or f"{r.name}: {summary['length_m'] / 1000:.2f} km, climb "
                  f"{summary['climb_m']:.0f} m, descent {summary['descent_m']:.0f} m")
    ax2.step(km, 100 * r.grade, where="post", lw=0.8, color="tab:blue")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_ylabel("grade [%]")
    ax2.set_xlabel("distance [km]")
    return _save(plt, fig, (ax1, ax2), path)


# ---------------------------------------------------------------------------------------------
# A run's figures (``hatsim run``, ``hatsim compare``, ``Result.plot``, the HTML report)

RESULT_FIGURES = {
    "speed": "speed and target speed against distance",
    "elevation": "elevation and grade against distance",
    "power": "engine and e-axle motor power against distance",
    "soc": "battery state of charge against distance",
    "fuel": "cumulative fuel against distance",
    "axle_loads": "normal load on each axle against distance",
}
"""The figures of a run, by name (file ``NAME.png``), with what each shows."""

THIN_POINTS = 2000
"""Longer traces are drawn through the minimum and maximum of each of this many distance
bins: the same picture (peaks kept), drawn in a fraction of the time."""


def _thin(x, y, n: int = THIN_POINTS):
    """``(x, y)`` reduced to the first, minimum, maximum and last point of each of ``n``
    bins of the index (in the order they come), so that a line through them shows every
    peak of the full trace."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size <= 4 * n:
        return x, y
    edges = np.linspace(0, x.size, n + 1).astype(int)
    starts = edges[:-1]
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    # indices of each bin's minimum and maximum: the first position where it is reached
    idx = [starts, edges[1:] - 1]
    for ext in (lo, hi):
        hit = np.flatnonzero(y == np.repeat(ext, np.diff(edges)))
        b = np.searchsorted(edges, hit, side="right") - 1
        first = np.unique(b, return_index=True)[1]
        idx.append(hit[first])
    keep = np.unique(np.concatenate(idx))
    return x[keep], y[keep]


def _figure(rows: int, height: float):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, height), layout="constrained")
    axs = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axs:
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("distance [km]")
    return fig, axs


def _runs(results) -> dict:
    """``{name: Result}`` from one Result or a mapping of them."""
    return dict(results) if isinstance(results, dict) else {results.strategy: results}


def _label(name: str, what: str, many: bool) -> str:
    return f"{name}: {what}" if many else what


def result_figure(results, name: str, title: str = ""):
    """One figure of :data:`RESULT_FIGURES` for one run or several (one line each).

    Parameters
    ----------
    results : Result or dict
        A :class:`hatsim.sim.result.Result`, or run name -> Result (runs side by side, as
        ``hatsim compare`` has them).
    name : str
        A key of :data:`RESULT_FIGURES`.
    title : str
        The figure's title (default: what it shows).

    Returns
    -------
    matplotlib.figure.Figure
        Not attached to pyplot: ``fig.savefig(path)`` writes it, Jupyter shows it.
    """
    from hatsim.errors import HatsimInputError

    if name not in RESULT_FIGURES:
        raise HatsimInputError(f"unknown figure {name!r}; allowed: "
                               f"{', '.join(RESULT_FIGURES)}", field="figure")
    runs = _runs(results)
    many = len(runs) > 1
    colours = [f"C{i}" for i in range(10)]
    first = next(iter(runs.values())).df
    if name == "elevation":
        fig, (ax1, ax2) = _figure(2, 5.5)
        km = first["distance_m"].to_numpy() / 1000.0
        ax1.plot(*_thin(km, first["elevation_m"]), color="tab:brown")
        ax1.set_ylabel("elevation [m]")
        ax2.plot(*_thin(km, 100.0 * first["grade"].to_numpy()), color="tab:gray", lw=0.8)
        ax2.axhline(0.0, color="k", lw=0.5)
        ax2.set_ylabel("grade [%]")
        ax1.set_title(title or RESULT_FIGURES[name])
        return fig
    rows = 3 if name == "axle_loads" else 2 if name == "power" else 1
    fig, axs = _figure(rows, {1: 3.8, 2: 6.0, 3: 7.5}[rows])
    for i, (run, res) in enumerate(runs.items()):
        df = res.df
        c = colours[i % len(colours)]
        km = df["distance_m"].to_numpy() / 1000.0
        if name == "speed":
            axs[0].plot(*_thin(km, df["speed_mps"].to_numpy() * 3.6), color=c, lw=0.9,
                        label=_label(run, "speed", many))
            if i == 0:
                axs[0].plot(*_thin(km, df["target_speed_mps"].to_numpy() * 3.6), color="k",
                            lw=0.7, ls="--", label="target")
            axs[0].set_ylabel("speed [km/h]")
        elif name == "power":
            axs[0].plot(*_thin(km, df["engine_power_w"].to_numpy() / 1000.0), color=c, lw=0.8,
                        label=run if many else "engine")
            axs[1].plot(*_thin(km, df["em_power_w"].to_numpy() / 1000.0), color=c, lw=0.8,
                        label=run if many else "e-axle motor")
            axs[0].set_ylabel("engine [kW]")
            axs[1].set_ylabel("e-axle motor [kW]\n(< 0 regenerating)")
            axs[1].axhline(0.0, color="k", lw=0.5)
        elif name == "soc":
            if res.truck.battery is not None:
                axs[0].plot(*_thin(km, df["soc"].to_numpy()), color=c, lw=0.9, label=run)
            axs[0].set_ylabel("SOC [-]")
        elif name == "fuel":
            fuel_kg = np.cumsum(df["fuel_rate_g_per_s"].to_numpy() * df["dt_s"].to_numpy())
            axs[0].plot(*_thin(km, fuel_kg / 1000.0), color=c, lw=0.9, label=run)
            axs[0].set_ylabel("fuel [kg]")
        else:
            for ax, col, axle in zip(axs, ("n1_n", "n2_n", "n3_n"),
                                     ("tractor front axle", "tractor drive axle",
                                      "trailer axles")):
                ax.plot(*_thin(km, df[col].to_numpy() / 1000.0), color=c, lw=0.8, label=run)
                ax.set_ylabel(f"{axle}\n[kN]")
    axs[0].set_title(title or RESULT_FIGURES[name])
    for ax in axs:
        if ax.lines and (many or name == "speed"):
            ax.legend(loc="best", fontsize=8, ncol=3 if many else 1)
    return fig


def result_figure_names(results) -> list[str]:
    """The figures that a run (or the runs) have: the SOC only when a truck has a battery."""
    runs = _runs(results)
    has_battery = any(r.truck.battery is not None for r in runs.values())
    return [n for n in RESULT_FIGURES if n != "soc" or has_battery]


def png_bytes(fig, dpi: int = 110) -> bytes:
    """The figure as PNG bytes."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
