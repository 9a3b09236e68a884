"""``DIR/REPORT.md``: the figures, the summary table and one section per finding of the paper,
each stating what the paper says, what this run found (numbers computed from the saved summary
rows) and a verdict: **agrees**, **disagrees** or **not resolved at this grid** (the run has no
case that can decide it, or the cases that would decide it did not settle or failed).

The criteria are written in each finding's function and quoted in the report, so a reader can
check the verdict against the table. They are deliberately coarse: the paper gives its findings
in words and curves, not numbers.
"""

from __future__ import annotations

import datetime
import itertools
import os
from pathlib import Path

import numpy as np

from orchestrator.errors import UsageError
from orchestrator.results import window_span
from orchestrator.store import atomic_write_json, atomic_write_text, read_json

AGREES, DISAGREES, UNRESOLVED = "agrees", "disagrees", "not resolved at this grid"
#: at and above this mu the paper's "high advance ratio" statements apply
HIGH_MU = 0.2
#: below this mu (exclusive) the paper's "low advance ratio" statements apply
LOW_MU = 0.10


def _done(rows, level=None, sense=None):
    out = [r for r in rows if r.get("status") == "done"
           and (level is None or _lv(r) == level) and (sense is None or r["sense"] == sense)]
    return sorted(out, key=lambda r: r["mu"])


def _lv(r):
    try:
        return int(r.get("level"))
    except (TypeError, ValueError):
        return None


def _by_mu(rows):
    return {round(r["mu"], 6): r for r in rows}


def _fmt(x, f="+.3f"):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, f)


# -- findings -------------------------------------------------------------------------------------

def finding1(rows, vortex):
    """Level 3 against the analytic model (Eqs. 8-11)."""
    from orchestrator.figures import analytic_lines

    paper = ("Level 3 is offset vertically from the analytic thrust line (the slight negative "
             "curvature of the Eq. 20 lift curve), with a very similar gradient with mu; for "
             "the positive vortex the gradient softens at high mu (outboard advancing-side "
             "stall).")
    crit = ("offset: level 3 minus analytic dCT/CT* has one sign at every mu; gradient: the "
            "least-squares slope of level 3 within 30 % of the analytic slope; softening: the "
            "positive-vortex slope over mu >= 0.2 below that over mu < 0.2. Needs >= 3 settled "
            "level-3 points per sense.")
    found, verdicts = [], []
    for sense in ("positive", "negative"):
        rs = [r for r in _done(rows, 3, sense) if r.get("settled")]
        if len(rs) < 3:
            found.append(f"{sense}: {len(rs)} settled level-3 point(s), too few")
            verdicts.append(UNRESOLVED)
            continue
        mu = np.array([r["mu"] for r in rs])
        y = np.array([r["dCT_over_CT"] for r in rs])
        ana = analytic_lines(mu, sense, vortex)["dCT_over_CT"]
        off = y - ana
        s_num = np.polyfit(mu, y, 1)[0]
        s_ana = np.polyfit(mu, ana, 1)[0]
        ok_off = bool(np.all(off > 0) or np.all(off < 0))
        ok_grad = abs(s_num - s_ana) <= 0.3 * abs(s_ana)
        text = (f"{sense}: offset level 3 − analytic from {off.min():+.3f} to {off.max():+.3f}; "
                f"slope {s_num:+.3f} per unit mu against analytic {s_ana:+.3f}")
        ok = ok_off and ok_grad
        if sense == "positive":
            hi, lo = mu >= HIGH_MU, mu < HIGH_MU
            if hi.sum() >= 2 and lo.sum() >= 2:
                s_hi = np.polyfit(mu[hi], y[hi], 1)[0]
                s_lo = np.polyfit(mu[lo], y[lo], 1)[0]
                text += f"; slope above mu = {HIGH_MU}: {s_hi:+.3f}, below: {s_lo:+.3f}"
                ok = ok and s_hi < s_lo
            else:
                text += "; too few points to test the high-mu softening"
                verdicts.append(UNRESOLVED)
        found.append(text)
        verdicts.append(AGREES if ok else DISAGREES)
    return paper, crit, found, _combine(verdicts)


