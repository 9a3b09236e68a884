"""The adapter and builder on the Probe example component (tests/support/probe.py), through fmpy.

The reference for every FMU number is the component library itself, called directly with the
same parameters, inputs and times: the adapter must only move numbers, so equality is exact.
Where a test also checks the numbers' physics, the expected value is the closed-form solution
of the toy's linear ODE dx/dt = g s u - k x (module docstring of tests/support/probe.py).
"""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard
from fmpy.validation import validate_fmu
from support.probe import ProbeComponent, ProbeConfig

from fmus.build import build_fmu, find_fmu, fmu_path, fmu_stem

N = 3  # PROBE_BUILD in conftest.py


def library_run(params, t0, dt, u_seq, scale_seq):
    """The library's output history: x at t0 and after each step."""
    comp = ProbeComponent(ProbeConfig(n_points=N, **params))
    comp.initialize(t0)
    xs, clocks = [comp.outputs["x"].copy()], [comp.outputs["clock"][0]]
    t = t0
    for u, s in zip(u_seq, scale_seq):
        comp.inputs["u"][:] = u
        comp.inputs["scale"][0] = s
        comp.do_step(t, dt)
        t = t0 + (len(xs)) * dt
        xs.append(comp.outputs["x"].copy())
        clocks.append(comp.outputs["clock"][0])
    return np.array(xs), np.array(clocks)


def fmu_run(sess, params, t0, dt, u_seq, scale_seq):
    f, vr = sess.fmu, sess.vr
    for name, value in params.items():
        if isinstance(value, bool):
            f.setBoolean([vr[name]], [value])
        elif isinstance(value, int):
            f.setInteger([vr[name]], [value])
        elif isinstance(value, str):
            f.setString([vr[name]], [value])
        else:
            f.setReal([vr[name]], [value])
    f.setupExperiment(startTime=t0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    x_vr, u_vr = sess.block("x", 3 * N), sess.block("u", 3 * N)
    xs, clocks = [sess.get(x_vr)], [sess.get([vr["clock"]])[0]]
    t = t0
    for u, s in zip(u_seq, scale_seq):
        f.setReal(u_vr, list(u))
        f.setReal([vr["scale"]], [s])
        f.doStep(t, dt)
        t = t0 + len(xs) * dt
        xs.append(sess.get(x_vr))
        clocks.append(sess.get([vr["clock"]])[0])
    return np.array(xs), np.array(clocks)


def _inputs(n_steps, seed=1):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n_steps, 3 * N)), 1.0 + 0.1 * rng.normal(size=n_steps)


def test_fmu_matches_library_exactly(probe_fmu, session_factory):
    params = {"gain": 0.8, "damping": 0.7, "x0_offset": 0.2}
    u_seq, s_seq = _inputs(12)
    t0, dt = 0.3, 0.05
    ref_x, ref_clock = library_run(params, t0, dt, u_seq, s_seq)
    sess = session_factory(probe_fmu)
    x, clock = fmu_run(sess, params, t0, dt, u_seq, s_seq)
    assert np.array_equal(x, ref_x)  # the adapter only moves numbers: exact
    assert np.array_equal(clock, ref_clock)
    assert sess.errors() == []


def test_exact_integrator_against_closed_form(probe_fmu, session_factory):
    # constant u and s: x(t) = x_inf + (x0 - x_inf) exp(-k (t - t0)), x_inf = g s u / k.
    # n steps of the per-step closed form accumulate a few ulps per step: 1e-13 relative.
    g, k, s = 1.3, 0.9, 0.7
    u = np.linspace(-1.0, 1.0, 3 * N)
    sess = session_factory(probe_fmu)
    x, _ = fmu_run(sess, {"gain": g, "damping": k}, 0.0, 0.1, [u] * 20, [s] * 20)
    x0 = 0.1 * np.repeat(np.arange(1, N + 1), 3) * np.tile([1.0, 2.0, 3.0], N)
    t = 0.1 * np.arange(21)[:, None]
    x_inf = g * s * u / k
    expected = x_inf + (x0 - x_inf) * np.exp(-k * t)
    np.testing.assert_allclose(x, expected, rtol=1e-13, atol=1e-15)


