"""Normal axle loads of a tractor-semitrailer in longitudinal motion (Fig. 2 of the paper).

Axle 1 is the tractor's front (steer) axle, axle 2 its drive axle, axle 3 the trailer's axle
group (treated as one axle at the group's centre). N1..N3 are the road-normal loads, T2 and T3
the tyre forces, F1..F3 the rolling resistances and R1, R2 the drag of tractor and trailer, as in
Fig. 2 of [1]_. The paper draws these forces but does not solve for N1..N3; this module does,
with the quasi-static pitch equilibrium of [2]_ and [3]_.

References
----------
.. [1] COB 2021, "Dynamic model of a hybrid articulated truck for energy management", Fig. 2
   (``shared/seed/000_a9eab88928232d92.txt``).
.. [2] J. Y. Wong, *Theory of Ground Vehicles*, 4th ed., Wiley, 2008, ch. 3 (performance
   characteristics of road vehicles: normal loads and maximum tractive effort of a
   tractor-semitrailer).
.. [3] T. D. Gillespie, *Fundamentals of Vehicle Dynamics*, SAE, 1992, ch. 2 (acceleration
   performance: axle loads of a tractor-semitrailer).

Notes
-----
Model and assumptions (shared by every function here):

* Two rigid bodies, tractor and trailer, joined at the fifth wheel / kingpin, a single point at
  height ``fifth_wheel_h_m`` above the road. Suspension travel and pitch angles are ignored, so
  the geometry does not change with the load.
* Quasi-static: the longitudinal acceleration ``a`` enters as a d'Alembert force ``m a`` acting
  rearwards at each body's centre of gravity. The pitch inertia of the bodies and the
  rotational inertia of the wheels are ignored (their moments are small against ``m a h``).
* Coordinates are road-fixed: x along the road (forward), z normal to it. Gravity has the
  components ``-m g sin(theta)`` (along, theta > 0 uphill) and ``-m g cos(theta)`` (normal).
* Aerodynamic drag of each body acts rearwards at ``aero_height_m``; aerodynamic lift and pitch
  moment are ignored. Because nothing else acts normal to the road, the vertical balance is
  exact: N1 + N2 + N3 = (m_tractor + m_trailer) g cos(theta), whatever a, theta and the drag.
* Tyre longitudinal forces (T2, T3, F1..F3) act at the contact patches, at road level. Taking
  moments about a contact point removes them from the balance. The rolling-resistance moments,
  i.e. the forward shift of each normal force inside its contact patch, are neglected; rolling
  resistance acts only as a road-level force.
* The kingpin force does enter the trailer's balance, and it depends on the trailer's own tyre
  force: an e-axle that pushes the trailer takes drawbar pull off the tractor, and that force
  acts at the kingpin height. So :func:`axle_loads` takes the net longitudinal road force on the
  trailer tyres, ``trailer_tyre_force_n`` = T3 - F3 (0 for a towed trailer whose rolling
  resistance is neglected). The tractor's tyre forces need no input: they act at road level on
  the tractor, whose moments are taken about a contact point.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hatsim.errors import HatsimInputError


class AxleLoads(NamedTuple):
    """Normal axle loads and kingpin forces [N] (floats or arrays of the same shape)."""

    n1_n: object
    """Road-normal load on axle 1, tractor front [N]."""
    n2_n: object
    """Road-normal load on axle 2, tractor drive [N]."""
    n3_n: object
    """Road-normal load on axle (group) 3, trailer [N]."""
    kingpin_fz_n: object
    """Road-normal load of the trailer on the fifth wheel, positive pressing down [N]."""
    kingpin_fx_n: object
    """Road-parallel pull of the tractor on the trailer, positive forward (drawbar pull) [N]."""


def axle_loads(m_tractor_kg, m_trailer_kg, wheelbase_m, tractor_cog_x_m, tractor_cog_h_m,
               fifth_wheel_x_m, fifth_wheel_h_m, kingpin_to_axle_m, trailer_cog_x_m,
               trailer_cog_h_m, slope_rad, accel_mps2, aero_force_tractor_n,
               aero_force_trailer_n, aero_height_m, gravity_mps2=9.81,
               trailer_tyre_force_n=0.0):
    r"""Normal loads N1, N2, N3 and the kingpin forces of a tractor-semitrailer [N].

    Quasi-static pitch equilibrium of the two bodies of Fig. 2 of [1]_, after [2]_ and [3]_.
    Pure arithmetic and numpy ufuncs: every argument may be a float or a numpy array
    (broadcast together), and the function compiles unchanged with ``numba.njit``. Its first ten
    arguments are what :func:`axle_geometry` returns.

    Parameters
    ----------
    m_tractor_kg, m_trailer_kg : float or array
        Masses of tractor :math:`m_1` and trailer including payload :math:`m_2` [kg].
    wheelbase_m : float or array
        Tractor wheelbase :math:`l`, axle 1 to axle 2 [m].
    tractor_cog_x_m, tractor_cog_h_m : float or array
        Tractor centre of gravity: distance behind axle 1 :math:`b_1` and height
        :math:`h_1` [m].
    fifth_wheel_x_m, fifth_wheel_h_m : float or array
        Fifth wheel (= kingpin): distance behind axle 1 :math:`x_5` and height
        :math:`h_5` [m].
    kingpin_to_axle_m : float or array
        Kingpin to the centre of the trailer axle group :math:`L_t` [m].
    trailer_cog_x_m, trailer_cog_h_m : float or array
        Trailer centre of gravity: distance behind the kingpin :math:`c` and height
        :math:`h_2` [m].
    slope_rad : float or array
        Road angle :math:`\theta`, positive uphill [rad].
    accel_mps2 : float or array
        Longitudinal acceleration :math:`a`, positive speeding up, negative braking [m/s^2].
    aero_force_tractor_n, aero_force_trailer_n : float or array
        Aerodynamic drag :math:`D_1, D_2` on tractor and trailer (R1, R2 of Fig. 2), positive
        acting rearwards [N].
    aero_height_m : float or array
        Height above the road at which both drag forces act :math:`h_a` [m].
    gravity_mps2 : float
        :math:`g` [m/s^2].
    trailer_tyre_force_n : float or array, default 0
        Net longitudinal road force on the trailer tyres :math:`X_3 = T_3 - F_3` of Fig. 2,
        positive forward (e-axle driving), negative when it brakes or regenerates [N].

    Returns
    -------
    n1, n2, n3 : float or array
        Road-normal loads on axles 1, 2 and 3 [N].
    kingpin_fz : float or array
        Road-normal force between trailer and fifth wheel, positive pressing the tractor
        down [N].
    kingpin_fx : float or array
        Road-parallel force of the tractor on the trailer, positive pulling it forward [N].

    Notes
    -----
    Write :math:`A_i = a + g \sin\theta` (d'Alembert plus grade force per unit mass, acting
    rearwards at each centre of gravity) and take moments counter-clockwise positive with x
    forward and z up.

    *Trailer, force balance along the road*, with the kingpin pull :math:`F_x`:

    .. math:: F_x = m_2 A + D_2 - X_3

    *Trailer, moments about the contact point of axle 3* (the tyre forces X3 and N3 act there
    and drop out; the kingpin lies :math:`L_t` ahead and :math:`h_5` up, the centre of gravity
    :math:`L_t - c` ahead):

    .. math::

        F_z = \frac{(L_t - c)\, m_2 g \cos\theta - h_2 m_2 A - h_a D_2 + h_5 F_x}{L_t}

    *Trailer, force balance normal to the road*: :math:`N_3 = m_2 g \cos\theta - F_z`.
    Substituting :math:`F_x` gives the form that shows the load transfer,

    .. math::

        N_3 = \frac{c\, m_2 g \cos\theta + (h_2 - h_5) m_2 A + (h_a - h_5) D_2
              + h_5 X_3}{L_t}

    *Tractor, moments about the contact point of axle 2*. The trailer presses on the fifth
    wheel with :math:`F_z` at :math:`l - x_5` ahead of axle 2 and pulls it back with
    :math:`F_x` at height :math:`h_5`; the tractor's own tyre forces act at road level:

    .. math::

        N_1 = \frac{(l - b_1)\, m_1 g \cos\theta - h_1 m_1 A - h_a D_1
              + (l - x_5) F_z - h_5 F_x}{l}

    *Tractor, force balance normal to the road*: :math:`N_2 = m_1 g \cos\theta + F_z - N_1`.

    For the usual truck, with the fifth wheel not behind the drive axle (:math:`x_5 \le l`) and
    the trailer's centre of gravity and the centre of pressure above the kingpin
    (:math:`h_2, h_a > h_5`), acceleration, climbing and drag all take load off axle 1, and
    acceleration and trailer drag put load on axle 3; climbing does so while
    :math:`\tan\theta < (h_2 - h_5)/c` (as shares of the normal weight, always). Braking does
    the opposite. Aerodynamic lift and the rolling-resistance moments are neglected (see the
    module notes). No load is clipped at zero: a negative N means that axle has lifted off and
    the model no longer applies.

    References
    ----------
    .. [1] COB 2021, Fig. 2.
    .. [2] Wong, *Theory of Ground Vehicles*, ch. 3.
    .. [3] Gillespie, *Fundamentals of Vehicle Dynamics*, ch. 2.
    """
    g_cos = gravity_mps2 * np.cos(slope_rad)
    along = accel_mps2 + gravity_mps2 * np.sin(slope_rad)

    # Trailer: force balance along the road, then moments about the axle-3 contact point.
    fx = m_trailer_kg * along + aero_force_trailer_n - trailer_tyre_force_n
    fz = ((kingpin_to_axle_m - trailer_cog_x_m) * m_trailer_kg * g_cos
          - trailer_cog_h_m * m_trailer_kg * along
          - aero_height_m * aero_force_trailer_n
          + fifth_wheel_h_m * fx) / kingpin_to_axle_m
    n3 = m_trailer_kg * g_cos - fz

    # Tractor: moments about the axle-2 contact point, then the normal force balance.
    n1 = ((wheelbase_m - tractor_cog_x_m) * m_tractor_kg * g_cos
          - tractor_cog_h_m * m_tractor_kg * along
          - aero_height_m * aero_force_tractor_n
          + (wheelbase_m - fifth_wheel_x_m) * fz
          - fifth_wheel_h_m * fx) / wheelbase_m
    n2 = m_tractor_kg * g_cos + fz - n1
    return n1, n2, n3, fz, fx


def axle_geometry(truck):
    """Masses and geometry of a truck as a flat tuple of floats, in :func:`axle_loads` order.

    The tuple is the first ten arguments of :func:`axle_loads`, so a compiled kernel can call
    ``axle_loads(*geom, slope_rad, accel_mps2, d1, d2, aero_height_m, gravity_mps2)``
    (numba accepts ``*`` on a tuple).

    Parameters
    ----------
    truck : hatsim.vehicle.Truck

    Returns
    -------
    tuple of float
        (m_tractor_kg, m_trailer_kg, wheelbase_m, tractor_cog_x_m, tractor_cog_h_m,
        fifth_wheel_x_m, fifth_wheel_h_m, kingpin_to_axle_m, trailer_cog_x_m,
        trailer_cog_h_m), in kg and m.
    """
    tr, tl = truck.tractor, truck.trailer
    return (float(tr.mass_kg), float(tl.mass_kg), float(tr.wheelbase_m),
            float(tr.cog_from_front_axle_m), float(tr.cog_height_m),
            float(tr.fifth_wheel_from_front_axle_m), float(tr.fifth_wheel_height_m),
            float(tl.kingpin_to_axle_m), float(tl.cog_from_kingpin_m), float(tl.cog_height_m))


def aero_split(aero_force_n, trailer_share=0.5):
    """Split the total drag between tractor and trailer, (D1, D2) = ((1 - s) D, s D) [N].

    The paper's Fig. 2 draws a drag R1 on the tractor and R2 on the trailer but gives one
    drag coefficient for the whole truck (Eq. 2). On a tractor-semitrailer the drag is spread:
    the cab front and the tractor's underbody on one side, the tractor-trailer gap, the
    trailer's sides, underbody and base on the other, and their shares change with the cab,
    the gap and any trailer skirts or boat tail. Without a measured breakdown hatsim's default
    is an even split, s = 0.5. The choice matters little: for ``generic_40t`` at 80 km/h
    (drag about 1.85 kN, centre of pressure 2.0 m) moving all the drag from tractor to trailer
    raises N1 by about 0.4 kN and N3 by about 0.2 kN, under 1 % of either load.

    Parameters
    ----------
    aero_force_n : float or array
        Total drag D, positive acting rearwards [N].
    trailer_share : float
        Share s of the drag acting on the trailer, in [0, 1] [-].
    """
    if not 0.0 <= trailer_share <= 1.0:
        raise HatsimInputError(f"aero trailer_share = {trailer_share!r}: outside the allowed "
                               "range [0, 1]", field="trailer_share")
    return (1.0 - trailer_share) * aero_force_n, trailer_share * aero_force_n


def axle_loads_for_truck(truck, slope_rad, accel_mps2, aero_force_n, aero_trailer_share=0.5,
                         trailer_tyre_force_n=0.0):
    """Normal axle loads of ``truck`` on a grade, accelerating, with drag [N].

    Python-level convenience over :func:`axle_loads`; the inputs may be arrays over a route.

    Parameters
    ----------
    truck : hatsim.vehicle.Truck
    slope_rad : float or array
        Road angle, positive uphill [rad].
    accel_mps2 : float or array
        Longitudinal acceleration [m/s^2].
    aero_force_n : float or array
        Total aerodynamic drag, positive acting rearwards [N] (e.g.
        :func:`hatsim.physics.loads.aero_drag_force`).
    aero_trailer_share : float, default 0.5
        Share of the drag acting on the trailer, see :func:`aero_split` [-].
    trailer_tyre_force_n : float or array, default 0
        Net longitudinal road force on the trailer tyres T3 - F3, positive forward [N].

    Returns
    -------
    AxleLoads
        Named tuple (n1_n, n2_n, n3_n, kingpin_fz_n, kingpin_fx_n) [N].
    """
    slope = np.asarray(slope_rad, dtype=float)
    accel = np.asarray(accel_mps2, dtype=float)
    d1, d2 = aero_split(np.asarray(aero_force_n, dtype=float), aero_trailer_share)
    x3 = np.asarray(trailer_tyre_force_n, dtype=float)
    out = axle_loads(*axle_geometry(truck), slope, accel, d1, d2,
                     truck.aero.centre_of_pressure_height_m, truck.gravity_mps2, x3)
    if all(np.ndim(v) == 0 for v in (slope, accel, d1, x3)):
        out = tuple(float(v) for v in out)
    return AxleLoads(*out)


def static_axle_loads(truck):
    """Static normal axle loads of ``truck`` on a level road at rest (theta = 0, a = 0) [N].

    Parameters
    ----------
    truck : hatsim.vehicle.Truck

    Returns
    -------
    AxleLoads
        Named tuple of floats (n1_n, n2_n, n3_n, kingpin_fz_n, kingpin_fx_n) [N];
        ``._asdict()`` gives a dict. Divide by ``truck.gravity_mps2`` for kg.
    """
    return axle_loads_for_truck(truck, 0.0, 0.0, 0.0)


def adhesion_limit(normal_load_n, mu):
    """Largest longitudinal tyre force the road can take, mu N [N].

    Coulomb friction at the contact patch: an axle carrying the normal load N on a road of
    peak adhesion coefficient mu can transmit at most mu N before it spins or locks (Wong [2]_,
    ch. 3, maximum tractive effort). A negative load (an axle lifted off) gives no adhesion.

    Parameters
    ----------
    normal_load_n : float or array
        Road-normal load N on the axle [N].
    mu : float or array
        Peak adhesion coefficient (``Tyres.mu_peak``) [-].
    """
    return mu * np.maximum(normal_load_n, 0.0)