def finding2(rows, vortex):
    """Level 2 against level 3."""
    paper = ("Level 2 shows no drop-off of the thrust response at high mu; the largest "
             "differences from level 3 are at low mu, in the lateral tilt (dbeta1s), with a "
             "crossover of the thrust response between positive and negative vortex; the "
             "longitudinal flapping (dbeta1c) stays close to level 3.")
    crit = ("(a) at the highest mu, level 2's |dCT/CT*| >= level 3's; (b) the largest "
            "|dbeta1s(2) - dbeta1s(3)| occurs at mu < 0.10; (c) with both senses, the sign of "
            "|dCT(+)| - |dCT(-)| at level 2 changes along mu; (d) |dbeta1c(2) - dbeta1c(3)| <= "
            "25 % of |dbeta1c(3)| at every mu.")
    found, verdicts = [], []
    for sense in ("positive", "negative"):
        l2, l3 = _by_mu(_done(rows, 2, sense)), _by_mu(_done(rows, 3, sense))
        common = sorted(set(l2) & set(l3))
        if len(common) < 2:
            if l2 or l3:
                found.append(f"{sense}: levels 2 and 3 share {len(common)} mu value(s)")
                verdicts.append(UNRESOLVED)
            continue
        top = common[-1]
        a = abs(l2[top]["dCT_over_CT"]) >= abs(l3[top]["dCT_over_CT"])
        d1s = [abs(l2[m]["dbeta1s_deg"] - l3[m]["dbeta1s_deg"]) for m in common]
        b = common[int(np.argmax(d1s))] < LOW_MU
        d1c = [abs(l2[m]["dbeta1c_deg"] - l3[m]["dbeta1c_deg"])
               <= 0.25 * abs(l3[m]["dbeta1c_deg"]) for m in common]
        d = all(d1c)
        found.append(f"{sense}: at mu = {top:g} dCT/CT* level 2 {l2[top]['dCT_over_CT']:+.3f}, "
                     f"level 3 {l3[top]['dCT_over_CT']:+.3f} ({'no drop-off' if a else 'lower'})"
                     f"; largest |Δβ1s(2) − Δβ1s(3)| = {max(d1s):.2f}° at mu = "
                     f"{common[int(np.argmax(d1s))]:g}; Δβ1c within 25 % of level 3 at "
                     f"{sum(d1c)} of {len(d1c)} mu")
        verdicts.append(AGREES if (a and b and d) else DISAGREES)
    pos, neg = _by_mu(_done(rows, 2, "positive")), _by_mu(_done(rows, 2, "negative"))
    both = sorted(set(pos) & set(neg))
    if len(both) >= 2:
        diff = [abs(pos[m]["dCT_over_CT"]) - abs(neg[m]["dCT_over_CT"]) for m in both]
        cross = bool(np.any(np.sign(diff) != np.sign(diff[0])))
        found.append("level 2 |dCT(+)| − |dCT(−)| along mu: " + ", ".join(
            f"{m:g}: {x:+.3f}" for m, x in zip(both, diff))
            + (" (crossover)" if cross else " (no crossover)"))
        verdicts.append(AGREES if cross else DISAGREES)
    else:
        found.append("crossover: needs level 2 with both senses at >= 2 mu")
        verdicts.append(UNRESOLVED)
    return paper, crit, found, _combine(verdicts)


