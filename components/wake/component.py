"""Component W: the rotor wake, Eq. 13 of Whitehouse & Brown solved for omega_W on a grid.

    d omega_W/dt + v . grad omega_W - omega_W . grad v = S,    v = -mu x + v(omega_W) [+ v_ext]

- omega_W: cell-averaged vorticity on a uniform Cartesian grid in the hub frame
  (components/vtm/grid.py), zero initially.
- S: trailed and shed vorticity of the blades (components/vtm/deposition.py), from A's lifting-line
  nodes at t and t + dt and bound circulation at t (ports ll_x0, ll_x1, ll_gamma).
- v(omega_W + omega_bound): free-space Biot-Savart velocity (components/vtm/velocity.py).
- v_ext: the external velocity on the exchange lattice (V's v_lattice), trilinearly spread to the
  grid, added to the convecting velocity whenever it is not zero (levels 0 and 1 connect it;
  at levels 2 and 3 it stays zero and costs nothing).
- Transport: by default the staggered scheme (components/vtm/staggered.py): omega on the cell
  faces, d omega/dt = curl(v x omega) with upwinded edge fluxes, so the field's compact
  divergence never changes and free + bound vortex have none (docs/wake.md "Staggered
  vorticity"); or split WAF advection + stretching (transport_scheme="waf",
  components/vtm/transport.py). Zero vorticity entering through inflow faces, zero-gradient
  outflow (vorticity leaves the grid).

One communication step [t, t + dt] (do_step) is one call of the shared solver
(components/vtm/solver.py, W's configuration: ``solver_options``):

1. The step is cut into n equal sub-steps with Courant number <= cfl in every direction, n
   re-evaluated after every sub-step from the current velocity (n <= max_substeps, else
   ComponentError). The velocity is recomputed every sub-step, since the freshly trailed tip
   vortices move the fastest vorticity in the grid.
2. Each sub-step [s0, s1] (fractions of dt): deposit the trailed vorticity of the first half
   [s0, sm] of every node's path (and, in the first sub-step, the shed vorticity at x0), one
   transport step (staggered: Heun steps of the face field; waf: S(h/2) A(h) S(h/2)) with
   v = -mu x + v(omega_W) [+ v_ext], v(omega_W) taken at mid-sub-step (a predictor, or
   extrapolated: second order in the omega -> v coupling), then deposit the second half
   [sm, s1]. The staggered deposit puts each filament on the faces with an exactly
   telescoping divergence, closed by the bound vortex deposited the same way; the cell-centred
   schemes take CIC (with the gradient stretching) or the solenoidal kernel (components/vtm/
   deposition.py). Only with a cell-centred scheme, every project_interval of time omega +
   bound may be replaced by curl v(omega + bound), and the bound vortex taken off again.
3. Outputs at t + dt: v(omega_W) (recomputed after the last deposit, and reused as the first
   sub-step's velocity of the next step) interpolated at probe_x, which A published for t + dt,
   and averaged over a lattice cell around each lattice node (no tip-vortex aliasing).

Timing (exact under a Jacobi master, docs/architecture.md): the inputs read at t_n are A's
geometry and circulation for the coming step (x0 at t_n, x1 at t_(n+1), gamma at t_n), A's probe
positions at t_(n+1), and V's lattice velocity at t_n (held over the step). After do_step the
outputs describe t_(n+1): v(omega_W(t_(n+1))) at A's t_(n+1) positions, so that A, stepping from
t_(n+1), uses wake velocities at its own t_(n+1) positions.

The blades' bound vortex is not transported but is in every velocity solve (bound_in_field:
deposited at the blades' position at that time, so the field the wake moves in is closed loops);
the transport's velocity uses the second-order curl (velocity_curl_order, face velocities of
zero discrete divergence), the outputs the fourth-order one. v_probe is v(omega_W) plus the other
blades' bound vortices, not a blade's own smoothed one (docs/wake.md "Bound vortex"). A must not
add an inflow model of its own when coupled to W (components/vtm/deposition.py).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from components.common.component import Component, ComponentError, Port, param
from components.vtm.biot_savart import filament_velocity, velocity_at
from components.vtm.deposition import KERNELS, BladeSource
from components.vtm.grid import ExchangeLatticeConfig, Grid, lattice_fits
from components.vtm.interpolation import interpolate
from components.vtm.lattice_transfer import lattice_average, lattice_to_grid
from components.vtm.solver import (
    COUPLINGS,
    STRETCHING,
    SolverOptions,
    VorticitySolver,
    validate_options,
)
from components.vtm.transport import LIMITERS, SCHEMES
from components.vtm.velocity import METHODS, PRECISIONS, FreeSpaceVelocity

#: the rotor disc W must contain: hub at the origin, radius 1 (lengths by R), in the plane z = 0
DISC_RADIUS = 1.0


@dataclass
class WakeConfig(ExchangeLatticeConfig):
    """Configuration of W. Structural defaults match fmus/config.py DEFAULT_BUILD (20 stations,
    the 0.25 R exchange lattice over x in [-7, 5.5], y in [-1.75, 1.75], z in [-6.1, 1.9]); the
    default grid (h = 0.1, 125 x 36 x 80 cells) covers x in [-7, 5.5], y in [-1.8, 1.8],
    z in [-6.1, 1.9]: 6 R of wake path behind and below the disc at every mu of the study
    (docs/wake.md "Grid and lattice"), and the lattice's nodes."""

    n_blades: int = param(3, "1", "number of blades (matches the rotor)", structural=True)
    n_stations: int = param(20, "1", "lifting-line segments per blade (matches the rotor)",
                            structural=True)
    grid_x0: float = param(-7.0, "R", "wake grid low corner, x")
    grid_y0: float = param(-1.8, "R", "wake grid low corner, y")
    grid_z0: float = param(-6.1, "R", "wake grid low corner, z")
    grid_h: float = param(0.1, "R", "wake grid cell size")
    grid_nx: int = param(125, "1", "wake grid cells along x")
    grid_ny: int = param(36, "1", "wake grid cells along y")
    grid_nz: int = param(80, "1", "wake grid cells along z")
    limiter: str = param("superbee", "", "WAF flux limiter", choices=tuple(LIMITERS))
    cfl: float = param(0.5, "1", "largest Courant number of a transport sub-step, (0, 1]")
    stretching: str = param("gradient", "", "stretching term of the transport: 'gradient' "
                            "(omega.grad)v or 'conservative' d(omega_j v)/dx_j (see "
                            "docs/wake.md, forward flight)", choices=STRETCHING)
    transport_scheme: str = param("staggered", "", "transport scheme: 'staggered' (face-centred "
                                  "omega, constrained transport, solenoidal with the bound "
                                  "vortex by construction; with deposit_kernel='staggered' and "
                                  "project_interval=0), 'waf' (split WAF advection with the "
                                  "stretching term around it, the default before 2026-12-23: "
                                  "with deposit_kernel='cic' and project_interval=pi) or 'curl' "
                                  "(flux-CT curl form, with deposit_kernel='solenoidal'); "
                                  "docs/wake.md 'Staggered vorticity'", choices=SCHEMES)
    mu: float = param(0.0, "OmegaR", "advance ratio: free stream (-mu, 0, 0)")
    snapshot_dir: str = param("", "", "directory for .vti snapshots ('' = none)")
    snapshot_every: int = param(0, "1", "write a snapshot every this many steps (0 = never)")
    project_interval: float = param(0.0, "1/Omega", "replace omega + bound by curl v(omega + "
                                    "bound) (the curl v projection, VorticityTransport.project) "
                                    "at the end of the step that reaches every multiple of this "
                                    "time, 0 = never. The staggered scheme refuses it (its field "
                                    "is solenoidal and does not burst); the 'waf' scheme needs "
                                    "pi (half a revolution) or its h = 0.1 hover wake bursts at "
                                    "the hub, docs/wake.md 'Projection'")
    bound_in_field: bool = param(True, "", "add the blades' bound vortex (deposited at the "
                                 "blades' current position) to every velocity solve, so that "
                                 "the field the wake moves in is closed at the blades "
                                 "(docs/wake.md 'Bound vortex')")
    velocity_curl_order: int = param(2, "1", "order of the central differences of v = curl psi: "
                                     "2 gives face velocities of zero discrete divergence (the "
                                     "transport's), 4 is more accurate for smooth fields "
                                     "(docs/wake.md 'Velocity')")
    max_substeps: int = param(64, "1", "most CFL sub-steps allowed in one communication step")
    lattice_far_field: bool = param(False, "", "v_lattice at nodes whose averaging cube is "
                                    "partly or wholly outside the grid: blend the inside mean "
                                    "with the Biot-Savart velocity, continuous across the faces "
                                    "(costly: a treecode evaluation at each such node, "
                                    "docs/wake.md 'Lattice')")
    coupling: str = param("extrapolated", "", "second-order omega -> v coupling of a sub-step "
                          "(components/vtm/solver.py): 'midpoint' predictor or 'extrapolated' "
                          "from the two previous sub-steps", choices=COUPLINGS)
    deposit_piece: float = param(0.25, "h", "longest piece of a deposited filament, in cells")
    deposit_kernel: str = param("staggered", "", "assignment of deposited filaments to the "
                                "grid: 'staggered' to faces (transport_scheme='staggered' takes "
                                "only this one), 'cic' or 'solenoidal' to cells (for 'waf' and "
                                "'curl'); components/vtm/deposition.py", choices=KERNELS)
    # float32: v changes by a relative ~1e-7 and every accuracy test keeps its tolerance
    # (docs/wake_velocity.md), at 0.57-0.59 of the float64 solve's time
    velocity_precision: str = param("float32", "", "floating-point precision of the "
                                    "free-space velocity solve's transforms",
                                    choices=PRECISIONS)
    # dirichlet: every test passes at unchanged tolerances with it, and on W's grid it takes
    # 0.75 of the doubled-box solve's time in float32 (docs/performance.md)
    velocity_method: str = param("dirichlet", "", "free-space velocity solve: 'hockney' "
                                 "(doubled-box FFT convolution) or 'dirichlet' (sine-transform "
                                 "solve on the grid plus a halo, boundary values from a "
                                 "solve on the grid coarsened by 2; docs/wake_velocity.md)",
                                 choices=METHODS)


