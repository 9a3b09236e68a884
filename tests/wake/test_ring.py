"""Self-induced motion of a vortex ring: WAF transport + free-space velocity (DESIGN.md sec. 7).

Saffman's formula for a thin ring with a Gaussian core (Saffman, "The velocity of viscous
vortex rings", Stud. Appl. Math. 49, 1970; Vortex Dynamics, 1992, sec. 11.5):

    U = Gamma / (4 pi R) [ln(8 R / sigma) - 0.558],   omega = Gamma/(pi sigma^2) exp(-r^2/sigma^2)

(sigma^2 = 4 nu t in Saffman's viscous ring). The constant follows from the general thin-core
result U = Gamma/(4 pi R)[ln(8R/a) - 1/2 + (4 pi^2/Gamma^2) int_0^a r v^2 dr] (a -> infinity):
for the Gaussian core the integral gives (gamma_E - ln 2)/2 = -0.0580, so -1/2 - 0.058 = -0.558.

Corrections are O((sigma/R)^2 ln): Fukumoto & Moffatt (JFM 417, 2000) give the next term
-3.6716 nu t / R^2 = -0.918 (sigma/R)^2 inside the bracket (-2.0 % at R/sigma = 4). A ring started
with a circular Gaussian core is not in equilibrium: its core oscillates and the speed with it
(measured: -9 % to +3 % about the mean at R/sigma = 4), so the speed is measured as the mean over
one core turnover time 2 pi r_m / v_m (r_m = 1.1209 sigma, v_m = 0.1016 Gamma / sigma), which
averages the oscillation.

Position: Saffman's impulse centroid Z = int z rho omega_theta dV / int rho omega_theta dV
(rho: distance from the ring axis), the position whose rate is the ring velocity.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.vtm.grid import Grid
from components.vtm.solver import SolverOptions, VorticitySolver

R = 1.0
SIGMA = 0.25           # R / sigma = 4 (the task asks for >= 3; see docs/wake_transport.md)
CELLS_PER_SIGMA = 6
GAMMA = 1.0


def saffman_speed(gamma, radius, sigma):
    return gamma / (4.0 * math.pi * radius) * (math.log(8.0 * radius / sigma) - 0.558)


# V's configuration (float64, fourth-order curl) and W's transport (float32, second order; the
# float32 fourth-order solve W used before gave 0.9961, the same as float64), and W's transport
# with the curl-form scheme (components/vtm/_curl_kernels.py)
@pytest.mark.parametrize("precision,curl_order,scheme", [("float64", 4, "waf"),
                                                         ("float32", 2, "waf"),
                                                         ("float32", 2, "curl")])
def test_ring_travels_at_saffman_speed(precision, curl_order, scheme):
    """Mean speed over one core turnover within 5 % of Saffman's formula (the task's
    tolerance; at R/sigma = 4 the O(sigma^2/R^2) correction is -2 %, numerical diffusion at
    6 cells per sigma another ~1 %). The ring is held in the box by a uniform counter-flow
    -U_saffman e_z (Galilean frame; the inflow face then brings in zero vorticity)."""
    h = SIGMA / CELLS_PER_SIGMA
    margin = 3.0 * SIGMA      # exp(-9) = 1e-4 of the peak at the faces
    ext = R + margin
    grid = Grid.from_bounds((-ext, -ext, -margin), (ext, ext, margin), h)
    x = grid.centres()
    rho = np.hypot(x[0], x[1])
    rs = np.maximum(rho, 1e-300)
    w = GAMMA / (math.pi * SIGMA ** 2) * np.exp(-((rho - R) ** 2 + x[2] ** 2) / SIGMA ** 2)
    omega = np.zeros((3, *grid.shape))
    omega[0] = -w * x[1] / rs
    omega[1] = w * x[0] / rs
    u_s = saffman_speed(GAMMA, R, SIGMA)
    # W's and V's solver (components/vtm/solver.py), their default coupling and stretching
    solver = VorticitySolver(grid, SolverOptions(cfl=0.5, max_substeps=1000,
                                                 precision=precision, curl_order=curl_order,
                                                 scheme=scheme))

    def centroid(om):
        wt = (-om[0] * x[1] + om[1] * x[0]) / rs
        return float((x[2] * rho * wt).sum() / (rho * wt).sum())

    r_m = 1.1209 * SIGMA
    v_m = GAMMA / (2.0 * math.pi * r_m) * (1.0 - math.exp(-(r_m / SIGMA) ** 2))
    t_end = 2.0 * math.pi * r_m / v_m
    z0 = centroid(omega)
    solver.advance(omega, 0.0, t_end, uniform=(0.0, 0.0, -u_s))
    speed = (centroid(omega) - z0) / t_end + u_s
    print(f"ring: {precision}, curl order {curl_order}, {scheme}: {speed / u_s:.4f} of Saffman")
    # measured 0.9961 of Saffman (gradient stretching, extrapolated coupling; 0.9963 with the
    # conservative form, 0.9956 with the old loop that lagged v(omega) by a step)
    assert speed == pytest.approx(u_s, rel=0.05)
