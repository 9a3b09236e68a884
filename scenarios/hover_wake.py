"""Long hover of W alone under a prescribed rotor: is the wake stationary without the periodic
projection? (issue 10 item 2; docs/wake.md "Bound vortex" and "Projection").

A prescribed rotor (uniform bound circulation on r in [0.2, 1], C_T from Kutta-Joukowski
C_T = N Gamma (1 - r0^2) / (2 pi)) drives W for ``revs`` revolutions in hover; per revolution
the script prints the largest |omega| in the grid, the blade-mean inflow at A's probes (t + 1.5 dt,
A's default probe timing), the disc-plane mean of -v_z (r in [r0, 1], 36 azimuths) and the
vorticity that has left the box. ``run_hover`` is what tests/wake/test_bound.py runs
on a coarse grid; the command line runs any grid, e.g. the h = 0.1 20-revolution run of
docs/wake.md:

    .venv/bin/python -m scenarios.hover_wake --h 0.1 --revs 20
    .venv/bin/python -m scenarios.hover_wake --h 0.2 --revs 20 --old   # the old configuration
    .venv/bin/python -m scenarios.hover_wake --h 0.1 --stations 20 --ct 0.02 --depth 4.6 \
        --project 0 --scheme curl            # no projection: the curl-form transport
"""

from __future__ import annotations

import argparse
import ast
import math
import time

import numpy as np

from components.rotor import rigid_blade_points
from components.wake import WakeComponent, WakeConfig


def hover_config(h: float, n_blades: int = 3, n_stations: int = 10, depth: float = 2.6,
                 half_width: float = 1.6, **options) -> WakeConfig:
    """W on a box x, y in [-half_width, half_width], z in [-depth, 0.6] (depth and half_width
    multiples of 0.4, aligned to h = 0.1 and 0.2), a 0.4 R lattice over it."""
    n_xy, n_z = round(2 * half_width / h), round((0.6 + depth) / h)
    n_lat = round(2 * half_width / 0.4) + 1
    return WakeConfig(n_blades=n_blades, n_stations=n_stations, grid_x0=-half_width,
                      grid_y0=-half_width, grid_z0=-depth, grid_h=h, grid_nx=n_xy, grid_ny=n_xy,
                      grid_nz=n_z, lattice_origin_x=-half_width, lattice_origin_y=-half_width,
                      lattice_origin_z=-depth, lattice_spacing=0.4, lattice_nx=n_lat,
                      lattice_ny=n_lat, lattice_nz=round((0.6 + depth) / 0.4) + 1, **options)


#: the configuration before the bound vortex was in the field (main before issue 10 item 2)
OLD = dict(bound_in_field=False, velocity_curl_order=4, project_interval=math.pi)


