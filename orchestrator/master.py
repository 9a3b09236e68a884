"""Fixed-step Jacobi masters over port-block "slots" (DESIGN.md sections 4 and 5).

One stepping loop serves both modes. Every node (component instance) owns two pre-allocated
float64 buffers, one holding the output blocks the master needs and one holding its driven input
blocks; each port block is a view into them. A macro step from t_n is

1. read every node's outputs into its output buffer (all describe t_n);
2. copy buffers to inputs per connection (``np.copyto`` on views), replay the replay links;
3. write every node's input buffer to the node, and step every node from t_n to t_n + dt.

There is no per-value Python loop: the in-process node copies whole numpy blocks, the FMI node
moves each buffer with one ``fmi2GetReal``/``fmi2SetReal`` call over a precomputed array of value
references.

Initialisation mirrors FMI's initialisation mode: nodes are initialised one at a time in a fixed
order (Rotor, Vortex, Wake); before a node initialises, its inputs receive the current outputs of
the nodes already initialised, so that e.g. a vortex introduced after the trim evaluates its
first velocities at the rotor's actual probe positions.

A replay link (graph mode "replay") is replayed from a table of one revolution, indexed by the
global step number modulo steps per revolution: with dt = 2 pi / steps_per_rev and psi = t this
is the same azimuth at which the table was recorded.
"""

from __future__ import annotations

import ctypes
import dataclasses
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from components.common import ComponentError
from orchestrator.console import verbosity
from orchestrator.errors import UsageError
from orchestrator.graph import Connection

#: initialisation order by kind (providers of probe positions first)
INIT_RANK = {"Rotor": 0, "Vortex": 1, "Wake": 2}


class NodeRuntime:
    """A component instance as the master sees it: named port blocks backed by two buffers.

    Subclasses implement ``init_pass``, ``_get``, ``_set``, ``_step``.
    """

    def __init__(self, name: str, kind: str, port_sizes: dict[str, tuple[str, int]]):
        self.name = name
        self.kind = kind
        #: port -> (causality, size), from the component's declaration
        self.port_sizes = port_sizes
        self.initialized = False
        self.out_buf = np.zeros(0)
        self.in_buf = np.zeros(0)
        self.out_view: dict[str, np.ndarray] = {}
        self.in_view: dict[str, np.ndarray] = {}
        self.out_ports: list[str] = []
        self.in_ports: list[str] = []

    def port_size(self, port: str, causality: str) -> int:
        if port not in self.port_sizes or self.port_sizes[port][0] != causality:
            have = [p for p, (c, _) in self.port_sizes.items() if c == causality]
            raise ValueError(f"{self.kind} {self.name!r}: no {causality} port {port!r}; "
                             f"{causality}s: {have}")
        return self.port_sizes[port][1]

    def bind(self, out_ports: list[str], in_ports: list[str]) -> None:
        """Allocate the buffers for the given output and input ports (in this order)."""
        self.out_ports = list(dict.fromkeys(out_ports))
        self.in_ports = list(dict.fromkeys(in_ports))
        self.out_buf, self.out_view = self._alloc(self.out_ports, "output")
        self.in_buf, self.in_view = self._alloc(self.in_ports, "input")
        self._bound()

    def _alloc(self, ports, causality):
        sizes = [self.port_size(p, causality) for p in ports]
        buf = np.zeros(int(sum(sizes)))
        views, off = {}, 0
        for p, n in zip(ports, sizes):
            views[p] = buf[off:off + n]
            off += n
        return buf, views

    def _bound(self) -> None:
        pass

    # lifecycle used by the master: init_begin, init_pass (repeatable), init_end
    def init_begin(self, t0: float) -> None:
        self._t0 = float(t0)

    def init_pass(self) -> None:
        """Take the current input buffer, (re)initialise at t0 with it, read the outputs."""
        raise NotImplementedError

    def init_end(self) -> None:
        self.initialized = True

    def read_outputs(self) -> None:
        self._get()

    def write_inputs(self) -> None:
        self._set()

    def step(self, t: float, dt: float) -> None:
        self._step(t, dt)

    def terminate(self) -> None:
        pass


