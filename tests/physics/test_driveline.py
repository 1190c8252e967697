"""Gearbox and axle loss tables, bilinear lookup and its inverse (hatsim.physics.driveline)."""

from __future__ import annotations

import numba
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import LinearNDInterpolator
from scipy.spatial import Delaunay

from hatsim.errors import HatsimInputError
from hatsim.physics import driveline as dl
from hatsim.sim import compiled
from hatsim.vehicle import GENERIC_GEAR_RATIOS, Driveline, Gear

RPM = np.pi / 30.0

# VECTO 3.0.1 notes, Sect. 4.4: the generic maps are exactly linear (up to the last T_in row):
# T_loss = a + b n_in[rpm] + c |T_in|.
INDIRECT = (5.06, 0.00506, 0.02)
DIRECT = (5.06, 0.00506, 0.005)
AXLE = (40.0, 0.0, 0.015)


def read_vtlm(path):
    """The first three columns of a VECTO .vtlm (UTF-8 with BOM)."""
    return pd.read_csv(path, encoding="utf-8-sig").iloc[:, :3].to_numpy(float)


GEAR_SPEEDS_RPM = (0, 100, 300, 500, 700, 900, 1100, 1300, 1500, 1700, 1900, 2100)
GEAR_TORQUES_NM = (-1000, -350, -150, 50, 250, 450, 650, 850, 1050, 1250, 1450, 1650, 1850,
                   2050, 2250, 3000)
AXLE_TORQUES_NM = tuple(range(-5000, 35001, 1000))


def formula_map(coeffs, torques):
    """A loss map with VECTO's generic grid and its loss formula on every point (the real
    maps follow it but for their last rows)."""
    a, b, c = coeffs
    return np.array([(n, t, a + b * n + c * abs(t)) for n in GEAR_SPEEDS_RPM for t in torques],
                    float)


@pytest.fixture(scope="module", params=["formula", "vecto"])
def vtlm(request):
    """The loss maps: written from VECTO's formula (needs no data), and VECTO's own files."""
    if request.param == "formula":
        return {"indirect": formula_map(INDIRECT, GEAR_TORQUES_NM),
                "direct": formula_map(DIRECT, GEAR_TORQUES_NM),
                "axle": formula_map(AXLE, AXLE_TORQUES_NM)}
    d = request.getfixturevalue("vecto_dir") / "40t_truck"
    return {"indirect": read_vtlm(d / "Indirect Gear.vtlm"),
            "direct": read_vtlm(d / "Direct Gear.vtlm"),
            "axle": read_vtlm(d / "Axle 40t Truck.vtlm")}


@pytest.fixture(scope="module")
def vecto_driveline(vtlm):
    gears = [Gear(ratio=r, loss_map=(vtlm["direct"] if r == 1.0 else vtlm["indirect"]).tolist())
             for r in GENERIC_GEAR_RATIOS]
    return Driveline(gears=gears, axle_ratio=2.59, axle_loss_map=vtlm["axle"].tolist())


def formula_t_in(speed_radps, t_out, ratio, coeffs):
    """Solve T_out = (T_in - a - b n - c |T_in|) i for T_in."""
    a, b, c = coeffs
    q = t_out / ratio + a + b * speed_radps / RPM
    return np.where(q > 0, q / (1 - c), q / (1 + c))


# --------------------------------------------------------------------------------------------
# Scalar kernels
# --------------------------------------------------------------------------------------------

XG = np.array([0.0, 10.0, 25.0, 60.0, 100.0])
YG = np.array([-300.0, -100.0, 0.0, 50.0, 400.0, 1000.0])


def plane(x, y):
    return 3.0 + 0.25 * x + 0.7 * y


PLANE = plane(XG[:, None], YG[None, :])


