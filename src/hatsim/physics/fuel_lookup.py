"""The engine's fuel rate as a compiled scalar lookup, for the simulation loop and optimisers.

:func:`fuel_rate` gives the same fuel rate and out-of-map flag as
:meth:`hatsim.physics.engine.FuelMap.lookup` (engines with a map) or as the Willans branch of
:func:`hatsim.physics.engine.engine_fuel_rate_g_per_s` (engines without one), for one
operating point, in code that numba compiles (``numba.njit``) and inlines into a larger
compiled loop. Everything it needs is a :class:`FuelTables`, a namedtuple of plain arrays
built once per engine by :func:`fuel_tables`.

The map is the same Delaunay triangulation as :class:`~hatsim.physics.engine.FuelMap`'s, in
the coordinates (torque [N m], speed [rpm]) -- speed kept in rpm as VECTO does ([1]_,
Sect. 5.1) -- and the fuel rate is the plane of the enclosing triangle. Speeds passed in and
out are omega [rad/s]; rpm appears only in the map's own coordinates and in names ending in
``_rpm``.

Point location uses a uniform grid over the map's bounding box whose cells list the triangles
that overlap them (compressed rows: ``cell_start``, ``cell_tri``), so a lookup tests a few
triangles, not all. The inside test is scipy's (``Delaunay.find_simplex``): a point lies in a
triangle when its barycentric coordinates, computed from ``Delaunay.transform`` with the same
arithmetic, are all in [-tol, 1 + tol], and never when it lies more than ``tol`` (absolute)
outside the map's bounding box.

References
----------
.. [1] VECTO 3.0.1 notes (``shared/data/vecto/VECTO-3.0.1-NOTES.md``), Sect. 5.1 (fuel map:
   Delaunay triangulation in (torque [N m], speed [rpm]), plane of the enclosing triangle,
   no extrapolation) and Sect. 4.2 (full-load and drag curves).
.. [2] L. Guzzella and A. Sciarretta, *Vehicle Propulsion Systems*, 3rd ed., Springer, 2013,
   ch. 3 (the Willans line).

Notes
-----
Where a point lies within the tolerance band of several triangles whose planes differ there
(next to an edge of a sliver triangle, just outside a corner of the hull, and above all at
the corners where out-of-map points are clamped to), ``find_simplex`` returns whichever
triangle its walk meets first -- and may find none -- depending on the previous point of
the batch, so :meth:`~hatsim.physics.engine.FuelMap.lookup` is defined there only to about
1e-9 relative. This module takes, deterministically, the triangle with the largest smallest
barycentric coordinate, which contains the point when any does.

Degenerate triangles (zero area: scipy stores a NaN transform) are never chosen, as in
scipy; scipy's brute-force fallback then also accepts a neighbour of one within sqrt(tol),
which is not reproduced. The maps at hand have none.
"""

from __future__ import annotations

import collections
import math
from functools import lru_cache

import numba
import numpy as np

from hatsim.physics.driveline import _single_threaded_blas
from hatsim.physics.engine import (EDGE_TOLERANCE, RADPS_TO_RPM, FuelMap, curve_torque,
                                   engine_curves)
from hatsim.vehicle import J_PER_KWH, RPM_TO_RADPS, Engine

_inl = numba.njit(cache=True, inline="always")
_curve_torque = _inl(curve_torque)

# ---- positions in FuelTables.scalars --------------------------------------------------------
(S_HAS_MAP, S_TORQUE_SCALE_NM, S_EDGE_TORQUE_NM, S_SPEED_MIN_RPM, S_SPEED_MAX_RPM,
 S_SPEED_SCALE_RPM, S_HULL_TOL_RPM, S_BOX_TORQUE_MIN_NM, S_BOX_TORQUE_MAX_NM,
 S_BOX_SPEED_MIN_RPM, S_BOX_SPEED_MAX_RPM, S_GRID_TORQUE0_NM, S_GRID_SPEED0_RPM,
 S_GRID_INV_DTORQUE, S_GRID_INV_DSPEED, S_GRID_N_TORQUE, S_GRID_N_SPEED, S_DISPLACEMENT_L,
 S_WILLANS_BSFC_G_PER_KWH, S_WILLANS_FRICTION_MEP_BAR) = range(20)
