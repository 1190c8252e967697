"""The e-axle motor: loss model, map fit, ratings and thermal limit (hatsim.physics.emotor)."""

from __future__ import annotations

import math
import re

import numba
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hatsim.errors import HatsimInputError
from hatsim.physics import emotor as em

RPM = np.pi / 30.0

# hand-checkable coefficients: k0..k4 and the field-weakening speed
HAND = np.array([100.0, 2.0, 0.01, 0.5, 0.001, 200.0])

MOTOR = em.default_motor()
C = MOTOR.loss
W_B = em.DEFAULT_PEAK_POWER_W / em.DEFAULT_PEAK_TORQUE_NM
W_MAX = em.DEFAULT_MAX_SPEED_RPM * RPM
T_PK, P_PK = em.DEFAULT_PEAK_TORQUE_NM, em.DEFAULT_PEAK_POWER_W
T_CT, P_CT = em.DEFAULT_CONT_TORQUE_NM, em.DEFAULT_CONT_POWER_W

finite = dict(allow_nan=False, allow_infinity=False)


def map_points(coeffs, n_speed=25, n_torque=21, generating=True):
    """A synthetic efficiency map of the model inside the peak envelope: motoring points as
    P_mech / P_el, generating ones as P_el / P_mech (where they return power)."""
    w = np.linspace(0.02, 1.0, n_speed) * W_MAX
    t_max = np.minimum(T_PK, P_PK / w)
    frac = np.linspace(0.05, 1.0, n_torque)
    ww = np.repeat(w, n_torque)
    tt = (t_max[:, None] * frac[None, :]).ravel()
    if generating:
        ww, tt = np.r_[ww, ww], np.r_[tt, -tt]
    pe = em.electric_power(coeffs, tt, ww)
    pm = tt * ww
    eta = np.where(pm > 0, pm / pe, pe / pm)
    keep = eta > 0
    return tt[keep], ww[keep], eta[keep]


# --------------------------------------------------------------------------------------------
# Loss model and DC power: hand values
# --------------------------------------------------------------------------------------------

def test_loss_hand_values_below_field_weakening():
    # 100 + 2*100 + 0.01*100^2 + 0.5*100 + 0.001*100^2
    assert em.loss_power(HAND, 100.0, 100.0) == pytest.approx(460.0, rel=1e-15)
    assert em.electric_power(HAND, 100.0, 100.0) == pytest.approx(10460.0, rel=1e-15)
    # generating: the same loss, less power back than the shaft gives
    assert em.loss_power(HAND, -100.0, 100.0) == pytest.approx(460.0, rel=1e-15)
    assert em.electric_power(HAND, -100.0, 100.0) == pytest.approx(-9540.0, rel=1e-15)
    # reversing: symmetric in the signs
    assert em.electric_power(HAND, -100.0, -100.0) == pytest.approx(10460.0, rel=1e-15)
    # standstill: standby and copper only
    assert em.loss_power(HAND, 100.0, 0.0) == pytest.approx(100 + 200 + 100, rel=1e-15)
    assert em.loss_power(HAND, 0.0, 0.0) == 100.0


def test_loss_hand_values_in_field_weakening():
    # omega = 2 omega_fw: current per torque doubles, T_eq = 200
    # 100 + 2*200 + 0.01*200^2 + 0.5*400 + 0.001*400^2
    assert em.loss_power(HAND, 100.0, 400.0) == pytest.approx(1260.0, rel=1e-15)
    assert em.electric_power(HAND, 100.0, 400.0) == pytest.approx(41260.0, rel=1e-15)
    no_fw = HAND.copy()
    no_fw[em.L_FW_SPEED_RADPS] = np.inf
    assert em.loss_power(no_fw, 100.0, 400.0) == pytest.approx(760.0, rel=1e-15)


def test_losses_constant_along_the_power_envelope():
    """Above base speed the current, hence the current-driven losses, stay at their
    base-speed value along constant power."""
    w = np.linspace(W_B, W_MAX, 7)
    speed_part = C[em.L_K3] * w + C[em.L_K4] * w ** 2
    current_part = em.loss_power(C, P_PK / w, w) - speed_part
    np.testing.assert_allclose(current_part, current_part[0], rtol=1e-13)


