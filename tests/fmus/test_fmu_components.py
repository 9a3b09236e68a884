"""The real component FMUs (Rotor, Wake, Vortex) against their libraries, through fmpy.

Each FMU is built with a small structural configuration, driven with the same parameters,
inputs and communication points as a direct library instance, and every output block of every
communication point must be IDENTICAL (the adapter only moves float64 values). A component
that does not exist yet is skipped. Physics checks of the FMU outputs say where their expected
numbers come from.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from components.rotor import rigid_blade_points
from fmus.adapter import resolve_build
from fmus.build import ComponentMissing, build_fmu, component_class
from fmus.config import merged_build

NB, NS = 2, 4  # 2 blades x 4 stations: P = 8 probes, Q = 10 lifting-line nodes
SMALL_LATTICE = {"lattice_origin_x": -1.5, "lattice_origin_y": -1.5, "lattice_origin_z": -1.5,
                 "lattice_spacing": 1.5, "lattice_nx": 3, "lattice_ny": 3, "lattice_nz": 3}
SMALL_BUILD = {"n_blades": NB, "n_stations": NS, **SMALL_LATTICE}
DT = 2.0 * math.pi / 36.0  # 10 degrees of azimuth per communication step


def _component(name):
    try:
        return component_class(name)
    except ComponentMissing as exc:
        pytest.skip(f"{name}: {exc}")


def blade_nodes(psi):
    """Lifting-line nodes of a rigid, unflapped rotor at azimuth psi (DESIGN.md §1: blade k at
    psi + 2 pi k / N, span axis (-cos psi_k, -sin psi_k, 0)), shape (NB, NS + 1, 3)."""
    return rigid_blade_points(psi, np.linspace(0.2, 1.0, NS + 1), NB)


def _set_param(sess, name, value):
    f, vr = sess.fmu, sess.vr[name]
    if isinstance(value, bool):
        f.setBoolean([vr], [value])
    elif isinstance(value, int):
        f.setInteger([vr], [value])
    elif isinstance(value, str):
        f.setString([vr], [value])
    else:
        f.setReal([vr], [value])


def compare_histories(name, params, inputs_at, n_steps, session_factory, fmu_dir, t0=0.0):
    """Run the library and the FMU side by side; return the library's output history."""
    cls = _component(name)
    path = build_fmu(name, SMALL_BUILD, fmu_dir)
    structural, starts = resolve_build(cls, merged_build(SMALL_BUILD))
    comp = cls(cls.Config(**structural, **{**starts, **params}))
    ports = cls.ports(comp.config)
    outs = [p for p in ports if p.causality == "output"]

    sess = session_factory(path)
    for k, v in params.items():
        _set_param(sess, k, v)
    sess.fmu.setupExperiment(startTime=t0)
    sess.fmu.enterInitializationMode()
    sess.fmu.exitInitializationMode()
    out_vr = {p.name: [sess.vr[n] for n in p.fmi_names()] for p in outs}
    in_vr = {p.name: [sess.vr[n] for n in p.fmi_names()] for p in ports
             if p.causality == "input"}

    comp.initialize(t0)
    history = []
    for n in range(n_steps + 1):
        t = t0 + n * DT
        for p in outs:
            fmu_values = sess.get(out_vr[p.name])
            assert np.array_equal(fmu_values, comp.outputs[p.name]), (name, p.name, n)
        history.append({p.name: comp.outputs[p.name].copy() for p in outs})
        if n == n_steps:
            break
        for port_name, values in inputs_at(t).items():
            comp.inputs[port_name][:] = values
            sess.fmu.setReal(in_vr[port_name], list(np.asarray(values, dtype=float)))
        comp.do_step(t, DT)
        sess.fmu.doStep(t, DT)
    assert sess.errors() == []
    return history


