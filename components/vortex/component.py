"""Component V: the interacting vortex (Whitehouse & Brown Eq. 15, no source).

Representation (DESIGN.md section 4): omega_V = omega0 + delta, v(omega_V) = v0 + v(delta), with
omega0 the undisturbed infinite vortex of Eq. 21 (or another profile of
components.vortex.profiles) and v0 its exact analytic velocity. The vorticity vector is -s*a
(a the unit axis direction, s = +1 for a positive vortex, which induces upflow on the advancing
side y < 0 for the default axis +x).

Modes:

- not free (``free = False``, levels 1-3, Eq. 17: v_V = -mu, the frozen vortex): nothing is
  solved; the reported velocity is exactly Eq. 21 about the undisturbed axis at every probe and
  every time. The free stream translates the axis rigidly by its component normal to the axis, -mu
  (x_hat - (x_hat . a) a), which is zero for the paper's vortex aligned with the flight path.
- free (``free = True``, level 0, Eq. 16): delta evolves on V's own grid by the perturbation form
  of Eq. 15 (components.vortex.perturbation), convected by -mu x_hat + v0 + v(delta) + v_ext, with
  v_ext the wake velocity received on the exchange lattice, interpolated to V's grid. The
  reference vortex omega0, which is the vortex outside V's grid, stays where the free stream
  takes it (reference_motion = 'fixed'), or translates with v_ext where the free stream
  carries its axis into V's grid ('upstream', which makes a uniform v_ext an exact rigid
  translation but never lets a steady non-vanishing v_ext there come to rest; docs/vortex.md,
  "Reference motion").

Outputs after do_step(t, dt) describe t + dt: v_probe at the probe_x inputs (which A publishes
for t + dt), v_lattice at the exchange-lattice nodes, and core_x/core_y/core_z, the centre of the
core at K stations along the axis, in the planes normal to the grid direction closest to the axis
(``station_axis``, x for the default axis) at the coordinates ``stations`` along it: in frozen
mode where the undisturbed axis crosses them, in free mode the
centroid of the axial vorticity within a smooth window of radius ``core_window`` around the
centre (perturbation.core_centre).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from components.common import Component, ComponentError, Port, param
from components.vortex import profiles
from components.vortex.perturbation import (
    PerturbationResponse,
    ReferenceVortex,
    core_centre,
    unit,
)
from components.vtm.grid import ExchangeLatticeConfig, Grid
from components.vtm.solver import (
    COUPLINGS,
    STRETCHING,
    SolverOptions,
    VorticitySolver,
    validate_options,
)
from components.vtm.transport import LIMITERS
from components.vtm.velocity import METHODS, PRECISIONS

SENSES = {"positive": 1, "negative": -1}
REFERENCE_MOTIONS = ("upstream", "ends", "fixed")


@dataclass
class VortexConfig(ExchangeLatticeConfig):
    profile: str = param("mccormick", "1", "core profile of the undisturbed vortex (Eq. 21 is "
                         "'mccormick')", choices=tuple(profiles.PROFILE_NAMES))
    rc: float = param(0.4484, "R", "core radius r_c")
    vc: float = param(0.0857, "OmegaR", "tangential velocity v_c at r = r_c (Eq. 21)")
    sense: str = param("positive", "1", "positive: vorticity along -axis, upflow at y < 0 for "
                       "the default axis +x; negative: its mirror", choices=tuple(SENSES))
    axis_x0: float = param(0.0, "R", "a point on the vortex axis at t = 0 (x)")
    axis_y0: float = param(0.0, "R", "a point on the vortex axis at t = 0 (y)")
    axis_z0: float = param(0.0, "R", "a point on the vortex axis at t = 0 (z)")
    axis_dx: float = param(1.0, "1", "axis direction (x component; normalised internally)")
    axis_dy: float = param(0.0, "1", "axis direction (y component)")
    axis_dz: float = param(0.0, "1", "axis direction (z component)")
    free: bool = param(False, "1", "True: level 0, the vortex evolves by Eq. 15; False: levels "
                       "1-3, Eq. 17: v(omega_V) is Eq. 21 for all time")
    mu: float = param(0.0, "OmegaR", "advance ratio; the free stream is (-mu, 0, 0)")
    reference_motion: str = param(
        "fixed", "1", "free mode: 'fixed' keeps the undisturbed reference vortex where the free "
        "stream alone takes it, so the vortex outside V's grid never moves: right for a flow "
        "that decays away from the rotor, where the vortex far ahead is undisturbed, and the "
        "only choice with a steady state in such a flow (docs/vortex.md, 'Reference motion'); "
        "'upstream' translates it with the external velocity normal to its axis where the free "
        "stream carries the vortex into V's grid (core-weighted mean over the last two cells at "
        "that end; both ends when the axis is more than 45 deg from the stream or mu = 0), so a "
        "uniform external flow translates the whole vortex (Galilean invariance), but a steady "
        "flow that does not vanish at that end (the rotor's upwash 4 R ahead) moves the whole "
        "infinite vortex for ever; 'ends' uses both ends always (it drags the whole vortex with "
        "the wake's velocity at the downstream end)", choices=REFERENCE_MOTIONS)
    grid_x0: float = param(-7.05, "R", "V's grid: low corner of cell (0, 0, 0), x (the default "
                           "grid reaches 4.5 R or more beyond the disc fore and aft: shorter "
                           "grids pin the vortex too close to the rotor, docs/vortex.md; and it "
                           "holds the exchange lattice, components/vtm/grid.py)")
    grid_y0: float = param(-1.8, "R", "V's grid: low corner, y")
    grid_z0: float = param(-6.15, "R", "V's grid: low corner, z")
    grid_h: float = param(0.15, "R", "V's grid: cell size")
    grid_nx: int = param(84, "1", "V's grid: cells along x")
    grid_ny: int = param(24, "1", "V's grid: cells along y")
    grid_nz: int = param(54, "1", "V's grid: cells along z")
    limiter: str = param("superbee", "1", "WAF flux limiter (components.vtm.transport)",
                         choices=tuple(LIMITERS))
    cfl: float = param(0.8, "1", "largest Courant number of a transport sub-step, (0, 1]")
    # float64: in float32 the mirrored senses differ by a relative 1e-7 in the core position
    # (5.8e-11 R), and test_free_negative_vortex_is_the_mirror_of_the_positive holds them to
    # 1e-12; the other 31 tests of tests/vortex pass in float32 (2026-12-15). The asymmetry is
    # the float32 transforms' own rounding, so no mix of precisions around them removes it
    velocity_precision: str = param("float64", "", "floating-point precision of the "
                                    "free-space solve of v(delta)", choices=PRECISIONS)
    # hockney: with "dirichlet" the fixed-reference cross-flow test (tests/vortex/
    # test_vortex_free.py) misses its 2 % bound, 8.01e-4 against 8.0e-4 (docs/performance.md)
    velocity_method: str = param("hockney", "", "free-space solve of v(delta): 'hockney' "
                                 "(doubled-box FFT convolution) or 'dirichlet' (sine-transform "
                                 "solve on the grid plus a halo, boundary values from a "
                                 "solve on the grid coarsened by 2; docs/wake_velocity.md)",
                                 choices=METHODS)
    stretching: str = param("gradient", "", "stretching term of the perturbation's "
                            "transport 'waf', as W's (components/vtm/solver.py; the choice "
                            "measured in docs/vortex.md)", choices=STRETCHING)
    # staggered since session 20: bounded where WAF's delta burst (hover, negative sense), the
    # Kelvin wave within 0.03 of theory (WAF 0.10-0.15 off), and second order in V's spacing
    # at mu = 0.05 where WAF's thrust is first order (docs/vortex.md "Staggered delta")
    transport_scheme: str = param("staggered", "", "transport of delta, as W's "
                                  "(components/vtm/solver.py): 'staggered' (face-centred delta, "
                                  "constrained transport, the source Q as the edge EMF "
                                  "u' x omega0, so delta stays solenoidal; ignores "
                                  "'stretching'; docs/vortex.md 'Staggered delta') or 'waf' "
                                  "(cell-centred split WAF advection with the stretching term "
                                  "around it)", choices=("waf", "staggered"))
    coupling: str = param("extrapolated", "", "second-order omega -> v coupling of a sub-step, "
                          "as W's (components/vtm/solver.py)", choices=COUPLINGS)
    core_window: float = param(2.0, "r_c", "radius of the core-centroid window, in core radii")
    snapshot_dir: str = param("", "", "directory for .vti snapshots ('' = none)")
    snapshot_every: int = param(0, "1", "write a snapshot every this many steps (0 = never)")
    n_probes: int = param(60, "1", "number of probe points P = n_blades * n_stations",
                          structural=True)
    n_core_stations: int = param(3, "1", "K: stations x = const where the core centre is "
                                 "reported, evenly spaced over the grid's x range, ends "
                                 "excluded: x_k = x_lo + (k + 1) L / (K + 1)", structural=True)


class VortexComponent(Component):
    """Component V (see the module docstring)."""

    Config = VortexConfig
    kind = "Vortex"

    # -- declaration -------------------------------------------------------------------------
    @classmethod
    def ports(cls, config: VortexConfig) -> list[Port]:
        P = int(config.n_probes)
        L = int(config.lattice_nx) * int(config.lattice_ny) * int(config.lattice_nz)
        K = int(config.n_core_stations)
        return [
            Port("probe_x", 3 * P, "input", "R", "probe positions of the consumer (A: "
                 "its collocation points at t + 1.5 dt, or t + dt with its "
                 "probe_timing='end')",
                 "[blade][station][xyz]"),
            Port("v_ext", 3 * L, "input", "OmegaR",
                 "external velocity (from W) at the exchange-lattice nodes", "[i][j][k][xyz]"),
            Port("v_probe", 3 * P, "output", "OmegaR", "v(omega_V) at probe_x with "
                 "the state at t + dt",
                 "[blade][station][xyz]"),
            Port("v_lattice", 3 * L, "output", "OmegaR",
                 "v(omega_V) at the exchange-lattice nodes", "[i][j][k][xyz]"),
            Port("core_x", K, "output", "R", "core centre x at the K stations along the axis",
                 "[k]"),
            Port("core_y", K, "output", "R", "core centre y at the stations", "[k]"),
            Port("core_z", K, "output", "R", "core centre z at the stations", "[k]"),
        ]

    @classmethod
    def validate_config(cls, config: VortexConfig) -> None:
        super().validate_config(config)
        k = cls.kind
        if not config.rc > 0:
            raise ValueError(f"{k}.validate_config: rc={config.rc!r} must be positive")
        if not np.isfinite(config.vc):
            raise ValueError(f"{k}.validate_config: vc={config.vc!r} must be finite")
        d = np.array([config.axis_dx, config.axis_dy, config.axis_dz], dtype=float)
        if not np.all(np.isfinite(d)) or not np.linalg.norm(d) > 0:
            raise ValueError(f"{k}.validate_config: axis direction (axis_dx, axis_dy, axis_dz)="
                             f"{tuple(d.tolist())} must be a non-zero finite vector")
        if not (np.isfinite(config.grid_h) and config.grid_h > 0):
            raise ValueError(f"{k}.validate_config: grid_h={config.grid_h!r} must be positive")
        for name in ("grid_nx", "grid_ny", "grid_nz"):
            n = getattr(config, name)
            if int(n) < 8:
                raise ValueError(f"{k}.validate_config: {name}={n!r} is too small (needs >= 8 "
                                 f"cells; the grid must hold the core and its window)")
        span = config.grid_h * np.array([config.grid_ny, config.grid_nz])
        need = 2.0 * (config.core_window * config.rc + 2.0 * config.grid_h)
        if np.any(span < need):
            raise ValueError(f"{k}.validate_config: grid cross-section "
                             f"{span.tolist()} R is smaller than the core window plus two cells "
                             f"on each side ({need:.3g} R; rc={config.rc}, core_window="
                             f"{config.core_window})")
        validate_options(cls.solver_options(config), f"{k}.validate_config")
        if config.snapshot_every < 0:
            raise ValueError(f"{k}.validate_config: snapshot_every={config.snapshot_every!r} "
                             f"must be >= 0")
        if not config.core_window > 0:
            raise ValueError(f"{k}.validate_config: core_window={config.core_window!r} must be "
                             f"positive")
        for name in ("n_probes", "n_core_stations", "lattice_nx", "lattice_ny", "lattice_nz"):
            n = getattr(config, name)
            if int(n) < 1:
                raise ValueError(f"{k}.validate_config: {name}={n!r} must be >= 1")
        if not config.lattice_spacing > 0:
            raise ValueError(f"{k}.validate_config: lattice_spacing={config.lattice_spacing!r} "
                             f"must be positive")

    @staticmethod
    def solver_options(config: VortexConfig) -> SolverOptions:
        """V's configuration of the shared vorticity solver: the reference vortex's response as
        source, no projection (delta is open at the grid ends, docs/vortex.md)."""
        return SolverOptions(limiter=config.limiter, cfl=config.cfl,
                             stretching=config.stretching, coupling=config.coupling,
                             source="perturbation", project_interval=0.0,
                             precision=config.velocity_precision,
                             velocity_method=config.velocity_method,
                             scheme=config.transport_scheme)

    # -- construction ------------------------------------------------------------------------
    def __init__(self, config: VortexConfig | None = None):
        super().__init__(config if config is not None else VortexConfig())
        c = self.config
        self.profile = profiles.make_profile(c.profile, c.rc, c.vc)
        self.step_count = 0
        self.s = SENSES[c.sense]
        self.axis = unit([c.axis_dx, c.axis_dy, c.axis_dz])
        self.axis_point0 = np.array([c.axis_x0, c.axis_y0, c.axis_z0], dtype=float)
        xhat = np.array([1.0, 0.0, 0.0])
        # rigid translation of the undisturbed vortex by the free stream normal to its axis
        self.drift = -c.mu * (xhat - self.axis[0] * self.axis)
        self.grid = Grid((c.grid_x0, c.grid_y0, c.grid_z0), c.grid_h,
                         (c.grid_nx, c.grid_ny, c.grid_nz))
        self.lattice = c.exchange_lattice()
        self.lattice_nodes = self.lattice.nodes()
        # stations: planes normal to the grid direction closest to the axis (x for the paper's
        # vortex, y for one lying across the flight path), evenly spaced over the grid, ends
        # excluded; the core is sought in the two other directions (``transverse``)
        self.station_axis = int(np.argmax(np.abs(self.axis)))
        self.transverse = [d for d in range(3) if d != self.station_axis]
        lo, hi = self.grid.lower[self.station_axis], self.grid.upper[self.station_axis]
        K = int(c.n_core_stations)
        self.stations = lo + (hi - lo) * (np.arange(K) + 1.0) / (K + 1.0)
        self.solver: VorticitySolver | None = None
        self.reference: ReferenceVortex | None = None
        #: skip the arithmetic when delta = 0 and u' = 0 (the exact steady state of Eq. (P),
        #: components/vortex/perturbation.py); tests switch it off to show that the discrete
        #: scheme itself keeps delta = 0
        self.steady_shortcut = True
        self.t = 0.0
        self.delta: np.ndarray | None = None
        self.offset = np.zeros(3)
        self.n_substeps = 0
        self._v_delta: np.ndarray | None = None
        self._lattice_v0_cache: tuple = (None, None)
        self._initialized = False

    # -- the undisturbed vortex ----------------------------------------------------------------
    def axis_point(self, t: float) -> np.ndarray:
        """A point of the undisturbed (reference) axis at time t, for t within the last step:
        carried by the free stream from axis_point0, plus the translation with the external
        flow accumulated up to the current time (reference_motion 'upstream' or 'ends')."""
        return self.axis_point0 + self.drift * t + self.offset

    def undisturbed_velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        """v0 (Eq. 21 about the undisturbed axis at time t) at points (n, 3)."""
        return profiles.vortex_velocity(points, self.profile, self.s, self.axis_point(t),
                                        self.axis)

    def undisturbed_core(self, t: float) -> np.ndarray:
        """Where the undisturbed axis crosses the station planes, (K, 3)."""
        p = self.axis_point(t)
        d = self.station_axis
        s = (self.stations - p[d]) / self.axis[d]
        return p[None, :] + s[:, None] * self.axis[None, :]

    # -- lifecycle ---------------------------------------------------------------------------
    def _build_solver(self) -> None:
        # zero inflow ghosts for delta: the total vorticity entering is omega0 (undisturbed)
        self.solver = VorticitySolver(self.grid, self.solver_options(self.config), self.kind)
        self.reference = ReferenceVortex(self.grid, self.profile, self.s, self.axis)

    def initialize(self, t0: float = 0.0) -> None:
        if self.config.free:
            # v_ext is spread from the lattice and is zero outside its box: a free vortex would
            # see the wake's velocity jump to zero there (issue 10 item 3). Checked here, not in
            # validate_config, because an FMU sets grid and lattice fields one at a time.
            from components.vtm.grid import lattice_fits

            uncovered, _ = lattice_fits(self.grid, self.lattice)
            if uncovered:
                raise ComponentError(
                    f"{self.kind}.initialize: free=True needs the exchange lattice to cover V's "
                    f"cell centres (v_ext is zero outside it), but along {'; '.join(uncovered)}"
                    f": enlarge the lattice (lattice_origin_*, lattice_n*) or shrink V's grid")
        self.t = float(t0)
        self.n_substeps = 0
        self.step_count = 0
        self.offset = np.zeros(3)
        if self.config.free:
            if self.solver is None:
                self._build_solver()
            self.solver.reset(self.t)
            self.delta = self.grid.zeros()
        self._v_delta = None
        self.core_guess = self.undisturbed_core(self.t)
        self._initialized = True
        self._update_outputs()

    def do_step(self, t: float, dt: float) -> None:
        if not self._initialized:
            raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: initialize() was not called")
        if not (np.isfinite(dt) and dt > 0):
            raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: dt={dt!r} must be positive")
        self.check_inputs_finite(t)
        if self.config.free:
            u_ext = self._external_on_grid()
            u_ref = self.reference_velocity(u_ext)
            if u_ext is not None and np.any(u_ref):
                u_ext = u_ext - u_ref[:, None, None, None]
            # the reference axis passes through p(t) = p(t_n) + (drift + u_ref)(t - t_n)
            p_start = self.axis_point(float(t)) - (self.drift + u_ref) * float(t)
            n = self._advance(u_ext, p_start, self.drift + u_ref, float(t), float(dt))
            self.offset = self.offset + u_ref * float(dt)
            self.n_substeps += n
            self._v_delta = None
            if not np.all(np.isfinite(self.delta)):
                raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: the vorticity "
                                     f"perturbation became non-finite (dt={dt!r}, cfl="
                                     f"{self.config.cfl})")
            self._check_core_inside(float(t) + float(dt))
        self.t = float(t) + float(dt)
        self._update_outputs()
        if self.config.free:
            self._check_free_core_inside(self.t)
        self.step_count += 1
        c = self.config
        if c.snapshot_dir and c.snapshot_every > 0 and self.step_count % c.snapshot_every == 0:
            os.makedirs(c.snapshot_dir, exist_ok=True)
            self.snapshot(os.path.join(c.snapshot_dir, f"vortex_{self.step_count:06d}.vti"))

    def _advance(self, u_ext, p_start, motion, t: float, dt: float) -> int:
        """delta from t to t + dt by the shared solver; the number of sub-steps."""
        if self.steady_shortcut and not np.any(self.delta) and (u_ext is None or not np.any(u_ext)):
            return 1  # exact steady state of Eq. (P): nothing transported, no source
        hook = PerturbationResponse(self.reference, p_start, motion, t,
                                    (-self.config.mu, 0.0, 0.0))
        # v(delta) of the outputs at t is that of the delta the step starts from
        try:
            _, n = self.solver.advance(self.delta, t, dt, uniform=(-self.config.mu, 0.0, 0.0),
                                       external=u_ext, background=hook.background, hook=hook,
                                       v_induced=self._v_delta)
        except ComponentError as err:
            raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: {err}. "
                                 f"{self._where_delta_peaks()}") from err
        return n

    def _where_delta_peaks(self) -> str:
        """Where delta is largest, against the undisturbed core's peak vorticity and the last
        core centres: what a step that needs too many CFL sub-steps is told. A free core at a
        face is refused before that (_check_free_core_inside), so what is left is delta itself
        growing, which V's cell-centred transport allows (docs/vortex.md "A burst of delta")."""
        mag = np.sqrt((self.delta ** 2).sum(axis=0))
        i = np.unravel_index(int(np.argmax(mag)), mag.shape)
        at = self.grid.lower + (np.array(i) + 0.5) * self.grid.h
        peak = float(np.max(self.profile.vorticity(np.linspace(0.0, 2.0, 201) * self.config.rc)))
        cores = "; ".join(
            f"{name} = [{', '.join(f'{v:.3g}' for v in self.outputs[f'core_{name}'])}]"
            for d, name in enumerate("xyz") if d != self.station_axis)
        v_ext = float(np.max(np.abs(self.inputs["v_ext"])))
        told = (f"V's perturbation delta is largest at ({', '.join(f'{a:.3g}' for a in at)}) R, "
                f"|delta| = {mag[i]:.4g}, {mag[i] / peak:.3g} times the undisturbed core's peak "
                f"vorticity {peak:.3g}; the free core was last at {cores} R; the largest "
                f"component of the external velocity v_ext is {v_ext:.4g}")
        if mag[i] > peak and self.config.transport_scheme == "waf":
            return (told + ": delta is growing at the grid scale, as V's cell-centred transport "
                    "lets it where a wake strains it for a long time (level 0 at mu = 0 in the "
                    "hover wake; docs/vortex.md \"A burst of delta\"); shorten the run or use "
                    "transport_scheme='staggered'")
        if mag[i] > peak:
            return (told + ": delta is growing beyond the undisturbed core's vorticity; "
                    "refine V's grid (grid_h) or shorten the run")
        return told + ": the velocity comes from outside V; check the component that sends v_ext"

    def set_perturbation(self, potential) -> None:
        """Start delta from curl A: A the vector potential as line averages along the cell
        edges, (A_x, A_y, A_z) of shapes (nx, ny + 1, nz + 1), (nx + 1, ny, nz + 1),
        (nx + 1, ny + 1, nz) (the edges of components/vtm/_staggered_kernels.py). The face
        averages of delta are then the compact curl of A (Stokes' theorem: exact for exact line
        averages), which has no compact divergence, so the perturbed vortex is solenoidal;
        transport_scheme 'staggered' starts from them, 'waf' from their cell averages. Free
        mode, after initialize (an initial bend, for example, to test the vortex's own
        dynamics)."""
        from components.vtm.staggered import StaggeredVorticity, edge_shapes

        if not (self.config.free and self._initialized):
            raise ComponentError(f"{self.kind}.set_perturbation: needs free=True and "
                                 "initialize() first")
        field = self.solver.faces if self.solver.faces is not None else StaggeredVorticity(
            self.grid)
        want = edge_shapes(self.grid.shape)
        a = [np.ascontiguousarray(p, dtype=np.float64) for p in potential]
        if len(a) != 3 or any(x.shape != w for x, w in zip(a, want)):
            raise ValueError(f"{self.kind}.set_perturbation: the potential's arrays have shapes "
                             f"{[x.shape for x in a]}, expected {want} (the cell edges)")
        if not all(np.all(np.isfinite(x)) for x in a):
            raise ValueError(f"{self.kind}.set_perturbation: the potential is not finite")
        field.set_curl(a)
        field.cells(out=self.delta)
        self._v_delta = None
        self._update_outputs()

    def reference_velocity(self, u_ext: np.ndarray | None) -> np.ndarray:
        """Velocity of the reference vortex over the coming step: the mean of the external
        velocity u_ext (3, nx, ny, nz) over the ends of the core inside V's grid that
        ``reference_ends`` names, weighted by the undisturbed core's vorticity within the core
        window (perturbation.PerturbationSolver.end_weights), less its component along the
        axis (which does not move a straight vortex). A uniform u_ext is returned exactly,
        whatever the weights. Zero if there is no external velocity or the reference is
        'fixed'."""
        if u_ext is None or self.config.reference_motion == "fixed":
            return np.zeros(3)
        weights = self.reference.end_weights(self.axis_point(self.t),
                                             self.core_window_radius,
                                             self.reference_ends())
        u = np.einsum("cijk,ijk->c", u_ext, weights) / float(weights.sum())
        return u - (u @ self.axis) * self.axis

    def reference_ends(self) -> tuple[str, ...]:
        """The ends of the axis in V's grid whose external velocity moves the reference:
        'upstream': the end where the free stream (-mu, 0, 0) carries the vortex into the grid
        ("high", the largest s = (x - p) . axis, when the stream runs along -axis), since the
        vortex there has only met the flow ahead of the grid, while the downstream end has
        crossed the wake; both ends when mu = 0 or the axis is more than 45 deg from the
        stream (the stream then sweeps the vortex across, and neither end is upstream).
        'ends': both."""
        along = -self.config.mu * float(self.axis[0])   # free stream . axis
        if (self.config.reference_motion == "ends" or self.config.mu == 0.0
                or abs(along) < self.config.mu / np.sqrt(2.0)):
            return ("low", "high")
        return ("high",) if along < 0.0 else ("low",)

    @property
    def core_window_radius(self) -> float:
        """R_w = core_window r_c (R): how far around a core centre its centroid is sought, and
        how close to the grid's transverse edges a core may come."""
        return self.config.core_window * self.config.rc

    def _near_edges(self, centres: np.ndarray) -> np.ndarray:
        """(K, 3): True where a station's centre (K, 3) is closer than the core window to V's
        grid edges in a transverse direction (never along the station axis)."""
        window = self.core_window_radius
        g = self.grid
        near = ~((g.lower + window <= centres) & (centres <= g.upper - window))
        near[:, self.station_axis] = False
        return near

    def _check_core_inside(self, t: float) -> None:
        """The reference axis must keep the core window inside V's grid cross-section, where
        delta can answer and the core centroid can be measured."""
        centres = self.undisturbed_core(t)
        near = self._near_edges(centres)
        window = self.core_window_radius
        g = self.grid
        along = "xyz"[self.station_axis]
        for d in self.transverse:
            if near[:, d].any():
                name, c = "xyz"[d], centres[:, d]
                raise ComponentError(
                    f"{self.kind}.do_step at t={t:.6g}: the vortex has moved to {name} = "
                    f"{np.round(c, 4).tolist()} R at {along} = "
                    f"{np.round(self.stations, 4).tolist()}, closer than the core window "
                    f"({window:.3g} R) to V's grid edges [{g.lower[d]:.4g}, {g.upper[d]:.4g}] R; "
                    f"enlarge V's grid in {name} (grid_{name}0, grid_n{name}) or shorten the run")

    def _check_free_core_inside(self, t: float) -> None:
        """The free core itself (not only the reference axis) must stay a core window from
        V's grid edges: beyond, its vorticity leaves through the side faces, where the
        reference vortex stands in for it undisplaced, and its centroid is cut by the face.
        Reported instead of carried on with a truncated vortex (at mu <= 0.02 the wake pushes
        the paper box's core 1.5-2.4 R sideways within 30-75 revolutions, docs/vortex.md)."""
        window = self.core_window_radius
        g = self.grid
        along = "xyz"[self.station_axis]
        centres = np.stack([self.outputs[n] for n in ("core_x", "core_y", "core_z")], axis=1)
        near = self._near_edges(centres)
        for k, x in enumerate(self.stations):
            c = centres[k]
            if not np.all(np.isfinite(c)):
                last = np.round(self.core_guess[k], 4).tolist()
                raise ComponentError(
                    f"{self.kind}.do_step at t={t:.6g}: the free core's centroid at {along} = "
                    f"{x:.4g} R is undefined: no vorticity of the vortex's sense within the core "
                    f"window ({window:.3g} R) around its last centre {last} R; it has left V's "
                    f"grid or dissolved; enlarge V's grid or shorten the run")
            for d in self.transverse:
                if near[k, d]:
                    name = "xyz"[d]
                    raise ComponentError(
                        f"{self.kind}.do_step at t={t:.6g}: the free core has moved to {name} = "
                        f"{c[d]:.4g} R at {along} = {x:.4g} R, closer than the core window "
                        f"({window:.3g} R) to V's grid edges [{g.lower[d]:.4g}, "
                        f"{g.upper[d]:.4g}] R, where its vorticity would leave the grid; "
                        f"enlarge V's grid in {name} (grid_{name}0, grid_n{name}) or shorten "
                        f"the run")

    def _external_on_grid(self) -> np.ndarray | None:
        v_ext = self.inputs["v_ext"]
        if not np.any(v_ext):
            return None
        from components.vtm.lattice_transfer import lattice_to_grid

        return lattice_to_grid(v_ext.reshape(-1, 3), self.lattice, self.grid)

    # -- outputs -----------------------------------------------------------------------------
    def velocity(self, points: np.ndarray, v0: np.ndarray | None = None) -> np.ndarray:
        """v(omega_V) at points (n, 3) for the current state: v0 exactly (given, or computed),
        plus v(delta), taken from the grid solution inside V's grid and by direct Biot-Savart
        summation outside."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        v = self.undisturbed_velocity(pts, self.t) if v0 is None else v0.copy()
        if not self.config.free or self.delta is None or not np.any(self.delta):
            return v
        from components.vtm.biot_savart import velocity_at

        if self._v_delta is None:
            self._v_delta = self.solver.induced(self.delta)
        return v + velocity_at(self._v_delta, self.delta, self.grid, pts)

    def core_centres(self) -> np.ndarray:
        """Core centre at each station, (K, 3): the undisturbed axis when frozen; otherwise the
        windowed centroid of the cell-averaged vorticity component along the station axis,
        omega0 + delta, in the station plane (linearly interpolated between the two cell planes
        around it)."""
        if not self.config.free or self.delta is None:
            return self.undisturbed_core(self.t)
        g = self.grid
        d = self.station_axis
        a, b = self.transverse
        # (n_d, n_a, n_b)
        w0_axial = np.moveaxis(self.reference.omega0_component(self.axis_point(self.t), d), d, 0)
        delta_axial = np.moveaxis(self.delta[d], d, 0)
        c_d, c_a, c_b = g.axis_centres(d), g.axis_centres(a), g.axis_centres(b)
        window = self.core_window_radius
        sign = -self.s * (1.0 if self.axis[d] >= 0 else -1.0)
        out = np.empty((self.stations.size, 3))
        for k, x in enumerate(self.stations):
            f = (x - c_d[0]) / g.h
            i0 = int(np.clip(np.floor(f), 0, g.shape[d] - 2))
            wgt = float(np.clip(f - i0, 0.0, 1.0))
            plane = ((1.0 - wgt) * (w0_axial[i0] + delta_axial[i0])
                     + wgt * (w0_axial[i0 + 1] + delta_axial[i0 + 1]))
            out[k, d] = x
            out[k, a], out[k, b] = core_centre(plane, c_a, c_b, g.h,
                                               (self.core_guess[k, a], self.core_guess[k, b]),
                                               window, sign)
        return out

    def _lattice_v0(self) -> np.ndarray:
        """v0 at the exchange-lattice nodes, recomputed only when the reference axis has moved
        (it does not for the paper's vortex along the flight path)."""
        key = tuple(self.axis_point(self.t).tolist())
        if self._lattice_v0_cache[0] != key:
            self._lattice_v0_cache = (key, self.undisturbed_velocity(self.lattice_nodes, self.t))
        return self._lattice_v0_cache[1]

    def _update_outputs(self) -> None:
        P3 = self.inputs["probe_x"]
        self.outputs["v_probe"][:] = self.velocity(P3.reshape(-1, 3)).ravel()
        self.outputs["v_lattice"][:] = self.velocity(self.lattice_nodes,
                                                     self._lattice_v0()).ravel()
        centres = self.core_centres()
        if np.all(np.isfinite(centres)):
            self.core_guess = centres.copy()
        for d, name in enumerate(("core_x", "core_y", "core_z")):
            self.outputs[name][:] = centres[:, d]

    # -- state ---------------------------------------------------------------------------------
    def get_state(self) -> dict:
        return {
            "t": self.t,
            "n_substeps": self.n_substeps,
            "step_count": self.step_count,
            "delta": None if self.delta is None else self.delta.copy(),
            "offset": self.offset.copy(),
            "solver": None if self.solver is None else self.solver.get_state(),
            "core_guess": self.core_guess.copy(),
            "outputs": {k: v.copy() for k, v in self.outputs.items()},
            "initialized": self._initialized,
        }

    def set_state(self, state: dict) -> None:
        self.t = float(state["t"])
        self.n_substeps = int(state["n_substeps"])
        self.step_count = int(state.get("step_count", 0))
        self.delta = None if state["delta"] is None else np.array(state["delta"], dtype=float)
        self.offset = np.array(state.get("offset", np.zeros(3)), dtype=float)
        self._v_delta = None
        if self.delta is not None and self.solver is None:
            self._build_solver()
        if self.solver is not None and state.get("solver") is not None:
            self.solver.set_state(state["solver"])
        self.core_guess = np.array(state["core_guess"], dtype=float).reshape(-1, 3)
        for k, v in state["outputs"].items():
            self.outputs[k][:] = v
        self._initialized = bool(state["initialized"])

    def snapshot(self, path) -> str:
        """Write omega_V = omega0 + delta, delta and v(omega_V) on V's grid as a VTK image."""
        from components.vtm.vtk import write_vti

        pts = np.moveaxis(self.grid.centres(), 0, -1).reshape(-1, 3)
        p = self.axis_point(self.t)
        if self.reference is not None:
            w0 = self.reference.omega0(p)  # cell averages, consistent with delta
        else:
            w0 = profiles.vortex_vorticity(pts, self.profile, self.s, p, self.axis)
            w0 = np.ascontiguousarray(w0.T.reshape(3, *self.grid.shape))
        delta = self.delta if self.delta is not None else self.grid.zeros()
        vel = self.velocity(pts)
        vel = np.ascontiguousarray(vel.T.reshape(3, *self.grid.shape))
        return write_vti(path, self.grid,
                         {"omega": w0 + delta, "delta_omega": delta, "velocity": vel})

