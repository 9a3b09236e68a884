"""Connection graphs as data (DESIGN.md section 3).

A graph file (TOML) names component instances (nodes) and the velocity links between them
(edges); the orchestrator resolves it into port-block connections. Format::

    name = "level2"
    description = "Eq. 18: ..."

    [nodes.A]
    kind = "Rotor"                # Rotor | Wake | Vortex
    [nodes.W]
    kind = "Wake"
    [nodes.V]
    kind = "Vortex"
    [nodes.V.parameters]          # optional, passed to the component's configuration
    rc = 0.4484

    [[edges]]                     # provider -> consumer
    from = "W"
    to = "A"
    type = "velocity"             # velocity (default) | source
    mode = "live"                 # live (default) | replay

    [[connections]]               # optional explicit port links, "node.port"
    from = "A.psi"
    to = "X.some_input"

Implied port mapping of an edge (docs/architecture.md, port tables):

=================  ============================================================
W -> A velocity    W.v_probe -> A.v_wake,   A.probe_x -> W.probe_x
V -> A velocity    V.v_probe -> A.v_vortex, A.probe_x -> V.probe_x
V -> W velocity    V.v_lattice -> W.v_ext   (a nonzero v_ext convects omega_W)
W -> V velocity    W.v_lattice -> V.v_ext
A -> W source      A.ll_x0, A.ll_x1, A.ll_gamma -> W (same names)
W -> W, V -> V     self-induction, realised as component parameters (no data round trip):
                   a Vortex with an incoming velocity edge is free (free = true, Eq. 15
                   solved), one without is not (v(omega_V) is Eq. 21 for all time); a Wake
                   always convects itself.
=================  ============================================================

A replay edge replays, periodically in azimuth, what the provider delivered over the last
trim revolution (the wake "frozen at trim" of level 3); only W -> A velocity can be a replay,
because the trim runs the rotor and its
wake without the vortex (DESIGN.md section 2), so nothing else has a trim record.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

KINDS = ("Rotor", "Wake", "Vortex")

#: port names of each kind (docs/architecture.md); sizes depend on the configuration
KIND_PORTS: dict[str, dict[str, tuple[str, ...]]] = {
    "Rotor": {
        "input": ("theta0", "theta1c", "theta1s", "v_wake", "v_vortex"),
        "output": ("probe_x", "ll_x0", "ll_x1", "ll_gamma", "CT", "CQ", "hub_force",
                   "hub_moment", "beta", "zeta", "theta", "beta0", "beta1c", "beta1s", "psi"),
    },
    "Wake": {
        "input": ("ll_x0", "ll_x1", "ll_gamma", "probe_x", "v_ext"),
        "output": ("v_probe", "v_lattice"),
    },
    "Vortex": {
        "input": ("probe_x", "v_ext"),
        "output": ("v_probe", "v_lattice", "core_x", "core_y", "core_z"),
    },
}

#: rotor inputs the master drives itself (trim controls), never from a connection
CONTROL_PORTS = ("theta0", "theta1c", "theta1s")

EDGE_TYPES = ("velocity", "source")
EDGE_MODES = ("live", "replay")

#: (provider kind, consumer kind) -> (list of (src port on provider, dst port on consumer),
#: list of (src port on consumer, dst port on provider)) for velocity edges
VELOCITY_MAP: dict[tuple[str, str], tuple[list[tuple[str, str]], list[tuple[str, str]]]] = {
    ("Wake", "Rotor"): ([("v_probe", "v_wake")], [("probe_x", "probe_x")]),
    ("Vortex", "Rotor"): ([("v_probe", "v_vortex")], [("probe_x", "probe_x")]),
    ("Vortex", "Wake"): ([("v_lattice", "v_ext")], []),
    ("Wake", "Vortex"): ([("v_lattice", "v_ext")], []),
}
SOURCE_MAP: dict[tuple[str, str], list[tuple[str, str]]] = {
    ("Rotor", "Wake"): [("ll_x0", "ll_x0"), ("ll_x1", "ll_x1"), ("ll_gamma", "ll_gamma")],
}
#: (provider kind, provider port) whose delivery to a rotor the trim records
TRIM_RECORDABLE = {("Wake", "v_probe")}

_GRAPH_KEYS = {"name", "description", "nodes", "edges", "connections"}
_NODE_KEYS = {"kind", "parameters", "description"}
_EDGE_KEYS = {"from", "to", "type", "mode", "description"}
_CONN_KEYS = {"from", "to", "mode", "description"}


class GraphError(ValueError):
    """A graph that cannot be realised; the message names the graph, the item and the value."""


@dataclass(frozen=True)
class Node:
    name: str
    kind: str
    parameters: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Edge:
    src: str
    dst: str
    type: str = "velocity"
    mode: str = "live"

    @property
    def is_self(self) -> bool:
        return self.src == self.dst


@dataclass(frozen=True)
class Connection:
    """One port-block link: src_node.src_port (output) -> dst_node.dst_port (input)."""

    src: str
    src_port: str
    dst: str
    dst_port: str
    mode: str = "live"

    def __str__(self) -> str:
        tag = " (replay)" if self.mode == "replay" else ""
        return f"{self.src}.{self.src_port} -> {self.dst}.{self.dst_port}{tag}"


@dataclass(frozen=True)
class ExplicitLink:
    src: str
    src_port: str
    dst: str
    dst_port: str
    mode: str = "live"


@dataclass
class Graph:
    name: str
    nodes: dict[str, Node]
    edges: list[Edge]
    links: list[ExplicitLink] = field(default_factory=list)
    description: str = ""
    source: str = "<memory>"

    # -- queries ------------------------------------------------------------------------------
    def nodes_of(self, kind: str) -> list[Node]:
        return [n for n in self.nodes.values() if n.kind == kind]

    @property
    def rotor(self) -> Node:
        return self.nodes_of("Rotor")[0]

    def sees(self, consumer: str) -> set[tuple[str, str]]:
        """Induced velocities a node receives, as {(provider, mode)} including self-induction
        (Eq. 15/16-19 read per component)."""
        return {(e.src, e.mode) for e in self.edges if e.type == "velocity" and e.dst == consumer}

    def has_edge(self, src: str, dst: str, type: str = "velocity") -> bool:
        return any(e.src == src and e.dst == dst and e.type == type for e in self.edges)

    # -- resolution ---------------------------------------------------------------------------
    def node_parameters(self) -> dict[str, dict]:
        """Per-node configuration overrides: the user's parameters plus V's ``free``, which
        realises its incoming velocity edges (W needs none: a nonzero v_ext convects it)."""
        out: dict[str, dict] = {}
        for n in self.nodes.values():
            p = dict(n.parameters)
            incoming = [e for e in self.edges if e.type == "velocity" and e.dst == n.name]
            if n.kind == "Vortex":
                p["free"] = bool(incoming)
            out[n.name] = p
        return out

    def resolve(self) -> list[Connection]:
        """Port-block connections implied by the edges and explicit links (validated)."""
        conns: list[Connection] = []
        for e in self.edges:
            if e.is_self:
                continue
            ks, kd = self.nodes[e.src].kind, self.nodes[e.dst].kind
            if e.type == "source":
                for sp, dp in SOURCE_MAP[(ks, kd)]:
                    conns.append(Connection(e.src, sp, e.dst, dp, e.mode))
            else:
                fwd, back = VELOCITY_MAP[(ks, kd)]
                for sp, dp in fwd:
                    conns.append(Connection(e.src, sp, e.dst, dp, e.mode))
                for sp, dp in back:
                    # probe positions always travel live: they are the consumer's own geometry
                    conns.append(Connection(e.dst, sp, e.src, dp, "live"))
        for link in self.links:
            conns.append(Connection(link.src, link.src_port, link.dst, link.dst_port, link.mode))
        # the same probe link can be implied twice (e.g. A -> W probe from W -> A velocity, once)
        unique: list[Connection] = []
        for c in conns:
            if c not in unique:
                unique.append(c)
        self._check_single_source(unique)
        return unique

    def _check_single_source(self, conns: list[Connection]) -> None:
        seen: dict[tuple[str, str], Connection] = {}
        for c in conns:
            key = (c.dst, c.dst_port)
            if key in seen:
                raise GraphError(f"graph {self.name!r}: input {c.dst}.{c.dst_port} has two "
                                 f"sources: {seen[key]} and {c}")
            seen[key] = c

    def trim_graph(self) -> Graph:
        """The vortex-free system that is trimmed (DESIGN.md section 2): the graph without its
        Vortex nodes, replay edges made live (the trim produces what they later replay)."""
        keep = {n for n, node in self.nodes.items() if node.kind != "Vortex"}
        edges = [Edge(e.src, e.dst, e.type, "live") for e in self.edges
                 if e.src in keep and e.dst in keep]
        links = [ExplicitLink(x.src, x.src_port, x.dst, x.dst_port, "live") for x in self.links
                 if x.src in keep and x.dst in keep]
        return Graph(f"{self.name}:trim", {n: self.nodes[n] for n in keep}, edges, links,
                     self.description, self.source)

    def replay_connections(self) -> list[Connection]:
        return [c for c in self.resolve() if c.mode == "replay"]

    def summary_lines(self) -> list[str]:
        lines = [f"graph {self.name}: {self.description}".rstrip(": ")]
        for n in self.nodes.values():
            lines.append(f"  node {n.name}: {n.kind} {self.node_parameters()[n.name]}")
        for c in self.resolve():
            lines.append(f"  {c}")
        return lines


# -- parsing and validation ------------------------------------------------------------------

def _unknown(where: str, got: dict, allowed: set) -> None:
    extra = sorted(set(got) - allowed)
    if extra:
        raise GraphError(f"{where}: unknown key(s) {extra}; allowed: {sorted(allowed)}")


def _split_port(where: str, ref) -> tuple[str, str]:
    if not isinstance(ref, str) or ref.count(".") != 1:
        raise GraphError(f"{where}: expected 'node.port', got {ref!r}")
    a, b = ref.split(".")
    return a, b


def graph_from_dict(data: dict, source: str = "<memory>", port_names=None) -> Graph:
    """Parse and validate a graph given as a dict (the TOML document).

    port_names: optional callable kind -> {"input": names, "output": names} to check explicit
    links against the real components' declarations; defaults to KIND_PORTS.
    """
    ports_of = port_names or (lambda kind: KIND_PORTS[kind])
    name = data.get("name", Path(source).stem)
    where = f"graph {name!r} ({source})"
    if not isinstance(data, dict):
        raise GraphError(f"{where}: expected a table")
    _unknown(where, data, _GRAPH_KEYS)
    raw_nodes = data.get("nodes")
    if not isinstance(raw_nodes, dict) or not raw_nodes:
        raise GraphError(f"{where}: needs a [nodes] table with at least one node")
    nodes: dict[str, Node] = {}
    for nname, nd in raw_nodes.items():
        w = f"{where}: node {nname!r}"
        if not isinstance(nd, dict):
            raise GraphError(f"{w}: expected a table, got {nd!r}")
        _unknown(w, nd, _NODE_KEYS)
        kind = nd.get("kind")
        if kind not in KINDS:
            raise GraphError(f"{w}: unknown component kind {kind!r}; known: {list(KINDS)}")
        params = nd.get("parameters", {})
        if not isinstance(params, dict):
            raise GraphError(f"{w}: parameters must be a table, got {params!r}")
        for reserved in ("free",):
            if reserved in params:
                raise GraphError(f"{w}: parameter {reserved!r} is decided by the edges "
                                 f"(add or remove the velocity edge into {nname!r} instead)")
        nodes[nname] = Node(nname, kind, dict(params))
    rotors = [n for n in nodes.values() if n.kind == "Rotor"]
    if len(rotors) != 1:
        raise GraphError(f"{where}: needs exactly one Rotor node, got {len(rotors)}")

    edges: list[Edge] = []
    for i, ed in enumerate(data.get("edges", [])):
        w = f"{where}: edge {i + 1}"
        if not isinstance(ed, dict):
            raise GraphError(f"{w}: expected a table, got {ed!r}")
        _unknown(w, ed, _EDGE_KEYS)
        src, dst = ed.get("from"), ed.get("to")
        for end, val in (("from", src), ("to", dst)):
            if val not in nodes:
                raise GraphError(f"{w}: {end} = {val!r} is not a node; nodes: {list(nodes)}")
        etype = ed.get("type", "velocity")
        mode = ed.get("mode", "live")
        if etype not in EDGE_TYPES:
            raise GraphError(f"{w}: type = {etype!r} is not one of {list(EDGE_TYPES)}")
        if mode not in EDGE_MODES:
            raise GraphError(f"{w}: mode = {mode!r} is not one of {list(EDGE_MODES)}")
        ks, kd = nodes[src].kind, nodes[dst].kind
        w = f"{w} ({src} -> {dst}, {etype})"
        if src == dst:
            if etype != "velocity" or ks == "Rotor":
                raise GraphError(f"{w}: only Wake and Vortex nodes have self-induction")
            if mode == "replay":
                raise GraphError(f"{w}: a self-induction edge cannot be a replay")
        elif etype == "source":
            if (ks, kd) not in SOURCE_MAP:
                raise GraphError(f"{w}: a {ks} provides no vorticity source to a {kd}; "
                                 f"only Rotor -> Wake")
        else:
            if (ks, kd) not in VELOCITY_MAP:
                raise GraphError(f"{w}: no velocity port block from a {ks} to a {kd} "
                                 f"(possible: {[f'{a}->{b}' for a, b in VELOCITY_MAP]})")
        edge = Edge(src, dst, etype, mode)
        if edge in edges:
            raise GraphError(f"{w}: duplicate edge")
        edges.append(edge)

    links: list[ExplicitLink] = []
    for i, cd in enumerate(data.get("connections", [])):
        w = f"{where}: connection {i + 1}"
        if not isinstance(cd, dict):
            raise GraphError(f"{w}: expected a table, got {cd!r}")
        _unknown(w, cd, _CONN_KEYS)
        (sn, sp), (dn, dp) = _split_port(w, cd.get("from")), _split_port(w, cd.get("to"))
        for nn in (sn, dn):
            if nn not in nodes:
                raise GraphError(f"{w}: {nn!r} is not a node; nodes: {list(nodes)}")
        if sp not in ports_of(nodes[sn].kind)["output"]:
            raise GraphError(f"{w}: {sn}.{sp} is not an output of a {nodes[sn].kind}; outputs: "
                             f"{list(ports_of(nodes[sn].kind)['output'])}")
        if dp not in ports_of(nodes[dn].kind)["input"]:
            raise GraphError(f"{w}: {dn}.{dp} is not an input of a {nodes[dn].kind}; inputs: "
                             f"{list(ports_of(nodes[dn].kind)['input'])}")
        if nodes[dn].kind == "Rotor" and dp in CONTROL_PORTS:
            raise GraphError(f"{w}: {dn}.{dp} is a trim control, driven by the master")
        mode = cd.get("mode", "live")
        if mode not in EDGE_MODES:
            raise GraphError(f"{w}: mode = {mode!r} is not one of {list(EDGE_MODES)}")
        links.append(ExplicitLink(sn, sp, dn, dp, mode))

    g = Graph(name, nodes, edges, links, data.get("description", ""), source)
    _check_realisable(g, where)
    return g


def _check_realisable(g: Graph, where: str) -> None:
    conns = g.resolve()  # raises on two sources for one input
    for n in g.nodes.values():
        if n.kind == "Wake":
            if not g.has_edge(n.name, n.name):
                raise GraphError(f"{where}: Wake {n.name!r} has no self-induction edge "
                                 f"{n.name} -> {n.name}; the wake solver always convects its "
                                 f"own vorticity (add the edge)")
            if not any(e.type == "source" and e.dst == n.name for e in g.edges):
                raise GraphError(f"{where}: Wake {n.name!r} has no source edge from the rotor")
        if n.kind == "Vortex":
            incoming = {e.src for e in g.edges if e.type == "velocity" and e.dst == n.name}
            if incoming and n.name not in incoming:
                raise GraphError(f"{where}: Vortex {n.name!r} is convected by {sorted(incoming)} "
                                 f"but not by itself; the vortex component cannot drop its "
                                 f"self-induction while moving (add {n.name} -> {n.name})")
    trim = g.trim_graph()
    trim_conns = trim.resolve()
    for c in conns:
        if c.mode != "replay":
            continue
        sk, dk = g.nodes[c.src].kind, g.nodes[c.dst].kind
        recorded = ((sk, c.src_port) in TRIM_RECORDABLE and dk == "Rotor"
                    and Connection(c.src, c.src_port, c.dst, c.dst_port, "live") in trim_conns)
        if not recorded:
            raise GraphError(f"{where}: replay link {c} has no trim record: the trim runs the "
                             f"rotor with its wake only (no vortex) and records the wake velocity "
                             f"at the blades (Wake.v_probe -> Rotor.v_wake)")


def load_graph(path: str | Path) -> Graph:
    """Read and validate a graph file. A bare name (``level2``) means a bundled graph."""
    p = Path(path)
    if not p.suffix and not p.exists():
        p = BUNDLED_DIR / f"{p.name}.toml"
    if not p.is_file():
        raise GraphError(f"graph file {str(path)!r} not found (bundled graphs: "
                         f"{bundled_graph_names()})")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise GraphError(f"graph file {str(p)!r}: {exc}") from exc
    return graph_from_dict(data, str(p))


BUNDLED_DIR = Path(__file__).with_name("graphs")


def bundled_graph_names() -> list[str]:
    return sorted(p.stem for p in BUNDLED_DIR.glob("*.toml"))


#: paper level -> bundled graph name
LEVEL_GRAPHS = {0: "level0", 1: "level1", 2: "level2", 3: "level3"}
