"""Tests of component W (components/wake/component.py): ports and lifecycle, configuration
errors, CFL sub-stepping, external convection, state save/restore, and a prescribed hovering
rotor against momentum theory."""

import dataclasses
import os

import numpy as np
import pytest

from components.common import ComponentError
from components.rotor import rigid_blade_points
from components.vtm.deposition import deposit_filaments
from components.vtm.staggered import StaggeredVorticity
from components.wake import WakeComponent, WakeConfig

# A small grid around the disc (h = 0.1): x, y in [-1.2, 1.2], z in [-0.8, 0.8]; the lattice
# (x, y in [-1.25, 1.25], z in [-0.75, 0.75]) covers every cell centre, and every node's
# averaging cube overlaps the grid, so no node needs the (slow) direct Biot-Savart sum
SMALL = dict(grid_x0=-1.2, grid_y0=-1.2, grid_z0=-0.8, grid_h=0.1, grid_nx=24, grid_ny=24,
             grid_nz=16, lattice_origin_x=-1.25, lattice_origin_y=-1.25, lattice_origin_z=-0.75,
             lattice_spacing=0.5, lattice_nx=6, lattice_ny=6, lattice_nz=4, n_blades=2,
             n_stations=4)


def small(**kw):
    return WakeConfig(**{**SMALL, **kw})


def ring(comp, gamma=0.1, radius=0.5, centre=(0.0, 0.0, 0.0), n=200):
    """A vortex ring in a plane z = const, circulation +gamma about +z (self-induced motion +z),
    in the representation comp's transport scheme holds: a face field (StaggeredVorticity,
    staggered deposit) for "staggered", a cell field (solenoidal deposit) for the others."""
    th = np.linspace(0, 2 * np.pi, n + 1)
    p = np.stack([radius * np.cos(th), radius * np.sin(th), 0 * th], 1) + np.asarray(centre)
    if comp.config.transport_scheme == "staggered":
        field = StaggeredVorticity(comp.grid)
        deposit_filaments(field, comp.grid, p[:-1], p[1:], np.full(n, gamma), kernel="staggered")
        return field
    omega = comp.grid.zeros()
    deposit_filaments(omega, comp.grid, p[:-1], p[1:], np.full(n, gamma))
    return omega


def start_with(comp, field):
    """comp initialised at t = 0 holding ``field`` (what ``ring`` returns)."""
    comp.initialize(0.0)
    st = comp.get_state()
    if isinstance(field, StaggeredVorticity):
        st["solver"]["faces"] = field.get_state()
        field = field.cells()
    st["omega"] = field
    del st["outputs"]
    comp.set_state(st)


#: W's configuration before the staggered scheme became the default (split WAF, CIC deposit,
#: the curl v projection every half revolution)
CELL_CENTRED = dict(transport_scheme="waf", deposit_kernel="cic", project_interval=np.pi)
#: the transport schemes a component-level test runs with: W's default and the split WAF one
SCHEMES = [pytest.param(dict(), id="staggered"), pytest.param(CELL_CENTRED, id="waf")]


def centroid(comp):
    mag = np.sqrt((comp.omega ** 2).sum(axis=0))
    c = comp.grid.centres()
    return (c * mag).reshape(3, -1).sum(axis=1) / mag.sum()


def test_ports_and_lifecycle():
    cfg = small()
    ports = {p.name: p for p in WakeComponent.ports(cfg)}
    P, Q, L = 2 * 4, 2 * 5, 6 * 6 * 4
    expect = {"ll_x0": (3 * Q, "input"), "ll_x1": (3 * Q, "input"), "ll_gamma": (P, "input"),
              "probe_x": (3 * P, "input"), "v_ext": (3 * L, "input"),
              "v_probe": (3 * P, "output"), "v_lattice": (3 * L, "output")}
    assert {k: (p.size, p.causality) for k, p in ports.items()} == expect
    assert WakeComponent.kind == "Wake"
    structural = {f.name for f in dataclasses.fields(WakeConfig) if f.metadata["structural"]}
    assert {"n_blades", "n_stations", "lattice_nx", "lattice_spacing"} <= structural
    comp = WakeComponent(cfg)
    comp.initialize(2.0)
    assert comp.time == 2.0
    assert all(np.all(v == 0) for v in comp.outputs.values())
    # no circulation: the wake stays empty (no source, no free stream)
    comp.do_step(2.0, 0.1)
    assert comp.time == pytest.approx(2.1)
    assert np.all(comp.omega == 0) and np.all(comp.outputs["v_probe"] == 0)
    # defaults are valid and contain the disc
    WakeComponent.validate_config(WakeConfig())


