"""Export a graph with its FMUs as an SSP 1.0 archive (``.ssp``) that libcosim runs unchanged.

Archive layout: ``SystemStructure.ssd`` at the root, the FMUs under ``resources/``. Quirks of
libcosim's SSP reader (measured, DESIGN.md section 6) that the writer respects:

- the literal prefixes ``ssd:``, ``ssc:``, ``ssv:`` on every element (libcosim matches element
  names as strings, not by namespace);
- a type element (``<ssc:Real/>``) inside every connector;
- the step size as the OSP annotation of the DefaultExperiment
  (``osp:Algorithm/osp:FixedStepAlgorithm baseStepSize``); libcosim keeps time as integer
  nanoseconds, so the step is written rounded to 1 ns (``ssp_step``) and a run that must match
  libcosim to round-off uses that same step.

Each port-block connection becomes one connection per scalar (``name[i] -> name[i]``).
Parameters and the locked trim controls (inputs ``theta0``, ``theta1c``, ``theta1s`` of the
rotor) are written as one parameter set per component (ParameterBindings with inline
ParameterValues). A replay link has no FMU that could replay it, so graphs with replay links
(level 3) are refused.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from orchestrator.graph import Connection, Graph

NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"')


class SspError(ValueError):
    """A graph that cannot be exported."""


def ssp_step(dt: float) -> float:
    """The step libcosim will actually take for ``dt`` (integer nanoseconds)."""
    return round(dt * 1e9) / 1e9


def _scalar_names(port: str, size: int, scalar: bool) -> list[str]:
    return [port] if scalar else [f"{port}[{i + 1}]" for i in range(size)]


def _fmu_ports(fmu: Path) -> dict[str, tuple[str, int, bool]]:
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    ports: dict[str, list] = {}
    for v in md.modelVariables:
        if v.causality in ("input", "output") and v.type == "Real":
            base = v.name.split("[")[0]
            entry = ports.setdefault(base, [v.causality, 0, "[" not in v.name])
            entry[1] += 1
    return {k: (c, n, s) for k, (c, n, s) in ports.items()}


def _param_xml(name: str, value) -> str:
    if isinstance(value, bool):
        typed = f'<ssv:Boolean value="{"true" if value else "false"}"/>'
    elif isinstance(value, int):
        typed = f'<ssv:Integer value="{value}"/>'
    elif isinstance(value, float):
        typed = f'<ssv:Real value="{value!r}"/>'
    else:
        typed = f"<ssv:String value={quoteattr(str(value))}/>"
    return f"            <ssv:Parameter name={quoteattr(name)}>{typed}</ssv:Parameter>"


def export_ssp(graph: Graph, fmus: dict[str, Path], parameters: dict[str, dict],
               initial_inputs: dict[str, dict[str, float]], dt: float, out: Path,
               stop_time: float | None = None) -> Path:
    """Write ``out`` (a .ssp archive). fmus: node -> FMU path; parameters: node -> FMI
    parameter values (non-structural); initial_inputs: node -> {scalar input name: value}."""
    conns: list[Connection] = graph.resolve()
    replayed = [str(c) for c in conns if c.mode == "replay"]
    if replayed:
        raise SspError(f"graph {graph.name!r}: replay link(s) {replayed} cannot be exported: no "
                       f"FMU replays the trim record in a plain SSP system (export level 0-2 "
                       f"graphs, or run level 3 with `encounter run`)")
    ports = {n: _fmu_ports(Path(fmus[n])) for n in graph.nodes}
    used: dict[str, dict[str, str]] = {n: {} for n in graph.nodes}  # node -> port -> kind
    scalar_conns: list[tuple[str, str, str, str]] = []
    for c in conns:
        for node, port, kind in ((c.src, c.src_port, "output"), (c.dst, c.dst_port, "input")):
            if port not in ports[node] or ports[node][port][0] != kind:
                raise SspError(f"graph {graph.name!r}: {c}: {node}.{port} is not an {kind} of "
                               f"{Path(fmus[node]).name}")
        cs, ns, ss = ports[c.src][c.src_port]
        cd, nd, sd = ports[c.dst][c.dst_port]
        if ns != nd:
            raise SspError(f"graph {graph.name!r}: {c} joins {ns} and {nd} scalars")
        used[c.src][c.src_port] = "output"
        used[c.dst][c.dst_port] = "input"
        for a, b in zip(_scalar_names(c.src_port, ns, ss), _scalar_names(c.dst_port, nd, sd)):
            scalar_conns.append((c.src, a, c.dst, b))

    step = ssp_step(dt)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription {NS} name={quoteattr(graph.name)} version="1.0">',
             f'  <ssd:System name={quoteattr(graph.name)} '
             f'description={quoteattr(graph.description)}>',
             "    <ssd:Elements>"]
    for n in graph.nodes:
        src = f"resources/{Path(fmus[n]).name}"
        lines.append(f'      <ssd:Component name={quoteattr(n)} source={quoteattr(src)}>')
        lines.append("        <ssd:Connectors>")
        for port, kind in used[n].items():
            _, size, scalar = ports[n][port]
            for s in _scalar_names(port, size, scalar):
                lines.append(f'          <ssd:Connector name={quoteattr(s)} kind="{kind}">'
                             f"<ssc:Real/></ssd:Connector>")
        lines.append("        </ssd:Connectors>")
        values = dict(parameters.get(n, {}))
        values.update({k: float(v) for k, v in initial_inputs.get(n, {}).items()})
        if values:
            lines += ["        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
                      "          <ssd:ParameterValues>",
                      '          <ssv:ParameterSet version="1.0" name="initialValues">',
                      "          <ssv:Parameters>"]
            lines += [_param_xml(k, v) for k, v in values.items()]
            lines += ["          </ssv:Parameters>", "          </ssv:ParameterSet>",
                      "          </ssd:ParameterValues>", "          </ssd:ParameterBinding>",
                      "        </ssd:ParameterBindings>"]
        lines.append("      </ssd:Component>")
    lines.append("    </ssd:Elements>")
    lines.append("    <ssd:Connections>")
    for a, pa, b, pb in scalar_conns:
        lines.append(f'      <ssd:Connection startElement={quoteattr(a)} '
                     f'startConnector={quoteattr(pa)} endElement={quoteattr(b)} '
                     f'endConnector={quoteattr(pb)}/>')
    lines.append("    </ssd:Connections>")
    lines.append("  </ssd:System>")
    stop = f' stopTime="{stop_time!r}"' if stop_time is not None else ""
    lines += [f'  <ssd:DefaultExperiment startTime="0.0"{stop}>',
              "    <ssd:Annotations>",
              '      <ssc:Annotation type="com.opensimulationplatform">',
              f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step!r}"/>'
              "</osp:Algorithm>",
              "      </ssc:Annotation>",
              "    </ssd:Annotations>",
              "  </ssd:DefaultExperiment>",
              "</ssd:SystemStructureDescription>"]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", "\n".join(lines) + "\n")
        for p in {str(Path(f)) for f in fmus.values()}:
            z.write(p, arcname=f"resources/{Path(p).name}")
    return out


def run_libcosim(ssp: Path, n_steps: int, record: dict[str, list[str]]):
    """Run an exported system with libcosimpy for n_steps and return ({(node, var): array of
    the n_steps samples observed after each step}, execution)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(ssp))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    infos = {s.name.decode() if isinstance(s.name, bytes) else s.name: s.index
             for s in ex.slave_infos()}
    refs = {}
    for node, names in record.items():
        idx = infos[node]
        var = {(v.name.decode() if isinstance(v.name, bytes) else v.name): v.reference
               for v in ex.slave_variables(idx)}
        refs[node] = (idx, names, [var[n] for n in names])
    out = {(n, v): np.zeros(n_steps) for n, names in record.items() for v in names}

    def sample(i):
        for node, (idx, names, vr) in refs.items():
            vals = obs.last_real_values(idx, vr)
            for name, val in zip(names, vals):
                out[(node, name)][i] = val

    for i in range(n_steps):
        ex.step(1)
        sample(i)
    return out, ex


