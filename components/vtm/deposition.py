r"""The vorticity source S of Eq. 13: trailed and shed vorticity from the blades' bound circulation.

Rotor A publishes, for every communication step [t, t + dt] and every blade, the lifting-line
nodes at t (``x0``), the same nodes at t + dt (``x1``) and the bound circulation ``gamma`` of
each segment at t, held constant over the step. W remembers the previous step's circulation
``gamma_prev`` itself. This module turns those into vortex filaments and deposits them on the
wake grid as cell-averaged vorticity increments (``omega += Gamma * dl / h**3``).

Sign convention (derived once, used everywhere)
-----------------------------------------------
Nodes are numbered root (0) to tip (S); segment i joins node i to node i + 1; ``e_s`` is the span
axis, root to tip, ``(-cos psi_k, -sin psi_k, 0)`` in the hub frame. The blade moves along
``Omega x r = (sin psi_k, -cos psi_k, 0) r`` so the air meets it with ``u = (-sin, cos, 0) r``.
Kutta-Joukowski ``F = rho u x Gamma_vec`` with ``u x e_s = +z`` means that positive circulation
(positive lift, up) is a bound vortex vector ``Gamma e_s``: it points root -> tip.

Kelvin/Helmholtz: a vortex line does not end in the fluid, so what enters a node along the
bound vortex leaves it into the wake. At node i the bound vortex brings Gamma_{i-1} in and takes
Gamma_i out (Gamma_{-1} = Gamma_S = 0 beyond root and tip); the difference is trailed along the
path the node swept during the step. Written as a filament **oriented along the motion, from
x0[i] to x1[i]**, its strength is the spanwise jump::

    Gamma_trailed[i] = Gamma_i - Gamma_{i-1}        (filament x0[i] -> x1[i])

so a uniformly loaded blade trails a tip vortex of strength Gamma pointing backwards, from x1 to
x0 (its vorticity opposes the blade's motion and induces downwash inside the disc), and a root
vortex of strength Gamma pointing forwards.

When the circulation changes at time t from gamma_prev to gamma, the change happens with the
blade at its position at t, i.e. at ``x0``. The bound vortex of the previous step, at x0 with
gamma_prev, and the one of this step, at x0 with gamma, differ by a spanwise shed vortex::

    Gamma_shed[i] = -(gamma_i - gamma_prev_i)       (filament x0[i] -> x0[i+1], root -> tip)

Sketch of one step for one segment (plan view, blade moving up the page, + along the arrows)::

      x1[i] ---- bound(t+dt), Gamma_i ----> x1[i+1]       <- not transported (bound_field)
        ^                                      |
        | trailed +Gamma_i                     | trailed -Gamma_i  (= +Gamma_i downwards)
        |                                      v
      x0[i] <----------- Gamma_i, not deposited ------------- x0[i+1]
                 (= previous bound at x0 with gamma_prev_i, plus this step's shed
                  -(gamma_i - gamma_prev_i), both read root -> tip)

The deposited trailed and shed filaments of all steps so far, together with A's bound vortex at
its current position x1 with its current gamma, form closed vortex loops (the first step sheds
the starting vortex -gamma, since gamma_prev starts at zero). This closure is exact when A's
``x1`` of one step equals its ``x0`` of the next; W records the largest mismatch as a diagnostic.

The bound vortex is **not transported**: the grid's omega holds only the free (trailed and
shed) vorticity, which the transport carries. It **is in the velocity field**
(``BladeSource.bound_field``; W's ``bound_in_field``, default on): every velocity solve of W is
v(omega_free + omega_bound(t)), with omega_bound the bound segments x(t)[i] -> x(t)[i+1]
(root -> tip, circulation +gamma_i, the same sign as above) deposited with the same kernel as
the free vorticity at the blades' position at that time, x(t) = x0 + (t - t_n)/dt (x1 - x0) along
the chords, and with the circulation the free field is closed with: gamma_prev at the start of
a step (before the shed vortex of the step is deposited), gamma after it. With the solenoidal
kernel the central divergence of the total then telescopes to zero at the blades as well
(the trailed filament's end -(gamma_i - gamma_(i-1)) K(x - x_i) cancels the bound segments'
ends gamma_i K - gamma_(i-1) K), so the total is closed loops: the Brown VTM source
S = -d omega_b/dt + v_b div omega_b is the same thing written for a transported total field.
What A receives at its probes is v(omega_free) plus the other blades' bound vortices (direct
Biot-Savart of their segments): a straight lifting line induces nothing on itself in the
continuum, while its grid-smoothed image does at probes off the line (A's default probes are
half a step ahead of x1, about one cell at the tip; docs/wake.md "Bound vortex").

A computes its section loads from its own circulation. Double counting of the near wake: W
carries all trailed and shed vorticity, including the part just behind each blade, so A must not
add a near-wake or inflow model of its own when it is coupled to W (its induced inflow is W's
v_probe), and an unsteady section
model in A should model only the non-circulatory / attached-flow lag, not the shed-wake
(Theodorsen/Wagner) deficiency, which W's shed vorticity already provides. The grid smooths the
freshly trailed vorticity over about 2h, which regularises (not duplicates) its induction at the
blade.

Deposition
----------
Each straight filament a -> b of strength Gamma is cut into m equal pieces, each at most
``max_piece * h`` long (default h/4, finer than the h/2 that makes a line of deposits
continuous), and each piece's vector ``Gamma (b - a) / m`` is assigned at its midpoint with
weights that sum to 1 per axis, so ``sum(omega) h^3 = Gamma (b - a)`` exactly for every filament
that lies in the grid.

Default kernel "solenoidal": component c of the piece is spread with the hat (cloud-in-cell)
weight along axis c (2 cells) and with B, the hat averaged over +-h, along the two other axes
(4 cells each; B(d) = (R(d+1) - R(d-1))/2, R the integral of the hat, d in cells). Because the
central difference (f[i+1] - f[i-1])/2h of the hat is the exact derivative of B, the central
divergence of every component is the derivative of the same kernel K = B B B, and along a
filament it telescopes: div omega = K(x - a) - K(x - b), non-zero only at the two ends (where
the vortex line physically continues into A's bound vortex), up to the midpoint-rule residual of
the pieces, O((max_piece)^2) (measured max|div omega| h / max|omega| = 4e-3 at h/4, 3e-4 at
h/16). Plain CIC ("cic", 8 cells) leaves O(1) divergence (0.28) along oblique and curved
filaments, which the transport's conservative stretching d(omega_j v_i)/dx_j = (omega.grad) v_i
+ v_i div omega turns into spurious vorticity (a deposited ring in a uniform stream mu = 0.3
changed by 49 % in one time unit with CIC, 0.1 % with this kernel).

A piece whose midpoint lies outside the grid box is dropped and counted (``DepositStats``); a
piece inside the box but near a face folds its outside weights onto the face cells, so nothing
inside the box is lost (solenoidality is then only approximate in the two outer cells). The
swept path is the chord x0 -> x1 of the node's arc; the sagitta R (1 - cos(dpsi/2)) is below
0.004 R for steps of 10 degrees, far below a cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from components.vtm.grid import Grid
from components.vtm.staggered import StaggeredVorticity


@njit(cache=True)
def _deposit_kernel(omega, ox, oy, oz, h, a, b, gam, max_len, stats):
    """Cloud-in-cell deposit of filaments a[n] -> b[n] with strengths gam[n] into omega (3, nx,
    ny, nz), in place. stats (5,) accumulates: lost vector moment x, y, z (sum Gamma dl of
    dropped pieces), lost |Gamma| |dl|, deposited |Gamma| |dl|."""
    nx = omega.shape[1]
    ny = omega.shape[2]
    nz = omega.shape[3]
    inv_h = 1.0 / h
    inv_vol = inv_h * inv_h * inv_h
    ux = ox + nx * h
    uy = oy + ny * h
    uz = oz + nz * h
    for n in range(a.shape[0]):
        g = gam[n]
        if g == 0.0:
            continue
        dx = b[n, 0] - a[n, 0]
        dy = b[n, 1] - a[n, 1]
        dz = b[n, 2] - a[n, 2]
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        if length == 0.0:
            continue
        m = int(np.ceil(length / max_len))
        if m < 1:
            m = 1
        wx = g * dx / m
        wy = g * dy / m
        wz = g * dz / m
        piece_abs = abs(g) * length / m
        for j in range(m):
            s = (j + 0.5) / m
            px = a[n, 0] + s * dx
            py = a[n, 1] + s * dy
            pz = a[n, 2] + s * dz
            if px < ox or px > ux or py < oy or py > uy or pz < oz or pz > uz:
                stats[0] += wx
                stats[1] += wy
                stats[2] += wz
                stats[3] += piece_abs
                continue
            stats[4] += piece_abs
            # cell-centre coordinates, clamped to the outermost centres (folds the weights of the
            # outer half cell onto the face cells, keeping the deposit conservative)
            cx = min(max((px - ox) * inv_h - 0.5, 0.0), nx - 1.0)
            cy = min(max((py - oy) * inv_h - 0.5, 0.0), ny - 1.0)
            cz = min(max((pz - oz) * inv_h - 0.5, 0.0), nz - 1.0)
            i0 = min(int(cx), nx - 2)
            j0 = min(int(cy), ny - 2)
            k0 = min(int(cz), nz - 2)
            fx = cx - i0
            fy = cy - j0
            fz = cz - k0
            for di in range(2):
                w_i = fx if di == 1 else 1.0 - fx
                for dj in range(2):
                    w_j = fy if dj == 1 else 1.0 - fy
                    for dk in range(2):
                        w_k = fz if dk == 1 else 1.0 - fz
                        w = w_i * w_j * w_k * inv_vol
                        omega[0, i0 + di, j0 + dj, k0 + dk] += w * wx
                        omega[1, i0 + di, j0 + dj, k0 + dk] += w * wy
                        omega[2, i0 + di, j0 + dj, k0 + dk] += w * wz


@njit(cache=True)
def _ramp(x):
    """Integral of the hat max(0, 1 - |v|) from -inf to x."""
    if x <= -1.0:
        return 0.0
    if x <= 0.0:
        return 0.5 * (1.0 + x) * (1.0 + x)
    if x <= 1.0:
        return 1.0 - 0.5 * (1.0 - x) * (1.0 - x)
    return 1.0


@njit(cache=True)
def _weights_1d(u, n, hat_i, hat_w, box_i, box_w):
    """Cell indices and weights along one axis for a point at cell coordinate u (cell i has its
    centre at u = i): the hat (CIC) on 2 cells and the hat averaged over +-1 cell, B(d) =
    (R(d + 1) - R(d - 1)) / 2 with R the integral of the hat, on 4 cells. Indices outside
    [0, n - 1] fold onto the face cell (keeps the sums at one)."""
    i0 = int(np.floor(u))
    f = u - i0
    for q in range(2):
        hat_i[q] = min(max(i0 + q, 0), n - 1)
    hat_w[0] = 1.0 - f
    hat_w[1] = f
    for q in range(4):
        j = i0 - 1 + q
        d = (j - i0) - f
        box_i[q] = min(max(j, 0), n - 1)
        box_w[q] = 0.5 * (_ramp(d + 1.0) - _ramp(d - 1.0))


@njit(cache=True)
def _deposit_solenoidal_kernel(omega, ox, oy, oz, h, a, b, gam, max_len, stats):
    """Deposit of filaments a[n] -> b[n] (strengths gam[n]) whose central-difference divergence
    vanishes along each filament (it is left at the two ends only, to the midpoint-rule error
    of the pieces). Component c is assigned with the hat (CIC) weight along axis c and with
    the hat averaged over +-h (B) along the two other axes: then D_c omega_c = d/dx_c K with
    one kernel K = B B B for all c, so div_c omega = -int dK/ds ds = K(x - a) - K(x - b).
    Weights sum to one per axis, so sum(omega) h^3 = Gamma (b - a) as for CIC. stats as in
    _deposit_kernel."""
    nx = omega.shape[1]
    ny = omega.shape[2]
    nz = omega.shape[3]
    dims = (nx, ny, nz)
    inv_h = 1.0 / h
    inv_vol = inv_h * inv_h * inv_h
    ux = ox + nx * h
    uy = oy + ny * h
    uz = oz + nz * h
    hat_i = np.empty((3, 2), dtype=np.int64)
    hat_w = np.empty((3, 2))
    box_i = np.empty((3, 4), dtype=np.int64)
    box_w = np.empty((3, 4))
    wvec = np.empty(3)
    for n in range(a.shape[0]):
        g = gam[n]
        if g == 0.0:
            continue
        dx = b[n, 0] - a[n, 0]
        dy = b[n, 1] - a[n, 1]
        dz = b[n, 2] - a[n, 2]
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        if length == 0.0:
            continue
        m = int(np.ceil(length / max_len))
        if m < 1:
            m = 1
        wvec[0] = g * dx / m
        wvec[1] = g * dy / m
        wvec[2] = g * dz / m
        piece_abs = abs(g) * length / m
        for j in range(m):
            s = (j + 0.5) / m
            px = a[n, 0] + s * dx
            py = a[n, 1] + s * dy
            pz = a[n, 2] + s * dz
            if px < ox or px > ux or py < oy or py > uy or pz < oz or pz > uz:
                stats[0] += wvec[0]
                stats[1] += wvec[1]
                stats[2] += wvec[2]
                stats[3] += piece_abs
                continue
            stats[4] += piece_abs
            _weights_1d((px - ox) * inv_h - 0.5, dims[0], hat_i[0], hat_w[0], box_i[0],
                        box_w[0])
            _weights_1d((py - oy) * inv_h - 0.5, dims[1], hat_i[1], hat_w[1], box_i[1],
                        box_w[1])
            _weights_1d((pz - oz) * inv_h - 0.5, dims[2], hat_i[2], hat_w[2], box_i[2],
                        box_w[2])
            for c in range(3):
                wc = wvec[c] * inv_vol
                if wc == 0.0:
                    continue
                # axis c: hat on 2 cells; other axes: B on 4 cells
                nxq = 2 if c == 0 else 4
                nyq = 2 if c == 1 else 4
                nzq = 2 if c == 2 else 4
                for qi in range(nxq):
                    if c == 0:
                        ii = hat_i[0, qi]
                        wi = hat_w[0, qi]
                    else:
                        ii = box_i[0, qi]
                        wi = box_w[0, qi]
                    for qj in range(nyq):
                        if c == 1:
                            jj = hat_i[1, qj]
                            wj = hat_w[1, qj]
                        else:
                            jj = box_i[1, qj]
                            wj = box_w[1, qj]
                        wij = wc * wi * wj
                        for qk in range(nzq):
                            if c == 2:
                                kk = hat_i[2, qk]
                                wk = hat_w[2, qk]
                            else:
                                kk = box_i[2, qk]
                                wk = box_w[2, qk]
                            omega[c, ii, jj, kk] += wij * wk


#: deposition kernels by name (see deposit_filaments)
#: deposit kernels: "solenoidal" and "cic" on the cell-centred field; "staggered", the exact
#: box x hat x hat line integral on face-centred vorticity (components/vtm/staggered.py)
KERNELS = ("solenoidal", "cic", "staggered")


@dataclass
class DepositStats:
    """Accounting of one or more deposits (circulation x length, units Omega R^3).

    lost_moment: sum of Gamma * dl over the dropped pieces (vector, 3).
    lost_abs: sum of |Gamma| |dl| over dropped pieces; deposited_abs: the same over kept pieces.
    """

    lost_moment: np.ndarray
    lost_abs: float = 0.0
    deposited_abs: float = 0.0

    @classmethod
    def zero(cls) -> DepositStats:
        return cls(np.zeros(3))

    @property
    def lost_fraction(self) -> float:
        total = self.lost_abs + self.deposited_abs
        return self.lost_abs / total if total > 0 else 0.0

    def add(self, other: DepositStats) -> None:
        self.lost_moment = self.lost_moment + other.lost_moment
        self.lost_abs += other.lost_abs
        self.deposited_abs += other.deposited_abs


def deposit_filaments(omega: np.ndarray, grid: Grid, a: np.ndarray, b: np.ndarray,
                      gamma: np.ndarray, max_piece: float = 0.25,
                      kernel: str = "solenoidal") -> DepositStats:
    """Add straight vortex filaments a[n] -> b[n] of circulation gamma[n] to the cell-averaged
    vorticity omega (3, nx, ny, nz), in place, conserving sum(omega) h^3 = sum gamma (b - a).

    max_piece: largest piece length in cells (pieces are deposited at their midpoints); must be
    at most 0.5 for a continuous line.
    kernel: "solenoidal" (default; central-difference divergence-free along the filament, see
    _deposit_solenoidal_kernel), "cic" (plain trilinear weights on 8 cells, whose discrete
    divergence along an oblique or curved filament is O(|omega| / h)) or "staggered" (omega a
    StaggeredVorticity, or a cell field that receives the cell average of a staggered deposit;
    max_piece does not apply: the line integral is exact).
    """
    if kernel not in KERNELS:
        raise ValueError(f"Wake.deposit_filaments: kernel={kernel!r} is not one of "
                         f"{list(KERNELS)}")
    if not (0.0 < max_piece <= 0.5):
        raise ValueError(f"Wake.deposit_filaments: max_piece={max_piece!r} must be in (0, 0.5] "
                         "cells so that a deposited line has no gaps")
    staggered_target = kernel == "staggered" and isinstance(omega, StaggeredVorticity)
    if staggered_target and omega.grid != grid:
        raise ValueError("Wake.deposit_filaments: the StaggeredVorticity is on another grid")
    if not staggered_target and (omega.shape != (3, *grid.shape) or omega.dtype != np.float64):
        raise ValueError(f"Wake.deposit_filaments: omega has shape {omega.shape} and dtype "
                         f"{omega.dtype}, expected (3, {grid.shape}) float64")
    a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 3)
    b = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 3)
    g = np.ascontiguousarray(gamma, dtype=np.float64).ravel()
    if not (a.shape == b.shape and a.shape[0] == g.shape[0]):
        raise ValueError(f"Wake.deposit_filaments: a {a.shape}, b {b.shape} and gamma {g.shape} "
                         "do not describe the same number of filaments")
    if kernel == "staggered":
        # into the faces, or (a cell field: W's bound vortex for the velocity solve) the cell
        # average of a staggered deposit
        target = omega if staggered_target else StaggeredVorticity(grid)
        stats = target.deposit(a, b, g)
        if not staggered_target:
            omega += target.cells()
    else:
        stats = np.zeros(5)
        ox, oy, oz = grid.origin
        fn = _deposit_solenoidal_kernel if kernel == "solenoidal" else _deposit_kernel
        fn(omega, ox, oy, oz, grid.h, a, b, g, max_piece * grid.h, stats)
    return DepositStats(stats[:3].copy(), float(stats[3]), float(stats[4]))


def trailed_filaments(x0: np.ndarray, x1: np.ndarray, gamma: np.ndarray, s0: float = 0.0,
                      s1: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trailed filaments of the part [s0, s1] (fractions of the step) of every node's path.

    x0, x1: (N, S+1, 3) nodes at t and t + dt; gamma: (N, S) bound circulation during the step.
    Returns (a, b, strength) with a, b of shape (N*(S+1), 3): filament from x0 + s0 (x1 - x0) to
    x0 + s1 (x1 - x0), strength gamma_i - gamma_{i-1} (zero beyond root and tip).
    """
    gamma = np.asarray(gamma, dtype=float)
    jump = np.diff(np.pad(gamma, ((0, 0), (1, 1))), axis=1)
    d = x1 - x0
    a = x0 + s0 * d
    b = x0 + s1 * d
    return a.reshape(-1, 3), b.reshape(-1, 3), jump.ravel()


