"""The one vorticity solver of W and V: Eq. 13 (W, with the blades as source) and Eq. 15 (V) on a
uniform Cartesian grid (docs/wake.md "The solver", docs/vortex.md).

A configuration supplies what differs between the two components, nothing numerical:

- the velocity that carries the field besides its own induced velocity v(omega): a uniform part
  (the free stream), an optional part held over the step (v_ext, the other component's velocity
  spread to this grid), and an optional background that depends on time (V: the undisturbed
  vortex's exact velocity v0 about its moving axis);
- a source hook (``SourceHook.add(omega, a, b, u_prime, side, trial)``): adds in place the
  vorticity created over the part [a, b] of the step (offsets from its start). W deposits the
  blades' trailed and shed filaments; V adds the linear response Q(u') of the undisturbed
  vortex to the velocity u' = v(delta) + v_ext it does not induce itself. ``side`` is "before"
  or "after" the transport of the sub-step, ``trial`` marks the predictor's throw-away field.

The solver owns:

- the sub-step loop: equal sub-steps within the CFL limit of the velocity at the start of the
  remaining interval; in each, S(h/2) T(h) S(h/2), the source halves around one transport step of
  components.vtm.transport (stretching inside it, Strang-split around the advection);
- the omega -> v coupling, second order in time: the transport of a sub-step uses v(omega) at
  mid-sub-step, either from a predictor (``coupling="midpoint"``: half a sub-step on a copy, one
  extra velocity solve) or extrapolated from the two previous sub-steps (``"extrapolated"``:
  v(t + h/2) = v_n + (h / 2 h_prev)(v_n - v_{n-1}), no extra solve; the first sub-step after
  initialize uses the predictor). v(omega) lagging by a sub-step is first order and rotates a
  freshly displaced vortex core before its own velocity answers (docs/vortex.md);
- the stretching form and the periodic solenoidal projection;
- the diagnostic of the vorticity leaving through the grid's faces (``outflow_abs``);
- the one list of valid option combinations (``validate_options``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from components.common.component import ComponentError
from components.vtm.deposition import KERNELS
from components.vtm.grid import Grid
from components.vtm.staggered import StaggeredVorticity
from components.vtm.transport import LIMITERS, SCHEMES, VorticityTransport
from components.vtm.velocity import DIFFERENCE_ORDERS, METHODS, PRECISIONS, FreeSpaceVelocity

#: stretching forms of the transport: (omega.grad)v, or d(omega_j v_i)/dx_j
STRETCHING = ("gradient", "conservative")
#: second-order omega -> v couplings of a sub-step (module docstring)
COUPLINGS = ("midpoint", "extrapolated")
#: what the source hook deposits: blade filaments (W, with a kernel of deposition.KERNELS), the
#: perturbation response of a reference vortex (V), or nothing
SOURCES = ("none", "perturbation", *(f"deposit:{k}" for k in KERNELS))


@dataclass(frozen=True)
class SolverOptions:
    """Numerical options of a VorticitySolver; which combinations are valid: validate_options."""

    limiter: str = "superbee"
    cfl: float = 0.5
    stretching: str = "gradient"
    coupling: str = "extrapolated"
    source: str = "none"
    project_interval: float = 0.0
    max_substeps: int = 64
    precision: str = "float64"
    velocity_method: str = "hockney"
    #: order of the central differences of v = curl psi (FreeSpaceVelocity difference_order):
    #: 2 makes the central divergence of the cell velocities, which is the divergence of the
    #: face velocities (u_L + u_R)/2 that WAF advects with, vanish to round-off; 4 leaves
    #: |div v| h/|v| of a few per cent on a deposited wake (docs/wake.md "Velocity")
    curl_order: int = 4
    #: transport scheme (components.vtm.transport.SCHEMES): "waf" (split WAF advection, the
    #: stretching form above around it), "curl" (flux-CT curl form; ignores ``stretching``) or
    #: "staggered" (face-centred omega, constrained transport; ignores ``stretching``; the
    #: solver then holds the face field and omega is its cell average)
    scheme: str = "waf"


def validate_options(o: SolverOptions, who: str = "VorticitySolver") -> None:
    """The one list of valid option combinations; ValueError naming the offending values.

    Refused combinations (the measurement behind each in docs/wake.md):
    - a CIC deposit with conservative stretching: the conservative form turns the deposit's
      divergence into vorticity (v_i div omega) and grew without bound (hover ratio 1.21 -> 1.26
      over revolutions 10-12);
    - the solenoidal projection with the perturbation source: delta is open at V's grid ends by
      construction (the disturbed vortex continues outside), so curl v(delta) inside the box is
      not delta (docs/vortex.md "Solver configuration");
    - the curl scheme with a CIC deposit (it keeps the deposit's O(1) central divergence for
      good) or with the perturbation source (its inflow faces bring vorticity in, which the
      curl scheme's ghosts do not hold; docs/wake_transport.md "The curl-form scheme").
    """
    if o.limiter not in LIMITERS:
        raise ValueError(f"{who}: limiter={o.limiter!r} is not one of {sorted(LIMITERS)}")
    if not (np.isfinite(o.cfl) and 0.0 < o.cfl <= 1.0):
        raise ValueError(f"{who}: cfl={o.cfl!r} must lie in (0, 1]")
    if o.stretching not in STRETCHING:
        raise ValueError(f"{who}: stretching={o.stretching!r} is not one of {list(STRETCHING)}")
    if o.coupling not in COUPLINGS:
        raise ValueError(f"{who}: coupling={o.coupling!r} is not one of {list(COUPLINGS)}")
    if o.source not in SOURCES:
        raise ValueError(f"{who}: source={o.source!r} is not one of {list(SOURCES)}")
    if not (np.isfinite(o.project_interval) and o.project_interval >= 0.0):
        raise ValueError(f"{who}: project_interval={o.project_interval!r} must be finite and "
                         ">= 0")
    if o.precision not in PRECISIONS:
        raise ValueError(f"{who}: precision={o.precision!r} is not one of {list(PRECISIONS)}")
    if o.velocity_method not in METHODS:
        raise ValueError(f"{who}: velocity_method={o.velocity_method!r} is not one of "
                         f"{list(METHODS)}")
    if o.curl_order not in DIFFERENCE_ORDERS:
        raise ValueError(f"{who}: curl_order={o.curl_order!r} is not one of "
                         f"{list(DIFFERENCE_ORDERS)}")
    if o.scheme not in SCHEMES:
        raise ValueError(f"{who}: scheme={o.scheme!r} is not one of {list(SCHEMES)}")
    if o.scheme == "staggered" and o.source not in ("none", "deposit:staggered",
                                                    "perturbation"):
        raise ValueError(f"{who}: scheme='staggered' with source={o.source!r}: the face field "
                         "takes the staggered deposit only (deposit_kernel='staggered'), or V's "
                         "perturbation source as an edge EMF")
    if o.source == "deposit:staggered" and o.scheme != "staggered":
        raise ValueError(f"{who}: deposit_kernel='staggered' needs transport_scheme='staggered' "
                         f"(scheme={o.scheme!r} transports a cell-centred field: give it "
                         "deposit_kernel='cic', or 'solenoidal' for 'curl')")
    if o.scheme == "staggered" and o.project_interval > 0.0:
        raise ValueError(f"{who}: project_interval={o.project_interval!r} with "
                         "scheme='staggered': the face field keeps its compact divergence for "
                         "good (free + bound vortex have none), and the projection would filter "
                         "it at the grid scale; use project_interval=0")
    if o.scheme == "curl" and o.source not in ("none", "deposit:solenoidal"):
        raise ValueError(f"{who}: scheme='curl' with source={o.source!r}: the curl scheme keeps "
                         "the central divergence of omega, so it needs a deposit whose "
                         "divergence telescopes (deposit_kernel='solenoidal'), and it takes zero "
                         "inflow only (not V's perturbation)")
    if int(o.max_substeps) < 1:
        raise ValueError(f"{who}: max_substeps={o.max_substeps!r} must be >= 1")
    if o.source == "deposit:cic" and o.stretching == "conservative":
        raise ValueError(f"{who}: deposit_kernel='cic' with stretching='conservative' is "
                         "unstable (the conservative form feeds on the CIC deposit's divergence; "
                         "docs/wake.md): use stretching='gradient' or "
                         "deposit_kernel='solenoidal'")
    if o.source == "perturbation" and o.project_interval > 0.0:
        raise ValueError(f"{who}: project_interval={o.project_interval!r} with the perturbation "
                         "source: the perturbation is open at the grid ends, so the solenoidal "
                         "projection would change it (docs/vortex.md); use project_interval=0")


class SourceHook(Protocol):
    """What a configuration adds to Eq. 13: ``add`` puts the vorticity created over the part
    [a, b] of the step (offsets from its start t, 0 <= a < b <= dt) into omega in place.
    u_prime = v(omega) + v_ext of the sub-step (None when ``needs_velocity`` is False); side:
    "before" or "after" the sub-step's transport; trial: True inside the mid-step predictor,
    whose field is thrown away (so a hook must not count what it adds then)."""

    needs_velocity: bool

    def add(self, omega: np.ndarray, a: float, b: float, u_prime: np.ndarray | None,
            side: str, trial: bool) -> None: ...


class VorticitySolver:
    """Advances a cell-vorticity field on ``grid`` (see the module docstring).

    State besides omega (kept by the caller): the time of the next projection and the velocity
    history of the extrapolated coupling; both are in get_state / set_state.
    """

    def __init__(self, grid: Grid, options: SolverOptions, who: str = "VorticitySolver"):
        validate_options(options, who)
        self.grid = grid
        self.options = options
        self.who = who
        self.transport = VorticityTransport(grid, options.limiter, options.cfl, "zero",
                                            stretching=options.stretching,
                                            scheme=options.scheme)
        # the Dirichlet solve's psi holds the fourth-order curl's halo whatever curl_order is,
        # so one psi gives the transport's curl and the consumers' (induced_pair)
        self._curl_from_psi = options.velocity_method == "dirichlet"
        self.velocity_solver = FreeSpaceVelocity(
            grid, precision=options.precision, method=options.velocity_method,
            difference_order=4 if self._curl_from_psi else options.curl_order)
        self._accurate: FreeSpaceVelocity | None = None
        self._proj64: FreeSpaceVelocity | None = None
        #: scheme "staggered": the face vorticity, the state; the omega the caller holds is
        #: its cell average, rewritten after every change
        self.faces = StaggeredVorticity(grid) if options.scheme == "staggered" else None
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        """Forget the history: no previous sub-step, the next projection one interval on."""
        self._v_prev: np.ndarray | None = None
        self._h_prev = 0.0
        if self.faces is not None:
            self.faces.zero()
        self._bound = None
        self.next_project = float(t0) + self.options.project_interval
        #: integral of |omega| dV carried out through the grid's faces since reset
        #: (boundary_outflow: the upwind flux of the outermost cells, the loss the truncated
        #: domain makes; W reports it against what its blades deposited)
        self.outflow_abs = 0.0

    # -- velocity ---------------------------------------------------------------------------
    def induced(self, omega: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
        """v(omega [+ extra]), the free-space velocity of the field (plus a vorticity that is
        not transported, e.g. W's bound vortex) (3, nx, ny, nz), with the transport's curl."""
        return self._velocities(omega, extra, (self.options.curl_order,))[0]

    def induced_pair(self, omega: np.ndarray, extra: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(induced, induced_accurate) of the same field: with the Dirichlet solve from one
        psi (one solve instead of two when curl_order is 2)."""
        v, v4 = self._velocities(omega, extra, (self.options.curl_order, 4))
        return v, v4

    def induced_accurate(self, omega: np.ndarray, extra: np.ndarray | None = None
                         ) -> np.ndarray:
        """v(omega [+ extra]) with the fourth-order curl (the same as ``induced`` when
        options.curl_order is 4): what a component gives its consumers, whose accuracy the
        second-order transport velocity would lower (docs/wake.md "Velocity")."""
        return self._velocities(omega, extra, (4,))[0]

    def _velocities(self, omega, extra, orders: tuple[int, ...]) -> list[np.ndarray]:
        """v(omega [+ extra]) with the curl of each order: one psi for all (Dirichlet), else
        one solve per distinct order, the fourth-order solver made when first needed."""
        if extra is not None:
            omega = omega + extra
        if not np.any(omega):
            return [np.zeros_like(omega) for _ in orders]
        if self._curl_from_psi:
            return self.velocity_solver.velocities(omega, orders)
        solved: dict[int, np.ndarray] = {}
        out = []
        for k in orders:
            out.append(solved[k].copy() if k in solved else
                       solved.setdefault(k, self._solver_of_order(k).velocity(omega)))
        return out

    def _solver_of_order(self, order: int) -> FreeSpaceVelocity:
        if order == self.options.curl_order:
            return self.velocity_solver
        if self._accurate is None:
            self._accurate = FreeSpaceVelocity(self.grid, precision=self.options.precision,
                                               method=self.options.velocity_method,
                                               difference_order=4)
        return self._accurate

    # -- the sub-step loop --------------------------------------------------------------------
    def advance(self, omega: np.ndarray, t: float, dt: float, *,
                uniform=None, external: np.ndarray | None = None,
                background: Callable[[float], np.ndarray] | None = None,
                hook: SourceHook | None = None,
                v_induced: np.ndarray | None = None,
                bound: Callable[[float], np.ndarray | None] | None = None
                ) -> tuple[np.ndarray, int]:
        """Advance omega (in place) from t to t + dt; returns (omega, number of sub-steps).

        Velocity carrying the field at time t + e: v(omega) + external + background(t + e) +
        uniform (a 3-vector). v_induced: v(omega) of the given omega if the caller has it (it is
        not modified). bound(e): vorticity at t + e that is not transported but induces velocity
        (W: the blades' bound vortex, which closes the free vortex lines at the blades); every
        velocity solve is then v(omega + bound(e)), and v_induced must include it. After the
        step the solenoidal projection is applied if its time has come
        (options.project_interval), to the total omega + bound(dt) (the free field alone is
        open at the blades, and curl v of an open field is not the field).
        """
        o = self.options
        u = None if uniform is None else np.asarray(uniform, dtype=float)[:, None, None, None]
        carry = _Carrier(u, external, background, t)
        field = self.faces
        if field is not None and not np.array_equal(omega, field.cells(), equal_nan=True):
            raise ComponentError(f"{self.who}: omega is not the cell average of the solver's "
                                 "face field: with scheme='staggered' the face field is the "
                                 "state (set it through set_state), omega only its image")
        n_sub, e0 = 0, 0.0
        self._bound = bound
        v_n = self._total(omega, 0.0) if v_induced is None else v_induced
        while True:
            remaining = dt - e0
            vel = carry(v_n, e0)
            m = self.transport.substeps(vel, remaining)
            if n_sub + m > o.max_substeps:
                raise ComponentError(
                    f"{self.who}: dt={dt:.6g} needs at least {n_sub + m} CFL sub-steps (max |v| "
                    f"= {np.max(np.abs(vel)):.4g}, cfl={o.cfl}), more than max_substeps="
                    f"{o.max_substeps}")
            last = m == 1
            e1 = dt if last else e0 + remaining / m
            v_mid = self._mid_velocity(omega, v_n, e0, e1, carry, hook, field)
            vel = carry(v_mid, 0.5 * (e0 + e1))
            self.outflow_abs += (e1 - e0) * boundary_outflow(omega, vel, self.grid.h)
            self._substep(omega, e0, e1, v_mid, carry, hook, False, vel, field)
            self._v_prev, self._h_prev = v_n, e1 - e0
            e0 = e1
            n_sub += 1
            if last:
                break
            v_n = self._total(omega, e0)
        t_end = t + dt
        if o.project_interval > 0.0 and t_end >= self.next_project - 1e-9 * dt:
            # the non-solenoidal part induces no velocity but is stretched like vorticity
            # (hub-vortex bursts in hover without the bound vortex in the field, docs/wake.md
            # "Projection")
            b = None if bound is None else bound(dt)
            if b is None:
                self.transport.project(omega, self.induced(omega))
            else:
                # in double precision: omega_W is what remains of omega_W + bound, so a float32
                # solve would leave float32 rounding of the (large) bound vortex in it, and the
                # cast would turn 1e-16 differences of omega (thread-dependent summation order
                # elsewhere) into 1e-8 ones (tests/orchestrator/test_orch_ssp.py)
                omega += b
                self.transport.project(omega, self._projection_velocity(omega))
                omega -= b
            self._v_prev = None  # the history is that of the field before the projection
            while self.next_project <= t_end + 1e-9 * dt:
                self.next_project += o.project_interval
        return omega, n_sub

    def _mid_velocity(self, omega, v_n, e0, e1, carry, hook, field=None) -> np.ndarray:
        """v(omega) at mid-sub-step (module docstring)."""
        h = e1 - e0
        if self.options.coupling == "extrapolated" and self._v_prev is not None:
            return v_n + (0.5 * h / self._h_prev) * (v_n - self._v_prev)
        half = omega.copy()
        self._substep(half, e0, e0 + 0.5 * h, v_n, carry, hook, True, None,
                      None if field is None else field.copy())
        return self._total(half, e0 + 0.5 * h)

    def _projection_velocity(self, omega: np.ndarray) -> np.ndarray:
        """v(omega) with the transport's curl in double precision (the projection of a field
        with W's bound vortex in it)."""
        if self.options.precision == "float64":
            return self.induced(omega)
        if self._proj64 is None:
            self._proj64 = FreeSpaceVelocity(
                self.grid, precision="float64", method=self.options.velocity_method,
                difference_order=4 if self._curl_from_psi else self.options.curl_order)
        if self._curl_from_psi:
            return self._proj64.velocities(omega, (self.options.curl_order,))[0]
        return self._proj64.velocity(omega)

    def _total(self, omega, e) -> np.ndarray:
        """v(omega + bound(e)) (advance's ``bound``; v(omega) without it)."""
        return self.induced(omega, None if self._bound is None else self._bound(e))

    def _substep(self, omega, e0, e1, v_ind, carry, hook, trial, vel=None,
                 field=None) -> None:
        """S(h/2) T(h) S(h/2), the transport with v_ind + the carrier at mid-sub-step frozen
        (vel, if the caller has it). field: scheme "staggered"'s face vorticity, which the
        source and the transport act on; omega becomes its cell average."""
        em = 0.5 * (e0 + e1)
        u_prime = None
        if hook is not None and hook.needs_velocity:
            u_prime = v_ind if carry.external is None else v_ind + carry.external
        target = omega if field is None else field
        if hook is not None:
            hook.add(target, e0, em, u_prime, "before", trial)
        vel = carry(v_ind, em) if vel is None else vel
        if field is None:
            self.transport.step(omega, vel, e1 - e0)
        else:
            self.transport.step_staggered(field, vel, e1 - e0)
        if hook is not None:
            hook.add(target, em, e1, u_prime, "after", trial)
        if field is not None:
            field.cells(out=omega)

    # -- state ---------------------------------------------------------------------------------
    def get_state(self) -> dict:
        return {"next_project": self.next_project, "h_prev": self._h_prev,
                "outflow_abs": self.outflow_abs,
                "v_prev": None if self._v_prev is None else self._v_prev.copy(),
                "faces": None if self.faces is None else self.faces.get_state()}

    def set_state(self, state: dict) -> None:
        self.next_project = float(state["next_project"])
        self._h_prev = float(state["h_prev"])
        self.outflow_abs = float(state.get("outflow_abs", 0.0))
        v = state["v_prev"]
        self._v_prev = None if v is None else np.array(v, dtype=np.float64)
        if self.faces is not None:
            if state.get("faces") is None:
                raise ValueError(f"{self.who}.set_state: the state has no face field, which "
                                 "scheme='staggered' needs (a state saved with another scheme?)")
            self.faces.set_state(state["faces"])


def boundary_outflow(omega: np.ndarray, vel: np.ndarray, h: float) -> float:
    """Rate at which integral |omega| dV leaves through the grid's six faces: the sum over the
    outermost cells of |omega| h^2 times the outward normal velocity where it points out (the
    upwind flux, which is what the transport's zero-gradient outflow faces pass)."""
    rate = 0.0
    for a in range(3):
        for idx, sign in ((0, -1.0), (-1, 1.0)):
            un = sign * np.take(vel[a], idx, axis=a)
            if not np.any(un > 0.0):
                continue
            # |omega| of the face layer only: this runs every sub-step, the interior is not needed
            face = np.take(omega, idx, axis=a + 1)
            rate += float(np.sum(np.maximum(un, 0.0) * np.sqrt(np.sum(face * face, axis=0))))
    return rate * h * h


class _Carrier:
    """The velocity besides v(omega) over one step: uniform + external + background(t + e)."""

    def __init__(self, uniform, external, background, t):
        self.uniform, self.external, self.background, self.t = uniform, external, background, t

    def __call__(self, v_ind: np.ndarray, e: float) -> np.ndarray:
        vel = v_ind.copy()
        if self.external is not None:
            vel += self.external
        if self.background is not None:
            vel += self.background(self.t + e)
        if self.uniform is not None:
            vel += self.uniform
        return vel
