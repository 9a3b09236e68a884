"""``encounter windows``: the measurement window moved along a done case's history gives, at the
case's own window, the case's summary, from the case's files alone. Toy components
(tests/support/toys.py): the toy level 0's core sinks with the inflow for ever and the rotor's
response decays as it goes, so its settle-until-stationary case stops at a known window."""

from __future__ import annotations

import copy
import json

import pytest

from orchestrator.cli import main
from orchestrator.sweep import run_sweep, scenario_from_dict
from orchestrator.windows import WINDOW_COLUMNS, case_windows, spread

WINDOW = 4


@pytest.fixture
def settled_case(toy_run, tmp_path):
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [0]
    doc["time"].update(settle_revs=1, window_revs=WINDOW, settle_max_revs=40)
    rows, stopped = run_sweep(scenario_from_dict(doc), tmp_path / "o", workers=0,
                              progress=False, echo=lambda *_: None)
    assert stopped is None and rows[0]["status"] == "done"
    (case,) = [d for d in (tmp_path / "o").iterdir() if d.name.startswith("level0_")]
    return case, rows[0]


def test_the_window_at_the_case_settle_is_its_summary(settled_case):
    case, row = settled_case
    settle = row["settle_revs"]
    assert 1 < settle < 40 and row["stationary"] is True
    meta, tables = case_windows(case, every_revs=1)
    rows = {r["start_revs"]: r for r in tables[WINDOW]}
    # the history holds exactly what the case ran after the vortex came: settle + window
    assert max(rows) == settle
    mine = rows[settle]
    for c, _, _ in WINDOW_COLUMNS:
        if c.startswith("core_"):
            continue    # origin one step later (module docstring); the core is the toy's
        # the CSV's 12 significant digits: a relative 1e-11 of the signals, differences of
        # nearly equal numbers (drifts) in the same absolute terms
        assert mine[c] == pytest.approx(row[c], rel=1e-8, abs=1e-9), c
    assert mine["stationary"] is True and mine["settled"] == row["settled"]
    # the settle's rule seen from the files: every earlier window failed the test
    assert not any(rows[s]["stationary"] for s in range(1, settle))
    sp = spread(tables[WINDOW], WINDOW)
    assert sp["first_stationary"] == settle and sp["n"] == 1


def test_windows_command_writes_its_files_and_refuses_bad_input(settled_case, tmp_path,
                                                                capsys):
    case, row = settled_case
    assert main(["windows", str(case), "--window-revs", "2", "4", "--every", "1"]) == 0
    out = capsys.readouterr().out
    assert "windows of 2 revolutions" in out and "windows of 4 revolutions" in out
    for name in ("windows_2rev.csv", "windows_4rev.csv", "windows.png"):
        assert (case / name).stat().st_size > 0
    lines = (case / "windows_4rev.csv").read_text().splitlines()
    assert lines[0].startswith("start_revs,dCT_over_CT")
    assert len(lines) == 1 + row["settle_revs"] + 1     # starts 0 .. settle
    before = {p.name: p.read_bytes() for p in case.iterdir()}
    too_long = row["settle_revs"] + WINDOW + 1
    assert main(["windows", str(case), "--window-revs", str(too_long)]) == 2
    err = capsys.readouterr().err
    assert f"window length {too_long} revolutions" in err and len(err.splitlines()) == 1
    assert main(["windows", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "case.json does not exist" in err and "ran past the introduction" in err
    # nothing already written was touched by the refused calls
    assert {p.name: p.read_bytes() for p in case.iterdir()} == before
    json.loads((case / "case.json").read_text())
