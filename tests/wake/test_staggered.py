"""The staggered (face-centred) vorticity with constrained transport (transport_scheme =
"staggered", components/vtm/staggered.py and _staggered_kernels.py)."""

from __future__ import annotations

import numpy as np
import pytest

from components.vtm.deposition import deposit_filaments
from components.vtm.grid import Grid
from components.vtm.solver import SolverOptions, validate_options
from components.vtm.staggered import StaggeredVorticity
from components.vtm.transport import CURL_SLOPES, VorticityTransport


def _random_faces(g: Grid, rng) -> StaggeredVorticity:
    f = StaggeredVorticity(g)
    for a in f.faces:
        a[...] = rng.standard_normal(a.shape)
    return f


@pytest.mark.parametrize("limiter", sorted(CURL_SLOPES))
def test_staggered_transport_leaves_the_compact_divergence_unchanged(limiter):
    # Each face changes by the compact curl of the edge values around it, and the compact
    # divergence of a compact curl cancels edge by edge: div omega (cell centres) changes by
    # rounding only, whatever omega and v are (random here, with vorticity leaving and entering
    # through every face of the box).
    g = Grid((0.0, 0.0, 0.0), 0.1, (14, 12, 13))
    rng = np.random.default_rng(3)
    f = _random_faces(g, rng)
    vel = 0.3 * rng.standard_normal((3, *g.shape))
    before = f.divergence()
    start = f.cells()
    VorticityTransport(g, limiter, 0.8, scheme="staggered").step_staggered(f, vel, 0.05)
    change = np.abs(f.divergence() - before).max() / np.abs(before).max()
    assert change < 1e-13, change
    assert np.abs(f.cells() - start).max() > 0.1  # the step did change omega


def test_staggered_deposit_telescopes_to_the_filament_ends():
    # The compact difference of the nearest-face box is the derivative of the hat, and the line
    # integral is exact (Simpson on pieces cut at the cell-centre planes), so the divergence of
    # a deposited filament is K(x - a) - K(x - b) with K the CIC hat: zero for a closed
    # polygon, +Gamma / -Gamma (integrated) at the two ends of an open one, and the vector sum
    # is Gamma (b - a) (conservation).
    g = Grid((-2.0, -2.0, -1.5), 0.1, (40, 40, 30))
    t = np.linspace(0.0, 2.0 * np.pi, 41)
    ring = np.stack([0.6 * np.cos(t) + 0.03, 0.6 * np.sin(t) * np.cos(0.3) - 0.01,
                     0.6 * np.sin(t) * np.sin(0.3) + 0.02], 1)
    closed = StaggeredVorticity(g)
    deposit_filaments(closed, g, ring[:-1], ring[1:], np.ones(40), kernel="staggered")
    assert np.abs(closed.divergence()).max() * g.h / np.abs(closed.cells()).max() < 1e-12
    a, b, gam = np.array([[-0.33, 0.12, 0.05]]), np.array([[0.71, -0.4, 0.3]]), 1.7
    f = StaggeredVorticity(g)
    st = deposit_filaments(f, g, a, b, np.array([gam]), kernel="staggered")
    div = f.divergence() * g.cell_volume
    assert abs(div[div > 0].sum() - gam) < 1e-12 and abs(div.sum()) < 1e-12
    assert np.allclose(f.cells().reshape(3, -1).sum(axis=1) * g.cell_volume, gam * (b - a)[0],
                       rtol=0, atol=1e-13)
    assert st.lost_abs == 0.0 and abs(st.deposited_abs - gam * np.linalg.norm(b - a)) < 1e-12
    # into a cell field: the cell average of the same deposit
    cells = g.zeros()
    deposit_filaments(cells, g, a, b, np.array([gam]), kernel="staggered")
    assert np.array_equal(cells, f.cells())


