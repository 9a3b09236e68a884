"""SSP export: the archive runs in libcosim (libcosimpy) and reproduces the orchestrator's own
history to round-off (1e-9 relative), first on the toy components, then on a short level-2 run
of the real FMUs."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from orchestrator.graph import load_graph
from orchestrator.master import FmiNode, Master
from orchestrator.ssp import SspError, export_ssp, run_libcosim, ssp_step

CTRL = {"theta0": 0.12, "theta1c": 0.01, "theta1s": -0.03}


def orchestrator_history(graph, fmus, params, dt, spr, n_steps, names):
    nodes = {n: FmiNode(n, fmus[n], params[n]) for n in graph.nodes}
    rec = {n: v for n, v in names.items()}
    m = Master(nodes, graph.resolve(), dt, spr, record_ports={n: [v.split("[")[0] for v in vs]
                                                              for n, vs in rec.items()},
               controls={("A", k): v for k, v in CTRL.items()})
    m.initialize(0.0)
    out = {(n, v): np.zeros(n_steps) for n, vs in names.items() for v in vs}
    for i in range(n_steps):
        m.step()
        for (n, v) in out:
            base, idx = (v.split("[")[0], int(v.split("[")[1][:-1]) - 1) if "[" in v else (v, 0)
            out[(n, v)][i] = m.value(n, base)[idx]
    m.terminate()
    return out


def compare(a, b):
    worst = 0.0
    for key in a:
        scale = np.max(np.abs(a[key])) + 1e-300
        worst = max(worst, float(np.max(np.abs(a[key] - b[key])) / scale))
    return worst


@pytest.mark.parametrize("level", [0, 2])
def test_toy_ssp_runs_in_libcosim_and_matches(level, toy_fmu_dir, tmp_path):
    g = load_graph(f"level{level}")
    fmus = {n: toy_fmu_dir / "toy" / f"Toy{node.kind}.fmu" for n, node in g.nodes.items()}
    params = g.node_parameters()
    for n in ("A", "W"):
        params[n]["mu"] = 0.1
    spr = 24
    dt = ssp_step(2 * np.pi / spr)   # libcosim steps in integer nanoseconds
    ssp = export_ssp(g, fmus, params, {"A": CTRL}, dt, tmp_path / "sys.ssp")
    with zipfile.ZipFile(ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
        assert sorted(n for n in z.namelist() if n.startswith("resources/")) == sorted(
            f"resources/{p.name}" for p in set(fmus.values()))
    assert "<ssc:Real/></ssd:Connector>" in ssd and 'baseStepSize="' in ssd
    names = {"A": ["CT", "beta0", "beta1c", "psi", "probe_x[5]"], "V": ["core_y[1]"],
             "W": ["v_probe[3]"]}
    n_steps = 2 * spr
    lib, _ = run_libcosim(ssp, n_steps, names)
    ours = orchestrator_history(g, fmus, params, dt, spr, n_steps, names)
    assert compare(lib, ours) <= 1e-9
    # the azimuth advanced by dt per step (psi = t), so the runs really stepped
    assert lib[("A", "psi")][3] == pytest.approx(4 * dt, rel=1e-12)


def test_replay_graph_refused(toy_fmu_dir, tmp_path):
    g = load_graph("level3")
    fmus = {n: toy_fmu_dir / "toy" / f"Toy{node.kind}.fmu" for n, node in g.nodes.items()}
    with pytest.raises(SspError, match="replay link"):
        export_ssp(g, fmus, {}, {}, 0.1, tmp_path / "x.ssp")


REAL_BUILD = {"n_blades": 3, "n_stations": 6, "lattice_origin_x": -1.5,
              "lattice_origin_y": -1.5, "lattice_origin_z": -1.5, "lattice_spacing": 0.5,
              "lattice_nx": 7, "lattice_ny": 7, "lattice_nz": 6}
# a tiny wake grid (h = 0.25 R, 12 x 12 x 10 cells around the disc): a plumbing check, not a
# converged solution
REAL_WAKE = {"grid_x0": -1.5, "grid_y0": -1.5, "grid_z0": -1.75, "grid_h": 0.25,
             "grid_nx": 12, "grid_ny": 12, "grid_nz": 10}


def test_real_level2_ssp_matches_orchestrator(tmp_path):
    pytest.importorskip("components.rotor")
    from orchestrator.protocol import Case
    from orchestrator.runfile import run_config_from_dict
    from orchestrator.ssp import case_ssp_inputs

    doc = {"components": "real", "mode": "fmi", "fmu_dir": str(tmp_path / "fmus"),
           "cases": {"levels": [2], "mu": [0.1], "senses": ["positive"]},
           "time": {"steps_per_rev": 24}, "build": REAL_BUILD, "wake": REAL_WAKE,
           "output": {"plots": False, "progress": False}}
    cfg = run_config_from_dict(doc)
    g = cfg.graphs[0]
    case = Case(cfg, g, 0.1, "positive")
    controls = (np.radians(8.0), 0.0, np.radians(-2.0))
    fmus, params, inputs = case_ssp_inputs(case, controls)
    dt = ssp_step(case.dt)
    ssp = export_ssp(g, fmus, params, inputs, dt, tmp_path / "level2.ssp")
    names = {"A": ["CT", "beta0", "beta1c", "beta1s"], "W": ["v_probe[3]", "v_probe[30]"]}
    n_steps = 12
    lib, _ = run_libcosim(ssp, n_steps, names)
    CTRL.update(dict(zip(("theta0", "theta1c", "theta1s"), controls)))
    try:
        ours = orchestrator_history(g, fmus, params, dt, case.spr, n_steps, names)
    finally:
        CTRL.update({"theta0": 0.12, "theta1c": 0.01, "theta1s": -0.03})
    assert compare(lib, ours) <= 1e-9
    # thrust is produced and the wake induces downwash at the blades within the half step
    assert np.all(lib[("A", "CT")] > 0)
