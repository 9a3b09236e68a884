"""Trim of rotor A, its frozen-inflow replay, and the Component lifecycle contract."""

import math

import numpy as np
import pytest

from components.common import ComponentError
from components.rotor import PeriodicInflow, RotorComponent, RotorConfig, trim
from components.rotor.trim import run_revolutions

CT_STAR = 0.00449          # DESIGN.md section 2
TOL_BETA = math.radians(0.02)


@pytest.mark.parametrize("inflow", ["uniform", "dynamic"])
@pytest.mark.parametrize("mu", [0.0, 0.05, 0.1, 0.2, 0.35])
def test_trim_converges(mu, inflow):
    res = trim(RotorConfig(mu=mu, inflow_model=inflow, max_substep=0.2), CT_STAR,
               steps_per_rev=36)
    # the trim's own acceptance (task brief): |dCT/CT*| < 0.2 %, |beta1c|, |beta1s| < 0.02 deg
    assert res.converged
    assert abs(res.CT / CT_STAR - 1) < 0.002
    assert abs(res.beta1c) < TOL_BETA and abs(res.beta1s) < TOL_BETA
    # momentum theory for the mean inflow: hover sqrt(CT/2) = 0.0474, Glauert in forward flight
    # the revolution-mean inflow state (it carries a 3/rev ripple from the thrust ripple)
    rotor = res.component
    lam0 = 0.0
    for _ in range(36):
        rotor.do_step(rotor.time, 2 * math.pi / 36)
        lam0 += rotor.inflow_state[0] / 36
    lam_glauert = res.CT / (2 * math.sqrt(mu ** 2 + lam0 ** 2))
    if inflow == "uniform":
        assert abs(lam0 / lam_glauert - 1) < 0.001
    else:
        # Pitt-Peters: lambda_0 = CT / (2 v_T) - (15 pi/64) X C_c / v_m; the pitch-moment
        # term is a few per cent of the momentum value at these trims
        assert abs(lam0 / lam_glauert - 1) < 0.05
    if inflow == "dynamic" and mu >= 0.1:
        # Pitt-Peters skewed wake: more inflow at the rear, lambda_c = (15 pi/32) tan(chi/2)
        # lambda_0 from thrust (Coleman) plus the moment terms, so positive and of that order
        chi_half = mu / (math.hypot(mu, lam0) + lam0)
        assert 0.3 < rotor.inflow_state[2] / (15 * math.pi / 32 * chi_half * lam0) < 1.7


def test_trim_with_frozen_periodic_inflow_replay():
    """Record the v_wake block of a uniform-inflow rotor over one trimmed revolution, replay it
    frozen to an 'external' rotor, trim that: the controls must come back (same physics)."""
    spr = 36
    ref = trim(RotorConfig(mu=0.1, inflow_model="uniform", max_substep=0.2), CT_STAR,
               steps_per_rev=spr)
    rotor = ref.component
    n = rotor.config.n_blades * rotor.config.n_stations
    times, samples = [], []
    for _ in range(spr):
        times.append(rotor.time)
        samples.append(np.tile([0.0, 0.0, -rotor.inflow_state[0]], n))
        rotor.do_step(rotor.time, 2 * math.pi / spr)
    replay = PeriodicInflow(times, samples)
    res = trim(RotorConfig(mu=0.1, inflow_model="external", max_substep=0.2), CT_STAR,
               external_inflow=replay, steps_per_rev=spr)
    assert res.converged
    # uniform inflow lag leaves a 3/rev ripple in lambda_u of < 0.1 %: controls within 0.02 deg
    np.testing.assert_allclose(res.controls, ref.controls, atol=math.radians(0.02))
    assert replay(times[3] + 2 * math.pi).tolist() == samples[3].tolist()


