"""Run files and the run protocol (DESIGN.md sections 2 and 5).

A run file (TOML) names the graphs (paper levels and/or graph files), the advance ratios, the
vortex senses, the configuration of each component and the times. It is validated completely
before anything runs or is written: an unknown key or an out-of-range value raises
``RunConfigError`` naming it (the CLI turns that into exit code 2). See docs/orchestrator.md
and scenarios/default.toml for every key.

Protocol of one case (graph, mu, sense):

1. FMUs matching the run's structural configuration are built or reused (``fmus.build``);
2. trim: the graph without its vortex (``Graph.trim_graph``) runs coupled with the controls
   locked for ``spinup_revs``; then repeatedly ``trim_revs`` revolutions, the wake velocity at
   the blades over the last revolution recorded, the rotor alone re-trimmed in that frozen
   periodic inflow (orchestrator/trim.py), until the coupled means over the last revolution meet
   |dCT/CT*| < tol_CT, |beta1c|, |beta1s| < tol_beta_deg (or ``trim_max_iter``, with a warning);
3. the vortex is introduced (its node initialised at the current time with the rotor's probe
   positions), the controls stay locked, frozen links replay the last trim revolution;
   nodes that no longer influence the rotor or the vortex (W at level 3) stop;
4. settle for ``settle_revs``, measure over ``window_revs`` whole revolutions;
5. write the history, the summary row and the metadata.

dt = 2 pi / steps_per_rev, so frozen replays index by step number modulo steps_per_rev.
"""

from __future__ import annotations

import dataclasses
import sys
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orchestrator.errors import UsageError
from orchestrator.graph import LEVEL_GRAPHS, Graph, GraphError, load_graph
from orchestrator.master import FmiLog, FmiNode, InProcessNode, Master, make_component
from orchestrator.recording import (
    Recorder,
    TrimResult,
    format_summary_table,
    plot_history,
    plot_summary,
    summarize,
    write_json,
    write_summary_csv,
)
from orchestrator.trim import TrimTargets, initial_controls, last_rev_means, newton_trim

SENSES = ("positive", "negative")
COMPONENT_SETS = ("real", "toy")
MODES = ("fmi", "inprocess")
KIND_TABLE = {"Rotor": "rotor", "Wake": "wake", "Vortex": "vortex"}
#: fields the orchestrator sets itself (per case or from the graph edges)
DERIVED_FIELDS = ("mu", "sense", "frozen", "convect_by_external", "n_probes")


class RunConfigError(UsageError):
    """A run file that cannot be run; the message names the key and the value (a UsageError:
    the command line reports it as one line and exits with code 2)."""


# -- components ------------------------------------------------------------------------------

def component_classes(which: str) -> dict[str, type]:
    if which == "toy":
        from orchestrator.toys import TOY_KINDS

        return dict(TOY_KINDS)
    try:
        from components.rotor import RotorComponent
        from components.vortex import VortexComponent
        from components.wake import WakeComponent
    except ImportError as exc:
        raise RunConfigError(f"components = 'real': the physics libraries are not available "
                             f"({exc}); use components = 'toy' for a plumbing run") from exc
    return {"Rotor": RotorComponent, "Wake": WakeComponent, "Vortex": VortexComponent}


def config_fields(cls) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls.Config)}


def _type_ok(value, default) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    return True


# -- run configuration -------------------------------------------------------------------------

@dataclass
class TimeSpec:
    steps_per_rev: int = 48
    spinup_revs: int = 3
    trim_revs: int = 2
    trim_max_iter: int = 6
    rotor_trim_revs: int = 4
    settle_revs: int = 4
    window_revs: int = 4


@dataclass
class OutputSpec:
    history: bool = True
    plots: bool = True
    snapshots: bool = False
    progress: bool = True


