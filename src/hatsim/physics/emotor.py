"""The e-axle's motor and inverter: a loss model, torque ratings and a thermal limit.

The trailer's e-axle is a permanent-magnet synchronous machine (PMSM) fed by a SiC inverter
from the DC bus. This module gives, over shaft torque T [N m] and shaft speed omega [rad/s],
motoring and generating alike:

* a loss model of motor + inverter, P_loss(T, omega) [W], and the DC power
  P_el = T omega + P_loss (:func:`loss_power`, :func:`electric_power`), its inversion
  (:func:`torque_from_electric_power`), and its fit to an efficiency map
  (:func:`fit_loss_model`);
* the torque ratings, a peak envelope while the machine is cool and a continuous envelope
  once it is hot (:func:`torque_limits`);
* a first-order thermal state x that limits the peak rating to a finite time
  (:func:`thermal_step`, :func:`peak_time_constant_s`);
* a default motor for hatsim's e-trailer (:func:`default_motor`).

Loss model
----------
P_loss(T, omega) = k0 + k1 T_eq + k2 T_eq^2 + k3 |omega| + k4 omega^2 [W],
T_eq = |T| r(omega),  r(omega) = max(1, |omega| / omega_fw),

the polynomial loss model of [1]_ (ch. 4) with the loss components of [2]_:

=========  ==============================================================================
``k2``     copper losses I^2 R of the stator winding (and the on-state resistance of the
           inverter's SiC MOSFETs); below base speed a PMSM's current is proportional to
           its torque [1]_, [2]_  [W/(N m)^2]
``k1``     inverter losses proportional to the current: switching losses (~ I V_dc f_sw)
           and threshold-voltage conduction [2]_  [W/(N m)]
``k3``     losses proportional to speed: bearing friction and iron hysteresis (~ f) [2]_
           [W/(rad/s)]
``k4``     losses proportional to speed squared: iron eddy currents (~ f^2) and windage
           [2]_  [W/(rad/s)^2]
``k0``     standby of the inverter (control, gate drives) and of the cooling pump [W]
=========  ==============================================================================

Field weakening. Above the field-weakening speed omega_fw (the base speed) the inverter's
voltage is at its limit, and holding it there takes a demagnetising d-axis current: the
current needed for a torque rises. Along the power envelope the drive runs at its current
and voltage limits, power constant ([3]_; [1]_, ch. 4): the current stays at its base-speed
value while the torque falls as omega_fw / omega. The model takes the current per unit
torque to rise in that ratio, I ~ |T| max(1, omega / omega_fw), at every torque, so the
current-driven terms (k1, k2) see the equivalent torque T_eq = |T| r. This makes the
current-driven losses along the power envelope exactly those at the base speed, and keeps
P_loss a quadratic in T at every speed, so that the inversion has a closed form. At light load well above base speed
it underestimates the current (the d-axis current a PMSM needs even at zero torque there is
not modelled; in a fit to a map, k3 and k4 take up part of it).

P_el = T omega + P_loss: motoring (T omega > 0) P_el > T omega; generating (T omega < 0)
|P_el| < |T omega|; the model is symmetric in the signs of T and omega.

Ratings
-------
The peak envelope gives T_peak up to the peak base speed omega_b = P_peak / T_peak and
P_peak / omega above; the continuous envelope T_cont and P_cont / omega; none above the
maximum speed. Both hold for motoring and generating: the current and voltage limits are
the same either way ([1]_, ch. 4).

Thermal limit
-------------
A lumped first-order thermal model ([4]_, Sect. 5.3) in the normalised temperature
x = (theta - theta_amb) / (theta_max - theta_amb):

    dx/dt = (P_loss / P_loss,cont(omega) - x) / tau,

with P_loss,cont(omega) the loss at the continuous envelope's torque at that speed. Running
at the continuous rating settles at x = 1: that is what a continuous rating is (the cooling
removes exactly those losses at the hottest allowed temperature). Normalising by the
continuous loss at each speed makes the continuous envelope the set of points that settle at
x = 1 at every speed (one node with one thermal resistance would allow the same loss at every
speed instead). tau follows from the quoted peak duration t_peak from cold at the peak
rating, at the peak base speed omega_b (where T_peak and P_peak both apply):
x(t_peak) = 1 gives tau = -t_peak / ln(1 - P_loss,cont(omega_b) / P_loss(T_peak, omega_b)).
While x < 1 the peak envelope applies, once x >= 1 the continuous one (optionally blended
linearly over a derating band 1 - b <= x <= 1).

Default motor
-------------
:func:`default_motor`, the e-trailer's motor (each number and where it comes from):

====================  ===============  ==================================================
continuous power      210 kW           ZF AxTrax 2 / EM300 e-motor, continuous [5]_, [6]_
peak power            350 kW           hatsim's e-trailer figure: 1.67 x continuous, as
                                       the Trailer Dynamics eTrailer (490 hp, short peak
                                       780 hp, 1.6 x) [8]_; ZF quotes 250 kW for the
                                       EM300 [6]_
peak duration         30 s             from cold; the EM300's quoted peak duration
                                       ("about 30 seconds") [6]_
maximum speed         11 000 rpm       ZF's commercial-vehicle e-axle motor (AxTrax AVE:
                                       125 kW, 485 N m, up to 11 000 rpm) [7]_
peak torque           1 350 N m        that motor scaled to 350 kW at the same maximum speed
                                       and constant-power speed ratio (485 N m x 350/125 =
                                       1 358 N m, rounded); within the 75-1 500 N m of ZF's
                                       e-motors [9]_. Base speed 259.3 rad/s (2 476 rpm),
                                       constant-power speed ratio 4.4 (the AVE's is 4.5)
continuous torque     810 N m          0.6 x peak torque, so that the continuous envelope
                                       has the same base speed (the voltage limit sets it);
                                       AxTrax 2 quotes about 14 000 N m continuous and
                                       25 980 N m peak at its output, 0.54 x [5]_, [6]_
standby k0            300 W            inverter control and gate supplies (~100 W) and the
                                       e-axle's oil/coolant pump (~200 W)
====================  ===============  ==================================================

The loss coefficients follow from five conditions on the drive (motor + SiC inverter):

1. efficiency 95.0 % at the continuous rating at base speed (810 N m, 259.3 rad/s):
   a PMSM of about 96 % at its rated point behind a SiC inverter of about 99 %, copper
   losses dominating at high torque [2]_;
2. efficiency 97.0 % at the best point, the top of the 95-97 % band of modern PMSM drives
   with SiC inverters (a higher best point means lower no-load losses: with 96.5 % the
   no-load drag at 7 400 rpm would be 4.4 kW instead of 2.5 kW);
3. k0 = 300 W (above);
4. the inverter's current-proportional losses are 0.5 % of the DC power at the continuous
   rating (half of a SiC inverter's ~1 % there; the other half, conduction in the MOSFETs'
   on-state resistance, is quadratic in the current and lies in k2);
5. at the base speed the speed-proportional losses (friction, hysteresis) are 3/4 of the
   speed-driven losses and the speed-squared ones (eddy currents, windage) 1/4, so that the
   two are equal at 3 omega_b (about 7 400 rpm, some 500 Hz for four pole pairs): eddy
   losses grow as f^2 and hysteresis as f, and in thin non-oriented steel the eddy part
   overtakes the hysteresis part at a few hundred Hz [2]_.

With k0, k1 fixed by 3-4, the best point of the model lies at the base speed (below it the
load-independent losses per unit power fall with speed, above it the current-driven ones
stay constant along constant power while the speed-driven ones grow), at the torque where
the copper losses equal the load-independent ones, k2 T*^2 = k0 + k3 omega_b + k4 omega_b^2
(the classic condition for maximum efficiency), with eta* = omega_b / (omega_b + k1 +
2 sqrt(k2 (k0 + s_b))), s_b = k3 omega_b + k4 omega_b^2. Conditions 1 and 2 then fix k2 and
s_b (a quadratic in s_b; its root with the copper losses dominating at the continuous rating),
and 5 splits s_b. The result (:data:`DEFAULT_LOSS_COEFFS`):

=====  ========================  ==========================================================
k0     300 W                     standby
k1     1.3645 W/(N m)            1.1 kW at the continuous rating
k2     0.013952 W/(N m)^2        9.2 kW at the continuous rating (83 % of its 11.05 kW)
k3     1.4270 W/(rad/s)          370 W at base speed
k4     0.0018348 W/(rad/s)^2     123 W at base speed
=====  ========================  ==========================================================

Consequences: the best point is 97.0 % at 238 N m and base speed (62 kW); at the peak rating
at base speed the efficiency is 92.6 % (28.1 kW of losses), which gives tau = 60 s; the
no-load drag is 2.5 kW at 7 400 rpm (85 km/h on hatsim's 16:1 e-axle with 0.488 m wheels)
and 4.4 kW, 1.25 % of peak power, at the maximum speed. That drag is why e-axles such as
AxTrax 2 have a neutral [6]_.

Compiled code
-------------
Everything the compiled loop needs is a :class:`MotorTables`, a namedtuple of three float64
arrays (positions ``L_*``, ``R_*``, ``TH_*``), built by :func:`motor_tables`. The scalar
functions are plain Python over numpy registered with numba's ``register_jitable``: the loop
compiles the same source. They read the tables in straight-line code, do no division that
could raise (``np.true_divide``) and take no square root of a negative number, so that numba
can prune the reference counting of the tables' arrays. The loss-model functions take the
loss vector (``tables.loss``, or a fit's ``coeffs``); the rating and thermal functions the
whole tables. :func:`loss_power`, :func:`electric_power` and :func:`efficiency` also work
on arrays. Speeds are the motor shaft's, in rad/s; rpm and kW appear only in names.

References
----------
.. [1] L. Guzzella and A. Sciarretta, *Vehicle Propulsion Systems*, 3rd ed., Springer, 2013,
   ch. 4 (electric motors: efficiency and loss models, torque and power limits, field
   weakening).
.. [2] E. Roshandel, A. Mahmoudi, S. Kahourzade, A. Yazdani, G. M. Shafiullah, "Losses in
   Efficiency Maps of Electric Vehicles: An Overview", *Energies* 14 (2021) 7805 (copper,
   iron (hysteresis, eddy), mechanical and inverter losses over the torque-speed plane).
.. [3] W. L. Soong and T. J. E. Miller, "Field-weakening performance of brushless synchronous
   AC motor drives", *IEE Proc. Electr. Power Appl.* 141 (1994) 331-340.
.. [4] F. P. Incropera, D. P. DeWitt, T. L. Bergman, A. S. Lavine, *Fundamentals of Heat and
   Mass Transfer*, 6th ed., Wiley, 2007, Sect. 5.1-5.3 (lumped capacitance).
.. [5] SAE International, "ZF premieres AxTrax 2 electric axle at ACT Expo", 2023
   (https://www.sae.org/news/2023/05/zf-premieres-axtrax-2-electric-axle-at-act-expo):
   210 kW continuous, 25 980 N m peak output torque, oil-cooled hairpin PMSM, 800 V SiC
   inverter.
.. [6] "Elettrificazione ZF: ecco i nuovi assali elettrici AxTrax 2", macchinemotori.info:
   EM300 e-motors, 210 kW continuous, 250 kW peak for about 30 s, about 14 000 N m
   continuous output torque; three speeds plus neutral.
.. [7] "Electric Drivetrains", CVW magazine (cvwmagazine.co.uk/technical/electric-drivetrains):
   ZF AxTrax AVE, each motor 125 kW, 485 N m, up to 11 000 rpm.
.. [8] "Good idea: let the trucks run on diesel but electrify the trailer", 2023
   (pledgetimes.com): Trailer Dynamics eTrailer, 490 hp, short peak 780 hp.
.. [9] "ZF: two million electric motors", sustainabletruckvan.com, 2022: ZF's e-motors span
   50-550 kW and 75-1 500 N m.
.. [10] C. L. Lawson and R. J. Hanson, *Solving Least Squares Problems*, Prentice-Hall, 1974,
   ch. 23 (non-negative least squares; ``scipy.optimize.nnls``).
"""

