"""Biot-Savart velocity of cell vorticity at points: direct summation and a two-level treecode
(components/vtm).

``velocity_at``: the velocity of omega anywhere: interpolation of the solved velocity inside the
box, Biot-Savart summation over the cells outside it (the field outside the grid is not zero,
and no extrapolation is trusted there), accelerated by the treecode (``theta``)
(docs/wake_velocity.md).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.special import erf

from components.vtm._checks import check_field, check_points
from components.vtm.grid import Grid
from components.vtm.interpolation import interpolate


@numba.njit(cache=True)
def _element_factor(r2, sigma, c_small, c_q):
    """q(|r|/sigma) / |r|^3 for a Gaussian-cored element (sigma > 0), 1/|r|^3 for a point element
    (sigma = 0; 0 at r = 0, the self term of a cell on its own centre)."""
    if sigma > 0.0:
        r = math.sqrt(r2)
        s = r / sigma
        if s < 1e-3:
            return c_small * (1.0 - 0.6 * s * s) / (sigma * sigma * sigma)
        if s > 6.0:
            return 1.0 / (r2 * r)
        return (math.erf(s) - c_q * s * math.exp(-s * s)) / (r2 * r)
    if r2 == 0.0:
        return 0.0
    return 1.0 / (r2 * math.sqrt(r2))


@numba.njit(cache=True, parallel=True)
def _biot_savart_kernel(src_x, src_w, points, sigma, out):
    """u(x) = sum_j (w_j x r) q(|r|/sigma) / (4 pi |r|^3), r = x - x_j, w_j = h^3 omega_j;
    q = erf(s) - 2/sqrt(pi) s exp(-s^2) is the Gaussian-blob mass fraction (q -> 1 beyond 3 sigma).
    """
    inv4pi = 1.0 / (4.0 * math.pi)
    c_small = 4.0 / (3.0 * math.sqrt(math.pi))
    c_q = 2.0 / math.sqrt(math.pi)
    for p in numba.prange(points.shape[0]):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for j in range(src_x.shape[0]):
            rx = x - src_x[j, 0]
            ry = y - src_x[j, 1]
            rz = z - src_x[j, 2]
            f = _element_factor(rx * rx + ry * ry + rz * rz, sigma, c_small, c_q)
            wx, wy, wz = src_w[j, 0], src_w[j, 1], src_w[j, 2]
            ux += f * (wy * rz - wz * ry)
            uy += f * (wz * rx - wx * rz)
            uz += f * (wx * ry - wy * rx)
        out[p, 0] = ux * inv4pi
        out[p, 1] = uy * inv4pi
        out[p, 2] = uz * inv4pi


@numba.njit(cache=True)
def _add_expansion(u, r, S, M, Q, b, F, dF, ddF):
    """u += the block's Biot-Savart velocity (without 1/4 pi) at offset r from its centre,
    expanded to second moments: with F_k = r_k / r^3 = -d_k (1/r),
    u = S x F - M_.e x d_e F + 1/2 Q_.ef x d_e d_f F."""
    r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    dist = math.sqrt(r2)
    inv_r2 = 1.0 / r2
    inv_r3 = inv_r2 / dist
    inv_r5 = inv_r3 * inv_r2
    inv_r7 = inv_r5 * inv_r2
    for k in range(3):
        F[k] = r[k] * inv_r3
    # d_e F_k = delta_ek / r^3 - 3 r_e r_k / r^5
    for e in range(3):
        for k in range(3):
            dF[e, k] = (inv_r3 if e == k else 0.0) - 3.0 * r[e] * r[k] * inv_r5
    # d_e d_f F_k = 15 r_e r_f r_k / r^7 - 3 (delta_ef r_k + delta_ek r_f + delta_fk r_e) / r^5
    for e in range(3):
        for f in range(3):
            for k in range(3):
                t = 15.0 * r[e] * r[f] * r[k] * inv_r7
                if e == f:
                    t -= 3.0 * r[k] * inv_r5
                if e == k:
                    t -= 3.0 * r[f] * inv_r5
                if f == k:
                    t -= 3.0 * r[e] * inv_r5
                ddF[e, f, k] = t
    sx, sy, sz = S[b, 0], S[b, 1], S[b, 2]
    u[0] += sy * F[2] - sz * F[1]
    u[1] += sz * F[0] - sx * F[2]
    u[2] += sx * F[1] - sy * F[0]
    for e in range(3):
        mx, my, mz = M[b, 0, e], M[b, 1, e], M[b, 2, e]
        u[0] -= my * dF[e, 2] - mz * dF[e, 1]
        u[1] -= mz * dF[e, 0] - mx * dF[e, 2]
        u[2] -= mx * dF[e, 1] - my * dF[e, 0]
        for f in range(3):
            qx, qy, qz = Q[b, 0, e, f], Q[b, 1, e, f], Q[b, 2, e, f]
            u[0] += 0.5 * (qy * ddF[e, f, 2] - qz * ddF[e, f, 1])
            u[1] += 0.5 * (qz * ddF[e, f, 0] - qx * ddF[e, f, 2])
            u[2] += 0.5 * (qx * ddF[e, f, 1] - qy * ddF[e, f, 0])


@numba.njit(cache=True)
def _is_far(r, rad, sigma, theta):
    dist = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    return dist * theta > rad and dist > rad + 6.0 * sigma


@numba.njit(cache=True, parallel=True)
def _treecode_kernel(src_x, src_w, cell_start, blk_c, blk_S, blk_M, blk_Q, blk_rad,
                     blk_start, sup_c, sup_S, sup_M, sup_Q, sup_rad, points, sigma, theta, out):
    """Two-level treecode: a super-block (or block) whose distance exceeds radius / theta and
    radius + 6 sigma is replaced by its second-moment expansion (remainder O(theta^3) of its
    strength), else it is opened; cells of opened blocks are summed directly."""
    inv4pi = 1.0 / (4.0 * math.pi)
    c_small = 4.0 / (3.0 * math.sqrt(math.pi))
    c_q = 2.0 / math.sqrt(math.pi)
    for p in numba.prange(points.shape[0]):
        u = np.zeros(3)
        r = np.empty(3)
        F = np.empty(3)
        dF = np.empty((3, 3))
        ddF = np.empty((3, 3, 3))
        for g in range(sup_c.shape[0]):
            for k in range(3):
                r[k] = points[p, k] - sup_c[g, k]
            if _is_far(r, sup_rad[g], sigma, theta):
                _add_expansion(u, r, sup_S, sup_M, sup_Q, g, F, dF, ddF)
                continue
            for b in range(blk_start[g], blk_start[g + 1]):
                for k in range(3):
                    r[k] = points[p, k] - blk_c[b, k]
                if _is_far(r, blk_rad[b], sigma, theta):
                    _add_expansion(u, r, blk_S, blk_M, blk_Q, b, F, dF, ddF)
                    continue
                for j in range(cell_start[b], cell_start[b + 1]):
                    rx = points[p, 0] - src_x[j, 0]
                    ry = points[p, 1] - src_x[j, 1]
                    rz = points[p, 2] - src_x[j, 2]
                    fac = _element_factor(rx * rx + ry * ry + rz * rz, sigma, c_small, c_q)
                    wx, wy, wz = src_w[j, 0], src_w[j, 1], src_w[j, 2]
                    u[0] += fac * (wy * rz - wz * ry)
                    u[1] += fac * (wz * rx - wx * rz)
                    u[2] += fac * (wx * ry - wy * rx)
        out[p, 0] = u[0] * inv4pi
        out[p, 1] = u[1] * inv4pi
        out[p, 2] = u[2] * inv4pi


@numba.njit(cache=True)
def _moments(src_x, src_w, j0, j1, c, S, M, Q, rad, g):
    """Centre (mean position of sources j0..j1-1), strength S_a = sum w_a, moments
    M_ae = sum w_a d_e, Q_aef = sum w_a d_e d_f (d = x_j - c) and radius of group g."""
    for k in range(3):
        acc = 0.0
        for j in range(j0, j1):
            acc += src_x[j, k]
        c[g, k] = acc / (j1 - j0)
    for j in range(j0, j1):
        d0 = src_x[j, 0] - c[g, 0]
        d1 = src_x[j, 1] - c[g, 1]
        d2 = src_x[j, 2] - c[g, 2]
        rad[g] = max(rad[g], math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
        d = (d0, d1, d2)
        for a in range(3):
            w = src_w[j, a]
            S[g, a] += w
            for e in range(3):
                M[g, a, e] += w * d[e]
                for f in range(3):
                    Q[g, a, e, f] += w * d[e] * d[f]


@numba.njit(cache=True)
def _build_tree(omega, ox, oy, oz, h, b):
    """Sources (centres, h^3 omega) of the nonzero cells ordered by super-block ((4b)^3 cells)
    and block (b^3 cells), with each group's offsets, centre, moments and radius."""
    nx, ny, nz = omega.shape[1], omega.shape[2], omega.shape[3]
    vol = h * h * h
    n = nx * ny * nz
    nbx, nby, nbz = -(-nx // b), -(-ny // b), -(-nz // b)
    nblk_max = nbx * nby * nbz
    bs = 4 * b
    nsx, nsy, nsz = -(-nx // bs), -(-ny // bs), -(-nz // bs)
    nsup_max = nsx * nsy * nsz
    src_x = np.empty((n, 3))
    src_w = np.empty((n, 3))
    cell_start = np.zeros(nblk_max + 1, dtype=np.int64)
    blk_start = np.zeros(nsup_max + 1, dtype=np.int64)
    blk_c = np.zeros((nblk_max, 3))
    blk_S = np.zeros((nblk_max, 3))
    blk_M = np.zeros((nblk_max, 3, 3))
    blk_Q = np.zeros((nblk_max, 3, 3, 3))
    blk_rad = np.zeros(nblk_max)
    sup_c = np.zeros((nsup_max, 3))
    sup_S = np.zeros((nsup_max, 3))
    sup_M = np.zeros((nsup_max, 3, 3))
    sup_Q = np.zeros((nsup_max, 3, 3, 3))
    sup_rad = np.zeros(nsup_max)
    ncell = 0
    nblk = 0
    nsup = 0
    for si in range(nsx):
        for sj in range(nsy):
            for sk in range(nsz):
                sup_cell0 = ncell
                sup_blk0 = nblk
                for bi in range(si * 4, min(si * 4 + 4, nbx)):
                    for bj in range(sj * 4, min(sj * 4 + 4, nby)):
                        for bk in range(sk * 4, min(sk * 4 + 4, nbz)):
                            blk_cell0 = ncell
                            for i in range(bi * b, min(bi * b + b, nx)):
                                for j in range(bj * b, min(bj * b + b, ny)):
                                    for k in range(bk * b, min(bk * b + b, nz)):
                                        w0 = omega[0, i, j, k]
                                        w1 = omega[1, i, j, k]
                                        w2 = omega[2, i, j, k]
                                        if w0 == 0.0 and w1 == 0.0 and w2 == 0.0:
                                            continue
                                        src_x[ncell, 0] = ox + (i + 0.5) * h
                                        src_x[ncell, 1] = oy + (j + 0.5) * h
                                        src_x[ncell, 2] = oz + (k + 0.5) * h
                                        src_w[ncell, 0] = w0 * vol
                                        src_w[ncell, 1] = w1 * vol
                                        src_w[ncell, 2] = w2 * vol
                                        ncell += 1
                            if ncell > blk_cell0:
                                _moments(src_x, src_w, blk_cell0, ncell, blk_c, blk_S, blk_M,
                                         blk_Q, blk_rad, nblk)
                                nblk += 1
                                cell_start[nblk] = ncell
                if nblk > sup_blk0:
                    _moments(src_x, src_w, sup_cell0, ncell, sup_c, sup_S, sup_M, sup_Q,
                             sup_rad, nsup)
                    nsup += 1
                    blk_start[nsup] = nblk
    return (src_x[:ncell], src_w[:ncell], cell_start[:nblk + 1], blk_c[:nblk], blk_S[:nblk],
            blk_M[:nblk], blk_Q[:nblk], blk_rad[:nblk], blk_start[:nsup + 1], sup_c[:nsup],
            sup_S[:nsup], sup_M[:nsup], sup_Q[:nsup], sup_rad[:nsup])


def induced_velocity_direct(omega: np.ndarray, grid: Grid, points: np.ndarray,
                            smoothing: float = 1.0, theta: float = 0.0,
                            block: int = 4) -> np.ndarray:
    """Velocity (n, 3) at points induced by the cell vorticity omega, by direct summation.

    Each cell is a vortex element of strength h^3 omega at its centre with a Gaussian core of
    radius ``smoothing * h`` (smoothing=0: the singular point kernel, self term skipped). The core
    changes the velocity by less than 2e-15 relative at 6 core radii from every vorticity-bearing
    cell, so at points a few cells outside the grid this is the free-space (midpoint-rule)
    velocity of the grid's vorticity. Cells with zero vorticity are skipped.

    theta = 0 (default): exact sum, cost O(n_points * n_nonzero_cells), parallel over points.
    theta > 0: a two-level treecode. Blocks of block^3 cells and super-blocks of (4 block)^3
    cells seen from a distance d > radius / theta (and beyond the cores) are replaced by their
    Taylor expansion to second moments: relative error O(theta^3) of their contribution, and in
    practice far less (measured in tests/wake/test_fields.py); cost O(n_points * (n_super +
    opened blocks + cells of blocks opened)).
    """
    if not (np.isfinite(smoothing) and smoothing >= 0.0):
        raise ValueError(f"induced_velocity_direct: smoothing={smoothing!r} must be >= 0")
    if not (np.isfinite(theta) and 0.0 <= theta < 1.0):
        raise ValueError(f"induced_velocity_direct: theta={theta!r} must be in [0, 1)")
    if int(block) < 1:
        raise ValueError(f"induced_velocity_direct: block={block!r} must be >= 1")
    omega = check_field(omega, grid, "induced_velocity_direct")
    pts = check_points(points, "induced_velocity_direct")
    out = np.zeros((pts.shape[0], 3))
    sigma = float(smoothing) * grid.h
    if theta == 0.0:
        flat = omega.reshape(3, -1)
        nz_idx = np.flatnonzero(np.any(flat != 0.0, axis=0))
        if nz_idx.size == 0:
            return out
        centres = grid.centres().reshape(3, -1)
        src_x = np.ascontiguousarray(centres[:, nz_idx].T)
        src_w = np.ascontiguousarray(flat[:, nz_idx].T) * grid.cell_volume
        _biot_savart_kernel(src_x, src_w, pts, sigma, out)
        return out
    tree = _build_tree(omega, *grid.origin, grid.h, int(block))
    if tree[0].shape[0] == 0:
        return out
    _treecode_kernel(*tree, pts, sigma, float(theta), out)
    return out


def velocity_at(velocity: np.ndarray, omega: np.ndarray, grid: Grid,
                points: np.ndarray, theta: float = 0.15) -> np.ndarray:
    """The free-space velocity of omega at arbitrary points (n, 3): ``interpolate(velocity)``
    inside the grid box, ``induced_velocity_direct(omega, theta=theta)`` outside it (theta=0:
    exact summation; the default 0.15 keeps the treecode error below ~4e-4 relative, measured)."""
    pts = check_points(points, "velocity_at")
    out = interpolate(velocity, grid, pts)
    outside = ~grid.contains(pts)
    if np.any(outside):
        out[outside] = induced_velocity_direct(omega, grid, pts[outside], theta=theta)
    return out



# -- scalar potential: the streamfunction quadrature at points (the Dirichlet boundary) ----

def _multi_indices(order: int):
    """Multi-indices k = (k1, k2, k3), |k| <= order, graded by |k|, with the tables the
    Taylor recurrence and the moment shift need: the flat index of k - e_i and k - 2 e_i
    (-1 if negative), and idx3[k1, k2, k3]."""
    ks = [(a, b, n - a - b) for n in range(order + 1) for a in range(n, -1, -1)
          for b in range(n - a, -1, -1)]
    idx3 = -np.ones((order + 1,) * 3, dtype=np.int64)
    for t, k in enumerate(ks):
        idx3[k] = t
    ks = np.array(ks, dtype=np.int64)
    m1 = -np.ones((len(ks), 3), dtype=np.int64)
    m2 = -np.ones((len(ks), 3), dtype=np.int64)
    for t, k in enumerate(ks):
        for i in range(3):
            if k[i] >= 1:
                m1[t, i] = idx3[tuple(k - np.eye(3, dtype=np.int64)[i])]
            if k[i] >= 2:
                m2[t, i] = idx3[tuple(k - 2 * np.eye(3, dtype=np.int64)[i])]
    return ks, m1, m2, idx3


@numba.njit(cache=True)
def _leaf_moments(omega, ox, oy, oz, h, b, ks, nbx, nby, nbz, cen, rad, mom, nonzero):
    """Centres, radii, moments m_k = sum_j w_j (x_j - c)^k (w_j = omega_j, the h^3 applied at
    the end) and nonzero flags of the leaf blocks (b^3 cells; geometric centres)."""
    nx, ny, nz = omega.shape[1], omega.shape[2], omega.shape[3]
    nt = ks.shape[0]
    p = 0
    for t in range(nt):
        p = max(p, ks[t, 0] + ks[t, 1] + ks[t, 2])
    px = np.empty(p + 1)
    py = np.empty(p + 1)
    pz = np.empty(p + 1)
    for bi in range(nbx):
        for bj in range(nby):
            for bk in range(nbz):
                g = (bi * nby + bj) * nbz + bk
                i0, i1 = bi * b, min(bi * b + b, nx)
                j0, j1 = bj * b, min(bj * b + b, ny)
                k0, k1 = bk * b, min(bk * b + b, nz)
                cx = ox + 0.5 * h * (i0 + i1)
                cy = oy + 0.5 * h * (j0 + j1)
                cz = oz + 0.5 * h * (k0 + k1)
                cen[g, 0], cen[g, 1], cen[g, 2] = cx, cy, cz
                rad[g] = 0.5 * h * math.sqrt((i1 - i0 - 1) ** 2 + (j1 - j0 - 1) ** 2
                                             + (k1 - k0 - 1) ** 2)
                for i in range(i0, i1):
                    dx = ox + (i + 0.5) * h - cx
                    for j in range(j0, j1):
                        dy = oy + (j + 0.5) * h - cy
                        for k in range(k0, k1):
                            w0 = omega[0, i, j, k]
                            w1 = omega[1, i, j, k]
                            w2 = omega[2, i, j, k]
                            if w0 == 0.0 and w1 == 0.0 and w2 == 0.0:
                                continue
                            nonzero[g] = True
                            dz = oz + (k + 0.5) * h - cz
                            px[0] = py[0] = pz[0] = 1.0
                            for e in range(1, p + 1):
                                px[e] = px[e - 1] * dx
                                py[e] = py[e - 1] * dy
                                pz[e] = pz[e - 1] * dz
                            for t in range(nt):
                                f = px[ks[t, 0]] * py[ks[t, 1]] * pz[ks[t, 2]]
                                mom[g, 0, t] += w0 * f
                                mom[g, 1, t] += w1 * f
                                mom[g, 2, t] += w2 * f


@numba.njit(cache=True)
def _parent_moments(ccen, crad, cmom, cnz, cn, pn, h, ks, idx3, binom, cen, rad, mom, nonzero):
    """Moments of the parent blocks (2^3 children each) about their geometric centres, by the
    binomial shift m_k(P) = sum_{l <= k} C(k, l) m_l(child) (c_child - c_P)^(k - l); the
    parent's radius bounds its children's spheres."""
    nt = ks.shape[0]
    p = idx3.shape[0] - 1
    dpx = np.empty(p + 1)
    dpy = np.empty(p + 1)
    dpz = np.empty(p + 1)
    for I in range(pn[0]):
        for J in range(pn[1]):
            for K in range(pn[2]):
                g = (I * pn[1] + J) * pn[2] + K
                # geometric centre of the parent = mean of the extreme child centres
                lo = np.empty(3)
                hi = np.empty(3)
                first = True
                for a in range(2 * I, min(2 * I + 2, cn[0])):
                    for b_ in range(2 * J, min(2 * J + 2, cn[1])):
                        for c in range(2 * K, min(2 * K + 2, cn[2])):
                            q = (a * cn[1] + b_) * cn[2] + c
                            for e in range(3):
                                if first:
                                    lo[e] = ccen[q, e]
                                    hi[e] = ccen[q, e]
                                else:
                                    lo[e] = min(lo[e], ccen[q, e])
                                    hi[e] = max(hi[e], ccen[q, e])
                            first = False
                for e in range(3):
                    cen[g, e] = 0.5 * (lo[e] + hi[e])
                for a in range(2 * I, min(2 * I + 2, cn[0])):
                    for b_ in range(2 * J, min(2 * J + 2, cn[1])):
                        for c in range(2 * K, min(2 * K + 2, cn[2])):
                            q = (a * cn[1] + b_) * cn[2] + c
                            dx = ccen[q, 0] - cen[g, 0]
                            dy = ccen[q, 1] - cen[g, 1]
                            dz = ccen[q, 2] - cen[g, 2]
                            rad[g] = max(rad[g], math.sqrt(dx * dx + dy * dy + dz * dz)
                                         + crad[q])
                            if not cnz[q]:
                                continue
                            nonzero[g] = True
                            dpx[0] = dpy[0] = dpz[0] = 1.0
                            for e in range(1, p + 1):
                                dpx[e] = dpx[e - 1] * dx
                                dpy[e] = dpy[e - 1] * dy
                                dpz[e] = dpz[e - 1] * dz
                            for t in range(nt):
                                k1, k2, k3 = ks[t, 0], ks[t, 1], ks[t, 2]
                                for l1 in range(k1 + 1):
                                    f1 = binom[k1, l1] * dpx[k1 - l1]
                                    for l2 in range(k2 + 1):
                                        f2 = f1 * binom[k2, l2] * dpy[k2 - l2]
                                        for l3 in range(k3 + 1):
                                            f = f2 * binom[k3, l3] * dpz[k3 - l3]
                                            s = idx3[l1, l2, l3]
                                            mom[g, 0, t] += f * cmom[q, 0, s]
                                            mom[g, 1, t] += f * cmom[q, 1, s]
                                            mom[g, 2, t] += f * cmom[q, 2, s]


@numba.njit(cache=True, inline="always")
def _potential_one(x, y, z, omega, ox, oy, oz, h, b, ks, m1, m2, level_off, level_n, cen, rad,
                   mom, nonzero, theta2, out_p):
    """sum_j omega_j / |x - x_j| (3 components) at one point: a block seen from beyond
    radius / theta is replaced by its Taylor expansion (Duan & Krasny's recurrence for the
    coefficients of 1/|x - y| about the block centre), else opened; leaf blocks opened are
    summed directly."""
    nt = ks.shape[0]
    nlev = level_n.shape[0]
    nx, ny, nz = omega.shape[1], omega.shape[2], omega.shape[3]
    coef = np.empty(nt)
    stack_l = np.empty(8 * nlev + 8, dtype=np.int64)
    stack_i = np.empty(8 * nlev + 8, dtype=np.int64)
    u0 = 0.0
    u1 = 0.0
    u2 = 0.0
    top = nlev - 1
    sp = 0
    for g in range(level_n[top, 0] * level_n[top, 1] * level_n[top, 2]):
        stack_l[sp] = top
        stack_i[sp] = g
        sp += 1
    while sp > 0:
        sp -= 1
        lev = stack_l[sp]
        g = stack_i[sp]
        q = level_off[lev] + g
        if not nonzero[q]:
            continue
        dx = x - cen[q, 0]
        dy = y - cen[q, 1]
        dz = z - cen[q, 2]
        r2 = dx * dx + dy * dy + dz * dz
        if r2 * theta2 > rad[q] * rad[q]:
            inv_r2 = 1.0 / r2
            coef[0] = math.sqrt(inv_r2)
            s0 = coef[0] * mom[q, 0, 0]
            s1 = coef[0] * mom[q, 1, 0]
            s2 = coef[0] * mom[q, 2, 0]
            for t in range(1, nt):
                n = ks[t, 0] + ks[t, 1] + ks[t, 2]
                acc = 0.0
                a = m1[t, 0]
                if a >= 0:
                    acc += dx * coef[a]
                a = m1[t, 1]
                if a >= 0:
                    acc += dy * coef[a]
                a = m1[t, 2]
                if a >= 0:
                    acc += dz * coef[a]
                acc *= 2 * n - 1
                acc2 = 0.0
                for i in range(3):
                    a = m2[t, i]
                    if a >= 0:
                        acc2 += coef[a]
                c = (acc - (n - 1) * acc2) * inv_r2 / n
                coef[t] = c
                s0 += c * mom[q, 0, t]
                s1 += c * mom[q, 1, t]
                s2 += c * mom[q, 2, t]
            u0 += s0
            u1 += s1
            u2 += s2
            continue
        if lev == 0:
            nb1, nb2 = level_n[0, 1], level_n[0, 2]
            bi = g // (nb1 * nb2)
            bj = (g // nb2) % nb1
            bk = g % nb2
            for i in range(bi * b, min(bi * b + b, nx)):
                rx = x - (ox + (i + 0.5) * h)
                for j in range(bj * b, min(bj * b + b, ny)):
                    ry = y - (oy + (j + 0.5) * h)
                    for k in range(bk * b, min(bk * b + b, nz)):
                        rz = z - (oz + (k + 0.5) * h)
                        d2 = rx * rx + ry * ry + rz * rz
                        if d2 == 0.0:
                            continue
                        f = 1.0 / math.sqrt(d2)
                        u0 += f * omega[0, i, j, k]
                        u1 += f * omega[1, i, j, k]
                        u2 += f * omega[2, i, j, k]
            continue
        cn0, cn1, cn2 = level_n[lev - 1, 0], level_n[lev - 1, 1], level_n[lev - 1, 2]
        pn1, pn2 = level_n[lev, 1], level_n[lev, 2]
        I = g // (pn1 * pn2)
        J = (g // pn2) % pn1
        K = g % pn2
        for a in range(2 * I, min(2 * I + 2, cn0)):
            for b_ in range(2 * J, min(2 * J + 2, cn1)):
                for c in range(2 * K, min(2 * K + 2, cn2)):
                    stack_l[sp] = lev - 1
                    stack_i[sp] = (a * cn1 + b_) * cn2 + c
                    sp += 1
    out_p[0] = u0
    out_p[1] = u1
    out_p[2] = u2


@numba.njit(cache=True, parallel=True)
def _potential_kernel(points, omega, ox, oy, oz, h, b, ks, m1, m2, level_off, level_n, cen, rad,
                      mom, nonzero, theta2, scale, out):
    for p in numba.prange(points.shape[0]):
        _potential_one(points[p, 0], points[p, 1], points[p, 2], omega, ox, oy, oz, h, b, ks,
                       m1, m2, level_off, level_n, cen, rad, mom, nonzero, theta2, out[p])
        for c in range(3):
            out[p, c] *= scale


@numba.njit(cache=True)
def _potential_kernel_serial(points, omega, ox, oy, oz, h, b, ks, m1, m2, level_off, level_n,
                             cen, rad, mom, nonzero, theta2, scale, out):
    for p in range(points.shape[0]):
        _potential_one(points[p, 0], points[p, 1], points[p, 2], omega, ox, oy, oz, h, b, ks,
                       m1, m2, level_off, level_n, cen, rad, mom, nonzero, theta2, out[p])
        for c in range(3):
            out[p, c] *= scale


class PotentialTree:
    """The free-space quadrature potential ``psi(x) = h^3 sum_j omega_j / (4 pi |x - x_j|)`` of
    cell vorticity at points that are not cell centres (the Dirichlet velocity solve's boundary
    values, components/vtm/velocity.py), by an octree treecode.

    Leaf blocks of ``block^3`` cells, parents of 2^3 children up to one block over the grid; a
    block whose centre is farther than its radius / theta from the point is replaced by its
    Cartesian Taylor expansion to ``order`` (moments about the block's geometric centre, the
    coefficients of 1/|x - y| by the recurrence of Duan & Krasny 2001), else it is opened, and an
    opened leaf is summed exactly. Truncation error of an expanded block ~ theta^(order + 1) of
    its share. theta = 0: the exact sum. The tree layout depends on the grid only; the moments
    are recomputed on every call (one pass over the cells and a shift per level).
    """

    def __init__(self, grid: Grid, theta: float = 0.3, order: int = 6, block: int = 4):
        if not (np.isfinite(theta) and 0.0 <= theta < 1.0):
            raise ValueError(f"PotentialTree: theta={theta!r} must be in [0, 1)")
        if not (0 <= int(order) <= 12):
            raise ValueError(f"PotentialTree: order={order!r} must be in 0 .. 12")
        if int(block) < 1:
            raise ValueError(f"PotentialTree: block={block!r} must be >= 1")
        self.grid, self.theta, self.order, self.block = grid, float(theta), int(order), int(block)
        self._ks, self._m1, self._m2, self._idx3 = _multi_indices(self.order)
        p = self.order
        self._binom = np.array([[math.comb(n, k) if k <= n else 0 for k in range(p + 1)]
                                for n in range(p + 1)], dtype=np.float64)
        n = np.array([-(-s // self.block) for s in grid.shape], dtype=np.int64)
        levels = [n]
        while np.any(levels[-1] > 1):
            levels.append(-(-levels[-1] // 2))
        self._level_n = np.array(levels, dtype=np.int64)
        counts = np.prod(self._level_n, axis=1)
        self._level_off = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

    def __call__(self, omega: np.ndarray, points: np.ndarray, threads: int = 1) -> np.ndarray:
        """psi at points (n, 3) -> (n, 3), omega (3, nx, ny, nz) float64 C-contiguous."""
        g = self.grid
        nt = self._ks.shape[0]
        total = int(self._level_off[-1])
        cen = np.zeros((total, 3))
        rad = np.zeros(total)
        mom = np.zeros((total, 3, nt))
        nonzero = np.zeros(total, dtype=np.bool_)
        ln, lo = self._level_n, self._level_off
        _leaf_moments(omega, *g.origin, g.h, self.block, self._ks, ln[0, 0], ln[0, 1], ln[0, 2],
                      cen[:lo[1]], rad[:lo[1]], mom[:lo[1]], nonzero[:lo[1]])
        for lev in range(1, ln.shape[0]):
            a, b, c = lo[lev - 1], lo[lev], lo[lev + 1]
            _parent_moments(cen[a:b], rad[a:b], mom[a:b], nonzero[a:b], ln[lev - 1], ln[lev],
                            g.h, self._ks, self._idx3, self._binom, cen[b:c], rad[b:c],
                            mom[b:c], nonzero[b:c])
        out = np.empty((points.shape[0], 3))
        kern = _potential_kernel if threads > 1 else _potential_kernel_serial
        theta2 = self.theta * self.theta
        kern(points, omega, *g.origin, g.h, self.block, self._ks, self._m1, self._m2, lo,
             ln, cen, rad, mom, nonzero, theta2, g.h ** 3 / (4.0 * math.pi), out)
        return out
def filament_elements(a: np.ndarray, b: np.ndarray, gamma: np.ndarray,
                      max_piece: float) -> tuple[np.ndarray, np.ndarray]:
    """Straight vortex filaments a[m] -> b[m] with circulation gamma[m] as vortex elements:
    each cut into pieces at most max_piece long, each an element of strength gamma (b - a) /
    pieces at its midpoint. Returns (src_x, src_w), each (n_elements, 3)."""
    a = np.asarray(a, dtype=float).reshape(-1, 3)
    b = np.asarray(b, dtype=float).reshape(-1, 3)
    g = np.asarray(gamma, dtype=float).ravel()
    if not max_piece > 0.0:
        raise ValueError(f"filament_elements: max_piece={max_piece!r} must be positive")
    if not (a.shape == b.shape and a.shape[0] == g.size):
        raise ValueError(f"filament_elements: a {a.shape}, b {b.shape} and gamma {g.shape} "
                         "must describe the same filaments")
    d = b - a
    m = np.maximum(1, np.ceil(np.linalg.norm(d, axis=1) / max_piece)).astype(int)
    idx = np.repeat(np.arange(g.size), m)
    start = np.repeat(np.cumsum(m) - m, m)
    frac = (np.arange(idx.size) - start + 0.5) / m[idx]
    src_x = a[idx] + frac[:, None] * d[idx]
    src_w = d[idx] * (g[idx] / m[idx])[:, None]
    return np.ascontiguousarray(src_x), np.ascontiguousarray(src_w)


def filament_velocity(a: np.ndarray, b: np.ndarray, gamma: np.ndarray, points: np.ndarray,
                      sigma: float, max_piece: float, parallel: bool = False) -> np.ndarray:
    """Velocity (n, 3) at points of straight vortex filaments a[m] -> b[m] with circulation
    gamma[m]: the Gaussian-cored elements of ``filament_elements`` (core radius sigma > 0; the
    element kernel of induced_velocity_direct). W uses it for the other blades' bound vortices
    at a blade's probes (components/wake/component.py); ``parallel``: the threaded element
    kernel, for many filaments (components/rotor/rigid_wake.py)."""
    pts = check_points(points, "filament_velocity")
    if not (sigma > 0.0 and max_piece > 0.0):
        raise ValueError(f"filament_velocity: sigma={sigma!r} and max_piece={max_piece!r} "
                         "must be positive")
    out = np.zeros((pts.shape[0], 3))
    g = np.asarray(gamma, dtype=float).ravel()
    if g.size == 0 or not np.any(g):
        return out
    src_x, src_w = filament_elements(a, b, g, max_piece)
    if parallel:
        _biot_savart_kernel(src_x, src_w, np.ascontiguousarray(pts), float(sigma), out)
        return out
    # numpy, not the prange kernel: W calls this every step, also from an FMU's worker thread
    # (components.common.threads), and the few hundred elements need no threads. The element
    # kernel is _element_factor's.
    r = pts[:, None, :] - src_x[None, :, :]
    r2 = np.sum(r * r, axis=2)
    rr = np.sqrt(r2)
    sv = rr / sigma
    small = sv < 1e-3
    safe = np.where(small, 1.0, r2 * rr)
    fac = (erf(sv) - 2.0 / math.sqrt(math.pi) * sv * np.exp(-sv * sv)) / safe
    fac = np.where(small, 4.0 / (3.0 * math.sqrt(math.pi)) * (1.0 - 0.6 * sv * sv) / sigma ** 3,
                   fac)
    out = np.einsum("pm,pmk->pk", fac, np.cross(src_w[None, :, :], r))
    return out / (4.0 * math.pi)