class InProcessNode(NodeRuntime):
    """A ``components.common.Component`` called directly (no FMI)."""

    def __init__(self, name: str, component):
        sizes = {p.name: (p.causality, p.size) for p in component.ports(component.config)}
        super().__init__(name, component.kind, sizes)
        self.component = component

    def _bound(self):
        self._in_pairs = [(self.component.inputs[p], self.in_view[p]) for p in self.in_ports]

    def init_pass(self):
        self._set()
        self.component.initialize(self._t0)
        self._get()

    def _get(self):
        outs = self.component.outputs
        for p in self.out_ports:
            np.copyto(self.out_view[p], outs[p])

    def _set(self):
        for dst, src in self._in_pairs:
            np.copyto(dst, src)

    def _step(self, t, dt):
        self.component.do_step(t, dt)

    def save_state(self):
        """A copy of the component state (its ``get_state``), to resume bit for bit."""
        import copy

        return copy.deepcopy(self.component.get_state())

    def restore_state(self, state) -> None:
        import copy

        self.component.set_state(copy.deepcopy(state))

    def terminate(self):
        self.component.terminate()


class FmiLog:
    """Collects FMU log messages (and prints warnings and errors)."""

    def __init__(self, echo: bool = True):
        self.messages: list[tuple[str, int, str, str]] = []
        self.echo = echo

    def __call__(self, env, instance, status, category, message):
        inst = instance.decode(errors="replace") if instance else ""
        cat = category.decode(errors="replace") if category else ""
        msg = message.decode(errors="replace") if message else ""
        self.messages.append((inst, int(status), cat, msg))
        if self.echo and (status >= 1 and verbosity() >= 1 or verbosity() >= 2):
            print(f"[FMU {inst}] {cat}: {msg}")

    def last(self, instance: str | None = None, n: int = 5, since: int = 0) -> str:
        """The last n messages of ``instance`` (every instance: None) from message number
        ``since`` on: a node passes the count at its creation, so that a log shared by the
        cases of a sweep's trim group never quotes an earlier case's FMU of the same name."""
        sel = [m for m in self.messages[since:] if instance is None or m[0] == instance]
        return " | ".join(m[3] for m in sel[-n:])


class FmuLoadError(UsageError):
    """An FMU that cannot be used: missing, not an FMU archive, no co-simulation interface or
    no binary for this platform, or refused at instantiation. One line naming the file."""


def read_fmu(fmu_path) -> object:
    """The model description of the co-simulation FMU at ``fmu_path``, or FmuLoadError."""
    import platform
    import zipfile

    from fmpy import read_model_description

    path = Path(fmu_path)
    if not path.is_file():
        raise FmuLoadError(f"FMU {path}: no such file (the FMUs are built by "
                           "`encounter build-fmus`)")
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
            names = set(z.namelist())
    except (zipfile.BadZipFile, OSError) as exc:
        raise FmuLoadError(f"FMU {path}: not an FMU (zip archive) or corrupted: {exc}") from None
    if bad is not None:
        raise FmuLoadError(f"FMU {path}: corrupted archive (bad CRC in {bad})")
    if "modelDescription.xml" not in names:
        raise FmuLoadError(f"FMU {path}: not an FMU: no modelDescription.xml in the archive")
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises bare Exceptions for malformed XML
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        detail = " ".join(lines[:3]) if lines else type(exc).__name__
        raise FmuLoadError(f"FMU {path}: unreadable model description: {detail}") from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise FmuLoadError(f"FMU {path}: not an FMI 2.0 co-simulation FMU (fmiVersion "
                           f"{md.fmiVersion}, co-simulation "
                           f"{'yes' if md.coSimulation else 'no'}); this orchestrator runs "
                           "FMI 2.0 co-simulation FMUs")
    if platform.system() == "Linux":
        binary = f"binaries/linux64/{md.coSimulation.modelIdentifier}.so"
        if binary not in names:
            have = sorted({n.split("/")[1] for n in names
                           if n.startswith("binaries/") and n.count("/") >= 2})
            raise FmuLoadError(f"FMU {path}: no binary for this platform ({binary} is "
                               f"missing; it has {', '.join(have) or 'no binaries'})")
    return md


_EXTRACTED: dict[str, str] = {}


def _extract(fmu_path: str) -> str:
    from fmpy import extract

    key = str(Path(fmu_path).resolve())
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(key, tempfile.mkdtemp(prefix="encounter_fmu_"))
    return _EXTRACTED[key]