def test_loss_works_on_arrays():
    t = np.array([[100.0, -100.0], [100.0, 0.0]])
    w = np.array([[100.0, 100.0], [400.0, 0.0]])
    np.testing.assert_allclose(em.loss_power(HAND, t, w), [[460, 460], [1260, 100]], rtol=1e-15)


@given(st.floats(-2 * T_PK, 2 * T_PK, **finite), st.floats(-1.2 * W_MAX, 1.2 * W_MAX, **finite))
def test_electric_minus_mechanical_is_the_loss(t, w):
    p_el = em.electric_power(C, t, w)
    loss = em.loss_power(C, t, w)
    assert loss >= C[em.L_K0] > 0
    assert p_el - t * w == pytest.approx(loss, rel=1e-12, abs=1e-9)
    if t * w > 0:                                  # motoring draws more than it gives
        assert p_el > t * w
    elif t * w < 0 and p_el < 0:                   # generating returns less than it takes
        assert abs(p_el) < abs(t * w)


def test_efficiency_both_ways():
    # hand: 10000 / 10460 motoring, 9540 / 10000 generating
    assert em.efficiency(HAND, 100.0, 100.0) == pytest.approx(10000 / 10460, rel=1e-15)
    assert em.efficiency(HAND, -100.0, 100.0) == pytest.approx(0.954, rel=1e-15)
    assert em.efficiency(HAND, 0.0, 100.0) == 0.0
    assert em.efficiency(HAND, -1.0, 1.0) == 0.0        # braking too gently returns nothing
    got = em.efficiency(HAND, np.array([100.0, -100.0]), 100.0)
    np.testing.assert_allclose(got, [10000 / 10460, 0.954], rtol=1e-15)


# --------------------------------------------------------------------------------------------
# Fit to an efficiency map
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("coeffs", [C, np.array([150.0, 0.8, 0.02, 3.0, 0.004, W_B])],
                         ids=["default", "other"])
def test_fit_recovers_the_coefficients_exactly(coeffs):
    t, w, eta = map_points(coeffs)
    fit = em.fit_loss_model(t, w, eta, field_weakening_speed_radps=coeffs[em.L_FW_SPEED_RADPS])
    np.testing.assert_allclose(fit.coeffs, coeffs, rtol=1e-8)
    assert fit.coeffs.shape == (em.N_LOSS,)
    assert fit.rms_w < 1e-6


def test_fit_estimates_the_base_speed_from_the_envelope():
    t, w, eta = map_points(C)
    fit = em.fit_loss_model(t, w, eta)
    assert fit.coeffs[em.L_FW_SPEED_RADPS] == pytest.approx(W_B, rel=1e-12)
    np.testing.assert_allclose(fit.coeffs, C, rtol=1e-8)


def test_fit_motoring_points_only():
    t, w, eta = map_points(C, generating=False)
    fit = em.fit_loss_model(t, w, eta, field_weakening_speed_radps=W_B)
    np.testing.assert_allclose(fit.coeffs, C, rtol=1e-8)


def test_fit_without_field_weakening():
    c = C.copy()
    c[em.L_FW_SPEED_RADPS] = np.inf
    t, w, eta = map_points(c)
    fit = em.fit_loss_model(t, w, eta, field_weakening_speed_radps=np.inf)
    np.testing.assert_allclose(fit.coeffs, c, rtol=1e-8)


