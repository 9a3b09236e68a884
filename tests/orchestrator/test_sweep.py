"""Sweeps (orchestrator/sweep.py): validation, case keys, resume after SIGKILL, and faults
survived (issue 12; issue 13 item 6).

The plumbing cases use the toy components in process (about a second a case); the fault cases
use the real components on the coarsest grids of test_coupled_determinism.py. The expected
outcomes come from the contract in orchestrator/sweep.py's docstring: a finished case is never
recomputed, an interrupted sweep resumes to the same summary as an uninterrupted one, a failing
case is a failure row naming the component, the time and the quantity, the others go on.
"""

from __future__ import annotations

import copy
import csv
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.sweep import (
    load_scenario,
    run_sweep,
    scenario_from_dict,
    sweep_tasks,
    trim_groups,
)

ROOT = Path(__file__).resolve().parents[2]
ENCOUNTER = [sys.executable, "-m", "orchestrator.cli"]
#: the toy components (tests/support) importable by the command and its Dask workers
ENV = os.environ | {"PYTHONPATH": os.pathsep.join(
    [str(ROOT / "tests")] + [p for p in [os.environ.get("PYTHONPATH")] if p])}

#: the toy rotor sleeps 5 ms a step (tests/support/toys.py): the cases a signal test interrupts
#: last several seconds on any machine, so the signal sent a second in lands mid-case
SLOW_ENV = ENV | {"TOY_STEP_DELAY_S": "0.005"}

TOY = {
    "description": "toy sweep",
    "components": "support.toys",
    "mode": "inprocess",
    "cases": {"levels": [0, 1, 2, 3], "mu": [0.05, 0.3], "senses": ["positive"]},
    "time": {"steps_per_rev": 24, "spinup_revs": 2, "trim_revs": 2, "trim_max_iter": 5,
             "settle_revs": 2, "window_revs": 2},
    "output": {"plots": False, "progress": False, "history": True},
}


def _summary(path: Path) -> list[dict]:
    """summary.csv without the columns that may differ between runs (wall time)."""
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


def toml_dump(doc: dict) -> str:
    """TOML for the scenario documents here (dotted axis names are quoted keys)."""
    def val(v):
        return json.dumps(v)   # numbers, strings, booleans and lists read back the same

    def key(k):
        return f'"{k}"' if "." in k else k

    lines = [f"{key(k)} = {val(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{key(kk)} = {val(vv)}" for kk, vv in v.items()]
    text = "\n".join(lines) + "\n"
    assert tomllib.loads(text) == doc
    return text


def _write(tmp_path: Path, doc: dict, name="scen.toml") -> Path:
    p = tmp_path / name
    p.write_text(toml_dump(doc))
    return p


# -- scenarios and keys --------------------------------------------------------------------------

