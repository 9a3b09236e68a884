"""Connection graphs: the bundled levels realise exactly Eqs. 16-19 (DESIGN.md section 3), and
unrealisable graphs are refused with a message naming the problem."""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrator.graph import Connection, GraphError, graph_from_dict, load_graph

ROOT = Path(__file__).resolve().parents[2]

# Which induced velocities each component sees, per level, read off Eqs. 16-19 of the paper
# (v_A, v_W, v_V; the free stream -mu is added by every consumer itself) with DESIGN.md
# section 3's reading of level 3 (wake at the blades frozen at its trimmed distribution).
# Entries are (provider, mode); self-induction appears as the component itself.
SEES = {
    0: {"A": {("W", "live"), ("V", "live")},          # Eq. 16
        "W": {("W", "live"), ("V", "live")},
        "V": {("W", "live"), ("V", "live")}},
    1: {"A": {("W", "live"), ("V", "live")},          # Eq. 17: v_V = -mu
        "W": {("W", "live"), ("V", "live")},
        "V": set()},
    2: {"A": {("W", "live"), ("V", "live")},          # Eq. 18: v_W = -mu + v(omega_W)
        "W": {("W", "live")},
        "V": set()},
    3: {"A": {("W", "replay"), ("V", "live")},        # Eq. 19 (DESIGN.md reading)
        "W": {("W", "live")},
        "V": set()},
}
SOURCE = {Connection("A", p, "W", p) for p in ("ll_x0", "ll_x1", "ll_gamma")}


def expected_connections(level: int) -> set[Connection]:
    """Port blocks implied by the SEES table (docs/architecture.md, Coupling levels)."""
    s = SEES[level]
    conns = set(SOURCE)
    for prov, mode in s["A"]:
        dst = "v_wake" if prov == "W" else "v_vortex"
        conns.add(Connection(prov, "v_probe", "A", dst, mode))
        conns.add(Connection("A", "probe_x", prov, "probe_x"))
    if ("V", "live") in s["W"]:
        conns.add(Connection("V", "v_lattice", "W", "v_ext"))
    if ("W", "live") in s["V"]:
        conns.add(Connection("W", "v_lattice", "V", "v_ext"))
    return conns


@pytest.mark.parametrize("level", [0, 1, 2, 3])
def test_level_graph_realises_paper_equation(level):
    g = load_graph(f"level{level}")
    for node in ("A", "W", "V"):
        assert g.sees(node) == SEES[level][node], (level, node)
    assert set(g.resolve()) == expected_connections(level)
    params = g.node_parameters()
    # V frozen (Eq. 21 for all time) exactly when v_V = -mu (levels 1-3)
    assert params["V"]["free"] is (level == 0)
    # W convected by v(omega_V) only at levels 0 and 1: through the V -> W connection alone,
    # with no parameter, so that all four levels share one trim (docs/sweep.md)
    assert params["W"] == {}
    assert any(c.dst == "W" and c.dst_port == "v_ext" for c in g.resolve()) is (level < 2)


def test_level3_literal_has_no_wake_at_the_blades():
    g = load_graph("level3_literal")
    # Eq. 19 read literally: v_A = -mu + v(omega_V)
    assert g.sees("A") == {("V", "live")}
    assert not any(c.dst == "A" and c.dst_port == "v_wake" for c in g.resolve())
    # so its trim (the same rotor inflow without the vortex) has no wake inflow either
    assert not any(c.dst == "A" for c in g.trim_graph().resolve())


def test_trim_graph_drops_the_vortex_and_unfreezes():
    t = load_graph("level3").trim_graph()
    assert set(t.nodes) == {"A", "W"}
    assert Connection("W", "v_probe", "A", "v_wake", "live") in t.resolve()


def test_user_graph_vortex_free_wake_blind():
    g = load_graph(ROOT / "scenarios" / "graphs" / "vortex_free_wake_blind.toml")
    assert g.sees("V") == {("W", "live"), ("V", "live")}   # the vortex moves ...
    assert g.sees("W") == {("W", "live")}                  # ... but the wake does not feel it
    p = g.node_parameters()
    assert p["V"]["free"] is True and p["W"] == {}
    assert not any(c.dst == "W" and c.dst_port == "v_ext" for c in g.resolve())


def base_doc():
    return {"name": "t", "nodes": {"A": {"kind": "Rotor"}, "W": {"kind": "Wake"},
                                   "V": {"kind": "Vortex"}},
            "edges": [{"from": "A", "to": "W", "type": "source"}, {"from": "W", "to": "W"},
                      {"from": "W", "to": "A"}, {"from": "V", "to": "A"}]}


def test_base_doc_is_valid():
    assert len(graph_from_dict(base_doc()).resolve()) == 7


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.setdefault("connections", []).append({"from": "V.v_probe",
                                                        "to": "A.v_nonexistent"}),
     "A.v_nonexistent is not an input"),
    (lambda d: d.setdefault("connections", []).append({"from": "V.no_such", "to": "W.v_ext"}),
     "V.no_such is not an output"),
    (lambda d: (d["nodes"].__setitem__("V2", {"kind": "Vortex"}),
                d["edges"].append({"from": "V2", "to": "A"})),
     "A.v_vortex has two sources"),
    (lambda d: d["edges"].__setitem__(3, {"from": "V", "to": "A", "mode": "replay"}),
     "no trim record"),
    (lambda d: d["nodes"].__setitem__("F", {"kind": "Fuselage"}), "unknown component kind"),
    (lambda d: d["edges"][2].__setitem__("strength", 2.0), "unknown key(s) ['strength']"),
    (lambda d: d.__setitem__("colour", "red"), "unknown key(s) ['colour']"),
    (lambda d: d["edges"].append({"from": "W", "to": "V"}), "but not by itself"),
    (lambda d: d["edges"].append({"from": "A", "to": "V"}), "no velocity port block"),
    (lambda d: d["edges"].pop(1), "no self-induction edge"),
    (lambda d: d["nodes"]["V"].__setitem__("parameters", {"free": True}),
     "decided by the edges"),
    (lambda d: d["edges"][2].__setitem__("mode", "sometimes"), "mode = 'sometimes'"),
    (lambda d: d["edges"].append({"from": "X", "to": "A"}), "'X' is not a node"),
])
def test_unrealisable_graphs_refused(mutate, message):
    doc = base_doc()
    mutate(doc)
    with pytest.raises(GraphError) as err:
        graph_from_dict(doc, "test.toml")
    assert message in str(err.value)


def test_missing_graph_file_names_bundled():
    with pytest.raises(GraphError, match="level0"):
        load_graph("no_such_graph")