@pytest.mark.parametrize("field,value,match", [
    ("grid_h", 0.0, "grid_h=0.0"),
    ("grid_h", -0.1, "grid_h=-0.1"),
    ("lattice_spacing", 0.0, "lattice_spacing=0.0"),
    ("grid_nz", 7, "grid_nz=7"),
    ("grid_x0", -0.9, "grid_x0=-0.9"),      # disc edge x = -1 outside
    ("grid_z0", 0.05, "grid_z0=0.05"),      # disc plane z = 0 below the grid
    ("grid_ny", 20, "grid_ny=20"),          # y up to 0.8 < 1
    ("limiter", "bogus", "limiter='bogus'"),
    ("cfl", 1.5, "cfl=1.5"),
    ("max_substeps", 0, "max_substeps=0"),
    ("velocity_curl_order", 3, "curl_order=3"),
])
def test_invalid_configuration_names_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        WakeComponent(small(**{field: value}))


def test_external_convection_needs_lattice_over_grid():
    # v_ext is zero outside the lattice box, so convecting by it needs the box to cover the grid:
    # a W whose lattice does not is fine while v_ext is zero (levels 2, 3) and refuses, naming
    # the axis, the first step at which it is not
    comp = WakeComponent(small(lattice_origin_x=-1.0))
    comp.initialize()
    comp.do_step(0.0, 0.1)
    comp.inputs["v_ext"][:] = 0.01
    with pytest.raises(ComponentError, match=r"does not cover W's cell centres along x \(centres"):
        comp.do_step(0.1, 0.1)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_cfl_substepping_matches_small_steps(scheme):
    # A vortex ring (Gamma 0.1, radius 0.5) in the free stream mu = 0.3: one communication step
    # dt = 1 needs ceil(max|v| dt / (cfl h)) = 8 sub-steps (|v| ~ 0.3 + 0.07), the result must be
    # finite and agree with the same integration in small steps. References: 20 steps of 0.05
    # and 40 of 0.025 (each a single sub-step). The ring moves with the free stream (its
    # self-induced speed is along +z): x_c = -mu t. The |omega|-weighted centroid is not an
    # invariant of a limited scheme; pure advection of this ring by the transport alone at
    # -mu gives -0.2943 (WAF, 0.06 h short; the staggered scheme's runs end 0.086 h short, its
    # reconstruction's start-up lag, test_external_velocity_convects_the_wake), so the
    # centroids are required within 0.1 h of -0.3 and within 0.05 h of each other.
    cfg = small(mu=0.3, **scheme)
    runs = {}
    # the staggered scheme's unsplit Courant limit (2 sum |v_i| dt / h <= cfl) halves the step
    # each reference needs to be one sub-step
    fine_dt = 0.025 if cfg.transport_scheme == "staggered" else 0.05
    for dt, n in ((1.0, 1), (fine_dt, round(1 / fine_dt)), (fine_dt / 2, round(2 / fine_dt))):
        comp = WakeComponent(cfg)
        start_with(comp, ring(comp))
        c0 = centroid(comp)
        for k in range(n):
            comp.do_step(dt * k, dt)
        runs[dt] = (comp, centroid(comp) - c0)
    big, fine, finer = (runs[dt][0] for dt in runs)
    assert big.diagnostics["substeps"] >= 7
    assert fine.diagnostics["max_substeps_used"] == 1
    assert np.all(np.isfinite(big.omega))
    h = cfg.grid_h
    for dt, (_, shift) in runs.items():
        assert abs(shift[0] + 0.3) < 0.1 * h, (dt, shift)
    assert abs(runs[1.0][1][0] - runs[fine_dt][1][0]) < 0.05 * h
    # L2 distance to the finest run: the sub-stepped big step must be within the scheme's
    # time-step error (WAF, Courant 0.47: measured 0.031, 0.007 for the Courant-0.19 run;
    # staggered: 0.005 and 0.001) and the smaller step closer: convergence, not a coincidence.
    norm = np.linalg.norm(finer.omega)
    e_big = np.linalg.norm(big.omega - finer.omega) / norm
    e_fine = np.linalg.norm(fine.omega - finer.omega) / norm
    print(f"CFL: sub-steps {big.diagnostics['substeps']}, e_big {e_big:.4f}, "
          f"e_fine {e_fine:.4f}, shifts {[round(v[1][0], 4) for v in runs.values()]}")
    assert e_fine < e_big < 0.1
    # too many sub-steps needed: refuse, naming the time
    capped = WakeComponent(small(mu=0.3, max_substeps=2, **scheme))
    start_with(capped, ring(capped))
    with pytest.raises(ComponentError, match=r"t=0\b.*max_substeps=2"):
        capped.do_step(0.0, 1.0)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_external_velocity_convects_the_wake(scheme):
    # A uniform v_ext = (0, 0, -0.2) on the lattice, spread to the grid, must convect omega_W
    # (levels 0, 1 connect V's v_lattice to it), and v_ext = 0 (levels 2, 3: unconnected) must
    # leave the ring put. A weak ring (Gamma = 1e-3, self-induced speed ~ 4e-4) isolates the
    # external convection: with v_ext the run must equal pure advection of the ring by the
    # transport at (0, 0, -0.2) (centroid shift -0.1986 for T = 1, the limited-WAF value of
    # -0.2; see the CFL test), without it the ring must stay put; both to within the
    # self-induced drift 4e-4 T plus rounding.
    T = 1.0
    shifts = {}
    for flag in (True, False):
        comp = WakeComponent(small(**scheme))
        start_with(comp, ring(comp, gamma=1e-3))
        comp.inputs["v_ext"].reshape(-1, 3)[:, 2] = -0.2 if flag else 0.0
        c0 = centroid(comp)
        for n in range(5):
            comp.do_step(0.2 * n, 0.2 * T)
        shifts[flag] = centroid(comp) - c0
    ref = WakeComponent(small(**scheme))
    start_with(ref, ring(ref, gamma=1e-3))
    vel = ref.grid.zeros()
    vel[2] = -0.2
    c0 = centroid(ref)
    for _ in range(5):
        if ref.solver.faces is None:
            ref.solver.transport.advect(ref.omega, vel, 0.2 * T)
        else:
            ref.solver.transport.step_staggered(ref.solver.faces, vel, 0.2 * T)
            ref.solver.faces.cells(ref.omega)
    pure = centroid(ref)[2] - c0[2]
    print(f"external convection: on {shifts[True][2]:.5f}, off {shifts[False][2]:.5f}, "
          f"pure advection {pure:.5f}")
    # the transport alone: WAF moves the ring's centroid by -0.2001; the staggered scheme's MUSCL
    # reconstruction shifts a two-cell (CIC-wide) profile back by a fraction of a cell while it
    # adjusts to its travelling shape, then carries it at the flow's speed (the same
    # reconstruction and Heun steps in 1-D, a hat centred on a face: 0.041 cells behind after
    # 2 cells of travel, 0.046 after 10, the speed then exact to 0.2 % over 100 cells; here
    # -0.1958, 0.042 h behind)
    assert abs(pure + 0.2) < (0.05 if ref.solver.faces is not None else 0.02) * 0.1
    assert abs(shifts[True][2] - pure) < 1e-3
    assert abs(shifts[False][2]) < 1e-3