from __future__ import annotations

import collections
import math
from typing import NamedTuple

import numpy as np
from hatsim._jit import register_jitable

from hatsim.errors import HatsimInputError, is_number
from hatsim.vehicle import RPM_TO_RADPS

# ---- positions in MotorTables.loss ----------------------------------------------------------
L_K0, L_K1, L_K2, L_K3, L_K4, L_FW_SPEED_RADPS = range(6)
N_LOSS = 6
"""Length of ``MotorTables.loss`` (and of a fit's ``coeffs``); the ``L_*`` are positions:

======================  ===========================================================
``L_K0``                k0, standby [W]
``L_K1``                k1, current-proportional (inverter) [W/(N m)]
``L_K2``                k2, current-squared (copper, MOSFET on-state) [W/(N m)^2]
``L_K3``                k3, speed-proportional (friction, hysteresis) [W/(rad/s)]
``L_K4``                k4, speed-squared (eddy currents, windage) [W/(rad/s)^2]
``L_FW_SPEED_RADPS``    omega_fw, where the current per unit torque starts rising
                        [rad/s]; ``inf``: never
======================  ===========================================================
"""

# ---- positions in MotorTables.ratings -------------------------------------------------------
(R_PEAK_TORQUE_NM, R_PEAK_POWER_W, R_CONT_TORQUE_NM, R_CONT_POWER_W, R_MAX_SPEED_RADPS,
 R_PEAK_BASE_SPEED_RADPS, R_CONT_BASE_SPEED_RADPS) = range(7)