def test_fit_unweighted_recovers_the_coefficients_exactly():
    t, w, eta = map_points(C)
    fit = em.fit_loss_model(t, w, eta, field_weakening_speed_radps=W_B, weighting="none")
    np.testing.assert_allclose(fit.coeffs, C, rtol=1e-8)


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_fit_of_a_noisy_map(seed):
    """Efficiencies read off a map to about 0.2 %: the fit's losses stay close to the true
    ones, its RMS error is the noise's, its efficiencies are within a fraction of the noise
    of the true ones."""
    rng = np.random.default_rng(seed)
    t, w, eta = map_points(C)
    noisy = eta + rng.normal(0.0, 0.002, eta.size)
    fit = em.fit_loss_model(t, w, noisy, field_weakening_speed_radps=W_B)
    assert np.all(fit.coeffs >= 0)
    pm = t * w
    loss_noisy = np.where(pm > 0, pm * (1 / noisy - 1), -pm * (1 - noisy))
    noise_rms = np.sqrt(np.mean((loss_noisy - em.loss_power(C, t, w)) ** 2))
    assert fit.rms_w == pytest.approx(noise_rms, rel=0.05)
    err = em.loss_power(fit.coeffs, t, w) - em.loss_power(C, t, w)
    assert np.sqrt(np.mean(err ** 2)) < 0.2 * noise_rms
    assert np.abs(em.efficiency(fit.coeffs, t, w) - eta).max() < 0.005
    assert np.sqrt(np.mean((em.efficiency(fit.coeffs, t, w) - eta) ** 2)) < 0.0005
    np.testing.assert_allclose(fit.coeffs[:5], C[:5], rtol=0.08)


@pytest.mark.parametrize("bad, field", [
    (dict(efficiency=[0.9, 0.9, 1.2, 0.9, 0.9]), "efficiency"),
    (dict(efficiency=[0.9, 0.9, 0.0, 0.9, 0.9]), "efficiency"),
    (dict(torque_nm=[100, 0, 300, 400, 500]), "torque_nm"),
    (dict(speed_radps=[100, 200, np.nan, 400, 500]), "speed_radps"),
    (dict(efficiency=[0.9, 0.9, 0.9, 0.9]), "efficiency"),
    (dict(torque_nm=[1.0, 2.0], speed_radps=[1.0, 2.0], efficiency=[0.9, 0.9]), "efficiency"),
    (dict(weighting="relative"), "weighting"),
])
def test_fit_rejects_bad_maps(bad, field):
    args = dict(torque_nm=[100, 200, 300, 400, 500], speed_radps=[100, 200, 300, 400, 500],
                efficiency=[0.9, 0.92, 0.94, 0.95, 0.93])
    args.update(bad)
    with pytest.raises(HatsimInputError) as exc:
        em.fit_loss_model(**args)
    assert exc.value.field == field


# --------------------------------------------------------------------------------------------
# The default motor: what the module docstring says
# --------------------------------------------------------------------------------------------

def test_default_ratings():
    rt = MOTOR.ratings
    assert rt[em.R_CONT_POWER_W] == 210e3 and rt[em.R_PEAK_POWER_W] == 350e3
    assert rt[em.R_PEAK_TORQUE_NM] == 1350.0 and rt[em.R_CONT_TORQUE_NM] == 810.0
    assert rt[em.R_MAX_SPEED_RADPS] == pytest.approx(11000 * RPM, rel=1e-15)
    assert rt[em.R_PEAK_BASE_SPEED_RADPS] == pytest.approx(259.26, abs=0.005)
    assert rt[em.R_CONT_BASE_SPEED_RADPS] == pytest.approx(rt[em.R_PEAK_BASE_SPEED_RADPS],
                                                           rel=1e-15)
    assert rt[em.R_PEAK_BASE_SPEED_RADPS] / RPM == pytest.approx(2476, abs=0.5)
    assert W_MAX / W_B == pytest.approx(4.44, abs=0.005)     # constant-power speed ratio
    assert MOTOR.thermal[em.TH_PEAK_DURATION_S] == 30.0


def test_default_efficiency_at_the_continuous_rating():
    assert em.efficiency(C, T_CT, W_B) == pytest.approx(0.950, abs=1e-12)
    assert em.loss_power(C, T_CT, W_B) == pytest.approx(11052.6, abs=0.05)


def test_default_best_point():
    # the analytic best point: base speed, copper losses = load-independent losses
    s_b = C[em.L_K0] + C[em.L_K3] * W_B + C[em.L_K4] * W_B ** 2
    t_best = math.sqrt(s_b / C[em.L_K2])
    assert em.efficiency(C, t_best, W_B) == pytest.approx(0.970, abs=1e-12)
    assert t_best == pytest.approx(238.4, abs=0.05)
    assert t_best * W_B == pytest.approx(61.8e3, abs=50)
    # and it is the best over the whole peak envelope, motoring and generating
    w = np.linspace(1.0, W_MAX, 1200)[:, None]
    t = np.linspace(1.0, T_PK, 1200)[None, :]
    inside = t <= np.minimum(T_PK, P_PK / w)
    for sign in (1.0, -1.0):
        eta = np.where(inside, em.efficiency(C, sign * t, w), 0.0)
        assert eta.max() <= 0.970 + 1e-12
    eta = np.where(inside, em.efficiency(C, t, w), 0.0)
    assert eta.max() == pytest.approx(0.970, abs=2e-5)


