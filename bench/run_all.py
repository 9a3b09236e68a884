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
#: the benchmarks that write a JSON record, and the key it is stored under
RECORDED = {"bench_kernels.py": "kernels", "bench_study.py": "study"}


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
    scripts = sorted(HERE.glob("bench_*.py"))
    if args.smoke or args.recorded:
        scripts = [s for s in scripts if s.name in RECORDED]
    record = {"commit": commit(), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "load_average_1min": os.getloadavg()[0], "cpus": os.cpu_count(),
              "smoke": args.smoke}
    status = 0
    with tempfile.TemporaryDirectory(prefix="bench_") as tmp:
        for script in scripts:
            print(f"=== {script.name} ===", flush=True)
            cmd = [sys.executable, str(script)]
            js = Path(tmp) / f"{script.stem}.json"
            if script.name in RECORDED:
                cmd += ["--json", str(js)] + (["--smoke"] if args.smoke else [])
            t0 = time.perf_counter()
            rc = subprocess.call(cmd)
            print(f"=== {script.name}: exit {rc}, {time.perf_counter() - t0:.1f} s wall ===\n",
                  flush=True)
            status = status or rc
            if js.exists():
                record[RECORDED[script.name]] = json.loads(js.read_text())
    Path(args.out).write_text(json.dumps(record, indent=1) + "\n")
    print(f"results written to {args.out}")
    return status


if __name__ == "__main__":
    sys.exit(main())
