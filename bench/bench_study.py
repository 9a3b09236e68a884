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

The machine may be shared: every timed row also reports the cores the other processes kept busy
meanwhile (from /proc/stat, the machine's busy CPU time less the measured processes' own) and
the load average, and the threading rows say plainly when the machine was not idle, since their
targets (CPU/wall >= 1.8 for a lone case on two threads, two one-thread workers >= 1.9x one)
can only be met where the other processes leave the cores free.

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


def warmed_master(cfg, which: str, warmup: float, mu: float = MU):
    """(case, master, node names) of one configuration at ``mu``, positive vortex, after
    ``warmup`` revolutions: 'trim' (A + W) or 'level0' .. 'level3'."""
    from orchestrator.graph import load_graph
    from orchestrator.protocol import Case

    g = load_graph("level2" if which == "trim" else which)
    case = Case(cfg, g, mu, "positive")
    gg = g.trim_graph() if which == "trim" else g
    conns = gg.resolve()
    needed = case._needed(conns) if which != "trim" else set(gg.nodes)
    conns = [c for c in conns if c.dst in needed and (c.src in needed or c.mode == "replay")]
    nodes = {n: case.make_node(n) for n in needed}
    m = _master(case, conns, nodes)
    m.initialize(0.0)
    m.run(int(round(warmup * case.spr)))
    return case, m, needed


def time_config(cfg, which: str, revs: float, warmup: float) -> dict:
    """s/rev and CPU/wall of one configuration: 'trim' (A + W) or 'level0' .. 'level3'."""
    case, m, needed = warmed_master(cfg, which, warmup)
    n = max(1, int(round(revs * case.spr)))
    busy0 = machine_busy_s()
    t0, c0 = time.perf_counter(), time.process_time()
    m.run(n)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    busy1 = machine_busy_s()
    m.terminate()
    from components.common.threads import kernel_threads

    return {"config": which, "nodes": sorted(needed), "s_per_rev": wall * case.spr / n,
            "cpu_s_per_rev": cpu * case.spr / n, "cpu_per_wall": cpu / wall,
            "revs": n / case.spr, "threads": kernel_threads(),
            "others_cores": others_cores(busy0, busy1, cpu, wall),
            "load_average_end": os.getloadavg()[0]}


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
    """Level 2 in separate processes: one alone with threads on every core
    (ENCOUNTER_THREADS = the cores, what a lone case uses on an idle machine), one alone and two
    at once with the sweep's policy (one thread each, ENCOUNTER_THREADS=1). The speed-up is the
    throughput of the two against the one single-thread process; the load average is read before
    each launch (this machine is shared: it says how many cores the others left)."""
    from components.common.threads import _CORES

    def launch(k, threads):
        env = dict(os.environ)
        if threads == 1:
            # what a sweep worker gets: Dask's nanny starts its worker processes with this
            # environment (OPENBLAS/OMP/MKL_NUM_THREADS=1). Without it OpenBLAS keeps its own
            # thread pool, which the policy does not govern: a "one-thread" level-2 case on the
            # default grid spent 27 % of its CPU on the BLAS thread (CoarseBoundary.fill's
            # interpolation products, docs/performance.md), and two such processes no longer
            # measured what two sweep workers do.
            env.update({name: str(value) for name, value in _sweep_worker_environ().items()})
        env["ENCOUNTER_THREADS"] = str(threads)
        load = os.getloadavg()[0]
        procs = [subprocess.Popen(worker_cmd(run, revs, warmup), stdout=subprocess.PIPE,
                                  env=env, text=True) for _ in range(k)]
        out = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
        for r in out:
            r["load_average_start"] = load
        if k > 1:  # each worker counted the other among the others: it is not
            for r, other in zip(out, out[::-1]):
                if r["others_cores"] is not None:
                    r["others_cores"] = max(0.0, r["others_cores"] - other["cpu_per_wall"])
        return out

    lone = launch(1, _CORES)[0]
    one = launch(1, 1)[0]
    two = launch(2, 1)
    return {"cores": _CORES, "lone_threads": lone, "one_single_thread": one,
            "two_single_thread": two,
            "speedup": 2.0 * one["s_per_rev"] / float(np.mean([r["s_per_rev"] for r in two]))}