N_SCALARS = 20
"""Length of ``FuelTables.scalars``; the ``S_*`` constants are the positions in it:

================================  ===============================================================
``S_HAS_MAP``                     1.0: read the map; 0.0: the Willans line
``S_TORQUE_SCALE_NM``             torque range of the map points, at least 1 [N m]
``S_EDGE_TORQUE_NM``              ``EDGE_TOLERANCE`` x torque scale: a torque clamped by more
                                  is flagged [N m]
``S_SPEED_MIN_RPM``               lowest speed of the map points [rpm]
``S_SPEED_MAX_RPM``               highest speed of the map points [rpm]
``S_SPEED_SCALE_RPM``             their difference, at least 1 (nearest-point distance) [rpm]
``S_HULL_TOL_RPM``                tolerance of the hull-edge test, 1e-12 x speed range [rpm]
``S_BOX_TORQUE_MIN_NM``           bounding box of the triangulation: lowest torque [N m]
``S_BOX_TORQUE_MAX_NM``           highest torque [N m]
``S_BOX_SPEED_MIN_RPM``           lowest speed [rpm]
``S_BOX_SPEED_MAX_RPM``           highest speed [rpm]
``S_GRID_TORQUE0_NM``             torque of the grid's first cell edge [N m]
``S_GRID_SPEED0_RPM``             speed of the grid's first cell edge [rpm]
``S_GRID_INV_DTORQUE``            cells per N m [1/(N m)]
``S_GRID_INV_DSPEED``             cells per rpm [1/rpm]
``S_GRID_N_TORQUE``               number of cells along torque [-]
``S_GRID_N_SPEED``                number of cells along speed [-]
``S_DISPLACEMENT_L``              displacement V_d [l] (Willans)
``S_WILLANS_BSFC_G_PER_KWH``      marginal BSFC b_m [g/kWh] (Willans)
``S_WILLANS_FRICTION_MEP_BAR``    friction mean effective pressure p_mf [bar] (Willans)
================================  ===============================================================
"""

# ---- columns of FuelTables.tri_transform and FuelTables.hull_edges ---------------------------
(TR_T00, TR_T01, TR_T10, TR_T11, TR_R_TORQUE, TR_R_SPEED) = range(6)
(HE_SPEED0, HE_TORQUE0, HE_SPEED1, HE_TORQUE1) = range(4)

FUEL_TABLES = (
    ("scalars", np.float64, 1),
    ("full_speed_radps", np.float64, 1),
    ("full_torque_nm", np.float64, 1),
    ("drag_speed_radps", np.float64, 1),
    ("drag_torque_nm", np.float64, 1),
    ("node_torque_nm", np.float64, 1),
    ("node_speed_rpm", np.float64, 1),
    ("node_fuel_g_per_s", np.float64, 1),
    ("tri_transform", np.float64, 2),
    ("tri_fuel_g_per_s", np.float64, 2),
    ("cell_start", np.int64, 1),
    ("cell_tri", np.int64, 1),
    ("hull_edges", np.float64, 2),
)
"""The arrays of a :class:`FuelTables`: (name, dtype, ndim), in field order.

=====================  =======  ====================================================================
``scalars``            float64  (N_SCALARS,) constants, positions ``S_*`` (see :data:`N_SCALARS`)
``full_speed_radps``   float64  (n,) full-load curve speeds [rad/s]
``full_torque_nm``     float64  (n,) full-load curve torques [N m]
``drag_speed_radps``   float64  (m,) drag curve speeds [rad/s]
``drag_torque_nm``     float64  (m,) drag curve torques, <= 0 [N m]
``node_torque_nm``     float64  (p,) torques of the map points [N m]
``node_speed_rpm``     float64  (p,) speeds of the map points [rpm]
``node_fuel_g_per_s``  float64  (p,) fuel rate at the map points [g/s]
``tri_transform``      float64  (k, 6) per triangle: scipy's ``Delaunay.transform`` as
                                T00, T01, T10, T11, r_torque, r_speed (columns ``TR_*``)
``tri_fuel_g_per_s``   float64  (k, 3) fuel rate at the triangle's three vertices [g/s]
``cell_start``         int64    (n_cells + 1,) triangles of cell c are
                                ``cell_tri[cell_start[c]:cell_start[c + 1]]``; cell
                                c = i_speed * n_torque + i_torque
``cell_tri``           int64    (cell_start[-1],) triangle indices, by cell
``hull_edges``         float64  (e, 4) the hull's boundary edges as speed0 [rpm], torque0 [N m],
                                speed1, torque1 (columns ``HE_*``), in scipy's
                                ``Delaunay.convex_hull`` order
=====================  =======  ====================================================================

An engine without a map has one-element placeholders for the map's arrays (and a single empty
cell), so one compiled function serves both kinds.
"""

