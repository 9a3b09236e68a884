"""Results of a case: the summary of its measurement window (DESIGN.md section 2), the summary
table and the summary plot. The files of a case and of a run are the sweep engine's
(orchestrator/sweep.py and store.py); the paper's figures and the history plots are
orchestrator/figures.py's.

Angles are radians in memory and degrees in every file (column names end in ``_deg``).

Summary of a case, all relative to the trimmed state (means over the last trim revolution):

- mean response: dCT/CT*, dbeta0, dbeta1c, dbeta1s, each the mean over the whole revolutions of
  the measurement window minus the trimmed value (CT relative to the trimmed CT);
- long-period variability (the paper's "frequencies lower than N per revolution"): the square
  root of the periodogram of the window (mean removed, rectangular window of R whole
  revolutions, frequency bins k / R per revolution) summed over the bins below N per revolution
  (``lowpass_std``). By Parseval this is the standard deviation of the window's content below
  N/rev: gain 1 for 1/R <= f < N/rev and 0 for f >= N/rev at the window's bins (every
  harmonic of 1/rev, every oscillation with a whole number of periods in the window); content
  between bins leaks into its neighbours by the Dirichlet kernel of the rectangular window
  (stated in ``variability_response``). CT relative to the trimmed CT;
- stationary and settled, from the means over the first and the last floor(R/2) whole
  revolutions of the window (whole revolutions: every harmonic of 1/rev averages out), their
  difference ``drift`` for CT/CT_trim, beta0, beta1c, beta1s: ``stationary`` when every
  |drift| <= max(variability, tolerance) (a linear ramp gives |drift| = sqrt(3) x its std, so a
  window that is mostly drift fails), ``settled`` when stationary and every |drift| <= 2 x
  tolerance (the window mean, which the half means straddle by |drift|/2, is known to the trim
  tolerance: ``settle_tol_ct`` relative, ``settle_tol_beta_deg``);
- vortex core (when V reports it): the displacement of the core centre at V's middle station
  from where it was when the vortex was introduced, mean over the window (core_dx_R, core_dy_R,
  core_dz_R, in R) and standard deviation of its vertical part (var_core_dz_R). Zero for a
  frozen vortex aligned with the flight path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from components.common.trim import TrimResult
from orchestrator.recording import Recorder
from orchestrator.store import atomic_path

SUMMARY_COLUMNS = [
    "graph", "level", "sense", "mu", "CT_trim", "theta0_deg", "theta1c_deg", "theta1s_deg",
    "dCT_over_CT", "dbeta0_deg", "dbeta1c_deg", "dbeta1s_deg",
    "var_CT_over_CT", "var_beta0_deg", "var_beta1c_deg", "var_beta1s_deg",
    "core_dx_R", "core_dy_R", "core_dz_R", "var_core_dz_R", "stationary", "settled",
    "drift_CT_over_CT", "drift_beta0_deg", "drift_beta1c_deg", "drift_beta1s_deg",
    "trimmed", "trim_converged", "trim_dCT", "trim_beta1c_deg", "trim_beta1s_deg",
    "trim_iterations",
    "settle_revs", "window_revs", "wall_s",
]


def lowpass_std(x: np.ndarray, steps_per_rev: int, n_blades: int) -> float:
    """Standard deviation of the content of ``x`` (a window of whole revolutions, evenly
    sampled) below N per revolution: sqrt(sum over the periodogram bins 0 < k < N R of
    2 |X_k|^2 / n^2), X = rfft(x - mean(x)), n samples, R = n / steps_per_rev revolutions
    (bin k is k / R per revolution). A sinusoid of amplitude A at a bin below N/rev gives
    A / sqrt(2); one at N/rev or above at a bin, and a constant, give 0."""
    x = np.asarray(x, dtype=float)
    n = x.size
    if n % steps_per_rev or n == 0:
        raise ValueError(f"lowpass_std: {n} samples are not whole revolutions of "
                         f"{steps_per_rev}")
    k_n = n_blades * (n // steps_per_rev)
    if 2 * k_n >= n:
        raise ValueError(f"lowpass_std: N/rev = {n_blades}/rev is not below the Nyquist "
                         f"frequency of {steps_per_rev} steps per revolution")
    spec = np.fft.rfft(x - x.mean())
    return float(np.sqrt(2.0 * np.sum(np.abs(spec[1:k_n]) ** 2)) / n)


def variability_response(window_revs: int, n_blades: int) -> str:
    """The response of ``lowpass_std`` in words, for the summary JSON and the docs."""
    k_n = n_blades * window_revs
    return (f"periodogram of the {window_revs}-revolution window (mean removed, rectangular "
            f"window), summed over bins k/{window_revs} per rev for 0 < k < {k_n}: gain 1 "
            f"from 1/{window_revs} per rev up to below {n_blades}/rev (N/rev), 0 at "
            f"and above {n_blades}/rev, exactly at the bins (every harmonic of 1/rev); a "
            f"sinusoid between bins leaks into its neighbours (Dirichlet kernel), and content "
            f"slower than the window appears as part of its trend (counted)")


#: the channels the stationarity test and the mean response are taken of
WINDOW_CHANNELS = ("CT", "beta0", "beta1c", "beta1s")


def window_stationarity(rec: Recorder, steps_per_rev: int, w0: int, window_revs: int,
                        ct_ref: float, settle_tol_ct: float = 0.002,
                        settle_tol_beta_deg: float = 0.02) -> dict:
    """The stationarity test of the window of ``window_revs`` whole revolutions from sample
    ``w0`` (module docstring): per channel of ``WINDOW_CHANNELS`` the drift (mean over the last
    floor(R/2) minus the first floor(R/2) revolutions) and the variability (``lowpass_std``),
    CT relative to ``ct_ref``, angles in degrees; ``stationary`` and ``settled``."""
    spr = steps_per_rev
    w1 = w0 + window_revs * spr
    if w0 < 0 or rec.n < w1:
        raise ValueError(f"window_stationarity: record has {rec.n} samples, the window needs "
                         f"samples {w0}..{w1}")
    half = window_revs // 2
    out = {"drift": {}, "var": {}}
    stationary = settled = True
    for name in WINDOW_CHANNELS:
        seg = rec.channel(name)[w0:w1]
        per_rev = seg.reshape(window_revs, spr).mean(axis=1)
        if name == "CT":
            scale, tol = 1.0 / ct_ref, settle_tol_ct
        else:
            scale, tol = float(np.degrees(1.0)), settle_tol_beta_deg
        drift = float((per_rev[-half:].mean() - per_rev[:half].mean()) * scale)
        var = lowpass_std(seg, spr, rec.n_blades) * scale
        out["drift"][name], out["var"][name] = drift, var
        stationary &= bool(abs(drift) <= max(var, tol))
        settled &= bool(abs(drift) <= 2.0 * tol)
    out["stationary"] = bool(stationary)
    out["settled"] = bool(stationary and settled)
    return out


def summarize(rec: Recorder, trim: TrimResult, steps_per_rev: int, settle_steps: int,
              window_revs: int, settle_tol_ct: float = 0.002,
              settle_tol_beta_deg: float = 0.02) -> dict:
    """The DESIGN.md section 2 measures over the window (see module docstring); the window
    starts ``settle_steps`` samples after the vortex was introduced."""
    spr = steps_per_rev
    w0 = settle_steps
    w1 = w0 + window_revs * spr
    if rec.n < w1:
        raise ValueError(f"summarize: record has {rec.n} samples, window needs {w1}")
    half = window_revs // 2
    out: dict = {"window_revs": window_revs,
                 "settle_revs": w0 // spr,
                 "window": f"revolutions {w0 // spr + 1}..{w1 // spr} after the vortex is "
                           f"introduced ({window_revs} whole revolutions)",
                 "variability_response": variability_response(window_revs, rec.n_blades),
                 "stationarity_test": (
                     f"drift = mean over the last {half} minus mean over the first {half} "
                     f"whole revolutions of the window; stationary: |drift| <= max("
                     f"variability, tolerance); settled: stationary and |drift| <= 2 x "
                     f"tolerance (CT/CT_trim {settle_tol_ct}, beta0/1c/1s "
                     f"{settle_tol_beta_deg} deg)")}
    test = window_stationarity(rec, spr, w0, window_revs, trim.CT, settle_tol_ct,
                               settle_tol_beta_deg)
    ref = {"CT": trim.CT, "beta0": trim.beta0, "beta1c": trim.beta1c, "beta1s": trim.beta1s}
    for name in WINDOW_CHANNELS:
        seg = rec.channel(name)[w0:w1]
        if name == "CT":
            key = "CT_over_CT"
            out["dCT_over_CT"] = float((seg.mean() - ref["CT"]) / ref["CT"])
        else:
            key = f"{name}_deg"
            out[f"d{name}_deg"] = float(np.degrees(seg.mean() - ref[name]))
        out[f"var_{key}"] = test["var"][name]
        out[f"drift_{key}"] = test["drift"][name]
    out["stationary"] = test["stationary"]
    out["settled"] = test["settled"]
    if rec.n_core:
        mid = rec.n_core // 2
        d = rec.core_displacement()[w0:w1, :, mid]
        out["core_dx_R"] = float(d[:, 0].mean())
        out["core_dy_R"] = float(d[:, 1].mean())
        out["core_dz_R"] = float(d[:, 2].mean())
        out["var_core_dz_R"] = float(d[:, 2].std())
        out["core_station"] = f"V's core station {mid + 1} of {rec.n_core} (the middle one)"
    return out


def window_span(row: dict) -> str:
    """The revolutions after the vortex was introduced that a summary row measured, "9-16"
    (empty for a row without them): with ``settle_max_revs`` they differ from case to case."""
    if row.get("settle_revs") in (None, "") or row.get("window_revs") in (None, ""):
        return ""
    s, w = int(row["settle_revs"]), int(row["window_revs"])
    return f"{s + 1}-{s + w}"


def format_summary_table(rows: list[dict]) -> str:
    """The summary as a text table; a case whose trim missed its tolerances says NOT trimmed
    with the achieved residuals, so its numbers are not read as results."""
    head = (f"{'graph':<16}{'sense':<9}{'mu':>6}{'dCT/CT*':>10}{'db0':>8}{'db1c':>8}"
            f"{'db1s':>8}{'varCT':>8}{'varb1c':>8}{'core_dz':>9} {'window':<9}{'trimmed':<8}"
            f"{'stat.':<6}settled")
    lines = [head, "-" * len(head)]
    untrimmed = []
    for r in rows:
        lines.append(f"{r['graph']:<16}{r['sense']:<9}{r['mu']:>6.3f}{r['dCT_over_CT']:>10.4f}"
                     f"{r['dbeta0_deg']:>8.3f}{r['dbeta1c_deg']:>8.3f}{r['dbeta1s_deg']:>8.3f}"
                     f"{r['var_CT_over_CT']:>8.4f}{r['var_beta1c_deg']:>8.3f}"
                     f"{r.get('core_dz_R', float('nan')):>9.3f} "
                     f"{window_span(r):<9}"
                     f"{'yes' if r.get('trimmed', True) else 'NOT':<8}"
                     f"{'yes' if r.get('stationary', True) else 'no':<6}"
                     f"{'yes' if r['settled'] else 'no'}")
        if not r.get("trimmed", True):
            untrimmed.append(f"  NOT trimmed: {r['graph']} mu={r['mu']:g} {r['sense']}: "
                             f"CT/CT*-1 = {r['trim_dCT']:+.4f}, beta1c = "
                             f"{r['trim_beta1c_deg']:+.3f} deg, beta1s = "
                             f"{r['trim_beta1s_deg']:+.3f} deg after {r['trim_iterations']} "
                             f"iterations (not a result)")
    lines.extend(untrimmed)
    lines.append("angles in degrees; d* = mean over the window minus trim; var* = std of the "
                 "window's content below N/rev (periodogram); stat. = the two halves of the "
                 "window agree within the variability; settled = stationary and the window "
                 "mean known to the trim tolerance; core_dz = mean vertical displacement of "
                 "the vortex core at V's middle station (R); window = the revolutions after "
                 "the vortex was introduced that were measured")
    return "\n".join(lines)


# -- plots -------------------------------------------------------------------------------------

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
        # cases that are not results: trim missed (red x), window not settled (open ring)
        for flag, style in (("trimmed", dict(marker="x", color="red", ms=9, mew=1.5)),
                            ("settled", dict(marker="o", mfc="none", color="0.4", ms=10))):
            bad = [r for r in rows if not r.get(flag, True)]
            if bad:
                ax.plot([r["mu"] for r in bad], [r.get(key, np.nan) for r in bad], ls="none",
                        label=f"not {flag}", **style)
        ax.set_xlabel("mu")
        ax.set_ylabel(label)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
