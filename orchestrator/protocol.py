"""The protocol of one case (graph, mu, sense), DESIGN.md section 2, in four named phases.

``Case.run`` is the whole protocol; each phase is a method a reader (or a sweep) can call:

1. ``Case.trim``: the graph without its vortex (``Graph.trim_graph``) runs coupled with the
   controls locked for ``spinup_revs``; then repeatedly at least ``trim_revs`` revolutions and
   on until successive revolution means settle (``Case.run_settled``, at most ``trim_max_revs``),
   the wake velocity at the blades over the last revolution recorded, the rotor alone re-trimmed
   in that frozen periodic inflow (components.rotor.trim), until the coupled means over the last
   revolution meet |dCT/CT*| < tol_CT, |beta1c|, |beta1s| < tol_beta_deg (or ``trim_max_iter``,
   with a warning and ``trimmed = False`` in the summary). It returns a ``Trimmed`` (trim
   result, time, saved node states) that later cases with the same trim system and mu accept
   instead of trimming again (the sweep's trim groups);
2. ``Case.introduce``: the vortex node is initialised at the current time with the rotor's probe
   positions, the controls stay locked, replay links replay the last trim revolution; nodes that
   no longer influence the rotor or the vortex (W at level 3) stop;
3. ``Case.settle``: ``settle_revs`` revolutions;
4. ``Case.measure``: ``window_revs`` whole revolutions; with ``settle_max_revs`` the settle goes
   on, one revolution at a time, while the last ``window_revs`` fail the stationarity test
   (orchestrator/results.py ``window_stationarity``), at most to ``settle_max_revs``; then the
   summary of the window (its ``settle_revs`` is the settle the case ran).

``run_case`` runs one case of a resolved configuration and returns its ``CaseResult`` (summary
row in ``.summary``, trimmed state in ``.trimmed``). Every case of a run file or scenario, with
shared trims, stored results and fault handling, is the sweep engine's (orchestrator/sweep.py).
dt = 2 pi / steps_per_rev, so replays index by step number modulo steps_per_rev.
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from components.common.component import config_fields
from components.common.trim import TrimResult
from orchestrator.console import verbosity
from orchestrator.graph import Graph
from orchestrator.master import FmiLog, FmiNode, InProcessNode, Master, make_component
from orchestrator.recording import Recorder
from orchestrator.results import summarize, window_stationarity
from orchestrator.runfile import (
    RunConfig,
    component_classes,
    fmu_for,
    node_params,
)
from orchestrator.trim import last_rev_means, trim_rotor_node

CONTROLS = ("theta0", "theta1c", "theta1s")


@dataclass
class Trimmed:
    """The trimmed state of a case's trim system: what ``Case.trim`` produced, to be passed as
    ``trimmed=`` to another case with the same trim system, mu and trim-node parameters (the
    sweep's ``trim_key``; picklable: FMU states are bytes)."""
    trim: TrimResult
    t: float
    states: dict           # node name -> saved state (NodeRuntime.save_state)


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
    trimmed: Trimmed | None = None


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


@dataclass
class _Live:
    """The running nodes of a case between phases."""
    nodes: dict
    master: Master
    controls: tuple
    prog: _Progress
    out_dir: Path | None
    taps: list = field(default_factory=list)
    wake_to_rotor: list = field(default_factory=list)


@dataclass
class _Encounter:
    live: _Live
    master: Master
    recorder: Recorder
    needed: set
    t_intro: float
    snap: list
    trim: TrimResult
    steps: int = 0


class Case:
    """Nodes, masters and records of one (graph, mu, sense) case."""

    def __init__(self, cfg: RunConfig, graph: Graph, mu: float, sense: str,
                 log: FmiLog | None = None, progress=None):
        """progress: called as ``progress(total_revs, desc, steps_per_rev)`` when the case
        starts, it returns the object told of every macro step (``update(n)``, then
        ``close()``); an exception from ``update`` stops the case there (the sweep's stop
        request). Default: a tqdm bar over revolutions when [output] progress is on."""
        self.cfg, self.graph, self.mu, self.sense = cfg, graph, mu, sense
        self.progress = progress
        self.classes = component_classes(cfg.components)
        self.params = {n: node_params(cfg, graph, n, mu, sense) for n in graph.nodes}
        self.spr = cfg.time.steps_per_rev
        self.dt = 2 * np.pi / self.spr
        self.log = log or FmiLog()
        self.log_start = len(self.log.messages)   # a sweep's trim group shares one log
        self.rotor = graph.rotor.name
        vortices = graph.nodes_of("Vortex")
        self.vortex = vortices[0].name if vortices else None
        self.trimmed: Trimmed | None = None
        #: called with the Trimmed state as soon as the trim is done (the sweep stores it there,
        #: so that another task of the same trim can start from it while this case runs on)
        self.on_trimmed = None
        #: the encounter once the vortex is introduced: its recorder holds the history so far,
        #: which the sweep writes when the case fails (a long settle that fails late keeps it)
        self.encounter: _Encounter | None = None

    # -- nodes ---------------------------------------------------------------------------------
    def make_node(self, name: str, extra: dict | None = None):
        node = self.graph.nodes[name]
        params = dict(self.params[name])
        params.update(extra or {})
        cls = self.classes[node.kind]
        if self.cfg.mode == "inprocess":
            return InProcessNode(name, make_component(cls, params))
        fmu = fmu_for(self.cfg, node.kind, params)
        nonstruct = {k: v for k, v in params.items()
                     if not config_fields(cls.Config)[k].metadata.get("structural")}
        return FmiNode(name, fmu, nonstruct, self.log, kind=node.kind)

    def rotor_config(self):
        """The rotor node's configuration (its Config with the case's values and defaults)."""
        return self.classes["Rotor"].Config(**self.params[self.rotor])

    def initial_controls(self) -> tuple[float, float, float]:
        """The first guess of the trim: the classical collective for C_T*, zero cyclic
        (components.rotor.trim.initial_controls), or the held cyclic when the trim holds it."""
        from components.rotor.trim import initial_controls

        th0 = float(initial_controls(self.rotor_config(), self.cfg.targets.CT, cyclic=False)[0])
        if self.cfg.targets.cyclic == "fixed":
            return (th0, *(float(c) for c in self.cfg.targets.held))
        return (th0, 0.0, 0.0)

    def make_rotor_inprocess(self):
        cls = self.classes["Rotor"]
        return make_component(cls, self.params[self.rotor])

    def n_blades(self) -> int:
        return int(self.rotor_config().n_blades)

    def n_core(self) -> int:
        if self.vortex is None:
            return 0
        return int(self.classes["Vortex"].Config(**self.params[self.vortex]).n_core_stations)

    def snapshot_params(self, name: str, out_dir: Path | None) -> dict:
        fields_ = config_fields(self.classes[self.graph.nodes[name].kind].Config)
        if out_dir is None or not self.cfg.output.snapshots or "snapshot_dir" not in fields_:
            return {}
        d = out_dir / f"snapshots_{name}"
        d.mkdir(parents=True, exist_ok=True)
        every = self.params[name].get("snapshot_every", 0) or self.spr
        return {"snapshot_dir": str(d), "snapshot_every": int(every)}

    # -- the protocol --------------------------------------------------------------------------
    def run(self, out_dir: Path | None = None, controls0=None,
            trimmed: Trimmed | None = None) -> CaseResult:
        """Trim (or resume from ``trimmed``), introduce the vortex, settle, measure."""
        wall0 = time.perf_counter()
        live = self.start(out_dir, controls0, trimmed)
        if trimmed is not None:
            trim = self.resume(live, trimmed)
        else:
            trim = self.trim(live)
            self.trimmed = trimmed = Trimmed(trim, live.master.t,
                                             {n: nd.save_state() for n, nd in live.nodes.items()})
            if self.on_trimmed is not None:
                self.on_trimmed(trimmed)
        enc = self.encounter = self.introduce(live, trim)
        self.settle(enc)
        summary = self.measure(enc)
        return self.result(enc, summary, trimmed, time.perf_counter() - wall0)

    def start(self, out_dir: Path | None, controls0=None,
              trimmed: Trimmed | None = None) -> _Live:
        """The trim system's nodes, initialised at t = 0 with the controls locked at the
        trimmed, given or blade-element estimated values."""
        tm = self.cfg.time
        trim_g = self.graph.trim_graph()
        trim_conns = trim_g.resolve()
        replayed = self.graph.replay_connections()
        taps = [c.__class__(c.src, c.src_port, c.dst, c.dst_port, "live") for c in replayed]
        wake_to_rotor = [c for c in trim_conns if c.dst == self.rotor and c.dst_port == "v_wake"]
        taps += [c for c in wake_to_rotor if c not in taps]
        nodes = {n: self.make_node(n, self.snapshot_params(n, out_dir)) for n in trim_g.nodes}
        if trimmed is not None:
            controls = trimmed.trim.controls
        else:
            controls = controls0 or self.initial_controls()
        ctrl = {(self.rotor, p): v for p, v in zip(CONTROLS, controls)}
        # an upper bound: each trim iteration runs until its revolution means settle, at most
        # trim_max_revs (run_settled), and the trim may stop before trim_max_iter
        total_revs = self.settle_bound() + tm.window_revs
        if trimmed is None:
            total_revs += tm.spinup_revs + tm.trim_max_revs * tm.trim_max_iter
        desc = f"{self.graph.name} mu={self.mu:g} {self.sense}"
        if self.progress is not None:
            prog = self.progress(total_revs, desc, self.spr)
        else:
            prog = _Progress(self.cfg.output.progress and verbosity() >= 1, total_revs, desc,
                             self.spr)
        m = Master(nodes, trim_conns, self.dt, self.spr, record_ports={self.rotor:
                   Recorder.rotor_ports()}, controls=ctrl, taps=taps)
        m.initialize(0.0)
        return _Live(nodes, m, controls, prog, out_dir, taps, wake_to_rotor)

    def resume(self, live: _Live, trimmed: Trimmed) -> TrimResult:
        """Continue from the trimmed state of an earlier case with the same trim system."""
        for n, st in trimmed.states.items():
            live.nodes[n].restore_state(st)
        live.master.resync(trimmed.t)
        return trimmed.trim

    def trim(self, live: _Live) -> TrimResult:
        """Phase 1: spin up, then alternate coupled runs and rotor-alone trims in the recorded
        inflow until the coupled means meet the targets."""
        cfg, spr, tm = self.cfg, self.spr, self.cfg.time
        m, controls, prog = live.master, live.controls, live.prog
        n_trim_max = (tm.spinup_revs + tm.trim_max_revs * tm.trim_max_iter) * spr + 1
        trec = Recorder(n_trim_max, self.rotor, self.n_blades())
        trec.sample(m)
        m.run(tm.spinup_revs * spr, observer=trec.sample, progress=prog)
        history = []
        converged = False
        it = 0
        for it in range(1, tm.trim_max_iter + 1):
            revs = self.run_settled(m, trec, prog)
            means = last_rev_means(trec, spr)
            history.append({"iteration": it, "controls_deg": np.degrees(controls).tolist(),
                            "revs": revs, **means})
            if cfg.targets.met(means):
                converged = True
                break
            if it == tm.trim_max_iter:
                break
            inflow = m.tap_table(live.wake_to_rotor[0]) if live.wake_to_rotor else None
            new = np.array(self.rotor_trim(controls, inflow, m.t))
            if live.wake_to_rotor:
                # the frozen-inflow trim ignores that the wake answers a thrust change with an
                # inflow change; over-relax the collective by the momentum-theory factor
                # 1 + (sigma a / 4) d lambda / d CT so that the coupled thrust lands on target
                new[0] = controls[0] + self.inflow_feedback(means["CT"]) * (new[0] - controls[0])
            controls = tuple(float(c) for c in new)
            for p, v in zip(CONTROLS, controls):
                m.set_control(self.rotor, p, v)
            m.nodes[self.rotor].write_inputs()
        if not converged:
            warnings.warn(f"trim of {self.graph.name} mu={self.mu} not converged after "
                          f"{it} iterations: {history[-1]}", stacklevel=3)
        means = last_rev_means(trec, spr)
        tables = {c: m.tap_table(c) for c in live.taps}
        return TrimResult(tuple(float(c) for c in controls), means["CT"], means["beta0"],
                          means["beta1c"], means["beta1s"], converged, it, history, tables)

    #: a trim iteration's coupled run has settled when successive revolution means differ by
    #: less than this fraction of the trim tolerances (CT/CT*, beta1c, beta1s)
    SETTLE_FRACTION = 0.25

    def run_settled(self, m: Master, trec: Recorder, prog) -> int:
        """Run the coupled trim system for at least ``trim_revs`` revolutions and then on, one
        revolution at a time, until successive revolution means settle (``SETTLE_FRACTION``)
        or ``trim_max_revs``; returns the revolutions run. After a control change the wake's
        answer takes several revolutions (measured on the demo grid: at mu = 0.05 two
        revolutions show 60 % of the C_T change, at mu = 0.3 beta1c moves another 0.14 deg in
        the four after them), so a fixed short run would judge the trim on a transient."""
        spr, tm, tg = self.spr, self.cfg.time, self.cfg.targets
        tol = self.SETTLE_FRACTION * np.array([tg.tol_ct, tg.tol_beta, tg.tol_beta])
        m.run(tm.trim_revs * spr, observer=trec.sample, progress=prog)
        revs = tm.trim_revs
        prev = tg.errors(last_rev_means(trec, spr))
        if revs >= 2:
            s = slice(trec.n - 2 * spr, trec.n - spr)
            before = {k: float(np.mean(trec.channel(k)[s])) for k in ("CT", "beta1c",
                                                                      "beta1s")}
            if np.all(np.abs(prev - tg.errors(before)) < tol):
                return revs
        while revs < tm.trim_max_revs:
            m.run(spr, observer=trec.sample, progress=prog)
            revs += 1
            cur = tg.errors(last_rev_means(trec, spr))
            if np.all(np.abs(cur - prev) < tol):
                break
            prev = cur
        return revs

    def rotor_trim(self, controls, inflow: np.ndarray | None, t0: float):
        """Trim the rotor alone in the frozen periodic inflow table (steps_per_rev, 3P), row i
        the v_wake block used for the step from t = i dt (mod one revolution): with the rotor
        library in process or through the master's calls on a fresh rotor node
        (``RunConfig.rotor_trim``, orchestrator/trim.py)."""
        cfg, spr = self.cfg, self.spr
        if self.rotor_trim_path() == "library":
            from components.rotor import PeriodicInflow, trim

            ext = None
            if inflow is not None:
                ext = PeriodicInflow(np.arange(spr) * self.dt, inflow)
            res = trim(self.make_rotor_inprocess().config, cfg.targets.CT, external_inflow=ext,
                       steps_per_rev=spr, tol_ct=0.5 * cfg.targets.tol_ct,
                       tol_beta=0.5 * cfg.targets.tol_beta, initial=controls,
                       cyclic=cfg.targets.cyclic)
            return (res.theta0, res.theta1c, res.theta1s)
        return trim_rotor_node(self.make_node(self.rotor), cfg.targets, spr, inflow, controls)

    def rotor_trim_path(self) -> str:
        """"library" or "master" (``RunConfig.rotor_trim`` with "auto" resolved)."""
        # "auto" drives the rotor through the master's calls in both modes, so that a run in
        # process and through the FMUs trim along the same arithmetic and their histories stay
        # bitwise identical (the library path accumulates t + dt and differs by ~1e-15 rad)
        if self.cfg.rotor_trim != "auto":
            return self.cfg.rotor_trim
        return "master"

    def inflow_feedback(self, ct: float) -> float:
        """1 + (sigma a / 4) d lambda / d C_T with lambda from Glauert's momentum theory
        (lambda = C_T / (2 s), s = sqrt(mu^2 + lambda^2), d lambda / d C_T = s / (2 (s^2 +
        lambda^2))); the ratio of the frozen-inflow to the coupled collective sensitivity of an
        untwisted rotor, C_T = (sigma a / 2) (theta0 / 3 - lambda / 2)."""
        from components.rotor.kernels import momentum_inflow

        rc = self.rotor_config()
        sigma_a = rc.solidity * rc.lift_slope
        lam = momentum_inflow(max(float(ct), 1e-6), self.mu)
        s2 = self.mu ** 2 + lam ** 2
        return float(1.0 + 0.25 * sigma_a * np.sqrt(s2) / (2 * (s2 + lam ** 2)))

    def introduce(self, live: _Live, trim: TrimResult) -> _Encounter:
        """Phase 2: stop the nodes that no longer matter, start the vortex at the current time,
        replay the trim record on replay links, controls locked at the trim."""
        cfg, spr, tm, nodes, out_dir = self.cfg, self.spr, self.cfg.time, live.nodes, live.out_dir
        controls, tables = trim.controls, trim.inflow_tables
        t_intro = live.master.t
        enc_conns = self.graph.resolve()
        needed = self._needed(enc_conns)
        for n in list(nodes):
            if n not in needed:
                nodes.pop(n).terminate()
        for n in self.graph.nodes:
            if n in needed and n not in nodes:
                nodes[n] = self.make_node(n, self.snapshot_params(n, out_dir))
        # a replay link replays its trim record, so it outlives the node that recorded it
        enc_conns = [c for c in enc_conns
                     if c.dst in needed and (c.src in needed or c.mode == "replay")]
        replays = {}
        for c in enc_conns:
            if c.mode == "replay":
                replays[c] = tables[c.__class__(c.src, c.src_port, c.dst, c.dst_port, "live")]
        rec_ports = {self.rotor: Recorder.rotor_ports()}
        if self.vortex:
            rec_ports[self.vortex] = Recorder.vortex_ports()
        ctrl = {(self.rotor, p): v for p, v in zip(CONTROLS, live.controls)}
        m2 = Master(nodes, enc_conns, self.dt, spr, replays=replays, record_ports=rec_ports,
                    controls=ctrl | {(self.rotor, p): v for p, v in zip(CONTROLS, controls)})
        n_enc = (self.settle_bound() + tm.window_revs) * spr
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
        return _Encounter(live, m2, rec, needed, t_intro, snap, trim)

    def _advance(self, enc: _Encounter, n_steps: int) -> None:
        m2, rec, spr = enc.master, enc.recorder, self.spr
        for _ in range(n_steps):
            m2.step()
            rec.sample(m2)
            enc.live.prog.update(1)
            enc.steps += 1
            if enc.snap and enc.steps % spr == 0:
                for comp, d, n in enc.snap:
                    comp.snapshot(str(d / f"{n.lower()}_{m2.k:06d}.vti"))

    def settle(self, enc: _Encounter) -> None:
        """Phase 3: let the rotor (and the vortex) respond for ``settle_revs`` revolutions."""
        self._advance(enc, self.cfg.time.settle_revs * self.spr)

    def settle_bound(self) -> int:
        """The most revolutions the settle phase can take."""
        tm = self.cfg.time
        return max(tm.settle_revs, tm.settle_max_revs)

    def measure(self, enc: _Encounter) -> dict:
        """Phase 4: ``window_revs`` revolutions recorded; while they fail the stationarity test
        and the settle is shorter than ``settle_max_revs``, one more revolution, the window
        moved on by it (a transient slower than the fixed settle, e.g. the level-0 vortex
        still sinking under the disc at mu = 0.05, docs/convergence.md); the nodes stopped,
        the summary of the window relative to the trim (orchestrator/results.py)."""
        tm, spr, trim = self.cfg.time, self.spr, enc.trim
        tol_ct, tol_beta_deg = self.cfg.targets.tol_ct, np.degrees(self.cfg.targets.tol_beta)
        self._advance(enc, tm.window_revs * spr)
        settle = tm.settle_revs
        while settle < tm.settle_max_revs and not window_stationarity(
                enc.recorder, spr, settle * spr, tm.window_revs, trim.CT, tol_ct,
                tol_beta_deg)["stationary"]:
            self._advance(enc, spr)
            settle += 1
        enc.live.prog.close()
        enc.master.terminate()
        return summarize(enc.recorder, trim, spr, settle * spr, tm.window_revs, tol_ct,
                         tol_beta_deg)

    def result(self, enc: _Encounter, summary: dict, trimmed: Trimmed,
               wall: float) -> CaseResult:
        cfg, trim = self.cfg, enc.trim
        controls = trim.controls
        row = {"graph": self.graph.name, "level": cfg.level_of(self.graph), "sense": self.sense,
               "mu": self.mu, "CT_trim": trim.CT,
               "theta0_deg": float(np.degrees(controls[0])),
               "theta1c_deg": float(np.degrees(controls[1])),
               "theta1s_deg": float(np.degrees(controls[2])),
               "trimmed": bool(trim.converged), "trim_converged": bool(trim.converged),
               "trim_dCT": float(trim.CT / cfg.targets.CT - 1.0),
               "trim_beta1c_deg": float(np.degrees(trim.beta1c)),
               "trim_beta1s_deg": float(np.degrees(trim.beta1s)),
               "trim_iterations": trim.iterations,
               "wall_s": wall, **summary}
        meta = {**self.meta(enc), "summary": row}
        return CaseResult(self.graph.name, cfg.level_of(self.graph), self.mu, self.sense, trim,
                          enc.recorder, row, enc.t_intro, meta, trimmed)

    def meta(self, enc: _Encounter) -> dict:
        """What case.json holds besides the summary row: the graph, every node's parameters,
        the trim, the introduction time and the step; all that reading the encounter's history
        needs (orchestrator/windows.py), also for a case that stopped before its summary."""
        trim = enc.trim
        means = {"CT": trim.CT, "beta0": trim.beta0, "beta1c": trim.beta1c,
                 "beta1s": trim.beta1s}
        return {"graph": self.graph.summary_lines(), "params": self.params,
                "pruned_after_trim": sorted(set(self.graph.nodes) - enc.needed),
                "t_intro": enc.t_intro, "dt": self.dt, "steps_per_rev": self.spr,
                "trim": {"controls_deg": np.degrees(trim.controls).tolist(), **means,
                         "converged": trim.converged, "iterations": trim.history},
                "mode": self.cfg.mode, "components": self.cfg.components,
                "fmu_log_warnings": [m_ for m_ in self.log.messages[self.log_start:]
                                     if m_[1] >= 1][:50]}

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


def run_case(cfg: RunConfig, graph: Graph, mu: float, sense: str, out_dir: Path | None = None,
             trimmed: Trimmed | None = None, log: FmiLog | None = None) -> CaseResult:
    """One case of a validated configuration (snapshots, when on, into ``out_dir``); nothing
    else is written: the files of a case and of a run are the sweep engine's
    (orchestrator/sweep.py, ``run_sweep``; ``encounter run`` and ``encounter sweep``).
    ``trimmed``: the ``CaseResult.trimmed`` of an earlier case with the same trim system,
    mu and trim-node parameters, to skip the trim."""
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    return Case(cfg, graph, mu, sense, log).run(out_dir, trimmed=trimmed)
