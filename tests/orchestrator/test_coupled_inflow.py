"""Coupled rotor + wake (A + W, no vortex) against momentum theory (DESIGN.md section 7).

Grid: scenarios/demo.toml's coarse grid (wake cells h = 0.2 R, x in [-3, 1.6], 10 stations,
36 steps a revolution), trimmed by the orchestrator's run protocol (scenarios/validate_inflow.py
run_case: 6 spin-up revolutions, trim iterations of 2 revolutions) to C_T* = 0.00449 with zero
cyclic flapping. What this grid resolves and what it does not (measured, docs/wake.md "Forward
flight"):

- hover mean inflow: within 15 % of kappa sqrt(C_T/2), kappa = 1.15 (induced-power factor,
  Johnson, Helicopter Theory, sec. 4.1);
- the sign and rough size of the longitudinal inflow gradient (Coleman, Drees), the rough
  size of the lateral one;
- no drift of the wake's inflow with revolutions at fixed circulation;
- the forward-flight mean inflow of the trimmed rotor to 15 % of Glauert at mu = 0.1 (0.859
  with W's default staggered scheme; 0.75-0.77 with the split WAF scheme), NOT at mu = 0.2 and
  0.3 (0.80 of Glauert; xfails below, kept so that they flip when the coarse grid resolves
  them); the h = 0.1 grid (the default spacing in the old box) does, 0.91 of Glauert at
  mu = 0.2: asserted in the last test (25-55 s), mu = 0.1 and 0.3 with
  scenarios/validate_inflow.py --grid scenarios/default.toml.
"""

from __future__ import annotations

import numpy as np
import pytest

from components.rotor import rigid_blade_points
from components.wake.component import WakeComponent, WakeConfig
from orchestrator.validation import CT_STAR, glauert, run_case, skew_gradients

TOL = 0.15   # DESIGN.md section 7 / the issue: mean inflow within 15 %


@pytest.fixture(scope="module")
def coupled():
    """Trimmed A + W on the coarse grid, one run per advance ratio (cached for the module)."""
    cache: dict[float, dict] = {}

    def get(mu: float) -> dict:
        if mu not in cache:
            # hover wakes develop slowly (the wake needs ~8 revolutions to reach the bottom
            # face), so the hover trim gets more iterations
            # at mu = 0.2 and 0.3 one more revolution and the rigid wake of its circulation
            # with cores of W's spacing (0.2 R), so that it smooths its vortices as W does
            cache[mu] = run_case(mu, trim_iter=8 if mu == 0 else 5,
                                 rigid_sigma=0.2 if mu >= 0.2 else None)
            m = cache[mu]
            print(f"mu={mu}: CT={m['CT']:.6f} lam={m['lam']:.5f} theory={m['theory']:.5f} "
                  f"ratio={m['ratio']:.3f} kx={m['kx']:.3f} ky={m['ky']:.3f} "
                  f"wall={m['wall']:.1f}s")
        return cache[mu]
    return get


def test_hover_mean_inflow_against_momentum_theory(coupled):
    # Momentum theory lambda = sqrt(C_T / 2) times the induced-power factor kappa = 1.15 of a
    # real (tip-loss, non-uniform) hover inflow; the trim meets C_T* to 0.2 % (DESIGN.md sec. 2).
    # Measured 0.964 with W's default staggered scheme (0.944 with the split WAF one, its CIC
    # deposit and projection; 0.983 on the default grid, h = 0.1).
    m = coupled(0.0)
    assert m["converged"]
    assert abs(m["CT"] / CT_STAR - 1) < 0.002
    assert abs(m["ratio"] - 1) < TOL, m