def _blob_error(h: float, limiter: str) -> float:
    """Relative L1 error of the cell average of omega = curl(0, 0, psi), psi Gaussian
    (sigma = 0.3), made exactly solenoidal on the faces as the compact curl of psi on the
    z-edges, carried 0.8 R by a uniform flow (1, 0.5, 0.25) in four steps."""
    sigma, t_end = 0.3, 0.8
    g = Grid((0.0, 0.0, 0.0), h, (round(3.2 / h), round(2.8 / h), round(2.8 / h)))
    nx, ny, nz = g.shape
    xe = h * np.arange(nx + 1)
    ye = h * np.arange(ny + 1)
    zc = g.axis_centres(2)

    def field(cx, cy, cz) -> StaggeredVorticity:
        x, y, z = np.meshgrid(xe, ye, zc, indexing="ij")
        psi = np.exp(-((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / sigma ** 2)
        f = StaggeredVorticity(g)
        f.faces[0][...] = np.diff(psi, axis=1) / h
        f.faces[1][...] = -np.diff(psi, axis=0) / h
        return f

    f = field(1.0, 1.2, 1.2)
    vel = np.zeros((3, *g.shape))
    vel[0], vel[1], vel[2] = 1.0, 0.5, 0.25
    t = VorticityTransport(g, limiter, 0.8, scheme="staggered")
    for _ in range(4):
        t.step_staggered(f, vel, t_end / 4)
    exact = field(1.0 + t_end, 1.2 + 0.5 * t_end, 1.2 + 0.25 * t_end).cells()
    return float(np.abs(f.cells() - exact).sum() / np.abs(exact).sum())


def test_staggered_scheme_carries_a_solenoidal_field_at_second_order():
    # In uniform flow curl(v x omega) = -(v.grad) omega for a solenoidal omega: a translation.
    # MUSCL slopes and Heun's method make the scheme second order on smooth fields; a limiter
    # clips the extrema, which costs some of it. The same blob as the curl scheme's test, with
    # the MC limiter. Measured: 0.211 (h = 0.1), 0.061 (0.05), order 1.79; van Leer 0.261,
    # 0.079, 1.73; superbee (W's default, compressive) 0.168, 0.072, 1.22. The cell-centred
    # schemes at h = 0.05 with superbee: curl 0.134, split WAF 0.102.
    coarse, fine = _blob_error(0.1, "mc"), _blob_error(0.05, "mc")
    order = np.log2(coarse / fine)
    print(f"staggered scheme, translated blob (MC): L1 error {coarse:.4f} (h 0.1), {fine:.4f} "
          f"(h 0.05), order {order:.2f}")
    assert order > 1.5
    assert fine < 0.1
    assert _blob_error(0.05, "superbee") < 0.1


def test_staggered_scheme_refuses_what_it_cannot_hold():
    with pytest.raises(ValueError, match="deposit_kernel='staggered'"):
        validate_options(SolverOptions(scheme="staggered", source="deposit:cic"))
    with pytest.raises(ValueError, match="needs transport_scheme='staggered'"):
        validate_options(SolverOptions(scheme="waf", source="deposit:staggered"))
    with pytest.raises(ValueError, match="project_interval=3.14 with scheme='staggered'"):
        validate_options(SolverOptions(scheme="staggered", source="deposit:staggered",
                                       project_interval=3.14))
    # V's perturbation source is taken (as an edge EMF), but not with a projection
    validate_options(SolverOptions(scheme="staggered", source="perturbation"))
    with pytest.raises(ValueError, match="project_interval=3.14 with scheme='staggered'"):
        validate_options(SolverOptions(scheme="staggered", source="perturbation",
                                       project_interval=3.14))
    g = Grid((0.0, 0.0, 0.0), 0.1, (8, 8, 8))
    with pytest.raises(ValueError, match="zero inflow vorticity only"):
        VorticityTransport(g, scheme="staggered", boundary=np.zeros((3, 12, 12, 12)))
    with pytest.raises(ValueError, match="advances a StaggeredVorticity"):
        VorticityTransport(g, scheme="staggered").step(g.zeros(), g.zeros(), 0.1)


def test_wake_with_the_staggered_scheme_restores_its_state_exactly():
    # The face field is the state (omega is its image): a run resumed from get_state must give
    # the same bits as the run that went on; omega changed behind the solver's back is refused.
    import math

    from components.wake import WakeComponent
    from scenarios.hover_wake import hover_config, rigid_blade_points

    cfg = hover_config(0.2, n_stations=6, transport_scheme="staggered",
                       deposit_kernel="staggered", project_interval=0.0)
    comp = WakeComponent(cfg)
    comp.initialize(0.0)
    r_nodes = np.linspace(0.2, 1.0, 7)
    dt = 2.0 * math.pi / 36

    def step(n):
        t = n * dt
        comp.inputs["ll_x0"][:] = rigid_blade_points(t, r_nodes, 3).ravel()
        comp.inputs["ll_x1"][:] = rigid_blade_points(t + dt, r_nodes, 3).ravel()
        comp.inputs["ll_gamma"][:] = 0.05
        comp.inputs["probe_x"][:] = 0.0
        comp.do_step(t, dt)

    for n in range(4):
        step(n)
    saved = comp.get_state()
    for n in range(4, 6):
        step(n)
    went_on = comp.omega.copy()
    comp.set_state(saved)
    for n in range(4, 6):
        step(n)
    assert np.array_equal(comp.omega, went_on)
    # the free field is open at the blades; closed by the bound vortex (deposited the same way
    # at the blades' last position with the circulation the free field ends with) it has no
    # divergence anywhere: Brown's total field, solenoidal by construction
    free = comp.solver.faces
    total = free.copy()
    comp.source.bound_field(total, comp._x1_prev, comp.source.gamma_prev)
    scale = np.abs(total.cells()).max() / cfg.grid_h
    assert np.abs(free.divergence()).max() > 0.1 * scale
    assert np.abs(total.divergence()).max() < 1e-12 * scale
    comp.omega[0, 3, 3, 3] += 1.0
    with pytest.raises(Exception, match="not the cell average of the solver's face field"):
        step(6)
