"""Transport of vorticity on a uniform Cartesian grid: Eq. 13 of Whitehouse & Brown without the
source, in conservative form,

    d omega_i/dt + d(v_j omega_i)/dx_j - d(omega_j v_i)/dx_j = 0,

which equals Eq. 13 (d omega/dt + v.grad omega - omega.grad v = 0) when div v = 0 and
div omega = 0. One implementation serves the rotor wake W (zero inflow vorticity) and the
interacting vortex V (prescribed vorticity entering through inflow faces).

Numerics (details and measured accuracy in docs/wake_transport.md):

- Advection d(omega)/dt + div(v omega) = 0: every component of omega is advected as a scalar by
  Toro's Weighted Average Flux (WAF) scheme for the linear advection equation (Toro, *Riemann
  Solvers and Numerical Methods for Fluid Dynamics*, 3rd ed. 2009, sec. 13.7 and 14.3): at a face
  with velocity u (mean of the two adjacent cell-centred velocities) and Courant number
  c = u dt/h, ``F = 1/2 u (q_L + q_R) - 1/2 |u| A (q_R - q_L)`` with the WAF limiter function
  ``A = 1 - (1 - |c|) B(r)`` of the upwind ratio r and a TVD flux limiter B (superbee, van Leer,
  ...). B = 1 is the Lax-Wendroff flux (second order in space and time), B = 0 the upwind flux.
  Dimensional splitting in Strang form: X(dt/2) Y(dt/2) Z(dt) Y(dt/2) X(dt/2).
- Stretching and tilting d(omega_i)/dt = d(omega_j v_i)/dx_j: central differences of the
  products omega_j v_i (conservative, so total vorticity changes only by boundary fluxes), Heun's
  second-order Runge-Kutta with the velocity frozen over the step.
- A step: S(dt/2) A(dt) S(dt/2) (Strang splitting of advection A and stretching S), sub-stepped
  so that the Courant number never exceeds ``cfl`` in any direction.
- Active cells (``active=True``, the default): the kernels run only where the field can be
  nonzero, a z-range per (x, y) column that is found once a step and grown by each operator's
  reach (components/vtm/_waf_kernels.py, "Active cells"), so the cost follows the cells that hold
  vorticity, not the box; every nonzero result is bitwise that of the whole-grid kernels
  (``active=False``), a zero may differ in its sign.
- Boundaries: two layers of ghost cells. Through an outflow face (normal velocity of the boundary
  cell pointing out) the ghost cells copy the boundary cell (zero gradient), so vorticity leaves;
  through an inflow face the ghost cells hold the boundary vorticity: zero for W, or a prescribed
  field (V's undisturbed vortex) given as an array or a callable evaluated once at the ghost-cell
  centres.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from components.common.component import ComponentError
from components.common.threads import kernel_threads
from components.vtm import _curl_kernels as curl_kernels
from components.vtm import _waf_kernels as waf_kernels
from components.vtm.grid import Grid

#: Flux limiters B(r) available to the WAF scheme, name -> kernel id. Every TVD entry is tested
#: automatically (tests/wake/test_transport.py is parametrised over this registry).
LIMITERS: dict[str, int] = {
    "superbee": waf_kernels.SUPERBEE,
    "vanleer": waf_kernels.VANLEER,
    "minmod": waf_kernels.MINMOD,
    "mc": waf_kernels.MC,
    "upwind": waf_kernels.UPWIND,
    "none": waf_kernels.NONE,
}

#: transport schemes: "waf", the split WAF advection with stretching around it (module
#: docstring); "curl", omega += dt curl_c(v x omega) with upwind flux-CT fluxes, which keeps the
#: central divergence of omega unchanged by construction (components/vtm/_curl_kernels.py);
#: "staggered", the same curl form on face-centred vorticity with edge fluxes (Yee's layout,
#: components/vtm/staggered.py), whose compact divergence is invariant with no odd-even
#: decoupling (``step_staggered``)
SCHEMES = ("waf", "curl", "staggered")
#: the slope limiter of the curl scheme's reconstruction for each limiter name
CURL_SLOPES = {"superbee": curl_kernels.SUPERBEE, "vanleer": curl_kernels.VANLEER,
               "minmod": curl_kernels.MINMOD, "mc": curl_kernels.MC}

#: Properties of each limiter: formal order on smooth solutions and whether the scheme is TVD
#: (Toro 2009, sec. 13.7.2: B must lie in the TVD region 0 <= B <= min(2r, 2) for r > 0, B = 0 for
#: r <= 0; "none" (Lax-Wendroff) violates it and oscillates at a step).
LIMITER_PROPERTIES: dict[str, dict] = {
    "superbee": {"order": 2, "tvd": True},
    "vanleer": {"order": 2, "tvd": True},
    "minmod": {"order": 2, "tvd": True},
    "mc": {"order": 2, "tvd": True},
    "upwind": {"order": 1, "tvd": True},
    "none": {"order": 2, "tvd": False},
}

GhostSpec = str | np.ndarray | Callable[[np.ndarray], np.ndarray]

def _plane_axes(axis: int) -> tuple[int, int]:
    return tuple(a for a in range(3) if a != axis)  # type: ignore[return-value]


def ghost_centres(grid: Grid, axis: int, side: str) -> np.ndarray:
    """Centres of the two ghost layers on one side of the grid along ``axis``, shape
    (2, m, p, 3) with (m, p) the sizes of the other two axes (layer 0 = cell -2 or n, layer 1 =
    cell -1 or n + 1)."""
    n = grid.shape[axis]
    idx = np.array([-2, -1]) if side == "lo" else np.array([n, n + 1])
    ax = [grid.axis_centres(a) for a in range(3)]
    ax[axis] = grid.origin[axis] + grid.h * (idx + 0.5)
    mesh = np.meshgrid(*ax, indexing="ij")
    pts = np.stack(mesh, axis=-1)  # (.., .., .., 3) in grid axis order, ghost axis of length 2
    return np.moveaxis(pts, axis, 0)


class VorticityTransport:
    """Advection and stretching of a cell-centred vorticity field on ``grid``.

    grid: the components.vtm.grid.Grid the fields live on.
    limiter: a name in LIMITERS (default superbee).
    cfl: the largest Courant number |v_a| dt_sweep / h allowed in any direction, 0 < cfl <= 1
        (WAF is stable for |c| <= 1); step() sub-steps to respect it.
    boundary: the vorticity entering through inflow faces:
        "zero" (the rotor wake W);
        an array of shape (3, nx + 4, ny + 4, nz + 4) holding the field on the grid extended by
        two ghost layers (only the ghost cells along each axis, outside the interior box in that
        axis only, are read);
        a callable ghost(points (n, 3)) -> (n, 3) evaluated once here at the ghost-cell centres
        (e.g. V's undisturbed vortex).
    splitting: "strang" (X Y Z Y X each step, self-contained) or "alternate" (X Y Z on one
        sub-step, Z Y X on the next: second order over pairs, 3/5 of the sweeps).
    stretching: "conservative" (d(omega_j v_i)/dx_j, central; total vorticity changes only by
        boundary fluxes) or "gradient" (omega_j dv_i/dx_j, central; identical for a
        solenoidal field, vanishes exactly in uniform flow, so vorticity leaves cleanly).
    projector, project_every: if both given, every project_every-th call of step() ends with
        project(omega, projector(omega)); projector(omega) must return the velocity induced by
        omega alone (e.g. FreeSpaceVelocity(grid).velocity). Only for compact vorticity (W): a
        field whose vortex lines cross the boundary (V) is not the curl of its free-space
        velocity.
    active: transport only the cells that can change (module docstring); False runs the
        whole-grid kernels (the same nonzero bits; kept for comparison and the benchmark).
    parallel: run the prange kernels (True), the single-thread ones (False), or decide at every
        call (None, default) by components.common.threads.kernel_threads(): threads for a
        lone case on the main thread, serial in a sweep worker (ENCOUNTER_THREADS=1) and off
        the main thread (numba's default workqueue layer is not thread safe).
    """

    #: fraction of the cells in the active column ranges above which a step runs the whole-grid
    #: kernels (active=True)
    DENSE = 0.5

    def __init__(self, grid: Grid, limiter: str = "superbee", cfl: float = 0.5,
                 boundary: GhostSpec = "zero", splitting: str = "strang",
                 parallel: bool | None = None, stretching: str = "conservative",
                 projector: Callable[[np.ndarray], np.ndarray] | None = None,
                 project_every: int = 0, active: bool = True, scheme: str = "waf"):
        if not isinstance(grid, Grid):
            raise ValueError(f"VorticityTransport: grid must be a Grid, got {type(grid).__name__}")
        if limiter not in LIMITERS:
            raise ValueError(f"VorticityTransport: limiter={limiter!r} is not one of "
                             f"{sorted(LIMITERS)}")
        if not (np.isfinite(cfl) and 0.0 < cfl <= 1.0):
            raise ValueError(f"VorticityTransport: cfl={cfl!r} must lie in (0, 1] (WAF is "
                             "stable for Courant numbers up to 1)")
        if splitting not in ("strang", "alternate"):
            raise ValueError(f"VorticityTransport: splitting={splitting!r} must be 'strang' or "
                             "'alternate'")
        self.grid = grid
        self.limiter = limiter
        self.lim_id = LIMITERS[limiter]
        self.cfl = float(cfl)
        self.splitting = splitting
        if stretching not in ("conservative", "gradient"):
            raise ValueError(f"VorticityTransport: stretching={stretching!r} must be "
                             "'conservative' or 'gradient'")
        self.stretching = stretching
        if scheme not in SCHEMES:
            raise ValueError(f"VorticityTransport: scheme={scheme!r} is not one of {SCHEMES}")
        if scheme != "waf" and limiter not in CURL_SLOPES:
            raise ValueError(f"VorticityTransport: limiter={limiter!r} has no slope form for "
                             f"scheme={scheme!r} (one of {sorted(CURL_SLOPES)})")
        self.scheme = scheme
        self._curl_work = None
        if int(project_every) < 0 or (project_every and projector is None):
            raise ValueError(f"VorticityTransport: project_every={project_every!r} needs a "
                             "projector callable and must be >= 0")
        self.projector = projector
        self.project_every = int(project_every)
        self._steps = 0
        self._parallel = None if parallel is None else bool(parallel)
        self._parity = 0
        self._glo: list[np.ndarray] = []
        self._ghi: list[np.ndarray] = []
        self.set_boundary(boundary)
        self._k1 = None
        self._k2 = None
        self._q0 = None
        self._vp = None
        self.active = bool(active)
        self._use_active = False
        nx, ny, _ = grid.shape
        # every cell active until a step finds the field's columns (safe for any caller)
        self._zlo = np.zeros((nx, ny), dtype=np.int64)
        self._zhi = np.full((nx, ny), grid.shape[2] - 1, dtype=np.int64)
        self._tlo = np.empty((nx, ny), dtype=np.int64)
        self._thi = np.empty((nx, ny), dtype=np.int64)

    # ------------------------------------------------------------------ boundary
    def set_boundary(self, boundary: GhostSpec) -> None:
        """Replace the inflow ghost values (same forms as the constructor's ``boundary``)."""
        g = self.grid
        nx, ny, nz = g.shape
        glo, ghi = [], []
        if self.scheme != "waf" and not isinstance(boundary, str):
            raise ValueError(f"VorticityTransport: scheme={self.scheme!r} takes zero inflow "
                             "vorticity only (W); a prescribed inflow field needs scheme='waf'")
        if isinstance(boundary, str):
            if boundary != "zero":
                raise ValueError(f"VorticityTransport.set_boundary: boundary={boundary!r}; "
                                 "expected 'zero', an array or a callable")
            for a in range(3):
                m, p = (g.shape[b] for b in _plane_axes(a))
                glo.append(np.zeros((3, 2, m, p)))
                ghi.append(np.zeros((3, 2, m, p)))
        elif callable(boundary):
            for a in range(3):
                for side, store in (("lo", glo), ("hi", ghi)):
                    pts = ghost_centres(g, a, side)
                    vals = np.asarray(boundary(pts.reshape(-1, 3)), dtype=float)
                    if vals.shape != (pts[..., 0].size, 3):
                        raise ValueError("VorticityTransport.set_boundary: the ghost callable "
                                         f"returned shape {vals.shape}, expected "
                                         f"{(pts[..., 0].size, 3)}")
                    store.append(np.ascontiguousarray(
                        np.moveaxis(vals.reshape(*pts.shape[:-1], 3), -1, 0)))
        else:
            arr = np.asarray(boundary, dtype=float)
            if arr.shape != (3, nx + 4, ny + 4, nz + 4):
                raise ValueError(f"VorticityTransport.set_boundary: boundary array shape "
                                 f"{arr.shape}, expected {(3, nx + 4, ny + 4, nz + 4)}")
            inner = slice(2, -2)
            sl = [(slice(0, 2), inner, inner), (inner, slice(0, 2), inner),
                  (inner, inner, slice(0, 2))]
            sh = [(slice(-2, None), inner, inner), (inner, slice(-2, None), inner),
                  (inner, inner, slice(-2, None))]
            for a in range(3):
                lo = arr[(slice(None), *sl[a])]
                hi = arr[(slice(None), *sh[a])]
                glo.append(np.ascontiguousarray(np.moveaxis(lo, 1 + a, 1)))
                ghi.append(np.ascontiguousarray(np.moveaxis(hi, 1 + a, 1)))
        for a in range(3):
            if not (np.all(np.isfinite(glo[a])) and np.all(np.isfinite(ghi[a]))):
                raise ValueError("VorticityTransport.set_boundary: non-finite ghost vorticity "
                                 f"on the faces normal to axis {a}")
        self._glo, self._ghi = glo, ghi
        # z-ranges of the nonzero inflow ghosts that can feed boundary cells (active cells):
        # per plane index for the x and y faces, per column for the z faces (empty: (1, 0))
        self._grange = []
        for a in range(3):
            pair = []
            for slab in (glo[a], ghi[a]):
                nz_mask = np.any(slab != 0.0, axis=(0, 1))  # (m, p)
                if a == 2:
                    rng = np.where(nz_mask[..., None], np.array([0, 0]), np.array([1, 0]))
                else:
                    any_k = nz_mask.any(axis=1)
                    first = np.argmax(nz_mask, axis=1)
                    last = nz_mask.shape[1] - 1 - np.argmax(nz_mask[:, ::-1], axis=1)
                    rng = np.where(any_k[:, None], np.stack([first, last], axis=1),
                                   np.array([1, 0]))[:, None, :]
                pair.append(np.ascontiguousarray(rng, dtype=np.int64))
            self._grange.append(tuple(pair))

    # ------------------------------------------------------------------ checks
    def _check(self, routine: str, omega: np.ndarray, vel: np.ndarray, dt: float) -> None:
        shape = (3, *self.grid.shape)
        for name, arr in (("omega", omega), ("vel", vel)):
            if not isinstance(arr, np.ndarray) or arr.shape != shape or arr.dtype != np.float64:
                raise ValueError(f"VorticityTransport.{routine}: {name} must be a float64 array "
                                 f"of shape {shape}, got "
                                 f"{getattr(arr, 'shape', None)} {getattr(arr, 'dtype', None)}")
        if not omega.flags.c_contiguous:
            raise ValueError(f"VorticityTransport.{routine}: omega must be C-contiguous "
                             "(it is updated in place)")
        if not (np.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"VorticityTransport.{routine}: dt={dt!r} must be finite and >= 0")

    # ------------------------------------------------------------------ time step control
    def max_stable_dt(self, vel: np.ndarray) -> float:
        """Largest dt with max |v_a| dt / h <= cfl for every direction a (the face velocities
        are means of cell velocities, so they never exceed the cell maximum). inf if vel = 0."""
        if self.scheme != "waf":
            # unsplit: the three directions' Courant numbers add up in a cell, and the MUSCL
            # slopes halve the forward-Euler TVD limit (Heun keeps it)
            vmax = float(np.max(np.sum(np.abs(vel), axis=0))) * 2.0
        else:
            vmax = float(np.max(np.abs(vel)))
        if not np.isfinite(vmax):
            raise ComponentError("VorticityTransport.max_stable_dt: non-finite velocity "
                                 f"(max |v| = {vmax})")
        if vmax == 0.0:
            return math.inf
        return self.cfl * self.grid.h / vmax

    def substeps(self, vel: np.ndarray, dt: float) -> int:
        """Number n of equal sub-steps so that dt/n <= max_stable_dt(vel)."""
        dmax = self.max_stable_dt(vel)
        if dt <= 0.0 or math.isinf(dmax):
            return 1
        return max(1, math.ceil(dt / dmax * (1.0 - 1e-12)))

    # ------------------------------------------------------------------ the operators
    @property
    def parallel(self) -> bool:
        """Whether the prange kernels run now: the constructor's choice, or (parallel=None) the
        run-time policy components.common.threads.kernel_threads() (the kernels give the same
        bits either way)."""
        return kernel_threads() > 1 if self._parallel is None else self._parallel

    def _find_active(self, omega) -> None:
        """The column ranges of omega's nonzero cells (active cells), and whether to use them
        this step: a field whose ranges hold more than DENSE of the cells runs the whole-grid
        kernels (the same bits, and faster there: bench/bench_kernels.py, 1.5x at a full
        grid)."""
        self._use_active = False
        if self.active:
            kernel = (waf_kernels.column_extent if self.parallel
                      else waf_kernels.column_extent_serial)
            kernel(omega, self._zlo, self._zhi)
            held = int(np.sum(np.maximum(self._zhi - self._zlo + 1, 0)))
            self._use_active = held <= self.DENSE * self.grid.n_cells

    def _sweep(self, omega, vel, axis, dt):
        if self._use_active:
            rlo, rhi = self._grange[axis]
            kernel = (waf_kernels.waf_sweep_active if self.parallel
                      else waf_kernels.waf_sweep_active_serial)
            kernel(omega, vel[axis], axis, dt, self.grid.h, self.lim_id, self._glo[axis],
                   self._ghi[axis], self._zlo, self._zhi, rlo, rhi)
            waf_kernels.spread_columns(self._zlo, self._zhi, axis, self.grid.shape[2], rlo, rhi,
                                       self._tlo, self._thi)
            return
        kernel = waf_kernels.waf_sweep if self.parallel else waf_kernels.waf_sweep_serial
        kernel(omega, vel[axis], axis, dt, self.grid.h, self.lim_id, self._glo[axis],
               self._ghi[axis])

    def _advect_once(self, omega, vel, dt):
        if self.splitting == "strang":
            self._sweep(omega, vel, 0, 0.5 * dt)
            self._sweep(omega, vel, 1, 0.5 * dt)
            self._sweep(omega, vel, 2, dt)
            self._sweep(omega, vel, 1, 0.5 * dt)
            self._sweep(omega, vel, 0, 0.5 * dt)
        else:
            order = (0, 1, 2) if self._parity == 0 else (2, 1, 0)
            for a in order:
                self._sweep(omega, vel, a, dt)
            self._parity ^= 1

    def _buffers(self):
        if self._k1 is None:
            shape = (3, *self.grid.shape)
            self._k1, self._k2, self._q0 = np.empty(shape), np.empty(shape), np.empty(shape)
        return self._k1, self._k2, self._q0

    def stretch_rate(self, omega: np.ndarray, vel: np.ndarray,
                     out: np.ndarray | None = None) -> np.ndarray:
        """d(omega_i)/dt = sum_j d(omega_j v_i)/dx_j by central differences of the products;
        in the outermost cell layer omega_j dv_i/dx_j (no ghost vorticity needed, see
        _waf_kernels._stretch_plane)."""
        if out is None:
            out = np.empty_like(omega)
        if self._vp is None:
            nx, ny, nz = self.grid.shape
            self._vp = np.empty((3, nx + 2, ny + 2, nz + 2))
        kernel = waf_kernels.stretch_rhs if self.parallel else waf_kernels.stretch_rhs_serial
        kernel(omega, vel, self.grid.h, self.stretching == "conservative", self._vp, out)
        return out

    def _stretch_once(self, omega, vel, dt):
        k1, k2, q0 = self._buffers()
        if self._use_active:
            conservative = self.stretching == "conservative"
            if conservative:
                # two evaluations of a rate that reads the six neighbours
                for _ in range(2):
                    waf_kernels.spread_cross(self._zlo, self._zhi, self.grid.shape[2],
                                             self._tlo, self._thi)
            kernel = (waf_kernels.stretch_heun_active if self.parallel
                      else waf_kernels.stretch_heun_active_serial)
            kernel(omega, vel, self.grid.h, conservative, dt, self._zlo, self._zhi, q0, k1, k2)
            return
        if not self.parallel:
            self._heun(omega, vel, dt, self.stretch_rate)
            return
        q0[...] = omega
        self.stretch_rate(q0, vel, k1)
        waf_kernels.axpy_into(omega, dt, k1, q0)
        self.stretch_rate(omega, vel, k2)
        waf_kernels.heun_finish(omega, q0, k1, k2, dt)

    def _heun(self, omega, vel, dt, rate) -> None:
        """Heun's step of d(omega)/dt = rate(omega, vel, out), vel frozen, in place (numpy, one
        thread; the buffers hold the stages)."""
        k1, k2, q0 = self._buffers()
        q0[...] = omega
        rate(q0, vel, k1)
        np.multiply(k1, dt, out=omega)
        omega += q0
        rate(omega, vel, k2)
        k1 += k2
        k1 *= 0.5 * dt
        np.add(q0, k1, out=omega)

    def advect(self, omega: np.ndarray, vel: np.ndarray, dt: float) -> np.ndarray:
        """Advance d(omega)/dt + div(v omega) = 0 over dt in place (sub-stepped to the CFL
        limit) and return omega."""
        self._check("advect", omega, vel, dt)
        n = self.substeps(vel, dt)
        self._find_active(omega)
        for _ in range(n):
            self._advect_once(omega, vel, dt / n)
        return omega

    def stretch(self, omega: np.ndarray, vel: np.ndarray, dt: float) -> np.ndarray:
        """Advance d(omega_i)/dt = d(omega_j v_i)/dx_j over dt in place (Heun, sub-stepped
        like the advection) and return omega."""
        self._check("stretch", omega, vel, dt)
        n = self.substeps(vel, dt)
        self._find_active(omega)
        for _ in range(n):
            self._stretch_once(omega, vel, dt / n)
        return omega

    def step(self, omega: np.ndarray, vel: np.ndarray, dt: float,
             source: np.ndarray | None = None) -> np.ndarray:
        """One step of Eq. 13 over dt with the velocity ``vel`` frozen: n sub-steps of
        S(dt/2n) A(dt/n) S(dt/2n), n = substeps(vel, dt). ``source``, if given, is the vorticity
        created during the step (already integrated over it, shape of omega); it is added at
        the sub-step boundary nearest mid-step (after n // 2 sub-steps; at the start if n = 1).
        omega is updated in place and returned."""
        self._check("step", omega, vel, dt)
        if source is not None and (not isinstance(source, np.ndarray)
                                   or source.shape != omega.shape):
            raise ValueError(f"VorticityTransport.step: source shape "
                             f"{getattr(source, 'shape', None)}, expected {omega.shape}")
        if self.scheme == "staggered":
            raise ValueError("VorticityTransport.step: scheme 'staggered' advances a "
                             "StaggeredVorticity (step_staggered), not a cell field")
        n = self.substeps(vel, dt)
        h = dt / n
        if self.scheme == "curl":
            for s in range(n):
                if source is not None and s == n // 2:
                    omega += source
                self._heun(omega, vel, h, self.curl_rate)
            self._after_step(omega, vel, dt, n)
            return omega
        self._find_active(omega)
        for s in range(n):
            if source is not None and s == n // 2:
                omega += source
                self._find_active(omega)
            self._stretch_once(omega, vel, 0.5 * h)
            self._advect_once(omega, vel, h)
            self._stretch_once(omega, vel, 0.5 * h)
        self._after_step(omega, vel, dt, n)
        return omega

    def step_staggered(self, field, vel: np.ndarray, dt: float) -> None:
        """Scheme "staggered": advance the face vorticity ``field``
        (components.vtm.staggered.StaggeredVorticity) over dt with the cell velocity ``vel``
        frozen, in n = substeps(vel, dt) Heun steps."""
        if self.scheme != "staggered":
            raise ValueError(f"VorticityTransport.step_staggered: scheme is {self.scheme!r}")
        n = self.substeps(vel, dt)
        field.step(vel, dt / n, CURL_SLOPES[self.limiter], n)
        if not all(np.all(np.isfinite(f)) for f in field.faces):
            raise ComponentError("VorticityTransport.step_staggered: non-finite vorticity after "
                                 f"the step (dt={dt}, {n} sub-steps, max |v| = "
                                 f"{np.max(np.abs(vel))})")
        self._steps += 1

    def curl_rate(self, omega: np.ndarray, vel: np.ndarray,
                  out: np.ndarray | None = None) -> np.ndarray:
        """curl_c(G) of scheme "curl" (components/vtm/_curl_kernels.py): d(omega)/dt with vel
        frozen; its central divergence is zero to rounding."""
        if self._curl_work is None:
            self._curl_work = curl_kernels.work_arrays(self.grid.shape)
        P, V, Gc = self._curl_work
        curl_kernels.pad(omega, vel, P, V)
        curl_kernels.emf(P, V, CURL_SLOPES[self.limiter], Gc)
        if out is None:
            out = np.empty_like(omega)
        curl_kernels.curl_rate(Gc, self.grid.h, out)
        return out


    def _after_step(self, omega, vel, dt, n) -> None:
        if not np.all(np.isfinite(omega)):
            raise ComponentError("VorticityTransport.step: non-finite vorticity after the step "
                                 f"(dt={dt}, {n} sub-steps, max |v| = {np.max(np.abs(vel))})")
        self._steps += 1
        if self.project_every and self._steps % self.project_every == 0:
            self.project(omega, self.projector(omega))

    def project(self, omega: np.ndarray, vel_induced: np.ndarray) -> np.ndarray:
        """Replace omega in place by curl(v) (central differences), v the velocity the
        free-space solver induces from omega itself (no free stream or external part: pass
        FreeSpaceVelocity(grid).velocity(omega)). Removes the non-solenoidal part that the
        transport accumulates; costs one velocity solve and smooths at the grid scale (the
        2h-wide central stencils: about 1 - sin^2(kh)/(kh)^2 per wavenumber k, ~3 % at
        kh = 0.3), so use it every N steps, not every step."""
        if vel_induced.shape != omega.shape:
            raise ValueError(f"VorticityTransport.project: vel_induced shape "
                             f"{vel_induced.shape}, expected {omega.shape}")
        if self._vp is None:
            nx, ny, nz = self.grid.shape
            self._vp = np.empty((3, nx + 2, ny + 2, nz + 2))
        waf_kernels.curl_central(vel_induced, self.grid.h, self._vp, omega)
        return omega

    # ------------------------------------------------------------------ diagnostics
    def divergence(self, omega: np.ndarray) -> np.ndarray:
        """Central-difference div omega at cell centres (one-sided in boundary cells)."""
        out = np.empty(self.grid.shape)
        waf_kernels.divergence_central(omega, self.grid.h, out)
        return out

    def divergence_measure(self, omega: np.ndarray) -> float:
        """max |div omega| h / max |omega| (0 for a zero field)."""
        wmax = float(np.max(np.sqrt(np.sum(omega ** 2, axis=0))))
        if wmax == 0.0:
            return 0.0
        return float(np.max(np.abs(self.divergence(omega)))) * self.grid.h / wmax


def total_vorticity(omega: np.ndarray, grid: Grid) -> np.ndarray:
    """sum omega h^3, per component."""
    return omega.reshape(3, -1).sum(axis=1) * grid.cell_volume


def linear_impulse(omega: np.ndarray, grid: Grid) -> np.ndarray:
    """I = 1/2 sum x cross omega h^3 (Saffman, Vortex Dynamics, eq. 3.2.1; per unit density)."""
    x = grid.centres()
    return 0.5 * np.cross(x, omega, axis=0).reshape(3, -1).sum(axis=1) * grid.cell_volume
