"""Second-order finite differences of cell-centred vector fields (components/vtm): central inside,
second-order one-sided in the outermost cells."""

from __future__ import annotations

import numpy as np

from components.vtm._checks import check_field
from components.vtm.grid import Grid


def _d(f: np.ndarray, h: float, axis: int) -> np.ndarray:
    # central inside, second-order one-sided at the two boundary cells
    return np.gradient(f, h, axis=axis, edge_order=2)


def divergence(field: np.ndarray, grid: Grid) -> np.ndarray:
    """Second-order divergence (nx, ny, nz) of a cell-centred vector field: central differences
    inside, second-order one-sided differences in the outermost cells."""
    f = check_field(field, grid, "divergence")
    return _d(f[0], grid.h, 0) + _d(f[1], grid.h, 1) + _d(f[2], grid.h, 2)


def curl(field: np.ndarray, grid: Grid) -> np.ndarray:
    """Second-order curl (3, nx, ny, nz) of a cell-centred vector field (stencils as in
    ``divergence``)."""
    f = check_field(field, grid, "curl")
    h = grid.h
    return np.stack([_d(f[2], h, 1) - _d(f[1], h, 2),
                     _d(f[0], h, 2) - _d(f[2], h, 0),
                     _d(f[1], h, 0) - _d(f[0], h, 1)])
