"""The blades' bound vortex in W's velocity field, the transport velocity's discrete divergence,
and a long hover (issue 10 item 2; docs/wake.md "Bound vortex", "Velocity", "Projection")."""

import math

import numpy as np
import pytest

from components.rotor import rigid_blade_points
from components.vtm.biot_savart import filament_velocity, velocity_at
from components.vtm.deposition import BladeSource
from components.vtm.grid import Grid
from components.vtm.transport import VorticityTransport
from components.vtm.velocity import FreeSpaceVelocity
from components.wake import WakeComponent, WakeConfig
from scenarios.hover_wake import central_divergence, hover_config, run_hover


def test_bound_vortex_closes_the_free_field_at_the_blades():
    # One blade, r in [0.2, 1], 8 segments, circulation varying along the span and in time,
    # 30 steps of 6 degrees, deposited without transport (the source alone). With the
    # solenoidal kernel the central divergence of a filament telescopes to K(x - a) - K(x - b)
    # (components/vtm/deposition.py): the free field's divergence is left at the blade, where
    # every trailed filament ends, and cancels against the bound segments' ends (trailed
    # gamma_i - gamma_(i-1) at node i = gamma_i out of segment i minus gamma_(i-1) into it).
    # Expected: free alone O(1) (a filament end: max|div| h / max|omega| of order 1);
    # free + bound below the pieces' midpoint-rule residual bound of tests/wake/test_source.py,
    # 1e-2 (measured 4.1e-3 there for a closed revolution).
    grid = Grid((-1.2, -1.2, -0.6), 0.05, (48, 48, 24))
    src = BladeSource(grid, 1, 8, 0.25, "solenoidal")
    r = np.linspace(0.2, 1.0, 9)
    omega = grid.zeros()
    dpsi = math.radians(6.0)
    for n in range(30):
        gamma = 0.05 * (1.0 + 0.3 * math.sin(0.4 * n)) * (0.5 + 0.5 * (r[:-1] + r[1:]))
        src.deposit_step(omega, rigid_blade_points(n * dpsi, r, 1),
                         rigid_blade_points((n + 1) * dpsi, r, 1), gamma[None, :])
    bound = grid.zeros()
    src.bound_field(bound, rigid_blade_points(30 * dpsi, r, 1), src.gamma_prev)
    tr = VorticityTransport(grid)
    free = tr.divergence_measure(omega)
    closed = tr.divergence_measure(omega + bound)
    print(f"max|div omega| h / max|omega|: free {free:.3g}, free + bound {closed:.3g}")
    assert free > 0.1
    assert closed < 1e-2
    # closed loops: the total vorticity of free + bound vanishes (sum of a closed loop's
    # Gamma dl), to round-off of sum |omega| h^3
    tot = (omega + bound).reshape(3, -1).sum(axis=1)
    assert np.abs(tot).max() < 1e-12 * np.abs(omega).sum()


def _segment_velocity(a, b, gamma, x):
    """Exact Biot-Savart velocity of a straight segment a -> b (Katz & Plotkin, Low-Speed
    Aerodynamics, eq. 10.115): Gamma / (4 pi) (r1 x r2) / |r1 x r2|^2 r0 . (r1/|r1| - r2/|r2|)."""
    r0, r1, r2 = b - a, x - a, x - b
    c = np.cross(r1, r2)
    return gamma / (4 * np.pi) * c / np.dot(c, c) * np.dot(
        r0, r1 / np.linalg.norm(r1) - r2 / np.linalg.norm(r2))


