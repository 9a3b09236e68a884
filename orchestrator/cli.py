"""The ``encounter`` command line.

Each sub-command lives in the module that owns its work and exposes ``register(subparsers)``,
which adds its parser and sets ``func`` to a callable ``func(args) -> int`` (the exit code).
Errors in user input print one line to stderr and return 2. ``--version``; ``-v``/``-q``
(before or after the sub-command) set the verbosity of every sub-command (orchestrator/console.py).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from orchestrator.errors import UsageError

#: modules providing sub-commands, in the order shown by --help
SUBCOMMAND_MODULES = [
    "components.analytic.cli",
    "fmus.build",
    "orchestrator.run",
    "orchestrator.ssp",
    "orchestrator.sweep",
    "orchestrator.convergence",
    "orchestrator.windows",
    "orchestrator.demo",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="encounter",
        description="Helicopter rotor / aircraft vortex encounter co-simulation "
                    "(non-dimensional: lengths by R, velocities by Omega R, time by 1/Omega).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    _verbosity_options(parser, argparse.SUPPRESS)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    for p in sub.choices.values():
        _verbosity_options(p, argparse.SUPPRESS)
    return parser


def _verbosity_options(p: argparse.ArgumentParser, default) -> None:
    p.add_argument("-v", "--verbose", action="count", default=default,
                   help="say more (-vv: every FMU log message)")
    p.add_argument("-q", "--quiet", action="store_true", default=default,
                   help="say only errors and where the results are")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vortex-encounter")
    except PackageNotFoundError:
        return "unknown (not installed)"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from orchestrator import console

    console.set_verbosity(0 if getattr(args, "quiet", False)
                          else 1 + getattr(args, "verbose", 0))
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(f"encounter {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # output piped into `head` and the like: not an error of ours
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
