"""Face-centred vorticity with constrained transport (transport_scheme = "staggered": W's
default; V's perturbation optionally, its source applied as an edge EMF,
components/vortex/perturbation.py).

A StaggeredVorticity holds omega_x on the x-faces, omega_y on the y-faces and omega_z on the
z-faces of a Grid's cells (components/vtm/_staggered_kernels.py has the layout, the transport
and the deposit). What it guarantees:

- the compact divergence at the cell centres does not change in a transport step (to
  rounding), for any velocity: the free field keeps the divergence its deposits gave it;
- a deposited filament's compact divergence is exactly K(x - a) - K(x - b), K the CIC hat, so
  W's trailed and shed filaments, closed by the bound vortex deposited the same way, make a
  field whose total (free + bound) has no divergence at all, and the kernel across a filament
  is CIC's two cells, not the four of the cell-centred "solenoidal" kernel;
- the cell average (``cells``) is what the velocity solve, the probes, the lattice and the
  snapshots use, so everything downstream of W's transport stays cell-centred.

Time stepping: Heun's method (second order, TVD with the limited slopes at half the Courant
number of the forward-Euler limit, as the curl scheme's ``max_stable_dt``), velocity frozen over
the step.
"""

from __future__ import annotations

import numpy as np

from components.vtm import _staggered_kernels as kernels
from components.vtm.grid import Grid


def edge_shapes(shape) -> list[tuple[int, int, int]]:
    """Shapes of the arrays on the cell edges along x, y and z of a grid of ``shape`` cells:
    (nx, ny + 1, nz + 1), (nx + 1, ny, nz + 1), (nx + 1, ny + 1, nz)."""
    nx, ny, nz = shape
    return [(nx, ny + 1, nz + 1), (nx + 1, ny, nz + 1), (nx + 1, ny + 1, nz)]


def edge_velocities(vel: np.ndarray) -> list[np.ndarray]:
    """The edge velocities of the cell velocity vel (3, nx, ny, nz), by edge direction c: the
    two components c + 1 and c + 2 (mod 3) on the edges along c, (2, *edge_shapes[c]); each
    the mean of the four cell values around the edge (_staggered_kernels.edge_velocity)."""
    out = [np.empty((2, *s)) for s in edge_shapes(vel.shape[1:])]
    kernels.edge_velocity(np.ascontiguousarray(vel, dtype=np.float64), out[2], out[0], out[1])
    return out


