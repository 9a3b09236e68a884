"""Kernels of the staggered (face-centred) vorticity (components/vtm/staggered.py).

Layout: omega_x on the x-faces (fx, j, k), fx = 0 .. nx (shape (nx + 1, ny, nz)), omega_y on
the y-faces (i, fy, k), omega_z on the z-faces (i, j, fz); position of face fx: x0 + fx h, of
cell j: y0 + (j + 1/2) h. d(omega)/dt = curl G, G = v x omega on the cell edges (G_x on the
x-edges (i, fy, fz), G_y on (fx, j, fz), G_z on (fx, fy, k)), and the curl is the compact one
(differences of the four edges around a face). The compact divergence at the cell centres,
(omega_x[fx + 1] - omega_x[fx]) / h + ..., is then unchanged by a step whatever G is: this is
Yee's staggering and the constrained transport of MHD (Evans and Hawley, ApJ 332, 1988, 659),
with no odd-even decoupling (every difference spans one cell).

G_z = v_x q_y - v_y q_x at a z-edge, with q_y the omega_y reconstructed along x on the upwind
side of v_x (MUSCL, limited slopes) and q_x the omega_x reconstructed along y on the upwind side
of v_y: each term is the flux of one component across the edge in the direction that advects
it, so a uniform flow along x advects omega_x along x through the divergence constraint and
omega_y, omega_z directly, all upwind (Gardiner and Stone, J. Comput. Phys. 205, 2005, 509,
discuss why a central average of the face fluxes does not). The edge velocities are the means
of the four cell velocities around the edge.

Ghost values (beyond the grid along an axis transverse to the component): the boundary value
where the boundary cell's normal velocity points out of the box, zero where it points in (W's
zero inflow). Along the component's own axis no ghosts are needed (the faces include the two
boundary faces).

Deposit: the vector Gamma dl of a filament is spread with the kernel box (nearest face) along
the component's axis times the cell-centred hat (CIC) across. Because the compact difference
of the box is the derivative of the hat, the compact divergence of a deposited filament is
exactly K(x - a) - K(x - b), K the CIC hat in 3-D, when the line integral is exact: each
segment is cut where it crosses a cell-centre plane of any axis (there the box and the hats
change form) and each piece is integrated by Simpson's rule (its integrand is a product of two
linear weights, so the rule is exact).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from components.vtm._curl_kernels import _slope


@njit(cache=True, inline="always")
def _cl(i, n):
    return 0 if i < 0 else (n - 1 if i > n - 1 else i)


@njit(cache=True, inline="always")
def _vmean(v, a, i0, j0, k0, i1, j1, k1, nx, ny, nz):
    i0, i1 = _cl(i0, nx), _cl(i1, nx)
    j0, j1 = _cl(j0, ny), _cl(j1, ny)
    k0, k1 = _cl(k0, nz), _cl(k1, nz)
    return 0.125 * (v[a, i0, j0, k0] + v[a, i1, j0, k0] + v[a, i0, j1, k0] + v[a, i1, j1, k0]
                    + v[a, i0, j0, k1] + v[a, i1, j0, k1] + v[a, i0, j1, k1]
                    + v[a, i1, j1, k1])


@njit(cache=True, inline="always")
def _recon(qm2, qm1, q0, q1, u, lim):
    # MUSCL value at the edge between qm1 and q0 on the upwind side of u
    if u >= 0.0:
        return qm1 + 0.5 * _slope(qm1 - qm2, q0 - qm1, lim)
    return q0 - 0.5 * _slope(q0 - qm1, q1 - q0, lim)


@njit(cache=True, parallel=True)
def ghosted(W, c, v, P):
    """P: component c's face array W with two ghost layers on each side of the two axes
    transverse to c, filled by the ghost rule (module docstring) for the frozen velocity v.
    Index (a, b, d) of P is (a - 2, b, d - 2) of W for c = 1, and so on; the corners, which no
    reconstruction reads, are zero."""
    nx, ny, nz = v.shape[1], v.shape[2], v.shape[3]
    ox = 0 if c == 0 else 2
    oy = 0 if c == 1 else 2
    oz = 0 if c == 2 else 2
    mx, my, mz = W.shape
    P[...] = 0.0
    for i_ in prange(mx):
        i = np.int64(i_)
        for j in range(my):
            for k in range(mz):
                P[i + ox, j + oy, k + oz] = W[i, j, k]
    # ghost slabs: the boundary value where the boundary cell's normal velocity points out
    for i_ in prange(mx):
        i = np.int64(i_)
        for j in range(my):
            if oz:
                lo = v[2, _cl(i, nx), _cl(j, ny), 0] < 0.0
                hi = v[2, _cl(i, nx), _cl(j, ny), nz - 1] > 0.0
                for g in range(2):
                    P[i + ox, j + oy, g] = W[i, j, 0] if lo else 0.0
                    P[i + ox, j + oy, mz + 2 + g] = W[i, j, mz - 1] if hi else 0.0
        for k in range(mz):
            if oy:
                lo = v[1, _cl(i, nx), 0, _cl(k, nz)] < 0.0
                hi = v[1, _cl(i, nx), ny - 1, _cl(k, nz)] > 0.0
                for g in range(2):
                    P[i + ox, g, k + oz] = W[i, 0, k] if lo else 0.0
                    P[i + ox, my + 2 + g, k + oz] = W[i, my - 1, k] if hi else 0.0
    if ox:
        for j_ in prange(my):
            j = np.int64(j_)
            for k in range(mz):
                lo = v[0, 0, _cl(j, ny), _cl(k, nz)] < 0.0
                hi = v[0, nx - 1, _cl(j, ny), _cl(k, nz)] > 0.0
                for g in range(2):
                    P[g, j + oy, k + oz] = W[0, j, k] if lo else 0.0
                    P[mx + 2 + g, j + oy, k + oz] = W[mx - 1, j, k] if hi else 0.0


@njit(cache=True, parallel=True)
def edge_velocity(v, Vz, Vx, Vy):
    """The edge velocities the EMFs need, each the mean of the four cell velocities around the
    edge (clamped at the box faces): Vz (2, nx + 1, ny + 1, nz) v_x, v_y on the z-edges;
    Vx (2, nx, ny + 1, nz + 1) v_y, v_z on the x-edges; Vy (2, nx + 1, ny, nz + 1) v_z, v_x on
    the y-edges."""
    nx, ny, nz = v.shape[1], v.shape[2], v.shape[3]
    for fx_ in prange(nx + 1):
        fx = np.int64(fx_)
        for fy in range(ny + 1):
            for k in range(nz):
                Vz[0, fx, fy, k] = _vmean(v, 0, fx - 1, fy - 1, k, fx, fy, k, nx, ny, nz)
                Vz[1, fx, fy, k] = _vmean(v, 1, fx - 1, fy - 1, k, fx, fy, k, nx, ny, nz)
        for j in range(ny):
            for fz in range(nz + 1):
                Vy[0, fx, j, fz] = _vmean(v, 2, fx - 1, j, fz - 1, fx, j, fz, nx, ny, nz)
                Vy[1, fx, j, fz] = _vmean(v, 0, fx - 1, j, fz - 1, fx, j, fz, nx, ny, nz)
    for i_ in prange(nx):
        i = np.int64(i_)
        for fy in range(ny + 1):
            for fz in range(nz + 1):
                Vx[0, i, fy, fz] = _vmean(v, 1, i, fy - 1, fz - 1, i, fy, fz, nx, ny, nz)
                Vx[1, i, fy, fz] = _vmean(v, 2, i, fy - 1, fz - 1, i, fy, fz, nx, ny, nz)


@njit(cache=True, parallel=True)
def emf(Px, Py, Pz, Vz, Vx, Vy, lim, Gx, Gy, Gz):
    """G = v x omega on the edges (module docstring), from the ghosted faces (``ghosted``) and
    the edge velocities (``edge_velocity``)."""
    nx, ny, nz = Gx.shape[0], Gy.shape[1], Gz.shape[2]
    for fx_ in prange(nx + 1):
        fx = np.int64(fx_)
        for fy in range(ny + 1):
            for k in range(nz):
                vx = Vz[0, fx, fy, k]
                vy = Vz[1, fx, fy, k]
                qy = _recon(Py[fx, fy, k + 2], Py[fx + 1, fy, k + 2], Py[fx + 2, fy, k + 2],
                            Py[fx + 3, fy, k + 2], vx, lim)
                qx = _recon(Px[fx, fy, k + 2], Px[fx, fy + 1, k + 2], Px[fx, fy + 2, k + 2],
                            Px[fx, fy + 3, k + 2], vy, lim)
                Gz[fx, fy, k] = vx * qy - vy * qx
        for j in range(ny):
            for fz in range(nz + 1):
                vz = Vy[0, fx, j, fz]
                vx = Vy[1, fx, j, fz]
                qx = _recon(Px[fx, j + 2, fz], Px[fx, j + 2, fz + 1], Px[fx, j + 2, fz + 2],
                            Px[fx, j + 2, fz + 3], vz, lim)
                qz = _recon(Pz[fx, j + 2, fz], Pz[fx + 1, j + 2, fz], Pz[fx + 2, j + 2, fz],
                            Pz[fx + 3, j + 2, fz], vx, lim)
                Gy[fx, j, fz] = vz * qx - vx * qz
    for i_ in prange(nx):
        i = np.int64(i_)
        for fy in range(ny + 1):
            for fz in range(nz + 1):
                vy = Vx[0, i, fy, fz]
                vz = Vx[1, i, fy, fz]
                qz = _recon(Pz[i + 2, fy, fz], Pz[i + 2, fy + 1, fz], Pz[i + 2, fy + 2, fz],
                            Pz[i + 2, fy + 3, fz], vy, lim)
                qy = _recon(Py[i + 2, fy, fz], Py[i + 2, fy, fz + 1], Py[i + 2, fy, fz + 2],
                            Py[i + 2, fy, fz + 3], vz, lim)
                Gx[i, fy, fz] = vy * qz - vz * qy


@njit(cache=True, parallel=True)
def curl_rate(Gx, Gy, Gz, h, dWx, dWy, dWz):
    """d(omega)/dt = compact curl of G on the faces."""
    nx, ny, nz = dWz.shape[0], dWz.shape[1], dWx.shape[2]
    ih = 1.0 / h
    for fx_ in prange(nx + 1):
        fx = np.int64(fx_)
        for j in range(ny):
            for k in range(nz):
                dWx[fx, j, k] = ih * (Gz[fx, j + 1, k] - Gz[fx, j, k]
                                      - Gy[fx, j, k + 1] + Gy[fx, j, k])
    for i_ in prange(nx):
        i = np.int64(i_)
        for fy in range(ny + 1):
            for k in range(nz):
                dWy[i, fy, k] = ih * (Gx[i, fy, k + 1] - Gx[i, fy, k]
                                      - Gz[i + 1, fy, k] + Gz[i, fy, k])
        for j in range(ny):
            for fz in range(nz + 1):
                dWz[i, j, fz] = ih * (Gy[i + 1, j, fz] - Gy[i, j, fz]
                                      - Gx[i, j + 1, fz] + Gx[i, j, fz])


@njit(cache=True)
def _cell_coord(x, o, h, n):
    # cell-centre coordinate clamped to the outermost centres (the outer half cell folds onto
    # the face cells, as the CIC deposit does)
    return min(max((x - o) / h - 0.5, 0.0), n - 1.0)


@njit(cache=True)
def deposit(Wx, Wy, Wz, ox, oy, oz, h, a, b, gam, stats):
    """Add filaments a[s] -> b[s] of circulation gam[s] (module docstring). stats (5,)
    accumulates: lost vector moment (3), lost |Gamma| |dl|, deposited |Gamma| |dl| (pieces
    whose midpoint lies outside the grid box are lost)."""
    nx, ny, nz = Wz.shape[0], Wz.shape[1], Wy.shape[2]
    o = np.array([ox, oy, oz])
    n = np.array([nx, ny, nz])
    up = o + h * n
    inv_vol = 1.0 / (h * h * h)
    wts = np.array([1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0])
    pts = np.empty((3, 3))
    for s in range(a.shape[0]):
        g = gam[s]
        if g == 0.0:
            continue
        p = a[s]
        d = b[s] - p
        # where the segment crosses the cell-centre planes o + (m + 1/2) h of each axis
        cuts = [0.0, 1.0]
        for ax in range(3):
            if d[ax] == 0.0:
                continue
            u0 = (p[ax] - o[ax]) / h - 0.5
            u1 = u0 + d[ax] / h
            lo, hi = min(u0, u1), max(u0, u1)
            m = np.floor(lo) + 1.0
            while m < hi:
                cuts.append((m - u0) / (u1 - u0))
                m += 1.0
        ts = np.sort(np.array(cuts))
        for e in range(ts.shape[0] - 1):
            t0, t1 = ts[e], ts[e + 1]
            if t1 - t0 <= 1e-14:
                continue
            for r in range(3):
                tr = t0 + 0.5 * r * (t1 - t0)
                for ax in range(3):
                    pts[r, ax] = p[ax] + tr * d[ax]
            dl = (t1 - t0) * d
            piece_abs = abs(g) * np.sqrt(dl[0] ** 2 + dl[1] ** 2 + dl[2] ** 2)
            outside = False
            for ax in range(3):
                if pts[1, ax] < o[ax] or pts[1, ax] > up[ax]:
                    outside = True
            if outside:
                for ax in range(3):
                    stats[ax] += g * dl[ax]
                stats[3] += piece_abs
                continue
            stats[4] += piece_abs
            for c in range(3):
                if dl[c] == 0.0:
                    continue
                f = int(np.floor((pts[1, c] - o[c]) / h + 0.5))   # nearest face along c
                f = min(max(f, 0), n[c])
                t1a = (c + 1) % 3
                t2a = (c + 2) % 3
                i1 = min(int(_cell_coord(pts[1, t1a], o[t1a], h, n[t1a])), n[t1a] - 2)
                i2 = min(int(_cell_coord(pts[1, t2a], o[t2a], h, n[t2a])), n[t2a] - 2)
                for r in range(3):
                    fa = min(max(_cell_coord(pts[r, t1a], o[t1a], h, n[t1a]) - i1, 0.0), 1.0)
                    fb = min(max(_cell_coord(pts[r, t2a], o[t2a], h, n[t2a]) - i2, 0.0), 1.0)
                    val = g * dl[c] * inv_vol * wts[r]
                    for da in range(2):
                        wa = fa if da == 1 else 1.0 - fa
                        for db in range(2):
                            wb = fb if db == 1 else 1.0 - fb
                            w = val * wa * wb
                            ja = i1 + da
                            jb = i2 + db
                            if c == 0:
                                Wx[f, ja, jb] += w
                            elif c == 1:
                                Wy[jb, f, ja] += w
                            else:
                                Wz[ja, jb, f] += w
