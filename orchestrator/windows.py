"""``encounter windows CASE``: the measurement window moved along a case's history.

A case's summary is one window: ``window_revs`` whole revolutions after the settle. A long run
(a long ``window_revs``, or ``settle_max_revs``) holds many windows, and how their means move
along the history says what the summary's single window cannot: whether the response has a
stationary state at all, how long the transient before it is, and how far one window of a given
length is from another (docs/convergence.md, "Settling until the window is stationary").

For each window length R asked for, and each start S = 0, K, 2K, ... revolutions after the
vortex was introduced (K: ``--every``, default R) whose window lies in the history, this
computes exactly what the summary computes for a window from S (orchestrator/results.py
``summarize``: the mean response, the variability below N/rev, the drift of the two halves,
stationary and settled, the core displacement at V's middle station), from the case's
``history.csv`` and ``case.json`` alone (trim means, tolerances, steps per revolution), so the
row at the case's own settle is its summary (to the 12 digits of the CSV; the core
displacement is taken from the first recorded sample, one step after the introduction, as
history.png does, where the summary takes it from the introduction itself). A case that
failed or was stopped after the introduction keeps its history and a case.json without a
summary (orchestrator/sweep.py ``_partial_history``): its windows are those its history holds.

Written into the case folder: ``windows_<R>rev.csv`` and ``windows.png`` (the window means of
C_T, beta1c, beta1s against the window's start, stationary windows filled). Printed: the table
and, per length, the spread (min, max, standard deviation) of the non-overlapping windows'
means from the first stationary window on, or from the start when none is.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from components.common.trim import TrimResult
from orchestrator.errors import UsageError
from orchestrator.recording import Recorder
from orchestrator.results import summarize
from orchestrator.store import atomic_path

#: (summary column, label, format) of the table and the csv, in order
WINDOW_COLUMNS = [("dCT_over_CT", "ΔC_T/C_T*", "+.4f"), ("dbeta0_deg", "Δβ0", "+.3f"),
                  ("dbeta1c_deg", "Δβ1c", "+.3f"), ("dbeta1s_deg", "Δβ1s", "+.3f"),
                  ("var_CT_over_CT", "var C_T", ".4f"), ("var_beta1c_deg", "var β1c", ".3f"),
                  ("var_beta1s_deg", "var β1s", ".3f"),
                  ("drift_CT_over_CT", "drift C_T", "+.4f"),
                  ("drift_beta1c_deg", "drift β1c", "+.3f"),
                  ("drift_beta1s_deg", "drift β1s", "+.3f"),
                  ("core_dy_R", "core dy", "+.3f"), ("core_dz_R", "core dz", "+.3f")]
#: the means whose spread over the windows is printed
SPREAD_COLUMNS = ("dCT_over_CT", "dbeta1c_deg", "dbeta1s_deg")


def _trim_of(meta: dict) -> TrimResult:
    t = meta["trim"]
    return TrimResult(controls=tuple(np.radians(t["controls_deg"])), CT=t["CT"],
                      beta0=t["beta0"], beta1c=t["beta1c"], beta1s=t["beta1s"],
                      converged=bool(t["converged"]), iterations=len(t.get("iterations", [])))


def window_rows(rec: Recorder, trim: TrimResult, steps_per_rev: int, window_revs: int,
                every_revs: int, tol_ct: float, tol_beta_deg: float) -> list[dict]:
    """The summary of every window of ``window_revs`` revolutions starting at 0, every_revs,
    2 every_revs, ... revolutions into the record that fits in it; each row has ``start_revs``
    besides the summary's keys."""
    if window_revs < 2:
        raise UsageError(f"window length {window_revs} revolutions: the stationarity test "
                         f"needs at least 2 (two halves)")
    if every_revs < 1:
        raise UsageError(f"--every {every_revs}: give a whole number of revolutions >= 1")
    have = rec.n // steps_per_rev
    if have < window_revs:
        raise UsageError(f"window length {window_revs} revolutions: the history holds "
                         f"{have} whole revolutions after the vortex was introduced")
    rows = []
    for start in range(0, have - window_revs + 1, every_revs):
        s = summarize(rec, trim, steps_per_rev, start * steps_per_rev, window_revs, tol_ct,
                      tol_beta_deg)
        rows.append({"start_revs": start, **s})
    return rows


