"""Tests of the blade vorticity source (components/vtm/deposition.py): conservation of the deposited
vorticity, Kelvin closure of the trailed + shed loops, signs, and continuity of the deposited
tip path when the tip moves several cells per step."""

import numpy as np
import pytest

from components.rotor import rigid_blade_points
from components.vtm.deposition import (
    BladeSource,
    _deposit_solenoidal_kernel,
    deposit_filaments,
    shed_filaments,
    trailed_filaments,
)
from components.vtm.differences import divergence
from components.vtm.grid import Grid

GAMMA = 0.05
R_ROOT = 0.2


def blade_nodes(psi, n_stations=8, r_root=R_ROOT):
    """Lifting-line nodes of blade 0 at azimuth psi, span axis (-cos psi, -sin psi, 0)
    (docs/architecture.md), shape (1, S+1, 3)."""
    return rigid_blade_points(psi, np.linspace(r_root, 1.0, n_stations + 1), 1)


def sweep_revolution(grid, n_steps, stop=False, n_stations=8):
    """One blade at constant circulation GAMMA sweeping one revolution in n_steps steps, starting
    at psi = 0 (starting vortex along the blade, on the x < 0 half of the y = 0 plane). With
    stop=True a last step with zero circulation sheds the stopping vortex."""
    omega = grid.zeros()
    src = BladeSource(grid, 1, n_stations)
    gamma = np.full((1, n_stations), GAMMA)
    dpsi = 2 * np.pi / n_steps
    for n in range(n_steps):
        src.deposit_step(omega, blade_nodes(n * dpsi, n_stations),
                         blade_nodes((n + 1) * dpsi, n_stations), gamma)
    if stop:
        x = blade_nodes(2 * np.pi, n_stations)
        src.deposit_step(omega, x, x, np.zeros((1, n_stations)))
    return omega, src


def trilinear(field, grid, points):
    """Independent trilinear interpolation of a cell-centred scalar field (test helper)."""
    u = (points - grid.lower) / grid.h - 0.5
    i0 = np.floor(u).astype(int)
    f = u - i0
    out = np.zeros(len(points))
    for di in (0, 1):
        for dj in (0, 1):
            for dk in (0, 1):
                w = (np.where(di, f[:, 0], 1 - f[:, 0]) * np.where(dj, f[:, 1], 1 - f[:, 1])
                     * np.where(dk, f[:, 2], 1 - f[:, 2]))
                out += w * field[i0[:, 0] + di, i0[:, 1] + dj, i0[:, 2] + dk]
    return out


@pytest.fixture(scope="module")
def disc_grid():
    # h = 0.05, 40 steps per revolution: the tip moves 2 pi / 40 = 0.157 = 3.1 cells per step
    return Grid((-1.3, -1.3, -0.3), 0.05, (52, 52, 12))


@pytest.fixture(scope="module")
def revolution(disc_grid):
    return sweep_revolution(disc_grid, 40)


def test_open_filament_total_vorticity_is_gamma_times_length():
    # Deposit conservation: the CIC weights of every piece sum to one, so
    # sum(omega) h^3 = Gamma (b - a) exactly (to rounding) for filaments inside the grid.
    grid = Grid((-1.0, -1.0, -1.0), 0.1, (20, 20, 20))
    rng = np.random.default_rng(1)
    a = rng.uniform(-0.95, 0.95, (25, 3))
    b = rng.uniform(-0.95, 0.95, (25, 3))
    g = rng.uniform(-1.0, 1.0, 25)
    for k in range(25):
        omega = grid.zeros()
        st = deposit_filaments(omega, grid, a[k:k + 1], b[k:k + 1], g[k:k + 1])
        total = omega.sum(axis=(1, 2, 3)) * grid.cell_volume
        np.testing.assert_allclose(total, g[k] * (b[k] - a[k]), rtol=1e-12, atol=1e-14)
        assert st.lost_abs == 0.0
        # faces: points within half a cell of the boundary fold onto the face cells, still exact
    omega = grid.zeros()
    edge_a = np.array([[-0.999, -0.98, 0.0]])
    edge_b = np.array([[0.999, 0.98, 0.999]])
    deposit_filaments(omega, grid, edge_a, edge_b, np.array([0.3]))
    np.testing.assert_allclose(omega.sum(axis=(1, 2, 3)) * grid.cell_volume,
                               0.3 * (edge_b - edge_a)[0], rtol=1e-12)


