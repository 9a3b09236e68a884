"""Cost of one rotor step (component A alone, in-process): 3 blades x 20 stations, Eq. 20 lift,
RK4 sub-steps, lifting-line circulation and loads, the t + dt probe prediction, hub loads.

Run: .venv/bin/python bench/bench_rotor.py
"""

from __future__ import annotations

import math
import os
import time

from components.rotor import RotorComponent, RotorConfig, kernels


def bench_step(steps_per_rev: int, inflow: str, n: int = 3000) -> tuple[float, float, int]:
    rotor = RotorComponent(RotorConfig(inflow_model=inflow, theta0=math.radians(9)))
    dt = 2 * math.pi / steps_per_rev
    rotor.initialize(0.0, dt)
    for _ in range(200):          # warm-up (numba compile or cache load)
        rotor.do_step(rotor.time, dt)
    t0 = time.perf_counter()
    c0 = time.process_time()
    for _ in range(n):
        rotor.do_step(rotor.time, dt)
    return ((time.perf_counter() - t0) / n, (time.process_time() - c0) / n, rotor._nsub(dt))


def bench_rhs(n: int = 20000) -> float:
    rotor = RotorComponent(RotorConfig(theta0=0.1))
    rotor.initialize(0.0, 0.05)
    y = rotor._y.copy()
    args = (rotor._ctrl, rotor._par, rotor._ipar, rotor.r_mid, rotor.ds, rotor._vext,
            rotor._dydt, rotor._gam, rotor._force, rotor._xcol, rotor._tot)
    kernels.rhs(0.0, y, *args)
    t0 = time.perf_counter()
    for _ in range(n):
        kernels.rhs(0.0, y, *args)
    return (time.perf_counter() - t0) / n


def main() -> None:
    print("rotor A: 3 blades x 20 stations, Eq. 20 lift, RK4, max_substep 0.1 "
          f"(load average {os.getloadavg()[0]:.1f})")
    print(f"  one load evaluation (rhs kernel, 60 sections): {bench_rhs() * 1e6:7.1f} us")
    for spr in (72, 36, 18):
        for inflow in ("external", "dynamic"):
            wall, cpu, nsub = bench_step(spr, inflow)
            print(f"  do_step, {spr:3d} steps/rev ({nsub} RK4 sub-steps), {inflow:8s}: "
                  f"{wall * 1e6:7.1f} us wall, {cpu * 1e6:7.1f} us CPU per macro step")


if __name__ == "__main__":
    main()