@dataclass
class RunConfig:
    graphs: list[Graph]
    mu: list[float]
    senses: list[str]
    components: str = "real"
    mode: str = "fmi"
    fmu_dir: str = "build/fmus"
    time: TimeSpec = field(default_factory=TimeSpec)
    targets: TrimTargets = field(default_factory=TrimTargets)
    build: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)   # "rotor"/"wake"/"vortex" -> overrides
    output: OutputSpec = field(default_factory=OutputSpec)
    description: str = ""
    source: str = "<memory>"
    raw: dict = field(default_factory=dict)

    def level_of(self, g: Graph):
        for lv, name in LEVEL_GRAPHS.items():
            if g.name == name:
                return lv
        return ""


_TOP_KEYS = {"description", "components", "mode", "fmu_dir", "cases", "time", "trim", "build",
             "rotor", "wake", "vortex", "output"}
_CASE_KEYS = {"levels", "graphs", "mu", "senses"}
_TRIM_KEYS = {"CT", "tol_CT", "tol_beta_deg"}


def _check_keys(where, got, allowed):
    if not isinstance(got, dict):
        raise RunConfigError(f"{where}: expected a table, got {got!r}")
    extra = sorted(set(got) - set(allowed))
    if extra:
        raise RunConfigError(f"{where}: unknown key(s) {extra}; allowed: {sorted(allowed)}")


def _int_in(where, v, lo, hi=None):
    if not isinstance(v, int) or isinstance(v, bool) or v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise RunConfigError(f"{where} = {v!r}: must be an integer {rng}")
    return v


