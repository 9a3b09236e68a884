"""Trim of the rotor to C_T* with zero cyclic flapping (DESIGN.md section 2).

The coupled trim (``Case.trim`` in orchestrator/protocol.py) alternates two steps until the
coupled rotor and wake meet the targets:

1. run the rotor and its wake (no vortex) coupled with the current controls until the
   revolution means settle (``Case.run_settled``) and record the wake velocity at the blades
   over the last revolution;
2. trim the rotor alone in that frozen, azimuth-periodic inflow (this module): Newton's method
   on (theta0, theta1c, theta1s) -> (C_T, beta1c, beta1s), the Jacobian by forward differences
   from the settled state (restored after each), each evaluation run until the revolution
   averages settle.

Step 2 is the rotor library's iteration (``components.rotor.trim_plant``): in process on the
library's rotor with a ``PeriodicInflow`` (the fast path), or on any rotor node through the
master's FMI calls (``NodePlant``: inputs, outputs, steps, FMU state save/restore).

Targets: |C_T/C_T* - 1| < tol_ct, |beta1c|, |beta1s| < tol_beta (rad); with the cyclic held
(``TrimTargets.cyclic = "fixed"``, Harris's experiment of the paper's Fig. 2) only the collective
is trimmed, to |C_T/C_T* - 1| < tol_ct, the cyclic stays at ``held`` and the flapping is free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.graph import Connection
from orchestrator.master import Master
from orchestrator.recording import Recorder

CONTROLS = ("theta0", "theta1c", "theta1s")


@dataclass
class TrimTargets:
    CT: float = 0.00449
    tol_ct: float = 0.002          # relative
    tol_beta: float = np.radians(0.02)
    #: "trim": the cyclic trims beta1c = beta1s = 0; "fixed": the cyclic is held at ``held``
    cyclic: str = "trim"
    held: tuple = (0.0, 0.0)       # (theta1c, theta1s) in rad when cyclic == "fixed"

    def errors(self, m: dict) -> np.ndarray:
        return np.array([m["CT"] / self.CT - 1.0, m["beta1c"], m["beta1s"]])

    def met(self, m: dict) -> bool:
        e = self.errors(m)
        if self.cyclic == "fixed":
            return bool(abs(e[0]) < self.tol_ct)
        return bool(abs(e[0]) < self.tol_ct and abs(e[1]) < self.tol_beta
                    and abs(e[2]) < self.tol_beta)


def last_rev_means(rec: Recorder, spr: int) -> dict:
    s = slice(rec.n - spr, rec.n)
    return {k: float(np.mean(rec.channel(k)[s])) for k in ("CT", "beta0", "beta1c", "beta1s")}


class NodePlant:
    """A rotor node (an FMU or in process) seen by ``components.rotor.trim_plant`` through the
    master's calls only: the controls set as inputs, v_wake replayed from a table (shape
    (steps_per_rev, 3P), row i for the step from t = i dt), the averages read from the outputs
    CT, CQ, beta0, beta1c, beta1s after each step, and the node's state saved and restored
    (fmi2Get/Set/SerializeFMUstate for an FMU) when the node can. So any rotor FMU with A's
    ports can be trimmed. The plant owns the node: call ``terminate()`` when done."""

    def __init__(self, node, steps_per_rev: int, inflow: np.ndarray | None, controls):
        from components.rotor.trim import AVERAGED

        self.averaged = AVERAGED
        self.name = node.name
        self.node = node
        self.spr = int(steps_per_rev)
        conns, replays = [], {}
        if inflow is not None:
            c = Connection("inflow", "v_probe", self.name, "v_wake", "replay")
            conns.append(c)
            replays[c] = inflow
        ctrl = {(self.name, p): float(v) for p, v in zip(CONTROLS, controls)}
        self.master = Master({self.name: node}, conns, 2 * np.pi / self.spr, self.spr,
                             replays=replays, record_ports={self.name: list(AVERAGED)},
                             controls=ctrl)
        self.master.initialize(0.0)
        md = getattr(node, "model_description", None)
        cs = getattr(md, "coSimulation", None)
        self.can_save = md is None or bool(getattr(cs, "canGetAndSetFMUstate", False))

    def set_controls(self, v) -> None:
        for p, val in zip(CONTROLS, v):
            self.master.set_control(self.name, p, float(val))
        self.node.write_inputs()

    def revolution(self) -> dict:
        m = self.master
        outs = [m.value(self.name, q) for q in self.averaged]
        acc = np.zeros(len(outs))
        for _ in range(self.spr):
            m.step()
            for i, out in enumerate(outs):
                acc[i] += out[0]
        acc /= self.spr
        return {q: float(acc[i]) for i, q in enumerate(self.averaged)}

    def get_state(self):
        if not self.can_save:
            return None
        return (self.node.save_state(), self.master.t)

    def set_state(self, state) -> None:
        saved, t = state
        self.node.restore_state(saved)
        self.master.resync(t)

    def terminate(self) -> None:
        self.master.terminate()


def trim_rotor_node(node, targets: TrimTargets, steps_per_rev: int, inflow: np.ndarray | None,
                    controls0) -> tuple[float, float, float]:
    """Trim a fresh rotor node alone in a frozen periodic inflow table with the rotor
    library's iteration (``components.rotor.trim_plant``, the same tolerances as the in-process
    fast path: half the targets'), through the master's calls only; the node is terminated."""
    from components.rotor.trim import trim_plant

    plant = NodePlant(node, steps_per_rev, inflow, controls0)
    try:
        x, _, _, _, _ = trim_plant(plant, targets.CT, controls0, tol_ct=0.5 * targets.tol_ct,
                                   tol_beta=0.5 * targets.tol_beta, cyclic=targets.cyclic)
    finally:
        plant.terminate()
    return tuple(float(c) for c in x)