def clear_extracted() -> None:
    for d in _EXTRACTED.values():
        shutil.rmtree(d, ignore_errors=True)
    _EXTRACTED.clear()


class FmiNode(NodeRuntime):
    """An FMU loaded with fmpy's low-level ``FMU2Slave``; one getReal/setReal per buffer."""

    def __init__(self, name: str, fmu_path: str | Path, parameters: dict | None = None,
                 log: FmiLog | None = None, kind: str | None = None):
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.fmu_path = str(fmu_path)
        md = read_fmu(self.fmu_path)
        self.model_description = md
        self.vars = {v.name: v for v in md.modelVariables}
        kind = kind or declared_kind(md)
        sizes: dict[str, tuple[str, int]] = {}
        for v in md.modelVariables:
            if v.causality not in ("input", "output") or v.type != "Real":
                continue
            base = v.name.split("[")[0]
            c, n = sizes.get(base, (v.causality, 0))
            sizes[base] = (c, n + 1)
        super().__init__(name, kind, sizes)
        self.log = log or FmiLog()
        self._log_start = len(self.log.messages)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self.log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        unzip = _extract(self.fmu_path)
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        try:
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:  # fmpy: "Failed to instantiate model"
            detail = self.log.last(name, 1, self._log_start)
            detail = detail.splitlines()[0] if detail else ""
            raise FmuLoadError(f"FMU {self.fmu_path} ({name}): {exc}"
                               + (f": {detail}" if detail else "")) from None
        self.parameters = dict(parameters or {})
        self._apply_parameters(self.parameters)

    def _vr_block(self, port: str) -> np.ndarray:
        c, n = self.port_sizes[port]
        names = [port] if (n == 1 and port in self.vars) else [f"{port}[{i + 1}]"
                                                               for i in range(n)]
        return np.array([self.vars[s].valueReference for s in names], dtype=np.uint32)

    def _bound(self):
        def vrs(ports):
            if not ports:
                return np.zeros(0, dtype=np.uint32)
            return np.ascontiguousarray(np.concatenate([self._vr_block(p) for p in ports]))

        self._out_vr = vrs(self.out_ports)
        self._in_vr = vrs(self.in_ports)
        u = ctypes.POINTER(ctypes.c_uint)
        d = ctypes.POINTER(ctypes.c_double)
        self._out_args = (self._out_vr.ctypes.data_as(u), len(self._out_vr),
                          self.out_buf.ctypes.data_as(d))
        self._in_args = (self._in_vr.ctypes.data_as(u), len(self._in_vr),
                         self.in_buf.ctypes.data_as(d))

    def _apply_parameters(self, params: dict) -> None:
        for key, value in params.items():
            v = self.vars.get(key)
            if v is None or v.causality != "parameter":
                raise ValueError(f"FMU {Path(self.fmu_path).name} ({self.name}): {key!r} is not "
                                 f"an FMI parameter (structural fields are fixed at build time)")
            vr = [v.valueReference]
            if v.type == "Real":
                self.slave.setReal(vr, [float(value)])
            elif v.type == "Integer":
                self.slave.setInteger(vr, [int(value)])
            elif v.type == "Boolean":
                self.slave.setBoolean(vr, [bool(value)])
            else:
                self.slave.setString(vr, [str(value)])

    def _call(self, what, fn, *args):
        try:
            fn(*args)
        except Exception as exc:
            raise ComponentError(f"FMU {self.kind} {self.name!r}: {what} failed ({exc}); "
                                 f"log: {self.log.last(self.name, since=self._log_start)}"
                                 ) from exc

    def init_begin(self, t0: float) -> None:
        super().init_begin(t0)
        self._set()
        self._call("setupExperiment", self.slave.setupExperiment, None, t0)
        self._call("enterInitializationMode", self.slave.enterInitializationMode)

    def init_pass(self):
        # the adapter (fmus/adapter.py) re-initialises at t0 when an input was set and an
        # output is read in initialisation mode
        self._set()
        self._get()

    def init_end(self):
        self._call("exitInitializationMode", self.slave.exitInitializationMode)
        super().init_end()

    def _get(self):
        if len(self._out_vr):
            self._call("fmi2GetReal", self.slave.fmi2GetReal, self.slave.component,
                       *self._out_args)

    def _set(self):
        if len(self._in_vr):
            self._call("fmi2SetReal", self.slave.fmi2SetReal, self.slave.component,
                       *self._in_args)

    def _step(self, t, dt):
        self._call(f"doStep(t={t:.6g}, dt={dt:.6g})", self.slave.doStep, t, dt)

    def save_state(self) -> bytes:
        """The FMU state serialised (fmi2SerializeFMUstate), so that another instance of the
        same FMU can resume from it bit for bit."""
        st = self.slave.getFMUstate()
        try:
            return bytes(self.slave.serializeFMUstate(st))
        finally:
            self.slave.freeFMUstate(st)

    def restore_state(self, state: bytes) -> None:
        st = self.slave.deSerializeFMUstate(state)
        try:
            self._call("fmi2SetFMUstate", self.slave.setFMUstate, st)
        finally:
            self.slave.freeFMUstate(st)

    def terminate(self):
        try:
            self.slave.terminate()
        finally:
            self.slave.freeInstance()


