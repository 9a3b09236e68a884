"""Numba kernels of the vorticity transport (components.vtm.transport owns the data).

Layouts (components/vtm/grid.py): a vector field is float64 (3, nx, ny, nz), cell-centred; the
velocity is cell-centred too. Ghost cells are kept as slabs, one pair per axis:

- ``glo[a]`` and ``ghi[a]`` have shape (3, 2, m, p), where (m, p) are the sizes of the two other
  axes in increasing axis order. Along axis a, ``glo[a][:, 0]`` is cell -2 and ``glo[a][:, 1]``
  cell -1; ``ghi[a][:, 0]`` is cell n and ``ghi[a][:, 1]`` cell n + 1.
- A slab holds the *inflow* value of the ghost cells. Whether it is used is decided line by line
  from the normal velocity of the boundary cell: inflow (velocity pointing into the domain) takes
  the slab, outflow extrapolates the boundary cell (zero gradient), so vorticity leaves freely.

Limiter ids (the ``LIMITERS`` registry in transport.py maps names to them): 0 first-order upwind
(phi = 0), 1 minmod, 2 van Leer, 3 superbee, 4 monotonised central, 5 none (phi = 1, the
Lax-Wendroff flux, not TVD).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

UPWIND = 0
MINMOD = 1
VANLEER = 2
SUPERBEE = 3
MC = 4
NONE = 5


@njit(cache=True, inline="always")
def flux_limiter(r, lim):
    """The flux limiter B(r) of the WAF limiter function A = 1 - (1 - |c|) B(r) (Toro 2009,
    sec. 13.7 / 14.3); B = 0 gives the upwind flux, B = 1 the Lax-Wendroff flux."""
    if lim == UPWIND:
        return 0.0
    if lim == MINMOD:
        return max(0.0, min(1.0, r))
    if lim == VANLEER:
        if r <= 0.0:
            return 0.0
        return 2.0 * r / (1.0 + r)
    if lim == SUPERBEE:
        return max(0.0, min(2.0 * r, 1.0), min(r, 2.0))
    if lim == MC:
        return max(0.0, min(2.0 * r, 0.5 * (1.0 + r), 2.0))
    return 1.0


@njit(cache=True, inline="always")
def _get(q, axis, c, i, j, k):
    # element (c, line index i, plane indices j, k) for a line along `axis`
    if axis == 0:
        return q[c, i, j, k]
    if axis == 1:
        return q[c, j, i, k]
    return q[c, j, k, i]


@njit(cache=True, inline="always")
def _set(q, axis, c, i, j, k, val):
    if axis == 0:
        q[c, i, j, k] = val
    elif axis == 1:
        q[c, j, i, k] = val
    else:
        q[c, j, k, i] = val


@njit(cache=True, inline="always")
def _getv(v, axis, i, j, k):
    if axis == 0:
        return v[i, j, k]
    if axis == 1:
        return v[j, i, k]
    return v[j, k, i]


@njit(cache=True, inline="always", error_model="numpy")
def _face_flux(qm2, qL, qR, qp2, um2, uL, uR, up2, dtdx, lim):
    """WAF flux at the face between cells L and R (m2 the cell left of L, p2 right of R) of
    cell values q and cell velocities u.

    WAF for the flux function f(q, x) = u(x) q (Toro 2009 sec. 14.3 for a scalar law):
    F = 1/2 (f_L + f_R) - 1/2 sign(c) A(r, |c|) (f_R - f_L) with cell fluxes f = u q, the face
    Courant number c = u_face dt/h (u_face the mean of the two cell velocities) and
    A = 1 - (1 - |c|) B(r), r the upwind ratio of flux jumps. With B = 1 this is the
    Richtmyer/Lax-Wendroff flux u_f q_f - dt/(2h) u_f (f_R - f_L), second order in space and
    time also where u varies (the compression term q du/dx is then integrated to O(dt^2));
    with constant u it reduces to the textbook linear-advection WAF.

    error_model="numpy": r = dup / df is guarded by df != 0, so the division needs no Python
    zero check, which would keep the face loops from vectorising.
    """
    fm2 = um2 * qm2
    fL = uL * qL
    fR = uR * qR
    fp2 = up2 * qp2
    u = 0.5 * (uL + uR)
    c = u * dtdx
    df = fR - fL
    if c >= 0.0:
        dup = fL - fm2
    else:
        dup = fp2 - fR
    if df != 0.0:
        r = dup / df
    else:
        r = 0.0
    a = 1.0 - (1.0 - abs(c)) * flux_limiter(r, lim)
    if c >= 0.0:
        return 0.5 * (fL + fR) - 0.5 * a * df
    return 0.5 * (fL + fR) + 0.5 * a * df


@njit(cache=True, error_model="numpy")
def _rows_velocity(va, axis, p, U, inlo, inhi):
    """Plane p of a sweep along axis 0 or 1 as rows (the swept index) by columns (z): U[i + 2]
    the velocity of row i, ghost rows -2, -1, n, n + 1 by linear extrapolation (second order
    for the smooth velocity field, and exact for the linear fields of the strain tests, so
    boundary fluxes match the interior); inlo / inhi: per column, whether the low / high
    boundary face is an inflow face. The whole arrays are passed with the plane index (not a
    strided view), so numba knows z is contiguous and vectorises the column loops."""
    n = U.shape[0] - 4
    m = U.shape[1]
    if axis == 0:
        for i in range(n):
            for k in range(m):
                U[i + 2, k] = va[i, p, k]
    else:
        for i in range(n):
            for k in range(m):
                U[i + 2, k] = va[p, i, k]
    for k in range(m):
        U[1, k] = 2.0 * U[2, k] - U[3, k]
        U[0, k] = 3.0 * U[2, k] - 2.0 * U[3, k]
        U[n + 2, k] = 2.0 * U[n + 1, k] - U[n, k]
        U[n + 3, k] = 3.0 * U[n + 1, k] - 2.0 * U[n, k]
        inlo[k] = U[1, k] + U[2, k] > 0.0
        inhi[k] = U[n + 1, k] + U[n + 2, k] < 0.0


@njit(cache=True, error_model="numpy")
def _rows_sweep(q, c, axis, p, U, glo, ghi, inlo, inhi, dtdx, lim, B, F):
    """WAF update of component c of plane p (see _rows_velocity) along its rows, the columns
    side by side so that each face loop runs over contiguous columns (vectorised). U: padded
    velocity from _rows_velocity; glo / ghi: the inflow ghost slabs of the axis; B (n + 4, m),
    F (n + 1, m): scratch."""
    n = B.shape[0] - 4
    m = B.shape[1]
    if axis == 0:
        for i in range(n):
            for k in range(m):
                B[i + 2, k] = q[c, i, p, k]
    else:
        for i in range(n):
            for k in range(m):
                B[i + 2, k] = q[c, p, i, k]
    for k in range(m):
        if inlo[k]:
            B[0, k] = glo[c, 0, p, k]
            B[1, k] = glo[c, 1, p, k]
        else:
            B[0, k] = B[2, k]
            B[1, k] = B[2, k]
        if inhi[k]:
            B[n + 2, k] = ghi[c, 0, p, k]
            B[n + 3, k] = ghi[c, 1, p, k]
        else:
            B[n + 2, k] = B[n + 1, k]
            B[n + 3, k] = B[n + 1, k]
    for f in range(n + 1):
        for k in range(m):
            F[f, k] = _face_flux(B[f, k], B[f + 1, k], B[f + 2, k], B[f + 3, k],
                                 U[f, k], U[f + 1, k], U[f + 2, k], U[f + 3, k], dtdx, lim)
    if axis == 0:
        for i in range(n):
            for k in range(m):
                q[c, i, p, k] = B[i + 2, k] - dtdx * (F[i + 1, k] - F[i, k])
    else:
        for i in range(n):
            for k in range(m):
                q[c, p, i, k] = B[i + 2, k] - dtdx * (F[i + 1, k] - F[i, k])


@njit(cache=True, error_model="numpy")
def _sweep_z_plane(q, va, i, dtdx, lim, glo, ghi, ubuf, buf, flux):
    """The lines along z (the contiguous axis) of plane x = i, one line at a time with the face
    loop over contiguous memory."""
    ny, n = q.shape[2], q.shape[3]
    for j in range(ny):
        for k in range(n):
            ubuf[k + 2] = va[i, j, k]
        ubuf[1] = 2.0 * ubuf[2] - ubuf[3]
        ubuf[0] = 3.0 * ubuf[2] - 2.0 * ubuf[3]
        ubuf[n + 2] = 2.0 * ubuf[n + 1] - ubuf[n]
        ubuf[n + 3] = 3.0 * ubuf[n + 1] - 2.0 * ubuf[n]
        inflow_lo = ubuf[1] + ubuf[2] > 0.0
        inflow_hi = ubuf[n + 1] + ubuf[n + 2] < 0.0
        for c in range(3):
            line = q[c, i, j]
            for k in range(n):
                buf[k + 2] = line[k]
            if inflow_lo:
                buf[0] = glo[c, 0, i, j]
                buf[1] = glo[c, 1, i, j]
            else:
                buf[0] = buf[2]
                buf[1] = buf[2]
            if inflow_hi:
                buf[n + 2] = ghi[c, 0, i, j]
                buf[n + 3] = ghi[c, 1, i, j]
            else:
                buf[n + 2] = buf[n + 1]
                buf[n + 3] = buf[n + 1]
            for f in range(n + 1):
                flux[f] = _face_flux(buf[f], buf[f + 1], buf[f + 2], buf[f + 3], ubuf[f],
                                     ubuf[f + 1], ubuf[f + 2], ubuf[f + 3], dtdx, lim)
            for k in range(n):
                line[k] = buf[k + 2] - dtdx * (flux[k + 1] - flux[k])


@njit(cache=True, error_model="numpy")
def _sweep_planes(q, va, axis, dtdx, lim, glo, ghi, lo, hi):
    """Planes lo .. hi - 1 of a sweep along `axis`: for x the planes y = j (rows x, columns z),
    for y the planes x = i (rows y, columns z), for z the planes x = i (lines along z)."""
    nx, ny, nz = va.shape
    if axis == 2:
        ubuf = np.empty(nz + 4)
        buf = np.empty(nz + 4)
        flux = np.empty(nz + 1)
        for i in range(lo, hi):
            _sweep_z_plane(q, va, i, dtdx, lim, glo, ghi, ubuf, buf, flux)
        return
    n = nx if axis == 0 else ny
    U = np.empty((n + 4, nz))
    B = np.empty((n + 4, nz))
    F = np.empty((n + 1, nz))
    inlo = np.empty(nz, dtype=np.bool_)
    inhi = np.empty(nz, dtype=np.bool_)
    for p in range(lo, hi):
        _rows_velocity(va, axis, p, U, inlo, inhi)
        for c in range(3):
            _rows_sweep(q, c, axis, p, U, glo, ghi, inlo, inhi, dtdx, lim, B, F)


@njit(cache=True, parallel=True, error_model="numpy")
def waf_sweep(q, va, axis, dt, h, lim, glo, ghi):
    """One WAF sweep along `axis` over dt of every component of q (in place):
    q_i <- q_i - dt/h (F_{i+1/2} - F_{i-1/2}); parallel over blocks of planes (y planes for the
    x sweep, x planes otherwise), in 16 blocks (a few a thread on this machine's cores)."""
    m = va.shape[1] if axis == 0 else va.shape[0]
    nblocks = min(m, 16)
    for t in prange(nblocks):
        _sweep_planes(q, va, axis, dt / h, lim, glo, ghi, t * m // nblocks,
                      (t + 1) * m // nblocks)


@njit(cache=True, error_model="numpy")
def waf_sweep_serial(q, va, axis, dt, h, lim, glo, ghi):
    """waf_sweep on one thread (callers on several threads, or one thread a worker)."""
    m = va.shape[1] if axis == 0 else va.shape[0]
    _sweep_planes(q, va, axis, dt / h, lim, glo, ghi, 0, m)


@njit(cache=True)
def _pad_velocity_plane(v, i, vp):
    """Plane i + 1 of the padded velocity vp (3, nx + 2, ny + 2, nz + 2): interior copied,
    ghosts by linear extrapolation (second order for a smooth velocity; exact for linear
    fields). Planes i = -1 and nx are the x ghosts."""
    nx, ny, nz = v.shape[1], v.shape[2], v.shape[3]
    if i == -1 or i == nx:
        b, b2 = (0, 1) if i == -1 else (nx - 1, nx - 2)
        for c in range(3):
            for j in range(ny):
                for k in range(nz):
                    vp[c, i + 1, j + 1, k + 1] = 2.0 * v[c, b, j, k] - v[c, b2, j, k]
        return
    for c in range(3):
        for j in range(ny):
            for k in range(nz):
                vp[c, i + 1, j + 1, k + 1] = v[c, i, j, k]
        for k in range(nz):
            vp[c, i + 1, 0, k + 1] = 2.0 * v[c, i, 0, k] - v[c, i, 1, k]
            vp[c, i + 1, ny + 1, k + 1] = 2.0 * v[c, i, ny - 1, k] - v[c, i, ny - 2, k]
        for j in range(ny):
            vp[c, i + 1, j + 1, 0] = 2.0 * v[c, i, j, 0] - v[c, i, j, 1]
            vp[c, i + 1, j + 1, nz + 1] = 2.0 * v[c, i, j, nz - 1] - v[c, i, j, nz - 2]


@njit(cache=True)
def _stretch_plane(q, vp, i, inv2h, conservative, out):
    """Stretching rate of plane i. Interior cells: conservative central differences
    sum_j [(q_j v_c)(+e_j) - (q_j v_c)(-e_j)] / 2h. Cells of the outermost layer, whose stencil
    would need ghost vorticity: q_j (v_c(+e_j) - v_c(-e_j)) / 2h, the same term for a
    solenoidal field (d(q_j v_c)/dx_j = q_j dv_c/dx_j + v_c div q) without ghost vorticity.
    A ghost closure in the conservative form turns v_c div(q) at an outflow face into a
    spurious source (a zero-gradient ghost traps vorticity at the face, a linear one is
    unstable), so the outermost layer uses the form that vanishes identically in uniform flow.
    conservative=False: that gradient form q_j dv_c/dx_j in every cell."""
    nx, ny, nz = q.shape[1], q.shape[2], q.shape[3]
    I = i + 1
    edge_i = (not conservative) or i == 0 or i == nx - 1
    for c in range(3):
        for j in range(ny):
            J = j + 1
            edge_j = edge_i or j == 0 or j == ny - 1
            for k in range(nz):
                K = k + 1
                if edge_j or k == 0 or k == nz - 1:
                    out[c, i, j, k] = inv2h * (
                        q[0, i, j, k] * (vp[c, I + 1, J, K] - vp[c, I - 1, J, K])
                        + q[1, i, j, k] * (vp[c, I, J + 1, K] - vp[c, I, J - 1, K])
                        + q[2, i, j, k] * (vp[c, I, J, K + 1] - vp[c, I, J, K - 1]))
                else:
                    out[c, i, j, k] = inv2h * (
                        q[0, i + 1, j, k] * vp[c, I + 1, J, K]
                        - q[0, i - 1, j, k] * vp[c, I - 1, J, K]
                        + q[1, i, j + 1, k] * vp[c, I, J + 1, K]
                        - q[1, i, j - 1, k] * vp[c, I, J - 1, K]
                        + q[2, i, j, k + 1] * vp[c, I, J, K + 1]
                        - q[2, i, j, k - 1] * vp[c, I, J, K - 1])


@njit(cache=True, parallel=True)
def stretch_rhs(q, v, h, conservative, vp, out):
    """out_c = sum_j d(q_j v_c)/dx_j (see _stretch_plane); vp: scratch (3, nx+2, ny+2, nz+2)."""
    nx = q.shape[1]
    for i in prange(nx + 2):
        _pad_velocity_plane(v, i - 1, vp)
    inv2h = 0.5 / h
    for i in prange(nx):
        _stretch_plane(q, vp, i, inv2h, conservative, out)


@njit(cache=True)
def stretch_rhs_serial(q, v, h, conservative, vp, out):
    """stretch_rhs on one thread."""
    nx = q.shape[1]
    for i in range(nx + 2):
        _pad_velocity_plane(v, i - 1, vp)
    inv2h = 0.5 / h
    for i in range(nx):
        _stretch_plane(q, vp, i, inv2h, conservative, out)


@njit(cache=True, parallel=True)
def axpy_into(out, a, x, y):
    """out = y + a * x (flat, parallel)."""
    fo = out.reshape(-1)
    fx = x.reshape(-1)
    fy = y.reshape(-1)
    for m in prange(fo.size):
        fo[m] = fy[m] + a * fx[m]


@njit(cache=True, parallel=True)
def heun_finish(q, q0, k1, k2, dt):
    """q = q0 + dt/2 (k1 + k2) (flat, parallel)."""
    fq = q.reshape(-1)
    f0 = q0.reshape(-1)
    f1 = k1.reshape(-1)
    f2 = k2.reshape(-1)
    half = 0.5 * dt
    for m in prange(fq.size):
        fq[m] = f0[m] + half * (f1[m] + f2[m])


@njit(cache=True, parallel=True)
def divergence_central(q, h, out):
    """Central-difference divergence at interior cells (boundary cells one-sided)."""
    nx, ny, nz = q.shape[1], q.shape[2], q.shape[3]
    for i in prange(nx):
        for j in range(ny):
            for k in range(nz):
                i0, i1 = max(i - 1, 0), min(i + 1, nx - 1)
                j0, j1 = max(j - 1, 0), min(j + 1, ny - 1)
                k0, k1 = max(k - 1, 0), min(k + 1, nz - 1)
                out[i, j, k] = ((q[0, i1, j, k] - q[0, i0, j, k]) / ((i1 - i0) * h)
                                + (q[1, i, j1, k] - q[1, i, j0, k]) / ((j1 - j0) * h)
                                + (q[2, i, j, k1] - q[2, i, j, k0]) / ((k1 - k0) * h))


@njit(cache=True, parallel=True)
def curl_central(v, h, vp, out):
    """out = curl v by central differences (velocity ghosts linearly extrapolated). With v the
    central-difference curl of a streamfunction (components.vtm.velocity) this is exactly
    solenoidal in the central-difference divergence, because central differences commute."""
    nx, ny, nz = v.shape[1], v.shape[2], v.shape[3]
    for i in prange(nx + 2):
        _pad_velocity_plane(v, i - 1, vp)
    inv2h = 0.5 / h
    for i in prange(nx):
        I = i + 1
        for j in range(ny):
            J = j + 1
            for k in range(nz):
                K = k + 1
                dvz_dy = vp[2, I, J + 1, K] - vp[2, I, J - 1, K]
                dvy_dz = vp[1, I, J, K + 1] - vp[1, I, J, K - 1]
                dvx_dz = vp[0, I, J, K + 1] - vp[0, I, J, K - 1]
                dvz_dx = vp[2, I + 1, J, K] - vp[2, I - 1, J, K]
                dvy_dx = vp[1, I + 1, J, K] - vp[1, I - 1, J, K]
                dvx_dy = vp[0, I, J + 1, K] - vp[0, I, J - 1, K]
                out[0, i, j, k] = inv2h * (dvz_dy - dvy_dz)
                out[1, i, j, k] = inv2h * (dvx_dz - dvz_dx)
                out[2, i, j, k] = inv2h * (dvy_dx - dvx_dy)
