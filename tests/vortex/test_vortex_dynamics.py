"""Dynamic checks of the free vortex (level 0) through V's ports, against theory (issue 10 item 5).

Unlike the undisturbed and uniform-cross-flow tests, nothing here is an exact discrete steady
state: the perturbation delta is non-zero from the first sub-step and every term of the shared
solver (components/vtm/solver.py) is exercised.

(i) A vortex in the velocity field of a second, parallel, prescribed line vortex. In 2-D Euler
    the vorticity centroid X of a vortex moves with the vorticity-weighted mean of the external
    velocity (its self-induced velocity integrates to zero; Saffman, Vortex Dynamics, sec. 3.2),
    which for an external field harmonic over the core is the external velocity at X up to the
    quadrupole of the strained core (O(epsilon (r0/d)^2), epsilon ~ S / Omega_core ~ 0.03 here:
    below 1e-3 relative). So X follows the trajectory of a fluid point in the second vortex's
    field: an orbit of radius d about it at speed Gamma_2 / (2 pi d) (integrated here by RK4 of
    the same analytic field, which also holds the Lamb-Oseen core correction, e^-16 at d).
"""

from __future__ import annotations

import numpy as np

from components.vortex import VortexComponent, VortexConfig, profiles

H = 0.15            # V's default spacing
D = 1.6             # separation: 4 e-folding radii r0 = 0.4 of either core
U2 = 0.02           # speed the second vortex induces at the first (the cross-flow tests' size)


def _second_vortex():
    unit_profile = profiles.make_profile("lamb-oseen", 0.4484, 1.0)
    scale = U2 / float(unit_profile.tangential_velocity(np.array([D]))[0])
    return profiles.make_profile("lamb-oseen", 0.4484, scale), np.array([0.0, D, 0.0])


def _fluid_point_path(profile, centre, t_end, n=2000):
    """Position of the point starting at the origin, carried by the second vortex (RK4)."""
    def f(p):
        return profiles.vortex_velocity(p[None], profile, 1, centre)[0]
    p, h = np.zeros(3), t_end / n
    for _ in range(n):
        k1 = f(p)
        k2 = f(p + 0.5 * h * k1)
        k3 = f(p + 0.5 * h * k2)
        k4 = f(p + h * k3)
        p = p + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return p


def test_vortex_follows_the_field_of_a_second_parallel_vortex():
    # V's vortex: Lamb-Oseen (compact vorticity, so "the centroid" is well defined; Eq. 21's
    # ln r circulation has none), r_c = 0.4484, on a cube of side 4.8 at h = 0.15 with the
    # exchange lattice (spacing 0.25) covering it. v_ext: the analytic velocity of the second
    # vortex at the lattice nodes, as W would deliver it. Ten macro steps to t = 10: the vortex
    # moves 0.20 R (0.125 rad round the orbit). The field is the same at every x, so the whole
    # infinite vortex follows it: the reference moves with the flow where the vortex enters the
    # grid ('upstream'; the default 'fixed' holds the vortex outside the grid, right for the
    # rotor's field, which decays ahead of the disc, and 3 % off here).
    prof2, centre2 = _second_vortex()
    cfg = VortexConfig(profile="lamb-oseen", free=True, mu=0.05, reference_motion="upstream",
                       grid_x0=-2.4, grid_y0=-2.4,
                       grid_z0=-2.4, grid_h=H, grid_nx=32, grid_ny=32, grid_nz=32,
                       lattice_origin_x=-2.5, lattice_origin_y=-2.5, lattice_origin_z=-2.5,
                       lattice_spacing=0.25, lattice_nx=21, lattice_ny=21, lattice_nz=21,
                       n_probes=20)
    comp = VortexComponent(cfg)
    comp.initialize(0.0)
    comp.inputs["v_ext"][:] = profiles.vortex_velocity(comp.lattice_nodes, prof2, 1,
                                                       centre2).ravel()
    t_end, n_macro = 10.0, 10
    for n in range(n_macro):
        comp.do_step(n * t_end / n_macro, t_end / n_macro)
    exact = _fluid_point_path(prof2, centre2, t_end)
    disp = np.linalg.norm(exact[1:])
    assert disp > 0.19
    # the dynamics: the plain centroid of the total vorticity in the mid-plane x = 0 (the whole
    # cross-section; the core is compact). Measured 0.96 % of the displacement (h = 0.15);
    # tolerance 1.5 %.
    g = comp.grid
    i_mid = int(np.argmin(np.abs(g.axis_centres(0))))
    w = (comp.reference.omega0(comp.axis_point(comp.t))[0] + comp.delta[0])[i_mid]
    cy, cz = np.meshgrid(g.axis_centres(1), g.axis_centres(2), indexing="ij")
    centroid = np.array([(cy * w).sum(), (cz * w).sum()]) / w.sum()
    err_dyn = np.linalg.norm(centroid - exact[1:]) / disp
    # through V's ports: core_y, core_z at the three stations, the windowed centroid
    # (perturbation.core_centre). The window (radius 2 r_c, re-centred) weights the strained
    # core's asymmetric flanks unequally: measured 3.1-3.2 % of the displacement, the same to
    # 0.1 % at h = 0.10, cfl 0.4, 40 macro steps, a lattice spacing of 0.125 or the midpoint
    # coupling (4.3 / 3.2 / 2.6 % at d = 1.2 / 1.6 / 2.2): a bias of the diagnostic on a
    # strained core, not of the dynamics above; tolerance 4 %.
    moved = np.stack([comp.outputs["core_y"], comp.outputs["core_z"]], axis=1)
    err_port = np.linalg.norm(moved - exact[1:], axis=1) / disp
    print(f"two vortices: exact {exact[1:]}, centroid {centroid} ({err_dyn:.4f}), ports "
          f"{moved.tolist()} ({err_port})")
    assert err_dyn < 0.015
    assert np.all(err_port < 0.04)
    # not the steady shortcut: the strained core's perturbation is of order S / Omega_core
    assert np.max(np.abs(comp.delta)) > 0.01


