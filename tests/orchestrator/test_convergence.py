"""The convergence study's machinery (orchestrator/convergence.py, docs/convergence.md): the
observed order and Richardson arithmetic against manufactured sequences, grids in a fixed box
(the run file's ``box`` key), scenario variants, and ``encounter convergence`` on a toy sweep.

Expected numbers come from the formulas themselves: for f_h = f* + C h^q at h, 2h, 4h the
differences are C h^q (2^q - 1) and C h^q 2^q (2^q - 1), so the observed order is exactly q and
the Richardson estimate exactly f*.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import tomllib
from pathlib import Path

import pytest

from orchestrator.cli import main
from orchestrator.convergence import NOT_ASYMPTOTIC, P_RANGE, observed_order
from orchestrator.runfile import RunConfigError, run_config_from_dict
from orchestrator.sweep import load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[2]

TOY = {
    "description": "toy convergence",
    "components": "support.toys",
    "mode": "inprocess",
    "cases": {"levels": [0, 1], "mu": [0.1], "senses": ["positive"]},
    "time": {"steps_per_rev": 24, "spinup_revs": 2, "trim_revs": 2, "trim_max_iter": 5,
             "settle_revs": 2, "window_revs": 2},
    "output": {"plots": False, "progress": False, "history": False},
    "wake": {"box": {"x": [-2.0, 2.0], "y": [-1.0, 1.0], "z": [-2.0, 1.0]},
             "grid_error": 1.0},
}


# -- the arithmetic --------------------------------------------------------------------------------

@pytest.mark.parametrize("f_star, c, h, q", [(0.123, 0.8, 0.05, 2.0), (-1.7, -3.0, 0.1, 2.0),
                                             (0.0, 2.0, 0.05, 1.0), (5.0, 0.01, 0.2, 3.0)])
def test_order_and_richardson_of_a_manufactured_sequence(f_star, c, h, q):
    f = [f_star + c * (k * h) ** q for k in (1, 2, 4)]
    o = observed_order(*f, ratio=2.0)
    assert o.p == pytest.approx(q, rel=1e-9)
    assert o.estimate == pytest.approx(f_star, rel=1e-9, abs=1e-12)
    assert o.note == ""


def test_order_with_another_refinement_ratio():
    # f* + C h^2 at h, 3h, 9h: differences 8 C h^2 and 72 C h^2, p = log(9)/log(3) = 2
    f = [1.0 + 0.5 * (k * 0.02) ** 2 for k in (1, 3, 9)]
    o = observed_order(*f, ratio=3.0)
    assert o.p == pytest.approx(2.0, rel=1e-9)
    assert o.estimate == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("f, why", [
    ((0.10, 0.12, 0.11), "change sign"),          # oscillating
    ((0.10, 0.10, 0.12), "difference is zero"),
    ((0.10, 0.11, 0.111), "outside"),              # p = log2(0.1) < 0: diverging
    ((0.10, 0.1000001, 0.2), "outside"),           # p = log2(1e6) ~ 20
    ((0.10, float("nan"), 0.2), "not finite"),
])
def test_sequences_outside_the_asymptotic_range_give_no_order(f, why):
    o = observed_order(*f)
    assert o.p is None and o.estimate is None
    assert o.note.startswith(NOT_ASYMPTOTIC) and why in o.note


def test_order_range_edges():
    # differences d and d 2^p: p just inside P_RANGE is an order, just outside it is not
    lo, hi = P_RANGE
    for p, ok in ((lo + 1e-6, True), (hi - 1e-6, True), (lo - 1e-3, False),
                  (hi + 1e-3, False)):
        o = observed_order(1.0, 1.0 + 1e-3, 1.0 + 1e-3 + 1e-3 * 2 ** p)
        assert (o.p is not None) == ok, p
        if ok:
            assert o.p == pytest.approx(p, rel=1e-9)
    assert observed_order(2.0, 2.0, 2.0).estimate == 2.0


# -- grids in a fixed box ------------------------------------------------------------------------

def test_a_box_sets_the_grid_for_each_spacing():
    for h, n in ((0.5, (8, 4, 6)), (0.25, (16, 8, 12)), (0.125, (32, 16, 24))):
        doc = copy.deepcopy(TOY)
        doc["wake"]["grid_h"] = h
        cfg = run_config_from_dict(doc)
        t = cfg.tables["wake"]
        assert (t["grid_x0"], t["grid_y0"], t["grid_z0"]) == (-2.0, -1.0, -2.0)
        assert (t["grid_nx"], t["grid_ny"], t["grid_nz"]) == n
        assert "box" not in t


@pytest.mark.parametrize("patch, needle", [
    ({"grid_h": 0.3}, "box x = [-2.0, 2.0]: 4 R is 13.3333 cells of grid_h = 0.3"),
    ({"grid_nx": 8}, "box and grid_nx = 8"),
    ({"box": {"x": [1.0, -1.0], "y": [-1, 1], "z": [-1, 1]}}, "box x = [1.0, -1.0]"),
    ({"box": {"x": [-1.0, 1.0]}}, "expected {x = [x0, x1]"),
    ({"grid_h": -0.1}, "grid_h = -0.1"),
])
def test_bad_boxes_are_one_line_errors(patch, needle):
    doc = copy.deepcopy(TOY)
    doc["wake"].update(patch)
    with pytest.raises(RunConfigError) as exc:
        run_config_from_dict(doc)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_a_box_on_a_component_without_a_grid_is_refused():
    doc = copy.deepcopy(TOY) | {"rotor": {"box": {"x": [-1, 1], "y": [-1, 1], "z": [-1, 1]}}}
    with pytest.raises(RunConfigError, match=r"\[rotor\] box: this component has no grid"):
        run_config_from_dict(doc)


# -- variants ------------------------------------------------------------------------------------

VARIANTS = [{"name": "h0.5", "wake.grid_h": 0.5}, {"name": "h0.25", "wake.grid_h": 0.25},
            {"name": "h0.125", "wake.grid_h": 0.125},
            {"name": "h0.25_D2", "wake.grid_h": 0.25,
             "wake.box": {"x": [-4.0, 4.0], "y": [-2.0, 2.0], "z": [-4.0, 2.0]}},
            {"name": "h0.25_spr48", "wake.grid_h": 0.25, "time.steps_per_rev": 48}]


def test_variants_are_cases_with_their_settings():
    s = scenario_from_dict(copy.deepcopy(TOY) | {"variants": copy.deepcopy(VARIANTS)})
    assert len(s.cases) == 5 * 2
    assert [c.axes["variant"] for c in s.cases[::2]] == [v["name"] for v in VARIANTS]
    assert s.cases[0].name == "level0_mu0.100_positive_h0.5"
    w = {c.axes["variant"]: c.resolved["params"]["W"] for c in s.cases}
    assert w["h0.125"]["grid_nx"] == 32 and w["h0.25_D2"]["grid_nx"] == 32
    assert w["h0.25_D2"]["grid_x0"] == -4.0
    assert {c.resolved["time"]["steps_per_rev"] for c in s.cases} == {24, 48}
    assert s.row_axes() == {"variant": [v["name"] for v in VARIANTS]}


def test_a_variant_may_choose_its_cases():
    # a long window wanted at level 0 and one speed only: the variant's cases replace the run
    # file's levels, speeds and senses; the other variant keeps the run file's
    variants = [{"name": "h0.5", "wake.grid_h": 0.5},
                {"name": "long", "wake.grid_h": 0.5, "time.window_revs": 6,
                 "cases.levels": [0], "cases.mu": [0.0, 0.2], "cases.senses": ["negative"]}]
    doc = copy.deepcopy(TOY) | {"variants": variants}
    s = scenario_from_dict(doc)
    rows = [(c.axes["variant"], c.level, c.mu, c.sense) for c in s.cases]
    assert rows == [("h0.5", 0, 0.1, "positive"), ("h0.5", 1, 0.1, "positive"),
                    ("long", 0, 0.0, "negative"), ("long", 0, 0.2, "negative")]
    assert {c.resolved["time"]["window_revs"] for c in s.cases if c.axes["variant"] == "long"} \
        == {6}
    assert doc["cases"]["levels"] == [0, 1]   # the run file is not changed for later variants


@pytest.mark.parametrize("variants, needle", [
    ([{"name": "a", "wake.grid_h": 0.3}], "(sweep variant 'a')"),
    ([{"name": "a"}, {"name": "a"}], "name = 'a' repeats"),
    ([{"wake.grid_h": 0.25}], "name = None"),
    ([{"name": "a", "wak.grid_h": 0.25}], "'wak.grid_h'"),
    ([{"name": "a", "cases.graphs": ["g.toml"]}], "'cases.graphs'"),
    ([{"name": "a", "cases.mu": [-0.1]}], "-0.1"),
    ([{"name": "a", "time.steps_per_rev": 25}], "steps_per_rev = 25"),
])
def test_bad_variants_are_one_line_errors(tmp_path, capsys, variants, needle):
    path = tmp_path / "scen.toml"
    path.write_text(scenario_toml(TOY, variants))
    out = tmp_path / "out"
    rc = main(["sweep", str(path), "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists()


def _toml(v) -> str:
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + " }"
    return json.dumps(v)   # numbers, strings, booleans and lists read back the same


def scenario_toml(doc: dict, variants: list[dict]) -> str:
    """TOML of a scenario document (tables one level deep, inline tables as values) with its
    [[variants]]; read back to check."""
    key = lambda k: f'"{k}"' if "." in k else k   # noqa: E731
    lines = [f"{key(k)} = {_toml(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{key(kk)} = {_toml(vv)}" for kk, vv in v.items()]
    for var in variants:
        lines += ["[[variants]]"] + [f"{key(k)} = {_toml(v)}" for k, v in var.items()]
    text = "\n".join(lines) + "\n"
    assert tomllib.loads(text) == doc | ({"variants": variants} if variants else {})
    return text


def test_the_bundled_convergence_scenarios_load():
    for name, n_cases in (("convergence_quick", 20), ("convergence", 20),
                          ("convergence_near", 20)):
        s = load_scenario(ROOT / "scenarios" / f"{name}.toml")
        assert len(s.cases) == n_cases, name
        assert {c.level for c in s.cases} == {0, 1}
        assert sorted({c.mu for c in s.cases}) == [0.05, 0.3]
        # the refinement keeps W's box: the same low corner and extent at every spacing
        boxes = {}
        for c in s.cases:
            w = c.resolved["params"]["W"]
            if not {"D1", "D2"} & set(c.axes["variant"].split("_")):
                boxes.setdefault(w["grid_h"], (w["grid_x0"], w["grid_nx"] * w["grid_h"],
                                               w["grid_y0"], w["grid_ny"] * w["grid_h"],
                                               w["grid_z0"], w["grid_nz"] * w["grid_h"]))
        assert len(boxes) == 3
        ref = next(iter(boxes.values()))
        for b in boxes.values():
            assert b == pytest.approx(ref, rel=1e-12)


def test_the_domain_doubling_scenario_doubles_the_wake_behind_and_below_the_disc():
    # scenarios/convergence_domain.toml (issue 10 item 3 at h = 0.1): D2 holds twice D1's wake
    # behind the disc centre (x0 -7 -> -14.2: 7 -> 14.2 R, with the 0.2 R that keeps the sides
    # whole multiples of 1.2 R) and below it (6.4 -> 12.4 R), for W and V alike
    s = load_scenario(ROOT / "scenarios" / "convergence_domain.toml")
    assert [(c.level, c.mu) for c in s.cases] == [(0, 0.05), (0, 0.05)]
    by = {c.axes["variant"]: c.resolved["params"] for c in s.cases}
    d1, d2 = by["h0.1_D1"], by["h0.1_D2"]
    for comp in ("W", "V"):
        assert d1[comp]["grid_h"] == d2[comp]["grid_h"]
        assert -d2[comp]["grid_x0"] >= 2 * -d1[comp]["grid_x0"]
        assert -d2[comp]["grid_z0"] >= 1.9 * -d1[comp]["grid_z0"]
    assert d1["W"]["grid_h"] == 0.1


def test_the_low_speed_scenario_varies_grid_domain_and_step_on_the_default_scheme():
    # scenarios/convergence_low_speed.toml (issue 10 item 6 on the staggered default): h 0.2 and
    # 0.1 in D1, the domain doubled behind and below the disc at h 0.2 (as convergence_domain's
    # D2), the step halved, the window tripled and the settle run on until stationary at h 0.2;
    # W on its defaults, so the study follows the default scheme
    s = load_scenario(ROOT / "scenarios" / "convergence_low_speed.toml")
    assert {(c.level, c.mu) for c in s.cases} == {(0, 0.05), (1, 0.05)}
    by = {c.axes["variant"]: c.resolved for c in s.cases}
    assert set(by) == {"h0.2", "h0.1", "h0.2_D2", "h0.2_spr144", "h0.2_w24", "h0.2_st",
                       "h0.2_w152", "h0.1_w112"}
    d1, d2 = by["h0.2"]["params"], by["h0.2_D2"]["params"]
    for comp in ("W", "V"):
        assert d1[comp]["grid_h"] == d2[comp]["grid_h"]
        assert -d2[comp]["grid_x0"] >= 2 * -d1[comp]["grid_x0"]
        assert -d2[comp]["grid_z0"] >= 1.9 * -d1[comp]["grid_z0"]
        assert by["h0.2_spr144"]["params"][comp] == d1[comp]
    assert "transport_scheme" not in d1["W"] or d1["W"]["transport_scheme"] == "staggered"
    assert by["h0.2_spr144"]["time"]["steps_per_rev"] == 2 * by["h0.2"]["time"]["steps_per_rev"]
    # the long window starts where the h0.2 window starts: same spin-up, trim and settling
    w8 = by["h0.2"]["time"]
    assert by["h0.1_w112"]["params"] == by["h0.1"]["params"]
    for name, revs in (("h0.2_w24", 24), ("h0.2_w152", 152), ("h0.1_w112", 112)):
        long = by[name]["time"]
        assert (w8["window_revs"], long["window_revs"]) == (8, revs)
        assert {k: v for k, v in w8.items() if k != "window_revs"} == \
            {k: v for k, v in long.items() if k != "window_revs"}
    # so does the first window of the settle-until-stationary variant, which then moves on
    st = by["h0.2_st"]["time"]
    assert (w8["settle_max_revs"], st["settle_max_revs"]) == (0, 72)
    assert {k: v for k, v in w8.items() if k != "settle_max_revs"} == \
        {k: v for k, v in st.items() if k != "settle_max_revs"}


def test_the_long_time_scenario_doubles_each_domain_on_the_paper_grid():
    # scenarios/convergence_long.toml (issue 10 item 3 for the long-time state): the paper
    # grid's box D1 twice as wide (the width the D2 variants kept), at levels 0 and 1 for the
    # standard window and at level 0 over 120 revolutions; D2 (twice as long and deep) over
    # 120 revolutions; mu 0 and 0.02 at level 0 in the wide box with fig4_steady's settle
    s = load_scenario(ROOT / "scenarios" / "convergence_long.toml")
    cases = {(c.axes["variant"], c.level, c.mu, c.sense) for c in s.cases}
    assert cases == {("W2", 0, 0.05, "positive"), ("W2", 1, 0.05, "positive"),
                     ("W2_w112", 0, 0.05, "positive"), ("D2_w112", 0, 0.05, "positive")} | {
        (var, level, mu, sense) for var, level in (("W2_st", 0), ("W2_lowmu", 1))
        for mu in (0.0, 0.02) for sense in ("positive", "negative")}
    by = {c.axes["variant"]: c.resolved for c in s.cases if c.level == 0}
    # the paper grid as it was run (V at 0.3 R): v_transport.toml, fig4's level 0 before
    # session 20 put fig4's V at 0.15 R (test_scenario_files.py keeps the two equal otherwise)
    paper = {c.mu: c.resolved for c in load_scenario(ROOT / "scenarios" / "v_transport.toml")
             .cases if c.level == 0 and c.sense == "positive"}
    d1 = paper[0.05]["params"]
    per_case = ("mu", "sense")
    for comp in ("W", "V"):
        w2, d2 = by["W2"]["params"][comp], by["D2_w112"]["params"][comp]
        assert w2["grid_h"] == d2["grid_h"] == d1[comp]["grid_h"]
        assert w2["grid_y0"] == 2 * d1[comp]["grid_y0"] and w2["grid_ny"] == 2 * d1[comp]["grid_ny"]
        assert (w2["grid_x0"], w2["grid_nx"]) == (d1[comp]["grid_x0"], d1[comp]["grid_nx"])
        assert -d2["grid_x0"] >= 2 * -d1[comp]["grid_x0"]
        assert -d2["grid_z0"] >= 1.9 * -d1[comp]["grid_z0"]
        assert d2["grid_ny"] == d1[comp]["grid_ny"]
        assert by["W2_w112"]["params"][comp] == w2
        lowmu = next(c.resolved for c in s.cases if c.axes["variant"] == "W2_lowmu")
        assert {k: v for k, v in lowmu["params"][comp].items() if k not in per_case + ("free",)} \
            == {k: v for k, v in w2.items() if k not in per_case + ("free",)}
        assert {k: v for k, v in by["W2_st"]["params"][comp].items() if k not in per_case} == \
            {k: v for k, v in w2.items() if k not in per_case}
    # the exchange lattice covers the wide box
    assert by["W2"]["params"]["W"]["lattice_ny"] == 17
    assert by["W2"]["params"]["W"]["lattice_origin_y"] == -4.8
    # the paper's times, with the long window or fig4_steady's settle
    steady = next(c.resolved for c in load_scenario(ROOT / "scenarios" / "fig4_steady.toml")
                  .cases)
    assert by["W2"]["time"] == paper[0.05]["time"]
    assert by["W2_w112"]["time"] == paper[0.05]["time"] | {"window_revs": 112}
    assert by["D2_w112"]["time"] == by["W2_w112"]["time"]
    assert by["W2_st"]["time"] == steady["time"]
    assert next(c.resolved for c in s.cases if c.axes["variant"] == "W2_lowmu")["time"] == \
        paper[0.05]["time"]


# -- the command on a toy sweep --------------------------------------------------------------------

def test_encounter_convergence_tabulates_a_toy_sweep(tmp_path, capsys):
    path = tmp_path / "scen.toml"
    path.write_text(scenario_toml(TOY, VARIANTS))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "0", "--no-report"]) == 0
    capsys.readouterr()
    assert main(["convergence", str(out)]) == 0
    assert "CONVERGENCE.md" in capsys.readouterr().out
    md = (out / "CONVERGENCE.md").read_text()
    for heading in ("## Domains", "## Cases", "## Grid spacing", "## Domain size",
                    "## Time step"):
        assert heading in md
    with open(out / "convergence.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # per level: 4 quantities x (one grid triple + one domain pair + one time-step pair)
    assert len(rows) == 2 * 4 * 3
    grid = [r for r in rows if r["study"] == "grid"]
    assert {r["held"] for r in grid} == {"D1, 24 steps/rev"}
    assert {(r["setting_1"], r["setting_2"], r["setting_3"]) for r in grid} == {
        ("0.125", "0.25", "0.5")}
    for r in grid:
        # either an order with its estimate or the reason there is none, never both missing
        assert (r["p"] != "" and r["richardson"] != "") or NOT_ASYMPTOTIC in r["note"] \
            or "same value" in r["note"] or "both differences below the trim" in r["note"]
        # toy trim tolerances: 0.002 for C_T/C_T*, 0.02 deg
        tol = 0.02 if "beta" in r["quantity"] else 0.002
        d = [abs(float(r["f_1"]) - float(r["f_2"])), abs(float(r["f_2"]) - float(r["f_3"]))]
        assert ("both differences below the trim tolerance" in r["note"]) == all(
            x < tol for x in d)
        # the CSV holds every digit (repr)
        assert float(r["difference"]) == float(r["f_1"]) - float(r["f_2"])
    # the toy ignores its box, so doubling the domain changes nothing at all
    for r in rows:
        if r["study"] == "domain":
            assert (r["setting_1"], r["setting_2"]) == ("D1", "D2")
            assert float(r["difference"]) == 0.0
            assert r["note"].startswith("below the trim tolerance")
    times = [r for r in rows if r["study"] == "time"]
    assert {(r["setting_1"], r["setting_2"]) for r in times} == {("24", "48")}
    # the manufactured h^2 error reaches the response: the thrust changes with h
    ct = [r for r in grid if r["quantity"] == "dCT_over_CT"]
    assert all(float(r["f_1"]) != float(r["f_2"]) for r in ct)
    assert not math.isnan(float(ct[0]["f_3"]))


def test_encounter_convergence_of_a_folder_that_is_not_a_sweep(tmp_path, capsys):
    assert main(["convergence", str(tmp_path)]) == 2
    assert "not a sweep folder" in capsys.readouterr().err