def test_integer_boolean_string_parameters(probe_fmu, session_factory):
    # Euler with one sub-step is x1 = x0 + dt (g s u - k x0) (definition of the scheme);
    # frozen points do not move.
    u = np.full(3 * N, 0.5)
    sess = session_factory(probe_fmu)
    x, _ = fmu_run(sess, {"method": "euler", "n_substeps": 1, "damping": 0.4}, 0.0, 0.2,
                   [u], [1.0])
    assert np.array_equal(x[1], x[0] + 0.2 * (1.0 * 1.0 * u - 0.4 * x[0]))
    sess2 = session_factory(probe_fmu, instance_name="frozen")
    x, _ = fmu_run(sess2, {"frozen": True}, 0.0, 0.2, [u] * 3, [1.0] * 3)
    assert np.array_equal(x[3], x[0])
    f, vr = sess2.fmu, sess2.vr
    assert f.getInteger([vr["n_points"]]) == [N]
    assert f.getBoolean([vr["frozen"]]) == [True]
    assert f.getString([vr["method"]]) == [b"exact"]


@pytest.mark.parametrize("name,value,needle", [
    ("damping", -0.3, "damping=-0.3"),
    ("n_substeps", 0, "n_substeps=0"),
    ("method", "rk4", "method='rk4'"),
])
def test_invalid_parameter_gives_error_status_and_message(probe_fmu, session_factory, name,
                                                          value, needle):
    sess = session_factory(probe_fmu)
    f, vr = sess.fmu, sess.vr
    {float: f.setReal, int: f.setInteger, str: f.setString}[type(value)]([vr[name]], [value])
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    errors = sess.errors()
    assert any(needle in m for m in errors), sess.messages
    assert all(s == 3 for s, _, m in sess.messages if needle in m)  # fmi2Error, not fatal
    with pytest.raises(FMICallException) as exc:
        f.doStep(0.0, 0.1)
    assert exc.value.status == fmi2Discard
    assert any(needle in m and "fmi2DoStep" in m for m in sess.errors())
    sess.close()  # terminate and free work after the failure (a raised exception would crash)


def test_runtime_component_error_is_logged(probe_fmu, session_factory):
    sess = session_factory(probe_fmu)
    f, vr = sess.fmu, sess.vr
    f.setReal([vr["x_limit"]], [0.5])
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.setReal(sess.block("u", 3 * N), [10.0] * (3 * N))
    with pytest.raises(FMICallException) as exc:
        for n in range(5):
            f.doStep(0.1 * n, 0.1)
    assert exc.value.status == fmi2Discard
    assert any("x_limit=0.5" in m and "fmi2DoStep" in m for m in sess.errors())
    sess.close()


def test_outputs_during_initialization_are_calculated(probe_fmu, session_factory):
    sess = session_factory(probe_fmu)
    f, vr = sess.fmu, sess.vr
    x_vr = sess.block("x", 3 * N)
    assert np.array_equal(sess.get(x_vr), np.zeros(3 * N))  # before init: start values
    f.setupExperiment(startTime=2.0)
    f.enterInitializationMode()
    f.setReal([vr["x0_offset"]], [0.25])
    # initialize(t0): point i at x0_offset * (i + 1) * (1, 2, 3)
    expected = 0.25 * np.repeat(np.arange(1, N + 1), 3) * np.tile([1.0, 2.0, 3.0], N)
    assert np.array_equal(sess.get(x_vr), expected)
    f.setReal([vr["x0_offset"]], [0.5])  # a parameter change rebuilds the component
    assert np.array_equal(sess.get(x_vr), 2.0 * expected)
    assert sess.get([vr["clock"]])[0] == 2.0
    f.exitInitializationMode()
    assert np.array_equal(sess.get(x_vr), 2.0 * expected)


def test_fixed_parameter_after_initialization_is_refused(probe_fmu, session_factory):
    sess = session_factory(probe_fmu)
    f, vr = sess.fmu, sess.vr
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.setReal([vr["gain"]], [5.0])
    assert f.getReal([vr["gain"]]) == [1.0]
    assert any("gain" in m and "cannot be set" in m for m in sess.errors())
    f.setReal([vr["x[1]"]], [5.0])  # outputs are never settable
    assert any("x[1]" in m for m in sess.errors())


def test_fmu_state_roundtrip(probe_fmu, session_factory):
    # restoring a saved state and repeating the same steps reproduces them exactly
    u_seq, s_seq = _inputs(6, seed=3)
    sess = session_factory(probe_fmu)
    f = sess.fmu
    fmu_run(sess, {}, 0.0, 0.1, u_seq[:3], s_seq[:3])
    x_vr, u_vr = sess.block("x", 3 * N), sess.block("u", 3 * N)
    state = f.getFMUstate()
    blob = f.serializeFMUstate(state)

    def steps():
        out = []
        for n in range(3, 6):
            f.setReal(u_vr, list(u_seq[n]))
            f.setReal([sess.vr["scale"]], [s_seq[n]])
            f.doStep(0.1 * n, 0.1)
            out.append(sess.get(x_vr))
        return np.array(out)

    first = steps()
    f.setFMUstate(state)
    again = steps()
    f.setFMUstate(f.deSerializeFMUstate(blob))
    third = steps()
    f.freeFMUstate(state)
    ref_x, _ = library_run({}, 0.0, 0.1, u_seq, s_seq)
    assert np.array_equal(first, ref_x[4:])
    assert np.array_equal(again, first)
    assert np.array_equal(third, first)


