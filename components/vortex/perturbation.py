"""Free-mode solver of component V: Eq. 15 in perturbation form about the undisturbed vortex.

Write the interacting vortex as omega_V = omega0 + delta, v(omega_V) = v0 + v(delta), where
omega0 is the undisturbed infinite vortex (Eq. 21, vorticity -s*a*omega(r)) and v0 = v(omega0)
its exact analytic velocity. The velocity that convects V (DESIGN.md section 3, level 0) is

    u = -mu x_hat + v0 + u',   u' = v(delta) + v_ext,

with v_ext the external (wake) velocity received on the exchange lattice. The undisturbed vortex
solves Eq. 15 exactly under u0 = -mu x_hat + v0: its self-induced velocity is azimuthal, so
v0 . grad omega0 = omega0 . grad v0 = 0, and the free stream only translates it rigidly by the
free-stream component normal to its axis (zero for the paper's axis along the flight path); it
stays exact when it also translates at any uniform velocity U normal to its axis, under
-mu x_hat + U + v0 (the component chooses U, docs/vortex.md "Reference motion", and passes
v_ext - U as the external velocity). Subtracting that exact solution from Eq. 15 leaves, with no
approximation,

    d delta/dt + u . grad delta - delta . grad u = Q,
    Q = -(u' . grad omega0 - omega0 . grad u')                                      (P)

The left side is Eq. 15 for delta under the full velocity u: it is solved by the shared vorticity
solver (components/vtm/solver.py; V's configuration: VortexComponent.solver_options), the same
code and the same sub-step loop as W, with zero ghost vorticity on inflow faces, i.e. the vortex
enters V's grid undisturbed. V supplies only its hooks: the background velocity v0 about the
moving reference axis and the source Q (ReferenceVortex, PerturbationResponse). The source Q is
the linear response of the undisturbed vortex to the velocity it does not induce itself; it
vanishes identically when u' = 0, so the undisturbed vortex is an exact steady state of the
discrete scheme and is never diffused by the transport (its 3-cell core at h = 0.15 would be,
within a few revolutions).
Discretisation: delta holds cell averages, like every finite-volume field of W. omega0 enters as
exact cell averages (Gauss quadrature of the analytic profile), and its gradient in Q as
differences of exact face averages (the divergence theorem makes that the exact cell average of
grad omega0), so the first moment of the source, which is what moves the core centroid, is that
of the continuous field even though the core spans only three cells at h = 0.15. The gradient of
u' is taken by central differences. The solver's sub-step takes v(delta) at mid-sub-step (second
order in the omega -> v coupling): with v(delta) lagging by a sub-step, the swirl of v0 (angular
rate 0.26 in the core) rotates the freshly displaced core before v(delta) answers, and in a
cross-flow the core drifts sideways at ~12 % of the cross-flow speed (measured, docs/vortex.md);
with the mid-step velocity, under 2 %.

On the staggered transport (VortexConfig.transport_scheme = "staggered") delta holds face
averages instead, carried by the constrained transport of components/vtm/staggered.py, and Q is
applied as curl(u' x omega0) (equal to Eq. (P)'s Q, since div omega0 = div u' = 0): the compact
curl of the edge EMF u' x omega0, with omega0 as exact line averages along the edges, so the
compact divergence of delta stays zero whatever u' is, and the face rate of a uniform u' is the
exact face average of -u' . grad omega0 (ReferenceVortex.add_source_staggered).

Truncation (DESIGN.md section 1): v0 is exact everywhere, so the ln r growth of the circulation
is never cut in the velocity. What is truncated is the response: only the part of omega0 inside
V's grid can be disturbed, because delta lives on the grid and Q is applied there. Outside the
grid the vortex stays undisturbed, which is the right answer where the external velocity vanishes
(the exchange lattice is the only place V receives any) and an error bounded by the Biot-Savart
velocity of the missing displacement dipole elsewhere; see docs/vortex.md.
"""

from __future__ import annotations

import functools
from collections import OrderedDict

import numpy as np

from components.common.threads import kernel_threads
from components.vortex import _kernels, profiles
from components.vtm.staggered import edge_shapes, edge_velocities


def unit(vector) -> np.ndarray:
    a = np.asarray(vector, dtype=float)
    n = float(np.linalg.norm(a))
    if not (np.isfinite(n) and n > 0):
        raise ValueError(f"Vortex: axis direction {a.tolist()} must be a non-zero finite vector")
    return a / n