@pytest.mark.parametrize("mu", [0.1, 0.2, 0.3])
def test_forward_flight_longitudinal_gradient(coupled, mu):
    # Coleman et al. (1945): lambda = lambda_0 (1 + k_x r cos psi), psi = 0 aft, with
    # k_x = tan(chi / 2); Drees (1949): k_x = 4/3 (1 - cos chi - 1.8 mu^2) / sin chi; chi =
    # atan(mu / lambda) the wake skew angle (Leishman, sec. 3.5.2). At mu = 0.1-0.3 both give
    # k_x = 0.8-1.16: more inflow at the rear of the disc. "Rough size": between half of the
    # smaller and twice the larger model value. Measured with W's default staggered scheme
    # k_x = 1.03, 1.09, 1.08 (the split WAF scheme: 1.03, 1.02, 0.96).
    #
    # Lateral, k_y: the classical models disagree for this trim (Drees's fit -2 mu, Coleman 0,
    # Pitt and Peters drive lambda_s by the roll moment alone, which the trim to zero cyclic
    # flapping keeps near zero), so the reference is the rigid wake of the rotor's own
    # circulation (components/rotor/rigid_wake.py; tests/rotor/test_rigid_wake.py), over one
    # more revolution: at mu = 0.2 and 0.3, where its k_y is well above zero (+0.135, +0.232),
    # W's k_y must have its rough size as k_x has the models' (between half and twice it);
    # at mu = 0.1 (rigid +0.03) only |k_y| < 4 mu. Measured: staggered +0.07, +0.19, +0.28; the
    # split WAF scheme -0.27, -0.53, -0.77, while the rigid wake of WAF's circulation gives
    # +0.02, +0.11, +0.21: the sign is the wake's, not the circulation's (docs/wake.md "The
    # lateral inflow gradient").
    m = coupled(mu)
    assert m["converged"]
    coleman, drees = skew_gradients(m["CT"], mu)
    lo, hi = 0.5 * min(coleman, drees), 2.0 * max(coleman, drees)
    assert lo < m["kx"] < hi, (m["kx"], coleman, drees)
    assert abs(m["ky"]) < 2.0 * 2.0 * mu, m
    if mu >= 0.2:
        rigid, own = m["rigid"]["ky"], m["revolution"]["ky"]
        print(f"mu={mu}: k_y {own:+.3f}, rigid wake {rigid:+.3f}")
        assert 0.5 * rigid < own < 2.0 * rigid, m


_COARSE = pytest.mark.xfail(strict=True, reason="coupled forward-flight mean inflow is 0.80 of "
                            "Glauert on the coarse grid h = 0.2 at mu = 0.2 and 0.3 (0.91 at "
                            "h = 0.1, mu = 0.2, the last test; scenarios/validate_inflow.py "
                            "--grid scenarios/default.toml): docs/wake.md")


@pytest.mark.parametrize("mu", [0.1, pytest.param(0.2, marks=_COARSE),
                                pytest.param(0.3, marks=_COARSE)])
def test_forward_flight_mean_inflow_against_glauert(coupled, mu):
    # Glauert: lambda_i = C_T / (2 sqrt(mu^2 + lambda_i^2)) is the mean inflow itself (kappa = 1,
    # scenarios/validate_inflow.py); the issue asks for 15 %. Measured with W's default
    # staggered scheme 0.859, 0.798, 0.797 (split WAF: 0.75-0.77).
    m = coupled(mu)
    assert abs(m["ratio"] - 1) < TOL, m


# -- fixed circulation: W alone, driven by a prescribed rotor ----------------------------------

def _prescribed_rotor(n_blades, n_stations, r_root):
    r_nodes = np.linspace(r_root, 1.0, n_stations + 1)
    r_col = 0.5 * (r_nodes[1:] + r_nodes[:-1])

    def nodes(psi, r):
        return rigid_blade_points(psi, r, n_blades)
    return r_nodes, r_col, nodes


@pytest.mark.parametrize("options", [
    {},
    {"transport_scheme": "waf", "deposit_kernel": "cic", "project_interval": np.pi}],
    ids=["defaults", "waf"])
