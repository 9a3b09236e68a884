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
