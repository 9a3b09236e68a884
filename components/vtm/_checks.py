"""Argument checks shared by the grid <-> point routines of components/vtm: a clear error naming
the routine and the offending value."""

from __future__ import annotations

import numpy as np

from components.vtm.grid import Grid


def check_field(field, grid: Grid, routine: str) -> np.ndarray:
    field = np.asarray(field, dtype=np.float64)
    if field.shape != (3, *grid.shape):
        raise ValueError(f"{routine}: field shape {field.shape} must be "
                         f"(3, {', '.join(map(str, grid.shape))})")
    return np.ascontiguousarray(field)


def check_points(points, routine: str) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1 and p.size == 3:
        p = p.reshape(1, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{routine}: points shape {p.shape} must be (n, 3)")
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise ValueError(f"{routine}: point {bad} = {p[bad].tolist()} is not finite")
    return np.ascontiguousarray(p)

