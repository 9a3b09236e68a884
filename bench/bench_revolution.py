"""Where one developed revolution goes, and the floor the bare FFT sets under it (issue 11's
per-revolution target).

One case of each configuration (level 2 and level 0 by default) on the grid of a run file, the
components in this process (not through the FMUs), one thread, after a warm-up: every velocity
solve (``FreeSpaceVelocity.velocity`` and ``.velocities``) and every transport step
(``VorticityTransport.step``) is counted and timed by wrapping the methods, so the figures are
per call and per revolution of the real case, not of a synthetic field. Then, for each grid that
was solved, the bare FFT of that grid (a forward and an inverse real 3-D transform of three
components on the grid's own shape, in the solve's precision; bench_kernels.py's reference) is
timed in the same run.

What it prints, per configuration: the solves a revolution and their cost in bare FFTs, the
transport steps and their cost, the rest (the rotor, the exchange, the outputs), and the
**floor**: the seconds a revolution would take if each solve cost exactly 1 bare FFT and nothing
else cost anything. A per-revolution target below that floor cannot be met by making the solve
and the kernels cheaper; only by solving less often or on fewer cells.

    .venv/bin/python bench/bench_revolution.py [--run scenarios/fig4.toml]
        [--configs level2 level0] [--warmup 1] [--revs 1] [--json FILE]
"""

from __future__ import annotations

import os

os.environ.setdefault("ENCOUNTER_THREADS", "1")  # before numba's thread count is set

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_kernels import bare_fft, paired  # noqa: E402
from bench_study import MU, warmed_master  # noqa: E402

from components.vtm.transport import VorticityTransport  # noqa: E402
from components.vtm.velocity import FreeSpaceVelocity  # noqa: E402


class Tally:
    """Calls and thread-CPU seconds of the wrapped methods, by (what, key of the object)."""

    def __init__(self):
        self.calls = defaultdict(int)
        self.seconds = defaultdict(float)
        self.on = False

    def wrap(self, cls, name: str, what: str, key_of, nesting: dict | None = None) -> None:
        """Time cls.name under (what, key_of(obj)). Methods given the same ``nesting`` dict
        count once when one calls another (the outer call is timed)."""
        original = getattr(cls, name)
        nesting = {"depth": 0} if nesting is None else nesting
        tally = self

        def timed(obj, *args, **kwargs):
            if not tally.on or nesting["depth"]:
                return original(obj, *args, **kwargs)
            nesting["depth"] += 1
            t0 = time.thread_time()
            try:
                return original(obj, *args, **kwargs)
            finally:
                nesting["depth"] -= 1
                key = (what, *key_of(obj))
                tally.calls[key] += 1
                tally.seconds[key] += time.thread_time() - t0

        setattr(cls, name, timed)


def instrument(tally: Tally) -> None:
    """Wrap the solves, the transport step and the nodes' steps (once a process). A solve is a
    call of velocity() or velocities(); a Hockney velocities(), which calls velocity(), counts
    once. A node's step includes the solves and transport steps it makes."""
    from orchestrator.master import InProcessNode

    solves = {"depth": 0}
    for name in ("velocity", "velocities"):
        tally.wrap(FreeSpaceVelocity, name, "solve",
                   lambda s: (tuple(s.grid.shape), np.dtype(s._real).name), solves)
    tally.wrap(VorticityTransport, "step", "transport step", lambda t: (tuple(t.grid.shape), ""))
    tally.wrap(InProcessNode, "_step", "node step", lambda n: (n.name, n.kind))


def bare_fft_s(shape, precision: str, repeat: int = 15) -> float:
    omega = np.random.default_rng(0).standard_normal((3, *shape)).astype(np.dtype(precision))
    t, _, _ = paired(lambda: bare_fft(omega, 1), lambda: bare_fft(omega, 1), repeat,
                     time.thread_time)
    return t


