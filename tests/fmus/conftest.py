"""Shared fixtures of the FMU tests: toy FMU builds and a thin fmpy low-level session that
captures the FMU's log messages (fmi2CallbackLogger) so tests can assert on them."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from support.probe import register as register_probe

from fmus.build import build_fmu

register_probe()  # the Probe FMU is test scaffolding: fmus.build learns of it here

PROBE_BUILD = {"n_points": 3}


class FmpySession:
    """One FMU instance driven through fmpy's FMU2Slave (the low-level FMI 2.0 API)."""

    def __init__(self, fmu_path, instance_name="inst", logging_on=True):
        self.md = read_model_description(str(fmu_path))
        self.unzip = extract(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        self.closed = False
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # keep the ctypes callbacks alive as long as the instance
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(loggingOn=logging_on, callbacks=cb)

    def _log(self, env, name, status, category, message):
        self.messages.append((int(status), (category or b"").decode(), message.decode()))

    def block(self, name, size):
        return [self.vr[f"{name}[{i + 1}]"] for i in range(size)]

    def get(self, vrs):
        return np.array(self.fmu.getReal(vrs))

    def errors(self):
        return [m for s, _, m in self.messages if s >= 3]

    def close(self):
        if self.closed:
            return
        self.closed = True
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzip, ignore_errors=True)


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def probe_fmu(fmu_dir):
    return build_fmu("Probe", PROBE_BUILD, fmu_dir)


@pytest.fixture
def session_factory():
    sessions = []

    def make(path, **kw):
        s = FmpySession(path, **kw)
        sessions.append(s)
        return s

    yield make
    for s in sessions:
        s.close()


#: what a clean importer environment holds: the importer (fmpy), what the bundled code imports
#: (numpy, scipy, numba) and pythonfmu; never this project
CLEAN_PACKAGES = ("fmpy", "numpy", "scipy", "numba", "pythonfmu")


def _clean_venv_path() -> Path:
    from importlib.metadata import version

    pins = [f"{p}=={version(p)}" for p in CLEAN_PACKAGES]
    key = hashlib.sha256(" ".join([sys.version, *pins]).encode()).hexdigest()[:12]
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "vortex-encounter" / "clean-venv" / key, pins


@pytest.fixture(scope="session")
def clean_venv() -> Path:
    """A virtual environment with only CLEAN_PACKAGES (the versions of this environment, so
    pip's cache serves them), created once under ~/.cache/vortex-encounter/clean-venv/<key>
    (key: Python and package versions) and reused by later runs. Returns its bin folder."""
    path, pins = _clean_venv_path()
    if not (path / ".complete").is_file():
        # built in place: a venv's scripts (bin/fmpy) name its absolute path
        shutil.rmtree(path, ignore_errors=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        base = getattr(sys, "_base_executable", sys.executable)
        subprocess.run([base, "-m", "venv", str(path)], check=True)
        subprocess.run([str(path / "bin" / "python"), "-m", "pip", "install", "--quiet",
                        "--disable-pip-version-check", *pins], check=True,
                       stdout=subprocess.DEVNULL)
        (path / ".complete").write_text(" ".join(pins) + "\n")
    return path / "bin"


@pytest.fixture(scope="session")
def clean_env() -> dict:
    """The process environment without anything that could put this project on the path."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP")}
    env["PYTHONNOUSERSITE"] = "1"
    return env
