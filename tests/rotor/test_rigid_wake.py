"""The rigid-wake reference (components/rotor/rigid_wake.py) against two closed-form answers:
the horseshoe vortex a wing of constant circulation leaves, and the semi-infinite vortex
cylinder of a hovering rotor's tip vortices."""

from __future__ import annotations

import numpy as np
import pytest

from components.rotor import rigid_blade_points
from components.rotor.rigid_wake import rigid_wake_velocity, ring_lattice
from components.vtm.biot_savart import filament_velocity


def exact_segments(a, b, gamma, points):
    """Biot-Savart of singular straight segments a -> b (Katz and Plotkin, Low-Speed
    Aerodynamics, eq. 2.72): Gamma / (4 pi) (r1 x r2) / |r1 x r2|^2 r0 . (r1/|r1| - r2/|r2|)."""
    out = np.zeros((len(points), 3))
    for p, x in enumerate(points):
        r1, r2 = x - a, x - b
        c = np.cross(r1, r2)
        r0 = b - a
        f = np.einsum("ij,ij->i", r0, r1 / np.linalg.norm(r1, axis=1)[:, None]
                      - r2 / np.linalg.norm(r2, axis=1)[:, None])
        out[p] = np.sum((gamma * f / np.einsum("ij,ij->i", c, c))[:, None] * c, axis=0)
    return out / (4 * np.pi)


def test_a_wing_of_constant_circulation_leaves_a_horseshoe():
    # A straight lifting line from y = -1 to 1 at x = 0, not rotating, circulation 0.05 on each
    # of its 8 segments at all times, in a stream u = (-1, 0, 0): inside the lattice every
    # spanwise edge and every inner chordwise edge cancels, what is left is the bound vortex,
    # the two tip trails and the starting vortex L = spr n_revs dt downstream: a rectangle.
    # Gaussian cores (sigma 0.01) and 0.005-long elements at >= 0.2 from every edge: the
    # midpoint rule's error (piece / d)^2 / 24 < 3e-5, the core's exp(-(d / sigma)^2) nil.
    spr, n_revs, dt = 12, 2, 0.25
    y = np.linspace(-1.0, 1.0, 9)
    line = np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=-1)
    nodes = np.broadcast_to(line, (spr, 1, 9, 3))
    gamma = np.full((spr, 1, 8), 0.05)
    u = np.array([-1.0, 0.0, 0.0])
    a, b, g = ring_lattice(nodes, gamma, 5, u, dt, n_revs)
    big = np.abs(g) > 1e-12
    assert np.count_nonzero(big) == 2 * 8 + 2 * spr * n_revs    # bound, start, two trails
    points = np.array([[0.5, 0.3, 0.2], [-0.7, -0.4, -0.3], [-3.0, 1.2, 0.25]])
    got = filament_velocity(a, b, g, points, sigma=0.01, max_piece=0.005)
    length = spr * n_revs * dt
    corners = np.array([[0, -1, 0], [0, 1, 0], [-length, 1, 0], [-length, -1, 0]], float)
    want = exact_segments(corners, np.roll(corners, -1, axis=0), np.full(4, 0.05), points)
    assert np.allclose(got, want, rtol=1e-4, atol=1e-4 * np.abs(want).max())


def test_hover_tip_vortices_make_the_semi_infinite_cylinder():
    # Three blades in hover, circulation 0.01 from r = 0.2 to 1, the wake carried down at
    # w = 0.1: the tip vortices are helices of pitch 2 pi w per revolution, on average a
    # cylinder of circumferential vorticity N Gamma / (2 pi w); the root vortices a cylinder of
    # radius 0.2 of the opposite sense. At the end plane of a semi-infinite solenoid the axial
    # velocity is exactly half the infinite one inside it and zero outside (the two halves of
    # an infinite one are mirror images), so between the cylinders on the disc
    # v_z = -N Gamma / (4 pi w), averaged over the blades' phase; the bound vortices cancel in
    # that average (points half a step off the blades' lines see them symmetrically). Errors:
    # the finite length L = 60 revolutions x 2 pi w = 38 R, (R / L)^2 / 2 = 3e-4; the 24
    # samples of the phase (the nearest trails are 0.3 R away); the elements' midpoint rule.
    # Measured: within 2e-4 of it at r = 0.5, 0.6, 0.7.
    spr, n_revs, nb, w, gam = 24, 60, 3, 0.1, 0.01
    dt = 2 * np.pi / spr
    r = np.linspace(0.2, 1.0, 9)
    nodes = np.stack([rigid_blade_points(j * dt, r, nb) for j in range(spr)])
    gamma = np.full((spr, nb, 8), gam)
    u = np.array([0.0, 0.0, -w])
    rho = np.array([0.5, 0.6, 0.7])
    psi_p = (np.array([0, 3, 10]) + 0.5) * dt          # half a step off the blades' lines
    pts = np.stack([-rho * np.cos(psi_p), -rho * np.sin(psi_p), np.zeros(3)], axis=-1)
    vz = []
    for step in range(spr):
        a, b, g = ring_lattice(nodes, gamma, step, u, dt, n_revs)
        vz.append(filament_velocity(a, b, g, pts, sigma=0.05, max_piece=0.05,
                                    parallel=True)[:, 2])
    want = -nb * gam / (4 * np.pi * w)
    print("hover cylinder: v_z", np.mean(vz, axis=0), "theory", want)
    assert np.allclose(np.mean(vz, axis=0), want, rtol=1e-3), (np.mean(vz, axis=0), want)


def test_a_blade_does_not_see_its_own_bound_vortex():
    # On a blade's own straight lifting line its bound vortex induces nothing in the continuum;
    # rigid_wake_velocity leaves it out for that blade's points and keeps the others'.
    spr, nb = 12, 2
    dt = 2 * np.pi / spr
    r = np.linspace(0.2, 1.0, 5)
    nodes = np.stack([rigid_blade_points(j * dt, r, nb) for j in range(spr)])
    gamma = np.full((spr, nb, 4), 0.02)
    pts = 0.5 * (nodes[3, :, 1:] + nodes[3, :, :-1])        # collocation points at step 3
    v = rigid_wake_velocity(nodes, gamma, pts, 3, (0.0, 0.0, -0.05), dt, 2, sigma=0.05)
    for k in range(nb):
        a, b, g = ring_lattice(nodes, gamma, 3, (0.0, 0.0, -0.05), dt, 2, own_bound=k)
        want = filament_velocity(a, b, g, pts[k], 0.05, 0.025)
        assert np.allclose(v[k], want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        assert np.count_nonzero(g[:(2 * spr + 1) * nb * 4][k * 4:(k + 1) * 4]) == 0
    with pytest.raises(ValueError, match="sigma=0"):
        rigid_wake_velocity(nodes, gamma, pts, 3, (0.0, 0.0, -0.05), dt, 2, sigma=0.0)