def test_wake_fmu_identical_to_library(session_factory, fmu_dir):
    # a small grid passed as FMI parameters (the grid is not structural in W)
    params = {"grid_x0": -1.25, "grid_y0": -1.25, "grid_z0": -1.0, "grid_h": 0.25,
              "grid_nx": 10, "grid_ny": 10, "grid_nz": 8, "mu": 0.05}
    rng = np.random.default_rng(11)
    v_ext = 0.01 * rng.normal(size=3 * 27)

    def inputs_at(t):
        x0, x1 = blade_nodes(t), blade_nodes(t + DT)
        r_mid = 0.5 * (x1[:, 1:] + x1[:, :-1])
        return {"ll_x0": x0.ravel(), "ll_x1": x1.ravel(),
                "ll_gamma": 0.01 * (1.0 + np.sin(t)) * np.ones(NB * NS),
                "probe_x": r_mid.ravel(), "v_ext": v_ext}

    history = compare_histories("Wake", params, inputs_at, 3, session_factory, fmu_dir)
    # the blades shed a starting vortex: the wake induces a velocity at the probes
    assert np.max(np.abs(history[-1]["v_probe"])) > 0


def test_vortex_fmu_identical_to_library_and_eq21(session_factory, fmu_dir):
    params = {"free": False}
    rc, vc = 0.4484, 0.0857  # VortexConfig defaults (DESIGN.md §1)

    def inputs_at(t):
        probes = blade_nodes(t + DT)[:, 1:].reshape(-1, 3)
        probes[0] = (0.0, -rc, 0.0)  # on the core radius, advancing side
        return {"probe_x": probes.ravel(), "v_ext": np.zeros(3 * 27)}

    history = compare_histories("Vortex", params, inputs_at, 3, session_factory, fmu_dir)
    # Eq. 21 at r = r_c gives |v| = v_c; a positive vortex (vorticity along -x) induces upflow
    # at y < 0 (DESIGN.md §1): v(0, -r_c, 0) = (0, 0, +v_c)
    np.testing.assert_allclose(history[-1]["v_probe"][:3], [0.0, 0.0, vc], atol=1e-12)


def test_live_vortex_fmu_identical_to_library(session_factory, fmu_dir):
    # the perturbation solver on a small grid of V (FMI parameters), convected by a uniform
    # external velocity on the lattice
    params = {"free": True, "grid_x0": -1.0, "grid_y0": -1.4, "grid_z0": -1.4,
              "grid_h": 0.2, "grid_nx": 10, "grid_ny": 14, "grid_nz": 14}

    def inputs_at(t):
        return {"probe_x": blade_nodes(t + DT)[:, 1:].ravel(),
                "v_ext": np.tile([0.0, 0.01, 0.0], 27)}

    history = compare_histories("Vortex", params, inputs_at, 2, session_factory, fmu_dir)
    # a uniform external velocity translates the vortex rigidly (Helmholtz: vortex lines move
    # with the fluid): core_y = 0.01 * t = 0.00349 after two steps. The core-centre estimate on
    # this 0.2 R grid with 2 transport steps is good to a few per cent (measured 1.0 %); 5 %
    # separates "translated with the flow" from any other motion.
    np.testing.assert_allclose(history[-1]["core_y"], 0.01 * 2 * DT, rtol=0.05)


def test_rotor_fmu_identical_to_library(session_factory, fmu_dir):
    # collective as an input (its start value is also RotorConfig.theta0), external inflow
    rng = np.random.default_rng(5)
    v_wake = -0.02 + 0.005 * rng.normal(size=3 * NB * NS)

    def inputs_at(t):
        return {"theta0": [0.12 + 0.01 * math.sin(t)], "theta1c": [0.01], "theta1s": [-0.02],
                "v_wake": v_wake, "v_vortex": np.zeros(3 * NB * NS)}

    history = compare_histories("Rotor", {"max_substep": 0.05}, inputs_at, 4, session_factory,
                                fmu_dir)
    assert history[-1]["CT"][0] > 0  # positive collective and downwash: positive thrust


