"""Grid <-> point queries and difference operators (components/vtm: interpolation.py,
biot_savart.py, lattice_transfer.py, differences.py).

Expected values: trilinear interpolation and cube averages reproduce linear fields exactly
(they are exact for polynomials of degree 1); the central / one-sided differences are second
order (Taylor); Biot-Savart summation against the closed-form velocity of a Gaussian vortex
ring (tests/wake/test_velocity.py).
"""

from __future__ import annotations

import importlib.util
import math
import pathlib

import numpy as np
import pytest

from components.vtm.biot_savart import induced_velocity_direct, velocity_at
from components.vtm.differences import curl, divergence
from components.vtm.grid import Grid, Lattice
from components.vtm.interpolation import interpolate
from components.vtm.lattice_transfer import lattice_average, lattice_to_grid
from components.vtm.velocity import FreeSpaceVelocity


def _load_ring_reference():
    # the closed-form ring reference lives beside this file; load it by path so this works
    # whether or not tests/ is a package
    path = pathlib.Path(__file__).with_name("test_velocity.py")
    spec = importlib.util.spec_from_file_location("_wake_ring_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_ring = _load_ring_reference()
R0, SIGMA, GAMMA = _ring.R0, _ring.SIGMA, _ring.GAMMA
gaussian_ring, ring_vorticity, ring_grid = (_ring.gaussian_ring, _ring.ring_vorticity,
                                            _ring.ring_grid)

A = np.array([[0.3, -1.2, 0.7], [2.0, 0.5, -0.4], [-0.6, 0.9, 1.5]])
B = np.array([0.25, -0.5, 1.0])


def linear_field(points):
    """f(x) = A x + b, points (..., 3) -> (..., 3)."""
    return points @ A.T + B


def grid_linear(grid):
    c = np.moveaxis(grid.centres(), 0, -1)
    return np.ascontiguousarray(np.moveaxis(linear_field(c), -1, 0))


GRID = Grid((-0.37, 0.21, -0.05), 0.13, (9, 11, 10))


def test_interpolate_exact_for_linear_fields_on_whole_box():
    rng = np.random.default_rng(2)
    pts = GRID.lower + rng.random((500, 3)) * (GRID.upper - GRID.lower)
    # include the faces and corners: the half-cell border uses the outermost linear piece
    pts = np.vstack([pts, GRID.lower, GRID.upper, [GRID.lower[0], GRID.upper[1], 0.3]])
    got = interpolate(grid_linear(GRID), GRID, pts)
    assert np.abs(got - linear_field(pts)).max() < 1e-12


def test_interpolate_outside_options():
    f = grid_linear(GRID)
    p = np.array([[GRID.upper[0] + 1.0, 0.5, 0.4], [GRID.lower[0] - 0.2, 0.3, 0.1]])
    clamped = np.clip(p, GRID.lower, GRID.upper)
    assert np.abs(interpolate(f, GRID, p) - linear_field(clamped)).max() < 1e-12
    assert np.all(interpolate(f, GRID, p, outside="zero") == 0.0)
    with pytest.raises(ValueError, match="outside"):
        interpolate(f, GRID, p, outside="nearest")


def test_interpolate_second_order_for_smooth_field():
    # trilinear error between cell centres is at most (h^2/8)(|f_xx| + |f_yy| + |f_zz|) (Taylor);
    # its RMS over many random points scales as h^2: ratio 4 on halving h
    errs = []
    bounds = []
    rng = np.random.default_rng(3)
    pts = rng.random((4000, 3)) * 0.9 + 0.05
    for n in (16, 32):
        g = Grid((0.0, 0.0, 0.0), 1.0 / n, (n, n, n))
        x, y, z = g.centres()
        f = np.stack([np.sin(2 * x) * np.cos(y), np.exp(z) * x, np.cos(x + y + z)])
        ex = np.stack([np.sin(2 * pts[:, 0]) * np.cos(pts[:, 1]), np.exp(pts[:, 2]) * pts[:, 0],
                       np.cos(pts.sum(axis=1))], axis=1)
        e = interpolate(f, g, pts) - ex
        errs.append(np.sqrt(np.mean(e * e)))
        # max |second derivatives| on [0, 1]^3, per component: 4 + 1; e; 3
        bounds.append(np.array([5.0, math.e, 3.0]) / (8 * n * n))
        assert np.all(np.abs(e).max(axis=0) <= bounds[-1]), (np.abs(e).max(axis=0), bounds[-1])
    # 3.6..4.4: sampling noise of the RMS over 4000 points and the O(h^3) remainder
    assert 3.6 < errs[0] / errs[1] < 4.4, errs


@pytest.mark.parametrize(("spacing", "shape"), [(0.29, (3, 4, 3)), (0.39, (2, 3, 2))])
def test_lattice_average_of_linear_field_is_node_value(spacing, shape):
    # cube average of a linear field = value at the cube centre (exact; any spacing/h); every
    # cube lies inside GRID
    lat = Lattice((-0.1, 0.5, 0.2), spacing, shape)
    got = lattice_average(grid_linear(GRID), GRID, lat)
    assert np.abs(got - linear_field(lat.nodes())).max() < 1e-12


def test_lattice_average_constant_reconstruction():
    # overlap-volume weights: exact for linear fields when spacing / h is an integer
    lat = Lattice((-0.1, 0.5, 0.2), 3 * GRID.h, (2, 3, 2))
    got = lattice_average(grid_linear(GRID), GRID, lat, reconstruction="constant")
    assert np.abs(got - linear_field(lat.nodes())).max() < 1e-12
    # a constant field averages to itself for any spacing
    f = np.ones((3, *GRID.shape))
    lat2 = Lattice((-0.1, 0.5, 0.2), 0.29, (3, 4, 3))
    got2 = lattice_average(f, GRID, lat2, reconstruction="constant")
    assert np.abs(got2 - 1.0).max() < 1e-13


def test_lattice_average_filters_subgrid_oscillation():
    # a +-1 checkerboard along x (the finest grid mode) averaged over 4 cells in x is 0: the
    # lattice does not alias scales below its spacing
    i = np.arange(GRID.shape[0])[:, None, None]
    f = np.broadcast_to(((-1.0) ** i), GRID.shape)
    field = np.stack([f, f, f])
    lat = Lattice((GRID.lower[0] + 3 * GRID.h, 0.6, 0.3), 4 * GRID.h, (2, 2, 2))
    got = lattice_average(field, GRID, lat, reconstruction="constant")
    assert np.abs(got).max() < 1e-12


def test_lattice_average_partial_and_outside_nodes():
    f = grid_linear(GRID)
    lo = GRID.lower
    # node on the low corner: its cube is 1/8 inside; the mean of a linear field over the inside
    # octant is the value at that octant's centre
    s = 0.2
    lat = Lattice(tuple(lo), s, (2, 2, 2))
    got = lattice_average(f, GRID, lat)
    assert np.abs(got[0] - linear_field(lo + s / 4)).max() < 1e-12
    # nodes far outside: 0 without omega, the direct Biot-Savart value with omega
    far = Lattice((10.0, 10.0, 10.0), 1.0, (2, 2, 2))
    omega = np.zeros((3, *GRID.shape))
    omega[2, 4, 5, 5] = 1.0
    assert np.all(lattice_average(f, GRID, far) == 0.0)
    got = lattice_average(f, GRID, far, omega=omega)
    ref = induced_velocity_direct(omega, GRID, far.nodes(), theta=0.15)
    assert np.abs(got - ref).max() == 0.0
    assert np.abs(got).max() > 0.0


def test_lattice_to_grid_exact_for_linear_and_zero_outside():
    lat = Lattice((-0.2, 0.4, 0.0), 0.3, (4, 5, 4))
    vals = linear_field(lat.nodes())
    out = lattice_to_grid(vals, lat, GRID)
    c = np.moveaxis(GRID.centres(), 0, -1)
    hi = np.asarray(lat.origin) + lat.spacing * (np.asarray(lat.shape) - 1)
    inside = np.all((c >= np.asarray(lat.origin)) & (c <= hi), axis=-1)
    assert inside.sum() > 50 and (~inside).sum() > 50
    ex = linear_field(c)
    assert np.abs(np.moveaxis(out, 0, -1)[inside] - ex[inside]).max() < 1e-12
    assert np.all(np.moveaxis(out, 0, -1)[~inside] == 0.0)


def test_divergence_and_curl_second_order():
    # F = (sin 2x + sin y cos z + x y, x^2 sin z, e^x cos y + z^2):
    # div F = 2 cos 2x + y + 2 z
    # curl F = (-e^x sin y - x^2 cos z, -sin y sin z - e^x cos y, 2 x sin z - cos y cos z - x)
    errs = []
    for n in (16, 32):
        g = Grid((0.1, -0.3, 0.2), 1.0 / n, (n, n, n))
        x, y, z = g.centres()
        F = np.stack([np.sin(2 * x) + np.sin(y) * np.cos(z) + x * y, x * x * np.sin(z),
                      np.exp(x) * np.cos(y) + z * z])
        div_ex = 2 * np.cos(2 * x) + y + 2 * z
        curl_ex = np.stack([-np.exp(x) * np.sin(y) - x * x * np.cos(z),
                            -np.sin(y) * np.sin(z) - np.exp(x) * np.cos(y),
                            2 * x * np.sin(z) - np.cos(y) * np.cos(z) - x])
        errs.append((np.abs(divergence(F, g) - div_ex).max(),
                     np.abs(curl(F, g) - curl_ex).max()))
    errs = np.array(errs)
    # second order everywhere including the boundary cells: ratio 4 on halving h (Taylor);
    # 3.5 allows the O(h^3) remainder at n = 16
    assert np.all(errs[0] / errs[1] > 3.5), errs


def test_direct_biot_savart_matches_ring_outside_grid():
    # Outside the grid the direct sum over cells is the midpoint rule of the Biot-Savart
    # integral: second-order accurate. Reference: the closed-form Gaussian-ring quadrature.
    grid = ring_grid(6)
    ext = grid.upper
    omega = ring_vorticity(grid)
    rng = np.random.default_rng(4)
    d = rng.standard_normal((40, 3))
    pts = d / np.linalg.norm(d, axis=1)[:, None] * (ext.max() + 0.5)
    pts[:, 2] *= 0.6
    pts = pts[~grid.contains(pts)]
    ref = gaussian_ring(pts, R0, SIGMA, GAMMA, 192, True)
    got = induced_velocity_direct(omega, grid, pts)
    err = np.linalg.norm(got - ref) / np.linalg.norm(ref)
    # Away from the core the midpoint rule of a smooth integrand is spectrally accurate, and
    # cell averages differ from point values by (h^2/24) lap(omega), whose potential is
    # -(h^2/24) omega = 0 there; what remains is the vorticity cut off by the box, exp(-16) =
    # 1.1e-7 of the peak. Measured 2.5e-7; bound 1e-6.
    assert err < 1e-6, err
    # velocity_at: interpolation inside, the direct sum outside
    v = FreeSpaceVelocity(grid).velocity(omega)
    inside_pts = np.array([[0.3, -0.2, 0.1], [1.0, 0.0, 0.0]])
    both = np.vstack([inside_pts, pts[:3]])
    va = velocity_at(v, omega, grid, both)
    assert np.array_equal(va[:2], interpolate(v, grid, inside_pts))
    assert np.array_equal(va[2:], induced_velocity_direct(omega, grid, pts[:3], theta=0.15))
    v_ref_in = gaussian_ring(inside_pts, R0, SIGMA, GAMMA, 192, True)
    # solver error 0.65 % L2 at 6 cells per core radius (test_velocity); interpolation adds
    # (h^2/8)|v''|; 3 % pointwise bound
    assert np.abs(va[:2] - v_ref_in).max() < 0.03 * np.abs(v_ref_in).max()


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="interpolate"):
        interpolate(np.zeros((3, 2, 2, 2)), GRID, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="points"):
        interpolate(grid_linear(GRID), GRID, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="not finite"):
        induced_velocity_direct(grid_linear(GRID), GRID, np.array([[np.nan, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="lattice_to_grid"):
        lattice_to_grid(np.zeros((5, 3)), Lattice((0, 0, 0), 1.0, (2, 2, 2)), GRID)
    assert math.isfinite(GRID.h)


def test_treecode_matches_exact_sum():
    # Second-moment expansions of blocks at distance > radius/theta: remainder ~theta^3 of each
    # expanded block's share (theta = 0.15: 3.4e-3), less after summation, more relative to a
    # far field that is a dipole (block monopoles cancel). Measured at theta = 0.15: 1.1e-4
    # (just outside the box), 3.6e-4 (far); bound 1e-3.
    grid = ring_grid(4)
    omega = ring_vorticity(grid)
    rng = np.random.default_rng(6)
    lo, hi = grid.lower, grid.upper
    near = lo + rng.random((60, 3)) * (hi - lo)
    face = rng.integers(0, 3, 60)
    near[np.arange(60), face] = np.where(rng.random(60) < 0.5, lo[face] - 0.05, hi[face] + 0.05)
    far = rng.standard_normal((60, 3)) * 6.0
    far = far[~grid.contains(far)]
    for pts in (near, far):
        exact = induced_velocity_direct(omega, grid, pts)
        tree = induced_velocity_direct(omega, grid, pts, theta=0.15)
        err = np.linalg.norm(tree - exact) / np.linalg.norm(exact)
        assert err < 1e-3, err
    with pytest.raises(ValueError, match="theta"):
        induced_velocity_direct(omega, grid, far, theta=1.5)