@pytest.mark.parametrize("patch, needle", [
    ({"sweep": {"rotr.lock_number": [4.8]}}, "'rotr.lock_number'"),
    ({"sweep": {"rotor.lock_numbr": [4.8]}}, "lock_numbr"),
    ({"sweep": {"rotor.lock_number": ["heavy"]}}, "lock_number = 'heavy'"),
    ({"sweep": {"time.settle_revs": [0]}}, "settle_revs = 0"),
    ({"cases": {"levels": [0], "mu": [0.9], "senses": ["positive"]}}, "mu = 0.9"),
    ({"colour": "red"}, "colour"),
    ({"introduce": {"axis_y": 1.0}}, "[introduce]"),
    ({"figures": ["fig9"]}, "fig9"),
])
def test_bad_scenarios_are_one_line_errors_and_write_nothing(tmp_path, capsys, patch, needle):
    doc = copy.deepcopy(TOY) | patch
    out = tmp_path / "out"
    rc = main(["sweep", str(_write(tmp_path, doc)), "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists()


def test_case_keys_follow_the_resolved_configuration():
    a = scenario_from_dict(copy.deepcopy(TOY))
    b = scenario_from_dict(copy.deepcopy(TOY))
    assert [c.key for c in a.cases] == [c.key for c in b.cases]
    assert len({c.key for c in a.cases}) == len(a.cases) == 8
    # a component parameter as an axis: twice the cases, none sharing a key with the others
    doc = copy.deepcopy(TOY) | {"sweep": {"rotor.lock_number": [4.8, 6.0]}}
    s = scenario_from_dict(doc)
    assert len(s.cases) == 16
    same = [c for c in s.cases if c.axes["rotor.lock_number"] == 4.8]
    # 4.8 is the toy rotor's default, so those cases resolve to the configuration of `a`
    assert {c.key for c in same} == {c.key for c in a.cases}
    # all four levels at one mu share a trim (A + W, no vortex during the trim, no W
    # parameter that depends on the level): one group a mu
    groups = trim_groups(a.cases)
    assert sorted(sorted(c.level for c in g) for g in groups) == [[0, 1, 2, 3]] * 2
    # the tasks: one per graph, the first task of every group (the one that trims) before
    # any group's second
    tasks = sweep_tasks(a.cases)
    assert [len(t) for t in tasks] == [1] * 8
    firsts = {g[0].key for g in groups}
    assert {t[0].key for t in tasks[:2]} == firsts
    assert sorted(c.key for t in tasks for c in t) == sorted(c.key for c in a.cases)


def test_the_bundled_scenarios_load():
    for name in ("quick", "fig2", "fig2_quick", "fig3", "fig4", "fig6", "transverse",
                 "domain_sensitivity"):
        s = load_scenario(ROOT / "scenarios" / f"{name}.toml")
        assert s.cases, name
    fig4 = load_scenario(ROOT / "scenarios" / "fig4.toml")
    mus = sorted({c.mu for c in fig4.cases})
    assert mus == [0.0, 0.02, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35]
    assert {c.sense for c in fig4.cases} == {"positive", "negative"}
    assert {c.level for c in fig4.cases} == {0, 1}


# -- resume -------------------------------------------------------------------------------------

def _status(out: Path) -> list[str]:
    # committed cases only: a case writes status.json into its .tmp-* staging folder just
    # before the rename that commits it, and a kill between the two leaves it to run again
    return [json.loads(p.read_text())["status"] for p in out.glob("*/status.json")
            if not p.parent.name.startswith(".")]


def test_a_killed_sweep_resumes_to_the_uninterrupted_summary(tmp_path):
    doc = copy.deepcopy(TOY)
    doc["cases"]["levels"] = [0, 1]      # 4 cases in 2 trim groups
    doc["time"]["settle_revs"] = 6
    scen = _write(tmp_path, doc)
    ref = tmp_path / "ref"
    run_sweep(load_scenario(scen), ref, workers=0, progress=False, echo=lambda *_: None)

    out = tmp_path / "out"
    cmd = ENCOUNTER + ["sweep", str(scen), "--out", str(out), "--workers", "1",
                       "--no-progress", "--no-report"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=SLOW_ENV, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if 1 <= _status(out).count("done") < 4:
                break
            time.sleep(0.2)
        assert proc.poll() is None, "the sweep ended before it could be killed"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)   # the client and its Dask workers
        proc.wait()
    n_before = _status(out).count("done")
    assert 1 <= n_before < 4
    dry = subprocess.run(ENCOUNTER + ["sweep", str(scen), "--out", str(out), "--dry-run"],
                         cwd=ROOT, env=ENV, capture_output=True, text=True, check=True).stdout
    assert f"{n_before} done, {4 - n_before} to run" in dry
    before = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/status.json")
              if json.loads(p.read_text())["status"] == "done"}
    rc = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, timeout=300).returncode
    assert rc == 0
    # the finished cases were not recomputed, and nothing half-written is left
    assert all((out / d / "status.json").stat().st_mtime_ns == t for d, t in before.items())
    assert not list(out.glob(".tmp-*"))
    assert _summary(out / "summary.csv") == _summary(ref / "summary.csv")
    assert sorted(_status(out)) == ["done"] * 4


