"""``encounter run CONFIG``: parse the command line, load the run file (orchestrator/runfile.py)
and run its cases (orchestrator/protocol.py)."""

from __future__ import annotations

from orchestrator.console import check_out_dir, say
from orchestrator.errors import UsageError
from orchestrator.protocol import run_all
from orchestrator.results import format_summary_table
from orchestrator.runfile import MODES, RunConfigError, load_run_config


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run the cases of a run file (TOML)",
                              description="Trim, introduce the vortex, settle, measure, for every "
                                          "graph x advance ratio x sense of the run file.")
    p.add_argument("config", help="run file (TOML), e.g. scenarios/default.toml")
    p.add_argument("--out", default="results/run", help="output directory")
    p.add_argument("--mode", choices=MODES, help="override the run file's mode")
    p.set_defaults(func=cli_run)


def cli_run(args) -> int:
    try:
        cfg = load_run_config(args.config)
    except RunConfigError as exc:
        raise UsageError(str(exc)) from exc
    if args.mode:
        cfg.mode = args.mode
    out = check_out_dir(args.out)
    say(f"encounter run: {len(cfg.graphs)} graph(s) x {len(cfg.mu)} mu x {len(cfg.senses)} "
        f"sense(s), mode {cfg.mode}, components {cfg.components}")
    rows = run_all(cfg, out, echo=say)
    say(format_summary_table(rows))
    say(f"results: {out}/summary.csv, per case {out}/<graph>_mu<mu>_<sense>/", level=0)
    return 0
