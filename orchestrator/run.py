"""``encounter run CONFIG``: parse the command line, load the run file (orchestrator/runfile.py)
and run its cases through the sweep engine in this process (``encounter sweep --workers 0``,
orchestrator/sweep.py), so that a run survives faults as a sweep does: a failing case is a
failure row and the others go on, every node is terminated on every path out, writes are atomic,
SIGINT/SIGTERM stop after the current step with the case stored as incomplete (exit 130/143),
and a rerun skips the finished cases."""

from __future__ import annotations

import signal
import sys

from orchestrator.console import check_out_dir, say, verbosity
from orchestrator.errors import UsageError
from orchestrator.results import format_summary_table
from orchestrator.runfile import MODES, RunConfigError, load_run_config


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run the cases of a run file (TOML)",
                              description="Trim, introduce the vortex, settle, measure, for every "
                                          "graph x advance ratio x sense of the run file "
                                          "(in this process; finished cases are skipped on a "
                                          "rerun).")
    p.add_argument("config", help="run file (TOML), e.g. scenarios/default.toml")
    p.add_argument("--out", default="results/run", help="output directory")
    p.add_argument("--mode", choices=MODES, help="override the run file's mode")
    p.set_defaults(func=cli_run)


def cli_run(args) -> int:
    from orchestrator.sweep import SIGNAL_EXIT, load_scenario, run_sweep

    try:
        cfg = load_run_config(args.config)
    except RunConfigError as exc:
        raise UsageError(str(exc)) from exc
    out = check_out_dir(args.out)
    scen = load_scenario(args.config, args.mode)
    mode = args.mode or cfg.mode
    say(f"encounter run: {len(cfg.graphs)} graph(s) x {len(cfg.mu)} mu x {len(cfg.senses)} "
        f"sense(s), mode {mode}, components {cfg.components}")
    rows, stopped = run_sweep(scen, out, workers=0,
                              progress=cfg.output.progress and verbosity() >= 1, echo=say)
    done = [r for r in rows if r.get("status") == "done"]
    if done:
        say(format_summary_table(done))
        if cfg.output.plots:
            from orchestrator.results import plot_summary
            from orchestrator.store import atomic_path

            with atomic_path(out / "summary.png") as tmp:
                plot_summary(tmp, done)
    for r in rows:
        if r.get("status") == "failed":
            say(f"FAILED {r['name']}: {r.get('component')} t={r.get('t_fail')}: "
                f"{r.get('error')}", level=0)
    say(f"results: {out}/summary.csv, per case {out}/<graph>_mu<mu>_<sense>-<key>/", level=0)
    if stopped is not None:
        print(f"encounter run: stopped by {signal.Signals(stopped).name}; run the same "
              f"command again to resume", file=sys.stderr)
        return SIGNAL_EXIT[stopped]
    return 0