def test_lifecycle_ports_and_state():
    cfg = RotorConfig(n_blades=4, n_stations=7, inflow_model="dynamic", theta0=0.12)
    rotor = RotorComponent(cfg)
    p, q = 4 * 7, 4 * 8
    sizes = {port.name: port.size for port in RotorComponent.ports(cfg)}
    assert sizes["v_wake"] == 3 * p and sizes["probe_x"] == 3 * p and sizes["ll_gamma"] == p
    assert sizes["ll_x0"] == 3 * q and sizes["beta"] == 4 and sizes["CT"] == 1
    assert rotor.inputs["theta0"][0] == 0.12        # start value = initial control
    rotor.initialize(0.0, 0.1)
    # initialize starts at the quasi-static coning and lag (lag back: zeta > 0)
    assert rotor.outputs["beta0"][0] > 0 and np.all(rotor.outputs["zeta"] > 0)
    undeflected = rotor.get_state()
    rotor.set_blade_state(beta=0.0, zeta=0.0)
    nodes = rotor.outputs["ll_x0"].reshape(4, 8, 3)
    # blade 0 at psi = 0 lies along -x (DESIGN.md section 1), nodes root cut-out to tip
    np.testing.assert_allclose(nodes[0, [0, -1]], [[-0.15, 0.0, 0.0], [-1.0, 0.0, 0.0]],
                               atol=1e-12)
    # blade 1 at psi = pi/2: the advancing side, y < 0
    np.testing.assert_allclose(nodes[1, -1], [0.0, -1.0, 0.0], atol=1e-12)
    rotor.set_state(undeflected)
    # outer half of every blade lifts (inboard, lambda / r > theta gives negative alpha)
    assert rotor.outputs["CT"][0] > 0
    assert np.all(rotor.outputs["ll_gamma"].reshape(4, 7)[:, 4:] > 0)
    probe_before = rotor.outputs["probe_x"].copy()
    # default probe_timing 'midstep' (docs/architecture.md, Timing): the probes published at t0
    # for a coming step dt = 0.1 are where the collocation points are at t0 + 1.5 dt
    rotor.do_step(0.0, 0.15)
    mids = rotor.outputs["ll_x0"].reshape(4, 8, 3)
    mids = 0.5 * (mids[:, 1:] + mids[:, :-1])
    np.testing.assert_allclose(probe_before.reshape(4, 7, 3), mids, atol=1e-9)
    rotor.set_state(undeflected)
    rotor.do_step(0.0, 0.1)
    np.testing.assert_allclose(rotor.outputs["psi"][0], 0.1)
    state = rotor.get_state()
    rotor.do_step(0.1, 0.1)
    after = {k: v.copy() for k, v in rotor.outputs.items()}
    rotor.set_state(state)
    rotor.do_step(0.1, 0.1)
    for k, v in rotor.outputs.items():
        np.testing.assert_array_equal(v, after[k])
    with pytest.raises(ComponentError, match="does not match"):
        rotor.do_step(5.0, 0.1)
    rotor.inputs["v_wake"][4] = np.nan
    with pytest.raises(ComponentError, match="v_wake"):
        rotor.do_step(rotor.time, 0.1)


def test_inflow_model_none_ignores_v_wake_only():
    """'none' is the literal Eq. 19 (DESIGN.md section 3): v_wake ignored, v_vortex applied."""
    outs = []
    for model, wake, vortex in (("none", 0.0, 0.0), ("none", -0.05, 0.0),
                                ("external", -0.05, 0.0), ("none", 0.0, -0.05)):
        rotor = RotorComponent(RotorConfig(inflow_model=model, theta0=0.1))
        rotor.inputs["v_wake"].reshape(-1, 3)[:, 2] = wake
        rotor.inputs["v_vortex"].reshape(-1, 3)[:, 2] = vortex
        rotor.initialize(0.0, 0.1)
        rotor.do_step(0.0, 0.1)
        outs.append(rotor.outputs["CT"][0])
    assert outs[0] == outs[1]
    assert outs[2] < outs[0] and outs[3] == pytest.approx(outs[2], rel=1e-12)


@pytest.mark.parametrize("field,value", [("solidity", 0.0), ("n_blades", 1),
                                         ("hinge_offset", 0.3), ("hinge_offset", -0.01),
                                         ("mu", float("nan")), ("lift_model", "quadratic"),
                                         ("root_cutout", 0.01)])
