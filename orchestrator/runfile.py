"""Run files (DESIGN.md section 5): schema, validation, configuration merging, FMU selection.

A run file (TOML) names the graphs (paper levels and/or graph files), the advance ratios, the
vortex senses, the configuration of each component and the times. It is validated completely
before anything runs or is written: an unknown key or an out-of-range value raises
``RunConfigError`` naming it (the command line turns that into exit code 2). See
docs/orchestrator.md and scenarios/default.toml for every key. The protocol that runs the cases
is orchestrator/protocol.py.
"""

from __future__ import annotations

import dataclasses
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from components.common.component import config_fields
from orchestrator.errors import UsageError
from orchestrator.graph import LEVEL_GRAPHS, Graph, GraphError, load_graph
from orchestrator.master import make_component
from orchestrator.trim import TrimTargets

SENSES = ("positive", "negative")
MODES = ("fmi", "inprocess")
KIND_TABLE = {"Rotor": "rotor", "Wake": "wake", "Vortex": "vortex"}
#: fields the orchestrator sets itself (per case or from the graph edges)
DERIVED_FIELDS = ("mu", "sense", "free", "n_probes")


class RunConfigError(UsageError):
    """A run file that cannot be run; the message names the key and the value (a UsageError:
    the command line reports it as one line and exits with code 2)."""


# -- components ------------------------------------------------------------------------------

def component_set(which: str):
    """The module behind ``components = which``: "real" is the project's components
    (components.rotor, .wake, .vortex; FMUs by fmus.build); any other value names an importable
    module with ``COMPONENTS`` ({"Rotor": cls, "Wake": cls, "Vortex": cls}) and
    ``fmu_for(kind, structural, fmu_dir) -> Path`` (e.g. the tests' toys, support.toys)."""
    if which == "real":
        return None
    import importlib

    try:
        module = importlib.import_module(which)
    except ImportError as exc:
        raise RunConfigError(f"components = {which!r}: not 'real' and not an importable "
                             f"module ({exc})") from exc
    if not isinstance(getattr(module, "COMPONENTS", None), dict) or not callable(
            getattr(module, "fmu_for", None)):
        raise RunConfigError(f"components = {which!r}: the module has no COMPONENTS dict and "
                             f"fmu_for function")
    return module


def component_classes(which: str) -> dict[str, type]:
    module = component_set(which)
    if module is not None:
        return dict(module.COMPONENTS)
    try:
        from components.rotor import RotorComponent
        from components.vortex import VortexComponent
        from components.wake import WakeComponent
    except ImportError as exc:
        raise RunConfigError(f"components = 'real': the physics libraries are not available "
                             f"({exc})") from exc
    return {"Rotor": RotorComponent, "Wake": WakeComponent, "Vortex": VortexComponent}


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
    trim_max_revs: int = 8
    trim_max_iter: int = 6
    settle_revs: int = 4
    window_revs: int = 4
    #: 0: the window starts after settle_revs; else the settle goes on a revolution at a time
    #: while the window fails the stationarity test (orchestrator/results.py), up to this many
    #: revolutions (``Case.measure``)
    settle_max_revs: int = 0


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
    rotor_trim: str = "auto"

    def level_of(self, g: Graph):
        for lv, name in LEVEL_GRAPHS.items():
            if g.name == name:
                return lv
        return ""


_TOP_KEYS = {"description", "components", "mode", "fmu_dir", "cases", "time", "trim", "build",
             "rotor", "wake", "vortex", "output"}
_CASE_KEYS = {"levels", "graphs", "mu", "senses"}
_TRIM_KEYS = {"CT", "tol_CT", "tol_beta_deg", "rotor_trim", "cyclic", "theta1c_deg",
              "theta1s_deg"}
#: how the rotor alone is trimmed in the recorded inflow (orchestrator/trim.py): "library" in
#: process with components.rotor.trim (the fast path), "master" through the master's calls on
#: the run's rotor node (an FMU in FMI mode: any rotor FMU with A's ports), "auto": "library"
#: in process with the library's rotor, "master" otherwise
ROTOR_TRIMS = ("auto", "library", "master")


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


#: a grid component's table may give ``box = {x = [x0, x1], y = [y0, y1], z = [z0, z1]}`` (R)
#: instead of these fields; they follow from the box and the table's grid_h, so a sweep over
#: grid_h refines the grid in a fixed physical box
BOX_FIELDS = ("grid_x0", "grid_y0", "grid_z0", "grid_nx", "grid_ny", "grid_nz")
#: a box side must be a whole number of cells to this relative tolerance (round-off of h)
BOX_TOL = 1e-6


