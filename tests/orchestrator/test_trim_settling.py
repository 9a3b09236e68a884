"""The coupled trim judges its targets on a settled coupled state (orchestrator/protocol.py,
``Case.run_settled``), on the toys with a slow wake: ToyWake's inflow lags with a time constant
tau = 20 (3.2 revolutions), so after each control change the coupled C_T needs several
revolutions to settle (a first-order lag is within 1 % of its step after 4.6 tau = 15
revolutions, within 25 % after 1.4 tau = 4.4 revolutions)."""

from __future__ import annotations

import copy

import pytest

from orchestrator.protocol import Case
from orchestrator.recording import Recorder
from orchestrator.runfile import RunConfigError, run_config_from_dict
from orchestrator.trim import last_rev_means


def slow_wake_case(toy_run, max_revs):
    doc = copy.deepcopy(toy_run)
    doc["cases"]["levels"] = [2]
    doc["wake"] = {"tau": 20.0}
    doc["time"].update(trim_revs=2, trim_max_revs=max_revs, trim_max_iter=8)
    cfg = run_config_from_dict(doc)
    return cfg, Case(cfg, cfg.graphs[0], 0.1, "positive")


def coupled_means_after(case, live, revs):
    """The coupled means over the last of ``revs`` more revolutions at the trim's controls."""
    rec = Recorder(revs * case.spr + 1, case.rotor, case.n_blades())
    rec.sample(live.master)
    live.master.run(revs * case.spr, observer=rec.sample)
    return last_rev_means(rec, case.spr)


def test_trim_runs_until_settled_and_stays_trimmed(toy_run):
    cfg, case = slow_wake_case(toy_run, max_revs=16)
    live = case.start(None)
    trim = case.trim(live)
    assert trim.converged
    # the iterations ran past trim_revs while the lagging wake moved (measured: 13, 5 and 4
    # revolutions, 3 iterations)
    assert max(h["revs"] for h in trim.history) > cfg.time.trim_revs
    # and the state it called trimmed stays on target: 10 more revolutions, same controls
    after = coupled_means_after(case, live, 10)
    assert cfg.targets.met(after), after


def test_a_fixed_short_run_per_iteration_judges_a_transient(toy_run):
    # the protocol before run_settled (2 revolutions per iteration, trim_max_revs = trim_revs)
    # on the same slow wake: it stops "converged" after 7 iterations on a transient
    # (C_T/C_T* - 1 = -0.0009), and 10 revolutions later the rotor is off target (-0.0022,
    # beyond the 0.002 tolerance). This is what the demo's trims did (docs/orchestrator.md).
    cfg, case = slow_wake_case(toy_run, max_revs=2)
    live = case.start(None)
    trim = case.trim(live)
    assert trim.converged
    assert not cfg.targets.met(coupled_means_after(case, live, 10))


def test_trim_max_revs_below_trim_revs_is_refused(toy_run):
    doc = copy.deepcopy(toy_run)
    doc["time"].update(trim_revs=3, trim_max_revs=2)
    with pytest.raises(RunConfigError, match="trim_max_revs = 2"):
        run_config_from_dict(doc)