def test_default_loss_split_and_consequences():
    p_el = P_CT / 0.95
    assert C[em.L_K0] == 300.0
    assert C[em.L_K1] * T_CT == pytest.approx(0.005 * p_el, rel=1e-13)      # inverter share
    speed_linear = C[em.L_K3] * W_B
    speed_square = C[em.L_K4] * W_B ** 2
    assert speed_linear / (speed_linear + speed_square) == pytest.approx(0.75, rel=1e-13)
    assert C[em.L_K3] * 3 * W_B == pytest.approx(C[em.L_K4] * (3 * W_B) ** 2, rel=1e-13)
    # the docstring's table (rounded)
    np.testing.assert_allclose(C[:5], [300, 1.3645, 0.013952, 1.4270, 0.0018348], rtol=5e-5)
    assert C[em.L_K2] * T_CT ** 2 == pytest.approx(9.15e3, abs=10)
    assert speed_linear == pytest.approx(370, abs=0.5)
    assert speed_square == pytest.approx(123, abs=0.5)
    # peak rating, time constant, drag
    assert em.efficiency(C, T_PK, W_B) == pytest.approx(0.926, abs=5e-4)
    assert em.loss_power(C, T_PK, W_B) == pytest.approx(28.1e3, abs=50)
    assert MOTOR.thermal[em.TH_TAU_S] == pytest.approx(60.0, abs=0.1)
    assert em.loss_power(C, 0.0, 7400 * RPM) == pytest.approx(2.5e3, abs=10)
    assert em.loss_power(C, 0.0, W_MAX) == pytest.approx(0.0125 * P_PK, rel=0.001)
    # 85 km/h on a 16:1 e-axle with 0.488 m wheels is about 7 400 rpm
    assert 85 / 3.6 / 0.488 * 16 / RPM == pytest.approx(7400, rel=0.002)


def test_a_lower_best_point_means_more_drag():
    c = em._default_loss_coeffs(efficiency_best=0.965)
    s_b = c[em.L_K0] + c[em.L_K3] * W_B + c[em.L_K4] * W_B ** 2
    assert em.efficiency(c, math.sqrt(s_b / c[em.L_K2]), W_B) == pytest.approx(0.965, abs=1e-12)
    assert em.efficiency(c, T_CT, W_B) == pytest.approx(0.950, abs=1e-12)
    assert em.loss_power(c, 0.0, 7400 * RPM) == pytest.approx(4.4e3, abs=20)


def test_default_tables_layout():
    assert MOTOR._fields == ("loss", "ratings", "thermal")
    for a, n in zip(MOTOR, (em.N_LOSS, em.N_RATINGS, em.N_THERMAL)):
        assert a.dtype == np.float64 and a.shape == (n,) and a.flags.c_contiguous
        assert not a.flags.writeable


# --------------------------------------------------------------------------------------------
# Envelopes
# --------------------------------------------------------------------------------------------