# -- CLI -----------------------------------------------------------------------------------------

def case_ssp_inputs(case, controls) -> tuple[dict, dict, dict]:
    """(fmus, parameters, initial inputs) of a run case for export: the FMUs matching its
    structural configuration, the non-structural values that differ from the defaults, and
    the locked controls as the rotor's initial inputs."""
    import dataclasses

    from components.common.component import config_fields
    from orchestrator.runfile import fmu_for

    fmus, params = {}, {}
    for n, node in case.graph.nodes.items():
        cls = case.classes[node.kind]
        fields_ = config_fields(cls.Config)
        p = case.params[n]
        fmus[n] = fmu_for(case.cfg, node.kind, p)
        params[n] = {k: v for k, v in p.items()
                     if not fields_[k].metadata.get("structural")
                     and (fields_[k].default is dataclasses.MISSING or v != fields_[k].default)}
    inputs = {case.rotor: dict(zip(("theta0", "theta1c", "theta1s"), map(float, controls)))}
    return fmus, params, inputs


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export-ssp", help="write a graph with its FMUs as an SSP 1.0 archive (libcosim)",
        description="Export a coupling graph (bundled name such as level2, or a graph file) "
                    "with FMUs built for a run file's configuration as GRAPH.ssp, runnable by "
                    "libcosim (libcosimpy CosimExecution.from_ssp_file). Controls are locked "
                    "at the given values (degrees) or at the blade-element estimate.")
    p.add_argument("graph", help="graph file or bundled graph name (level0, level1, level2)")
    p.add_argument("--out", default="results/ssp", help="output directory")
    p.add_argument("--config", default=str(Path(__file__).resolve().parent.parent / "scenarios"
                                           / "default.toml"),
                   help="run file giving the component configuration (default "
                        "scenarios/default.toml)")
    p.add_argument("--mu", type=float, help="advance ratio (default: the run file's first)")
    p.add_argument("--sense", choices=("positive", "negative"), help="vortex sense")
    p.add_argument("--controls", type=float, nargs=3, metavar=("THETA0", "THETA1C", "THETA1S"),
                   help="locked controls in degrees")
    p.add_argument("--revs", type=float, default=1.0,
                   help="stopTime of the DefaultExperiment, in revolutions")
    p.set_defaults(func=cli_export)


