"""Coupled-run cost: wall time per rotor revolution through the FMUs (fmpy FMU2Slave over the
pythonfmu adapter) against the in-process master over the same component libraries.

Target (DESIGN.md section 5): FMI / in-process <= 1.10. Runs the level-2 graph (A + W + frozen V)
at mu = 0.1 with locked controls from t = 0 on the grid of a run file (default
scenarios/default.toml, the components' default grid), after one warm-up revolution per mode
(numba compilation, FMU extraction), and prints seconds per revolution, the ratio and the share
of each node's do_step.

    .venv/bin/python bench/bench_coupled.py [--run scenarios/demo.toml] [--revs 2] [--level 2]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def timed_run(case, mode: str, revs: int, warmup: int = 1):
    from orchestrator.master import Master

    case.cfg.mode = mode
    g = case.graph
    nodes = {n: case.make_node(n) for n in g.nodes}
    ctrl = {(case.rotor, "theta0"): np.radians(8.0), (case.rotor, "theta1c"): 0.0,
            (case.rotor, "theta1s"): np.radians(-1.5)}
    m = Master(nodes, g.resolve(), case.dt, case.spr, controls=ctrl,
               record_ports={case.rotor: ["CT", "beta0", "beta1c", "beta1s", "psi"]})
    m.initialize(0.0)
    m.run(warmup * case.spr)
    per_node = {n: 0.0 for n in nodes}
    step = {n: node.step for n, node in nodes.items()}

    def timed(n):
        def f(t, dt):
            t0 = time.perf_counter()
            step[n](t, dt)
            per_node[n] += time.perf_counter() - t0
        return f

    for n, node in nodes.items():
        node.step = timed(n)
    t0 = time.perf_counter()
    m.run(revs * case.spr)
    wall = time.perf_counter() - t0
    ct = float(m.value(case.rotor, "CT")[0])
    m.terminate()
    return wall / revs, {n: v / revs for n, v in per_node.items()}, ct


def main(argv=None) -> int:
    from orchestrator.protocol import Case
    from orchestrator.runfile import load_run_config

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=str(ROOT / "scenarios" / "default.toml"))
    ap.add_argument("--revs", type=int, default=2)
    ap.add_argument("--level", type=int, default=2, choices=(0, 1, 2, 3))
    ap.add_argument("--mu", type=float, default=0.1)
    ap.add_argument("--order", nargs=2, default=None,
                    help="one measurement order only (default: both orders, averaged, because "
                         "whichever mode runs first pays ~10 %% for cold caches)")
    args = ap.parse_args(argv)
    cfg = load_run_config(args.run)
    from orchestrator.graph import load_graph

    g = load_graph(f"level{args.level}")
    if g.replay_connections():
        raise SystemExit("bench: choose a level without replay links (0-2)")
    orders = [args.order] if args.order else [["inprocess", "fmi"], ["fmi", "inprocess"]]
    ratios = []
    for order in orders:
        results = {}
        for mode in order:
            case = Case(cfg, g, args.mu, "positive")
            results[mode] = timed_run(case, mode, args.revs)
            s, per, ct = results[mode]
            share = ", ".join(f"{n} {v:.2f} s" for n, v in per.items())
            print(f"{mode:>9}: {s:7.2f} s/rev (do_step: {share}; master exchange and FMI calls "
                  f"outside do_step {s - sum(per.values()):.3f} s/rev); CT at end {ct:.6f}")
        ratio = results["fmi"][0] / results["inprocess"][0]
        ratios.append(ratio)
        over = {m: r[0] - sum(r[1].values()) for m, r in results.items()}
        print(f"exchange overhead FMI - in-process: {over['fmi'] - over['inprocess']:.3f} s/rev = "
              f"{(over['fmi'] - over['inprocess']) / results['inprocess'][0]:.2%} of a revolution "
              f"(the part of the ratio the master is responsible for)")
        same = results["fmi"][2] == results["inprocess"][2]
        print(f"order {' then '.join(order)}: FMI / in-process wall time per revolution "
              f"{ratio:.3f}; identical CT: {same}")
    print(f"FMI / in-process wall time per revolution, geometric mean over the orders: "
          f"{float(np.exp(np.mean(np.log(ratios)))):.3f} (target <= 1.10); grid from {args.run}, "
          f"{cfg.time.steps_per_rev} steps/rev, level {args.level}, mu {args.mu}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