def measure(cfg, which: str, warmup: float, revs: float, tally: Tally) -> dict:
    tally.calls.clear()
    tally.seconds.clear()
    case, m, _ = warmed_master(cfg, which, warmup)
    n = max(1, int(round(revs * case.spr)))
    tally.on = True
    c0 = time.thread_time()
    m.run(n)
    total = (time.thread_time() - c0) * case.spr / n
    tally.on = False
    m.terminate()
    per_rev = case.spr / n
    rows, solve_s, step_s, floor = [], 0.0, 0.0, 0.0
    ffts = {}
    for (what, shape, prec), calls in sorted(tally.calls.items()):
        s = tally.seconds[(what, shape, prec)] * per_rev
        row = {"what": what, "shape": list(shape) if what != "node step" else shape,
               "precision": prec,
               "calls_per_rev": calls * per_rev, "s_per_rev": s,
               "ms_per_call": 1e3 * s / (calls * per_rev)}
        if what == "solve":
            if (shape, prec) not in ffts:
                ffts[(shape, prec)] = bare_fft_s(shape, prec)
            row["bare_fft_ms"] = 1e3 * ffts[(shape, prec)]
            row["bare_ffts_per_solve"] = row["ms_per_call"] / row["bare_fft_ms"]
            solve_s += s
            floor += calls * per_rev * ffts[(shape, prec)]
        elif what == "transport step":
            step_s += s
        rows.append(row)
    return {"config": which, "cpu_s_per_rev": total, "solve_s_per_rev": solve_s,
            "transport_s_per_rev": step_s, "rest_s_per_rev": total - solve_s - step_s,
            "floor_s_per_rev": floor, "rows": rows}


def report(r: dict) -> None:
    t = r["cpu_s_per_rev"]
    print(f"{r['config']}: {t:.2f} CPU s/rev; solves {r['solve_s_per_rev']:.2f} s "
          f"({100 * r['solve_s_per_rev'] / t:.0f} %), transport {r['transport_s_per_rev']:.2f} s "
          f"({100 * r['transport_s_per_rev'] / t:.0f} %), the rest "
          f"{r['rest_s_per_rev']:.2f} s ({100 * r['rest_s_per_rev'] / t:.0f} %); node steps "
          "include their solves and transport steps")
    for row in r["rows"]:
        shape = row["shape"] if isinstance(row["shape"], str) else "x".join(map(str, row["shape"]))
        line = (f"  {row['what']:15s} {shape:12s} {row['precision']:8s} "
                f"{row['calls_per_rev']:6.0f} a rev, {row['ms_per_call']:7.2f} ms each")
        if "bare_fft_ms" in row:
            line += (f", bare FFT {row['bare_fft_ms']:.2f} ms: "
                     f"{row['bare_ffts_per_solve']:.1f} bare FFTs a solve")
        print(line)
    print(f"  floor (every solve at 1 bare FFT, nothing else): {r['floor_s_per_rev']:.2f} s/rev "
          f"= {r['floor_s_per_rev'] / t:.2f} of the revolution")


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default="scenarios/fig4.toml")
    ap.add_argument("--configs", nargs="+", default=["level2", "level0"])
    ap.add_argument("--warmup", type=float, default=1.0)
    ap.add_argument("--revs", type=float, default=1.0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    from orchestrator.runfile import load_run_config

    # in process: an FMU runs the copy of the components in its resources/, which the wrappers
    # do not reach (the same code: tests/fmus compare the two)
    cfg = dataclasses.replace(load_run_config(ROOT / args.run), mode="inprocess")
    tally = Tally()
    instrument(tally)
    out = []
    print(f"{args.run}, mu = {MU}, one thread, {args.warmup:g} warm-up + {args.revs:g} timed "
          f"revolution(s), thread CPU time")
    for which in args.configs:
        r = measure(cfg, which, args.warmup, args.revs, tally)
        report(r)
        out.append(r)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
