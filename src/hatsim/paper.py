"""Reproduction of the seed paper (COB 2021): its road, its model and its Fig. 4."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hatsim.errors import HatsimInputError
from hatsim.quasistatic import QuasiStaticResult, run_quasistatic
from hatsim.road import paper_profile, paper_segments
from hatsim.physics.gearshift import engine_characteristics
from hatsim.vehicle import preset

PAPER_PEAK_KW = 280.0
"""Peak trailer-axle power the paper reports on the hill (375 hp)."""


def reproduce(preset_name: str = "cob2021", speed_kmh: float = 80.0, grade_limit: float = 0.03,
              ramp_length_m: float = math.pi * 1000.0,
              flat_lengths_m=(2000.0, 2000.0, 2000.0),
              out_dir: Path | None = None) -> QuasiStaticResult:
    """Run the paper's constant-speed model on its road; optionally write Fig. 4 and the CSV.

    Returns the :class:`~hatsim.quasistatic.QuasiStaticResult`; its KPIs add
    ``paper_peak_kw`` and ``peak_error_pct`` (against the paper's 280 kW).
    """
    if not (math.isfinite(speed_kmh) and 0 < speed_kmh <= 200):
        raise HatsimInputError(f"speed_kmh = {speed_kmh!r} is outside the allowed range "
                               "(0, 200] km/h", field="speed_kmh")
    truck = preset(preset_name)
    route = paper_profile(ramp_length_m=ramp_length_m, flat_lengths_m=tuple(flat_lengths_m),
                          grade_limit=grade_limit)
    res = run_quasistatic(truck, route, speed_kmh / 3.6)
    res.series["stretch"] = paper_segments(route, ramp_length_m, flat_lengths_m)
    res.kpis["paper_peak_kw"] = PAPER_PEAK_KW
    res.kpis["peak_error_pct"] = 100.0 * (res.kpis["peak_em_power_kw"] / PAPER_PEAK_KW - 1.0)
    res.kpis["preset"] = preset_name
    res.kpis["ramp_length_m"] = ramp_length_m
    # the constant-speed model has no component limits (the paper's has none): the ratings,
    # to set the demand against
    fl = np.asarray(truck.engine.full_load, float)
    res.kpis["engine_rated_power_kw"] = engine_characteristics(
        fl[:, 0], fl[:, 1], truck.engine.idle_speed_rpm).max_power_w / 1e3
    res.kpis["em_rated_power_kw"] = truck.eaxle.max_power_w / 1e3
    if out_dir is not None:
        from hatsim.io.export import write_atomically
        from hatsim.report.figures import paper_figure

        write_atomically(Path(out_dir), {
            "paper_fig4.png": lambda p: paper_figure(res.series, p),
            "paper_series.csv": lambda p: res.series.to_csv(p, index=False,
                                                            float_format="%.6g"),
        })
    return res


def over_rating_note(k: dict) -> str | None:
    """What the constant-speed demand asks beyond the preset's ratings, or None."""
    over = [f"{what} {k[key]:.0f} kW of a {k[rated]:.0f} kW rating"
            for what, key, rated in (("the engine", "engine_power_kw", "engine_rated_power_kw"),
                                     ("the e-axle", "peak_em_power_kw", "em_rated_power_kw"))
            if k[key] > k[rated] * 1.001]
    if not over:
        return None
    return ("the paper's constant-speed model has no component limits (as in the paper): this "
            f"road at {k['speed_kmh']:g} km/h asks " + " and ".join(over))


def table(k: dict) -> str:
    """A plain-text table of the reproduction."""
    rows = [
        ("truck mass", f"{k['mass_kg']:.0f}", "kg"),
        ("speed", f"{k['speed_kmh']:.1f}", "km/h"),
        ("steepest grade", f"{100 * k['max_grade']:.2f}", "%"),
        ("hill height", f"{k['hill_height_m']:.1f}", "m"),
        ("engine power (flat road, Eq. 7/14)", f"{k['engine_power_kw']:.1f}", "kW"),
        ("  engine rating (preset)", f"{k['engine_rated_power_kw']:.1f}", "kW"),
        ("peak e-axle power at the wheels (Eq. 13)", f"{k['peak_em_wheel_power_kw']:.1f}", "kW"),
        ("peak e-axle motor power", f"{k['peak_em_power_kw']:.1f}", "kW"),
        ("  paper (Fig. 4)", f"{k['paper_peak_kw']:.0f}", "kW"),
        ("  difference", f"{k['peak_error_pct']:+.2f}", "%"),
        ("  e-axle rating (preset)", f"{k['em_rated_power_kw']:.1f}", "kW"),
        ("lowest e-axle motor power (downhill)", f"{k['min_em_power_kw']:.1f}", "kW"),
        ("peak trailer-axle torque (wheels)", f"{k['peak_trailer_torque_nm']:.0f}", "N m"),
        ("  per wheel", f"{k['peak_trailer_torque_per_wheel_nm']:.0f}", "N m"),
        ("e-axle energy on the hill", f"{k['em_energy_hill_kwh']:.2f}", "kWh"),
        ("e-axle energy on the downhill", f"{k['em_energy_downhill_kwh']:.2f}", "kWh"),
    ]
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"{a:<{w}}  {b:>10}  {c}" for a, b, c in rows)