N_RATINGS = 7
"""Length of ``MotorTables.ratings``; the ``R_*`` are positions:

===========================  ====================================================
``R_PEAK_TORQUE_NM``         T_peak [N m]
``R_PEAK_POWER_W``           P_peak [W]
``R_CONT_TORQUE_NM``         T_cont [N m]
``R_CONT_POWER_W``           P_cont [W]
``R_MAX_SPEED_RADPS``        omega_max; no torque above it [rad/s]
``R_PEAK_BASE_SPEED_RADPS``  P_peak / T_peak [rad/s]
``R_CONT_BASE_SPEED_RADPS``  P_cont / T_cont [rad/s]
===========================  ====================================================
"""

# ---- positions in MotorTables.thermal -------------------------------------------------------
TH_TAU_S, TH_PEAK_DURATION_S, TH_DERATE_BAND = range(3)
N_THERMAL = 3
"""Length of ``MotorTables.thermal``; the ``TH_*`` are positions:

======================  ================================================================
``TH_TAU_S``            thermal time constant tau [s] (:func:`peak_time_constant_s`)
``TH_PEAK_DURATION_S``  t_peak, how long the peak rating lasts from cold [s]
``TH_DERATE_BAND``      b: the envelope goes from peak to continuous over 1 - b <= x <= 1;
                        0: peak below x = 1, continuous from x = 1 [-]
======================  ================================================================
"""

MotorTables = collections.namedtuple("MotorTables", ["loss", "ratings", "thermal"])
MotorTables.__doc__ = """The e-axle motor's arrays for compiled code: ``loss`` (N_LOSS,),
``ratings`` (N_RATINGS,), ``thermal`` (N_THERMAL,), float64, C-contiguous, read-only;
positions :data:`N_LOSS`, :data:`N_RATINGS`, :data:`N_THERMAL`."""


class LossFit(NamedTuple):
    """Result of :func:`fit_loss_model`."""

    coeffs: np.ndarray
    """(N_LOSS,) k0..k4 (>= 0) and omega_fw, positions ``L_*``."""
    rms_w: float
    """Root-mean-square difference between the model's and the map's losses (unweighted)
    [W]."""


# ---- the default motor (see the module docstring for the source of every number) ------------
DEFAULT_CONT_POWER_W = 210e3
"""Continuous power [W] (ZF AxTrax 2 / EM300, [5]_, [6]_)."""
DEFAULT_PEAK_POWER_W = 350e3
"""Peak power [W] (1.67 x continuous; cf. Trailer Dynamics' 1.6 x [8]_)."""
DEFAULT_PEAK_DURATION_S = 30.0
"""Peak duration from cold [s] (EM300's quoted peak, about 30 s [6]_)."""
DEFAULT_MAX_SPEED_RPM = 11000.0
"""Maximum speed [rpm] (ZF AxTrax AVE motor [7]_)."""
DEFAULT_PEAK_TORQUE_NM = 1350.0
"""Peak torque [N m] (AxTrax AVE motor, 485 N m at 125 kW, scaled to 350 kW [7]_, [9]_)."""
DEFAULT_CONT_TORQUE_NM = 810.0
"""Continuous torque [N m] (0.6 x peak: same base speed as the peak envelope)."""
DEFAULT_STANDBY_W = 300.0
"""k0: inverter control and gate supplies and the cooling pump [W]."""
DEFAULT_EFFICIENCY_CONT = 0.950
"""Drive efficiency at the continuous rating at base speed [-]."""
DEFAULT_EFFICIENCY_BEST = 0.970
"""Drive efficiency at the best point [-]."""
DEFAULT_INVERTER_LINEAR_SHARE = 0.005
"""Current-proportional inverter losses at the continuous rating, share of the DC power [-]."""
DEFAULT_SPEED_LINEAR_SHARE = 0.75
"""Share of the speed-proportional terms in the speed-driven losses at base speed [-]."""