def prescribed_rotor(n_blades, n_stations, r_root):
    r_nodes = np.linspace(r_root, 1.0, n_stations + 1)
    r_col = 0.5 * (r_nodes[1:] + r_nodes[:-1])

    def nodes(psi, r):
        return rigid_blade_points(psi, r, n_blades)
    return r_nodes, r_col, nodes


def drive(comp, nodes, r_nodes, r_col, gamma, t, dt):
    comp.inputs["ll_x0"][:] = nodes(t, r_nodes).ravel()
    comp.inputs["ll_x1"][:] = nodes(t + dt, r_nodes).ravel()
    comp.inputs["ll_gamma"][:] = gamma
    comp.inputs["probe_x"][:] = nodes(t + dt, r_col).ravel()
    comp.do_step(t, dt)


def test_state_save_restore_and_errors(tmp_path):
    cfg = small(snapshot_dir=str(tmp_path / "snap"), snapshot_every=2)
    comp = WakeComponent(cfg)
    comp.initialize(0.0)
    r_nodes, r_col, nodes = prescribed_rotor(2, 4, 0.2)
    dt = 2 * np.pi / 24
    for n in range(3):
        drive(comp, nodes, r_nodes, r_col, 0.05, n * dt, dt)
    saved = comp.get_state()
    for n in range(3, 5):
        drive(comp, nodes, r_nodes, r_col, 0.05, n * dt, dt)
    ref = {k: v.copy() for k, v in comp.outputs.items()}
    ref_omega = comp.omega.copy()
    comp.set_state(saved)
    assert comp.time == pytest.approx(3 * dt)
    for n in range(3, 5):
        drive(comp, nodes, r_nodes, r_col, 0.05, n * dt, dt)
    np.testing.assert_array_equal(comp.omega, ref_omega)
    for k in ref:
        np.testing.assert_array_equal(comp.outputs[k], ref[k])
    assert sorted(os.listdir(tmp_path / "snap")) == ["wake_000002.vti", "wake_000004.vti"]
    text = (tmp_path / "snap" / "wake_000004.vti").read_bytes()[:4000]
    for name in (b'"omega"', b'"omega_magnitude"', b'"velocity"'):
        assert name in text
    # run-time errors name the time
    comp.inputs["ll_gamma"][1] = np.nan
    with pytest.raises(ComponentError, match=r"t=.*ll_gamma\[2\]"):
        comp.do_step(5 * dt, dt)
    comp.inputs["ll_gamma"][1] = 0.05
    bad = comp.get_state()
    bad["omega"][0, 5, 5, 5] = np.inf
    del bad["outputs"]
    with pytest.raises(ComponentError, match="t="):
        comp.set_state(bad)
        comp.do_step(5 * dt, dt)


