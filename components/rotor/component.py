"""Component A: a fully articulated rigid-blade rotor with a lifting line at collocation points.

Timing (exact under a Jacobi master, docs/architecture.md): after ``initialize(t0)`` or
``do_step(t, dt)`` the outputs describe the current time t_c (t0, or t + dt):

- ``ll_x0``, ``ll_gamma``, ``CT`` ... ``psi``: the state at t_c. The loads and the circulation
  are evaluated with the inputs currently held (the velocities received for the step just
  taken); a master that writes new inputs before the next step changes them from then on.
- ``ll_x1`` and ``probe_x``: where the lifting-line nodes will be at t_c + dt_next and the
  collocation points at t_c + 1.5 dt_next (``probe_timing='midstep'``, the default: the middle
  of the step that will use the velocity returned for them; t_c + dt_next with 'end'),
  predicted by a second-order Taylor step of the hinge angles (accelerations at t_c, i.e.
  current inputs and controls held; error ~ (d3 beta/dt3) h^3 / 6, h the look-ahead) and the
  exact azimuth (for ``initialize`` the step is the ``initial_step`` parameter unless
  ``initialize(t0, dt_next)`` gives it). The next step's
  actual ``ll_x0`` differs from this prediction only through the change of the inputs.

During a step the inputs are held (zero-order hold) per blade station, i.e. the velocity
travels with the blade; the internal inflow models are integrated with the blades.

Sign of ``ll_gamma``: circulation about the blade axis b oriented from root to tip (right-hand
rule), positive for positive lift (F = rho U x Gamma b, U the air velocity relative to the
section). Lifting-line nodes run root (root cut-out) to tip on each blade.
"""

from __future__ import annotations

import math

import numpy as np

from components.common import Component, ComponentError, Port
from components.rotor import kernels
from components.rotor.config import (
    INFLOW_MODELS,
    LIFT_MODELS,
    RotorConfig,
    blade_properties,
    station_nodes,
    validate_config,
)

_LIFT_CODE = {name: i for i, name in enumerate(LIFT_MODELS)}
_INFLOW_CODE = {name: i for i, name in enumerate(INFLOW_MODELS)}


