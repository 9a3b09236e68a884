"""Numba kernels of the rotor: section aerodynamics, blade loads, flap-lag dynamics, RK4.

Kernels see plain arrays only (the component owns the data). Layouts:

- state y, length 4 N + 3: [beta_k (N), zeta_k (N), dbeta_k/dt (N), dzeta_k/dt (N),
  inflow (3)]. inflow = [lambda_u, 0, 0] for the 'uniform' model, [lambda_0, lambda_s,
  lambda_c] for the 'dynamic' (Pitt-Peters) model, unused otherwise.
- par (float64, see PAR_* below) and ipar (int64, see IPAR_*).
- r_mid, ds: radius of each collocation point on the undeflected blade and its segment length.
- vext (N, ns, 3): external velocity at the collocation points (v_wake + v_vortex, held over the
  step), hub frame.
- tot (10): [sum F_z, sum (x cross F)_z, sum F_z r sin psi, sum F_z r cos psi,
  sum F (3), sum x cross F (3)] of the aerodynamic forces (rho = 1, not yet divided by pi).

Geometry (DESIGN.md section 1): blade k at psi_k = t + 2 pi k / N, e_r = (-cos, -sin, 0),
e_t = (sin, -cos, 0) (direction of rotation), e_z up. Lag zeta is positive backwards (against
the rotation), flap beta positive up, lag hinge inboard of the flap hinge (both at r = e):

    b_lag = cos(zeta) e_r - sin(zeta) e_t,   t' = sin(zeta) e_r + cos(zeta) e_t,
    b = cos(beta) b_lag + sin(beta) e_z,     n' = -sin(beta) b_lag + cos(beta) e_z,

a blade point at distance s from the hinge is X = e e_r + s b. Feathering theta rotates the
section about b, nose (t') up: chord c^ = cos(theta) t' + sin(theta) n'.

Flap-lag equations (Lagrange, uniform slender blade, constant Omega = 1, no approximation):

    I beta''                + I sin(beta) cos(beta) (1 - zeta')^2 + e S sin(beta) cos(zeta) = Q_beta
    I cos^2(beta) zeta''    + 2 I sin(beta) cos(beta) beta' (1 - zeta') + e S cos(beta) sin(zeta)
                            = Q_zeta - C_zeta zeta' - K_zeta zeta

with Q_beta = sum F . (s n'), Q_zeta = sum F . (-s cos(beta) t'). Linearised: flap frequency
nu^2 = 1 + e S / I, lag frequency nu^2 = e S / I (+ K / I).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from components.rotor.config import EQ20_A, EQ20_B, EQ20_C

PAR_E, PAR_CHORD, PAR_I, PAR_S, PAR_M, PAR_MU, PAR_TWIST, PAR_A = 0, 1, 2, 3, 4, 5, 6, 7
PAR_CD0, PAR_CD2, PAR_CDSEP, PAR_CLAG, PAR_KLAG, PAR_TAU, PAR_AERO, PAR_LAG = (
    8, 9, 10, 11, 12, 13, 14, 15)
N_PAR = 16
IPAR_N, IPAR_NS, IPAR_LIFT, IPAR_INFLOW = 0, 1, 2, 3
N_IPAR = 4

LIFT_EQ20, LIFT_LINEAR, LIFT_SMALL = 0, 1, 2
INFLOW_EXTERNAL, INFLOW_NONE, INFLOW_UNIFORM, INFLOW_DYNAMIC = 0, 1, 2, 3

#: Pitt-Peters apparent-mass terms (impermeable-disc values, Pitt & Peters 1981)
PP_M0 = 8.0 / (3.0 * math.pi)
PP_M1 = 16.0 / (45.0 * math.pi)
#: Pitt-Peters skew coupling coefficient 15 pi / 64
PP_K = 15.0 * math.pi / 64.0
#: floor on the Pitt-Peters flow parameters (no inflow at all is a singular state)
V_FLOOR = 1.0e-4


@njit(cache=True)
def attached_fraction(alpha):
    """Eq. 20's attached-flow factor exp(-B |tan(alpha/2)|^C) (1 attached, 0 stalled)."""
    t = abs(math.tan(0.5 * alpha))
    if t > 10.0:
        return 0.0
    return math.exp(-EQ20_B * t ** EQ20_C)