FuelTables = collections.namedtuple("FuelTables", [name for name, _, _ in FUEL_TABLES])
FuelTables.__doc__ = """Arrays of the compiled fuel lookup (fields: :data:`FUEL_TABLES`)."""

INSIDE_TOL = 1e-9
"""Barycentric tolerance of the first read ([-]; ``delaunay_linear``'s default)."""
CLAMPED_TOL = 1e-6
"""Barycentric tolerance of the read at a clamped point [-]."""
FULL_LOAD_TOL = 1e-9
"""Share of the torque scale a point may lie above the full-load curve and still count as
inside the map [-]."""
CLAMP_PAD = 1e-9
"""Share of the torque range at a speed that a clamped point is kept inside it [-]."""
SPEED_MOVED_RPM = 1e-6
"""A speed clamped by more than this counts as moved (flagged) [rpm]."""
GRID_CELLS_PER_SQRT_TRI = 2.0
"""Grid cells along each axis per square root of the number of triangles [-]."""
_CELL_MARGIN_REL = 1e-5
"""Margin on a triangle's box when it is put in cells, as a share of its extent [-]; covers
the band of CLAMPED_TOL (the band reaches 3 tol x extent beyond the triangle)."""


# --------------------------------------------------------------------------------------------
# Building the tables
# --------------------------------------------------------------------------------------------

def _readonly(a, dtype, ndim):
    """A read-only C-contiguous copy of ``a``."""
    a = np.array(a, dtype=dtype, order="C", copy=True)
    if a.ndim != ndim:
        raise ValueError(f"table has {a.ndim} dimensions, expected {ndim}")
    a.setflags(write=False)
    return a


def _cell_index(x, x0, inv_dx, n):
    """Grid cell along one axis (clamped to [0, n - 1]); the formula of :func:`_cell`."""
    i = np.floor((np.asarray(x, dtype=float) - x0) * inv_dx)
    return np.clip(i, 0, n - 1).astype(np.int64)


def _grid(tri, box_lo, box_hi):
    """Grid geometry and the CSR lists of the triangles overlapping each cell."""
    ntri = tri.simplices.shape[0]
    n_ax = max(1, int(math.ceil(GRID_CELLS_PER_SQRT_TRI * math.sqrt(ntri))))
    ext = np.maximum(box_hi - box_lo, 1e-300)
    inv = n_ax / ext
    corners = tri.points[tri.simplices]                     # (k, 3, 2): (torque, rpm)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    size = hi - lo
    margin = _CELL_MARGIN_REL * size + 1e-9 * size.sum(axis=1, keepdims=True) + 1e-12 * ext
    lo, hi = lo - margin, hi + margin
    i0 = _cell_index(lo[:, 0], box_lo[0], inv[0], n_ax)
    i1 = _cell_index(hi[:, 0], box_lo[0], inv[0], n_ax)
    j0 = _cell_index(lo[:, 1], box_lo[1], inv[1], n_ax)
    j1 = _cell_index(hi[:, 1], box_lo[1], inv[1], n_ax)
    lists = [[] for _ in range(n_ax * n_ax)]
    for k in range(ntri):
        for j in range(j0[k], j1[k] + 1):
            for i in range(i0[k], i1[k] + 1):
                lists[j * n_ax + i].append(k)
    start = np.zeros(n_ax * n_ax + 1, dtype=np.int64)
    start[1:] = np.cumsum([len(c) for c in lists])
    cells = np.array([k for c in lists for k in c], dtype=np.int64)
    return (n_ax, inv), start, cells


