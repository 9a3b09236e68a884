"""Cost of the FMI layer (fmus/adapter.py under fmpy's FMU2Slave) against the library.

1. get/set of one 3000-value block: fmpy getReal/setReal on the adapter (vectorised numpy
   buffers), the same through a plain pythonfmu slave with one Python getter/setter per value
   (pythonfmu's default), and the in-library copy (numpy copy of the block);
2. per-step overhead: doStep plus a full exchange of every input and output block through
   fmpy, against the library's do_step plus in-place copies of the same blocks, for the Probe
   toy and (if it exists) the rotor with the default 3 x 20 layout.

    .venv/bin/python bench/bench_fmi.py [--repeat 200]
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
import time
from ctypes import c_double, c_uint
from pathlib import Path

import numpy as np

# the Probe example component is test scaffolding (tests/support/probe.py)
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

_PLAIN_SLAVE = '''
import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class PlainBlock(Fmi2Slave):
    """3000 inputs and 3000 outputs, one pythonfmu getter/setter per value (the default)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = np.zeros(3000)
        self.x = np.zeros(3000)
        for i in range(3000):
            self.register_variable(Real(f"u[{i + 1}]", causality=Fmi2Causality.input,
                                        getter=lambda i=i: self.u[i],
                                        setter=lambda v, i=i: self.u.__setitem__(i, v)))
        for i in range(3000):
            self.register_variable(Real(f"x[{i + 1}]", causality=Fmi2Causality.output,
                                        getter=lambda i=i: self.x[i]))

    def do_step(self, t, dt):
        self.x[:] = self.u
        return True
