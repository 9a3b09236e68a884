"""The importer process exits cleanly after running an FMU (issue: "corrupted double-linked list",
exit 134, at the exit of `fmpy simulate` of the Rotor, in libgfortran's unit clean-up).

Cause (measured, fmus/pythonfmu_compat.py: finalize_wrapper_before_exit): pythonfmu's C library
tears down its Python state in its destructor at process exit, after the interpreter is gone;
the FMU now runs that clean-up from an atexit hook. Without it 7 of 8 runs of this kind aborted
(20 of 20 with the scipy BLAS preload also removed). Thirty runs, each one communication step,
all must exit 0.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from test_fmu_components import DT, SMALL_BUILD

from fmus.build import build_fmu

RUNS = 30


def test_fmpy_simulate_exits_cleanly_every_time(fmu_dir, tmp_path):
    path = build_fmu("Rotor", SMALL_BUILD, fmu_dir)
    fmpy = Path(sys.executable).parent / "fmpy"
    codes = []
    for i in range(RUNS):
        out = tmp_path / f"run{i}.csv"
        run = subprocess.run([str(fmpy), "simulate", str(path), "--stop-time", repr(DT),
                              "--output-interval", repr(DT), "--start-values", "inflow_model",
                              "uniform", "--output-file", str(out)],
                             capture_output=True, text=True, cwd=tmp_path, timeout=300)
        codes.append(run.returncode)
        assert "corrupted" not in run.stderr, (i, run.stderr[-500:])
        assert len(out.read_text().splitlines()) == 3  # header, t = 0 and t = DT
    assert codes == [0] * RUNS, codes