def _map_tables(fm: FuelMap):
    """Arrays and scalars describing ``fm``'s triangulation (see :data:`FUEL_TABLES`)."""
    tri = fm._tri
    box_lo = np.asarray(tri.min_bound, dtype=float)
    box_hi = np.asarray(tri.max_bound, dtype=float)
    (n_ax, inv), start, cells = _grid(tri, box_lo, box_hi)
    # scipy computes the transform on first access with one tiny LAPACK solve a triangle;
    # with OpenBLAS's threads on (and spinning) that took 2.4 s instead of 1 ms on two busy
    # cores. One thread gives the same bytes.
    with _single_threaded_blas():
        tr = tri.transform                                    # (k, 3, 2)
    transform = np.column_stack([tr[:, 0, 0], tr[:, 0, 1], tr[:, 1, 0], tr[:, 1, 1],
                                 tr[:, 2, 0], tr[:, 2, 1]])
    e = tri.points[tri.convex_hull]                           # (edges, 2 ends, (torque, rpm))
    edges = np.column_stack([e[:, 0, 1], e[:, 0, 0], e[:, 1, 1], e[:, 1, 0]])
    s = {S_HAS_MAP: 1.0, S_TORQUE_SCALE_NM: fm._torque_scale,
         S_EDGE_TORQUE_NM: EDGE_TOLERANCE * fm._torque_scale,
         S_SPEED_MIN_RPM: fm.speed_min_rpm, S_SPEED_MAX_RPM: fm.speed_max_rpm,
         S_SPEED_SCALE_RPM: max(fm.speed_max_rpm - fm.speed_min_rpm, 1.0),
         S_HULL_TOL_RPM: 1e-12 * max(float(np.ptp(tri.points[:, 1])), 1.0),
         S_BOX_TORQUE_MIN_NM: box_lo[0], S_BOX_TORQUE_MAX_NM: box_hi[0],
         S_BOX_SPEED_MIN_RPM: box_lo[1], S_BOX_SPEED_MAX_RPM: box_hi[1],
         S_GRID_TORQUE0_NM: box_lo[0], S_GRID_SPEED0_RPM: box_lo[1],
         S_GRID_INV_DTORQUE: inv[0], S_GRID_INV_DSPEED: inv[1],
         S_GRID_N_TORQUE: float(n_ax), S_GRID_N_SPEED: float(n_ax)}
    arrays = dict(node_torque_nm=fm.points[:, 1], node_speed_rpm=fm.points[:, 0],
                  node_fuel_g_per_s=fm._values, tri_transform=transform,
                  tri_fuel_g_per_s=fm._values[tri.simplices], cell_start=start,
                  cell_tri=cells, hull_edges=edges)
    return s, arrays


def _placeholder_map_tables():
    """One-element map arrays and a single empty cell, for an engine without a map."""
    s = {S_HAS_MAP: 0.0, S_TORQUE_SCALE_NM: 1.0, S_SPEED_SCALE_RPM: 1.0,
         S_GRID_N_TORQUE: 1.0, S_GRID_N_SPEED: 1.0}
    arrays = dict(node_torque_nm=np.zeros(1), node_speed_rpm=np.zeros(1),
                  node_fuel_g_per_s=np.zeros(1), tri_transform=np.zeros((1, 6)),
                  tri_fuel_g_per_s=np.zeros((1, 3)), cell_start=np.zeros(2, dtype=np.int64),
                  cell_tri=np.zeros(1, dtype=np.int64), hull_edges=np.zeros((1, 4)))
    return s, arrays


def _build_tables(engine: Engine) -> FuelTables:
    if engine.fuel_map is not None:
        s, arrays = _map_tables(FuelMap.from_engine(engine))
    else:
        s, arrays = _placeholder_map_tables()
    scalars = np.zeros(N_SCALARS)
    for k, v in s.items():
        scalars[k] = v
    scalars[S_DISPLACEMENT_L] = engine.displacement_l
    scalars[S_WILLANS_BSFC_G_PER_KWH] = engine.willans_bsfc_g_per_kwh
    scalars[S_WILLANS_FRICTION_MEP_BAR] = engine.willans_friction_mep_bar
    fs, ft, ds, dt = engine_curves(engine)
    arrays.update(scalars=scalars, full_speed_radps=fs, full_torque_nm=ft,
                  drag_speed_radps=ds, drag_torque_nm=dt)
    return FuelTables(**{name: _readonly(arrays[name], dtype, ndim)
                         for name, dtype, ndim in FUEL_TABLES})


@lru_cache(maxsize=32)
def _tables_cached(engine_json: str) -> FuelTables:
    from hatsim._table_cache import cached_arrays

    names = tuple(name for name, _, _ in FUEL_TABLES)
    arrays = cached_arrays(
        "fuel", engine_json,
        lambda: _build_tables(Engine.model_validate_json(engine_json))._asdict(), names)
    return FuelTables(**{name: _readonly(arrays[name], dtype, ndim)
                         for name, dtype, ndim in FUEL_TABLES})


