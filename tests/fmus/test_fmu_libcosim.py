"""The Probe FMU under libcosim (libcosimpy), the second, independent FMI importer.

libcosim counts time in integer nanoseconds and hands the FMU t_n = n * step_ns / 1e9 (a
correctly rounded division) and the step size as the difference of two such doubles,
t_(n+1) - t_n (measured: the nominal step_ns / 1e9 does not reproduce its numbers bit for bit),
so the library reference is driven with exactly those times. The
expected numbers are the library's own (exact equality: the adapter only moves numbers).
"""

from __future__ import annotations

import gc

import numpy as np
from libcosimpy.CosimEnums import CosimExecutionState
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
from support.probe import ProbeComponent, ProbeConfig

N = 3  # conftest.PROBE_BUILD
STEP_NS = 50_000_000  # 0.05 time units (1/Omega)


def _execution(fmu_path):
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=STEP_NS)
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmu_path),
                                                         instance_name="probe"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    man = CosimManipulator.create_override()
    obs = CosimObserver.create_last_value()
    ex.add_manipulator(manipulator=man)
    ex.add_observer(observer=obs)
    return ex, idx, vr, man, obs


def test_libcosim_steps_match_library(probe_fmu):
    rng = np.random.default_rng(7)
    n_steps = 8
    u_seq = rng.normal(size=(n_steps, 3 * N))
    s_seq = 1.0 + 0.1 * rng.normal(size=n_steps)
    ex, idx, vr, man, obs = _execution(probe_fmu)
    assert ex.real_initial_value(idx, vr["damping"], 0.7)
    assert ex.real_initial_value(idx, vr["gain"], 1.2)
    assert ex.integer_initial_value(idx, vr["n_substeps"], 3)
    assert ex.string_initial_value(idx, vr["method"], "euler")
    u_vr = [vr[f"u[{i + 1}]"] for i in range(3 * N)]
    x_vr = [vr[f"x[{i + 1}]"] for i in range(3 * N)]

    comp = ProbeComponent(ProbeConfig(n_points=N, damping=0.7, gain=1.2, n_substeps=3,
                                      method="euler"))
    comp.initialize(0.0)
    for n in range(n_steps):
        assert man.slave_real_values(idx, u_vr, list(u_seq[n]))
        assert man.slave_real_values(idx, [vr["scale"]], [float(s_seq[n])])
        assert ex.step(1)
        comp.inputs["u"][:] = u_seq[n]
        comp.inputs["scale"][0] = s_seq[n]
        t0, t1 = n * STEP_NS / 1e9, (n + 1) * STEP_NS / 1e9
        comp.do_step(t0, t1 - t0)
        got = np.array(obs.last_real_values(idx, x_vr))
        assert np.array_equal(got, comp.outputs["x"])
        assert obs.last_real_values(idx, [vr["clock"]])[0] == (n + 1) * STEP_NS / 1e9
    # free the execution (and so the FMU instance) now, while Python is fully alive, rather
    # than at interpreter shutdown
    del ex, man, obs
    gc.collect()


def test_libcosim_invalid_parameter_fails_cleanly(probe_fmu):
    # damping < 0 is refused by ProbeComponent.validate_config: the FMU logs it and refuses
    # the step (fmi2Discard); libcosim reports a failed step instead of crashing.
    ex, idx, vr, man, obs = _execution(probe_fmu)
    assert ex.real_initial_value(idx, vr["damping"], -1.0)
    assert not ex.step(1)
    assert ex.status().state == CosimExecutionState.ERROR.value
    del ex, man, obs
    gc.collect()