def test_sweep_workers_run_one_thread_and_no_statistical_profiler():
    """The LocalCluster's workers: ENCOUNTER_THREADS=1 (one serial case each) and Dask's
    profiler off, whose 10 ms stack sampling took the GIL from the cases (docs/performance.md,
    session 8); the calling process's own Dask configuration is left as it was."""
    import dask
    import distributed  # noqa: F401 - loads the distributed.* configuration

    from orchestrator.sweep import _start_cluster

    before = dask.config.get("distributed.worker.profile.enabled")
    cluster, client = _start_cluster(1)
    try:
        seen = client.run(lambda dask_worker: (os.environ.get("ENCOUNTER_THREADS"),
                                               "profile" in dask_worker.periodic_callbacks))
    finally:
        client.close()
        cluster.close()
    assert list(seen.values()) == [("1", False)]
    assert dask.config.get("distributed.worker.profile.enabled") == before


def _rows_and_trims(doc: dict, out: Path, trims: Path | None = None):
    rows, _ = run_sweep(scenario_from_dict(copy.deepcopy(doc)), out, workers=0, progress=False,
                        echo=lambda *_: None, trims=trims)
    docs = [json.loads(p.read_text()) for p in out.glob("*/status.json")]
    status = {st.get("name") or st["summary"]["name"]: st for st in docs}
    return ([{k: v for k, v in r.items() if k != "wall_s"} for r in rows],
            {r["name"]: status[r["name"]].get("trim_source") for r in rows}, status)


@pytest.mark.parametrize("mode", ["inprocess", "fmi"])
def test_stored_trims_serve_another_scenario_bit_for_bit_and_damage_is_trimmed_again(
        tmp_path, toy_fmu_dir, mode):
    """Each group's trim is stored (<trims>/<trim key>.pkl) and a later group with the same key
    starts from it: levels 0 and 3 from level 2's trims, the same trim system (A + W) with the
    same parameters (W has none that depends on the level: a nonzero v_ext convects it, and an
    FMU's saved state carries its parameters). The rows equal those of the sweep that trimmed
    itself, bit for bit (a resumed trim is exact,
    test_orch_masters.py::test_resumed_trim_state_equals_fresh_trim), at level 0 too, where V
    is free and convects W after the trim. Within a sweep the group's first task (level 0)
    trims and stores, its second (level 3) starts from the stored trim. A damaged file is not
    trusted: that group trims again and the file is replaced."""
    doc = copy.deepcopy(TOY) | {"mode": mode, "fmu_dir": str(toy_fmu_dir)}
    doc["cases"] |= {"levels": [2], "mu": [0.05]}
    _rows_and_trims(doc, tmp_path / "level2")
    trims = tmp_path / "level2" / "trims"
    stored = sorted(trims.glob("*.pkl"))
    assert len(stored) == 1                               # one trim per mu
    doc["cases"]["levels"] = [0, 3]
    ref, src_ref, _ = _rows_and_trims(doc, tmp_path / "alone")
    level = {r["name"]: r["level"] for r in ref}
    by_level = {level[n]: s for n, s in src_ref.items()}
    assert by_level == {0: "computed", 3: "stored"}
    rows, src, _ = _rows_and_trims(doc, tmp_path / "shared", trims)
    assert set(src.values()) == {"stored"}
    assert rows == ref
    damaged = stored[0]
    damaged.write_bytes(b"not a pickle")
    rows, src, status = _rows_and_trims(doc, tmp_path / "again", trims)
    assert {level[n]: s for n, s in src.items()} == {0: "computed", 3: "stored"}
    notes = [st.get("trim_note", "") for st in status.values()]
    assert any(str(damaged) in n and "unreadable" in n for n in notes), notes
    assert rows == ref
    from orchestrator.store import TrimStore

    trimmed, note = TrimStore(trims).load(damaged.stem)
    assert note is None and trimmed is not None            # replaced by the new trim


