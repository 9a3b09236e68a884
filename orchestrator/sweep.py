"""Sweeps: every case of a scenario on Dask, stored by key, resumable (issue 12; issue 13 item 6).

A scenario is a run file (orchestrator/run.py, docs/orchestrator.md) with an optional ``[sweep]``
table naming extra axes: any component or protocol parameter, as ``"table.key" = [values]``
with table one of rotor, wake, vortex, build, time, trim::

    [sweep]
    "vortex.rc" = [0.3, 0.4484]
    "wake.grid_h" = [0.2, 0.1]

An optional ``[introduce]`` table places the vortex relative to the time it is introduced
(which depends on how many trim iterations the case needs): ``axis_x = X`` puts a point of the
vortex axis at x = X when it is introduced (V's own ``axis_x0`` is the position at t = 0, and
the free stream carries the axis by -mu per unit time), e.g. a vortex across the flight path
starting 2 R ahead of the hub (scenarios/transverse.toml).

``[[variants]]`` tables are named sets of such settings (``name = "h0.1"``, then
``"table.key" = value`` entries), for a list of points where the axes are a product (three grid
spacings, then one larger domain and one shorter time step at the middle one:
scenarios/convergence.toml); the case names end in the variant's name and the rows carry it in
a ``variant`` column. A variant may also set ``"cases.levels"``, ``"cases.mu"`` or
``"cases.senses"``: it then runs those cases instead of the run file's (a long window at level 0
only, scenarios/convergence_long.toml).

The cases are the product of the variants and the axes with the run file's graphs x mu x
senses. Every axis
combination is validated as a whole run file before anything runs (a bad key or value is a
one-line error, exit 2, nothing written).

Each case is stored under a key: the SHA-256 of its fully resolved configuration (every node's
parameters, the graph's connections, mu, sense, times, trim targets, mode, component set) and
of the code version (the hash of the Python sources of components/, fmus/ and orchestrator/),
so a rerun skips finished cases and any change of configuration or code recomputes. Cases that
share a trim (same trim graph, advance ratio, trim-node parameters and times; e.g. levels 0 and
1, and 2 and 3) form one task: the trim is computed once and the levels continue from its saved
state. Tasks run on a Dask ``LocalCluster`` (processes, one thread each, so numba kernels stay
serial per worker) or on an existing cluster given by its scheduler address (the workers must
see the output folder and the FMU folder on a shared file system).

Faults: a failing case becomes a failure row (component, simulation time, quantity, message)
and the others go on; its FMUs are terminated and their extracted folders removed on every path
out. SIGINT or SIGTERM stop every running case after its current step; those cases are stored
as incomplete (rerun them by running the sweep again) and the command exits with 130 or 143.
"""

from __future__ import annotations

import copy
import dataclasses
import datetime
import hashlib
import itertools
import json
import logging
import os
import re
import shutil
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orchestrator.errors import UsageError
from orchestrator.store import (
    CaseStore,
    TrimStore,
    atomic_path,
    atomic_write_json,
    folder_lock,
    read_json,
)

PROJECT_ROOT = Path(__file__).resolve().parent.parent
#: tables a [sweep] axis may name ("table.key")
AXIS_TABLES = ("rotor", "wake", "vortex", "build", "time", "trim")
#: what a variant may set besides the axis tables: which cases it runs, so that one scenario
#: can hold a long or costly variant at the one level or speed it is for
VARIANT_CASE_KEYS = ("cases.levels", "cases.mu", "cases.senses")
#: figures a scenario may ask for (``figures = [...]``; default: those its cases can fill)
FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6", "transverse")
#: exit codes after a signal (128 + signal number, the shell's convention)
SIGNAL_EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Interrupted(Exception):
    """A stop was requested (SIGINT/SIGTERM); raised after the step that was running."""


# -- code version ---------------------------------------------------------------------------------

#: orchestrator modules that only schedule, store or present results: not part of the code
#: version, so that redrawing a figure does not invalidate finished cases
_PRESENTATION = {"sweep.py", "store.py", "figures.py", "report.py", "cli.py", "demo.py",
                 "ssp.py", "convergence.py"}