def _sweep_worker_environ() -> dict:
    """The environment Dask's nanny gives a sweep's worker processes before they start."""
    import dask
    import distributed  # noqa: F401  (registers the distributed.* configuration)

    return dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {})


def machine_busy_s() -> float | None:
    """CPU seconds the whole machine has spent busy since boot (/proc/stat: user, nice, system,
    irq, softirq, steal), None where there is no /proc/stat. Its increase over a measurement,
    less the measured processes' own CPU time, is what the other processes took."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu":
        return None
    ticks = [int(x) for x in fields[1:9]]
    user, nice, system, _idle, _iowait, irq, softirq, steal = ticks
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def others_cores(busy0, busy1, own_cpu: float, wall: float) -> float | None:
    """Cores the other processes kept busy on average over a measurement of ``wall`` seconds."""
    if busy0 is None or busy1 is None or wall <= 0:
        return None
    return max(0.0, (busy1 - busy0 - own_cpu) / wall)


def idle_note(others: float | None, load: float, cores: int) -> str:
    """What the rest of the machine did during a measurement, and what that means for it."""
    took = "" if others is None else f"the other processes took {others:.2f} of the cores, "
    if others is not None and others < 0.1:
        return f"{took}load average {load:.1f}: an idle machine"
    return (f"{took}load average {load:.1f} on {cores} cores: NOT an idle machine; wall-clock "
            f"figures, CPU/wall and the speed-up say what the others left, not what the code "
            f"can use: re-measure on an idle machine")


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
    from components.common.threads import _CORES, kernel_threads

    rows = {}
    load0 = os.getloadavg()[0]
    print(f"grid from {args.run}, {cfg.time.steps_per_rev} steps/rev, mu {MU}, in-process, "
          f"{args.warmup:g} warm-up + {args.revs:g} timed revolutions, "
          f"{kernel_threads()} thread(s) by the policy (components/common/threads.py)\n"
          f"  load average {load0:.1f} on {_CORES} cores at the start")
    for which in ("trim", "level2", "level1", "level0", "level3"):
        r = time_config(cfg, which, args.revs, args.warmup)
        rows[which] = r
        others = "?" if r["others_cores"] is None else f"{r['others_cores']:.2f}"
        print(f"  {which:>7} ({'+'.join(r['nodes'])}): {r['s_per_rev']:7.2f} s/rev, "
              f"CPU/wall {r['cpu_per_wall']:.2f}, {r['cpu_s_per_rev']:6.2f} CPU s/rev, "
              f"{r['threads']} thread(s); others took {others} cores, load average "
              f"{r['load_average_end']:.1f}", flush=True)
    res = {"run": args.run, "mu": MU, "load_average_start": load0, "configs": rows}
    if not args.smoke:
        sp = two_worker_speedup(args.run, args.revs, args.warmup)
        res["two_workers"] = sp
        lone, one = sp["lone_threads"], sp["one_single_thread"]
        two = ", ".join(f"{r['s_per_rev']:.2f}" for r in sp["two_single_thread"])
        print(f"  level 2, a lone case on {sp['cores']} threads (target CPU/wall >= 1.8): "
              f"{lone['s_per_rev']:.2f} s/rev, CPU/wall {lone['cpu_per_wall']:.2f} "
              f"({idle_note(lone['others_cores'], lone['load_average_start'], sp['cores'])})")
        pair = sp["two_single_thread"]
        pair_note = idle_note(max(r["others_cores"] or 0.0 for r in pair),
                              pair[0]["load_average_start"], sp["cores"])
        print(f"  level 2, sweep workers of one thread (target two >= 1.9 x one): one alone "
              f"{one['s_per_rev']:.2f} s/rev (CPU/wall {one['cpu_per_wall']:.2f}); two at once "
              f"{two} s/rev each: throughput {sp['speedup']:.2f} x one "
              f"({pair_note})")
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
