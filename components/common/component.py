"""One small lifecycle for A, W and V, so that an FMU adapter is a mechanical translation of it.

A component is built from a configuration dataclass whose fields are scalars (float, int, bool,
str). Fields declared with ``param(..., structural=True)`` fix port sizes and are baked into an
FMU when it is built; the others become FMI parameters. ``Component.ports(config)`` declares every
input and output block once, with its size, unit and description; the FMU adapter and the
in-process orchestrator both read this declaration.

Lifecycle (mirrors FMI co-simulation):

1. ``comp = Cls(config)``: validates the configuration (ValueError naming the offending value)
   and allocates ``comp.inputs[name]`` and ``comp.outputs[name]`` as float64 arrays of the
   declared size (size-1 arrays for scalars). Unconnected inputs stay at their start value.
2. ``comp.initialize(t0)``: sets the initial state and fills the outputs for time t0.
3. repeatedly: the master writes into ``comp.inputs[...]`` (in place), then calls
   ``comp.do_step(t, dt)``; afterwards ``comp.outputs`` describe time t + dt.

Timing convention (DESIGN.md section 4): every block is exact under a plain Jacobi master. A
consumer's probe positions published at time t are where its points will be at t + dt (the end of
the coming communication step); a provider evaluates its velocity there after its own step.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np


class ComponentError(RuntimeError):
    """A component refused to continue (non-finite state, invalid input). The message names the
    component, the routine and the offending value."""


def param(default: Any, unit: str = "1", description: str = "", *, structural: bool = False,
          choices: tuple | None = None) -> Any:
    """Declare a configuration field with its unit and description.

    structural=True: the value fixes a port size (or other build-time layout) and is baked into
    the FMU at build time instead of being an FMI parameter.
    choices: allowed values for a str field (validated by ``Component.validate_config``).
    """
    return dataclasses.field(default=default, metadata={
        "unit": unit, "description": description, "structural": structural, "choices": choices})


@dataclass(frozen=True)
class Port:
    """One block of real values exchanged with other components.

    name: base name; FMI variables are ``name[1]``..``name[size]`` (1-based, FMI structured
    naming) or plain ``name`` when ``scalar`` is True. layout documents the element order, e.g.
    "[blade][station][xyz]" in C order.
    """

    name: str
    size: int
    causality: str  # "input" or "output"
    unit: str
    description: str
    layout: str = ""
    scalar: bool = False
    start: float = 0.0

    def __post_init__(self):
        if self.causality not in ("input", "output"):
            raise ValueError(f"Port {self.name}: causality must be 'input' or 'output', "
                             f"got {self.causality!r}")
        if self.size < 1:
            raise ValueError(f"Port {self.name}: size must be >= 1, got {self.size}")
        if self.scalar and self.size != 1:
            raise ValueError(f"Port {self.name}: a scalar port has size 1, got {self.size}")

    def fmi_names(self) -> list[str]:
        if self.scalar:
            return [self.name]
        return [f"{self.name}[{i + 1}]" for i in range(self.size)]


class Component:
    """Base class of A, W and V. Subclasses set ``Config`` and implement ``ports``,
    ``initialize`` and ``do_step``."""

    Config: ClassVar[type]
    #: short name used in messages and FMU model names ("Rotor", "Wake", "Vortex")
    kind: ClassVar[str] = "Component"

    def __init__(self, config):
        self.config = config
        self.validate_config(config)
        self.inputs: dict[str, np.ndarray] = {}
        self.outputs: dict[str, np.ndarray] = {}
        for port in self.ports(config):
            target = self.inputs if port.causality == "input" else self.outputs
            target[port.name] = np.full(port.size, port.start, dtype=np.float64)

    # -- declaration -------------------------------------------------------------------------
    @classmethod
    def ports(cls, config) -> list[Port]:
        raise NotImplementedError

    @classmethod
    def timing_note(cls, config) -> str:
        """When the outputs are, in words, for the FMU's model description (DESIGN.md §4:
        "write the convention down in each FMU's description"). Components with moving probes
        or other look-ahead outputs override it."""
        return ("Timing (exact under a fixed-step Jacobi master): outputs read at communication "
                "point t describe t; after the step from t to t + dt, velocities are evaluated "
                "with this component's state at t + dt at the probe positions received at t "
                "(wherever the consumer put them).")

    @classmethod
    def validate_config(cls, config) -> None:
        """Check choices and finiteness; subclasses extend with physical ranges. Raise
        ValueError whose message names the field and the value."""
        for f in dataclasses.fields(config):
            value = getattr(config, f.name)
            choices = f.metadata.get("choices")
            if choices is not None and value not in choices:
                raise ValueError(f"{cls.kind}: {f.name}={value!r} is not one of {list(choices)}")
            if isinstance(value, float) and not np.isfinite(value):
                raise ValueError(f"{cls.kind}: {f.name}={value!r} is not finite")

    # -- lifecycle ---------------------------------------------------------------------------
    def initialize(self, t0: float = 0.0) -> None:
        raise NotImplementedError

    def do_step(self, t: float, dt: float) -> None:
        raise NotImplementedError

    def terminate(self) -> None:
        """Release resources (files, caches). Default: nothing."""

    # -- helpers -----------------------------------------------------------------------------
    def check_inputs_finite(self, t: float) -> None:
        for name, arr in self.inputs.items():
            if not np.all(np.isfinite(arr)):
                bad = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: input {name}[{bad + 1}]"
                                     f" = {float(arr[bad])!r} is not finite")


def config_fields(config_cls) -> dict[str, dataclasses.Field]:
    """The fields of a component's Config dataclass by name."""
    return {f.name: f for f in dataclasses.fields(config_cls)}