def test_filament_velocity_against_the_exact_segment():
    # A blade's bound vortex seen from the next blade's probes of a 3-bladed rotor (0.38 R and
    # more away, 3.8 h at h = 0.1): pieces of h/2 with a Gaussian core of h. Expected: the exact
    # segment formula. The core changes it by erfc(3.8)-size terms (< 1e-6); the midpoint rule
    # of a piece l at distance d errs by (l^2 / 24) f'' with f''/f = -3/d^2 at the foot of the
    # perpendicular, i.e. (l/d)^2 / 8 relative (2.2e-3 at l = 0.05, d = 0.38; measured 2.2e-3),
    # and it is second order: halving l divides the error by ~4.
    r = np.linspace(0.2, 1.0, 11)
    x = rigid_blade_points(0.3, r, 3)
    g = 0.01 * (1.0 + r[:-1])
    pts = rigid_blade_points(0.3 + 0.02, 0.5 * (r[1:] + r[:-1]), 3)[1]
    ref = np.array([sum(_segment_velocity(x[0, i], x[0, i + 1], g[i], p) for i in range(10))
                    for p in pts])
    d_min = min(np.linalg.norm(p - q) for p in pts for q in x[0])
    errs = []
    for piece in (0.05, 0.025):
        got = filament_velocity(x[0, :-1], x[0, 1:], g, pts, sigma=0.1, max_piece=piece)
        errs.append(np.abs(got - ref).max() / np.abs(ref).max())
    print(f"filament_velocity: d_min {d_min:.3f}, relative error {errs[0]:.2e} (pieces 0.05), "
          f"{errs[1]:.2e} (0.025)")
    assert errs[0] < 1.2 * (0.05 / d_min) ** 2 / 8
    assert errs[0] / errs[1] > 3.5


def _drive(comp, n_steps, gamma, steps_per_rev=36, n_blades=2, r=None):
    dt = 2 * np.pi / steps_per_rev
    rc = 0.5 * (r[1:] + r[:-1])
    for n in range(n_steps):
        t = n * dt
        comp.inputs["ll_x0"][:] = rigid_blade_points(t, r, n_blades).ravel()
        comp.inputs["ll_x1"][:] = rigid_blade_points(t + dt, r, n_blades).ravel()
        comp.inputs["ll_gamma"][:] = gamma
        comp.inputs["probe_x"][:] = rigid_blade_points(t + 1.5 * dt, rc, n_blades).ravel()
        comp.do_step(t, dt)


def test_probes_see_the_free_wake_and_the_other_blades_bound_vortex_only():
    # Two blades, 6 stations, 12 steps of 10 degrees, h = 0.1, A's probes half a step ahead of
    # the blades (t + 1.5 dt). Expected (components/vtm/deposition.py): v_probe = the free-space
    # velocity of omega_free at the probes + the other blade's bound vortex (filament_velocity),
    # not the blade's own grid-smoothed bound vortex; that one is what the grid field adds at
    # the probes besides the other blade's (measured here up to 5 times the mean inflow, still
    # small after 12 steps; up to 0.21 of it in the developed h = 0.1 hover wake, docs/wake.md
    # "Bound vortex"). The exact free-space velocity is the Hockney convolution (float64,
    # whole grid). W's field is the Dirichlet solve of omega + bound, from which W removes the
    # bound vortex's free-space velocity: by linearity v_probe differs from the expected value
    # by the Dirichlet solve's own error of the total field at the probes, which is the bound
    # (plus the float32 transforms' ~1e-7 relative rounding).
    r = np.linspace(0.2, 1.0, 7)
    cfg = WakeConfig(n_blades=2, n_stations=6, grid_x0=-1.6, grid_y0=-1.6, grid_z0=-1.2,
                     grid_h=0.1, grid_nx=32, grid_ny=32, grid_nz=16, lattice_origin_x=-1.5,
                     lattice_origin_y=-1.5, lattice_origin_z=-1.0, lattice_spacing=0.5,
                     lattice_nx=7, lattice_ny=7, lattice_nz=4)
    assert cfg.velocity_method == "dirichlet"
    comp = WakeComponent(cfg)
    comp.initialize(0.0)
    _drive(comp, 12, 0.03, n_blades=2, r=r)
    probes = comp.inputs["probe_x"].reshape(-1, 3)
    exact = FreeSpaceVelocity(comp.grid, precision="float64", method="hockney")
    dirichlet = FreeSpaceVelocity(comp.grid, precision="float64", method="dirichlet")
    omega = comp.omega.astype(np.float64)
    total = omega + comp.bound_vorticity()
    x1 = rigid_blade_points(12 * 2 * np.pi / 36, r, 2)
    other = np.concatenate([
        filament_velocity(x1[1, :-1], x1[1, 1:], np.full(6, 0.03), probes[:6], 0.1, 0.05),
        filament_velocity(x1[0, :-1], x1[0, 1:], np.full(6, 0.03), probes[6:], 0.1, 0.05)])
    expect = velocity_at(exact.velocity(omega), omega, comp.grid, probes) + other
    solve_error = np.abs(velocity_at(dirichlet.velocities(total, (4,))[0] - exact.velocity(total),
                                     total, comp.grid, probes))
    got = comp.outputs["v_probe"].reshape(-1, 3)
    scale = np.abs(got[:, 2]).mean()
    err = np.abs(got - expect)
    print(f"v_probe against the exact free-space value: max {err.max() / scale:.2e} of the mean "
          f"inflow; the Dirichlet solve's error of the total field there "
          f"{solve_error.max() / scale:.2e}")
    assert np.all(err <= solve_error + 1e-5 * scale)
    grid_total = velocity_at(comp.velocity_field, comp.omega, comp.grid, probes)
    own = np.abs(grid_total - expect).max() / scale
    print(f"own grid-smoothed bound vortex at the probes: up to {own:.3f} of the mean inflow")
    assert own > 0.05