def test_bilinear_reproduces_a_plane_and_extrapolates_in_torque():
    for x in (0.0, 3.3, 10.0, 47.0, 100.0):
        for y in (-300.0, -250.0, 0.0, 7.0, 999.0, 1000.0):
            assert dl.bilinear(XG, YG, PLANE, x, y) == pytest.approx(plane(x, y), abs=1e-12)
    # linear extrapolation in y, beyond both ends
    assert dl.bilinear(XG, YG, PLANE, 50.0, 1500.0) == pytest.approx(plane(50.0, 1500.0))
    assert dl.bilinear(XG, YG, PLANE, 50.0, -900.0) == pytest.approx(plane(50.0, -900.0))
    # clamp in x
    assert dl.bilinear(XG, YG, PLANE, -5.0, 10.0) == pytest.approx(plane(0.0, 10.0))
    assert dl.bilinear(XG, YG, PLANE, 250.0, 10.0) == pytest.approx(plane(100.0, 10.0))



def test_bilinear_on_a_product_is_bilinear():
    t = XG[:, None] * YG[None, :]
    x, y = 40.0, 20.0          # cell [25, 60] x [0, 50]
    u, v = (40 - 25) / 35, 20 / 50
    want = ((1 - u) * (1 - v) * 25 * 0 + (1 - u) * v * 25 * 50 + u * (1 - v) * 60 * 0
            + u * v * 60 * 50)
    assert dl.bilinear(XG, YG, t, x, y) == pytest.approx(want)


RNG_TABLE = np.cumsum(np.random.default_rng(1).uniform(0.1, 2.0, (5, 6)), axis=1) * 100.0


@settings(max_examples=200, deadline=None)
@given(st.floats(-20, 130), st.floats(-800, 1600))
def test_numba_kernels_equal_python(x, y):
    # the loop's compiled helpers are the very same functions
    for f, g in ((dl.bilinear, compiled.bilinear), (dl.inverse_torque, compiled.inverse_torque)):
        assert g(XG, YG, RNG_TABLE, x, y) == pytest.approx(f(XG, YG, RNG_TABLE, x, y),
                                                           rel=1e-12, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.floats(-20, 130), st.floats(-800, 1600))
def test_inverse_round_trips(x, t_out):
    t_in = dl.bilinear(XG, YG, RNG_TABLE, x, t_out)
    assert dl.inverse_torque(XG, YG, RNG_TABLE, x, t_in) == pytest.approx(t_out, abs=1e-8)
    assert compiled.inverse_torque(XG, YG, RNG_TABLE, x, t_in) == pytest.approx(t_out, abs=1e-8)


# --------------------------------------------------------------------------------------------
# Grids and efficiency tables
# --------------------------------------------------------------------------------------------

def test_default_grids_contain_zero():
    w, t = dl.default_grids(220.0, 1000.0, n_speed=5, n_torque=100)
    assert w[0] == 0 and w[-1] == 220.0 and len(w) == 5
    assert len(t) == 101 and 0.0 in t and t[0] == -1000 and t[-1] == 1000
    w, t = dl.default_grids(220.0, 1000.0, -250.0, n_torque=101)
    assert len(t) == 101 and 0.0 in t and t[0] == -250 and t[-1] == 1000
    assert np.all(np.diff(t) > 0)
    assert np.ptp(np.diff(t)) < 1.0          # about equal spacing on both sides
    with pytest.raises(HatsimInputError):
        dl.default_grids(220.0, 1000.0, 10.0)


def test_efficiency_table_hand_values():
    w = np.array([0.0, 100.0])
    t = np.array([-900.0, 0.0, 900.0])
    tab = dl.efficiency_table(2.0, 0.9, w, t)
    assert tab.shape == (2, 3)
    np.testing.assert_allclose(tab[0], [-900 * 0.9 / 2, 0.0, 900 / (2 * 0.9)])
    np.testing.assert_allclose(tab[1], tab[0])
    # the kink at 0 is on a node: halfway between 0 and 900 is exact
    assert dl.bilinear(w, t, tab, 50.0, 450.0) == pytest.approx(450 / 1.8)
    with pytest.raises(HatsimInputError):
        dl.efficiency_table(2.0, 1.2, w, t)


