"""Toy stand-ins for the components A (Rotor), W (Wake) and V (Vortex), for testing the
orchestrator's plumbing only.

They follow ``components/common/component.py`` and carry exactly the port names of
docs/architecture.md, with small sizes, so that graphs, masters, recording and the SSP export can
be exercised before (and independently of) the real physics libraries. Their physics is
deliberately crude and is NOT used for any physics claim:

- ToyRotor: rigid flapping blades (beta'' + beta = gamma * flap moment, centre-spring form),
  blade-element lift with a linear lift slope, at ``n_stations`` collocation points.
- ToyWake: one uniform-inflow state lambda with momentum-theory first-order dynamics
  (d lambda/dt = (CT / (2 sqrt(mu^2 + lambda^2)) - lambda) / tau), CT estimated from the bound
  circulation it receives; optionally shifted by the mean external lattice velocity.
- ToyVortex: the Eq. 21 swirl about a straight core along x; if free, the core drifts with
  the mean external lattice velocity.

All state updates are deterministic closed-form or fixed-substep integrations, so the in-process
and FMI masters must agree to round-off.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from components.common import Component, Port, param

TWO_PI = 2.0 * np.pi


#: seconds the toy rotor sleeps a step (env TOY_STEP_DELAY_S): gives the signal tests of the
#: command line a floor on a case's duration, so that a signal sent a second after the case
#: started lands in its middle however fast the machine is
STEP_DELAY = float(os.environ.get("TOY_STEP_DELAY_S", "0"))


@dataclass(frozen=True)
class ToyRotorConfig:
    n_blades: int = param(3, "1", "number of blades", structural=True)
    n_stations: int = param(4, "1", "collocation points per blade", structural=True)
    mu: float = param(0.1, "1", "advance ratio")
    lock_number: float = param(4.8, "1", "Lock number gamma")
    solidity: float = param(0.05, "1", "solidity sigma")
    lift_slope: float = param(5.73, "1/rad", "section lift slope")
    root_cut: float = param(0.2, "1", "root cut-out r/R")


class ToyRotor(Component):
    """Toy A: same ports as components.rotor.RotorComponent (architecture.md, A table)."""

    Config = ToyRotorConfig
    kind = "Rotor"

    @classmethod
    def ports(cls, c):
        p = c.n_blades * c.n_stations
        q = c.n_blades * (c.n_stations + 1)
        n = c.n_blades
        return [
            Port("theta0", 1, "input", "rad", "collective", scalar=True),
            Port("theta1c", 1, "input", "rad", "lateral cyclic", scalar=True),
            Port("theta1s", 1, "input", "rad", "longitudinal cyclic", scalar=True),
            Port("v_wake", 3 * p, "input", "OmegaR", "v(omega_W) at the probes"),
            Port("v_vortex", 3 * p, "input", "OmegaR", "v(omega_V) at the probes"),
            Port("probe_x", 3 * p, "output", "R", "collocation points at t + dt"),
            Port("ll_x0", 3 * q, "output", "R", "lifting-line nodes at t"),
            Port("ll_x1", 3 * q, "output", "R", "lifting-line nodes at t + dt"),
            Port("ll_gamma", p, "output", "OmegaR^2", "bound circulation at t"),
            Port("CT", 1, "output", "1", "thrust coefficient", scalar=True),
            Port("CQ", 1, "output", "1", "torque coefficient", scalar=True),
            Port("hub_force", 3, "output", "1", "hub force"),
            Port("hub_moment", 3, "output", "1", "hub moment"),
            Port("beta", n, "output", "rad", "flap per blade"),
            Port("zeta", n, "output", "rad", "lag per blade"),
            Port("theta", n, "output", "rad", "feather per blade"),
            Port("beta0", 1, "output", "rad", "coning", scalar=True),
            Port("beta1c", 1, "output", "rad", "longitudinal flap", scalar=True),
            Port("beta1s", 1, "output", "rad", "lateral flap", scalar=True),
            Port("psi", 1, "output", "rad", "reference azimuth", scalar=True),
        ]

    def __init__(self, config):
        super().__init__(config)
        c = config
        edges = np.linspace(c.root_cut, 1.0, c.n_stations + 1)
        self.r_edge = edges
        self.r = 0.5 * (edges[1:] + edges[:-1])
        self.dr = np.diff(edges)
        self.chord = c.solidity * np.pi / c.n_blades

    def _azimuths(self, t):
        return t + TWO_PI * np.arange(self.config.n_blades) / self.config.n_blades

    def _points(self, psi_k, beta, radii):
        x = -np.cos(psi_k)[:, None] * radii[None, :]
        y = -np.sin(psi_k)[:, None] * radii[None, :]
        z = np.sin(beta)[:, None] * radii[None, :]
        return np.stack([x, y, z], axis=-1)

    def _loads(self, t, beta, dbeta):
        c = self.config
        psi_k = self._azimuths(t)
        theta = (self.inputs["theta0"][0] + self.inputs["theta1c"][0] * np.cos(psi_k)
                 + self.inputs["theta1s"][0] * np.sin(psi_k))
        vz = (self.inputs["v_wake"] + self.inputs["v_vortex"]).reshape(
            c.n_blades, c.n_stations, 3)[:, :, 2]
        ut = self.r[None, :] + c.mu * np.sin(psi_k)[:, None]
        up = -vz + self.r[None, :] * dbeta[:, None] + c.mu * beta[:, None] * np.cos(psi_k)[:, None]
        # bound circulation from Kutta-Joukowski with a linear lift slope
        gamma = 0.5 * c.lift_slope * self.chord * (ut * theta[:, None] - up)
        lift = gamma * ut
        return theta, gamma, lift

    def _publish(self, t, dt):
        c = self.config
        theta, gamma, lift = self._loads(t, self.b, self.db)
        psi_k = self._azimuths(t)
        self.outputs["probe_x"][:] = self._points(psi_k + dt, self.b, self.r).ravel()
        self.outputs["ll_x0"][:] = self._points(psi_k, self.b, self.r_edge).ravel()
        self.outputs["ll_x1"][:] = self._points(psi_k + dt, self.b, self.r_edge).ravel()
        self.outputs["ll_gamma"][:] = gamma.ravel()
        ct = float(np.sum(lift * self.dr[None, :])) / np.pi
        self.outputs["CT"][0] = ct
        self.outputs["CQ"][0] = 0.01 * ct
        self.outputs["hub_force"][:] = (0.0, 0.0, ct)
        self.outputs["hub_moment"][:] = 0.0
        self.outputs["beta"][:] = self.b
        self.outputs["zeta"][:] = 0.0
        self.outputs["theta"][:] = theta
        n = c.n_blades
        self.outputs["beta0"][0] = np.mean(self.b)
        self.outputs["beta1c"][0] = 2.0 / n * np.sum(self.b * np.cos(psi_k))
        self.outputs["beta1s"][0] = 2.0 / n * np.sum(self.b * np.sin(psi_k))
        self.outputs["psi"][0] = np.mod(t, TWO_PI)

    def initialize(self, t0=0.0):
        n = self.config.n_blades
        self.b = np.zeros(n)
        self.db = np.zeros(n)
        self._dt_guess = TWO_PI / 64
        self._publish(t0, self._dt_guess)

    def do_step(self, t, dt):
        if STEP_DELAY:
            time.sleep(STEP_DELAY)
        self.check_inputs_finite(t)
        c = self.config
        nsub = 4
        h = dt / nsub
        for s in range(nsub):
            ts = t + s * h
            _, _, lift = self._loads(ts, self.b, self.db)
            moment = np.sum(lift * self.r[None, :] * self.dr[None, :], axis=1)
            acc = -self.b + c.lock_number / (c.lift_slope * self.chord) * moment
            self.db = self.db + h * acc
            self.b = self.b + h * self.db
        self._dt_guess = dt
        self._publish(t + dt, dt)


@dataclass(frozen=True)
class ToyWakeConfig:
    n_blades: int = param(3, "1", "number of blades", structural=True)
    n_stations: int = param(4, "1", "collocation points per blade", structural=True)
    lattice_nx: int = param(3, "1", "exchange lattice nodes along x", structural=True)
    lattice_ny: int = param(3, "1", "exchange lattice nodes along y", structural=True)
    lattice_nz: int = param(3, "1", "exchange lattice nodes along z", structural=True)
    mu: float = param(0.1, "1", "advance ratio")
    tau: float = param(3.0, "1/Omega", "inflow time constant")
    # a notional grid, so that run files and sweeps can refine it (the `box` key, variants):
    # the toy has no field; its inflow is scaled by 1 + grid_error grid_h^2, a manufactured
    # discretisation error of order 2 (off by default; the box does not enter at all)
    grid_error: float = param(0.0, "1/R^2", "coefficient of the manufactured h^2 error")
    grid_x0: float = param(-1.5, "R", "notional grid low corner, x")
    grid_y0: float = param(-1.5, "R", "notional grid low corner, y")
    grid_z0: float = param(-1.5, "R", "notional grid low corner, z")
    grid_h: float = param(0.5, "R", "notional grid cell size")
    grid_nx: int = param(6, "1", "notional grid cells along x")
    grid_ny: int = param(6, "1", "notional grid cells along y")
    grid_nz: int = param(6, "1", "notional grid cells along z")


class ToyWake(Component):
    """Toy W: same ports as components.wake.WakeComponent."""

    Config = ToyWakeConfig
    kind = "Wake"

    @classmethod
    def ports(cls, c):
        p = c.n_blades * c.n_stations
        q = c.n_blades * (c.n_stations + 1)
        nl = c.lattice_nx * c.lattice_ny * c.lattice_nz
        return [
            Port("ll_x0", 3 * q, "input", "R", "lifting-line nodes at t"),
            Port("ll_x1", 3 * q, "input", "R", "lifting-line nodes at t + dt"),
            Port("ll_gamma", p, "input", "OmegaR^2", "bound circulation"),
            Port("probe_x", 3 * p, "input", "R", "probe positions at t + dt"),
            Port("v_ext", 3 * nl, "input", "OmegaR", "external velocity on the lattice"),
            Port("v_probe", 3 * p, "output", "OmegaR", "v(omega_W) at probe_x"),
            Port("v_lattice", 3 * nl, "output", "OmegaR", "v(omega_W) on the lattice"),
        ]

    @classmethod
    def validate_config(cls, c):
        super().validate_config(c)
        if not c.tau > 0:
            raise ValueError(f"{cls.kind}: tau={c.tau!r} must be positive")

    def initialize(self, t0=0.0):
        self.lam = 0.0
        self._publish()

    def _publish(self):
        c = self.config
        p = self.inputs["probe_x"].reshape(-1, 3)
        # Glauert-like fore-aft skew so that the velocity depends on the probe positions
        kx = 1.2 * c.mu / max(c.mu + abs(self.lam), 1e-12)
        v = np.zeros_like(p)
        v[:, 2] = -self.lam * (1.0 + kx * p[:, 0]) * (1.0 + c.grid_error * c.grid_h ** 2)
        self.outputs["v_probe"][:] = v.ravel()
        lat = self.outputs["v_lattice"].reshape(-1, 3)
        lat[:, 2] = -self.lam

    def do_step(self, t, dt):
        self.check_inputs_finite(t)
        c = self.config
        x0 = self.inputs["ll_x0"].reshape(c.n_blades, c.n_stations + 1, 3)
        r_edge = np.hypot(x0[..., 0], x0[..., 1])
        r = 0.5 * (r_edge[:, 1:] + r_edge[:, :-1])
        dr = np.diff(r_edge, axis=1)
        g = self.inputs["ll_gamma"].reshape(c.n_blades, c.n_stations)
        ct = float(np.sum(g * r * dr)) / np.pi
        # v_ext shifts the inflow (zero unless V -> W is connected, as for the real W)
        ext = float(np.mean(self.inputs["v_ext"].reshape(-1, 3)[:, 2]))
        nsub = 4
        h = dt / nsub
        for _ in range(nsub):
            target = ct / (2.0 * np.sqrt(c.mu ** 2 + self.lam ** 2 + 1e-6)) - 0.3 * ext
            self.lam += h * (target - self.lam) / c.tau
        self._publish()


@dataclass(frozen=True)
class ToyVortexConfig:
    n_blades: int = param(3, "1", "number of blades", structural=True)
    n_stations: int = param(4, "1", "collocation points per blade", structural=True)
    lattice_nx: int = param(3, "1", "exchange lattice nodes along x", structural=True)
    lattice_ny: int = param(3, "1", "exchange lattice nodes along y", structural=True)
    lattice_nz: int = param(3, "1", "exchange lattice nodes along z", structural=True)
    n_core_stations: int = param(2, "1", "core stations K", structural=True)
    rc: float = param(0.4484, "R", "core radius (Eq. 21)")
    vc: float = param(0.0857, "OmegaR", "core velocity (Eq. 21)")
    sense: str = param("positive", "1", "vortex sense", choices=("positive", "negative"))
    free: bool = param(False, "1", "True: the core drifts with v_ext; False: Eq. 21 for all "
                       "time")


class ToyVortex(Component):
    """Toy V: same ports as components.vortex.VortexComponent."""

    Config = ToyVortexConfig
    kind = "Vortex"

    @classmethod
    def ports(cls, c):
        p = c.n_blades * c.n_stations
        nl = c.lattice_nx * c.lattice_ny * c.lattice_nz
        k = c.n_core_stations
        return [
            Port("probe_x", 3 * p, "input", "R", "probe positions at t + dt"),
            Port("v_ext", 3 * nl, "input", "OmegaR", "external velocity on the lattice"),
            Port("v_probe", 3 * p, "output", "OmegaR", "v(omega_V) at probe_x"),
            Port("v_lattice", 3 * nl, "output", "OmegaR", "v(omega_V) on the lattice"),
            Port("core_x", k, "output", "R", "core centre x"),
            Port("core_y", k, "output", "R", "core centre y"),
            Port("core_z", k, "output", "R", "core centre z"),
        ]

    def _velocity(self, pts):
        c = self.config
        dy = pts[:, 1] - self.cy
        dz = pts[:, 2] - self.cz
        r = np.hypot(dy, dz)
        s = r / c.rc
        vt = np.where(s <= 0.60653, 1.359 * s, (1.0 + np.log(np.maximum(s, 1e-300)))
                      / np.maximum(s, 1e-300)) * c.vc
        # positive sense: vorticity along -x, upflow (+z) at dy < 0
        f = (1.0 if c.sense == "positive" else -1.0) * vt / np.maximum(r, 1e-12)
        v = np.zeros_like(pts)
        v[:, 1] = f * dz
        v[:, 2] = -f * dy
        return v

    def _lattice_nodes(self):
        c = self.config
        ax = [np.linspace(-1.0, 1.0, n) for n in (c.lattice_nx, c.lattice_ny, c.lattice_nz)]
        m = np.meshgrid(*ax, indexing="ij")
        return np.stack([a.ravel() for a in m], axis=1)

    def _publish(self):
        self.outputs["v_probe"][:] = self._velocity(self.inputs["probe_x"].reshape(-1, 3)).ravel()
        self.outputs["v_lattice"][:] = self._velocity(self._lattice_nodes()).ravel()
        # stations evenly spaced over x in [-1, 1], ends excluded, as V spaces them over its grid
        k = self.config.n_core_stations
        self.outputs["core_x"][:] = -1.0 + 2.0 * (np.arange(k) + 1.0) / (k + 1.0)
        self.outputs["core_y"][:] = self.cy
        self.outputs["core_z"][:] = self.cz

    def initialize(self, t0=0.0):
        self.cy = 0.0
        self.cz = 0.0
        self._publish()

    def do_step(self, t, dt):
        self.check_inputs_finite(t)
        if self.config.free:
            v = self.inputs["v_ext"].reshape(-1, 3)
            self.cy += dt * float(np.mean(v[:, 1]))
            self.cz += dt * float(np.mean(v[:, 2]))
        self._publish()


def _get_state(self):
    skip = {"config", "inputs", "outputs"}
    st = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()
          if k not in skip}
    st["outputs"] = {k: v.copy() for k, v in self.outputs.items()}
    return st


def _set_state(self, st):
    for k, v in st.items():
        if k == "outputs":
            for name, arr in v.items():
                self.outputs[name][:] = arr
        else:
            setattr(self, k, v.copy() if isinstance(v, np.ndarray) else v)


for _cls in (ToyRotor, ToyWake, ToyVortex):
    _cls.get_state = _get_state
    _cls.set_state = _set_state

TOY_KINDS = {"Rotor": ToyRotor, "Wake": ToyWake, "Vortex": ToyVortex}

# -- the component set of run files with components = "support.toys" (orchestrator/runfile.py)
COMPONENTS = TOY_KINDS


def fmu_for(kind: str, structural: dict, fmu_dir):
    """The toy FMU of ``kind``, built once into fmu_dir/toy with the default structure."""
    import dataclasses
    from pathlib import Path

    from support.toy_fmus import build_toy_fmus

    default = {f.name: f.default for f in dataclasses.fields(TOY_KINDS[kind].Config)
               if f.metadata.get("structural")}
    if structural != default:
        raise ValueError(f"toy {kind}: structural fields {structural} differ from the toy FMU "
                         f"build {default}")
    return build_toy_fmus(Path(fmu_dir) / "toy", (kind,))[kind]
