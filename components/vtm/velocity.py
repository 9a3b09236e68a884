"""Free-space velocity of a vorticity field on a uniform grid (component W).

Method (Hockney & Eastwood doubled-domain convolution; details, derivations and measured accuracy
in docs/wake_velocity.md):

- The vector streamfunction with free-space boundary conditions is the convolution
  ``psi(x) = int G(x - y) omega(y) dy`` with ``G(r) = 1 / (4 pi |r|)``, so ``laplacian(psi) =
  -omega`` and psi -> 0 at infinity (no periodic images).
- Quadrature: ``psi_i = h^3 sum_{j != i} G(x_i - x_j) omega_j + w0 h^2 omega_i``. The punctured
  trapezoidal rule for a 1/r singularity in 3-D has the error ``Z(1/2) h^2 f(0) + O(h^4)`` with
  ``Z(1/2) = -2.8372974794806`` the Epstein zeta function of the simple cubic lattice, so the
  self weight ``w0 = -Z(1/2) / (4 pi) = 0.2257849`` makes the quadrature fourth order for point
  values of a smooth omega. For cell averages (the finite-volume state of the VTM), omega_point =
  omega_avg - (h^2/24) lap(omega_avg) + O(h^4) and ``G * lap(f) = -f`` add ``1/24`` to the
  self weight (``w0 = 0.2674516``). (The cell mean of G, ``0.18940 / h``, is only second order.)
- The convolution is a cyclic one on an FFT box of ``L_a >= 2 (n_a + k) - 1`` cells per axis, so
  psi is free of wrap-around on the cells ``-k .. n_a - 1 + k``: the halo the difference stencil
  of half-width k needs at the outermost cells.
- ``v = curl psi`` by central differences, second order (k = 1) or fourth order (k = 2, the
  default). On the FFT box a central difference is the multiplier ``i sin(theta) / h``
  (fourth order: ``i (8 sin(theta) - sin(2 theta)) / (6 h)``), so the curl is taken in Fourier
  space and equals those differences of the halo-extended psi exactly: no one-sided stencils at
  the domain edge, and the matching discrete divergence of v is zero to round-off.
- Zero padding is never materialised: forward transforms run axis by axis on the nonzero part
  (rfft along z of n_x n_y lines, fft along y of n_x lines, fft along x of all lines) and the
  inverse discards rows as soon as an axis is done (pruned FFTs).

``method="dirichlet"`` solves the same problem on the grid itself plus a halo: the 19-point
Mehrstellen Laplacian (fourth order with the right-hand side ``(1 + c h^2 lap) omega``, c = 1/12
for point values, 1/24 for cell averages) is diagonalised exactly by the sine transform DST-I on
a box whose boundary layer holds the free-space psi, taken from the doubled-box solve of the
grid coarsened by 2 and cubic-interpolated (``CoarseBoundary``; or, ``boundary="treecode"``, the
fine quadrature by components.vtm.biot_savart.PotentialTree); the curl is the same central
difference. Three forward and three inverse DST-I of about 1.25 times the grid's cells plus the
coarse solve, against transforms of about 10 times the grid's cells for the doubled box.

Accuracy: fourth order for smooth fields, both methods (measured on a Gaussian-core vortex ring
and an analytic blob, tests/wake/test_velocity.py). Cost per Hockney solve: 3 forward and 3
inverse 3-D real transforms of size ``fft_shape``; working memory ``16 * 3 * L_x L_y (L_z/2+1)``
bytes of complex spectra plus the real kernel spectrum (``8 L_x L_y (L_z/2+1)`` bytes, kept for
the life of the solver).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.fft as sfft

from components.common.threads import kernel_threads
from components.vtm.biot_savart import PotentialTree
from components.vtm.grid import Grid

#: Epstein zeta function of the simple cubic lattice at s = 1/2, Z(1/2) = sum'_m |m|^-1
#: (analytically continued); by the Ewald / theta-function split,
#: Z(1/2) = sum'_m [erfc(sqrt(pi) |m|) / |m| + exp(-pi m^2) / (pi m^2)] - 3.
EPSTEIN_ZETA_CUBIC_HALF = -2.8372974794806196

#: Mean of 1/|r| over the unit cube centred on the origin (the potential at the centre of a
#: uniformly charged cube): 2 (3/2 ln(2 + sqrt 3) - pi/4) = 2.3800774. For reference only: as a
#: self weight it gives a second-order quadrature.
CUBE_MEAN_INV_R = 2.0 * (1.5 * math.log(2.0 + math.sqrt(3.0)) - 0.25 * math.pi)

VORTICITY_KINDS = ("cell_average", "point")
PRECISIONS = ("float64", "float32")
DIFFERENCE_ORDERS = (2, 4)


def self_weight(vorticity: str = "cell_average") -> float:
    """w0 in psi_i = h^3 sum_{j != i} G_ij omega_j + w0 h^2 omega_i (fourth-order quadrature of
    G * omega for point values; for cell averages, also the O(h^2) average-to-point correction)."""
    if vorticity not in VORTICITY_KINDS:
        raise ValueError(f"FreeSpaceVelocity: vorticity={vorticity!r} is not one of "
                         f"{list(VORTICITY_KINDS)}")
    w0 = -EPSTEIN_ZETA_CUBIC_HALF / (4.0 * math.pi)
    return w0 + 1.0 / 24.0 if vorticity == "cell_average" else w0


def fft_shape_for(shape: tuple[int, int, int], halo: int = 2) -> tuple[int, int, int]:
    """FFT box per axis: at least 2 (n + halo) - 1 (free-space convolution valid on the cells
    -halo .. n - 1 + halo), rounded up to a 5-smooth length that pocketfft transforms fast."""
    return tuple(int(sfft.next_fast_len(2 * (int(n) + halo) - 1, real=True)) for n in shape)


def green_kernel_spectrum(h: float, fft_shape: tuple[int, int, int],
                          w0: float, shift=None) -> np.ndarray:
    """Real spectrum (rfftn over fft_shape) of the quadrature weights ``h^3 G`` (self weight
    ``w0 h^2``) at the cyclic offsets.

    Offsets are taken symmetric (index m > L/2 means m - L) so that the kernel is even in every
    axis and its transform is real; only offsets within n - 1 + halo of zero reach the cells
    where psi is used, and fft_shape keeps those free of wrap-around. h: the grid spacing.
    shift (3 ints): the kernel rolled by shift (output index i is then cell i - shift), whose
    spectrum is complex and returned as such.
    """
    axes = []
    for L in fft_shape:
        m = np.arange(L, dtype=np.float64)
        m[m > L // 2] -= L
        axes.append(m)
    mx, my, mz = np.meshgrid(*axes, indexing="ij", sparse=True)
    dist = np.sqrt(mx * mx + my * my + mz * mz)
    dist[0, 0, 0] = 1.0
    kernel = (h * h / (4.0 * np.pi)) / dist
    kernel[0, 0, 0] = h * h * w0
    if shift is not None:
        return sfft.rfftn(np.roll(kernel, tuple(int(k) for k in shift), axis=(0, 1, 2)),
                          workers=2)
    spec = sfft.rfftn(kernel, workers=2)
    # The kernel is real and even, so its transform is real up to round-off.
    return np.ascontiguousarray(spec.real)


def central_difference_symbols(grid: Grid, fft_shape, order: int = 4) -> tuple[np.ndarray, ...]:
    """Per axis, the eigenvalue (divided by i) of the cyclic central difference at theta =
    2 pi m / L: second order (f[i+1] - f[i-1]) / (2h) -> sin(theta) / h; fourth order
    (-f[i+2] + 8 f[i+1] - 8 f[i-1] + f[i-2]) / (12 h) -> (8 sin(theta) - sin(2 theta)) / (6 h).
    The last axis is the rfft half spectrum."""
    out = []
    for a, L in enumerate(fft_shape):
        theta = 2.0 * np.pi * np.arange(L // 2 + 1 if a == 2 else L, dtype=np.float64) / L
        if order == 2:
            out.append(np.sin(theta) / grid.h)
        else:
            out.append((8.0 * np.sin(theta) - np.sin(2.0 * theta)) / (6.0 * grid.h))
    return tuple(out)


@numba.njit(cache=True, inline="always")
def _curl_of_green_plane(spec, ghat, sx, sy, sz, i):
    """Plane i of _curl_of_green_inplace."""
    ly, mz = ghat.shape[1], ghat.shape[2]
    a = sx[i]
    for j in range(ly):
        b = sy[j]
        for k in range(mz):
            c = sz[k]
            g = ghat[i, j, k]
            px = g * spec[0, i, j, k]
            py = g * spec[1, i, j, k]
            pz = g * spec[2, i, j, k]
            # i * (s x psi_hat): multiplying by i is (re, im) -> (-im, re)
            cx = b * pz - c * py
            cy = c * px - a * pz
            cz = a * py - b * px
            spec[0, i, j, k] = complex(-cx.imag, cx.real)
            spec[1, i, j, k] = complex(-cy.imag, cy.real)
            spec[2, i, j, k] = complex(-cz.imag, cz.real)


@numba.njit(cache=True, parallel=True)
def _curl_of_green_inplace(spec, ghat, sx, sy, sz):
    """spec (3, Lx, Ly, Mz) holds omega_hat; overwrite it with v_hat = i s x (ghat omega_hat)."""
    for i in numba.prange(ghat.shape[0]):
        _curl_of_green_plane(spec, ghat, sx, sy, sz, i)


@numba.njit(cache=True)
def _curl_of_green_inplace_serial(spec, ghat, sx, sy, sz):
    """_curl_of_green_inplace on one thread."""
    for i in range(ghat.shape[0]):
        _curl_of_green_plane(spec, ghat, sx, sy, sz, i)


@numba.njit(cache=True, inline="always")
def _scale_plane(spec, ghat, i):
    ly, mz = ghat.shape[1], ghat.shape[2]
    for c in range(spec.shape[0]):
        for j in range(ly):
            for k in range(mz):
                spec[c, i, j, k] *= ghat[i, j, k]


@numba.njit(cache=True, parallel=True)
def _scale_inplace(spec, ghat):
    for i in numba.prange(ghat.shape[0]):
        _scale_plane(spec, ghat, i)


@numba.njit(cache=True)
def _scale_inplace_serial(spec, ghat):
    for i in range(ghat.shape[0]):
        _scale_plane(spec, ghat, i)


# -- the Dirichlet method: a sine-transform solve on the grid plus a halo -----------------------

METHODS = ("hockney", "dirichlet")


def dirichlet_box(shape: tuple[int, int, int], halo: int = 2):
    """Interior nodes N per axis of the Dirichlet box and the box node of grid cell 0 per axis.

    N >= n + 2 halo - 2 (the box's boundary layer then lies at least halo cells outside the
    grid), rounded up in steps of 2 so that the extra nodes split evenly between the two sides
    (the box is symmetric about the grid's centre, so mirror-image fields give mirror-image
    solutions) until the DST-I's transform of length 2 (N + 1) is 11-smooth (pocketfft computes
    a DST-I of N points by it and has radix 2, 3, 5, 7, 11 passes)."""
    box, first = [], []
    for n in shape:
        m = int(n) + 2 * halo - 2
        while sfft.next_fast_len(2 * (m + 1)) != 2 * (m + 1):
            m += 2
        box.append(m)
        first.append(halo + (m - (int(n) + 2 * halo - 2)) // 2)
    return tuple(box), np.array(first, dtype=np.int64)


def mehrstellen_inverse_symbol(box: tuple[int, int, int]) -> np.ndarray:
    """1 / Lambda, Lambda = h^2 x the eigenvalue of the 19-point Mehrstellen Laplacian
    ``sum_a d_a + (h^2/6) sum_{a<b} d_a d_b`` (d_a the 3-point second difference) in the DST-I
    basis of a box of N interior nodes a side: with lambda_a = 2 cos(pi m / (N + 1)) - 2,
    Lambda = sum lambda_a + (1/6) sum_{a<b} lambda_a lambda_b (negative definite)."""
    lam = [2.0 * np.cos(np.pi * np.arange(1, n + 1) / (n + 1)) - 2.0 for n in box]
    lx, ly, lz = np.meshgrid(*lam, indexing="ij", sparse=True)
    big = lx + ly + lz + (lx * ly + ly * lz + lz * lx) / 6.0
    return 1.0 / big


def box_boundary_nodes(box: tuple[int, int, int]) -> np.ndarray:
    """Indices (m, 3) of the boundary layer of the box of N interior nodes a side (node 0 and
    N + 1 along some axis), without the 8 corners, which no 19-point stencil reaches."""
    full = tuple(n + 2 for n in box)
    idx = np.stack(np.meshgrid(*[np.arange(f) for f in full], indexing="ij"), -1).reshape(-1, 3)
    on = (idx == 0) | (idx == np.array(full) - 1)
    count = on.sum(axis=1)
    return np.ascontiguousarray(idx[(count >= 1) & (count <= 2)])


BOUNDARIES = ("coarse", "treecode")


def lagrange_weights(u: float, points: int = 4) -> tuple[int, np.ndarray]:
    """First node and weights of the Lagrange interpolation through the `points` integer nodes
    around u (first = floor(u) - points/2 + 1): error O(H^points) for a smooth function."""
    first = int(math.floor(u)) - points // 2 + 1
    t = u - first
    w = np.ones(points)
    for j in range(points):
        for m in range(points):
            if m != j:
                w[j] *= (t - m) / (j - m)
    return first, w


@numba.njit(cache=True)
def _block_mean(omega, out):
    """out (3, mx, my, mz) = the mean over each 2 x 2 x 2 block of omega's cells, cells beyond
    omega's edge counted as zero."""
    nx, ny, nz = omega.shape[1], omega.shape[2], omega.shape[3]
    for c in range(3):
        for i in range(out.shape[1]):
            for j in range(out.shape[2]):
                for k in range(out.shape[3]):
                    acc = 0.0
                    for a in range(2 * i, min(2 * i + 2, nx)):
                        for b in range(2 * j, min(2 * j + 2, ny)):
                            for d in range(2 * k, min(2 * k + 2, nz)):
                                acc += omega[c, a, b, d]
                    out[c, i, j, k] = 0.125 * acc


