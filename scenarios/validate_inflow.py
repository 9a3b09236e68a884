"""Coupled rotor + wake (A + W, no vortex) against momentum theory (DESIGN.md section 7).

For each advance ratio the isolated-rotor graph (scenarios/graphs/isolated_rotor.toml) is
trimmed by the orchestrator's run protocol to C_T* = 0.00449 with zero cyclic flapping; the
wake velocity at the blades over the last trim revolution (the trim record) gives the mean
induced inflow over the disc, area-weighted over the lifting-line segments (weights r dr),
compared with

- hover: momentum theory lambda = kappa sqrt(C_T / 2), with an induced-power factor
  kappa = 1.15 (the usual value for a real, non-uniform hover inflow; Johnson, Helicopter
  Theory, section 4.1; Leishman, Principles of Helicopter Aerodynamics, section 3.3);
- forward flight: Glauert, lambda_i = C_T / (2 sqrt(mu^2 + lambda_i^2)) (shaft vertical, no
  climb), with kappa = 1: Glauert's value is the momentum (mean) induced velocity itself. A disc
  in edgewise flow is, seen from far downstream, an elliptically loaded wing of span 2R, whose
  downwash is uniform and equal to the momentum value; the classical skewed-wake models built on
  it (Coleman et al. 1945, Drees 1949) have lambda = lambda_0 (1 + k_x r cos psi) with
  lambda_0 = Glauert, so their disc mean is Glauert's value. An induced-power factor (~1.15)
  multiplies the power, integral of lambda dT, not the mean inflow.

Also printed: the longitudinal inflow gradient k_x = lambda_c / lambda_0 from the least-squares
fit lambda = lambda_0 + r (lambda_c cos psi + lambda_s sin psi) over the blades (psi = 0 aft),
against Coleman k_x = tan(chi / 2) and Drees k_x = 4/3 (1 - cos chi - 1.8 mu^2) / sin chi,
chi = atan(mu / lambda) the wake skew angle (Leishman, Principles of Helicopter Aerodynamics,
sec. 3.5.2).

Pass: within 15 %, and the trim met C_T* to 0.2 %. Grid and times: by default
scenarios/demo.toml's coarse grid (wake cells 0.2 R, 10 stations, 36 steps a revolution); the
grid needed in forward flight, and the measured numbers, are in docs/wake.md ("Forward
flight"). Usage:

    .venv/bin/python scenarios/validate_inflow.py [--mu 0 0.1 0.2 0.3] [--mode inprocess]
        [--grid scenarios/default.toml] [--wake key=value ...] [--rigid SIGMA]

--rigid compares the inflow gradients with those of a rigid wake of the same circulation
(docs/wake.md "The lateral inflow gradient").
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

from orchestrator.validation import CT_STAR, run_case, skew_gradients

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mu", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3])
    ap.add_argument("--mode", default="inprocess", choices=("inprocess", "fmi"))
    ap.add_argument("--spinup", type=int, default=6)
    ap.add_argument("--trim-revs", type=int, default=2)
    ap.add_argument("--trim-iter", type=int, default=5)
    ap.add_argument("--grid", default=str(HERE / "demo.toml"),
                    help="run file whose [build], [wake] and steps_per_rev are used "
                         "(default the demo's coarse grid; scenarios/default.toml for the "
                         "components' default grid)")
    ap.add_argument("--wake", nargs="*", default=[], metavar="KEY=VALUE",
                    help="WakeConfig overrides, e.g. stretching=conservative "
                         "deposit_kernel=solenoidal grid_h=0.05")
    ap.add_argument("--rigid", type=float, default=None, metavar="SIGMA",
                    help="also the lateral and longitudinal gradients of a rigid wake of the "
                         "trimmed circulation (components/rotor/rigid_wake.py) with Gaussian "
                         "cores SIGMA (R), over one more revolution, beside W's over it "
                         "(measured in process only)")
    args = ap.parse_args(argv)
    wake = {}
    for item in args.wake:
        key, _, val = item.partition("=")
        wake[key] = tomllib.loads(f"v = {val}")["v"] if val[:1].isdigit() or val[:1] in "-." \
            else val
    ok = True
    print(f"{'mu':>5} {'CT':>9} {'lambda_i':>9} {'theory':>9} {'ratio':>6} {'k_x':>6} "
          f"{'Coleman':>7} {'Drees':>6} {'k_y':>6} {'trim':>5} {'wall s':>7}")
    for mu in args.mu:
        m = run_case(mu, args.grid, args.mode, args.spinup, args.trim_revs, args.trim_iter,
                     wake, progress=True, rigid_sigma=None if mu == 0 else args.rigid)
        good = abs(m["ratio"] - 1) < 0.15 and abs(m["CT"] / CT_STAR - 1) < 0.002
        kx = "" if mu == 0 else f"{m['kx']:6.2f} {skew_gradients(m['CT'], mu)[0]:7.2f} " \
            f"{skew_gradients(m['CT'], mu)[1]:6.2f} {m['ky']:+6.2f}"
        ok &= good
        print(f"{mu:5.2f} {m['CT']:9.6f} {m['lam']:9.5f} {m['theory']:9.5f} {m['ratio']:6.3f} "
              f"{kx:>29} {'yes' if m['converged'] else 'no':>5} {m['wall']:7.1f}"
              f"  {'PASS' if good else 'FAIL'}")
        if "rigid" in m:
            w_, r_ = m["revolution"], m["rigid"]
            print(f"      one more revolution: W lambda_0 {w_['lam']:.5f} k_x {w_['kx']:+.3f} "
                  f"k_y {w_['ky']:+.3f}; rigid wake (sigma {r_['sigma']:g}, {r_['revs']} revs) "
                  f"lambda_0 {r_['lam']:.5f} k_x {r_['kx']:+.3f} k_y {r_['ky']:+.3f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
