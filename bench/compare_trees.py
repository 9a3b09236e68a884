"""Seconds per revolution of this checkout against another one (a worktree of an earlier commit),
whole processes in turn (base, this, base, this, ...), with the ratio this/base pair by pair:
the way to quote a speed-up on a shared, noisy machine, where the absolute figures drift
between runs (and between machines) but a ratio measured in one run holds.

Each run is one `bench/bench_study.py --worker CONFIG` process of the tree being measured
(its own code first on PYTHONPATH, this checkout's virtual environment), one thread, with the
environment Dask gives a sweep's workers (OPENBLAS_NUM_THREADS=1 ...): what one case of a
two-worker sweep does.

    git worktree add /tmp/base <commit>
    .venv/bin/python bench/compare_trees.py --base /tmp/base [--run scenarios/fig4.toml]
        [--configs trim level2 level1 level0] [--pairs 2] [--warmup 1] [--revs 1]

The first run of each tree compiles its numba cache: give it one untimed warm-up
(--warm-up-runs, default 1 a tree).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "ENCOUNTER_THREADS": "1"}


def run_one(tree: Path, run: str, config: str, warmup: float, revs: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), **ONE_THREAD)
    cmd = [sys.executable, str(tree / "bench" / "bench_study.py"), "--run", run,
           "--worker", config, "--warmup", str(warmup), "--revs", str(revs)]
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"compare_trees: {' '.join(cmd)} (PYTHONPATH={tree}) failed with exit "
                         f"{out.returncode}:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the other checkout (e.g. a git worktree)")
    ap.add_argument("--run", default="scenarios/fig4.toml")
    ap.add_argument("--configs", nargs="+", default=["trim", "level2", "level1", "level0"])
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--warmup", type=float, default=1.0)
    ap.add_argument("--revs", type=float, default=1.0)
    ap.add_argument("--warm-up-runs", type=int, default=1)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    base = Path(args.base).resolve()
    if not (base / "bench" / "bench_study.py").is_file():
        raise SystemExit(f"compare_trees: --base {args.base} holds no bench/bench_study.py; give "
                         "a checkout of this project (git worktree add DIR COMMIT)")
    if args.pairs < 1:
        raise SystemExit(f"compare_trees: --pairs {args.pairs} must be >= 1")
    trees = {"base": base, "this": ROOT}
    for _ in range(args.warm_up_runs):
        for tree in trees.values():
            run_one(tree, args.run, args.configs[0], 0.05, 0.05)
    print(f"{args.run}: one thread, {args.warmup:g} warm-up + {args.revs:g} timed revolutions a "
          f"process; base = {base}, this = {ROOT}")
    result = {"run": args.run, "base": str(base), "configs": {}}
    for config in args.configs:
        rows = []
        for _ in range(args.pairs):
            b = run_one(base, args.run, config, args.warmup, args.revs)
            t = run_one(ROOT, args.run, config, args.warmup, args.revs)
            rows.append({"base_cpu_s_per_rev": b["cpu_s_per_rev"],
                         "this_cpu_s_per_rev": t["cpu_s_per_rev"],
                         "ratio": t["cpu_s_per_rev"] / b["cpu_s_per_rev"],
                         "others_cores": [b["others_cores"], t["others_cores"]]})
        med = statistics.median(r["ratio"] for r in rows)
        result["configs"][config] = {"pairs": rows, "median_ratio": med}
        pairs = ", ".join(f"{r['base_cpu_s_per_rev']:.2f} -> {r['this_cpu_s_per_rev']:.2f}"
                          for r in rows)
        print(f"  {config:7s} CPU s/rev base -> this: {pairs}; ratio this/base median "
              f"{med:.2f} ({1 / med:.2f}x faster)", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return result


if __name__ == "__main__":
    main()
