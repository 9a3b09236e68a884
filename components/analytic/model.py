"""The analytic level-3 model of Whitehouse & Brown: disc moments (Eq. 12), the closed-form
perturbations (Eqs. 8-11), and a direct solution of the blade-element equations (Eqs. 1-5).

Conventions (DESIGN.md section 1, docs/analytic.md):

- Non-dimensional: lengths by R, velocities by Omega R. Angles in radians.
- Hub frame x forward, y to port, z up; the rotor turns counter-clockwise seen from above; the
  azimuth psi is measured from the downstream direction (-x) in the direction of rotation, so the
  blade at azimuth psi lies along (x, y) = (-r cos psi, -r sin psi); psi = pi/2 is the advancing
  side (y < 0).
- ``v_vortex`` in Eqs. 3, 6 and 12 is the vortex-induced velocity normal to the disc counted
  **positive downward** (through the disc from above), like the inflow lambda and u_P of
  linearised blade-element theory (Eq. 1: alpha = theta - u_P/u_T). So v_vortex = -v_z. This is
  the only reading under which a positive vortex (upflow on the advancing side) raises the thrust
  through Eq. 8 as the paper states; with v_vortex = +v_z every sign of Eqs. 8-11 would flip.
- Blade pitch theta(psi) = theta0 + theta1c cos psi + theta1s sin psi and flap
  beta(psi) = beta0 + beta1c cos psi + beta1s sin psi + ... (Eq. 7), with the same psi.
- Lift-curve slope a: the small-angle slope of Eq. 20, 2 (1 + 2 * 0.9325) = 5.730 per radian.

Eqs. 8-11 are the first-harmonic truncation of Eqs. 1-5 for the symmetric (aligned, through the
hub) encounter: they keep beta0, beta1c, beta1s and drop the coupling of the 2nd and higher flap
harmonics, which the mu sin psi and mu cos psi terms of Eqs. 2-3 feed back into the mean and first
harmonic at order mu. They also assume M^1_{0,0} = M^2_{0,0} = M^2_{0,1} = M^1_{1,1} = 0 (true for
the symmetric encounter only). ``blade_element_perturbations`` solves Eqs. 1-5 with as many
harmonics as asked; with ``harmonics=1`` it must, and does, reproduce Eqs. 8-11.
"""

from __future__ import annotations

import math

import numpy as np

from components.rotor.config import EQ20_A, EQ20_B, EQ20_C
from components.rotor.kernels import momentum_inflow
from components.vortex.profiles import VortexProfile, _axis, _check_sense, vortex_velocity

#: paper values (DESIGN.md section 2)
PAPER_RC = 0.4484
PAPER_VC = 0.0857
PAPER_SIGMA = 0.05
PAPER_LOCK = 4.8
PAPER_CT_STAR = 0.00449
PAPER_N_BLADES = 3



def eq20_lift_coefficient(alpha) -> np.ndarray:
    """Section lift coefficient of Eq. 20 (NACA 0012 correlation), alpha in radians."""
    alpha = np.asarray(alpha, dtype=float)
    return ((1.0 + EQ20_A * (1.0 + np.cos(alpha))
             * np.exp(-EQ20_B * np.abs(np.tan(alpha / 2.0)) ** EQ20_C)) * np.sin(2.0 * alpha))


def eq20_lift_slope() -> float:
    """dC_L/dalpha of Eq. 20 at alpha = 0: the bracket tends to 1 + 2 A (cos 0 = 1, and the
    exponential tends to 1 faster than any power), and sin 2 alpha to 2 alpha."""
    return 2.0 * (1.0 + EQ20_A * (1.0 + math.cos(0.0)) * math.exp(-EQ20_B * 0.0))


# ---------------------------------------------------------------------------------------------
# quadrature over the disc
# ---------------------------------------------------------------------------------------------

def _disc_dir(psi):
    psi = np.asarray(psi, dtype=float)
    return np.stack([-np.cos(psi), -np.sin(psi), np.zeros_like(psi)], axis=-1)


