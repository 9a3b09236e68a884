"""Self-contained FMUs (fmus/bundle.py, DESIGN.md §6): each FMU carries the whole `components`
and `fmus` packages under a name unique to the code, every import of them is rewritten, two
versions run side by side in one process, and every FMU runs under `fmpy simulate` in a clean
virtual environment that holds only fmpy, numpy, scipy, numba and pythonfmu.

The expected numbers of the clean-environment runs are the component library's own, run here
with the same parameters, inputs and communication points: the FMU must compute exactly what
the library computes (fmpy writes each value with str(float), which round-trips exactly).
"""

from __future__ import annotations

import csv
import json
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from test_fmu_components import NB, NS, SMALL_BUILD, blade_nodes

import fmus
from fmus import bundle
from fmus.build import build_fmu, component_class
from fmus.config import merged_build
from fmus.model_description import resolve_build

PROJECT = Path(fmus.__file__).resolve().parent.parent
FORBIDDEN = ("components", "fmus", "orchestrator", "scenarios")


def _members(path):
    with zipfile.ZipFile(path) as z:
        return {n: z.read(n) for n in z.namelist()}


def test_rewrite_forms():
    src = ("import os, components.rotor\n"
           "import fmus.adapter as fa\n"
           "from components.common import (Component,\n    Port)\n"
           "from .local import x\n"
           "def f():\n    from fmus import config\n    return 'components.analytic', "
           "'components/x', 'components'\n")
    out = bundle.rewrite_imports(src, "B", ("components", "fmus"))
    assert out == ("import os, B.components.rotor; from B import components\n"
                   "import B.fmus.adapter as fa\n"
                   "from B.components.common import (Component,\n    Port)\n"
                   "from .local import x\n"
                   "def f():\n    from B.fmus import config\n    return 'B.components.analytic', "
                   "'components/x', 'components'\n")
    assert bundle.unbundled_references(out, ("components", "fmus")) == []


def test_fmu_carries_whole_packages_with_every_import_rewritten(fmu_dir):
    path = build_fmu("Rotor", SMALL_BUILD, fmu_dir)
    members = _members(path)
    name = json.loads(members["resources/fmu_build_config.json"])["bundle"]
    assert name.startswith(bundle.PREFIX)
    # every file of the packages, found by walking them (no list of files anywhere), except the
    # host-only modules (they import the orchestrator: the builder's command line)
    code = bundle.collect("components.rotor", PROJECT)
    assert code.name == name and code.left_out == ("fmus/build.py",)
    for pkg in bundle.BUNDLED_PACKAGES:
        for f in (PROJECT / pkg).rglob("*"):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".pyc":
                rel = f.relative_to(PROJECT).as_posix()
                assert (f"resources/{name}/{rel}" in members) != (rel in code.left_out), rel
    script = members["resources/slavemodule.txt"].decode().strip()
    assert script != "Rotor" and f"resources/{script}.py" in members
    checked = 0
    for n, data in members.items():
        if n.endswith(".py") and (n.startswith(f"resources/{name}/") or
                                  n == f"resources/{script}.py"):
            assert bundle.unbundled_references(data.decode(), FORBIDDEN) == [], n
            checked += 1
    assert checked > 20
    assert f"from {name}.fmus.adapter import ComponentSlave" in \
        members[f"resources/{script}.py"].decode()
    md = read_model_description(str(path))
    for needle in (f"resources/{name}", "numpy", "scipy", "numba"):
        assert needle in md.description


def _variant(path, out, kind):
    """A copy of the FMU at ``path`` whose bundled code differs (the component's kind is
    ``kind``) under another bundle and script name, as a build of other code would be."""
    members = _members(path)
    old = json.loads(members["resources/fmu_build_config.json"])["bundle"]
    old_script = members["resources/slavemodule.txt"].decode().strip()
    new, new_script = bundle.PREFIX + "0" * 12, "Rotor_variant000"
    with zipfile.ZipFile(out, "w") as z:
        for n, data in members.items():
            n2 = n.replace(old, new).replace(old_script, new_script)
            if n.endswith((".py", ".json", ".txt")):
                text = data.decode().replace(old, new).replace(old_script, new_script)
                if n.endswith("components/rotor/component.py"):
                    assert 'kind = "Rotor"' in text
                    text = text.replace('kind = "Rotor"', f'kind = "{kind}"')
                data = text.encode()
            z.writestr(n2, data)
    return out