def finding3(rows, vortex):
    """Levels 0 and 1 against level 2 at high mu."""
    paper = ("At high forward speed levels 1 and 0 vary only slightly from level 2.")
    crit = (f"at every mu >= {HIGH_MU} with levels 0, 1 and 2: |dCT/CT*(0 or 1) - dCT/CT*(2)| "
            f"<= 0.2 |dCT/CT*(2)| + 0.02 and |dbeta1c(0 or 1) - dbeta1c(2)| <= 0.2 "
            f"|dbeta1c(2)| + 0.2 deg.")
    found, verdicts = [], []
    for sense in ("positive", "negative"):
        l0, l1, l2 = (_by_mu(_done(rows, lv, sense)) for lv in (0, 1, 2))
        mus = [m for m in sorted(set(l2) & (set(l0) | set(l1))) if m >= HIGH_MU]
        if not mus:
            continue
        ok = True
        parts = []
        for m in mus:
            ref = l2[m]
            for lv, d in ((0, l0), (1, l1)):
                if m not in d:
                    continue
                e_ct = abs(d[m]["dCT_over_CT"] - ref["dCT_over_CT"])
                e_b = abs(d[m]["dbeta1c_deg"] - ref["dbeta1c_deg"])
                ok &= (e_ct <= 0.2 * abs(ref["dCT_over_CT"]) + 0.02
                       and e_b <= 0.2 * abs(ref["dbeta1c_deg"]) + 0.2)
                parts.append(f"mu {m:g} level {lv}: ΔdCT {e_ct:.3f}, Δdβ1c {e_b:.2f}°")
        found.append(f"{sense}: " + "; ".join(parts))
        verdicts.append(AGREES if ok else DISAGREES)
    if not verdicts:
        found.append(f"no mu >= {HIGH_MU} with level 2 and level 0 or 1")
        verdicts.append(UNRESOLVED)
    return paper, crit, found, _combine(verdicts)


def _unsteady_band(rows, level, paper, crit, inside, outside_needed):
    """Verdict on 'level is unsteady (not settled) exactly where inside(mu)'."""
    rs = _done(rows, level)
    if not rs:
        return paper, crit, [f"no level-{level} case"], UNRESOLVED
    table = ", ".join(f"{r['sense'][:3]} mu {r['mu']:g}: "
                      f"{'settled' if r['settled'] else 'unsteady'}"
                      f" (var CT {r['var_CT_over_CT']:.4f})" for r in rs)
    wrong = [r for r in rs if bool(r["settled"]) == inside(r["mu"])]
    have = {need: any(test(r["mu"]) for r in rs) for need, test in outside_needed.items()}
    missing = [k for k, v in have.items() if not v]
    found = [table]
    if wrong:
        found.append("against the paper: " + ", ".join(f"mu {r['mu']:g} ({r['sense']})"
                                                       for r in wrong))
        return paper, crit, found, DISAGREES
    if missing:
        found.append("no case " + " and none ".join(missing))
        return paper, crit, found, UNRESOLVED
    return paper, crit, found, AGREES


def finding4(rows, vortex):
    paper = "Level 1: the rotor does not settle for all advance ratios below about 0.10."
    crit = ("every level-1 case with mu < 0.10 is not settled, every one with mu >= 0.15 is "
            "(the summary's settled: the two halves of the window agree within the "
            "variability and to twice the trim tolerances); needs cases on both sides.")
    return _unsteady_band(rows, 1, paper, crit, lambda m: m < LOW_MU,
                          {"below mu = 0.10": lambda m: m < LOW_MU,
                           "at mu >= 0.15": lambda m: m >= 0.15})


def finding5(rows, vortex):
    paper = "Level 0: unsteady only over an intermediate band, about 0.02 < mu < 0.10."
    crit = ("every level-0 case with 0.02 < mu < 0.10 is not settled, every one with mu <= "
            "0.02 or mu >= 0.15 is; needs cases in the band, at mu <= 0.02 and at mu >= 0.15. "
            "Cases at mu = 0.10 are not judged.")
    rows = [r for r in rows if not np.isclose(r["mu"], LOW_MU)]
    return _unsteady_band(rows, 0, paper, crit, lambda m: 0.02 < m < LOW_MU,
                          {"inside 0.02 < mu < 0.10": lambda m: 0.02 < m < LOW_MU,
                           "at mu <= 0.02": lambda m: m <= 0.02,
                           "at mu >= 0.15": lambda m: m >= 0.15})


