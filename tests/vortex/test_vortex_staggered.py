"""V's free vortex on the staggered transport (transport_scheme = "staggered"): delta on the cell
faces, carried by constrained transport, with the source Q of Eq. (P) applied as the compact curl
of the edge EMF u' x omega0 (components/vortex/perturbation.py, ReferenceVortex.
add_source_staggered). The same physics checks as the cell scheme's (tests/vortex/
test_vortex_free.py, test_vortex_dynamics.py), each against its theory, and what the face field
adds: delta keeps no compact divergence, and the state restores bit for bit. The staggered
transport is V's default since session 20; the cell scheme's own tests ask for
transport_scheme = "waf", and STAGGERED below keeps these explicit."""

from __future__ import annotations

import numpy as np
import pytest
from test_vortex_free import _cross_flow_component, _decaying_upwash_run

from components.common.component import ComponentError
from components.vortex import VortexComponent, VortexConfig
from components.vortex.perturbation import ReferenceVortex, edge_average_profile
from components.vortex.profiles import make_profile
from components.vtm.grid import Grid
from components.vtm.staggered import StaggeredVorticity

STAGGERED = {"transport_scheme": "staggered"}


def _divergence_ratio(comp: VortexComponent) -> float:
    """max |compact divergence| h / max |face value| of V's face field."""
    faces = comp.solver.faces
    scale = max(float(np.max(np.abs(f))) for f in faces.faces)
    return float(np.max(np.abs(faces.divergence()))) * comp.grid.h / scale


def test_the_edge_source_of_a_uniform_cross_flow_is_the_exact_translation_rate():
    # Stokes' theorem: for a uniform u', d(flux through a face)/dt = circulation of u' x omega0
    # around it, and the EMF's line averages of omega(r) along the edges are exact up to the
    # 4-point Gauss rule. So the face rate is the exact face average of -u' . grad omega0: for
    # u' = (0, U, 0) and the axis along x, d delta_x / dt on an x-face = s U (<omega>(y_hi) -
    # <omega>(y_lo)) / h, the line averages along z at the face's two y-edges (computed here
    # with 16 Gauss points, against the source's 4, for the smooth Lamb-Oseen core: McCormick's
    # kink at r = 0.61 r_c makes the 4-point rule first order in the cells it crosses, 1.6 % off
    # there); the other components get nothing.
    g = Grid((-1.2, -1.2, -1.2), 0.15, (8, 16, 16))
    ref = ReferenceVortex(g, make_profile("lamb-oseen", 0.4484, 0.0857), 1,
                          np.array([1.0, 0.0, 0.0]))
    u = np.zeros((3, *g.shape))
    u[1] = 0.02
    field = StaggeredVorticity(g)
    carrier = u.copy()   # no flow along the axis: no inflow end face
    ref.add_source_staggered(field, 1.0, u, np.zeros(3), carrier)
    line = edge_average_profile(g, np.zeros(3), ref.axis, ref.profile.vorticity, 2, nq=16)
    expected = 1.0 * 0.02 * np.diff(line[:, :, :], axis=1) / g.h   # (nx + 1, ny, nz)
    np.testing.assert_allclose(field.faces[0], expected, rtol=0,
                               atol=1e-6 * np.max(np.abs(expected)))
    assert np.max(np.abs(field.faces[1])) == 0.0 and np.max(np.abs(field.faces[2])) == 0.0


def test_staggered_delta_moves_the_core_in_a_cross_flow_and_stays_solenoidal():
    # The cell scheme's test (test_uniform_cross_flow_with_a_fixed_reference_moves_the_core_
    # through_delta) on the face field: exact omega0(x - u t), u = (0, 0, 0.02), t = 2, but
    # the vortex outside the grid is not displaced, which bends the core sideways; the core at
    # the middle station within 2 % of u t as a vector. The compact divergence of delta, zero
    # at the start, stays zero to rounding: the transport and the EMF source both change a face
    # by the circulation of edge values, whose compact divergence vanishes identically.
    u_perp, t_end = 0.02, 2.0
    comp = _cross_flow_component([0.0, 0.0, u_perp], reference_motion="fixed", **STAGGERED)
    comp.do_step(0.0, t_end)
    mid = int(np.argmin(np.abs(comp.stations)))
    moved = np.array([comp.outputs["core_y"][mid], comp.outputs["core_z"][mid]])
    error = np.linalg.norm(moved - np.array([0.0, u_perp * t_end])) / (u_perp * t_end)
    print(f"staggered cross-flow: core at {moved}, error {100 * error:.2f} % of u t, "
          f"divergence {_divergence_ratio(comp):.2e}")
    assert error <= 0.02
    assert _divergence_ratio(comp) < 1e-12