# --------------------------------------------------------------------------------------------
# Loss model (scalar or array; compiled)
# --------------------------------------------------------------------------------------------

@register_jitable
def loss_power(coeffs, torque_nm, omega):
    """Losses of motor and inverter, P_loss(T, omega) [W] ([1]_ ch. 4, [2]_).

    P_loss = k0 + k1 T_eq + k2 T_eq^2 + k3 |omega| + k4 omega^2, T_eq = |T| max(1,
    |omega| / omega_fw) (field weakening: see the module docstring).

    Parameters
    ----------
    coeffs : 1-D float array, (N_LOSS,)
        k0..k4 and omega_fw, positions ``L_*`` (``MotorTables.loss`` or ``LossFit.coeffs``).
    torque_nm : float or array
        Shaft torque T [N m], > 0 motoring when omega > 0.
    omega : float or array
        Shaft speed [rad/s].

    Returns
    -------
    float or array
        P_loss >= 0 [W].
    """
    k0 = coeffs[L_K0]
    k1 = coeffs[L_K1]
    k2 = coeffs[L_K2]
    k3 = coeffs[L_K3]
    k4 = coeffs[L_K4]
    w_fw = coeffs[L_FW_SPEED_RADPS]
    w = np.abs(omega)
    t_eq = np.abs(torque_nm) * np.maximum(1.0, np.true_divide(w, w_fw))
    return k0 + (k1 + k2 * t_eq) * t_eq + (k3 + k4 * w) * w


@register_jitable
def electric_power(coeffs, torque_nm, omega):
    """DC power of motor and inverter, P_el = T omega + P_loss(T, omega) [W] ([1]_ ch. 4).

    Motoring (T omega > 0) P_el > T omega; generating (T omega < 0) |P_el| < |T omega| and
    P_el < 0 while the mechanical power exceeds the losses. Parameters as
    :func:`loss_power`.
    """
    return torque_nm * omega + loss_power(coeffs, torque_nm, omega)


@register_jitable
def _torque_quadratic(coeffs, omega):
    """The loss model at a fixed speed as a quadratic in |T| (:func:`loss_power`):
    P_loss = a T^2 + b |T| + c with a = k2 r^2, b = k1 r, c = k0 + k3 |omega| + k4 omega^2,
    r = max(1, |omega| / omega_fw). Returns (sign of omega, |omega|, a, b, c)."""
    sign = 1.0 if omega >= 0.0 else -1.0
    w = abs(omega)
    r = max(1.0, np.true_divide(w, coeffs[L_FW_SPEED_RADPS]))
    return (sign, w, coeffs[L_K2] * r * r, coeffs[L_K1] * r,
            coeffs[L_K0] + (coeffs[L_K3] + coeffs[L_K4] * w) * w)


@register_jitable
def regeneration_limit(coeffs, omega):
    """The most negative DC power any torque gives at a speed, and that torque.

    At a fixed speed omega >= 0 and T <= 0, P_el(T) = a T^2 + (omega - b) T + c with
    a = k2 r^2, b = k1 r, c = k0 + k3 omega + k4 omega^2 (:func:`loss_power`): a parabola
    whose minimum lies at T* = -(omega - b) / (2 a). Braking harder than T* returns less
    power, the losses growing faster than the mechanical power. Where omega <= b (near
    standstill) no braking torque returns power: T* = 0, P_el = c. With a = 0 there is no
    minimum: (-inf, -inf). For omega < 0 the torque's sign flips.

    Parameters
    ----------
    coeffs : 1-D float array, (N_LOSS,)
        As :func:`loss_power`.
    omega : float
        Shaft speed [rad/s].

    Returns
    -------
    (float, float)
        T* [N m] (<= 0 for omega >= 0) and P_el(T*) [W].
    """
    sign, w, a, b, c = _torque_quadratic(coeffs, omega)
    bb = w - b
    t = 0.0
    p = c
    if bb > 0.0:
        if a > 0.0:
            t = -np.true_divide(bb, 2.0 * a)
            p = c - 0.5 * bb * np.true_divide(bb, 2.0 * a)
        else:
            t = -np.inf
            p = -np.inf
    return sign * t, p


@register_jitable
def torque_from_electric_power(coeffs, p_el_w, omega):
    """Shaft torque that draws (or returns) a DC power at a speed, the inverse of
    :func:`electric_power` in T [N m].

    At a fixed speed P_el(T) is a quadratic in T on each side of T = 0 (with a, b, c as in
    :func:`regeneration_limit`): a T^2 + (omega + b) T + c for T >= 0, a T^2 + (omega - b) T
    + c for T <= 0. For P_el >= c (the no-load loss) the motoring root is taken, for P_el < c
    the generating root on the branch where P_el rises with T (the root nearer zero; the
    other one brakes harder for the same power). Both in the cancellation-free form
    T = 2 q / (B + sqrt(B^2 + 4 a q)), q = P_el - c.

    Where no torque gives that power, a return below the regeneration limit, the torque of
    the limit is returned (:func:`regeneration_limit`: the most power any torque returns;
    T = 0 near standstill, where braking returns none). At omega = 0 no power reaches the
    shaft and the torque's sign is not determined by the power: the root T >= 0 is returned.
    For omega < 0 the torque's sign flips (the model is symmetric).

    Parameters
    ----------
    coeffs : 1-D float array, (N_LOSS,)
        As :func:`loss_power`.
    p_el_w : float
        DC power P_el [W], > 0 drawn from the bus.
    omega : float
        Shaft speed [rad/s].

    Returns
    -------
    float
        T [N m]; ``electric_power(coeffs, T, omega) == p_el_w`` where that power is
        reachable.
    """
    sign, w, a, b, c = _torque_quadratic(coeffs, omega)
    q = p_el_w - c
    t = 0.0
    if q >= 0.0:
        bm = w + b
        den = bm + np.sqrt(max(bm * bm + 4.0 * a * q, 0.0))
        if den > 0.0:
            t = np.true_divide(2.0 * q, den)
    else:
        bg = w - b
        if bg > 0.0:
            d = bg * bg + 4.0 * a * q
            if d >= 0.0:
                t = np.true_divide(2.0 * q, bg + np.sqrt(d))
            else:                       # beyond the regeneration limit (here a > 0)
                t = -np.true_divide(bg, 2.0 * a)
    return sign * t


