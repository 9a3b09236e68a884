"""Cost of the vorticity-transport kernels and of the velocity solve against this machine's own
limits, measured on the same arrays in the same run.

- Each transport kernel (one WAF sweep along x, y and z, the stretching rate, one Heun
  stretching step, one Strang advection step) is timed against a *fused pass*: one numba loop
  that reads and writes the same arrays once (``q += a v``; for the stretching ``out = q + a v``),
  serial against serial and threaded against threaded. The grids fit in the caches of this
  machine, so the bound is that pass, not a DRAM copy bandwidth.
- The velocity solve is timed against the bare FFT of the same grid: a forward and an inverse
  3-D real transform of the three components on the grid's own shape, in the solve's precision,
  same threads; both methods of FreeSpaceVelocity ("hockney", "dirichlet", with the Dirichlet
  solve's stages), with the vorticity filling the grid and only its central half along each
  axis (fill 0.5).
- The staggered scheme (threaded only): its rate (ghosted faces, edge EMFs, compact curl) and
  a Heun step against the fused pass over the cell arrays, as the other kernels.
- Active cells (issue 11): one transport step (S A S, one sub-step) on a fixed big grid
  against the number of cells that hold vorticity (cubes of random vorticity of growing side
  at the centre), with the active-cell kernels (the default) and the whole-grid ones
  (``active=False``) on the same field, and the grid full of vorticity: the time should follow
  the support, not the box.
- Measurements alternate (kernel, reference, kernel, reference, ...) and the ratio quoted is the
  median of the pairwise ratios, so a neighbour's load that comes and goes cancels. Serial rows
  are timed in the thread's CPU time (a shared machine deschedules a process for milliseconds,
  which a wall clock would count), threaded rows and the FFTs in wall time.

    .venv/bin/python bench/bench_kernels.py [--smoke] [--repeat 15] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numba
import numpy as np
import scipy.fft as sfft
from numba import njit, prange

from components.vtm.grid import Grid
from components.vtm.staggered import StaggeredVorticity
from components.vtm.transport import VorticityTransport
from components.vtm.velocity import FreeSpaceVelocity


def _default_shape(config_cls) -> tuple[int, int, int]:
    c = config_cls()
    return (c.grid_nx, c.grid_ny, c.grid_nz)


def measured_grids() -> dict[str, tuple[int, int, int]]:
    """The grids measured: the components' defaults (read from their configs, so the rows
    follow the defaults), the paper study's (read from scenarios/fig4.toml, whose boxes give W
    at 0.2 R and V at 0.3 R in the 6 R box), the 2026-12-14 defaults the issue's figures were
    measured on (W 45 x 32 x 35, V 70 x 22 x 24) and 64^3."""
    from components.vortex.component import VortexConfig
    from components.wake.component import WakeConfig
    from orchestrator.runfile import load_run_config

    paper = load_run_config(Path(__file__).resolve().parents[1] / "scenarios" / "fig4.toml")
    w, v = (paper.tables[k] for k in ("wake", "vortex"))
    return {"W default": _default_shape(WakeConfig), "V default": _default_shape(VortexConfig),
            "W paper": (w["grid_nx"], w["grid_ny"], w["grid_nz"]),
            "V paper": (v["grid_nx"], v["grid_ny"], v["grid_nz"]),
            "W old": (45, 32, 35), "V old": (70, 22, 24), "64^3": (64, 64, 64)}


SMOKE_GRIDS = {"smoke": (12, 10, 9)}


@njit(cache=True)
def fused_inplace(q, v, a):
    """q[c] += a v: reads q and one velocity component, writes q (a sweep's traffic)."""
    n0, n1, n2 = v.shape
    for c in range(3):
        for i in range(n0):
            for j in range(n1):
                for k in range(n2):
                    q[c, i, j, k] += a * v[i, j, k]


@njit(cache=True, parallel=True)
def fused_inplace_par(q, v, a):
    n0, n1, n2 = v.shape
    for i in prange(n0):
        for c in range(3):
            for j in range(n1):
                for k in range(n2):
                    q[c, i, j, k] += a * v[i, j, k]


@njit(cache=True)
def fused_out(q, v, a, out):
    """out = q + a v over (3, n) arrays: reads q and v, writes out (the stretching's traffic)."""
    fq, fv, fo = q.reshape(-1), v.reshape(-1), out.reshape(-1)
    for m in range(fo.size):
        fo[m] = fq[m] + a * fv[m]


@njit(cache=True, parallel=True)
def fused_out_par(q, v, a, out):
    fq, fv, fo = q.reshape(-1), v.reshape(-1), out.reshape(-1)
    for m in prange(fo.size):
        fo[m] = fq[m] + a * fv[m]


def paired(fa, fb, repeat: int, clock=time.perf_counter) -> tuple[float, float, float]:
    """Median time of fa, of fb, and median of the pairwise ratios fa/fb (A B A B ...)."""
    fa()
    fb()
    ta, tb = [], []
    for _ in range(repeat):
        t = clock()
        fa()
        ta.append(clock() - t)
        t = clock()
        fb()
        tb.append(clock() - t)
    ta, tb = np.maximum(np.asarray(ta), 1e-9), np.maximum(np.asarray(tb), 1e-9)
    return float(np.median(ta)), float(np.median(tb)), float(np.median(ta / tb))


def smooth_field(grid: Grid, rng) -> tuple[np.ndarray, np.ndarray]:
    """A vortex-ring-like omega with noise, and a velocity with a free stream, so the limiter
    branches and both flow directions occur."""
    x, y, z = grid.centres()
    r = np.sqrt(x * x + y * y) + 1e-12
    e = np.exp(-((r - 0.5 * np.max(np.abs(x))) ** 2 + z * z) / 0.05)
    omega = np.stack([-y / r * e, x / r * e, 0 * e]) + 1e-3 * rng.standard_normal((3, *grid.shape))
    vel = 0.1 * rng.standard_normal((3, *grid.shape))
    vel[0] -= 0.1
    return np.ascontiguousarray(omega), np.ascontiguousarray(vel)


def transport_rows(name, grid, omega, vel, parallel: bool, repeat: int) -> list[dict]:
    tr = VorticityTransport(grid, "superbee", 0.5, "zero", parallel=parallel,
                            stretching="gradient")
    dt = 1e-9 * tr.max_stable_dt(vel)  # the field barely changes over the repeats
    q = omega.copy()
    out = np.empty_like(q)
    f_in = fused_inplace_par if parallel else fused_inplace
    f_out = fused_out_par if parallel else fused_out
    kernels = {f"sweep {'xyz'[a]}": (lambda a=a: tr._sweep(q, vel, a, dt),
                                     lambda a=a: f_in(q, vel[a], 1e-30))
               for a in range(3)}
    kernels["stretch rate"] = (lambda: tr.stretch_rate(q, vel, out),
                               lambda: f_out(q, vel, 1e-30, out))
    # composite steps against as many fused passes as they make kernel calls
    kernels["stretch step (Heun), /5"] = (lambda: tr._stretch_once(q, vel, dt),
                                          lambda: [f_out(q, vel, 1e-30, out) for _ in range(5)])
    kernels["advect step (5 sweeps), /5"] = (lambda: tr._advect_once(q, vel, dt),
                                             lambda: [f_in(q, vel[0], 1e-30) for _ in range(5)])
    if parallel:  # the staggered scheme's kernels are threaded only
        faces = StaggeredVorticity(grid)
        for c, f in enumerate(faces.faces):
            f[...] = 0.0
            f[tuple(slice(1, None) if a == c else slice(None) for a in range(3))] = omega[c]
        rates = [np.empty_like(f) for f in faces.faces]
        kernels["staggered rate (edge CT)"] = (lambda: faces.rate(vel, 0, rates),
                                               lambda: f_out(q, vel, 1e-30, out))
        # a Heun step: two rates and the stage updates, against as many passes
        kernels["staggered step (Heun), /5"] = (lambda: faces.step(vel, dt, 0),
                                                lambda: [f_out(q, vel, 1e-30, out)
                                                         for _ in range(5)])
    if not parallel:  # the curl scheme's kernels are serial
        curl = VorticityTransport(grid, "superbee", 0.5, "zero", parallel=False, scheme="curl")
        kernels["curl rate (flux-CT)"] = (lambda: curl.curl_rate(q, vel, out),
                                          lambda: f_out(q, vel, 1e-30, out))
    clock = time.perf_counter if parallel else time.thread_time
    rows = []
    for kname, (fk, ff) in kernels.items():
        tk, tf, ratio = paired(fk, ff, repeat, clock)
        rows.append({"grid": name, "shape": list(grid.shape), "kernel": kname,
                     "threads": numba.get_num_threads() if parallel else 1,
                     "clock": "wall" if parallel else "thread CPU",
                     "time_ms": 1e3 * tk, "fused_pass_ms": 1e3 * tf,
                     "fused_passes": ratio, "Mcell_updates_per_s": grid.n_cells / tk / 1e6})
    return rows


def bench_transport(name, shape, repeat) -> list[dict]:
    grid = Grid(tuple(-0.05 * np.asarray(shape)), 0.1, shape)
    omega, vel = smooth_field(grid, np.random.default_rng(1))
    return [r for parallel in (False, True)
            for r in transport_rows(name, grid, omega, vel, parallel, repeat)]


def partial_fill(omega: np.ndarray, fill: float) -> np.ndarray:
    """omega kept in the central fraction `fill` of each axis (fill^3 of the cells), zero
    elsewhere: a larger domain that holds empty space around the vorticity."""
    if fill >= 1.0:
        return omega
    out = np.zeros_like(omega)
    sl = tuple(slice(int(round(0.5 * (1 - fill) * n)), int(round(0.5 * (1 + fill) * n)))
               for n in omega.shape[1:])
    out[(slice(None), *sl)] = omega[(slice(None), *sl)]
    return out


def dirichlet_stages(solver: FreeSpaceVelocity, omega: np.ndarray, repeat: int) -> dict:
    """Thread CPU ms of the Dirichlet solve's stages, one thread: the boundary values (the
    coarse solve and its interpolation), the right-hand side, the sine transforms (forward +
    inverse), the curl."""
    from components.vtm import velocity as vel

    om = np.ascontiguousarray(omega, dtype=solver._real)
    box = solver._psi_box
    rhs = solver._rhs.copy()
    v = np.empty(omega.shape, dtype=solver._real)
    stages = {
        "boundary (coarse)": lambda: solver._coarse.fill(om, box, 1),
        "rhs": lambda: vel._mehrstellen_rhs_serial(om, box, solver.box_first, solver._c_rhs,
                                                   solver.grid.h ** 2, rhs),
        "dst fwd+inv": lambda: sfft.idstn(sfft.dstn(rhs, type=1, axes=(1, 2, 3), workers=1),
                                          type=1, axes=(1, 2, 3), workers=1),
        "curl": lambda: vel._curl_box_serial(box, solver.box_first, solver.difference_order,
                                             1.0 / solver.grid.h, v),
    }
    out = {}
    for k, f in stages.items():
        f()
        ts = []
        for _ in range(repeat):
            t = time.thread_time()
            f()
            ts.append(time.thread_time() - t)
        out[k] = 1e3 * float(np.median(ts))
    return out


def bench_active(shape, sides, repeat) -> list[dict]:
    """Time of one serial transport step against the support (module docstring)."""
    grid = Grid(tuple(-0.05 * np.asarray(shape)), 0.1, shape)
    rng = np.random.default_rng(3)
    vel = 0.1 * rng.standard_normal((3, *shape))
    vel[0] -= 0.1
    dt = 0.5 * VorticityTransport(grid).max_stable_dt(vel)
    rows = []
    for side in (*sides, None):
        omega = np.zeros((3, *shape))
        if side is None:
            omega[...] = rng.standard_normal(omega.shape)
        else:
            c = [n // 2 - side // 2 for n in shape]
            sl = tuple(slice(a, a + min(side, n)) for a, n in zip(c, shape))
            omega[(slice(None), *sl)] = rng.standard_normal((3, *(s.stop - s.start for s in sl)))
        n_support = int(np.count_nonzero(np.any(omega != 0.0, axis=0)))
        trs = [VorticityTransport(grid, "superbee", 0.5, "zero", parallel=False,
                                  stretching="gradient", active=act) for act in (True, False)]
        q = omega.copy()
        times = [[], []]
        for _ in range(repeat + 1):  # the first of each is the warm-up
            for tr, ts in zip(trs, times):
                q[...] = omega  # the support as stated, not grown by the previous repeat
                t = time.thread_time()
                tr.step(q, vel, dt)
                ts.append(time.thread_time() - t)
        ta, tf = (float(np.median(ts[1:])) for ts in times)
        ratio = float(np.median(np.asarray(times[0][1:]) / np.asarray(times[1][1:])))
        rows.append({"shape": list(shape), "support_cells": n_support,
                     "support_fraction": n_support / grid.n_cells, "active_ms": 1e3 * ta,
                     "whole_grid_ms": 1e3 * tf, "active_over_whole": ratio,
                     "us_per_support_cell": 1e6 * ta / n_support})
    return rows


def bare_fft(omega: np.ndarray, workers: int) -> None:
    """The reference a velocity solve is measured against: a forward and an inverse real 3-D
    transform of the three components on the grid's own shape, in omega's precision."""
    sfft.irfftn(sfft.rfftn(omega, axes=(1, 2, 3), workers=workers), s=omega.shape[1:],
                axes=(1, 2, 3), workers=workers)


def bench_velocity(name, shape, repeat, workers, precision, method="hockney",
                   fill=1.0) -> dict:
    grid = Grid(tuple(-0.05 * np.asarray(shape)), 0.1, shape)
    omega, _ = smooth_field(grid, np.random.default_rng(2))
    omega = partial_fill(omega, fill)
    solver = FreeSpaceVelocity(grid, workers=workers, precision=precision, method=method)
    out = np.empty_like(omega)

    # the transform in the solve's precision: a float32 solve's floor is the float32 FFT, which
    # costs 0.5-0.7 of the float64 one (until 2026-12-23 every row used the float64 FFT)
    omega_fft = omega.astype(np.float32 if precision == "float32" else np.float64)

    def bare():
        bare_fft(omega_fft, workers)

    # thread CPU time misses the work of other threads, so threaded rows use the wall clock
    clock = time.thread_time if workers == 1 else time.perf_counter
    ts, tb, ratio = paired(lambda: solver.velocity(omega, out=out), bare, repeat, clock)
    row = {"grid": name, "shape": list(shape), "solver": type(solver).__name__,
           "method": method, "fill": fill, "precision": precision,
           "fft_box": list(solver.fft_shape), "workers": workers,
           "clock": "thread CPU" if workers == 1 else "wall", "solve_ms": 1e3 * ts,
           "bare_fft_ms": 1e3 * tb, "bare_ffts": ratio,
           "Mcells_per_s": grid.n_cells / ts / 1e6}
    if method == "dirichlet" and workers == 1:
        row["stages_ms"] = dirichlet_stages(solver, omega, max(1, repeat))
    return row


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="tiny grid, few repeats (CI)")
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--json", default=None, help="also write the rows to this file")
    args = ap.parse_args(argv)
    grids = SMOKE_GRIDS if args.smoke else measured_grids()
    repeat = 2 if args.smoke else args.repeat
    transport, velocity = [], []
    print(f"numba threads {numba.get_num_threads()}, layer "
          f"{numba.config.THREADING_LAYER}; ratios are medians of A B A B pairs")
    print(f"{'grid':>10} {'kernel':>27} {'thr':>3} {'ms':>8} {'fused ms':>8} "
          f"{'passes':>7} {'Mcell/s':>8}")
    for name, shape in grids.items():
        for r in bench_transport(name, shape, repeat):
            transport.append(r)
            print(f"{r['grid']:>10} {r['kernel']:>27} {r['threads']:>3} {r['time_ms']:8.3f} "
                  f"{r['fused_pass_ms']:8.3f} {r['fused_passes']:7.1f} "
                  f"{r['Mcell_updates_per_s']:8.1f}")
    print(f"\n{'grid':>10} {'method':>9} {'fill':>4} {'precision':>9} {'box':>14} {'wk':>2} "
          f"{'solve ms':>9} {'bare FFT ms':>11} {'x bare':>6}   (bare: on the grid, in the "
          "solve's precision; box: FFT box, or the Dirichlet box's interior)")
    cases = [(m, f) for m in ("hockney", "dirichlet") for f in (1.0, 0.5)]
    for name, shape in grids.items():
        for method, fill in cases:
            if method == "hockney" and fill < 1.0:
                continue  # the doubled-box cost does not depend on the fill
            for precision in ("float64", "float32"):
                for workers in (1, 2):
                    r = bench_velocity(name, shape, repeat, workers, precision, method, fill)
                    velocity.append(r)
                    print(f"{r['grid']:>10} {method:>9} {fill:4.2f} {precision:>9} "
                          f"{'x'.join(map(str, r['fft_box'])):>14} {workers:>2} "
                          f"{r['solve_ms']:9.2f} {r['bare_fft_ms']:11.2f} {r['bare_ffts']:6.1f}")
                    if "stages_ms" in r:
                        print(" " * 12 + "stages (thread CPU ms): " + ", ".join(
                            f"{k} {v:.2f}" for k, v in r["stages_ms"].items()))
    shape, sides = ((24, 20, 18), (4, 8)) if args.smoke else ((128, 64, 64), (8, 16, 24, 32))
    print(f"\nactive cells: one serial transport step on {'x'.join(map(str, shape))}, "
          "thread CPU time (the step grows the support by up to 2 cells a side)")
    print(f"{'support':>9} {'fraction':>8} {'active ms':>9} {'whole ms':>9} {'ratio':>6} "
          f"{'us/cell':>8}")
    active = bench_active(shape, sides, max(3, repeat // 3))
    for r in active:
        print(f"{r['support_cells']:>9} {r['support_fraction']:8.4f} {r['active_ms']:9.2f} "
              f"{r['whole_grid_ms']:9.2f} {r['active_over_whole']:6.3f} "
              f"{r['us_per_support_cell']:8.3f}")
    res = {"transport": transport, "velocity": velocity, "active": active}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return res


if __name__ == "__main__":
    main()
