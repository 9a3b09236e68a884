"""Run files are validated before anything runs: unknown keys and out-of-range values give one
error line naming them, exit code 2, and nothing is written."""

from __future__ import annotations

import copy

import pytest
from orch_toml import toml_dump

import orchestrator.cli as cli
from orchestrator.runfile import RunConfigError, run_config_from_dict

MODULES = ["orchestrator.run", "orchestrator.ssp", "orchestrator.demo"]


@pytest.mark.parametrize("path, value, message", [
    (("time", "steps_per_rev"), 4, "steps_per_rev = 4"),
    (("time", "steps_per_rev"), 25, "multiple of n_blades"),
    (("time", "window_revs"), 1, "window_revs = 1"),
    (("time", "settle_rev"), 3, "unknown key(s) ['settle_rev']"),
    (("time", "settle_max_revs"), 1, "settle_max_revs = 1: must be 0"),  # settle_revs is 2
    (("cases", "mu"), [0.1, 0.9], "mu = 0.9"),
    (("cases", "levels"), [4], "levels = 4"),
    (("cases", "senses"), ["sideways"], "senses = ['sideways']"),
    (("trim", "CT"), -0.1, "CT = -0.1"),
    (("rotor", "lock_numbr"), 4.8, "[rotor]: unknown key(s) ['lock_numbr']"),
    (("rotor", "mu"), 0.2, "[rotor]: unknown key(s) ['mu']"),   # mu is per case
    (("vortex", "rc"), "wide", "rc = 'wide'"),
    (("wake", "tau"), -1.0, "tau"),                             # the component's own check
    (("output", "plots"), "yes", "plots = 'yes'"),
    (("colour",), "red", "unknown key(s) ['colour']"),
])
def test_bad_run_file_exit_2_nothing_written(toy_run, tmp_path, monkeypatch, capsys, path,
                                             value, message):
    doc = copy.deepcopy(toy_run)
    target = doc
    for k in path[:-1]:
        target = target.setdefault(k, {})
    target[path[-1]] = value
    run_file = tmp_path / "bad.toml"
    run_file.write_text(toml_dump(doc))
    out = tmp_path / "out"
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", MODULES)
    code = cli.main(["run", str(run_file), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err, err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_toy_wake_tau_range_is_the_component_check(toy_run):
    """The -1.0 case above is refused by the component's validate_config, not by a copy of it
    in the orchestrator: check the message comes from the run file layer naming the node."""
    doc = copy.deepcopy(toy_run)
    doc["wake"] = {"tau": -1.0}
    with pytest.raises(RunConfigError, match="node W"):
        run_config_from_dict(doc)


def test_graph_file_errors_are_usage_errors(toy_run, tmp_path):
    g = tmp_path / "g.toml"
    g.write_text('name = "g"\n[nodes.A]\nkind = "Rotor"\n[nodes.B]\nkind = "Blimp"\n')
    doc = copy.deepcopy(toy_run)
    doc["cases"]["graphs"] = [str(g)]
    with pytest.raises(RunConfigError, match="unknown component kind 'Blimp'"):
        run_config_from_dict(doc)


def test_rotor_fed_by_wake_must_use_external_inflow(tmp_path):
    """docs/architecture.md: a rotor coupled to W adds no inflow model of its own (the wake holds
    all trailed and shed vorticity; a model on top would count it twice)."""
    pytest.importorskip("components.rotor")
    doc = {"components": "real", "fmu_dir": str(tmp_path),
           "cases": {"levels": [2], "mu": [0.1]}, "rotor": {"inflow_model": "uniform"},
           "build": {"n_stations": 6, "lattice_nx": 4, "lattice_ny": 4, "lattice_nz": 4},
           "wake": {"grid_x0": -1.5, "grid_y0": -1.5, "grid_z0": -1.75, "grid_h": 0.25,
                    "grid_nx": 12, "grid_ny": 12, "grid_nz": 10}}
    with pytest.raises(RunConfigError, match="inflow_model = 'uniform'"):
        run_config_from_dict(doc)
    # the literal level 3 feeds the rotor no wake velocity: any inflow model is the user's call
    doc["cases"]["levels"] = []
    doc["cases"]["graphs"] = ["level3_literal"]
    doc["rotor"]["inflow_model"] = "none"
    run_config_from_dict(doc)
