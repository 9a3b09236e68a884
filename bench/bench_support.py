"""How many of W's cells hold vorticity in a developed wake, and what the rest carries (issue
11's "cost with the cells that hold vorticity").

The transport's active-cell kernels (components/vtm/transport.py) skip only cells that are
exactly zero, and W's periodic projection (docs/wake.md) leaves none. This measures what a
threshold would buy on the run file's grid: level 2 in process, one thread, after ``--revs``
revolutions from an empty wake, at each mu; for each relative threshold eps, the share of the
cells with |omega| > eps max|omega|, the share of the cells the active kernels would sweep (each
(x, y) column's z-range of those cells, grown by the operators' two-cell reach), the share of
sum |omega| below the threshold, and the largest change of v(omega_W + omega_b) in the disc's
slab (x^2 + y^2 <= 1, |z| <= 0.3) when those cells are zeroed, in units of the slab's mean
|v_z|. Printed, not recorded; run by ``make bench``.

    .venv/bin/python bench/bench_support.py [--run scenarios/fig4.toml] [--mu 0.05 0.3]
        [--revs 12] [--eps 1e-5 1e-4 1e-3]
"""

from __future__ import annotations

import os

os.environ.setdefault("ENCOUNTER_THREADS", "1")  # before numba's thread count is set

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_study import warmed_master  # noqa: E402


def column_share(held: np.ndarray, reach: int = 2) -> float:
    """Share of the cells in the z-ranges of the (x, y) columns that hold a True cell, each
    range grown by ``reach`` cells at both ends (within the grid)."""
    nz = held.shape[2]
    any_k = held.any(axis=2)
    first = np.argmax(held, axis=2)
    last = nz - 1 - np.argmax(held[:, :, ::-1], axis=2)
    length = np.minimum(last + reach, nz - 1) - np.maximum(first - reach, 0) + 1
    return float(np.where(any_k, length, 0).sum() / held.size)


def measure(cfg, mu: float, revs: float, eps_list) -> dict:
    case, m, _ = warmed_master(cfg, "level2", revs, mu)
    wake = m.nodes["W"].component
    omega, bound, grid = wake.omega.copy(), wake.bound_vorticity(), wake.grid
    m.terminate()
    mag = np.sqrt(np.sum(omega.astype(np.float64) ** 2, axis=0))
    v_ref = wake.solver.induced(omega, bound)
    x, y, z = np.meshgrid(*(grid.axis_centres(a) for a in range(3)), indexing="ij")
    slab = (x ** 2 + y ** 2 <= 1.0) & (np.abs(z) <= 0.3)
    inflow = float(np.mean(np.abs(v_ref[2][slab])))
    rows = []
    for eps in eps_list:
        held = mag > eps * mag.max()
        cut = np.where(held[None], omega, 0).astype(omega.dtype)
        dv = np.abs(wake.solver.induced(cut, bound) - v_ref)[:, slab].max()
        rows.append({"eps": eps, "cells": float(held.mean()), "columns": column_share(held),
                     "l1_below": float(mag[~held].sum() / mag.sum()),
                     "dv_over_inflow": float(dv / inflow)})
    return {"mu": mu, "revs": revs, "shape": grid.shape, "nonzero": float(np.mean(mag > 0)),
            "max_omega": float(mag.max()), "inflow": inflow, "rows": rows}


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default="scenarios/fig4.toml")
    ap.add_argument("--mu", type=float, nargs="+", default=[0.05, 0.3])
    ap.add_argument("--revs", type=float, default=12.0)
    ap.add_argument("--eps", type=float, nargs="+", default=[1e-5, 1e-4, 1e-3])
    args = ap.parse_args(argv)
    from orchestrator.runfile import load_run_config

    cfg = dataclasses.replace(load_run_config(ROOT / args.run), mode="inprocess")
    out = []
    for mu in args.mu:
        r = measure(cfg, mu, args.revs, args.eps)
        print(f"{args.run}, level 2, mu = {mu}, after {args.revs:g} revolutions: W "
              f"{'x'.join(map(str, r['shape']))}, nonzero cells {r['nonzero']:.3f}, "
              f"max|omega| {r['max_omega']:.3f}, mean |v_z| in the disc's slab {r['inflow']:.4f}")
        for row in r["rows"]:
            print(f"  eps {row['eps']:g}: cells above {row['cells']:.3f}, their column ranges "
                  f"{row['columns']:.3f}, sum|omega| below {row['l1_below']:.1e}, "
                  f"max|dv| in the slab when cut {row['dv_over_inflow']:.1e} of the inflow")
        out.append(r)
    return out


if __name__ == "__main__":
    main()