def _float_in(where, v, lo, hi, lo_open=False):
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
    if ok:
        ok = (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        raise RunConfigError(f"{where} = {v!r}: must be a number in "
                             f"{'(' if lo_open else '['}{lo}, {hi}]")
    return float(v)


def run_config_from_dict(data: dict, source: str = "<memory>",
                         base_dir: Path | None = None) -> RunConfig:
    """Validate a run document completely (raises RunConfigError naming the key)."""
    where = f"run file {source}"
    _check_keys(where, data, _TOP_KEYS)
    comp = data.get("components", "real")
    if comp not in COMPONENT_SETS:
        raise RunConfigError(f"{where}: components = {comp!r} is not one of "
                             f"{list(COMPONENT_SETS)}")
    mode = data.get("mode", "fmi")
    if mode not in MODES:
        raise RunConfigError(f"{where}: mode = {mode!r} is not one of {list(MODES)}")
    cases = data.get("cases", {})
    _check_keys(f"{where} [cases]", cases, _CASE_KEYS)
    graphs: list[Graph] = []
    for lv in cases.get("levels", []):
        _int_in(f"{where} [cases] levels", lv, 0, 3)
        graphs.append(load_graph(LEVEL_GRAPHS[lv]))
    for ref in cases.get("graphs", []):
        if not isinstance(ref, str):
            raise RunConfigError(f"{where} [cases] graphs: {ref!r} is not a file name")
        p = Path(ref)
        if base_dir is not None and not p.is_absolute() and p.suffix and not p.exists():
            p = base_dir / p
        try:
            graphs.append(load_graph(p if p.suffix else ref))
        except GraphError as exc:
            raise RunConfigError(f"{where} [cases] graphs: {exc}") from exc
    if not graphs:
        raise RunConfigError(f"{where} [cases]: give at least one of levels = [...], "
                             f"graphs = [...]")
    names = [g.name for g in graphs]
    if len(set(names)) != len(names):
        raise RunConfigError(f"{where} [cases]: graph names repeat: {names}")
    mus = cases.get("mu", [0.1])
    if not isinstance(mus, list) or not mus:
        raise RunConfigError(f"{where} [cases] mu = {mus!r}: must be a non-empty list")
    mus = [_float_in(f"{where} [cases] mu", m, 0.0, 0.5) for m in mus]
    senses = cases.get("senses", ["positive"])
    if not isinstance(senses, list) or not senses or any(s not in SENSES for s in senses):
        raise RunConfigError(f"{where} [cases] senses = {senses!r}: must be a non-empty list "
                             f"of {list(SENSES)}")

    ts = TimeSpec()
    tdata = data.get("time", {})
    _check_keys(f"{where} [time]", tdata, {f.name for f in dataclasses.fields(TimeSpec)})
    for k, v in tdata.items():
        lo = {"steps_per_rev": 8, "spinup_revs": 0, "window_revs": 2}.get(k, 1)
        setattr(ts, k, _int_in(f"{where} [time] {k}", v, lo))

    trim = data.get("trim", {})
    _check_keys(f"{where} [trim]", trim, _TRIM_KEYS)
    targets = TrimTargets(
        CT=_float_in(f"{where} [trim] CT", trim.get("CT", 0.00449), 0.0, 0.05, lo_open=True),
        tol_ct=_float_in(f"{where} [trim] tol_CT", trim.get("tol_CT", 0.002), 0.0, 0.1, True),
        tol_beta=np.radians(_float_in(f"{where} [trim] tol_beta_deg",
                                      trim.get("tol_beta_deg", 0.02), 0.0, 5.0, True)))

    out = OutputSpec()
    odata = data.get("output", {})
    _check_keys(f"{where} [output]", odata, {f.name for f in dataclasses.fields(OutputSpec)})
    for k, v in odata.items():
        if not isinstance(v, bool):
            raise RunConfigError(f"{where} [output] {k} = {v!r}: must be true or false")
        setattr(out, k, v)

    classes = component_classes(comp)
    build = data.get("build", {})
    _check_keys(f"{where} [build]", build, set().union(*[
        {n for n, f in config_fields(c).items() if f.metadata.get("structural")}
        for c in classes.values()]))
    tables = {}
    for kind, cls in classes.items():
        tname = KIND_TABLE[kind]
        t = data.get(tname, {})
        fields_ = config_fields(cls)
        allowed = {n for n, f in fields_.items()
                   if not f.metadata.get("structural") and n not in DERIVED_FIELDS}
        _check_keys(f"{where} [{tname}]", t, allowed)
        for k, v in t.items():
            if not _type_ok(v, fields_[k].default):
                raise RunConfigError(f"{where} [{tname}] {k} = {v!r}: expected "
                                     f"{type(fields_[k].default).__name__}")
        tables[tname] = dict(t)
    for k, v in build.items():
        for cls in classes.values():
            f = config_fields(cls).get(k)
            if f is not None and not _type_ok(v, f.default):
                raise RunConfigError(f"{where} [build] {k} = {v!r}: expected "
                                     f"{type(f.default).__name__}")
    cfg = RunConfig(graphs, mus, list(senses), comp, mode, data.get("fmu_dir", "build/fmus"),
                    ts, targets, dict(build), tables, out, data.get("description", ""), source,
                    data)
    # build every node configuration of every case once: the components' own range checks
    for g in graphs:
        for mu in mus:
            for sense in senses:
                for name, node in g.nodes.items():
                    params = node_params(cfg, g, name, mu, sense)
                    try:
                        make_component(classes[node.kind], params)
                    except (ValueError, TypeError) as exc:
                        raise RunConfigError(f"{where}: graph {g.name} node {name} "
                                             f"(mu={mu}, {sense}): {exc}") from exc
    for g in graphs:
        rotor = g.rotor.name
        fed = any(c.dst == rotor and c.dst_port == "v_wake" for c in g.trim_graph().resolve())
        model = node_params(cfg, g, rotor, mus[0], senses[0]).get("inflow_model", "external")
        if fed and model != "external":
            # docs/architecture.md: W holds all trailed and shed vorticity; a rotor inflow model
            # on top would count it twice
            raise RunConfigError(f"{where} [rotor] inflow_model = {model!r}: graph {g.name} "
                                 f"feeds the rotor the wake velocity, so the rotor must use "
                                 f"inflow_model = 'external'")
    n_blades = node_params(cfg, graphs[0], graphs[0].rotor.name, mus[0], senses[0]).get(
        "n_blades", 3)
    if ts.steps_per_rev % n_blades:
        raise RunConfigError(f"{where} [time] steps_per_rev = {ts.steps_per_rev}: must be a "
                             f"multiple of n_blades = {n_blades} (blade-passage filter)")
    return cfg


def load_run_config(path: str | Path) -> RunConfig:
    p = Path(path)
    if not p.is_file():
        raise RunConfigError(f"run file {str(path)!r} not found")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise RunConfigError(f"run file {str(p)!r}: {exc}") from exc
    try:
        return run_config_from_dict(data, str(p), p.parent)
    except GraphError as exc:
        raise RunConfigError(str(exc)) from exc


def node_params(cfg: RunConfig, g: Graph, name: str, mu: float, sense: str) -> dict:
    """Configuration of one node: build (structural, shared) < component table < graph node
    parameters < per-case and edge-derived values. Only fields the component declares."""
    classes = component_classes(cfg.components)
    node = g.nodes[name]
    fields_ = config_fields(classes[node.kind])
    build = dict(cfg.build)
    if cfg.components == "real":
        from fmus.config import merged_build

        build = merged_build(cfg.build)
    p = {k: v for k, v in build.items() if k in fields_}
    p.update(cfg.tables.get(KIND_TABLE[node.kind], {}))
    p.update(g.node_parameters()[name])
    derived = {"mu": mu, "sense": sense}
    nb = p.get("n_blades", fields_["n_blades"].default if "n_blades" in fields_ else None)
    ns = p.get("n_stations", fields_["n_stations"].default if "n_stations" in fields_ else None)
    if nb is None or ns is None:  # a component that counts probes without blades (V)
        rotor = config_fields(classes["Rotor"])
        nb = build.get("n_blades", rotor["n_blades"].default)
        ns = build.get("n_stations", rotor["n_stations"].default)
    derived["n_probes"] = int(nb) * int(ns)
    for k, v in derived.items():
        if k in fields_:
            p[k] = v
    for k in list(p):
        f = fields_.get(k)
        if f is not None and isinstance(f.default, float) and isinstance(p[k], int) \
                and not isinstance(p[k], bool):
            p[k] = float(p[k])
    return p


def _structural(cls, params: dict) -> dict:
    return {n: params.get(n, f.default) for n, f in config_fields(cls).items()
            if f.metadata.get("structural")}


# -- FMUs ----------------------------------------------------------------------------------------

def fmu_for(cfg: RunConfig, kind: str, params: dict) -> Path:
    """Build or reuse the FMU of ``kind`` matching the structural part of ``params``."""
    classes = component_classes(cfg.components)
    cls = classes[kind]
    struct = _structural(cls, params)
    if cfg.components == "toy":
        from orchestrator.toy_fmus import build_toy_fmus

        default = _structural(cls, {})
        if struct != default:
            raise RunConfigError(f"toy {kind}: structural fields {struct} differ from the toy "
                                 f"FMU build {default}")
        return build_toy_fmus(Path(cfg.fmu_dir) / "toy", (kind,))[kind]
    from fmus.build import build_fmu

    # fmus.build caches by structural configuration and source hash
    return Path(build_fmu(kind, struct, cfg.fmu_dir))


# -- one case ------------------------------------------------------------------------------------

@dataclass
class CaseResult:
    graph: str
    level: object
    mu: float
    sense: str
    trim: TrimResult
    recorder: Recorder
    summary: dict
    t_intro: float
    meta: dict


class _Progress:
    def __init__(self, enabled: bool, total_revs: float, desc: str, spr: int):
        self.bar = None
        self.spr = spr
        self.count = 0
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total_revs, desc=desc, unit="rev", file=sys.stderr,
                            leave=False, bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} rev "
                            "[{elapsed}<{remaining}]")

    def update(self, n=1):
        if self.bar is None:
            return
        self.count += n
        if self.count % self.spr == 0:
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()