def test_outside_part_is_dropped_and_counted():
    # A filament from x = 0 to x = 2 on a grid ending at x = 1: half its length (to within one
    # piece of h/4) lies outside and must be reported as lost, the rest deposited exactly.
    grid = Grid((-1.0, -1.0, -1.0), 0.1, (20, 20, 20))
    omega = grid.zeros()
    st = deposit_filaments(omega, grid, np.array([[0.0, 0.0, 0.0]]),
                           np.array([[2.0, 0.0, 0.0]]), np.array([1.5]))
    deposited = omega.sum(axis=(1, 2, 3)) * grid.cell_volume
    np.testing.assert_allclose(deposited + st.lost_moment, [3.0, 0.0, 0.0], rtol=1e-12)
    assert abs(st.lost_fraction - 0.5) <= 0.025 / 2.0  # one piece (h/4 of a length of 2)
    np.testing.assert_allclose(st.lost_abs + st.deposited_abs, 3.0, rtol=1e-12)


def test_filament_builders_signs():
    # Uniform loading: trailed strengths are +Gamma at the root (x0 -> x1) and -Gamma at the tip,
    # zero inside (Gamma_i - Gamma_{i-1}); shed = -(gamma - gamma_prev) along root -> tip.
    x0 = blade_nodes(0.0, 4)
    x1 = blade_nodes(0.1, 4)
    g = np.full((1, 4), GAMMA)
    a, b, s = trailed_filaments(x0, x1, g)
    np.testing.assert_allclose(s, [GAMMA, 0, 0, 0, -GAMMA])
    np.testing.assert_allclose(a, x0[0])
    np.testing.assert_allclose(b, x1[0])
    sa, sb, ss = shed_filaments(x0, g, np.zeros((1, 4)))
    np.testing.assert_allclose(ss, -GAMMA)
    np.testing.assert_allclose(sb - sa, np.diff(x0[0], axis=0))


def test_revolution_tip_and_root_circulation(revolution, disc_grid):
    # Kelvin: a blade of uniform circulation Gamma trails a tip vortex of -Gamma along its motion
    # and a root vortex of +Gamma. At psi = pi (the half-plane y = 0, x > 0) the motion is +y,
    # so the flux of omega_y through that half-plane is -Gamma beyond r = 0.6 (tip) and +Gamma
    # inside (root). For a line crossing a slab of CIC cells, sum over the slab of
    # omega_y h^2 = Gamma exactly (the CIC weights integrate to h across the slab); the plane
    # y = 0 is a cell face, so the two adjacent slabs are averaged. Required within 1 %.
    omega, src = revolution
    g = disc_grid
    xc = g.axis_centres(0)
    j = g.shape[1] // 2  # slabs j-1 and j touch y = 0
    slab = 0.5 * (omega[1, :, j - 1, :] + omega[1, :, j, :]) * g.h ** 2
    tip = slab[(xc > 0.6)].sum()
    root = slab[(xc > 0.0) & (xc < 0.6)].sum()
    assert abs(tip / -GAMMA - 1) < 0.01, tip
    assert abs(root / GAMMA - 1) < 0.01, root
    assert src.stats.lost_abs == 0.0


def test_revolution_has_no_gaps(revolution, disc_grid):
    # Continuity: each node's path is cut into pieces of at most h/4, so the deposited tip
    # vortex is a continuous tube although the tip moves 3.1 cells per step. The solenoidal
    # kernel assigns each component with the hat (CIC) along its own axis and with B, the hat
    # averaged over +-h, across it; interpolated (trilinearly) back on the line, each transverse
    # direction contributes hat(f) B(f) + hat(1-f) B(1-f), between 0.4375 (line midway between
    # centres, f = 1/2) and 0.5 (through centres). The disc plane z = 0 is a cell face here
    # (f = 1/2 in z), so |omega| h^2 / Gamma along an axis-aligned line lies in
    # [0.4375^2, 0.4375 * 0.5] = [0.191, 0.219]; oblique stretches mix components and reach a
    # little higher. A gap would read zero. Sample the tip circle densely (20 samples per step),
    # away from the start/stop azimuth (the starting vortex joins there).
    omega, _ = revolution
    g = disc_grid
    mag = np.sqrt((omega ** 2).sum(axis=0))
    psi = np.linspace(0.2, 2 * np.pi - 0.2, 800)
    # the chord path between step nodes lies inside the circle by at most the sagitta 0.003
    pts = np.stack([-np.cos(psi), -np.sin(psi), np.zeros_like(psi)], axis=1)
    vals = trilinear(mag, g, pts) * g.h ** 2 / GAMMA
    assert vals.min() > 0.4375 ** 2 * 0.95, vals.min()  # 5 %: chord offset, piece sampling
    assert vals.max() < 0.3, vals.max()

    # The same sweep deposited as one point per node path per step (no sub-sampling) has gaps:
    # this shows the check above can fail.
    omega_pts = g.zeros()
    n_steps, ns = 40, 8
    dpsi = 2 * np.pi / n_steps
    gamma = np.full((1, ns), GAMMA)
    for n in range(n_steps):
        a, b, s = trailed_filaments(blade_nodes(n * dpsi, ns), blade_nodes((n + 1) * dpsi, ns),
                                    gamma)
        _deposit_solenoidal_kernel(omega_pts, *g.origin, g.h, a, b, s, 1e9, np.zeros(5))
    vals_pts = trilinear(np.sqrt((omega_pts ** 2).sum(axis=0)), g, pts) * g.h ** 2 / GAMMA
    assert vals_pts.min() < 0.1 * 0.4375 ** 2, vals_pts.min()  # measured 0.012


