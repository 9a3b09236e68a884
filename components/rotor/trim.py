"""Trim of the rotor A: collective and cyclic for a target C_T with zero cyclic flapping, or
the collective alone for the target C_T with the cyclic held (``cyclic="fixed"``: Harris's
experiment of the paper's Fig. 2, the flapping then left free).

Newton iteration on revolution-averaged quantities of the rotor itself (no separate model):
unknowns (theta0, theta1c, theta1s), residuals (C_T / C_T* - 1, beta1c, beta1s), with beta1c,
beta1s the multi-blade first harmonics in the shaft frame. Each evaluation runs the rotor, from
its current state, until the revolution averages stop changing; the Jacobian is estimated by
forward differences from the rotor (perturbing each control from the settled state and
restoring the state afterwards) and updated by Broyden's rule between re-estimates. With the
cyclic held the same iteration runs on theta0 -> C_T alone (a 1 x 1 system).

Any inflow source works: the rotor's own models ('uniform', 'dynamic'), whatever the caller has
put in its v_wake input, or a FROZEN external inflow replayed periodically in azimuth
(``PeriodicInflow``), e.g. the velocity a wake component induced at the probes over the last
revolution of a coupled run. Because psi = t, a table over one revolution of t replays the
inflow at the same azimuth of every blade station.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from components.common import ComponentError
from components.common.trim import TrimResult
from components.rotor.component import RotorComponent
from components.rotor.config import RotorConfig, blade_properties
from components.rotor.kernels import momentum_inflow

TWO_PI = 2.0 * math.pi
#: order of the revolution-averaged quantities returned by run_revolutions
AVERAGED = ("CT", "CQ", "beta0", "beta1c", "beta1s")
#: what the trim does with the cyclic: "trim" it to zero cyclic flapping, or hold it "fixed"
CYCLIC_MODES = ("trim", "fixed")


class PeriodicInflow:
    """A velocity block replayed periodically in time (period one revolution by default).

    times: shape (M,), sample times (any origin; taken modulo ``period``). samples: shape
    (M, 3P), the v_wake block at those times. Calling it at time t returns the block linearly
    interpolated, periodically, at t mod period; with samples taken at the trim's own step
    times the replay is exact.
    """

    def __init__(self, times, samples, period: float = TWO_PI):
        times = np.asarray(times, dtype=float).ravel()
        samples = np.asarray(samples, dtype=float)
        if samples.ndim != 2 or samples.shape[0] != times.size or times.size < 1:
            raise ValueError(f"PeriodicInflow: samples must have shape (len(times), 3P), got "
                             f"{samples.shape} for {times.size} times")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"PeriodicInflow: period={period!r} must be positive and finite")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(samples))):
            raise ValueError("PeriodicInflow: times and samples must be finite")
        phase = np.mod(times, period)
        order = np.argsort(phase, kind="stable")
        self.period = float(period)
        self.phase = phase[order]
        self.samples = samples[order]
        if np.any(np.diff(self.phase) <= 0.0):
            raise ValueError("PeriodicInflow: two samples fall on the same phase")
        self._out = np.empty(samples.shape[1])

    @property
    def size(self) -> int:
        return self.samples.shape[1]

    def __call__(self, t: float) -> np.ndarray:
        p = math.fmod(t, self.period)
        if p < 0.0:
            p += self.period
        ph = self.phase
        m = ph.size
        if m == 1:
            self._out[:] = self.samples[0]
            return self._out
        i = int(np.searchsorted(ph, p, side="right")) - 1   # -1 .. m-1
        j = (i + 1) % m
        t_lo = ph[i] if i >= 0 else ph[-1] - self.period
        t_hi = ph[j] if j > i else ph[0] + self.period
        w = (p - t_lo) / (t_hi - t_lo)
        if abs(w) < 1e-12:
            self._out[:] = self.samples[i]
        else:
            np.add((1.0 - w) * self.samples[i], w * self.samples[j], out=self._out)
        return self._out


def run_revolutions(comp: RotorComponent, n_revs: int, steps_per_rev: int, *,
                    external_inflow: Callable[[float], np.ndarray] | None = None,
                    vortex_field: Callable[[np.ndarray], np.ndarray] | None = None,
                    record: bool = False):
    """Step an initialised rotor through n_revs revolutions of steps_per_rev equal steps, like a
    Jacobi master would: before each step v_wake is set from ``external_inflow(t)`` (if given)
    and v_vortex from ``vortex_field(points)`` at the probe positions published for this time
    (frozen field; ``points`` has shape (P, 3)) with the Jacobi-master timing: the velocity used
    over [t_n, t_n+1] is evaluated at the probe positions published at t_n-1.

    Returns the revolution averages (dict over AVERAGED) of the last revolution, and with
    record=True also a dict of per-step output histories.
    """
    dt = TWO_PI / steps_per_rev
    out = comp.outputs
    acc = np.zeros((n_revs, len(AVERAGED)))
    hist = {name: [] for name in ("t", *AVERAGED)} if record else None
    held = None
    if vortex_field is not None:
        # the first step samples the points where they are now
        nodes = out["ll_x0"].reshape(comp.config.n_blades, comp.config.n_stations + 1, 3)
        held = (0.5 * (nodes[:, 1:] + nodes[:, :-1])).reshape(-1, 3)
    for rev in range(n_revs):
        for _ in range(steps_per_rev):
            t = comp.time
            if external_inflow is not None:
                comp.inputs["v_wake"][:] = external_inflow(t)
            if vortex_field is not None:
                # Jacobi timing: the provider evaluated the probes published one step ago
                comp.inputs["v_vortex"][:] = np.asarray(vortex_field(held)).ravel()
                held = out["probe_x"].reshape(-1, 3).copy()
            comp.do_step(t, dt)
            for i, name in enumerate(AVERAGED):
                acc[rev, i] += out[name][0]
            if record:
                hist["t"].append(comp.time)
                for name in AVERAGED:
                    hist[name].append(out[name][0])
    acc /= steps_per_rev
    result = {name: float(acc[-1, i]) for i, name in enumerate(AVERAGED)}
    result["per_revolution"] = acc
    if record:
        return result, {k: np.asarray(v) for k, v in hist.items()}
    return result


class ComponentPlant:
    """The in-process rotor as ``trim_plant`` sees it: controls in, the averages of one
    revolution out (``run_revolutions``), its state saved and restored (get/set_state)."""

    def __init__(self, comp: RotorComponent, steps_per_rev: int, external_inflow=None,
                 vortex_field=None):
        self.comp = comp
        self.steps_per_rev = steps_per_rev
        self.external_inflow = external_inflow
        self.vortex_field = vortex_field

    def set_controls(self, v) -> None:
        inp = self.comp.inputs
        inp["theta0"][0], inp["theta1c"][0], inp["theta1s"][0] = v

    def revolution(self) -> dict:
        return run_revolutions(self.comp, 1, self.steps_per_rev,
                               external_inflow=self.external_inflow,
                               vortex_field=self.vortex_field)

    def get_state(self):
        return self.comp.get_state()

    def set_state(self, state) -> None:
        self.comp.set_state(state)


def settle_average(plant, *, tol_ct: float = 2e-5, tol_beta: float = math.radians(0.002),
                   min_revs: int = 2, max_revs: int = 60) -> dict:
    """Run a plant (``ComponentPlant`` or any object with ``revolution()``) until successive
    revolution averages agree (|d CT| < tol_ct, |d beta| < tol_beta) and return the last one,
    with 'revs' and 'settled'."""
    prev = None
    for rev in range(1, max_revs + 1):
        cur = plant.revolution()
        if prev is not None and rev >= min_revs:
            if (abs(cur["CT"] - prev["CT"]) < tol_ct
                    and all(abs(cur[b] - prev[b]) < tol_beta
                            for b in ("beta0", "beta1c", "beta1s"))):
                cur.update(revs=rev, settled=True)
                return cur
        prev = cur
    cur.update(revs=max_revs, settled=False)
    return cur


def revolution_average(comp: RotorComponent, steps_per_rev: int = 72, *,
                       external_inflow=None, vortex_field=None, tol_ct: float = 2e-5,
                       tol_beta: float = math.radians(0.002), min_revs: int = 2,
                       max_revs: int = 60) -> dict:
    """``settle_average`` of the in-process rotor."""
    return settle_average(ComponentPlant(comp, steps_per_rev, external_inflow, vortex_field),
                          tol_ct=tol_ct, tol_beta=tol_beta, min_revs=min_revs,
                          max_revs=max_revs)


def initial_controls(config, target_ct: float, cyclic: bool = True) -> np.ndarray:
    """Classical estimate (e = 0, no root cut-out, uniform momentum inflow, derivation in
    docs/rotor.md): C_T = sigma a / 2 [theta0 (1 + 3/2 mu^2) / 3 - lambda / 2],
    beta1c = 0 -> theta1s = -(8/3 mu theta0 - 2 mu lambda) / (1 + 3/2 mu^2),
    beta1s = 0 -> theta1c = (4/3) mu beta0 / (1 + mu^2 / 2). config: a RotorConfig, or with
    cyclic=False (the collective alone, zero cyclic) any rotor configuration with mu, solidity
    and lift_slope (the orchestrator's first guess for any rotor)."""
    mu = config.mu
    a = config.lift_slope
    sigma = config.solidity
    lam = momentum_inflow(target_ct, mu)
    th0 = 3.0 * (2.0 * target_ct / (sigma * a) + 0.5 * lam) / (1.0 + 1.5 * mu * mu)
    if not cyclic:
        return np.array([th0, 0.0, 0.0])
    th1s = -(8.0 / 3.0 * mu * th0 - 2.0 * mu * lam) / (1.0 + 1.5 * mu * mu)
    gamma = config.lock_number / blade_properties(config).flap_frequency ** 2
    beta0 = gamma * (th0 / 8.0 * (1.0 + mu * mu) + mu * th1s / 6.0 - lam / 6.0)
    th1c = 4.0 / 3.0 * mu * beta0 / (1.0 + 0.5 * mu * mu)
    return np.array([th0, th1c, th1s])


def trim(rotor: RotorConfig | RotorComponent, target_CT: float = 0.00449, *,  # noqa: N803
         external_inflow: Callable[[float], np.ndarray] | None = None,
         steps_per_rev: int = 72, tol_ct: float = 0.001, tol_beta: float = math.radians(0.01),
         max_iter: int = 20, fd_step: float = math.radians(0.25),
         max_control_step: float = math.radians(4.0), initial=None,
         max_settle_revs: int = 60, cyclic: str = "trim") -> TrimResult:
    """Trim the rotor to C_T = target_CT with beta1c = beta1s = 0 (shaft frame), or with
    cyclic="fixed" to C_T = target_CT alone, the cyclic held at ``initial``'s (zero by default)
    and beta1c, beta1s whatever the rotor settles to.

    rotor: a RotorConfig (a fresh component is built and initialised) or a RotorComponent
    (trimmed in place: on return its control inputs hold the trim and its state is the settled
    trimmed state). external_inflow: optional callable t -> v_wake block, e.g. a
    PeriodicInflow, applied before every step; without it the v_wake input is left as set.
    Converged when |C_T / C_T* - 1| < tol_ct and |beta1c|, |beta1s| < tol_beta (radians); the
    defaults are half the project's acceptance (0.2 %, 0.02 deg), leaving margin for it.
    initial: starting controls (theta0, theta1c, theta1s); default the classical estimate
    (with cyclic="fixed": its collective and zero cyclic).
    """
    if not (math.isfinite(target_CT) and target_CT > 0.0):
        raise ValueError(f"Rotor.trim: target_CT={target_CT!r} must be positive and finite")
    if steps_per_rev < 8:
        raise ValueError(f"Rotor.trim: steps_per_rev={steps_per_rev!r} must be >= 8")
    dt = TWO_PI / steps_per_rev
    if isinstance(rotor, RotorComponent):
        comp = rotor
    elif isinstance(rotor, RotorConfig):
        comp = RotorComponent(rotor)
    else:
        raise ValueError(f"Rotor.trim: rotor must be a RotorConfig or RotorComponent, got "
                         f"{type(rotor).__name__}")
    if external_inflow is not None and getattr(external_inflow, "size", None) not in (
            None, comp.inputs["v_wake"].size):
        raise ValueError(f"Rotor.trim: external_inflow gives blocks of {external_inflow.size} "
                         f"values, v_wake has {comp.inputs['v_wake'].size}")
    if cyclic not in CYCLIC_MODES:
        raise ValueError(f"Rotor.trim: cyclic={cyclic!r} is not one of {list(CYCLIC_MODES)}")
    x = np.asarray(initial if initial is not None
                   else initial_controls(comp.config, target_CT, cyclic=cyclic == "trim"),
                   dtype=float).copy()
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise ValueError(f"Rotor.trim: initial controls {x!r} must be three finite numbers")

    plant = ComponentPlant(comp, steps_per_rev, external_inflow)
    plant.set_controls(x)
    if not getattr(comp, "_initialized", False):
        if external_inflow is not None:
            comp.inputs["v_wake"][:] = external_inflow(0.0)
        comp.initialize(0.0, dt)
    x, avg, it, ok, history = trim_plant(plant, target_CT, x, tol_ct=tol_ct, tol_beta=tol_beta,
                                         max_iter=max_iter, fd_step=fd_step,
                                         max_control_step=max_control_step,
                                         max_settle_revs=max_settle_revs, cyclic=cyclic)
    return TrimResult(controls=(float(x[0]), float(x[1]), float(x[2])), CT=avg["CT"],
                      CQ=avg["CQ"], beta0=avg["beta0"], beta1c=avg["beta1c"],
                      beta1s=avg["beta1s"], iterations=it, converged=ok,
                      inflow=comp.inflow_state, history=history, component=comp)


def trim_plant(plant, target_CT: float, initial, *, tol_ct: float = 0.001,  # noqa: N803
               tol_beta: float = math.radians(0.01), max_iter: int = 20,
               fd_step: float = math.radians(0.25), max_control_step: float = math.radians(4.0),
               max_settle_revs: int = 60, cyclic: str = "trim"):
    """The trim iteration of the module docstring on any rotor seen through a plant: an object
    with ``set_controls(v)``, ``revolution()`` (the averages of AVERAGED over one more
    revolution) and ``get_state()`` / ``set_state(s)`` (``get_state`` may return None when the
    rotor cannot save its state: the Jacobian's perturbed runs then continue from each other,
    which the settling to ``settle_average``'s tolerance makes harmless). The plant is
    initialised and holds ``initial``. cyclic="fixed": only theta0 moves, to meet C_T alone,
    the cyclic stays at ``initial``'s. Returns (controls, averages, iterations, converged,
    history); on return the plant holds the trimmed controls."""
    if cyclic not in CYCLIC_MODES:
        raise ValueError(f"Rotor.trim: cyclic={cyclic!r} is not one of {list(CYCLIC_MODES)}")
    # the unknowns and residuals that take part: all three, or theta0 -> C_T alone
    act = [0, 1, 2] if cyclic == "trim" else [0]
    x = np.asarray(initial, dtype=float).copy()
    settle = {"tol_ct": 0.05 * tol_ct * target_CT, "tol_beta": 0.05 * tol_beta,
              "max_revs": max_settle_revs}

    def evaluate(v):
        plant.set_controls(v)
        avg = settle_average(plant, **settle)
        res = np.array([avg["CT"] / target_CT - 1.0, avg["beta1c"], avg["beta1s"]])[act]
        return res, avg

    def converged(res):
        return bool(np.all(np.abs(res) < scale))

    scale = _scale(tol_ct, tol_beta)[act]

    def jacobian(v, res0):
        base = plant.get_state()
        jac = np.empty((len(act), len(act)))
        for j, i in enumerate(act):
            vp = v.copy()
            vp[i] += fd_step
            res_i, _ = evaluate(vp)
            jac[:, j] = (res_i - res0) / fd_step
            if base is not None:
                plant.set_state(base)
        plant.set_controls(v)
        return jac

    history = []
    res, avg = evaluate(x)
    history.append({"controls": x.copy(), "residual": res.copy(), "revs": avg["revs"]})
    jac = None
    it = 0
    while not converged(res) and it < max_iter:
        it += 1
        if jac is None:
            jac = jacobian(x, res)
        try:
            dx = -np.linalg.solve(jac, res)
        except np.linalg.LinAlgError as exc:
            raise ComponentError(f"Rotor.trim: singular Jacobian {jac.tolist()} at controls "
                                 f"{x.tolist()}") from exc
        big = np.max(np.abs(dx))
        if big > max_control_step:
            dx *= max_control_step / big
        x_new = x.copy()
        x_new[act] += dx
        res_new, avg = evaluate(x_new)
        history.append({"controls": x_new.copy(), "residual": res_new.copy(),
                        "revs": avg["revs"]})
        if np.linalg.norm(res_new / scale) > 0.7 * np.linalg.norm(res / scale):
            jac = None   # poor progress: re-estimate the Jacobian at the new point
        else:
            df = res_new - res
            jac = jac + np.outer(df - jac @ dx, dx) / float(dx @ dx)
        x, res = x_new, res_new
        if not np.all(np.isfinite(x)):
            raise ComponentError(f"Rotor.trim: controls became non-finite {x.tolist()}")
    plant.set_controls(x)
    return x, avg, it, bool(converged(res)), history




def _scale(tol_ct: float, tol_beta: float) -> np.ndarray:
    return np.array([tol_ct, tol_beta, tol_beta])
