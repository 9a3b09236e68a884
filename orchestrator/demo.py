"""``encounter demo``: the default scenario (scenarios/demo.toml) — the paper's rotor and a
positive vortex at mu = 0.05 and 0.3, all four levels, coarse grid — printing the summary
table and where the results are. If the co-simulation components cannot be imported it falls
back to the analytic level-3 model (components.analytic) and says so."""

from __future__ import annotations

import time
from pathlib import Path

DEMO_FILE = Path(__file__).resolve().parent.parent / "scenarios" / "demo.toml"


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="run the demo scenario (all four levels, coarse)",
                              description="Trim, vortex encounter and summary for levels 0-3 at "
                                          "mu = 0.05 and 0.3 on a coarse grid "
                                          "(scenarios/demo.toml); about 5-10 minutes.")
    p.add_argument("--out", default="results/demo", help="output directory")
    p.add_argument("--mode", choices=("fmi", "inprocess"), help="override the scenario's mode")
    p.add_argument("--scenario", default=str(DEMO_FILE), help="run file (default: demo.toml)")
    p.set_defaults(func=cli_demo)


def cli_demo(args) -> int:
    from orchestrator.errors import UsageError
    from orchestrator.protocol import run_all
    from orchestrator.results import format_summary_table
    from orchestrator.runfile import RunConfigError, load_run_config

    out = Path(args.out)
    try:
        cfg = load_run_config(args.scenario)
    except RunConfigError as exc:
        if "physics libraries are not available" in str(exc):
            return _analytic_fallback(out, exc)
        raise UsageError(str(exc)) from exc
    if args.mode:
        cfg.mode = args.mode
    t0 = time.perf_counter()
    print(f"encounter demo: {cfg.description}")
    print(f"  {len(cfg.graphs)} graphs x {len(cfg.mu)} advance ratios, mode {cfg.mode}, "
          f"{cfg.time.steps_per_rev} steps/rev, settle {cfg.time.settle_revs} rev, window "
          f"{cfg.time.window_revs} rev")
    rows = run_all(cfg, out)
    print()
    print(format_summary_table(rows))
    print(f"\nwall time {time.perf_counter() - t0:.0f} s; results in {out}/ (summary.csv, "
          f"summary.png, one folder per case with history.csv, history.png, case.json)")
    return 0


def _analytic_fallback(out: Path, why) -> int:
    print(f"encounter demo: co-simulation components unavailable ({why}); running the analytic "
          f"level-3 model instead")
    from components.analytic import cli as analytic_cli

    parser = __import__("argparse").ArgumentParser()
    sub = parser.add_subparsers()
    analytic_cli.register(sub)
    args = parser.parse_args(["analytic", "--mu", "0.05", "0.3"])
    return int(args.func(args) or 0)
