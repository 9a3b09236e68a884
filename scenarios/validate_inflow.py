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
        [--grid scenarios/default.toml] [--wake key=value ...]
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
KAPPA_HOVER = 1.15
KAPPA_FORWARD = 1.0
CT_STAR = 0.00449


def glauert(ct: float, mu: float) -> float:
    """Glauert's lambda_i = C_T / (2 sqrt(mu^2 + lambda_i^2)) (no climb), by fixed point."""
    lam = np.sqrt(ct / 2)
    for _ in range(200):
        lam = ct / (2 * np.sqrt(mu ** 2 + lam ** 2))
    return float(lam)


def skew_gradients(ct: float, mu: float) -> tuple[float, float]:
    """(Coleman, Drees) longitudinal gradient k_x for the skew angle chi = atan(mu / lambda)."""
    chi = float(np.arctan2(mu, glauert(ct, mu)))
    coleman = float(np.tan(chi / 2))
    drees = float(4 / 3 * (1 - np.cos(chi) - 1.8 * mu ** 2) / np.sin(chi))
    return coleman, drees


def theory(ct: float, mu: float) -> float:
    """kappa times the momentum-theory mean inflow (hover) or Glauert's (forward flight)."""
    return KAPPA_HOVER * np.sqrt(ct / 2) if mu == 0 else KAPPA_FORWARD * glauert(ct, mu)


def run_case(mu: float, grid: str | Path = HERE / "demo.toml", mode: str = "inprocess",
             spinup: int = 6, trim_revs: int = 2, trim_iter: int = 5,
             wake: dict | None = None, progress: bool = False) -> dict:
    """Trim the isolated rotor (A + W) at advance ratio mu on the grid of the run file ``grid``
    (its [build], [wake] and steps_per_rev; ``wake`` overrides [wake]) and return the disc mean
    inflow over the last trim revolution: keys CT, lam (area-weighted mean of -v_z over the
    blades), theory, ratio = lam / theory, kx (lambda_c / lambda_0), ky (lambda_s / lambda_0),
    converged, wall (s)."""
    from components.rotor import RotorConfig, station_nodes
    from orchestrator.graph import Connection
    from orchestrator.protocol import Case
    from orchestrator.runfile import run_config_from_dict

    t0 = time.perf_counter()
    demo = tomllib.loads(Path(grid).read_text())
    doc = {"components": "real", "mode": mode, "fmu_dir": "build/fmus",
           "cases": {"graphs": [str(HERE / "graphs" / "isolated_rotor.toml")], "mu": [mu],
                     "senses": ["positive"]},
           "time": {"steps_per_rev": demo["time"]["steps_per_rev"],
                    "spinup_revs": spinup, "trim_revs": trim_revs,
                    "trim_max_iter": trim_iter,
                    "settle_revs": 1, "window_revs": 2},
           "build": demo.get("build", {}), "wake": {**demo.get("wake", {}), **(wake or {})},
           "output": {"plots": False, "progress": progress}}
    cfg = run_config_from_dict(doc)
    case = Case(cfg, cfg.graphs[0], mu, "positive")
    res = case.run()
    table = res.trim.inflow_tables[Connection("W", "v_probe", "A", "v_wake")]
    rc = RotorConfig(**{k: v for k, v in case.params["A"].items()})
    nodes, mids = station_nodes(rc)
    w = mids * np.diff(nodes)
    spr = table.shape[0]
    lam_b = -table.reshape(spr, rc.n_blades, rc.n_stations, 3)[..., 2]
    lam = float(np.sum(lam_b.mean(axis=(0, 1)) * w) / np.sum(w))
    # row i is the inflow for the step from t = i dt, blade k at psi_k = t + 2 pi k / N
    # (components/rotor/kernels.py); least squares lambda_0 + r (lambda_c cos + lambda_s sin)
    psi = (2 * np.pi * np.arange(spr)[:, None] / spr
           + 2 * np.pi * np.arange(rc.n_blades)[None, :] / rc.n_blades)
    psi = np.broadcast_to(psi[..., None], lam_b.shape)
    r = np.broadcast_to(mids, lam_b.shape)
    sw = np.sqrt(np.broadcast_to(w, lam_b.shape)).ravel()
    a = np.stack([np.ones(r.size), (r * np.cos(psi)).ravel(), (r * np.sin(psi)).ravel()], 1)
    coef = np.linalg.lstsq(a * sw[:, None], lam_b.ravel() * sw, rcond=None)[0]
    th = theory(res.trim.CT, mu)
    return {"mu": mu, "CT": float(res.trim.CT), "lam": lam, "theory": float(th),
            "ratio": lam / th, "kx": float(coef[1] / coef[0]), "ky": float(coef[2] / coef[0]),
            "converged": bool(res.trim.converged), "wall": time.perf_counter() - t0}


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
    args = ap.parse_args(argv)
    wake = {}
    for item in args.wake:
        key, _, val = item.partition("=")
        wake[key] = tomllib.loads(f"v = {val}")["v"] if val[:1].isdigit() or val[:1] in "-." \
            else val
    ok = True
    print(f"{'mu':>5} {'CT':>9} {'lambda_i':>9} {'theory':>9} {'ratio':>6} {'k_x':>6} "
          f"{'Coleman':>7} {'Drees':>6} {'trim':>5} {'wall s':>7}")
    for mu in args.mu:
        m = run_case(mu, args.grid, args.mode, args.spinup, args.trim_revs, args.trim_iter,
                     wake, progress=True)
        good = abs(m["ratio"] - 1) < 0.15 and abs(m["CT"] / CT_STAR - 1) < 0.002
        kx = "" if mu == 0 else f"{m['kx']:6.2f} {skew_gradients(m['CT'], mu)[0]:7.2f} " \
            f"{skew_gradients(m['CT'], mu)[1]:6.2f}"
        ok &= good
        print(f"{mu:5.2f} {m['CT']:9.6f} {m['lam']:9.5f} {m['theory']:9.5f} {m['ratio']:6.3f} "
              f"{kx:>22} {'yes' if m['converged'] else 'no':>5} {m['wall']:7.1f}"
              f"  {'PASS' if good else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
