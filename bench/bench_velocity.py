"""Benchmark of the free-space velocity solve (components/vtm/velocity.py).

Prints, for grids of about 0.25 M and 1 M cells: the FFT box, the setup time (kernel spectrum),
the median wall time of one velocity solve (and its CPU time over all threads: on a machine
shared with other jobs wall time inflates, CPU time much less), the throughput in cells per
second, this machine's memory bandwidth measured in the same run (a large numpy copy), and the
solve time expressed in memory passes over the solve's working set (the complex spectra read and
written once), which says how far the solve is from being memory bound.

    .venv/bin/python bench/bench_velocity.py [--repeat 5] [--workers 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from machine import memory_bandwidth  # bench/machine.py, beside this script

from components.vtm.grid import Grid
from components.vtm.velocity import FreeSpaceVelocity


def ring_vorticity(grid: Grid) -> np.ndarray:
    # any smooth field will do: the cost does not depend on the values
    x, y, z = grid.centres()
    d2 = (np.sqrt(x * x + y * y) - 0.5) ** 2 + z * z
    e = np.exp(-d2 / 0.02)
    r = np.sqrt(x * x + y * y) + 1e-12
    return np.stack([-y / r * e, x / r * e, 0 * e])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()

    bw = memory_bandwidth()
    print(f"memory bandwidth (numpy copy, read + write): {bw:.2f} GB/s")
    print(f"{'grid':>14} {'cells':>9} {'FFT box':>16} {'setup s':>8} {'solve s':>8} "
          f"{'cpu s':>7} {'Mcells/s':>9} {'spectra MB':>10} {'mem passes':>10}")
    for n in ((64, 64, 64), (100, 100, 100)):
        grid = Grid((-1.0, -1.0, -1.0), 2.0 / n[0], n)
        t = time.perf_counter()
        solver = FreeSpaceVelocity(grid, workers=args.workers)
        setup = time.perf_counter() - t
        omega = ring_vorticity(grid)
        out = np.empty_like(omega)
        solver.velocity(omega, out=out)  # warm-up: numba compile / load, FFT plans
        times = []
        cpus = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            c = time.process_time()
            solver.velocity(omega, out=out)
            times.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
        solve = float(np.median(times))
        cpu = float(np.median(cpus))
        # one pass = read and write the complex spectra once
        passes = solve / (2 * solver.spectrum_bytes / (bw * 1e9))
        box = "x".join(map(str, solver.fft_shape))
        print(f"{'x'.join(map(str, n)):>14} {grid.n_cells:>9d} {box:>16} {setup:8.3f} "
              f"{solve:8.3f} {cpu:7.3f} {grid.n_cells / solve / 1e6:9.2f} "
              f"{solver.spectrum_bytes / 2 ** 20:10.0f} {passes:10.1f}")


if __name__ == "__main__":
    main()