def test_hover_downwash_against_momentum_theory():
    # Prescribed 3-blade rotor, uniform bound circulation Gamma on r in [0.2, 1], hover (mu = 0),
    # 4 revolutions, 36 steps per revolution (the tip moves 1.7 cells per step), h = 0.1.
    # Kutta-Joukowski: dT/dr = N rho (Omega r) Gamma, so C_T = N Gamma (1 - r0^2) / (2 pi);
    # momentum theory: v_i = sqrt(C_T / 2). Gamma is chosen for C_T = 0.02 (v_i = 0.1, so the
    # wake reaches ~2.5 R below the disc in 4 revolutions, the bottom of the grid).
    # Measured: the disc-area mean of -v_z over r in [r0, 1] (all azimuths, averaged over the
    # last revolution) is v_i times an induced-velocity factor kappa. Momentum theory is the
    # ideal (minimum-inflow) value, kappa = 1; real wakes of few blades give kappa ~ 1.1-1.2
    # (tip loss, wake contraction to ~0.8 R; Leishman, Principles of Helicopter Aerodynamics,
    # ch. 2-3), and the start-up is not over after 4 revolutions: the rolled-up starting vortex
    # is still in the grid, about 2 R below the disc, adding several per cent of downwash, while
    # the outflow face 2.5 R below truncates the far wake (a semi-infinite cylinder cut at L
    # keeps L / sqrt(L^2 + R^2) = 0.93 of its disc-centre velocity). Band: 0.9 <= kappa <= 1.35.
    # Measured 1.05 here; 1.03 after 8 revolutions (dev run, docs/wake.md): settled.
    N, S, r0 = 3, 8, 0.2
    CT = 0.02
    gamma = 2 * np.pi * CT / (N * (1 - r0 ** 2))
    v_i = np.sqrt(CT / 2)
    cfg = WakeConfig(n_blades=N, n_stations=S, grid_x0=-1.6, grid_y0=-1.6, grid_z0=-2.5,
                     grid_h=0.1, grid_nx=32, grid_ny=32, grid_nz=30, lattice_origin_x=-1.5,
                     lattice_origin_y=-1.5, lattice_origin_z=-2.5, lattice_spacing=0.5,
                     lattice_nx=7, lattice_ny=7, lattice_nz=7)
    comp = WakeComponent(cfg)
    comp.initialize(0.0)
    r_nodes, r_col, nodes = prescribed_rotor(N, S, r0)
    steps = 36
    dt = 2 * np.pi / steps
    rr = np.linspace(r0, 1.0, 17)
    rr = 0.5 * (rr[1:] + rr[:-1])
    pp = np.linspace(0, 2 * np.pi, 36, endpoint=False)
    RR, PP = np.meshgrid(rr, pp)
    disc = np.stack([RR.ravel() * np.cos(PP.ravel()), RR.ravel() * np.sin(PP.ravel()),
                     0 * RR.ravel()], 1)
    vz_disc, vz_probe = [], []
    for n in range(4 * steps):
        drive(comp, nodes, r_nodes, r_col, gamma, n * dt, dt)
        if n >= 3 * steps:
            vz_disc.append(comp.induced_velocity(disc)[:, 2].reshape(RR.shape).mean(axis=0))
            vz_probe.append(comp.outputs["v_probe"].reshape(N, S, 3)[..., 2].mean())
    vz_r = np.mean(vz_disc, axis=0)
    kappa = -np.sum(vz_r * rr) / np.sum(rr) / v_i   # area weights r dr on equal dr
    prof = np.array2string(vz_r / v_i, precision=3, max_line_width=400)
    print(f"hover: kappa = {kappa:.3f}, v_z(r)/v_i = {prof}, "
          f"blade-mean v_z/v_i = {np.mean(vz_probe) / v_i:.3f}")
    assert 0.9 <= kappa <= 1.35, kappa
    # downwash everywhere on the blade annulus and at the blades themselves
    assert np.all(vz_r < 0)
    assert np.mean(vz_probe) < 0
    assert comp.diagnostics["lost_abs"] == 0.0
    assert comp.diagnostics["closure_gap"] < 1e-12


