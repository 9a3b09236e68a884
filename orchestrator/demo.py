"""``encounter demo`` (what ``make demo`` runs): the sweep of scenarios/quick.toml — the paper's
rotor and a positive vortex at mu = 0.05 and 0.3, all four levels, coarse grid — on a Dask
LocalCluster (orchestrator/sweep.py), printing the summary table and writing the summary, the
paper-style figures and REPORT.md. A rerun skips the finished cases. If the co-simulation
components cannot be imported it falls back to the analytic level-3 model (components.analytic)
and says so."""

from __future__ import annotations

from pathlib import Path

DEMO_FILE = Path(__file__).resolve().parent.parent / "scenarios" / "quick.toml"


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="run the quick scenario (all four levels, coarse)",
                              description="Trim, vortex encounter, summary, figures and report "
                                          "for levels 0-3 at mu = 0.05 and 0.3 on a coarse "
                                          "grid (scenarios/quick.toml); about 5 minutes on 2 "
                                          "cores.")
    p.add_argument("--out", default="results/demo", help="output directory")
    p.add_argument("--mode", choices=("fmi", "inprocess"), help="override the scenario's mode")
    p.add_argument("--scenario", default=str(DEMO_FILE), help="scenario (default: quick.toml)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (0: no Dask)")
    p.set_defaults(func=cli_demo)


def cli_demo(args) -> int:
    from orchestrator.errors import UsageError
    from orchestrator.sweep import cli_sweep

    try:
        return cli_sweep(sweep_arguments(args))
    except UsageError as exc:
        if "physics libraries are not available" in str(exc):
            return _analytic_fallback(Path(args.out), exc)
        raise


def sweep_arguments(args):
    """The arguments of ``encounter sweep SCENARIO --workers N --out OUT [--mode M]``, parsed by
    the sweep's own parser, so every option the sweep reads has the sweep's default (a copy of
    its argument list here lost ``--trims`` when the sweep gained it, and ``make demo`` failed)."""
    import argparse

    from orchestrator import sweep

    parser = argparse.ArgumentParser(prog="encounter")
    sweep.register(parser.add_subparsers())
    argv = ["sweep", args.scenario, "--workers", str(args.workers), "--out", str(args.out)]
    if args.mode:
        argv += ["--mode", args.mode]
    return parser.parse_args(argv)


def _analytic_fallback(out: Path, why) -> int:
    print(f"encounter demo: co-simulation components unavailable ({why}); running the analytic "
          f"level-3 model instead")
    from components.analytic import cli as analytic_cli

    parser = __import__("argparse").ArgumentParser()
    sub = parser.add_subparsers()
    analytic_cli.register(sub)
    args = parser.parse_args(["analytic", "--mu", "0.05", "0.3"])
    return int(args.func(args) or 0)