def shed_filaments(x0: np.ndarray, gamma: np.ndarray, gamma_prev: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shed filaments at the blade position x0 (N, S+1, 3) where the circulation changed from
    gamma_prev to gamma (N, S): segment i runs root -> tip, x0[i] -> x0[i+1], with strength
    -(gamma_i - gamma_prev_i)."""
    strength = -(np.asarray(gamma, dtype=float) - np.asarray(gamma_prev, dtype=float))
    return x0[:, :-1].reshape(-1, 3), x0[:, 1:].reshape(-1, 3), strength.ravel()


class BladeSource:
    """The source S for N blades with S segments each, remembering the previous circulation.

    Use per communication step: ``deposit_part(omega, x0, x1, gamma, s0, s1)`` for consecutive
    fractions [s0, s1] of the step (the first part, s0 == 0, also sheds), then ``end_step(gamma)``.
    """

    def __init__(self, grid: Grid, n_blades: int, n_stations: int, max_piece: float = 0.25,
                 kernel: str = "solenoidal"):
        self.grid = grid
        self.kernel = kernel
        self.n_blades = int(n_blades)
        self.n_stations = int(n_stations)
        self.max_piece = float(max_piece)
        self.gamma_prev = np.zeros((self.n_blades, self.n_stations))
        self.stats = DepositStats.zero()

    def _shape(self, x0, x1, gamma):
        nb, ns = self.n_blades, self.n_stations
        x0 = np.asarray(x0, dtype=float).reshape(nb, ns + 1, 3)
        x1 = np.asarray(x1, dtype=float).reshape(nb, ns + 1, 3)
        gamma = np.asarray(gamma, dtype=float).reshape(nb, ns)
        return x0, x1, gamma

    def deposit_part(self, omega: np.ndarray, x0, x1, gamma, s0: float = 0.0,
                     s1: float = 1.0, record: bool = True) -> DepositStats:
        """Deposit the part [s0, s1] of the step; record=False leaves ``stats`` alone (a trial
        deposit into a field that is thrown away)."""
        x0, x1, gamma = self._shape(x0, x1, gamma)
        a, b, g = trailed_filaments(x0, x1, gamma, s0, s1)
        if s0 == 0.0:
            sa, sb, sg = shed_filaments(x0, gamma, self.gamma_prev)
            a = np.concatenate([a, sa])
            b = np.concatenate([b, sb])
            g = np.concatenate([g, sg])
        st = deposit_filaments(omega, self.grid, a, b, g, self.max_piece, self.kernel)
        if record:
            self.stats.add(st)
        return st

    def bound_field(self, omega: np.ndarray, x, gamma) -> DepositStats:
        """Add the bound vortex of every blade to omega (in place): segment i of a blade,
        x[i] -> x[i+1] (root -> tip), with circulation gamma_i, deposited with this source's
        kernel. x: (N, S+1, 3) lifting-line nodes, gamma: (N, S). The result is not recorded in
        ``stats`` (the bound vortex is not part of the transported field)."""
        nb, ns = self.n_blades, self.n_stations
        x = np.asarray(x, dtype=float).reshape(nb, ns + 1, 3)
        gamma = np.asarray(gamma, dtype=float).reshape(nb, ns)
        return deposit_filaments(omega, self.grid, x[:, :-1].reshape(-1, 3),
                                 x[:, 1:].reshape(-1, 3), gamma.ravel(), self.max_piece,
                                 self.kernel)

    def end_step(self, gamma) -> None:
        self.gamma_prev = np.asarray(gamma, dtype=float).reshape(
            self.n_blades, self.n_stations).copy()

    def deposit_step(self, omega: np.ndarray, x0, x1, gamma) -> DepositStats:
        """Whole step at once: trailed paths x0 -> x1, shed at x0, then remember gamma."""
        st = self.deposit_part(omega, x0, x1, gamma, 0.0, 1.0)
        self.end_step(gamma)
        return st