def code_version() -> str:
    """Hash of the Python sources that compute a case (components/, fmus/, orchestrator/
    without the presentation modules)."""
    h = hashlib.sha256()
    for top in ("components", "fmus", "orchestrator"):
        for path in sorted((PROJECT_ROOT / top).rglob("*.py")):
            if top == "orchestrator" and path.name in _PRESENTATION:
                continue
            h.update(str(path.relative_to(PROJECT_ROOT)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def git_commit() -> str | None:
    import subprocess

    try:
        out = subprocess.run(["git", "-C", str(PROJECT_ROOT), "rev-parse", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(PROJECT_ROOT), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode:
        return None
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vortex-encounter")
    except PackageNotFoundError:
        return "unknown"


# -- scenarios ------------------------------------------------------------------------------------

@dataclass
class CaseSpec:
    """One case of a scenario: which run document, which graph, mu and sense."""

    name: str
    key: str
    doc_index: int            # index into Scenario.docs
    graph_index: int          # index into that document's graphs
    graph: str
    level: object
    mu: float
    sense: str
    axes: dict
    trim_key: str
    resolved: dict            # the fully resolved configuration (hashed into key)
    kinds: dict = field(default_factory=dict)   # node name -> component kind


@dataclass
class Scenario:
    source: str
    description: str
    docs: list[dict]          # one validated run document per axis combination
    axes: dict[str, list]
    cases: list[CaseSpec] = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    def row_axes(self) -> dict[str, list]:
        """What tells the cases of one graph, mu and sense apart: the variant (when the
        scenario has [[variants]]) and the [sweep] axes, with their values."""
        variants = self.extra.get("variants") or []
        return ({"variant": [v["name"] for v in variants]} if variants else {}) | self.axes


def _axis_label(name: str, value) -> str:
    if name == "variant":
        return str(value)
    return f"{name.split('.', 1)[1]}{value:g}" if isinstance(value, float) else \
        f"{name.split('.', 1)[1]}{value}"


def _safe(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", s)


def load_scenario(path: str | Path, mode: str | None = None) -> Scenario:
    """Read and validate a scenario file completely (UsageError naming the bad key/value)."""
    from orchestrator.runfile import read_toml

    p = Path(path)
    return scenario_from_dict(read_toml(p, "scenario"), str(p), p.parent, mode)


def _resolve_graph_refs(doc: dict, base_dir: Path | None) -> None:
    """Make the graph file names of [cases] graphs absolute, so workers started elsewhere
    find them."""
    refs = doc.get("cases", {}).get("graphs")
    if not isinstance(refs, list) or base_dir is None:
        return
    out = []
    for ref in refs:
        if isinstance(ref, str) and Path(ref).suffix and not Path(ref).is_absolute():
            cand = base_dir / ref
            out.append(str(cand.resolve()) if cand.exists() else ref)
        else:
            out.append(ref)
    doc["cases"]["graphs"] = out


def scenario_from_dict(data: dict, source: str = "<memory>", base_dir: Path | None = None,
                       mode: str | None = None) -> Scenario:
    from components.common.component import config_fields
    from orchestrator.protocol import case_dir_name
    from orchestrator.runfile import (
        RunConfigError,
        component_classes,
        node_params,
        run_config_from_dict,
    )

    where = f"scenario {source}"
    data = copy.deepcopy(data)
    axes_doc = data.pop("sweep", {})
    if not isinstance(axes_doc, dict):
        raise UsageError(f"{where} [sweep]: expected a table of \"table.key\" = [values]")
    axes: dict[str, list] = {}
    for name, values in axes_doc.items():
        table, _, key = name.partition(".")
        if table not in AXIS_TABLES or not key:
            raise UsageError(f"{where} [sweep] {name!r}: an axis is \"table.key\" with table one "
                             f"of {list(AXIS_TABLES)}")
        if not isinstance(values, list) or not values:
            raise UsageError(f"{where} [sweep] {name!r} = {values!r}: must be a non-empty list")
        axes[name] = values
    variants = _variants(data.pop("variants", []), axes, where)
    introduce = data.pop("introduce", {})
    if not isinstance(introduce, dict) or set(introduce) - {"axis_x"}:
        raise UsageError(f"{where} [introduce]: only axis_x = <number> is known, got "
                         f"{introduce!r}")
    if "axis_x" in introduce:
        x = introduce["axis_x"]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not abs(x) < 100:
            raise UsageError(f"{where} [introduce] axis_x = {x!r}: must be a number in "
                             f"(-100, 100) R")
    figures = data.pop("figures", None)
    if figures is not None and (not isinstance(figures, list)
                                or any(f not in FIGURES for f in figures)):
        raise UsageError(f"{where}: figures = {figures!r}: must be a list of {list(FIGURES)}")
    if mode is not None:
        data["mode"] = mode
    # relative to the current folder, as for `encounter run`; absolute for the workers
    if isinstance(data.get("fmu_dir", ""), str):
        data["fmu_dir"] = str(Path(data.get("fmu_dir", "build/fmus")).resolve())
    _resolve_graph_refs(data, base_dir)
    docs, combos = [], []
    for variant, values in itertools.product(variants or [None],
                                             itertools.product(*axes.values())):
        doc = copy.deepcopy(data)
        combo = dict(zip(axes, values))
        settings = dict(combo)
        if variant is not None:
            settings = {k: v for k, v in variant.items() if k != "name"} | settings
        for name, v in settings.items():
            table, _, key = name.partition(".")
            doc.setdefault(table, {})[key] = copy.deepcopy(v)
        try:
            cfg = run_config_from_dict(doc, source, base_dir)
        except RunConfigError as exc:
            label = ", ".join(f"{k} = {v!r}" for k, v in combo.items())
            if variant is not None:
                label = f"variant {variant['name']!r}" + (f", {label}" if label else "")
            raise UsageError(f"{exc}" + (f" (sweep {label})" if label else "")) from exc
        docs.append(doc)
        if variant is not None:
            combo = {"variant": variant["name"]} | combo
        combos.append((combo, cfg))
    scen = Scenario(source, data.get("description", ""), docs, axes,
                    extra={"figures": figures, "introduce": introduce,
                           "variants": variants})
    version = code_version()
    for di, (combo, cfg) in enumerate(combos):
        for gi, g in enumerate(cfg.graphs):
            trim_g = g.trim_graph()
            trim_conns = sorted(str(c) for c in trim_g.resolve())
            for mu in cfg.mu:
                for sense in cfg.senses:
                    # every field, defaults included: a default that changes changes the key
                    classes = component_classes(cfg.components)
                    params = {n: {k: f.default for k, f in
                                  config_fields(classes[node.kind].Config).items()}
                              | node_params(cfg, g, n, mu, sense)
                              for n, node in g.nodes.items()}
                    common = {"mode": cfg.mode, "components": cfg.components,
                              "time": dataclasses.asdict(cfg.time),
                              "targets": {"CT": cfg.targets.CT, "tol_ct": cfg.targets.tol_ct,
                                          "tol_beta": float(cfg.targets.tol_beta),
                                          "cyclic": cfg.targets.cyclic,
                                          "held": list(cfg.targets.held)},
                              "snapshots": cfg.output.snapshots, "code": version,
                              "introduce": introduce}
                    resolved = {"graph": g.name, "connections": sorted(str(c) for c in
                                                                       g.resolve()),
                                "mu": mu, "sense": sense, "params": params, **common}
                    key = _hash(resolved)
                    # every trim-node parameter, even one that the trim does not use: an FMU's
                    # saved state carries its parameters, so a trimmed state restores the
                    # parameters of the case that saved it. None of W's depends on the level
                    # (a nonzero v_ext convects it), so all four levels at one mu share a trim
                    trim_key = _hash({"trim_connections": trim_conns, "mu": mu,
                                      "params": {n: params[n] for n in trim_g.nodes}, **common})
                    name = case_dir_name(g.name, mu, sense)
                    if combo:
                        name += "_" + "_".join(_axis_label(k, v) for k, v in combo.items())
                    scen.cases.append(CaseSpec(_safe(name), key, di, gi, g.name,
                                               cfg.level_of(g), mu, sense, combo, trim_key,
                                               resolved,
                                               {n: node.kind for n, node in g.nodes.items()}))
    return scen


def _variants(doc, axes: dict, where: str) -> list[dict]:
    """The ``[[variants]]`` of a scenario, checked: each a table with a unique ``name`` and
    ``"table.key" = value`` settings (tables as for [sweep] axes), none set by an axis too."""
    if not isinstance(doc, list) or not all(isinstance(v, dict) for v in doc):
        raise UsageError(f"{where} variants: expected [[variants]] tables, got {doc!r}")
    names = []
    for i, v in enumerate(doc):
        name = v.get("name")
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.+-]+", name):
            raise UsageError(f"{where} [[variants]] {i + 1}: name = {name!r}: must be a "
                             f"non-empty string of letters, digits and _.+-")
        if name in names:
            raise UsageError(f"{where} [[variants]] name = {name!r} repeats")
        names.append(name)
        for k in v:
            if k == "name":
                continue
            table, _, key = k.partition(".")
            if k not in VARIANT_CASE_KEYS and (table not in AXIS_TABLES or not key):
                raise UsageError(f"{where} [[variants]] {name} {k!r}: a setting is "
                                 f"\"table.key\" with table one of {list(AXIS_TABLES)}, "
                                 f"or one of {list(VARIANT_CASE_KEYS)}")
            if k in axes:
                raise UsageError(f"{where} [[variants]] {name} {k!r}: also a [sweep] axis; "
                                 f"set it in one place")
    return doc


def _hash(obj) -> str:
    blob = json.dumps(obj, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def trim_groups(cases: list[CaseSpec]) -> list[list[CaseSpec]]:
    """Cases sharing a trim, in scenario order (the first case of a group trims)."""
    groups: dict[str, list[CaseSpec]] = {}
    for c in cases:
        groups.setdefault(c.trim_key, []).append(c)
    return list(groups.values())


def sweep_tasks(cases: list[CaseSpec]) -> list[list[CaseSpec]]:
    """The sweep's tasks: every trim group cut into one task per graph (its cases in scenario
    order), ordered in rounds: the first task of every group, then the second of every group,
    and so on, the longest first within a round.

    One task per trim group would put all four levels at one mu in one task (they share the
    trim), too few and too long to keep two workers busy to the end. The first task of a group
    trims and stores the trim as soon as it is done (run_group, TrimStore); a later task of
    the group, which the rounds start after every group's first, finds it there. Only when
    there are fewer groups than workers can a later task start before its trim is stored,
    and it then trims too (the same numbers, bit for bit)."""
    rounds: list[list[list[CaseSpec]]] = []
    for group in trim_groups(cases):
        by_graph: dict[str, list[CaseSpec]] = {}
        for c in group:
            by_graph.setdefault(c.graph, []).append(c)
        for i, task in enumerate(by_graph.values()):
            if i == len(rounds):
                rounds.append([])
            rounds[i].append(task)
    return [t for r in rounds for t in sorted(r, key=lambda t: -len(t))]


# -- one case, in a worker -------------------------------------------------------------------------

class StepHook:
    """Called after every macro step of a case: counts revolutions into the progress file
    (atomically, once a revolution) and raises ``Interrupted`` when a stop was requested."""

    def __init__(self, progress_file: Path | None, stop_file: Path | None, spr: int):
        self.progress_file = progress_file
        self.stop_file = stop_file
        self.spr = spr
        self.steps = 0
        self.total_revs = 0.0
        self.phase = ""

    def begin(self, total_revs: float, phase: str) -> None:
        self.total_revs = total_revs
        self.phase = phase
        self._write()

    def update(self, n: int = 1) -> None:
        self.steps += n
        # a stat a step (microseconds, against milliseconds for the step itself)
        if _STOP["signal"] is not None or (self.stop_file is not None
                                           and self.stop_file.exists()):
            raise Interrupted(f"stop requested after step {self.steps}")
        if self.steps % self.spr == 0:
            self._write()

    def close(self) -> None:
        pass

    def _write(self) -> None:
        if self.progress_file is not None:
            atomic_write_json(self.progress_file, {"revs": self.steps / self.spr,
                                                   "total_revs": self.total_revs})


_STOP: dict = {"signal": None}


def _hooked_progress(hook: StepHook):
    """The ``progress`` argument of ``protocol.Case`` that forwards every step to ``hook``."""

    def start(total_revs, desc, spr):
        hook.begin(total_revs, desc)
        return hook

    return start


_FAIL_RE = re.compile(r"(?P<component>Rotor|Wake|Vortex|Toy\w+)[ .]")
_T_RE = re.compile(r"\bt=(?P<t>[-+0-9.eE]+)")
_Q_RE = re.compile(r"(non-finite (?:induced velocity|[\w-]+)|output \w+\[\d+\]|input \w+\[\d+\])")


def failure_row(exc: BaseException, t_sim: float | None) -> dict:
    """Component, simulation time, quantity and message of a failed case: the node whose step
    raised (see ``_watch``), else what the ComponentError message convention names
    ("<Kind>.<routine> at t=<t>: <what> ...")."""
    msg = f"{type(exc).__name__}: {exc}"
    m = _FAIL_RE.search(str(exc))
    tm = _T_RE.search(str(exc))
    q = _Q_RE.search(str(exc))
    component = m.group("component") if m else "orchestrator"
    t = float(tm.group("t")) if tm else t_sim
    where = getattr(exc, "encounter_node", None)
    if where is not None:   # the node whose step raised (name, kind, t at the step's start)
        component = f"{where[1]} {where[0]}"
        t = where[2] if tm is None else t
    return {"component": component, "t_fail": t, "quantity": q.group(1).strip() if q else "",
            "error": msg.splitlines()[0][:500]}


def run_group(payload: dict) -> list[dict]:
    """Run the cases of one trim group (in a Dask worker or in process); returns their status
    documents. Cases already done are skipped, but the trim still runs if any case needs it."""
    from orchestrator import protocol
    from orchestrator.master import FmiLog, clear_extracted
    from orchestrator.runfile import run_config_from_dict

    store = CaseStore(payload["root"])
    trims = TrimStore(payload["trims"])
    stop_file = Path(payload["root"]) / ".stop"
    out = []
    trimmed = None
    log = FmiLog(echo=False)
    for spec in payload["cases"]:
        if store.is_done(spec["name"], spec["key"]):
            out.append(store.status(spec["name"], spec["key"]))
            continue
        if _STOP["signal"] is not None or stop_file.exists():
            out.append({"status": "incomplete", "key": spec["key"], "name": spec["name"],
                        "reason": "stopped before it started"})
            continue
        doc = payload["docs"][spec["doc_index"]]
        cfg = run_config_from_dict(copy.deepcopy(doc), payload["source"])
        cfg.output.progress = False
        g = cfg.graphs[spec["graph_index"]]
        hook = StepHook(store.progress_file(spec["key"]), stop_file, cfg.time.steps_per_rev)
        case = protocol.Case(cfg, g, spec["mu"], spec["sense"], log,
                             progress=_hooked_progress(hook))
        staging = store.staging(spec["key"])
        created = []
        make_node = case.make_node

        def tracking_make_node(name, extra=None, _make=make_node, _created=created):
            node = _make(name, extra)
            _created.append(_watch(node))
            return node

        case.make_node = tracking_make_node
        if "axis_x" in payload["introduce"]:
            _place_vortex(case, payload["introduce"]["axis_x"])
        ident = {"key": spec["key"], "name": spec["name"], "graph": spec["graph"],
                 "level": spec["level"], "mu": spec["mu"], "sense": spec["sense"],
                 **{k: v for k, v in spec["axes"].items()}}
        t0 = time.perf_counter()
        # where this case's trim comes from: an earlier case of the group ("shared"), the
        # trim store ("stored", a resumed sweep or another scenario) or its own ("computed")
        trim_note, case_trim = None, "shared"
        if trimmed is None:
            trimmed, trim_note = trims.load(spec["trim_key"])
            case_trim = "computed" if trimmed is None else "stored"
        stored = {"note": None}
        if trimmed is None:
            def store_trim(tr, _key=spec["trim_key"], _stored=stored):
                # stored as soon as it is done, for the group's other tasks; a trim that cannot
                # be stored costs them a trim, not this case its result
                try:
                    trims.save(_key, tr)
                except OSError as exc:
                    _stored["note"] = f"trim not stored in {trims.folder}: {exc}"

            case.on_trimmed = store_trim
        dt = 2 * np.pi / cfg.time.steps_per_rev
        t_start = trimmed.t if trimmed is not None else 0.0   # a resumed case starts there
        try:
            res = case.run(staging, trimmed=trimmed)
            # the trimmed flapping itself (Fig. 2 plots it for a rotor trimmed with its cyclic
            # held), beside the responses relative to it
            row = {**res.summary, **ident, "status": "done",
                   **{f"trim_{b}_deg": float(np.degrees(getattr(res.trim, b)))
                      for b in ("beta0", "beta1c", "beta1s")}}
            if cfg.output.history:
                res.recorder.write_csv(staging / "history.csv")
            meta = dict(res.meta)
            meta["resolved"] = spec["resolved"]
            meta["summary"] = row
            atomic_write_json(staging / "case.json", meta)
            if cfg.output.snapshots:
                from orchestrator.figures import write_pvd

                # W counts its steps from t = 0 (the trim); V from its introduction
                trim_nodes = set(g.trim_graph().nodes)
                for d in staging.glob("snapshots_*"):
                    if d.is_dir():
                        write_pvd(d, dt, 0.0 if d.name[10:] in trim_nodes else res.t_intro)
            if cfg.output.plots:
                from orchestrator.figures import plot_case_history

                plot_case_history(staging / "history.png", res.recorder,
                                  f"{spec['name']}", res.t_intro, row["settle_revs"],
                                  cfg.time.window_revs)
            status = {"status": "done", "summary": row}
        except Interrupted as exc:
            status = {"status": "incomplete", "reason": str(exc), **ident,
                      "t_reached": t_start + hook.steps * dt}
            status.update(_partial_history(case, cfg, staging, spec["resolved"], status))
        except Exception as exc:  # noqa: BLE001 - every failure becomes a failure row
            fail = failure_row(exc, t_start + hook.steps * dt)
            status = {"status": "failed", **ident, **fail,
                      "summary": {**ident, "status": "failed", **fail}}
            status.update(_partial_history(case, cfg, staging, spec["resolved"], status))
        finally:
            if trimmed is None:   # a case that failed after its trim still shares it
                trimmed = getattr(case, "trimmed", None)
            for node in created:
                node.terminate()
            clear_extracted()
        status["wall_s"] = time.perf_counter() - t0
        status["trim_source"] = case_trim
        trim_note = "; ".join(n for n in (trim_note, stored["note"]) if n)
        if trim_note:
            status["trim_note"] = trim_note
        status["fmu_log"] = [m[3] for m in log.messages[case.log_start:] if m[1] >= 2][-10:]
        earlier = _kept_over_stop(store, spec, status)
        if earlier is not None:
            shutil.rmtree(staging, ignore_errors=True)
            status = earlier
        else:
            store.commit(staging, spec["name"], spec["key"], status)
        pf = store.progress_file(spec["key"])
        if pf.exists():
            pf.unlink()
        out.append(status)
    return out


def _kept_over_stop(store: CaseStore, spec: dict, status: dict) -> dict | None:
    """The earlier attempt's status, when this attempt was stopped before the simulated time
    an earlier failed or stopped attempt of the same case reached: that folder and its
    history stay (a rerun starts from the trim, so a stop in its first revolutions would
    replace, say, 40 revolutions of a failed settle with one). None: commit this attempt."""
    if status["status"] != "incomplete":
        return None
    earlier = store.status(spec["name"], spec["key"])
    if not earlier or earlier.get("status") not in ("failed", "incomplete"):
        return None
    t_old = earlier.get("t_fail", earlier.get("t_reached"))
    if t_old is None or float(t_old) < float(status["t_reached"]):
        return None
    return {**earlier, "rerun_note": f"a rerun was stopped at t = {status['t_reached']:.6g}, "
                                     f"before the t = {float(t_old):.6g} this attempt "
                                     f"reached; this attempt's folder is kept"}


def _partial_history(case, cfg, staging: Path, resolved: dict, status: dict) -> dict:
    """``history.csv`` of a case that failed or was stopped after the vortex was introduced:
    the samples up to there (what a long settle ran is kept, for the diagnosis and for
    ``encounter windows``), and ``case.json`` without a summary row (``partial`` says why);
    the status entries saying so. Nothing when there is no history to write or it cannot be
    written."""
    enc = getattr(case, "encounter", None)
    rec = getattr(enc, "recorder", None)
    if not cfg.output.history or rec is None or rec.n == 0:
        return {}
    why = "failure" if status["status"] == "failed" else "stop"
    try:
        rec.write_csv(staging / "history.csv")
        atomic_write_json(staging / "case.json", {
            **case.meta(enc), "resolved": resolved,
            "partial": {k: status[k] for k in ("status", "reason", "error", "t_fail", "t_reached")
                        if k in status}})
    except OSError as exc:
        return {"history_note": f"the history up to the {why} was not written: {exc}"}
    return {"history": f"history.csv: the {rec.n} samples from the introduction of the "
                       f"vortex (t = {enc.t_intro:.6g}) to the {why} (t = "
                       f"{rec.t[rec.n - 1]:.6g}); case.json without a summary"}


def _watch(node):
    """Make ``node.terminate`` safe to call again (an FMU freed twice crashes the process) and
    let an exception raised in ``node.step`` carry the node it came from, for the failure row."""
    step = node.step

    def watched_step(t, dt):
        try:
            step(t, dt)
        except Exception as exc:
            if not hasattr(exc, "encounter_node"):
                exc.encounter_node = (node.name, node.kind, float(t))
            raise

    node.step = watched_step
    inner = node.terminate
    done = {"v": False}

    def terminate():
        if done["v"]:
            return
        done["v"] = True
        try:
            inner()
        except Exception:  # noqa: BLE001 - cleanup after a failure must not mask it
            pass

    node.terminate = terminate
    return node


# -- the sweep ------------------------------------------------------------------------------------

def _payload(scen: Scenario, group: list[CaseSpec], root: Path,
             trims: Path | None = None) -> dict:
    return {"root": str(root), "trims": str(TrimStore.of_sweep(root, trims).folder),
            "source": scen.source, "docs": scen.docs,
            "introduce": scen.extra.get("introduce") or {},
            "cases": [dataclasses.asdict(c) for c in group]}


def _place_vortex(case, axis_x: float) -> None:
    """Make ``case.introduce`` start the vortex with its axis through x = axis_x: V's axis_x0
    is its position at t = 0 and the free stream carries it by -mu t, so axis_x0 = axis_x +
    mu t_intro, set just before V is built."""
    introduce = case.introduce

    def placed(live, trim):
        if case.vortex is not None:
            case.params[case.vortex] = {**case.params[case.vortex],
                                        "axis_x0": float(axis_x + case.mu * live.master.t)}
        return introduce(live, trim)

    case.introduce = placed


def fmu_inventory(scen: Scenario) -> list[dict]:
    """The FMU files the scenario's cases use (FMI mode), with their SHA-256."""
    out = []
    seen = set()
    for doc in scen.docs:
        d = Path(doc.get("fmu_dir", "build/fmus"))
        if doc.get("mode", "fmi") != "fmi" or not d.is_dir():
            continue
        for f in sorted(d.rglob("*.fmu")):
            if f in seen:
                continue
            seen.add(f)
            out.append({"file": str(f), "sha256": hashlib.sha256(f.read_bytes()).hexdigest()})
    return out


def write_run_json(scen: Scenario, root: Path) -> None:
    atomic_write_json(root / "run.json", {
        "package_version": package_version(), "git_commit": git_commit(),
        "code_version": code_version(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "scenario": scen.source, "description": scen.description, "axes": scen.row_axes(),
        "variants": scen.extra.get("variants") or [],
        "figures": scen.extra.get("figures"), "introduce": scen.extra.get("introduce"),
        "python": sys.version.split()[0], "fmus": fmu_inventory(scen),
        "cases": [{"name": c.name, "key": c.key, "kinds": c.kinds, "resolved": c.resolved}
                  for c in scen.cases]})


def collect_rows(scen: Scenario, root: Path) -> list[dict]:
    """One row per case in scenario order: the summary of a done case, the failure row of a
    failed one, a placeholder for a case not (completely) run."""
    store = CaseStore(root)
    rows = []
    for c in scen.cases:
        st = store.status(c.name, c.key) or {}
        ident = {"key": c.key, "name": c.name, "graph": c.graph, "level": c.level,
                 "mu": c.mu, "sense": c.sense, **c.axes}
        if st.get("status") in ("done", "failed"):
            rows.append({**ident, **st["summary"]})
        else:
            rows.append({**ident, "status": st.get("status", "missing")})
    return rows


def write_summaries(scen: Scenario, root: Path, rows: list[dict]) -> None:
    import csv

    from orchestrator.results import SUMMARY_COLUMNS

    cols = (["name", "key", "status"] + list(scen.row_axes()) + SUMMARY_COLUMNS
            + ["trim_beta0_deg", "trim_beta1c_deg", "trim_beta1s_deg",
               "component", "t_fail", "quantity", "error"])
    with atomic_path(root / "summary.csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()
                        if k in cols})
    atomic_write_json(root / "summary.json", rows)


def dry_run_lines(scen: Scenario, root: Path, trims: Path | None = None) -> list[str]:
    store = CaseStore(root)
    trim_store = TrimStore.of_sweep(root, trims)
    lines = []
    groups = trim_groups(scen.cases)
    gid = {c.key: i for i, g in enumerate(groups) for c in g}
    for c in scen.cases:
        st = (store.status(c.name, c.key) or {}).get("status", "to run")
        if st == "failed":
            st = "failed (will run again)"
        elif st == "incomplete":
            st = "incomplete (will run again)"
        lines.append(f"  {c.name:<44} key {c.key}  trim group {gid[c.key] + 1:<3} {st}")
    n_done = sum(store.is_done(c.name, c.key) for c in scen.cases)
    n_stored = sum(trim_store.path(g[0].trim_key).exists() for g in groups)
    lines.append(f"{len(scen.cases)} cases in {len(groups)} trim groups: {n_done} done, "
                 f"{len(scen.cases) - n_done} to run; output {root}; {n_stored} of the "
                 f"{len(groups)} trims stored in {trim_store.folder}")
    return lines


class _SignalStop:
    """While active, SIGINT/SIGTERM request a stop after the current step instead of raising."""

    def __enter__(self):
        self.old = {s: signal.getsignal(s) for s in SIGNAL_EXIT}
        for s in SIGNAL_EXIT:
            signal.signal(s, self._handler)
        _STOP["signal"] = None
        return self

    def _handler(self, signum, frame):
        if _STOP["signal"] is not None:   # a second Ctrl-C: stop now
            raise KeyboardInterrupt
        _STOP["signal"] = signum
        print(f"\nencounter sweep: {signal.Signals(signum).name} received, stopping after "
              f"the current step", file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        for s, h in self.old.items():
            signal.signal(s, h)
        return False


def _progress_text(store: CaseStore, scen: Scenario) -> str:
    parts = []
    for c in scen.cases:
        p = read_json(store.progress_file(c.key))
        if p:
            parts.append(f"{c.name}: {p['revs']:.0f} rev (of at most {p['total_revs']:.0f})")
    return "; ".join(parts)


def run_sweep(scen: Scenario, root: Path, workers: int = 2, scheduler: str | None = None,
              progress: bool = True, echo=print,
              trims: Path | None = None) -> tuple[list[dict], int | None]:
    """Run every case not yet done; returns the rows and the signal that stopped it (or None).
    ``workers = 0`` runs the groups one after another in this process (no Dask). ``trims``: the
    folder of stored trims (store.TrimStore; default ``root / "trims"``), read before a group
    trims and written after."""
    with folder_lock(root):
        return _run_sweep_locked(scen, root, workers, scheduler, progress, echo, trims)


def _run_sweep_locked(scen, root, workers, scheduler, progress, echo, trims):
    store = CaseStore(root)
    store.clean_stale()
    (root / ".stop").unlink(missing_ok=True)
    write_run_json(scen, root)
    todo = [t for t in sweep_tasks(scen.cases)
            if not all(store.is_done(c.name, c.key) for c in t)]
    n_total = len(scen.cases)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_total, desc="cases", unit="case", file=sys.stderr,
                   initial=sum(store.is_done(c.name, c.key) for c in scen.cases))
    stopped = None
    with _SignalStop():
        try:
            if workers == 0:
                for g in todo:
                    for st in run_group(_payload(scen, g, root, trims)):
                        _report(st, echo, bar)
                    if _STOP["signal"] is not None:
                        break
            else:
                _run_dask(scen, todo, root, workers, scheduler, echo, bar, trims)
        finally:
            stopped = _STOP["signal"]
            _STOP["signal"] = None
            (root / ".stop").unlink(missing_ok=True)
            if bar is not None:
                bar.close()
    rows = collect_rows(scen, root)
    write_summaries(scen, root, rows)
    return rows, stopped


def _report(st: dict, echo, bar) -> None:
    s = st.get("status")
    name = st.get("name") or st.get("summary", {}).get("name", "?")
    if s == "done":
        r = st["summary"]
        msg = (f"  {name:<44} dCT/CT*={r['dCT_over_CT']:+.4f} "
               f"settled={'yes' if r['settled'] else 'no'} ({st.get('wall_s', 0):.0f} s)")
    elif s == "failed":
        msg = f"  {name:<44} FAILED: {st['component']} t={st['t_fail']}: {st['error']}"
    else:
        msg = f"  {name:<44} incomplete ({st.get('reason', '')})"
    if st.get("rerun_note"):
        msg += f"; {st['rerun_note']}"
    if bar is not None:
        bar.write(msg, file=sys.stderr)
        if s in ("done", "failed"):
            bar.update(1)
    else:
        echo(msg)


def _start_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded processes (its HTTP server on a free port,
    so that several sweeps can run side by side). The workers ignore SIGINT and
    SIGTERM (the dispositions are inherited), so a Ctrl-C reaches only this process, which then
    asks the running cases to stop after their current step. Dask's own logging is silenced
    below CRITICAL: a case's errors reach the summary as failure rows, and the heartbeats that
    race the shutdown would otherwise print tracebacks that are no error of the sweep."""
    import dask
    from dask.distributed import Client, LocalCluster

    old = {s: signal.signal(s, signal.SIG_IGN) for s in SIGNAL_EXIT}
    try:
        # one serial case per worker (components/common/threads.py): the workers' task threads
        # are serial anyway, ENCOUNTER_THREADS=1 says so for everything else in the process.
        # No statistical profiler in the workers (the nannies pass this configuration on):
        # sampling every thread's stack each 10 ms takes the GIL from a case that holds it
        # through its numba kernels; a level-0 case on the paper grid ran in a median 0.91 of
        # the default's wall time without it (docs/performance.md, session 8)
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.CRITICAL,
                                   env={"ENCOUNTER_THREADS": "1"})
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return cluster, Client(cluster)


def _run_dask(scen, todo, root, workers, scheduler, echo, bar, trims=None) -> None:
    from dask.distributed import Client

    store = CaseStore(root)
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise UsageError(f"--scheduler {scheduler!r}: cannot connect ({exc})") from exc
    else:
        cluster, client = _start_cluster(workers)
    try:
        order = todo   # sweep_tasks' order: by rounds, the longest first within each
        futures = [client.submit(run_group, _payload(scen, g, root, trims), pure=False,
                                 key=f"task-{g[0].key}-{os.getpid()}") for g in order]
        pending = set(futures)
        asked_stop = False
        t_start = time.time()
        waiting = [c for g in order for c in g if not store.is_done(c.name, c.key)]

        def report_committed():
            # cases are reported as they are committed, not when their whole group ends
            for c in list(waiting):
                f = store.folder(c.name, c.key) / "status.json"
                if f.exists() and f.stat().st_mtime >= t_start - 1:
                    st = read_json(f)
                    if st:
                        _report(st, echo, bar)
                        waiting.remove(c)

        while pending:
            time.sleep(0.5)
            report_committed()
            done = {f for f in pending if f.done()}
            pending -= done
            for f in done:
                try:
                    f.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker fails one group only
                    echo(f"  a task failed outside its cases: {type(exc).__name__}: {exc}")
            if _STOP["signal"] is not None and not asked_stop:
                (root / ".stop").write_text("stop\n")
                asked_stop = True
            if bar is not None:
                bar.set_postfix_str(_progress_text(store, scen)[:120], refresh=True)
        report_committed()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# -- CLI -------------------------------------------------------------------------------------------

def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="run every case of a scenario on Dask, resumably",
                              description="Run the cases of a scenario file (a run file with an "
                                          "optional [sweep] table of extra axes) on a Dask "
                                          "cluster; finished cases are skipped on a rerun.")
    p.add_argument("scenario", help="scenario file (TOML), e.g. scenarios/quick.toml")
    p.add_argument("--workers", type=int, default=2,
                   help="LocalCluster worker processes (0: run in this process, no Dask)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    p.add_argument("--out", help="output folder (default results/<scenario name>)")
    p.add_argument("--mode", choices=("fmi", "inprocess"), help="override the scenario's mode")
    p.add_argument("--dry-run", action="store_true", help="list the cases and which are done")
    p.add_argument("--no-report", action="store_true", help="skip figures and REPORT.md")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--trims", metavar="DIR",
                   help="folder of stored trims (default <out>/trims): a group whose trim is "
                        "there starts from it; sweeps given the same folder share the trims "
                        "they have in common (same code, mu, trim system and settings)")
    p.set_defaults(func=cli_sweep)
    q = subparsers.add_parser("plot", help="redraw the figures and REPORT.md of sweep folders",
                              description="Redraw the paper-style figures and REPORT.md from "
                                          "the results saved in DIR (nothing is recomputed); "
                                          "with several folders, one report of their rows "
                                          "together, written to --out.")
    q.add_argument("dir", nargs="+", metavar="DIR",
                   help="sweep output folder (holds run.json and summary.json)")
    q.add_argument("--out", help="folder for the combined report (required with several DIR; "
                                 "not one of them); the folders themselves are not written")
    q.set_defaults(func=cli_plot)


def cli_sweep(args) -> int:
    from orchestrator.console import check_out_dir, say, verbosity
    from orchestrator.results import format_summary_table

    if args.workers < 0:
        raise UsageError(f"--workers {args.workers}: must be >= 0")
    root = Path(args.out or f"results/{Path(args.scenario).stem}")
    if not args.dry_run:
        check_out_dir(root)
    scen = load_scenario(args.scenario, args.mode)
    trims = Path(args.trims) if args.trims else None
    if args.dry_run:
        for line in dry_run_lines(scen, root, trims):
            print(line)
        return 0
    t0 = time.perf_counter()
    say(f"encounter sweep: {scen.description or scen.source}: {len(scen.cases)} cases, "
        f"{'in process' if args.workers == 0 else args.scheduler or f'{args.workers} workers'}"
        f", output {root}")
    rows, stopped = run_sweep(scen, root, args.workers, args.scheduler,
                              progress=not args.no_progress and verbosity() >= 1, echo=say,
                              trims=trims)
    done = [r for r in rows if r.get("status") == "done"]
    if done:
        say(format_summary_table(done))
    for r in rows:
        if r.get("status") == "failed":
            say(f"FAILED {r['name']}: {r.get('component')} t={r.get('t_fail')}: "
                f"{r.get('error')}", level=0)
    if not args.no_report and stopped is None:
        from orchestrator.report import write_report

        write_report(root)
    n_fail = sum(r.get("status") == "failed" for r in rows)
    say(f"wall time {time.perf_counter() - t0:.0f} s; {len(done)} done, {n_fail} failed, "
        f"{len(rows) - len(done) - n_fail} not done; {root}/summary.csv"
        + ("" if args.no_report or stopped else f", {root}/REPORT.md"), level=0)
    if stopped is not None:
        print(f"encounter sweep: stopped by {signal.Signals(stopped).name}; run the same "
              f"command again to resume", file=sys.stderr)
        return SIGNAL_EXIT[stopped]
    return 0


def cli_plot(args) -> int:
    from orchestrator.console import check_out_dir

    for d in map(Path, args.dir):
        if not (d / "summary.json").is_file():
            raise UsageError(f"{str(d)!r}: no summary.json (not a sweep output folder)")
    if args.out is None and len(args.dir) > 1:
        raise UsageError(f"{len(args.dir)} folders {' '.join(args.dir)}: a combined report "
                         f"needs --out OUT")
    if args.out is None:
        from orchestrator.report import write_report

        paths = write_report(Path(args.dir[0]))
    else:
        from orchestrator.report import write_merged_report

        paths = write_merged_report([Path(d) for d in args.dir], check_out_dir(args.out))
    print(f"encounter plot: {', '.join(str(p) for p in paths)}")
    return 0