class WakeComponent(Component):
    """Component W (kind "Wake"): rotor wake vorticity transport with the blades as source."""

    Config = WakeConfig
    kind = "Wake"

    # -- declaration -------------------------------------------------------------------------
    @classmethod
    def sizes(cls, config: WakeConfig) -> tuple[int, int, int]:
        """(P, Q, L): probe points, lifting-line nodes, lattice nodes."""
        p = config.n_blades * config.n_stations
        q = config.n_blades * (config.n_stations + 1)
        lat = config.lattice_nx * config.lattice_ny * config.lattice_nz
        return p, q, lat

    @classmethod
    def ports(cls, config: WakeConfig) -> list[Port]:
        p, q, lat = cls.sizes(config)
        return [
            Port("ll_x0", 3 * q, "input", "R", "lifting-line nodes at t (from A)",
                 "[blade][node][xyz]"),
            Port("ll_x1", 3 * q, "input", "R", "lifting-line nodes at t + dt (from A)",
                 "[blade][node][xyz]"),
            Port("ll_gamma", p, "input", "OmegaR^2", "bound circulation of each segment at t "
                 "(from A)", "[blade][station]"),
            Port("probe_x", 3 * p, "input", "R", "probe positions of the consumer (A: "
                 "its collocation points at t + 1.5 dt, or t + dt with its "
                 "probe_timing='end')",
                 "[blade][station][xyz]"),
            Port("v_ext", 3 * lat, "input", "OmegaR", "external velocity on the exchange "
                 "lattice at t (from V)", "[i][j][k][xyz]"),
            Port("v_probe", 3 * p, "output", "OmegaR", "v(omega_W) plus the other blades' "
                 "bound vortices at probe_x with the state at t + dt",
                 "[blade][station][xyz]"),
            Port("v_lattice", 3 * lat, "output", "OmegaR", "v(omega_W + bound vortex) averaged "
                 "over a lattice cell around each node, at t + dt", "[i][j][k][xyz]"),
        ]

    @classmethod
    def validate_config(cls, config: WakeConfig) -> None:
        super().validate_config(config)
        k = cls.kind
        for name in ("n_blades", "n_stations"):
            if getattr(config, name) < 1:
                raise ValueError(f"{k}: {name}={getattr(config, name)!r} must be >= 1")
        for name in ("grid_h", "lattice_spacing"):
            v = getattr(config, name)
            if not v > 0:
                raise ValueError(f"{k}: {name}={v!r} must be positive")
        for name in ("grid_nx", "grid_ny", "grid_nz"):
            v = getattr(config, name)
            if v < 8:
                raise ValueError(f"{k}: {name}={v!r}: the grid needs at least 8 cells in each "
                                 "direction")
        for name in ("lattice_nx", "lattice_ny", "lattice_nz"):
            v = getattr(config, name)
            if v < 2:
                raise ValueError(f"{k}: {name}={v!r}: the lattice needs at least 2 nodes in "
                                 "each direction")
        validate_options(cls.solver_options(config), k)
        if config.snapshot_every < 0:
            raise ValueError(f"{k}: snapshot_every={config.snapshot_every!r} must be >= 0")
        if not (0.0 < config.deposit_piece <= 0.5):
            raise ValueError(f"{k}: deposit_piece={config.deposit_piece!r} must lie in "
                             "(0, 0.5] cells")
        # the rotor disc (hub at the origin, radius 1, plane z = 0) strictly inside the grid
        lo = (config.grid_x0, config.grid_y0, config.grid_z0)
        n = (config.grid_nx, config.grid_ny, config.grid_nz)
        need = (DISC_RADIUS, DISC_RADIUS, 0.0)
        for axis, name in enumerate("xyz"):
            hi = lo[axis] + n[axis] * config.grid_h
            if not (lo[axis] < -need[axis] and hi > need[axis]):
                raise ValueError(
                    f"{k}: the grid spans {name} in [{lo[axis]:.6g}, {hi:.6g}] (grid_{name}0="
                    f"{lo[axis]!r}, grid_n{name}={n[axis]!r}, grid_h={config.grid_h!r}), which "
                    f"does not contain the rotor disc ({name} in [{-need[axis]:.6g}, "
                    f"{need[axis]:.6g}])")

    @staticmethod
    def solver_options(config: WakeConfig) -> SolverOptions:
        """W's configuration of the shared vorticity solver: the blades' deposit as source."""
        return SolverOptions(limiter=config.limiter, cfl=config.cfl,
                             stretching=config.stretching, coupling=config.coupling,
                             source=f"deposit:{config.deposit_kernel}",
                             project_interval=config.project_interval,
                             max_substeps=config.max_substeps,
                             precision=config.velocity_precision,
                             velocity_method=config.velocity_method,
                             curl_order=config.velocity_curl_order,
                             scheme=config.transport_scheme)

    # -- construction ------------------------------------------------------------------------
    def __init__(self, config: WakeConfig | None = None):
        super().__init__(config if config is not None else WakeConfig())
        c = self.config
        self.grid = Grid((c.grid_x0, c.grid_y0, c.grid_z0), c.grid_h,
                         (c.grid_nx, c.grid_ny, c.grid_nz))
        self.lattice = c.exchange_lattice()
        self.solver = VorticitySolver(self.grid, self.solver_options(c), self.kind)
        self.source = BladeSource(self.grid, c.n_blades, c.n_stations, c.deposit_piece,
                                  c.deposit_kernel)
        self.omega = self.grid.zeros()
        self.time = 0.0
        self.step_count = 0
        self._vel_w: np.ndarray | None = None
        self._vel_out: np.ndarray | None = None
        self._bound_box = None
        self._bound_whole: FreeSpaceVelocity | None = None
        self._x1_prev: np.ndarray | None = None
        self.diagnostics: dict[str, float] = {}
        self._reset_diagnostics()

    def _reset_diagnostics(self) -> None:
        self.diagnostics = {"substeps": 0, "max_substeps_used": 0, "closure_gap": 0.0,
                            "lost_abs": 0.0, "lost_fraction": 0.0, "deposited_abs": 0.0,
                            "outflow_abs": 0.0, "outflow_fraction": 0.0}

    # -- fields ------------------------------------------------------------------------------
    def bound_vorticity(self) -> np.ndarray | None:
        """The blades' bound vortex at the current time (their last x1 with the circulation the
        free field is closed with, deposited as in BladeSource.bound_field), or None when it is
        not in the field (bound_in_field off, or no step made yet)."""
        if not self.config.bound_in_field or self._x1_prev is None:
            return None
        b = self.grid.zeros()
        self.source.bound_field(b, self._x1_prev, self.source.gamma_prev)
        return b

    @property
    def velocity_field(self) -> np.ndarray:
        """v(omega_W + omega_bound) at the cell centres, (3, nx, ny, nz), for the current state
        (cached), with the fourth-order curl: what V receives (and snapshots show)."""
        if self._vel_out is None:
            self._solve_outputs()
        return self._vel_out

    @property
    def transport_velocity(self) -> np.ndarray:
        """The same with the transport's curl (velocity_curl_order; cached): the velocity the
        wake moves in at the start of the next step."""
        if self.config.velocity_curl_order == 4:
            return self.velocity_field
        if self._vel_w is None:
            self._solve_outputs()
        return self._vel_w

    def _solve_outputs(self) -> None:
        """velocity_field and transport_velocity of the current state, from one solve where
        the method allows (VorticitySolver.induced_pair)."""
        if self.config.velocity_curl_order == 4:
            self._vel_out = self.solver.induced_accurate(self.omega, self.bound_vorticity())
            self._vel_w = self._vel_out
        else:
            self._vel_w, self._vel_out = self.solver.induced_pair(self.omega,
                                                                  self.bound_vorticity())

    def induced_velocity(self, points: np.ndarray) -> np.ndarray:
        """v(omega_W + omega_bound) interpolated at points (n, 3) -> (n, 3)."""
        b = self.bound_vorticity()
        return velocity_at(self.velocity_field, self.omega if b is None else self.omega + b,
                           self.grid, np.asarray(points, dtype=float).reshape(-1, 3))

    def external_velocity_field(self) -> np.ndarray:
        """v_ext spread from the lattice to the grid (3, nx, ny, nz). The lattice must cover
        every cell centre: v_ext is zero outside its box, and a jump to zero inside the grid
        would be a source of vorticity (ComponentError otherwise, naming the uncovered axis)."""
        uncovered, _ = lattice_fits(self.grid, self.lattice)
        if uncovered:
            raise ComponentError(
                f"{self.kind}: v_ext is not zero, so it convects the wake, but the exchange "
                f"lattice does not cover W's cell centres along {'; '.join(uncovered)}: enlarge "
                f"the lattice (lattice_origin_*, lattice_n*) or shrink W's grid, or leave v_ext "
                f"zero (unconnected)")
        return lattice_to_grid(self.inputs["v_ext"].reshape(-1, 3), self.lattice, self.grid)

    # -- lifecycle ---------------------------------------------------------------------------
    def initialize(self, t0: float = 0.0) -> None:
        """No wake vorticity and no previous circulation (the first step sheds the starting
        vortex); outputs (zero) describe t0."""
        self.omega[...] = 0.0
        self.source.gamma_prev[...] = 0.0
        self.source.stats = type(self.source.stats).zero()
        self.time = float(t0)
        self.step_count = 0
        self._vel_w = self._vel_out = None
        self._x1_prev = None
        self.solver.reset(self.time)
        self._reset_diagnostics()
        self._update_outputs(self.time)

    def do_step(self, t: float, dt: float) -> None:
        c = self.config
        self.check_inputs_finite(t)
        if not (np.isfinite(dt) and dt > 0.0):
            raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: dt={dt!r} must be positive")
        nb, ns = c.n_blades, c.n_stations
        x0 = self.inputs["ll_x0"].reshape(nb, ns + 1, 3).copy()
        x1 = self.inputs["ll_x1"].reshape(nb, ns + 1, 3).copy()
        gamma = self.inputs["ll_gamma"].reshape(nb, ns).copy()
        if self._x1_prev is not None:
            gap = float(np.max(np.abs(x0 - self._x1_prev)))
            self.diagnostics["closure_gap"] = max(self.diagnostics["closure_gap"], gap)
        v_ext = self.external_velocity_field() if np.any(self.inputs["v_ext"]) else None
        hook = _BladeDeposit(self.source, x0, x1, gamma, dt)
        try:
            _, n_sub = self.solver.advance(self.omega, t, dt, uniform=(-c.mu, 0.0, 0.0),
                                           external=v_ext, hook=hook,
                                           v_induced=self.transport_velocity,
                                           bound=hook.bound if c.bound_in_field else None)
        except ComponentError as err:
            raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: {err}") from err
        self._vel_w = self._vel_out = None
        self.source.end_step(gamma)
        self._x1_prev = x1
        self.time = t + dt
        self.step_count += 1
        st = self.source.stats
        # vorticity carried out of the box through its faces, against what the blades put in
        # (cumulative since initialize; docs/wake.md "Lattice")
        out = self.solver.outflow_abs
        self.diagnostics.update(outflow_abs=out, outflow_fraction=out / st.deposited_abs
                                if st.deposited_abs > 0 else 0.0)
        self.diagnostics.update(substeps=n_sub, lost_abs=st.lost_abs,
                                lost_fraction=st.lost_fraction, deposited_abs=st.deposited_abs,
                                max_substeps_used=max(self.diagnostics["max_substeps_used"],
                                                      n_sub))
        if not np.all(np.isfinite(self.omega)):
            raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: non-finite vorticity at "
                                 f"t + dt = {self.time:.6g}")
        self._update_outputs(self.time)
        if c.snapshot_dir and c.snapshot_every > 0 and self.step_count % c.snapshot_every == 0:
            os.makedirs(c.snapshot_dir, exist_ok=True)
            self.snapshot(os.path.join(c.snapshot_dir, f"wake_{self.step_count:06d}.vti"))

    def _update_outputs(self, t: float) -> None:
        # the next step starts from the velocity of this state, solved now (a state made
        # non-finite afterwards is then reported as such by the transport)
        _ = self.transport_velocity
        vel = self.velocity_field
        if not np.all(np.isfinite(vel)):
            raise ComponentError(f"{self.kind}.do_step: non-finite induced velocity at t={t:.6g}")
        probes = self.inputs["probe_x"].reshape(-1, 3)
        bound = self.bound_vorticity()
        # probes outside the grid get the direct Biot-Savart velocity (velocity_at), and
        # so do lattice nodes whose averaging cube misses the grid
        # inside the grid: the total field interpolated; outside: Biot-Savart of omega_W
        v_probe = velocity_at(vel, self.omega, self.grid, probes)
        omega_total = self.omega
        if bound is not None:
            # A's probes: the free vorticity and the other blades' bound vortices, not a blade's
            # own (grid-smoothed) bound vortex, which induces nothing on its straight lifting
            # line in the continuum but up to ~Gamma / (2 pi h) at probes off the line
            inside = self.grid.contains(probes)
            v_probe[inside] -= self._bound_velocity_at(bound, probes[inside])
            v_probe += self._other_bound_at(probes)
            omega_total = self.omega + bound
        self.outputs["v_probe"][:] = v_probe.ravel()
        self.outputs["v_lattice"][:] = lattice_average(
            vel, self.grid, self.lattice, omega=omega_total,
            far_field=self.config.lattice_far_field).ravel()
        for name, arr in self.outputs.items():
            if not np.all(np.isfinite(arr)):
                bad = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ComponentError(f"{self.kind}.do_step: output {name}[{bad + 1}] = "
                                     f"{arr[bad]!r} is not finite at t={t:.6g}")

    def _bound_velocity_at(self, bound: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The free-space velocity of the bound vortex (fourth-order curl) interpolated at points
        inside the grid: the Hockney convolution, which depends only on the source cells, on an
        aligned sub-grid around the disc (6 % of the paper grid's cells) when the bound vortex
        lies in it and the points are a cell inside it; otherwise on the whole grid.

        With W's Dirichlet solve this is not the part of the grid field that the bound vortex
        contributes (the Dirichlet solve's boundary values come from a coarsened grid), and it
        should not be: the probes then get v_dir(omega + bound) - v_free(bound), whose error
        against the exact free-space v(omega) is the Dirichlet solve's error of the closed total
        field, smaller than that of the open free field alone that subtracting v_dir(bound)
        leaves (paper grid, mu = 0.05, 4 revolutions: max 0.004 against 0.012 of the mean
        inflow; tests/wake/test_bound.py), at 2 ms against 16 ms a step
        (docs/performance.md)."""
        if points.shape[0] == 0:
            return np.zeros((0, 3))
        if self._bound_box is None:
            g = self.grid
            half = (DISC_RADIUS + 4 * g.h, DISC_RADIUS + 4 * g.h, 0.3 + 4 * g.h)
            lo = [max(0, int(np.floor((-half[a] - g.origin[a]) / g.h))) for a in range(3)]
            hi = [min(g.shape[a], int(np.ceil((half[a] - g.origin[a]) / g.h)))
                  for a in range(3)]
            sub = Grid(tuple(g.origin[a] + lo[a] * g.h for a in range(3)), g.h,
                       tuple(hi[a] - lo[a] for a in range(3)))
            # one thread: the transforms' bits then do not depend on the thread policy (pocketfft
            # batches lines differently with more workers), and this box is small
            self._bound_box = (tuple(slice(lo[a], hi[a]) for a in range(3)), sub,
                               FreeSpaceVelocity(sub, workers=1,
                                                 precision=self.config.velocity_precision))
        sl, sub, fsv = self._bound_box
        mag = np.any(bound != 0.0, axis=0)
        in_box = np.count_nonzero(mag[sl]) == np.count_nonzero(mag)
        margin = 1.5 * sub.h
        pts_in = bool(np.all((points > sub.lower + margin) & (points < sub.upper - margin)))
        if in_box and pts_in:
            return interpolate(fsv.velocity(bound[(slice(None), *sl)]), sub, points)
        if self.config.velocity_method == "hockney":
            return interpolate(self.solver.induced_accurate(bound), self.grid, points)
        if self._bound_whole is None:
            self._bound_whole = FreeSpaceVelocity(self.grid,
                                                  precision=self.config.velocity_precision)
        return interpolate(self._bound_whole.velocity(bound), self.grid, points)

    def _other_bound_at(self, probes: np.ndarray) -> np.ndarray:
        """At each blade's probes (P, 3), the velocity of the other blades' bound vortices
        (at their x1 with the step's circulation), direct Biot-Savart with a core of one cell."""
        nb, ns = self.config.n_blades, self.config.n_stations
        out = np.zeros((nb, ns, 3))
        if nb < 2:
            return out.reshape(-1, 3)
        x = self._x1_prev.reshape(nb, ns + 1, 3)
        g = self.source.gamma_prev.reshape(nb, ns)
        pts = probes.reshape(nb, ns, 3)
        h = self.grid.h
        for k in range(nb):
            others = [j for j in range(nb) if j != k]
            out[k] = filament_velocity(x[others, :-1], x[others, 1:], g[others], pts[k],
                                       sigma=h, max_piece=0.5 * h)
        return out.reshape(-1, 3)

    # -- state (FMU get/set state) ----------------------------------------------------------
    def get_state(self) -> dict:
        """A deep copy of everything do_step depends on besides inputs and configuration."""
        return {"omega": self.omega.copy(), "gamma_prev": self.source.gamma_prev.copy(),
                "time": self.time, "step_count": self.step_count,
                "solver": self.solver.get_state(),
                "x1_prev": None if self._x1_prev is None else self._x1_prev.copy(),
                "outputs": {k: v.copy() for k, v in self.outputs.items()},
                "diagnostics": dict(self.diagnostics),
                "stats": (self.source.stats.lost_moment.copy(), self.source.stats.lost_abs,
                          self.source.stats.deposited_abs)}

    def set_state(self, state: dict) -> None:
        omega = np.asarray(state["omega"], dtype=np.float64)
        if omega.shape != self.omega.shape:
            raise ValueError(f"{self.kind}.set_state: omega shape {omega.shape}, expected "
                             f"{self.omega.shape}")
        self.omega[...] = omega
        self.source.gamma_prev[...] = np.asarray(state["gamma_prev"]).reshape(
            self.source.gamma_prev.shape)
        self.time = float(state["time"])
        self.step_count = int(state.get("step_count", 0))
        self.solver.set_state(state["solver"])
        x1p = state.get("x1_prev")
        self._x1_prev = None if x1p is None else np.array(x1p, dtype=float)
        if "diagnostics" in state:
            self.diagnostics = dict(state["diagnostics"])
        if "stats" in state:
            lm, la, da = state["stats"]
            self.source.stats = type(self.source.stats)(np.array(lm), float(la), float(da))
        self._vel_w = self._vel_out = None
        if "outputs" in state:
            for k, v in state["outputs"].items():
                self.outputs[k][:] = v
        else:
            self._update_outputs(self.time)

    # -- output files ------------------------------------------------------------------------
    def snapshot(self, path: str) -> None:
        """Write omega, |omega| and v(omega_W) on the grid as a VTK ImageData (.vti) file."""
        from components.vtm.vtk import write_vti

        vel = self.velocity_field
        write_vti(path, self.grid, {"omega": self.omega,
                                    "omega_magnitude": np.sqrt(np.sum(self.omega ** 2, axis=0)),
                                    "velocity": vel})

    # -- diagnostics -------------------------------------------------------------------------
    def total_vorticity(self) -> np.ndarray:
        return self.omega.reshape(3, -1).sum(axis=1) * self.grid.cell_volume


class _BladeDeposit:
    """W's source hook (components/vtm/solver.py SourceHook): the blades' trailed and shed
    filaments of the part [a, b] of the step, deposited on the grid."""

    needs_velocity = False

    def __init__(self, source: BladeSource, x0, x1, gamma, dt: float):
        self.source, self.x0, self.x1, self.gamma, self.dt = source, x0, x1, gamma, dt
        self._buf = source.grid.zeros()

    def bound(self, e: float) -> np.ndarray:
        """The bound vortex at t + e (solver ``bound``): at the chord point x0 + (e/dt)(x1 - x0)
        with the step's circulation, or the previous one at e = 0, before the step's shed vortex
        is deposited (the free field is closed by it then)."""
        s = e / self.dt
        gamma = self.source.gamma_prev if e == 0.0 else self.gamma
        self._buf[...] = 0.0
        self.source.bound_field(self._buf, self.x0 + s * (self.x1 - self.x0), gamma)
        return self._buf

    def add(self, omega, a, b, u_prime, side, trial) -> None:
        self.source.deposit_part(omega, self.x0, self.x1, self.gamma, a / self.dt, b / self.dt,
                                 record=not trial)