def test_envelopes_hand_values():
    cool, hot = 0.0, 1.0
    assert em.torque_limits(MOTOR, 0.0, cool) == (T_PK, T_PK)
    assert em.torque_limits(MOTOR, 100.0, cool) == (T_PK, T_PK)
    assert em.torque_limits(MOTOR, W_B, cool) == pytest.approx((T_PK, T_PK), rel=1e-15)
    assert em.torque_limits(MOTOR, 500.0, cool) == pytest.approx((700.0, 700.0), rel=1e-15)
    assert em.torque_limits(MOTOR, 100.0, hot) == (T_CT, T_CT)
    assert em.torque_limits(MOTOR, W_B, hot) == pytest.approx((T_CT, T_CT), rel=1e-15)
    assert em.torque_limits(MOTOR, 500.0, hot) == pytest.approx((420.0, 420.0), rel=1e-15)
    assert em.torque_limits(MOTOR, 500.0, 0.999) == pytest.approx((700.0, 700.0), rel=1e-15)
    assert em.torque_limits(MOTOR, 500.0, 1.5) == pytest.approx((420.0, 420.0), rel=1e-15)
    # reversing: the same envelope
    assert em.torque_limits(MOTOR, -500.0, cool) == pytest.approx((700.0, 700.0), rel=1e-15)
    # at the maximum speed, and none beyond
    assert em.torque_limits(MOTOR, W_MAX, cool)[0] == pytest.approx(P_PK / W_MAX, rel=1e-15)
    assert em.torque_limits(MOTOR, W_MAX * (1 + 1e-12), cool) == (0.0, 0.0)
    assert em.torque_limits(MOTOR, 2 * W_MAX, hot) == (0.0, 0.0)
    assert em.torque_limits(MOTOR, -2 * W_MAX, cool) == (0.0, 0.0)


def test_derating_band():
    m = em.default_motor(derate_band=0.2)
    assert em.torque_limits(m, 100.0, 0.8) == (T_PK, T_PK)
    assert em.torque_limits(m, 100.0, 0.9)[0] == pytest.approx(0.5 * (T_PK + T_CT), rel=1e-14)
    assert em.torque_limits(m, 500.0, 0.95)[0] == pytest.approx(0.25 * 700 + 0.75 * 420,
                                                                rel=1e-14)
    assert em.torque_limits(m, 100.0, 1.0) == pytest.approx((T_CT, T_CT), rel=1e-15)
    # the thermal constants do not depend on the band
    assert m.thermal[em.TH_TAU_S] == MOTOR.thermal[em.TH_TAU_S]


# --------------------------------------------------------------------------------------------
# Thermal model
# --------------------------------------------------------------------------------------------

def test_peak_rating_from_cold_reaches_hot_at_the_peak_duration():
    loss_pk = em.loss_power(C, T_PK, W_B)
    assert em.thermal_step(MOTOR, 0.0, loss_pk, W_B, 30.0) == pytest.approx(1.0, abs=1e-14)
    assert em.time_to_hot_s(MOTOR, 0.0, loss_pk, W_B) == pytest.approx(30.0, rel=1e-14)
    # the hand solution x(t) = u (1 - exp(-t / tau)) in 1 s steps
    tau = MOTOR.thermal[em.TH_TAU_S]
    u = loss_pk / em.continuous_loss_power(MOTOR, W_B)
    x = 0.0
    for k in range(1, 31):
        x = em.thermal_step(MOTOR, x, loss_pk, W_B, 1.0)
        assert x == pytest.approx(u * (1 - math.exp(-k / tau)), rel=1e-13)
        assert (x < 1.0) == (k < 30) or k == 30
    assert x == pytest.approx(1.0, abs=1e-13)
    assert em.torque_limits(MOTOR, W_B, em.thermal_step(MOTOR, 0.0, loss_pk, W_B, 29.9))[0] \
        == pytest.approx(T_PK)
    assert em.torque_limits(MOTOR, W_B, em.thermal_step(MOTOR, 0.0, loss_pk, W_B, 30.1))[0] \
        == pytest.approx(T_CT)


def test_time_constant_formula():
    loss_pk = em.loss_power(C, T_PK, W_B)
    loss_ct = em.loss_power(C, T_CT, W_B)
    tau = -30.0 / math.log(1.0 - loss_ct / loss_pk)
    assert MOTOR.thermal[em.TH_TAU_S] == pytest.approx(tau, rel=1e-14)
    assert em.peak_time_constant_s(C, T_PK, P_PK, T_CT, P_CT, 30.0) == pytest.approx(tau,
                                                                                    rel=1e-14)


