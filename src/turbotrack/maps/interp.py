"""Numba kernels for reading component maps.

Everything here is ``@numba.njit(cache=True, error_model="numpy")`` and allocation free, so the
kernels can be called from inside the engine's compiled residual function (the small private
helpers are also ``inline="always"``). The loader validates the axes strictly increasing, so no
division by zero can occur; with ``error_model="numpy"`` it would give inf/NaN rather than raise.

Interpolation scheme (:func:`interp2`)
--------------------------------------
Tensor-product piecewise cubic Hermite interpolation on a rectilinear, possibly non-uniform grid.
In one dimension, on the interval ``[x_i, x_i+1]`` with ``t = (x - x_i)/h``::

    g(x) = h00(t) f_i + h h10(t) d_i + h01(t) f_i+1 + h h11(t) d_i+1

where the nodal slopes ``d`` are finite differences of the table values: the non-uniform
three-point (second-order) central formula at interior nodes and the three-point one-sided formula
at the two end nodes (the two-point difference when an axis has only two nodes). Outside the axis
range the function continues as the straight line through the edge value with the edge slope,
``g(x) = f_end + d_end (x - x_end)``.

Every step is linear in the table values, so ``g(x) = sum_k w_k(x) f_k`` with at most four nonzero
weights, each of which is a C1 function of ``x`` (cubic Hermite pieces share value and slope at the
nodes; the extrapolation lines continue the edge value and slope). The 2-D interpolant is the
tensor product ``f(x, y) = sum_kl wx_k(x) wy_l(y) T[k, l]`` (16 terms), i.e. bicubic Hermite with
the cross derivative taken as the product of the two finite-difference operators. Consequences:

* exact at the nodes (the weights are exactly 0 and 1 there);
* C1 continuous everywhere, including across the table edges;
* reproduces a bilinear function exactly, on and off the table (the finite-difference slopes are
  exact for linear data), and any function that is quadratic in each variable exactly inside;
* linear (bilinear in the corner regions) extrapolation, so a Newton solver that wanders off the
  map sees a smooth function with nonzero slope rather than a clipped, flat one.

Map tuples
----------
``m`` is the tuple returned by ``CompressorMap.arrays()`` / ``TurbineMap.arrays()``:
compressor ``(nc_axis, rline_axis, wc, pr, eff)``, turbine ``(np_axis, pr_axis, wp, eff, eff)``
(C-contiguous float64; the 2-D tables are indexed ``[x_index, y_index]``).

Off-map codes (:func:`offmap_code`): 0 inside (edges included), otherwise the OR of
``OFFMAP_X_LOW`` (1), ``OFFMAP_X_HIGH`` (2), ``OFFMAP_Y_LOW`` (4), ``OFFMAP_Y_HIGH`` (8).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "OFFMAP_X_LOW",
    "OFFMAP_X_HIGH",
    "OFFMAP_Y_LOW",
    "OFFMAP_Y_HIGH",
    "interp2",
    "offmap_code",
    "compressor_read",
    "turbine_read",
    "surge_pressure_ratio_and_flow",
    "compressor_read_scaled",
    "turbine_read_scaled",
    "compressor_read_f",
    "compressor_read_surge_f",
    "turbine_read_f",
    "map_block",
    "MAP_HEADER",
]

OFFMAP_X_LOW = 1
OFFMAP_X_HIGH = 2
OFFMAP_Y_LOW = 4
OFFMAP_Y_HIGH = 8


_inl = numba.njit(cache=True, inline="always", error_model="numpy")
_jit = numba.njit(cache=True, error_model="numpy")


@_inl
def _slope_coefs_f(a, o, n, m):
    """Finite-difference slope at node ``m`` of the axis ``a[o:o+n]``:
    ``d_m = c0 f[s] + c1 f[s+1] + c2 f[s+2]``.

    Returns ``(s, c0, c1, c2)``. Three-point non-uniform central formula at interior nodes,
    three-point one-sided formula at the ends, two-point difference for a two-node axis.
    """
    if n == 2:
        r = 1.0 / (a[o + 1] - a[o])
        return 0, -r, r, 0.0
    # one division per slope: r = 1 / (h0 h1 (h0 + h1))
    if m == 0:
        h0 = a[o + 1] - a[o]
        h1 = a[o + 2] - a[o + 1]
        hs = h0 + h1
        r = 1.0 / (h0 * h1 * hs)
        return 0, -(2.0 * h0 + h1) * h1 * r, hs * hs * r, -h0 * h0 * r
    if m == n - 1:
        h0 = a[o + n - 2] - a[o + n - 3]
        h1 = a[o + n - 1] - a[o + n - 2]
        hs = h0 + h1
        r = 1.0 / (h0 * h1 * hs)
        return n - 3, h1 * h1 * r, -hs * hs * r, (h0 + 2.0 * h1) * h0 * r
    h0 = a[o + m] - a[o + m - 1]
    h1 = a[o + m + 1] - a[o + m]
    r = 1.0 / (h0 * h1 * (h0 + h1))
    return m - 1, -h1 * h1 * r, (h1 - h0) * (h0 + h1) * r, h0 * h0 * r


@_inl
def _slope_coefs(xa, m):
    """:func:`_slope_coefs_f` of a whole axis array."""
    return _slope_coefs_f(xa, 0, xa.shape[0], m)


@_inl
def _find_interval_f(a, o, n, x):
    """Index ``i`` in ``[0, n-2]`` with ``a[o+i] <= x < a[o+i+1]`` (clamped at the ends)."""
    lo = 0
    hi = n - 1
    if x <= a[o]:
        return 0
    if x >= a[o + n - 1]:
        return n - 2
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if a[o + mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@_jit
def _weights_f(a, o, n, x):
    """1-D interpolation weights on the axis ``a[o:o+n]``: ``g(x) = sum_k w_k f[k0 + k]``,
    ``k = 0..3``.

    Returns ``(k0, w0, w1, w2, w3)``; weights for nodes beyond the axis (``n < 4``) are zero.
    The window start is ``k0 = clip(i - 1, 0, n - 4)`` for interval ``i``, which holds every node
    that the values and the two finite-difference slopes of the interval use.
    """
    if x < a[o]:
        # g = f_0 + d_0 (x - x_0); the slope stencil starts at node 0 = k0
        s, c0, c1, c2 = _slope_coefs_f(a, o, n, 0)
        dx = x - a[o]
        return 0, 1.0 + dx * c0, dx * c1, dx * c2, 0.0
    if x > a[o + n - 1]:
        # g = f_n-1 + d_n-1 (x - x_n-1); the slope stencil ends at node n-1
        s, c0, c1, c2 = _slope_coefs_f(a, o, n, n - 1)
        dx = x - a[o + n - 1]
        if n >= 4:
            return n - 4, 0.0, dx * c0, dx * c1, 1.0 + dx * c2
        if n == 3:
            return 0, dx * c0, dx * c1, 1.0 + dx * c2, 0.0
        return 0, dx * c0, 1.0 + dx * c1, 0.0, 0.0
    i = _find_interval_f(a, o, n, x)
    if n >= 4:
        k0 = i - 1
        if k0 < 0:
            k0 = 0
        if k0 > n - 4:
            k0 = n - 4
    else:
        k0 = 0
    h = a[o + i + 1] - a[o + i]
    t = (x - a[o + i]) / h
    u = 1.0 - t
    h00 = (1.0 + 2.0 * t) * u * u
    h01 = t * t * (3.0 - 2.0 * t)
    sa = h * t * u * u  # h * h10(t), multiplies d_i
    sb = -h * t * t * u  # h * h11(t), multiplies d_i+1
    ka, a0, a1, a2 = _slope_coefs_f(a, o, n, i)
    kb, b0, b1, b2 = _slope_coefs_f(a, o, n, i + 1)
    p = i - k0  # slot of node i: 0, 1 or 2
    if p == 0:
        w0 = h00
        w1 = h01
        w2 = 0.0
        w3 = 0.0
    elif p == 1:
        w0 = 0.0
        w1 = h00
        w2 = h01
        w3 = 0.0
    else:
        w0 = 0.0
        w1 = 0.0
        w2 = h00
        w3 = h01
    # slope stencils start at slot 0 or 1 of the window
    if ka == k0:
        w0 += sa * a0
        w1 += sa * a1
        w2 += sa * a2
    else:
        w1 += sa * a0
        w2 += sa * a1
        w3 += sa * a2
    if kb == k0:
        w0 += sb * b0
        w1 += sb * b1
        w2 += sb * b2
    else:
        w1 += sb * b0
        w2 += sb * b1
        w3 += sb * b2
    return k0, w0, w1, w2, w3


@_jit
def _weights(xa, x):
    """:func:`_weights_f` of a whole axis array."""
    return _weights_f(xa, 0, xa.shape[0], x)


@_inl
def _apply_f(a, to, nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3):
    """``sum_ij wx_i wy_j T[kx + i, ky + j]`` over the valid part of the 4x4 window, for the
    table ``T[nx, ny]`` stored row-major at ``a[to:to + nx ny]``."""
    if nx - kx >= 4 and ny - ky >= 4:  # full 4x4 window (every axis with >= 4 nodes): unrolled
        b0 = to + kx * ny + ky
        b1 = b0 + ny
        b2 = b1 + ny
        b3 = b2 + ny
        r0 = wy0 * a[b0] + wy1 * a[b0 + 1] + wy2 * a[b0 + 2] + wy3 * a[b0 + 3]
        r1 = wy0 * a[b1] + wy1 * a[b1 + 1] + wy2 * a[b1 + 2] + wy3 * a[b1 + 3]
        r2 = wy0 * a[b2] + wy1 * a[b2 + 1] + wy2 * a[b2 + 2] + wy3 * a[b2 + 3]
        r3 = wy0 * a[b3] + wy1 * a[b3 + 1] + wy2 * a[b3 + 2] + wy3 * a[b3 + 3]
        return wx0 * r0 + wx1 * r1 + wx2 * r2 + wx3 * r3
    wx = (wx0, wx1, wx2, wx3)
    wy = (wy0, wy1, wy2, wy3)
    ax = min(4, nx - kx)
    ay = min(4, ny - ky)
    acc = 0.0
    for i in range(ax):
        row = 0.0
        for j in range(ay):
            row += wy[j] * a[to + (kx + i) * ny + ky + j]
        acc += wx[i] * row
    return acc


@_inl
def _apply(table, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3):
    """:func:`_apply_f` of a C-contiguous 2-D table."""
    nx = table.shape[0]
    ny = table.shape[1]
    return _apply_f(
        table.reshape(nx * ny), 0, nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3
    )


@_jit
def interp2(xa, ya, table, x, y):
    """Tensor-product C1 cubic Hermite interpolation of ``table[len(xa), len(ya)]`` at ``(x, y)``.

    Linear extrapolation (edge value + edge slope) outside the table. See the module docstring.
    """
    kx, wx0, wx1, wx2, wx3 = _weights(xa, x)
    ky, wy0, wy1, wy2, wy3 = _weights(ya, y)
    return _apply(table, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)


@_inl
def _offmap_f(a, ox, nx, oy, ny, x, y):
    code = 0
    if not x >= a[ox]:
        code |= OFFMAP_X_LOW
    elif x > a[ox + nx - 1]:
        code |= OFFMAP_X_HIGH
    if not y >= a[oy]:
        code |= OFFMAP_Y_LOW
    elif y > a[oy + ny - 1]:
        code |= OFFMAP_Y_HIGH
    return code


@_jit
def offmap_code(xa, ya, x, y):
    """0 when ``(x, y)`` lies inside the table (edges included), else a bit code:
    1 x below range, 2 x above, 4 y below, 8 y above (NaN counts as off the map, codes 1 and 4)."""
    code = 0
    if not x >= xa[0]:
        code |= OFFMAP_X_LOW
    elif x > xa[xa.shape[0] - 1]:
        code |= OFFMAP_X_HIGH
    if not y >= ya[0]:
        code |= OFFMAP_Y_LOW
    elif y > ya[ya.shape[0] - 1]:
        code |= OFFMAP_Y_HIGH
    return code


# ---------------------------------------------------------------- maps in one flat buffer
# A map block in a float buffer ``a`` starts at its header offset ``mk``: 8 values
# [x axis offset, nx, y axis offset, ny, table 0 offset, table 1 offset, table 2 offset, 0]
# (absolute offsets in ``a``), then the data. See :func:`map_block`.
MAP_HEADER = 8


def map_block(arrays, base: int = 0):
    """The flat block of a map tuple ``(xa, ya, t0, t1, t2)`` whose header will sit at ``base`` in
    the buffer it is copied into: a 1-D float64 array (header + axes + row-major tables)."""

    xa, ya, t0, t1, t2 = (np.asarray(v, np.float64) for v in arrays)
    nx, ny = xa.size, ya.size
    ox = base + MAP_HEADER
    oy = ox + nx
    o0 = oy + ny
    o1 = o0 + nx * ny
    o2 = o1 + nx * ny
    head = np.array([ox, nx, oy, ny, o0, o1, o2, 0.0])
    blk = np.concatenate([head, xa, ya, t0.ravel(), t1.ravel(), t2.ravel()])
    blk.setflags(write=False)
    return blk


@_jit
def compressor_read_f(a, mk, nc_map, rline):
    """:func:`compressor_read` of the map block at header offset ``mk`` of the buffer ``a``."""
    ox = int(a[mk])
    nx = int(a[mk + 1])
    oy = int(a[mk + 2])
    ny = int(a[mk + 3])
    kx, wx0, wx1, wx2, wx3 = _weights_f(a, ox, nx, nc_map)
    ky, wy0, wy1, wy2, wy3 = _weights_f(a, oy, ny, rline)
    wc = _apply_f(a, int(a[mk + 4]), nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    pr = _apply_f(a, int(a[mk + 5]), nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    eff = _apply_f(a, int(a[mk + 6]), nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    return wc, pr, eff, _offmap_f(a, ox, nx, oy, ny, nc_map, rline)


@_jit
def compressor_read_surge_f(mb, mk, nc_map, rline, r_stall):
    """The compressor map at header offset ``mk`` of ``mb`` read at (nc_map, rline) and on its
    surge line r_stall at the same speed: (wc, pr, eff, off-map code, wc_surge, pr_surge), the
    numbers of two :func:`compressor_read_f` calls with the speed's
    interval and weights found once (and the surge line's unused efficiency not read)."""
    ox = int(mb[mk])
    nx = int(mb[mk + 1])
    oy = int(mb[mk + 2])
    ny = int(mb[mk + 3])
    tw = int(mb[mk + 4])
    tp = int(mb[mk + 5])
    kx, wx0, wx1, wx2, wx3 = _weights_f(mb, ox, nx, nc_map)
    ky, wy0, wy1, wy2, wy3 = _weights_f(mb, oy, ny, rline)
    wc = _apply_f(mb, tw, nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    pr = _apply_f(mb, tp, nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    eff = _apply_f(mb, int(mb[mk + 6]), nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    code = _offmap_f(mb, ox, nx, oy, ny, nc_map, rline)
    ks, ws0, ws1, ws2, ws3 = _weights_f(mb, oy, ny, r_stall)
    wc_s = _apply_f(mb, tw, nx, ny, kx, wx0, wx1, wx2, wx3, ks, ws0, ws1, ws2, ws3)
    pr_s = _apply_f(mb, tp, nx, ny, kx, wx0, wx1, wx2, wx3, ks, ws0, ws1, ws2, ws3)
    return wc, pr, eff, code, wc_s, pr_s


@_jit
def turbine_read_f(a, mk, np_map, pr_map):
    """:func:`turbine_read` of the map block at header offset ``mk`` of the buffer ``a``."""
    ox = int(a[mk])
    nx = int(a[mk + 1])
    oy = int(a[mk + 2])
    ny = int(a[mk + 3])
    kx, wx0, wx1, wx2, wx3 = _weights_f(a, ox, nx, np_map)
    ky, wy0, wy1, wy2, wy3 = _weights_f(a, oy, ny, pr_map)
    wp = _apply_f(a, int(a[mk + 4]), nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    eff = _apply_f(a, int(a[mk + 5]), nx, ny, kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    return wp, eff, _offmap_f(a, ox, nx, oy, ny, np_map, pr_map)


@numba.njit(cache=True, error_model="numpy")
def compressor_read(m, nc_map, rline):
    """Read a compressor map tuple ``(nc_axis, rline_axis, wc, pr, eff)`` at map coordinates.

    Returns ``(wc_map, pr_map, eff_map, code)`` (unscaled map values; ``code`` from
    :func:`offmap_code` with x = corrected speed NcMap, y = R-line).
    """
    xa = m[0]
    ya = m[1]
    kx, wx0, wx1, wx2, wx3 = _weights(xa, nc_map)
    ky, wy0, wy1, wy2, wy3 = _weights(ya, rline)
    wc = _apply(m[2], kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    pr = _apply(m[3], kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    eff = _apply(m[4], kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    return wc, pr, eff, offmap_code(xa, ya, nc_map, rline)


@numba.njit(cache=True, error_model="numpy")
def turbine_read(m, np_map, pr_map):
    """Read a turbine map tuple ``(np_axis, pr_axis, wp, eff, eff)`` at map coordinates.

    ``np_map`` is in percent of the map's design speed, ``pr_map`` the map total pressure ratio.
    Returns ``(wp_map, eff_map, code)`` (unscaled; x = NpMap, y = PRmap in ``code``).
    """
    xa = m[0]
    ya = m[1]
    kx, wx0, wx1, wx2, wx3 = _weights(xa, np_map)
    ky, wy0, wy1, wy2, wy3 = _weights(ya, pr_map)
    wp = _apply(m[2], kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    eff = _apply(m[3], kx, wx0, wx1, wx2, wx3, ky, wy0, wy1, wy2, wy3)
    return wp, eff, offmap_code(xa, ya, np_map, pr_map)


@numba.njit(cache=True, error_model="numpy")
def surge_pressure_ratio_and_flow(m, nc_map, rline_stall=1.0):
    """Map corrected flow and pressure ratio on the surge (stall) line at speed ``nc_map``.

    Reads the compressor map tuple at ``(nc_map, rline_stall)``; returns
    ``(wc_map_surge, pr_map_surge)`` (unscaled map values: apply the same scalars as for the
    operating point, ``PR = s_pr*(PRmap - 1) + 1``, ``Wc = s_wc*WcMap``). ``rline_stall`` defaults
    to 1.0, the stall line of every packaged map; pass ``CompressorMap.rline_stall`` otherwise.
    """
    wc, pr, eff, code = compressor_read(m, nc_map, rline_stall)
    return wc, pr


@numba.njit(cache=True, error_model="numpy")
def compressor_read_scaled(m, s_nc, s_wc, s_pr, s_eff, nc, rline):
    """Scaled compressor read: ``Nc_map = s_nc*nc``, then
    ``Wc = s_wc*WcMap``, ``PR = s_pr*(PRmap - 1) + 1``, ``eff = s_eff*effMap``.

    Returns ``(wc, pr, eff, code)`` with ``code`` about the map coordinates ``(s_nc*nc, rline)``.
    """
    wc, pr, eff, code = compressor_read(m, s_nc * nc, rline)
    return s_wc * wc, s_pr * (pr - 1.0) + 1.0, s_eff * eff, code


@numba.njit(cache=True, error_model="numpy")
def turbine_read_scaled(m, s_np, s_pr, s_wp, s_eff, np_, pr):
    """Scaled turbine read: ``Np_map = s_np*np_``, ``PR_map = 1 + s_pr*(pr - 1)``, then
    ``Wp = s_wp*WpMap``, ``eff = s_eff*effMap``.

    Returns ``(wp, eff, code)`` with ``code`` about the map coordinates ``(Np_map, PR_map)``.
    """
    wp, eff, code = turbine_read(m, s_np * np_, 1.0 + s_pr * (pr - 1.0))
    return s_wp * wp, s_eff * eff, code