class _DiscVortex:
    """The normal (downward) vortex velocity over the unit disc, with the geometry needed to
    split quadratures where the profile has kinks.

    Along the blade ray p(r) = r e(psi), the perpendicular offset from the axis is A + r B with
    A = -(p0 - (p0.a) a) and B = e - (e.a) a, so |r_perp|^2 is a quadratic in r and the radii
    where it crosses a kink radius are roots of that quadratic.
    """

    def __init__(self, profile: VortexProfile, sense, axis_point, axis_direction,
                 radial_nodes: int = 24):
        if not isinstance(profile, VortexProfile):
            raise ValueError(f"analytic: profile must be a VortexProfile, got {profile!r}")
        self.profile = profile
        self.sense = _check_sense(sense)
        self.p0, self.a = _axis(axis_point, axis_direction)
        self.A = -(self.p0 - (self.p0 @ self.a) * self.a)
        self.kinks = np.asarray(profile.kink_radii, dtype=float)
        self.gl_x, self.gl_w = np.polynomial.legendre.leggauss(radial_nodes)
        self.psi_breaks = self._find_psi_breaks()

    # -- geometry -------------------------------------------------------------------------
    def _ray(self, psi):
        e = _disc_dir(psi)
        B = e - (e @ self.a)[..., None] * self.a
        bb = np.einsum("...i,...i->...", B, B)
        ab = B @ self.A
        aa = float(self.A @ self.A)
        return bb, ab, aa

    def _radial_breaks(self, psi):
        """Split radii in [0, 1] for every psi, shape (npsi, nb)."""
        bb, ab, aa = self._ray(psi)
        safe_bb = np.where(bb > 1e-300, bb, 1.0)
        rstar = np.where(bb > 1e-300, -ab / safe_bb, 0.0)
        cols = [np.zeros_like(psi), np.ones_like(psi), rstar]
        rc = self.profile.rc
        # extra splits around the closest approach keep a small core resolved
        for c in (-3.0, -1.0, 1.0, 3.0):
            cols.append(rstar + c * rc / np.sqrt(safe_bb))
        for k in self.kinks:
            disc = ab * ab - bb * (aa - k * k)
            sq = np.sqrt(np.maximum(disc, 0.0))
            for sgn in (-1.0, 1.0):
                root = np.where((disc >= 0) & (bb > 1e-300), (-ab + sgn * sq) / safe_bb, 0.0)
                cols.append(root)
        br = np.clip(np.stack(cols, axis=-1), 0.0, 1.0)
        return np.sort(br, axis=-1)

    def _find_psi_breaks(self):
        """Azimuths where the set of kink radii inside [0, 1] changes (a kink curve crosses the
        tip circle, or a blade ray becomes tangent to a kink cylinder); the inner integrals are
        smooth in psi between them."""
        breaks = [0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi, 2.0 * np.pi]
        if self.kinks.size == 0:
            return np.array(breaks)
        psi = np.linspace(0.0, 2.0 * np.pi, 4097)

        def tip_dist(ps):
            bb, ab, aa = self._ray(ps)
            return np.sqrt(np.maximum(bb + 2 * ab + aa, 0.0))

        def seg_min_dist(ps):
            bb, ab, aa = self._ray(ps)
            rstar = np.clip(np.where(bb > 1e-300, -ab / np.where(bb > 1e-300, bb, 1.0), 0.0),
                            0.0, 1.0)
            return np.sqrt(np.maximum(bb * rstar**2 + 2 * ab * rstar + aa, 0.0))

        from scipy.optimize import brentq
        for k in self.kinks:
            for fun in (tip_dist, seg_min_dist):
                g = fun(psi) - k
                idx = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]
                for i in idx:
                    breaks.append(brentq(lambda s, fun=fun, k=k: float(fun(np.array([s]))[0] - k),
                                         psi[i], psi[i + 1], xtol=1e-14))
        return np.unique(np.round(np.array(breaks), 15))

    # -- integrands -----------------------------------------------------------------------
    def normal_velocity(self, r, psi):
        """v_vortex(r, psi): induced velocity normal to the disc, positive downward (= -v_z)."""
        r, psi = np.broadcast_arrays(np.asarray(r, float), np.asarray(psi, float))
        pts = r[..., None] * _disc_dir(psi)
        vel = vortex_velocity(pts, self.profile, self.sense, self.p0, self.a)
        return -vel[..., 2]

    def radial_integrals(self, psi, powers=(0, 1, 2)):
        """J_m(psi) = int_0^1 v_vortex(r, psi) r^m dr for m in powers; shape (len(powers), npsi).

        Gauss-Legendre on each piece between the split radii: each piece is analytic, so the
        rule converges geometrically (24 nodes give ~1e-14 on the paper's vortex)."""
        psi = np.atleast_1d(np.asarray(psi, dtype=float))
        br = self._radial_breaks(psi)                       # (npsi, nb)
        lo, hi = br[:, :-1], br[:, 1:]                      # (npsi, nb-1)
        half = 0.5 * (hi - lo)
        r = (0.5 * (hi + lo))[..., None] + half[..., None] * self.gl_x   # (npsi, nb-1, n)
        w = half[..., None] * self.gl_w
        v = self.normal_velocity(r, psi[:, None, None])
        return np.stack([np.sum(w * v * r**m, axis=(1, 2)) for m in powers])