@pytest.mark.parametrize("w", [0.0, 50.0, W_B, 600.0, W_MAX])
def test_continuous_rating_settles_at_hot(w):
    t_ct = em.torque_limits(MOTOR, w, 1.0)[0]
    loss = em.loss_power(C, t_ct, w)
    assert em.continuous_loss_power(MOTOR, w) == pytest.approx(loss, rel=1e-15)
    assert em.thermal_step(MOTOR, 1.0, loss, w, 1000.0) == pytest.approx(1.0, rel=1e-15)
    assert em.thermal_step(MOTOR, 0.0, loss, w, 1e5) == pytest.approx(1.0, rel=1e-15)
    assert em.thermal_step(MOTOR, 2.0, loss, w, 1e5) == pytest.approx(1.0, rel=1e-15)
    assert em.time_to_hot_s(MOTOR, 0.5, loss, w) == math.inf
    assert em.time_to_hot_s(MOTOR, 1.0, loss, w) == 0.0


def test_cooling_down_at_standstill():
    """With only standby losses the machine cools towards their share of the continuous loss."""
    x = em.thermal_step(MOTOR, 1.0, C[em.L_K0], 0.0, 1e6)
    assert x == pytest.approx(C[em.L_K0] / em.continuous_loss_power(MOTOR, 0.0), rel=1e-12)
    assert 0 < x < 0.05


@given(st.floats(0.0, 2.0, **finite), st.floats(0.0, 1e5, **finite),
       st.floats(-W_MAX, W_MAX, **finite), st.floats(0.0, 600.0, **finite))
def test_two_half_steps_equal_one_step(x, p_loss, w, dt):
    full = em.thermal_step(MOTOR, x, p_loss, w, dt)
    half = em.thermal_step(MOTOR, em.thermal_step(MOTOR, x, p_loss, w, dt / 2), p_loss, w, dt / 2)
    assert half == pytest.approx(full, rel=1e-12, abs=1e-12)
    assert em.thermal_step(MOTOR, x, p_loss, w, 0.0) == pytest.approx(x, rel=1e-15)


# --------------------------------------------------------------------------------------------
# Inversions
# --------------------------------------------------------------------------------------------

def test_inversion_hand_values():
    assert em.torque_from_electric_power(HAND, 10460.0, 100.0) == pytest.approx(100.0, rel=1e-14)
    assert em.torque_from_electric_power(HAND, -9540.0, 100.0) == pytest.approx(-100.0, rel=1e-14)
    assert em.torque_from_electric_power(HAND, 41260.0, 400.0) == pytest.approx(100.0, rel=1e-14)
    assert em.torque_from_electric_power(HAND, 10460.0, -100.0) == pytest.approx(-100.0,
                                                                                 rel=1e-14)
    # no-load loss: zero torque
    assert em.torque_from_electric_power(HAND, 160.0, 100.0) == 0.0
    # standstill: the root T >= 0 of 100 + 2 T + 0.01 T^2 = 400
    assert em.torque_from_electric_power(HAND, 400.0, 0.0) == pytest.approx(100.0, rel=1e-14)


def test_regeneration_limit_hand_values():
    # omega = 100: P_el = 0.01 T^2 + 98 T + 160, least at T = -4900, P = 160 - 98^2 / 0.04
    t, p = em.regeneration_limit(HAND, 100.0)
    assert t == pytest.approx(-4900.0, rel=1e-14)
    assert p == pytest.approx(160.0 - 98.0 ** 2 / 0.04, rel=1e-14)
    assert em.electric_power(HAND, t, 100.0) == pytest.approx(p, rel=1e-14)
    assert em.regeneration_limit(HAND, -100.0) == pytest.approx((4900.0, p), rel=1e-14)
    # beyond it: the limit's torque
    assert em.torque_from_electric_power(HAND, p - 1000.0, 100.0) == pytest.approx(t, rel=1e-14)
    # near standstill (omega <= k1) braking returns nothing: zero torque
    assert em.regeneration_limit(HAND, 1.5) == (0.0, pytest.approx(100 + 0.75 + 0.00225))
    assert em.torque_from_electric_power(HAND, -50.0, 1.5) == 0.0
    # without copper losses there is no limit
    lin = HAND.copy()
    lin[em.L_K2] = 0.0
    assert em.regeneration_limit(lin, 100.0) == (-np.inf, -np.inf)
    assert em.torque_from_electric_power(lin, -9640.0, 100.0) == pytest.approx(-100.0,
                                                                               rel=1e-14)