def test_fixed_circulation_inflow_does_not_drift(options):
    # Three blades, uniform bound circulation on r in [0.2, 1] (C_T = N Gamma (1 - r0^2) / (2 pi)
    # = C_T*, Kutta-Joukowski, azimuth mean), mu = 0.2, the coarse grid, 12 revolutions. The wake
    # crosses the 4.6 R grid in 4.6 / mu = 23 time units (3.7 revolutions), so from revolution 5
    # on it is periodic and the disc inflow must stay constant: within 1 % from revolution 5 to 12
    # (the old conservative stretching lost 7.5 % over the same revolutions, falling 0.6 % a
    # revolution; measured here 0.000 %). Mean inflow at the blades against Glauert (kappa = 1):
    # within 15 % (measured 0.934 with W's default staggered scheme, which needs no projection
    # and deposits with CIC's width, 0.879 with the split WAF one and its projection; the
    # truncation of the wake at x = -3 costs 3.4 % by a skewed vortex-cylinder estimate,
    # docs/wake.md). Drift measured: 0.00 % and 0.00 %.
    N, S, r0, mu = 3, 10, 0.2, 0.2
    gamma = 2 * np.pi * CT_STAR / (N * (1 - r0 ** 2))
    cfg = WakeConfig(n_blades=N, n_stations=S, grid_x0=-3.0, grid_y0=-1.6, grid_z0=-2.5,
                     grid_h=0.2, grid_nx=23, grid_ny=16, grid_nz=18, mu=mu,
                     lattice_origin_x=-1.5, lattice_origin_y=-1.5, lattice_origin_z=-2.5,
                     lattice_spacing=0.5, lattice_nx=4, lattice_ny=4, lattice_nz=4, **options)
    comp = WakeComponent(cfg)
    comp.initialize(0.0)
    r_nodes, r_col, nodes = _prescribed_rotor(N, S, r0)
    steps = 36
    dt = 2 * np.pi / steps
    w = r_col * np.diff(r_nodes)
    per_rev, acc = [], []
    for n in range(12 * steps):
        t = n * dt
        comp.inputs["ll_x0"][:] = nodes(t, r_nodes).ravel()
        comp.inputs["ll_x1"][:] = nodes(t + dt, r_nodes).ravel()
        comp.inputs["ll_gamma"][:] = gamma
        comp.inputs["probe_x"][:] = nodes(t + dt, r_col).ravel()
        comp.do_step(t, dt)
        vz = comp.outputs["v_probe"].reshape(N, S, 3)[..., 2]
        acc.append(-np.sum(vz.mean(axis=0) * w) / np.sum(w))
        if (n + 1) % steps == 0:
            per_rev.append(np.mean(acc))
            acc = []
    lam = np.array(per_rev) / glauert(CT_STAR, mu)
    print("lambda / Glauert per revolution:", np.array2string(lam, precision=4))
    assert np.all(np.abs(lam[4:] / lam[4] - 1) < 0.01), lam
    assert abs(lam[-1] - 1) < TOL, lam


#: the components' default spacing in the box that was W's default before the 6 R boxes
#: (docs/wake.md "Grid and lattice"): the disc's inflow depends on the near wake it holds, and
#: the default box has 7 times its cells, too costly for the suite
H01_BOX = {"grid_x0": -3.0, "grid_y0": -1.6, "grid_z0": -2.5, "grid_h": 0.1,
           "grid_nx": 45, "grid_ny": 32, "grid_nz": 35}
#: an exchange lattice inside that box (the default one reaches 6 R beyond it, and W fills each
#: node outside its grid by a treecode evaluation every step; nothing reads it here)
H01_LATTICE = {"lattice_origin_x": -3.0, "lattice_origin_y": -1.6, "lattice_origin_z": -2.5,
               "lattice_spacing": 0.5, "lattice_nx": 10, "lattice_ny": 7, "lattice_nz": 8}


def test_forward_flight_mean_inflow_on_the_h01_grid():
    # The spacing that resolves the forward-flight inflow: the components' default (h = 0.1,
    # 20 stations, 72 steps a revolution; scenarios/default.toml) in the old, smaller box,
    # mu = 0.2 only (25-55 s). Glauert, kappa = 1, 15 % (the issue); measured 0.906, k_x 1.06
    # (Coleman 0.95, Drees 1.16) with W's default staggered scheme (split WAF: 0.928, 0.98).
    # mu = 0.1 and 0.3 with the split WAF scheme (0.934, 0.946) are in docs/wake.md.
    from orchestrator.validation import SCENARIOS as HERE

    m = run_case(0.2, HERE / "default.toml", wake=H01_BOX, build=H01_LATTICE)
    print(f"h = 0.1 grid mu=0.2: ratio={m['ratio']:.3f} kx={m['kx']:.3f} wall={m['wall']:.1f}s")
    assert m["converged"]
    assert abs(m["ratio"] - 1) < TOL, m
    coleman, drees = skew_gradients(m["CT"], 0.2)
    assert 0.5 * min(coleman, drees) < m["kx"] < 2.0 * max(coleman, drees), m
