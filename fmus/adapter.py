"""The generic FMI 2.0 co-simulation state machine (pythonfmu) over any Component.

An FMU script subclasses :class:`ComponentSlave` and names the component class::

    from components.rotor import RotorComponent
    from fmus.adapter import ComponentSlave

    class Rotor(ComponentSlave):
        component_cls = RotorComponent

The FMI variables and the model description come from ``fmus.model_description``; the
workarounds for pythonfmu 0.7 (and why each is needed) are in ``fmus.pythonfmu_compat``.

Lifecycle mapping: the component is constructed (from the parameter values) and initialised at
``t0`` (from fmi2SetupExperiment) lazily, the first time an output is read during
initialisation mode, and at the latest in fmi2ExitInitializationMode; a parameter set after
that rebuilds it, an input set re-runs ``initialize(t0)``, so outputs read during
initialisation mode are the calculated values at t0 (libcosim propagates initial values in
initialisation mode). fmi2DoStep copies the input buffer into ``component.inputs``, calls
``component.do_step(t, dt)`` and copies ``component.outputs`` back.

Errors: no exception ever leaves a callback of this class (pythonfmu_compat, item 1): an invalid
parameter or a failed step is logged with status fmi2Error (visible when the importer
instantiated with loggingOn) and the instance is marked failed; every later fmi2DoStep then logs
the message again and returns fmi2Discard (the only non-OK status a pythonfmu slave can return
without a fatal error). Bulk get/set are vectorised over numpy buffers (one float64 buffer for
all Real variables, each port block a slice).
"""

from __future__ import annotations

import copy
import json
import pickle
import sys
import traceback
from typing import Any, ClassVar
from xml.etree.ElementTree import Element

import numpy as np
from pythonfmu import Boolean, Fmi2Slave, Integer, Real, String
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

from components.common import Component, ComponentError
from fmus.model_description import (
    VarSpec,
    complete_xml,
    model_description_text,
    resolve_build,
    table_signature,
    variable_table,
)
from fmus.pythonfmu_compat import (
    finalize_wrapper_before_exit,
    keep_script_namespace_alive,
    noop_get,
    noop_set,
    resources_path,
)

__all__ = ["BUILD_CONFIG_FILE", "ComponentSlave", "VarSpec", "resolve_build", "table_signature",
           "variable_table"]

#: file name of the build configuration inside the FMU's resources folder
BUILD_CONFIG_FILE = "fmu_build_config.json"


