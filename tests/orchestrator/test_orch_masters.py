"""The Jacobi masters: the FMI master (fmpy FMU2Slave over the project's adapter) gives the same
numbers as the in-process master, replay links replay by step number, the protocol is
deterministic. Plumbing is exercised on the toy components of tests/support/toys.py (their
physics is not under test)."""

from __future__ import annotations

import copy
import csv
from dataclasses import dataclass

import numpy as np
import pytest
from support.toys import TOY_KINDS

from components.common import Component, Port, param
from orchestrator.graph import Connection, load_graph
from orchestrator.master import FmiNode, InProcessNode, Master, make_component
from orchestrator.protocol import Case
from orchestrator.recording import Recorder
from orchestrator.runfile import run_config_from_dict
from orchestrator.sweep import run_sweep, scenario_from_dict

SPR = 24
DT = 2 * np.pi / SPR
CONTROLS = {("A", "theta0"): 0.12, ("A", "theta1c"): 0.01, ("A", "theta1s"): -0.03}


def sweep_rows(doc: dict, out) -> list[dict]:
    """Every case of the run document through the sweep engine in this process (shared trims,
    the store and summary files under ``out``): its rows in scenario order."""
    rows, stopped = run_sweep(scenario_from_dict(copy.deepcopy(doc)), out, workers=0,
                              progress=False, echo=lambda *_: None)
    assert stopped is None and all(r["status"] == "done" for r in rows), rows
    return rows


def plain_run(graph, mode, fmu_dir, n_steps, mu=0.1):
    params = graph.node_parameters()
    nodes = {}
    for n, node in graph.nodes.items():
        p = dict(params[n])
        if node.kind in ("Rotor", "Wake"):
            p["mu"] = mu
        if mode == "inprocess":
            nodes[n] = InProcessNode(n, make_component(TOY_KINDS[node.kind], p))
        else:
            nodes[n] = FmiNode(n, fmu_dir / "toy" / f"Toy{node.kind}.fmu", p)
    rec_ports = {"A": Recorder.rotor_ports()}
    if "V" in nodes:
        rec_ports["V"] = Recorder.vortex_ports()
    m = Master(nodes, graph.resolve(), DT, SPR, record_ports=rec_ports, controls=CONTROLS)
    rec = Recorder(n_steps + 1, "A", 3, "V" if "V" in nodes else None, 2)
    m.initialize(0.0)
    rec.sample(m)
    m.run(n_steps, observer=rec.sample)
    m.terminate()
    return rec.columns()[1]


@pytest.mark.parametrize("level", [0, 2])
def test_fmi_master_equals_inprocess(level, toy_fmu_dir):
    g = load_graph(f"level{level}")
    a = plain_run(g, "inprocess", toy_fmu_dir, 2 * SPR)
    b = plain_run(g, "fmi", toy_fmu_dir, 2 * SPR)
    # same floating-point operations in the same order: equal to round-off (here: bitwise)
    assert np.max(np.abs(a - b) / (np.abs(a) + 1e-300)) <= 1e-13
    # and the run did something: CT moves and the flap responds
    assert np.ptp(a[:, 2]) > 1e-4 and np.ptp(a[:, 4]) > 0.1


def test_protocol_fmi_equals_inprocess(toy_run, tmp_path):
    """Trim + encounter through Case.run in both modes (level 3 exercises the replay)."""
    rows = {}
    for mode in ("inprocess", "fmi"):
        doc = copy.deepcopy(toy_run)
        doc["mode"] = mode
        doc["cases"]["levels"] = [0, 3]
        rows[mode] = sweep_rows(doc, tmp_path / mode)
    for ra, rb in zip(rows["inprocess"], rows["fmi"]):
        for k in ("CT_trim", "dCT_over_CT", "dbeta1c_deg", "var_CT_over_CT"):
            assert ra[k] == pytest.approx(rb[k], rel=1e-12, abs=1e-15), k


@dataclass(frozen=True)
class EchoConfig:
    n: int = param(2, "1", "block size", structural=True)


class Echo(Component):
    """Outputs, after a step from t, the input it was given for that step, and t."""

    Config = EchoConfig
    kind = "Rotor"

    @classmethod
    def ports(cls, c):
        return [Port("u", c.n, "input", "1", "value"), Port("y", c.n, "output", "1", "echo"),
                Port("t_step", 1, "output", "1", "start of the last step", scalar=True)]

    def initialize(self, t0=0.0):
        self.outputs["y"][:] = np.nan
        self.outputs["t_step"][0] = np.nan

    def do_step(self, t, dt):
        self.outputs["y"][:] = self.inputs["u"]
        self.outputs["t_step"][0] = t


def test_replay_indexes_by_step_modulo_revolution():
    spr = 8
    table = np.arange(spr * 2, dtype=float).reshape(spr, 2)
    c = Connection("trim", "v_probe", "E", "u", "replay")
    node = InProcessNode("E", Echo(EchoConfig()))
    m = Master({"E": node}, [c], 2 * np.pi / spr, spr, replays={c: table},
               record_ports={"E": ["y", "t_step"]})
    t0 = 3 * 2 * np.pi + 5 * (2 * np.pi / spr)   # a mid-revolution start (step 29)
    m.initialize(t0)
    for _ in range(2 * spr):
        k = m.k
        m.step()
        # the value used for the step from t_k is the table row of azimuth k mod spr
        np.testing.assert_array_equal(m.value("E", "y"), table[k % spr])
        assert m.value("E", "t_step")[0] == pytest.approx(k * 2 * np.pi / spr, rel=1e-15)


