"""The rotor-alone trim through the master's calls only (orchestrator.trim.NodePlant; issue 13
item 4): inputs, outputs, steps and FMU state save/restore, so any rotor FMU with A's ports can
be trimmed. The iteration is the rotor library's (components.rotor.trim_plant) in every path.

Expected, and why:

- the Rotor FMU through the master and the library's rotor in process through the master give
  the same controls TO THE BIT: the master does the same arithmetic on both, the FMU runs the
  same component code, and fmi2Get/Set/SerializeFMUstate restore its state exactly (the
  Jacobian's perturbed runs start from the restored settled state);
- the in-process fast path (components.rotor.trim with a PeriodicInflow) agrees to round-off,
  not to the bit: there the component accumulates its time (t + dt) while the master steps from
  t = k dt, so azimuths differ in the last bits and so do the averages the iteration sees; the
  iterations take the same path, so the controls agree to round-off amplified by the trim's
  Jacobian: bound 1e-12 rad (measured 3.5e-15 rad, 2026-12-15).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("components.rotor")

from components.rotor import PeriodicInflow, RotorComponent, RotorConfig, trim  # noqa: E402
from components.rotor.trim import initial_controls  # noqa: E402
from fmus.build import build_fmu  # noqa: E402
from orchestrator.master import FmiNode, InProcessNode  # noqa: E402
from orchestrator.trim import NodePlant, TrimTargets, trim_rotor_node  # noqa: E402

SPR = 36
MU = 0.1
BUILD = {"n_stations": 6}
PARAMS = {"mu": MU, "inflow_model": "external", "n_stations": 6}
TARGETS = TrimTargets()   # C_T* = 0.00449, 0.2 %, 0.02 deg (DESIGN.md section 2)


def _inflow_table(cfg: RotorConfig) -> np.ndarray:
    """A frozen, azimuth-periodic v_wake table (steps_per_rev, 3P): Glauert's uniform inflow
    with a Coleman-like fore-aft gradient, so the trim has cyclic to find."""
    from components.rotor import rigid_blade_points, station_nodes

    lam = 0.022
    _, mids = station_nodes(cfg)
    rows = []
    for i in range(SPR):
        psi = 2 * np.pi * i / SPR
        pts = rigid_blade_points(psi, mids, cfg.n_blades).reshape(-1, 3)
        v = np.zeros_like(pts)
        v[:, 2] = -lam * (1.0 - 0.8 * pts[:, 0])
        rows.append(v.ravel())
    return np.array(rows)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    cfg = RotorConfig(**PARAMS)
    table = _inflow_table(cfg)
    x0 = tuple(initial_controls(cfg, TARGETS.CT, cyclic=False))
    fmu = build_fmu("Rotor", BUILD, tmp_path_factory.mktemp("fmus"))
    structural = {f.name for f in dataclasses.fields(RotorConfig) if f.metadata.get("structural")}
    fmu_params = {k: v for k, v in PARAMS.items() if k not in structural}
    return cfg, table, x0, fmu, fmu_params


def test_fmu_trim_equals_inprocess_trim_to_the_bit(setup):
    cfg, table, x0, fmu, fmu_params = setup
    x_fmi = trim_rotor_node(FmiNode("A", fmu, fmu_params, kind="Rotor"), TARGETS, SPR, table,
                            x0)
    x_inp = trim_rotor_node(InProcessNode("A", RotorComponent(cfg)), TARGETS, SPR, table, x0)
    assert x_fmi == x_inp
    # and the trim did its job: the rotor alone at these controls meets the targets
    plant = NodePlant(InProcessNode("A", RotorComponent(cfg)), SPR, table, x_inp)
    try:
        for _ in range(30):
            means = plant.revolution()
    finally:
        plant.terminate()
    assert TARGETS.met(means), means


def test_master_trim_agrees_with_the_library_fast_path(setup):
    cfg, table, x0, _, _ = setup
    x_inp = np.array(trim_rotor_node(InProcessNode("A", RotorComponent(cfg)), TARGETS, SPR,
                                     table, x0))
    lib = trim(cfg, TARGETS.CT, external_inflow=PeriodicInflow(np.arange(SPR) * 2 * np.pi / SPR,
                                                                 table),
               steps_per_rev=SPR, tol_ct=0.5 * TARGETS.tol_ct, tol_beta=0.5 * TARGETS.tol_beta,
               initial=x0)
    assert lib.converged
    diff = np.abs(np.array(lib.controls) - x_inp)
    print(f"controls master {x_inp.tolist()} library {list(lib.controls)} |diff| {diff.tolist()}")
    assert np.all(diff < 1e-12), diff


def test_trim_of_a_rotor_that_cannot_save_its_state(setup):
    """An FMU without canGetAndSetFMUstate: the Jacobian's perturbed runs continue from each
    other instead of from the restored state; the settling makes that harmless, so the trim
    still meets its tolerances (half the targets)."""
    from components.rotor.trim import trim_plant

    cfg, table, x0, _, _ = setup
    plant = NodePlant(InProcessNode("A", RotorComponent(cfg)), SPR, table, x0)
    plant.can_save = False
    try:
        x, avg, _, ok, _ = trim_plant(plant, TARGETS.CT, x0, tol_ct=0.5 * TARGETS.tol_ct,
                                      tol_beta=0.5 * TARGETS.tol_beta)
    finally:
        plant.terminate()
    assert ok
    assert TARGETS.met(avg), avg