def declared_kind(md) -> str:
    """The kind an FMU built by fmus/adapter.py declares: its description starts with
    "<Kind> (<module>.<Class>): ". Another FMU's kind comes from the graph node (``kind=``)."""
    from orchestrator.graph import KINDS

    head = (md.description or "").split(" (", 1)[0]
    if head not in KINDS:
        raise ValueError(f"FMU {md.modelName!r} does not declare its kind (description "
                         f"{(md.description or '')[:40]!r}...); give it as the graph node's kind, "
                         f"one of {list(KINDS)}")
    return head


@dataclass
class Tap:
    """Records what a live link carries at step k into table[k mod n] (the trim record)."""

    connection: Connection
    table: np.ndarray


class Master:
    """Jacobi fixed-step master over NodeRuntimes.

    nodes: name -> NodeRuntime (initialised or not); connections: live and replay port links;
    replays: tables for the replay ones; record_ports: extra outputs to read every step, e.g.
    {"A": ["CT", ...]}; controls: {(node, port): value} driven inputs (trim controls).
    """

    def __init__(self, nodes: dict[str, NodeRuntime], connections: list[Connection], dt: float,
                 steps_per_rev: int, replays: dict[Connection, np.ndarray] | None = None,
                 record_ports: dict[str, list[str]] | None = None,
                 controls: dict[tuple[str, str], float] | None = None,
                 taps: list[Connection] | None = None):
        self.nodes = nodes
        self.dt = float(dt)
        self.steps_per_rev = int(steps_per_rev)
        self.connections = list(connections)
        replays = replays or {}
        for c in self.connections:
            if c.mode == "replay" and c not in replays:
                raise ValueError(f"Master: replay link {c} has no replay table")
        record_ports = record_ports or {}
        controls = controls or {}
        for name in nodes:
            outs = [c.src_port for c in self.connections if c.src == name]
            outs += record_ports.get(name, [])
            outs += [c.src_port for c in (taps or []) if c.src == name]
            ins = [c.dst_port for c in self.connections if c.dst == name]
            ins += [p for (n, p) in controls if n == name]
            nodes[name].bind(outs, ins)
        for c in self.connections:
            if c.mode == "replay" and c.src not in nodes:
                continue  # the replay table stands in for the provider (size checked below)
            n_src = nodes[c.src].port_size(c.src_port, "output")
            n_dst = nodes[c.dst].port_size(c.dst_port, "input")
            if n_src != n_dst:
                raise ValueError(f"Master: {c} joins blocks of {n_src} and {n_dst} values; the "
                                 f"components were built with different structural "
                                 f"configurations")
        self._copies = [(nodes[c.dst].in_view[c.dst_port], nodes[c.src].out_view[c.src_port])
                        for c in self.connections if c.mode == "live"]
        self.replays = []
        for c, table in replays.items():
            dst = nodes[c.dst].in_view[c.dst_port]
            table = np.ascontiguousarray(table, dtype=np.float64)
            if table.shape != (self.steps_per_rev, dst.size):
                raise ValueError(f"Master: replay table for {c} has shape {table.shape}, "
                                 f"expected {(self.steps_per_rev, dst.size)}")
            self.replays.append((dst, table))
        self.taps = []
        for c in taps or []:
            src = nodes[c.src].out_view[c.src_port]
            self.taps.append(Tap(c, np.zeros((self.steps_per_rev, src.size))))
        self._tap_pairs = [(tap.table, nodes[tap.connection.src].out_view[tap.connection.src_port])
                           for tap in self.taps]
        for (n, p), value in controls.items():
            nodes[n].in_view[p][:] = value
        self._order = sorted(nodes.values(), key=lambda nd: (INIT_RANK.get(nd.kind, 9), nd.name))
        self.k = 0
        self.t = 0.0

    # -- controls --------------------------------------------------------------------------
    def set_control(self, node: str, port: str, value: float) -> None:
        self.nodes[node].in_view[port][:] = value

    # -- lifecycle -------------------------------------------------------------------------
    def initialize(self, t0: float = 0.0, max_passes: int | None = None) -> None:
        """Initialise the nodes not yet initialised by propagation in initialisation mode:
        repeat {copy outputs to inputs; every new node re-initialises at t0 with its inputs and
        publishes its outputs} until no output changes, at most ``max_passes`` times (default:
        number of new nodes + 1). The default is what libcosim does (measured: with 2 and 3
        FMUs whose initial outputs depend on each other, libcosim's first steps agree with
        ours to 4e-16 for exactly n + 1 passes and differ by 1e-5 otherwise), so exported
        SSP systems reproduce our histories. Nodes already running (e.g. A and W after the
        trim) only provide outputs. Leaves every output read and every input written for the
        first step from t0."""
        self.t = float(t0)
        self.k = int(round(t0 / self.dt))
        new = [n for n in self._order if not n.initialized]
        for node in self._order:
            if node.initialized:
                node.read_outputs()
        for node in new:
            node.init_begin(t0)
        if max_passes is None:
            max_passes = len(new) + 1
        self.init_passes = 0
        for _ in range(max_passes):
            before = [n.out_buf.copy() for n in new]
            self._exchange()
            for node in new:
                node.init_pass()
            self.init_passes += 1
            if all(np.array_equal(b, n.out_buf) for b, n in zip(before, new)):
                break
        for node in new:
            node.init_end()
        self._exchange()
        for node in self._order:
            node.write_inputs()

    def _exchange(self) -> None:
        for dst, src in self._copies:
            np.copyto(dst, src)
        i = self.k % self.steps_per_rev
        for dst, table in self.replays:
            np.copyto(dst, table[i])
        for table, src in self._tap_pairs:
            np.copyto(table[i], src)

    def step(self) -> None:
        """One macro step from self.t (outputs already read, inputs already written at self.t)
        to self.t + dt; afterwards outputs are read and inputs written for the next step."""
        t, dt = self.t, self.dt
        for node in self._order:
            node.step(t, dt)
        self.k += 1
        self.t = self.k * dt
        for node in self._order:
            node.read_outputs()
        self._exchange()
        for node in self._order:
            node.write_inputs()

    def run(self, n_steps: int, observer=None, progress=None) -> None:
        """Step n_steps times; observer(master) after initialisation state and each step is the
        caller's job (call observer before the first step if wanted)."""
        for _ in range(int(n_steps)):
            self.step()
            if observer is not None:
                observer(self)
            if progress is not None:
                progress.update(1)

    def resync(self, t: float) -> None:
        """After node states were restored to time t: read, exchange, write for a step from t."""
        self.k = int(round(t / self.dt))
        self.t = self.k * self.dt
        for node in self._order:
            node.read_outputs()
        self._exchange()
        for node in self._order:
            node.write_inputs()

    def tap_table(self, c: Connection) -> np.ndarray:
        for tap in self.taps:
            if tap.connection == c:
                return tap.table.copy()
        raise KeyError(f"Master: no tap on {c}")

    def value(self, node: str, port: str) -> np.ndarray:
        return self.nodes[node].out_view[port]

    def terminate(self) -> None:
        for node in self.nodes.values():
            node.terminate()


def make_component(cls, params: dict):
    """Build a component from a parameter dict, rejecting unknown keys by name."""
    names = {f.name for f in dataclasses.fields(cls.Config)}
    unknown = sorted(set(params) - names)
    if unknown:
        raise ValueError(f"{cls.kind}: unknown configuration field(s) {unknown}; "
                         f"known: {sorted(names)}")
    return cls(cls.Config(**params))