def spread(rows: list[dict], window_revs: int) -> dict:
    """The non-overlapping windows from the first stationary one on (or from the first window
    when none is): how many, from which start, and the min, max and standard deviation of
    each of ``SPREAD_COLUMNS`` over them."""
    first = next((r["start_revs"] for r in rows if r["stationary"]), None)
    start0 = rows[0]["start_revs"] if first is None else first
    picked, nxt = [], start0
    for r in rows:
        if r["start_revs"] >= nxt:
            picked.append(r)
            nxt = r["start_revs"] + window_revs
    out = {"first_stationary": first, "from": start0, "n": len(picked)}
    for c in SPREAD_COLUMNS:
        v = np.array([r[c] for r in picked])
        out[c] = (float(v.min()), float(v.max()), float(v.std(ddof=1)) if v.size > 1
                  else float("nan"))
    return out


def case_windows(case_dir: Path, window_revs: list[int] | None = None,
                 every_revs: int | None = None) -> tuple[dict, dict[int, list[dict]]]:
    """The case's metadata and, per window length (default: the case's own), its window rows
    (``window_rows``; ``every_revs`` defaults to each length)."""
    from orchestrator.figures import read_history

    case_dir = Path(case_dir)
    hist, meta_path = case_dir / "history.csv", case_dir / "case.json"
    for p in (meta_path, hist):
        if not p.is_file():
            raise UsageError(f"{p} does not exist: give the folder of a case that ran past "
                             f"the introduction of the vortex (done, or failed or stopped "
                             f"after it: it holds case.json and history.csv; [output] history "
                             f"= true)")
    meta = json.loads(meta_path.read_text())
    res = meta.get("resolved", {})
    spr = int(meta["steps_per_rev"])
    targets = res.get("targets", {})
    tol_ct = float(targets.get("tol_ct", 0.002))
    tol_beta_deg = float(np.degrees(targets.get("tol_beta", np.radians(0.02))))
    rec = Recorder.from_history(read_history(hist), float(meta["t_intro"]))
    own = meta["summary"]["window_revs"] if "summary" in meta else res["time"]["window_revs"]
    lengths = window_revs or [int(own)]
    trim = _trim_of(meta)
    tables = {r: window_rows(rec, trim, spr, r, every_revs or r, tol_ct, tol_beta_deg)
              for r in lengths}
    return meta, tables


def format_windows(name: str, meta: dict, tables: dict[int, list[dict]]) -> str:
    s = meta.get("summary", {})
    if "partial" in meta:
        p = meta["partial"]
        what = "failed" if p.get("status") == "failed" else "was stopped"
        lines = [f"{name}: the case {what} before its window was complete (t = "
                 f"{p.get('t_fail', p.get('t_reached', float('nan'))):.6g}"
                 + (f": {p['error']}" if "error" in p else "")
                 + "); its history up to there"]
    else:
        lines = [f"{name}: the case's own window starts {s.get('settle_revs')} revolutions "
                 f"after the vortex was introduced ({s.get('window_revs')} revolutions, "
                 f"stationary {s.get('stationary')})"]
    for length, rows in tables.items():
        head = ["start", *[lab for _, lab, _ in WINDOW_COLUMNS], "stationary", "settled"]
        lines += ["", f"windows of {length} revolutions (start: revolutions after the vortex "
                      f"was introduced; angles in degrees, core displacement in R):",
                  "  ".join(head)]
        for r in rows:
            cells = [f"{r['start_revs']:5d}"]
            for c, _, fmt in WINDOW_COLUMNS:
                cells.append(format(r[c], fmt) if c in r else "—")
            cells += [str(r["stationary"]), str(r["settled"])]
            lines.append("  ".join(cells))
        sp = spread(rows, length)
        where = (f"from the first stationary window (start {sp['first_stationary']})"
                 if sp["first_stationary"] is not None else
                 f"none stationary; from start {sp['from']}")
        parts = [f"{c} {sp[c][0]:+.4f}..{sp[c][1]:+.4f}"
                 + (f" (std {sp[c][2]:.4f})" if sp["n"] > 1 else "") for c in SPREAD_COLUMNS]
        lines.append(f"  {sp['n']} non-overlapping windows {where}: " + ", ".join(parts))
    return "\n".join(lines)