def test_wake_velocity_on_the_lattice_is_continuous_across_the_grid_edge():
    # V's grid reaches beyond W's (issue 10 item 3): with lattice_far_field, W's v_lattice must
    # be W's free-space velocity there, not zero, and must not jump at W's grid faces. A ring
    # (Gamma 0.1, radius 0.4) at x = 0.6, 0.4 R inside the face x = 1.2 of the small grid; a
    # lattice line (y = 0.6, z = 0.4, at least 0.4 R from the ring) of spacing 0.1 from x = 0
    # to 3 crosses that face. Reference: the exact direct Biot-Savart sum of the same cell
    # vorticity at the nodes (theta = 0), independent of the grid solve. Inside, v_lattice is
    # the cube mean of the FFT solve (the mean differs from the point value by s^2/24 lap v,
    # and the solve from the midpoint-rule sum by O(h^2)); beyond the face it is the treecode
    # (4e-4 relative); across the face the two are blended over one spacing.
    from components.vtm.biot_savart import induced_velocity_direct

    cfg = small(lattice_origin_x=0.0, lattice_origin_y=0.6, lattice_origin_z=0.4,
                lattice_spacing=0.1, lattice_nx=31, lattice_ny=2, lattice_nz=2,
                lattice_far_field=True, **CELL_CENTRED)
    # no transport step is taken: the cell-centred configuration only gives the ring of the
    # solenoidal kernel, on which the numbers below were measured
    comp = WakeComponent(cfg)
    start_with(comp, ring(comp, gamma=0.1, radius=0.4, centre=(0.6, 0.0, 0.0)))
    v_lat = comp.outputs["v_lattice"].reshape(31, 2, 2, 3)[:, 0, 0]
    nodes = comp.lattice.nodes().reshape(31, 2, 2, 3)[:, 0, 0]
    v_bs = induced_velocity_direct(comp.omega, comp.grid, nodes, theta=0.0)
    scale = np.abs(v_bs).max()
    err = np.abs(v_lat - v_bs).max(axis=1) / scale
    outside = nodes[:, 0] > 1.2 + 0.05
    far = np.abs(v_lat[-1] - v_bs[-1]).max() / np.abs(v_bs[-1]).max()
    print(f"edge: max err inside {err[~outside].max():.2e}, outside {err[outside].max():.2e}, "
          f"far node {far:.2e}")
    # beyond the grid: the Biot-Savart velocity (treecode), not zero, to the far end
    assert err[outside].max() < 1e-3
    assert far < 1e-3
    # everywhere on the line, inside and across the face: within 2 % of the exact sum
    assert err.max() < 0.02
    # continuity: the error does not step at the face (node-to-node change of v_lat - v_bs
    # over the four intervals around it). Measured: 0.88 % of the line's maximum, all of it at
    # the node on the face, where the grid solve interpolated to the point is itself 1.5 % off
    # (the half-cell layer); below 0.42 % elsewhere inside. Before (partial-cube mean, then 0 beyond
    # the grid): a step of 24 %.
    face = int(np.argmin(np.abs(nodes[:, 0] - 1.2)))
    step = np.abs(np.diff((v_lat - v_bs)[face - 2:face + 3], axis=0)).max() / scale
    print(f"edge: error step at the face {step:.2e}")
    assert step < 0.01