def _gl_psi_nodes(breaks, panels: int, order: int):
    """Composite Gauss-Legendre nodes and weights over [0, 2 pi], ``panels`` equal panels inside
    every interval between consecutive breaks."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = []
    for a, b in zip(breaks[:-1], breaks[1:]):
        if b - a > 1e-14:
            edges.append(np.linspace(a, b, panels + 1))
    nodes, weights = [], []
    for e in edges:
        lo, hi = e[:-1, None], e[1:, None]
        nodes.append((0.5 * (lo + hi) + 0.5 * (hi - lo) * x).ravel())
        weights.append((0.5 * (hi - lo) * w).ravel())
    return np.concatenate(nodes), np.concatenate(weights)


def _psi_integrate(fun, breaks, epsrel, epsabs, order=16, panels=2, max_panels=512):
    """Adaptive (by uniform panel doubling) composite Gauss-Legendre integral of a vector-valued
    ``fun(psi) -> (k, npsi)`` over [0, 2 pi]; returns (value, error estimate).

    Stops when two successive refinements agree to epsrel * |value| + epsabs, component-wise."""
    prev = None
    while True:
        nodes, weights = _gl_psi_nodes(breaks, panels, order)
        val = fun(nodes) @ weights
        if prev is not None:
            err = np.abs(val - prev)
            if np.all(err <= epsrel * np.abs(val) + epsabs):
                return val, err
            if panels >= max_panels:
                raise RuntimeError(f"analytic._psi_integrate: no convergence with {panels} panels "
                                   f"per interval (error {err.max():.3e})")
        prev = val
        panels *= 2


def moments(profile: VortexProfile, m: int, n: int, p: int, sense=+1,
            axis_point=(0.0, 0.0, 0.0), axis_direction=(1.0, 0.0, 0.0), *,
            epsrel: float = 1e-10, epsabs: float = 1e-14, return_error: bool = False):
    """Disc-weighted moment of Eq. 12,

        M^m_{n,p} = (1/2 pi) int_0^{2 pi} int_0^1 v_vortex(r, psi) r^m sin^n psi cos^p psi dr dpsi

    with v_vortex positive downward (module docstring). Any vortex position and orientation.
    Radially: Gauss-Legendre split at the profile's kink radii along each blade ray. In azimuth:
    composite Gauss-Legendre split where kinks cross the tip or become tangent to a ray, refined
    until two refinements agree to epsrel (relative) or epsabs (absolute, for moments that vanish
    by symmetry). return_error=True returns (value, error estimate).
    """
    val, err = moments_many(profile, [(m, n, p)], sense, axis_point, axis_direction,
                            epsrel=epsrel, epsabs=epsabs, return_error=True)
    return (float(val[0]), float(err[0])) if return_error else float(val[0])


def moments_many(profile: VortexProfile, mnp, sense=+1, axis_point=(0.0, 0.0, 0.0),
                 axis_direction=(1.0, 0.0, 0.0), *, epsrel: float = 1e-10,
                 epsabs: float = 1e-14, return_error: bool = False):
    """Several Eq. 12 moments in one quadrature; ``mnp`` is a list of (m, n, p)."""
    mnp = [tuple(int(q) for q in t) for t in mnp]
    for t in mnp:
        if len(t) != 3 or min(t) < 0:
            raise ValueError(f"analytic.moments: (m, n, p) must be non-negative integers, got {t}")
    disc = _DiscVortex(profile, sense, axis_point, axis_direction)
    powers = sorted({t[0] for t in mnp})
    row = {m: i for i, m in enumerate(powers)}

    def fun(psi):
        J = disc.radial_integrals(psi, powers)
        s, c = np.sin(psi), np.cos(psi)
        return np.stack([J[row[m]] * s**n * c**p for (m, n, p) in mnp]) / (2.0 * np.pi)

    val, err = _psi_integrate(fun, disc.psi_breaks, epsrel, epsabs)
    return (val, err) if return_error else val


# ---------------------------------------------------------------------------------------------
# Eqs. 8-11
# ---------------------------------------------------------------------------------------------

def _lift_slope(lift_slope):
    a = eq20_lift_slope() if lift_slope is None else float(lift_slope)
    if not math.isfinite(a) or a <= 0:
        raise ValueError(f"analytic: lift_slope must be finite and > 0, got {lift_slope!r}")
    return a


def _check_mu(mu):
    mu = float(mu)
    if not math.isfinite(mu) or mu < 0 or mu >= math.sqrt(2.0):
        raise ValueError(f"analytic: advance ratio mu must be in [0, sqrt 2), got {mu!r}")
    return mu


def eq8_11_perturbations(profile: VortexProfile, mu: float, sense=+1, sigma: float = PAPER_SIGMA,
                         lift_slope: float | None = None, lock_number: float = PAPER_LOCK,
                         CT_star: float = PAPER_CT_STAR, axis_point=(0.0, 0.0, 0.0),
                         axis_direction=(1.0, 0.0, 0.0), moments_cache: dict | None = None
                         ) -> dict:
    """Eqs. 8-11 as printed:

        dCT     = (-sigma a / 2) mu M^0_{1,0}                      (8)
        dbeta0  = (-gamma / 2) mu M^1_{1,0}                        (9)
        dbeta1s = (4 gamma / 3) [mu^2 / (mu^2 + 2)] M^1_{1,0}      (10)
        dbeta1c = [16 / (2 - mu^2)] M^2_{1,0}                      (11)

    Angles in radians. Valid for the symmetric encounter (the printed equations drop moments that
    vanish only there). ``moments_cache`` may hold {"M0": M^0_{1,0}, "M1": ..., "M2": ...} to
    skip the quadrature when sweeping mu.
    """
    mu = _check_mu(mu)
    a = _lift_slope(lift_slope)
    if moments_cache is None:
        moments_cache = paper_moments(profile, sense, axis_point, axis_direction)
    M0, M1, M2 = moments_cache["M0"], moments_cache["M1"], moments_cache["M2"]
    dCT = -0.5 * sigma * a * mu * M0
    return {
        "dCT": dCT,
        "dCT_over_CT": dCT / CT_star,
        "dbeta0": -0.5 * lock_number * mu * M1,
        "dbeta1s": (4.0 * lock_number / 3.0) * (mu**2 / (mu**2 + 2.0)) * M1,
        "dbeta1c": 16.0 / (2.0 - mu**2) * M2,
        "lift_slope": a,
        "M0": M0, "M1": M1, "M2": M2,
    }


def paper_moments(profile: VortexProfile, sense=+1, axis_point=(0.0, 0.0, 0.0),
                  axis_direction=(1.0, 0.0, 0.0)) -> dict:
    """The three moments Eqs. 8-11 use: M^0_{1,0}, M^1_{1,0}, M^2_{1,0}."""
    v = moments_many(profile, [(0, 1, 0), (1, 1, 0), (2, 1, 0)], sense, axis_point,
                     axis_direction)
    return {"M0": float(v[0]), "M1": float(v[1]), "M2": float(v[2])}


# ---------------------------------------------------------------------------------------------
# direct solution of Eqs. 1-5
# ---------------------------------------------------------------------------------------------

class BladeElementRotor:
    """Linear blade-element rotor of Eqs. 1-5: N identical rigid blades, zero twist, constant
    chord c = sigma pi / N, flap frequency ``flap_frequency`` (1 for e = 0), Lock number gamma,
    uniform inflow lambda (positive down), controls theta0 + theta1c cos psi + theta1s sin psi.

    The periodic flap response of Eq. 5,

        beta'' + w^2 beta = (gamma / 2) int_0^1 r (theta u_T^2 - u_T u_P) dr,
        u_T = r + mu sin psi,  u_P = lambda + v_vortex(r, psi) + beta mu cos psi + r beta',

    is found by Fourier-Galerkin harmonic balance with ``harmonics`` harmonics (the operator has
    periodic coefficients of degree <= 2 in psi, so the projected system is exact apart from the
    truncation). Its thrust (Eq. 4 summed over N blades, averaged over a revolution) is
    C_T = N (c a / 2 pi) <int_0^1 (theta u_T^2 - u_T u_P) dr> = (sigma a / 2) <...>.
    All radial integrals are done by Gauss-Legendre quadrature (split at the vortex's kinks),
    not by hand.
    """

    def __init__(self, mu: float, sigma: float = PAPER_SIGMA, lift_slope: float | None = None,
                 lock_number: float = PAPER_LOCK, n_blades: int = PAPER_N_BLADES,
                 flap_frequency: float = 1.0, harmonics: int = 16, psi_order: int = 16,
                 psi_panels: int = 4):
        self.mu = _check_mu(mu)
        self.sigma = float(sigma)
        self.a = _lift_slope(lift_slope)
        self.gamma = float(lock_number)
        self.n_blades = int(n_blades)
        self.w2 = float(flap_frequency) ** 2
        self.K = int(harmonics)
        for name, val in (("sigma", self.sigma), ("lock_number", self.gamma)):
            if not math.isfinite(val) or val <= 0:
                raise ValueError(f"analytic.BladeElementRotor: {name} must be > 0, got {val!r}")
        if self.n_blades < 1 or self.K < 1:
            raise ValueError(f"analytic.BladeElementRotor: n_blades and harmonics must be >= 1, "
                             f"got {self.n_blades}, {self.K}")
        self.chord = self.sigma * np.pi / self.n_blades
        self.psi_order = int(psi_order)
        self.psi_panels = int(psi_panels)
        self.k = np.arange(-self.K, self.K + 1)
        # radial rule for the smooth (polynomial) parts of the integrands: exact to degree 31
        self.r_gl, self.w_gl = np.polynomial.legendre.leggauss(16)
        self.r_gl = 0.5 * (self.r_gl + 1.0)
        self.w_gl = 0.5 * self.w_gl
        self._operator = self._build_operator()

    # -- pieces of the integrands ---------------------------------------------------------
    def _uT(self, psi):
        return self.r_gl[None, :] + self.mu * np.sin(psi)[:, None]

    def _fourier(self, values, psi, weights):
        """Complex Fourier coefficients f_k = (1/2pi) int f e^{-ik psi} for k = -K..K."""
        basis = np.exp(-1j * np.outer(self.k, psi))
        return basis @ (values * weights) / (2.0 * np.pi)

    def _build_operator(self):
        # coefficients of beta' and beta in the flap moment: trigonometric polynomials of degree
        # <= 2, so a 16-point trapezoid rule gives their Fourier coefficients exactly
        npsi = 16
        psi = 2.0 * np.pi * np.arange(npsi) / npsi
        uT = self._uT(psi)
        c1 = (uT * self.r_gl**2) @ self.w_gl                     # int r * u_T * r dr
        c0 = self.mu * np.cos(psi) * ((uT * self.r_gl) @ self.w_gl)   # int r u_T mu cos psi dr
        q = np.arange(-4, 5)
        basis = np.exp(-1j * np.outer(q, psi)) / npsi
        C1 = dict(zip(q.tolist(), basis @ c1))
        C0 = dict(zip(q.tolist(), basis @ c0))
        n = self.k.size
        L = np.zeros((n, n), dtype=complex)
        g2 = 0.5 * self.gamma
        for jj, j in enumerate(self.k):
            L[jj, jj] += self.w2 - j * j
            for kk, kidx in enumerate(self.k):
                dq = int(j - kidx)
                if abs(dq) <= 4:
                    L[jj, kk] += g2 * (C1[dq] * 1j * kidx + C0[dq])
        return L

    def _forcing(self, psi, theta, lam, J):
        """Flap moment without the beta terms, int r (theta u_T^2 - u_T (lambda + v)) dr, and
        the matching thrust integrand int (theta u_T^2 - u_T (lambda + v)) dr."""
        uT = self._uT(psi)
        th = theta[:, None]
        base = th * uT**2 - uT * lam
        mflap = (base * self.r_gl) @ self.w_gl
        thrust = base @ self.w_gl
        if J is not None:
            sin = np.sin(psi)
            mflap = mflap - (J[2] + self.mu * sin * J[1])
            thrust = thrust - (J[1] + self.mu * sin * J[0])
        return mflap, thrust

    def solve(self, theta0, theta1c, theta1s, lam, vortex: _DiscVortex | None = None) -> dict:
        """Periodic flap response and mean thrust; returns CT, beta0, beta1c, beta1s (rad), the
        flap Fourier coefficients b_k (beta = sum b_k e^{ik psi}) and the truncation harmonics."""
        breaks = vortex.psi_breaks if vortex is not None else np.linspace(0, 2 * np.pi, 5)
        psi, wts = _gl_psi_nodes(breaks, self.psi_panels, self.psi_order)
        theta = theta0 + theta1c * np.cos(psi) + theta1s * np.sin(psi)
        J = vortex.radial_integrals(psi, (0, 1, 2)) if vortex is not None else None
        mflap, thrust0 = self._forcing(psi, theta, lam, J)
        F = 0.5 * self.gamma * self._fourier(mflap, psi, wts)
        b = np.linalg.solve(self._operator, F)
        # beta and beta' at the quadrature nodes, from the Fourier series
        E = np.exp(1j * np.outer(psi, self.k))
        beta = (E @ b).real
        dbeta = (E @ (1j * self.k * b)).real
        uT = self._uT(psi)
        flap_part = ((uT * (beta * self.mu * np.cos(psi))[:, None]) @ self.w_gl
                     + (uT * self.r_gl * dbeta[:, None]) @ self.w_gl)
        blade_mean = np.sum((thrust0 - flap_part) * wts) / (2.0 * np.pi)
        CT = self.n_blades * self.chord * self.a / (2.0 * np.pi) * blade_mean
        b0 = b[self.K]
        b1 = b[self.K + 1]
        return {"CT": float(CT), "beta0": float(b0.real), "beta1c": float(2.0 * b1.real),
                "beta1s": float(-2.0 * b1.imag), "coefficients": b}

    def trim(self, CT_star: float = PAPER_CT_STAR, lam: float | None = None) -> dict:
        """Controls for C_T = CT_star and beta1c = beta1s = 0 without the vortex.

        lam defaults to uniform momentum inflow with the shaft vertical,
        lambda = CT / (2 sqrt(mu^2 + lambda^2)) (components.rotor.kernels.momentum_inflow).
        Eqs. 1-5 are linear in the controls, so three
        unit solves plus one zero solve give the exact 3 x 3 trim system."""
        CT_star = float(CT_star)
        if lam is None:
            lam = float(momentum_inflow(CT_star, self.mu))
        out0 = self.solve(0.0, 0.0, 0.0, lam)
        y0 = np.array([out0["CT"], out0["beta1c"], out0["beta1s"]])
        cols = []
        for unit in np.eye(3):
            o = self.solve(*unit, lam)
            cols.append(np.array([o["CT"], o["beta1c"], o["beta1s"]]) - y0)
        target = np.array([CT_star, 0.0, 0.0])
        th = np.linalg.solve(np.array(cols).T, target - y0)
        return {"theta0": float(th[0]), "theta1c": float(th[1]), "theta1s": float(th[2]),
                "lam": float(lam), "CT": CT_star}


def blade_element_perturbations(profile: VortexProfile, mu: float, sense=+1,
                                sigma: float = PAPER_SIGMA, lift_slope: float | None = None,
                                lock_number: float = PAPER_LOCK, CT_star: float = PAPER_CT_STAR,
                                n_blades: int = PAPER_N_BLADES, flap_frequency: float = 1.0,
                                theta0: float | None = None, theta1c: float | None = None,
                                theta1s: float | None = None, lam: float | None = None,
                                harmonics: int = 16, axis_point=(0.0, 0.0, 0.0),
                                axis_direction=(1.0, 0.0, 0.0)) -> dict:
    """dCT, dCT_over_CT, dbeta0, dbeta1c, dbeta1s (radians) from Eqs. 1-5 solved directly, with
    the vortex present and absent, subtracted.

    Trim: if theta0, theta1c, theta1s are all None the rotor is trimmed without the vortex to
    CT_star and zero cyclic flap with uniform momentum inflow (or the given lam); otherwise all
    three must be given (e.g. the simulated rotor's trimmed controls) and lam too, and the
    reference state is whatever they produce. The result carries ``trim`` (theta0, theta1c,
    theta1s, lam, CT), ``without_vortex`` and ``with_vortex`` (CT, beta0, beta1c, beta1s).
    dCT_over_CT divides by the vortex-free CT of the reference state.
    harmonics=1 is the first-harmonic truncation behind Eqs. 8-11.
    """
    rotor = BladeElementRotor(mu, sigma, lift_slope, lock_number, n_blades, flap_frequency,
                              harmonics)
    given = [v is not None for v in (theta0, theta1c, theta1s)]
    if all(given):
        if lam is None:
            raise ValueError("analytic.blade_element_perturbations: with given controls, lam "
                             "(the trimmed uniform inflow) must be given too")
        trim = {"theta0": float(theta0), "theta1c": float(theta1c), "theta1s": float(theta1s),
                "lam": float(lam)}
    elif any(given):
        raise ValueError(f"analytic.blade_element_perturbations: give all of theta0, theta1c, "
                         f"theta1s or none, got {theta0!r}, {theta1c!r}, {theta1s!r}")
    else:
        trim = rotor.trim(CT_star, lam)
    controls = (trim["theta0"], trim["theta1c"], trim["theta1s"], trim["lam"])
    ref = rotor.solve(*controls)
    trim["CT"] = ref["CT"]
    disc = _DiscVortex(profile, sense, axis_point, axis_direction)
    hit = rotor.solve(*controls, vortex=disc)
    dCT = hit["CT"] - ref["CT"]
    strip = ("CT", "beta0", "beta1c", "beta1s")
    return {
        "dCT": dCT,
        "dCT_over_CT": dCT / ref["CT"],
        "dbeta0": hit["beta0"] - ref["beta0"],
        "dbeta1c": hit["beta1c"] - ref["beta1c"],
        "dbeta1s": hit["beta1s"] - ref["beta1s"],
        "trim": trim,
        "without_vortex": {k: ref[k] for k in strip},
        "with_vortex": {k: hit[k] for k in strip},
        "harmonics": rotor.K,
    }
