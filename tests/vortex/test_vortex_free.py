"""Component V in free mode (level 0): Eq. 15 in perturbation form about the undisturbed vortex.

Sources: the undisturbed straight vortex of Eq. 21 aligned with the free stream is an exact
steady solution of Eq. 15 (its self-induced velocity is azimuthal, so v.grad omega =
omega.grad v = 0, and -mu x_hat is along its axis); in a uniform cross-flow u the exact solution
is the rigid translation omega0(x - u t) (Galilean invariance). Numbers measured for the record
are in docs/vortex.md.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from components.common import ComponentError
from components.vortex import VortexComponent, VortexConfig, profiles
from components.vortex.perturbation import cell_average_profile
from components.vtm.grid import Grid

RC, VC = 0.4484, 0.0857


def disc_probes(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(0.01, 1.0, n))
    th = rng.uniform(0.0, 2.0 * np.pi, n)
    return np.stack([r * np.cos(th), r * np.sin(th), np.zeros(n)], axis=1)


def test_undisturbed_free_vortex_stays_exactly_steady_for_20_revolutions():
    # V's default (coarse) grid, h = 0.15: the core (r_c = 0.45) spans 3 cells. Transporting
    # omega_V itself would diffuse/steepen it (measured, docs/vortex.md: peak +5 % after 5
    # revolutions, +127 % after 20); the perturbation form carries omega0 analytically and its
    # source vanishes when u' = 0, so the undisturbed vortex is an exact discrete steady state.
    cfg = VortexConfig(free=True, mu=0.05)
    comp = VortexComponent(cfg)
    pts = disc_probes(cfg.n_probes)
    comp.inputs["probe_x"][:] = pts.ravel()
    comp.initialize(0.0)
    w_total = comp.reference.omega0(comp.axis_point(0.0)) + comp.delta
    peak0 = np.max(np.abs(w_total[0]))
    t_end = 40.0 * np.pi  # 20 revolutions of rotor time
    n_macro = 20
    for n in range(n_macro):
        comp.do_step(n * t_end / n_macro, t_end / n_macro)
    assert comp.t == pytest.approx(t_end)
    drift = np.hypot(comp.outputs["core_y"], comp.outputs["core_z"])
    assert np.max(drift) < 0.01  # brief: drift below 0.01 R (measured ~1e-16)
    w_total = comp.reference.omega0(comp.axis_point(comp.t)) + comp.delta
    assert abs(np.max(np.abs(w_total[0])) / peak0 - 1.0) < 0.01  # measured 0
    # the disc sees Eq. 21 exactly: the truncation of the ln r circulation never enters
    expect = profiles.vortex_velocity(pts, profiles.make_profile("mccormick", RC, VC), 1)
    np.testing.assert_allclose(comp.outputs["v_probe"].reshape(-1, 3), expect, rtol=0,
                               atol=1e-16)


def test_discrete_scheme_itself_keeps_the_undisturbed_vortex():
    # Same as above with the shortcut for delta = 0, u' = 0 switched off: two revolutions of real
    # sub-steps (transport by -mu x_hat + v0, Poisson solve, source) leave delta = 0 exactly,
    # because every term of the perturbation equation is linear in (delta, u').
    comp = VortexComponent(VortexConfig(free=True, mu=0.05))
    comp.initialize(0.0)
    comp.steady_shortcut = False
    comp.do_step(0.0, 4.0 * np.pi)
    assert comp.n_substeps >= 9  # CFL 0.8 at max |v| = v_c: dt_sub = 1.40
    assert np.max(np.abs(comp.delta)) == 0.0


def _cross_flow_component(u_ext, sense: str = "positive", reference_motion: str = "ends",
                          **config):
    # A cube of side 4.8 around the vortex at h = 0.15 (V's default spacing), the exchange
    # lattice covering every cell, mu = 0.05 along the axis; u_ext: the external velocity, a
    # 3-vector (uniform) or a function of the lattice nodes (n, 3) -> (n, 3).
    cfg = VortexConfig(sense=sense, free=True, mu=0.05, grid_x0=-2.4, grid_y0=-2.4, grid_z0=-2.4,
                       grid_h=0.15, grid_nx=32, grid_ny=32, grid_nz=32, lattice_origin_x=-2.5,
                       lattice_origin_y=-2.5, lattice_origin_z=-2.5, lattice_spacing=0.5,
                       lattice_nx=11, lattice_ny=11, lattice_nz=11, n_probes=20,
                       reference_motion=reference_motion, **config)
    comp = VortexComponent(cfg)
    comp.inputs["probe_x"][:] = disc_probes(cfg.n_probes).ravel()
    comp.initialize(0.0)
    nodes = comp.lattice_nodes
    values = u_ext(nodes) if callable(u_ext) else np.tile(np.asarray(u_ext, float), (len(nodes), 1))
    comp.inputs["v_ext"][:] = values.ravel()
    return comp


def test_uniform_cross_flow_translates_the_whole_vortex():
    # Exact (Galilean invariance): in a uniform cross-flow u the solution is the rigid
    # translation omega0(x - u t) of the whole infinite vortex. V's reference vortex translates
    # with the external velocity where the axis leaves the grid, for a uniform field u itself, so
    # the perturbation equation sees u' = 0 and delta stays 0 to round-off: the core moves at u
    # at every station, the far field is the translated undisturbed vortex, and the disc sees
    # Eq. 21 about the translated axis. Five revolutions, oblique u = (0, 0.012, 0.016)
    # (|u| = 0.02, the displacement 0.63 R = 1.4 r_c).
    u = np.array([0.0, 0.012, 0.016])
    t_end, n_macro = 10.0 * np.pi, 20
    comp = _cross_flow_component(u)
    for n in range(n_macro):
        comp.do_step(n * t_end / n_macro, t_end / n_macro)
    d = u * t_end
    moved = np.stack([comp.outputs["core_y"], comp.outputs["core_z"]], axis=1)
    # brief: within 2 % of u t, as a vector. What is left is the centroid estimate itself on
    # cell averages at h = 0.15 (docs/vortex.md: within 0.2 % beyond 0.05 R), measured 0.024 %.
    err = np.linalg.norm(moved - d[1:], axis=1) / np.linalg.norm(d)
    assert np.all(err <= 0.002), err
    np.testing.assert_allclose(comp.axis_point(comp.t)[1:], d[1:], rtol=1e-12)
    # far field and everywhere else: delta is round-off (scale: peak omega0 = 0.26)
    assert np.max(np.abs(comp.delta)) < 1e-14
    prof = profiles.make_profile("mccormick", RC, VC)
    expect = profiles.vortex_velocity(comp.inputs["probe_x"].reshape(-1, 3), prof, 1, d)
    np.testing.assert_allclose(comp.outputs["v_probe"].reshape(-1, 3), expect, rtol=0,
                               atol=1e-15)


@pytest.mark.parametrize("frozen", [True, False])
def test_vortex_across_the_flight_path_is_a_configuration(frozen):
    # Axis along y through (0, 0, -0.3): the free stream (-mu, 0, 0) is normal to it and sweeps
    # it downstream rigidly (exact for both modes); free, a uniform v_ext = (0, 0, 0.01) adds
    # its own translation (Galilean invariance). The stations are then planes y = const and the
    # core centre is sought in x and z: after t = 10 it is at (-mu t, y_k, -0.3 + 0.01 t).
    # The exchange lattice covers V's whole grid (the default before 2026-12-15, given here),
    # so the flow is uniform over all of the vortex V holds (beyond a lattice V receives
    # nothing, and the tail of omega0 there would stay behind). Free, the reference translates
    # with the flow at both ends ('upstream' for an axis across the stream), so the uniform
    # flow moves the whole infinite vortex, the exact answer.
    mu, u_z, t_end = 0.05, 0.01, 10.0
    comp = VortexComponent(VortexConfig(free=not frozen, mu=mu, axis_dx=0.0, axis_dy=1.0,
                                        reference_motion="upstream",
                                        grid_x0=-5.25, grid_y0=-1.65, grid_z0=-2.55,
                                        grid_nx=70, grid_ny=22, grid_nz=24,
                                        axis_z0=-0.3, lattice_origin_x=-5.5,
                                        lattice_origin_y=-2.0, lattice_origin_z=-3.0,
                                        lattice_spacing=0.5, lattice_nx=23, lattice_ny=9,
                                        lattice_nz=10))
    comp.initialize(0.0)
    if not frozen:
        comp.inputs["v_ext"][2::3] = u_z
    for n in range(10):
        comp.do_step(n * t_end / 10, t_end / 10)
    assert comp.station_axis == 1
    np.testing.assert_allclose(comp.stations, [-0.825, 0.0, 0.825])
    expect = np.array([-mu * t_end, 0.0, -0.3 + (0.0 if frozen else u_z * t_end)])
    np.testing.assert_allclose(comp.outputs["core_y"], comp.stations, rtol=0, atol=1e-15)
    # free: the centroid estimate on cell averages (0.2 % of the displacement 0.51 R beyond
    # 0.05 R, docs/vortex.md), frozen: exact
    tol = 1e-15 if frozen else 0.002 * np.hypot(mu, u_z) * t_end
    for name, c in (("core_x", 0), ("core_z", 2)):
        np.testing.assert_allclose(comp.outputs[name], expect[c], rtol=0, atol=tol, err_msg=name)
    prof = profiles.make_profile("mccormick", RC, VC)
    pts = disc_probes(comp.config.n_probes)
    comp.inputs["probe_x"][:] = pts.ravel()
    comp._update_outputs()
    np.testing.assert_allclose(comp.outputs["v_probe"].reshape(-1, 3),
                               profiles.vortex_velocity(pts, prof, 1, expect,
                                                        np.array([0.0, 1.0, 0.0])),
                               rtol=0, atol=1e-14)


def test_uniform_cross_flow_with_a_fixed_reference_moves_the_core_through_delta():
    # reference_motion = "fixed": the reference stays, delta must carry the whole displacement
    # (the perturbation source Q, WAF transport of delta and the midpoint predictor), which
    # tests the solver that carries every non-uniform displacement. Exact: omega0(x - u t),
    # u = (0, 0, 0.02), but the vortex outside the grid is not displaced, which bends the core
    # sideways at a rate growing like t (docs/vortex.md); short run, t = 2. Measured at the
    # middle station x = 0: z 0.0395 (-1.2 %), y 0.00046 (1.1 % of u t). On the cell transport
    # (the far-field bound below is WAF's TVD property); the default staggered transport:
    # test_vortex_staggered.py.
    u_perp, t_end = 0.02, 2.0
    comp = _cross_flow_component([0.0, 0.0, u_perp], reference_motion="fixed",
                                 transport_scheme="waf")
    comp.do_step(0.0, t_end)
    mid = int(np.argmin(np.abs(comp.stations)))
    assert comp.station_axis == 0 and comp.stations[mid] == pytest.approx(0.0, abs=1e-12)
    moved = np.array([comp.outputs["core_y"][mid], comp.outputs["core_z"][mid]])
    expected = np.array([0.0, u_perp * t_end])
    # brief: the core moves at u_perp within 2 % (as a vector: the sideways drift counts)
    assert np.linalg.norm(moved - expected) <= 0.02 * u_perp * t_end

    # Far field: away from the core the vorticity is the undisturbed vortex, translated.
    # Bound: inflow ghosts hold the undisturbed vortex, so the error there can be as large as
    # the exact perturbation omega0(x - d) - omega0(x) on the grid boundary (WAF is TVD: it adds
    # no new extrema); transverse vorticity (tilting) stays at round-off level of the same scale.
    g = comp.grid
    prof = profiles.make_profile("mccormick", RC, VC)
    d = np.array([0.0, 0.0, u_perp * t_end])
    axis = np.array([1.0, 0.0, 0.0])
    w_now = comp.reference.omega0(comp.axis_point(comp.t)) + comp.delta
    w_disp = -cell_average_profile(g, d, axis, prof.vorticity)
    w_und = -cell_average_profile(g, np.zeros(3), axis, prof.vorticity)
    cen = np.moveaxis(g.centres(), 0, -1)
    far = (np.hypot(cen[..., 1], cen[..., 2] - d[2]) >= 1.5) & (np.abs(cen[..., 0]) < 1.0)
    boundary = np.zeros(g.shape, dtype=bool)
    boundary[:, [0, -1], :] = True
    boundary[:, :, [0, -1]] = True
    bound = np.max(np.abs(w_disp - w_und)[boundary])
    assert np.max(np.abs(w_now[0] - w_disp)[far]) <= bound
    assert np.max(np.abs(w_now[1:, far])) <= bound


def test_reference_velocity_is_the_external_velocity_where_the_vortex_leaves_the_grid():
    comp = _cross_flow_component([0.003, 0.012, -0.016])
    u_grid = comp._external_on_grid()
    # uniform: returned exactly, less the axial part (it does not move a straight vortex)
    np.testing.assert_allclose(comp.reference_velocity(u_grid), [0.0, 0.012, -0.016],
                               rtol=1e-14)
    cen = np.moveaxis(comp.grid.centres(), 0, -1)
    x, y = cen[..., 0], cen[..., 1]
    field = np.zeros((3, *comp.grid.shape))
    # odd about the axis (u_z = y): zero core-weighted mean; confined beyond the core window
    # (|y| > 2 r_c) or to the middle of the grid (|x| < 2, the ends are the last two cells,
    # |x| > 2.1): the reference does not move
    for u_z in (y, np.where(np.abs(y) > 2.0 * RC + 0.15, 0.05, 0.0),
                np.where(np.abs(x) < 2.0, 0.05, 0.0)):
        field[2] = u_z
        assert np.max(np.abs(comp.reference_velocity(field))) < 1e-15  # round-off of |y| <= 2.4
    # one end only: each end counts for half
    field[2] = np.where(x > 2.0, 0.05, 0.0)
    np.testing.assert_allclose(comp.reference_velocity(field), [0.0, 0.0, 0.025], rtol=1e-14)
    assert np.all(comp.reference_velocity(None) == 0.0)
    comp.config.reference_motion = "fixed"
    assert np.all(comp.reference_velocity(u_grid) == 0.0)


def test_upstream_reference_moves_with_the_flow_where_the_stream_brings_the_vortex_in():
    """reference_motion = 'upstream': with the free stream along -axis (mu =
    0.05, axis +x) the vortex enters V's grid at its high-x end, and only that end's external
    velocity moves the reference; the downstream end, which in a coupled run sits in the
    rotor's wake, does not drag the whole infinite vortex (docs/vortex.md, "Reference motion":
    with 'ends' the level-0 vortex at mu = 0.3 drifted 0.011 R a revolution along its whole
    length). A uniform field is still returned exactly (Galilean invariance)."""
    comp = _cross_flow_component([0.003, 0.012, -0.016], reference_motion="upstream")
    assert comp.reference_ends() == ("high",)
    u_grid = comp._external_on_grid()
    np.testing.assert_allclose(comp.reference_velocity(u_grid), [0.0, 0.012, -0.016],
                               rtol=1e-14)
    x = comp.grid.centres()[0]
    field = np.zeros((3, *comp.grid.shape))
    field[2] = np.where(x > 2.0, 0.05, 0.0)    # upstream end only: all of it
    np.testing.assert_allclose(comp.reference_velocity(field), [0.0, 0.0, 0.05], rtol=1e-14)
    field[2] = np.where(x < -2.0, 0.05, 0.0)   # downstream end only: none of it
    assert np.all(comp.reference_velocity(field) == 0.0)
    # no stream, or a stream across the axis: neither end is upstream, both count
    comp.config.mu = 0.0
    assert comp.reference_ends() == ("low", "high")
    comp.config.mu = 0.05
    comp.axis = np.array([0.6, 0.8, 0.0])       # 53 deg from the stream
    assert comp.reference_ends() == ("low", "high")
    comp.axis = np.array([-1.0, 0.0, 0.0])      # the stream along +axis: the low-s end
    assert comp.reference_ends() == ("low",)


def _decaying_upwash_run(reference_motion: str, t_end: float, **config):
    """A vortex along the stream (mu = 0.2, axis +x) in a steady upwash w(x) = w0 / (1 +
    (x / L)^2), w0 = 0.01, L = 1: the field of a disturbance that decays away from it, as the
    rotor's does, but is not zero at V's grid faces (x = +-2.4). Core z at V's stations
    (x = -1.2, 0, 1.2) at t = 48 (two crossings of the grid by the stream) and at t_end, and
    the component."""
    w0, length = 0.01, 1.0
    cfg = VortexConfig(free=True, mu=0.2, grid_x0=-2.4, grid_y0=-1.5, grid_z0=-1.5,
                       grid_h=0.15, grid_nx=32, grid_ny=20, grid_nz=20, lattice_origin_x=-2.5,
                       lattice_origin_y=-2.5, lattice_origin_z=-2.5, lattice_spacing=0.5,
                       lattice_nx=11, lattice_ny=11, lattice_nz=11, n_probes=4,
                       reference_motion=reference_motion, **config)
    comp = VortexComponent(cfg)
    comp.initialize(0.0)
    nodes = comp.lattice_nodes
    v = np.zeros_like(nodes)
    v[:, 2] = w0 / (1.0 + (nodes[:, 0] / length) ** 2)
    comp.inputs["v_ext"][:] = v.ravel()
    z48 = None
    for n in range(int(t_end)):
        comp.do_step(float(n), 1.0)
        if n + 1 == 48:
            z48 = comp.outputs["core_z"].copy()
    theory = (w0 * length / cfg.mu) * (np.arctan(2.4 / length)
                                       - np.arctan(comp.stations / length))
    return z48, comp.outputs["core_z"].copy(), theory, comp


def test_a_free_vortex_in_a_steady_decaying_flow_comes_to_rest():
    """The default reference motion ('fixed') lets the free vortex reach a steady shape in a
    steady flow that decays away from the grid's middle but not to zero at its faces; with
    'upstream' the reference moves with that flow at the upstream face for ever, and the whole
    vortex with it (the level-0 thrust at mu = 0.1-0.15 rose by 0.0008 C_T* a revolution for
    120 revolutions that way, docs/vortex.md "Reference motion").

    Theory (the characteristic solution of the linearised motion): an element carried by the
    stream from the upstream face x_f = 2.4, undisplaced there ('fixed': the vortex outside the
    grid never moves), reaches x displaced by z(x) = (1 / mu) int_x^x_f w dx' = (w0 L / mu)
    (atan(x_f / L) - atan(x / L)), for ever after: steady. The theory leaves out the bent
    vortex's own induced velocity, which also bends it sideways (measured here: y = 0.014,
    0.016, 0.008 R at the stations, 15 to 50 % of z), and the pull of the undisplaced vortex
    beyond the downstream face: measured z within -10, -8 and +1 % of the theory; tolerance
    15 %. On the cell transport, whose numbers these are; the default staggered transport:
    test_vortex_staggered.py (-10, -9, -11 %)."""
    assert VortexConfig().reference_motion == "fixed"
    z48, z72, theory, comp = _decaying_upwash_run("fixed", 72.0, transport_scheme="waf")
    assert np.all(comp.axis_point(comp.t) == comp.axis_point0 + comp.drift * comp.t)
    np.testing.assert_allclose(z72, theory, rtol=0.15)
    # steady from two crossings on: measured changes of 1e-4 R over the last 24 time units,
    # where 'upstream' moves the vortex by 0.043 R (next)
    assert np.max(np.abs(z72 - z48)) < 0.002
    # 'upstream': the reference rises at the upstream end's (constant) upwash, and every
    # station with it: no steady state
    z48u, z72u, _, up = _decaying_upwash_run("upstream", 72.0, transport_scheme="waf")
    u_ref = up.reference_velocity(up._external_on_grid())
    assert 0.0015 < u_ref[2] < 0.0019    # w at the last two cells, x = 2.175 and 2.325
    np.testing.assert_allclose(up.axis_point(up.t)[2], u_ref[2] * up.t, rtol=1e-9)
    assert np.all(z72u - z48u > 0.9 * u_ref[2] * 24.0)


def test_vortex_leaving_the_grid_is_an_error_naming_the_position():
    # the core window must stay inside V's grid cross-section, where delta and the centroid
    # live: u_z = 0.05 takes the axis to z = 1.5 at t = 30, still 0.9 R = 2 r_c (the window)
    # below the top z = 2.4, and to z = 1.75 at t = 35, which is refused
    comp = _cross_flow_component([0.0, 0.0, 0.05])
    where = r"t=35: .* moved to z = \[1\.75, 1\.75, 1\.75\] R.*grid_nz"
    with pytest.raises(ComponentError, match=where):
        for n in range(8):
            comp.do_step(5.0 * n, 5.0)


def test_free_core_reaching_the_grid_edge_is_an_error_naming_the_position():
    # With the 'fixed' reference the vortex outside V's grid stays put and a cross-flow moves
    # the core inside it: u_y = 0.05 carries the core at the stations sideways, the held ends
    # slow it, and once the bend has moved in z its own induction adds a sideways part: in the
    # local induction approximation (Saffman, Vortex Dynamics, sec. 11.1) a speed
    # (Gamma(l) / 4 pi) ln(l / r_c) |z''| with l the stations' spacing (Gamma(l) of the
    # McCormick core grows like ln r, so the circulation within the bend's scale). On the
    # staggered transport the middle station's core moves at up to 0.0527 (5 % above u_y) at
    # t = 18-20, where z'' = 0.077 / R gives 0.0029 (5.8 %); it is 0.37 % ahead of u_y t at
    # t = 22; on WAF at most u_y t (ratio 0.985). So the bound is u_y t plus that speed summed
    # over the steps. The first step that takes a station's core past the core window's limit,
    # 2.4 - 2 r_c = 1.503 R from the middle, is refused, naming where it went: within one
    # step's motion (u_y dt = 0.05) of the limit. Before 2026-12-24 it went on to the face and
    # its centroid became NaN (measured at mu = 0.02 in the paper box, docs/vortex.md "The free
    # core at the grid's edge").
    comp = _cross_flow_component([0.0, 0.05, 0.0], reference_motion="fixed")
    limit = 2.4 - comp.config.core_window * comp.config.rc
    spacing = float(np.diff(comp.stations)[0])   # x = -1.2, 0, 1.2 on the 4.8 R grid
    assert np.allclose(np.diff(comp.stations), spacing) and len(comp.stations) == 3
    induction = (float(comp.profile.circulation(spacing)) / (4.0 * np.pi)
                 * np.log(spacing / comp.config.rc))
    ahead = 0.0
    with pytest.raises(ComponentError, match=r"the free core has moved to y = .*grid_ny") as err:
        for n in range(60):
            comp.do_step(float(n), 1.0)
            z = comp.outputs["core_z"]
            ahead += induction * abs(z[0] - 2.0 * z[1] + z[2]) / spacing ** 2
            assert np.all(np.abs(comp.outputs["core_y"]) <= limit)
            assert np.all(comp.outputs["core_y"] <= 0.05 * (n + 1) + ahead + 1e-9)
    y = float(re.search(r"moved to y = ([-\d.e]+) R", str(err.value)).group(1))
    assert limit < y < limit + 0.05
    assert 30 < comp.t < 60    # about u_y t: not before t = 30; measured t = 31 (WAF 34), x = -1.2


def test_a_step_needing_too_many_sub_steps_says_where_delta_peaks():
    # Level 0 at mu = 0 in a box twice the paper's width: delta grew at the grid scale below
    # the hub from about revolution 16 until V's own velocity needed 72 CFL sub-steps
    # (docs/vortex.md "A burst of delta"); the error used to blame a core driven against a
    # face, which was 3.9 R away. Here a spike of delta at one cell (|delta| = 1000, the
    # undisturbed core's peak 2.718 vc / rc = 0.52) induces |v| ~ 1000 h / (4 pi) ~ 12 at its
    # neighbours, so a step of dt = 1 at h = 0.15 needs more than 64 sub-steps. The error
    # names the cell's centre, the ratio to the core's peak, and that delta is what grows;
    # with delta = 0 and a huge external velocity it says the velocity comes from outside.
    # On the cell transport, where delta is the state (on the staggered one it is the face
    # field's image); the second half runs on the default.
    comp = _cross_flow_component([0.0, 0.0, 0.0], reference_motion="fixed",
                                 transport_scheme="waf")
    comp.steady_shortcut = False
    i, j, k = 10, 20, 5
    comp.delta[2, i, j, k] = 1000.0
    centre = comp.grid.lower + (np.array([i, j, k]) + 0.5) * comp.grid.h
    peak = 2.718281828 * comp.config.vc / comp.config.rc
    with pytest.raises(ComponentError, match="CFL sub-steps") as err:
        comp.do_step(0.0, 1.0)
    msg = str(err.value)
    got = re.search(r"largest at \(([-\d.e]+), ([-\d.e]+), ([-\d.e]+)\) R, \|delta\| = ([\d.e+]+), "
                    r"([\d.e+]+) times the undisturbed core's peak vorticity ([\d.e]+)", msg)
    assert got, msg
    assert np.allclose([float(g) for g in got.groups()[:3]], centre, atol=0.005)
    assert float(got.group(4)) == pytest.approx(1000.0, rel=1e-3)
    assert float(got.group(6)) == pytest.approx(peak, rel=0.01)
    assert float(got.group(5)) == pytest.approx(1000.0 / peak, rel=0.01)
    assert "growing at the grid scale" in msg and "against a face" not in msg
    outside = _cross_flow_component([0.0, 0.0, 30.0], reference_motion="fixed")
    with pytest.raises(ComponentError, match="CFL sub-steps") as err:
        outside.do_step(0.0, 1.0)
    assert "|delta| = 0," in str(err.value)
    assert "external velocity v_ext is 30: the velocity comes from outside V" in str(err.value)


def outside_velocity(lower, upper, d: float, probes: np.ndarray) -> np.ndarray:
    """Biot-Savart velocity at probes of the vorticity *outside* the box [lower, upper] of
    omega0(x - d z_hat) - omega0(x) (d > 0: the displacement dipole) or of omega0 itself
    (d = 0), for the positive vortex along x. Midpoint quadrature in cylindrical coordinates
    about the axis, rho to 200 and |x| to 200 (doubling the resolution and going to 2000 changes
    the result by < 3 %, measured)."""
    prof = profiles.make_profile("mccormick", RC, VC)

    def cells(edges):
        return 0.5 * (edges[1:] + edges[:-1]), np.diff(edges)

    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    rho, wr = cells(np.concatenate([np.linspace(0.0, 1.0, 41), np.geomspace(1.0, 200, 60)[1:]]))
    xs, wx = cells(np.unique(np.concatenate([-np.geomspace(200, -lo[0], 40),
                                             np.linspace(lo[0], hi[0], 19),
                                             np.geomspace(hi[0], 200, 40)])))
    th, wt = cells(np.linspace(0.0, 2.0 * np.pi, 49))
    R, X, T = np.meshgrid(rho, xs, th, indexing="ij")
    Y, Z = R * np.cos(T), R * np.sin(T)
    weight = wr[:, None, None] * wx[None, :, None] * wt[None, None, :] * R
    out = ((X < lo[0]) | (X > hi[0]) | (Y < lo[1]) | (Y > hi[1]) | (Z < lo[2]) | (Z > hi[2]))
    w = prof.vorticity(np.hypot(Y, Z - d))
    if d:
        w = w - prof.vorticity(np.hypot(Y, Z))
    q = (-w * weight)[out]  # x component of the vorticity of a positive vortex: -omega(r)
    px, py, pz = X[out], Y[out], Z[out]
    v = np.zeros((len(probes), 3))
    for k, p in enumerate(probes):
        rx, ry, rz = p[0] - px, p[1] - py, p[2] - pz
        r3 = (rx * rx + ry * ry + rz * rz) ** 1.5
        v[k] = [0.0, -np.sum(q * rz / r3), np.sum(q * ry / r3)]
    return v / (4.0 * np.pi)


def test_truncation_of_the_ln_r_circulation_over_the_disc():
    # Eq. 21's circulation grows like ln r for ever. V never truncates it in the velocity: v0
    # is analytic. (a) What a grid-only representation would lose: the velocity at the disc of
    # omega0 outside V's default grid of 2026-12-13 to 15, X_out: the 1/r^2 tail beyond its
    # cross-section (|y| > 1.65, z outside [-2.55, 1.05]) and the two semi-infinite ends beyond
    # |x| = 5.25 (with the ends at x = -3 and 1.5, the grid before 2026-12-13, it was 7-11 %).
    prof = profiles.make_profile("mccormick", RC, VC)
    probes = np.array([[0.0, -0.8, 0.0], [0.6, 0.5, 0.0], [-0.5, 0.0, -0.3]])
    v0 = profiles.vortex_velocity(probes, prof, 1)
    g = Grid((-5.25, -1.65, -2.55), 0.15, (70, 22, 24))
    x_out = np.linalg.norm(outside_velocity(g.lower, g.upper, 0.0, probes), axis=1)
    assert np.all(x_out > 0.04 * np.linalg.norm(v0, axis=1))  # measured 4.8-5.7 %
    # ... while V's free mode, left undisturbed, reports Eq. 21 exactly (tested above with
    # atol 1e-16 after 20 revolutions): its perturbation velocity is 0 < X_out.
    # (b) What V does truncate: the *response* of the vortex outside its grid. For the
    # displacement d = 0.04 of the cross-flow test (cube of side 4.8), the velocity at the disc
    # of the missing displacement dipole is below 1 % of Eq. 21 there (measured 0.47-0.51 %).
    x_resp = np.linalg.norm(outside_velocity([-2.4] * 3, [2.4] * 3, 0.04, probes), axis=1)
    assert np.all(x_resp < 0.01 * np.linalg.norm(v0, axis=1))


def test_free_negative_vortex_is_the_mirror_of_the_positive():
    # Reflection y -> -y maps a positive vortex along x onto a negative one and leaves the
    # cross-flow (0, 0, u(x)) and the cube grid (symmetric about y = 0) unchanged; the scheme has
    # no preferred y direction, so the negative core's path is the mirror image of the positive
    # one to round-off, and the disc velocities are mirrored. The cross-flow varies along the
    # axis, so delta carries the bending around the reference's mean translation.
    def bending(nodes):
        u = np.zeros_like(nodes)
        u[:, 2] = 0.02 * (1.0 + 0.5 * np.sin(np.pi * nodes[:, 0] / 2.4))
        return u

    out = {}
    for sense in ("positive", "negative"):
        comp = _cross_flow_component(bending, sense)
        pts = comp.inputs["probe_x"].reshape(-1, 3)
        pts[1::2] = pts[0::2] * np.array([1.0, -1.0, 1.0])  # mirrored pairs of probes
        comp.do_step(0.0, 2.0)
        out[sense] = (comp.outputs["core_y"].copy(), comp.outputs["core_z"].copy(),
                      comp.outputs["v_probe"].reshape(-1, 3).copy())
        assert np.max(np.abs(comp.delta)) > 1e-3  # delta carries the bending
    (yp, zp, vp), (yn, zn, vn) = out["positive"], out["negative"]
    np.testing.assert_allclose(yn, -yp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(zn, zp, rtol=0, atol=1e-12)
    flip = np.array([1.0, -1.0, 1.0])
    # v_neg at a point = mirror of v_pos at the mirrored point
    np.testing.assert_allclose(vn[0::2], vp[1::2] * flip, rtol=0, atol=1e-12)
    assert zp[1] > 0.0 and abs(yp[1]) > 0.0  # it did move
    assert zp[2] > zp[1] > zp[0]  # and bent: the cross-flow grows with x
