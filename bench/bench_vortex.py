"""Cost of one macro step of component V alone (in-process), default grid (70 x 22 x 24 cells,
h = 0.15) and the short grid of x in [-3, 1.5] (30 x 22 x 24, the default before 2026-12-13),
72 steps a revolution: frozen, free and undisturbed (the exact steady shortcut), and
free in a wake-like external flow (a downwash blob over the disc) with each reference motion,
and with delta on the staggered transport (transport_scheme = "staggered").
Also the pieces of a free step: the free-space velocity of delta (one a CFL sub-step, and the
outputs' solve is the next step's start velocity), the undisturbed vortex's cell averages for a
moved axis, the core-centre diagnostic and the source term (applied twice a sub-step, Strang
halves).

Run: .venv/bin/python bench/bench_vortex.py
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from components.vortex import VortexComponent, VortexConfig


def downwash(nodes: np.ndarray) -> np.ndarray:
    u = np.zeros_like(nodes)
    u[:, 2] = -0.03 * np.exp(-(nodes[:, 0] ** 2 + nodes[:, 1] ** 2))
    return u


def bench_step(frozen: bool, flow: bool, reference_motion: str = "ends", n: int = 40,
               **grid) -> tuple[float, float]:
    comp = VortexComponent(VortexConfig(free=not frozen, mu=0.05, reference_motion=reference_motion,
                                        **grid))
    comp.initialize(0.0)
    if flow:
        comp.inputs["v_ext"][:] = downwash(comp.lattice_nodes).ravel()
    dt = 2 * math.pi / 72
    for k in range(3):  # warm-up: numba cache load, FFT plans
        comp.do_step(k * dt, dt)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(3, 3 + n):
        comp.do_step(k * dt, dt)
    return (time.perf_counter() - t0) / n, (time.process_time() - c0) / n


def timed(fn, n: int = 20) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def main() -> None:
    g = VortexComponent(VortexConfig()).grid
    print(f"vortex V: default grid {' x '.join(map(str, g.shape))} (h = {g.h}), 72 steps/rev "
          f"(load average {os.getloadavg()[0]:.1f})")
    rows = [("frozen (Eq. 21 at 60 probes + lattice)", True, False, "ends", {}),
            ("free, undisturbed (steady shortcut)", False, False, "ends", {}),
            ("free, downwash, reference 'fixed'", False, True, "fixed", {}),
            ("free, downwash, 'fixed', staggered delta", False, True, "fixed",
             {"transport_scheme": "staggered"}),
            ("free, downwash, reference 'ends'", False, True, "ends", {}),
            ("free, downwash, 'ends', short grid", False, True, "ends",
             {"grid_x0": -3.0, "grid_nx": 30})]
    base = None
    for label, frozen, flow, ref, grid in rows:
        wall, cpu = bench_step(frozen, flow, ref, **grid)
        base = base or wall
        print(f"  do_step, {label:42s}: {wall * 1e3:7.2f} ms wall, {cpu * 1e3:7.2f} ms CPU "
              f"({wall / base:6.1f} x frozen; {wall * 72:5.2f} s a revolution)")
    comp = VortexComponent(VortexConfig(free=True, mu=0.05))
    comp.initialize(0.0)
    solver, reference = comp.solver, comp.reference
    delta = np.random.default_rng(0).normal(size=(3, *comp.grid.shape)) * 1e-3
    shift = iter(np.arange(1, 10_000) * 1e-4)
    print(f"  velocity of delta (free-space solve):       "
          f"{timed(lambda: solver.induced(delta)) * 1e3:7.2f} ms")
    print(f"  undisturbed vortex for a moved axis:        "
          f"{timed(lambda: reference.v0(np.array([0.0, 0.0, next(shift)]))) * 1e3:7.2f} ms")
    print(f"  core centres at 3 stations:                 "
          f"{timed(comp.core_centres) * 1e3:7.2f} ms")
    u = np.random.default_rng(1).normal(size=(3, *comp.grid.shape)) * 1e-2
    p = comp.axis_point(0.0)
    print(f"  source term added into delta (one half):    "
          f"{timed(lambda: reference.add_source(delta, 1e-3, u, p)) * 1e3:7.2f} ms")


if __name__ == "__main__":
    main()
