"""The bundled scenario files and the studies built from them are valid run files (loading
checks every key, value and graph; nothing is run here)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from orchestrator.runfile import load_run_config, run_config_from_dict
from scenarios.vortex_domain_study import CASES, case_config

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.mark.parametrize("name", ["default.toml", "demo.toml", "quick.toml"])
def test_bundled_run_files_load(name):
    cfg = load_run_config(SCENARIOS / name)
    assert cfg.graphs and cfg.mu


def test_vortex_domain_study_cases_are_valid_run_files():
    base = tomllib.loads((SCENARIOS / "default.toml").read_text())
    for case in CASES:
        cfg = run_config_from_dict(case_config(base, case, 0.05), source=case)
        assert [g.name for g in cfg.graphs] == ["level1" if case == "frozen" else "level0"]
        x0, nx = {"short": (-3.0, 30), "xlong": (-9.0, 110)}.get(case.split("-")[0],
                                                                 (None, None))
        if x0 is not None:
            vortex = cfg.tables["vortex"]
            assert (vortex["grid_x0"], vortex["grid_nx"]) == (x0, nx)
        if case != "frozen":
            assert cfg.tables["vortex"]["reference_motion"] == case.split("-")[1]


def test_fig2_scenario_is_harris_rotor_with_the_cyclic_held():
    from orchestrator.sweep import load_scenario

    s = load_scenario(SCENARIOS / "fig2.toml")
    assert {c.graph for c in s.cases} == {"isolated_rotor", "isolated_uniform",
                                          "isolated_dynamic"}
    assert min(c.mu for c in s.cases) == 0.0 and max(c.mu for c in s.cases) == 0.3
    doc = tomllib.loads((SCENARIOS / "fig2.toml").read_text())
    assert doc.pop("figures") == ["fig2"]
    cfg = run_config_from_dict(doc, "fig2", SCENARIOS)
    assert cfg.targets.cyclic == "fixed" and cfg.targets.held == (0.0, 0.0)
    assert cfg.build["n_blades"] == 4
    models = {g.name: g.node_parameters()["A"].get("inflow_model") for g in cfg.graphs}
    assert models == {"isolated_rotor": None, "isolated_uniform": "uniform",
                      "isolated_dynamic": "dynamic"}


@pytest.mark.parametrize("trim, message", [
    ({"cyclic": "free"}, "cyclic = 'free'"),
    ({"theta1c_deg": 1.0}, "needs cyclic = \"fixed\""),
    ({"cyclic": "fixed", "theta1s_deg": 45.0}, "theta1s_deg = 45.0"),
])
def test_bad_held_cyclic_is_named(trim, message):
    from orchestrator.runfile import RunConfigError

    doc = tomllib.loads((SCENARIOS / "fig2.toml").read_text())
    doc.pop("figures")
    doc["trim"] = trim
    with pytest.raises(RunConfigError, match=message.replace("(", r"\(").replace(".", r"\.")):
        run_config_from_dict(doc, "fig2", SCENARIOS)


def test_collective_only_trim_through_the_protocol_holds_the_cyclic():
    """The coupled trim with [trim] cyclic = "fixed" on the rotor alone (its own uniform
    inflow): the controls keep the stated held cyclic exactly and the thrust meets its target
    (the trim's acceptance, |C_T/C_T* - 1| < tol_CT)."""
    import numpy as np

    from orchestrator.protocol import run_case

    doc = tomllib.loads((SCENARIOS / "fig2.toml").read_text())
    doc.pop("figures")
    doc.update(mode="inprocess")
    doc["cases"] = {"graphs": ["graphs/isolated_uniform.toml"], "mu": [0.1]}
    doc["time"] = {"steps_per_rev": 36, "spinup_revs": 2, "trim_revs": 3, "trim_max_iter": 4,
                   "settle_revs": 1, "window_revs": 2}
    doc["trim"] |= {"theta1c_deg": 0.5, "theta1s_deg": -1.0}
    doc["build"] = {"n_blades": 4, "n_stations": 8}
    doc["output"] = {"history": False, "plots": False, "progress": False}
    cfg = run_config_from_dict(doc, "fig2", SCENARIOS)
    res = run_case(cfg, cfg.graphs[0], 0.1, "positive")
    assert res.trim.converged
    assert np.degrees(res.trim.controls[1:]).tolist() == pytest.approx([0.5, -1.0], abs=1e-12)
    assert abs(res.trim.CT / cfg.targets.CT - 1) < cfg.targets.tol_ct
    assert res.summary["theta1c_deg"] == pytest.approx(0.5, abs=1e-12)


FIGURE_FILES = ["fig2.toml", "fig3.toml", "fig4.toml", "fig4_steady.toml", "fig6.toml",
                "transverse.toml", "v_transport.toml"]


@pytest.mark.parametrize("name", FIGURE_FILES)
def test_figure_files_run_on_the_convergence_studys_h02_configuration(name):
    """Every figure file's W and exchange lattice are those of the h0.2 variant of
    scenarios/convergence_quick.toml (docs/convergence.md: the grid the paper study uses), so
    the grid and domain differences that study measures are the figures' uncertainty; only the
    times (72 steps: its h0.2_spr72 variant) and the figure's own settings differ. V has that
    variant's box at half its spacing, 0.15 R, in the figure files (v_transport.toml, at 0.3 R,
    excepted): V's spacing alone moved level 0 at mu = 0.05 by 0.02-0.06 C_T* from 0.3 to
    0.15 R (scenarios/v_transport_vh.toml, docs/vortex.md "Staggered delta")."""
    from orchestrator.sweep import load_scenario

    ref = next(c for c in load_scenario(SCENARIOS / "convergence_quick.toml").cases
               if c.axes["variant"] == "h0.2_spr72")
    cases = load_scenario(SCENARIOS / name).cases
    assert cases
    keys = ("grid_h", "grid_x0", "grid_y0", "grid_z0", "grid_nx", "grid_ny", "grid_nz",
            "n_stations", "lattice_spacing", "lattice_origin_x", "lattice_origin_y",
            "lattice_origin_z", "lattice_nx", "lattice_ny", "lattice_nz")
    v_refinement = 1 if name == "v_transport.toml" else 2
    for c in cases:
        for node, params in c.resolved["params"].items():
            expected = dict(ref.resolved["params"][node])
            if node == "V":
                expected["grid_h"] /= v_refinement
                for k in ("grid_nx", "grid_ny", "grid_nz"):
                    expected[k] *= v_refinement
            same = [k for k in keys if k in params]
            assert {k: params[k] for k in same} == {k: expected[k] for k in same}, (name, node)
        assert c.resolved["time"]["steps_per_rev"] == 72


def test_v_transport_is_fig4s_level_0_with_delta_on_the_staggered_transport():
    """v_transport.toml measures what the transport of V's perturbation changes in fig4.toml's
    level 0 as it was until session 20 (V at 0.3 R on WAF, V's default then): the same file
    but for the levels, V's transport_scheme and spacing, and the description, so its rows
    compare with that fig4's level-0 rows case by case."""
    fig4, other = (tomllib.loads((SCENARIOS / n).read_text())
                   for n in ("fig4.toml", "v_transport.toml"))
    assert other["vortex"].pop("transport_scheme") == "staggered"
    # fig4's V: the default transport (staggered since session 20) at half the spacing
    assert "transport_scheme" not in fig4["vortex"]
    assert (fig4["vortex"].pop("grid_h"), other["vortex"].pop("grid_h")) == (0.15, 0.3)
    assert (fig4["cases"].pop("levels"), other["cases"].pop("levels")) == ([0, 1], [0])
    assert fig4.pop("description") != other.pop("description")
    assert fig4 == other
    # v_transport_vh.toml: the same at mu 0 and 0.05 with V's spacing halved on each transport
    vh = tomllib.loads((SCENARIOS / "v_transport_vh.toml").read_text())
    variants = {v.pop("name"): v for v in vh.pop("variants")}
    assert vh["cases"].pop("mu") == [0.0, 0.05] and vh["cases"].pop("levels") == [0]
    assert vh["vortex"].pop("transport_scheme") == "staggered"
    assert vh["vortex"].pop("grid_h") == 0.3
    other["cases"].pop("mu")
    vh.pop("description")
    assert vh == other
    for name, scheme in (("Vh0.15", None), ("waf_Vh0.15", "waf")):
        v = variants.pop(name)
        assert v.pop("vortex.grid_h") == 0.15
        assert v.pop("vortex.transport_scheme", None) == scheme and not v
    # and to 0.1 R
    for name, scheme in (("Vh0.1", None), ("waf_Vh0.1", "waf")):
        v = variants.pop(name)
        assert v.pop("vortex.grid_h") == 0.1
        assert v.pop("cases.mu") == [0.0, 0.05]
        assert v.pop("vortex.transport_scheme", None) == scheme and not v
    # and to 0.1 R at mu 0.075 and 0.1 on the staggered transport
    v = variants.pop("Vh0.1_mid")
    assert v == {"cases.mu": [0.075, 0.1], "vortex.grid_h": 0.1}
    assert not variants


def test_fig4_steady_is_fig4_with_the_settle_run_until_stationary():
    """fig4_steady.toml measures fig4.toml's cases where they are stationary: the same file
    but for the settle (so the two folders' rows differ only in when the window starts) and
    the description; fig4's trims serve it (same trim settings)."""
    fig4, steady = (tomllib.loads((SCENARIOS / n).read_text())
                    for n in ("fig4.toml", "fig4_steady.toml"))
    assert steady["time"].pop("settle_max_revs") == 80
    assert "settle_max_revs" not in fig4["time"]
    assert fig4.pop("description") != steady.pop("description")
    assert fig4 == steady