def radial_frame(points: np.ndarray, axis_point: np.ndarray, axis: np.ndarray):
    """Perpendicular offset from the axis and its length for points of shape (..., 3)."""
    rel = points - axis_point
    x_perp = rel - (rel @ axis)[..., None] * axis
    r = np.linalg.norm(x_perp, axis=-1)
    return x_perp, r


@functools.lru_cache(maxsize=8)
def _leggauss(nq: int) -> tuple[np.ndarray, np.ndarray]:
    # an eigenvalue problem each time (0.2-1.5 ms): core_centre asks three times a step
    x, w = np.polynomial.legendre.leggauss(nq)
    x.flags.writeable = False
    w.flags.writeable = False
    return x, w


def gauss_offsets(h: float, nq: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre offsets from a cell centre and weights (summing to 1) over [-h/2, h/2]."""
    x, w = _leggauss(int(nq))
    return 0.5 * h * x, 0.5 * w


def _centre_axes(grid, thin: int | None) -> list[np.ndarray]:
    """Cell-centre coordinates along each grid axis; along ``thin`` only the first (a profile
    f(r) about an axis parallel to grid axis ``thin`` does not vary along it)."""
    ax = [grid.axis_centres(d) for d in range(3)]
    if thin is not None:
        ax[thin] = ax[thin][:1]
    return ax


def core_window(r: np.ndarray, radius: float) -> np.ndarray:
    """The smooth core window cos^2(pi r / (2 radius)) inside r < radius, exactly 0 beyond: the
    weight of the core centroid and of the reference velocity."""
    return np.where(r < radius, np.cos(0.5 * np.pi * np.minimum(r / radius, 1.0)) ** 2, 0.0)


def cell_average_profile(grid, axis_point, axis, f, nq: int = 4,
                         thin: int | None = None) -> np.ndarray:
    """Cell averages of f(r) (r the distance from the axis) over every cell, (nx, ny, nz), by
    nq^3-point Gauss quadrature (the profiles are continuous; McCormick's vorticity has a kink at
    r = 0.60653 r_c, where the quadrature is first order in the kink cell only).
    thin: a grid axis parallel to the vortex axis; the result then has one cell along it."""
    off, wts = gauss_offsets(grid.h, nq)
    ax = _centre_axes(grid, thin)
    if thin is not None and np.abs(axis[thin]) == 1.0:
        # r is the distance in the plane of the other two axes: one evaluation of f over the
        # plane's Gauss points (V's free step asks for a new axis point every sub-step)
        p, q = (d for d in range(3) if d != thin)
        xp = (ax[p][:, None] + off).ravel() - axis_point[p]
        xq = (ax[q][:, None] + off).ravel() - axis_point[q]
        fr = f(np.sqrt(xp[:, None] ** 2 + xq[None, :] ** 2))
        fr = fr.reshape(ax[p].size, nq, ax[q].size, nq)
        return np.expand_dims(np.einsum("iajb,a,b->ij", fr, wts, wts, optimize=True), thin)
    # Gauss points of every cell along each axis, (n_d, nq); the y-z points are vectorised and
    # the x offsets looped, to keep the temporaries at nq^2 times the grid
    yq, zq = (ax[1][:, None] + off).ravel(), (ax[2][:, None] + off).ravel()
    out = np.zeros([a.size for a in ax])
    for a, wa in zip(off, wts):
        pts = np.stack(np.meshgrid(ax[0] + a, yq, zq, indexing="ij"), -1)
        _, r = radial_frame(pts, axis_point, axis)
        fr = f(r).reshape(ax[0].size, ax[1].size, nq, ax[2].size, nq)
        out += wa * np.einsum("ijakb,a,b->ijk", fr, wts, wts, optimize=True)
    return out


def face_difference_profile(grid, axis_point, axis, f, d: int, nq: int = 4,
                            thin: int | None = None) -> np.ndarray:
    """(F_{i+1/2} - F_{i-1/2}) / h along direction d, F the average of f(r) over the cell faces
    normal to d: by the divergence theorem this is the exact cell average of d f / d x_d (up to
    the nq^2-point face quadrature), (nx, ny, nz); thin as in cell_average_profile."""
    ax = _centre_axes(grid, thin)
    if d == thin:
        return np.zeros([a.size for a in ax])
    off, wts = gauss_offsets(grid.h, nq)
    ax[d] = grid.origin[d] + grid.h * np.arange(grid.shape[d] + 1)
    if thin is not None and np.abs(axis[thin]) == 1.0:
        # as in cell_average_profile: f varies only in the plane normal to the axis, so the
        # face average is the nq-point line average along the plane's other axis
        o = 3 - d - thin
        xd = ax[d] - axis_point[d]
        xo = (ax[o][:, None] + off).ravel() - axis_point[o]
        fr = f(np.sqrt(xd[:, None] ** 2 + xo[None, :] ** 2)).reshape(xd.size, ax[o].size, nq)
        face = fr @ wts
        face = np.expand_dims(face if d < o else face.T, thin)
        return np.diff(face, axis=d) / grid.h
    others = [k for k in range(3) if k != d]
    face = np.zeros([a.size for a in ax])
    for a, wa in zip(off, wts):
        for b, wb in zip(off, wts):
            axes = list(ax)
            axes[others[0]] = ax[others[0]] + a
            axes[others[1]] = ax[others[1]] + b
            pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
            _, r = radial_frame(pts, axis_point, axis)
            face += (wa * wb) * f(r)
    return np.diff(face, axis=d) / grid.h


def edge_average_profile(grid, axis_point, axis, f, c: int, nq: int = 4,
                         thin: int | None = None) -> np.ndarray:
    """Line averages of f(r) along the cell edges parallel to grid axis c, by nq-point Gauss
    quadrature: the edges of the staggered layout (components/vtm/_staggered_kernels.py), at
    cell centres along c and at face coordinates along the two other axes, so the shape is
    (nx, ny + 1, nz + 1) for c = 0 and so on. By Stokes' theorem, the line integrals of
    u' x omega0 around a face are the exact rate of change of the flux through it for a uniform
    u'; these averages make them exact up to the quadrature. thin: as in cell_average_profile
    (f does not vary along it: one entry computed and broadcast, read-only)."""
    coords = [grid.axis_centres(d) if d == c else
              grid.origin[d] + grid.h * np.arange(grid.shape[d] + 1) for d in range(3)]
    shape = tuple(a.size for a in coords)
    if thin is not None:
        coords[thin] = coords[thin][:1]
    off, wts = gauss_offsets(grid.h, nq) if c != thin else (np.zeros(1), np.ones(1))
    out = np.zeros([a.size for a in coords])
    for a, wa in zip(off, wts):
        axes = list(coords)
        axes[c] = coords[c] + a
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
        _, r = radial_frame(pts, axis_point, axis)
        out += wa * f(r)
    return np.broadcast_to(out, shape)


class ReferenceVortex:
    """The undisturbed vortex omega0 on V's grid and its response source Q of Eq. (P): V's hook
    into the shared vorticity solver (components/vtm/solver.py), which does the rest.

    grid: components.vtm.grid.Grid (V's own, coarser, configuration)
    profile: a components.vortex.profiles profile (rc, vc, vorticity(r), ...)
    sense: +1 (positive) or -1 (negative); vorticity vector is -sense * axis
    """

    def __init__(self, grid, profile, sense: int, axis: np.ndarray, nq: int = 4):
        self.grid = grid
        self.profile = profile
        self.sense = int(sense)
        self.axis = unit(axis)
        self.centres = np.moveaxis(grid.centres(), 0, -1)  # (nx, ny, nz, 3)
        self.nq = int(nq)
        self._cache: OrderedDict = OrderedDict()
        self._edge_emfs = None   # add_source_staggered's EMFs

    # -- the undisturbed vortex on the grid ---------------------------------------------------
    def _undisturbed(self, axis_point: np.ndarray) -> dict:
        """Cell averages of omega(r) and of its gradient, and v0 at cell centres, for the
        undisturbed axis through axis_point. Cached for the last few axis points: the axis moves
        when it is inclined to the free stream or translates with the external flow, and a
        sub-step asks for its start, middle and end. For an axis along a grid direction the
        fields do not vary along it: one plane of cells is computed and broadcast (read-only
        views), 30 times cheaper on V's default grid."""
        key = tuple(np.round(np.asarray(axis_point, dtype=float), 15))
        cached = self._cache.get(key)
        if cached is not None:
            self._cache.move_to_end(key)
            return cached
        f = self.profile.vorticity
        g = self.grid
        aligned = np.flatnonzero(np.abs(self.axis) == 1.0)
        thin = int(aligned[0]) if aligned.size else None
        ax = _centre_axes(g, thin)
        pts = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 3)
        v0 = profiles.vortex_velocity(pts, self.profile, self.sense, axis_point, self.axis)
        plane = [a.size for a in ax]
        entry = {
            "thin": thin,
            "w": np.broadcast_to(cell_average_profile(g, axis_point, self.axis, f, self.nq,
                                                      thin), g.shape),
            "dw": [np.broadcast_to(face_difference_profile(g, axis_point, self.axis, f, d,
                                                           self.nq, thin), g.shape)
                   for d in range(3)],
            "v0": np.broadcast_to(v0.T.reshape(3, *plane), (3, *g.shape)),
        }
        self._cache[key] = entry
        if len(self._cache) > 6:
            self._cache.popitem(last=False)
        return entry

    def omega0(self, axis_point: np.ndarray) -> np.ndarray:
        """Cell averages of the undisturbed vorticity -s a omega(r), (3, nx, ny, nz)."""
        w = -self.sense * self._undisturbed(axis_point)["w"]
        return np.einsum("c,ijk->cijk", self.axis, w)

    def omega0_component(self, axis_point: np.ndarray, d: int) -> np.ndarray:
        """Component d of omega0(axis_point), (nx, ny, nz) (the same values, without the other
        two)."""
        return self.axis[d] * (-self.sense * self._undisturbed(axis_point)["w"])

    def end_weights(self, axis_point: np.ndarray, window: float,
                    ends: tuple[str, ...] = ("low", "high")) -> np.ndarray:
        """Weights of the cells at the ends of the core inside the grid, (nx, ny, nz): the
        cell-average vorticity omega(r) of the undisturbed core times the radial window
        cos^2(pi r / (2 window)) (zero beyond r = window), kept only where the axial
        coordinate s = (x - axis_point) . a lies within two cells of the smallest ("low") or
        the largest ("high") s that the core reaches in the grid, i.e. where the axis leaves
        the grid, for the ends named. Each end named carries an equal share of the total
        weight, so that two ends seeing different velocities count alike even if the grid cuts
        them unequally."""
        und = self._undisturbed(axis_point)
        key = ("end_weights", float(window), tuple(ends))
        if key not in und:  # cached with the undisturbed fields of this axis point
            pts = self.centres
            _, r = radial_frame(pts, axis_point, self.axis)
            s = (pts - axis_point) @ self.axis
            win = core_window(r, window)
            core = win > 0.0
            if not np.any(core):
                raise ValueError("PerturbationSolver.end_weights: the core window "
                                 f"({window:.3g} R) around the axis through "
                                 f"{np.round(axis_point, 4).tolist()} holds no cell of the grid")
            if not ends or not set(ends) <= {"low", "high"}:
                raise ValueError(f"PerturbationSolver.end_weights: ends={ends!r} must name "
                                 "'low' and/or 'high'")
            weights = np.abs(und["w"]) * win
            s_lo, s_hi = float(s[core].min()), float(s[core].max())
            out = np.zeros(self.grid.shape)
            reach = 2.0 * self.grid.h
            masks = {"low": s <= s_lo + reach, "high": s >= s_hi - reach}
            for end in ends:
                w_end = np.where(masks[end], weights, 0.0)
                out += w_end / float(w_end.sum())
            und[key] = out / len(ends)
        return und[key]

    def _edge_profiles(self, axis_point: np.ndarray) -> list[np.ndarray | None]:
        """edge_average_profile of omega(r) for the edges along x, y, z (None where the EMF
        u' x omega0 has no component along that edge: omega0 is along the axis a, so the EMF
        along c needs a_{c+1} or a_{c+2}), cached with the undisturbed fields."""
        und = self._undisturbed(axis_point)
        if "edges" not in und:
            a = self.axis
            und["edges"] = [
                edge_average_profile(self.grid, axis_point, a, self.profile.vorticity, c,
                                     self.nq, und["thin"])
                if (a[(c + 1) % 3] != 0.0 or a[(c + 2) % 3] != 0.0) else None
                for c in range(3)]
        return und["edges"]

    def add_source_staggered(self, field, scale: float, u_prime: np.ndarray,
                             axis_point: np.ndarray, uniform: np.ndarray) -> None:
        """The source of Eq. (P) on a face field (components.vtm.staggered.StaggeredVorticity):
        Q = curl(u' x omega0) (which is Eq. (P)'s Q, since div omega0 = 0 and div u' = 0),
        applied as the compact curl of the edge EMF E = u' x omega0, so the compact divergence
        of delta stays what it was (zero) for any u'. On the edges along c,
        E_c = -s <omega>_c (u'_{c+1} a_{c+2} - u'_{c+2} a_{c+1}), with <omega>_c the edge line
        average of the undisturbed profile (edge_average_profile) and u' the mean of the four
        cell values around the edge, as the transport's edge velocities. faces += scale * Q.

        uniform: the free stream (3, 1, 1, 1), which with v0 and u' carries delta. On the edges
        that lie in an end face of the grid (normal to the grid direction closest to the axis,
        the faces the vortex crosses) where that velocity points into the grid, E is zero:
        there the vortex enters undisturbed (the cell scheme's zero inflow ghosts), so the
        normal component of delta on that face must stay zero; a source there would displace
        the vortex at the very face where the undisturbed reference outside joins it, and no
        transport would carry it off (a face value changes only by the EMFs in its own plane).
        On the side faces the source is kept: it puts nothing on their normal component for a
        uniform u' (E there does not vary along the axis), and zeroing it would cut the core's
        tail at the face."""
        profiles_ = self._edge_profiles(axis_point)
        if self._edge_emfs is None:
            self._edge_emfs = [np.empty(s) for s in edge_shapes(self.grid.shape)]
        edge_vel = edge_velocities(u_prime)
        a = self.axis
        d = int(np.argmax(np.abs(a)))   # the end faces, which the axis crosses, are normal to d
        v0 = self._undisturbed(axis_point)["v0"]
        # the carrying velocity's edge means on the two end-face planes only: the boundary
        # layer of cells alone gives them (edge_velocity clamps at the faces)
        inflow = []
        for end, inward in ((0, 1.0), (-1, -1.0)):
            layer = [slice(None)] * 4
            layer[d + 1] = slice(end, end + 1) if end == 0 else slice(end, None)
            layer = tuple(layer)
            inflow.append((end, inward, edge_velocities(u_prime[layer] + v0[layer] + uniform)))
        for c in range(3):
            prof = profiles_[c]
            e = self._edge_emfs[c]
            if prof is None:
                e[...] = 0.0
                continue
            v1, v2 = edge_vel[c]   # u'_{c+1}, u'_{c+2} on the edges along c
            np.multiply(v1, a[(c + 2) % 3], out=e)
            e -= a[(c + 1) % 3] * v2
            e *= prof
            e *= -self.sense
            if d == c:
                continue
            m = 0 if d == (c + 1) % 3 else 1     # v_d is component m of the edge velocities
            for end, inward, layer_vel in inflow:
                plane = [slice(None)] * 3
                plane[d] = end
                plane = tuple(plane)
                normal = layer_vel[c][m][tuple(0 if k == d else slice(None) for k in range(3))]
                e[plane] = np.where(inward * normal > 0.0, 0.0, e[plane])
        field.add_curl(self._edge_emfs, scale)

    def v0(self, axis_point: np.ndarray) -> np.ndarray:
        """v0 at the cell centres (a copy), (3, nx, ny, nz)."""
        return self._undisturbed(axis_point)["v0"].copy()

    def source(self, u_prime: np.ndarray, axis_point: np.ndarray) -> np.ndarray:
        """Cell averages of Q = -(u' . grad omega0) + omega0 . grad u', (3, nx, ny, nz).

        With omega0 = -s a omega(r): u' . grad omega0 = -s a sum_d u'_d d omega/dx_d, where the
        cell average of d omega/dx_d is the difference of exact face averages (so that the
        first moment of the source, which moves the core centroid, is that of the continuous
        field), and omega0 . grad u' = -s omega (a . grad) u' with central differences of u'
        (one-sided on the boundary planes, as np.gradient).
        """
        q = np.zeros_like(u_prime)
        self.add_source(q, 1.0, u_prime, axis_point)
        return q

    def add_source(self, delta: np.ndarray, scale: float, u_prime: np.ndarray,
                   axis_point: np.ndarray) -> None:
        """delta += scale * source(u_prime, axis_point) in place, without the temporary (one
        fused pass, _kernels.add_source)."""
        und = self._undisturbed(axis_point)
        kernel = _kernels.add_source if kernel_threads() > 1 else _kernels.add_source_serial
        kernel(delta, np.ascontiguousarray(u_prime, dtype=np.float64), *und["dw"], und["w"],
               self.axis, float(self.sense), self.grid.h, float(scale))

class PerturbationResponse:
    """The source hook of V (components/vtm/solver.py SourceHook): over the part [a, b] of the
    step starting at t, delta += (b - a) Q(u', p), Q evaluated with the reference axis where it
    is at the sub-step's end on that side (p(t + a) before the transport, p(t + b) after it),
    which is the Strang splitting S(h/2) T(h) S(h/2)."""

    needs_velocity = True

    def __init__(self, reference: ReferenceVortex, axis_point0: np.ndarray, drift: np.ndarray,
                 t: float, uniform=(0.0, 0.0, 0.0)):
        self.reference, self.axis_point0, self.drift, self.t = reference, axis_point0, drift, t
        #: the free stream, which with v0 and u' carries delta (the staggered source's inflow)
        self.uniform = np.asarray(uniform, dtype=float)[:, None, None, None]

    def axis_point(self, e: float) -> np.ndarray:
        return self.axis_point0 + self.drift * (self.t + e)

    def background(self, s: float) -> np.ndarray:
        """v0 at the cell centres at time s (a read-only view), the solver's background."""
        return self.reference._undisturbed(self.axis_point0 + self.drift * s)["v0"]

    def add(self, delta, a, b, u_prime, side, trial) -> None:
        """delta: the cell field, or the solver's face field (transport_scheme 'staggered')."""
        p = self.axis_point(a if side == "before" else b)
        if isinstance(delta, np.ndarray):
            self.reference.add_source(delta, b - a, u_prime, p)
        else:
            self.reference.add_source_staggered(delta, b - a, u_prime, p, self.uniform)


def core_centre(omega_axial: np.ndarray, ys: np.ndarray, zs: np.ndarray, h: float, guess,
                window: float, sign: float, nq: int = 4, iterations: int = 60,
                tol: float = 1e-12) -> tuple[float, float]:
    """Centroid of the axial vorticity in one plane x = const, within a smooth window.

    omega_axial: (ny, nz) cell averages of the axial vorticity on cells centred at (ys, zs).
    The centroid is (sum_cells omega_c int_cell W x dA) / (sum_cells omega_c int_cell W dA),
    W = cos^2(pi r / (2 window)) for r < window (r from the running centre), the cell integrals
    by nq^2-point Gauss quadrature: the vorticity is taken piecewise constant, the window exactly.
    (Point values at cell centres, with a core of only 3 cells at h = 0.15, lock the centroid to
    the grid: a displacement of 0.02 reads as 0.017. Cell averages with the integrated window
    read within 1.2 % at 0.02 and 0.2 % beyond 0.05; see docs/vortex.md.)
    The window is re-centred on the running centroid (Aitken-extrapolated) until it moves less
    than tol, so for an axisymmetric core the fixed point is its centre (a window centred
    elsewhere would pull the centroid towards its own centre, since Eq. 21's 1/r^2 tail would be
    cut asymmetrically).
    sign: makes sign * omega_axial positive in the core (-s for the x component of a vortex of
    sense s along +x).
    Returns (y_c, z_c); NaN if the window holds no vorticity of the expected sign.
    """
    off, wts = gauss_offsets(h, nq)
    yc, zc = float(guess[0]), float(guess[1])
    w_field = sign * np.asarray(omega_axial, dtype=float)
    ys = np.ascontiguousarray(ys, dtype=np.float64)
    zs = np.ascontiguousarray(zs, dtype=np.float64)
    yq = ys[:, None] + off[None, :]  # Gauss points of each cell, (ny, nq) and (nz, nq)
    zq = zs[:, None] + off[None, :]
    wq = wts[:, None] * wts[None, :]  # (nq, nq)
    reach = window + h  # cells farther than this from the centre, along y or z, see no window
    previous = None
    for _ in range(iterations):
        den, sum_y, sum_z = _kernels.window_moments(w_field, yq, zq, wq, ys, zs, yc, zc,
                                                    float(window), reach)
        if not den > 0.0:
            return float("nan"), float("nan")
        step_y = sum_y / den
        step_z = sum_z / den
        if np.hypot(step_y, step_z) < tol:
            break
        # the plain re-centring contracts linearly, by kappa ~ 0.5 a pass for Eq. 21 and this
        # window: Aitken's extrapolation (kappa from successive steps) converges in a few passes
        kappa = 0.0
        if previous is not None:
            prev2 = previous[0] ** 2 + previous[1] ** 2
            kappa = (step_y * previous[0] + step_z * previous[1]) / prev2 if prev2 > 0 else 0.0
        previous = (step_y, step_z)
        gain = 1.0 / (1.0 - kappa) if 0.0 < kappa < 0.9 else 1.0
        yc += gain * step_y
        zc += gain * step_z
    return yc, zc
