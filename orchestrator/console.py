"""What the command line says, at one verbosity for every sub-command (``-q`` 0, default 1,
``-v`` 2, ``-vv`` 3), and the output-folder check every writing sub-command makes first.

Level 0 (``-q``): errors and where the results are; 1: also the banner, one line a case, the
summary table, FMU builds, FMU warnings and progress bars; 2: also every FMU log message."""

from __future__ import annotations

import os
from pathlib import Path

from orchestrator.errors import UsageError

_VERBOSITY = 1


def set_verbosity(level: int) -> None:
    global _VERBOSITY
    _VERBOSITY = int(level)


def verbosity() -> int:
    return _VERBOSITY


def say(message: str = "", level: int = 1) -> None:
    """Print ``message`` if the verbosity is at least ``level``."""
    if _VERBOSITY >= level:
        print(message, flush=True)


def check_out_dir(out: str | Path, option: str = "--out") -> Path:
    """``out`` as a Path if it is, or can be created as, a writable folder; otherwise a
    UsageError naming it (one line, exit 2). Creates nothing."""
    p = Path(out)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise UsageError(f"{option} {str(out)!r}: {str(probe)!r} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        what = "folder is" if probe == p else f"parent folder {str(probe)!r} is"
        raise UsageError(f"{option} {str(out)!r}: the {what} not writable")
    return p
