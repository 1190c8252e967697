"""Write the synthetic mountain pass of examples/: a GPS track with realistic noise (GPX) and
its true profile (CSV).

The road: 4 km of valley at 600 m, a 13 km climb of 4-9 % with hairpins to a 1 km summit at
about 1 500 m, a 12 km descent of 5-8 % and 3 km of valley below; vertical curves rounded
(the grade changes over about 100 m, as road design does). A truck drives it logging one
point a second at 25-70 km/h, so the points are 7-20 m apart.

The GPS error is what a consumer receiver shows under open sky: each coordinate a
first-order Gauss-Markov process (the slow drift of satellite geometry, atmosphere and
multipath) plus white noise. Horizontal: 2.5 m standard deviation, 30 s correlation time,
0.5 m white. Vertical: 4 m, 60 s, 0.7 m white (a receiver's vertical error is about 1.5
times its horizontal one), then rounded to 0.1 m as GPX writers do. Each point carries its
speed limit as a ``<hatsim:speed_limit_kmh>`` extension.

Run from the repository's root (the output is committed; the seed makes it reproducible)::

    .venv/bin/python scripts/make_mountain_pass.py            # writes the files
    .venv/bin/python scripts/make_mountain_pass.py --check    # prints the smoothing table

``--check`` reads the GPX back as a run would, with several smoothing lengths, and prints
the grade's error against the true profile (docs/routes.md quotes the table).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GPX = ROOT / "examples" / "routes" / "mountain_pass.gpx"
CSV = ROOT / "examples" / "routes" / "mountain_pass.csv"
SEED = 12
LAT0, LON0 = 47.05, 11.40          # a made-up pass; the coordinates only place it on the globe
NS = "https://github.com/hatsim/hatsim/gpx/1"

# (length m, grade %, speed limit km/h, hairpins in this stretch)
STRETCHES = [
    (4000, 0.4, 80, 0), (2500, 4.5, 60, 0), (3000, 7.0, 50, 2), (2500, 8.5, 40, 3),
    (3000, 6.0, 50, 2), (2000, 8.0, 40, 2), (1000, 0.5, 60, 0), (3000, -6.5, 50, 2),
    (3000, -8.0, 40, 3), (3000, -5.0, 60, 1), (3000, -7.0, 50, 2), (3000, -0.6, 80, 0),
]


def true_road(step_m: float = 1.0):
    """The true road every ``step_m``: distance, elevation, speed limit, east and north [m]."""
    from scipy.ndimage import gaussian_filter1d

    lengths = np.array([s[0] for s in STRETCHES], float)
    edges = np.concatenate([[0.0], np.cumsum(lengths)])
    s = np.arange(0.0, edges[-1] + step_m / 2, step_m)
    k = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, len(STRETCHES) - 1)
    grade = np.array([st[1] for st in STRETCHES])[k] / 100
    grade = gaussian_filter1d(grade, 50.0 / step_m, mode="nearest")   # vertical curves
    z = 600.0 + np.concatenate([[0.0], np.cumsum(grade[:-1] * step_m)])
    limit = np.array([st[2] for st in STRETCHES], float)[k]
    # heading: gentle bends everywhere, a 180 degree hairpin (about 25 m radius) where listed
    rng = np.random.default_rng(SEED)
    curvature = 0.002 * np.sin(2 * np.pi * s / 1700.0) + 0.0015 * np.sin(2 * np.pi * s / 610.0)
    sign = 1.0
    for (length, _, _, pins), a in zip(STRETCHES, edges[:-1]):
        for c in a + length * (np.arange(pins) + 0.5 + 0.2 * rng.uniform(-1, 1, pins)) / max(pins, 1):
            arc = (s >= c - 40) & (s < c + 40)
            curvature[arc] += sign * np.pi / 80.0
            limit[arc] = np.minimum(limit[arc], 25.0)
            sign = -sign
    heading = np.cumsum(curvature) * step_m
    east = np.concatenate([[0.0], np.cumsum(np.sin(heading[:-1]) * step_m)])
    north = np.concatenate([[0.0], np.cumsum(np.cos(heading[:-1]) * step_m)])
    return s, z, limit, east, north


def gauss_markov(rng, n: int, sigma: float, tau_s: float, dt_s: float = 1.0) -> np.ndarray:
    """A stationary first-order Gauss-Markov process (AR(1)) of standard deviation
    ``sigma`` and correlation time ``tau_s``, sampled every ``dt_s``."""
    from scipy.signal import lfilter

    a = np.exp(-dt_s / tau_s)
    w = rng.normal(0.0, sigma * np.sqrt(1 - a * a), n)
    w[0] = rng.normal(0.0, sigma)
    return lfilter([1.0], [1.0, -a], w)


def to_lat_lon(east, north):
    """Local east/north [m] around (LAT0, LON0) to latitude and longitude on WGS84 [deg]."""
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    az = np.degrees(np.arctan2(east, north))
    dist = np.hypot(east, north)
    lon, lat, _ = geod.fwd(np.full(east.size, LON0), np.full(east.size, LAT0), az, dist)
    return lat, lon


def logged_points(rng):
    """The truck's 1 Hz log: true distance and the noisy position and elevation."""
    s, z, limit, east, north = true_road()
    speed = np.clip(0.85 * limit, 20.0, 70.0) / 3.6
    t = np.concatenate([[0.0], np.cumsum(np.diff(s) / speed[:-1])])
    tk = np.arange(0.0, t[-1], 1.0)
    sk = np.interp(tk, t, s)
    n = sk.size
    ek = np.interp(sk, s, east) + gauss_markov(rng, n, 2.5, 30.0) + rng.normal(0, 0.5, n)
    nk = np.interp(sk, s, north) + gauss_markov(rng, n, 2.5, 30.0) + rng.normal(0, 0.5, n)
    zk = np.interp(sk, s, z) + gauss_markov(rng, n, 4.0, 60.0) + rng.normal(0, 0.7, n)
    lat, lon = to_lat_lon(ek, nk)
    return tk, sk, lat, lon, np.round(zk, 1), np.interp(sk, s, limit)


