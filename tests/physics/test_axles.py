"""Tests of hatsim.physics.axles: normal axle loads of the tractor-semitrailer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hatsim.errors import HatsimInputError
from hatsim.physics.axles import (AxleLoads, adhesion_limit, aero_split, axle_geometry,
                                  axle_loads, axle_loads_for_truck, static_axle_loads)
from hatsim.vehicle import cob2021, generic_40t

G = 9.81


def fl(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def geometries(draw):
    """Masses and geometry in the ranges vehicle.py allows, fifth wheel not behind axle 2 and
    trailer centre of gravity above the kingpin (the usual truck)."""
    l = draw(fl(2.5, 6.0))
    b1 = draw(fl(0.2, 0.9)) * l
    h1 = draw(fl(0.5, 1.5))
    x5 = draw(fl(0.6, 1.0)) * l
    h5 = draw(fl(0.9, 1.3))
    lt = draw(fl(4.0, 12.0))
    c = draw(fl(0.2, 0.9)) * lt
    h2 = h5 + draw(fl(0.1, 1.5))
    m1 = draw(fl(5000.0, 12000.0))
    m2 = draw(fl(5000.0, 35000.0))
    return (m1, m2, l, b1, h1, x5, h5, lt, c, h2)


GEOM_40T = axle_geometry(generic_40t())
AERO_H = generic_40t().aero.centre_of_pressure_height_m


def loads(geom, slope=0.0, a=0.0, d1=0.0, d2=0.0, ha=2.0, x3=0.0):
    return axle_loads(*geom, slope, a, d1, d2, ha, G, x3)


# --- vertical balance -----------------------------------------------------------------------

@settings(max_examples=200, deadline=None)
@given(geom=geometries(), slope=fl(-0.15, 0.15), a=fl(-6.0, 3.0), d1=fl(-2000, 6000),
       d2=fl(-2000, 6000), ha=fl(0.5, 4.0), x3=fl(-80e3, 80e3))
def test_normal_loads_carry_the_normal_weight(geom, slope, a, d1, d2, ha, x3):
    # No aerodynamic lift: the road carries m g cos(theta) exactly, whatever the rest does.
    n1, n2, n3, fz, fx = loads(geom, slope, a, d1, d2, ha, x3)
    m = geom[0] + geom[1]
    assert n1 + n2 + n3 == pytest.approx(m * G * math.cos(slope), rel=1e-9)
    # The trailer's vertical balance, and the tractor's.
    assert n3 + fz == pytest.approx(geom[1] * G * math.cos(slope), rel=1e-9)
    assert n1 + n2 - fz == pytest.approx(geom[0] * G * math.cos(slope), rel=1e-9, abs=1e-6)


@settings(max_examples=100, deadline=None)
@given(geom=geometries())
def test_static_loads_sum_to_weight(geom):
    n1, n2, n3, fz, fx = loads(geom)
    assert n1 + n2 + n3 == pytest.approx((geom[0] + geom[1]) * G, rel=1e-12)
    assert fx == 0.0
    assert min(n1, n2, n3, fz) > 0.0


@settings(max_examples=200, deadline=None)
@given(geom=geometries(), slope=fl(-0.15, 0.15), a=fl(-6.0, 3.0), d1=fl(-2000, 6000),
       d2=fl(-2000, 6000), ha=fl(0.5, 4.0), x3=fl(-80e3, 80e3))
def test_moment_balances_independent_forms(geom, slope, a, d1, d2, ha, x3):
    # Check against moment balances about other points than those the code uses.
    m1, m2, l, b1, h1, x5, h5, lt, c, h2 = geom
    n1, n2, n3, fz, fx = loads(geom, slope, a, d1, d2, ha, x3)
    gc, along = G * math.cos(slope), a + G * math.sin(slope)
    scale = (m1 + m2) * G * 10.0
    # Whole truck about the axle-3 contact point (x = 0); the kingpin is at x = lt, axle 1 at
    # lt + x5, axle 2 at lt + x5 - l. Internal kingpin forces and road-level tyre forces drop out.
    m_whole = (n1 * (lt + x5) + n2 * (lt + x5 - l) - m1 * gc * (lt + x5 - b1)
               - m2 * gc * (lt - c) + (h1 * m1 + h2 * m2) * along + ha * (d1 + d2))
    assert abs(m_whole) < 1e-9 * scale
    # Trailer about the kingpin: N3 = [c m2 g cos + (h2 - h5) m2 A + (ha - h5) D2 + h5 X3] / lt.
    n3_kp = (c * m2 * gc + (h2 - h5) * m2 * along + (ha - h5) * d2 + h5 * x3) / lt
    assert abs(n3 - n3_kp) < 1e-9 * scale
    # Trailer along the road.
    assert fx == pytest.approx(m2 * along + d2 - x3, rel=1e-12, abs=1e-6)


# --- hand-derived values --------------------------------------------------------------------

# A simple truck, g = 9.81 replaced by round numbers in the checks below:
#   tractor m1 = 1000 kg, wheelbase l = 4 m, CoG midway (b1 = 2 m) at h1 = 1 m,
#   fifth wheel right over axle 2 (x5 = l = 4 m) at h5 = 1 m;
#   trailer m2 = 2000 kg, kingpin to axle Lt = 10 m, CoG midway (c = 5 m) at h2 = 2 m.
SIMPLE = (1000.0, 2000.0, 4.0, 2.0, 1.0, 4.0, 1.0, 10.0, 5.0, 2.0)


def test_hand_static():
    # g = 10. Trailer CoG midway between kingpin and axle: the kingpin and axle 3 each carry
    # half the trailer weight, Fz = N3 = 2000 * 10 / 2 = 10 000 N. The fifth wheel is over
    # axle 2, so the kingpin load all goes to axle 2; the tractor CoG is midway, so
    # N1 = 1000 * 10 / 2 = 5000 N and N2 = 5000 + 10 000 = 15 000 N.
    n1, n2, n3, fz, fx = axle_loads(*SIMPLE, 0.0, 0.0, 0.0, 0.0, 2.0, 10.0)
    assert (n1, n2, n3, fz, fx) == pytest.approx((5000.0, 15000.0, 10000.0, 10000.0, 0.0))


def test_hand_acceleration():
    # g = 10, a = 1 m/s^2, flat, no drag. Drawbar pull Fx = m2 a = 2000 N.
    # Trailer about axle 3: 10 Fz = 5 * 20 000 - h2 m2 a + h5 Fx = 100 000 - 4000 + 2000
    #   -> Fz = 9800 N, N3 = 20 000 - 9800 = 10 200 N (200 N moved onto the trailer axle:
    #   (h2 - h5) m2 a / Lt = 1 * 2000 / 10).
    # Tractor about axle 2: 4 N1 = 2 * 10 000 - h1 m1 a + 0 * Fz - h5 Fx = 20 000 - 1000 - 2000
    #   -> N1 = 4250 N, N2 = 10 000 + 9800 - 4250 = 15 550 N.
    n1, n2, n3, fz, fx = axle_loads(*SIMPLE, 0.0, 1.0, 0.0, 0.0, 2.0, 10.0)
    assert (n1, n2, n3, fz, fx) == pytest.approx((4250.0, 15550.0, 10200.0, 9800.0, 2000.0))


def test_hand_drag_and_trailer_drive():
    # g = 10, a = 0, flat; drag 500 N on each body at ha = 3 m; the e-axle pushes with
    # X3 = 1000 N. Fx = 0 + 500 - 1000 = -500 N (the trailer pushes the tractor).
    # Trailer: 10 Fz = 100 000 - 3 * 500 + 1 * (-500) = 98 000 -> Fz = 9800, N3 = 10 200 N.
    # Tractor: 4 N1 = 20 000 - 3 * 500 + 0 - 1 * (-500) = 19 000 -> N1 = 4750 N,
    #   N2 = 10 000 + 9800 - 4750 = 15 050 N.
    n1, n2, n3, fz, fx = axle_loads(*SIMPLE, 0.0, 0.0, 500.0, 500.0, 3.0, 10.0, 1000.0)
    assert (n1, n2, n3, fz, fx) == pytest.approx((4750.0, 15050.0, 10200.0, 9800.0, -500.0))


def test_hand_grade():
    # g = 10, theta = atan(3/4): cos = 0.8, sin = 0.6, so A = g sin = 6 m/s^2 at rest.
    # Fx = 2000 * 6 = 12 000 N. Trailer: 10 Fz = 5 * 2000 * 8 - 2 * 12 000 + 1 * 12 000
    #   = 80 000 - 12 000 -> Fz = 6800, N3 = 16 000 - 6800 = 9200 N.
    # Tractor: 4 N1 = 2 * 1000 * 8 - 1 * 1000 * 6 - 1 * 12 000 = -2000 -> N1 = -500 N
    #   (the steer axle would lift on such a grade; the model reports it, unclipped),
    #   N2 = 8000 + 6800 + 500 = 15 300 N.
    n1, n2, n3, fz, fx = axle_loads(*SIMPLE, math.atan2(3.0, 4.0), 0.0, 0.0, 0.0, 2.0, 10.0)
    assert (n1, n2, n3, fz, fx) == pytest.approx((-500.0, 15300.0, 9200.0, 6800.0, 12000.0))


# --- load transfer --------------------------------------------------------------------------

@settings(max_examples=150, deadline=None)
@given(geom=geometries(), slope=fl(0.005, 0.10), a=fl(0.05, 2.0))
def test_climb_and_acceleration_move_load_rearwards(geom, slope, a):
    n1_0, _, n3_0, _, _ = loads(geom)
    # Climbing at constant speed: the total normal load falls with cos(theta), the steer axle
    # loses absolutely and the trailer axle gains (tan(theta) < (h2 - h5)/c holds here).
    c, h5, h2 = geom[8], geom[6], geom[9]
    n1, _, n3, _, _ = loads(geom, slope=slope)
    assert n1 < n1_0
    if math.tan(slope) < (h2 - h5) / c:
        assert n3 > n3_0
    # Forward acceleration on the flat.
    n1, _, n3, _, _ = loads(geom, a=a)
    assert n1 < n1_0 and n3 > n3_0
    # Braking: the opposite.
    n1, _, n3, _, _ = loads(geom, a=-a)
    assert n1 > n1_0 and n3 < n3_0


@settings(max_examples=100, deadline=None)
@given(geom=geometries(), slope=fl(0.005, 0.3))
def test_climb_shifts_load_share_rearwards(geom, slope):
    # As shares of the normal weight, the steer axle always loses and the trailer axle gains.
    n = loads(geom)
    s = loads(geom, slope=slope)
    tot0, tot = sum(n[:3]), sum(s[:3])
    assert s[0] / tot < n[0] / tot0
    assert s[2] / tot > n[2] / tot0


def test_generic_40t_climb_brake_drag():
    t = generic_40t()
    n1_0, n2_0, n3_0, _, _ = static_axle_loads(t)
    for grade in (0.03, 0.06):
        n1, n2, n3, _, _ = axle_loads_for_truck(t, math.atan(grade), 0.0, 0.0)
        assert n1 < n1_0 and n3 > n3_0
    n1, _, n3, _, _ = axle_loads_for_truck(t, 0.0, 1.0, 0.0)
    assert n1 < n1_0 and n3 > n3_0
    n1, _, n3, _, _ = axle_loads_for_truck(t, 0.0, -3.0, 0.0)
    assert n1 > n1_0 and n3 < n3_0
    for share in (0.0, 0.5, 1.0):
        n1, _, n3, _, fx = axle_loads_for_truck(t, 0.0, 0.0, 2000.0, share)
        assert n1 < n1_0 and n3 >= n3_0
        assert fx == pytest.approx(2000.0 * share)
    # An e-axle pushing the trailer puts load on the trailer axle (kingpin above the road).
    n1, _, n3, _, fx = axle_loads_for_truck(t, 0.0, 0.0, 0.0, trailer_tyre_force_n=30e3)
    assert n3 > n3_0 and fx == pytest.approx(-30e3)


# --- presets and conveniences ---------------------------------------------------------------

def test_generic_40t_static_loads_plausible():
    t = generic_40t()
    s = static_axle_loads(t)
    assert isinstance(s, AxleLoads)
    kg = [v / t.gravity_mps2 for v in s[:3]]
    assert sum(kg) == pytest.approx(40000.0)
    # Current preset geometry gives about 5.85 t / 10.2 t / 23.9 t; each axle must stay within
    # the EU limits (drive 11.5 t, tri-axle 24 t) and the steer axle carry a sensible load.
    assert 5000.0 < kg[0] < 8000.0
    assert 9000.0 < kg[1] <= 11500.0
    assert 20000.0 < kg[2] <= 24000.0
    assert s.kingpin_fx_n == 0.0
    assert set(s._asdict()) == {"n1_n", "n2_n", "n3_n", "kingpin_fz_n", "kingpin_fx_n"}


def test_cob2021_static_loads_sum():
    t = cob2021()
    assert sum(static_axle_loads(t)[:3]) == pytest.approx(t.mass_kg * t.gravity_mps2)


def test_axle_geometry_order():
    t = generic_40t()
    geom = axle_geometry(t)
    assert len(geom) == 10 and all(isinstance(v, float) for v in geom)
    tr, tl = t.tractor, t.trailer
    assert geom == (tr.mass_kg, tl.mass_kg, tr.wheelbase_m, tr.cog_from_front_axle_m,
                    tr.cog_height_m, tr.fifth_wheel_from_front_axle_m, tr.fifth_wheel_height_m,
                    tl.kingpin_to_axle_m, tl.cog_from_kingpin_m, tl.cog_height_m)
    ref = axle_loads_for_truck(t, 0.02, 0.3, 1500.0, 0.5)
    d1, d2 = aero_split(1500.0, 0.5)
    direct = axle_loads(*geom, 0.02, 0.3, d1, d2, t.aero.centre_of_pressure_height_m,
                        t.gravity_mps2)
    assert tuple(ref) == pytest.approx(direct)


def test_vectorised_over_route():
    t = generic_40t()
    slope = np.linspace(-0.05, 0.05, 11)
    accel = np.linspace(-1.0, 1.0, 11)
    drag = np.full(11, 1800.0)
    out = axle_loads_for_truck(t, slope, accel, drag)
    assert all(isinstance(v, np.ndarray) and v.shape == (11,) for v in out)
    for i in (0, 5, 10):
        one = axle_loads_for_truck(t, float(slope[i]), float(accel[i]), 1800.0)
        assert all(isinstance(v, float) for v in one)
        assert [v[i] for v in out] == pytest.approx(list(one), rel=1e-12)
    # Broadcasting a scalar against an array works too.
    out = axle_loads_for_truck(t, slope, 0.0, 0.0)
    assert out.n1_n.shape == (11,)


def test_aero_split_and_validation():
    assert aero_split(1000.0) == (500.0, 500.0)
    assert aero_split(1000.0, 0.25) == (750.0, 250.0)
    with pytest.raises(HatsimInputError, match="trailer_share"):
        aero_split(1000.0, 1.5)
    with pytest.raises(HatsimInputError):
        axle_loads_for_truck(generic_40t(), 0.0, 0.0, 1000.0, -0.1)


def test_adhesion_limit():
    assert adhesion_limit(100e3, 0.8) == pytest.approx(80e3)
    n = np.array([0.0, 50e3, 100e3, -10.0])
    assert adhesion_limit(n, 0.5) == pytest.approx([0.0, 25e3, 50e3, 0.0])


# --- numba ----------------------------------------------------------------------------------

def test_numba_matches_python():
    numba = pytest.importorskip("numba")
    jit_loads = numba.njit(axle_loads)
    jit_adhesion = numba.njit(adhesion_limit)
    cases = [
        (GEOM_40T, 0.0, 0.0, 0.0, 0.0, AERO_H, G, 0.0),
        (GEOM_40T, 0.03, 0.5, 900.0, 900.0, AERO_H, G, 20e3),
        (GEOM_40T, -0.05, -3.0, 400.0, 1200.0, AERO_H, 9.80665, -40e3),
        (SIMPLE, math.atan2(3.0, 4.0), 0.0, 0.0, 0.0, 2.0, 10.0, 0.0),
    ]
    for geom, *rest in cases:
        py = axle_loads(*geom, *rest)
        nb = jit_loads(*geom, *rest)
        assert isinstance(nb, tuple) and len(nb) == 5
        assert nb == pytest.approx(py, rel=1e-12, abs=1e-9)
    # The defaults (g = 9.81, X3 = 0) compile too, and *geometry works inside a kernel.
    assert jit_loads(*GEOM_40T, 0.01, 0.2, 800.0, 800.0, AERO_H) == pytest.approx(
        axle_loads(*GEOM_40T, 0.01, 0.2, 800.0, 800.0, AERO_H))

    @numba.njit
    def kernel(geom, slope, a):
        return jit_loads(*geom, slope, a, 0.0, 0.0, 2.0)

    assert kernel(GEOM_40T, 0.02, 0.1) == pytest.approx(
        axle_loads(*GEOM_40T, 0.02, 0.1, 0.0, 0.0, 2.0))
    assert jit_adhesion(1000.0, 0.8) == pytest.approx(800.0)