def _kelvin_wave_rate(ka: float, t_end: float, n_macro: int = 10, amplitude: float = 0.1,
                      h: float = 0.15, **config):
    """Rotation rate of a planar bending wave y = A cos(k x) of a free Lamb-Oseen vortex
    (r0 = 0.4, Gamma = 0.3375) at the middle station x = 0, from V's core_y / core_z ports.

    The grid is 1.5 wavelengths long, so the wave has nodes at both ends, where the vortex joins
    the undisturbed reference outside the grid; cross-section +-1.5 R (3.75 r0); h = 0.15; mu = 0.
    The initial perturbation is the exact difference between the bent and the straight vortex,
    with the axial vorticity tilted along the bent axis (-s omega eta' in y), so that the total
    field is solenoidal: delta = curl A, A = (0, 0, A_z), A_z = -s [G(y - eta(x), z) - G(y, z)],
    G(y, z) = int_-inf^y omega(r) dy' (for the Lamb-Oseen core, G = (Gamma / pi r0^2)
    e^(-z^2 / r0^2) (r0 sqrt(pi) / 2) (1 + erf(y / r0))), set through V's set_perturbation
    with the exact line averages of A_z along the z-edges."""
    from scipy.special import erf

    r0 = 0.4
    k = ka / r0
    nx, ny = int(round(1.5 * 2.0 * np.pi / k / h)), int(round(3.0 / h))
    cfg = VortexConfig(profile="lamb-oseen", free=True, mu=0.0, grid_x0=-0.5 * nx * h,
                       grid_y0=-0.5 * ny * h, grid_z0=-0.5 * ny * h, grid_h=h, grid_nx=nx,
                       grid_ny=ny, grid_nz=ny, lattice_origin_x=-0.5 * nx * h,
                       lattice_origin_y=-0.5 * ny * h, lattice_origin_z=-0.5 * ny * h,
                       lattice_spacing=nx * h, lattice_nx=2, lattice_ny=2, lattice_nz=2,
                       n_probes=4, **config)
    comp = VortexComponent(cfg)
    comp.initialize(0.0)
    g, prof = comp.grid, comp.profile
    r0_ = prof.r0
    half = 0.5 * np.sqrt(np.pi) * r0_
    x_face = g.origin[0] + h * np.arange(nx + 1)
    y_face = g.origin[1] + h * np.arange(ny + 1)
    z_face = g.origin[2] + h * np.arange(ny + 1)
    # line average of e^(-z^2 / r0^2) over each cell along z
    z_avg = half * np.diff(erf(z_face / r0_)) / h
    eta = amplitude * np.cos(k * x_face)
    big_g = (prof.gamma_total / (np.pi * r0_ ** 2)) * half
    a_z = -comp.s * big_g * (erf((y_face[None, :] - eta[:, None]) / r0_)
                             - erf(y_face[None, :] / r0_))
    a_z = a_z[:, :, None] * z_avg[None, None, :]
    comp.set_perturbation((np.zeros((nx, ny + 1, ny + 1)), np.zeros((nx + 1, ny, ny + 1)),
                           a_z))
    mid = int(np.argmin(np.abs(comp.stations)))
    angles = []
    for n in range(n_macro):
        comp.do_step(n * t_end / n_macro, t_end / n_macro)
        angles.append(np.arctan2(comp.outputs["core_z"][mid], comp.outputs["core_y"][mid]))
    t = np.arange(1, n_macro + 1) * t_end / n_macro
    rate = float(np.polyfit(t, np.unwrap(angles), 1)[0])
    amp = float(np.hypot(comp.outputs["core_y"][mid], comp.outputs["core_z"][mid]))
    return rate, k, prof.gamma_total, amp


