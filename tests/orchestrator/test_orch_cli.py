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
    assert (out / "level2_mu0.100_positive" / "history.csv").is_file()

    ssp_dir = tmp_path / "ssp"
    assert cli.main(["export-ssp", "level2", "--out", str(ssp_dir), "--config",
                     str(run_file)]) == 0
    assert (ssp_dir / "level2.ssp").is_file()
    assert cli.main(["export-ssp", "level3", "--out", str(ssp_dir), "--config",
                     str(run_file)]) == 2
    assert "replay links" in capsys.readouterr().err
