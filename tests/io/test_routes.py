"""Route files (CSV, GPX, .vdri) as a run reads them, the profile functions of road.py, and
every bad-route class with its message, from small files the tests write."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hatsim.cli import main
from hatsim.errors import HatsimInputError
from hatsim.io.routes import read_route, read_route_file
from hatsim.io.routes.csvroute import read_csv_route
from hatsim.io.routes.gpx import GPX_SMOOTHING_M, GPX_STEP_M, read_gpx_route
from hatsim.road import (Route, held_minimum, resample_profile, route_summary,
                         smooth_elevation, sustained_grade, uniform_grid)

GPX_HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n<gpx version="1.1" creator="test" '
            'xmlns="http://www.topografix.com/GPX/1/1" xmlns:h="urn:test">\n<trk><trkseg>\n')
GPX_TAIL = "</trkseg></trk></gpx>\n"


def gpx_text(points) -> str:
    """GPX text of (lat, lon, ele or None, speed limit or None) points."""
    rows = []
    for lat, lon, ele, vl in points:
        e = "" if ele is None else f"<ele>{ele}</ele>"
        x = "" if vl is None else (f"<extensions><h:speed_limit_kmh>{vl}</h:speed_limit_kmh>"
                                   "</extensions>")
        rows.append(f'<trkpt lat="{lat}" lon="{lon}">{e}{x}</trkpt>')
    return GPX_HEAD + "\n".join(rows) + "\n" + GPX_TAIL


def north_track(n=201, spacing_m=10.0, grade=0.04, lat0=45.0):
    """Points due north every ``spacing_m`` (by pyproj), elevation rising at ``grade``."""
    from pyproj import Geod

    lon, lat, _ = Geod(ellps="WGS84").fwd(np.full(n, 7.0), np.full(n, lat0), np.zeros(n),
                                          spacing_m * np.arange(n))
    return lat, lon, 500.0 + grade * spacing_m * np.arange(n)


def write(tmp_path, name, text):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


# --- profile functions --------------------------------------------------------------------

def test_uniform_grid_keeps_the_end_and_the_stops():
    g = uniform_grid([0.0, 95.0], 10.0, keep_m=[33.0])
    assert g[0] == 0 and g[-1] == 95 and 33.0 in g and np.all(np.diff(g) > 0)
    assert np.allclose(np.diff(g[g < 90])[:3], 10.0) and 90.0 not in g and 80.0 in g
    assert uniform_grid([0.0, 100.000001], 10.0)[-2:].tolist() == [90.0, 100.000001]


def test_held_minimum_keeps_a_short_low_limit():
    s = np.array([0.0, 10.0, 12.0, 30.0])
    v = np.array([20.0, 5.0, 20.0, 25.0])           # 5 m/s only from 10 to 12 m
    assert held_minimum(s, v, [0.0, 20.0, 30.0]).tolist() == [5.0, 20.0, 25.0]


def test_smoothing_keeps_a_straight_grade_and_removes_noise():
    step = 10.0
    s = np.arange(0, 5000 + step, step)
    z = 0.05 * s
    rng = np.random.default_rng(1)
    noisy = z + rng.normal(0, 2.0, s.size)
    zs = smooth_elevation(noisy, step, 100.0)
    inner = (s > 500) & (s < 4500)
    g_raw = np.diff(noisy) / step
    g = np.diff(zs) / step
    assert np.std(g_raw[inner[:-1]] - 0.05) > 0.2          # 2 m over 10 m: +-28 % "grades"
    assert np.std(g[inner[:-1]] - 0.05) < 0.005
    assert np.allclose(smooth_elevation(z, step, 100.0)[inner], z[inner], atol=1e-9)
    assert np.array_equal(smooth_elevation(noisy, step, 0.0), noisy)


def test_sustained_grade_is_exact_on_a_ramp():
    s = np.array([0.0, 1000.0, 1300.0, 3000.0])
    z = np.array([0.0, 0.0, 24.0, 24.0])            # 300 m at 8 %
    up, down = sustained_grade(s, z, 500.0)
    assert up == pytest.approx(24.0 / 500.0) and down == 0.0
    assert np.isnan(sustained_grade([0.0, 100.0], [0.0, 1.0], 500.0)[0])


def test_route_summary_climb_descent_histogram():
    r = Route([0.0, 1000.0, 2000.0, 3000.0], [100.0, 150.0, 150.0, 120.0])
    k = route_summary(r)
    assert k["length_m"] == 3000 and k["climb_m"] == 50 and k["descent_m"] == 30
    assert k["max_grade_500m"] == pytest.approx(0.05)
    assert k["min_grade_500m"] == pytest.approx(-0.03)
    hist = {(b["from_pct"], b["to_pct"]): b["length_m"] for b in k["grade_histogram"]}
    assert hist[(4.0, 6.0)] == 1000 and hist[(-0.5, 0.5)] == 1000 and hist[(-4.0, -2.0)] == 1000
    assert sum(b["share"] for b in k["grade_histogram"]) == pytest.approx(1.0)
    flat_up = route_summary(Route([0.0, 10.0], [0.0, 1.0]))
    assert str(flat_up["descent_m"]) == "0.0"                 # not -0.0 in the table


def test_resample_profile_keeps_stops_and_checks_its_options():
    s, z, vl, st = resample_profile([0.0, 55.0, 100.0], [0.0, 1.0, 2.0], stop_s=[0, 30, 0],
                                    step_m=20.0)
    assert 55.0 in s and st[s == 55.0][0] == 30 and st.sum() == 30
    with pytest.raises(HatsimInputError, match=r"step_m = 0 is outside the allowed range "
                                               r"\(0, 1000\] m"):
        resample_profile([0.0, 10.0], [0.0, 0.0], step_m=0)
    with pytest.raises(HatsimInputError, match=r"smoothing_m = -1 is outside .*\[0, 5000\]"):
        resample_profile([0.0, 10.0], [0.0, 0.0], smoothing_m=-1)


# --- CSV ----------------------------------------------------------------------------------

def test_csv_distance_elevation_limit_stop(tmp_path):
    p = write(tmp_path, "r.csv", "# a comment\ndistance_km,elevation_m,speed_limit_kmh,stop_s\n"
              "0,100,50,0\n0.5,110,50,20\n1.0,105,72,0\n")
    c = read_csv_route(p)
    r = c.route
    assert r.distance_m.tolist() == [0, 500, 1000] and r.elevation_m.tolist() == [100, 110, 105]
    assert r.speed_limit_mps == pytest.approx([50 / 3.6, 50 / 3.6, 20.0])
    assert r.stop_s.tolist() == [0, 20, 0] and r.name == "r"
    assert r.grade[0] == pytest.approx(0.02)


def test_csv_optional_columns_may_be_absent_and_units_in_brackets(tmp_path):
    p = write(tmp_path, "r.csv", "Distance [mi], Elevation (ft)\n0, 1000\n1, 1100\n")
    r = read_route(p)
    assert r.distance_m[-1] == pytest.approx(1609.344)
    assert r.elevation_m[-1] == pytest.approx(1100 * 0.3048)
    assert np.all(np.isinf(r.speed_limit_mps)) and np.all(r.stop_s == 0)


def test_csv_grade_integrated_as_vecto(tmp_path):
    p = write(tmp_path, "r.csv", "distance_m,grade_pct\n0,2\n100,-1\n300,0\n")
    r = read_route(p)
    assert r.elevation_m.tolist() == pytest.approx([0.0, 2.0, 0.0])


def test_csv_units_from_the_scenario_and_conflicts(tmp_path):
    p = write(tmp_path, "r.csv", "distance,elevation\n0,10\n2,20\n")
    r = read_route(p, units={"distance": "km", "elevation": "m"})
    assert r.distance_m[-1] == 2000
    with pytest.raises(HatsimInputError, match=r"line 1, column 'distance': no unit for the "
                                               r"distance; name it in the header"):
        read_route(p)
    q = write(tmp_path, "q.csv", "distance_km,elevation_m\n0,10\n2,20\n")
    with pytest.raises(HatsimInputError, match="header's unit 'km' differs from "
                                               "route.units.distance = 'm'"):
        read_route(q, units={"distance": "m"})


def test_csv_latitude_longitude_geodesic(tmp_path):
    lat, lon, ele = north_track(n=11, spacing_m=100.0, grade=0.03)
    rows = "\n".join(f"{a:.9f},{b:.9f},{e:.3f}" for a, b, e in zip(lat, lon, ele))
    r = read_route(write(tmp_path, "r.csv", "lat,lon,elevation_m\n" + rows + "\n"))
    assert r.distance_m[-1] == pytest.approx(1000.0, abs=1e-3)
    assert r.grade[:-1] == pytest.approx(0.03, abs=1e-5)


def test_csv_resampled_and_smoothed_when_asked(tmp_path):
    s = np.arange(0, 2001, 50.0)
    rows = "\n".join(f"{a:g},{0.02 * a:g}" for a in s)
    p = write(tmp_path, "r.csv", "distance_m,elevation_m\n" + rows + "\n")
    r = read_route(p, step_m=10.0, smoothing_m=30.0)
    assert np.allclose(np.diff(r.distance_m), 10.0) and r.distance_m[-1] == 2000
    assert r.grade[50:150] == pytest.approx(0.02)


CSV_BAD = [
    # (file text or bytes, message)
    ("distance_m,elevation_m\n0,1\n10,2\n10,3\n", r"r.csv: line 4, column distance_m: 10 does "
     r"not increase \(previous row 10\)"),
    ("distance_m,elevation_m\n0,1\n10,nan\n20,3\n", r"r.csv: line 3, column elevation_m: 'nan' "
     "is not a finite number"),
    ("distance_m,elevation_m\n0,1\n10,\n20,3\n", r"r.csv: line 3, column elevation_m: '' is "
     "not a finite number"),
    ("distance_m,elevation_m\n0,1\n10\n20,3\n", r"r.csv: line 3: 1 columns, expected at least "
     "2"),
    ("distance_m,elevation_m\n0,1\n10,x\n", r"line 3, column elevation_m: 'x' is not a finite"),
    ("distance_m,grade_pct\n0,1\n10,35\n20,0\n", r"r.csv: line 3, column grade_pct: 35 pct is "
     r"outside the allowed range \[-30, 30\] pct"),
    ("distance_m,elevation_m\n0,0\n10,0\n20,5\n", r"r.csv: line 3: the grade from 10 m to 20 m "
     r"is 50.0 %, outside the allowed range \[-30, 30\] %"),
    ("", "r.csv: empty file"),
    ("   \n\n# only a comment\n", "r.csv: empty file"),
    (b"PK\x03\x04\x00\x00binary", "r.csv: not a text file: byte 5 is a NUL"),
    ("0,100\n10,101\n", r"r.csv: line 1: the header line '0,100' is all numbers"),
    ("distance_m,elevation_m,speed_limt_kmh\n0,1,5\n10,1,5\n", r"line 1, column 3: "
     r"'speed_limt_kmh' is not a route column"),
    ("distance_m;elevation_m\n0;1\n", "separated by semicolons"),
    ("distance_m,elevation_m\n0,1\n10,1,5\n", r"line 3: 3 values for the header's 2 columns"),
    ("distance_m,elevation_m,speed_limit_kmh\n0,1,500\n10,1,50\n", r"line 2, column "
     r"speed_limit_kmh: 500 kmh is outside the allowed range \[1, 150\] km/h"),
    ("distance_m,elevation_m,stop_s\n0,1,-3\n10,1,0\n", r"line 2, column stop_s: -3 s is "
     r"outside the allowed range \[0, 86400\] s"),
    ("distance_m,elevation_m\n0,1\n", "needs at least 2 rows of data, found 1"),
    ("distance_m,speed_limit_kmh\n0,50\n10,50\n", "no elevation column"),
    ("elevation_m\n0\n10\n", "no distance column"),
    ("distance_m,elevation_ft\n0,1\n10,40000\n", r"line 3: elevation 12192 m is outside the "
     r"allowed range \[-500, 9000\] m"),
    ("lat,lon,elevation_m\n45,7,1\n45,7,2\n", "line 3: the same position as the row before"),
    ("lat,lon,elevation_m\n95,7,1\n45,7,2\n", r"line 2, column lat: 95 deg is outside the "
     r"allowed range \[-90, 90\] deg"),
]


@pytest.mark.parametrize("text, message", CSV_BAD)
def test_bad_csv_routes(tmp_path, text, message):
    p = write(tmp_path, "r.csv", text)
    with pytest.raises(HatsimInputError, match=message) as e:
        read_route(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


# --- GPX ----------------------------------------------------------------------------------

def test_gpx_distance_is_the_geodesic_and_the_grade_smoothed(tmp_path):
    lat, lon, ele = north_track(n=301, spacing_m=10.0, grade=0.04)
    noisy = ele + np.random.default_rng(3).normal(0, 1.5, ele.size)
    pts = [(f"{a:.9f}", f"{b:.9f}", f"{e:.2f}", None) for a, b, e in zip(lat, lon, noisy)]
    g = read_gpx_route(write(tmp_path, "t.gpx", gpx_text(pts)))
    assert g.smoothing_m == GPX_SMOOTHING_M and g.step_m == GPX_STEP_M
    assert g.distance_m[-1] == pytest.approx(3000.0, abs=1e-3)
    r = g.route
    assert np.allclose(np.diff(r.distance_m), GPX_STEP_M)
    raw = np.diff(noisy) / 10.0
    inner = (r.distance_m[:-1] > 500) & (r.distance_m[:-1] < 2500)
    assert np.abs(raw - 0.04).max() > 0.2                 # the raw points: +-20 % "grades"
    assert np.abs(r.grade[:-1][inner] - 0.04).max() < 0.01
    assert np.all(np.isinf(r.speed_limit_mps))
    assert read_gpx_route(g.path, smoothing_m=50.0, step_m=5.0).route.distance_m[1] == 5.0


def test_gpx_speed_limit_holds_to_the_next_point_that_has_one(tmp_path):
    lat, lon, ele = north_track(n=5, spacing_m=100.0, grade=0.0)
    limits = [None, 50, None, 80, None]
    pts = [(a, b, e, v) for a, b, e, v in zip(lat, lon, ele, limits)]
    r = read_gpx_route(write(tmp_path, "t.gpx", gpx_text(pts)), step_m=100.0).route
    assert (r.speed_limit_mps * 3.6).tolist() == pytest.approx([np.inf, 50, 50, 80, 80])


def test_gpx_repeated_positions_are_merged(tmp_path):
    lat, lon, ele = north_track(n=3, spacing_m=100.0, grade=0.01)
    pts = [(lat[0], lon[0], 500, None), (lat[1], lon[1], 501, None),
           (lat[1], lon[1], 503, None), (lat[2], lon[2], 504, None)]
    g = read_gpx_route(write(tmp_path, "t.gpx", gpx_text(pts)), smoothing_m=0, step_m=100)
    assert g.distance_m.size == 3 and g.elevation_m.tolist() == [500, 502, 504]


def _line(lat, lon, eles):
    return gpx_text([(a, b, e, None) for a, b, e in zip(lat, lon, eles)])


_LAT, _LON, _ELE = north_track(n=4, spacing_m=100.0, grade=0.0)
GPX_BAD = [
    ("", "t.gpx: empty file"),
    ("  \n ", "t.gpx: empty file"),
    (b"\x89PNG\r\n\x1a\n\x00\x00", "t.gpx: not a text file: byte 9 is a NUL"),
    ("hello, world", "t.gpx: not a GPX file"),
    ("<gpx><trk><trkseg>", "t.gpx: not a GPX file"),
    (_line(_LAT, _LON, [None] * 4), "t.gpx: no elevation: none of the 4 track points has <ele>"),
    (_line(_LAT, _LON, [500, None, 501, 502]), r"t.gpx: track point 2 \(45.*\): no elevation"),
    (_line(_LAT[:1], _LON[:1], [500]), "t.gpx: only one track point"),
    (GPX_HEAD + GPX_TAIL, r"t.gpx: no track points \(<trkpt>\) or route points"),
    (_line([_LAT[0]] * 3, [_LON[0]] * 3, [1, 2, 3]), "all 3 track points are at one position"),
    (_line(_LAT, _LON, [500, 500, 560, 560]), r"t.gpx: track point 2 \(45.*\): the grade from "
     r"100 m to 110 m is .* %, outside the allowed range \[-30, 30\] %"),
    (_line(_LAT, _LON, [500, 500, 500, 50000]), r"track point 4 .*: elevation 50000 m is "
     "outside the allowed range"),
    (gpx_text([(_LAT[0], _LON[0], 1, 500), (_LAT[1], _LON[1], 1, None)]),
     r"track point 1 .*: speed limit 500.0 km/h is outside the allowed range \[1, 150\]"),
]


@pytest.mark.parametrize("text, message", GPX_BAD)
def test_bad_gpx_routes(tmp_path, text, message):
    p = write(tmp_path, "t.gpx", text)
    with pytest.raises(HatsimInputError, match=message) as e:
        read_route(p, smoothing_m=0.0)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_gpx_noise_too_steep_names_the_point_and_the_smoothing(tmp_path):
    p = write(tmp_path, "t.gpx", _line(_LAT, _LON, [500, 500, 560, 560]))
    with pytest.raises(HatsimInputError, match="after smoothing over 5 m"):
        read_route(p, smoothing_m=5.0, step_m=1.0)


# --- the entry point, the scenario and the CLI --------------------------------------------

def test_read_route_file_kinds_and_options(tmp_path):
    p = write(tmp_path, "r.txt", "distance_m,elevation_m\n0,0\n10,0\n")
    with pytest.raises(HatsimInputError, match=r"cannot tell the route format from the suffix "
                                               r"'.txt'"):
        read_route(p)
    assert read_route(p, kind="csv").length_m == 10
    with pytest.raises(HatsimInputError, match="units: not an option of a gpx route"):
        read_route(write(tmp_path, "t.gpx", _line(_LAT, _LON, [1, 2, 3, 4])), units={})
    with pytest.raises(HatsimInputError, match="route file not found"):
        read_route(tmp_path / "nope.gpx")
    with pytest.raises(HatsimInputError, match="holds a NUL byte"):
        read_route("a\0b.gpx")


def _run(argv, capsys):
    with pytest.raises(SystemExit) as ei:
        main(argv)
    cap = capsys.readouterr()
    return ei.value.code, cap.out, cap.err.strip()


@pytest.mark.parametrize("name, text, message", [
    ("r.csv", CSV_BAD[0][0], "does not increase"),
    ("r.csv", CSV_BAD[1][0], "is not a finite number"),
    ("r.csv", CSV_BAD[5][0], "outside the allowed range"),
    ("r.csv", "", "empty file"),
    ("r.csv", b"\x00\x01", "not a text file"),
    ("t.gpx", _line(_LAT, _LON, [None] * 4), "no elevation"),
    ("t.gpx", _line(_LAT[:1], _LON[:1], [500]), "only one track point"),
])
def test_bad_routes_exit_2_one_line_from_route_and_run(tmp_path, capsys, name, text, message):
    p = write(tmp_path, name, text)
    code, _, err = _run(["route", str(p)], capsys)
    assert code == 2 and message in err and str(p) in err and len(err.splitlines()) == 1
    sc = write(tmp_path, "s.toml", f"[route]\npath = '{name}'\n")
    code, _, err = _run(["run", str(sc), "--out", str(tmp_path / "o"), "--no-figure"], capsys)
    assert code == 2 and message in err and name in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("content, message", [
    ("[route]\npath = \"a\\u0000b.gpx\"\n", "route.path = 'a\\x00b.gpx' holds a NUL byte"),
    ("[route]\npath = 'missing.gpx'\n", "route.path = 'missing.gpx': route file not found"),
    ("[route]\npath = 'r.xyz'\n", "route.path = 'r.xyz': cannot tell the route format"),
    ("[route]\npath = 'r.csv'\nsmoothing = 5\n", "route.smoothing: unknown field for a csv "
     "route"),
    ("[route]\npath = 'r.csv'\nstep_m = -5\n", "route.step_m = -5 is outside the allowed range"),
    ("[route]\npath = 'r.csv'\nunits = 'km'\n", "route.units = 'km' must be a table"),
    ("[route]\nkind = 'shp'\npath = 'r.csv'\n", "route.kind = 'shp': allowed 'paper', 'csv'"),
    ("", "nothing is set: the file is empty"),
    ("  \n\t\n", "nothing is set"),
    ("# just a comment\n\n# another\n", "nothing is set"),
])
def test_bad_route_fields_in_a_scenario(tmp_path, capsys, content, message):
    write(tmp_path, "r.csv", "distance_m,elevation_m\n0,0\n100,1\n")
    sc = write(tmp_path, "s.toml", content)
    code, _, err = _run(["run", str(sc), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and message in err and str(sc) in err and len(err.splitlines()) == 1


def test_scenario_route_options_reach_the_reader(tmp_path):
    from hatsim.io.scenario import load_scenario

    write(tmp_path, "r.csv", "distance,elevation_m\n0,0\n1,10\n")
    sc = write(tmp_path, "s.toml", "[route]\npath = 'r.csv'\nunits = { distance = 'km' }\n"
               "step_m = 100\n")
    r = load_scenario(sc).route
    assert r.length_m == 1000 and r.distance_m.size == 11


def test_route_command_json_and_figure(tmp_path, capsys):
    lat, lon, ele = north_track(n=201, spacing_m=10.0, grade=0.05)
    p = write(tmp_path, "t.gpx", _line(lat, lon, ele))
    code, out, _ = _run(["route", str(p), "--json", "--out", str(tmp_path / "o")], capsys)
    assert code == 0
    k = json.loads(out)
    assert k["length_m"] == pytest.approx(2000, abs=1e-3)
    assert k["max_grade_500m"] == pytest.approx(0.05, abs=1e-3)
    assert k["climb_m"] == pytest.approx(100, abs=5.0) and k["descent_m"] < 0.5
    assert k["climb_m"] == route_summary(read_route_file(p).route)["climb_m"]
    assert (tmp_path / "o" / "route.png").stat().st_size > 1000
    assert json.loads((tmp_path / "o" / "route.json").read_text())["climb_m"] == k["climb_m"]
    # the same numbers as the route a run reads, and a scenario gives its own options
    r = read_route_file(p).route
    assert k["samples"] == r.distance_m.size
    sc = write(tmp_path, "s.toml", "[route]\npath = 't.gpx'\nsmoothing_m = 0\nstep_m = 50\n")
    code, out, _ = _run(["route", str(sc), "--json"], capsys)
    assert code == 0 and json.loads(out)["samples"] == 41
    code, out, _ = _run(["route", str(p)], capsys)
    assert code == 0 and "steepest over 500 m: +5.0 % up" in out
    code, _, err = _run(["route", str(p), "--smoothing-m", "-3"], capsys)
    assert code == 2 and err.startswith("hatsim: error: --smoothing-m: ") and str(p) in err
    assert "smoothing_m = -3.0 is outside the allowed range [0, 5000] m" in err


@pytest.mark.parametrize("text, message", [
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,50,1,0,7\n20,50,0,0\n",
     r"r.vdri: line 3: 5 values for the header's 4 columns"),     # the component CSV rule
    (b"<s>,<v>\x00", "r.vdri: not a text file"),
    ("0,0,0,2\n10,50,1,0\n", r"r.vdri: line 1: the header line '0,0,0,2' is all numbers"),
])
def test_vdri_routes_follow_the_vecto_csv_rules(tmp_path, text, message):
    with pytest.raises(HatsimInputError, match=message):
        read_route(write(tmp_path, "r.vdri", text))


def test_a_valid_vdri_reads_as_before(tmp_path):
    from hatsim.io.vecto import read_vdri

    p = write(tmp_path, "r.vdri", "<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,50,1,0\n20,50,0,0\n")
    a, b = read_route(p), read_vdri(p)
    assert np.array_equal(a.elevation_m, b.elevation_m) and a.elevation_m[2] == pytest.approx(0.1)