def test_staggered_delta_comes_to_rest_in_a_decaying_flow():
    # The cell scheme's test_a_free_vortex_in_a_steady_decaying_flow_comes_to_rest on the face
    # field: the characteristic solution z(x) = (w0 L / mu) (atan(x_f / L) - atan(x / L)) for an
    # element undisplaced where it enters at x_f = 2.4, within 15 % (the bent vortex's own
    # induction and the undisplaced vortex beyond the downstream face, which the theory leaves
    # out); steady after two crossings of the grid (z changes by < 0.002 R over 24 time units).
    # The inflow face holds delta's normal component at zero (the source is not applied on
    # its edges): without that, the face accumulates the source for ever and every station sat
    # 0.025 R low (measured 2026-12-24).
    z48, z72, theory, comp = _decaying_upwash_run("fixed", 72.0, **STAGGERED)
    print(f"staggered decaying flow: z {z72} against {theory}")
    np.testing.assert_allclose(z72, theory, rtol=0.15)
    assert np.max(np.abs(z72 - z48)) < 0.002
    assert _divergence_ratio(comp) < 1e-12


def test_staggered_vortex_restores_its_state_bit_for_bit():
    # the face field is the state: a run resumed from get_state gives the same bits as the run
    # that went on (the orchestrator's checkpoints and the FMU's get/set FMU state rely on it)
    comp = _cross_flow_component([0.0, 0.01, 0.02], reference_motion="fixed", **STAGGERED)
    comp.do_step(0.0, 0.5)
    state = comp.get_state()
    comp.do_step(0.5, 0.5)
    ahead = comp.delta.copy()
    comp.set_state(state)
    comp.do_step(0.5, 0.5)
    assert np.array_equal(comp.delta, ahead)
    other = _cross_flow_component([0.0, 0.01, 0.02], reference_motion="fixed", **STAGGERED)
    other.set_state(state)
    other.do_step(0.5, 0.5)
    assert np.array_equal(other.delta, ahead)


def test_set_perturbation_refuses_what_is_not_an_edge_potential():
    comp = _cross_flow_component([0.0, 0.0, 0.0], reference_motion="fixed", **STAGGERED)
    nx, ny, nz = comp.grid.shape
    good = [np.zeros((nx, ny + 1, nz + 1)), np.zeros((nx + 1, ny, nz + 1)),
            np.zeros((nx + 1, ny + 1, nz))]
    with pytest.raises(ValueError, match=r"shapes .* expected"):
        comp.set_perturbation([good[0], good[1], np.zeros((nx, ny, nz))])
    with pytest.raises(ValueError, match="not finite"):
        comp.set_perturbation([good[0], good[1], np.full_like(good[2], np.nan)])
    frozen = VortexComponent(VortexConfig(**STAGGERED))
    frozen.initialize(0.0)
    with pytest.raises(ComponentError, match="free=True"):
        frozen.set_perturbation(good)
    # one edge potential makes a small closed loop of delta: no compact divergence
    good[2][10, 12, 7] = 0.15
    comp.set_perturbation(good)
    assert np.max(np.abs(comp.delta)) > 0.4
    assert _divergence_ratio(comp) < 1e-14


def test_staggered_bent_vortex_rotates_as_a_kelvin_wave():
    # The cell scheme's Kelvin-wave test (test_vortex_dynamics.py) on the face field: a planar
    # bend A cos(k x) of a Lamb-Oseen vortex rotates at omega = (Gamma k^2 / 4 pi)
    # [ln(2 / (k r0)) + C(k r0)], C -> -gamma_E + A = -0.635 as k r0 -> 0 (Moore & Saffman,
    # with the ring test's Gaussian A = -0.058), the error O((k r0)^2). On the face field C
    # depends on k r0 as that error does, the same at every spacing (measured 2026-12-24,
    # C at k r0 = 0.25 and 0.5):
    #     h = 0.15: -0.608, -0.556;  h = 0.10: -0.592, -0.538;  h = 0.075: -0.589, -0.529,
    # so C(k r0) = C0 + c (k r0)^2 with c = 0.27-0.32, and the two rates give
    # C0 = (4 C(0.25) - C(0.5)) / 3: -0.625, -0.610, -0.609 against -0.635; tolerance 0.05
    # (what is left is the next order of the expansion and the core's resolution). The cell
    # scheme's C is -0.49 and -0.50, nearly the same at both k r0: its numerical error of the
    # core's response (10-19 % of the rate) hides the O((k r0)^2) term. Each C within 0.2 of
    # the long-wave value as there, and the displacement keeps its size to 15 %.
    from test_vortex_dynamics import _kelvin_wave_rate

    rate1, k1, gamma, amp1 = _kelvin_wave_rate(0.25, 100.0, **STAGGERED)
    rate2, k2, _, amp2 = _kelvin_wave_rate(0.5, 50.0, **STAGGERED)
    c1 = 4.0 * np.pi * rate1 / (gamma * k1 ** 2) - np.log(2.0 / 0.25)
    c2 = 4.0 * np.pi * rate2 / (gamma * k2 ** 2) - np.log(2.0 / 0.5)
    c0 = (4.0 * c1 - c2) / 3.0
    long_wave = -np.euler_gamma - 0.058
    print(f"staggered Kelvin: C {c1:.4f} {c2:.4f}, extrapolated {c0:.4f} against "
          f"{long_wave:.4f}; amplitudes {amp1:.4f} {amp2:.4f}")
    assert rate1 > 0 and rate2 > 0
    assert abs(c0 - long_wave) < 0.05
    for c in (c1, c2):
        assert abs(c - long_wave) < 0.2
    for amp in (amp1, amp2):
        assert 0.085 < amp < 0.115