class RotorComponent(Component):
    """The rotor A (see module docstring and docs/rotor.md)."""

    Config = RotorConfig
    kind = "Rotor"

    # -- declaration -------------------------------------------------------------------------
    @classmethod
    def ports(cls, config: RotorConfig) -> list[Port]:
        n = config.n_blades
        p = n * config.n_stations
        q = n * (config.n_stations + 1)
        bsx = "[blade][station][xyz]"
        bnx = "[blade][node][xyz]"
        return [
            Port("theta0", 1, "input", "rad", "collective pitch", scalar=True,
                 start=config.theta0),
            Port("theta1c", 1, "input", "rad", "lateral cyclic: theta = ... + theta1c cos psi",
                 scalar=True, start=config.theta1c),
            Port("theta1s", 1, "input", "rad", "longitudinal cyclic: theta = ... + theta1s "
                 "sin psi", scalar=True, start=config.theta1s),
            Port("v_wake", 3 * p, "input", "OmegaR", "v(omega_W) at the probes", bsx),
            Port("v_vortex", 3 * p, "input", "OmegaR", "v(omega_V) at the probes", bsx),
            Port("probe_x", 3 * p, "output", "R", "collocation points at t + 1.5 dt (middle "
                 "of the step that uses the answer; t + dt with probe_timing='end')", bsx),
            Port("ll_x0", 3 * q, "output", "R", "lifting-line nodes at t (now), root to tip",
                 bnx),
            Port("ll_x1", 3 * q, "output", "R", "lifting-line nodes at t + dt (predicted)",
                 bnx),
            Port("ll_gamma", p, "output", "OmegaR^2", "bound circulation of each segment at t "
                 "(about the root-to-tip blade axis, positive for positive lift)",
                 "[blade][station]"),
            Port("CT", 1, "output", "1", "thrust coefficient T / (rho A (Omega R)^2), "
                 "aerodynamic, along +z", scalar=True),
            Port("CQ", 1, "output", "1", "torque coefficient Q / (rho A (Omega R)^2 R), "
                 "shaft torque needed against the aerodynamic torque", scalar=True),
            Port("hub_force", 3, "output", "1", "force the rotor exerts on the hub (aero + "
                 "blade inertia), by rho A (Omega R)^2", "[xyz]"),
            Port("hub_moment", 3, "output", "1", "moment the rotor exerts on the hub about its "
                 "centre, by rho A (Omega R)^2 R", "[xyz]"),
            Port("beta", n, "output", "rad", "flap angle of each blade (up positive)", "[blade]"),
            Port("zeta", n, "output", "rad", "lag angle of each blade (positive against the "
                 "rotation)", "[blade]"),
            Port("theta", n, "output", "rad", "feathering of each blade at the swashplate "
                 "(twist excluded)", "[blade]"),
            Port("beta0", 1, "output", "rad", "multi-blade coning (mean flap)", scalar=True),
            Port("beta1c", 1, "output", "rad", "multi-blade (2/N) sum beta_k cos psi_k",
                 scalar=True),
            Port("beta1s", 1, "output", "rad", "multi-blade (2/N) sum beta_k sin psi_k",
                 scalar=True),
            Port("psi", 1, "output", "rad", "reference-blade azimuth psi = t, wrapped to "
                 "[0, 2 pi)", scalar=True),
        ]

    @classmethod
    def validate_config(cls, config) -> None:
        super().validate_config(config)
        validate_config(config, cls.kind)

    # -- construction ------------------------------------------------------------------------
    def __init__(self, config: RotorConfig):
        super().__init__(config)
        c = config
        self.blade = blade_properties(c)
        n, ns = c.n_blades, c.n_stations
        self.r_nodes, self.r_mid = station_nodes(c)
        self.ds = np.diff(self.r_nodes)
        par = np.zeros(kernels.N_PAR)
        par[kernels.PAR_E] = c.hinge_offset
        par[kernels.PAR_CHORD] = self.blade.chord
        par[kernels.PAR_I] = self.blade.inertia
        par[kernels.PAR_S] = self.blade.first_moment
        par[kernels.PAR_M] = self.blade.mass
        par[kernels.PAR_MU] = c.mu
        par[kernels.PAR_TWIST] = c.twist
        par[kernels.PAR_A] = c.lift_slope
        par[kernels.PAR_CD0] = c.cd0
        par[kernels.PAR_CD2] = c.cd2
        par[kernels.PAR_CDSEP] = c.cd_separated
        par[kernels.PAR_CLAG] = c.lag_damping * self.blade.inertia
        par[kernels.PAR_KLAG] = c.lag_stiffness * self.blade.inertia
        par[kernels.PAR_TAU] = c.uniform_inflow_lag
        par[kernels.PAR_AERO] = 1.0 if c.aerodynamics else 0.0
        par[kernels.PAR_LAG] = 1.0 if c.lag_dof else 0.0
        self._par = par
        self._ipar = np.array([n, ns, _LIFT_CODE[c.lift_model], _INFLOW_CODE[c.inflow_model]],
                              dtype=np.int64)
        self._y = np.zeros(4 * n + 3)
        self._t = 0.0
        self._initialized = False
        self._ctrl = np.zeros(3)
        self._vext = np.zeros((n, ns, 3))
        self._dydt = np.zeros_like(self._y)
        self._gam = np.zeros((n, ns))
        self._force = np.zeros((n, ns, 3))
        self._xcol = np.zeros((n, ns, 3))
        self._tot = np.zeros(10)
        self._inert = np.zeros(6)
        self._ypred = np.zeros_like(self._y)
        self._nodes = np.zeros((n, ns + 1, 3))
        self._dt_last = c.initial_step
        # views of the blocks in their [blade][station][xyz] layouts
        self._v_wake = self.inputs["v_wake"].reshape(n, ns, 3)
        self._v_vortex = self.inputs["v_vortex"].reshape(n, ns, 3)
        self._input_arrays = list(self.inputs.values())

    # -- helpers -----------------------------------------------------------------------------
    def _gather_inputs(self) -> None:
        self._ctrl[0] = self.inputs["theta0"][0]
        self._ctrl[1] = self.inputs["theta1c"][0]
        self._ctrl[2] = self.inputs["theta1s"][0]
        if self.config.inflow_model == "none":
            self._vext[...] = self._v_vortex
        else:
            np.add(self._v_wake, self._v_vortex, out=self._vext)

    def _nsub(self, dt: float) -> int:
        return max(1, int(math.ceil(dt / self.config.max_substep - 1e-9)))

    def _integrate(self, y: np.ndarray, t: float, dt: float, max_h: float | None = None) -> None:
        nsub = self._nsub(dt) if max_h is None else max(1, int(math.ceil(dt / max_h - 1e-9)))
        kernels.advance(t, y, dt / nsub, nsub, self._ctrl, self._par, self._ipar, self.r_mid,
                  self.ds, self._vext, self._gam, self._force, self._xcol, self._tot)

    def _predict(self, h: float) -> None:
        n2 = 2 * self.config.n_blades
        y, d = self._y, self._dydt
        self._ypred[:n2] = y[:n2] + h * (y[n2:2 * n2] + 0.5 * h * d[n2:2 * n2])

    def check_inputs_finite(self, t: float) -> None:
        # fast path: a sum is finite iff every term is (barring overflow, which falls back)
        for arr in self._input_arrays:
            if not math.isfinite(float(arr.sum())):
                super().check_inputs_finite(t)
                return

    def _init_quasi_static(self) -> None:
        """Start the blades at the quasi-static collective flap and lag angles (rates zero)
        and the internal inflow at the momentum value of the resulting thrust: a fixed point
        of the hinge-moment balance, iterated with the structural stiffness as the step
        (I + e S in flap, e S + K in lag), so the lag mode, which is lightly damped, does not
        start with its whole static deflection as a transient."""
        c = self.config
        n = c.n_blades
        mu = c.mu
        y = self._y
        y[:] = 0.0
        inertia, es = self.blade.inertia, c.hinge_offset * self.blade.first_moment
        k_lag = es + c.lag_stiffness * inertia
        internal = c.inflow_model in ("uniform", "dynamic")
        for _ in range(100):
            ct = self._ct_now()
            old = y.copy()
            acc_b = self._dydt[2 * n:3 * n]
            acc_z = self._dydt[3 * n:4 * n]
            # collective values (blade means): the cyclic response is left to the dynamics
            y[:n] += np.mean(acc_b) * inertia / (inertia + es)
            if c.lag_dof and k_lag > 0.0:
                y[n:2 * n] += np.mean(acc_z * np.cos(y[:n]) ** 2) * inertia / k_lag
            if internal:
                # under-relaxed: the aerodynamic feedback of the inflow on C_T is weak
                y[4 * n] = 0.5 * (y[4 * n] + kernels.momentum_inflow(max(ct, 1e-6), mu))
            if np.max(np.abs(y - old)) < 1e-12:
                break
        y[2 * n:4 * n] = 0.0

    def _ct_now(self) -> float:
        kernels.rhs(self._t, self._y, self._ctrl, self._par, self._ipar, self.r_mid, self.ds,
              self._vext, self._dydt, self._gam, self._force, self._xcol, self._tot)
        return self._tot[0] / math.pi

    def _fill_outputs(self, dt_next: float) -> None:
        c = self.config
        n = c.n_blades
        t = self._t
        y = self._y
        kernels.rhs(t, y, self._ctrl, self._par, self._ipar, self.r_mid, self.ds, self._vext,
              self._dydt, self._gam, self._force, self._xcol, self._tot)
        if not np.all(np.isfinite(self._dydt)):
            bad = int(np.flatnonzero(~np.isfinite(self._dydt))[0])
            raise ComponentError(f"{self.kind}.do_step at t={t:.6g}: state derivative "
                                 f"[{bad}] = {self._dydt[bad]!r} is not finite (blade state "
                                 f"{y[:4 * n].tolist()})")
        kernels.inertial_loads(t, y, self._dydt, self._par, self._ipar, self._inert)
        out = self.outputs
        tot = self._tot
        out["CT"][0] = tot[0] / math.pi
        out["CQ"][0] = -tot[1] / math.pi
        out["hub_force"][:] = (tot[4:7] - self._inert[0:3]) / math.pi
        out["hub_moment"][:] = (tot[7:10] - self._inert[3:6]) / math.pi
        out["ll_gamma"][:] = self._gam.ravel()
        beta = y[:n]
        psik = t + 2.0 * math.pi * np.arange(n) / n
        out["beta"][:] = beta
        out["zeta"][:] = y[n:2 * n]
        out["theta"][:] = self._ctrl[0] + self._ctrl[1] * np.cos(psik) \
            + self._ctrl[2] * np.sin(psik)
        out["beta0"][0] = beta.mean()
        out["beta1c"][0] = 2.0 / n * np.dot(beta, np.cos(psik))
        out["beta1s"][0] = 2.0 / n * np.dot(beta, np.sin(psik))
        out["psi"][0] = t % (2.0 * math.pi)
        kernels.blade_points(t, y, self._par, self._ipar, self.r_nodes, self._nodes)
        out["ll_x0"][:] = self._nodes.ravel()
        # prediction of the positions at t + dt_next with inputs held: second-order Taylor
        # step of the hinge angles with the accelerations just evaluated (which include the
        # held inputs); error ~ (d3 beta/dt3) dt^3 / 6, 1e-5 rad for a 0.1 rad flap at 72
        # steps per revolution
        self._predict(dt_next)
        kernels.blade_points(t + dt_next, self._ypred, self._par, self._ipar, self.r_nodes,
                       self._nodes)
        out["ll_x1"][:] = self._nodes.ravel()
        t_probe = t + dt_next
        if self.config.probe_timing == "midstep":
            # the velocity sampled here is held over [t + dt, t + 2 dt]: sample its middle
            t_probe += 0.5 * dt_next
            self._predict(1.5 * dt_next)
        kernels.blade_points(t_probe, self._ypred, self._par, self._ipar, self.r_mid, self._xcol)
        out["probe_x"][:] = self._xcol.ravel()

    @classmethod
    def timing_note(cls, config) -> str:
        """The timing of _fill_outputs in words (probe_x depends on probe_timing)."""
        ahead = "t + 1.5 dt" if config.probe_timing == "midstep" else "t + dt"
        why = ("the middle of the step that will use the velocities returned for them"
               if config.probe_timing == "midstep" else "the end of the coming step")
        return ("Timing (exact under a fixed-step Jacobi master): outputs read at communication "
                "point t describe t (loads and circulation with the inputs held over the step "
                "just taken); ll_x1 is the lifting-line nodes at t + dt and probe_x the "
                f"collocation points at {ahead} ({why}; probe_timing='{config.probe_timing}', "
                "the start value of this FMU, 'midstep' gives t + 1.5 dt and 'end' t + dt), "
                "predicted with the inputs held, where dt is the step just taken (before the "
                f"first step: the parameter initial_step, start value {config.initial_step!r}).")

    # -- lifecycle ---------------------------------------------------------------------------
    def initialize(self, t0: float = 0.0, dt_next: float | None = None) -> None:
        if not math.isfinite(t0):
            raise ComponentError(f"{self.kind}.initialize: t0={t0!r} is not finite")
        self.check_inputs_finite(t0)
        self._t = float(t0)
        self._gather_inputs()
        self._init_quasi_static()
        if dt_next is not None:
            self._dt_last = float(dt_next)
        self._fill_outputs(self._dt_last)
        self._initialized = True

    def do_step(self, t: float, dt: float) -> None:
        if not self._initialized:
            raise ComponentError(f"{self.kind}.do_step at t={t!r}: initialize() was not called")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ComponentError(f"{self.kind}.do_step at t={t!r}: dt={dt!r} must be positive "
                                 f"and finite")
        if abs(t - self._t) > 1e-9 * max(1.0, abs(t)):
            raise ComponentError(f"{self.kind}.do_step: t={t!r} does not match the component "
                                 f"time {self._t!r}")
        self.check_inputs_finite(t)
        self._gather_inputs()
        self._integrate(self._y, self._t, dt)
        self._t = t + dt
        self._dt_last = dt
        self._fill_outputs(dt)

    # -- state save / restore (FMU get/set state) --------------------------------------------
    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to resume bit for bit: time, blade and inflow states, last step,
        controls and external velocities held, and the outputs."""
        state = {"t": np.array([self._t]), "y": self._y.copy(),
                 "dt_last": np.array([self._dt_last]),
                 "initialized": np.array([1.0 if self._initialized else 0.0]),
                 "ctrl": self._ctrl.copy(), "vext": self._vext.copy()}
        for name, arr in self.outputs.items():
            state["out:" + name] = arr.copy()
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        y = np.asarray(state["y"], dtype=float)
        if y.shape != self._y.shape or not np.all(np.isfinite(y)):
            raise ComponentError(f"{self.kind}.set_state: state 'y' has shape {y.shape} "
                                 f"(expected {self._y.shape}) or non-finite values")
        self._t = float(np.asarray(state["t"]).ravel()[0])
        self._y[:] = y
        self._dt_last = float(np.asarray(state["dt_last"]).ravel()[0])
        self._initialized = bool(np.asarray(state["initialized"]).ravel()[0] > 0.5)
        self._ctrl[:] = state["ctrl"]
        self._vext[...] = state["vext"]
        for name, arr in self.outputs.items():
            key = "out:" + name
            if key in state:
                arr[:] = state[key]

    # -- conveniences for scripts and tests --------------------------------------------------
    @property
    def time(self) -> float:
        return self._t

    @property
    def inflow_state(self) -> np.ndarray:
        """Internal inflow states: [lambda_u, 0, 0] ('uniform'), [lambda_0, lambda_s, lambda_c]
        ('dynamic'), zeros otherwise (positive downwards)."""
        n = self.config.n_blades
        return self._y[4 * n:].copy()

    def set_blade_state(self, beta=None, zeta=None, dbeta=None, dzeta=None) -> None:
        """Overwrite blade states (per blade arrays or scalars) and refresh the outputs."""
        n = self.config.n_blades
        for i, v in enumerate((beta, zeta, dbeta, dzeta)):
            if v is not None:
                self._y[i * n:(i + 1) * n] = v
        self._gather_inputs()
        self._fill_outputs(self._dt_last)

    def refresh_outputs(self) -> None:
        """Recompute the outputs at the current time with the current inputs (e.g. after the
        master changed the controls without stepping)."""
        self._gather_inputs()
        self._fill_outputs(self._dt_last)
