"""The sub-commands end to end on the toy components (plumbing; exit codes and files)."""

from __future__ import annotations

import copy
import csv

from orch_toml import toml_dump

import orchestrator.cli as cli

MODULES = ["orchestrator.run", "orchestrator.ssp", "orchestrator.demo"]


def test_run_and_export_ssp(toy_run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", MODULES)
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [2]
    doc["cases"]["senses"] = ["positive", "negative"]
    run_file = tmp_path / "toy.toml"
    run_file.write_text(toml_dump(doc))
    out = tmp_path / "res"
    assert cli.main(["run", str(run_file), "--out", str(out), "--mode", "fmi"]) == 0
    text = capsys.readouterr().out
    assert "dCT/CT*" in text and str(out) in text
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert [r["sense"] for r in rows] == ["positive", "negative"]
    # a positive vortex raises the toy rotor's thrust, a negative one lowers it (Eq. 8 sign)
    assert float(rows[0]["dCT_over_CT"]) > 0 > float(rows[1]["dCT_over_CT"])
    # the sweep engine's layout: <graph>_mu<mu>_<sense>-<key>/ (docs/sweep.md)
    (case,) = out.glob("level2_mu0.100_positive-*")
    assert (case / "history.csv").is_file()
    assert (case / "status.json").is_file() and not list(out.glob(".tmp-*"))

    ssp_dir = tmp_path / "ssp"
    assert cli.main(["export-ssp", "level2", "--out", str(ssp_dir), "--config",
                     str(run_file)]) == 0
    assert (ssp_dir / "level2.ssp").is_file()
    assert cli.main(["export-ssp", "level3", "--out", str(ssp_dir), "--config",
                     str(run_file)]) == 2
    assert "replay links" in capsys.readouterr().err


def test_version(capsys):
    from importlib.metadata import version

    try:
        cli.main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.strip() == f"encounter {version('vortex-encounter')}"


def test_unwritable_out_is_one_line_exit_2_nothing_written(toy_run, tmp_path, monkeypatch,
                                                           capsys):
    """An --out that cannot be a folder (here: below a regular file; the machine's tests run as
    root, for whom permission bits do not deny) is refused before anything runs."""
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", MODULES)
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [2]
    doc["fmu_dir"] = str(tmp_path / "fmus_not_built")
    run_file = tmp_path / "toy.toml"
    run_file.write_text(toml_dump(doc))
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = blocker / "res"
    for argv in (["run", str(run_file), "--out", str(out), "--mode", "fmi"],
                 ["demo", "--scenario", str(run_file), "--out", str(out)],
                 ["export-ssp", "level2", "--config", str(run_file), "--out", str(out)]):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "is a file, not a folder" in err, err
    assert not (tmp_path / "fmus_not_built").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "toy.toml"]


def test_demo_is_the_sweep_of_its_scenario_with_the_sweeps_defaults(toy_run, tmp_path,
                                                                     monkeypatch):
    """`encounter demo` (what `make demo` runs) runs to its summary and report. Its arguments
    come from the sweep's own parser: a hand-written copy lost --trims when the sweep gained it,
    and the demo stopped with an AttributeError that no test saw."""
    import argparse

    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", MODULES)
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [2, 3]
    run_file = tmp_path / "toy.toml"
    run_file.write_text(toml_dump(doc))
    out = tmp_path / "demo"
    assert cli.main(["demo", "--scenario", str(run_file), "--out", str(out),
                     "--workers", "0"]) == 0
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert sorted(r["graph"] for r in rows) == ["level2", "level3"]
    assert (out / "REPORT.md").is_file()
    from orchestrator.demo import sweep_arguments

    ns = sweep_arguments(argparse.Namespace(scenario=str(run_file), workers=0, out=str(out),
                                            mode=None))
    assert ns.trims is None and ns.dry_run is False and ns.func.__name__ == "cli_sweep"


def test_quiet_and_verbose(toy_run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", MODULES)
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [2]
    run_file = tmp_path / "toy.toml"
    run_file.write_text(toml_dump(doc))
    assert cli.main(["-q", "run", str(run_file), "--out", str(tmp_path / "q")]) == 0
    quiet = capsys.readouterr().out.strip().splitlines()
    assert len(quiet) == 1 and quiet[0].startswith("results:"), quiet
    assert cli.main(["run", str(run_file), "--out", str(tmp_path / "n"), "-v"]) == 0
    normal = capsys.readouterr().out
    assert "dCT/CT*" in normal and "encounter run:" in normal


def test_fmu_build_during_a_run_says_what_and_where(tmp_path, monkeypatch, capsys):
    """fmu_for announces a build (not a cached FMU): the FMU, its structure and the file."""
    import pytest

    pytest.importorskip("components.rotor")
    import fmus.build as fb
    from orchestrator.runfile import fmu_for, run_config_from_dict

    cfg = run_config_from_dict({"components": "real", "fmu_dir": str(tmp_path),
                                "cases": {"graphs": ["level3_literal"], "mu": [0.1]},
                                "rotor": {"inflow_model": "uniform"}})
    built = []
    monkeypatch.setattr(fb, "find_fmu", lambda *a, **k: None)
    monkeypatch.setattr(fb, "build_fmu", lambda kind, struct, d: built.append(kind) or
                        fb.fmu_path(kind, struct, d))
    path = fmu_for(cfg, "Rotor", {})
    out = capsys.readouterr().out
    assert built == ["Rotor"]
    assert "building the Rotor FMU" in out and str(path) in out and "n_stations" in out, out
