"""The coupled rotor and wake (A + W, no vortex) against momentum theory (DESIGN.md section 7):
the measurement shared by scenarios/validate_inflow.py (the study, its command line) and
tests/orchestrator/test_coupled_inflow.py.

For each advance ratio the isolated-rotor graph (scenarios/graphs/isolated_rotor.toml) is
trimmed by the run protocol to C_T* = 0.00449 with zero cyclic flapping; the wake velocity at
the blades over the last trim revolution (the trim record) gives the mean induced inflow over
the disc, area-weighted over the lifting-line segments (weights r dr), compared with ``theory``
(hover: kappa sqrt(C_T / 2), kappa = 1.15; forward flight: Glauert, kappa = 1; the reasons are
in scenarios/validate_inflow.py), and the longitudinal gradient k_x = lambda_c / lambda_0 of
the least-squares fit lambda = lambda_0 + r (lambda_c cos psi + lambda_s sin psi) against
Coleman's and Drees's (``skew_gradients``).
"""

from __future__ import annotations

import time
import tomllib
from pathlib import Path

import numpy as np

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
KAPPA_HOVER = 1.15
KAPPA_FORWARD = 1.0
CT_STAR = 0.00449


def glauert(ct: float, mu: float) -> float:
    """Glauert's lambda_i = C_T / (2 sqrt(mu^2 + lambda_i^2)) (no climb; hover sqrt(C_T / 2)):
    the rotor library's momentum inflow."""
    from components.rotor.kernels import momentum_inflow

    return float(momentum_inflow(float(ct), float(mu)))


def skew_gradients(ct: float, mu: float) -> tuple[float, float]:
    """(Coleman, Drees) longitudinal gradient k_x for the skew angle chi = atan(mu / lambda)."""
    chi = float(np.arctan2(mu, glauert(ct, mu)))
    coleman = float(np.tan(chi / 2))
    drees = float(4 / 3 * (1 - np.cos(chi) - 1.8 * mu ** 2) / np.sin(chi))
    return coleman, drees


def theory(ct: float, mu: float) -> float:
    """kappa times the momentum-theory mean inflow (hover) or Glauert's (forward flight)."""
    return KAPPA_HOVER * np.sqrt(ct / 2) if mu == 0 else KAPPA_FORWARD * glauert(ct, mu)


def inflow_fit(lam: np.ndarray, psi: np.ndarray, r: np.ndarray, w: np.ndarray):
    """Weighted least squares lambda = lambda_0 + r (lambda_c cos psi + lambda_s sin psi) over
    samples of one shape (weights w, area r dr); returns (lambda_0, k_x, k_y) with k_x =
    lambda_c / lambda_0, k_y = lambda_s / lambda_0."""
    lam, psi, r, w = np.broadcast_arrays(lam, psi, r, w)
    sw = np.sqrt(w).ravel()
    a = np.stack([np.ones(r.size), (r * np.cos(psi)).ravel(), (r * np.sin(psi)).ravel()], 1)
    coef = np.linalg.lstsq(a * sw[:, None], lam.ravel() * sw, rcond=None)[0]
    return float(coef[0]), float(coef[1] / coef[0]), float(coef[2] / coef[0])


def probe_azimuths(rc, spr: int, steps_ahead: float) -> np.ndarray:
    """Hub azimuths (spr, N, 1) of the blades where A's probes sample row j of a record whose
    row j starts at t_j = j dt: ``steps_ahead`` steps on from t_j, plus the half step of
    ``probe_timing = "midstep"`` (A places its probes for the middle of the step that uses
    them), blade k at psi_k = t + 2 pi k / N."""
    lead = steps_ahead + (0.5 if rc.probe_timing == "midstep" else 0.0)
    return ((np.arange(spr)[:, None, None] + lead) * (2 * np.pi / spr)
            + 2 * np.pi * np.arange(rc.n_blades)[None, :, None] / rc.n_blades)