def finding6(rows, vortex):
    paper = ("At low mu level 0's mean response is much smaller than level 1's: the freely "
             "convecting vortex is displaced from the rotor.")
    crit = ("at every mu < 0.10 with levels 0 and 1: |dCT/CT*(0)| < 0.5 |dCT/CT*(1)| and the "
            "level-0 core displacement at the hub sqrt(dy^2 + dz^2) > 0.05 R.")
    found, verdicts = [], []
    for sense in ("positive", "negative"):
        l0, l1 = _by_mu(_done(rows, 0, sense)), _by_mu(_done(rows, 1, sense))
        mus = [m for m in sorted(set(l0) & set(l1)) if m < LOW_MU]
        for m in mus:
            a, b = l0[m], l1[m]
            disp = float(np.hypot(a.get("core_dy_R", np.nan), a.get("core_dz_R", np.nan)))
            ok = abs(a["dCT_over_CT"]) < 0.5 * abs(b["dCT_over_CT"]) and disp > 0.05
            found.append(f"{sense} mu {m:g}: dCT/CT* level 0 {a['dCT_over_CT']:+.3f}, level 1 "
                         f"{b['dCT_over_CT']:+.3f}; core displaced {disp:.3f} R")
            verdicts.append(AGREES if ok else DISAGREES)
    if not verdicts:
        found.append("no mu < 0.10 with levels 0 and 1")
        verdicts.append(UNRESOLVED)
    return paper, crit, found, _combine(verdicts)


def finding7(rows, vortex):
    paper = ("Fig. 2: the isolated rotor (cyclic held fixed) shows a peak of lateral flapping "
             "at low mu that uniform inflow misses.")
    crit = ("the wake graph's |beta1s| has an interior maximum at 0 < mu < 0.15 and the "
            "uniform-inflow graph's has none there. Needs a Fig. 2 sweep (scenarios/fig2.toml) "
            "in this folder.")
    rs = [r for r in rows if r.get("status") == "done" and "trim_beta1s_deg" in r
          and r.get("graph", "").startswith("isolated")]
    if not rs:
        return paper, crit, ["this folder holds no Fig. 2 results (isolated-rotor graphs)"], \
            UNRESOLVED
    found, peaks = [], {}
    for g in sorted({r["graph"] for r in rs}):
        gr = sorted((r for r in rs if r["graph"] == g), key=lambda r: r["mu"])
        y = np.abs([r["trim_beta1s_deg"] for r in gr])
        i = int(np.argmax(y))
        interior = 0 < i < len(gr) - 1 and gr[i]["mu"] < 0.15
        peaks[g] = interior
        found.append(f"{g}: max |β1s| {y[i]:.2f}° at mu = {gr[i]['mu']:g}"
                     + (" (interior peak)" if interior else " (no interior peak)"))
    wake = [g for g in peaks if "uniform" not in g and "dynamic" not in g]
    uni = [g for g in peaks if "uniform" in g]
    if not wake or not uni:
        return paper, crit, found, UNRESOLVED
    ok = all(peaks[g] for g in wake) and not any(peaks[g] for g in uni)
    return paper, crit, found, AGREES if ok else DISAGREES


FINDINGS = [
    ("1. Level 3 against the analytic model", finding1),
    ("2. Level 2 against level 3", finding2),
    ("3. Levels 0 and 1 close to level 2 at high mu", finding3),
    ("4. Level 1 unsteady below mu ≈ 0.10", finding4),
    ("5. Level 0 unsteady only for 0.02 < mu < 0.10", finding5),
    ("6. Level 0's mean response much smaller than level 1's at low mu", finding6),
    ("7. The Fig. 2 lateral-flapping peak", finding7),
]


def _combine(verdicts):
    if not verdicts:
        return UNRESOLVED
    if DISAGREES in verdicts:
        return DISAGREES
    if UNRESOLVED in verdicts:
        return UNRESOLVED
    return AGREES


