"""Benchmark of component W's parts on this machine: time per step of advection, stretching,
source deposition and the free-space velocity solve, for grids of about 0.25 M and 1 M cells,
the throughput in cell-updates per second, and the ratio to the memory-bandwidth bound measured
in the same run (numpy copy of a 1 GB array).

Run: .venv/bin/python bench/bench_wake.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from machine import memory_bandwidth  # bench/machine.py, beside this script

from components.vtm.deposition import BladeSource
from components.vtm.grid import Grid
from components.vtm.transport import VorticityTransport
from components.vtm.velocity import FreeSpaceVelocity

# Bytes moved per cell update, estimated from the kernels' passes over float64 (3, n) arrays
# (each pass reads or writes 24 bytes per cell per 3-vector):
# - advection, Strang X Y Z Y X: 5 sweeps, each reads omega and one velocity component and
#   writes omega: 5 * (24 + 8 + 24) = 280 B
# - stretching, two Heun half steps, each 2 rate evaluations (read omega and v: 48 B, write
#   rate 24 B) plus the axpy / finish passes (~96 B): 2 * (2 * 72 + 96) = 480 B
# - velocity: 3 forward + 3 inverse FFT passes over the doubled box (8x the cells, complex,
#   16 B, read + write per axis pass, ~3 axis passes), counted per grid cell: about
#   3 * 2 * 3 * 8 * 16 * 2 / 2 (real-to-complex halves) = 2300 B
BYTES_PER_CELL = {"advection": 280.0, "stretching": 480.0, "velocity": 2300.0}


def rotor_inputs(nb=3, ns=20, psi=0.0, dpsi=0.17):
    r = np.linspace(0.2, 1.0, ns + 1)

    def nodes(p):
        pk = p + 2 * np.pi * np.arange(nb) / nb
        return np.stack([-np.cos(pk)[:, None] * r, -np.sin(pk)[:, None] * r,
                         np.zeros((nb, ns + 1))], axis=-1)
    return nodes(psi), nodes(psi + dpsi), np.full((nb, ns), 0.01)


def best_of(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_grid(shape, h=0.05, repeats=3):
    lower = -0.5 * h * np.asarray(shape)
    grid = Grid(tuple(lower), h, shape)
    rng = np.random.default_rng(0)
    omega = rng.standard_normal((3, *shape)) * 0.01
    solver = FreeSpaceVelocity(grid)
    transport = VorticityTransport(grid, "superbee", 0.5, "zero")
    vel = solver.velocity(omega)
    vel[0] -= 0.1
    dt = 0.9 * transport.max_stable_dt(vel)
    src = BladeSource(grid, 3, 20)  # solenoidal kernel, pieces h/4
    x0, x1, gam = rotor_inputs()
    # warm-up (numba compile, FFT plans)
    transport.advect(omega, vel, dt)
    transport.stretch(omega, vel, dt)
    src.deposit_step(omega, x0, x1, gam)
    solver.velocity(omega)
    times = {
        "advection": best_of(lambda: transport.advect(omega, vel, dt), repeats),
        "stretching": best_of(lambda: (transport.stretch(omega, vel, 0.5 * dt),
                                       transport.stretch(omega, vel, 0.5 * dt)), repeats),
        "source": best_of(lambda: src.deposit_step(omega, x0, x1, gam), repeats),
        "velocity": best_of(lambda: solver.velocity(omega), repeats),
    }
    return grid, times


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small grids only (smoke test)")
    args = ap.parse_args()
    bw = memory_bandwidth(1 << (26 if args.quick else 30))
    print(f"memory bandwidth (numpy copy, read + write): {bw:.2f} GB/s")
    shapes = [(40, 40, 40)] if args.quick else [(64, 64, 64), (100, 100, 100)]
    for shape in shapes:
        grid, t = bench_grid(shape)
        n = grid.n_cells
        total = sum(t.values())
        print(f"\ngrid {shape} = {n / 1e6:.3f} M cells; one sub-step (S A S + source + solve): "
              f"{total * 1e3:.1f} ms, {n / total / 1e6:.2f} M cell-updates/s")
        for name, sec in t.items():
            if name == "source":
                print(f"  {name:<11s} {sec * 1e3:9.2f} ms  (3 blades x 21 trailed + 60 shed "
                      "filaments, tip path 3.4 cells: cost independent of the grid size)")
                continue
            line = f"  {name:<11s} {sec * 1e3:9.2f} ms  {n / sec / 1e6:9.2f} M cells/s"
            if name in BYTES_PER_CELL:
                bound = bw * 1e9 / BYTES_PER_CELL[name]
                line += (f"   bandwidth bound {bound / 1e6:8.1f} M cells/s "
                         f"({BYTES_PER_CELL[name]:.0f} B/cell): {n / sec / bound:6.1%} of it")
            print(line)


if __name__ == "__main__":
    main()