def efficiency(coeffs, torque_nm, omega):
    """Drive efficiency [-]: P_mech / P_el motoring, P_el / P_mech generating ([1]_ ch. 4).

    0 where no mechanical power flows, and where a generating point returns no power
    (P_el >= 0). Works on arrays; not compiled.

    Parameters
    ----------
    coeffs : 1-D float array, (N_LOSS,)
    torque_nm, omega : float or array
        [N m], [rad/s].
    """
    t = np.asarray(torque_nm, dtype=float)
    w = np.asarray(omega, dtype=float)
    p_mech = t * w
    p_el = electric_power(np.asarray(coeffs, dtype=float), t, w)
    num = np.where(p_mech > 0, p_mech, np.where(p_mech < 0, -p_el, 0.0))
    den = np.where(p_mech > 0, p_el, np.where(p_mech < 0, -p_mech, 1.0))
    eta = np.divide(num, den, out=np.zeros(np.broadcast(num, den).shape), where=den > 0)
    eta = np.maximum(eta, 0.0)
    return eta if eta.ndim else float(eta)


# --------------------------------------------------------------------------------------------
# Ratings and the thermal limit (scalar; compiled)
# --------------------------------------------------------------------------------------------

@register_jitable
def _envelope(t_max, p_max, w):
    """min(t_max, p_max / w) for w >= 0 [N m]."""
    return t_max if w * t_max <= p_max else np.true_divide(p_max, w)


@register_jitable
def _derate_fraction(x, band):
    """Share of the continuous envelope at thermal state x: 0 cool, 1 hot [-]."""
    s = 1.0 if x >= 1.0 else 0.0
    if band > 0.0:
        s = min(max(np.true_divide(x - (1.0 - band), band), 0.0), 1.0)
    return s


@register_jitable
def torque_limits(tables, omega, thermal_state):
    """Highest torques at a speed: (motoring >= 0, generating >= 0) [N m] ([1]_ ch. 4).

    Peak envelope min(T_peak, P_peak / |omega|) while the machine is cool (x < 1), the
    continuous one min(T_cont, P_cont / |omega|) once it is hot (x >= 1), or a linear blend
    of the two over the derating band 1 - b <= x <= 1; none above the maximum speed (the
    maximum speed itself is allowed). Motoring and generating share the envelope.

    Parameters
    ----------
    tables : MotorTables
    omega : float
        Shaft speed [rad/s] (either sign).
    thermal_state : float
        x [-] (:func:`thermal_step`).

    Returns
    -------
    (float, float)
        Largest motoring and largest generating torque magnitudes [N m].
    """
    rt = tables.ratings
    t_pk = rt[R_PEAK_TORQUE_NM]
    p_pk = rt[R_PEAK_POWER_W]
    t_ct = rt[R_CONT_TORQUE_NM]
    p_ct = rt[R_CONT_POWER_W]
    w_max = rt[R_MAX_SPEED_RADPS]
    band = tables.thermal[TH_DERATE_BAND]
    w = abs(omega)
    s = _derate_fraction(thermal_state, band)
    t = (1.0 - s) * _envelope(t_pk, p_pk, w) + s * _envelope(t_ct, p_ct, w)
    if w > w_max:
        t = 0.0
    return t, t


@register_jitable
def continuous_loss_power(tables, omega):
    """Loss at the continuous envelope's torque at a speed, P_loss,cont(omega) [W].

    The loss the cooling removes at the hottest allowed temperature (x = 1). Taken on the
    continuous envelope extended beyond the maximum speed (min(T_cont, P_cont / |omega|)),
    so that it is defined, and > 0, at every speed.
    """
    rt = tables.ratings
    t = _envelope(rt[R_CONT_TORQUE_NM], rt[R_CONT_POWER_W], abs(omega))
    return loss_power(tables.loss, t, omega)


@register_jitable
def thermal_step(tables, x, p_loss_w, omega, dt_s):
    """Thermal state after a step of constant loss, the exact solution of
    dx/dt = (u - x) / tau, u = P_loss / P_loss,cont(omega) ([4]_ Sect. 5.3):

        x(t + dt) = u + (x - u) exp(-dt / tau).

    Exact for any dt (two half steps give one full step); not an Euler step.

    Parameters
    ----------
    tables : MotorTables
    x : float
        Normalised temperature (theta - theta_amb) / (theta_max - theta_amb) [-].
    p_loss_w : float
        Losses over the step (:func:`loss_power`) [W].
    omega : float
        Shaft speed over the step [rad/s].
    dt_s : float
        Step length >= 0 [s].

    Returns
    -------
    float
        x after the step [-].
    """
    tau = tables.thermal[TH_TAU_S]
    u = np.true_divide(p_loss_w, continuous_loss_power(tables, omega))
    return u + (x - u) * np.exp(-np.true_divide(dt_s, tau))


