"""Eq. 13: the reduced mass matrix and force vector, and the accelerations with mixed
(force or prescribed) actuator inputs.
"""
import numpy as np

from .codes import kernel
from .element_kernels import MAX_COORDS, MAX_DIRECTORS, MAX_ROWS, mass_all
from .kin import KIN_OK, kinematics_solve
from .structs import MassModel


@kernel
def eom_terms(x, xd, DF, z, q, q_dot, mm):
    """Mbar and h of eq. 13 from the KIN result (x, x_dot, DF, (D^2F q_dot) q_dot) and the
    mass data ``mm`` (:class:`.structs.MassModel`).

    DW = W_x DF, b_w = W_x z + ((D^2 W) x_dot) x_dot,
    Mbar = DW^T M_w DW, h = DW^T (f_w - M_w b_w) + DF^T f_x - [0; K eps + C eps_dot].
    The products use the structure: W_x has nonzeros only in each mass element's
    columns, and M_w is block diagonal with one block per mass element (its rows).
    """
    mm = MassModel(*mm)
    n_m, dim, M_w, f_w, f_x, K_eps, C_eps = mm.n_m, mm.dim, mm.M_w, mm.f_w, mm.f_x, mm.K_eps, mm.C_eps
    types, cols, ncols, rows, nrows, par, bases, n_w = mm.mtab
    n_x = x.shape[0]
    n_q = q.shape[0]
    # the mass elements one by one (what evaluate_all(mass=True) does, without the scatter
    # into a dense W_x): each element's gradient rows g go straight into DW and b
    w = np.empty(n_w)
    s = np.empty(n_w)
    xe = np.empty(MAX_COORDS)
    ae = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    g = np.empty((MAX_ROWS, MAX_COORDS))
    DW = np.zeros((n_w, n_q))
    b = np.empty(n_w)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for jj in range(nc):
            xe[jj] = x[cols[k, jj]]
            ae[jj] = xd[cols[k, jj]]
        r0 = rows[k]
        mass_all(types[k], dim, xe, ae, par, bases, k, w, r0, g, s, Q)
        for ir in range(nrows[k]):
            i = r0 + ir
            acc = s[i]
            for jj in range(nc):
                j = cols[k, jj]
                d = g[ir, jj]
                if d != 0.0:
                    acc += d * z[j]
                    for a in range(n_q):
                        DW[i, a] += d * DF[j, a]
            b[i] = acc
    # MDW = M_w DW and g = f_w - M_w b, block by block
    MDW = np.zeros((n_w, n_q))
    gw = np.empty(n_w)
    for k in range(types.shape[0]):
        r0, r1 = rows[k], rows[k] + nrows[k]
        for i in range(r0, r1):
            acc = f_w[i]
            for i2 in range(r0, r1):
                mv = M_w[i, i2]
                if mv != 0.0:
                    acc -= mv * b[i2]
                    for a in range(n_q):
                        MDW[i, a] += mv * DW[i2, a]
            gw[i] = acc
    # Mbar = DW^T MDW (upper triangle, mirrored) and h = DW^T g + DF^T f_x: each entry a
    # sum over i (then j) in order, accumulated row of MDW by row (contiguous inner loops)
    Mbar = np.zeros((n_q, n_q))
    h = np.zeros(n_q)
    for i in range(n_w):
        gi = gw[i]
        for a in range(n_q):
            da = DW[i, a]
            for b2 in range(a, n_q):
                Mbar[a, b2] += da * MDW[i, b2]
            h[a] += da * gi
    for a in range(n_q):
        for b2 in range(a + 1, n_q):
            Mbar[b2, a] = Mbar[a, b2]
    for j in range(n_x):
        fj = f_x[j]
        for a in range(n_q):
            h[a] += DF[j, a] * fj
    n_eps = K_eps.shape[0]
    for i in range(n_eps):
        acc = 0.0
        for j in range(n_eps):
            acc += K_eps[i, j] * q[n_m + j] + C_eps[i, j] * q_dot[n_m + j]
        h[n_m + i] -= acc
    return Mbar, h, DW, b