def fuel_tables(engine: Engine) -> FuelTables:
    """The arrays :func:`fuel_rate` needs for ``engine`` (cached per engine, in memory and on
    disk (:mod:`hatsim._table_cache`: a later process loads the same bytes instead of
    triangulating the map again), read-only).

    With a ``fuel_map``: its triangulation as :meth:`FuelMap.from_engine
    <hatsim.physics.engine.FuelMap.from_engine>` builds it (in (torque [N m], speed [rpm]),
    [1]_ Sect. 5.1), with the drag and full-load curves. Without one: the Willans constants
    (``displacement_l``, ``willans_bsfc_g_per_kwh``, ``willans_friction_mep_bar``) and the
    drag curve, with placeholder map arrays.

    Parameters
    ----------
    engine : hatsim.vehicle.Engine

    Returns
    -------
    FuelTables
        C-contiguous read-only arrays, dtypes and dimensions as :data:`FUEL_TABLES`.
    """
    return _tables_cached(engine.model_dump_json())


# --------------------------------------------------------------------------------------------
# Compiled lookup
#
# Written so that numba can prune the reference counting of ``ft``'s arrays; where it cannot,
# it does an atomic incref and decref of all 13 arrays per call, which costs several times
# the lookup itself. Hence, on the path of every call: no ``break`` and no early ``return``; no
# operation that can raise (Python's float division tests for zero: divisions are
# ``np.true_divide``); no array read inside a branch or a conditional expression, except in
# the single branch to the clamped read, after which ``fuel_rate`` reads ``ft`` again in
# straight-line code; no calls to separately compiled functions (everything is inlined).
# ``test_fuel_lookup.py`` checks that a compiled loop over ``fuel_rate`` has no refcount call.
# --------------------------------------------------------------------------------------------

@_inl
def _clip(x, lo, hi):
    """``np.clip`` of a scalar: min(max(x, lo), hi)."""
    y = x if x > lo else lo
    return y if y < hi else hi


@_inl
def _cell(ft, torque_nm, speed_rpm):
    """Grid cell holding (torque [N m], speed [rpm]), clamped to the grid (NaN: cell 0).

    floor(clip(x, 0, n - 1)), which equals the clip(floor(x), 0, n - 1) the tables are
    built with and keeps ``math.floor`` finite.
    """
    s = ft.scalars
    n_t = s[S_GRID_N_TORQUE]
    n_n = s[S_GRID_N_SPEED]
    x = _clip((torque_nm - s[S_GRID_TORQUE0_NM]) * s[S_GRID_INV_DTORQUE], 0.0, n_t - 1.0)
    y = _clip((speed_rpm - s[S_GRID_SPEED0_RPM]) * s[S_GRID_INV_DSPEED], 0.0, n_n - 1.0)
    return math.floor(y) * int(n_t) + math.floor(x)


@_inl
def _outside_box(ft, torque_nm, speed_rpm, tol):
    """True when the point lies more than ``tol`` beyond the triangulation's bounding box
    (scipy's ``_is_point_fully_outside``)."""
    s = ft.scalars
    return ((torque_nm < s[S_BOX_TORQUE_MIN_NM] - tol) | (torque_nm > s[S_BOX_TORQUE_MAX_NM] + tol)
            | (speed_rpm < s[S_BOX_SPEED_MIN_RPM] - tol)
            | (speed_rpm > s[S_BOX_SPEED_MAX_RPM] + tol))


@_inl
def _barycentric_min_max(ft, k, torque_nm, speed_rpm):
    """Smallest and largest barycentric coordinate of the point in triangle k [-].

    The arithmetic of scipy's ``_barycentric_inside``: c_i = sum_j T[i, j] (x_j - r_j),
    summed from 0, and c_2 = (1 - c_0) - c_1.
    """
    d0 = torque_nm - ft.tri_transform[k, TR_R_TORQUE]
    d1 = speed_rpm - ft.tri_transform[k, TR_R_SPEED]
    c0 = 0.0 + ft.tri_transform[k, TR_T00] * d0
    c0 += ft.tri_transform[k, TR_T01] * d1
    c1 = 0.0 + ft.tri_transform[k, TR_T10] * d0
    c1 += ft.tri_transform[k, TR_T11] * d1
    c2 = 1.0 - c0 - c1
    return min(c0, c1, c2), max(c0, c1, c2)


