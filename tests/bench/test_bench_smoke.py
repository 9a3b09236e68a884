"""The benchmarks run (tiny sizes, no timing assertions: timings belong in bench/) and write the
record `make bench` keeps in bench/results.json."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_bench_smoke_writes_record(tmp_path):
    out = tmp_path / "results.json"
    subprocess.run([sys.executable, str(ROOT / "bench" / "run_all.py"), "--smoke", "--out",
                    str(out)], check=True, cwd=ROOT, capture_output=True, text=True)
    rec = json.loads(out.read_text())
    kernels = {r["kernel"] for r in rec["kernels"]["transport"]}
    assert {"sweep x", "sweep y", "sweep z", "stretch rate"} <= kernels
    for r in rec["kernels"]["transport"]:
        assert r["fused_passes"] > 0 and r["Mcell_updates_per_s"] > 0
    assert all(r["bare_ffts"] > 0 for r in rec["kernels"]["velocity"])
    assert set(rec["study"]["configs"]) == {"trim", "level0", "level1", "level2", "level3"}
    assert rec["study"]["study"]["cases"] > 0