def run_case(mu: float, grid: str | Path = SCENARIOS / "demo.toml", mode: str = "inprocess",
             spinup: int = 6, trim_revs: int = 2, trim_iter: int = 5,
             wake: dict | None = None, progress: bool = False,
             build: dict | None = None, rigid_sigma: float | None = None,
             rigid_revs: int = 10) -> dict:
    """Trim the isolated rotor (A + W) at advance ratio mu on the grid of the run file ``grid``
    (its [build], [wake] and steps_per_rev; ``wake`` and ``build`` override them) and return
    the disc mean inflow over the last trim revolution: keys CT, lam (area-weighted mean of
    -v_z over the blades), theory, ratio = lam / theory, kx (lambda_c / lambda_0), ky
    (lambda_s / lambda_0), converged, wall (s).

    psi of a sample is the blade's hub azimuth where W sampled it: row i of the trim record
    is the inflow A uses for its step from t_i, W's velocity at A's probes for the middle of
    that step (t_i + dt / 2, probe_timing "midstep") or its start ("end").

    ``rigid_sigma`` (in process): one more revolution, A's lifting line, circulation and
    probes recorded with W's velocity there, and the same fit of the rigid wake of that
    circulation (components/rotor/rigid_wake.py: ``rigid_revs`` revolutions of rings carried at
    (-mu, 0, -lambda_0 of W), Gaussian cores sigma) at the same probes: keys "rigid" and
    "revolution" (W's fit over that revolution), each with lam, kx, ky."""
    from components.rotor import station_nodes
    from orchestrator.graph import Connection
    from orchestrator.protocol import Case
    from orchestrator.runfile import run_config_from_dict

    t0 = time.perf_counter()
    demo = tomllib.loads(Path(grid).read_text())
    doc = {"components": "real", "mode": mode, "fmu_dir": "build/fmus",
           "cases": {"graphs": [str(SCENARIOS / "graphs" / "isolated_rotor.toml")], "mu": [mu],
                     "senses": ["positive"]},
           "time": {"steps_per_rev": demo["time"]["steps_per_rev"],
                    "spinup_revs": spinup, "trim_revs": trim_revs,
                    "trim_max_iter": trim_iter,
                    "settle_revs": 1, "window_revs": 2},
           "build": {**demo.get("build", {}), **(build or {})},
           "wake": {**demo.get("wake", {}), **(wake or {})},
           "output": {"plots": False, "progress": progress}}
    cfg = run_config_from_dict(doc)
    case = Case(cfg, cfg.graphs[0], mu, "positive")
    if rigid_sigma is not None and mode != "inprocess":
        raise ValueError(f"run_case: rigid_sigma={rigid_sigma!r} is measured in mode "
                         f"'inprocess' only, not {mode!r}")
    live = case.start(None)
    try:
        trim = case.trim(live)
        table = trim.inflow_tables[Connection("W", "v_probe", "A", "v_wake")]
        rc = case.rotor_config()
        nodes_r, mids = station_nodes(rc)
        w = mids * np.diff(nodes_r)
        spr = table.shape[0]
        lam_b = -table.reshape(spr, rc.n_blades, rc.n_stations, 3)[..., 2]
        lam = float(np.sum(lam_b.mean(axis=(0, 1)) * w) / np.sum(w))
        # row i is what A uses for its step from t_i: W's answer for the probes A placed for it
        lam0, kx, ky = inflow_fit(lam_b, probe_azimuths(rc, spr, 0), mids, w)
        th = theory(trim.CT, mu)
        out = {"mu": mu, "CT": float(trim.CT), "lam": lam, "theory": float(th),
               "ratio": lam / th, "kx": kx, "ky": ky, "converged": bool(trim.converged)}
        if rigid_sigma is not None:
            out.update(_rigid_reference(live, rc, spr, mu, rigid_sigma, rigid_revs, mids, w))
    finally:
        live.master.terminate()
    out["wall"] = time.perf_counter() - t0
    return out


def _rigid_reference(live, rc, spr, mu, sigma, n_revs, mids, w) -> dict:
    """run_case's rigid-wake comparison (its docstring), on the trimmed live nodes."""
    from components.rotor.rigid_wake import rigid_wake_velocity

    m, nb, ns = live.master, rc.n_blades, rc.n_stations
    dt = 2 * np.pi / spr
    nodes, gamma, probes, v_w = [], [], [], []
    for _ in range(spr):
        # W's step from t_j reads A's lifting line and circulation at t_j and A's probes (for
        # t_j + 1.5 dt); after it, W's v_probe is its velocity at those probes
        nodes.append(m.value("A", "ll_x0").reshape(nb, ns + 1, 3).copy())
        gamma.append(m.value("A", "ll_gamma").reshape(nb, ns).copy())
        probes.append(m.value("A", "probe_x").reshape(nb, ns, 3).copy())
        m.step()
        v_w.append(m.value("W", "v_probe").reshape(nb, ns, 3).copy())
    nodes, gamma, probes = np.array(nodes), np.array(gamma), np.array(probes)
    lam_w = -np.array(v_w)[..., 2]
    # row j: W's step from t_j, for the probes A placed for its step from t_(j+1)
    psi = probe_azimuths(rc, spr, 1)
    w_fit = inflow_fit(lam_w, psi, mids, w)
    u = np.array([-mu, 0.0, -w_fit[0]])
    lam_r = np.empty_like(lam_w)
    for j in range(spr):
        # the wake W's output describes: the blades at t_(j+1), the newest ring the step's
        lam_r[j] = -rigid_wake_velocity(nodes, gamma, probes[j], (j + 1) % spr, u, dt, n_revs,
                                        sigma)[..., 2]
    r_fit = inflow_fit(lam_r, psi, mids, w)
    keys = ("lam", "kx", "ky")
    return {"revolution": dict(zip(keys, w_fit)),
            "rigid": {**dict(zip(keys, r_fit)), "sigma": float(sigma), "revs": int(n_revs)}}