@pytest.mark.parametrize("scheme", SCHEMES)
def test_outflow_diagnostic_counts_the_vorticity_that_leaves(scheme):
    # A weak ring (Gamma 1e-3: self-induced speed 4e-4, negligible) carried out of the small
    # grid through its rear face by the free stream mu = 0.3 (2 R of travel from x = 0.5 to
    # beyond x = -1.2): what the box loses must be what the outflow diagnostic counts. Measured
    # 1.048 of the initial integral of |omega| with WAF (0.962 with the staggered scheme): while
    # the ring is inside, that integral holds to 0.3 %; when the ring reaches the outflow face
    # it grows by up to 10 % in the boundary cells (the outflow face's own artefact,
    # docs/wake_transport.md) before leaving, and the diagnostic counts what leaves; tolerance
    # 10 %.
    comp = WakeComponent(small(mu=0.3, **scheme))
    start_with(comp, ring(comp, gamma=1e-3, radius=0.3, centre=(0.5, 0.0, 0.0)))
    l1 = np.sqrt((comp.omega ** 2).sum(axis=0)).sum() * comp.grid.cell_volume
    for n in range(10):
        comp.do_step(n * 1.0, 1.0)
    left = np.sqrt((comp.omega ** 2).sum(axis=0)).sum() * comp.grid.cell_volume
    out = comp.solver.outflow_abs
    print(f"outflow: initial {l1:.4e}, left in box {left:.4e}, counted out {out:.4e}")
    assert left < 0.01 * l1
    assert abs(out / l1 - 1.0) < 0.10


def test_default_grids_hold_the_lattice_and_the_lattice_covers_them():
    # issue 10 item 3: W's velocity must reach V wherever V's grid is, and V's reach W. The
    # lattice carries both ways; lattice_to_grid gives 0 outside the lattice's box, and a node
    # outside a grid costs a far-field treecode evaluation a step. Expected (by construction of
    # the defaults and of the demo's grids): every cell centre of W's and V's grids inside the
    # lattice's box and every node inside both grids, so no cell sees a jump to zero and no
    # node needs the far field; and W's v_lattice at the outermost nodes is the mean over the
    # part of the cube inside the grid, continuous up to the face (the test above, with the
    # far field, covers lattices that reach beyond the grid).
    import tomllib
    from pathlib import Path

    from components.vortex import VortexComponent, VortexConfig
    from components.vtm.grid import Grid, lattice_fits

    quick = tomllib.loads((Path(__file__).parents[2] / "scenarios" / "quick.toml").read_text())
    for cfg in (WakeConfig(), VortexConfig(), WakeConfig(**quick["wake"]),
                VortexConfig(**quick["vortex"])):
        g = Grid((cfg.grid_x0, cfg.grid_y0, cfg.grid_z0), cfg.grid_h,
                 (cfg.grid_nx, cfg.grid_ny, cfg.grid_nz))
        assert lattice_fits(g, cfg.exchange_lattice()) == ([], []), cfg
    # a free V whose grid reaches beyond the lattice is refused, naming the axis
    with pytest.raises(ComponentError, match="cover V's cell centres.*along x"):
        VortexComponent(VortexConfig(free=True, grid_x0=-9.0, grid_nx=100)).initialize(0.0)
