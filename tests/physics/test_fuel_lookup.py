"""Compiled fuel lookup (hatsim.physics.fuel_lookup) against FuelMap.lookup and the Willans line."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hatsim.physics import engine as eng
from hatsim.physics import fuel_lookup as fl
from hatsim.physics.driveline import hull_range
from hatsim.vehicle import generic_engine

RPM = np.pi / 30.0
REL = 1e-12
"""Rates agree within REL relative or REL g/s absolute."""


# --------------------------------------------------------------------------------------------
# Engines
# --------------------------------------------------------------------------------------------

def synthetic_engine():
    """A small scattered map whose top rises above a convex full-load curve in places."""
    full = [(600.0, 900.0), (900.0, 1500.0), (1300.0, 1600.0), (1700.0, 1250.0), (2000.0, 800.0)]
    drag = [(600.0, -90.0), (1400.0, -150.0), (2000.0, -210.0)]
    fs = np.array(full) * [RPM, 1.0]
    ds = np.array(drag) * [RPM, 1.0]
    rng = np.random.default_rng(7)
    pts = []
    for n in (600.0, 850.0, 1100.0, 1400.0, 1650.0, 2000.0):
        t_full = float(eng.curve_torque(n * RPM, fs[:, 0], fs[:, 1]))
        t_drag = float(eng.curve_torque(n * RPM, ds[:, 0], ds[:, 1]))
        pts.append((n, t_drag, 0.0))
        for t in np.linspace(0.0, t_full + 40.0, 6)[:-1]:
            t = float(t + rng.uniform(-20.0, 20.0)) if t > 0 else 0.0
            pts.append((n, t, 1500.0 + 0.1 * n + 0.2 * t * (1.0 + t / 4000.0) * n / 1000.0))
        pts.append((n, t_full + 40.0, 0.25 * (t_full + 40.0) * n / 1000.0 + 2000.0))
    pts.append((1250.0, 700.0, 0.3 * 700.0 * 1.25 + 1700.0))    # a point off the grid lines
    return generic_engine(name="synthetic", fuel_map=pts, full_load=full, drag=drag)


def vecto_engine(vecto_dir):
    """The 40 t engine of VECTO's test folder: its .vmap with the .vfld's curves."""
    d = vecto_dir / "40t_truck"
    vmap = pd.read_csv(d / "40t_Long_Haul_Truck.vmap", encoding="utf-8-sig").iloc[:, :3]
    vfld = pd.read_csv(d / "40t_Long_Haul_Truck.vfld", encoding="utf-8-sig").iloc[:, :3]
    v = vfld.to_numpy(float)
    return generic_engine(name="vecto 40t", fuel_map=[tuple(r) for r in vmap.to_numpy(float)],
                          full_load=[tuple(r) for r in v[:, [0, 1]]],
                          drag=[tuple(r) for r in v[:, [0, 2]]])


@pytest.fixture(scope="module")
def generic_map_engine():
    return eng.generic_40t_engine()


@pytest.fixture(scope="module")
def vecto_map_engine(vecto_dir):
    return vecto_engine(vecto_dir)


# --------------------------------------------------------------------------------------------
# Reference and comparison
# --------------------------------------------------------------------------------------------

def reference(engine, w, t):
    """Rate and flags of the numpy implementation (infinite inputs warn there)."""
    with np.errstate(invalid="ignore"):
        if engine.fuel_map is not None:
            res = eng.FuelMap.from_engine(engine).lookup(w, t)
            return np.asarray(res.rate_g_per_s, float), np.asarray(res.out_of_map, bool)
        r, o = eng.engine_fuel_rate_g_per_s(engine, w, t, return_out_of_map=True)
        return np.asarray(r, float), np.asarray(o, bool)


def band_planes(fm, t_q, n_q, tol):
    """Planes of every triangle holding (t_q, n_q) within ``tol``, and of the best one."""
    tr = fm._tri.transform
    b0 = tr[:, 0, 0] * (t_q - tr[:, 2, 0]) + tr[:, 0, 1] * (n_q - tr[:, 2, 1])
    b1 = tr[:, 1, 0] * (t_q - tr[:, 2, 0]) + tr[:, 1, 1] * (n_q - tr[:, 2, 1])
    c = np.column_stack([b0, b1, 1.0 - b0 - b1])
    ok = np.all((c >= -tol) & (c <= 1 + tol), axis=1)
    vals = (c * fm._values[fm._tri.simplices]).sum(axis=1)
    best = np.argmax(np.where(ok, c.min(axis=1), -np.inf))
    return vals[ok], vals[best]


def clamped_point(fm, w, t):
    """The point FuelMap.lookup reads for an out-of-map (omega, T) (rule 4)."""
    n = w * eng.RADPS_TO_RPM
    n_c = float(np.clip(n, fm.speed_min_rpm, fm.speed_max_rpm))
    lo, hi = fm.torque_range_nm(w)
    pad = 1e-9 * (hi - lo)
    return float(np.clip(t, lo + pad, hi - pad)), n_c


SPREAD_MAX = 1e-7
"""Largest relative difference allowed where the reference is ambiguous (seen: 2e-8)."""


def ambiguity_explains(fm, w, t, got, ref):
    """Whether ``got`` and ``ref`` differ only by where scipy's walk ended.

    The point or its clamped point lies in the tolerance band of several triangles (1e-9 at
    the point, 1e-6 at the clamped point); ``got`` is the plane of the triangle holding one
    of them best, ``ref`` lies within the planes of one of the bands, and they differ by
    little.
    """
    bands = [band_planes(fm, t, w * eng.RADPS_TO_RPM, fl.INSIDE_TOL),
             band_planes(fm, *clamped_point(fm, w, t), fl.CLAMPED_TOL)]
    got_ok = any(v.size and abs(got - best) <= REL * max(1.0, abs(best)) for v, best in bands)
    ref_ok = any(v.size and v.min() - REL <= ref <= v.max() + REL for v, _ in bands)
    several = any(v.size >= 2 for v, _ in bands)
    return got_ok and ref_ok and several and abs(got - ref) <= SPREAD_MAX * max(1.0, abs(ref))


def assert_matches(engine, w, t):
    """fuel_rate_array equals the reference: flags identical, rates within REL.

    One exception, checked by :func:`ambiguity_explains`: a point within the tolerance band
    of several triangles whose planes differ there -- next to an edge of a sliver triangle
    (on the full-load curve where the hull bridges it), just outside a corner of the hull,
    or, once clamped, at a corner of the hull. Which triangle scipy's walk returns there,
    and whether it finds one at all, depends on the previous point of the batch, so
    FuelMap.lookup's value is defined only to the spread of those planes (up to ~2e-8
    relative on these maps). Returns the number of such points.
    """
    w = np.ascontiguousarray(w, dtype=float)
    t = np.ascontiguousarray(t, dtype=float)
    rate, out = fl.fuel_rate_array(fl.fuel_tables(engine), w, t)
    ref, ref_out = reference(engine, w, t)
    np.testing.assert_array_equal(out, ref_out)
    with np.errstate(invalid="ignore"):
        close = (rate == ref) | (np.abs(rate - ref) <= REL * np.maximum(1.0, np.abs(ref)))
    if engine.fuel_map is None:
        assert close.all()
        return 0
    fm = eng.FuelMap.from_engine(engine)
    for i in np.flatnonzero(~close):
        assert ambiguity_explains(fm, w[i], t[i], rate[i], ref[i]), (w[i], t[i], rate[i],
                                                                     ref[i])
    return int((~close).sum())


# --------------------------------------------------------------------------------------------
# Sample points
# --------------------------------------------------------------------------------------------

def special_points(engine, rng, n_random=20000):
    """Random points over and beyond the map plus nodes, edges, curves and limits."""
    fs, ftq, ds, dtq = eng.engine_curves(engine)
    w_lo, w_hi = 0.0, 1.2 * fs[-1]
    t_lo, t_hi = float(dtq.min()) - 300.0, float(ftq.max()) + 400.0
    w = [rng.uniform(-20.0, w_hi, n_random)]
    t = [rng.uniform(t_lo, t_hi, n_random)]
    scale = t_hi - t_lo

    def add(ws, ts):
        ws, ts = np.broadcast_arrays(np.asarray(ws, float), np.asarray(ts, float))
        w.append(ws.ravel())
        t.append(ts.ravel())

    wr = rng.uniform(w_lo + 1e-3, w_hi, 2000)
    full, drag = eng.curve_torque(wr, fs, ftq), eng.curve_torque(wr, ds, dtq)
    for off in (0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3, 0.1):
        add(wr, full + off * scale)          # on and just above the full-load curve
        add(wr, full - off * scale)
        add(wr, drag + off * scale)          # on, below and just above the drag curve
        add(wr, drag - off * scale)
    add(rng.uniform(0.0, 560 * RPM, 1000), rng.uniform(t_lo, t_hi, 1000))    # below idle
    add(rng.uniform(fs[-1], 1.5 * fs[-1], 1000), rng.uniform(t_lo, t_hi, 1000))   # overspeed
    add(np.r_[np.zeros(200), -rng.uniform(0, 50, 200)], rng.uniform(t_lo, t_hi, 400))
    add([np.inf, -np.inf, np.nan, 100.0], [[np.inf], [-np.inf], [np.nan], [500.0]])
    add(fs, ftq)                               # full-load and drag nodes
    add(ds, dtq)
    if engine.fuel_map is not None:
        fm = eng.FuelMap.from_engine(engine)
        p = fm.points
        add(p[:, 0] * RPM, p[:, 1])           # map nodes
        e = p[fm._tri.simplices]               # triangle edges: midpoints and random points
        for a, b in ((0, 1), (1, 2), (2, 0)):
            for f in (0.5, *rng.uniform(0, 1, 3)):
                q = e[:, a] + f * (e[:, b] - e[:, a])
                add(q[:, 0] * RPM, q[:, 1])
        for n in np.unique(p[:, 0]):          # map speeds, random torques
            add(n * RPM, rng.uniform(t_lo, t_hi, 50))
        add(p[:, 0] * RPM, p[:, 1] + 1e-9 * scale)
        add(p[:, 0] * RPM, p[:, 1] - 1e-9 * scale)
    return np.concatenate(w), np.concatenate(t)


def torque_speed_strategy(engine):
    fs, ftq, ds, dtq = eng.engine_curves(engine)
    w = st.one_of(st.floats(-10.0, 1.3 * fs[-1]), st.sampled_from([0.0, -1.0, *fs, *ds]))
    t = st.one_of(st.floats(float(dtq.min()) - 300.0, float(ftq.max()) + 400.0),
                  st.sampled_from([0.0, *ftq, *dtq]))
    return st.tuples(w, t, st.sampled_from(["free", "full", "drag", "node"]),
                     st.floats(-1e-3, 1e-3))


def hypothesis_point(engine, case):
    """A drawn (omega, T) moved onto a curve or map node when the case says so."""
    w, t, kind, off = case
    fs, ftq, ds, dtq = eng.engine_curves(engine)
    if kind == "full":
        t = float(eng.curve_torque(w, fs, ftq)) + off
    elif kind == "drag":
        t = float(eng.curve_torque(w, ds, dtq)) + off
    elif kind == "node" and engine.fuel_map is not None:
        p = np.asarray(engine.fuel_map)[int(abs(off) * 1e6) % len(engine.fuel_map)]
        w, t = p[0] * RPM, p[1] + (off if abs(off) < 5e-4 else 0.0)
    return w, t


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("make", [eng.generic_40t_engine, synthetic_engine, generic_engine])
def test_tables_layout(make):
    engine = make()
    ft = fl.fuel_tables(engine)
    assert isinstance(ft, fl.FuelTables)
    assert fl.FuelTables._fields == tuple(name for name, _, _ in fl.FUEL_TABLES)
    for (name, dtype, ndim), a in zip(fl.FUEL_TABLES, ft):
        assert a.dtype == dtype and a.ndim == ndim, name
        assert a.flags.c_contiguous and not a.flags.writeable, name
        assert a.size >= 1, name
    assert ft.scalars.shape == (fl.N_SCALARS,)
    assert ft.scalars[fl.S_HAS_MAP] == (engine.fuel_map is not None)
    n_cells = int(ft.scalars[fl.S_GRID_N_TORQUE] * ft.scalars[fl.S_GRID_N_SPEED])
    assert ft.cell_start.shape == (n_cells + 1,)
    assert ft.cell_start[-1] <= ft.cell_tri.size
    assert np.all(np.diff(ft.cell_start) >= 0)
    assert fl.fuel_tables(engine) is ft                           # cached per engine
    assert fl.fuel_tables(engine.model_copy(deep=True)) is ft


def test_every_triangle_is_in_the_cells_it_overlaps(generic_map_engine):
    ft = fl.fuel_tables(generic_map_engine)
    fm = eng.FuelMap.from_engine(generic_map_engine)
    rng = np.random.default_rng(1)
    simp = fm._tri.simplices
    pts = fm._tri.points
    for k in range(simp.shape[0]):
        bary = rng.dirichlet(np.ones(3), 8)
        q = bary @ pts[simp[k]]
        for t, n in q:
            c = fl._cell(ft, t, n)
            assert k in ft.cell_tri[ft.cell_start[c]:ft.cell_start[c + 1]]


# --------------------------------------------------------------------------------------------
# Exactness: dense samples
# --------------------------------------------------------------------------------------------

def test_generic_map_dense(generic_map_engine):
    w, t = special_points(generic_map_engine, np.random.default_rng(11))
    assert_matches(generic_map_engine, w, t)


def test_generic_map_grid_of_map_speeds(generic_map_engine):
    """Every map speed (in rad/s, as the kernel passes it) against a fine torque grid."""
    speeds = np.asarray(eng.GENERIC_MAP_SPEEDS_RPM) * RPM
    W, T = np.meshgrid(np.r_[speeds, 0.5 * (speeds[1:] + speeds[:-1])],
                       np.linspace(-400.0, 2600.0, 601))
    assert_matches(generic_map_engine, W.ravel(), T.ravel())


def test_synthetic_map_dense():
    engine = synthetic_engine()
    w, t = special_points(engine, np.random.default_rng(12))
    assert_matches(engine, w, t)
    # the sliver rule is exercised: somewhere the full-load curve lies below the map's top
    fm = eng.FuelMap.from_engine(engine)
    ws = np.linspace(600, 2000, 200) * RPM
    _, hi = hull_range(fm._tri, ws / RPM, axis=0)
    assert np.any(eng.full_load_torque(engine, ws) < hi - 1.0)


def test_vecto_map_dense(vecto_map_engine):
    w, t = special_points(vecto_map_engine, np.random.default_rng(13))
    assert_matches(vecto_map_engine, w, t)


def test_willans_dense():
    engine = generic_engine()
    assert engine.fuel_map is None
    w, t = special_points(engine, np.random.default_rng(14))
    rate, out = fl.fuel_rate_array(fl.fuel_tables(engine), w, t)
    assert not out.any()
    assert_matches(engine, w, t)


def test_vecto_map_nodes_exact(vecto_map_engine):
    p = np.asarray(vecto_map_engine.fuel_map)
    rate, out = fl.fuel_rate_array(fl.fuel_tables(vecto_map_engine), p[:, 0] * RPM, p[:, 1])
    ok = p[:, 2] > 0
    np.testing.assert_allclose(rate[ok] * 3600.0, p[ok, 2], rtol=1e-12)
    np.testing.assert_array_equal(rate[~ok], 0.0)


# --------------------------------------------------------------------------------------------
# Exactness: hypothesis
# --------------------------------------------------------------------------------------------

def check_point(engine, w, t):
    ft = fl.fuel_tables(engine)
    rate, out = fl.fuel_rate(ft, w, t)                   # the scalar, called from Python
    arr_rate, arr_out = fl.fuel_rate_array(ft, np.array([w]), np.array([t]))
    assert (rate, out) == (arr_rate[0], arr_out[0])
    assert_matches(engine, [w], [t])


_GENERIC = eng.generic_40t_engine()
FS0, FT0, DS0, DT0 = eng.engine_curves(_GENERIC)
_SYNTHETIC = synthetic_engine()
_WILLANS = generic_engine()


@settings(max_examples=400, deadline=None)
@given(torque_speed_strategy(_GENERIC))
def test_generic_map_hypothesis(case):
    check_point(_GENERIC, *hypothesis_point(_GENERIC, case))


@settings(max_examples=300, deadline=None)
@given(torque_speed_strategy(_SYNTHETIC))
def test_synthetic_map_hypothesis(case):
    check_point(_SYNTHETIC, *hypothesis_point(_SYNTHETIC, case))


@settings(max_examples=300, deadline=None)
@given(torque_speed_strategy(_WILLANS))
def test_willans_hypothesis(case):
    check_point(_WILLANS, *hypothesis_point(_WILLANS, case))


@settings(max_examples=300, deadline=None)
@given(case=torque_speed_strategy(_GENERIC))
def test_vecto_map_hypothesis(vecto_map_engine, case):
    check_point(vecto_map_engine, *hypothesis_point(vecto_map_engine, case))


# --------------------------------------------------------------------------------------------
# Rules at the edges, directly
# --------------------------------------------------------------------------------------------

def test_rules(generic_map_engine):
    ft = fl.fuel_tables(generic_map_engine)
    w = 1200 * RPM
    t_full = float(eng.full_load_torque(generic_map_engine, w))
    t_drag = float(eng.drag_torque(generic_map_engine, w))
    assert fl.fuel_rate(ft, 0.0, 1000.0) == (0.0, False)
    assert fl.fuel_rate(ft, -3.0, 1000.0) == (0.0, False)
    assert fl.fuel_rate(ft, w, t_drag) == (0.0, False)
    assert fl.fuel_rate(ft, w, t_drag - 50.0) == (0.0, False)
    r_full, out = fl.fuel_rate(ft, w, t_full)
    assert r_full > 0 and not out
    r_above, out = fl.fuel_rate(ft, w, t_full + 500.0)              # clamped onto full load
    assert out and r_above == pytest.approx(r_full, rel=1e-6)
    r_low, out = fl.fuel_rate(ft, 400 * RPM, 500.0)                  # below idle: clamped
    assert out and r_low == pytest.approx(
        float(eng.FuelMap.from_engine(generic_map_engine).fuel_rate_g_per_s(560 * RPM, 500.0)),
        rel=1e-12)


def test_clamped_corner_is_one_value(generic_map_engine):
    """Every point beyond the top speed and above full load reads the same corner value,
    the plane of the triangle that holds the clamped point; FuelMap.lookup's value there
    depends on the other points of the batch (see assert_matches)."""
    ft = fl.fuel_tables(generic_map_engine)
    fm = eng.FuelMap.from_engine(generic_map_engine)
    rng = np.random.default_rng(4)
    w = rng.uniform(2101, 3000, 500) * RPM
    t = rng.uniform(2000, 4000, 500)
    rate, out = fl.fuel_rate_array(ft, w, t)
    assert out.all() and np.all(rate == rate[0])
    _, best = band_planes(fm, *clamped_point(fm, w[0], t[0]), fl.CLAMPED_TOL)
    assert rate[0] == pytest.approx(best, rel=REL)


def test_hull_torque_range_equals_hull_range(generic_map_engine):
    ft = fl.fuel_tables(generic_map_engine)
    fm = eng.FuelMap.from_engine(generic_map_engine)
    n = np.r_[np.linspace(560, 2100, 1001), np.asarray(eng.GENERIC_MAP_SPEEDS_RPM)]
    lo, hi = hull_range(fm._tri, n, axis=0)
    got = np.array([fl.hull_torque_range(ft, x) for x in n])
    np.testing.assert_array_equal(got[:, 0], lo)
    np.testing.assert_array_equal(got[:, 1], hi)


# --------------------------------------------------------------------------------------------
# Compilation: inlining into a caller, and pure Python
# --------------------------------------------------------------------------------------------

@numba.njit
def _total(ft, w, t):
    s = 0.0
    k = 0
    for i in range(w.shape[0]):
        r, o = fl.fuel_rate(ft, w[i], t[i])
        s += r
        k += o
    return s, k


def test_inlined_in_a_compiled_loop(generic_map_engine):
    w, t = special_points(generic_map_engine, np.random.default_rng(3), 2000)
    ft = fl.fuel_tables(generic_map_engine)
    rate, out = fl.fuel_rate_array(ft, w, t)
    s, k = _total(ft, w, t)
    assert s == pytest.approx(rate.sum(), rel=1e-12) and k == out.sum()


@numba.njit
def _near_sweep(ft, w, t, t_drag, t_full):
    """fuel_rate_near along the points in order, each with the triangle of the one before
    as its hint, against fuel_rate_at; returns the largest difference and the hits."""
    worst = 0.0
    hits = 0
    k = -1
    for i in range(w.shape[0]):
        ref = fl.fuel_rate_at(ft, w[i], t[i], t_drag[i], t_full[i])[0]
        got, k_new = fl.fuel_rate_near(ft, w[i], t[i], t_drag[i], t_full[i], k)
        hits += k_new == k and k >= 0
        worst = max(worst, abs(got - ref))
        k = k_new
    return worst, hits


@pytest.mark.parametrize("make", [eng.generic_40t_engine, synthetic_engine, generic_engine])
def test_fuel_rate_near_equals_fuel_rate_at(make):
    """The triangle hint changes no rate to the last bit, on points that move a little from
    one to the next (as an ECMS search's candidates do) and on points that jump."""
    e = make()
    ft = fl.fuel_tables(e)
    w, t = special_points(e, np.random.default_rng(5), 3000)
    fs, ftq, ds, dtq = eng.engine_curves(e)
    t_full = np.interp(w, fs, ftq)
    t_drag = np.interp(w, ds, dtq)
    worst, _ = _near_sweep(ft, w, t, t_drag, t_full)            # jumps
    assert worst == 0.0
    order = np.lexsort((t, np.round(w, 1)))                      # small moves at one speed
    worst, hits = _near_sweep(ft, w[order], t[order], t_drag[order], t_full[order])
    assert worst == 0.0
    if ft.scalars[fl.S_HAS_MAP] != 0.0:
        assert hits > 0                                          # the hint is used


def test_no_reference_counting_in_the_loop(generic_map_engine):
    """The compiled loop over fuel_rate has no NRT incref/decref left: numba pruned them all
    (each one left is an atomic operation per call on every array of the tables)."""
    ft = fl.fuel_tables(generic_map_engine)
    _total(ft, np.ones(2), np.ones(2))
    ir = "\n".join(_total.inspect_llvm().values())
    bodies = re.findall(r"\ndefine [^\n]*@_ZN(?!7cpython)[^\n]*_total[^\n]*\{(.*?)\n\}", ir, re.S)
    assert len(bodies) == 1
    assert "@NRT_incref" not in bodies[0] and "@NRT_decref" not in bodies[0]


def test_pure_python_with_jit_disabled():
    """With NUMBA_DISABLE_JIT=1 the same source runs as Python and gives the same numbers."""
    script = textwrap.dedent("""
        import json, numpy as np
        from hatsim.physics import engine as eng, fuel_lookup as fl
        from hatsim.vehicle import generic_engine
        rng = np.random.default_rng(5)
        out = {}
        for name, e in (("map", eng.generic_40t_engine()), ("willans", generic_engine())):
            w = np.r_[rng.uniform(-5, 240, 300), 0.0, 1200 * np.pi / 30]
            t = np.r_[rng.uniform(-400, 2800, 300), 100.0, 5000.0]
            r, o = fl.fuel_rate_array(fl.fuel_tables(e), w, t)
            out[name] = [w.tolist(), t.tolist(), r.tolist(), o.tolist()]
        print(json.dumps(out))
    """)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    res = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, check=True, timeout=300)
    data = json.loads(res.stdout.strip().splitlines()[-1])
    for name, e in (("map", eng.generic_40t_engine()), ("willans", generic_engine())):
        w, t, r, o = (np.asarray(x) for x in data[name])
        got, got_out = fl.fuel_rate_array(fl.fuel_tables(e), w, t)   # compiled
        np.testing.assert_array_equal(o, got_out)
        np.testing.assert_allclose(r, got, rtol=1e-15, atol=0)
        assert_matches(e, w, t)