@njit(cache=True)
def cl_eq20(alpha):
    """Eq. 20: C_L = [1 + A (1 + cos a) exp(-B |tan(a/2)|^C)] sin 2a (constants: config)."""
    return (1.0 + EQ20_A * (1.0 + math.cos(alpha)) * attached_fraction(alpha)) \
        * math.sin(2.0 * alpha)


@njit(cache=True)
def cd_section(alpha, cd0, cd2, cdsep):
    """Profile drag: cd0 + cd2 sin^2 a in attached flow, blending into the flat-plate
    cdsep sin^2 a with Eq. 20's attached-flow factor."""
    f = attached_fraction(alpha)
    s2 = math.sin(alpha) ** 2
    return cd0 + (f * cd2 + (1.0 - f) * cdsep) * s2


@njit(cache=True)
def momentum_inflow(ct, mu):
    """Uniform momentum inflow of a shaft-vertical rotor: lambda = CT / (2 sqrt(mu^2 + lambda^2))
    (hover: sqrt(CT/2); Glauert in forward flight). Newton on the monotone residual."""
    if ct == 0.0:
        return 0.0
    lam = math.sqrt(0.5 * abs(ct)) + 0.5 * mu
    lam = lam if ct > 0.0 else -lam
    for _ in range(50):
        vt = math.sqrt(mu * mu + lam * lam)
        f = 2.0 * lam * vt - ct
        df = 2.0 * vt + 2.0 * lam * lam / max(vt, 1e-300)
        step = f / df
        lam -= step
        if abs(step) < 1e-15 * (1.0 + abs(lam)):
            break
    return lam


@njit(cache=True)
def pitt_peters_rates(lam, c_t, c_s, c_c, mu, out):
    """d/dt of (lambda_0, lambda_s, lambda_c) from M dl/dt + V Ltilde^-1 l = C.

    Geometric convention: lambda = lambda_0 + r (lambda_s sin psi + lambda_c cos psi) is positive
    downwards; C = (CT, sum F_z r sin psi, sum F_z r cos psi) / (rho A (Omega R)^2 [R]). With
    X = tan(chi/2) = mu / (v_T + lambda_0):
        Ltilde = [[1/2, 0, -k X], [0, 2 (1 + X^2), 0], [k X, 0, 2 (1 - X^2)]],  k = 15 pi / 64,
        V = diag(v_T, v_m, v_m), v_T = sqrt(mu^2 + l0^2), v_m = (mu^2 + 2 l0^2) / v_T,
    so that the steady state is lambda_0 = CT / (2 v_T) (momentum) and
    lambda_c = (15 pi / 32) X lambda_0 from thrust (Coleman's skewed-wake gradient).
    """
    l0 = lam[0]
    vt = max(math.sqrt(mu * mu + l0 * l0), V_FLOOR)
    vm = max((mu * mu + 2.0 * l0 * l0) / vt, V_FLOOR)
    x = mu / (vt + abs(l0))
    a11 = 0.5
    a13 = -PP_K * x
    a31 = PP_K * x
    a33 = 2.0 * (1.0 - x * x)
    det = a11 * a33 - a13 * a31
    # V Ltilde^-1 lambda, block (0, 2) and the decoupled lambda_s row
    i0 = (a33 * lam[0] - a13 * lam[2]) / det
    i2 = (-a31 * lam[0] + a11 * lam[2]) / det
    i1 = lam[1] / (2.0 * (1.0 + x * x))
    out[0] = (c_t - vt * i0) / PP_M0
    out[1] = (c_s - vm * i1) / PP_M1
    out[2] = (c_c - vm * i2) / PP_M1


@njit(cache=True)
def _frame(psi_k, beta, zeta, fr):
    """Rows of fr (6, 3): e_r, t', b, n', b_lag, e_t (hub frame)."""
    cp = math.cos(psi_k)
    sp = math.sin(psi_k)
    er0, er1 = -cp, -sp
    et0, et1 = sp, -cp
    cz = math.cos(zeta)
    sz = math.sin(zeta)
    cb = math.cos(beta)
    sb = math.sin(beta)
    bl0 = cz * er0 - sz * et0
    bl1 = cz * er1 - sz * et1
    fr[0, 0], fr[0, 1], fr[0, 2] = er0, er1, 0.0
    fr[1, 0], fr[1, 1], fr[1, 2] = sz * er0 + cz * et0, sz * er1 + cz * et1, 0.0
    fr[2, 0], fr[2, 1], fr[2, 2] = cb * bl0, cb * bl1, sb
    fr[3, 0], fr[3, 1], fr[3, 2] = -sb * bl0, -sb * bl1, cb
    fr[4, 0], fr[4, 1], fr[4, 2] = bl0, bl1, 0.0
    fr[5, 0], fr[5, 1], fr[5, 2] = et0, et1, 0.0


