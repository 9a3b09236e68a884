"""The ``encounter`` command line.

Each sub-command lives in the module that owns its work and exposes ``register(subparsers)``,
which adds its parser and sets ``func`` to a callable ``func(args) -> int`` (the exit code).
Errors in user input print one line to stderr and return 2.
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
    "orchestrator.demo",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="encounter",
        description="Helicopter rotor / aircraft vortex encounter co-simulation "
                    "(non-dimensional: lengths by R, velocities by Omega R, time by 1/Omega).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