def test_bent_free_vortex_rotates_as_a_kelvin_wave():
    # Long bending waves (Kelvin 1880; Moore & Saffman 1972; Saffman, Vortex Dynamics, sec.
    # 11.2): a small planar displacement A cos(k x) of a thin vortex rotates rigidly, against the
    # vortex's own swirl, at
    #     omega = (Gamma k^2 / 4 pi) [ln(2 / (k a)) + C],
    # C a constant of the core structure; the error of the asymptotic form is O((k a)^2).
    # For V's positive vortex (vorticity along -x) the displacement +y turns towards +z.
    # Two checks, each through V's ports:
    # (a) the k-dependence, free of C: 4 pi omega / (Gamma k^2) at k a = 0.25 exceeds that at
    #     k a = 0.5 by ln 2 = 0.693. Measured 0.701 (1.1 %; 0.698 from the cell averages of the bent
    #     field before the edge potential of 2026-12-24); tolerance 5 % (the O((ka)^2) terms,
    #     ~6 % of the bracket at k a = 0.5 if their coefficient is 1, mostly cancel between the
    #     two).
    # (b) C itself: Moore & Saffman's value with the Gaussian core constant of the ring test
    #     (A = -0.058, tests/wake/test_ring.py) is C = -gamma_E + A = -0.635. Measured -0.491
    #     and -0.498 at k a = 0.25 and 0.5 (-0.538, -0.506 at h = 0.10): the rate is 10 %
    #     (k a = 0.25) and 19 % (k a = 0.5) above that formula, nearly the same shift of C at
    #     both; tolerance 0.2 on C (15 % of the rate at k a = 0.25). The staggered transport
    #     of delta (test_vortex_staggered.py) gives C within 0.05 of -0.635 once its
    #     O((k a)^2) term is extrapolated out, and that term the same at every spacing: the
    #     cell scheme's shift is its error of the core's response (2.7 cells per r0), which
    #     happens to cancel most of the O((k a)^2) term in (a).
    # On the cell transport (V's default until session 20); test_vortex_staggered.py runs the
    # default's Kelvin wave.
    rate1, k1, gamma, amp1 = _kelvin_wave_rate(0.25, 100.0, transport_scheme="waf")
    rate2, k2, _, amp2 = _kelvin_wave_rate(0.5, 50.0, transport_scheme="waf")
    bracket1 = 4.0 * np.pi * rate1 / (gamma * k1 ** 2)
    bracket2 = 4.0 * np.pi * rate2 / (gamma * k2 ** 2)
    c1, c2 = bracket1 - np.log(2.0 / 0.25), bracket2 - np.log(2.0 / 0.5)
    print(f"Kelvin: rates {rate1:.5f} {rate2:.5f}, brackets {bracket1:.4f} {bracket2:.4f}, "
          f"difference {bracket1 - bracket2:.4f} (ln 2 = {np.log(2):.4f}), C {c1:.4f} {c2:.4f}, "
          f"amplitudes {amp1:.4f} {amp2:.4f}")
    assert rate1 > 0 and rate2 > 0
    assert abs((bracket1 - bracket2) / np.log(2.0) - 1.0) < 0.05
    for c in (c1, c2):
        assert abs(c - (-np.euler_gamma - 0.058)) < 0.2
    # linear regime and no spurious growth or decay: the displacement keeps its size to 15 %
    for amp in (amp1, amp2):
        assert 0.085 < amp < 0.115