'''


def _session(path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    unzip = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr, md, unzip


def _close(fmu, unzip):
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzip, ignore_errors=True)


def _time(fn, repeat):
    fn()
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat


def bench_block(tmp: Path, repeat: int) -> None:
    from pythonfmu import FmuBuilder
    from support.probe import register

    from fmus.build import build_fmu

    register()
    probe = build_fmu("Probe", {"n_points": 1000}, tmp)  # u and x: 3000 values each
    fmu, vr, _, unzip = _session(probe)
    u_vr = [vr[f"u[{i + 1}]"] for i in range(3000)]
    x_vr = [vr[f"x[{i + 1}]"] for i in range(3000)]
    values = list(np.linspace(0.0, 1.0, 3000))
    t_get = _time(lambda: fmu.getReal(x_vr), repeat)
    t_set = _time(lambda: fmu.setReal(u_vr, values), repeat)
    # pre-allocated ctypes arrays shared with numpy (what a master's hot path should do)
    x_arr, u_arr = (c_uint * 3000)(*x_vr), (c_uint * 3000)(*u_vr)
    out = (c_double * 3000)()
    inp = (c_double * 3000)(*values)
    out_np = np.frombuffer(out, dtype=np.float64)
    c_get = _time(lambda: fmu.fmi2GetReal(fmu.component, x_arr, 3000, out), repeat)
    c_set = _time(lambda: fmu.fmi2SetReal(fmu.component, u_arr, 3000, inp), repeat)
    assert out_np.shape == (3000,)
    from support.Probe import Probe  # the slave class itself, called without FMI

    slave = Probe(instance_name="direct", resources=str(Path(unzip) / "resources"))
    _close(fmu, unzip)
    s_get = _time(lambda: slave.get_real(x_vr), repeat)
    s_set = _time(lambda: slave.set_real(u_vr, values), repeat)

    script = tmp / "PlainBlock.py"
    script.write_text(_PLAIN_SLAVE)
    plain = FmuBuilder.build_FMU(script, dest=tmp)
    fmu, vr, _, unzip = _session(plain)
    u_vr = [vr[f"u[{i + 1}]"] for i in range(3000)]
    x_vr = [vr[f"x[{i + 1}]"] for i in range(3000)]
    p_get = _time(lambda: fmu.getReal(x_vr), repeat)
    p_set = _time(lambda: fmu.setReal(u_vr, values), repeat)
    _close(fmu, unzip)

    src, dst = np.random.default_rng(0).normal(size=3000), np.empty(3000)
    t_copy = _time(lambda: np.copyto(dst, src), repeat * 10)
    print("one 3000-value block                      get [us]   set [us]")
    print(f"  fmpy getReal/setReal -> adapter      {1e6 * t_get:10.1f} {1e6 * t_set:10.1f}")
    print(f"  fmi2GetReal/SetReal, ctypes arrays   {1e6 * c_get:10.1f} {1e6 * c_set:10.1f}")
    print(f"  adapter get_real/set_real (Python)   {1e6 * s_get:10.1f} {1e6 * s_set:10.1f}")
    print(f"  fmpy -> plain pythonfmu (getters)    {1e6 * p_get:10.1f} {1e6 * p_set:10.1f}")
    print(f"  in-library numpy copy                {1e6 * t_copy:10.2f} {1e6 * t_copy:10.2f}")


def bench_step(name: str, cls, build: dict, params: dict, dt: float, repeat: int,
               tmp: Path) -> None:
    from fmus.adapter import resolve_build
    from fmus.build import build_fmu
    from fmus.config import merged_build

    structural, starts = resolve_build(cls, merged_build(build))
    comp = cls(cls.Config(**structural, **{**starts, **params}))
    comp.initialize(0.0)
    ports = cls.ports(comp.config)
    ins = {p.name: np.full(p.size, p.start) for p in ports if p.causality == "input"}
    outs = {p.name: np.empty(p.size) for p in ports if p.causality == "output"}
    state = {"t": 0.0}

    def lib_step():
        for k, v in ins.items():
            comp.inputs[k][:] = v
        comp.do_step(state["t"], dt)
        state["t"] += dt
        for k, v in outs.items():
            v[:] = comp.outputs[k]

    t_lib = _time(lib_step, repeat)

    path = build_fmu(name, build, tmp)
    fmu, vr, md, unzip = _session(path)
    for k, v in params.items():
        setter = {bool: fmu.setBoolean, int: fmu.setInteger, str: fmu.setString}.get(
            type(v), fmu.setReal)
        setter([vr[k]], [v])
    in_vr = [vr[n] for p in ports if p.causality == "input" for n in p.fmi_names()]
    out_vr = [vr[n] for p in ports if p.causality == "output" for n in p.fmi_names()]
    in_values = list(np.concatenate(list(ins.values())))
    fstate = {"t": 0.0}

    def fmu_step():
        fmu.setReal(in_vr, in_values)
        fmu.doStep(fstate["t"], dt)
        fstate["t"] += dt
        fmu.getReal(out_vr)

    def fmu_step_only():
        fmu.doStep(fstate["t"], dt)
        fstate["t"] += dt

    t_fmu = _time(fmu_step, repeat)
    t_only = _time(fmu_step_only, repeat)
    _close(fmu, unzip)
    t_lib_only = _time(lambda: (comp.do_step(state["t"], dt),
                                state.__setitem__("t", state["t"] + dt)), repeat)
    n_in, n_out = len(in_vr), len(out_vr)
    print(f"{name} ({n_in} inputs, {n_out} outputs), per step [us]:")
    print(f"  library do_step + block copies       {1e6 * t_lib:10.1f}")
    print(f"  fmpy set + doStep + get              {1e6 * t_fmu:10.1f}   overhead "
          f"{1e6 * (t_fmu - t_lib):8.1f}")
    print(f"  library do_step alone                {1e6 * t_lib_only:10.1f}")
    print(f"  fmpy doStep alone                    {1e6 * t_only:10.1f}   overhead "
          f"{1e6 * (t_only - t_lib_only):8.1f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200)
    args = ap.parse_args(argv)
    from support.probe import ProbeComponent, register

    from fmus.build import ComponentMissing, component_class

    register()

    with tempfile.TemporaryDirectory(prefix="bench_fmi_") as tmp:
        tmp = Path(tmp)
        bench_block(tmp, args.repeat)
        bench_step("Probe", ProbeComponent, {"n_points": 3}, {}, 0.05, args.repeat * 10, tmp)
        try:
            rotor = component_class("Rotor")
        except ComponentMissing as exc:
            print(f"Rotor: not benchmarked ({exc})")
        else:
            bench_step("Rotor", rotor, {}, {"inflow_model": "uniform", "theta0": 0.15},
                       2.0 * math.pi / 72.0, args.repeat, tmp)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