def write_gpx(path: Path, t, lat, lon, ele, limit) -> None:
    import datetime as dt

    start = dt.datetime(2026, 6, 1, 8, 0, 0, tzinfo=dt.timezone.utc)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<gpx version="1.1" creator="hatsim scripts/make_mountain_pass.py" '
             f'xmlns="http://www.topografix.com/GPX/1/1" xmlns:hatsim="{NS}">',
             "<metadata><name>Synthetic mountain pass (hatsim example)</name></metadata>",
             "<trk><name>mountain pass</name><trkseg>"]
    for ti, la, lo, el, vl in zip(t, lat, lon, ele, limit):
        stamp = (start + dt.timedelta(seconds=float(ti))).strftime("%Y-%m-%dT%H:%M:%SZ")
        lines.append(f'<trkpt lat="{la:.7f}" lon="{lo:.7f}"><ele>{el:.1f}</ele>'
                     f"<time>{stamp}</time><extensions><hatsim:speed_limit_kmh>{vl:.0f}"
                     "</hatsim:speed_limit_kmh></extensions></trkpt>")
    lines += ["</trkseg></trk>", "</gpx>", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


def write_csv(path: Path, step_m: float = 50.0) -> None:
    s, z, limit, _, _ = true_road()
    keep = np.arange(0, s.size, int(step_m))
    if keep[-1] != s.size - 1:
        keep = np.append(keep, s.size - 1)
    # the limit held from each row: the lowest over the row's interval
    from hatsim.road import held_minimum

    vl = held_minimum(s, limit, s[keep])
    rows = ["# The synthetic mountain pass of examples/ without GPS noise (true profile), every "
            f"{step_m:g} m.", "# Written by scripts/make_mountain_pass.py.",
            "distance_km,elevation_m,speed_limit_kmh"]
    rows += [f"{a / 1000:.3f},{b:.2f},{c:.0f}" for a, b, c in zip(s[keep], z[keep], vl)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


def check(smoothings=(0, 10, 20, 50, 100, 200, 300, 500)) -> list[dict]:
    """The grade the GPX gives against the true road's, for several smoothing lengths."""
    from hatsim.errors import HatsimInputError
    from hatsim.io.routes.gpx import read_gpx_route
    from hatsim.road import route_summary, sustained_grade

    s, z, _, _, _ = true_road()
    true = route_summary(__import__("hatsim").Route(s, z))
    rows = []
    for sm in smoothings:
        try:
            r = read_gpx_route(GPX, smoothing_m=float(sm), step_m=10.0).route
        except HatsimInputError as exc:
            rows.append({"smoothing_m": sm, "refused": str(exc).split(": ", 1)[1]})
            continue
        # the true grade over the same 10 m intervals
        zt = np.interp(r.distance_m * (s[-1] / r.distance_m[-1]), s, z)
        gt = np.diff(zt) / np.diff(r.distance_m)
        err = r.grade[:-1] - gt
        up, down = sustained_grade(r.distance_m, r.elevation_m)
        summ = route_summary(r)
        rows.append({"smoothing_m": sm, "grade_rms_error_pct": 100 * float(np.sqrt(np.mean(err**2))),
                     "grade_max_abs_error_pct": 100 * float(np.abs(err).max()),
                     "max_grade_pct": 100 * float(r.grade.max()),
                     "max_grade_500m_pct": 100 * up, "climb_m": summ["climb_m"],
                     "length_m": summ["length_m"]})
    rows.append({"smoothing_m": "true", "max_grade_pct": 100 * true["max_grade"],
                 "max_grade_500m_pct": 100 * true["max_grade_500m"],
                 "climb_m": true["climb_m"], "length_m": true["length_m"]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="print the smoothing table")
    ap.add_argument("--dir", type=Path, default=GPX.parent, help="folder to write into "
                    "(default examples/routes)")
    args = ap.parse_args()
    if args.check:
        for row in check():
            print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v)
                              for k, v in row.items()}))
        return
    rng = np.random.default_rng(SEED)
    t, _, lat, lon, ele, limit = logged_points(rng)
    args.dir.mkdir(parents=True, exist_ok=True)
    gpx, csv = args.dir / GPX.name, args.dir / CSV.name
    write_gpx(gpx, t, lat, lon, ele, limit)
    write_csv(csv)
    print(f"wrote {gpx} ({t.size} points) and {csv}")


if __name__ == "__main__":
    main()