@register_jitable
def limit_state(tables, x, omega, dt_s):
    """The thermal state a step's torque limits are read at [-]: the larger of x and the
    state the step would end at if it ran at the limits read at x (:func:`thermal_step` at
    the motoring envelope's loss). A step that would heat the motor through its derating
    band is derated from its start, so x stays at or below 1 whatever the step's length;
    on short steps the two differ by the step's heating, a part in dt / tau."""
    t_lim = torque_limits(tables, omega, x)[0]
    x_end = thermal_step(tables, x, loss_power(tables.loss, t_lim, omega), omega, dt_s)
    return max(x, x_end)


@register_jitable
def time_to_hot_s(tables, x, p_loss_w, omega):
    """Time until x reaches 1 at a constant loss and speed [s]: tau ln((u - x) / (u - 1)),
    u = P_loss / P_loss,cont(omega) (from :func:`thermal_step`'s solution); 0 when x >= 1,
    inf when u <= 1 (x settles at u and never gets there)."""
    tau = tables.thermal[TH_TAU_S]
    u = np.true_divide(p_loss_w, continuous_loss_power(tables, omega))
    t = np.inf
    if x >= 1.0:
        t = 0.0
    elif u > 1.0:
        t = tau * np.log(np.true_divide(u - x, u - 1.0))
    return t


# --------------------------------------------------------------------------------------------
# Building the tables (Python)
# --------------------------------------------------------------------------------------------

def _positive(name, value, *, allow_inf=False):
    if not is_number(value) or not (value > 0) or (math.isinf(value) and not allow_inf) \
            or math.isnan(value):
        rng = "(0, inf]" if allow_inf else "(0, inf)"
        raise HatsimInputError(f"{name} = {value!r}: outside the allowed range {rng}",
                               field=name)
    return float(value)


def _loss_vector(loss_coeffs, peak_base_speed_radps):
    """The N_LOSS loss vector from 5 (k0..k4; omega_fw = the peak base speed) or 6 values."""
    try:
        c = [float(v) for v in loss_coeffs]
    except (TypeError, ValueError):
        raise HatsimInputError(f"loss_coeffs = {loss_coeffs!r}: need 5 or 6 numbers "
                               "(k0..k4 [, omega_fw])", field="loss_coeffs") from None
    if len(c) not in (N_LOSS - 1, N_LOSS):
        raise HatsimInputError(f"loss_coeffs has {len(c)} values: need 5 or 6 "
                               "(k0..k4 [, omega_fw])", field="loss_coeffs")
    for i, v in enumerate(c[:5]):
        if not (math.isfinite(v) and v >= 0.0):
            raise HatsimInputError(f"loss_coeffs k{i} = {v!r}: outside the allowed range "
                                   "[0, inf)", field=f"loss_coeffs[{i}]")
    if len(c) == N_LOSS - 1:
        c.append(peak_base_speed_radps)
    _positive("loss_coeffs[5] (field-weakening speed, rad/s)", c[L_FW_SPEED_RADPS],
              allow_inf=True)
    if c[L_K0] + c[L_K1] + c[L_K2] <= 0.0:
        raise HatsimInputError("loss_coeffs: k0 + k1 + k2 = 0: the loss at the continuous "
                               "rating must be > 0 at every speed (allowed: k0 + k1 + k2 > 0)",
                               field="loss_coeffs")
    return np.array(c, dtype=np.float64)


def peak_time_constant_s(coeffs, peak_torque_nm, peak_power_w, cont_torque_nm, cont_power_w,
                         peak_duration_s):
    """Thermal time constant tau from the peak duration from cold [s] ([4]_ Sect. 5.3).

    From cold (x = 0) at the peak rating, x(t) = u (1 - exp(-t / tau)) with u = P_loss,peak /
    P_loss,cont; x(t_peak) = 1 gives tau = -t_peak / ln(1 - P_loss,cont / P_loss,peak),
    evaluated at the peak base speed omega_b = P_peak / T_peak, where T_peak and P_peak both
    apply (P_loss,cont at the continuous envelope's torque min(T_cont, P_cont / omega_b)).

    Parameters
    ----------
    coeffs : 1-D float array, (N_LOSS,)
        Loss model (:func:`loss_power`).
    peak_torque_nm, peak_power_w, cont_torque_nm, cont_power_w : float
        Ratings [N m], [W].
    peak_duration_s : float
        t_peak [s].

    Returns
    -------
    float
        tau [s].

    Raises
    ------
    HatsimInputError
        When the peak loss does not exceed the continuous loss at the base speed (the peak
        rating would then be sustainable for ever).
    """
    c = np.asarray(coeffs, dtype=np.float64)
    t_pk = _positive("peak_torque_nm", peak_torque_nm)
    p_pk = _positive("peak_power_w", peak_power_w)
    t_ct = _positive("cont_torque_nm", cont_torque_nm)
    p_ct = _positive("cont_power_w", cont_power_w)
    t_peak = _positive("peak_duration_s", peak_duration_s)
    w_b = p_pk / t_pk
    loss_pk = float(loss_power(c, t_pk, w_b))
    loss_ct = float(loss_power(c, _envelope(t_ct, p_ct, w_b), w_b))
    ratio = loss_ct / loss_pk if loss_pk > 0 else math.inf
    if not 0.0 < ratio < 1.0:
        raise HatsimInputError(
            f"continuous/peak loss at the base speed = {ratio!r}: outside the allowed range "
            "(0, 1) (the peak rating must lose more than the continuous one)",
            field="loss_coeffs")
    return -t_peak / math.log1p(-ratio)


def _readonly(values, n):
    a = np.array(values, dtype=np.float64, order="C", copy=True)
    assert a.shape == (n,)
    a.setflags(write=False)
    return a


