"""Eq. 13: the reduced mass matrix and force vector, and the accelerations with mixed
(force or prescribed) actuator inputs.
"""
import numpy as np

from .assembly import evaluate_all
from .codes import kernel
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
    w = np.empty(n_w)
    Dw = np.zeros((n_w, n_x))
    s = np.empty(n_w)
    evaluate_all(x, xd, dim, types, cols, ncols, rows, nrows, par, bases, True, w, Dw, s)
    DW = np.zeros((n_w, n_q))
    b = np.empty(n_w)
    for k in range(types.shape[0]):
        for i in range(rows[k], rows[k] + nrows[k]):
            acc = s[i]
            for jj in range(ncols[k]):
                j = cols[k, jj]
                d = Dw[i, j]
                if d != 0.0:
                    acc += d * z[j]
                    for a in range(n_q):
                        DW[i, a] += d * DF[j, a]
            b[i] = acc
    # MDW = M_w DW and g = f_w - M_w b, block by block
    MDW = np.zeros((n_w, n_q))
    g = np.empty(n_w)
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
            g[i] = acc
    Mbar = np.empty((n_q, n_q))
    h = np.zeros(n_q)
    for a in range(n_q):
        for b2 in range(a, n_q):
            acc = 0.0
            for i in range(n_w):
                acc += DW[i, a] * MDW[i, b2]
            Mbar[a, b2] = acc
            Mbar[b2, a] = acc
        acc = 0.0
        for i in range(n_w):
            acc += DW[i, a] * g[i]
        for j in range(n_x):
            acc += DF[j, a] * f_x[j]
        h[a] = acc
    n_eps = K_eps.shape[0]
    for i in range(n_eps):
        acc = 0.0
        for j in range(n_eps):
            acc += K_eps[i, j] * q[n_m + j] + C_eps[i, j] * q_dot[n_m + j]
        h[n_m + i] -= acc
    return Mbar, h, DW, b


@kernel
def spd_factor(M):
    """Cholesky factor L (lower, M = L L^T) of a symmetric positive definite M; (ok, L)."""
    n = M.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 1e-14 * max(abs(M[j, j]), 1e-300):
            return False, L
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            v = M[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
    return True, L


@kernel
def spd_factored_solve(L, f):
    """Solve L L^T y = f with the factor of :func:`spd_factor`; y (a new array)."""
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
    ok, L = spd_factor(M)
    if not ok:
        return False, np.zeros(M.shape[0])
    return True, spd_factored_solve(L, f)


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
    status, it, res, worst, e, De, DF, xd, z = kinematics_solve(x, q, q_dot, km, fac, have_lu, False)
    n_q = q.shape[0]
    qdd = np.zeros(n_q)
    if status != KIN_OK:
        return status, it, res, worst, e, DF, qdd
    Mbar, h, DW, b = eom_terms(x, xd, DF, z, q, q_dot, mm)
    for i in range(MassModel(*mm).n_m):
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
    ok, y = spd_solve(Mdd, fd)
    if not ok:
        return 3, it, res, worst, e, DF, qdd
    for a in range(nd):
        qdd[idx_d[a]] = y[a]
    for k in range(np_):
        qdd[idx_p[k]] = qdd_p[k]
    return status, it, res, worst, e, DF, qdd