def expand_box(where: str, table: dict, fields_: dict) -> dict:
    """``table`` with its ``box`` replaced by grid_x0 .. grid_nz for its grid_h (the table's or
    the component default); RunConfigError naming the value when the box is malformed, is given
    together with a field it sets, or is not a whole number of cells."""
    if not isinstance(table, dict) or "box" not in table:
        return table
    t = dict(table)
    box = t.pop("box")
    if not all(f in fields_ for f in (*BOX_FIELDS, "grid_h")):
        raise RunConfigError(f"{where} box: this component has no grid (grid_h, grid_x0 .. "
                             f"grid_nz)")
    both = [k for k in BOX_FIELDS if k in t]
    if both:
        raise RunConfigError(f"{where} box and {both[0]} = {t[both[0]]!r}: the box sets "
                             f"{', '.join(BOX_FIELDS)}; give one or the other")
    if not isinstance(box, dict) or set(box) != {"x", "y", "z"}:
        raise RunConfigError(f"{where} box = {box!r}: expected {{x = [x0, x1], y = [y0, y1], "
                             f"z = [z0, z1]}} in R")
    h = t.get("grid_h", fields_["grid_h"].default)
    h = _float_in(f"{where} grid_h", h, 0.0, 10.0, lo_open=True)
    for ax in "xyz":
        side = box[ax]
        ok = (isinstance(side, list) and len(side) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                      and np.isfinite(v) for v in side) and side[0] < side[1])
        if not ok:
            raise RunConfigError(f"{where} box {ax} = {side!r}: expected [low, high] in R with "
                                 f"low < high")
        cells = (side[1] - side[0]) / h
        n = int(round(cells))
        if n < 1 or abs(cells - n) > BOX_TOL * max(1.0, cells):
            raise RunConfigError(f"{where} box {ax} = {side!r}: {side[1] - side[0]:g} R is "
                                 f"{cells:.6g} cells of grid_h = {h:g}, not a whole number")
        t[f"grid_{ax}0"] = float(side[0])
        t[f"grid_n{ax}"] = n
    return t


def run_config_from_dict(data: dict, source: str = "<memory>",
                         base_dir: Path | None = None) -> RunConfig:
    """Validate a run document completely (raises RunConfigError naming the key)."""
    where = f"run file {source}"
    _check_keys(where, data, _TOP_KEYS)
    comp = data.get("components", "real")
    if not isinstance(comp, str):
        raise RunConfigError(f"{where}: components = {comp!r}: expected 'real' or a module name")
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
        lo = {"steps_per_rev": 8, "spinup_revs": 0, "window_revs": 2,
              "settle_max_revs": 0}.get(k, 1)
        setattr(ts, k, _int_in(f"{where} [time] {k}", v, lo))
    if ts.trim_max_revs < ts.trim_revs:
        raise RunConfigError(f"{where} [time] trim_max_revs = {ts.trim_max_revs}: must be at "
                             f"least trim_revs = {ts.trim_revs}")
    if 0 < ts.settle_max_revs < ts.settle_revs:
        raise RunConfigError(f"{where} [time] settle_max_revs = {ts.settle_max_revs}: must be "
                             f"0 (settle exactly settle_revs) or at least settle_revs = "
                             f"{ts.settle_revs}")

    trim = data.get("trim", {})
    _check_keys(f"{where} [trim]", trim, _TRIM_KEYS)
    targets = TrimTargets(
        CT=_float_in(f"{where} [trim] CT", trim.get("CT", 0.00449), 0.0, 0.05, lo_open=True),
        tol_ct=_float_in(f"{where} [trim] tol_CT", trim.get("tol_CT", 0.002), 0.0, 0.1, True),
        tol_beta=np.radians(_float_in(f"{where} [trim] tol_beta_deg",
                                      trim.get("tol_beta_deg", 0.02), 0.0, 5.0, True)))

    # cyclic: "trim" to zero cyclic flapping, or "fixed" at theta1c_deg, theta1s_deg (the
    # collective alone trims the thrust, the flapping is free: the paper's Fig. 2)
    from components.rotor.trim import CYCLIC_MODES

    cyclic = trim.get("cyclic", "trim")
    if cyclic not in CYCLIC_MODES:
        raise RunConfigError(f"{where} [trim] cyclic = {cyclic!r} is not one of "
                             f"{list(CYCLIC_MODES)}")
    held = [k for k in ("theta1c_deg", "theta1s_deg") if k in trim]
    if held and cyclic != "fixed":
        raise RunConfigError(f"{where} [trim] {held[0]} = {trim[held[0]]!r}: a held cyclic "
                             f"needs cyclic = \"fixed\"")
    targets.cyclic = cyclic
    targets.held = tuple(float(np.radians(_float_in(f"{where} [trim] {k}", trim.get(k, 0.0),
                                                    -20.0, 20.0))) for k in
                         ("theta1c_deg", "theta1s_deg"))

    rotor_trim = trim.get("rotor_trim", "auto")
    if rotor_trim not in ROTOR_TRIMS:
        raise RunConfigError(f"{where} [trim] rotor_trim = {rotor_trim!r} is not one of "
                             f"{list(ROTOR_TRIMS)}")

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
        {n for n, f in config_fields(c.Config).items() if f.metadata.get("structural")}
        for c in classes.values()]))
    tables = {}
    for kind, cls in classes.items():
        tname = KIND_TABLE[kind]
        fields_ = config_fields(cls.Config)
        t = expand_box(f"{where} [{tname}]", data.get(tname, {}), fields_)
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
            f = config_fields(cls.Config).get(k)
            if f is not None and not _type_ok(v, f.default):
                raise RunConfigError(f"{where} [build] {k} = {v!r}: expected "
                                     f"{type(f.default).__name__}")
    cfg = RunConfig(graphs, mus, list(senses), comp, mode, data.get("fmu_dir", "build/fmus"),
                    ts, targets, dict(build), tables, out, data.get("description", ""), source,
                    data, rotor_trim)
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
        rcfg = classes["Rotor"].Config(**node_params(cfg, g, rotor, mus[0], senses[0]))
        # a rotor without internal inflow models (no such field) takes its inflow from v_wake
        model = getattr(rcfg, "inflow_model", "external")
        if fed and model != "external":
            # docs/architecture.md: W holds all trailed and shed vorticity; a rotor inflow model
            # on top would count it twice
            raise RunConfigError(f"{where} [rotor] inflow_model = {model!r}: graph {g.name} "
                                 f"feeds the rotor the wake velocity, so the rotor must use "
                                 f"inflow_model = 'external'")
    n_blades = classes["Rotor"].Config(**node_params(cfg, graphs[0], graphs[0].rotor.name,
                                                     mus[0], senses[0])).n_blades
    if ts.steps_per_rev % n_blades:
        raise RunConfigError(f"{where} [time] steps_per_rev = {ts.steps_per_rev}: must be a "
                             f"multiple of n_blades = {n_blades} (blade-passage filter)")
    return cfg