@njit(cache=True)
def rhs(t, y, ctrl, par, ipar, r_mid, ds, vext, dydt, gam, force, xcol, tot):
    """Time derivative of the state and, as by-products, the section circulation gam (N, ns),
    the aerodynamic force of each segment force (N, ns, 3), the collocation points xcol
    (N, ns, 3) and the totals tot (see module docstring)."""
    n = ipar[IPAR_N]
    ns = ipar[IPAR_NS]
    lift = ipar[IPAR_LIFT]
    inflow = ipar[IPAR_INFLOW]
    e = par[PAR_E]
    chord = par[PAR_CHORD]
    inertia = par[PAR_I]
    smom = par[PAR_S]
    mu = par[PAR_MU]
    twist = par[PAR_TWIST]
    a = par[PAR_A]
    aero = par[PAR_AERO] > 0.5
    lag_on = par[PAR_LAG] > 0.5
    th0, th1c, th1s = ctrl[0], ctrl[1], ctrl[2]
    l0 = y[4 * n]
    ls = y[4 * n + 1]
    lc = y[4 * n + 2]
    fr = np.empty((6, 3))
    for i in range(10):
        tot[i] = 0.0
    for k in range(n):
        psi_k = t + 2.0 * math.pi * k / n
        beta = y[k]
        zeta = y[n + k]
        dbeta = y[2 * n + k]
        dzeta = y[3 * n + k]
        _frame(psi_k, beta, zeta, fr)
        cb = math.cos(beta)
        theta_k = th0 + th1c * math.cos(psi_k) + th1s * math.sin(psi_k)
        # rotating-frame rate of the blade axis: db/dt = beta' n' - zeta' cos(beta) t'
        bd0 = dbeta * fr[3, 0] - dzeta * cb * fr[1, 0]
        bd1 = dbeta * fr[3, 1] - dzeta * cb * fr[1, 1]
        bd2 = dbeta * fr[3, 2] - dzeta * cb * fr[1, 2]
        q_beta = 0.0
        q_zeta = 0.0
        for j in range(ns):
            s = r_mid[j] - e
            x0 = e * fr[0, 0] + s * fr[2, 0]
            x1 = e * fr[0, 1] + s * fr[2, 1]
            x2 = s * fr[2, 2]
            xcol[k, j, 0] = x0
            xcol[k, j, 1] = x1
            xcol[k, j, 2] = x2
            if not aero:
                gam[k, j] = 0.0
                force[k, j, 0] = 0.0
                force[k, j, 1] = 0.0
                force[k, j, 2] = 0.0
                continue
            # air velocity: free stream + external inputs + internal inflow model
            va0 = -mu + vext[k, j, 0]
            va1 = vext[k, j, 1]
            va2 = vext[k, j, 2]
            if inflow == INFLOW_UNIFORM:
                va2 -= l0
            elif inflow == INFLOW_DYNAMIC:
                # r sin(psi) = -x_y, r cos(psi) = -x_x at the point
                va2 -= l0 - ls * x1 - lc * x0
            # blade velocity: Omega x X + s db/dt (Omega = e_z)
            u0 = va0 - (-x1 + s * bd0)
            u1 = va1 - (x0 + s * bd1)
            u2 = va2 - s * bd2
            # section plane only (independence principle): drop the spanwise component
            ub = u0 * fr[2, 0] + u1 * fr[2, 1] + u2 * fr[2, 2]
            u0 -= ub * fr[2, 0]
            u1 -= ub * fr[2, 1]
            u2 -= ub * fr[2, 2]
            theta = theta_k + twist * r_mid[j]
            dsj = ds[j]
            if lift == LIFT_SMALL:
                # classical blade element (Eq. 1): lift normal to the blade, drag in-plane
                ut = -(u0 * fr[1, 0] + u1 * fr[1, 1] + u2 * fr[1, 2])
                up = -(u0 * fr[3, 0] + u1 * fr[3, 1] + u2 * fr[3, 2])
                g = 0.5 * chord * a * (theta * ut - up)
                dl = ut * g * dsj
                dd = 0.5 * chord * par[PAR_CD0] * ut * abs(ut) * dsj
                f0 = dl * fr[3, 0] - dd * fr[1, 0]
                f1 = dl * fr[3, 1] - dd * fr[1, 1]
                f2 = dl * fr[3, 2] - dd * fr[1, 2]
            else:
                cth = math.cos(theta)
                sth = math.sin(theta)
                c0 = cth * fr[1, 0] + sth * fr[3, 0]
                c1 = cth * fr[1, 1] + sth * fr[3, 1]
                c2 = cth * fr[1, 2] + sth * fr[3, 2]
                n0 = -sth * fr[1, 0] + cth * fr[3, 0]
                n1 = -sth * fr[1, 1] + cth * fr[3, 1]
                n2 = -sth * fr[1, 2] + cth * fr[3, 2]
                alpha = math.atan2(u0 * n0 + u1 * n1 + u2 * n2, -(u0 * c0 + u1 * c1 + u2 * c2))
                umag = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
                if lift == LIFT_EQ20:
                    cl = cl_eq20(alpha)
                else:
                    cl = a * alpha
                cd = cd_section(alpha, par[PAR_CD0], par[PAR_CD2], par[PAR_CDSEP])
                g = 0.5 * chord * umag * cl
                # Kutta-Joukowski F = rho U x (Gamma b), drag along U
                hd = 0.5 * chord * umag * cd
                f0 = (g * (u1 * fr[2, 2] - u2 * fr[2, 1]) + hd * u0) * dsj
                f1 = (g * (u2 * fr[2, 0] - u0 * fr[2, 2]) + hd * u1) * dsj
                f2 = (g * (u0 * fr[2, 1] - u1 * fr[2, 0]) + hd * u2) * dsj
            gam[k, j] = g
            force[k, j, 0] = f0
            force[k, j, 1] = f1
            force[k, j, 2] = f2
            q_beta += s * (f0 * fr[3, 0] + f1 * fr[3, 1] + f2 * fr[3, 2])
            q_zeta -= s * cb * (f0 * fr[1, 0] + f1 * fr[1, 1] + f2 * fr[1, 2])
            mx = x1 * f2 - x2 * f1
            my = x2 * f0 - x0 * f2
            mz = x0 * f1 - x1 * f0
            tot[0] += f2
            tot[1] += mz
            tot[2] -= f2 * x1
            tot[3] -= f2 * x0
            tot[4] += f0
            tot[5] += f1
            tot[6] += f2
            tot[7] += mx
            tot[8] += my
            tot[9] += mz
        sb = math.sin(beta)
        sz = math.sin(zeta)
        cz = math.cos(zeta)
        dydt[k] = dbeta
        dydt[2 * n + k] = (q_beta - inertia * sb * cb * (1.0 - dzeta) ** 2
                           - e * smom * sb * cz) / inertia
        if lag_on:
            dydt[n + k] = dzeta
            dydt[3 * n + k] = (q_zeta - par[PAR_CLAG] * dzeta - par[PAR_KLAG] * zeta
                               - 2.0 * inertia * sb * cb * dbeta * (1.0 - dzeta)
                               - e * smom * cb * sz) / (inertia * cb * cb)
        else:
            dydt[n + k] = 0.0
            dydt[3 * n + k] = 0.0
    ct = tot[0] / math.pi
    if inflow == INFLOW_UNIFORM:
        dydt[4 * n] = (momentum_inflow(ct, mu) - l0) / par[PAR_TAU]
        dydt[4 * n + 1] = 0.0
        dydt[4 * n + 2] = 0.0
    elif inflow == INFLOW_DYNAMIC:
        rates = np.empty(3)
        pitt_peters_rates(y[4 * n:4 * n + 3], ct, tot[2] / math.pi, tot[3] / math.pi, mu, rates)
        dydt[4 * n] = rates[0]
        dydt[4 * n + 1] = rates[1]
        dydt[4 * n + 2] = rates[2]
    else:
        dydt[4 * n] = 0.0
        dydt[4 * n + 1] = 0.0
        dydt[4 * n + 2] = 0.0


