"""Conservation laws of the transported vorticity with self-induced velocity (no source).

For inviscid flow with vorticity compact inside the grid, total vorticity (zero for any closed
vortex) and the linear impulse I = 1/2 int x cross omega dV are invariants (Saffman, Vortex
Dynamics, 1992, sec. 3.2-3.3). A ring tilted out of the grid axes exercises every component
and every sweep; it is held near the grid centre by a uniform counter-flow: its Saffman speed
plus a slow correction that returns the |omega|-weighted centroid to the centre (relaxation
time 2), since the ring, started with a circular core, first moves ~10 % slower than Saffman's
speed. A uniform, time-dependent frame velocity is a Galilean change of frame; it leaves I
unchanged because total vorticity is zero.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.vtm.grid import Grid
from components.vtm.transport import VorticityTransport, linear_impulse, total_vorticity

velocity = pytest.importorskip("components.vtm.velocity")

MARGIN = 3.0     # box half-width R + MARGIN sigma: exp(-MARGIN^2) = 1e-4 of the peak at the faces
PROJECT_EVERY = 10   # omega <- curl v(omega) every 10 steps (docs/wake_transport.md)


def tilted_ring(grid, radius, sigma, gamma, axis):
    """Gaussian-core ring omega = Gamma/(pi sigma^2) exp(-d^2/sigma^2) e_theta about the unit
    vector `axis` through the origin (d: distance from the core circle)."""
    a = np.asarray(axis, float)
    a /= np.linalg.norm(a)
    x = grid.centres()
    z = np.tensordot(a, x, axes=1)
    radial = x - a[:, None, None, None] * z
    rho = np.sqrt(np.sum(radial ** 2, axis=0))
    e_theta = np.cross(a[:, None, None, None], radial, axis=0) / np.maximum(rho, 1e-300)
    w = gamma / (math.pi * sigma ** 2) * np.exp(-((rho - radius) ** 2 + z ** 2) / sigma ** 2)
    return np.ascontiguousarray(w * e_theta), a


def saffman_speed(gamma, radius, sigma):
    # Saffman 1970 / Vortex Dynamics sec. 11.5: U = Gamma/(4 pi R) [ln(8R/sigma) - 0.558],
    # Gaussian core exp(-r^2/sigma^2) (sigma^2 = 4 nu t in Saffman's viscous ring).
    return gamma / (4.0 * math.pi * radius) * (math.log(8.0 * radius / sigma) - 0.558)


@pytest.fixture(scope="module", params=["conservative", "gradient"])
def ring_run(request):
    """The same ring under both stretching forms: "gradient" is the wake component's default
    (docs/wake.md, forward flight), "conservative" the transport's."""
    radius, sigma, gamma = 1.0, 0.35, 1.0
    h = 0.07                                 # 5 cells per sigma
    half = radius + MARGIN * sigma
    grid = Grid.from_bounds((-half,) * 3, (half,) * 3, h)
    grid = Grid(tuple(-0.5 * h * n for n in grid.shape), h, grid.shape)   # centred
    omega, a = tilted_ring(grid, radius, sigma, gamma, (1.0, 2.0, 2.0))
    frame = -saffman_speed(gamma, radius, sigma) * a
    solver = velocity.FreeSpaceVelocity(grid)
    tr = VorticityTransport(grid, "superbee", cfl=0.5, stretching=request.param)
    w0 = total_vorticity(np.abs(omega), grid)
    i0 = linear_impulse(omega, grid)
    div0 = tr.divergence_measure(omega)
    totals, impulses = [], []
    x = grid.centres()
    for s in range(200):
        vel = solver.velocity(omega)
        if s % PROJECT_EVERY == PROJECT_EVERY - 1:
            tr.project(omega, vel)
            vel = solver.velocity(omega)
        mag = np.sqrt(np.sum(omega ** 2, axis=0))
        centre = (x * mag).sum(axis=(1, 2, 3)) / mag.sum()
        vel += (frame - centre / 2.0)[:, None, None, None]
        tr.step(omega, vel, tr.max_stable_dt(vel))
        totals.append(total_vorticity(omega, grid))
        impulses.append(linear_impulse(omega, grid))
    return {"scale": w0, "i0": i0, "totals": np.array(totals), "impulses": np.array(impulses),
            "div0": div0, "div": tr.divergence_measure(omega), "omega": omega, "grid": grid}


def test_total_vorticity_is_conserved(ring_run):
    """Sum omega h^3 stays 0 (a closed ring) to 1 % of sum |omega_c| h^3 per component over 200
    steps: the advection is conservative and the stretching term either conservative in the
    interior (it telescopes) or, in gradient form, differs from it by v_i div omega, which the
    projection keeps at truncation size; the ring stays 2.5 sigma clear of the faces
    (exp(-6.25) = 0.2 % of the peak there)."""
    drift = np.abs(ring_run["totals"]).max(axis=0) / ring_run["scale"]
    assert np.all(drift < 0.01), drift


def test_linear_impulse_is_conserved(ring_run):
    """|I(t) - I(0)| <= 1 % |I(0)| over 200 steps (Saffman sec. 3.3: dI/dt = 0 for compact
    vorticity); initially I = pi R^2 Gamma a (plus O(sigma^2/R^2)), along the tilted axis."""
    i0 = ring_run["i0"]
    drift = np.linalg.norm(ring_run["impulses"] - i0, axis=1).max() / np.linalg.norm(i0)
    assert drift < 0.01, drift
    # the initial impulse itself: pi (R^2 + sigma^2 / 2) Gamma for the Gaussian core
    expected = math.pi * (1.0 + 0.5 * 0.35 ** 2)
    assert np.linalg.norm(i0) == pytest.approx(expected, rel=0.01)


def test_divergence_stays_small(ring_run):
    """max |div omega| h / max |omega| after 200 steps. The point-sampled ring starts at
    O((h/sigma)^2) truncation (0.0015 measured); without projection the transport lets it grow
    to ~0.5 in 200 steps (measured, docs/wake_transport.md); the projection every 10 steps makes
    it zero to round-off in the interior right after, so what remains is <= 10 steps of growth
    (about 10/200 of 0.5 if linear, plus the one-sided boundary cells): below 0.05."""
    assert ring_run["div0"] < 0.005
    assert ring_run["div"] < 0.05


def test_step_projects_every_n_steps():
    """With projector and project_every = 3, the third step ends with omega <- curl_h v(omega):
    identical to doing that projection by hand after three plain steps."""
    grid = Grid((-1.6, -1.6, -1.6), 0.1, (32, 32, 32))
    omega, _ = tilted_ring(grid, 1.0, 0.3, 1.0, (0.0, 0.0, 1.0))
    solver = velocity.FreeSpaceVelocity(grid)
    vel = solver.velocity(omega)
    auto = VorticityTransport(grid, projector=solver.velocity, project_every=3)
    manual = VorticityTransport(grid)
    a, b = omega.copy(), omega.copy()
    dt = auto.max_stable_dt(vel)
    for _ in range(3):
        auto.step(a, vel, dt)
        manual.step(b, vel, dt)
    manual.project(b, solver.velocity(b))
    assert np.array_equal(a, b)
    # interior cells (two layers from the faces): central div of the projected field vanishes
    # to round-off relative to |omega|/h
    div = auto.divergence(a)[2:-2, 2:-2, 2:-2]
    assert np.abs(div).max() * grid.h < 1e-10 * np.abs(a).max()