def test_gear_tables_from_efficiencies():
    drv = Driveline(gears=[Gear(ratio=r, efficiency=0.98) for r in (14.93, 4.4, 1.0)],
                    axle_ratio=2.59, axle_efficiency=0.96)
    g = dl.gear_tables(drv, 2100.0, 2300.0, 320.0)
    assert g.table_nm.shape == (3, dl.DEFAULT_N_SPEED, dl.DEFAULT_N_TORQUE)
    assert g.torque_out_grid_nm.shape == (3, dl.DEFAULT_N_TORQUE)
    assert g.speed_grid_radps[-1] == pytest.approx(2100 * RPM)
    for k, r in enumerate((14.93, 4.4, 1.0)):
        tg = g.torque_out_grid_nm[k]
        assert tg[-1] == pytest.approx(1.2 * 2300 * r) and tg[0] == pytest.approx(-1.2 * 320 * r)
        assert 0.0 in tg
        assert dl.bilinear(g.speed_grid_radps, tg, g.table_nm[k], 120.0, 1000.0) == \
            pytest.approx(1000.0 / (r * 0.98))
        assert dl.bilinear(g.speed_grid_radps, tg, g.table_nm[k], 120.0, -1000.0) == \
            pytest.approx(-1000.0 * 0.98 / r)
    a = dl.axle_table(drv, 2100.0, 2300.0, 320.0)
    assert a.table_nm.shape == (dl.DEFAULT_N_SPEED, dl.DEFAULT_N_TORQUE_AXLE)
    assert a.torque_out_grid_nm[-1] == pytest.approx(1.2 * 2300 * 14.93 * 2.59)
    assert dl.bilinear(*a, 50.0, 5000.0) == pytest.approx(5000 / (2.59 * 0.96))


# --------------------------------------------------------------------------------------------
# VECTO loss maps
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, ratio", [("indirect", 14.93), ("indirect", 4.40),
                                         ("indirect", 1.28), ("direct", 1.0)])
def test_gear_loss_map_matches_vecto_formula(vtlm, vecto_driveline, name, ratio):
    g = dl.gear_tables(vecto_driveline, 2100.0, 2300.0, 320.0)
    k = GENERIC_GEAR_RATIOS.index(ratio)
    w, tg, tab = g.speed_grid_radps, g.torque_out_grid_nm[k], g.table_nm[k]
    coeffs = DIRECT if name == "direct" else INDIRECT
    rng = np.random.default_rng(7)
    ws = rng.uniform(0.0, w[-1], 4000)
    ts = rng.uniform(tg[0], tg[-1], 4000)
    got = np.array([compiled.bilinear(w, tg, tab, x, y) for x, y in zip(ws, ts)])
    want = formula_t_in(ws, ts, ratio, coeffs)
    # away from the kink rows (-150..50 N m, smoothed by the map; one grid cell of margin)
    # and below the last map row (2250 N m; the 3000/2800 rows do not follow the formula)
    cell = (tg[1] - tg[0]) / ratio
    away = ((want < -150 - cell) | (want > 50 + cell)) & (want < 2250 - cell)
    assert away.sum() > 2500
    assert np.max(np.abs(got - want)[away]) < 0.5
    # in the kink band the map is the chord between the -150 and +50 rows: at T_in(formula)=0
    # it gives +1.49 N m for the indirect gears (notes Sect. 4.4), +0.37 for the direct one
    a, b, c = coeffs
    n = 1300.0                                     # a map column
    t1, t2 = -150.0, 50.0
    o1 = (t1 - a - b * n - c * 150) * ratio
    o2 = (t2 - a - b * n - c * 50) * ratio
    o0 = -(a + b * n) * ratio
    chord = t1 + (o0 - o1) / (o2 - o1) * (t2 - t1)
    assert chord == pytest.approx(1.485 if name == "indirect" else 0.374, abs=1e-3)
    t_in0 = dl.loss_map_table(vtlm[name], ratio, np.array([n * RPM]), np.array([o0]))[0, 0]
    assert t_in0 == pytest.approx(chord, abs=1e-9)
    # losses never negative, and the table increases with output torque
    assert np.all(tab >= tg[None, :] / ratio - 1e-9)
    assert np.all(np.diff(tab, axis=1) > 0)


