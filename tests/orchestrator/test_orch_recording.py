"""The summary measures of DESIGN.md section 2 on synthetic signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from components.common.trim import TrimResult
from orchestrator.recording import Recorder
from orchestrator.results import lowpass_std, summarize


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


def test_lowpass_std_known_answers():
    # Parseval: a sinusoid of amplitude A at a bin of the window (k / R per revolution) below
    # N/rev has std A / sqrt(2), all of it counted; at N/rev and above (bins >= N R) nothing is
    # counted; a constant has no variability.
    spr, nb, revs = 36, 3, 8
    t = np.arange(spr * revs) * 2 * np.pi / spr
    for f in (1 / 8, 0.5, 1.0, 2.0, 2.875):      # per revolution: bins 1, 4, 8, 16, 23 < 24
        for a in (1.0, 0.3):
            x = 5.0 + a * np.sin(f * t + 0.7)
            assert lowpass_std(x, spr, nb) == pytest.approx(a / np.sqrt(2), rel=1e-12), f
    for f in (3.0, 3.125, 6.0, 9.0, 17.0):       # N/rev, above, its harmonics
        assert lowpass_std(np.sin(f * t + 0.2), spr, nb) < 1e-13, f
    assert lowpass_std(np.full(t.size, 4.2), spr, nb) == 0.0
    # content above N/rev on top of a slow sinusoid does not change it
    x = 0.1 * np.sin(t / 4) + 0.5 * np.sin(3 * t) + 0.2 * np.cos(7 * t)
    assert lowpass_std(x, spr, nb) == pytest.approx(0.1 / np.sqrt(2), rel=1e-12)


def test_lowpass_std_refuses_partial_revolutions():
    with pytest.raises(ValueError, match="whole revolutions"):
        lowpass_std(np.zeros(50), 36, 3)
    with pytest.raises(ValueError, match="Nyquist"):
        lowpass_std(np.zeros(48), 8, 4)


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
    # variability: the window is one full period of sin(t/8) (bin 1), counted whole: its std
    # 0.02 / sqrt(2); the N/rev ripple and the 2N/rev flap content are removed entirely
    assert s["var_CT_over_CT"] == pytest.approx(0.02 / np.sqrt(2), rel=1e-9)
    assert s["var_beta1c_deg"] < 1e-12
    # halves: the window is t in (2 pi, 18 pi], the phase of sin(t/8) from pi/4 to 9 pi/4; the
    # samples sit at the ends of the steps, so the half means are those of the phase shifted by
    # half a step, d = (2 pi / 36) / 16: 2 cos(pi/4 + d) / pi and its negative, drift
    # -0.02 x 4 cos(pi/4 + d) / pi = -0.0178, beyond the variability 0.0141: neither
    # stationary nor settled
    d = 2 * np.pi / spr / 16
    assert s["drift_CT_over_CT"] == pytest.approx(-0.08 * np.cos(np.pi / 4 + d) / np.pi,
                                                  rel=1e-4)
    assert s["stationary"] is False and s["settled"] is False
    assert "filter_steps" not in s and "0 < k < 24" in s["variability_response"]


def test_settled_when_steady():
    rec, trim, _ = synthetic(slow=0.0)
    s = summarize(rec, trim, 36, 36, 7)
    assert s["stationary"] is True and s["settled"] is True
    assert s["drift_CT_over_CT"] == pytest.approx(0.0, abs=1e-12)


def test_a_large_fluctuation_with_whole_periods_in_each_half_is_settled():
    # 1.5 % of CT at 1/2 per revolution: each 4-revolution half holds two whole periods, so the
    # half means agree exactly: stationary and settled although the variability (A / sqrt 2 =
    # 0.0106) is five times the CT tolerance
    spr, revs = 36, 9
    rec, trim, t = synthetic(spr, revs, slow=0.0)
    ct = trim.CT * (1 + 0.015 * np.sin(t / 2))
    rec.scalars[:, Recorder.SCALARS.index("CT")] = ct
    s = summarize(rec, trim, spr, spr, revs - 1)
    assert s["var_CT_over_CT"] == pytest.approx(0.015 / np.sqrt(2), rel=1e-9)
    assert abs(s["drift_CT_over_CT"]) < 1e-12
    assert s["stationary"] is True and s["settled"] is True


def test_a_drifting_window_is_not_stationary():
    # a linear ramp of beta1s, 0.01 deg per revolution: the halves of an 8-revolution window
    # differ by 4 x 0.01 = 0.04 deg, sqrt(3) x the ramp's std, beyond the variability (the ramp
    # has no bins above 2/rev worth counting) and twice the 0.02 deg tolerance
    spr, revs = 36, 9
    rec, trim, t = synthetic(spr, revs, slow=0.0)
    rec.scalars[:, Recorder.SCALARS.index("beta1s")] = np.radians(0.01) * t / (2 * np.pi)
    s = summarize(rec, trim, spr, spr, revs - 1)
    assert s["drift_beta1s_deg"] == pytest.approx(0.04, rel=1e-9)
    assert s["var_beta1s_deg"] < s["drift_beta1s_deg"]
    assert s["stationary"] is False and s["settled"] is False
    # a ramp small enough to stay inside the tolerance is stationary and settled
    rec.scalars[:, Recorder.SCALARS.index("beta1s")] *= 0.1
    s = summarize(rec, trim, spr, spr, revs - 1)
    assert s["stationary"] is True and s["settled"] is True


def test_core_displacement_summary_and_plots(tmp_path):
    # V's middle station (2 of 3) sinks linearly, dz = -0.01 t, from z0 = 0.1 where the vortex
    # was introduced, and sways dy = 0.02 sin(t): over the window of whole revolutions the mean
    # of sin is 0 and the mean of t is the window's mid time.
    from orchestrator.figures import plot_case_history
    from orchestrator.results import format_summary_table, plot_summary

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
    # the revolutions measured: settle 1, window 8 -> revolutions 2..9 after the introduction
    assert " 2-9 " in format_summary_table([row])
    # a case whose trim missed its tolerances is marked in the table with its residuals
    bad = dict(row, trimmed=False, trim_dCT=0.0031, trim_beta1c_deg=0.09,
               trim_beta1s_deg=-0.01, trim_iterations=4)
    table = format_summary_table([row, bad])
    assert "NOT trimmed: level0 mu=0.05 positive: CT/CT*-1 = +0.0031, beta1c = +0.090 deg" \
        in table
    assert table.count("NOT") == 2    # its row and its line
    plot_case_history(tmp_path / "h.png", rec2, "test", 0.0, 1, revs - 1)
    plot_summary(tmp_path / "s.png", [row, dict(bad, mu=0.1, settled=False)])
    assert (tmp_path / "h.png").stat().st_size > 10_000
    assert (tmp_path / "s.png").stat().st_size > 10_000
