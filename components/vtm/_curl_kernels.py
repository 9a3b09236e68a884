"""Kernels of the curl-form transport (components/vtm/transport.py, scheme="curl").

d(omega)/dt = curl(v x omega) is advanced as omega += dt curl_c(G), with curl_c the central
difference curl ((f[i+1] - f[i-1]) / 2h) of a cell-centred field G. Because central differences
along different axes commute, div_c(curl_c(G)) = 0 exactly for any G: the central divergence of
omega, div_c(omega), does not change in a step, whatever G is (up to rounding). G is the
cell-centred average of upwind face fluxes (Toth's flux-CT, J. Comput. Phys. 161, 2000, 605,
sec. 4.3): the face flux of component i through a face normal to axis d is

    F_di = u_d q_i - w_d v_i,

u_d the face velocity (mean of the two cells, as the WAF sweeps use), q_i omega_i reconstructed
on the upwind side by a limited (MUSCL) slope, w_d and v_i the face means of omega_d and v_i.
F_di = eps_dik G_k (G = v x omega), so G_k in a cell is the mean of the four face fluxes of the
two (d, i) pairs that carry it, with their signs. d = i carries nothing: the normal component
of omega is not advected through its own faces, it changes only by the curl.

Ghost cells (three layers: the slopes of the fluxes of G's one ghost layer need them): omega is
copied from the boundary cell where the boundary cell's normal velocity points out of the box
(vorticity leaves) and is zero where it points in (W's inflow); v is copied (zero gradient).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: slope limiters of the reconstruction (id -> name in transport.CURL_LIMITERS)
MINMOD, MC, VANLEER, SUPERBEE = 0, 1, 2, 3

G = 3  # ghost layers


@njit(cache=True, inline="always")
def _slope(a, b, lim):
    if a * b <= 0.0:
        return 0.0
    if lim == MINMOD:
        return a if abs(a) < abs(b) else b
    if lim == MC:
        s = 1.0 if a > 0.0 else -1.0
        return s * min(2.0 * abs(a), 2.0 * abs(b), 0.5 * abs(a + b))
    if lim == SUPERBEE:
        s = 1.0 if a > 0.0 else -1.0
        return s * max(min(2.0 * abs(a), abs(b)), min(abs(a), 2.0 * abs(b)))
    return 2.0 * a * b / (a + b)  # van Leer


@njit(cache=True)
def pad(omega, vel, P, V):
    """P, V (3, nx + 6, ny + 6, nz + 6): omega and vel with three ghost layers (module
    docstring). Faces are filled axis by axis, so edges and corners take the later axis' rule."""
    nx, ny, nz = omega.shape[1], omega.shape[2], omega.shape[3]
    for c in range(3):
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    P[c, i + G, j + G, k + G] = omega[c, i, j, k]
                    V[c, i + G, j + G, k + G] = vel[c, i, j, k]
    n = (nx, ny, nz)
    for a in range(3):
        # every (m, p) index of the plane normal to a, over the padded extent of the other axes
        for s in range(2):
            b = G if s == 0 else G + n[a] - 1   # boundary cell index along a (padded)
            out = -1.0 if s == 0 else 1.0        # outward normal sign
            for g in range(1, G + 1):
                gi = b - g if s == 0 else b + g
                m0 = P.shape[1 + (a + 1) % 3]
                p0 = P.shape[1 + (a + 2) % 3]
                for m in range(m0):
                    for p in range(p0):
                        if a == 0:
                            ib, jb, kb, ig, jg, kg = b, m, p, gi, m, p
                        elif a == 1:
                            ib, jb, kb, ig, jg, kg = p, b, m, p, gi, m
                        else:
                            ib, jb, kb, ig, jg, kg = m, p, b, m, p, gi
                        for c in range(3):
                            V[c, ig, jg, kg] = V[c, ib, jb, kb]
                        leaving = V[a, ib, jb, kb] * out > 0.0
                        for c in range(3):
                            P[c, ig, jg, kg] = P[c, ib, jb, kb] if leaving else 0.0