def read_toml(path: str | Path, what: str = "run file") -> dict:
    """The TOML document at ``path``; RunConfigError (a UsageError) naming the file when it is
    missing or not valid TOML. ``what`` names it in the message ("run file", "scenario")."""
    p = Path(path)
    if not p.is_file():
        raise RunConfigError(f"{what} {str(path)!r} not found")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise RunConfigError(f"{what} {str(p)!r}: {exc}") from exc


def load_run_config(path: str | Path) -> RunConfig:
    p = Path(path)
    data = read_toml(p)
    try:
        return run_config_from_dict(data, str(p), p.parent)
    except GraphError as exc:
        raise RunConfigError(str(exc)) from exc


def node_params(cfg: RunConfig, g: Graph, name: str, mu: float, sense: str) -> dict:
    """Configuration of one node: build (structural, shared) < component table < graph node
    parameters < per-case and edge-derived values. Only fields the component declares."""
    classes = component_classes(cfg.components)
    node = g.nodes[name]
    fields_ = config_fields(classes[node.kind].Config)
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
        rotor = config_fields(classes["Rotor"].Config)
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
    return {n: params.get(n, f.default) for n, f in config_fields(cls.Config).items()
            if f.metadata.get("structural")}


# -- FMUs ----------------------------------------------------------------------------------------

def fmu_for(cfg: RunConfig, kind: str, params: dict) -> Path:
    """Build or reuse the FMU of ``kind`` matching the structural part of ``params``."""
    classes = component_classes(cfg.components)
    cls = classes[kind]
    struct = _structural(cls, params)
    module = component_set(cfg.components)
    if module is not None:
        try:
            return Path(module.fmu_for(kind, struct, cfg.fmu_dir))
        except ValueError as exc:
            raise RunConfigError(str(exc)) from exc
    from fmus.build import build_fmu, find_fmu, fmu_path
    from orchestrator.console import say

    # fmus.build caches by structural configuration and source hash
    if find_fmu(kind, struct, cfg.fmu_dir) is not None:
        return fmu_path(kind, struct, cfg.fmu_dir)
    say(f"building the {kind} FMU ({struct}) into {fmu_path(kind, struct, cfg.fmu_dir)}")
    t0 = time.perf_counter()
    path = Path(build_fmu(kind, struct, cfg.fmu_dir))
    say(f"built {path} in {time.perf_counter() - t0:.0f} s")
    return path