def test_two_versions_side_by_side(fmu_dir, tmp_path, session_factory):
    # both FMUs in one process: each runs its own code (its kind in its messages), although
    # the model name, the packages and the script are the same
    path = build_fmu("Rotor", SMALL_BUILD, fmu_dir)
    other = _variant(path, tmp_path / "Rotor_variant.fmu", "RotorVariant")
    sessions = [session_factory(p, instance_name=f"r{i}") for i, p in enumerate((path, other))]
    for s in sessions:
        s.fmu.setReal([s.vr["solidity"]], [-0.05])
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
    assert any("(Rotor):" in m and "solidity=-0.05" in m for m in sessions[0].errors())
    assert any("(RotorVariant):" in m and "solidity=-0.05" in m for m in sessions[1].errors())
    assert not any("RotorVariant" in m for m in sessions[0].errors())


def _read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def _library_history(name, params, inputs, times):
    cls = component_class(name)
    structural, starts = resolve_build(cls, merged_build(SMALL_BUILD))
    comp = cls(cls.Config(**structural, **{**starts, **params}))
    for port, values in inputs.items():
        comp.inputs[port][:] = values
    comp.initialize(times[0])
    rows = [{k: v.copy() for k, v in comp.outputs.items()}]
    for t0, t1 in zip(times[:-1], times[1:]):
        comp.do_step(t0, t1 - t0)
        rows.append({k: v.copy() for k, v in comp.outputs.items()})
    return comp, rows


DT = 2.0 * np.pi / 36.0
x0, x1 = blade_nodes(0.0), blade_nodes(DT)
CASES = {
    # the rotor alone with its internal uniform inflow (momentum theory)
    "Rotor": ({"inflow_model": "uniform", "theta0": 0.15}, {}),
    # W on a small grid, a fixed blade pair shedding its starting vortex
    "Wake": ({"grid_x0": -1.25, "grid_y0": -1.25, "grid_z0": -1.0, "grid_h": 0.25,
              "grid_nx": 10, "grid_ny": 10, "grid_nz": 8},
             {"ll_x0": x0.ravel(), "ll_x1": x1.ravel(), "ll_gamma": np.full(NB * NS, 0.01),
              "probe_x": (0.5 * (x1[:, 1:] + x1[:, :-1])).ravel()}),
    # V frozen (Eq. 21): one probe on the core radius on the advancing side
    "Vortex": ({"free": False}, {"probe_x": np.r_[0.0, -0.4484, 0.0,
                                                   np.zeros(3 * NB * NS - 3)]}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_fmu_runs_in_clean_environment(name, clean_venv, clean_env, fmu_dir, tmp_path):
    path = build_fmu(name, SMALL_BUILD, fmu_dir)
    params, inputs = CASES[name]
    probe = subprocess.run([str(clean_venv / "python"), "-c", "import components"],
                           capture_output=True, text=True, cwd=tmp_path, env=clean_env)
    assert "No module named 'components'" in probe.stderr  # the project is not there
    starts = []
    for k, v in params.items():
        starts += [k, str(v).lower() if isinstance(v, bool) else str(v)]
    for port, values in inputs.items():
        for i, v in enumerate(values):
            # a leading blank: argparse takes "-2.4e-17" for an option, float() ignores it
            starts += [f"{port}[{i + 1}]", f" {float(v)!r}"]
    out = tmp_path / "out.csv"
    n_steps = 3
    run = subprocess.run([str(clean_venv / "fmpy"), "simulate", str(path), "--stop-time",
                          repr(n_steps * DT), "--output-interval", repr(DT), "--output-file",
                          str(out), "--start-values", *starts],
                         capture_output=True, text=True, cwd=tmp_path, env=clean_env,
                         timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    res = _read_csv(out)
    times = res["time"]
    assert len(times) == n_steps + 1
    comp, rows = _library_history(name, params, inputs, list(times))
    for port in comp.outputs:
        names = [port] if f"{port}" in res else [f"{port}[{i + 1}]"
                                                 for i in range(comp.outputs[port].size)]
        got = np.array([res[n] for n in names]).T
        want = np.array([r[port] for r in rows])
        assert np.array_equal(got, want), (name, port)
    if name == "Vortex":  # Eq. 21 at r = r_c: |v| = v_c, upflow on the advancing side
        np.testing.assert_allclose(res["v_probe[3]"], 0.0857, rtol=1e-12)
    if name == "Rotor":
        assert res["CT"][-1] > 0

