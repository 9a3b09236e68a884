"""A rigid (prescribed) wake: the classical reference for the inflow a known blade circulation
induces, independent of W's grid (the "rigid wake" of vortex-lattice rotor analyses: Johnson,
Rotorcraft Aeromechanics; Leishman, Principles of Helicopter Aerodynamics, prescribed wakes).

The blades' circulation over one periodic revolution (``gamma[j]`` at t_j = j dt, the segments
between the lifting-line ``nodes[j]``) is shed as a lattice of vortex rings: the ring left
behind during the step from t_j carries gamma[j]; its newer spanwise edge is on the line the
blade occupied at t_(j+1) (for the newest ring, the blade itself: its bound vortex), its older
one on the line at t_j, and its chordwise edges are the paths of two neighbouring nodes. Where
rings meet their edges telescope: the trailed vorticity at a node is the jump of gamma across
it (the tip vortex gamma at the tip), the shed vorticity on a line the change of gamma in time
(Kelvin). Every vertex leaves the blade where the node was and moves at the uniform velocity
``u`` from then on: no distortion, no roll-up (hence "rigid"); the velocity is the
Biot-Savart law of the straight edges with the Gaussian-cored elements of
components.vtm.biot_savart (core radius ``sigma``).

Units as everywhere (R, Omega R, time 1/Omega). ``rigid_wake_velocity`` is used by
orchestrator/validation.py to check the inflow gradients W gives the trimmed rotor
(docs/wake.md "The lateral inflow gradient").
"""

from __future__ import annotations

import numpy as np

from components.vtm.biot_savart import filament_velocity


def ring_lattice(nodes: np.ndarray, gamma: np.ndarray, step: int, u, dt: float,
                 n_revs: int, own_bound: int | None = None):
    """The filaments (a, b, circulation) of the rigid wake when the blades are at
    ``nodes[step]``: the rings of the last ``n_revs`` revolutions (periodic in ``nodes`` and
    ``gamma``, shapes (spr, N, n + 1, 3) and (spr, N, n)), positions convected by ``u`` (3,)
    over their age. ``own_bound``: a blade whose bound vortex (the newest ring's front edge)
    is left out, for the velocity on that blade's own lifting line, where a straight bound
    vortex induces nothing."""
    nodes = np.asarray(nodes, dtype=float)
    gamma = np.asarray(gamma, dtype=float)
    spr, nb, nn = nodes.shape[:3]
    if gamma.shape != (spr, nb, nn - 1) or nodes.shape[3] != 3:
        raise ValueError(f"ring_lattice: nodes {nodes.shape} and gamma {gamma.shape} must be "
                         f"(spr, N, n + 1, 3) and (spr, N, n)")
    if not (n_revs >= 1 and dt > 0):
        raise ValueError(f"ring_lattice: n_revs={n_revs!r} must be >= 1, dt={dt!r} positive")
    n_rings = int(n_revs) * spr
    age = np.arange(n_rings + 1)                       # line m: the blades at t_(step - m)
    x = nodes[(step - age) % spr] + (age * dt)[:, None, None, None] * np.asarray(u, float)
    g = gamma[(step - age[1:]) % spr]                 # ring m between lines m and m + 1
    span = np.zeros((n_rings + 1, nb, nn - 1))
    span[:-1] += g                                     # its newer edge, root -> tip
    span[1:] -= g                                      # its older edge
    if own_bound is not None:
        span[0, own_bound] = 0.0
    jump = np.zeros((n_rings, nb, nn + 1))
    jump[:, :, 1:-1] = g
    trailed = jump[:, :, :-1] - jump[:, :, 1:]         # at node i, from line m to line m + 1
    a = np.concatenate([x[:, :, :-1].reshape(-1, 3), x[:-1].reshape(-1, 3)])
    b = np.concatenate([x[:, :, 1:].reshape(-1, 3), x[1:].reshape(-1, 3)])
    return a, b, np.concatenate([span.ravel(), trailed.ravel()])


def rigid_wake_velocity(nodes: np.ndarray, gamma: np.ndarray, points: np.ndarray, step: int,
                        u, dt: float, n_revs: int, sigma: float,
                        max_piece: float | None = None) -> np.ndarray:
    """Velocity (N, n_p, 3) of the rigid wake at ``points`` (N, n_p, 3), blade k's points
    without blade k's own bound vortex (``ring_lattice``); ``max_piece`` (default sigma / 2)
    is the longest element the edges are cut into."""
    pts = np.asarray(points, dtype=float)
    if not sigma > 0:
        raise ValueError(f"rigid_wake_velocity: sigma={sigma!r} must be positive")
    piece = 0.5 * sigma if max_piece is None else max_piece
    out = np.zeros(pts.shape)
    for k in range(pts.shape[0]):
        a, b, g = ring_lattice(nodes, gamma, step, u, dt, n_revs, own_bound=k)
        out[k] = filament_velocity(a, b, g, pts[k], sigma, piece, parallel=True)
    return out
