"""How many threads the numba kernels and FFTs of a solver may use, decided at run time.

A lone case should keep both cores of this machine busy with threaded kernels; a sweep already
keeps them busy with one case per worker process, and threads inside each worker then only
contend for the same cores (a two-thread region waits for the second thread to be scheduled:
about 4-12 ms a region on the shared machine, measured in bench/bench_kernels.py). So:

- ``ENCOUNTER_THREADS`` in the environment, if set, is the number of threads (a sweep sets it
  to 1 in its worker processes, ``set_threads(1)`` does it in-process);
- otherwise the cores this process may run on (its CPU affinity, bounded by numba's thread
  pool) that the rest of the machine leaves free: all of them while the one-minute load average,
  less this process's own thread, leaves a core idle for each extra thread, else one. A
  threaded lone case on the loaded machine ran level 2 at 10.1 s a revolution against 1.9 s
  on one thread (bench/bench_study.py, load average 11.7), so threads are used only when there
  is a core to run them on. The decision is re-taken every few seconds;
- and always 1 off the main thread: libcosim steps FMUs on worker threads, and numba's default
  ``workqueue`` threading layer is not safe when parallel kernels are launched from several
  threads at once (DESIGN.md section 6), so solvers called from another thread run their serial
  kernels, and that thread's numba thread count is set to 1 (a Dask worker process with one
  thread runs its tasks on such a thread).

Solvers ask ``kernel_threads()`` when they are called, not when they are built, so the same
solver object follows the policy of whoever steps it. Asking costs a dictionary lookup and,
every few seconds, a read of the load average.
The kernels that are always parallel (interpolation, Biot-Savart, lattice transfer) follow the
policy through numba's thread count, which ``apply()`` sets on the main thread (at import and
in ``set_threads``): with one thread a parallel region runs on the caller alone and never waits
for a second thread (measured: a 0.04 ms pass has a 90th percentile of 24 ms with two threads
on the loaded machine, 0.06 ms with one).
"""

from __future__ import annotations

import os
import threading
import time

#: environment variable holding the thread count (a positive integer)
ENV = "ENCOUNTER_THREADS"


def _cores() -> int:
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    try:
        import numba

        n = min(n, numba.config.NUMBA_NUM_THREADS)
    except ImportError:
        pass
    return max(1, n)


_CORES = _cores()
#: seconds between two looks at the load average
_RECHECK_S = 5.0
_auto = {"t": -1e30, "n": _CORES}


def _free_cores() -> int:
    """The cores, of those this process may use, that the rest of the machine leaves idle (plus
    the one this process runs on), from the one-minute load average."""
    now = time.monotonic()
    if now - _auto["t"] >= _RECHECK_S:
        try:
            others = max(0.0, os.getloadavg()[0] - 1.0)
        except OSError:
            others = 0.0
        _auto["n"] = max(1, min(_CORES, int(_CORES - others + 0.5)))
        _auto["t"] = now
    return _auto["n"]


def configured_threads() -> int:
    """The thread count of the policy on the main thread (ENCOUNTER_THREADS, else the free
    cores)."""
    raw = os.environ.get(ENV, "").strip()
    if not raw:
        return _free_cores()
    try:
        n = int(raw)
    except ValueError:
        raise ValueError(f"{ENV}={raw!r} must be a positive integer") from None
    if n < 1:
        raise ValueError(f"{ENV}={raw!r} must be a positive integer")
    return min(n, _CORES)


def kernel_threads() -> int:
    """Threads the calling solver may use now: 1 off the main thread, else the policy (numba's
    thread count follows it)."""
    if threading.current_thread() is not threading.main_thread():
        if not getattr(_local, "serial", False):
            # numba's thread count is per thread: this one's parallel regions run on it alone
            # (a Dask worker runs its tasks on such a thread)
            _set_numba_threads(1)
            _local.serial = True
        return 1
    n = configured_threads()
    if n != _applied["n"]:
        apply(n)
    return n


_applied = {"n": 0}
_local = threading.local()


def _set_numba_threads(n: int) -> None:
    try:
        import numba
    except ImportError:
        return
    numba.set_num_threads(n)


def apply(n: int | None = None) -> None:
    """Give numba's parallel regions launched from the main thread the policy's thread count."""
    if threading.current_thread() is not threading.main_thread():
        return
    n = configured_threads() if n is None else n
    _set_numba_threads(n)
    _applied["n"] = n


def set_threads(n: int) -> None:
    """Set the policy of this process (and of the processes it starts): n threads."""
    if int(n) < 1:
        raise ValueError(f"set_threads: n={n!r} must be >= 1")
    os.environ[ENV] = str(int(n))
    apply()


apply()