@settings(max_examples=300)
@given(st.floats(-1.0, 1.0, **finite), st.floats(-1.0, 1.0, **finite))
def test_inversion_round_trip(t_frac, w_frac):
    w = w_frac * W_MAX
    t = t_frac * em.torque_limits(MOTOR, w, 0.0)[0]
    p = em.electric_power(C, t, w)
    t_back = em.torque_from_electric_power(C, p, w)
    assert em.electric_power(C, t_back, w) == pytest.approx(p, rel=1e-9, abs=1e-6)
    t_star, p_min = em.regeneration_limit(C, w)
    assert p >= p_min - 1e-6
    if w == 0.0:
        assert t_back == pytest.approx(abs(t), abs=1e-9)
    elif np.sign(w) * (t - t_star) >= 0:      # the branch where P_el rises with T
        assert t_back == pytest.approx(t, abs=1e-6 * T_PK + 1e-3)
    else:                                     # braking beyond the limit: the gentler torque
        assert abs(t_back) <= abs(t) * (1 + 1e-12) + 1e-9


@given(st.floats(-5e5, 5e5, **finite), st.floats(-W_MAX, W_MAX, **finite))
def test_inversion_reaches_the_power_or_the_limit(p, w):
    assume(w != 0.0)
    t = em.torque_from_electric_power(C, p, w)
    t_star, p_min = em.regeneration_limit(C, w)
    if p >= p_min:
        assert em.electric_power(C, t, w) == pytest.approx(p, rel=1e-9, abs=1e-6)
        assert np.sign(w) * (t - t_star) >= -1e-6 * T_PK
    else:
        assert t == t_star


# --------------------------------------------------------------------------------------------
# Inputs
# --------------------------------------------------------------------------------------------

GOOD = dict(peak_torque_nm=T_PK, peak_power_w=P_PK, cont_torque_nm=T_CT, cont_power_w=P_CT,
            max_speed_radps=W_MAX, peak_duration_s=30.0, loss_coeffs=tuple(C))


@pytest.mark.parametrize("bad, field", [
    (dict(peak_torque_nm=-1.0), "peak_torque_nm"),
    (dict(peak_power_w=float("nan")), "peak_power_w"),
    (dict(cont_torque_nm=T_PK + 1), "cont_torque_nm"),
    (dict(cont_power_w=P_PK + 1), "cont_power_w"),
    (dict(max_speed_radps=0.0), "max_speed_radps"),
    (dict(peak_duration_s=math.inf), "peak_duration_s"),
    (dict(derate_band=1.0), "derate_band"),
    (dict(loss_coeffs=(1.0, 2.0, 3.0)), "loss_coeffs"),
    (dict(loss_coeffs=(300.0, -1.0, 0.01, 1.0, 0.001)), "loss_coeffs[1]"),
    (dict(loss_coeffs=(0.0, 0.0, 0.0, 1.0, 0.001)), "loss_coeffs"),
    (dict(cont_torque_nm=T_PK, cont_power_w=P_PK), "loss_coeffs"),
    (dict(peak_torque_nm=True), "peak_torque_nm"),
])
def test_motor_tables_rejects_bad_inputs(bad, field):
    with pytest.raises(HatsimInputError) as exc:
        em.motor_tables(**{**GOOD, **bad})
    assert exc.value.field == field
    assert "allowed" in str(exc.value) or "need" in str(exc.value)


def test_motor_tables_with_five_coefficients_uses_the_base_speed():
    m = em.motor_tables(**{**GOOD, "loss_coeffs": tuple(C[:5])})
    np.testing.assert_array_equal(m.loss, C)


def test_motor_tables_error_names_value_and_range():
    with pytest.raises(HatsimInputError, match=r"cont_torque_nm = 1400\.0: outside the allowed "
                                               r"range \(0, 1350\]"):
        em.motor_tables(**{**GOOD, "cont_torque_nm": 1400.0})


# --------------------------------------------------------------------------------------------
# Compiled code
# --------------------------------------------------------------------------------------------

