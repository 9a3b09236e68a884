"""Results of a run: the per-case summary (DESIGN.md section 2), the CSV/JSON writers and the
plots, and the files of a case and of a run (orchestrator/protocol.py calls them).

Angles are radians in memory and degrees in every file (column names end in ``_deg``).

Summary of a case, all relative to the trimmed state (means over the last trim revolution):

- mean response: dCT/CT*, dbeta0, dbeta1c, dbeta1s, each the mean over the whole revolutions of
  the measurement window minus the trimmed value (CT relative to the trimmed CT);
- long-period variability: the signal is first filtered by a trailing moving average over one
  blade passage (2 pi / N, i.e. steps_per_rev / N samples), which removes content at and above
  N per revolution; the variability is the standard deviation of the filtered signal over the
  window (CT relative to the trimmed CT);
- settled: True when the per-revolution means over the window stay within the trim tolerances
  (std of per-revolution means of CT/CT_trim below ``settle_tol_ct`` and of each flap
  coefficient below ``settle_tol_beta_deg``);
- vortex core (when V reports it): the displacement of the core centre at V's middle station
  from where it was when the vortex was introduced, mean over the window (core_dx_R, core_dy_R,
  core_dz_R, in R) and standard deviation of its vertical part (var_core_dz_R). Zero for a
  frozen vortex aligned with the flight path.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from components.common.trim import TrimResult
from orchestrator.recording import Recorder

SUMMARY_COLUMNS = [
    "graph", "level", "sense", "mu", "CT_trim", "theta0_deg", "theta1c_deg", "theta1s_deg",
    "dCT_over_CT", "dbeta0_deg", "dbeta1c_deg", "dbeta1s_deg",
    "var_CT_over_CT", "var_beta0_deg", "var_beta1c_deg", "var_beta1s_deg",
    "core_dx_R", "core_dy_R", "core_dz_R", "var_core_dz_R", "settled",
    "trim_converged", "trim_iterations", "window_revs", "filter_steps", "wall_s",
]


def trailing_moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Mean of the last ``width`` samples ending at each index (NaN before there are enough)."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    out = np.full(x.shape, np.nan)
    out[width - 1:] = (c[width:] - c[:-width]) / width
    return out

def summarize(rec: Recorder, trim: TrimResult, steps_per_rev: int, settle_steps: int,
              window_revs: int, settle_tol_ct: float = 0.002,
              settle_tol_beta_deg: float = 0.02) -> dict:
    """The DESIGN.md section 2 measures over the window (see module docstring)."""
    spr = steps_per_rev
    w0 = settle_steps
    w1 = w0 + window_revs * spr
    if rec.n < w1:
        raise ValueError(f"summarize: record has {rec.n} samples, window needs {w1}")
    width = max(1, int(round(spr / rec.n_blades)))
    out: dict = {"window_revs": window_revs, "filter_steps": width,
                 "window": f"revolutions {w0 // spr + 1}..{w1 // spr} after the vortex is "
                           f"introduced ({window_revs} whole revolutions)",
                 "filter": f"trailing moving average over one blade passage 2*pi/N "
                           f"({width} steps of {spr} per revolution)"}
    ct = rec.channel("CT")
    ref = {"CT": trim.CT, "beta0": trim.beta0, "beta1c": trim.beta1c, "beta1s": trim.beta1s}
    rev_std = {}
    for name in ("CT", "beta0", "beta1c", "beta1s"):
        x = ct if name == "CT" else rec.channel(name)
        seg = x[w0:w1]
        filt = trailing_moving_average(x[:w1], width)[w0:w1]
        per_rev = seg.reshape(window_revs, spr).mean(axis=1)
        if name == "CT":
            out["dCT_over_CT"] = (seg.mean() - ref["CT"]) / ref["CT"]
            out["var_CT_over_CT"] = float(np.nanstd(filt) / ref["CT"])
            rev_std[name] = float(np.std(per_rev) / ref["CT"])
        else:
            out[f"d{name}_deg"] = float(np.degrees(seg.mean() - ref[name]))
            out[f"var_{name}_deg"] = float(np.degrees(np.nanstd(filt)))
            rev_std[name] = float(np.degrees(np.std(per_rev)))
    out["dCT_over_CT"] = float(out["dCT_over_CT"])
    out["settled"] = bool(rev_std["CT"] < settle_tol_ct and all(
        rev_std[b] < settle_tol_beta_deg for b in ("beta0", "beta1c", "beta1s")))
    out["settle_criterion"] = (f"std over the window of per-revolution means: CT/CT_trim < "
                               f"{settle_tol_ct}, beta0/1c/1s < {settle_tol_beta_deg} deg")
    out["per_rev_std"] = rev_std
    if rec.n_core:
        mid = rec.n_core // 2
        d = rec.core_displacement()[w0:w1, :, mid]
        out["core_dx_R"] = float(d[:, 0].mean())
        out["core_dy_R"] = float(d[:, 1].mean())
        out["core_dz_R"] = float(d[:, 2].mean())
        out["var_core_dz_R"] = float(d[:, 2].std())
        out["core_station"] = f"V's core station {mid + 1} of {rec.n_core} (the middle one)"
    return out


def write_summary_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()
                        if k in SUMMARY_COLUMNS})


def write_json(path: Path, data) -> None:
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        return str(o)

    Path(path).write_text(json.dumps(data, indent=2, default=default) + "\n")


def format_summary_table(rows: list[dict]) -> str:
    head = (f"{'graph':<16}{'sense':<9}{'mu':>6}{'dCT/CT*':>10}{'db0':>8}{'db1c':>8}"
            f"{'db1s':>8}{'varCT':>8}{'varb1c':>8}{'core_dz':>9} settled")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['graph']:<16}{r['sense']:<9}{r['mu']:>6.3f}{r['dCT_over_CT']:>10.4f}"
                     f"{r['dbeta0_deg']:>8.3f}{r['dbeta1c_deg']:>8.3f}{r['dbeta1s_deg']:>8.3f}"
                     f"{r['var_CT_over_CT']:>8.4f}{r['var_beta1c_deg']:>8.3f}"
                     f"{r.get('core_dz_R', float('nan')):>9.3f} "
                     f"{'yes' if r['settled'] else 'no'}")
    lines.append("angles in degrees; d* = mean over the window minus trim; var* = std over the "
                 "window after a moving average over one blade passage; core_dz = mean "
                 "vertical displacement of the vortex core at V's middle station (R)")
    return "\n".join(lines)


# -- plots -------------------------------------------------------------------------------------

def plot_history(path: Path, rec: Recorder, title: str, t_intro: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    disp = rec.core_displacement() if rec.n_core else None
    moving = disp is not None and bool(np.any(disp))
    fig, axes = plt.subplots(3 if moving else 2, 1, figsize=(8, 8.5 if moving else 6),
                             sharex=True)
    revs = rec.t[:rec.n] / (2 * np.pi)
    axes[0].plot(revs, rec.channel("CT"), lw=0.8)
    axes[0].set_ylabel("C_T")
    for name in ("beta0", "beta1c", "beta1s"):
        axes[1].plot(revs, np.degrees(rec.channel(name)), lw=0.8, label=name)
    axes[1].set_ylabel("flap (deg)")
    axes[1].legend(loc="best", fontsize=8)
    if moving:
        for k in range(rec.n_core):
            color = None
            for c, style in ((2, "-"), (1, "--"), (0, ":")):
                if np.any(disp[:, c, k]):
                    line, = axes[2].plot(revs, disp[:, c, k], lw=0.9, ls=style, color=color,
                                         label=f"d{'xyz'[c]}, station {k + 1}")
                    color = line.get_color()
        axes[2].set_ylabel("vortex core displacement (R)")
        axes[2].legend(loc="best", fontsize=7, ncol=2)
    axes[-1].set_xlabel("revolutions")
    if t_intro is not None:
        for ax in axes:
            ax.axvline(t_intro / (2 * np.pi), color="k", ls=":", lw=0.8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_summary(path: Path, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    quantities = [("dCT_over_CT", "dCT/CT*"), ("dbeta0_deg", "dbeta0 (deg)"),
                  ("dbeta1c_deg", "dbeta1c (deg)"), ("dbeta1s_deg", "dbeta1s (deg)"),
                  ("var_CT_over_CT", "var CT/CT*"), ("var_beta1c_deg", "var beta1c (deg)")]
    if any("core_dz_R" in r for r in rows):
        quantities += [("core_dy_R", "core dy, middle station (R)"),
                       ("core_dz_R", "core dz, middle station (R)"),
                       ("var_core_dz_R", "var core dz (R)")]
    n_rows = len(quantities) // 3
    fig, axes = plt.subplots(n_rows, 3, figsize=(12, 3 * n_rows))
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["graph"], r["sense"]), []).append(r)
    for ax, (key, label) in zip(axes.ravel(), quantities):
        for (g, s), rs in sorted(groups.items()):
            rs = sorted(rs, key=lambda r: r["mu"])
            ax.plot([r["mu"] for r in rs], [r.get(key, np.nan) for r in rs],
                    "o-" if s == "positive" else "s--", ms=4, label=f"{g} {s}")
        ax.set_xlabel("mu")
        ax.set_ylabel(label)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- the files of a case and of a run ------------------------------------------------------------

def write_case(d: Path, res, output, title: str) -> None:
    """history.csv, case.json and history.png of one case (``res``: a protocol.CaseResult;
    ``output``: the run's OutputSpec)."""
    if output.history:
        res.recorder.write_csv(d / "history.csv")
    write_json(d / "case.json", res.meta)
    if output.plots:
        plot_history(d / "history.png", res.recorder, title, res.t_intro)


def write_run_header(out: Path, cfg) -> None:
    """run.json: the run file as given and the connections of every graph."""
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "run.json", {"source": cfg.source, "run_file": cfg.raw,
                                  "graphs": {g.name: g.summary_lines() for g in cfg.graphs}})


def write_run_summary(out: Path, rows: list[dict], plots: bool, final: bool = False) -> None:
    """summary.csv of the cases so far; at the end also summary.json and summary.png."""
    write_summary_csv(out / "summary.csv", rows)
    if final:
        write_json(out / "summary.json", rows)
        if plots:
            plot_summary(out / "summary.png", rows)