def write_windows(case_dir: Path, meta: dict, tables: dict[int, list[dict]],
                  plot: bool = True) -> list[Path]:
    """``windows_<R>rev.csv`` per length and ``windows.png`` into the case folder."""
    out = []
    for length, rows in tables.items():
        path = case_dir / f"windows_{length}rev.csv"
        cols = ["start_revs", *[c for c, _, _ in WINDOW_COLUMNS if c in rows[0]],
                "stationary", "settled"]
        with atomic_path(path) as tmp, open(tmp, "w") as f:
            f.write(",".join(cols) + "\n")
            for r in rows:
                f.write(",".join(str(r[c]) for c in cols) + "\n")
        out.append(path)
    if plot:
        out.append(plot_windows(case_dir / "windows.png", case_dir.resolve().name, meta, tables))
    return out


def plot_windows(path: Path, title: str, meta: dict, tables: dict[int, list[dict]]) -> Path:
    """The window means of C_T, beta1c and beta1s against the revolutions each window spans,
    a horizontal bar per window (filled marker at its middle when stationary), the case's own
    window shaded."""
    from orchestrator.figures import _plt, _save

    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    labels = ("C_T / C_T* − 1 (window mean)", "Δβ1c (deg)", "Δβ1s (deg)")
    for k, (length, rows) in enumerate(tables.items()):
        color = f"C{k}"
        for ax, c in zip(axes, SPREAD_COLUMNS):
            for r in rows:
                a, b = r["start_revs"], r["start_revs"] + length
                ax.plot([a, b], [r[c]] * 2, color=color, lw=1.0, alpha=0.6)
                ax.plot((a + b) / 2, r[c], "o", color=color, ms=3.5,
                        mfc=color if r["stationary"] else "white")
        axes[0].plot([], [], "-o", color=color, ms=3.5, label=f"{length}-revolution windows")
    s = meta.get("summary", {})
    if "settle_revs" in s:
        for ax in axes:
            ax.axvspan(s["settle_revs"], s["settle_revs"] + s["window_revs"], color="0.9",
                       zorder=0)
    for ax, lab in zip(axes, labels):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].plot([], [], "o", color="k", mfc="white", ms=3.5, label="not stationary")
    axes[0].plot([], [], "o", color="k", ms=3.5, label="stationary")
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("revolutions after the vortex was introduced (shaded: the case's "
                        "own window)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "windows", help="move the measurement window along a done case's history",
        description="The summary of every window of R revolutions along a done case's "
                    "history (what the summary computes for its one window): where the "
                    "response becomes stationary and how far windows are from each other. "
                    "Writes windows_<R>rev.csv and windows.png into each case folder.")
    p.add_argument("cases", nargs="+", type=Path, help="case folders (hold case.json and "
                                                       "history.csv)")
    p.add_argument("--window-revs", type=int, nargs="+", metavar="R",
                   help="window lengths in revolutions (default: the case's own)")
    p.add_argument("--every", type=int, metavar="K",
                   help="a window every K revolutions (default: each window's length)")
    p.add_argument("--no-plot", action="store_true", help="no windows.png")
    p.set_defaults(func=cli_windows)


def cli_windows(args) -> int:
    from orchestrator import console

    for d in args.cases:
        meta, tables = case_windows(d, args.window_revs, args.every)
        console.say(format_windows(d.resolve().name, meta, tables))
        paths = write_windows(d, meta, tables, plot=not args.no_plot)
        console.say(f"encounter windows: {', '.join(str(p) for p in paths)}")
    return 0