def run_hover(config: WakeConfig, revs: int = 20, steps: int = 36, ct: float = 0.00449,
              r_root: float = 0.2, verbose: bool = False) -> dict:
    """Per revolution (arrays of length revs): max_omega (largest cell |omega| seen), probe
    (blade-mean -v_z at the probes, mean over the revolution), disc (disc-plane mean -v_z),
    outflow_fraction (at the revolution's end); v_i = sqrt(C_T / 2) and the seconds taken."""
    nb, ns = config.n_blades, config.n_stations
    gamma = 2.0 * math.pi * ct / (nb * (1.0 - r_root ** 2))
    r_nodes = np.linspace(r_root, 1.0, ns + 1)
    r_col = 0.5 * (r_nodes[1:] + r_nodes[:-1])
    rr = 0.5 * (r_nodes[1:] + r_nodes[:-1])
    pp = np.linspace(0.0, 2.0 * math.pi, 36, endpoint=False)
    RR, PP = np.meshgrid(rr, pp)
    disc = np.stack([(RR * np.cos(PP)).ravel(), (RR * np.sin(PP)).ravel(), 0 * RR.ravel()], 1)
    comp = WakeComponent(config)
    comp.initialize(0.0)
    dt = 2.0 * math.pi / steps
    out = {k: np.zeros(revs) for k in ("max_omega", "probe", "disc", "outflow_fraction")}
    t0 = time.perf_counter()
    for rev in range(revs):
        wmax, probe, dsc = 0.0, 0.0, 0.0
        for k in range(steps):
            t = (rev * steps + k) * dt
            comp.inputs["ll_x0"][:] = rigid_blade_points(t, r_nodes, nb).ravel()
            comp.inputs["ll_x1"][:] = rigid_blade_points(t + dt, r_nodes, nb).ravel()
            comp.inputs["ll_gamma"][:] = gamma
            comp.inputs["probe_x"][:] = rigid_blade_points(t + 1.5 * dt, r_col, nb).ravel()
            comp.do_step(t, dt)
            wmax = max(wmax, float(np.sqrt((comp.omega ** 2).sum(axis=0)).max()))
            probe -= comp.outputs["v_probe"].reshape(-1, 3)[:, 2].mean() / steps
            vz = comp.induced_velocity(disc)[:, 2].reshape(RR.shape).mean(axis=0)
            dsc -= float(np.sum(vz * rr) / np.sum(rr)) / steps
        out["max_omega"][rev], out["probe"][rev], out["disc"][rev] = wmax, probe, dsc
        out["outflow_fraction"][rev] = comp.diagnostics["outflow_fraction"]
        if verbose:
            print(f"rev {rev + 1:3d}: max|omega| {wmax:8.3f}  probe -v_z {probe:.5f}  disc "
                  f"-v_z {dsc:.5f}  outflow {out['outflow_fraction'][rev]:.3f}  "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    out["v_i"] = math.sqrt(ct / 2.0)
    out["seconds"] = time.perf_counter() - t0
    out["component"] = comp
    return out


def central_divergence(v: np.ndarray, h: float) -> np.ndarray:
    """sum_a (v_a[i+1] - v_a[i-1]) / 2h on the interior cells: the divergence of the face
    velocities (v_L + v_R)/2 that the WAF sweeps advect with."""
    return sum((np.take(v[a], range(2, v.shape[a + 1]), axis=a)
                - np.take(v[a], range(0, v.shape[a + 1] - 2), axis=a))[
        tuple(slice(None) if b == a else slice(1, -1) for b in range(3))] / (2.0 * h)
        for a in range(3))


def measure(comp: WakeComponent) -> dict:
    """On W's current field: the discrete divergence of the transport velocity with the
    fourth- and second-order curl; what a blade's own grid-smoothed bound vortex induces at its
    probes; and what one projection changes, of the free field alone (as before) and of the
    total free + bound field."""
    from components.vtm.velocity import FreeSpaceVelocity

    g, h = comp.grid, comp.grid.h
    omega = comp.omega
    comp.config.bound_in_field = True   # the bound field at the last step's x1, gamma
    bound = comp.bound_vorticity()
    total = omega + bound
    wmax = float(np.sqrt((total ** 2).sum(axis=0)).max())
    res = {}
    for order in (4, 2):
        v = FreeSpaceVelocity(g, difference_order=order).velocity(total)
        d = central_divergence(v, h)
        inner = total[:, 1:-1, 1:-1, 1:-1]
        res[f"div_max_order{order}"] = float(np.abs(d).max()) / wmax
        res[f"div_rms_order{order}"] = float(np.sqrt((d ** 2).sum() / (inner ** 2).sum(axis=0)
                                                     .sum()))
    probes = comp.inputs["probe_x"].reshape(-1, 3)
    v_bound = comp.solver.induced_accurate(bound)
    from components.vtm.biot_savart import velocity_at
    own_plus_others = velocity_at(v_bound, bound, g, probes)
    others = comp._other_bound_at(probes)
    own = own_plus_others - others
    inflow = -comp.outputs["v_probe"].reshape(-1, 3)[:, 2].mean()
    res["own_bound_max"] = float(np.abs(own).max()) / inflow
    res["own_bound_mean_vz"] = float(-own[:, 2].mean()) / inflow
    res["others_max"] = float(np.abs(others).max()) / inflow

    def vz(field_free):
        v_free = comp.solver.induced_accurate(field_free)
        return velocity_at(v_free, field_free, g, probes)[:, 2]

    vz0 = vz(omega)
    l1 = float(np.abs(omega).sum())
    s0 = np.abs(omega.reshape(3, -1).sum(axis=1)).sum()
    tr = comp.solver.transport
    for name in ("free", "total"):
        w = omega.copy() if name == "free" else total.copy()
        tr.project(w, comp.solver.induced(w))
        if name == "total":
            w -= bound
        res[f"proj_{name}_L1"] = float(np.abs(w).sum()) / l1 - 1.0
        res[f"proj_{name}_L1_change"] = float(np.abs(w - omega).sum()) / l1
        res[f"proj_{name}_sum"] = float(np.abs(w.reshape(3, -1).sum(axis=1)).sum()) / max(
            s0, 1e-300) - 1.0
        res[f"proj_{name}_vz_max"] = float(np.abs(vz(w) - vz0).max()) / inflow
        res[f"proj_{name}_vz_mean"] = float((vz(w) - vz0).mean()) / inflow
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.2)
    ap.add_argument("--revs", type=int, default=20)
    ap.add_argument("--steps", type=int, default=36)
    ap.add_argument("--stations", type=int, default=10)
    ap.add_argument("--old", action="store_true", help="the old configuration (no bound "
                    "vortex in the field, fourth-order transport velocity, projection every pi)")
    ap.add_argument("--project", type=float, default=None, help="project_interval")
    ap.add_argument("--kernel", default=None, help="deposit_kernel")
    ap.add_argument("--curl", type=int, default=None, help="velocity_curl_order")
    ap.add_argument("--no-bound", action="store_true")
    ap.add_argument("--coupling", default=None)
    ap.add_argument("--ct", type=float, default=0.00449)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="any other WakeConfig field (a Python literal or a string)")
    ap.add_argument("--limiter", default=None)
    ap.add_argument("--scheme", default=None, help="transport_scheme ('curl' also sets "
                    "deposit_kernel='solenoidal', 'staggered' deposit_kernel='staggered' and "
                    "project_interval=0, unless --kernel / --project are given)")
    ap.add_argument("--depth", type=float, default=2.6, help="box bottom below the disc (R)")
    ap.add_argument("--half-width", type=float, default=1.6,
                    help="box half width in x and y (R)")
    ap.add_argument("--measure", action="store_true", help="after the run, print measure()")
    a = ap.parse_args(argv)
    opts = dict(OLD) if a.old else {}
    if a.project is not None:
        opts["project_interval"] = a.project
    if a.kernel is not None:
        opts["deposit_kernel"] = a.kernel
    if a.curl is not None:
        opts["velocity_curl_order"] = a.curl
    for name in ("coupling", "limiter"):
        if getattr(a, name) is not None:
            opts[name] = getattr(a, name)
    if a.scheme is not None:
        opts["transport_scheme"] = a.scheme
        if a.scheme in ("curl", "staggered") and a.kernel is None:
            opts["deposit_kernel"] = "solenoidal" if a.scheme == "curl" else "staggered"
        if a.scheme == "staggered" and a.project is None:
            opts["project_interval"] = 0.0
    for item in a.set:
        name, _, value = item.partition("=")
        try:
            opts[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            opts[name] = value
    if a.no_bound:
        opts["bound_in_field"] = False
    print(f"hover, h = {a.h}, {a.stations} stations, {a.steps} steps/rev, box bottom "
          f"{a.depth} R below the disc, x, y within +-{a.half_width} R, options {opts}")
    res = run_hover(hover_config(a.h, n_stations=a.stations, depth=a.depth,
                                 half_width=a.half_width, **opts), a.revs,
                    a.steps,
                    ct=a.ct, verbose=True)
    late = slice(min(7, a.revs - 1), a.revs)
    for key in ("probe", "disc"):
        v = res[key][late]
        print(f"{key}: revs 8-{a.revs} mean {v.mean():.5f} = {v.mean() / res['v_i']:.4f} v_i, "
              f"spread {(v.max() - v.min()) / v.mean() * 100:.2f} %, largest deviation from "
              f"the mean {np.abs(v / v.mean() - 1).max() * 100:.2f} %")
    print(f"max|omega| revs 8-{a.revs}: {res['max_omega'][late].max():.3f}; "
          f"{res['seconds']:.0f} s")
    if a.measure:
        for k, v in measure(res["component"]).items():
            print(f"{k}: {v:.4g}")


if __name__ == "__main__":
    main()
