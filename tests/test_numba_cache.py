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


BUNDLED_SCRIPT = """
import importlib, sys
from pathlib import Path
from components import numba_cache
first, this = Path(sys.argv[1]), Path(sys.argv[2])
# the bundle's package is imported from the first FMU's folder (configure runs there) ...
sys.path.insert(0, str(first.parent))
bundle = importlib.import_module(first.name)
numba_cache.configure(first.name + ".components", first / "components")
# ... and this FMU's not yet imported modules come from its own extraction (fmus.bundle)
bundle.__path__.insert(0, str(this))
mod = importlib.import_module(first.name + ".pkg.kernel")
assert Path(mod.__file__).parents[1] == this, mod.__file__
print(mod.twice(1.5), len(mod.twice.stats.cache_hits))
"""

KERNEL = """
import numba


@numba.njit(cache=True)
def twice(x):
    return 2.0 * x
"""


def test_a_later_fmus_kernels_cache_by_bundle_not_by_extraction(tmp_path):
    # FMUs built from the same code share one bundle name; each importer extracts each FMU to a
    # new temporary folder. A kernel module of the bundle imported from the second FMU's folder
    # must cache under <cache>/<bundle>/<folder inside the bundle>, not beside its temporary
    # source, so that the next process (a third extraction) loads it instead of compiling it.
    name = "vortex_encounter_0123456789ab"
    folders = []
    for k in range(3):
        bundle = tmp_path / f"extraction{k}" / name
        (bundle / "components").mkdir(parents=True)
        (bundle / "pkg").mkdir()
        (bundle / "__init__.py").write_text("")
        (bundle / "pkg" / "__init__.py").write_text("")
        (bundle / "pkg" / "kernel.py").write_text(KERNEL)
        folders.append(bundle)
    cache = tmp_path / "cache"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache),
               PYTHONPATH=str(Path(components.__file__).parents[1]))
    outs = []
    for this in folders[1:]:
        run = subprocess.run([sys.executable, "-c", BUNDLED_SCRIPT, str(folders[0]), str(this)],
                             env=env, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        outs.append(run.stdout.split())
    assert outs[0] == ["3.0", "0"]          # compiled in the first process ...
    assert outs[1] == ["3.0", "1"]          # ... loaded from the cache in the next
    assert list((cache / name / "pkg").glob("kernel.twice-*.nbi"))
    assert not [p for f in folders for p in f.glob("pkg/__pycache__/*.nb*")]