def cli_export(args) -> int:
    from orchestrator.errors import UsageError
    from orchestrator.graph import GraphError, load_graph
    from orchestrator.protocol import Case
    from orchestrator.runfile import RunConfigError, load_run_config

    try:
        cfg = load_run_config(args.config)
        graph = load_graph(args.graph)
    except (RunConfigError, GraphError) as exc:
        raise UsageError(str(exc)) from exc
    from orchestrator.console import check_out_dir, say

    check_out_dir(args.out)
    if args.mu is not None and not 0.0 <= args.mu <= 0.5:
        raise UsageError(f"--mu {args.mu}: must lie in [0, 0.5]")
    mu = cfg.mu[0] if args.mu is None else args.mu
    sense = args.sense or cfg.senses[0]
    if graph.replay_connections():
        raise UsageError(f"graph {graph.name!r} has replay links, which a plain SSP system "
                         f"cannot replay; export a level 0-2 graph")
    case = Case(cfg, graph, mu, sense)
    controls = np.radians(args.controls) if args.controls else case.initial_controls()
    fmus, params, inputs = case_ssp_inputs(case, controls)
    out = Path(args.out) / f"{graph.name}.ssp"
    export_ssp(graph, fmus, params, inputs, case.dt, out, stop_time=args.revs * 2 * np.pi)
    say(f"wrote {out} (step {ssp_step(case.dt)!r}, {len(graph.nodes)} FMUs; run with "
        f"libcosimpy CosimExecution.from_ssp_file)", level=0)
    return 0