def test_validate_config_names_the_value(field, value):
    with pytest.raises(ValueError, match=field):
        RotorComponent(RotorConfig(**{field: value}))


def test_hover_loads_are_axisymmetric_and_run_helper_works():
    rotor = RotorComponent(RotorConfig(inflow_model="uniform", theta0=math.radians(9),
                                       max_substep=0.2))
    rotor.initialize(0.0, 2 * math.pi / 36)
    avg = run_revolutions(rotor, 25, 36)   # lag transient decays e^-0.63 per rev
    f = rotor.outputs["hub_force"]
    # hover, 3 blades: hub force is pure thrust (aero + inertia; inertia cancels for N >= 3),
    # hub torque = -CQ (the shaft supplies the aerodynamic torque)
    assert abs(f[2] / rotor.outputs["CT"][0] - 1) < 1e-6 and np.hypot(f[0], f[1]) < 1e-9
    assert abs(rotor.outputs["hub_moment"][2] + rotor.outputs["CQ"][0]) < 1e-9
    assert abs(avg["beta1c"]) < 1e-9 and avg["CQ"] > 0


def test_inertial_hub_loads_match_momentum_rates():
    """Vacuum, blades flapping and lagging differently: the hub force and moment must be
    minus the rate of change of the blades' linear and angular momentum (Newton-Euler), here
    computed independently by central differences of blade positions in time
    (H = sum M X_h x V_h + S (X_h x b' + b x V_h) + I b x b' for a uniform line blade)."""
    from components.rotor import kernels

    cfg = RotorConfig(aerodynamics=False, lag_damping=0.3, max_substep=0.01)
    rotor = RotorComponent(cfg)
    rotor.initialize(0.0, 0.01)
    rotor.set_blade_state(beta=[0.05, -0.02, 0.03], zeta=[0.01, 0.04, -0.03],
                          dbeta=[0.1, 0.0, -0.05], dzeta=[0.02, -0.03, 0.0])
    bp = rotor.blade
    e = cfg.hinge_offset
    m_line = bp.mass

    def momenta(state_t, y):
        pts = np.empty((3, 2, 3))
        kernels.blade_points(state_t, y, rotor._par, rotor._ipar, np.array([e, 1.0]), pts)
        return pts[:, 0], (pts[:, 1] - pts[:, 0]) / bp.length   # hinge, unit axis b

    h = 1e-4
    traj = []
    for _ in range(5):   # states at t - 2h ... t + 2h
        traj.append((rotor.time, rotor._y.copy(), rotor.outputs["hub_force"].copy(),
                     rotor.outputs["hub_moment"].copy()))
        rotor.do_step(rotor.time, h)

    def total(i):
        # linear and angular momentum at sample i from central differences of positions
        (ta, ya), (tb, yb) = traj[i - 1][:2], traj[i + 1][:2]
        xa, ba = momenta(ta, ya)
        xb, bb = momenta(tb, yb)
        x0, b0 = momenta(*traj[i][:2])
        vh, db = (xb - xa) / (2 * h), (bb - ba) / (2 * h)
        p = m_line * vh + bp.first_moment * db
        hh = (m_line * np.cross(x0, vh) + bp.first_moment * (np.cross(x0, db)
              + np.cross(b0, vh)) + bp.inertia * np.cross(b0, db))
        return p.sum(axis=0), hh.sum(axis=0)

    p1, h1 = total(1)
    p3, h3 = total(3)
    dp = (p3 - p1) / (2 * h)
    dh = (h3 - h1) / (2 * h)
    # second-order differences, h = 1e-4: truncation ~h^2 = 1e-8 relative; loads here are
    # ~1e-3 (force) and ~1e-4 (moment)
    np.testing.assert_allclose(-dp / math.pi, traj[2][2], rtol=1e-4, atol=1e-8)
    np.testing.assert_allclose(-dh / math.pi, traj[2][3], rtol=1e-4, atol=1e-8)


