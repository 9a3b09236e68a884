"""Run every benchmark in bench/ in turn, print their reports and write bench/results.json
(`make bench`).

bench_kernels.py (transport kernels against a fused pass, the velocity solve against the bare
FFT of the grid) and bench_study.py (s/revolution of each level and the trim, CPU/wall, the
two-worker speed-up, the study estimate) write their rows into results.json with the commit and
the load average, for comparison between commits. Timings live here, never in tests.

    .venv/bin/python bench/run_all.py [--smoke | --recorded] [--out bench/results.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the benchmarks that write a JSON record: (script, key it is stored under, extra arguments);
#: bench_study.py runs on the components' default grids and on the paper study's
#: (scenarios/fig4.toml: W 0.2 R, V 0.3 R in the 6 R box)
RECORDED = [("bench_kernels.py", "kernels", []), ("bench_study.py", "study", []),
            ("bench_study.py", "study_paper_grid", ["--run", "scenarios/fig4.toml"])]


def commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], cwd=HERE,
                                       text=True, stderr=subprocess.DEVNULL).strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true",
                    help="only the recorded benchmarks, at tiny sizes (the test suite's check)")
    ap.add_argument("--recorded", action="store_true",
                    help="only the benchmarks whose figures go into the record, full size")
    ap.add_argument("--out", default=str(HERE / "results.json"))
    args = ap.parse_args(argv)
    recorded = {name for name, _, _ in RECORDED}
    runs = [(HERE / name, key, extra) for name, key, extra in RECORDED]
    if not (args.smoke or args.recorded):
        runs += [(s, None, []) for s in sorted(HERE.glob("bench_*.py")) if s.name not in recorded]
    if args.smoke:  # the smoke sizes do not depend on the run file
        runs = [r for r in runs if not r[2]]
    record = {"commit": commit(), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "load_average_1min": os.getloadavg()[0], "cpus": os.cpu_count(),
              "smoke": args.smoke}
    status = 0
    with tempfile.TemporaryDirectory(prefix="bench_") as tmp:
        for script, key, extra in runs:
            print(f"=== {script.name} {' '.join(extra)} ===", flush=True)
            cmd = [sys.executable, str(script), *extra]
            js = Path(tmp) / f"{key}.json"
            if key is not None:
                cmd += ["--json", str(js)] + (["--smoke"] if args.smoke else [])
            t0 = time.perf_counter()
            rc = subprocess.call(cmd, cwd=HERE.parent)
            print(f"=== {script.name}: exit {rc}, {time.perf_counter() - t0:.1f} s wall ===\n",
                  flush=True)
            status = status or rc
            if key is not None and js.exists():
                record[key] = json.loads(js.read_text())
    Path(args.out).write_text(json.dumps(record, indent=1) + "\n")
    print(f"results written to {args.out}")
    return status


if __name__ == "__main__":
    sys.exit(main())
