"""The run-time thread policy (components/common/threads.py)."""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest

from components.common import threads
from components.vtm.grid import Grid
from components.vtm.transport import VorticityTransport
from components.vtm.velocity import FreeSpaceVelocity


def test_environment_sets_the_count_and_bad_values_are_named(monkeypatch):
    monkeypatch.setenv(threads.ENV, "1")
    assert threads.kernel_threads() == 1
    monkeypatch.setenv(threads.ENV, "two")
    with pytest.raises(ValueError, match="ENCOUNTER_THREADS='two'"):
        threads.kernel_threads()
    monkeypatch.setenv(threads.ENV, "0")
    with pytest.raises(ValueError, match="ENCOUNTER_THREADS='0'"):
        threads.kernel_threads()
    monkeypatch.delenv(threads.ENV)
    assert threads.kernel_threads() >= 1


def test_without_the_variable_threads_only_on_free_cores(monkeypatch):
    monkeypatch.delenv(threads.ENV, raising=False)
    monkeypatch.setattr(threads, "_CORES", 2)
    for load, n in ((1.0, 2), (1.3, 2), (1.8, 1), (11.0, 1)):
        monkeypatch.setattr(threads, "_auto", {"t": -1e30, "n": 2})
        monkeypatch.setattr(threads.os, "getloadavg", lambda load=load: (load, load, load))
        assert threads.configured_threads() == n, load


def test_off_the_main_thread_kernels_are_serial(monkeypatch):
    # DESIGN.md section 6: libcosim steps FMUs on worker threads
    monkeypatch.delenv(threads.ENV, raising=False)
    grid = Grid((0.0, 0.0, 0.0), 0.1, (8, 8, 8))
    tr = VorticityTransport(grid)
    seen = []
    t = threading.Thread(target=lambda: seen.append((threads.kernel_threads(), tr.parallel,
                                                      numba.get_num_threads())))
    t.start()
    t.join()
    assert seen == [(1, False, 1)]


def test_one_thread_and_threads_give_the_same_bits(monkeypatch):
    rng = np.random.default_rng(0)
    grid = Grid((0.0, 0.0, 0.0), 0.1, (12, 10, 9))
    omega = rng.standard_normal((3, *grid.shape))
    vel = 0.2 * rng.standard_normal((3, *grid.shape))
    results = []
    for n in ("1", "2"):
        monkeypatch.setenv(threads.ENV, n)
        q = omega.copy()
        VorticityTransport(grid, stretching="gradient").step(q, vel, 0.05)
        results.append((q, FreeSpaceVelocity(grid).velocity(q)))
    assert np.array_equal(results[0][0], results[1][0])
    assert np.array_equal(results[0][1], results[1][1])