def evaluate(rows: list[dict], vortex: dict | None = None) -> list[dict]:
    out = []
    for title, fn in FINDINGS:
        paper, crit, found, verdict = fn(rows, vortex)
        out.append({"title": title, "paper": paper, "criterion": crit, "found": found,
                    "verdict": verdict})
    return out


# -- the document ---------------------------------------------------------------------------------

def _vortex_params(run: dict) -> dict | None:
    for c in (run or {}).get("cases", []):
        for p in c["resolved"]["params"].values():
            if "rc" in p and "vc" in p:
                return p
    return None


def summary_markdown(rows: list[dict], folders: Path | None = None) -> str:
    """The summary table; with ``folders`` (the report's folder) a first column gives each
    row's source folder relative to it."""
    head = ("| case | level | sense | μ | ΔC_T/C_T* | Δβ0 | Δβ1c | Δβ1s | var C_T/C_T* | "
            "var β1c | core dz (R) | window (revs) | settled | trimmed | status |")
    if folders is not None:
        head = "| folder " + head
    lines = [head, "|" + "|".join(["---"] * (head.count("|") - 1)) + "|"]
    for r in rows:
        if folders is not None:
            lines.append(f"| {_rel(r['source_dir'], folders)} ")
        else:
            lines.append("")
        if r.get("status") != "done":
            lines[-1] += (f"| {r['name']} | {r.get('level', '')} | {r.get('sense', '')} | "
                          f"{r.get('mu', '')} | | | | | | | | | | | {r.get('status')}"
                          + (f": {r.get('component')} t={r.get('t_fail')}: {r.get('error')}"
                             if r.get("status") == "failed" else "") + " |")
            continue
        lines[-1] += (
            f"| {r['name']} | {r.get('level', '')} | {r['sense']} | {r['mu']:g} | "
            f"{_fmt(r['dCT_over_CT'])} | {_fmt(r['dbeta0_deg'], '+.2f')} | "
            f"{_fmt(r['dbeta1c_deg'], '+.2f')} | {_fmt(r['dbeta1s_deg'], '+.2f')} | "
            f"{_fmt(r['var_CT_over_CT'], '.4f')} | {_fmt(r['var_beta1c_deg'], '.3f')} | "
            f"{_fmt(r.get('core_dz_R'), '+.3f')} | {window_span(r)} | "
            f"{'yes' if r['settled'] else 'no'} | "
            f"{'yes' if r.get('trim_converged') else 'no'} | done |")
    return "\n".join(lines)


def draw_figures(root: Path, rows: list[dict], vortex: dict | None, wanted=None,
                 suffix: str = "", introduce: dict | None = None) -> list[Path]:
    """The paper's figures the rows can fill (or those ``wanted`` names), as
    ``fig<N><suffix>.png`` in root. In a combined report ``wanted`` maps each figure to the
    source folders that want it, and a figure draws the rows of those folders only."""
    from orchestrator import figures as fg

    def want(name):
        return name in wanted if wanted else name not in ("transverse", "fig6")

    def of(name):
        if isinstance(wanted, dict):
            return [r for r in rows if r.get("source_dir") in wanted[name]]
        return rows

    out = []
    if want("fig3"):
        out.append(fg.figure_response(root / f"fig3{suffix}.png", of("fig3"), (2, 3),
                                      "Fig. 3: response to the vortex, levels 2 and 3",
                                      vortex=vortex))
    if want("fig4"):
        out.append(fg.figure_response(root / f"fig4{suffix}.png", of("fig4"), (0, 1),
                                      "Fig. 4: response to the vortex, levels 0 and 1",
                                      vortex=vortex, reference_level=2))
    if want("fig5"):
        out.append(fg.figure_response(root / f"fig5{suffix}.png", of("fig5"), (0, 1),
                                      "Fig. 5: long-period variability, levels 0 and 1",
                                      quantities=fg.VARIABILITY, analytic=False))
    if want("fig2"):
        out.append(fg.figure2(root / f"fig2{suffix}.png", of("fig2")))
    if want("fig6"):
        out.append(fg.figure6(root / f"fig6{suffix}.png", root, of("fig6")))
    if want("transverse"):
        out.append(fg.transverse_figure(root / f"transverse{suffix}.png", root,
                                        of("transverse"), (introduce or {}).get("axis_x")))
    return [p for p in out if p is not None]


