"""Seconds per rotor revolution of each coupling level and of the trim system on the grid of a run
file (default scenarios/default.toml: the components' default grids, 72 steps a revolution),
in-process, with the CPU/wall ratio of the process (how many cores it kept busy), and the
speed-up of two worker processes running a case each over one alone (what a two-worker sweep
gains).

Each configuration starts from an empty wake with locked controls (theta0 = 8 deg, theta1s =
-1.5 deg) at mu = 0.05, runs ``--warmup`` revolutions (numba cache load, FFT plans, the tip
vortices established) and then times ``--revs`` revolutions. Level 3 replays a zero wake
velocity at the blades (its cost does not depend on the values). The study estimate is the
per-case cost of the protocol of scenarios/default.toml (spin-up, trim iterations, settle,
window) times its case count, divided by the two-worker speed-up.

    .venv/bin/python bench/bench_study.py [--smoke] [--revs 1] [--warmup 1] [--json FILE]
    .venv/bin/python bench/bench_study.py --worker 2 --revs 1   (one case, prints JSON)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MU = 0.05


def _master(case, graph_conns, nodes):
    from orchestrator.master import Master

    ctrl = {(case.rotor, "theta0"): np.radians(8.0), (case.rotor, "theta1c"): 0.0,
            (case.rotor, "theta1s"): np.radians(-1.5)}
    replays = {}
    for c in graph_conns:
        if c.mode == "replay":
            size = nodes[c.dst].port_size(c.dst_port, "input")
            replays[c] = np.zeros((case.spr, size))
    return Master(nodes, graph_conns, case.dt, case.spr, controls=ctrl, replays=replays)


def time_config(cfg, which: str, revs: float, warmup: float) -> dict:
    """s/rev and CPU/wall of one configuration: 'trim' (A + W) or 'level0' .. 'level3'."""
    from orchestrator.graph import load_graph
    from orchestrator.protocol import Case

    g = load_graph("level2" if which == "trim" else which)
    case = Case(cfg, g, MU, "positive")
    gg = g.trim_graph() if which == "trim" else g
    conns = gg.resolve()
    needed = case._needed(conns) if which != "trim" else set(gg.nodes)
    conns = [c for c in conns if c.dst in needed and (c.src in needed or c.mode == "replay")]
    nodes = {n: case.make_node(n) for n in needed}
    m = _master(case, conns, nodes)
    m.initialize(0.0)
    m.run(int(round(warmup * case.spr)))
    n = max(1, int(round(revs * case.spr)))
    t0, c0 = time.perf_counter(), time.process_time()
    m.run(n)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    m.terminate()
    return {"config": which, "nodes": sorted(needed), "s_per_rev": wall * case.spr / n,
            "cpu_s_per_rev": cpu * case.spr / n, "cpu_per_wall": cpu / wall,
            "revs": n / case.spr}


def study_estimate(cfg, s_rev: dict, speedup: float | None) -> dict:
    """Wall time of the run file's study from the measured per-revolution costs: each case
    trims (spin-up + trim_max_revs x iterations, the worst case) then settles and measures."""
    tm = cfg.time
    trim_revs = tm.spinup_revs + tm.trim_max_revs * tm.trim_max_iter
    enc_revs = tm.settle_revs + tm.window_revs
    levels = [cfg.level_of(g) for g in cfg.graphs if cfg.level_of(g) != ""]
    n_cases = len(cfg.mu) * len(cfg.senses)
    per_case = {lv: trim_revs * s_rev["trim"] + enc_revs * s_rev[f"level{lv}"] for lv in levels}
    serial = n_cases * sum(per_case.values())
    return {"cases": n_cases * len(levels), "trim_revs_per_case": trim_revs,
            "encounter_revs_per_case": enc_revs, "serial_h": serial / 3600,
            "two_workers_h": serial / 3600 / speedup if speedup else None,
            "note": "estimate: measured s/rev times the protocol's revolutions (trim at its "
                    "iteration limit), not a measured run of the study"}


def worker_cmd(run: str, revs: float, warmup: float) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), "--run", run, "--worker", "level2",
            "--revs", str(revs), "--warmup", str(warmup)]


def two_worker_speedup(run: str, revs: float, warmup: float) -> dict:
    """Level 2 in separate processes: one alone with the lone-case policy (threads), one alone
    and two at once with the sweep's policy (ENCOUNTER_THREADS=1). The speed-up is the
    throughput of the two against the one single-thread process."""

    def launch(k, threads):
        env = dict(os.environ)
        env.pop("ENCOUNTER_THREADS", None)
        if threads:
            env["ENCOUNTER_THREADS"] = str(threads)
        procs = [subprocess.Popen(worker_cmd(run, revs, warmup), stdout=subprocess.PIPE,
                                  env=env, text=True) for _ in range(k)]
        return [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]

    lone = launch(1, None)[0]
    one = launch(1, 1)[0]
    two = launch(2, 1)
    return {"lone_threads": lone, "one_single_thread": one, "two_single_thread": two,
            "speedup": 2.0 * one["s_per_rev"] / float(np.mean([r["s_per_rev"] for r in two]))}


def main(argv=None) -> dict:
    from orchestrator.runfile import load_run_config

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=str(ROOT / "scenarios" / "default.toml"))
    ap.add_argument("--revs", type=float, default=1.0)
    ap.add_argument("--warmup", type=float, default=1.0)
    ap.add_argument("--smoke", action="store_true",
                    help="scenarios/demo.toml, a few steps, no two-worker run (CI)")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    if args.smoke:
        args.run, args.revs, args.warmup = str(ROOT / "scenarios" / "demo.toml"), 0.05, 0.05
    cfg = load_run_config(args.run)
    cfg.mode = "inprocess"
    if args.worker:
        print(json.dumps(time_config(cfg, args.worker, args.revs, args.warmup)))
        return {}
    rows = {}
    print(f"grid from {args.run}, {cfg.time.steps_per_rev} steps/rev, mu {MU}, in-process, "
          f"{args.warmup:g} warm-up + {args.revs:g} timed revolutions "
          f"(load average {os.getloadavg()[0]:.1f})")
    for which in ("trim", "level2", "level1", "level0", "level3"):
        r = time_config(cfg, which, args.revs, args.warmup)
        rows[which] = r
        print(f"  {which:>7} ({'+'.join(r['nodes'])}): {r['s_per_rev']:7.2f} s/rev, "
              f"CPU/wall {r['cpu_per_wall']:.2f}, {r['cpu_s_per_rev']:6.2f} CPU s/rev",
              flush=True)
    res = {"run": args.run, "mu": MU, "configs": rows}
    if not args.smoke:
        sp = two_worker_speedup(args.run, args.revs, args.warmup)
        res["two_workers"] = sp
        lone, one = sp["lone_threads"], sp["one_single_thread"]
        two = ", ".join(f"{r['s_per_rev']:.2f}" for r in sp["two_single_thread"])
        print(f"  level 2 in its own process: threads {lone['s_per_rev']:.2f} s/rev (CPU/wall "
              f"{lone['cpu_per_wall']:.2f}); one thread {one['s_per_rev']:.2f} s/rev; two "
              f"one-thread processes at once {two} s/rev each: speed-up {sp['speedup']:.2f}")
    est = study_estimate(cfg, {k: v["s_per_rev"] for k, v in rows.items()},
                         res.get("two_workers", {}).get("speedup"))
    res["study"] = est
    two = f"{est['two_workers_h']:.2f} h" if est["two_workers_h"] else "not measured"
    print(f"  study of {args.run}: {est['cases']} cases, {est['serial_h']:.2f} h serially, "
          f"{two} with two workers ({est['note']})")
    # on a machine whose cores are free, a single-thread case's wall time is its CPU time, and
    # two workers take half of it
    free = study_estimate(cfg, {k: v["cpu_s_per_rev"] for k, v in rows.items()}, 2.0)
    res["study_cpu"] = free
    print(f"  the same from the CPU seconds a revolution (what free cores would give): "
          f"{free['serial_h']:.2f} h serially, {free['two_workers_h']:.2f} h on two free cores")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return res


if __name__ == "__main__":
    main()
