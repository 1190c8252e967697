"""Gearbox and axle losses as lookup tables for the simulation kernel.

The time-domain kernel needs, for every gear and for the axle, the input torque T_in [N m]
that produces a wanted output torque T_out [N m] at an input speed omega_in [rad/s], and the
inverse along torque (the output torque an input torque gives). Both come from one regular
table ``table[i_speed, i_torque] = T_in(omega_in, T_out)`` per gear, built here from either a
VECTO transmission loss map (.vtlm) or a constant efficiency, and read with the scalar,
numba-compilable :func:`bilinear` and :func:`inverse_torque`.

References
----------
.. [1] VECTO 3.0.1, transmission loss map format (``shared/data/vecto/formats/VTLM.md``):
   T_out = (T_in - T_loss) i, engine-side speed and torque, T_loss >= 0.
.. [2] VECTO 3.0.1 notes, Sect. 4.4 (``shared/data/vecto/VECTO-3.0.1-NOTES.md``): the map
   points become (omega_in, T_out) -> T_in, are Delaunay-triangulated in raw (rad/s, N m)
   coordinates, interpolated by the plane of the enclosing triangle, limited to
   T_in >= T_out / i, and taken as loss-free outside the map.

Notes
-----
The scalar kernels (:func:`bilinear`, :func:`inverse_torque`) are plain Python written in the
subset numba compiles: call them as they are (pure Python, for tests and one-off use); the
simulation compiles the very same functions (:mod:`hatsim.sim.compiled`). One source serves
both.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
from hatsim._jit import register_jitable

from hatsim.errors import HatsimInputError
from hatsim.vehicle import RPM_TO_RADPS

DEFAULT_N_SPEED = 43
"""Default number of input-speed grid points (50 rpm steps over 0-2100 rpm)."""
DEFAULT_N_TORQUE = 201
"""Default number of output-torque grid points per gear."""
DEFAULT_N_TORQUE_AXLE = 801
"""Default number of output-torque grid points of the axle (its range is ~15x a gear's)."""
TORQUE_MARGIN = 1.2
"""Factor on engine full load and drag that the torque grids cover [-]."""
DRAG_FRACTION_DEFAULT = 0.2
"""Engine drag torque assumed when none is given, as a fraction of full load [-]."""


# --------------------------------------------------------------------------------------------
# Scalar kernels (numba-compilable)
# --------------------------------------------------------------------------------------------

@register_jitable
def cell_left(grid, x):
    """``np.searchsorted(grid, x) - 1`` clamped to [0, n - 2]: the cell i with
    grid[i] < x <= grid[i + 1] on a strictly increasing grid (the first cell for x at or
    below the grid, the last beyond it). Scalar and numba-compilable.

    The cell is first guessed as if the grid were evenly spaced, and taken if it (or a
    neighbour) holds x; otherwise the binary search decides. The loss tables' torque and
    speed grids are evenly spaced (:func:`default_grids`), so their lookups, the most
    frequent of a step, skip the search's 6-10 dependent comparisons; any grid gets the
    search's answer.
    """
    n = grid.shape[0]
    f = (x - grid[0]) / (grid[n - 1] - grid[0]) * (n - 1)
    if f > 0.0 and f < n - 1:               # inside the grid (False for NaN)
        k = min(int(f), n - 2)
        if grid[k] < x:
            if x <= grid[k + 1]:
                return k
            if k < n - 2 and x <= grid[k + 2]:
                return k + 1
        elif k > 0 and grid[k - 1] < x:
            return k - 1
    i = np.searchsorted(grid, x) - 1
    return min(max(i, 0), n - 2)


@register_jitable
def grid_cell_clamped(grid, x):
    """Cell index i and fraction u in [0, 1] of x on a monotone grid, x clamped to the grid."""
    n = grid.shape[0]
    if x <= grid[0]:
        return 0, 0.0
    if x >= grid[n - 1]:
        return n - 2, 1.0
    i = cell_left(grid, x)
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


@register_jitable
def grid_cell_linear(grid, y):
    """Cell index j and fraction v of y; beyond the grid, the end cell with v < 0 or > 1
    (linear extrapolation)."""
    j = cell_left(grid, y)
    return j, (y - grid[j]) / (grid[j + 1] - grid[j])


def bilinear(xg, yg, table, x, y):
    """Bilinear interpolation of ``table`` at (x, y); clamp in x, extrapolate in y.

    Scalar and numba-compilable (``numba.njit(bilinear)``).

    Parameters
    ----------
    xg : 1-D float array, shape (nx,)
        Strictly increasing grid of the first coordinate (input speed [rad/s]); nx >= 2.
        Regular or irregular.
    yg : 1-D float array, shape (ny,)
        Strictly increasing grid of the second coordinate (output torque [N m]); ny >= 2.
    table : 2-D float array, shape (nx, ny)
        Values at the grid nodes.
    x, y : float
        Query point.

    Returns
    -------
    float
        The interpolated value. Outside the grid, ``x`` is clamped to [xg[0], xg[-1]]
        (the speed dependence of losses is weak) and the value is extrapolated linearly in
        ``y`` from the first or last torque cell (losses grow linearly with torque).
    """
    i, u = grid_cell_clamped(xg, x)
    return bilinear_in_row(yg, table, i, u, y)


@register_jitable
def bilinear_in_row(yg, table, i, u, y):
    """:func:`bilinear` with the first coordinate's cell ``i`` and fraction ``u`` given
    (:func:`grid_cell_clamped`): a caller reading many ``y`` at one ``x`` finds its cell
    once. Scalar and numba-compilable."""
    j, v = grid_cell_linear(yg, y)
    a = table[i, j] + v * (table[i, j + 1] - table[i, j])
    b = table[i + 1, j] + v * (table[i + 1, j + 1] - table[i + 1, j])
    return a + u * (b - a)


def inverse_torque(xg, yg, table, x, t_in):
    """Output torque T_out with ``bilinear(xg, yg, table, x, T_out) == t_in``.

    At fixed x, :func:`bilinear` is the piecewise-linear interpolation (in y) of the row
    interpolated in x; this function inverts that row exactly, by bisection over the cells
    and a linear solve in the cell, and extrapolates linearly from the first or last cell
    beyond the grid, as :func:`bilinear` does. Scalar and numba-compilable.

    Parameters
    ----------
    xg, yg, table
        As for :func:`bilinear`; each row ``table[i, :]`` must increase with ``yg`` (input
        torque grows with output torque; true of every loss table built here).
    x : float
        Input speed omega_in [rad/s] (clamped to the grid).
    t_in : float
        Input torque [N m].

    Returns
    -------
    float
        Output torque T_out [N m]. Where a row is flat (zero slope) the lower edge of that
        cell is returned.
    """
    ny = yg.shape[0]
    i, u = grid_cell_clamped(xg, x)
    lo = 0
    hi = ny - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        r_mid = table[i, mid] + u * (table[i + 1, mid] - table[i, mid])
        if r_mid <= t_in:
            lo = mid
        else:
            hi = mid
    r0 = table[i, lo] + u * (table[i + 1, lo] - table[i, lo])
    r1 = table[i, lo + 1] + u * (table[i + 1, lo + 1] - table[i, lo + 1])
    if r1 == r0:
        return yg[lo]
    return yg[lo] + (t_in - r0) * (yg[lo + 1] - yg[lo]) / (r1 - r0)


# --------------------------------------------------------------------------------------------
# Triangulated (Delaunay) linear interpolation, as VECTO does for loss and fuel maps
# --------------------------------------------------------------------------------------------

_BLAS = None


def _single_threaded_blas():
    """Context limiting BLAS/LAPACK to one thread.

    ``find_simplex`` builds each triangle's barycentric transform with tiny LAPACK calls;
    OpenBLAS then keeps its worker threads spinning, and with two processes on two cores
    (pytest-xdist, batch runs) the spinners starve the point walk: measured 0.025 s alone
    against 6 s side by side. Threads never help on 3x3 systems, so they are switched off
    here, for this call only.
    """
    global _BLAS
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController   # here: only triangulations need it

        _BLAS = ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas")


def delaunay_linear(tri, values, query_xy, tol=1e-9):
    """Value of the plane through the enclosing Delaunay triangle; NaN outside the hull.

    Parameters
    ----------
    tri : scipy.spatial.Delaunay
        Triangulation of the data points (2-D).
    values : 1-D array
        Values at ``tri.points``.
    query_xy : array, shape (..., 2)
        Query points, in the coordinates of ``tri``.
    tol : float
        Tolerance of the inside-triangle test in barycentric coordinates, so that points on
        the hull (to rounding) count as inside [-].

    Returns
    -------
    ndarray, shape (...)
        Interpolated values, NaN where the point lies outside every triangle.

    Notes
    -----
    Equivalent to ``scipy.interpolate.LinearNDInterpolator`` on the same triangulation, with
    an explicit tolerance on the hull. Where four map points are cocircular (rectangular map
    cells) the diagonal Qhull chooses may differ from VECTO's own Delaunay code; the plane
    then differs inside that cell (VECTO 3.0.1 notes, Sect. 5.1 and 8.4).
    """
    q = np.asarray(query_xy, dtype=float)
    shape = q.shape[:-1]
    q = q.reshape(-1, 2)
    out = np.full(q.shape[0], np.nan)
    with _single_threaded_blas():
        simplex = tri.find_simplex(q, tol=tol)
    ok = simplex >= 0
    if np.any(ok):
        s = simplex[ok]
        trans = tri.transform[s]
        b = np.einsum("mij,mj->mi", trans[:, :2, :], q[ok] - trans[:, 2, :])
        bary = np.concatenate([b, 1.0 - b.sum(axis=1, keepdims=True)], axis=1)
        vals = np.asarray(values, dtype=float)[tri.simplices[s]]
        res = np.einsum("mi,mi->m", bary, vals)
        out[np.flatnonzero(ok)] = res
    return out.reshape(shape)


def hull_range(tri, at, axis=1):
    """Range of one coordinate over the convex hull of a triangulation, the other held fixed.

    Parameters
    ----------
    tri : scipy.spatial.Delaunay
        2-D triangulation.
    at : float or array
        Fixed value(s) of the other coordinate (``1 - axis``); values outside the hull's
        extent give NaN.
    axis : {0, 1}
        The coordinate whose range is wanted: 1 gives y_lo(x), y_hi(x) (loss maps in
        (omega, T_out): the torque range at a speed); 0 gives x_lo(y), x_hi(y) (fuel maps in
        (T, n): the torque range at a speed).

    Returns
    -------
    lo, hi : ndarray (shape of ``at``)
        Lowest and highest value of coordinate ``axis`` where the line
        coordinate[1 - axis] = at crosses the hull's boundary edges.
    """
    at = np.asarray(at, dtype=float)
    af = at.reshape(-1, 1)
    e = tri.points[tri.convex_hull]               # (n_edges, 2 ends, 2 coords)
    k = 1 - axis                                  # the fixed coordinate
    x0, y0, x1, y1 = e[:, 0, k], e[:, 0, axis], e[:, 1, k], e[:, 1, axis]
    xa, xb = np.minimum(x0, x1), np.maximum(x0, x1)
    scale = max(float(np.ptp(tri.points[:, k])), 1.0)
    tol = 1e-12 * scale
    inside = (af >= xa - tol) & (af <= xb + tol)
    vertical = (xb - xa) <= tol
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.clip((af - x0) / np.where(vertical, 1.0, x1 - x0), 0.0, 1.0)
    y = y0 + s * (y1 - y0)
    lo = np.where(inside, np.where(vertical, np.minimum(y0, y1), y), np.inf).min(axis=1)
    hi = np.where(inside, np.where(vertical, np.maximum(y0, y1), y), -np.inf).max(axis=1)
    bad = ~np.isfinite(lo)
    lo[bad] = np.nan
    hi[bad] = np.nan
    return lo.reshape(at.shape), hi.reshape(at.shape)


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------

class LossTables(NamedTuple):
    """Loss tables on a regular grid: T_in = table(omega_in, T_out).

    Attributes
    ----------
    speed_grid_radps : ndarray, shape (n_speed,)
        Input speed grid omega_in [rad/s], shared by all gears.
    torque_out_grid_nm : ndarray, shape (n_gears, n_torque) or (n_torque,)
        Output torque grid of each gear (one row per gear) or of the axle [N m]; every row
        contains T_out = 0 exactly.
    table_nm : ndarray, shape (n_gears, n_speed, n_torque) or (n_speed, n_torque)
        Input torque T_in [N m].
    """

    speed_grid_radps: np.ndarray
    torque_out_grid_nm: np.ndarray
    table_nm: np.ndarray


def _check_ratio(ratio):
    if not (np.isfinite(ratio) and ratio > 0):
        raise HatsimInputError(f"ratio = {ratio!r}: must be a finite number > 0", field="ratio")


def _loss_map_triangulation(points, ratio):
    """Delaunay triangulation of a loss map in (omega_in [rad/s], T_out [N m]); values T_in.

    Memoised per map and ratio: :func:`gear_tables` and :func:`axle_table` need each map's
    triangulation twice (its torque range, then its table). The result is only read."""
    _check_ratio(ratio)
    pts = np.ascontiguousarray(points, dtype=float)
    return _triangulate_cached(pts.tobytes(), pts.shape, float(ratio))


@lru_cache(maxsize=64)
def _triangulate_cached(data: bytes, shape: tuple, ratio: float):
    pts = np.frombuffer(data, dtype=float).reshape(shape)
    if pts.ndim != 2 or pts.shape[1] < 3 or pts.shape[0] < 3:
        raise HatsimInputError(f"loss map has shape {pts.shape}: need >= 3 rows of "
                               "(speed_rpm, input_torque_nm, loss_torque_nm)", field="loss_map")
    if not np.all(np.isfinite(pts[:, :3])) or np.any(pts[:, 2] < 0):
        raise HatsimInputError("loss map torque losses must be finite and >= 0",
                               field="loss_map")
    xy = np.column_stack([pts[:, 0] * RPM_TO_RADPS, (pts[:, 1] - pts[:, 2]) * ratio])
    try:
        from scipy.spatial import Delaunay   # here: building a preset needs no scipy

        tri = Delaunay(xy)
    except Exception as exc:  # scipy raises QhullError for degenerate point sets
        raise HatsimInputError(f"loss map cannot be triangulated ({exc.__class__.__name__}); "
                               "its points must span an area", field="loss_map") from None
    return tri, pts[:, 1].copy()


def loss_map_table(points, ratio, speed_grid_radps, torque_out_grid_nm):
    """Sample a VECTO transmission loss map onto a regular (omega_in, T_out) grid.

    As VECTO 3.0.1 does [2]_: each map point (n_in [rpm], T_in [N m], T_loss [N m]) becomes
    the point (omega_in = n_in pi/30 [rad/s], T_out = (T_in - T_loss) i [N m]) with value
    T_in [1]_; the points are Delaunay-triangulated in those raw coordinates and T_in is the
    plane through the enclosing triangle, then limited to T_in >= T_out / i (losses are never
    negative; for negative, motoring torques the engine thus feels a smaller drag).

    **Outside the map the transmission is loss-free**, T_in = T_out / i: VECTO's rule (it
    logs an error there). A grid reaching beyond the map therefore jumps to the loss-free
    value at the map's edge; :func:`gear_tables` and :func:`axle_table` keep their grids
    inside the map (:func:`loss_map_torque_range`) so that the kernel's linear extrapolation
    continues the map's losses instead.

    Parameters
    ----------
    points : array-like, shape (n, 3)
        Loss map rows [(input_speed_rpm, input_torque_nm, loss_torque_nm), ...]; at least
        three points not on one line.
    ratio : float
        Transmission ratio i = omega_in / omega_out [-].
    speed_grid_radps : 1-D array, shape (n_speed,)
        Input speed grid [rad/s].
    torque_out_grid_nm : 1-D array, shape (n_torque,)
        Output torque grid [N m].

    Returns
    -------
    ndarray, shape (n_speed, n_torque)
        Input torque T_in [N m].
    """
    tri, t_in_pts = _loss_map_triangulation(points, ratio)
    w = np.asarray(speed_grid_radps, dtype=float)
    t = np.asarray(torque_out_grid_nm, dtype=float)
    W, T = np.meshgrid(w, t, indexing="ij")
    t_in = delaunay_linear(tri, t_in_pts, np.stack([W, T], axis=-1))
    lossless = T / ratio
    t_in = np.where(np.isnan(t_in), lossless, t_in)
    return np.maximum(t_in, lossless)


def loss_map_torque_range(points, ratio, speed_grid_radps):
    """Output-torque interval that a loss map covers at every speed of a grid.

    Parameters
    ----------
    points, ratio
        As for :func:`loss_map_table`.
    speed_grid_radps : 1-D array
        Input speeds [rad/s]; speeds outside the map's speed range are clamped into it.

    Returns
    -------
    t_out_min, t_out_max : float
        The largest lower and smallest upper bound of the map's convex hull in T_out over
        the grid speeds [N m], shrunk inward by 1e-9 of the range against rounding.
    """
    tri, _ = _loss_map_triangulation(points, ratio)
    x = np.asarray(speed_grid_radps, dtype=float)
    xmin, xmax = tri.points[:, 0].min(), tri.points[:, 0].max()
    lo, hi = hull_range(tri, np.clip(x, xmin, xmax), axis=1)
    lo, hi = float(np.max(lo)), float(np.min(hi))
    pad = 1e-9 * (hi - lo)
    return lo + pad, hi - pad


def efficiency_table(ratio, efficiency, speed_grid_radps, torque_out_grid_nm):
    """Input torque of a transmission with constant efficiency on a regular grid.

    T_in = T_out / (i eta) for T_out >= 0 (driving) and T_in = T_out eta / i for T_out < 0
    (motoring: the wheels drive the engine, losses reduce the torque reaching it), the
    constant-efficiency convention of the paper's Eq. 7 and of VECTO's efficiency mode.
    The table is the same at every speed. Put T_out = 0 in the grid (as
    :func:`default_grids` does) so the kink lies on a node and interpolation is exact.

    Parameters
    ----------
    ratio : float
        Transmission ratio i [-].
    efficiency : float
        Efficiency eta, 0 < eta <= 1 [-].
    speed_grid_radps : 1-D array, shape (n_speed,)
        Input speed grid [rad/s].
    torque_out_grid_nm : 1-D array, shape (n_torque,)
        Output torque grid [N m].

    Returns
    -------
    ndarray, shape (n_speed, n_torque)
        Input torque T_in [N m].
    """
    _check_ratio(ratio)
    if not (0 < efficiency <= 1):
        raise HatsimInputError(f"efficiency = {efficiency!r}: outside the allowed range (0, 1]",
                               field="efficiency")
    t = np.asarray(torque_out_grid_nm, dtype=float)
    row = np.where(t >= 0, t / (ratio * efficiency), t * efficiency / ratio)
    n = np.asarray(speed_grid_radps).shape[0]
    return np.broadcast_to(row, (n, t.shape[0])).copy()


def default_grids(max_speed_radps, max_torque_out_nm, min_torque_out_nm=None, *,
                  n_speed=DEFAULT_N_SPEED, n_torque=DEFAULT_N_TORQUE):
    """Regular grids of input speed and output torque for a loss table.

    Parameters
    ----------
    max_speed_radps : float
        Highest input speed [rad/s]; the speed grid is ``linspace(0, max, n_speed)``.
    max_torque_out_nm : float
        Highest output torque [N m], > 0.
    min_torque_out_nm : float, optional
        Lowest output torque [N m], < 0. Default ``-max_torque_out_nm`` (a symmetric grid).
    n_speed : int
        Number of speed points (>= 2).
    n_torque : int
        Number of torque points (>= 3). A symmetric grid is made odd so that 0 is its
        middle node.

    Returns
    -------
    speed_grid_radps : ndarray, shape (n_speed,)
    torque_out_grid_nm : ndarray, shape (n_torque,)
        Strictly increasing, with T_out = 0 exactly on a node (where efficiency tables kink).
        An asymmetric grid is two linspaces, [min, 0] and [0, max], of about equal spacing.

    Notes
    -----
    VECTO's loss maps are exactly linear in speed and, apart from the |T_in| kink, in torque
    (notes [2]_, Sect. 4.4), so bilinear interpolation is exact on them except in the cells
    that cross the kink, where the error is at most (cell width) x (slope jump) / 4: with
    the defaults about 0.2 N m for a gear (cell ~16 N m of input torque, jump ~0.04) and
    about 0.5 N m for the axle (cell ~50 N m of input torque, jump 0.03).
    """
    if not (np.isfinite(max_speed_radps) and max_speed_radps > 0):
        raise HatsimInputError(f"max_speed_radps = {max_speed_radps!r}: must be > 0",
                               field="max_speed_radps")
    if not (np.isfinite(max_torque_out_nm) and max_torque_out_nm > 0):
        raise HatsimInputError(f"max_torque_out_nm = {max_torque_out_nm!r}: must be > 0",
                               field="max_torque_out_nm")
    if n_speed < 2 or n_torque < 3:
        raise HatsimInputError(f"n_speed = {n_speed}, n_torque = {n_torque}: need n_speed >= 2 "
                               "and n_torque >= 3", field="n_torque")
    speed = np.linspace(0.0, float(max_speed_radps), int(n_speed))
    tmax = float(max_torque_out_nm)
    if min_torque_out_nm is None:
        n = int(n_torque) | 1
        torque = np.linspace(-tmax, tmax, n)
        torque[n // 2] = 0.0
        return speed, torque
    tmin = float(min_torque_out_nm)
    if not (np.isfinite(tmin) and tmin < 0):
        raise HatsimInputError(f"min_torque_out_nm = {min_torque_out_nm!r}: must be < 0",
                               field="min_torque_out_nm")
    h = (tmax - tmin) / (int(n_torque) - 1)
    k_neg = int(min(max(1, round(-tmin / h)), int(n_torque) - 2))
    k_pos = int(n_torque) - 1 - k_neg
    torque = np.concatenate([np.linspace(tmin, 0.0, k_neg + 1),
                             np.linspace(0.0, tmax, k_pos + 1)[1:]])
    return speed, torque


def _torque_grid(speed, loss_map, ratio, t_min, t_max, n_torque):
    """Output-torque grid over [t_min, t_max], cut to the loss map's coverage if any."""
    if loss_map is not None:
        lo, hi = loss_map_torque_range(loss_map, ratio, speed)
        if lo < 0.0 < hi:
            t_min, t_max = max(t_min, lo), min(t_max, hi)
    return default_grids(1.0, t_max, t_min, n_speed=2, n_torque=n_torque)[1]


def _clip_to_map_speeds(speed_radps, loss_map):
    """Grid speeds clamped into the loss map's speed range (losses held beyond it)."""
    n = np.asarray(loss_map, dtype=float)[:, 0] * RPM_TO_RADPS
    return np.clip(speed_radps, n.min(), n.max())


def _drag_magnitude(max_engine_torque_nm, max_engine_drag_nm):
    if max_engine_drag_nm is None:
        return DRAG_FRACTION_DEFAULT * float(max_engine_torque_nm)
    return abs(float(max_engine_drag_nm))


def gear_tables(driveline, max_engine_speed_rpm, max_engine_torque_nm,
                max_engine_drag_nm=None, *, n_speed=DEFAULT_N_SPEED,
                n_torque=DEFAULT_N_TORQUE, margin=TORQUE_MARGIN):
    """Loss tables T_in(omega_in, T_out) of every gear of a gearbox.

    A gear with a ``loss_map`` uses :func:`loss_map_table`, otherwise
    :func:`efficiency_table` with its ``efficiency``.

    Parameters
    ----------
    driveline : hatsim.vehicle.Driveline
        The gears (ratio, efficiency, optional loss map).
    max_engine_speed_rpm : float
        Highest engine (gearbox input) speed [rpm]; the speed grid runs from 0 to it and
        :func:`bilinear` clamps beyond. Grid speeds beyond a loss map's speed range take
        the losses at the map's nearest speed (as the clamp does), not VECTO's loss-free
        value, so the table has no jump at the map's last speed.
    max_engine_torque_nm : float
        Highest engine full-load torque [N m].
    max_engine_drag_nm : float, optional
        Largest magnitude of the engine drag torque [N m]; default 0.2 x full load.
    n_speed, n_torque : int
        Grid sizes (see :func:`default_grids`).
    margin : float
        The torque grid of gear g covers [-margin drag i_g, margin full load i_g] [-], cut to
        the part a loss map covers at every grid speed (:func:`loss_map_torque_range`).
        Beyond the grid :func:`bilinear` extrapolates the map's last cell linearly; this
        keeps T_in continuous and increasing in T_out (so :func:`inverse_torque` stays
        unique) where VECTO would switch to loss-free at the map's edge.

    Returns
    -------
    LossTables
        ``speed_grid_radps`` (n_speed,), ``torque_out_grid_nm`` (n_gears, n_torque),
        ``table_nm`` (n_gears, n_speed, n_torque).
    """
    drag = _drag_magnitude(max_engine_torque_nm, max_engine_drag_nm)
    wmax = float(max_engine_speed_rpm) * RPM_TO_RADPS
    gears = driveline.gears
    tgrids = np.empty((len(gears), int(n_torque)))
    tables = np.empty((len(gears), int(n_speed), int(n_torque)))
    speed = default_grids(wmax, 1.0, n_speed=n_speed)[0]
    for g, gear in enumerate(gears):
        tg = _torque_grid(speed, gear.loss_map, gear.ratio,
                          -margin * drag * gear.ratio,
                          margin * float(max_engine_torque_nm) * gear.ratio, n_torque)
        tgrids[g] = tg
        if gear.loss_map is not None:
            tables[g] = loss_map_table(gear.loss_map, gear.ratio,
                                       _clip_to_map_speeds(speed, gear.loss_map), tg)
        else:
            tables[g] = efficiency_table(gear.ratio, gear.efficiency, speed, tg)
    return LossTables(speed, tgrids, tables)


def axle_table(driveline, max_engine_speed_rpm, max_engine_torque_nm, max_engine_drag_nm=None,
               *, n_speed=DEFAULT_N_SPEED, n_torque=DEFAULT_N_TORQUE_AXLE,
               margin=TORQUE_MARGIN):
    """Loss table T_in(omega_in, T_out) of the axle (final drive).

    Uses ``driveline.axle_loss_map`` with :func:`loss_map_table` when given, else
    ``driveline.axle_efficiency`` with :func:`efficiency_table`. The axle's input is the
    gearbox output: its speed grid runs to max engine speed / lowest gear ratio, its output
    torque grid covers margin x (full load, drag) x highest gear ratio x axle ratio, cut to
    the loss map's coverage as in :func:`gear_tables`.

    Parameters
    ----------
    driveline : hatsim.vehicle.Driveline
    max_engine_speed_rpm, max_engine_torque_nm, max_engine_drag_nm, margin
        As for :func:`gear_tables`.
    n_speed, n_torque : int
        Grid sizes; the axle's torque range is about the axle ratio times a first gear's,
        hence the finer default.

    Returns
    -------
    LossTables
        ``speed_grid_radps`` (n_speed,), ``torque_out_grid_nm`` (n_torque,),
        ``table_nm`` (n_speed, n_torque).

    Notes
    -----
    VECTO lets the axle pass no torque at standstill (omega = 0, notes [2]_, Sect. 4.4); the
    table does not: at omega_in = 0 it holds the map's (or efficiency's) value, and the
    simulation handles standstill itself.
    """
    drag = _drag_magnitude(max_engine_torque_nm, max_engine_drag_nm)
    ratios = [g.ratio for g in driveline.gears]
    i_max, i_min = max(ratios), min(ratios)
    i_axle = driveline.axle_ratio
    wmax = float(max_engine_speed_rpm) * RPM_TO_RADPS / i_min
    speed = default_grids(wmax, 1.0, n_speed=n_speed)[0]
    tg = _torque_grid(speed, driveline.axle_loss_map, i_axle, -margin * drag * i_max * i_axle,
                      margin * float(max_engine_torque_nm) * i_max * i_axle, n_torque)
    if driveline.axle_loss_map is not None:
        table = loss_map_table(driveline.axle_loss_map, i_axle,
                               _clip_to_map_speeds(speed, driveline.axle_loss_map), tg)
    else:
        table = efficiency_table(i_axle, driveline.axle_efficiency, speed, tg)
    return LossTables(speed, tg, table)