SUMMARY_NOTE = ("Angles in degrees; Δ = mean over the window minus trim; var = std of the "
                "window's content below N/rev (its periodogram, orchestrator/results.py).")


def _figures_and_findings(root: Path, rows: list[dict], axes: list[str], vortex: dict | None,
                          wanted, introduce) -> tuple[list[Path], list[dict]]:
    """The figures (into root) and the findings of every combination of the row axes."""
    combos = sorted({tuple(r.get(a) for a in axes) for r in rows}, key=str) or [()]
    figs, findings = [], []
    for combo in combos:
        sub = [r for r in rows if tuple(r.get(a) for a in axes) == combo]
        label = ", ".join(f"{a} = {v}" for a, v in zip(axes, combo))
        suffix = "" if len(combos) == 1 else "_" + "_".join(
            str(v) if a == "variant" else f"{a.split('.')[-1]}{v}" for a, v in zip(axes, combo))
        figs += draw_figures(root, sub, vortex, wanted, suffix, introduce)
        for f in evaluate(sub, vortex):
            f["axes"] = label
            findings.append(f)
    return figs, findings


def _findings_markdown(findings: list[dict]) -> list[str]:
    lines = ["## Findings", "", "| finding | verdict |", "|---|---|"]
    for f in findings:
        lines.append(f"| {f['title']}{' (' + f['axes'] + ')' if f['axes'] else ''} | "
                     f"**{f['verdict']}** |")
    lines.append("")
    for f in findings:
        lines += [f"### {f['title']}{' (' + f['axes'] + ')' if f['axes'] else ''}: "
                  f"{f['verdict']}", "", f"*Paper:* {f['paper']}", "",
                  f"*Criterion:* {f['criterion']}", "", "*This run:*", ""]
        lines += [f"- {x}" for x in f["found"]]
        lines.append("")
    return lines


def write_report(root: Path) -> list[Path]:
    """Draw the figures and write REPORT.md from root/summary.json and root/run.json."""
    root = Path(root)
    rows = read_json(root / "summary.json") or []
    run = read_json(root / "run.json") or {}
    vortex = _vortex_params(run)
    figs, findings = _figures_and_findings(root, rows, list(run.get("axes") or {}), vortex,
                                           run.get("figures"), run.get("introduce"))
    from orchestrator.figures import redraw_histories

    figs += redraw_histories(root)
    done = sum(r.get("status") == "done" for r in rows)
    lines = [f"# Report: {run.get('description') or run.get('scenario', root.name)}", "",
             f"Generated {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')} "
             f"by `encounter plot` from `summary.json` ({done} of {len(rows)} cases done). "
             f"Scenario `{run.get('scenario', '?')}`, package {run.get('package_version', '?')}"
             f", git {run.get('git_commit') or 'n/a'}, code {run.get('code_version', '?')}.",
             "", "Verdicts are computed from the summary rows by orchestrator/report.py with the "
             "criterion quoted in each section; 'not resolved at this grid' means the run has "
             "no case that can decide the finding.", "", *_findings_markdown(findings),
             "## Figures", ""]
    for p in figs:
        if p.parent == root:
            lines.append(f"![{p.stem}]({p.name})")
    lines += ["", "Histories (measurement window shaded): " + ", ".join(
        f"[{p.parent.name}]({p.parent.name}/{p.name})" for p in figs if p.parent != root), "",
              "## Summary", "", summary_markdown(rows), "", SUMMARY_NOTE, ""]
    atomic_write_text(root / "REPORT.md", "\n".join(lines))
    atomic_write_json(root / "findings.json", findings)
    return [root / "REPORT.md", *figs]