class CoarseBoundary:
    """psi on the Dirichlet box's boundary layer from a free-space solve on the grid coarsened
    by 2 (the same doubled-box quadrature at spacing H = 2h, on an eighth of the cells),
    interpolated to the fine boundary nodes by tensor cubic Lagrange interpolation (O(H^4),
    the solve's order).

    The coarse vorticity is the mean of each 2 x 2 x 2 block of fine cells (the grid padded by
    zero cells to even counts): the coarse cell average when omega holds cell averages; for
    point values the mean is omega + (h^2/8) lap omega, and adding (1/96) x the coarse 7-point
    second difference (h^2/24 lap) makes it the coarse cell average to O(h^4). The coarse solve
    uses the cell-average self weight and is free of wrap-around on the coarse halo the
    interpolation stencils reach.
    """

    POINTS = 4

    def __init__(self, grid: Grid, box: tuple[int, int, int], first: np.ndarray, vorticity: str,
                 real):
        self.n = np.array(grid.shape)
        self.nc = -(-self.n // 2)
        self.vorticity, self.real = vorticity, np.dtype(real)
        p = self.POINTS
        # per axis and fine box node: the first of its p coarse nodes (in the coarse result,
        # which starts k_lo cells before the grid) and their weights, (box + 2,), (box + 2, p)
        self.k_lo, self.k_hi, self.firsts, self.weights = [], [], [], []
        for a in range(3):
            # fine box node b is fine cell b - first, at coarse coordinate (g + 0.5) / 2 - 0.5
            u = [(b - first[a] + 0.5) / 2.0 - 0.5 for b in range(box[a] + 2)]
            stencils = [lagrange_weights(x, p) for x in u]
            firsts = np.array([f for f, _ in stencils], dtype=np.int64)
            self.k_lo.append(max(0, -int(firsts.min())))
            self.k_hi.append(max(0, int(firsts.max()) + p - 1 - (int(self.nc[a]) - 1)))
            self.firsts.append(firsts + self.k_lo[a])
            self.weights.append(np.array([w for _, w in stencils]).astype(self.real))
        self.fft_shape = tuple(int(sfft.next_fast_len(
            2 * (int(self.nc[a]) + max(self.k_lo[a], self.k_hi[a])) - 1, real=True))
            for a in range(3))
        # the kernel rolled by k_lo: the coarse cells -k_lo .. nc - 1 + k_hi are the leading
        # indices of the cyclic result, so the inverse transforms are pruned by slicing
        self._ghat = green_kernel_spectrum(2.0 * grid.h, self.fft_shape,
                                           self_weight("cell_average"), shift=self.k_lo).astype(
            np.complex64 if self.real == np.float32 else np.complex128)
        self._ext = [int(self.nc[a]) + self.k_lo[a] + self.k_hi[a] for a in range(3)]
        self._coarse = np.empty((3, *self.nc), dtype=self.real)

    def coarse_vorticity(self, omega: np.ndarray) -> np.ndarray:
        c = self._coarse
        _block_mean(omega, c)
        if self.vorticity == "point":
            pad = np.pad(c, ((0, 0), (1, 1), (1, 1), (1, 1)))
            lap = (pad[:, 2:, 1:-1, 1:-1] + pad[:, :-2, 1:-1, 1:-1] + pad[:, 1:-1, 2:, 1:-1]
                   + pad[:, 1:-1, :-2, 1:-1] + pad[:, 1:-1, 1:-1, 2:] + pad[:, 1:-1, 1:-1, :-2]
                   - 6.0 * c)
            c = c + lap / 96.0
        return np.ascontiguousarray(c, dtype=self.real)

    def fill(self, omega: np.ndarray, psi_box: np.ndarray, w: int) -> None:
        """Write psi on the six boundary planes of psi_box (3, Nx+2, Ny+2, Nz+2)."""
        lx, ly, lz = self.fft_shape
        spec = sfft.rfft(self.coarse_vorticity(omega), n=lz, axis=3, workers=w)
        spec = sfft.fft(spec, n=ly, axis=2, workers=w, overwrite_x=True)
        spec = sfft.fft(spec, n=lx, axis=1, workers=w, overwrite_x=True)
        spec *= self._ghat
        ex, ey, ez = self._ext
        spec = sfft.ifft(spec, axis=1, workers=w, overwrite_x=True)[:, :ex]
        spec = sfft.ifft(spec, axis=2, workers=w, overwrite_x=True)[:, :, :ey]
        psi = sfft.irfft(spec, n=lz, axis=3, workers=w)[..., :ez]
        self.interpolate_faces(psi, psi_box)

    def interpolate_faces(self, psi: np.ndarray, psi_box: np.ndarray) -> None:
        """Write on the six boundary planes of psi_box the tensor cubic interpolation of the
        coarse solution psi (3, ex, ey, ez: coarse cells -k_lo .. nc - 1 + k_hi of each axis)."""
        # the tensor interpolation of the six faces, separably in a numba kernel: as products of
        # interpolation matrices OpenBLAS split these small products over a thread pool of its
        # own, outside the thread policy, whose threads spun while they waited
        # (docs/performance.md)
        f, w = self.firsts, self.weights
        for a in range(3):
            b, c = (d for d in range(3) if d != a)
            src = np.moveaxis(psi, a + 1, 1)
            dst = np.moveaxis(psi_box, a + 1, 1)
            for row in (0, f[a].size - 1):
                _interpolate_face(src, int(f[a][row]), w[a][row], f[b], w[b], f[c], w[c],
                                  dst[:, row])


@numba.njit(cache=True)
def _interpolate_face(psi, first_a, w_a, first_b, w_b, first_c, w_c, out):
    """out[:, i, j] = sum_pqr w_a[p] w_b[i, q] w_c[j, r] psi[:, first_a + p, first_b[i] + q,
    first_c[j] + r]: one face of the box from psi (3, na, nb, nc; the face's normal axis first),
    contracted one axis at a time."""
    p = w_a.size
    nb, nc = psi.shape[2], psi.shape[3]
    mb, mc = first_b.size, first_c.size
    line = np.empty((nb, nc))
    half = np.empty((mb, nc))
    for comp in range(3):
        for jb in range(nb):
            for jc in range(nc):
                acc = 0.0
                for q in range(p):
                    acc += w_a[q] * psi[comp, first_a + q, jb, jc]
                line[jb, jc] = acc
        for ib in range(mb):
            for jc in range(nc):
                acc = 0.0
                for q in range(p):
                    acc += w_b[ib, q] * line[first_b[ib] + q, jc]
                half[ib, jc] = acc
        for ib in range(mb):
            for ic in range(mc):
                acc = 0.0
                for q in range(p):
                    acc += w_c[ic, q] * half[ib, first_c[ic] + q]
                out[comp, ib, ic] = acc


@numba.njit(cache=True)
def _scatter_boundary(psi_box, nodes, values):
    for m in range(nodes.shape[0]):
        i, j, k = nodes[m, 0], nodes[m, 1], nodes[m, 2]
        for c in range(3):
            psi_box[c, i, j, k] = values[m, c]


@numba.njit(cache=True, inline="always")
def _rhs_plane(omega, psi_box, first, c_rhs, h2, rhs, ib):
    """Box interior node plane ib (1 .. Nx) of _mehrstellen_rhs."""
    nx, ny, nz = omega.shape[1], omega.shape[2], omega.shape[3]
    Nx, Ny, Nz = rhs.shape[1], rhs.shape[2], rhs.shape[3]
    i = ib - first[0]
    for jb in range(1, Ny + 1):
        j = jb - first[1]
        for kb in range(1, Nz + 1):
            k = kb - first[2]
            edge = ib == 1 or ib == Nx or jb == 1 or jb == Ny or kb == 1 or kb == Nz
            for c in range(3):
                acc = 0.0
                if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz:
                    w = omega[c, i, j, k]
                    lap = -6.0 * w
                    if i > 0:
                        lap += omega[c, i - 1, j, k]
                    if i < nx - 1:
                        lap += omega[c, i + 1, j, k]
                    if j > 0:
                        lap += omega[c, i, j - 1, k]
                    if j < ny - 1:
                        lap += omega[c, i, j + 1, k]
                    if k > 0:
                        lap += omega[c, i, j, k - 1]
                    if k < nz - 1:
                        lap += omega[c, i, j, k + 1]
                    acc = -h2 * (w + c_rhs * lap)
                else:
                    # outside the grid omega = 0; only the neighbours inside it contribute
                    lap = 0.0
                    for d in (-1, 1):
                        if 0 <= i + d < nx and 0 <= j < ny and 0 <= k < nz:
                            lap += omega[c, i + d, j, k]
                        if 0 <= i < nx and 0 <= j + d < ny and 0 <= k < nz:
                            lap += omega[c, i, j + d, k]
                        if 0 <= i < nx and 0 <= j < ny and 0 <= k + d < nz:
                            lap += omega[c, i, j, k + d]
                    acc = -h2 * c_rhs * lap
                if edge:
                    # the known boundary values moved to the right-hand side: minus the
                    # stencil (2 x faces + edges) / 6 over the neighbours on the boundary layer
                    bsum = 0.0
                    for d in (-1, 1):
                        for a in range(3):
                            p = ib + (d if a == 0 else 0)
                            q = jb + (d if a == 1 else 0)
                            r = kb + (d if a == 2 else 0)
                            if p == 0 or p == Nx + 1 or q == 0 or q == Ny + 1 or r == 0 \
                                    or r == Nz + 1:
                                bsum += 2.0 * psi_box[c, p, q, r]
                        for e in (-1, 1):
                            for a in range(3):
                                # the edge neighbours: offsets (0, d, e), (d, 0, e), (d, e, 0)
                                p = ib + (0 if a == 0 else d)
                                q = jb + (d if a == 0 else (0 if a == 1 else e))
                                r = kb + (0 if a == 2 else e)
                                if p == 0 or p == Nx + 1 or q == 0 or q == Ny + 1 or r == 0 \
                                        or r == Nz + 1:
                                    bsum += psi_box[c, p, q, r]
                    acc -= bsum / 6.0
                rhs[c, ib - 1, jb - 1, kb - 1] = acc


@numba.njit(cache=True, parallel=True)
def _mehrstellen_rhs(omega, psi_box, first, c_rhs, h2, rhs):
    """rhs (3, Nx, Ny, Nz) = -h^2 (1 + c_rhs h^2 lap_7) omega - (the boundary layer's part of
    h^2 L_19 psi), omega zero outside the grid (grid cell i at box node i + first)."""
    for ib in numba.prange(1, rhs.shape[1] + 1):
        _rhs_plane(omega, psi_box, first, c_rhs, h2, rhs, ib)


@numba.njit(cache=True)
def _mehrstellen_rhs_serial(omega, psi_box, first, c_rhs, h2, rhs):
    for ib in range(1, rhs.shape[1] + 1):
        _rhs_plane(omega, psi_box, first, c_rhs, h2, rhs, ib)


@numba.njit(cache=True, inline="always")
def _curl_plane(psi, first, order, inv_h, v, i):
    ny, nz = v.shape[2], v.shape[3]
    ib = i + first[0]
    for j in range(ny):
        jb = j + first[1]
        for k in range(nz):
            kb = k + first[2]
            if order == 4:
                c1, c2 = 8.0 / 12.0, 1.0 / 12.0
                dyz = (c1 * (psi[2, ib, jb + 1, kb] - psi[2, ib, jb - 1, kb])
                       - c2 * (psi[2, ib, jb + 2, kb] - psi[2, ib, jb - 2, kb]))
                dzy = (c1 * (psi[1, ib, jb, kb + 1] - psi[1, ib, jb, kb - 1])
                       - c2 * (psi[1, ib, jb, kb + 2] - psi[1, ib, jb, kb - 2]))
                dzx = (c1 * (psi[0, ib, jb, kb + 1] - psi[0, ib, jb, kb - 1])
                       - c2 * (psi[0, ib, jb, kb + 2] - psi[0, ib, jb, kb - 2]))
                dxz = (c1 * (psi[2, ib + 1, jb, kb] - psi[2, ib - 1, jb, kb])
                       - c2 * (psi[2, ib + 2, jb, kb] - psi[2, ib - 2, jb, kb]))
                dxy = (c1 * (psi[1, ib + 1, jb, kb] - psi[1, ib - 1, jb, kb])
                       - c2 * (psi[1, ib + 2, jb, kb] - psi[1, ib - 2, jb, kb]))
                dyx = (c1 * (psi[0, ib, jb + 1, kb] - psi[0, ib, jb - 1, kb])
                       - c2 * (psi[0, ib, jb + 2, kb] - psi[0, ib, jb - 2, kb]))
            else:
                dyz = 0.5 * (psi[2, ib, jb + 1, kb] - psi[2, ib, jb - 1, kb])
                dzy = 0.5 * (psi[1, ib, jb, kb + 1] - psi[1, ib, jb, kb - 1])
                dzx = 0.5 * (psi[0, ib, jb, kb + 1] - psi[0, ib, jb, kb - 1])
                dxz = 0.5 * (psi[2, ib + 1, jb, kb] - psi[2, ib - 1, jb, kb])
                dxy = 0.5 * (psi[1, ib + 1, jb, kb] - psi[1, ib - 1, jb, kb])
                dyx = 0.5 * (psi[0, ib, jb + 1, kb] - psi[0, ib, jb - 1, kb])
            v[0, i, j, k] = (dyz - dzy) * inv_h
            v[1, i, j, k] = (dzx - dxz) * inv_h
            v[2, i, j, k] = (dxy - dyx) * inv_h


@numba.njit(cache=True, parallel=True)
def _curl_box(psi, first, order, inv_h, v):
    """v = central-difference curl of the box psi at the grid's cells (grid cell i at box node
    i + first)."""
    for i in numba.prange(v.shape[1]):
        _curl_plane(psi, first, order, inv_h, v, i)


@numba.njit(cache=True)
def _curl_box_serial(psi, first, order, inv_h, v):
    for i in range(v.shape[1]):
        _curl_plane(psi, first, order, inv_h, v, i)


class FreeSpaceVelocity:
    """Velocity at cell centres induced by a vorticity field, free-space boundaries.

    ``FreeSpaceVelocity(grid).velocity(omega)`` with omega of shape (3, nx, ny, nz) returns v of the
    same shape (point values at the cell centres): ``v = curl psi``, ``laplacian(psi) = -omega``,
    psi -> 0 at infinity.

    vorticity: "cell_average" (default; the finite-volume state of W and V) or "point" (omega
    sampled at the cell centres); selects the quadrature's self weight (``self_weight``).
    difference_order: 4 (default) or 2, the central difference of the curl. With 4 the solve is
    fourth order for smooth fields, with 2 second order; both cost the same to within the FFT
    box rounding.

    method: "hockney" (default; the doubled-box convolution) or "dirichlet" (the sine-transform
    solve on the grid plus a halo, module docstring); boundary: the Dirichlet boundary values,
    "coarse" (default; the coarse doubled-box solve, interpolated) or "treecode" (the fine
    quadrature by PotentialTree with boundary_theta and boundary_order: exact at theta = 0,
    the whole solve some 70 times slower than with "coarse" on W's grid).

    precision: "float64" (default) or "float32": the transforms and the kernel spectrum in
    single precision (complex64), about half the time of the solve; the result changes by a
    relative ~1e-7 (docs/wake_velocity.md), far below the discretisation error, and is returned
    as float64 like the double-precision solve.
    workers: threads of the FFTs and the spectral kernels; None (default) asks
    components.common.threads.kernel_threads() at every call (threads for a lone case on the
    main thread, one in a sweep worker or off the main thread).

    The kernel spectrum is computed once (in the constructor). The instance keeps a buffer for
    the input cast to its precision between calls: use one instance per thread.
    """

    def __init__(self, grid: Grid, workers: int | None = None, vorticity: str = "cell_average",
                 difference_order: int = 4, precision: str = "float64", method: str = "hockney",
                 boundary: str = "coarse", boundary_theta: float = 0.5,
                 boundary_order: int = 8):
        if not isinstance(grid, Grid):
            raise ValueError(f"FreeSpaceVelocity: grid must be a Grid, got {type(grid).__name__}")
        if workers is not None and int(workers) < 1:
            raise ValueError(f"FreeSpaceVelocity: workers={workers!r} must be >= 1 or None")
        if difference_order not in DIFFERENCE_ORDERS:
            raise ValueError(f"FreeSpaceVelocity: difference_order={difference_order!r} is not "
                             f"one of {list(DIFFERENCE_ORDERS)}")
        if precision not in PRECISIONS:
            raise ValueError(f"FreeSpaceVelocity: precision={precision!r} is not one of "
                             f"{list(PRECISIONS)}")
        if method not in METHODS:
            raise ValueError(f"FreeSpaceVelocity: method={method!r} is not one of "
                             f"{list(METHODS)}")
        if boundary not in BOUNDARIES:
            raise ValueError(f"FreeSpaceVelocity: boundary={boundary!r} is not one of "
                             f"{list(BOUNDARIES)}")
        self.grid = grid
        self.method = method
        self.boundary = boundary
        self.workers = None if workers is None else int(workers)
        self.vorticity = vorticity
        self.difference_order = int(difference_order)
        self.precision = precision
        self._real = np.dtype(precision)
        self.w0 = self_weight(vorticity)
        self.halo = self.difference_order // 2
        self._input = np.empty((3, *grid.shape), dtype=self._real)
        if method == "dirichlet":
            self._init_dirichlet(boundary_theta, boundary_order)
            return
        self.fft_shape = fft_shape_for(grid.shape, self.halo)
        self._ghat = green_kernel_spectrum(grid.h, self.fft_shape, self.w0).astype(self._real)
        self._sx, self._sy, self._sz = (s.astype(self._real) for s in central_difference_symbols(
            grid, self.fft_shape, self.difference_order))

    def _init_dirichlet(self, theta: float, order: int) -> None:
        g = self.grid
        self.box_shape, self.box_first = dirichlet_box(g.shape, self.halo)
        self.fft_shape = self.box_shape
        self._inv_lambda = mehrstellen_inverse_symbol(self.box_shape).astype(self._real)
        self._nodes = box_boundary_nodes(self.box_shape)
        self._points = np.ascontiguousarray(
            np.asarray(g.origin) + g.h * (self._nodes - self.box_first + 0.5))
        self._tree = PotentialTree(g, theta=theta, order=order)
        self._coarse = (CoarseBoundary(g, self.box_shape, self.box_first, self.vorticity,
                                       self._real)
                        if self.boundary == "coarse" else None)
        self._psi_box = np.zeros((3, *(n + 2 for n in self.box_shape)), dtype=self._real)
        self._rhs = np.empty((3, *self.box_shape), dtype=self._real)
        # (1 + c h^2 lap) omega: c = 1/12 for point values (Mehrstellen); cell averages are
        # point values + (h^2/24) lap, which takes 1/24 off
        self._c_rhs = 1.0 / 12.0 if self.vorticity == "point" else 1.0 / 24.0

    def _dirichlet_psi(self, omega: np.ndarray, omega64: np.ndarray, w: int) -> np.ndarray:
        """Fill the box psi: boundary layer from the quadrature (treecode), interior from the
        Mehrstellen sine-transform solve; returns the box array (3, Nx+2, Ny+2, Nz+2)."""
        if self._coarse is not None:
            self._coarse.fill(omega, self._psi_box, w)
        else:
            vals = self._tree(np.ascontiguousarray(omega64, dtype=np.float64), self._points, w)
            _scatter_boundary(self._psi_box, self._nodes, vals)
        rhs_kernel = _mehrstellen_rhs if w > 1 else _mehrstellen_rhs_serial
        rhs_kernel(omega, self._psi_box, self.box_first, self._c_rhs, self.grid.h ** 2,
                   self._rhs)
        spec = sfft.dstn(self._rhs, type=1, axes=(1, 2, 3), workers=w, overwrite_x=True)
        spec *= self._inv_lambda
        psi = sfft.idstn(spec, type=1, axes=(1, 2, 3), workers=w, overwrite_x=True)
        self._psi_box[:, 1:-1, 1:-1, 1:-1] = psi
        return self._psi_box

    def _out(self, out: np.ndarray | None) -> np.ndarray:
        shape = (3, *self.grid.shape)
        if out is None:
            return np.empty(shape)
        if out.shape != shape or out.dtype != np.float64:
            raise ValueError(f"FreeSpaceVelocity: out has shape {out.shape} and dtype {out.dtype},"
                             f" needs {shape} float64")
        return out

    @property
    def spectrum_bytes(self) -> int:
        """Bytes of the complex working spectra of one solve (3 components)."""
        lx, ly, mz = self._ghat.shape
        return 3 * lx * ly * mz * 2 * self._real.itemsize

    @property
    def kernel_bytes(self) -> int:
        return self._ghat.nbytes

    # -- transforms ------------------------------------------------------------------------------
    def _threads(self) -> int:
        return kernel_threads() if self.workers is None else self.workers

    def _check(self, omega: np.ndarray, routine: str) -> np.ndarray:
        omega = np.asarray(omega)
        if omega.shape != (3, *self.grid.shape):
            raise ValueError(f"FreeSpaceVelocity.{routine}: omega shape {omega.shape} must be "
                             f"(3, {', '.join(map(str, self.grid.shape))})")
        if omega.dtype == self._real:
            return omega
        np.copyto(self._input, omega, casting="unsafe")
        return self._input

    def _forward(self, omega: np.ndarray, w: int) -> np.ndarray:
        lx, ly, lz = self.fft_shape
        spec = sfft.rfft(omega, n=lz, axis=3, workers=w)
        spec = sfft.fft(spec, n=ly, axis=2, workers=w, overwrite_x=True)
        spec = sfft.fft(spec, n=lx, axis=1, workers=w, overwrite_x=True)
        return spec

    def _inverse(self, spec: np.ndarray, out: np.ndarray | None, w: int) -> np.ndarray:
        nx, ny, nz = self.grid.shape
        lz = self.fft_shape[2]
        spec = sfft.ifft(spec, axis=1, workers=w, overwrite_x=True)[:, :nx]
        spec = sfft.ifft(spec, axis=2, workers=w, overwrite_x=True)[:, :, :ny]
        real = sfft.irfft(spec, n=lz, axis=3, workers=w)[..., :nz]
        if out is None:
            return np.ascontiguousarray(real, dtype=np.float64)
        if out.shape != (3, nx, ny, nz) or out.dtype != np.float64:
            raise ValueError(f"FreeSpaceVelocity: out has shape {out.shape} and dtype {out.dtype},"
                             f" needs (3, {nx}, {ny}, {nz}) float64")
        out[...] = real
        return out

    # -- public API ------------------------------------------------------------------------------
    def velocity(self, omega: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """v = curl psi at cell centres, shape (3, nx, ny, nz), float64 (written into out if
        given)."""
        raw = omega
        omega = self._check(omega, "velocity")
        w = self._threads()
        if self.method == "dirichlet":
            psi = self._dirichlet_psi(omega, raw, w)
            return self._curl(psi, self.difference_order, self._out(out), w)
        spec = self._forward(omega, w)
        curl = _curl_of_green_inplace if w > 1 else _curl_of_green_inplace_serial
        curl(spec, self._ghat, self._sx, self._sy, self._sz)
        return self._inverse(spec, out, w)

    def velocities(self, omega: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        """v = curl psi by central differences of each of the orders (each <= the instance's
        difference_order), from one solve for psi: the Dirichlet method's psi on the box holds
        the halo every order needs, so a second curl costs a difference pass, not a solve.
        With the Hockney method each order other than the instance's is refused (its curl is
        a spectral multiplier fixed at construction)."""
        for k in orders:
            if k not in DIFFERENCE_ORDERS or k > self.difference_order:
                raise ValueError(f"FreeSpaceVelocity.velocities: order {k!r} must be one of "
                                 f"{list(DIFFERENCE_ORDERS)} and <= difference_order="
                                 f"{self.difference_order}")
            if self.method != "dirichlet" and k != self.difference_order:
                raise ValueError(f"FreeSpaceVelocity.velocities: order {k} with method="
                                 f"{self.method!r}: only the instance's difference_order="
                                 f"{self.difference_order}")
        if self.method != "dirichlet":
            v = self.velocity(omega)  # every order is the instance's (checked above)
            return [v] + [v.copy() for _ in orders[1:]] if orders else []
        raw = omega
        omega = self._check(omega, "velocities")
        w = self._threads()
        psi = self._dirichlet_psi(omega, raw, w)
        return [self._curl(psi, k, self._out(None), w) for k in orders]

    def _curl(self, psi: np.ndarray, order: int, v: np.ndarray, w: int) -> np.ndarray:
        """v = the central-difference curl of the box psi of the given order, into v (float64);
        in float32 through the (no longer needed) input buffer, then widened."""
        target = v if self._real == np.float64 else self._input
        (_curl_box if w > 1 else _curl_box_serial)(psi, self.box_first, order,
                                                   1.0 / self.grid.h, target)
        if target is not v:
            v[...] = target
        return v

    def streamfunction(self, omega: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Free-space vector streamfunction psi = G * omega at cell centres (3, nx, ny, nz)."""
        raw = omega
        omega = self._check(omega, "streamfunction")
        w = self._threads()
        if self.method == "dirichlet":
            psi = self._dirichlet_psi(omega, raw, w)
            (fx, fy, fz), (nx, ny, nz) = self.box_first, self.grid.shape
            v = self._out(out)
            v[...] = psi[:, fx:fx + nx, fy:fy + ny, fz:fz + nz]
            return v
        spec = self._forward(omega, w)
        (_scale_inplace if w > 1 else _scale_inplace_serial)(spec, self._ghat)
        return self._inverse(spec, out, w)