def test_axle_loss_map_matches_vecto_formula(vecto_driveline):
    a = dl.axle_table(vecto_driveline, 2100.0, 2300.0, 320.0)
    w, tg, tab = a
    rng = np.random.default_rng(3)
    ws = rng.uniform(0.0, w[-1], 4000)
    ts = rng.uniform(tg[0], tg[-1], 4000)
    got = np.array([compiled.bilinear(w, tg, tab, x, y) for x, y in zip(ws, ts)])
    want = formula_t_in(ws, ts, 2.59, AXLE)
    assert np.max(np.abs(got - want)) < 0.5       # the kink at T_in = 0 included
    # the grid stays inside the map (T_in -5000..35000): no loss-free jump at its edges
    assert tg[-1] == pytest.approx((35000 - 40 - 0.015 * 35000) * 2.59, rel=1e-6)
    assert tg[0] == pytest.approx((-5000 - 40 - 0.015 * 5000) * 2.59, rel=1e-6)
    assert np.all(np.diff(tab, axis=1) > 0)
    # beyond it, bilinear continues the map's losses linearly
    assert dl.bilinear(w, tg, tab, 100.0, 95000.0) == pytest.approx(
        formula_t_in(100.0, 95000.0, 2.59, AXLE), abs=0.01)


def test_grid_error_against_exact_triangulation(vtlm, vecto_driveline):
    """Bilinear on the table vs VECTO's triangle interpolation itself, kinks included."""
    g = dl.gear_tables(vecto_driveline, 2100.0, 2300.0, 320.0)
    a = dl.axle_table(vecto_driveline, 2100.0, 2300.0, 320.0)
    rng = np.random.default_rng(11)
    cases = [(vtlm["indirect"], 14.93, g.speed_grid_radps, g.torque_out_grid_nm[0], g.table_nm[0]),
             (vtlm["direct"], 1.0, g.speed_grid_radps, g.torque_out_grid_nm[11], g.table_nm[11]),
             (vtlm["axle"], 2.59, *a)]
    for pts, ratio, w, tg, tab in cases:
        # VECTO's lookup written out independently (notes Sect. 4.4) with scipy
        xy = np.column_stack([pts[:, 0] * RPM, (pts[:, 1] - pts[:, 2]) * ratio])
        interp = LinearNDInterpolator(Delaunay(xy), pts[:, 1])
        ws = rng.uniform(0.0, w[-1], 3000)
        ts = rng.uniform(tg[0], tg[-1], 3000)
        exact = interp(ws, ts)
        exact = np.maximum(np.where(np.isnan(exact), ts / ratio, exact), ts / ratio)
        got = np.array([dl.bilinear(w, tg, tab, x, y) for x, y in zip(ws, ts)])
        assert np.max(np.abs(got - exact)) < 0.5


def test_loss_map_outside_is_lossless(vtlm):
    w = np.array([1000 * RPM, 3000 * RPM])         # 3000 rpm lies outside the map
    t = np.array([-30000.0, 10000.0, 60000.0])       # -30 kNm and 60 kNm lie outside too
    tab = dl.loss_map_table(vtlm["indirect"], 14.93, w, t)
    assert tab[1, 1] == pytest.approx(10000 / 14.93)
    assert tab[0, 0] == pytest.approx(-30000 / 14.93)
    assert tab[0, 2] == pytest.approx(60000 / 14.93)
    assert tab[0, 1] == pytest.approx(formula_t_in(1000 * RPM, 10000.0, 14.93, INDIRECT))