@kernel
def spd_factor(M, L):
    """Cholesky factor L (lower, overwritten) of a symmetric positive definite M; False if a
    pivot is not positive (relative to the diagonal entry)."""
    n = M.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 1e-14 * max(abs(M[j, j]), 1e-300):
            return False
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            v = M[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
    return True


@kernel
def spd_back(L, f):
    """y = (L L^T)^-1 f with the factor of :func:`spd_factor`."""
    n = L.shape[0]
    y = f.copy()
    for i in range(n):
        for k in range(i):
            y[i] -= L[i, k] * y[k]
        y[i] /= L[i, i]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            y[i] -= L[k, i] * y[k]
        y[i] /= L[i, i]
    return y


@kernel
def spd_solve(M, f):
    """Solve M y = f for symmetric positive definite M by Cholesky; (ok, y)."""
    n = M.shape[0]
    L = np.zeros((n, n))
    if not spd_factor(M, L):
        return False, np.zeros(n)
    return True, spd_back(L, f)


@kernel
def rhs_accelerations(x, q, q_dot, u, qdd_p, idx_d, idx_p, km, fac, have_lu, mm):
    """KIN (``km``, :class:`.structs.KinModel`; LU workspace ``fac``), eq. 13 (``mm``,
    :class:`.structs.MassModel`) and the accelerations in one compiled call (the DYN hot path).

    Mixed inputs: entries idx_p of q_dd are prescribed (qdd_p); the others solve
    Mbar_dd q_dd_d = (h + B u)_d - Mbar_dp q_dd_p.

    Returns
    -------
    status (KIN status, or 3 when Mbar_dd is not positive definite), iterations, residual,
    worst, e, DF, q_dd
    """
    return accelerations_and_input_map(x, q, q_dot, u, qdd_p, idx_d, idx_p, km, fac, have_lu,
                                       mm, np.empty((0, 0)))


@kernel(inline=True)
def accelerations_and_input_map(x, q, q_dot, u, qdd_p, idx_d, idx_p, km, fac, have_lu, mm, mb):
    """:func:`rhs_accelerations`, and (when ``mb`` is (n_q, n_m), not (0, 0)) the input map
    mb = d q_dd / d u = Mbar_dd^-1 B_d of the same evaluation written into ``mb`` (zero rows
    at prescribed entries, zero columns for prescribed actuators): what a change of the
    held input alone does to q_dd."""
    status, it, res, worst, e, De, DF, xd, z = kinematics_solve(x, q, q_dot, km, fac, have_lu, False)
    if status != KIN_OK:
        return status, it, res, worst, e, DF, np.zeros(q.shape[0])
    ok, qdd = accelerations_from_kin(x, xd, DF, z, q, q_dot, u, qdd_p, idx_d, idx_p, mm, mb)
    if not ok:
        return 3, it, res, worst, e, DF, qdd
    return status, it, res, worst, e, DF, qdd


@kernel(inline=True)
def accelerations_from_kin(x, xd, DF, z, q, q_dot, u, qdd_p, idx_d, idx_p, mm, mb):
    """Eq. 13 from a KIN result (x, x_dot, DF, (D^2F q_dot) q_dot): q_dd with the mixed
    inputs of :func:`rhs_accelerations`, and the input map into ``mb`` as
    :func:`accelerations_and_input_map` documents. Returns (False, zeros) when Mbar_dd is
    not positive definite, else (True, q_dd)."""
    n_q = q.shape[0]
    qdd = np.zeros(n_q)
    Mbar, h, DW, b = eom_terms(x, xd, DF, z, q, q_dot, mm)
    n_m = MassModel(*mm).n_m
    for i in range(n_m):
        h[i] += u[i]
    nd = idx_d.shape[0]
    np_ = idx_p.shape[0]
    Mdd = np.empty((nd, nd))
    fd = np.empty(nd)
    for a in range(nd):
        ia = idx_d[a]
        acc = h[ia]
        for k in range(np_):
            acc -= Mbar[ia, idx_p[k]] * qdd_p[k]
        fd[a] = acc
        for b2 in range(nd):
            Mdd[a, b2] = Mbar[ia, idx_d[b2]]
    L = np.zeros((nd, nd))
    if not spd_factor(Mdd, L):
        return False, qdd
    y = spd_back(L, fd)
    for a in range(nd):
        qdd[idx_d[a]] = y[a]
    for k in range(np_):
        qdd[idx_p[k]] = qdd_p[k]
    if mb.shape[0] == n_q:
        mb[:, :] = 0.0
        col = np.zeros(nd)
        for a in range(nd):
            j = idx_d[a]
            if j >= n_m:
                continue
            col[:] = 0.0
            col[a] = 1.0
            v = spd_back(L, col)
            for a2 in range(nd):
                mb[idx_d[a2], j] = v[a2]
    return True, qdd
