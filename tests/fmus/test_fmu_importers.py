"""The importer matrix: every component FMU under fmpy and libcosim, instances that share no
state, and instantiate/free cycles that do not leak.

Expected numbers are the component library's own, driven with the same parameters, inputs and
communication times (libcosim: t_n = n step_ns / 1e9 and the step t_(n+1) - t_n, see
test_fmu_libcosim.py); equality is exact because the adapter only moves float64 values.
"""

from __future__ import annotations

import gc
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
from test_fmu_components import SMALL_BUILD, _component, _set_param
from test_fmu_state import CASES

from fmus.build import build_fmu
from fmus.config import merged_build
from fmus.model_description import resolve_build

STEP_NS = 100_000_000  # 0.1 time units (1/Omega), about 5.7 degrees of azimuth


def _library(name, params):
    cls = _component(name)
    structural, starts = resolve_build(cls, merged_build(SMALL_BUILD))
    return cls(cls.Config(**structural, **{**starts, **params}))


@pytest.mark.parametrize("name", ["Rotor", "Wake", "Vortex"])
def test_libcosim_runs_each_fmu(name, fmu_dir):
    params, inputs_at = CASES[name]
    path = build_fmu(name, SMALL_BUILD, fmu_dir)
    md = read_model_description(str(path))
    types = {v.name: v.type for v in md.modelVariables}
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=STEP_NS)
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(path), instance_name="c"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    for k, v in params.items():
        setter = {"Real": ex.real_initial_value, "Integer": ex.integer_initial_value,
                  "Boolean": ex.boolean_initial_value, "String": ex.string_initial_value}
        assert setter[types[k]](idx, vr[k], v), k
    man = CosimManipulator.create_override()
    obs = CosimObserver.create_last_value()
    ex.add_manipulator(manipulator=man)
    ex.add_observer(observer=obs)
    comp = _library(name, params)
    comp.initialize(0.0)
    outputs = {p: [vr[n] for n in ([p] if p in vr else
                                   [f"{p}[{i + 1}]" for i in range(a.size)])]
               for p, a in comp.outputs.items()}
    in_names = {p: [vr[n] for n in ([p] if p in vr else
                                    [f"{p}[{i + 1}]" for i in range(a.size)])]
                for p, a in comp.inputs.items()}
    for n in range(3):
        t0, t1 = n * STEP_NS / 1e9, (n + 1) * STEP_NS / 1e9
        for port, values in inputs_at(t0).items():
            values = np.asarray(values, dtype=float)
            assert man.slave_real_values(idx, in_names[port], list(values))
            comp.inputs[port][:] = values
        assert ex.step(1), f"{name}: libcosim step {n} failed"
        comp.do_step(t0, t1 - t0)
        for port, refs in outputs.items():
            got = np.array(obs.last_real_values(idx, refs))
            assert np.array_equal(got, comp.outputs[port]), (name, port, n)
    assert np.all(np.isfinite(comp.outputs[next(iter(comp.outputs))]))
    del ex, man, obs  # terminate and free now, while Python is fully alive
    gc.collect()


@pytest.mark.parametrize("name", ["Rotor", "Wake"])
def test_two_instances_share_no_state(name, session_factory, fmu_dir):
    # two instances of one FMU, stepped in turns with different inputs: each must give exactly
    # its own library run
    params, inputs_at = CASES[name]
    path = build_fmu(name, SMALL_BUILD, fmu_dir)
    dt = 2.0 * math.pi / 36.0
    scales = (1.0, 1.7)
    sessions, comps = [], []
    for i in range(len(scales)):
        s = session_factory(path, instance_name=f"i{i}")
        for k, v in params.items():
            _set_param(s, k, v)
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        c = _library(name, params)
        c.initialize(0.0)
        sessions.append(s)
        comps.append(c)
    md = read_model_description(str(path))
    vrs = {}
    for v in md.modelVariables:
        vrs.setdefault(v.name.split("[")[0], []).append(v.valueReference)
    for n in range(3):
        t = n * dt
        for s, c, scale in zip(sessions, comps, scales):
            for port, values in inputs_at(t).items():
                values = scale * np.asarray(values, dtype=float)
                if port == "probe_x" or port.startswith("ll_x"):
                    values = np.asarray(inputs_at(t)[port], dtype=float)  # geometry as is
                s.fmu.setReal(vrs[port], list(values))
                c.inputs[port][:] = values
            s.fmu.doStep(t, dt)
            c.do_step(t, dt)
        for s, c in zip(sessions, comps):
            for port, arr in c.outputs.items():
                assert np.array_equal(s.get(vrs[port]), arr), (name, port, n)
    a, b = (np.concatenate([c.outputs[p] for p in c.outputs]) for c in comps)
    assert not np.array_equal(a, b)  # the two runs really differ


_CYCLES = """
import gc, shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

def rss_mb():
    with open("/proc/self/status") as f:
        return next(int(ln.split()[1]) for ln in f if ln.startswith("VmRSS:")) / 1024.0

path = sys.argv[1]
md = read_model_description(path)
unzip = extract(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cycle")
theta0 = {v.name: v.valueReference for v in md.modelVariables}["theta0"]

def cycle():
    fmu.instantiate()
    fmu.setReal([theta0], [0.12])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.1)
    fmu.terminate()
    fmu.freeInstance()

for _ in range(5):  # warm-up: imports, numba, first allocations
    cycle()
gc.collect()
before = rss_mb()
for _ in range(50):
    cycle()
gc.collect()
print(rss_mb() - before)
fmu.freeLibrary()
shutil.rmtree(unzip, ignore_errors=True)
"""


def test_instantiate_free_cycles_do_not_leak(fmu_dir, tmp_path):
    # 50 instantiate / initialise / step / terminate / free cycles of the Rotor on one loaded
    # FMU, in a process of its own (as fmpy simulate or libcosim load an FMU: extracted once;
    # a second extracted copy of the same FMU in one process crashes pythonfmu 0.7 at its second
    # fmi2Instantiate, docs/fmus.md): resident memory grows by less than 50 MB (the issue's
    # bound; a component with its arrays leaked per cycle would show as tens of MB)
    if not Path("/proc/self/status").is_file():
        pytest.skip("no /proc/self/status")
    path = build_fmu("Rotor", SMALL_BUILD, fmu_dir)
    run = subprocess.run([sys.executable, "-c", _CYCLES, str(path)], capture_output=True,
                         text=True, cwd=tmp_path, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    grown = float(run.stdout.strip().splitlines()[-1])
    assert grown < 50.0, f"RSS grew by {grown:.1f} MB over 50 cycles"