def test_inverse_on_vecto_gear_table(vecto_driveline):
    g = dl.gear_tables(vecto_driveline, 2100.0, 2300.0, 320.0)
    w, tg, tab = g.speed_grid_radps, g.torque_out_grid_nm[3], g.table_nm[3]
    for x, t_in in ((70.0, 2000.0), (130.0, -250.0), (200.0, 30.0), (230.0, 2700.0)):
        t_out = compiled.inverse_torque(w, tg, tab, x, t_in)
        assert dl.bilinear(w, tg, tab, x, t_out) == pytest.approx(t_in, abs=1e-8)
    # 2000 N m in gear 4 at 1200 rpm: output below the loss-free 2000 x 7.04
    t_out = dl.inverse_torque(w, tg, tab, 1200 * RPM, 2000.0)
    assert t_out == pytest.approx((2000 - (5.06 + 0.00506 * 1200 + 0.02 * 2000)) * 7.04)


def test_bad_loss_map_raises():
    with pytest.raises(HatsimInputError):
        dl.loss_map_table([[0, 0, 1], [100, 0, 1]], 2.0, [0.0, 1.0], [0.0, 1.0])
    with pytest.raises(HatsimInputError):
        dl.loss_map_table([[0, 0, 1], [100, 0, 1], [0, 100, -1]], 2.0, [0.0], [0.0])


def test_speeds_beyond_the_map_hold_its_losses(vecto_driveline):
    g = dl.gear_tables(vecto_driveline, 2100.0 * 1.25, 2300.0, 320.0)
    w, tg, tab = g.speed_grid_radps, g.torque_out_grid_nm[0], g.table_nm[0]
    assert w[-1] == pytest.approx(2625 * RPM)
    ts = np.array([-3000.0, 10000.0, 30000.0])
    want = formula_t_in(2100 * RPM, ts, 14.93, INDIRECT)     # the map's last speed
    beyond = [dl.bilinear(w, tg, tab, x, t) for x, t in zip((2200 * RPM, 2400 * RPM, 1e4), ts)]
    np.testing.assert_allclose(beyond, want, atol=1e-9)
    # 2100 rpm is not a node here (62.5 rpm steps): the last cell blends in the held value
    at_edge = [dl.bilinear(w, tg, tab, 2100 * RPM, t) for t in ts]
    np.testing.assert_allclose(at_edge, want, atol=0.1)


_cell_left = numba.njit(cache=True)(dl.cell_left)


@settings(max_examples=300, deadline=None)
@given(n=st.integers(2, 60), uneven=st.booleans(), seed=st.integers(0, 2**31 - 1),
       where=st.sampled_from(["node", "inside", "outside", "random"]))
def test_cell_left_is_the_binary_searchs_cell(n, uneven, seed, where):
    """The guessed-then-checked cell is np.searchsorted's, clamped, on even and uneven
    grids, at the nodes themselves, between them and beyond the grid."""
    rng = np.random.default_rng(seed)
    grid = (np.cumsum(rng.uniform(0.1, 3.0, n)) if uneven
            else np.linspace(-rng.uniform(1, 500), rng.uniform(1, 500), n))
    if where == "node":
        xs = grid.copy()
    elif where == "inside":
        xs = rng.uniform(grid[0], grid[-1], 50)
    elif where == "outside":
        xs = np.r_[grid[0] - rng.uniform(0, 10, 5), grid[-1] + rng.uniform(0, 10, 5)]
    else:
        xs = np.r_[rng.normal(grid.mean(), grid.std() + 1, 50), np.nextafter(grid, np.inf),
                   np.nextafter(grid, -np.inf)]
    for x in xs:
        want = min(max(int(np.searchsorted(grid, x)) - 1, 0), n - 2)
        assert _cell_left(grid, float(x)) == want, (grid, x)
    assert _cell_left(grid, np.nan) == n - 2            # NaN: the search's last cell