@_inl
def locate(ft, torque_nm, speed_rpm, tol):
    """Index of the triangle holding (torque [N m], speed [rpm]) within ``tol``, or -1.

    The test of ``scipy.spatial.Delaunay.find_simplex(q, tol=tol)``: a point more than
    ``tol`` outside the bounding box is outside; otherwise it lies in a triangle whose
    barycentric coordinates are all in [-tol, 1 + tol]. Of several such triangles (a point
    on an edge, or in the band around one), the one with the largest smallest coordinate,
    the first of equals in the cell's list.
    """
    c = _cell(ft, torque_nm, speed_rpm)
    m0 = ft.cell_start[c]
    m1 = ft.cell_start[c + 1]
    m1 = m0 if _outside_box(ft, torque_nm, speed_rpm, tol) else m1
    best = -1
    best_min = -np.inf
    for m in range(m0, m1):
        k = ft.cell_tri[m]
        cmin, cmax = _barycentric_min_max(ft, k, torque_nm, speed_rpm)
        better = (cmin >= -tol) & (cmax <= 1.0 + tol) & (cmin > best_min)
        best = k if better else best
        best_min = cmin if better else best_min
    return best


@_inl
def plane_value(ft, k, torque_nm, speed_rpm):
    """Fuel rate on the plane of triangle k at (torque [N m], speed [rpm]) [g/s].

    The arithmetic of ``hatsim.physics.driveline.delaunay_linear``: b = T (x - r),
    barycentric (b_0, b_1, 1 - (b_0 + b_1)), value sum_i b_i v_i.
    """
    d0 = torque_nm - ft.tri_transform[k, TR_R_TORQUE]
    d1 = speed_rpm - ft.tri_transform[k, TR_R_SPEED]
    b0 = ft.tri_transform[k, TR_T00] * d0 + ft.tri_transform[k, TR_T01] * d1
    b1 = ft.tri_transform[k, TR_T10] * d0 + ft.tri_transform[k, TR_T11] * d1
    b2 = 1.0 - (b0 + b1)
    v = ft.tri_fuel_g_per_s
    return b0 * v[k, 0] + b1 * v[k, 1] + b2 * v[k, 2]


@_inl
def _edge_span(ft, m, speed_rpm, tol):
    """Torque range [N m] where hull edge m crosses the speed [rpm]; (inf, -inf) if it does not.

    The rule of ``hatsim.physics.driveline.hull_range`` (axis 0) for one edge: an edge
    along the torque axis (speed span <= tol) gives its two ends, another one its point at
    that speed.
    """
    x0 = ft.hull_edges[m, HE_SPEED0]
    y0 = ft.hull_edges[m, HE_TORQUE0]
    x1 = ft.hull_edges[m, HE_SPEED1]
    y1 = ft.hull_edges[m, HE_TORQUE1]
    xa = min(x0, x1)
    xb = max(x0, x1)
    crosses = (speed_rpm >= xa - tol) & (speed_rpm <= xb + tol)
    vertical = xb - xa <= tol
    s = _clip(np.true_divide(speed_rpm - x0, 1.0 if vertical else x1 - x0), 0.0, 1.0)
    y = y0 + s * (y1 - y0)
    lo = (min(y0, y1) if vertical else y) if crosses else np.inf
    hi = (max(y0, y1) if vertical else y) if crosses else -np.inf
    return lo, hi


@_inl
def hull_torque_range(ft, speed_rpm):
    """Lowest and highest torque of the map's convex hull at a speed [N m] (NaN outside).

    ``hatsim.physics.driveline.hull_range(tri, speed_rpm, axis=0)``, over the hull edges.

    Parameters
    ----------
    ft : FuelTables
    speed_rpm : float
        Speed n [rpm] (the triangulation's coordinate).
    """
    tol = ft.scalars[S_HULL_TOL_RPM]
    lo = np.inf
    hi = -np.inf
    for m in range(ft.hull_edges.shape[0]):
        a, b = _edge_span(ft, m, speed_rpm, tol)
        lo = min(lo, a)
        hi = max(hi, b)
    found = lo < np.inf
    return (lo if found else np.nan), (hi if found else np.nan)