class Case:
    """Nodes, masters and records of one (graph, mu, sense) case."""

    def __init__(self, cfg: RunConfig, graph: Graph, mu: float, sense: str,
                 log: FmiLog | None = None):
        self.cfg, self.graph, self.mu, self.sense = cfg, graph, mu, sense
        self.classes = component_classes(cfg.components)
        self.params = {n: node_params(cfg, graph, n, mu, sense) for n in graph.nodes}
        self.spr = cfg.time.steps_per_rev
        self.dt = 2 * np.pi / self.spr
        self.log = log or FmiLog()
        self.rotor = graph.rotor.name
        vortices = graph.nodes_of("Vortex")
        self.vortex = vortices[0].name if vortices else None

    def make_node(self, name: str, extra: dict | None = None):
        node = self.graph.nodes[name]
        params = dict(self.params[name])
        params.update(extra or {})
        cls = self.classes[node.kind]
        if self.cfg.mode == "inprocess":
            return InProcessNode(name, make_component(cls, params))
        fmu = fmu_for(self.cfg, node.kind, params)
        nonstruct = {k: v for k, v in params.items()
                     if not config_fields(cls)[k].metadata.get("structural")}
        return FmiNode(name, fmu, nonstruct, self.log)

    def make_rotor_inprocess(self):
        cls = self.classes["Rotor"]
        return make_component(cls, self.params[self.rotor])

    def rotor_trim(self, controls, inflow: np.ndarray | None, t0: float):
        """Trim the rotor alone in the frozen periodic inflow table (steps_per_rev, 3P), row i
        the v_wake block used for the step from t = i dt (mod one revolution)."""
        cfg, spr = self.cfg, self.spr
        if cfg.components == "real":
            from components.rotor import PeriodicInflow, trim

            ext = None
            if inflow is not None:
                ext = PeriodicInflow(np.arange(spr) * self.dt, inflow)
            res = trim(self.make_rotor_inprocess().config, cfg.targets.CT, external_inflow=ext,
                       steps_per_rev=spr, tol_ct=0.5 * cfg.targets.tol_ct,
                       tol_beta=0.5 * cfg.targets.tol_beta, initial=controls)
            return (res.theta0, res.theta1c, res.theta1s)
        x, _, _, _ = newton_trim(self.make_rotor_inprocess, controls, cfg.targets, spr, inflow,
                                 revs=cfg.time.rotor_trim_revs, t0=t0)
        return x

    def inflow_feedback(self, ct: float) -> float:
        """1 + (sigma a / 4) d lambda / d C_T with lambda from Glauert's momentum theory
        (lambda = C_T / (2 s), s = sqrt(mu^2 + lambda^2), d lambda / d C_T = s / (2 (s^2 +
        lambda^2))); the ratio of the frozen-inflow to the coupled collective sensitivity of an
        untwisted rotor, C_T = (sigma a / 2) (theta0 / 3 - lambda / 2)."""
        ra = self.params[self.rotor]
        sigma_a = ra.get("solidity", 0.05) * ra.get("lift_slope", 5.73)
        ct = max(float(ct), 1e-6)
        lam = np.sqrt(ct / 2)
        for _ in range(100):
            lam = ct / (2 * np.sqrt(self.mu ** 2 + lam ** 2))
        s2 = self.mu ** 2 + lam ** 2
        return float(1.0 + 0.25 * sigma_a * np.sqrt(s2) / (2 * (s2 + lam ** 2)))

    def n_blades(self) -> int:
        cls = self.classes["Rotor"]
        return int(self.params[self.rotor].get("n_blades",
                                               config_fields(cls)["n_blades"].default))

    def n_core(self) -> int:
        if self.vortex is None:
            return 0
        cls = self.classes["Vortex"]
        return int(self.params[self.vortex].get(
            "n_core_stations", config_fields(cls)["n_core_stations"].default))

    def snapshot_params(self, name: str, out_dir: Path | None) -> dict:
        fields_ = config_fields(self.classes[self.graph.nodes[name].kind])
        if out_dir is None or not self.cfg.output.snapshots or "snapshot_dir" not in fields_:
            return {}
        d = out_dir / f"snapshots_{name}"
        d.mkdir(parents=True, exist_ok=True)
        every = self.params[name].get("snapshot_every", 0) or self.spr
        return {"snapshot_dir": str(d), "snapshot_every": int(every)}

    # -- protocol ------------------------------------------------------------------------------
    def run(self, out_dir: Path | None = None, controls0=None,
            trimmed: dict | None = None) -> CaseResult:
        """The protocol of the module docstring. trimmed: ``self.trimmed`` of an earlier case
        with the same trim system and mu (trim result, time, node states) to resume from
        instead of trimming again."""
        cfg, spr = self.cfg, self.spr
        tm = cfg.time
        wall0 = time.perf_counter()
        trim_g = self.graph.trim_graph()
        trim_conns = trim_g.resolve()
        frozen = self.graph.frozen_connections()
        taps = [c.__class__(c.src, c.src_port, c.dst, c.dst_port, "live") for c in frozen]
        wake_to_rotor = [c for c in trim_conns if c.dst == self.rotor and c.dst_port == "v_wake"]
        taps += [c for c in wake_to_rotor if c not in taps]
        nodes = {n: self.make_node(n, self.snapshot_params(n, out_dir)) for n in trim_g.nodes}
        ra = self.params[self.rotor]
        if trimmed is not None:
            controls = trimmed["trim"].controls
        else:
            controls = controls0 or initial_controls(cfg.targets.CT, self.mu,
                                                     ra.get("solidity", 0.05),
                                                     ra.get("lift_slope", 5.73))
        ctrl = {(self.rotor, p): v for p, v in zip(("theta0", "theta1c", "theta1s"), controls)}
        total_revs = tm.settle_revs + tm.window_revs
        if trimmed is None:
            total_revs += tm.spinup_revs + tm.trim_revs * tm.trim_max_iter
        prog = _Progress(cfg.output.progress, total_revs,
                         f"{self.graph.name} mu={self.mu:g} {self.sense}", spr)
        m = Master(nodes, trim_conns, self.dt, spr, record_ports={self.rotor:
                   Recorder.rotor_ports()}, controls=ctrl, taps=taps)
        m.initialize(0.0)
        if trimmed is not None:
            # resume from the trimmed state of an earlier case with the same trim system
            for n, st in trimmed["states"].items():
                nodes[n].restore_state(st)
            m.resync(trimmed["t"])
            trim = trimmed["trim"]
            tables = trim.inflow_tables
            converged, it = trim.converged, trim.iterations
        else:
            trim = self._trim(m, controls, taps, wake_to_rotor, prog)
            controls, tables = trim.controls, trim.inflow_tables
            converged, it = trim.converged, trim.iterations
            self.trimmed = {"trim": trim, "t": m.t,
                            "states": {n: node.save_state() for n, node in nodes.items()}}
        means = {"CT": trim.CT, "beta0": trim.beta0, "beta1c": trim.beta1c,
                 "beta1s": trim.beta1s}
        history = trim.history

        # -- the encounter ----------------------------------------------------------------------
        t_intro = m.t
        enc_conns = self.graph.resolve()
        needed = self._needed(enc_conns)
        for n in list(nodes):
            if n not in needed:
                nodes.pop(n).terminate()
        for n in self.graph.nodes:
            if n in needed and n not in nodes:
                nodes[n] = self.make_node(n, self.snapshot_params(n, out_dir))
        # a frozen link replays its trim record, so it outlives the node that recorded it
        enc_conns = [c for c in enc_conns
                     if c.dst in needed and (c.src in needed or c.mode == "frozen")]
        replays = {}
        for c in enc_conns:
            if c.mode == "frozen":
                replays[c] = tables[c.__class__(c.src, c.src_port, c.dst, c.dst_port, "live")]
        rec_ports = {self.rotor: Recorder.rotor_ports()}
        if self.vortex:
            rec_ports[self.vortex] = Recorder.vortex_ports()
        m2 = Master(nodes, enc_conns, self.dt, spr, replays=replays, record_ports=rec_ports,
                    controls=ctrl | {(self.rotor, p): v for p, v in
                                     zip(("theta0", "theta1c", "theta1s"), controls)})
        n_enc = (tm.settle_revs + tm.window_revs) * spr
        rec = Recorder(n_enc, self.rotor, self.n_blades(), self.vortex, self.n_core())
        m2.initialize(t_intro)
        rec.sample_core_origin(m2)
        # components with a snapshot(path) method but no snapshot parameters (V) are written
        # once a revolution from here, in process only (an FMU's internals are not reachable)
        snap = []
        if cfg.output.snapshots and out_dir is not None and cfg.mode == "inprocess":
            for n, node in nodes.items():
                comp = getattr(node, "component", None)
                if callable(getattr(comp, "snapshot", None)) and not self.snapshot_params(
                        n, out_dir):
                    d = out_dir / f"snapshots_{n}"
                    d.mkdir(parents=True, exist_ok=True)
                    snap.append((comp, d, n))
        for i in range(n_enc):
            m2.step()
            rec.sample(m2)
            prog.update(1)
            if snap and (i + 1) % spr == 0:
                for comp, d, n in snap:
                    comp.snapshot(str(d / f"{n.lower()}_{m2.k:06d}.vti"))
        prog.close()
        m2.terminate()
        summary = summarize(rec, trim, spr, tm.settle_revs * spr, tm.window_revs,
                            cfg.targets.tol_ct, np.degrees(cfg.targets.tol_beta))
        wall = time.perf_counter() - wall0
        row = {"graph": self.graph.name, "level": cfg.level_of(self.graph), "sense": self.sense,
               "mu": self.mu, "CT_trim": trim.CT,
               "theta0_deg": float(np.degrees(controls[0])),
               "theta1c_deg": float(np.degrees(controls[1])),
               "theta1s_deg": float(np.degrees(controls[2])),
               "trim_converged": converged, "trim_iterations": it, "wall_s": wall, **summary}
        meta = {"graph": self.graph.summary_lines(), "params": self.params,
                "pruned_after_trim": sorted(set(self.graph.nodes) - needed),
                "t_intro": t_intro, "dt": self.dt, "steps_per_rev": spr,
                "trim": {"controls_deg": np.degrees(controls).tolist(), **means,
                         "converged": converged, "iterations": history},
                "summary": row, "mode": cfg.mode, "components": cfg.components,
                "fmu_log_warnings": [m_ for m_ in self.log.messages if m_[1] >= 1][:50]}
        return CaseResult(self.graph.name, cfg.level_of(self.graph), self.mu, self.sense, trim,
                          rec, row, t_intro, meta)

    def _trim(self, m: Master, controls, taps, wake_to_rotor, prog) -> TrimResult:
        cfg, spr, tm = self.cfg, self.spr, self.cfg.time
        n_trim_max = (tm.spinup_revs + tm.trim_revs * tm.trim_max_iter) * spr + 1
        trec = Recorder(n_trim_max, self.rotor, self.n_blades())
        trec.sample(m)
        m.run(tm.spinup_revs * spr, observer=trec.sample, progress=prog)
        history = []
        converged = False
        it = 0
        for it in range(1, tm.trim_max_iter + 1):
            m.run(tm.trim_revs * spr, observer=trec.sample, progress=prog)
            means = last_rev_means(trec, spr)
            history.append({"iteration": it, "controls_deg": np.degrees(controls).tolist(),
                            **means})
            if cfg.targets.met(means):
                converged = True
                break
            if it == tm.trim_max_iter:
                break
            inflow = m.tap_table(wake_to_rotor[0]) if wake_to_rotor else None
            new = np.array(self.rotor_trim(controls, inflow, m.t))
            if wake_to_rotor:
                # the frozen-inflow trim ignores that the wake answers a thrust change with an
                # inflow change; over-relax the collective by the momentum-theory factor
                # 1 + (sigma a / 4) d lambda / d CT so that the coupled thrust lands on target
                new[0] = controls[0] + self.inflow_feedback(means["CT"]) * (new[0] - controls[0])
            controls = tuple(float(c) for c in new)
            for p, v in zip(("theta0", "theta1c", "theta1s"), controls):
                m.set_control(self.rotor, p, v)
            m.nodes[self.rotor].write_inputs()
        if not converged:
            warnings.warn(f"trim of {self.graph.name} mu={self.mu} not converged after "
                          f"{it} iterations: {history[-1]}", stacklevel=3)
        means = last_rev_means(trec, spr)
        tables = {c: m.tap_table(c) for c in taps}
        return TrimResult(tuple(float(c) for c in controls), means["CT"], means["beta0"],
                          means["beta1c"], means["beta1s"], converged, it, history, tables)

    def _needed(self, conns) -> set[str]:
        """Nodes whose outputs reach the rotor or the vortex through live links."""
        need = {self.rotor} | ({self.vortex} if self.vortex else set())
        changed = True
        while changed:
            changed = False
            for c in conns:
                if c.mode == "live" and c.dst in need and c.src not in need:
                    need.add(c.src)
                    changed = True
        return need