@njit(cache=True)
def advance(t, y, h, nsub, ctrl, par, ipar, r_mid, ds, vext, gam, force, xcol, tot):
    """nsub classical RK4 steps of size h from (t, y), in place; inputs held."""
    m = y.shape[0]
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    tmp = np.empty(m)
    for step in range(nsub):
        ts = t + step * h
        rhs(ts, y, ctrl, par, ipar, r_mid, ds, vext, k1, gam, force, xcol, tot)
        for i in range(m):
            tmp[i] = y[i] + 0.5 * h * k1[i]
        rhs(ts + 0.5 * h, tmp, ctrl, par, ipar, r_mid, ds, vext, k2, gam, force, xcol, tot)
        for i in range(m):
            tmp[i] = y[i] + 0.5 * h * k2[i]
        rhs(ts + 0.5 * h, tmp, ctrl, par, ipar, r_mid, ds, vext, k3, gam, force, xcol, tot)
        for i in range(m):
            tmp[i] = y[i] + h * k3[i]
        rhs(ts + h, tmp, ctrl, par, ipar, r_mid, ds, vext, k4, gam, force, xcol, tot)
        for i in range(m):
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def blade_points(t, y, par, ipar, radii, out):
    """Hub-frame positions of points at the given undeflected radii on each blade axis:
    out (N, len(radii), 3)."""
    n = ipar[IPAR_N]
    e = par[PAR_E]
    fr = np.empty((6, 3))
    for k in range(n):
        _frame(t + 2.0 * math.pi * k / n, y[k], y[n + k], fr)
        for j in range(radii.shape[0]):
            s = radii[j] - e
            out[k, j, 0] = e * fr[0, 0] + s * fr[2, 0]
            out[k, j, 1] = e * fr[0, 1] + s * fr[2, 1]
            out[k, j, 2] = s * fr[2, 2]