_jit = {name: numba.njit(getattr(em, name)) for name in (
    "loss_power", "electric_power", "torque_from_electric_power", "regeneration_limit",
    "torque_limits", "continuous_loss_power", "thermal_step", "time_to_hot_s")}


def test_compiled_equals_python():
    rng = np.random.default_rng(11)
    m = em.default_motor(derate_band=0.1)
    for _ in range(400):
        t = rng.uniform(-1.2, 1.2) * T_PK
        w = rng.uniform(-1.2, 1.2) * W_MAX * (rng.random() < 0.9)
        p = rng.uniform(-4e5, 4e5)
        x = rng.uniform(0.0, 1.5)
        dt = rng.uniform(0.0, 100.0)
        for name, args in (("loss_power", (C, t, w)), ("electric_power", (C, t, w)),
                           ("torque_from_electric_power", (C, p, w)),
                           ("regeneration_limit", (C, w)), ("torque_limits", (m, w, x)),
                           ("continuous_loss_power", (m, w)),
                           ("thermal_step", (m, x, abs(p) * 0.1, w, dt)),
                           ("time_to_hot_s", (m, x, abs(p) * 0.1, w))):
            np.testing.assert_allclose(_jit[name](*args), getattr(em, name)(*args),
                                       rtol=1e-14, atol=0, err_msg=name)


@numba.njit
def _drive(tables, w, p, dt):
    """A compiled loop as the simulation runs it: limits, torque from power, losses, heat."""
    x = 0.0
    s = 0.0
    for i in range(w.shape[0]):
        t_max, t_gen = em.torque_limits(tables, w[i], x)
        t = em.torque_from_electric_power(tables.loss, p[i], w[i])
        t = min(max(t, -t_gen), t_max)
        loss = em.loss_power(tables.loss, t, w[i])
        x = em.thermal_step(tables, x, loss, w[i], dt)
        s += t + em.electric_power(tables.loss, t, w[i])
        s += min(em.time_to_hot_s(tables, x, loss, w[i]), 1e3)
    return s, x


def test_compiled_loop_matches_python():
    rng = np.random.default_rng(3)
    w = rng.uniform(0.0, W_MAX, 500)
    p = rng.uniform(-3e5, 4e5, 500)
    s, x = _drive(MOTOR, w, p, 0.5)
    s_py, x_py = getattr(_drive, "py_func", _drive)(MOTOR, w, p, 0.5)
    assert s == pytest.approx(s_py, rel=1e-12) and x == pytest.approx(x_py, rel=1e-12)


@pytest.mark.skipif(numba.config.DISABLE_JIT, reason="needs the compiled loop")
def test_no_reference_counting_in_the_loop():
    """Compiled, the loop over the motor's functions has no NRT incref/decref left: numba
    pruned them (each one left is an atomic operation per call on the tables' arrays)."""
    _drive(MOTOR, np.ones(2), np.ones(2), 0.5)
    ir = "\n".join(_drive.inspect_llvm().values())
    bodies = re.findall(r"\ndefine [^\n]*@_ZN(?!7cpython)[^\n]*_drive[^\n]*\{(.*?)\n\}", ir, re.S)
    assert len(bodies) == 1
    assert "@NRT_incref" not in bodies[0] and "@NRT_decref" not in bodies[0]


@settings(max_examples=60, deadline=None)
@given(x0=st.floats(0.0, 0.99), dt=st.floats(0.01, 5.0), rpm=st.floats(500.0, 10000.0))
def test_running_at_the_limits_read_at_limit_state_never_overheats(x0, dt, rpm):
    # a step at the motoring envelope read at limit_state ends at or below 1, however long
    w = rpm * em.RPM_TO_RADPS
    x = x0
    for _ in range(40):
        x_lim = em.limit_state(MOTOR, x, w, dt)
        assert x_lim >= x
        t = em.torque_limits(MOTOR, w, x_lim)[0]
        x = em.thermal_step(MOTOR, x, em.loss_power(MOTOR.loss, t, w), w, dt)
        assert x <= 1.0 + 1e-12
    # on a vanishing step the limits are read at the state itself
    assert em.limit_state(MOTOR, x0, w, 0.0) == pytest.approx(x0, abs=1e-12)
