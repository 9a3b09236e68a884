"""Restriction of cell fields to the exchange lattice and prolongation of lattice values back to
the cells (components/vtm).

A lattice block is (nL, 3) in C order over the lattice nodes (components/vtm/grid.py).

- ``lattice_average`` (restriction): the mean over a cube of side ``lattice.spacing`` around each
  node of the trilinear reconstruction of the field (or, ``reconstruction="constant"``, of the
  piecewise-constant one, weights = overlap volumes). A cube partly outside the grid is averaged
  over its part inside; a node whose cube misses the grid gets the direct Biot-Savart velocity of
  omega at the node when omega is given, else 0.
- ``lattice_to_grid`` (prolongation): trilinear interpolation of node values to cell centres;
  cells outside the lattice box get 0, because the external field is supplied only where the
  lattice covers.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from components.vtm._checks import check_field
from components.vtm.biot_savart import induced_velocity_direct
from components.vtm.grid import Grid, Lattice

_RECON = ("linear", "constant")


@numba.njit(cache=True)
def _average_weights_1d(nodes, half, origin, h, n, linear):
    """Per node coordinate: first cell index, weights over up to `width` cells (normalised to sum
    1 over the part of [x - half, x + half] inside the grid) and a flag for an empty overlap."""
    width = int(math.ceil(2.0 * half / h)) + 4
    m = nodes.shape[0]
    start = np.zeros(m, dtype=np.int64)
    w = np.zeros((m, width))
    empty = np.zeros(m, dtype=np.bool_)
    lower = origin
    upper = origin + n * h
    for q in range(m):
        a = max(nodes[q] - half, lower)
        b = min(nodes[q] + half, upper)
        if b <= a:
            empty[q] = True
            continue
        # the first cell either reconstruction can touch (linear: the lower centre of the first
        # segment; constant: the cell containing a, never below it)
        i_first = min(max(int(math.floor((a - origin) / h - 0.5)), 0), n - 2)
        start[q] = i_first
        if linear:
            # segment k joins centres k and k+1; the first and last segments extend to the faces
            k0 = min(max(int(math.floor((a - origin) / h - 0.5)), 0), n - 2)
            k1 = min(max(int(math.floor((b - origin) / h - 0.5)), 0), n - 2)
            for k in range(k0, k1 + 1):
                ck = origin + (k + 0.5) * h
                ck1 = ck + h
                seg_lo = lower if k == 0 else ck
                seg_hi = upper if k == n - 2 else ck1
                al = max(a, seg_lo)
                be = min(b, seg_hi)
                if be <= al:
                    continue
                w[q, k - i_first] += ((ck1 - al) ** 2 - (ck1 - be) ** 2) / (2.0 * h)
                w[q, k + 1 - i_first] += ((be - ck) ** 2 - (al - ck) ** 2) / (2.0 * h)
        else:
            i0 = min(max(int(math.floor((a - origin) / h)), 0), n - 1)
            i1 = min(max(int(math.floor((b - origin) / h)), 0), n - 1)
            for i in range(i0, i1 + 1):
                e0 = origin + i * h
                ov = min(b, e0 + h) - max(a, e0)
                if ov > 0.0:
                    w[q, i - i_first] += ov
        length = b - a
        for s in range(width):
            w[q, s] /= length
    return start, w, empty


@numba.njit(cache=True, parallel=True)
def _lattice_average_kernel(field, sx, wx, sy, wy, sz, wz, out):
    nx, ny, nz = field.shape[1], field.shape[2], field.shape[3]
    mx, my, mz = wx.shape[0], wy.shape[0], wz.shape[0]
    width_x, width_y, width_z = wx.shape[1], wy.shape[1], wz.shape[1]
    for a in numba.prange(mx):
        for b in range(my):
            for c in range(mz):
                node = (a * my + b) * mz + c
                acc0 = 0.0
                acc1 = 0.0
                acc2 = 0.0
                for p in range(width_x):
                    i = sx[a] + p
                    if i >= nx or wx[a, p] == 0.0:
                        continue
                    for q in range(width_y):
                        j = sy[b] + q
                        if j >= ny or wy[b, q] == 0.0:
                            continue
                        wxy = wx[a, p] * wy[b, q]
                        for r in range(width_z):
                            k = sz[c] + r
                            if k >= nz or wz[c, r] == 0.0:
                                continue
                            wt = wxy * wz[c, r]
                            acc0 += wt * field[0, i, j, k]
                            acc1 += wt * field[1, i, j, k]
                            acc2 += wt * field[2, i, j, k]
                out[node, 0] = acc0
                out[node, 1] = acc1
                out[node, 2] = acc2


def lattice_average(field: np.ndarray, grid: Grid, lattice: Lattice,
                    omega: np.ndarray | None = None,
                    reconstruction: str = "linear", theta: float = 0.15,
                    far_field: bool = False) -> np.ndarray:
    """Mean of the cell-centred field over the cube of side lattice.spacing centred at each
    lattice node, shape (nL, 3) in the lattice's C node order.

    reconstruction="linear": the mean of the trilinear reconstruction (the one ``interpolate``
    uses), exact for linear fields for any spacing / h. "constant": weights are the overlap
    volumes of the cells with the cube (exact for linear fields only when spacing / h is an
    integer). Both filter out scales below the lattice spacing (no aliasing of tip vortices).
    A cube partly outside the grid is averaged over its part inside; a node whose cube misses
    the grid gets ``induced_velocity_direct(omega, theta=theta)`` at the node if omega is given
    (use this when field is omega's velocity), else 0.
    far_field=True (needs omega): a node whose cube is a fraction f inside the grid gets
    f (mean over the inside part) + (1 - f) Biot-Savart velocity at the node, so the values are
    continuous across the grid's faces (f goes from 1 to 0 over one lattice spacing) instead of
    stepping from the partial mean to the point value (tests/wake/test_component.py). It costs a
    treecode evaluation at every node whose cube is not inside the grid.
    """
    if reconstruction not in _RECON:
        raise ValueError(f"lattice_average: reconstruction={reconstruction!r} is not one "
                         f"of {list(_RECON)}")
    if not isinstance(lattice, Lattice):
        raise ValueError(f"lattice_average: lattice must be a Lattice, got "
                         f"{type(lattice).__name__}")
    field = check_field(field, grid, "lattice_average")
    half = 0.5 * lattice.spacing
    linear = reconstruction == "linear"
    per_axis = []
    for ax in range(3):
        nodes = lattice.origin[ax] + lattice.spacing * np.arange(lattice.shape[ax])
        per_axis.append(_average_weights_1d(nodes, half, grid.origin[ax], grid.h,
                                            grid.shape[ax], linear))
    (sx, wx, ex), (sy, wy, ey), (sz, wz, ez) = per_axis
    out = np.zeros((lattice.n_nodes, 3))
    _lattice_average_kernel(field, sx, wx, sy, wy, sz, wz, out)
    missing = (ex[:, None, None] | ey[None, :, None] | ez[None, None, :]).ravel()
    if omega is None or not far_field:
        if np.any(missing):
            out[missing] = 0.0 if omega is None else induced_velocity_direct(
                omega, grid, lattice.nodes()[missing], theta=theta)
        return out
    inside = [_inside_fraction(lattice, grid, ax) for ax in range(3)]
    frac = (inside[0][:, None, None] * inside[1][None, :, None] * inside[2][None, None, :]).ravel()
    frac[missing] = 0.0
    edge = frac < 1.0
    if np.any(edge):
        bs = induced_velocity_direct(omega, grid, lattice.nodes()[edge], theta=theta)
        f = frac[edge][:, None]
        out[edge] = np.where(f > 0.0, f * out[edge], 0.0) + (1.0 - f) * bs
    return out


def _inside_fraction(lattice: Lattice, grid: Grid, ax: int) -> np.ndarray:
    """Fraction of each node's averaging interval along axis ax that lies inside the grid."""
    nodes = lattice.origin[ax] + lattice.spacing * np.arange(lattice.shape[ax])
    half = 0.5 * lattice.spacing
    a = np.maximum(nodes - half, grid.lower[ax])
    b = np.minimum(nodes + half, grid.upper[ax])
    f = np.clip((b - a) / lattice.spacing, 0.0, 1.0)
    # rounding of x +- half must not turn an interior node into an edge node
    return np.where(f > 1.0 - 1e-9, 1.0, f)


@numba.njit(cache=True)
def _node_coords_1d(x, origin, spacing, m):
    """Lattice interval index and weight for each coordinate x; inside=False beyond the nodes."""
    n = x.shape[0]
    idx = np.zeros(n, dtype=np.int64)
    t = np.zeros(n)
    inside = np.zeros(n, dtype=np.bool_)
    for q in range(n):
        u = (x[q] - origin) / spacing
        if u < -1e-12 or u > (m - 1) + 1e-12:
            continue
        i0 = min(max(int(math.floor(u)), 0), m - 2)
        idx[q] = i0
        t[q] = u - i0
        inside[q] = True
    return idx, t, inside


@numba.njit(cache=True, parallel=True)
def _lattice_to_grid_kernel(values, my, mz, ix, tx, inx, iy, ty, iny, iz, tz, inz, out):
    nx, ny, nz = ix.shape[0], iy.shape[0], iz.shape[0]
    for i in numba.prange(nx):
        if not inx[i]:
            continue
        for j in range(ny):
            if not iny[j]:
                continue
            for k in range(nz):
                if not inz[k]:
                    continue
                a, b, c = ix[i], iy[j], iz[k]
                u, v, w = tx[i], ty[j], tz[k]
                for comp in range(3):
                    acc = 0.0
                    for da in range(2):
                        fa = u if da else 1.0 - u
                        for db in range(2):
                            fb = v if db else 1.0 - v
                            for dc in range(2):
                                fc = w if dc else 1.0 - w
                                node = ((a + da) * my + (b + db)) * mz + (c + dc)
                                acc += fa * fb * fc * values[node, comp]
                    out[comp, i, j, k] = acc


def lattice_to_grid(values: np.ndarray, lattice: Lattice, grid: Grid) -> np.ndarray:
    """Trilinear interpolation of lattice node values (nL, 3) to the cell centres of grid,
    shape (3, nx, ny, nz). Cells whose centre lies outside the lattice box get 0: the external
    field is supplied only where the lattice covers, and nothing is extrapolated."""
    vals = np.asarray(values, dtype=np.float64)
    if vals.shape != (lattice.n_nodes, 3):
        raise ValueError(f"lattice_to_grid: values shape {vals.shape} must be "
                         f"({lattice.n_nodes}, 3)")
    vals = np.ascontiguousarray(vals)
    coords = [_node_coords_1d(grid.axis_centres(ax), lattice.origin[ax], lattice.spacing,
                              lattice.shape[ax]) for ax in range(3)]
    out = np.zeros((3, *grid.shape))
    _lattice_to_grid_kernel(vals, lattice.shape[1], lattice.shape[2], *coords[0], *coords[1],
                            *coords[2], out)
    return out