def case_dir_name(graph: str, mu: float, sense: str) -> str:
    return f"{graph}_mu{mu:.3f}_{sense}"


def run_all(cfg: RunConfig, out: Path | None, echo=print) -> list[dict]:
    """Run every case of a validated run configuration; write results under ``out``."""
    rows: list[dict] = []
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "run.json", {"source": cfg.source, "run_file": cfg.raw,
                                      "graphs": {g.name: g.summary_lines() for g in cfg.graphs}})
    trim_cache: dict = {}
    log = FmiLog()
    for g in cfg.graphs:
        trim_key_graph = tuple(sorted(str(c) for c in g.trim_graph().resolve()))
        for mu in cfg.mu:
            for sense in cfg.senses:
                case = Case(cfg, g, mu, sense, log)
                d = out / case_dir_name(g.name, mu, sense) if out is not None else None
                if d is not None:
                    d.mkdir(parents=True, exist_ok=True)
                # the trimmed state is shared by cases whose trim system, advance ratio and
                # trim-node parameters agree (e.g. levels 0 and 1; 2 and 3): an FMU state
                # carries its parameters, so W with and without convect_by_external differ
                trim_params = {n: case.params[n] for n in g.trim_graph().nodes}
                key = (trim_key_graph, mu, repr(sorted(trim_params.items())))
                res = case.run(d, trimmed=trim_cache.get(key))
                if key not in trim_cache:
                    trim_cache[key] = case.trimmed
                rows.append(res.summary)
                if d is not None:
                    if cfg.output.history:
                        res.recorder.write_csv(d / "history.csv")
                    write_json(d / "case.json", res.meta)
                    if cfg.output.plots:
                        plot_history(d / "history.png", res.recorder,
                                     f"{g.name} mu={mu:g} {sense}", res.t_intro)
                    write_summary_csv(out / "summary.csv", rows)
                r = res.summary
                echo(f"  {g.name:<16} mu={mu:<6g} {sense:<9} dCT/CT*={r['dCT_over_CT']:+.4f}"
                     f" settled={'yes' if res.summary['settled'] else 'no'} "
                     f"({res.summary['wall_s']:.1f} s)")
    if out is not None:
        write_summary_csv(out / "summary.csv", rows)
        write_json(out / "summary.json", rows)
        if cfg.output.plots:
            plot_summary(out / "summary.png", rows)
    return rows


# -- CLI -------------------------------------------------------------------------------------------

def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run the cases of a run file (TOML)",
                              description="Trim, introduce the vortex, settle, measure, for every "
                                          "graph x advance ratio x sense of the run file.")
    p.add_argument("config", help="run file (TOML), e.g. scenarios/default.toml")
    p.add_argument("--out", default="results/run", help="output directory")
    p.add_argument("--mode", choices=MODES, help="override the run file's mode")
    p.set_defaults(func=cli_run)


def cli_run(args) -> int:
    try:
        cfg = load_run_config(args.config)
    except RunConfigError as exc:
        raise UsageError(str(exc)) from exc
    if args.mode:
        cfg.mode = args.mode
    out = Path(args.out)
    print(f"encounter run: {len(cfg.graphs)} graph(s) x {len(cfg.mu)} mu x {len(cfg.senses)} "
          f"sense(s), mode {cfg.mode}, components {cfg.components}")
    rows = run_all(cfg, out)
    print(format_summary_table(rows))
    print(f"results: {out}/summary.csv, per case {out}/<graph>_mu<mu>_<sense>/")
    return 0