@_inl
def _nearest_node_value(ft, torque_nm, speed_rpm, n_nodes):
    """Fuel rate [g/s] at the nearest of the first ``n_nodes`` map points (0: the first),
    distance in (torque / torque scale, speed / speed scale)."""
    s = ft.scalars
    best = 0
    best_d2 = np.inf
    for p in range(n_nodes):
        a = np.true_divide(ft.node_torque_nm[p] - torque_nm, s[S_TORQUE_SCALE_NM])
        b = np.true_divide(ft.node_speed_rpm[p] - speed_rpm, s[S_SPEED_SCALE_RPM])
        d2 = a * a + b * b
        closer = d2 < best_d2
        best = p if closer else best
        best_d2 = d2 if closer else best_d2
    return ft.node_fuel_g_per_s[best]


@_inl
def clamped_fuel_rate(ft, speed_rpm, torque_nm):
    """Fuel rate at a point outside the map, moved onto its edge [g/s], and the flag.

    Rule 4 of :class:`~hatsim.physics.engine.FuelMap` (VECTO gives NaN there, [1]_
    Sect. 5.1): the speed is clamped to the map's speed range, the torque to [lo + pad,
    hi - pad] of the hull's torque range at that speed (hi capped by the full-load curve,
    pad = 1e-9 (hi - lo)), and the plane is read there with the tolerance
    :data:`CLAMPED_TOL`; where that still misses, the nearest map point's value. The flag
    is set when the speed moved by more than :data:`SPEED_MOVED_RPM` or the torque by more
    than ``EDGE_TOLERANCE`` of the map's torque scale (``scalars[S_EDGE_TORQUE_NM]``).

    Parameters
    ----------
    ft : FuelTables
    speed_rpm : float
        Speed n [rpm].
    torque_nm : float
        Torque T [N m].

    Returns
    -------
    rate_g_per_s : float
    moved : bool
    """
    s = ft.scalars
    n_c = _clip(speed_rpm, s[S_SPEED_MIN_RPM], s[S_SPEED_MAX_RPM])
    lo, hi = hull_torque_range(ft, n_c)
    hi = min(hi, _curve_torque(n_c * RPM_TO_RADPS, ft.full_speed_radps, ft.full_torque_nm))
    pad = CLAMP_PAD * (hi - lo)
    t_c = _clip(torque_nm, lo + pad, hi - pad)
    k = locate(ft, t_c, n_c, CLAMPED_TOL)
    v_plane = plane_value(ft, max(k, 0), t_c, n_c)
    n_nodes = ft.node_torque_nm.shape[0]
    v_node = _nearest_node_value(ft, t_c, n_c, n_nodes if k < 0 else 0)
    rate = v_plane if k >= 0 else v_node
    moved = ((abs(n_c - speed_rpm) > SPEED_MOVED_RPM)
             | (abs(t_c - torque_nm) > ft.scalars[S_EDGE_TORQUE_NM]))
    return rate, moved


@_inl
def willans_fuel_rate(ft, speed_radps, torque_nm, drag_torque_nm):
    """Fuel rate of the Willans line, zero at or below the drag curve [g/s] ([2]_).

    m_dot = b_m max(T omega + p_mf V_d omega / (4 pi), 0) / 3.6e6 for omega > 0 and T above
    the drag torque ``drag_torque_nm`` [N m] at omega, else 0; the arithmetic of
    :func:`hatsim.physics.engine.willans_fuel_rate_g_per_s`.
    """
    s = ft.scalars
    p_f = np.true_divide(s[S_WILLANS_FRICTION_MEP_BAR] * 1e5 * s[S_DISPLACEMENT_L] * 1e-3
                         * speed_radps, 4.0 * np.pi)
    p = torque_nm * speed_radps + p_f
    rate = np.true_divide(s[S_WILLANS_BSFC_G_PER_KWH] * max(p, 0.0), J_PER_KWH)
    return rate if (speed_radps > 0.0) & (torque_nm > drag_torque_nm) else 0.0