# -- one report from several sweep folders --------------------------------------------------------

#: the figures a folder's report draws when its run.json names none (draw_figures' default)
DEFAULT_FIGURES = ("fig2", "fig3", "fig4", "fig5")
#: what makes two folders' vortices the same one (the rest of V's parameters is its grid, its
#: numerics and what varies per case: mu, sense, free)
VORTEX_IDENTITY = ("profile", "rc", "vc", "axis_x0", "axis_y0", "axis_z0", "axis_dx", "axis_dy",
                   "axis_dz")


def _trim_ct(run: dict):
    for c in run.get("cases", []):
        ct = c["resolved"].get("targets", {}).get("CT")
        if ct is not None:
            return ct
    return None


def _grid_h(run: dict, kind: str) -> str:
    """The grid_h values of the ``kind`` nodes over the folder's cases, e.g. '0.2'."""
    hs = set()
    for c in run.get("cases", []):
        for node, p in c["resolved"]["params"].items():
            if c.get("kinds", {}).get(node) == kind and "grid_h" in p:
                hs.add(float(p["grid_h"]))
    return ", ".join(f"{h:g}" for h in sorted(hs)) or "—"


def _row_ident(r: dict, axes: list[str]) -> tuple:
    return (r.get("level"), round(float(r["mu"]), 6) if r.get("mu") is not None else None,
            r.get("sense"), r.get("graph"), *(r.get(a) for a in axes))


def read_sources(dirs: list[Path], out: Path) -> list[dict]:
    """Each folder's summary.json rows and run.json, checked for one combined report: a
    UsageError (one line, naming the folders and the value) unless every folder is a sweep
    folder other than ``out`` (and not holding it), the folders trim to one C_T* and have one
    vortex, and no (level, mu, sense, graph, row axes) appears in two of them."""
    out_r = Path(out).resolve()
    sources = []
    for d in map(Path, dirs):
        rows, run = read_json(d / "summary.json"), read_json(d / "run.json")
        for name, doc, kind in (("summary.json", rows, list), ("run.json", run, dict)):
            if not isinstance(doc, kind):
                raise UsageError(f"{str(d)!r}: no readable {name} (not a sweep output folder)")
        if d.resolve() == out_r or d.resolve() in out_r.parents:
            where = "is" if d.resolve() == out_r else "is inside"
            raise UsageError(f"--out {str(out)!r} {where} the source folder {str(d)!r}: the "
                             f"combined report does not write into its sources")
        if any(d.resolve() == s["dir"].resolve() for s in sources):
            raise UsageError(f"{str(d)!r}: given twice")
        sources.append({"dir": d, "rows": rows, "run": run})
    for a, b in itertools.combinations(sources, 2):
        ca, cb = _trim_ct(a["run"]), _trim_ct(b["run"])
        if ca is not None and cb is not None and ca != cb:
            raise UsageError(f"{str(a['dir'])!r} and {str(b['dir'])!r} trim to different "
                             f"C_T*: {ca!r} and {cb!r}; their rows are not comparable")
        va, vb = _vortex_params(a["run"]), _vortex_params(b["run"])
        if va is None or vb is None:   # a folder without a vortex (Fig. 2) has nothing to differ
            continue
        for k in VORTEX_IDENTITY:
            if va.get(k) != vb.get(k):
                raise UsageError(f"{str(a['dir'])!r} and {str(b['dir'])!r} have different "
                                 f"vortices: {k} = {va.get(k)!r} and {vb.get(k)!r}; their rows "
                                 f"are not comparable")
    axes = list(dict.fromkeys(a for s in sources for a in (s["run"].get("axes") or {})))
    seen, keys = {}, {}
    for s in sources:
        for r in s["rows"]:
            ident = _row_ident(r, axes)
            if ident in seen and seen[ident] != s["dir"]:
                what = ", ".join(f"{k} = {v!r}" for k, v in zip(
                    ["level", "mu", "sense", "graph", *axes], ident))
                raise UsageError(f"{str(seen[ident])!r} and {str(s['dir'])!r} both hold the "
                                 f"case {what}: one of them must go")
            # the same configuration under other axis labels (an axis at its default value)
            key = r.get("key")
            if key and keys.get(key, s["dir"]) != s["dir"]:
                raise UsageError(f"{str(keys[key])!r} and {str(s['dir'])!r} both hold the "
                                 f"case {r.get('name')!r} (key {key}): one of them must go")
            seen[ident] = s["dir"]
            if key:
                keys[key] = s["dir"]
    return sources


