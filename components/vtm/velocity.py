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

Accuracy: fourth order for smooth fields (measured on a Gaussian-core vortex ring and an analytic
blob, tests/wake/test_velocity.py). Cost per solve: 3 forward and 3 inverse 3-D real transforms
of size ``fft_shape``; working memory ``16 * 3 * L_x L_y (L_z/2+1)`` bytes of complex spectra plus
the real kernel spectrum (``8 L_x L_y (L_z/2+1)`` bytes, kept for the life of the solver).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.fft as sfft

from components.common.threads import kernel_threads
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


def green_kernel_spectrum(grid: Grid, fft_shape: tuple[int, int, int],
                          w0: float) -> np.ndarray:
    """Real spectrum (rfftn over fft_shape) of the quadrature weights ``h^3 G`` (self weight
    ``w0 h^2``) at the cyclic offsets.

    Offsets are taken symmetric (index m > L/2 means m - L) so that the kernel is even in every
    axis and its transform is real; only offsets within n - 1 + halo of zero reach the cells
    where psi is used, and fft_shape keeps those free of wrap-around.
    """
    h = grid.h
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
                 difference_order: int = 4, precision: str = "float64"):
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
        self.grid = grid
        self.workers = None if workers is None else int(workers)
        self.vorticity = vorticity
        self.difference_order = int(difference_order)
        self.precision = precision
        self._real = np.dtype(precision)
        self.w0 = self_weight(vorticity)
        self.halo = self.difference_order // 2
        self.fft_shape = fft_shape_for(grid.shape, self.halo)
        self._ghat = green_kernel_spectrum(grid, self.fft_shape, self.w0).astype(self._real)
        self._sx, self._sy, self._sz = (s.astype(self._real) for s in central_difference_symbols(
            grid, self.fft_shape, self.difference_order))
        self._input = np.empty((3, *grid.shape), dtype=self._real)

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
        omega = self._check(omega, "velocity")
        w = self._threads()
        spec = self._forward(omega, w)
        curl = _curl_of_green_inplace if w > 1 else _curl_of_green_inplace_serial
        curl(spec, self._ghat, self._sx, self._sy, self._sz)
        return self._inverse(spec, out, w)

    def streamfunction(self, omega: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Free-space vector streamfunction psi = G * omega at cell centres (3, nx, ny, nz)."""
        omega = self._check(omega, "streamfunction")
        w = self._threads()
        spec = self._forward(omega, w)
        (_scale_inplace if w > 1 else _scale_inplace_serial)(spec, self._ghat)
        return self._inverse(spec, out, w)