def test_model_description(probe_fmu):
    assert validate_fmu(str(probe_fmu)) == []  # fmpy's schema, structure and unit checks
    from fmpy import read_model_description

    md = read_model_description(str(probe_fmu))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert len(outputs) == 3 * N + 2
    assert [u.variable for u in md.initialUnknowns] == outputs
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["u[4]"].unit == "Omega R" and by_name["damping"].unit == "Omega"
    assert "[Omega R]" in by_name["u[4]"].description and "[point][xyz]" in \
        by_name["u[4]"].description
    assert by_name["n_points"].variability == "constant" and by_name["n_points"].start == "3"
    assert by_name["method"].type == "String" and by_name["frozen"].type == "Boolean"
    assert md.coSimulation.canGetAndSetFMUstate
    with zipfile.ZipFile(probe_fmu) as z:
        stored = json.loads(z.read("resources/fmu_build_config.json"))
        names = z.namelist()
    assert stored["build_config"] == {"n_points": N}
    # the code is bundled under its unique name (tests/fmus/test_fmu_bundle.py), never under
    # the names the importer's own path may provide
    assert not any(n.startswith(("resources/components", "resources/fmus")) for n in names)
    assert f"resources/{stored['bundle']}/support/probe.py" in names


def test_simulate_fmu(probe_fmu):
    # fmpy's own master: communication points start + n * interval, inputs at start values
    params = {"gain": 0.5, "damping": 0.25}
    res = simulate_fmu(str(probe_fmu), start_time=0.0, stop_time=1.0, output_interval=0.125,
                       start_values={**params, "u[1]": 1.0, "u[5]": -2.0}, output=["x[1]",
                                                                                   "x[5]"])
    u = np.zeros(3 * N)
    u[0], u[4] = 1.0, -2.0
    ref_x, _ = library_run(params, 0.0, 0.125, [u] * 8, [1.0] * 8)
    assert np.array_equal(res["x[1]"], ref_x[:, 0])
    assert np.array_equal(res["x[5]"], ref_x[:, 4])


def test_build_cache_and_names(fmu_dir, probe_fmu):
    mtime = probe_fmu.stat().st_mtime_ns
    again = build_fmu("Probe", {"n_points": N}, fmu_dir)
    assert again == probe_fmu and again.stat().st_mtime_ns == mtime  # cached, not rebuilt
    assert find_fmu("Probe", {"n_points": N}, fmu_dir) == probe_fmu
    assert fmu_stem("Probe", {"n_points": 5}) != probe_fmu.stem
    assert find_fmu("Probe", {"n_points": 5}, fmu_dir) is None
    # a non-default parameter start is part of the name too
    assert fmu_stem("Probe", {"n_points": N, "gain": 2.0}) != probe_fmu.stem
    assert fmu_path("Probe", {"n_points": N}, fmu_dir) == probe_fmu
    manifest = json.loads(probe_fmu.with_suffix(".json").read_text())
    assert manifest["structural"] == {"n_points": N} and manifest["n_variables"] == 8 + 9 + 1 + 11


def test_invalid_build_configuration_is_refused(fmu_dir):
    with pytest.raises(ValueError, match="n_points=0"):
        build_fmu("Probe", {"n_points": 0}, fmu_dir)


def test_stale_fmu_refuses_to_run(probe_fmu, tmp_path, session_factory):
    # an FMU whose recorded variable signature differs from what the installed component
    # declares (component changed after the build) logs an error and refuses to step
    stale = tmp_path / "stale.fmu"
    with zipfile.ZipFile(probe_fmu) as src, zipfile.ZipFile(stale, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "resources/fmu_build_config.json":
                cfg = json.loads(data)
                cfg["signature"] = "0" * 16
                data = json.dumps(cfg).encode()
            dst.writestr(item, data)
    sess = session_factory(stale)
    sess.fmu.setupExperiment(startTime=0.0)
    sess.fmu.enterInitializationMode()
    sess.fmu.exitInitializationMode()
    assert any("rebuild" in m for m in sess.errors())
    with pytest.raises(FMICallException):
        sess.fmu.doStep(0.0, 0.1)
