"""One report from several sweep folders (`encounter plot DIR DIR ... --out OUT`, issue 12).

The folders are synthetic: run.json is what a sweep of the toy scenario of test_sweep.py writes
(orchestrator.sweep.write_run_json, nothing is run), summary.json holds rows with chosen values.
The expected verdicts follow from finding 3's criterion in orchestrator/report.py: at mu >= 0.2,
levels 0 and 1 within 0.2 |dCT/CT*(2)| + 0.02 and 0.2 |dbeta1c(2)| + 0.2 deg of level 2 agree;
a folder without level 2 (or without levels 0 and 1) cannot decide it.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from test_sweep import TOY

from orchestrator.cli import main
from orchestrator.report import AGREES, UNRESOLVED, write_report
from orchestrator.store import atomic_write_json
from orchestrator.sweep import run_sweep, scenario_from_dict, write_run_json

#: level -> (dCT/CT*, dbeta1c deg): levels 0 and 1 within finding 3's margins of level 2
VALUES = {0: (0.24, -8.1), 1: (0.26, -7.9), 2: (0.25, -8.0), 3: (0.29, -8.3)}


def _folder(root: Path, levels, patch=None, mu=(0.2, 0.3)) -> Path:
    """A sweep folder of the toy scenario at ``levels`` and ``mu``: its run.json and a
    summary.json of done, settled rows with VALUES."""
    doc = copy.deepcopy(TOY)
    doc["cases"] = {"levels": list(levels), "mu": list(mu), "senses": ["positive"]}
    for k, v in (patch or {}).items():
        doc.setdefault(k, {}).update(v)
    scen = scenario_from_dict(doc, source=f"{root.name}.toml")
    write_run_json(scen, root)
    rows = []
    for c in scen.cases:
        ct, b1c = VALUES[c.level]
        rows.append({"key": c.key, "name": c.name, "graph": c.graph, "level": c.level,
                     "mu": c.mu, "sense": c.sense, **c.axes, "status": "done", "dCT_over_CT": ct,
                     "dbeta0_deg": 0.4, "dbeta1c_deg": b1c, "dbeta1s_deg": 1.6,
                     "var_CT_over_CT": 0.003, "var_beta1c_deg": 0.01, "var_beta1s_deg": 0.01,
                     "core_dz_R": 0.0, "settled": True, "trim_converged": True})
    atomic_write_json(root / "summary.json", rows)
    return root


def _finding3(path: Path) -> str:
    f = [f for f in json.loads(path.read_text()) if f["title"].startswith("3.")]
    assert len(f) == 1
    return f[0]["verdict"]


def _without_generated(text: str) -> list[str]:
    return [line for line in text.splitlines() if not line.startswith("Generated ")]


def test_the_combined_report_resolves_finding_3_that_each_folder_alone_cannot(tmp_path, capsys):
    hi = _folder(tmp_path / "levels23", (2, 3))
    lo = _folder(tmp_path / "levels01", (0, 1))
    for d in (hi, lo):
        assert main(["plot", str(d)]) == 0
        assert _finding3(d / "findings.json") == UNRESOLVED
    written = {p: p.read_bytes() for d in (hi, lo) for p in d.rglob("*")}

    out = tmp_path / "paper"
    assert main(["plot", str(hi), str(lo), "--out", str(out)]) == 0
    assert _finding3(out / "findings.json") == AGREES
    report = (out / "REPORT.md").read_text()
    # the sources, with the toy wake's grid (its default 0.5 R; the toy vortex has no grid)
    assert "## Sources" in report
    for d in ("levels23", "levels01"):
        assert f"| [../{d}](../{d}/REPORT.md) | `{d}.toml` | toy sweep |" in report
        assert "| 4 / 4 | 0.5 | — |" in report
    # figures of all rows together: Fig. 3 from one folder, Figs. 4 and 5 from the other
    assert {p.name for p in out.glob("*.png")} == {"fig3.png", "fig4.png", "fig5.png"}
    # every summary row names its folder
    assert report.count("| ../levels23 | level") == 4
    assert report.count("| ../levels01 | level") == 4
    # the sources are not written by the combined report
    assert {p: p.read_bytes() for d in (hi, lo) for p in d.rglob("*")} == written


def test_a_figure_draws_the_rows_of_the_folders_that_want_it(tmp_path):
    # a toy sweep that wants only the transverse figure (histories read from its own folder)
    doc = copy.deepcopy(TOY) | {"figures": ["transverse"]}
    doc["output"] = doc["output"] | {"plots": True}
    doc["cases"] = {"levels": [1], "mu": [0.15], "senses": ["positive"]}
    tr = tmp_path / "transverse"
    run_sweep(scenario_from_dict(doc, source="transverse.toml"), tr, workers=0, progress=False,
              echo=lambda *_: None)
    hi = _folder(tmp_path / "levels23", (2, 3))
    before = {p: p.stat().st_mtime_ns for p in tr.rglob("*")}
    out = tmp_path / "out"
    assert main(["plot", str(hi), str(tr), "--out", str(out)]) == 0
    assert {p: p.stat().st_mtime_ns for p in tr.rglob("*")} == before
    # Fig. 3 from levels23; the level-1 case is in no Fig. 4 or 5: its folder wants neither
    assert {p.name for p in out.glob("*.png")} == {"fig3.png", "transverse.png"}
    case = next(p for p in tr.iterdir() if p.name.startswith("level1_mu0.150_positive-"))
    # the history link points into the source folder
    link = f"[{case.name}](../transverse/{case.name}/history.png)"
    assert link in (out / "REPORT.md").read_text()


def test_one_folder_is_todays_report(tmp_path):
    d = _folder(tmp_path / "one", (0, 1, 2, 3))
    assert main(["plot", str(d)]) == 0
    via_cli = (d / "REPORT.md").read_text()
    write_report(d)
    assert _without_generated(via_cli) == _without_generated((d / "REPORT.md").read_text())
    assert "## Sources" not in via_cli and "| folder |" not in via_cli
    assert _finding3(d / "findings.json") == AGREES


def test_one_folder_with_out_writes_only_there(tmp_path):
    d = _folder(tmp_path / "one", (0, 1, 2, 3))
    before = sorted(p.name for p in d.iterdir())
    assert main(["plot", str(d), "--out", str(tmp_path / "out")]) == 0
    assert sorted(p.name for p in d.iterdir()) == before
    assert _finding3(tmp_path / "out" / "findings.json") == AGREES
    assert "## Sources" in (tmp_path / "out" / "REPORT.md").read_text()


def _refused(capsys, argv, out: Path, needle: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists() or not any(out.iterdir())


def test_several_folders_without_out_are_refused(tmp_path, capsys):
    a, b = _folder(tmp_path / "a", (2, 3)), _folder(tmp_path / "b", (0, 1))
    assert main(["plot", str(a), str(b)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--out" in err and str(b) in err, err
    assert not (a / "REPORT.md").exists() and not (b / "REPORT.md").exists()


def test_a_folder_that_is_not_a_sweep_is_refused(tmp_path, capsys):
    a = _folder(tmp_path / "a", (2, 3))
    (tmp_path / "empty").mkdir()
    _refused(capsys, ["plot", str(a), str(tmp_path / "empty"), "--out", str(tmp_path / "out")],
             tmp_path / "out", repr(str(tmp_path / "empty")))


def test_a_folder_given_twice_is_refused(tmp_path, capsys):
    a = _folder(tmp_path / "a", (2, 3))
    _refused(capsys, ["plot", str(a), str(tmp_path / "a" / "."), "--out", str(tmp_path / "out")],
             tmp_path / "out", "given twice")


def test_a_folder_without_run_json_is_refused(tmp_path, capsys):
    a, b = _folder(tmp_path / "a", (2, 3)), _folder(tmp_path / "b", (0, 1))
    (b / "run.json").unlink()
    _refused(capsys, ["plot", str(a), str(b), "--out", str(tmp_path / "out")],
             tmp_path / "out", f"{str(b)!r}: no readable run.json")


def test_out_that_is_one_of_the_folders_is_refused(tmp_path, capsys):
    a, b = _folder(tmp_path / "a", (2, 3)), _folder(tmp_path / "b", (0, 1))
    before = sorted(p.name for p in b.iterdir())
    assert main(["plot", str(a), str(b), "--out", str(b)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and repr(str(b)) in err, err
    assert sorted(p.name for p in b.iterdir()) == before


@pytest.mark.parametrize("patch, needle", [
    ({"vortex": {"rc": 0.3}}, "rc = 0.4484 and 0.3"),
    ({"trim": {"CT": 0.005}}, "0.00449 and 0.005"),
])
def test_folders_with_another_vortex_or_trim_target_are_refused(tmp_path, capsys, patch,
                                                                needle):
    a, b = _folder(tmp_path / "a", (2, 3)), _folder(tmp_path / "b", (0, 1), patch)
    out = tmp_path / "out"
    _refused(capsys, ["plot", str(a), str(b), "--out", str(out)], out, needle)
    err_names = (repr(str(a)), repr(str(b)))
    assert main(["plot", str(a), str(b), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert all(n in err for n in err_names), err


def test_a_case_in_two_folders_is_refused(tmp_path, capsys):
    a = _folder(tmp_path / "a", (2, 3))
    b = _folder(tmp_path / "b", (1, 2), mu=(0.3,))
    out = tmp_path / "out"
    _refused(capsys, ["plot", str(a), str(b), "--out", str(out)], out,
             "level = 2, mu = 0.3, sense = 'positive'")


def test_the_same_configuration_under_an_axis_label_is_refused(tmp_path, capsys):
    # lock_number 4.8 is the toy rotor's default: the axis folder's cases are plain's, same keys
    plain = _folder(tmp_path / "plain", (2, 3))
    axis = _folder(tmp_path / "axis", (2, 3), {"sweep": {"rotor.lock_number": [4.8]}})
    out = tmp_path / "out"
    _refused(capsys, ["plot", str(plain), str(axis), "--out", str(out)], out,
             "level2_mu0.200_positive_lock_number4.8")
