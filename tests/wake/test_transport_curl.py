"""The curl-form transport (VorticityTransport(scheme="curl"), components/vtm/_curl_kernels.py):
omega += dt curl_c(G) with G = v x omega from upwind flux-CT face fluxes."""

from __future__ import annotations

import numpy as np
import pytest

from components.vtm.grid import Grid
from components.vtm.solver import SolverOptions, validate_options
from components.vtm.transport import CURL_SLOPES, VorticityTransport


def central_divergence(w: np.ndarray, h: float) -> np.ndarray:
    return ((w[0][2:, 1:-1, 1:-1] - w[0][:-2, 1:-1, 1:-1])
            + (w[1][1:-1, 2:, 1:-1] - w[1][1:-1, :-2, 1:-1])
            + (w[2][1:-1, 1:-1, 2:] - w[2][1:-1, 1:-1, :-2])) / (2.0 * h)


@pytest.mark.parametrize("limiter", sorted(CURL_SLOPES))
def test_curl_scheme_leaves_the_central_divergence_unchanged(limiter):
    # Central differences along different axes commute, so div_c(curl_c(G)) = 0 for any G:
    # a step changes div_c(omega) by rounding only, whatever omega and v are (here random, with
    # vorticity leaving and entering through every face). Rounding: a few 1e-16 of the field.
    g = Grid((0.0, 0.0, 0.0), 0.1, (14, 12, 13))
    rng = np.random.default_rng(3)
    omega = rng.standard_normal((3, *g.shape))
    vel = 0.3 * rng.standard_normal((3, *g.shape))
    start = omega.copy()
    before = central_divergence(omega, g.h)
    t = VorticityTransport(g, limiter, 0.8, scheme="curl")
    t.step(omega, vel, 0.05)
    change = np.abs(central_divergence(omega, g.h) - before).max() / np.abs(before).max()
    assert change < 1e-13, change
    assert np.abs(omega - start).max() > 0.1  # the step did change omega


def _blob_error(h: float) -> float:
    """Relative L1 error of a compact solenoidal field (omega = curl(0, 0, psi), psi Gaussian,
    sigma = 0.3) carried 0.8 R by a uniform flow (1, 0.5, 0.25), in four steps."""
    sigma, t_end = 0.3, 0.8
    g = Grid((0.0, 0.0, 0.0), h, (round(3.2 / h), round(2.8 / h), round(2.8 / h)))
    x, y, z = np.meshgrid(*(g.axis_centres(a) for a in range(3)), indexing="ij")

    def field(cx, cy, cz):
        psi = np.exp(-((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / sigma ** 2)
        return np.stack([-2.0 * (y - cy) / sigma ** 2 * psi, 2.0 * (x - cx) / sigma ** 2 * psi,
                         0.0 * psi])

    omega = field(1.0, 1.2, 1.2)
    vel = np.zeros_like(omega)
    vel[0], vel[1], vel[2] = 1.0, 0.5, 0.25
    t = VorticityTransport(g, "superbee", 0.8, scheme="curl")
    for _ in range(4):
        t.step(omega, vel, t_end / 4)
    exact = field(1.0 + t_end, 1.2 + 0.5 * t_end, 1.2 + 0.25 * t_end)
    return float(np.abs(omega - exact).sum() / np.abs(exact).sum())


def test_curl_scheme_carries_a_solenoidal_field_at_second_order():
    # In uniform flow curl(v x omega) = -(v.grad) omega for a solenoidal omega: a translation.
    # The scheme is second order on smooth fields (MUSCL slopes, Heun); the limiter clips the
    # extrema, which costs some of it. Measured: 0.486 at h = 0.1 (3 cells a sigma), 0.134 at
    # 0.05, order 1.86 (the split WAF: 0.296, 0.102, order 1.53).
    coarse, fine = _blob_error(0.1), _blob_error(0.05)
    order = np.log2(coarse / fine)
    print(f"curl scheme, translated blob: L1 error {coarse:.4f} (h 0.1), {fine:.4f} (h 0.05), "
          f"order {order:.2f}")
    assert order > 1.5
    assert fine < 0.15


def test_curl_scheme_refuses_what_it_cannot_keep_solenoidal():
    with pytest.raises(ValueError, match="deposit_kernel='solenoidal'"):
        validate_options(SolverOptions(scheme="curl", source="deposit:cic"))
    with pytest.raises(ValueError, match="scheme='curl' with source='perturbation'"):
        validate_options(SolverOptions(scheme="curl", source="perturbation"))
    with pytest.raises(ValueError, match="scheme='upwind'"):
        validate_options(SolverOptions(scheme="upwind"))
    with pytest.raises(ValueError, match="limiter='none' has no slope form"):
        VorticityTransport(Grid((0.0, 0.0, 0.0), 0.1, (8, 8, 8)), "none", scheme="curl")
    with pytest.raises(ValueError, match="zero inflow vorticity only"):
        VorticityTransport(Grid((0.0, 0.0, 0.0), 0.1, (8, 8, 8)), scheme="curl",
                           boundary=np.zeros((3, 12, 12, 12)))