@pytest.mark.parametrize("timing,ahead", [("end", 1.0), ("midstep", 1.5)])
def test_probe_prediction_in_forward_flight(timing, ahead):
    """probe_x published at t_c is where the collocation points are at t_c + dt ('end') or
    t_c + 1.5 dt ('midstep'), with the inputs held. The Taylor prediction's error bound is
    |d3 beta/dt3| (ahead dt)^3 / 6 at the tip: with beta1c ~ 0.1 rad at 1/rev and
    dt = 2 pi / 72 that is 1.1e-5 ('end') and 3.8e-5 R ('midstep')."""
    rotor = RotorComponent(RotorConfig(mu=0.2, inflow_model="uniform", theta0=0.14,
                                       probe_timing=timing))
    dt = 2 * math.pi / 72
    rotor.initialize(0.0, dt)
    run_revolutions(rotor, 2, 72)
    assert abs(rotor.outputs["beta1c"][0]) > 0.05          # strongly flapping rotor
    published = rotor.outputs["probe_x"].copy()
    rotor.do_step(rotor.time, dt)
    if ahead > 1.0:
        rotor.do_step(rotor.time, (ahead - 1.0) * dt)
    nodes = rotor.outputs["ll_x0"].reshape(3, 21, 3)
    actual = 0.5 * (nodes[:, 1:] + nodes[:, :-1])
    err = np.max(np.abs(published.reshape(3, 20, 3) - actual))
    assert err < 0.1 * (ahead * dt) ** 3 / 6 * 1.5, err    # 1.5: margin on the amplitude


@pytest.mark.parametrize("mu", [0.0, 0.15])
def test_collective_only_trim_holds_the_cyclic_and_meets_the_thrust(mu):
    """cyclic="fixed" (Harris's experiment, the paper's Fig. 2): only theta0 moves. Expected
    values from the trim's own definition, not from an earlier run: (1) the held cyclic comes
    back exactly; (2) |C_T/C_T* - 1| < tol_ct; (3) the full trim's controls solve the
    collective-only problem too (its C_T equation is one of the three), so holding the full
    trim's cyclic must give back its collective and zero flapping; (4) in hover with zero cyclic
    the rotor is axisymmetric, so beta1c = beta1s = 0, and in forward flight the free rotor
    flaps (the advancing blade's extra lift tilts the disc), |beta1c| well above the tolerance."""
    cfg = dict(mu=mu, inflow_model="uniform", max_substep=0.2, n_blades=4, n_stations=10)
    free = trim(RotorConfig(**cfg), CT_STAR, steps_per_rev=36, cyclic="fixed")
    assert free.converged
    assert free.controls[1:] == (0.0, 0.0)
    assert abs(free.CT / CT_STAR - 1) < 0.001
    if mu == 0.0:
        assert abs(free.beta1c) < TOL_BETA and abs(free.beta1s) < TOL_BETA
    else:
        assert abs(free.beta1c) > 10 * TOL_BETA
    full = trim(RotorConfig(**cfg), CT_STAR, steps_per_rev=36)
    assert full.converged
    held = trim(RotorConfig(**cfg), CT_STAR, steps_per_rev=36, cyclic="fixed",
                initial=full.controls)
    assert held.controls[1:] == full.controls[1:]
    assert abs(held.CT / CT_STAR - 1) < 0.001
    # the trims stop within tol_ct = 0.1 % of C_T*: d theta0 = 3 dC_T / (sigma a / 2) is the
    # blade-element collective sensitivity (docs/rotor.md), 0.002 C_T* of it bounds the gap
    sigma_a = full.component.config.solidity * full.component.config.lift_slope
    assert abs(held.controls[0] - full.controls[0]) < 3 * 0.002 * CT_STAR / (0.5 * sigma_a)
    assert abs(held.beta1c) < 2 * TOL_BETA and abs(held.beta1s) < 2 * TOL_BETA


def test_trim_rejects_an_unknown_cyclic_mode():
    with pytest.raises(ValueError, match="cyclic='free'"):
        trim(RotorConfig(inflow_model="uniform"), CT_STAR, cyclic="free")
