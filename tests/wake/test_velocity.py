"""Free-space velocity solve (components/vtm/velocity.py) against independent references.

References:
- the discrete convolution psi_i = sum_j h^3 G_{i-j} omega_j evaluated by brute force (checks
  that the FFT convolution has no periodic images and that the curl is the central difference);
- a vortex ring whose vorticity is a circular filament convolved with a 3-D Gaussian: its
  vorticity (point values, and exact cell averages since the Gaussian is separable) and its
  velocity are closed integrals along the filament of smooth periodic integrands, so the
  trapezoidal rule gives them to round-off (checked below by changing the node count);
- an analytic compact toroidal blob (streamfunction curl(phi e_z), phi Gaussian) for which psi,
  v and omega are closed forms.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy import integrate
from scipy.special import erf, erfc

from components.vtm.biot_savart import PotentialTree
from components.vtm.differences import divergence
from components.vtm.grid import Grid
from components.vtm.velocity import (
    CUBE_MEAN_INV_R,
    EPSTEIN_ZETA_CUBIC_HALF,
    FreeSpaceVelocity,
    self_weight,
)


# no cache=True: test_fields.py loads this file under a second module name, which numba's
# on-disk cache cannot tell apart (compiling costs about a second)
@numba.njit(parallel=True)
def gaussian_ring(points, r0, sigma, gamma, ns, want_velocity):
    """Vorticity (want_velocity False) or velocity at points (n, 3) of the ring of radius r0 in
    z = 0 (circulation gamma, tangent e_theta) convolved with zeta = exp(-r^2/s^2)/(pi^1.5 s^3).

    Velocity of one blob of strength a at the origin: (a x r) q(|r|/s) / (4 pi |r|^3) with
    q(x) = erf(x) - 2 x exp(-x^2)/sqrt(pi), the blob's mass inside radius |r| (exact).
    """
    n = points.shape[0]
    out = np.zeros((n, 3))
    ds = 2.0 * math.pi * r0 / ns
    if want_velocity:
        c = gamma * ds / (4.0 * math.pi)
    else:
        c = gamma * ds / (math.pi ** 1.5 * sigma ** 3)
    for p in numba.prange(n):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        ax = 0.0
        ay = 0.0
        az = 0.0
        for s in range(ns):
            th = 2.0 * math.pi * s / ns
            tx = -math.sin(th)
            ty = math.cos(th)
            rx = x - r0 * ty
            ry = y + r0 * tx
            rz = z
            r2 = rx * rx + ry * ry + rz * rz
            if want_velocity:
                r = math.sqrt(r2)
                xi = r / sigma
                if xi < 1e-3:
                    f = 4.0 / (3.0 * math.sqrt(math.pi)) * (1.0 - 0.6 * xi * xi) / sigma ** 3
                else:
                    f = (math.erf(xi) - 2.0 / math.sqrt(math.pi) * xi * math.exp(-xi * xi)) / (
                        r2 * r)
                ax += f * ty * rz
                ay -= f * tx * rz
                az += f * (tx * ry - ty * rx)
            else:
                e = math.exp(-r2 / (sigma * sigma))
                ax += tx * e
                ay += ty * e
        out[p, 0] = c * ax
        out[p, 1] = c * ay
        out[p, 2] = c * az
    return out


R0, SIGMA, GAMMA = 1.0, 0.5, 1.0


def ring_vorticity(grid: Grid, average: bool = True, ns: int = 64) -> np.ndarray:
    """The ring's vorticity on grid: exact cell averages (average=True) or centre values.

    The blob is a product of 1-D Gaussians, so its cell average is a product of erf differences;
    64 filament nodes are sigma/5 apart for R0 = 2 sigma: trapezoid error ~ exp(-25 pi^2)."""
    out = np.zeros((3, *grid.shape))
    ds = 2 * np.pi * R0 / ns
    for s in range(ns):
        th = 2 * np.pi * s / ns
        x0 = (R0 * np.cos(th), R0 * np.sin(th), 0.0)
        f = []
        for a in range(3):
            e = grid.origin[a] + grid.h * np.arange(grid.shape[a] + 1)
            if average:
                f.append(0.5 * np.diff(erf((e - x0[a]) / SIGMA)) / grid.h)
            else:
                c = e[:-1] + 0.5 * grid.h
                f.append(np.exp(-((c - x0[a]) / SIGMA) ** 2) / (np.sqrt(np.pi) * SIGMA))
        blob = f[0][:, None, None] * f[1][None, :, None] * f[2][None, None, :]
        out[0] -= GAMMA * ds * np.sin(th) * blob
        out[1] += GAMMA * ds * np.cos(th) * blob
    return out


def ring_grid(cells_per_sigma: int) -> Grid:
    # the box reaches 4 sigma beyond the core everywhere: the vorticity cut off is < exp(-16)
    ext = np.array([R0 + 4 * SIGMA, R0 + 4 * SIGMA, 4 * SIGMA])
    return Grid.from_bounds(-ext, ext, SIGMA / cells_per_sigma)


def ring_errors(cells_per_sigma: int, variants, stride: int = 11,
                precision: str = "float64", method: str = "hockney") -> list[float]:
    """Relative L2 error over every stride-th cell centre of the grid, per solver variant
    (vorticity kind, difference order)."""
    grid = ring_grid(cells_per_sigma)
    sub = np.ascontiguousarray(grid.centres().reshape(3, -1).T[::stride])
    v_ref = gaussian_ring(sub, R0, SIGMA, GAMMA, 192, True)
    errs = []
    for kind, order in variants:
        omega = ring_vorticity(grid, average=(kind == "cell_average"))
        v = FreeSpaceVelocity(grid, vorticity=kind, difference_order=order,
                              precision=precision, method=method).velocity(omega)
        v_num = v.reshape(3, -1).T[::stride]
        errs.append(np.linalg.norm(v_num - v_ref) / np.linalg.norm(v_ref))
    return errs


def observed_orders(errs, cells):
    return [math.log(errs[i] / errs[i + 1]) / math.log(cells[i + 1] / cells[i])
            for i in range(len(errs) - 1)]


def test_self_weight_constants():
    # Z(1/2) of the cubic lattice by the Ewald split (independent of the stored constant):
    # Z(1/2) = sum'_m [erfc(sqrt(pi)|m|)/|m| + exp(-pi m^2)/(pi m^2)] - 3; |m| <= 6 converges
    # to 1e-15 (terms ~ exp(-36 pi)).
    r = np.arange(-6, 7)
    m2 = (r[:, None, None] ** 2 + r[None, :, None] ** 2 + r[None, None, :] ** 2).astype(float)
    m2[6, 6, 6] = np.inf
    m = np.sqrt(m2)
    z = np.sum(erfc(np.sqrt(np.pi) * m) / m + np.exp(-np.pi * m2) / (np.pi * m2)) - 3.0
    assert abs(z - EPSTEIN_ZETA_CUBIC_HALF) < 1e-13
    # known value of the cubic-lattice constant (Ewald finite-size term): -2.837297479
    assert abs(z + 2.837297479) < 1e-9
    assert abs(self_weight("point") - 2.837297479 / (4 * np.pi)) < 1e-9
    assert abs(self_weight("cell_average") - self_weight("point") - 1 / 24) < 1e-15
    # The corrected punctured rule h^3 sum' f/|x| - Z h^2 f(0) integrates
    # int exp(-|x|^2)/|x| d^3x = 2 pi at fourth order (error ratio 16 on halving h); the cube
    # mean of 1/r (2.3800774, checked by a face-flux integral: div(r_hat) = 2/r) only at second.
    face, _ = integrate.dblquad(lambda v, u: 0.5 / math.sqrt(0.25 + u * u + v * v),
                                -0.5, 0.5, -0.5, 0.5, epsabs=1e-13)
    assert abs(3.0 * face - CUBE_MEAN_INV_R) < 1e-10
    err_z, err_c = [], []
    for h in (0.4, 0.2):
        n = int(round(7 / h))
        x = h * np.arange(-n, n + 1)
        rr = np.sqrt(x[:, None, None] ** 2 + x[None, :, None] ** 2 + x[None, None, :] ** 2)
        rr[n, n, n] = 1.0
        f = np.exp(-rr * rr) / rr
        f[n, n, n] = 0.0
        punctured = h ** 3 * f.sum()
        err_z.append(punctured - EPSTEIN_ZETA_CUBIC_HALF * h * h - 2 * np.pi)
        err_c.append(punctured + CUBE_MEAN_INV_R * h * h - 2 * np.pi)
    assert 14 < err_z[0] / err_z[1] < 18, err_z
    assert 3.5 < err_c[0] / err_c[1] < 4.5, err_c


@pytest.mark.parametrize(("kind", "order"), [("cell_average", 4), ("point", 2)])
def test_fft_convolution_equals_free_space_direct_sum(kind, order):
    # The solver must equal the free-space discrete sum exactly (no periodic images), with
    # v = central-difference curl of psi, including the outermost cells (halo psi).
    grid = Grid((0.1, -0.2, 0.3), 0.1, (8, 9, 10))
    solver = FreeSpaceVelocity(grid, vorticity=kind, difference_order=order)
    rng = np.random.default_rng(1)
    omega = rng.standard_normal((3, *grid.shape))
    k = order // 2
    n = np.array(grid.shape)
    tgt = np.stack(np.meshgrid(*[np.arange(-k, nn + k) for nn in n], indexing="ij"), -1)
    src = np.stack(np.meshgrid(*[np.arange(nn) for nn in n], indexing="ij"), -1).reshape(-1, 3)
    d = np.linalg.norm(tgt.reshape(-1, 1, 3) - src[None], axis=2) * grid.h
    g = np.where(d > 0, grid.h ** 3 / (4 * np.pi * np.where(d > 0, d, 1.0)),
                 self_weight(kind) * grid.h ** 2)
    psi = (g @ omega.reshape(3, -1).T).T.reshape(3, *(n + 2 * k))
    h = grid.h
    stencil = {2: {1: 0.5}, 4: {1: 2 / 3, 2: -1 / 12}}[order]

    def dd(f, a):
        out = 0.0
        for s, c in stencil.items():
            hi = [slice(k, -k)] * 3
            lo = [slice(k, -k)] * 3
            hi[a] = slice(k + s, f.shape[a] - k + s)
            lo[a] = slice(k - s, f.shape[a] - k - s)
            out = out + c * (f[tuple(hi)] - f[tuple(lo)]) / h
        return out

    v_direct = np.stack([dd(psi[2], 1) - dd(psi[1], 2), dd(psi[0], 2) - dd(psi[2], 0),
                         dd(psi[1], 0) - dd(psi[0], 1)])
    psi_fft = solver.streamfunction(omega)
    v_fft = solver.velocity(omega)
    # round-off of a few FFTs of length <= 27: 1e-12 relative is generous
    assert np.abs(psi_fft - psi[:, k:-k, k:-k, k:-k]).max() < 1e-12 * np.abs(psi).max()
    assert np.abs(v_fft - v_direct).max() < 1e-12 * np.abs(v_direct).max()
    out = np.empty_like(v_fft)
    assert solver.velocity(omega, out=out) is out
    assert np.array_equal(out, v_fft)
    if order == 2:
        # central differences commute: the central-difference divergence of a central-difference
        # curl vanishes to round-off in the interior
        div = divergence(v_fft, grid)[1:-1, 1:-1, 1:-1]
        assert np.abs(div).max() < 1e-12 * np.abs(v_fft).max() / h


# float32: the transforms in single precision change v by a relative ~1e-7 (docs/wake_velocity.md),
# so the accuracy and order bounds below, set by the discretisation, hold unchanged. The
# Dirichlet method (Mehrstellen sine-transform solve, boundary values from the coarse solve) is a
# different fourth-order discretisation of the same problem: the same bounds apply to it.
METHODS_UNDER_TEST = [("hockney", "float64"), ("hockney", "float32"), ("dirichlet", "float64"),
                      ("dirichlet", "float32")]


@pytest.mark.parametrize(("method", "precision"), METHODS_UNDER_TEST)
def test_vortex_ring_accuracy_and_convergence(method, precision):
    # The reference quadrature is converged to round-off (192 vs 384 nodes).
    grid = ring_grid(4)
    pts = np.ascontiguousarray(grid.centres().reshape(3, -1).T[::97])
    a = gaussian_ring(pts, R0, SIGMA, GAMMA, 192, True)
    b = gaussian_ring(pts, R0, SIGMA, GAMMA, 384, True)
    assert np.linalg.norm(a - b) < 1e-12 * np.linalg.norm(b)
    # and the separable vorticity matches the filament sum of blobs at the centres
    pv = gaussian_ring(pts, R0, SIGMA, GAMMA, 192, False)
    ps = ring_vorticity(grid, average=False).reshape(3, -1).T[::97]
    assert np.abs(pv - ps).max() < 1e-12 * np.abs(pv).max()

    cells = (4, 6, 8)
    variants = [("cell_average", 4), ("point", 4), ("cell_average", 2)]
    errs = np.array([ring_errors(m, variants, precision=precision, method=method)
                     for m in cells])  # (grid, variant)
    # measured (docs/wake_velocity.md), relative L2 at 4, 6, 8 cells per core radius sigma:
    #   cell_average, 4th-order curl: 4.96e-4, 1.01e-4, 3.24e-5 (dirichlet 5.21e-4, 1.06e-4,
    #   3.40e-5)
    #   point,        4th-order curl: 4.66e-4, 9.54e-5, 3.06e-5 (dirichlet 5.16e-4, 1.05e-4,
    #   3.37e-5)
    #   cell_average, 2nd-order curl: 1.09e-2, 4.90e-3, 2.76e-3
    # The contract (brief) is < 2 % at 8 cells per core radius; the default solver is fourth
    # order, predicting e(8) = e(4)/16 = 3.1e-5, so 5e-5 is the bound for this variant.
    assert np.all(errs[-1] < 0.02)
    assert errs[-1, 0] < 5e-5 and errs[-1, 1] < 5e-5, errs
    # observed orders: quadrature with the zeta self weight and 4th-order differences are both
    # O(h^4); 3.7 allows the pre-asymptotic drift from 4 cells (measured 3.92, 3.96 and 3.91,
    # 3.96). With the 2nd-order curl the differences dominate: order 2 (measured 1.98, 1.99),
    # bound 1.8.
    for col, bound in ((0, 3.7), (1, 3.7), (2, 1.8)):
        p = observed_orders(errs[:, col], cells)
        assert min(p) > bound, (variants[col], errs[:, col], p)


@pytest.mark.parametrize(("method", "precision"), METHODS_UNDER_TEST)
def test_toroidal_blob_analytic_fourth_order(method, precision):
    # psi = curl(phi e_z), phi = exp(-r^2/s^2): psi is Gaussian-compact, so it IS the free-space
    # streamfunction of omega = -lap psi. Closed forms (derived in docs/wake_velocity.md):
    #   omega = (-y, x, 0) phi (20/s^4 - 8 r^2/s^6)
    #   v     = (4xz/s^4, 4yz/s^4, 4/s^2 - 4(x^2+y^2)/s^4) phi
    #   psi   = (-2y/s^2, 2x/s^2, 0) phi
    s = 0.5
    errs = []
    cells = (3, 4.5, 6)
    for m in cells:
        grid = Grid.from_bounds([-5 * s] * 3, [5 * s] * 3, s / m)
        x, y, z = grid.centres()
        r2 = x * x + y * y + z * z
        phi = np.exp(-r2 / s ** 2)
        f = phi * (20 / s ** 4 - 8 * r2 / s ** 6)
        omega = np.stack([-y * f, x * f, 0 * f])
        v_ex = np.stack([4 * x * z / s ** 4 * phi, 4 * y * z / s ** 4 * phi,
                         (4 / s ** 2 - 4 * (x * x + y * y) / s ** 4) * phi])
        psi_ex = np.stack([-2 * y / s ** 2 * phi, 2 * x / s ** 2 * phi, 0 * phi])
        solver = FreeSpaceVelocity(grid, vorticity="point", precision=precision,
                                   method=method)
        v = solver.velocity(omega)
        psi = solver.streamfunction(omega)
        errs.append((np.linalg.norm(v - v_ex) / np.linalg.norm(v_ex),
                     np.linalg.norm(psi - psi_ex) / np.linalg.norm(psi_ex)))
    errs = np.array(errs)
    # measured at s/h = 3, 4.5, 6: v 1.35e-2, 2.96e-3, 9.75e-4 (orders 3.74, 3.86);
    # psi 2.60e-3, 5.10e-4, 1.61e-4 (orders 4.0, 4.0). Fourth order; 3.6 allows the
    # pre-asymptotic drift of v at 3 cells per s (v is a second derivative of a Gaussian).
    for col in range(2):
        p = observed_orders(errs[:, col], cells)
        assert min(p) > 3.6, (col, errs[:, col], p)
    assert errs[-1, 0] < 1.3e-3 and errs[-1, 1] < 2.1e-4, errs


def test_bad_configuration_raises():
    grid = Grid((0.0, 0.0, 0.0), 1.0, (8, 8, 8))
    with pytest.raises(ValueError, match="vorticity"):
        FreeSpaceVelocity(grid, vorticity="nodal")
    with pytest.raises(ValueError, match="difference_order"):
        FreeSpaceVelocity(grid, difference_order=6)
    with pytest.raises(ValueError, match="precision"):
        FreeSpaceVelocity(grid, precision="float16")
    with pytest.raises(ValueError, match="omega shape"):
        FreeSpaceVelocity(grid).velocity(np.zeros((3, 8, 8, 9)))
    with pytest.raises(ValueError, match="method"):
        FreeSpaceVelocity(grid, method="multigrid")
    with pytest.raises(ValueError, match="theta"):
        FreeSpaceVelocity(grid, method="dirichlet", boundary="treecode", boundary_theta=1.0)
    with pytest.raises(ValueError, match="boundary"):
        FreeSpaceVelocity(grid, method="dirichlet", boundary="multipole")


def brute_force_potential(omega, grid, pts):
    """h^3 sum_j omega_j / (4 pi |x - x_j|) by numpy, the quadrature away from cell centres."""
    c = grid.centres().reshape(3, -1).T
    d = np.linalg.norm(pts[:, None, :] - c[None], axis=2)
    return (grid.h ** 3 / (4 * np.pi)) * (1.0 / d) @ omega.reshape(3, -1).T


def test_potential_treecode_matches_brute_force():
    # The Dirichlet solve's boundary values: theta = 0 is the exact sum (round-off), theta > 0
    # truncates each expanded block's Taylor series after the order-th moments, remainder
    # ~theta^(order+1) of its share (0.5^9 = 2e-3). White noise is the hard case (the blocks'
    # shares cancel in the sum): measured max relative 1.1e-4 (points 1.5 cells outside the
    # faces) and 2.7e-6 (far); bound 1e-3. (A smooth field does better: 2.9e-5 on the ring.)
    grid = Grid((0.1, -0.2, 0.3), 0.1, (13, 9, 11))
    rng = np.random.default_rng(3)
    omega = rng.standard_normal((3, *grid.shape))
    lo, hi = grid.lower, grid.upper
    pts = lo + rng.random((80, 3)) * (hi - lo)
    face = rng.integers(0, 3, 80)
    pts[np.arange(80), face] = np.where(rng.random(80) < 0.5, lo[face] - 0.15, hi[face] + 0.15)
    ref = brute_force_potential(omega, grid, pts)
    exact = PotentialTree(grid, theta=0.0)(omega, pts)
    assert np.abs(exact - ref).max() < 1e-12 * np.abs(ref).max()
    for threads in (1, 2):
        tree = PotentialTree(grid, theta=0.5, order=8)(omega, pts, threads)
        assert np.abs(tree - ref).max() < 1e-3 * np.abs(ref).max()
    far = rng.standard_normal((40, 3)) * 5.0
    far = far[~grid.contains(far)]
    tree = PotentialTree(grid, theta=0.5, order=8)(omega, far)
    ref = brute_force_potential(omega, grid, far)
    assert np.abs(tree - ref).max() < 1e-3 * np.abs(ref).max()


@pytest.mark.parametrize(("kind", "order"), [("cell_average", 4), ("point", 2)])
def test_dirichlet_solve_satisfies_mehrstellen_equations(kind, order):
    # Independent of the sine transform: the 19-point Mehrstellen Laplacian of the box psi,
    # evaluated by numpy, equals -(1 + c h^2 lap_7) omega at every interior node (c = 1/12 for
    # point values, 1/24 for cell averages, docs/wake_velocity.md), the boundary layer holds the
    # exact quadrature (theta = 0), and v is the central-difference curl of psi.
    grid = Grid((0.1, -0.2, 0.3), 0.1, (8, 9, 10))
    rng = np.random.default_rng(5)
    omega = rng.standard_normal((3, *grid.shape))
    solver = FreeSpaceVelocity(grid, vorticity=kind, difference_order=order, method="dirichlet",
                               boundary="treecode", boundary_theta=0.0)
    v = solver.velocity(omega)
    box = solver._psi_box.copy()
    hb = solver.box_first
    n = np.array(grid.shape)
    N = np.array(box.shape[1:]) - 2
    # the box reaches at least halo cells beyond the grid, its extra nodes split evenly
    assert np.all(hb >= solver.halo) and np.all(N + 2 - (hb + n) == hb)
    # boundary layer = the quadrature there
    nodes = np.argwhere(np.ones(box.shape[1:], bool))
    on = ((nodes == 0) | (nodes == N + 1)).sum(axis=1)
    bnd = nodes[(on >= 1) & (on <= 2)]
    pts = grid.lower + grid.h * (bnd - hb + 0.5)
    ref = brute_force_potential(omega, grid, pts)
    got = box[:, bnd[:, 0], bnd[:, 1], bnd[:, 2]].T
    assert np.abs(got - ref).max() < 1e-12 * np.abs(ref).max()
    # interior equations
    w = np.zeros_like(box)
    w[:, hb[0]:hb[0] + n[0], hb[1]:hb[1] + n[1], hb[2]:hb[2] + n[2]] = omega
    inner = (slice(None), slice(1, -1), slice(1, -1), slice(1, -1))

    def sh(f, dx, dy, dz):
        return f[:, 1 + dx:f.shape[1] - 1 + dx, 1 + dy:f.shape[2] - 1 + dy,
                 1 + dz:f.shape[3] - 1 + dz]

    faces = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    pm = [(a, b) for a in (-1, 1) for b in (-1, 1)]
    edges = [(a, b, 0) for a, b in pm] + [(a, 0, b) for a, b in pm] + [(0, a, b) for a, b in pm]
    l19 = (2 * sum(sh(box, *o) for o in faces) + sum(sh(box, *o) for o in edges)
           - 24 * box[inner]) / (6 * grid.h ** 2)
    lap7 = sum(sh(w, *o) for o in faces) - 6 * w[inner]
    c = 1 / 12 if kind == "point" else 1 / 24
    rhs = -(w[inner] + c * lap7)
    assert np.abs(l19 - rhs).max() < 1e-11 * np.abs(rhs).max()
    # v = central-difference curl of the box psi; its central divergence vanishes (order 2)
    psi = solver.streamfunction(omega)
    assert np.array_equal(psi, box[:, hb[0]:hb[0] + n[0], hb[1]:hb[1] + n[1], hb[2]:hb[2] + n[2]])
    if order == 2:
        div = divergence(v, grid)[1:-1, 1:-1, 1:-1]
        assert np.abs(div).max() < 1e-12 * np.abs(v).max() / grid.h
    out = np.empty_like(v)
    assert solver.velocity(omega, out=out) is out
    assert np.array_equal(out, v)
    # the Dirichlet solution approximates the same free-space psi as the doubled-box
    # convolution; on white noise they differ at the grid scale, so only a loose check
    hock = FreeSpaceVelocity(grid, vorticity=kind, difference_order=order).streamfunction(omega)
    assert np.linalg.norm(psi - hock) < 0.3 * np.linalg.norm(hock)


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_coarse_boundary_faces_reproduce_a_tricubic_exactly(precision):
    # The boundary values of the Dirichlet solve are the coarse solution interpolated to the
    # fine box nodes by 4-point Lagrange interpolation along each axis: exact for a polynomial
    # of degree 3 in each coarse coordinate. Coarse result index k is coarse cell k - k_lo, and
    # fine box node b of axis a sits at coarse coordinate (b - box_first + 0.5) / 2 - 0.5
    # (CoarseBoundary). An odd grid (padded coarse cells) and unequal axes catch a wrong axis.
    grid = Grid((0.1, -0.2, 0.3), 0.1, (9, 12, 8))
    solver = FreeSpaceVelocity(grid, method="dirichlet", precision=precision)
    cb = solver._coarse
    coarse = [np.arange(cb._ext[a]) - cb.k_lo[a] for a in range(3)]
    fine = [(np.arange(solver._psi_box.shape[a + 1]) - solver.box_first[a] + 0.5) / 2 - 0.5
            for a in range(3)]

    def poly(x, y, z, c):
        return ((1 + c) * x ** 3 - 0.5 * x * y ** 2 + 0.25 * y ** 3 * z - z ** 2 * x
                + 2.0 * x * y * z + 3.0 - c * z ** 3)

    psi = np.stack([poly(*np.meshgrid(*coarse, indexing="ij"), c) for c in range(3)])
    box = np.zeros_like(solver._psi_box)
    cb.interpolate_faces(psi.astype(box.dtype), box)
    expect = np.stack([poly(*np.meshgrid(*fine, indexing="ij"), c) for c in range(3)])
    shell = np.ones(box.shape[1:], bool)
    shell[1:-1, 1:-1, 1:-1] = False
    err = np.abs(box[:, shell] - expect[:, shell]).max() / np.abs(expect[:, shell]).max()
    assert err < (1e-6 if precision == "float32" else 1e-13), err
    assert not np.any(box[:, ~shell])


def test_dirichlet_velocities_of_two_orders_from_one_psi():
    # VorticitySolver.induced_pair: the Dirichlet box of the fourth-order curl holds the
    # second-order curl's halo too, so both come from one psi. Expected: the fourth-order one
    # is velocity() of the same instance bit for bit; the second-order one is the
    # central-difference curl of the same psi, whose central divergence vanishes (the discrete
    # identity div curl = 0 of commuting central differences), and it differs from the
    # fourth-order one by the O(h^2) difference error only (white noise: O(1) at the grid scale,
    # so the smooth ring of the accuracy tests is where the orders are measured).
    grid = Grid((0.1, -0.2, 0.3), 0.1, (8, 9, 10))
    omega = np.random.default_rng(7).standard_normal((3, *grid.shape))
    solver = FreeSpaceVelocity(grid, method="dirichlet", difference_order=4)
    v2, v4 = solver.velocities(omega, (2, 4))
    assert np.array_equal(v4, solver.velocity(omega))
    div = divergence(v2, grid)[1:-1, 1:-1, 1:-1]
    assert np.abs(div).max() < 1e-12 * np.abs(v2).max() / grid.h
    with pytest.raises(ValueError, match="order 2 with method='hockney'"):
        FreeSpaceVelocity(grid, difference_order=4).velocities(omega, (2,))
    with pytest.raises(ValueError, match="<= difference_order=2"):
        FreeSpaceVelocity(grid, method="dirichlet", difference_order=2).velocities(omega, (4,))