def test_deposit_is_discretely_solenoidal(disc_grid):
    # The solenoidal kernel makes the central-difference divergence of a deposited filament
    # telescope to its two ends, exactly for the line integral; the h/4 pieces deposited at their
    # midpoints leave a midpoint-rule residual of order (piece / h)^2 (second order: pieces 4x
    # shorter must cut it by about 16; measured 12, asked > 8, since the piece count per chord
    # is rounded up). For closed loops (revolution + stopping vortex) nothing
    # else remains. Plain CIC leaves O(1) divergence along every oblique or curved stretch.
    # Measure: max |div omega| h / max |omega| (central differences, differences.divergence).
    g = disc_grid
    ratio = {}
    for kernel, piece in (("solenoidal", 0.25), ("solenoidal", 0.0625), ("cic", 0.25)):
        omega = g.zeros()
        src = BladeSource(g, 1, 8, max_piece=piece, kernel=kernel)
        gamma = np.full((1, 8), GAMMA)
        for n in range(40):
            src.deposit_step(omega, blade_nodes(n * 2 * np.pi / 40),
                             blade_nodes((n + 1) * 2 * np.pi / 40), gamma)
        x = blade_nodes(2 * np.pi)
        src.deposit_step(omega, x, x, np.zeros((1, 8)))
        div = divergence(omega, g)
        ratio[kernel, piece] = np.abs(div).max() * g.h / np.sqrt((omega ** 2).sum(axis=0)).max()
    print("divergence measure:", {k: f"{v:.2e}" for k, v in ratio.items()})
    assert ratio["solenoidal", 0.25] < 1e-2
    assert ratio["solenoidal", 0.0625] < ratio["solenoidal", 0.25] / 8
    assert ratio["cic", 0.25] > 0.05


def test_closed_loops_sum_to_zero(disc_grid):
    # Closure: starting vortex + trailed tip/root circles + stopping vortex (last step at zero
    # circulation, at the start position) are closed loops, whose total vorticity vector
    # sum(omega) h^3 = sum Gamma dl vanishes identically (to rounding); before the stop the total
    # is the starting vortex alone, -Gamma (1 - r_root) e_s(psi = 0) = (+Gamma * 0.8, 0, 0).
    g = disc_grid
    omega_open, _ = sweep_revolution(g, 40)
    total_open = omega_open.sum(axis=(1, 2, 3)) * g.cell_volume
    np.testing.assert_allclose(total_open, [GAMMA * (1 - R_ROOT), 0, 0], atol=1e-14)
    omega, src = sweep_revolution(g, 40, stop=True)
    total = omega.sum(axis=(1, 2, 3)) * g.cell_volume
    scale = np.abs(omega).sum() * g.cell_volume
    assert np.all(np.abs(total) < 1e-13 * scale), (total, scale)
    assert src.stats.deposited_abs > 0 and src.stats.lost_abs == 0.0


def test_invalid_piece_length():
    g = Grid((0, 0, 0), 0.1, (8, 8, 8))
    with pytest.raises(ValueError, match="max_piece=0.6"):
        deposit_filaments(g.zeros(), g, np.zeros((1, 3)), np.ones((1, 3)), np.ones(1), 0.6)