class StaggeredVorticity:
    """omega on the faces of ``grid``'s cells (module docstring)."""

    def __init__(self, grid: Grid):
        self.grid = grid
        nx, ny, nz = grid.shape
        self.faces = [np.zeros((nx + 1, ny, nz)), np.zeros((nx, ny + 1, nz)),
                      np.zeros((nx, ny, nz + 1))]
        self._work = None     # ``_buffers``
        self._stages = None   # Heun's stages of ``step``: k1, k2, the start
        self._curl = None     # ``add_curl``'s rates

    # -- what the rest of W sees ------------------------------------------------------------
    def cells(self, out: np.ndarray | None = None) -> np.ndarray:
        """The cell average (3, nx, ny, nz): each component the mean of its two faces."""
        wx, wy, wz = self.faces
        if out is None:
            out = np.empty((3, *self.grid.shape))
        np.add(wx[1:], wx[:-1], out=out[0])
        np.add(wy[:, 1:], wy[:, :-1], out=out[1])
        np.add(wz[:, :, 1:], wz[:, :, :-1], out=out[2])
        out *= 0.5
        return out

    def set_curl(self, potential) -> None:
        """faces = the compact curl of the edge arrays ``potential`` (A_x, A_y, A_z of
        edge_shapes), which has no compact divergence (a vector potential's line averages
        give the exact face averages of curl A)."""
        kernels.curl_rate(*potential, self.grid.h, *self.faces)

    def add_curl(self, emfs, scale: float) -> None:
        """faces += scale * the compact curl of the edge arrays ``emfs`` (edge_shapes): a
        source that leaves the compact divergence as it was."""
        if self._curl is None:
            self._curl = [np.empty_like(f) for f in self.faces]
        kernels.curl_rate(*emfs, self.grid.h, *self._curl)
        for f, q in zip(self.faces, self._curl):
            f += scale * q

    def divergence(self) -> np.ndarray:
        """Compact divergence at the cell centres (nx, ny, nz)."""
        wx, wy, wz = self.faces
        return (np.diff(wx, axis=0) + np.diff(wy, axis=1) + np.diff(wz, axis=2)) / self.grid.h

    def zero(self) -> None:
        for f in self.faces:
            f[...] = 0.0

    def copy(self) -> StaggeredVorticity:
        other = StaggeredVorticity(self.grid)
        for mine, theirs in zip(self.faces, other.faces):
            theirs[...] = mine
        return other

    def assign(self, other: StaggeredVorticity) -> None:
        for mine, theirs in zip(self.faces, other.faces):
            mine[...] = theirs

    # -- source and transport ---------------------------------------------------------------
    def deposit(self, a: np.ndarray, b: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """Add the filaments a[n] -> b[n] (circulation gamma[n]); returns the (5,) accounting of
        components.vtm.deposition.DepositStats (lost moment, lost and deposited |Gamma| |dl|)."""
        stats = np.zeros(5)
        ox, oy, oz = self.grid.origin
        kernels.deposit(*self.faces, ox, oy, oz, self.grid.h,
                        np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 3),
                        np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 3),
                        np.ascontiguousarray(gamma, dtype=np.float64).ravel(), stats)
        return stats

    def _buffers(self):
        # the ghosted faces, the edge velocities and the edge EMFs of ``rate``
        if self._work is None:
            nx, ny, nz = self.grid.shape
            ghosted = [np.empty((nx + 1, ny + 4, nz + 4)), np.empty((nx + 4, ny + 1, nz + 4)),
                       np.empty((nx + 4, ny + 4, nz + 1))]
            ex, ey, ez = edge_shapes(self.grid.shape)
            # in edge_velocity's argument order: z-, x-, y-edges
            edge_vel = [np.empty((2, *ez)), np.empty((2, *ex)), np.empty((2, *ey))]
            emfs = [np.empty(s) for s in (ex, ey, ez)]
            self._work = ghosted, edge_vel, emfs
        return self._work

    def _rate(self, vel: np.ndarray, lim: int, out: list[np.ndarray]) -> None:
        # ``rate`` with the edge velocities of ``vel`` already in the buffers
        ghosted, edge_vel, (gx, gy, gz) = self._buffers()
        for c, (f, p) in enumerate(zip(self.faces, ghosted)):
            kernels.ghosted(f, c, vel, p)
        kernels.emf(*ghosted, *edge_vel, lim, gx, gy, gz)
        kernels.curl_rate(gx, gy, gz, self.grid.h, *out)

    def rate(self, vel: np.ndarray, lim: int, out: list[np.ndarray]) -> None:
        """d(omega)/dt = curl(v x omega) on the faces, vel (3, nx, ny, nz) at the cell centres."""
        kernels.edge_velocity(vel, *self._buffers()[1])
        self._rate(vel, lim, out)

    def step(self, vel: np.ndarray, dt: float, lim: int, n: int = 1) -> None:
        """n Heun steps of dt each with vel frozen (the caller keeps dt within the CFL limit);
        the edge velocities are averaged once for all of them."""
        if self._stages is None:
            self._stages = [[np.empty_like(f) for f in self.faces] for _ in range(3)]
        k1, k2, start = self._stages
        kernels.edge_velocity(vel, *self._buffers()[1])
        for _ in range(n):
            for f0, f in zip(start, self.faces):
                f0[...] = f
            self._rate(vel, lim, k1)
            for f, k in zip(self.faces, k1):
                f += dt * k
            self._rate(vel, lim, k2)
            for f, f0, a, b in zip(self.faces, start, k1, k2):
                np.add(a, b, out=a)
                a *= 0.5 * dt
                np.add(a, f0, out=f)

    # -- state --------------------------------------------------------------------------------
    def get_state(self) -> list[np.ndarray]:
        return [f.copy() for f in self.faces]

    def set_state(self, state) -> None:
        for f, s in zip(self.faces, state):
            s = np.asarray(s, dtype=np.float64)
            if s.shape != f.shape:
                raise ValueError(f"StaggeredVorticity.set_state: face array of shape {s.shape}, "
                                 f"expected {f.shape}")
            f[...] = s