def test_tap_records_last_revolution():
    spr = 8
    c = Connection("E", "y", "F", "u")
    nodes = {"E": InProcessNode("E", Echo(EchoConfig())), "F": InProcessNode("F",
                                                                             Echo(EchoConfig()))}
    feed = Connection("E", "t_step", "E", "u")  # not a valid size: must be refused by name
    with pytest.raises(ValueError, match="joins blocks of 1 and 2"):
        Master(nodes, [feed], 1.0, spr)
    m = Master(nodes, [c], 2 * np.pi / spr, spr, taps=[c], record_ports={"E": ["y"]})
    m.initialize(0.0)
    m.run(3 * spr)
    assert m.tap_table(c).shape == (spr, 2)


def test_determinism_same_scenario_twice(toy_run, tmp_path):
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [0, 3]
    outs = []
    for i in range(2):
        out = tmp_path / f"run{i}"
        sweep_rows(doc, out)
        outs.append(out)
    hist = sorted(p.relative_to(outs[0]) for p in outs[0].rglob("history.csv"))
    assert len(hist) == 2
    for rel in hist:
        assert (outs[0] / rel).read_bytes() == (outs[1] / rel).read_bytes()
    tables = []
    for out in outs:
        with open(out / "summary.csv", newline="") as f:
            tables.append([{k: v for k, v in r.items() if k != "wall_s"}
                           for r in csv.DictReader(f)])
    assert tables[0] == tables[1] and len(tables[0]) == 2


def test_case_writes_results(toy_run, tmp_path):
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [2]
    cfg = run_config_from_dict(doc)
    res = Case(cfg, cfg.graphs[0], 0.1, "positive").run()
    # the trim met its targets (DESIGN.md section 2 tolerances)
    assert res.trim.converged
    assert abs(res.trim.CT / 0.00449 - 1) < 0.002
    assert abs(np.degrees(res.trim.beta1c)) < 0.02 and abs(np.degrees(res.trim.beta1s)) < 0.02
    rows = sweep_rows(doc, tmp_path / "o")
    header = (tmp_path / "o" / "summary.csv").read_text().splitlines()[0].split(",")
    for col in ("level", "sense", "mu", "dCT_over_CT", "dbeta0_deg", "dbeta1c_deg",
                "dbeta1s_deg", "var_CT_over_CT", "var_beta0_deg", "var_beta1c_deg",
                "var_beta1s_deg", "stationary", "settled", "trimmed", "trim_dCT",
                "trim_beta1c_deg", "trim_beta1s_deg"):
        assert col in header
    assert rows[0]["level"] == 2
    assert rows[0]["trimmed"] is True
    assert rows[0]["trim_dCT"] == pytest.approx(res.trim.CT / 0.00449 - 1, rel=1e-12)
    assert "below 3/rev (N/rev)" in rows[0]["variability_response"]


@pytest.mark.parametrize("mode", ["inprocess", "fmi"])
def test_resumed_trim_state_equals_fresh_trim(toy_run, mode, tmp_path):
    """Levels 2 and 3 share one trim (same trim system and parameters): level 3 resumed from
    the saved trimmed state (get_state / serialised FMU state) equals level 3 trimmed alone."""
    doc = copy.deepcopy(toy_run)
    doc["mode"] = mode
    doc["cases"]["levels"] = [2, 3]
    shared = sweep_rows(doc, tmp_path / "shared")[1]
    doc["cases"]["levels"] = [3]
    # another folder: the same key would otherwise be found done and not run again
    alone = sweep_rows(doc, tmp_path / "alone")[0]
    for k in ("CT_trim", "dCT_over_CT", "dbeta0_deg", "dbeta1c_deg", "dbeta1s_deg",
              "var_CT_over_CT"):
        assert shared[k] == alone[k], k


def test_the_settle_goes_on_until_the_window_is_stationary(toy_run):
    """[time] settle_max_revs: the settle goes on a revolution at a time while the window fails
    the stationarity test (orchestrator/results.py), and stops at the first window that passes
    it, or at settle_max_revs with the window reported not stationary. The toy level 1 (frozen
    vortex, inflow time constant 3 / Omega) is not stationary 1 revolution after the vortex
    arrives; the toy level 0's core sinks with the inflow for ever, and the rotor's response
    decays as it goes away."""
    from orchestrator.results import window_stationarity

    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [0, 1]
    doc["time"].update(settle_revs=1, window_revs=4)
    spr, window = doc["time"]["steps_per_rev"], 4

    def run(level, settle_max):
        doc["time"]["settle_max_revs"] = settle_max
        cfg = run_config_from_dict(doc)
        graph = next(g for g in cfg.graphs if cfg.level_of(g) == level)
        res = Case(cfg, graph, 0.1, "positive").run()
        tol = (cfg.targets.tol_ct, np.degrees(cfg.targets.tol_beta))
        return res, (lambda settle: window_stationarity(res.recorder, spr, settle * spr, window,
                                                        res.trim.CT, *tol)["stationary"])

    fixed, _ = run(1, 0)
    assert fixed.summary["settle_revs"] == 1 and fixed.summary["stationary"] is False
    for level in (1, 0):
        res, stationary_after = run(level, 40)
        settle = res.summary["settle_revs"]
        # the first stationary window: every earlier one failed, and the case stopped there
        assert 1 < settle < 40 and res.summary["stationary"] is True
        assert not any(stationary_after(s) for s in range(1, settle))
        assert res.recorder.n == (settle + window) * spr
    assert settle > 10    # level 0: the slow transient the fixed settle would have measured
    # a bound below what the case needs: the settle stops at it, and the window says so
    short, _ = run(0, 5)
    assert short.summary["settle_revs"] == 5 and short.summary["stationary"] is False