@_inl
def fuel_rate(ft, speed_radps, torque_nm):
    """Fuel mass flow of the engine at (omega, T) [g/s] and whether the point was moved.

    The rules of :meth:`hatsim.physics.engine.FuelMap.lookup` ([1]_ Sect. 5.1), in order:
    omega <= 0 -> 0; torque at or below the drag curve (motoring) -> 0; inside the map's
    hull (barycentric tolerance :data:`INSIDE_TOL`) and not above the full-load curve by
    more than 1e-9 of the torque scale -> the plane of the triangle; otherwise
    :func:`clamped_fuel_rate`. Without a map (``scalars[S_HAS_MAP] == 0``) the Willans line
    (:func:`willans_fuel_rate`), never flagged. Scalar; compiled with ``numba.njit(cache=True,
    inline="always")`` for inlining into compiled loops.

    Parameters
    ----------
    ft : FuelTables
        From :func:`fuel_tables`.
    speed_radps : float
        Engine speed omega [rad/s].
    torque_nm : float
        Engine torque T [N m].

    Returns
    -------
    rate_g_per_s : float
        Fuel mass flow [g/s].
    outside : bool
        True when the point lay outside the map and was moved onto its edge.
    """
    t_drag = _curve_torque(speed_radps, ft.drag_speed_radps, ft.drag_torque_nm)
    t_full = _curve_torque(speed_radps, ft.full_speed_radps, ft.full_torque_nm)
    return fuel_rate_at(ft, speed_radps, torque_nm, t_drag, t_full)


@_inl
def fuel_rate_at(ft, speed_radps, torque_nm, t_drag, t_full):
    """:func:`fuel_rate` with the drag and full-load torques at ``speed_radps`` given
    [N m] (a caller trying many torques at one speed reads the curves once)."""
    s = ft.scalars
    above = torque_nm > t_full + FULL_LOAD_TOL * s[S_TORQUE_SCALE_NM]
    active = (speed_radps > 0.0) & (torque_nm > t_drag)
    n = speed_radps * RADPS_TO_RPM
    k = locate(ft, torque_nm, n, INSIDE_TOL)
    rate = plane_value(ft, max(k, 0), torque_nm, n)
    outside = False
    if (s[S_HAS_MAP] != 0.0) & active & ((k < 0) | above):
        rate, outside = clamped_fuel_rate(ft, n, torque_nm)
    # ft read again after the branch (see the note at the top of this section)
    w_rate = willans_fuel_rate(ft, speed_radps, torque_nm, t_drag)
    rate = rate if active else 0.0
    return (rate if ft.scalars[S_HAS_MAP] != 0.0 else w_rate), outside


@_inl
def fuel_rate_near(ft, speed_radps, torque_nm, t_drag, t_full, hint):
    """:func:`fuel_rate_at` for a caller trying many torques at one speed, and the triangle
    the point lies in (-1 where it lies in none, or on the drag curve): triangle ``hint``
    is tried first, and taken when the point lies inside it by more than round-off (its
    smallest barycentric coordinate above 1e-6), where :func:`locate` would find that
    triangle too (no other triangle holds a point inside it); otherwise :func:`locate` as
    :func:`fuel_rate_at` does. The same rate [g/s] as :func:`fuel_rate_at`; not for points
    above the full load (returns what :func:`fuel_rate_at` does there, without the hint).
    """
    if not ((ft.scalars[S_HAS_MAP] != 0.0) & (speed_radps > 0.0) & (torque_nm > t_drag)
            & (torque_nm <= t_full)):             # (NaN anywhere: fuel_rate_at's rules)
        return fuel_rate_at(ft, speed_radps, torque_nm, t_drag, t_full)[0], -1
    n = speed_radps * RADPS_TO_RPM
    if hint >= 0:
        cmin, _ = _barycentric_min_max(ft, hint, torque_nm, n)
        if cmin > 1e-6:
            return plane_value(ft, hint, torque_nm, n), hint
    k = locate(ft, torque_nm, n, INSIDE_TOL)
    if k < 0:
        return clamped_fuel_rate(ft, n, torque_nm)[0], -1
    return plane_value(ft, k, torque_nm, n), k


@numba.njit(cache=True)
def fuel_rate_array(ft, speed_radps, torque_nm):
    """:func:`fuel_rate` over 1-D arrays of the same length.

    Parameters
    ----------
    ft : FuelTables
    speed_radps : 1-D float array
        omega [rad/s].
    torque_nm : 1-D float array
        T [N m].

    Returns
    -------
    rate_g_per_s : 1-D float array
        Fuel mass flow [g/s].
    outside : 1-D bool array
        Points outside the map, moved onto its edge.
    """
    n = speed_radps.shape[0]
    if torque_nm.shape[0] != n:
        raise ValueError("speed_radps and torque_nm must have the same length")
    rate = np.empty(n)
    outside = np.empty(n, dtype=np.bool_)
    for i in range(n):
        rate[i], outside[i] = fuel_rate(ft, speed_radps[i], torque_nm[i])
    return rate, outside
