"""The result of a trim, shared by the rotor library (components.rotor.trim, the rotor alone) and
the orchestrator (the coupled trim of the rotor and its wake, orchestrator/protocol.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class TrimResult:
    """Trimmed controls (rad) and the revolution means they give (beta in rad, shaft frame)."""

    controls: tuple[float, float, float]      # theta0, theta1c, theta1s
    CT: float
    beta0: float
    beta1c: float
    beta1s: float
    converged: bool
    iterations: int
    history: list = field(default_factory=list, repr=False)
    #: the coupled trim: the trim record of every replay or tapped link, Connection -> table
    #: (steps_per_rev, block size)
    inflow_tables: dict = field(default_factory=dict, repr=False)
    CQ: float = math.nan
    #: the rotor alone: its internal inflow state, and the component left in the trimmed state
    inflow: object = field(default=None, repr=False)
    component: object = field(default=None, repr=False)

    @property
    def theta0(self) -> float:
        return self.controls[0]

    @property
    def theta1c(self) -> float:
        return self.controls[1]

    @property
    def theta1s(self) -> float:
        return self.controls[2]