def test_transport_velocity_has_zero_face_divergence():
    # W's transport velocity, v = curl psi with second-order central differences: the central
    # divergence of the cell velocities, which is the divergence of the face velocities
    # (v_L + v_R)/2 of the WAF sweeps, vanishes identically (central differences commute);
    # float32 transforms leave ~1e-7 of |v|/h. The fourth-order curl leaves O(h^2 |omega|)
    # (issue 10: 2-4 %; measured 1.7-2.8 % on the h = 0.1 hover wake, docs/wake.md "Velocity").
    cfg = hover_config(0.2, n_stations=10)
    res = run_hover(cfg, revs=2)
    comp = res["component"]
    total = comp.omega + comp.bound_vorticity()
    wmax = np.sqrt((total ** 2).sum(axis=0)).max()
    h = comp.grid.h
    d2 = np.abs(central_divergence(comp.transport_velocity, h)).max() / wmax
    d4 = np.abs(central_divergence(comp.velocity_field, h)).max() / wmax
    print(f"max|div v| / max|omega|: curl order 2 {d2:.2e}, order 4 {d4:.2e}")
    assert d2 < 1e-5
    assert d4 > 1e-3


def _hover_20_revolutions(cfg, label: str, revs: int = 20):
    """run_hover at C_T = 0.02 for 20 revolutions (or revs): the largest |omega| of revolutions
    1-7 and of 8 to the end, and each inflow's largest deviation over 8 to the end from its
    mean there."""
    res = run_hover(cfg, revs=revs, ct=0.02)
    early, late = res["max_omega"][:7].max(), res["max_omega"][7:].max()
    dev = {k: np.abs(res[k][7:] / res[k][7:].mean() - 1).max() for k in ("probe", "disc")}
    print(f"{label}: max|omega| late {late:.3f} early {early:.3f}; inflow deviation probe "
          f"{dev['probe']:.4f} disc {dev['disc']:.4f}; kappa "
          f"{res['probe'][7:].mean() / res['v_i']:.3f}; {res['seconds']:.0f} s")
    return early, late, dev


#: W's configuration before the staggered scheme became the default
CELL_CENTRED = dict(transport_scheme="waf", deposit_kernel="cic", project_interval=math.pi)


@pytest.mark.parametrize("options,revs,box", [
    pytest.param(CELL_CENTRED, 20, {}, id="waf-projection-pi"),
    pytest.param({**CELL_CENTRED, "project_interval": 0.0}, 20, {}, id="waf-no-projection"),
    pytest.param({}, 40, dict(depth=4.6, half_width=2.4), id="staggered-40-revolutions"),
])
def test_hover_wake_stays_bounded_and_stationary(options, revs, box):
    # Prescribed hover rotor (3 blades, uniform Gamma on r in [0.2, 1], C_T = 0.02 so that the
    # wake reaches the bottom face 2.6 R below the disc in ~3.6 revolutions and leaves), h = 0.2,
    # 10 stations, 36 steps a revolution. Expected: no burst, i.e. max|omega| from revolution 8
    # on at most 1.5 times the start-up's (revolutions 1-7); the wake stationary: each
    # revolution's mean inflow, at the blades and over the disc, within 2 % of the mean from
    # revolution 8 on.
    # - The split WAF scheme for 20 revolutions, with its projection every pi and without it
    #   (the closed field alone). What this grid cannot show: the hub-vortex bursts the
    #   projection is kept for appear at h = 0.1 only (without projection max|omega| 80 at
    #   revolution 10; no burst at h = 0.2): scenarios/hover_wake.py, docs/wake.md
    #   "Projection". Measured: projection pi: max 1.01 / 1.46 (late / early), inflow within
    #   1.7 %; none: 2.91 / 4.61, within 0.5 %.
    # - W's default, the staggered scheme, for 40 revolutions in a box 4.6 R deep and 2.4 R
    #   wide each side: measured 3.08 / 2.13, probe 0.39 %, disc 0.46 % over revolutions 8-40.
    #   The box's width is what keeps it stationary: 1.6 R each side (0.6 R beyond the tips)
    #   lets the inflow rise by 6.4 % (probe) and 8.1 % (disc) over revolutions 8-40, 2.0 R
    #   gives 0.50 % / 0.71 % (docs/wake.md "Staggered vorticity", the hover drift).
    cfg = hover_config(0.2, n_stations=10, **box, **options)
    early, late, dev = _hover_20_revolutions(cfg, f"{options or 'staggered'}", revs)
    assert late <= 1.5 * early
    assert dev["probe"] < 0.02 and dev["disc"] < 0.02