@njit(cache=True)
def _face_flux(P, V, lim, d, i, F):
    """F[a, b, c]: the flux of omega_i through the face normal to d on the low side of Gc cell
    (a, b, c) (one more face than cells along d), u_d q_i - w_d v_i (module docstring)."""
    n0, n1, n2 = F.shape[0], F.shape[1], F.shape[2]
    di = 1 if d == 0 else 0
    dj = 1 if d == 1 else 0
    dk = 1 if d == 2 else 0
    for a in range(n0):
        for b in range(n1):
            # padded index of the face's low cell: Gc index - 1 along d, + G - 1
            x0 = a + G - 1 - di
            y0 = b + G - 1 - dj
            for c in range(n2):
                z0 = c + G - 1 - dk
                x1 = x0 + di
                y1 = y0 + dj
                z1 = z0 + dk
                u = 0.5 * (V[d, x0, y0, z0] + V[d, x1, y1, z1])
                q0 = P[i, x0, y0, z0]
                q1 = P[i, x1, y1, z1]
                if u >= 0.0:
                    q = q0 + 0.5 * _slope(q0 - P[i, x0 - di, y0 - dj, z0 - dk], q1 - q0, lim)
                else:
                    q = q1 - 0.5 * _slope(q1 - q0, P[i, x1 + di, y1 + dj, z1 + dk] - q1, lim)
                wd = 0.5 * (P[d, x0, y0, z0] + P[d, x1, y1, z1])
                vi = 0.5 * (V[i, x0, y0, z0] + V[i, x1, y1, z1])
                F[a, b, c] = u * q - wd * vi


@njit(cache=True)
def emf(P, V, lim, Gc):
    """Gc (3, nx + 2, ny + 2, nz + 2): G = v x omega in every cell and its first ghost layer, as
    the mean of the four upwind face fluxes that carry each component (module docstring)."""
    n0, n1, n2 = Gc.shape[1], Gc.shape[2], Gc.shape[3]
    Gc[:] = 0.0
    for d in range(3):
        F = np.empty((n0 + (d == 0), n1 + (d == 1), n2 + (d == 2)))
        for i in range(3):
            if i == d:
                continue
            k = 3 - d - i
            f = 0.25 if (i - d) % 3 == 1 else -0.25   # F_di = eps_dik G_k
            _face_flux(P, V, lim, d, i, F)
            di = 1 if d == 0 else 0
            dj = 1 if d == 1 else 0
            dk = 1 if d == 2 else 0
            for a in range(n0):
                for b in range(n1):
                    for c in range(n2):
                        Gc[k, a, b, c] += f * (F[a, b, c] + F[a + di, b + dj, c + dk])


@njit(cache=True)
def curl_rate(Gc, h, out):
    """out (3, nx, ny, nz) = curl_c(G) on the interior cells (Gc holds one ghost layer)."""
    nx, ny, nz = out.shape[1], out.shape[2], out.shape[3]
    r = 0.5 / h
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                I, J, K = i + 1, j + 1, k + 1
                dGz_dy = (Gc[2, I, J + 1, K] - Gc[2, I, J - 1, K]) * r
                dGy_dz = (Gc[1, I, J, K + 1] - Gc[1, I, J, K - 1]) * r
                dGx_dz = (Gc[0, I, J, K + 1] - Gc[0, I, J, K - 1]) * r
                dGz_dx = (Gc[2, I + 1, J, K] - Gc[2, I - 1, J, K]) * r
                dGy_dx = (Gc[1, I + 1, J, K] - Gc[1, I - 1, J, K]) * r
                dGx_dy = (Gc[0, I, J + 1, K] - Gc[0, I, J - 1, K]) * r
                out[0, i, j, k] = dGz_dy - dGy_dz
                out[1, i, j, k] = dGx_dz - dGz_dx
                out[2, i, j, k] = dGy_dx - dGx_dy


def work_arrays(shape):
    nx, ny, nz = shape
    return (np.empty((3, nx + 2 * G, ny + 2 * G, nz + 2 * G)),
            np.empty((3, nx + 2 * G, ny + 2 * G, nz + 2 * G)),
            np.empty((3, nx + 2, ny + 2, nz + 2)))
