"""Trilinear interpolation of cell-centred fields at points (components/vtm).

Layouts are those of components/vtm/grid.py: a vector field is (3, nx, ny, nz) float64, cell
(i, j, k) centred at ``origin + h (i + 1/2, j + 1/2, k + 1/2)``.

``interpolate``: trilinear between cell centres; in the half-cell layer between the outermost
centres and the grid faces the outermost linear piece is continued (linear extrapolation, so
linear fields are reproduced exactly on the whole box). Points outside the box: ``outside=
"clamp"`` (default) evaluates at the nearest point of the box, ``"zero"`` returns 0
(docs/wake_velocity.md).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from components.vtm._checks import check_field, check_points
from components.vtm.grid import Grid

_OUTSIDE = ("clamp", "zero")


# -- trilinear interpolation at points ----------------------------------------------------------
@numba.njit(cache=True)
def _cell_coord(x, origin, h, n, clamp):
    """Lower cell index i0 in [0, n-2] and weight t of cell i0+1 for coordinate x; returns
    ok=False when x is outside [origin, origin + n h] and clamp is False."""
    lo = origin
    hi = origin + n * h
    ok = True
    if x < lo or x > hi:
        if not clamp:
            ok = False
        x = min(max(x, lo), hi)
    u = (x - origin) / h - 0.5
    i0 = int(math.floor(u))
    if i0 < 0:
        i0 = 0
    elif i0 > n - 2:
        i0 = n - 2
    return i0, u - i0, ok


@numba.njit(cache=True, parallel=True)
def _interpolate_kernel(field, ox, oy, oz, h, points, clamp, out):
    nx, ny, nz = field.shape[1], field.shape[2], field.shape[3]
    for p in numba.prange(points.shape[0]):
        i, tx, okx = _cell_coord(points[p, 0], ox, h, nx, clamp)
        j, ty, oky = _cell_coord(points[p, 1], oy, h, ny, clamp)
        k, tz, okz = _cell_coord(points[p, 2], oz, h, nz, clamp)
        for c in range(3):
            if not (okx and oky and okz):
                out[p, c] = 0.0
                continue
            f = field[c]
            c00 = f[i, j, k] * (1.0 - tz) + f[i, j, k + 1] * tz
            c01 = f[i, j + 1, k] * (1.0 - tz) + f[i, j + 1, k + 1] * tz
            c10 = f[i + 1, j, k] * (1.0 - tz) + f[i + 1, j, k + 1] * tz
            c11 = f[i + 1, j + 1, k] * (1.0 - tz) + f[i + 1, j + 1, k + 1] * tz
            c0 = c00 * (1.0 - ty) + c01 * ty
            c1 = c10 * (1.0 - ty) + c11 * ty
            out[p, c] = c0 * (1.0 - tx) + c1 * tx


def interpolate(field: np.ndarray, grid: Grid, points: np.ndarray,
                outside: str = "clamp") -> np.ndarray:
    """Trilinear interpolation of the cell-centred vector field (3, nx, ny, nz) at points (n, 3).

    Exact for fields linear in x, y, z anywhere in the grid box (the half-cell layer next to the
    faces uses the outermost linear piece). outside="clamp": a point outside the box takes the
    value at the nearest point of the box; outside="zero": it gets 0.
    """
    if outside not in _OUTSIDE:
        raise ValueError(f"interpolate: outside={outside!r} is not one of {list(_OUTSIDE)}")
    field = check_field(field, grid, "interpolate")
    pts = check_points(points, "interpolate")
    out = np.empty((pts.shape[0], 3))
    ox, oy, oz = grid.origin
    _interpolate_kernel(field, ox, oy, oz, grid.h, pts, outside == "clamp", out)
    return out