def test_rotor_fmu_alone_with_uniform_inflow(fmu_dir):
    # fmpy's own master runs the rotor alone with its internal uniform (momentum) inflow; the
    # library, stepped over the same communication points, gives identical numbers
    cls = _component("Rotor")
    path = build_fmu("Rotor", SMALL_BUILD, fmu_dir)
    structural, starts = resolve_build(cls, merged_build(SMALL_BUILD))
    params = {"inflow_model": "uniform", "theta0": 0.15}
    comp = cls(cls.Config(**structural, **{**starts, **params}))
    comp.initialize(0.0)
    scalars = [p.name for p in cls.ports(comp.config)
               if p.causality == "output" and p.scalar]
    res = simulate_fmu(str(path), start_time=0.0, stop_time=12 * DT, output_interval=DT,
                       start_values=params, output=scalars)
    assert len(res) == 13
    for n in range(len(res)):
        for name in scalars:
            assert res[name][n] == comp.outputs[name][0], (name, n)
        if n < len(res) - 1:
            comp.do_step(res["time"][n], res["time"][n + 1] - res["time"][n])
    assert res["CT"][-1] > 0  # theta0 = 0.15 rad: the rotor lifts


@pytest.mark.parametrize("kind,name,value,needle", [
    ("Rotor", "solidity", -0.05, "solidity=-0.05"),
    ("Rotor", "hinge_offset", 0.35, "hinge_offset=0.35"),
    ("Vortex", "rc", -0.4, "rc=-0.4"),
    ("Vortex", "sense", "up", "sense='up'"),
    ("Vortex", "reference_motion", "moving", "reference_motion='moving'"),
])
def test_invalid_parameter_logged(session_factory, fmu_dir, kind, name, value, needle):
    # the Config validation (components/rotor/config.py, components/vortex/component.py) names
    # the field and the value; the FMU logs it with status fmi2Error and refuses the step
    # (fmi2Discard), without a crash
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Discard

    _component(kind)
    sess = session_factory(build_fmu(kind, SMALL_BUILD, fmu_dir))
    _set_param(sess, name, value)
    sess.fmu.setupExperiment(startTime=0.0)
    sess.fmu.enterInitializationMode()
    sess.fmu.exitInitializationMode()
    assert any(needle in m for s, _, m in sess.messages if s == 3), sess.messages
    with pytest.raises(FMICallException) as exc:
        sess.fmu.doStep(0.0, DT)
    assert exc.value.status == fmi2Discard
    sess.close()


def test_rotor_structural_error_at_build(fmu_dir):
    _component("Rotor")
    with pytest.raises(ValueError, match="n_blades=1"):  # N < 2 is structural: build time
        build_fmu("Rotor", {"n_blades": 1}, fmu_dir)


def test_rotor_fmu_state_roundtrip(session_factory, fmu_dir):
    # fmi2GetFMUstate captures RotorComponent.get_state(): repeating the same steps from a
    # restored (and from a serialised) state reproduces them bit for bit
    _component("Rotor")
    sess = session_factory(build_fmu("Rotor", SMALL_BUILD, fmu_dir))
    f, vr = sess.fmu, sess.vr
    f.setReal([vr["theta0"]], [0.12])
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    out = [vr[n] for n in ("CT", "beta0", "beta1c", "beta1s", "psi")]
    for n in range(2):
        f.doStep(n * DT, DT)
    state = f.getFMUstate()
    blob = f.serializeFMUstate(state)

    def run():
        rows = []
        for n in range(2, 5):
            f.doStep(n * DT, DT)
            rows.append(sess.get(out))
        return np.array(rows)

    first = run()
    f.setFMUstate(state)
    again = run()
    f.setFMUstate(f.deSerializeFMUstate(blob))
    third = run()
    f.freeFMUstate(state)
    assert np.array_equal(first, again) and np.array_equal(first, third)
    assert sess.errors() == []
