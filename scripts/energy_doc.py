"""Regenerate the tables and figures of ``docs/energy.md``.

Runs every strategy with the ``eu-40t-etrailer`` preset on the paper's hill and on VECTO's
Regional Delivery cycle (charge-sustaining), Regional Delivery plug-in at 40 t and at 26.8 t
over one to eight laps, and sizes the battery the paper's constant-engine-power strategy
needs over the hill. The tables are written into the doc between its ``<!-- BEGIN name -->``
/ ``<!-- END name -->`` markers, the figures to ``docs/img/energy_*.png``.

    .venv/bin/python scripts/energy_doc.py [--shared ../shared/data/vecto]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hatsim import Route, paper_profile, preset, simulate
from hatsim.compare import DEFAULT_STRATEGIES, compare
from hatsim.io.vecto import read_vdri
from hatsim.params import Driver
from hatsim.report.figures import _plt, strategies_figure
from hatsim.strategies import ECMS, Kingpin, PaperStrategy, Rules
from hatsim.vehicle import with_overrides

from docblocks import write_blocks  # scripts/docblocks.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "energy.md"
IMG = ROOT / "docs" / "img"
DRIVER = Driver(cruise_speed_mps=80 / 3.6)
PLUG_IN = ("rules", "kingpin", "ecms", "dp")
COLS = [("fuel_l_per_100km", "fuel L/100 km", "{:.2f}"), ("saving_pct", "saving", "{:+.1f} %"),
        ("co2_g_per_tkm", "g CO2/(t km)", "{:.1f}"), ("soc_start", "SOC start", "{:.3f}"),
        ("soc_end", "SOC end", "{:.3f}"), ("soc_correction_g", "correction g", "{:+.0f}"),
        ("em_energy_out_kwh", "motor out kWh", "{:.1f}"),
        ("em_energy_in_kwh", "motor in kWh", "{:.1f}"),
        ("battery_loss_kwh", "battery loss kWh", "{:.2f}"),
        ("peak_em_power_kw", "peak motor kW", "{:.0f}"),
        ("trip_time_vs_conventional_s", "time vs conv. s", "{:+.0f}"),
        ("e_brake_kwh", "brakes kWh", "{:.1f}")]


def table(c, cols=COLS) -> str:
    lines = ["| strategy | " + " | ".join(h for _, h, _ in cols) + " |",
             "| --- | " + " | ".join("---" for _ in cols) + " |"]
    for name, row in c.table.iterrows():
        cells = []
        for key, _, fmt in cols:
            v = row[key]
            cells.append("-" if not np.isfinite(v) else fmt.format(v))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def laps(route: Route, n: int) -> Route:
    """``route`` driven ``n`` times end to end (elevation continued, stops kept)."""
    s, z = route.distance_m, route.elevation_m
    length = s[-1] - s[0]
    rise = z[-1] - z[0]
    parts_s = [s] + [s[1:] + k * length for k in range(1, n)]
    parts_z = [z] + [z[1:] + k * rise for k in range(1, n)]
    parts_v = [route.speed_limit_mps] + [route.speed_limit_mps[1:]] * (n - 1)
    parts_t = [route.stop_s] + [route.stop_s[1:]] * (n - 1)
    return Route(np.concatenate(parts_s), np.concatenate(parts_z),
                 speed_limit_mps=np.concatenate(parts_v), stop_s=np.concatenate(parts_t),
                 name=f"{route.name} x{n}")


def battery_sizing(truck, hill) -> tuple[str, dict]:
    """The battery the paper's strategy needs over the hill, with and without regeneration:
    sized from a run whose battery never binds, then checked by a run at that size."""
    b = truck.battery
    window = b.soc_max - b.soc_min
    rows, found = [], {}
    for regen in (True, False):
        big = with_overrides(truck, {"battery": {"capacity_kwh": 600.0}})
        free = simulate(big, hill, PaperStrategy(regeneration=regen), DRIVER,
                        energy={"mode": "plug_in"})
        df = free.df
        e_drawn = np.cumsum(df["battery_chemical_power_w"].to_numpy() * df["dt_s"].to_numpy())
        need_kwh = float(e_drawn.max()) / 3.6e6
        peak_kw = float(df["battery_power_w"].max()) / 1e3
        by_energy = need_kwh / window
        by_power = peak_kw / b.max_discharge_c
        size = float(np.ceil(max(by_energy, by_power)))
        check = simulate(with_overrides(truck, {"battery": {"capacity_kwh": size}}), hill,
                         PaperStrategy(regeneration=regen), DRIVER, energy={"mode": "plug_in"})
        out_free = free.kpis["em_energy_out_kwh"]
        out_check = check.kpis["em_energy_out_kwh"]
        rows.append(f"| {'yes' if regen else 'no (braking resistor)'} | {need_kwh:.1f} | "
                    f"{peak_kw:.0f} | {by_energy:.0f} | {by_power:.0f} | {size:.0f} | "
                    f"{check.kpis['soc_end']:.3f} | {100 * (out_check / out_free - 1):+.2f} % |")
        found[regen] = size
    head = ("| regeneration stored | energy drawn at the summit kWh | peak battery kW | "
            f"size for the energy (window {window:.2f}) kWh | size for the power "
            f"({b.max_discharge_c:g} C) kWh | size kWh | SOC at the end, that size | "
            "motor energy, that size vs unbounded |\n| --- | --- | --- | --- | --- | --- | --- "
            "| --- |")
    return head + "\n" + "\n".join(rows), found


def plug_in_laps(truck, rd, gross_t: float) -> tuple[str, list]:
    rows, pts = [], []
    for n in (1, 2, 4, 8):
        route = laps(rd, n)
        c = compare(truck, route, ["conventional", *PLUG_IN], DRIVER,
                    energy={"mode": "plug_in"})
        t = c.table
        pts.append((route.length_m / 1000.0, {k: t.loc[k, "saving_pct"] for k in PLUG_IN}))
        rows.append(f"| {gross_t:.1f} | {n} | {route.length_m / 1000:.0f} | "
                    + " | ".join(f"{t.loc[k, 'saving_pct']:+.1f} %" for k in PLUG_IN)
                    + f" | {t.loc['dp', 'soc_end']:.2f} | {t.loc['dp', 'grid_energy_kwh']:.0f} |")
    return "\n".join(rows), pts


def plug_in_causal(trucks, rd) -> str:
    """The causal strategies set for plug-in use (a neutral trailer; assist from a low
    threshold), one and two laps, each truck."""
    variants = (("kingpin(share=1)", Kingpin(share=1.0)),
                ("rules(assist_above=0.2)", Rules(assist_above=0.2)))
    rows = ["| gross t | laps | km | strategy | saving | SOC at the end | motor out kWh |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for truck in trucks:
        for n in (1, 2):
            route = laps(rd, n)
            base = simulate(truck, route, "conventional", DRIVER).kpis["fuel_g"]
            for label, strategy in variants:
                k = simulate(truck, route, strategy, DRIVER, energy={"mode": "plug_in"}).kpis
                rows.append(f"| {truck.mass_kg / 1000:.1f} | {n} | {route.length_m / 1000:.0f} "
                            f"| {label} | {100 * (1 - k['fuel_g'] / base):+.1f} % | "
                            f"{k['soc_end']:.2f} | {k['em_energy_out_kwh']:.1f} |")
    return "\n".join(rows)


def ecms_candidates(truck, rd, counts=(3, 4, 5, 6, 8, 10, 14, 20, 30)) -> str:
    """ECMS's corrected fuel on Regional Delivery against the number of candidates of its
    golden-section search (the default in bold)."""
    default = ECMS().candidates
    fuel = {n: simulate(truck, rd, ECMS(candidates=n), DRIVER).kpis["fuel_corrected_l_per_100km"]
            for n in counts}
    bold = lambda n, text: f"**{text}**" if n == default else text  # noqa: E731
    return ("| candidates | " + " | ".join(bold(n, str(n)) for n in counts) + " |\n| "
            + " | ".join(["---"] * (len(counts) + 1)) + " |\n| corrected fuel | "
            + " | ".join(bold(n, f"{fuel[n]:.3f}") for n in counts) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data" / "vecto")
    args = ap.parse_args()
    truck = preset("eu-40t-etrailer")
    hill = paper_profile()
    rd = read_vdri(args.shared / "cycles" / "Regional_Delivery.vdri")
    blocks = {}

    c_hill = compare(truck, hill, DEFAULT_STRATEGIES, DRIVER)
    blocks["hill"] = table(c_hill) + (f"\n\nDP grid error "
                                      f"{c_hill.table.loc['dp', 'dp_grid_error_pct']:.3f} %.")
    strategies_figure(c_hill.results, IMG / "energy_paper_hill.png",
                      "eu-40t-etrailer on the paper's hill, 80 km/h, charge-sustaining")
    c_rd = compare(truck, rd, DEFAULT_STRATEGIES, DRIVER)
    blocks["rd"] = table(c_rd) + (f"\n\nDP grid error "
                                  f"{c_rd.table.loc['dp', 'dp_grid_error_pct']:.3f} %.")
    strategies_figure(c_rd.results, IMG / "energy_regional_delivery.png",
                      "eu-40t-etrailer on Regional Delivery, charge-sustaining")

    blocks["sizing"], _ = battery_sizing(truck, hill)

    less = truck.mass_kg - 26800.0
    light = with_overrides(truck, {"trailer": {"payload_kg": truck.trailer.payload_kg - less,
                                               "mass_kg": truck.trailer.mass_kg - less}})
    head = ("| gross t | laps | km | " + " | ".join(PLUG_IN) + " | dp SOC at the end | "
            "dp grid kWh |\n| " + " | ".join(["---"] * (len(PLUG_IN) + 5)) + " |")
    rows40, pts40 = plug_in_laps(truck, rd, truck.mass_kg / 1000.0)
    rows27, pts27 = plug_in_laps(light, rd, light.mass_kg / 1000.0)
    blocks["plugin"] = head + "\n" + rows40 + "\n" + rows27
    blocks["plugin_causal"] = plug_in_causal((truck, light), rd)
    blocks["ecms_candidates"] = ecms_candidates(truck, rd)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for pts, ls, label in ((pts40, "-", "40 t"), (pts27, "--", "26.8 t")):
        km = [p[0] for p in pts]
        for name, color in zip(PLUG_IN, ("tab:blue", "tab:red", "tab:orange", "tab:green")):
            ax.plot(km, [p[1][name] for p in pts], ls, marker="o", color=color,
                    label=f"{name}, {label}")
    ax.axhline(40.0, color="gray", lw=0.8, ls=":")
    ax.text(km[-1], 41, "ZF: up to 40 % plug-in", ha="right", fontsize=8, color="gray")
    ax.set_xlabel("trip length between charges [km] (Regional Delivery laps)")
    ax.set_ylabel("fuel saving vs conventional [%]")
    ax.set_title("Plug-in: the saving falls with the distance one charge must cover")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.savefig(IMG / "energy_plugin_laps.png", dpi=110)
    plt.close(fig)
    write_blocks(DOC, blocks)
    print(f"wrote {DOC} and {IMG}/energy_*.png")


if __name__ == "__main__":
    main()
