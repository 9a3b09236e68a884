"""The summary measures of DESIGN.md section 2 on synthetic signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from components.common.trim import TrimResult
from orchestrator.recording import Recorder
from orchestrator.results import summarize, trailing_moving_average


class FakeMaster:
    def __init__(self, n_blades):
        self.t = 0.0
        self.nodes = {"A": type("N", (), {"out_view": {}})()}
        self.nb = n_blades


def synthetic(spr=36, revs=8, nb=3, mean_shift=0.05, nrev=0.3, slow=0.02):
    ct0 = 0.00449
    n = spr * revs
    t = np.arange(1, n + 1) * 2 * np.pi / spr
    rec = Recorder(n, "A", nb)
    rec.n = n
    rec.t[:] = t
    # CT: trim + mean shift + an N/rev ripple + a slow (1/8 per rev) oscillation
    ct = ct0 * (1 + mean_shift + nrev * np.sin(nb * t) + slow * np.sin(t / 8))
    rec.scalars[:, Recorder.SCALARS.index("CT")] = ct
    rec.scalars[:, Recorder.SCALARS.index("beta1c")] = np.radians(1.0) + np.radians(
        0.5) * np.sin(2 * nb * t)
    trim = TrimResult((0, 0, 0), ct0, 0.0, 0.0, 0.0, True, 1)
    return rec, trim, t


def test_moving_average_removes_blade_passage_harmonics():
    spr, nb = 36, 3
    t = np.arange(400) * 2 * np.pi / spr
    for h in (1, 2, 3):   # N, 2N, 3N per revolution vanish exactly over one passage
        f = trailing_moving_average(np.sin(h * nb * t + 0.3), spr // nb)
        assert np.nanmax(np.abs(f)) < 1e-12


def test_summary_means_and_variability():
    spr, revs, nb = 36, 9, 3
    rec, trim, t = synthetic(spr, revs, nb)
    s = summarize(rec, trim, spr, settle_steps=spr, window_revs=revs - 1)
    t = t[spr:]
    # mean over whole revolutions: the N/rev ripple averages out exactly; the slow term
    # contributes its window mean 0.02 * mean(sin(t/8)) over the window
    slow_mean = 0.02 * np.mean(np.sin(t / 8))
    assert s["dCT_over_CT"] == pytest.approx(0.05 + slow_mean, rel=1e-9)
    assert s["dbeta1c_deg"] == pytest.approx(1.0, abs=1e-9)
    # variability: only the slow term survives the blade-passage filter. The window is one
    # full period of sin(t/8), so its std is 0.02/sqrt(2) times the gain of a boxcar of width
    # T = 2 pi/N at frequency 1/8: sin(x)/x with x = T/16 (= 0.99715)
    x = (2 * np.pi / nb) / 16
    ref = 0.02 / np.sqrt(2) * np.sin(x) / x
    assert s["var_CT_over_CT"] == pytest.approx(ref, rel=1e-3)
    assert s["var_beta1c_deg"] < 1e-9   # 2N/rev content removed entirely
    assert s["settled"] is False         # per-rev means of CT wander by ~1 %
    assert s["filter_steps"] == 12


def test_settled_when_steady():
    rec, trim, _ = synthetic(slow=0.0)
    s = summarize(rec, trim, 36, 36, 7)
    assert s["settled"] is True


def test_core_displacement_summary_and_plots(tmp_path):
    # V's middle station (2 of 3) sinks linearly, dz = -0.01 t, from z0 = 0.1 where the vortex
    # was introduced, and sways dy = 0.02 sin(t): over the window of whole revolutions the mean
    # of sin is 0 and the mean of t is the window's mid time.
    from orchestrator.results import format_summary_table, plot_history, plot_summary

    spr, revs, nb = 36, 9, 3
    rec, trim, t = synthetic(spr, revs, nb)
    rec2 = Recorder(len(t), "A", nb, vortex="V", n_core=3)
    rec2.n, rec2.t[:], rec2.scalars[:] = rec.n, rec.t, rec.scalars
    rec2.core0[:] = [[-1.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.1, 0.1, 0.1]]
    rec2.core[:, 0] = [-1.0, 0.0, 1.0]  # stations along x: no displacement along the axis
    rec2.core[:, 1, 1] = 0.02 * np.sin(t)
    rec2.core[:, 2, 1] = 0.1 - 0.01 * t
    s = summarize(rec2, trim, spr, settle_steps=spr, window_revs=revs - 1)
    tw = t[spr:]
    assert s["core_dz_R"] == pytest.approx(-0.01 * tw.mean(), rel=1e-12)
    assert s["core_dy_R"] == pytest.approx(0.0, abs=1e-12)
    assert s["core_dx_R"] == 0.0
    assert s["var_core_dz_R"] == pytest.approx(0.01 * tw.std(), rel=1e-12)
    row = {"graph": "level0", "sense": "positive", "mu": 0.05, **s}
    assert f"{s['core_dz_R']:.3f}" in format_summary_table([row])
    plot_history(tmp_path / "h.png", rec2, "test", t_intro=0.0)
    plot_summary(tmp_path / "s.png", [row, dict(row, mu=0.1)])
    assert (tmp_path / "h.png").stat().st_size > 10_000
    assert (tmp_path / "s.png").stat().st_size > 10_000