def test_hover_wake_without_projection_has_no_burst_with_the_curl_scheme():
    # Issue 10 item 2: the hub-vortex bursts must stay away by the physics, not by the periodic
    # projection. The grid where they appear (h = 0.1, 20 stations; C_T = 0.02 as above) and a
    # box whose bottom is 4.6 R below the disc (in the 2.6 R box the wake's exit leaves a
    # transient: disc inflow 2.1 % off from revolution 8), no projection. With the split WAF
    # transport this bursts (max|omega| 229 over revolutions 8-20 and 151 over 1-7 in this
    # box, 127 in the 2.6 R one, the planar circulation of the hub vortex 11x the rotor's
    # 3 Gamma; docs/wake.md "The bursts"); the curl-form scheme keeps div_c omega where the
    # solenoidal deposit leaves it, which the gradient stretching does not. Expected: max|omega|
    # over revolutions 8-20 at most 1.5 times revolutions 1-7's, and below 3 Gamma / h^2 (a
    # cell holds at most the circulation of the vortices through it, and the strongest is the
    # hub vortex, the three blades' root vortices together: stretching does not change a
    # vortex's circulation); each revolution's inflow within 2 % of the mean of revolutions
    # 8-20 (the test). Measured: 4.84 / 4.92 (3 Gamma / h^2 = 13.1); probe 1.68 %,
    # disc 1.47 %; kappa 1.097.
    cfg = hover_config(0.1, n_stations=20, depth=4.6, project_interval=0.0,
                       transport_scheme="curl", deposit_kernel="solenoidal")
    early, late, dev = _hover_20_revolutions(cfg, "curl scheme, no projection, h = 0.1")
    _assert_no_burst_and_stationary(early, late, dev)


def test_hover_wake_has_no_burst_with_the_staggered_scheme():
    # The same with W's default, the face-centred field (docs/wake.md "Staggered vorticity"),
    # which has no projection to turn off: free + bound vortex have no divergence at all, and
    # the curl form cannot create circulation through a plane. In the test's 2.6 R box (h =
    # 0.1, 20 stations, C_T = 0.02). Measured: max|omega| 4.14 / 4.52 (revolutions 8-20 / 1-7),
    # probe 0.87 %, disc 0.66 %, kappa 1.103. In a box 4.6 R deep and 2.4 R wide each side
    # (2.2 times the cells), over 32 revolutions: probe 0.56 %, disc 0.60 % over revolutions
    # 8-32 (1.6 R wide: 3.3 % / 4.1 %, the narrow box's drift).
    cfg = hover_config(0.1, n_stations=20)
    early, late, dev = _hover_20_revolutions(cfg, "staggered scheme, h = 0.1")
    _assert_no_burst_and_stationary(early, late, dev)


def _assert_no_burst_and_stationary(early, late, dev):
    gamma = 2.0 * math.pi * 0.02 / (3 * (1.0 - 0.2 ** 2))   # run_hover's blade circulation
    assert late <= 1.5 * early
    assert late < 3.0 * gamma / 0.1 ** 2
    assert dev["probe"] < 0.02 and dev["disc"] < 0.02