def test_dry_run_counts_the_stored_trims(tmp_path, capsys):
    doc = copy.deepcopy(TOY)
    doc["cases"]["levels"] = [2]
    scen = _write(tmp_path, doc)
    out = tmp_path / "out"
    assert main(["sweep", str(scen), "--out", str(out), "--dry-run"]) == 0
    assert f"0 of the 2 trims stored in {out / 'trims'}" in capsys.readouterr().out
    _rows_and_trims(doc, out)
    assert main(["sweep", str(scen), "--out", str(out), "--dry-run"]) == 0
    assert f"2 of the 2 trims stored in {out / 'trims'}" in capsys.readouterr().out


def test_a_second_sweep_into_a_running_sweeps_folder_is_refused_and_changes_nothing(tmp_path,
                                                                                   capsys):
    # A sweep removes the staging folders it finds as stale (an interrupted writer's); a second
    # sweep started into the folder of one still running would remove the running cases'
    # staging folders (their results then fail to commit after the whole run) and replace its
    # run.json. So the folder is locked while a sweep writes to it.
    from orchestrator.store import folder_lock

    doc = copy.deepcopy(TOY)
    doc["cases"]["levels"] = [2]
    scen = _write(tmp_path, doc)
    out = tmp_path / "out"
    out.mkdir()
    staging = out / ".tmp-0123456789abcdef-999-running"
    staging.mkdir()
    (staging / "history.csv").write_text("t\n")
    (out / "run.json").write_text('{"cases": "of the running sweep"}')
    with folder_lock(out):   # the running sweep
        assert main(["sweep", str(scen), "--out", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert f"sweep pid {os.getpid()} is writing to this sweep folder" in err
    assert "another --out" in err
    assert (staging / "history.csv").read_text() == "t\n"
    assert (out / "run.json").read_text() == '{"cases": "of the running sweep"}'
    # once it has ended, a sweep runs there and clears what it left
    assert main(["sweep", str(scen), "--out", str(out), "--workers", "0"]) == 0
    assert not staging.exists()


def test_sigint_stops_after_the_current_step_and_marks_the_case_incomplete(tmp_path):
    doc = copy.deepcopy(TOY)
    doc["cases"]["levels"] = [2]
    doc["time"]["settle_revs"] = 40
    scen = _write(tmp_path, doc)
    out = tmp_path / "out"
    proc = subprocess.Popen(ENCOUNTER + ["sweep", str(scen), "--out", str(out), "--workers",
                                         "0", "--no-progress"], cwd=ROOT, env=SLOW_ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(out.glob(".progress/*.json")):
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "SIGINT" in err and "Traceback" not in err
    assert "incomplete" in _status(out)
    rows = json.loads((out / "summary.json").read_text())
    assert {r["status"] for r in rows} <= {"done", "incomplete", "missing"}
    # running again finishes what was interrupted
    rows, stopped = run_sweep(load_scenario(scen), out, workers=0, progress=False,
                              echo=lambda *_: None)
    assert stopped is None and [r["status"] for r in rows] == ["done", "done"]


def test_encounter_run_stops_on_sigterm_with_exit_143_and_resumes(tmp_path):
    """`encounter run` runs its cases through the sweep engine (--workers 0): SIGTERM stops
    after the current step, the case is stored incomplete, exit 143 (128 + 15); the same
    command again completes it and skips what was done."""
    doc = copy.deepcopy(TOY)
    doc["cases"]["levels"] = [2, 3]
    doc["cases"]["mu"] = [0.05]
    doc["time"]["settle_revs"] = 40
    run_file = _write(tmp_path, doc, "run.toml")
    out = tmp_path / "out"
    argv = ENCOUNTER + ["run", str(run_file), "--out", str(out)]
    proc = subprocess.Popen(argv, cwd=ROOT, env=SLOW_ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(out.glob(".progress/*.json")):
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "SIGTERM" in err and "Traceback" not in err
    assert "incomplete" in _status(out)
    rows = json.loads((out / "summary.json").read_text())
    assert {r["status"] for r in rows} <= {"done", "incomplete", "missing"}
    done_before = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/status.json")
                   if json.loads(p.read_text())["status"] == "done"}
    res = subprocess.run(argv, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert [r["status"] for r in json.loads((out / "summary.json").read_text())] == ["done",
                                                                                    "done"]
    for name, mtime in done_before.items():
        assert (out / name / "status.json").stat().st_mtime_ns == mtime   # not recomputed
    assert not list(out.glob(".tmp-*"))


def test_encounter_run_makes_a_failing_case_a_failure_row(tmp_path, monkeypatch, capsys):
    """A case whose rotor raises becomes a failure row of `encounter run`'s summary, with its
    nodes terminated; the other case completes and the command exits 0."""
    from support import toys

    step = toys.ToyRotor.do_step

    def broken(self, t, dt):
        if self.config.mu == 0.05 and t > 3.0:
            raise RuntimeError("injected fault")
        return step(self, t, dt)

    monkeypatch.setattr(toys.ToyRotor, "do_step", broken)
    calls = _terminations(monkeypatch)
    from orchestrator import master

    created = []
    init = master.InProcessNode.__init__

    def counting_init(self, name, *a, **k):
        created.append(name)
        init(self, name, *a, **k)

    monkeypatch.setattr(master.InProcessNode, "__init__", counting_init)
    doc = copy.deepcopy(TOY)
    doc["cases"]["levels"] = [3]
    run_file = _write(tmp_path, doc, "run.toml")
    out = tmp_path / "out"
    assert main(["run", str(run_file), "--out", str(out)]) == 0
    err = capsys.readouterr().out
    assert "FAILED level3_mu0.050_positive" in err and "injected fault" in err
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert [r["status"] for r in rows] == ["failed", "done"]
    assert rows[0]["error"] == "RuntimeError: injected fault"
    # the first step starting after t = 3 (dt = 2 pi / 24) is the one at t = 12 dt = pi
    assert rows[0]["component"] == "Rotor A"
    assert float(rows[0]["t_fail"]) == pytest.approx(3.141592653589793, abs=1e-6)
    # every node the cases created (trim, rotor-alone trims, encounter) was freed exactly once
    assert "A" in created and sorted(calls) == sorted(created)


# -- faults survived ------------------------------------------------------------------------------

REAL = {
    "components": "real",
    "mode": "inprocess",
    "cases": {"levels": [1], "mu": [0.1, 0.2], "senses": ["positive"]},
    # trim_max_revs = trim_revs: the trim lasts exactly 2 revolutions, so the vortex is
    # introduced at t = 4 pi and the faults below (at 2.5 revolutions) fall in its first one
    "time": {"steps_per_rev": 12, "spinup_revs": 1, "trim_revs": 1, "trim_max_revs": 1,
             "trim_max_iter": 1, "settle_revs": 1, "window_revs": 2},
    "build": {"n_blades": 3, "n_stations": 6, "lattice_origin_x": -1.5,
              "lattice_origin_y": -1.5, "lattice_origin_z": -2.0, "lattice_spacing": 0.5,
              # 9 nodes: the lattice covers V's grid (a free V refuses cells it does not cover)
              "lattice_nx": 9, "lattice_ny": 9, "lattice_nz": 9},
    "wake": {"grid_x0": -1.5, "grid_y0": -1.5, "grid_z0": -1.75, "grid_h": 0.25,
             "grid_nx": 12, "grid_ny": 12, "grid_nz": 10},
    "vortex": {"grid_x0": -1.5, "grid_y0": -1.5, "grid_z0": -2.0, "grid_h": 0.5,
               "grid_nx": 8, "grid_ny": 8, "grid_nz": 8},
    "output": {"plots": False, "progress": False, "history": True},
}
#: the fault is injected after this time: during the encounter (trim 2 revolutions of 2 pi)
T_FAULT = 2.5 * 2 * 3.141592653589793


def _terminations(monkeypatch):
    """Count terminate() calls of in-process nodes, to check that every path out frees them."""
    from orchestrator import master

    calls = []
    orig = master.InProcessNode.terminate

    def terminate(self):
        calls.append(self.name)
        orig(self)

    monkeypatch.setattr(master.InProcessNode, "terminate", terminate)
    return calls


def test_nan_in_the_wake_vorticity_is_a_failure_row_and_the_sweep_goes_on(tmp_path,
                                                                          monkeypatch):
    pytest.importorskip("components.wake")
    from components.wake import WakeComponent

    step = WakeComponent.do_step

    def poisoned(self, t, dt):
        if self.config.mu == 0.1 and t > T_FAULT:
            # the state W transports: the face field (staggered scheme, whose cell average is
            # omega), else the cells
            faces = self.solver.faces
            field = self.omega if faces is None else faces.faces[0]
            field.flat[field.size // 2] = float("nan")
            if faces is not None:
                faces.cells(self.omega)
        return step(self, t, dt)

    monkeypatch.setattr(WakeComponent, "do_step", poisoned)
    calls = _terminations(monkeypatch)
    scen = scenario_from_dict(copy.deepcopy(REAL))
    rows, stopped = run_sweep(scen, tmp_path, workers=0, progress=False, echo=lambda *_: None)
    assert stopped is None
    bad, good = rows
    assert bad["status"] == "failed" and good["status"] == "done"
    assert bad["component"] == "Wake W"
    assert "non-finite vorticity" in bad["quantity"]
    assert T_FAULT < bad["t_fail"] < T_FAULT + 2 * 3.141592653589793
    # every node the failed case created (trim A, W; encounter V) was terminated
    assert sorted(calls).count("V") == 2 and sorted(calls).count("W") == 2
    csv_rows = list(csv.DictReader(open(tmp_path / "summary.csv")))
    assert [r["status"] for r in csv_rows] == ["failed", "done"]
    assert "non-finite vorticity" in csv_rows[0]["error"]


def test_an_exception_in_the_vortex_is_a_failure_row(tmp_path, monkeypatch):
    pytest.importorskip("components.vortex")
    from components.vortex import VortexComponent

    step = VortexComponent.do_step

    def broken(self, t, dt):
        if t > T_FAULT:
            raise RuntimeError("injected fault")
        return step(self, t, dt)

    monkeypatch.setattr(VortexComponent, "do_step", broken)
    calls = _terminations(monkeypatch)
    doc = copy.deepcopy(REAL)
    doc["cases"]["mu"] = [0.2]
    rows, _ = run_sweep(scenario_from_dict(doc), tmp_path, workers=0, progress=False,
                        echo=lambda *_: None)
    (row,) = rows
    assert row["status"] == "failed"
    assert row["component"] == "Vortex V"
    assert T_FAULT < row["t_fail"] < T_FAULT + 1.0
    assert row["error"] == "RuntimeError: injected fault"
    assert sorted(calls) == ["A", "V", "W"]
    st = json.loads(next(tmp_path.glob("level1_*/status.json")).read_text())
    assert st["status"] == "failed"
    assert not list(tmp_path.glob(".tmp-*"))
    # the history up to the failure is kept: every sample of the encounter before the step
    # that raised (the vortex introduced at 2 revolutions, 12 steps each)
    hist = np.loadtxt(next(tmp_path.glob("level1_*/history.csv")), delimiter=",", skiprows=1)
    assert hist[-1, 0] < row["t_fail"] + 1e-9 < hist[-1, 0] + 2 * np.pi / 12 + 1e-9
    assert hist[0, 0] == pytest.approx(4 * np.pi + 2 * np.pi / 12, rel=1e-12)
    assert "to the failure" in st["history"]
    # ... with a case.json without a summary, so `encounter windows` reads it: half a
    # revolution holds no 2-revolution window, and it says so
    from orchestrator.errors import UsageError
    from orchestrator.windows import case_windows

    case = next(p.parent for p in tmp_path.glob("level1_*/case.json"))
    meta = json.loads((case / "case.json").read_text())
    assert "summary" not in meta and meta["partial"]["status"] == "failed"
    assert meta["partial"]["error"] == "RuntimeError: injected fault"
    with pytest.raises(UsageError, match="the history holds 0 whole revolutions"):
        case_windows(case, [2])


def test_a_stopped_case_keeps_its_history_for_encounter_windows(tmp_path, monkeypatch):
    """A case stopped (SIGINT/SIGTERM) during a long settle keeps the revolutions it ran:
    history.csv and a case.json without a summary, so `encounter windows` measures them; a
    rerun stopped before that time keeps them; the rerun that completes computes the case from
    the start and replaces the folder."""
    pytest.importorskip("components.vortex")
    from components.vortex import VortexComponent
    from orchestrator import sweep
    from orchestrator.figures import read_history
    from orchestrator.recording import Recorder
    from orchestrator.results import summarize
    from orchestrator.windows import _trim_of, case_windows, format_windows

    step = VortexComponent.do_step
    t_stop = 5 * 2 * np.pi   # 3 revolutions after the introduction at 2

    def stop_later(self, t, dt):
        step(self, t, dt)
        if t + dt > t_stop - 1e-9:
            sweep._STOP["signal"] = signal.SIGINT

    monkeypatch.setattr(VortexComponent, "do_step", stop_later)
    doc = copy.deepcopy(REAL)
    doc["cases"]["mu"] = [0.2]
    doc["time"]["window_revs"] = 8
    scen = scenario_from_dict(doc)
    rows, stopped = run_sweep(scen, tmp_path, workers=0, progress=False, echo=lambda *_: None)
    assert stopped == signal.SIGINT and rows[0]["status"] == "incomplete"
    case = next(p.parent for p in tmp_path.glob("level1_*/status.json"))
    st = json.loads((case / "status.json").read_text())
    assert st["status"] == "incomplete" and "to the stop" in st["history"]
    meta, tables = case_windows(case, [2], 1)
    assert meta["partial"]["status"] == "incomplete"
    assert [r["start_revs"] for r in tables[2]] == [0, 1]   # 3 revolutions: 0-2, 1-3
    # the window rows are the summary of the same samples
    rec = Recorder.from_history(read_history(case / "history.csv"), meta["t_intro"])
    assert rec.n == 3 * 12
    direct = summarize(rec, _trim_of(meta), 12, 12, 2, 0.002, 0.02)
    assert tables[2][1]["dCT_over_CT"] == direct["dCT_over_CT"]
    assert "was stopped before its window was complete" in format_windows(case.name, meta,
                                                                           tables)
    # a rerun stopped earlier in the case (1 revolution in) leaves the 3 revolutions alone
    t_stop = 3 * 2 * np.pi
    sweep._STOP["signal"] = None
    said = []
    rows, stopped = run_sweep(scen, tmp_path, workers=0, progress=False, echo=said.append)
    assert stopped == signal.SIGINT and rows[0]["status"] == "incomplete"
    assert any("before the t = 31.4159 this attempt reached; this attempt's folder is kept"
               in m for m in said), said
    assert json.loads((case / "status.json").read_text()) == st
    assert Recorder.from_history(read_history(case / "history.csv"), meta["t_intro"]).n == 36
    assert not list(tmp_path.glob(".tmp-*"))
    monkeypatch.setattr(VortexComponent, "do_step", step)
    sweep._STOP["signal"] = None
    rows, stopped = run_sweep(scen, tmp_path, workers=0, progress=False, echo=lambda *_: None)
    assert stopped is None and rows[0]["status"] == "done"
    assert "summary" in json.loads((case / "case.json").read_text())


# -- snapshots ------------------------------------------------------------------------------------

def test_snapshot_collections_share_the_simulation_time_base(tmp_path):
    # W counts macro steps from t = 0, V from its introduction at t_intro: the .pvd time of
    # V's step k is t_intro + k dt (the expected times are that definition, dt = 2 pi / 24)
    import math
    import xml.etree.ElementTree as ET

    from orchestrator.figures import write_pvd

    dt, t_intro = 2 * math.pi / 24, 10.0
    for node, steps in (("W", (24, 48)), ("V", (24,))):
        d = tmp_path / f"snapshots_{node}"
        d.mkdir()
        for k in steps:
            (d / f"x_{k:06d}.vti").write_text("")
    w = write_pvd(tmp_path / "snapshots_W", dt)
    v = write_pvd(tmp_path / "snapshots_V", dt, t_intro)
    times = [[float(e.get("timestep")) for e in ET.parse(p).iter("DataSet")] for p in (w, v)]
    assert times == [pytest.approx([24 * dt, 48 * dt]), pytest.approx([t_intro + 24 * dt])]
    assert ET.parse(w).find(".//DataSet").get("file") == "snapshots_W/x_000024.vti"


def test_fig6_renders_a_vorticity_surface_off_screen(tmp_path):
    pytest.importorskip("vtk")
    import numpy as np

    from components.vtm.grid import Grid
    from components.vtm.vtk import write_vti
    from orchestrator.figures import figure6

    # a vortex ring of radius 1 in the plane z = -0.5: |omega| = 1 inside a tube of radius 0.3
    g = Grid((-2.0, -2.0, -1.5), 0.2, (20, 20, 10))
    x, y, z = g.centres()
    tube = (np.hypot(x, y) - 1.0) ** 2 + (z + 0.5) ** 2 < 0.3 ** 2
    omega = np.zeros((3, *g.shape))
    omega[2][tube] = 1.0
    d = tmp_path / "ring-k" / "snapshots_W"
    d.mkdir(parents=True)
    write_vti(d / "wake_000024.vti", g, {"omega": omega})
    row = {"status": "done", "name": "ring", "key": "k", "graph": "isolated_rotor",
           "mu": 0.05, "level": ""}
    out = figure6(tmp_path / "fig6.png", tmp_path, [row], level=0.5)
    import matplotlib.image

    img = matplotlib.image.imread(out)
    # the surface is drawn: the picture is not all background (white) and disc (grey)
    blue = (img[..., 2] > img[..., 0] + 0.2)
    assert blue.mean() > 0.01


def test_a_sweep_runs_on_an_existing_cluster_given_by_its_address(tmp_path):
    # the same cases on a cluster the user started (here a LocalCluster of one worker), with
    # the summary of the in-process run
    from dask.distributed import LocalCluster

    doc = copy.deepcopy(TOY)
    doc["cases"]["levels"] = [2, 3]
    doc["cases"]["mu"] = [0.1]
    scen = _write(tmp_path, doc)
    ref = tmp_path / "ref"
    run_sweep(load_scenario(scen), ref, workers=0, progress=False, echo=lambda *_: None)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        out = tmp_path / "out"
        rows, stopped = run_sweep(load_scenario(scen), out, scheduler=cluster.scheduler_address,
                                  progress=False, echo=lambda *_: None)
    assert stopped is None and [r["status"] for r in rows] == ["done", "done"]
    assert _summary(out / "summary.csv") == _summary(ref / "summary.csv")
    run = json.loads((out / "run.json").read_text())
    assert {"package_version", "git_commit", "code_version", "date", "fmus"} <= set(run)
    assert [c["key"] for c in run["cases"]] == [r["key"] for r in rows]