def _rel(path: Path, out: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), Path(out).resolve())).as_posix()


def sources_markdown(sources: list[dict], out: Path) -> str:
    head = ("| folder | scenario | description | git commit | code version | cases done | "
            "W grid_h (R) | V grid_h (R) |")
    lines = [head, "|" + "|".join(["---"] * (head.count("|") - 1)) + "|"]
    for s in sources:
        run, rows, rel = s["run"], s["rows"], _rel(s["dir"], out)
        done = sum(r.get("status") == "done" for r in rows)
        lines.append(f"| [{rel}]({rel}/REPORT.md) | `{run.get('scenario', '?')}` | "
                     f"{run.get('description') or ''} | {run.get('git_commit') or 'n/a'} | "
                     f"{run.get('code_version', '?')} | {done} / {len(rows)} | "
                     f"{_grid_h(run, 'Wake')} | {_grid_h(run, 'Vortex')} |")
    return "\n".join(lines)


def write_merged_report(dirs: list[Path], out: Path) -> list[Path]:
    """Figures, REPORT.md and findings.json in ``out`` from the rows of several sweep folders
    together (read_sources checks that they can share a figure); every row keeps its folder
    (``source_dir``), the history links point into the folders, and nothing in them is
    written."""
    out = Path(out)
    sources = read_sources(dirs, out)
    rows = [{**r, "source_dir": str(s["dir"])} for s in sources for r in s["rows"]]
    runs = [s["run"] for s in sources]
    vortex = next((v for v in map(_vortex_params, runs) if v is not None), None)
    axes = list(dict.fromkeys(a for run in runs for a in (run.get("axes") or {})))
    wanted = {}
    for src in sources:
        for f in src["run"].get("figures") or DEFAULT_FIGURES:
            wanted.setdefault(f, set()).add(str(src["dir"]))
    introduce = next((run["introduce"] for run in runs if run.get("introduce")), None)
    figs, findings = _figures_and_findings(out, rows, axes, vortex, wanted, introduce)
    done = sum(r.get("status") == "done" for r in rows)
    lines = [f"# Report: {len(sources)} sweep folders together", "",
             f"Generated {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')} "
             f"by `encounter plot` from the `summary.json` of the folders below ({done} of "
             f"{len(rows)} cases done), every finding judged on their rows together.", "",
             "## Sources", "", sources_markdown(sources, out), "",
             "Verdicts are computed from the summary rows by orchestrator/report.py with the "
             "criterion quoted in each section; 'not resolved at this grid' means the folders "
             "hold no case that can decide the finding.", "", *_findings_markdown(findings),
             "## Figures", ""]
    lines += [f"![{p.stem}]({p.name})" for p in figs]
    lines.append("")
    for s in sources:
        hist = sorted(p / "history.png" for p in Path(s["dir"]).iterdir()
                      if p.is_dir() and not p.name.startswith(".")
                      and (p / "history.png").is_file())
        if hist:
            lines += [f"Histories of {_rel(s['dir'], out)} (measurement window shaded): "
                      + ", ".join(f"[{p.parent.name}]({_rel(p, out)})" for p in hist), ""]
    lines += ["## Summary", "", summary_markdown(rows, folders=out), "", SUMMARY_NOTE, ""]
    atomic_write_text(out / "REPORT.md", "\n".join(lines))
    atomic_write_json(out / "findings.json", findings)
    return [out / "REPORT.md", *figs]
