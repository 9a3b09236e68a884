"""numba's cache from a checkout the user does not own (components/numba_cache.py).

A read-only copy of `components/` is imported by a user who can write neither the copy nor a
home folder (root runs the check as `nobody` through setpriv; any other user runs it as itself
on the read-only copy). numba's own fallbacks then fail ("cannot cache function ...: no locator
available", the import of every kernel module fails); the kernel must compile, run and be
cached in the user cache folder. The expected value is Eq. 20 itself:
C_L(0.1) = [1 + 0.9325 (1 + cos 0.1) exp(-1108.8 tan(0.05)^4.9222)] sin 0.2.
"""

from __future__ import annotations

import math
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import components

SCRIPT = """
import os, sys
import components.rotor.kernels as K
print(repr(K.cl_eq20(0.1)))
print(os.environ.get("NUMBA_CACHE_DIR", ""))
"""


def _read_only(root: Path) -> None:
    for path in [root, *root.rglob("*")]:
        mode = path.stat().st_mode
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH) | stat.S_IROTH |
                   (stat.S_IXOTH if path.is_dir() else 0))


def test_kernels_cache_outside_an_unwritable_checkout():
    as_other = []
    if os.geteuid() == 0:
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("root without setpriv: cannot run as a user without rights")
        as_other = [setpriv, "--reuid", "65534", "--regid", "65534", "--clear-groups"]
    work = Path(tempfile.mkdtemp(prefix="encounter_ro_"))
    try:
        work.chmod(0o755)
        shutil.copytree(Path(components.__file__).parent, work / "components",
                        ignore=shutil.ignore_patterns("__pycache__"))
        _read_only(work / "components")
        env = {"PATH": os.environ.get("PATH", ""), "PYTHONPATH": str(work),
               "HOME": "/nonexistent", "PYTHONDONTWRITEBYTECODE": "1"}
        run = subprocess.run([*as_other, sys.executable, "-c", SCRIPT], cwd=work, env=env,
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        value, cache_dir = run.stdout.split("\n")[:2]
        a = 0.1
        eq20 = (1.0 + 0.9325 * (1.0 + math.cos(a)) *
                math.exp(-1108.8 * abs(math.tan(a / 2)) ** 4.9222)) * math.sin(2 * a)
        assert float(value) == pytest.approx(eq20, rel=1e-15)
        assert cache_dir and not cache_dir.startswith(str(work))
        assert list(Path(cache_dir).rglob("kernels.cl_eq20-*.nbi")), cache_dir
        assert not list((work / "components").rglob("*.nbi"))
    finally:
        for path in [work, *work.rglob("*")]:
            if path.is_dir():
                path.chmod(0o755)
        shutil.rmtree(work, ignore_errors=True)