def motor_tables(peak_torque_nm, peak_power_w, cont_torque_nm, cont_power_w, max_speed_radps,
                 peak_duration_s, loss_coeffs, derate_band=0.0) -> MotorTables:
    """The :class:`MotorTables` of a motor, from plain numbers (validated).

    Parameters
    ----------
    peak_torque_nm : float
        T_peak > 0 [N m].
    peak_power_w : float
        P_peak > 0 [W].
    cont_torque_nm : float
        T_cont in (0, T_peak] [N m].
    cont_power_w : float
        P_cont in (0, P_peak] [W].
    max_speed_radps : float
        omega_max > 0 [rad/s].
    peak_duration_s : float
        t_peak > 0, how long the peak rating lasts from cold [s].
    loss_coeffs : sequence of 5 or 6 floats
        k0..k4 >= 0 (:func:`loss_power`) and optionally omega_fw > 0 (``inf``: no field
        weakening) [rad/s]; with 5, omega_fw = P_peak / T_peak. k0 + k1 + k2 > 0.
    derate_band : float
        b in [0, 1): the envelope goes from peak to continuous over 1 - b <= x <= 1 [-];
        0 switches at x = 1.

    Returns
    -------
    MotorTables

    Raises
    ------
    HatsimInputError
        Naming the field, its value and the allowed range.
    """
    t_pk = _positive("peak_torque_nm", peak_torque_nm)
    p_pk = _positive("peak_power_w", peak_power_w)
    t_ct = _positive("cont_torque_nm", cont_torque_nm)
    p_ct = _positive("cont_power_w", cont_power_w)
    if t_ct > t_pk:
        raise HatsimInputError(f"cont_torque_nm = {cont_torque_nm!r}: outside the allowed "
                               f"range (0, {t_pk:g}] (peak_torque_nm)", field="cont_torque_nm")
    if p_ct > p_pk:
        raise HatsimInputError(f"cont_power_w = {cont_power_w!r}: outside the allowed "
                               f"range (0, {p_pk:g}] (peak_power_w)", field="cont_power_w")
    w_max = _positive("max_speed_radps", max_speed_radps)
    t_peak = _positive("peak_duration_s", peak_duration_s)
    if not (is_number(derate_band) and 0.0 <= derate_band < 1.0):
        raise HatsimInputError(f"derate_band = {derate_band!r}: outside the allowed range "
                               "[0, 1)", field="derate_band")
    loss = _loss_vector(loss_coeffs, p_pk / t_pk)
    tau = peak_time_constant_s(loss, t_pk, p_pk, t_ct, p_ct, t_peak)
    ratings = np.zeros(N_RATINGS)
    ratings[R_PEAK_TORQUE_NM] = t_pk
    ratings[R_PEAK_POWER_W] = p_pk
    ratings[R_CONT_TORQUE_NM] = t_ct
    ratings[R_CONT_POWER_W] = p_ct
    ratings[R_MAX_SPEED_RADPS] = w_max
    ratings[R_PEAK_BASE_SPEED_RADPS] = p_pk / t_pk
    ratings[R_CONT_BASE_SPEED_RADPS] = p_ct / t_ct
    thermal = np.zeros(N_THERMAL)
    thermal[TH_TAU_S] = tau
    thermal[TH_PEAK_DURATION_S] = t_peak
    thermal[TH_DERATE_BAND] = float(derate_band)
    return MotorTables(loss=_readonly(loss, N_LOSS), ratings=_readonly(ratings, N_RATINGS),
                       thermal=_readonly(thermal, N_THERMAL))


# --------------------------------------------------------------------------------------------
# The default motor
# --------------------------------------------------------------------------------------------

def _default_loss_coeffs(efficiency_cont=DEFAULT_EFFICIENCY_CONT,
                         efficiency_best=DEFAULT_EFFICIENCY_BEST):
    """k0..k4 and omega_fw of the default motor from the five conditions of the module
    docstring (efficiency at the continuous rating and at the best point, standby, inverter
    share, speed-loss split)."""
    w_b = DEFAULT_PEAK_POWER_W / DEFAULT_PEAK_TORQUE_NM
    t_c = DEFAULT_CONT_TORQUE_NM
    p_el_c = DEFAULT_CONT_POWER_W / efficiency_cont
    loss_c = p_el_c - DEFAULT_CONT_POWER_W
    k0 = DEFAULT_STANDBY_W
    k1 = DEFAULT_INVERTER_LINEAR_SHARE * p_el_c / t_c
    # best point at w_b: eta* = w_b / (w_b + k1 + 2 sqrt(k2 (k0 + s_b))), so k2 (k0 + s_b) = A^2
    a = 0.5 * (w_b * (1.0 / efficiency_best - 1.0) - k1)
    # continuous rating: k2 t_c^2 = B - s_b; hence (B - s_b)(k0 + s_b) = A^2 t_c^2
    b = loss_c - k0 - k1 * t_c
    disc = (b - k0) ** 2 + 4.0 * (b * k0 - a * a * t_c * t_c)
    s_b = 0.5 * ((b - k0) - math.sqrt(disc))      # the root with copper losses dominating
    k2 = (b - s_b) / (t_c * t_c)
    k3 = DEFAULT_SPEED_LINEAR_SHARE * s_b / w_b
    k4 = (1.0 - DEFAULT_SPEED_LINEAR_SHARE) * s_b / (w_b * w_b)
    return np.array([k0, k1, k2, k3, k4, w_b])


DEFAULT_LOSS_COEFFS = _default_loss_coeffs()
DEFAULT_LOSS_COEFFS.setflags(write=False)
"""Loss vector of the default motor, positions ``L_*`` (derivation: module docstring)."""