@njit(cache=True)
def inertial_loads(t, y, dydt, par, ipar, out):
    """Sum over blades of the inertial force  int m a ds  (out[0:3]) and of the rate of change
    of angular momentum about the hub centre  int m x cross a ds  (out[3:6]), hub frame.

    X(s) = X_h + s b, a(s) = a_h + s b''_inertial, a_h = -e e_r (Omega = 1), with
    b'' = b''_rel + 2 Omega x b'_rel + Omega x (Omega x b) and
    b''_rel = beta'' n' - beta'^2 b + (2 sin(beta) beta' zeta' - zeta'' cos(beta)) t'
              - zeta'^2 cos(beta) b_lag.
    """
    n = ipar[IPAR_N]
    e = par[PAR_E]
    inertia = par[PAR_I]
    smom = par[PAR_S]
    mass = par[PAR_M]
    fr = np.empty((6, 3))
    bd = np.empty(3)
    bdd = np.empty(3)
    for i in range(6):
        out[i] = 0.0
    for k in range(n):
        beta = y[k]
        zeta = y[n + k]
        db = y[2 * n + k]
        dz = y[3 * n + k]
        ddb = dydt[2 * n + k]
        ddz = dydt[3 * n + k]
        _frame(t + 2.0 * math.pi * k / n, beta, zeta, fr)
        cb = math.cos(beta)
        sb = math.sin(beta)
        for c in range(3):
            bd[c] = db * fr[3, c] - dz * cb * fr[1, c]
            bdd[c] = (ddb * fr[3, c] - db * db * fr[2, c]
                      + (2.0 * sb * db * dz - ddz * cb) * fr[1, c]
                      - dz * dz * cb * fr[4, c])
        # Omega x v = (-v_y, v_x, 0); Omega x (Omega x b) = (-b_x, -b_y, 0)
        bdd[0] += -2.0 * bd[1] - fr[2, 0]
        bdd[1] += 2.0 * bd[0] - fr[2, 1]
        ah0 = -e * fr[0, 0]
        ah1 = -e * fr[0, 1]
        xh0 = e * fr[0, 0]
        xh1 = e * fr[0, 1]
        out[0] += mass * ah0 + smom * bdd[0]
        out[1] += mass * ah1 + smom * bdd[1]
        out[2] += smom * bdd[2]
        # S (X_h x b'' + b x a_h) + I b x b''   (X_h x a_h = 0)
        b0, b1, b2 = fr[2, 0], fr[2, 1], fr[2, 2]
        out[3] += smom * (xh1 * bdd[2] - 0.0 * bdd[1] + b1 * 0.0 - b2 * ah1) \
            + inertia * (b1 * bdd[2] - b2 * bdd[1])
        out[4] += smom * (0.0 * bdd[0] - xh0 * bdd[2] + b2 * ah0 - b0 * 0.0) \
            + inertia * (b2 * bdd[0] - b0 * bdd[2])
        out[5] += smom * (xh0 * bdd[1] - xh1 * bdd[0] + b0 * ah1 - b1 * ah0) \
            + inertia * (b0 * bdd[1] - b1 * bdd[0])
