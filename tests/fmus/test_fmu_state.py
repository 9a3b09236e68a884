"""fmi2GetFMUstate / fmi2SetFMUstate / fmi2SerializeFMUstate of the Rotor, Wake and Vortex FMUs.

The state must hold every internal array, not only the variables pythonfmu's default covers
(those with setters): after a few steps the state is saved, the continuation recorded, and the
same continuation must come out bit for bit (the component is deterministic) from
- the same instance restored from the saved state,
- the same instance restored from the serialised state,
- a fresh instance of the FMU (never stepped, default parameters) restored from the serialised
  state: anything the state left out would keep its fresh value there.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from test_fmu_components import DT, NB, NS, SMALL_BUILD, _component, _set_param, blade_nodes

from fmus.build import build_fmu

RNG = np.random.default_rng(3)
V_EXT = 0.01 * RNG.normal(size=3 * 27)
V_WAKE = -0.02 + 0.005 * RNG.normal(size=3 * NB * NS)


def _wake_inputs(t):
    x0, x1 = blade_nodes(t), blade_nodes(t + DT)
    return {"ll_x0": x0.ravel(), "ll_x1": x1.ravel(),
            "ll_gamma": 0.01 * (1.0 + np.sin(t)) * np.ones(NB * NS),
            "probe_x": (0.5 * (x1[:, 1:] + x1[:, :-1])).ravel(), "v_ext": V_EXT}


CASES = {
    "Rotor": ({"max_substep": 0.05},
              lambda t: {"theta0": [0.12 + 0.01 * np.sin(t)], "theta1c": [0.01],
                         "theta1s": [-0.02], "v_wake": V_WAKE * (1 + 0.1 * np.cos(t)),
                         "v_vortex": np.zeros(3 * NB * NS)}),
    "Wake": ({"grid_x0": -1.25, "grid_y0": -1.25, "grid_z0": -1.0, "grid_h": 0.25,
              "grid_nx": 10, "grid_ny": 10, "grid_nz": 8, "mu": 0.05}, _wake_inputs),
    "Vortex": ({"free": True, "grid_x0": -1.0, "grid_y0": -1.4, "grid_z0": -1.4,
                "grid_h": 0.2, "grid_nx": 10, "grid_ny": 14, "grid_nz": 14},
               lambda t: {"probe_x": blade_nodes(t + DT)[:, 1:].ravel(),
                          "v_ext": np.tile([0.0, 0.01, 0.0], 27) + V_EXT}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_state_restores_every_internal_array(name, session_factory, fmu_dir):
    _component(name)
    params, inputs_at = CASES[name]
    path = build_fmu(name, SMALL_BUILD, fmu_dir)
    md = read_model_description(str(path))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    inputs = {}
    for v in md.modelVariables:
        if v.causality == "input":
            inputs.setdefault(v.name.split("[")[0], []).append(v.valueReference)

    def step(sess, n):
        t = n * DT
        for port, values in inputs_at(t).items():
            sess.fmu.setReal(inputs[port], list(np.asarray(values, dtype=float)))
        sess.fmu.doStep(t, DT)
        return sess.get(outputs)

    sess = session_factory(path, instance_name="a")
    for k, v in params.items():
        _set_param(sess, k, v)
    sess.fmu.setupExperiment(startTime=0.0)
    sess.fmu.enterInitializationMode()
    sess.fmu.exitInitializationMode()
    for n in range(2):
        step(sess, n)
    state = sess.fmu.getFMUstate()
    blob = sess.fmu.serializeFMUstate(state)
    first = np.array([step(sess, n) for n in range(2, 5)])

    sess.fmu.setFMUstate(state)
    again = np.array([step(sess, n) for n in range(2, 5)])
    sess.fmu.setFMUstate(sess.fmu.deSerializeFMUstate(blob))
    third = np.array([step(sess, n) for n in range(2, 5)])
    sess.fmu.freeFMUstate(state)

    fresh = session_factory(path, instance_name="b")
    fresh.fmu.setupExperiment(startTime=0.0)
    fresh.fmu.enterInitializationMode()
    fresh.fmu.exitInitializationMode()
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(blob))
    fourth = np.array([step(fresh, n) for n in range(2, 5)])

    assert np.all(np.isfinite(first))
    for other in (again, third, fourth):
        assert np.array_equal(other, first), np.argwhere(other != first)[:5]
    assert sess.errors() == [] and fresh.errors() == []
