"""Probe: a small documented example component for the FMU adapter and its tests.

A set of ``n_points`` material points (structural: it fixes the port sizes) moves in a given
velocity field ``u`` and relaxes towards the origin:

    dx/dt = g * s * u - k * x            (g = ``gain``, s = input ``scale``, k = ``damping``)

with u and s held constant over a communication step (zero-order hold, what a fixed-step
co-simulation master provides). ``method="exact"`` advances with the closed form of that linear
ODE over the step,

    x(t + dt) = x(t) e^{-k dt} + (g s u / k) (1 - e^{-k dt})      (k > 0)
    x(t + dt) = x(t) + g s u dt                                   (k = 0),

and ``method="euler"`` with ``n_substeps`` explicit Euler sub-steps (first order in dt). It
exercises every adapter feature the real components use: structural and non-structural fields of
all four FMI types, block and scalar ports of both causalities, time-dependent outputs, range
validation that names the offending value, a run-time ComponentError, and get_state/set_state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.common import Component, ComponentError, Port, param


@dataclass(frozen=True)
class ProbeConfig:
    n_points: int = param(4, "1", "number of material points", structural=True)
    gain: float = param(1.0, "1", "velocity gain g")
    damping: float = param(0.5, "Omega", "relaxation rate k towards the origin (>= 0)")
    x0_offset: float = param(0.1, "R", "initial position of point i is offset * (i+1) * (1, 2, 3)")
    n_substeps: int = param(4, "1", "explicit Euler sub-steps per communication step (>= 1)")
    method: str = param("exact", "", "time integration", choices=("exact", "euler"))
    frozen: bool = param(False, "", "if true the points do not move")
    x_limit: float = param(1.0e3, "R", "|x| beyond which do_step refuses to continue")


class ProbeComponent(Component):
    """Points advected by an input velocity and relaxing to the origin (see module docstring)."""

    Config = ProbeConfig
    kind = "Probe"

    @classmethod
    def ports(cls, config):
        n = config.n_points
        return [
            Port("u", 3 * n, "input", "Omega R", "velocity at the points", "[point][xyz]"),
            Port("scale", 1, "input", "1", "velocity scale s", scalar=True, start=1.0),
            Port("x", 3 * n, "output", "R", "point positions at t", "[point][xyz]"),
            Port("r_mean", 1, "output", "R", "mean distance of the points from the origin",
                 scalar=True),
            Port("clock", 1, "output", "1/Omega", "time the outputs describe", scalar=True),
        ]

    @classmethod
    def validate_config(cls, config):
        super().validate_config(config)
        if config.n_points < 1:
            raise ValueError(f"Probe: n_points={config.n_points!r} must be >= 1")
        if config.damping < 0:
            raise ValueError(f"Probe: damping={config.damping!r} must be >= 0")
        if config.n_substeps < 1:
            raise ValueError(f"Probe: n_substeps={config.n_substeps!r} must be >= 1")
        if not config.x_limit > 0:
            raise ValueError(f"Probe: x_limit={config.x_limit!r} must be > 0")

    def __init__(self, config):
        super().__init__(config)
        self._x = np.zeros((config.n_points, 3))
        self._t = 0.0

    def initialize(self, t0=0.0):
        c = self.config
        i = np.arange(1, c.n_points + 1, dtype=float)[:, None]
        self._x = c.x0_offset * i * np.array([1.0, 2.0, 3.0])
        self._t = float(t0)
        self._publish()

    def do_step(self, t, dt):
        self.check_inputs_finite(t)
        c = self.config
        if not c.frozen:
            v = c.gain * self.inputs["scale"][0] * self.inputs["u"].reshape(-1, 3)
            k = c.damping
            if c.method == "exact":
                if k > 0:
                    decay = np.exp(-k * dt)
                    self._x = self._x * decay + (v / k) * (1.0 - decay)
                else:
                    self._x = self._x + v * dt
            else:
                h = dt / c.n_substeps
                for _ in range(c.n_substeps):
                    self._x = self._x + h * (v - k * self._x)
        self._t = t + dt
        if np.max(np.abs(self._x)) > c.x_limit:
            raise ComponentError(f"Probe.do_step at t={t:.6g}: |x|={np.max(np.abs(self._x))!r}"
                                 f" exceeds x_limit={c.x_limit!r}")
        self._publish()

    def _publish(self):
        self.outputs["x"][:] = self._x.ravel()
        self.outputs["r_mean"][0] = np.mean(np.linalg.norm(self._x, axis=1))
        self.outputs["clock"][0] = self._t

    def get_state(self):
        return {"x": self._x.copy(), "t": self._t}

    def set_state(self, state):
        self._x = np.array(state["x"], dtype=float).reshape(self.config.n_points, 3)
        self._t = float(state["t"])
        self._publish()


def register() -> None:
    """Make ``fmus.build`` know the Probe FMU (its component and its script; the bundle, and so
    the cache key, follow the component's module, fmus.bundle)."""
    from pathlib import Path

    from fmus import build

    build.COMPONENTS["Probe"] = ("support.probe", "ProbeComponent")
    build.SCRIPT_FILES["Probe"] = Path(__file__).with_name("Probe.py")