def default_motor(derate_band=0.0) -> MotorTables:
    """The e-trailer's default motor (numbers and sources: the module docstring)."""
    return motor_tables(DEFAULT_PEAK_TORQUE_NM, DEFAULT_PEAK_POWER_W, DEFAULT_CONT_TORQUE_NM,
                        DEFAULT_CONT_POWER_W, DEFAULT_MAX_SPEED_RPM * RPM_TO_RADPS,
                        DEFAULT_PEAK_DURATION_S, DEFAULT_LOSS_COEFFS, derate_band)


# --------------------------------------------------------------------------------------------
# Fit to an efficiency map (Python)
# --------------------------------------------------------------------------------------------

def _map_array(name, values):
    a = np.asarray(values, dtype=float)
    if a.ndim != 1:
        raise HatsimInputError(f"{name} has shape {a.shape}: need a 1-D sequence", field=name)
    if not np.all(np.isfinite(a)):
        raise HatsimInputError(f"{name}: values must be finite", field=name)
    return a


def loss_design_matrix(torque_nm, speed_radps, field_weakening_speed_radps):
    """Columns of the loss model for a linear fit: 1, T_eq, T_eq^2, |omega|, omega^2.

    P_loss = design @ (k0, k1, k2, k3, k4) (:func:`loss_power`).
    """
    t = np.asarray(torque_nm, dtype=float)
    w = np.abs(np.asarray(speed_radps, dtype=float))
    t_eq = np.abs(t) * np.maximum(1.0, w / field_weakening_speed_radps)
    return np.column_stack([np.ones_like(t_eq), t_eq, t_eq * t_eq, w, w * w])


def fit_loss_model(torque_nm, speed_radps, efficiency, field_weakening_speed_radps=None,
                   weighting="power") -> LossFit:
    """Fit the loss model to the scattered points of an efficiency map ([1]_ ch. 4, [10]_).

    Each point gives its loss: motoring (T omega > 0, efficiency = P_mech / P_el)
    P_loss = T omega (1/eta - 1); generating (T omega < 0, efficiency = P_el / P_mech)
    P_loss = |T omega| (1 - eta). The coefficients k0..k4 >= 0 minimise the sum of squared
    loss errors, each weighted by 1 / |T omega| by default (non-negative linear least
    squares, ``scipy.optimize.nnls``, on columns scaled to unit norm, which leaves its
    solution unchanged). The weight makes each term the point's loss error relative to its
    power, to first order its efficiency error (d eta = -eta^2 dP_loss / P_mech motoring,
    -dP_loss / |P_mech| generating): the error of a map whose efficiencies are read to a
    fixed number of digits, whose loss errors grow with the power. Unweighted, the fit
    follows the high-power points and misses the standby and low-speed losses.

    Parameters
    ----------
    torque_nm, speed_radps : 1-D float arrays
        The points [N m], [rad/s]; T omega != 0 at every point (a point without mechanical
        power says nothing about its loss).
    efficiency : 1-D float array
        In (0, 1] [-].
    field_weakening_speed_radps : float, optional
        omega_fw [rad/s] (``inf``: none). By default the map's highest |T omega| over its
        highest |T|: the base speed of its envelope, when the points reach it.
    weighting : {"power", "none"}
        "power": the squared loss errors weighted by 1 / (T omega)^2 (above); "none": the
        plain squared loss errors.

    Returns
    -------
    LossFit
        ``coeffs`` (N_LOSS,) in the layout of ``MotorTables.loss`` and ``rms_w`` [W].
    """
    t = _map_array("torque_nm", torque_nm)
    w = _map_array("speed_radps", speed_radps)
    eta = _map_array("efficiency", efficiency)
    if not (t.shape == w.shape == eta.shape):
        raise HatsimInputError(f"torque_nm, speed_radps, efficiency have {t.size}, {w.size}, "
                               f"{eta.size} values: need as many of each", field="efficiency")
    if t.size < N_LOSS - 1:
        raise HatsimInputError(f"the map has {t.size} points: need >= {N_LOSS - 1}",
                               field="efficiency")
    bad = ~((eta > 0.0) & (eta <= 1.0))
    if bad.any():
        raise HatsimInputError(f"efficiency = {float(eta[bad][0])!r}: outside the allowed "
                               "range (0, 1]", field="efficiency")
    p_mech = t * w
    if np.any(p_mech == 0.0):
        i = int(np.flatnonzero(p_mech == 0.0)[0])
        raise HatsimInputError(f"point {i} (torque_nm = {float(t[i])!r}, speed_radps = "
                               f"{float(w[i])!r}) has no mechanical power: need T omega != 0",
                               field="torque_nm")
    loss = np.where(p_mech > 0.0, p_mech * (1.0 / eta - 1.0), -p_mech * (1.0 - eta))
    if field_weakening_speed_radps is None:
        w_fw = float(np.max(np.abs(p_mech)) / np.max(np.abs(t)))
    else:
        w_fw = _positive("field_weakening_speed_radps", field_weakening_speed_radps,
                         allow_inf=True)
    if weighting not in ("power", "none"):
        raise HatsimInputError(f"weighting = {weighting!r}: allowed: 'power', 'none'",
                               field="weighting")
    a = loss_design_matrix(t, w, w_fw)
    row = 1.0 / np.abs(p_mech) if weighting == "power" else np.ones_like(p_mech)
    aw = a * row[:, None]
    scale = np.linalg.norm(aw, axis=0)
    scale[scale == 0.0] = 1.0
    from scipy.optimize import nnls      # here: a run without a map needs no scipy.optimize

    k, _ = nnls(aw / scale, loss * row)
    k = k / scale
    rms = float(np.sqrt(np.mean((a @ k - loss) ** 2)))
    coeffs = np.append(k, w_fw)
    return LossFit(coeffs=coeffs, rms_w=rms)