class ComponentSlave(Fmi2Slave):
    """Base class of the FMU scripts: set ``component_cls`` (a Component subclass)."""

    component_cls: ClassVar[type[Component]]
    #: optional fmi2 DefaultExperiment for the script (pythonfmu DefaultExperiment)
    default_experiment = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        keep_script_namespace_alive(cls)

    # -- construction ------------------------------------------------------------------------
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = self.component_cls
        self._kind = cls.kind
        self._failed: str | None = None
        self._broken: str | None = None  # permanent: model description and component disagree
        self._phase = "instantiated"
        self._t0 = 0.0
        self._time = 0.0
        self._comp: Component | None = None
        self._params_dirty = True
        self._inputs_dirty = True

        build, stored_sig = {}, None
        res = resources_path(self.resources)
        finalize_wrapper_before_exit(res, type(self).__name__)
        if res is not None and (res / BUILD_CONFIG_FILE).is_file():
            stored = json.loads((res / BUILD_CONFIG_FILE).read_text())
            build = stored.get("build_config", {})
            stored_sig = stored.get("signature")
        self.build_config = build
        specs = variable_table(cls, build)
        self._specs = specs
        if stored_sig is not None and stored_sig != table_signature(specs):
            self._broken = (f"{self._kind} FMU: its component declares other variables "
                            f"than this FMU was built with (signature {table_signature(specs)} "
                            f"!= {stored_sig}); rebuild it with `encounter build-fmus`")

        n = len(specs)
        self._real_pos = np.full(n, -1, dtype=np.int64)
        self._kind_code = np.zeros(n, dtype=np.int8)  # 0 local, 1 parameter, 2 input, 3 output
        self._sets_field = np.array([s.field is not None and s.causality == "input"
                                     for s in specs], dtype=bool)
        codes = {"local": 0, "parameter": 1, "input": 2, "output": 3}
        real_specs = [s for s in specs if s.vtype == "Real"]
        self._real = np.zeros(len(real_specs), dtype=np.float64)
        self._other: dict[int, Any] = {}
        self._field_vr: dict[str, int] = {}
        self._port_slices: dict[str, tuple[str, slice]] = {}
        pos = 0
        for vr, s in enumerate(specs):
            self._kind_code[vr] = codes[s.causality]
            if s.field is not None:
                self._field_vr[s.field] = vr
            if s.vtype == "Real":
                self._real_pos[vr] = pos
                self._real[pos] = s.start
                if s.port is not None:
                    if s.index == 0:
                        self._port_slices[s.port] = (s.causality, slice(pos, pos))
                    c, sl = self._port_slices[s.port]
                    self._port_slices[s.port] = (c, slice(sl.start, pos + 1))
                pos += 1
            else:
                self._other[vr] = s.start
            self._register(s)
        self._settable = {
            "instantiated": np.array([False, True, True, False]),
            "init": np.array([False, True, True, False]),
            "step": np.array([False, False, True, False]),
            "terminated": np.array([False, False, False, False]),
        }
        self._in_ports = [(p, sl) for p, (c, sl) in self._port_slices.items() if c == "input"]
        self._out_ports = [(p, sl) for p, (c, sl) in self._port_slices.items() if c == "output"]

        self.description = model_description_text(cls, build, specs)

    def _register(self, s: VarSpec):
        causality = {"local": Fmi2Causality.local, "parameter": Fmi2Causality.parameter,
                     "input": Fmi2Causality.input, "output": Fmi2Causality.output}[s.causality]
        if s.causality == "local":
            variability = Fmi2Variability.constant
        elif s.causality == "parameter":
            variability = Fmi2Variability.fixed
        elif s.vtype == "Real":
            variability = Fmi2Variability.continuous
        else:
            variability = Fmi2Variability.discrete
        var_cls = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}[s.vtype]
        self.register_variable(
            var_cls(s.name, causality=causality, variability=variability,
                    description=s.description, getter=noop_get, setter=noop_set),
            nested=False)

    # -- logging and failure -----------------------------------------------------------------
    def _error(self, msg: str, status: Fmi2Status = Fmi2Status.error):
        """Log ``msg`` through FMI and, as one line, on stderr: an importer that instantiated
        with logging off sees it too (pythonfmu cannot return fmi2Error, see docs/fmus.md)."""
        self.log(f"{self.instance_name} ({self._kind}): {msg}", status=status)
        first = msg.splitlines()[0] if msg else ""
        print(f"FMU {self.instance_name} ({self._kind}) {status.name}: {first}",
              file=sys.stderr, flush=True)

    def _fail(self, msg: str):
        self._failed = msg
        self._error(msg)

    def _check_parameters(self, where: str) -> None:
        """Validate the parameters as the importer left them when it entered initialisation
        mode, after the fmi2Set* calls of the instantiated state (FMI 2.0 allows more in
        initialisation mode). Checking at each fmi2Set* (before 2026-12-24) reported states no
        one meant: an importer sets parameters one at a time or one type at a time, and a grid
        refined in one box (grid_h before grid_ny, or the other way round when coarsening) spans
        a wrong extent in between, which every set logged as an error. pythonfmu lets the call
        return only fmi2OK, so this is a logged error; a set in initialisation mode may still
        cure it, which is why the component is built, and the failure made final, only at
        fmi2ExitInitializationMode."""
        try:
            config = self.component_cls.Config(**self._config_values())
            self.component_cls.validate_config(config)
        except (ValueError, TypeError) as exc:
            self._error(f"{where}: {exc} (the FMU will not initialise unless this is changed "
                        "before fmi2ExitInitializationMode)")

    # -- the component -----------------------------------------------------------------------
    def _config_values(self) -> dict:
        values = {}
        for name, vr in self._field_vr.items():
            if self._real_pos[vr] >= 0:
                values[name] = float(self._real[self._real_pos[vr]])
            else:
                values[name] = self._other[vr]
        return values

    def _ensure_initialized(self, where: str) -> str:
        """Construct (if parameters changed) and initialise (if anything changed) at t0.

        Returns "ok", "failed" (a new failure, already logged) or "stale" (an earlier failure
        that no parameter change since could have cured)."""
        if self._broken:
            self._failed = self._broken
            return "stale"
        if self._failed and not self._params_dirty:
            return "stale"
        if not (self._params_dirty or self._inputs_dirty) and self._comp is not None:
            return "ok"
        try:
            if self._params_dirty or self._comp is None:
                config = self.component_cls.Config(**self._config_values())
                self._comp = None
                self._comp = self.component_cls(config)
                self._failed = None
            self._copy_inputs()
            self._comp.initialize(self._t0)
            self._copy_outputs()
            self._time = self._t0
        except (ValueError, ComponentError) as exc:
            self._comp = None
            self._fail(f"{where}: {exc}")
            return "failed"
        except Exception as exc:
            self._comp = None
            self._fail(f"{where}: {type(exc).__name__}: {exc}\n{traceback.format_exc()}")
            return "failed"
        finally:
            self._params_dirty = False
            self._inputs_dirty = False
        return "ok"

    def _copy_inputs(self):
        comp_inputs = self._comp.inputs
        for name, sl in self._in_ports:
            comp_inputs[name][...] = self._real[sl]

    def _copy_outputs(self):
        comp_outputs = self._comp.outputs
        for name, sl in self._out_ports:
            self._real[sl] = comp_outputs[name]

    # -- FMI lifecycle -----------------------------------------------------------------------
    def setup_experiment(self, start_time=0.0, stop_time=None, tolerance=None):
        try:
            self._t0 = float(start_time)
            self._time = self._t0
            self._inputs_dirty = True
        except Exception as exc:
            self._error(f"fmi2SetupExperiment: {exc!r}")

    def enter_initialization_mode(self):
        self._phase = "init"
        if self._failed:
            self._error(self._failed)
        elif self._params_dirty:
            self._check_parameters("fmi2EnterInitializationMode")

    def exit_initialization_mode(self):
        try:
            if self._ensure_initialized("fmi2ExitInitializationMode") == "stale":
                self._error(f"fmi2ExitInitializationMode: {self._failed}")
        except Exception as exc:  # never let an exception reach pythonfmu (see module doc)
            self._fail(f"fmi2ExitInitializationMode: {exc!r}")
        self._phase = "step"

    def do_step(self, current_time, step_size):
        if self._failed or self._comp is None:
            self._error(f"fmi2DoStep at t={current_time!r} refused: "
                        f"{self._failed or 'component not initialised'}")
            return False
        try:
            if abs(current_time - self._time) > 1e-9 * (1.0 + abs(current_time)):
                self.log(f"{self.instance_name} ({self._kind}): fmi2DoStep at t={current_time!r}"
                         f" but the component is at t={self._time!r}",
                         status=Fmi2Status.warning)
            self._copy_inputs()
            self._comp.do_step(float(current_time), float(step_size))
            self._copy_outputs()
            self._time = current_time + step_size
            return True
        except (ValueError, ComponentError) as exc:
            self._fail(f"fmi2DoStep at t={current_time!r}, dt={step_size!r}: {exc}")
        except Exception as exc:
            self._fail(f"fmi2DoStep at t={current_time!r}, dt={step_size!r}: "
                       f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        return False

    def terminate(self):
        self._phase = "terminated"
        try:
            if self._comp is not None:
                self._comp.terminate()
        except Exception as exc:
            self._error(f"fmi2Terminate: {exc!r}")

    # -- bulk get/set ------------------------------------------------------------------------
    def _check_vrs(self, idx: np.ndarray, vtype: str, what: str):
        if idx.size and (idx.min() < 0 or idx.max() >= len(self._specs)):
            bad = int(idx[(idx < 0) | (idx >= len(self._specs))][0])
            self._error(f"{what}: value reference {bad} does not exist")
            return None
        if vtype == "Real":
            pos = self._real_pos[idx]
            if idx.size and pos.min() < 0:
                bad = int(idx[pos < 0][0])
                self._error(f"{what}: variable {self._specs[bad].name} (vr {bad}) is not Real")
                return None
            return pos
        for vr in idx.tolist():
            if self._specs[vr].vtype != vtype:
                self._error(f"{what}: variable {self._specs[vr].name} (vr {vr}) is not {vtype}")
                return None
        return idx

    def _outputs_requested(self, idx) -> None:
        if self._phase == "init" and (self._params_dirty or self._inputs_dirty or
                                      self._comp is None):
            if (self._kind_code[idx] == 3).any():
                self._ensure_initialized("output read in initialisation mode")

    @staticmethod
    def _vr_array(vrs) -> np.ndarray:
        return np.fromiter(vrs, dtype=np.int64, count=len(vrs))

    def get_real(self, vrs):
        try:
            idx = self._vr_array(vrs)
            pos = self._check_vrs(idx, "Real", "fmi2GetReal")
            if pos is None:
                return [float("nan")] * len(vrs)
            if self._phase == "init":
                self._outputs_requested(idx)
            return self._real[pos].tolist()
        except Exception as exc:
            self._error(f"fmi2GetReal: {exc!r}")
            return [float("nan")] * len(vrs)

    def _settable_mask(self, idx, what: str):
        ok = self._settable[self._phase][self._kind_code[idx]]
        if not ok.all():
            bad = int(idx[~ok][0])
            s = self._specs[bad]
            self._error(f"{what}: {s.name} (causality {s.causality}) cannot be set in phase "
                        f"{self._phase}; value ignored")
        return ok

    def _mark_dirty(self, idx):
        codes = self._kind_code[idx]
        if (codes == 1).any() or self._sets_field[idx].any():
            self._params_dirty = True
        if (codes == 2).any():
            self._inputs_dirty = True

    def set_real(self, vrs, values):
        try:
            idx = self._vr_array(vrs)
            pos = self._check_vrs(idx, "Real", "fmi2SetReal")
            if pos is None:
                return
            ok = self._settable_mask(idx, "fmi2SetReal")
            vals = np.fromiter(values, dtype=np.float64, count=len(idx))
            if ok.all():
                self._real[pos] = vals
            else:
                self._real[pos[ok]] = vals[ok]
            if self._phase != "step":
                self._mark_dirty(idx[ok])
        except Exception as exc:
            self._error(f"fmi2SetReal: {exc!r}")

    def _get_other(self, vrs, vtype: str, conv):
        try:
            idx = self._check_vrs(self._vr_array(vrs), vtype, f"fmi2Get{vtype}")
            if idx is None:
                return [conv()] * len(vrs)
            return [conv(self._other[vr]) for vr in idx.tolist()]
        except Exception as exc:
            self._error(f"fmi2Get{vtype}: {exc!r}")
            return [conv()] * len(vrs)

    def _set_other(self, vrs, values, vtype: str, conv):
        try:
            idx = self._check_vrs(self._vr_array(vrs), vtype, f"fmi2Set{vtype}")
            if idx is None:
                return
            ok = self._settable_mask(idx, f"fmi2Set{vtype}")
            for vr, value, good in zip(idx.tolist(), values, ok.tolist()):
                if good:
                    self._other[vr] = conv(value)
            if self._phase != "step":
                self._mark_dirty(idx[ok])
        except Exception as exc:
            self._error(f"fmi2Set{vtype}: {exc!r}")

    def get_integer(self, vrs):
        return self._get_other(vrs, "Integer", int)

    def get_boolean(self, vrs):
        return self._get_other(vrs, "Boolean", bool)

    def get_string(self, vrs):
        return self._get_other(vrs, "String", str)

    def set_integer(self, vrs, values):
        self._set_other(vrs, values, "Integer", int)

    def set_boolean(self, vrs, values):
        self._set_other(vrs, values, "Boolean", bool)

    def set_string(self, vrs, values):
        self._set_other(vrs, values, "String", str)

    # -- FMU state -----------------------------------------------------------------------------
    @classmethod
    def supports_state(cls) -> bool:
        return callable(getattr(cls.component_cls, "get_state", None)) and \
            callable(getattr(cls.component_cls, "set_state", None))

    def _get_fmu_state(self):
        try:
            comp_state = None
            if self._comp is not None and self.supports_state():
                comp_state = copy.deepcopy(self._comp.get_state())
            return {"real": self._real.copy(), "other": dict(self._other),
                    "phase": self._phase, "t0": self._t0, "time": self._time,
                    "failed": self._failed, "params_dirty": self._params_dirty,
                    "inputs_dirty": self._inputs_dirty, "has_comp": self._comp is not None,
                    "comp": comp_state}
        except Exception as exc:
            self._error(f"fmi2GetFMUstate: {exc!r}")
            return {"invalid": repr(exc)}

    def _set_fmu_state(self, state):
        try:
            if "invalid" in state:
                self._error(f"fmi2SetFMUstate: the state was not captured: {state['invalid']}")
                return
            if not self.supports_state():
                self._error("fmi2SetFMUstate: the component offers no get_state/set_state")
                return
            self._real[:] = state["real"]
            self._other = dict(state["other"])
            self._phase, self._t0, self._time = state["phase"], state["t0"], state["time"]
            if state["has_comp"]:
                config = self.component_cls.Config(**self._config_values())
                if self._comp is None or self._comp.config != config:
                    self._comp = self.component_cls(config)
                self._comp.set_state(copy.deepcopy(state["comp"]))
            else:
                self._comp = None
            self._failed = state["failed"]
            self._params_dirty = state["params_dirty"]
            self._inputs_dirty = state["inputs_dirty"]
        except Exception as exc:
            self._fail(f"fmi2SetFMUstate: {type(exc).__name__}: {exc}")

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return pickle.loads(state)

    # -- model description ---------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] = {}) -> Element:  # noqa: B006 (base API)
        """pythonfmu's modelDescription completed by fmus.model_description.complete_xml."""
        return complete_xml(super().to_xml(model_options), self._specs, self.supports_state())
