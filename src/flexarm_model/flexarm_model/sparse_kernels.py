"""Compiled equations of motion at a cost linear in the model: the augmented nodal system.

The dense path (:func:`flexarm_model.kernels.rhs_accelerations`) forms DF (n_x x n_q) and
Mbar = DF^T M DF (eq. 10) and solves eq. 13 by Cholesky: O(n_q^2 n_x) per evaluation. For
chains and trees of beams the same accelerations follow from a sparse system in the nodal
coordinates x^c. With the nodal mass matrix M_x = W_x^T M_w W_x, the nodal forces
f = W_x^T (f_w - M_w ((D^2W) x_dot) x_dot) + f_x, A = D^(o,m,eps)_x^c (the KIN matrix) and
s = ((D^2 D) x_dot) x_dot (eq. 8), x_dd = DF q_dd + (D^2F q_dot) q_dot is the solution of

    M_x x_dd - A_k^T sigma_k = f + A_d^T Q_d          (n_c rows)
    A_k x_dd                 = e_dd,k - s_k           (constrained rows k)

and q_dd,d = A_d x_dd + s_d, where the rows k are the rigid deformations (e_dd = 0) and the
prescribed actuators (e_dd = their accelerations), the rows d the other generalized
coordinates, Q_d = u - K eps - C eps_dot their generalized forces, and sigma_k the
multipliers (the stress resultants of the rigid deformations and the actuator reactions).
Multiplying the first row by DF^T (A_k DF = 0, A_d DF = [I 0]) gives eq. 13 back. The
matrix is nonsingular exactly when Mbar_dd is positive definite.

Ordered along the chain (reverse Cuthill-McKee, :mod:`flexarm_model.sparse`), A and the
augmented matrix are banded: each is factored by a banded LU with partial pivoting
(:func:`band_factor`, LAPACK's dgbtf2 algorithm) at O(n b^2). The KIN Newton iteration uses
the same banded LU of A; the predictor of the next configuration is x + A^-1 [0; dq]
(the dense path's x + DF dq without DF).

The compiled Radau (:func:`radau5_sparse`) solves its Newton systems with the same structure:
(mu I - J) on y = [q, q_dot] reduces to (mu^2 Mbar + mu Cbar + Kbar) dq = r, the Schur
complement of the augmented matrix with M_x -> mu^2 M_x + A_eps^T (mu C + K) A_eps
(Kbar, Cbar: the elastic stiffness and damping; the geometric and convective terms are left
out of the iteration matrix, which changes the convergence rate of the simplified Newton
iteration, not its solution).
"""
import numpy as np
from numba import njit

from . import kernels as K
from .numba_cache import register as _register_cache

_register_cache()

_opts = dict(cache=True, nogil=True, fastmath=False)

#: status when the augmented matrix is singular (Mbar_dd not positive definite), as kernels
MASSLESS = 3


# ---------------------------------------------------------------- element blocks
@njit(**_opts)
def jacobian_blocks(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v, out_B):
    """e = D(x) and, per deformation element k, its Jacobian block out_B[k, :nrows, :ncols]
    over its own coordinates (:func:`flexarm_model.kernels.evaluate_jacobian` without the
    dense n_e x n_x matrix)."""
    S = np.empty((40, K.W))
    V = np.empty((6, 3))
    G = np.empty((6, 3, 4))
    E = np.empty((3, 3))
    g = np.empty((6, 14))
    ev = np.empty(6)
    xe = np.empty(14)
    ae = np.zeros(14)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
        r0 = rows[k]
        nr = K._j_element(V, G, E, g, types[k], xe, dim, par, bases, k, ev)
        if nr >= 0:
            for i in range(nr):
                out_v[r0 + i] = ev[i]
                for j in range(nc):
                    out_B[k, i, j] = g[i, j]
        else:
            o = K._e_element(S, types[k], xe, ae, dim, par[k], bases[k], True)
            for i in range(nrows[k]):
                out_v[r0 + i] = S[o + i, 0]
                for j in range(nc):
                    out_B[k, i, j] = S[o + i, 3 + j]


@njit(**_opts)
def mass_blocks(x, a, dim, types, cols, ncols, rows, nrows, par, bases, out_v, out_B, out_s):
    """Mass coordinates w, their Jacobian blocks W_x (per mass element, over its own
    coordinates) and ((D^2 W) a) a (:func:`flexarm_model.kernels.evaluate_all` with
    ``mass=True`` without the dense n_w x n_x matrix)."""
    S = np.empty((40, K.W))
    xe = np.empty(14)
    ae = np.empty(14)
    mv = np.empty(24)
    mg = np.empty((24, 14))
    ms = np.empty(24)
    for k in range(types.shape[0]):
        nc = ncols[k]
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        r0 = rows[k]
        if K._m_element(types[k], xe, ae, dim, par, bases, k, nrows[k], nc, mv, mg, ms):
            for i in range(nrows[k]):
                out_v[r0 + i] = mv[i]
                out_s[r0 + i] = ms[i]
                for j in range(nc):
                    out_B[k, i, j] = mg[i, j]
            continue
        o = K._e_mass(S, types[k], xe, ae, dim, par[k], bases[k])
        for i in range(nrows[k]):
            out_v[r0 + i] = S[o + i, 0]
            out_s[r0 + i] = S[o + i, 2]
            for j in range(nc):
                out_B[k, i, j] = S[o + i, 3 + j]


# ---------------------------------------------------------------- banded LU (real or complex)
# Storage of an n x n matrix with kl sub- and ku super-diagonals: B[i, j - i + kl] = A[i, j],
# B of shape (n, 2 kl + ku + 1); the extra kl columns take the fill of the row interchanges.
@njit(**_opts)
def band_factor(B, kl, ku, piv):
    """In-place LU with partial pivoting of a banded matrix (dgbtf2); False if singular
    (a pivot column at most 1e-14 times the largest entry)."""
    n = B.shape[0]
    w = B.shape[1]
    amax = 0.0
    for i in range(n):
        for d in range(w):
            v = abs(B[i, d])
            if v > amax:
                amax = v
    tiny = 1e-14 * max(amax, 1e-300)
    ue = kl + ku   # upper bandwidth of U
    for k in range(n):
        p = k
        vmax = abs(B[k, kl])
        last = min(n - 1, k + kl)
        for i in range(k + 1, last + 1):
            v = abs(B[i, k - i + kl])
            if v > vmax:
                vmax = v
                p = i
        piv[k] = p
        if not vmax > tiny:
            return False
        jmax = min(n - 1, k + ue)
        if p != k:
            for j in range(k, jmax + 1):
                a = B[k, j - k + kl]
                B[k, j - k + kl] = B[p, j - p + kl]
                B[p, j - p + kl] = a
        inv = 1.0 / B[k, kl]
        for i in range(k + 1, last + 1):
            f = B[i, k - i + kl] * inv
            B[i, k - i + kl] = f
            if f != 0.0:
                off = kl - i
                for j in range(k + 1, jmax + 1):
                    B[i, j + off] -= f * B[k, j - k + kl]
    return True


@njit(**_opts)
def band_solve(B, kl, ku, piv, b):
    """Solve with the factors of :func:`band_factor`; b (n,) overwritten with the solution."""
    n = B.shape[0]
    ue = kl + ku
    for k in range(n):
        p = piv[k]
        if p != k:
            a = b[k]
            b[k] = b[p]
            b[p] = a
        bk = b[k]
        if bk != 0.0:
            for i in range(k + 1, min(n - 1, k + kl) + 1):
                b[i] -= B[i, k - i + kl] * bk
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, min(n - 1, i + ue) + 1):
            acc -= B[i, j - i + kl] * b[j]
        b[i] = acc / B[i, kl]


# ---------------------------------------------------------------- assembly
@njit(**_opts)
def assemble_A(DB, tab, arow, acol, kl, AB):
    """Band of A = D^(sel)_x^c (rows arow[d] of deformation d, -1 if not selected; columns
    acol[x index], -1 if fixed) from the Jacobian blocks DB."""
    types, cols, ncols, rows, nrows, par, bases, n_e = tab
    AB[:, :] = 0.0
    for k in range(types.shape[0]):
        for i in range(nrows[k]):
            r = arow[rows[k] + i]
            if r < 0:
                continue
            for j in range(ncols[k]):
                cc = acol[cols[k, j]]
                if cc >= 0:
                    AB[r, cc - r + kl] = DB[k, i, j]


@njit(**_opts)
def _a_solve(AB, kl, ku, piv, arow_sel, acol_c, rhs, out):
    """out[c[j]] += (A^-1 rhs)[j]: rhs in the sel order, out over x (only x^c written)."""
    n = arow_sel.shape[0]
    b = np.empty(n)
    for i in range(n):
        b[arow_sel[i]] = rhs[i]
    band_solve(AB, kl, ku, piv, b)
    return b


@njit(**_opts)
def assemble_G(GB, kg, scale, MB, mtab, M_w, gx, DB, tab, def_el, def_loc, sel, gcon,
               stiff, kc, ks, kidx, kval, cidx, cval, eps_sel):
    """Band (kl = ku = kg) of the augmented matrix [[scale M_x + A_e^T (kc C + ks K) A_e,
    -A_k^T], [A_k, 0]] (``stiff``: include the elastic terms, for the Newton matrices).

    gx[x index]: position of a free coordinate (-1 fixed); gcon[sel position]: position of
    a constrained row (-1 free). kidx (nnz, 2), kval: K_eps in coordinates; the same for C.
    eps_sel: sel position of flexible coordinate a.
    """
    mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, n_w = mtab
    types, cols, ncols, rows, nrows, par, bases, n_e = tab
    GB[:, :] = 0.0
    for k in range(mtypes.shape[0]):
        r0 = mrows[k]
        nr = mnrows[k]
        nc = mncols[k]
        for j1 in range(nc):
            p1 = gx[mcols[k, j1]]
            if p1 < 0:
                continue
            for j2 in range(nc):
                p2 = gx[mcols[k, j2]]
                if p2 < 0:
                    continue
                acc = 0.0
                for i1 in range(nr):
                    d1 = MB[k, i1, j1]
                    if d1 == 0.0:
                        continue
                    for i2 in range(nr):
                        acc += d1 * M_w[r0 + i1, r0 + i2] * MB[k, i2, j2]
                GB[p1, p2 - p1 + kg] += scale * acc
    n_sel = sel.shape[0]
    for p in range(n_sel):
        pc = gcon[p]
        if pc < 0:
            continue
        d = sel[p]
        k = def_el[d]
        i = def_loc[d]
        for j in range(ncols[k]):
            px = gx[cols[k, j]]
            if px < 0:
                continue
            v = DB[k, i, j]
            GB[px, pc - px + kg] -= v
            GB[pc, px - pc + kg] += v
    if stiff:
        for t in range(kval.shape[0] + cval.shape[0]):
            if t < kval.shape[0]:
                a, b2, v = kidx[t, 0], kidx[t, 1], ks * kval[t]
            else:
                t2 = t - kval.shape[0]
                a, b2, v = cidx[t2, 0], cidx[t2, 1], kc * cval[t2]
            da = sel[eps_sel[a]]
            db = sel[eps_sel[b2]]
            ka, ia = def_el[da], def_loc[da]
            kb, ib = def_el[db], def_loc[db]
            for j1 in range(ncols[ka]):
                p1 = gx[cols[ka, j1]]
                if p1 < 0:
                    continue
                f1 = DB[ka, ia, j1] * v
                if f1 == 0.0:
                    continue
                for j2 in range(ncols[kb]):
                    p2 = gx[cols[kb, j2]]
                    if p2 >= 0:
                        GB[p1, p2 - p1 + kg] += f1 * DB[kb, ib, j2]


# ---------------------------------------------------------------- KIN with the banded LU
@njit(**_opts)
def kinematics_banded(x, q, q_dot, dim, tab, sel, c, n_o, ang, tol, max_iter, have_lu, AB, apiv,
                      kla, kua, arow, acol, arow_sel, acol_c, DB):
    """:func:`flexarm_model.kernels.kinematics_solve` with the banded LU of A (AB, apiv; the
    factors at the previous solution serve chord iterations when ``have_lu``, and are
    overwritten with those at the new solution) and without DF: returns
    status, iterations, residual, worst, e, x_dot (DB holds the Jacobian blocks at x)."""
    types, cols, ncols, rows, nrows, par, bases, n_e = tab
    n_x = x.shape[0]
    n_sel = sel.shape[0]
    n_c = c.shape[0]
    e = np.empty(n_e)
    target = np.zeros(n_sel)
    target[n_o:] = q
    r = np.empty(n_sel)
    xd = np.zeros(n_x)
    it = 0
    res = 0.0
    res_prev = np.inf
    worst = 0
    status = K.KIN_OK
    two_pi = 2.0 * np.pi
    chord = have_lu
    de_ok = False
    while True:
        if chord and it == 0:
            K.evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, e)
            de_ok = False
        else:
            jacobian_blocks(x, dim, types, cols, ncols, rows, nrows, par, bases, e, DB)
            de_ok = True
        res = 0.0
        for i in range(n_sel):
            k = sel[i]
            v = e[k] - target[i]
            if ang[k]:
                v -= two_pi * np.round(v / two_pi)
            r[i] = v
            if abs(v) > res or not np.isfinite(v):
                res = abs(v)
                worst = i
        if res <= tol:
            break
        if it >= max_iter or not np.isfinite(res):
            status = K.KIN_NOT_CONVERGED
            break
        if chord and res > 0.1 * res_prev:
            chord = False
        if not chord:
            if not de_ok:
                jacobian_blocks(x, dim, types, cols, ncols, rows, nrows, par, bases, e, DB)
                de_ok = True
            assemble_A(DB, tab, arow, acol, kla, AB)
            if not band_factor(AB, kla, kua, apiv):
                status = K.KIN_SINGULAR
                break
        b = _a_solve(AB, kla, kua, apiv, arow_sel, acol_c, r, xd)
        for j in range(n_c):
            x[c[j]] -= b[acol_c[j]]
        res_prev = res
        it += 1
    if status != K.KIN_OK:
        return status, it, res, worst, e, xd
    if not de_ok:
        jacobian_blocks(x, dim, types, cols, ncols, rows, nrows, par, bases, e, DB)
    assemble_A(DB, tab, arow, acol, kla, AB)
    if not band_factor(AB, kla, kua, apiv):
        return K.KIN_SINGULAR, it, res, worst, e, xd
    for i in range(n_sel):
        r[i] = 0.0
    for i in range(q_dot.shape[0]):
        r[n_o + i] = q_dot[i]
    b = _a_solve(AB, kla, kua, apiv, arow_sel, acol_c, r, xd)
    for j in range(n_c):
        xd[c[j]] = b[acol_c[j]]
    return status, it, res, worst, e, xd


@njit(**_opts)
def predict_banded(x_last, q_last, q, AB, apiv, kla, kua, arow_sel, acol_c, c, n_o, have):
    """Newton predictor x_last + A^-1 [0; q - q_last] (x_last itself without valid factors)."""
    x = x_last.copy()
    if not have:
        return x
    n_sel = arow_sel.shape[0]
    r = np.zeros(n_sel)
    for i in range(q.shape[0]):
        r[n_o + i] = q[i] - q_last[i]
    b = _a_solve(AB, kla, kua, apiv, arow_sel, acol_c, r, x)
    for j in range(c.shape[0]):
        x[c[j]] += b[acol_c[j]]
    return x


# ---------------------------------------------------------------- eq. 13 through the augmented system
@njit(**_opts)
def sparse_accelerations(x, q, q_dot, u, qdd_p, have_lu, AB, apiv, consts):
    """KIN and the accelerations of eq. 13 through the augmented nodal system.

    ``consts`` is :meth:`flexarm_model.sparse.SparseStructure.constants`. Returns
    status (as :func:`flexarm_model.kernels.rhs_accelerations`), iterations, residual,
    worst, e, q_dd.
    """
    (dim, tab, sel, c, n_o, ang, tol, max_iter, mtab, M_w, f_w, f_x, kidx, kval, cidx, cval,
     n_m, idx_d, idx_p, kla, kua, arow, acol, arow_sel, acol_c, def_el, def_loc, gx, gcon,
     kg, n_g, eps_sel, DB, MB) = consts
    n_q = q.shape[0]
    qdd = np.zeros(n_q)
    status, it, res, worst, e, xd = kinematics_banded(
        x, q, q_dot, dim, tab, sel, c, n_o, ang, tol, max_iter, have_lu, AB, apiv, kla, kua,
        arow, acol, arow_sel, acol_c, DB)
    if status != K.KIN_OK:
        return status, it, res, worst, e, qdd
    types, cols, ncols, rows, nrows, par, bases, n_e = tab
    s = np.empty(n_e)
    K.evaluate_curvature(x, xd, dim, types, cols, ncols, rows, nrows, par, bases, s)
    mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, n_w = mtab
    w = np.empty(n_w)
    sw = np.empty(n_w)
    mass_blocks(x, xd, dim, mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, w, MB, sw)
    GB = np.empty((n_g, 3 * kg + 1))
    assemble_G(GB, kg, 1.0, MB, mtab, M_w, gx, DB, tab, def_el, def_loc, sel, gcon,
               False, 0.0, 0.0, kidx, kval, cidx, cval, eps_sel)
    rhs = np.zeros(n_g)
    # nodal forces: W_x^T (f_w - M_w s_w) + f_x
    for k in range(mtypes.shape[0]):
        r0 = mrows[k]
        nr = mnrows[k]
        for i in range(nr):
            acc = f_w[r0 + i]
            for i2 in range(nr):
                acc -= M_w[r0 + i, r0 + i2] * sw[r0 + i2]
            if acc != 0.0:
                for j in range(mncols[k]):
                    p = gx[mcols[k, j]]
                    if p >= 0:
                        rhs[p] += MB[k, i, j] * acc
    for j in range(f_x.shape[0]):
        p = gx[j]
        if p >= 0:
            rhs[p] += f_x[j]
    # generalized forces Q of the free coordinates: u - K eps - C eps_dot
    Q = np.zeros(n_q)
    for i in range(n_m):
        Q[i] = u[i]
    for t in range(kval.shape[0]):
        Q[n_m + kidx[t, 0]] -= kval[t] * q[n_m + kidx[t, 1]]
    for t in range(cval.shape[0]):
        Q[n_m + cidx[t, 0]] -= cval[t] * q_dot[n_m + cidx[t, 1]]
    for a in range(idx_d.shape[0]):
        iq = idx_d[a]
        d = sel[n_o + iq]
        k, i = def_el[d], def_loc[d]
        v = Q[iq]
        if v != 0.0:
            for j in range(ncols[k]):
                p = gx[cols[k, j]]
                if p >= 0:
                    rhs[p] += DB[k, i, j] * v
    # constrained rows: A_k x_dd = e_dd,k - s_k
    for p in range(n_o):
        rhs[gcon[p]] = -s[sel[p]]
    for a in range(idx_p.shape[0]):
        p = n_o + idx_p[a]
        rhs[gcon[p]] = qdd_p[a] - s[sel[p]]
    piv = np.empty(n_g, dtype=np.int64)
    if not band_factor(GB, kg, kg, piv):
        return MASSLESS, it, res, worst, e, qdd
    band_solve(GB, kg, kg, piv, rhs)
    for a in range(idx_d.shape[0]):
        iq = idx_d[a]
        d = sel[n_o + iq]
        k, i = def_el[d], def_loc[d]
        acc = s[d]
        for j in range(ncols[k]):
            p = gx[cols[k, j]]
            if p >= 0:
                acc += DB[k, i, j] * rhs[p]
        qdd[iq] = acc
    for a in range(idx_p.shape[0]):
        qdd[idx_p[a]] = qdd_p[a]
    return status, it, res, worst, e, qdd


# ---------------------------------------------------------------- compiled Radau on the banded path
@njit(**_opts)
def banded_plant_rhs(t, y, u, x_last, q_last, e_last, AB, apiv, have, max_jump, idx_p, prof,
                     sc):
    """:func:`flexarm_model.kernels.plant_rhs` on the banded path: [q_dot, q_dd] at time t
    with the banded KIN workspace (x_last, q_last, e_last, AB, apiv, have) updated in place.
    Returns (status, f) as plant_rhs."""
    n = q_last.shape[0]
    f = np.empty(2 * n)
    q = y[:n].copy()
    qd = y[n:].copy()
    kinds_m, par_m, kinds_f, par_f, idx_f, knots = prof
    qdd_p = np.empty(idx_p.shape[0])
    for k in range(idx_p.shape[0]):
        i = idx_p[k]
        q[i], qd[i], qdd_p[k] = K.profile_eval(kinds_m[k], par_m[k], knots, t)
    uu = u.copy()
    for j in range(idx_f.shape[0]):
        uu[idx_f[j]] += K.profile_eval(kinds_f[j], par_f[j], knots, t)[0]
    jump = 0.0
    for i in range(n):
        d = abs(q[i] - q_last[i])
        if not d <= jump:
            jump = d
    if not jump <= max_jump:
        return K.PLANT_JUMP, f
    x = predict_banded(x_last, q_last, q, AB, apiv, sc[19], sc[20], sc[23], sc[24], sc[3],
                       sc[4], have[0])
    status, it, res, worst, e, qdd = sparse_accelerations(x, q, qd, uu, qdd_p, have[0], AB,
                                                          apiv, sc)
    have[0] = False
    if status != K.KIN_OK:
        return status, f
    have[0] = True
    x_last[:] = x
    q_last[:] = q
    e_last[:] = e
    f[:n] = qd
    f[n:] = qdd
    for k in range(idx_p.shape[0]):
        f[idx_p[k]] = 0.0
        f[n + idx_p[k]] = 0.0
    return 0, f


@njit(**_opts)
def _banded_f(t, y, t_ok, y_ok, u, ws, consts):
    """plant_rhs at (t, y), with continuation from (t_ok[0], y_ok), the last successful call.

    plant_rhs refuses a state more than its max_jump from the last KIN solution
    (K.PLANT_JUMP; see docs/formulation.md, KIN: a far jump could converge to a mirrored
    assembly). Then the path from y_ok to y is split into 2, then 8 equal pieces, as
    :meth:`flexarm_model.kinematics.Kinematics.predict` does in Python; a state still
    farther is left failed (the step is too large). On success y_ok becomes y.
    Returns (status, f, evaluations).
    """
    st, f = banded_plant_rhs(t, y, u, *ws, *consts)
    nfev = 1
    pieces = 2
    n = y.shape[0]
    while st == K.PLANT_JUMP and pieces <= 8:
        y_start = y_ok.copy()
        t_start = t_ok[0]
        ys = np.empty(n)
        for k in range(1, pieces + 1):
            if k == pieces:
                ys[:] = y
                ts = t
            else:
                for j in range(n):
                    ys[j] = y_start[j] + (k / pieces) * (y[j] - y_start[j])
                ts = t_start + (k / pieces) * (t - t_start)
            st, f = banded_plant_rhs(ts, ys, u, *ws, *consts)
            nfev += 1
            if st != 0:
                break
            y_ok[:] = ys
            t_ok[0] = ts
        pieces *= 4
    if st == 0:
        y_ok[:] = y
        t_ok[0] = t
    return st, f, nfev


@njit(**_opts)
def _banded_initial_step(y, f0, t_ok, y_ok, t0, t_end, rtol, atol, max_step, u, ws, consts):
    """Starting step of HW I (Solving ODEs I, sec. II.4), for an error of order 3 + 1.

    Returns (h, evaluations); h = 1e-6 (t_end - t0) if the trial evaluation fails.
    """
    span = t_end - t0
    scale = atol + rtol * np.abs(y)
    d0 = K._radau_rms(y, scale)
    d1 = K._radau_rms(f0, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, span)
    y1 = y + h0 * f0
    st, f1 = banded_plant_rhs(t0 + h0, y1, u, *ws, *consts)
    if st != 0:
        return min(1e-6 * span, max_step), 1
    y_ok[:] = y1
    t_ok[0] = t0 + h0
    d2 = K._radau_rms(f1 - f0, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 4.0)
    return min(100.0 * h0, h1, span, max_step), 1


@njit(**_opts)
def radau5_banded(y0, t0, t_end, t_eval, dense, rtol, atol, h_first, max_step, max_steps, frozen,
                 thet, newton_tol, u, tableau, ws, consts):
    """RADAU5 of :func:`flexarm_model.kernels.radau5_plant` (same parameters, step control,
    outputs and statistics) on :func:`banded_plant_rhs`, with the Newton systems solved by
    the banded augmented matrix (:func:`_banded_factor`, :func:`_banded_solve`); ``consts``
    is ``(max_jump, idx_p, prof, structure constants)`` and ``ws`` the banded KIN workspace
    ``(x_last, q_last, e_last, AB, apiv, have)``. Its "Jacobian" is the element blocks at a
    state (one right-hand side), so ``njev`` counts those.
    """
    c, T, TI, P, E, gamma, alpha, beta = tableau
    n = y0.shape[0]
    eps = 2.220446049250313e-16
    nit = K.NEWTON_MAX_ITER
    safe = 0.9
    facl, facr = 5.0, 0.125  # step size change between 1/5 and 8 (RADAU5's FACL, FACR)
    quot1, quot2 = 1.0, 1.2  # keep h and the LU factors when hnew/h is in [quot1, quot2]
    fnewt = newton_tol if newton_tol > 0.0 else max(10.0 * eps / rtol, min(0.03, np.sqrt(rtol)))
    span = t_end - t0
    stats = np.zeros(7, dtype=np.int64)
    nfev, njev, nlu, nstep, naccpt, nrejct, nnewt = 0, 0, 0, 0, 0, 0, 0
    plant_status = 0

    # outputs
    if dense:
        m_out = t_eval.shape[0]
        t_out = t_eval.copy()
    else:
        m_out = 64
        t_out = np.empty(m_out)
    y_out = np.empty((m_out, n))
    k_out = 0

    y = y0.copy()
    t = t0
    y_fail = y0.copy()
    y_ok = y0.copy()       # state of the last successful plant_rhs: the KIN predictor's base
    t_ok = np.array([t0])  # and its time
    st, f0, ne = _banded_f(t, y, t_ok, y_ok, u, ws, consts)
    nfev += ne
    if st != 0:
        stats[0] = nfev
        return K.RADAU_PLANT_FAILED, t_out[:0], y_out[:0], stats, t, y_fail, st
    if dense:
        while k_out < m_out and t_eval[k_out] <= t0:
            y_out[k_out] = y
            k_out += 1
    else:
        t_out[0] = t
        y_out[0] = y
        k_out = 1

    if h_first > 0.0:
        h = min(h_first, max_step, span)
    else:
        h, ne = _banded_initial_step(y, f0, t_ok, y_ok, t0, t_end, rtol, atol, max_step, u, ws,
                                    consts)
        nfev += ne
    sc = consts[3]
    kg, n_g = sc[29], sc[30]
    Jb = (sc[32].copy(), sc[33].copy())   # element blocks at the Jacobian's state
    nq = n // 2
    free_q = np.empty(nq, dtype=np.bool_)
    for i in range(nq):
        free_q[i] = not frozen[i]
    Sr = np.empty((n_g, 3 * kg + 1))
    Sc = np.empty((n_g, 3 * kg + 1), dtype=np.complex128)
    pr = np.empty(n_g, dtype=np.int64)
    pc = np.empty(n_g, dtype=np.int64)
    mur = 1.0
    muc = complex(1.0, 0.0)
    st, ne = _banded_jacobian(t, y, t_ok, y_ok, u, Jb, ws, consts)
    nfev += ne
    njev += 1
    if st != 0:
        stats[0], stats[1] = nfev, njev
        return K.RADAU_PLANT_FAILED, t_out[:k_out], y_out[:k_out], stats, t, y_fail, st
    caljac = True          # J is evaluated at the current (t, y)
    need_lu = True
    first = True
    reject = False
    last = False
    faccon = 1.0
    theta = thet
    hacc = h
    erracc = 1e-2
    h_old = h
    Z = np.zeros((3, n))
    W = np.zeros((3, n))
    F = np.zeros((3, n))
    Q = np.zeros((3, n))    # collocation polynomial of the last accepted step
    Z3_old = np.zeros(n)
    have_poly = False
    scale = np.empty(n)
    g1 = np.empty(n)
    gc = np.empty(n, dtype=np.complex128)
    ze = np.empty(n)
    err = np.empty(n)
    ynew = np.empty(n)
    ys = np.empty(n)
    status = K.RADAU_OK

    while t < t_end:
        if nstep >= max_steps:
            status = K.RADAU_MAX_STEPS
            break
        h_min = 10.0 * eps * max(abs(t), abs(t_end))
        if h < h_min:
            # persistent plant failures since the last accepted step: report the plant's state
            status = K.RADAU_PLANT_FAILED if plant_status != 0 else K.RADAU_STEP_TOO_SMALL
            break
        if t + 1.0001 * h >= t_end:
            if h != t_end - t:
                need_lu = True
            h = t_end - t
            last = True
        if need_lu:
            mur = gamma / h
            muc = complex(alpha / h, beta / h)
            ok = _banded_factor(Jb, mur, Sr, pr, consts) and _banded_factor(Jb, muc, Sc, pc, consts)
            nlu += 1
            need_lu = False
            if not ok:  # singular iteration matrix: smaller step (RADAU5: at most 5 times)
                h *= 0.5
                need_lu = True
                last = False
                reject = True
                nstep += 1
                continue
        nstep += 1

        # starting guess: extrapolated collocation polynomial of the last step (HW eq. 8.12)
        if have_poly:
            for i in range(3):
                s = 1.0 + c[i] * h / h_old
                for j in range(n):
                    Z[i, j] = s * (Q[0, j] + s * (Q[1, j] + s * Q[2, j])) - Z3_old[j]
        else:
            Z[:, :] = 0.0
        for a in range(3):
            for j in range(n):
                W[a, j] = TI[a, 0] * Z[0, j] + TI[a, 1] * Z[1, j] + TI[a, 2] * Z[2, j]
        for j in range(n):
            scale[j] = atol[j] + rtol * abs(y[j])

        # simplified Newton (HW eq. 8.15-8.17, stopping rule 8.10-8.13)
        faccon = max(faccon, eps) ** 0.8
        theta = abs(thet)
        converged = False
        hhfac = 0.5
        plant_bad = False
        dyno_old = 1.0
        thq_old = 1.0
        newt = 0
        fr = gamma / h
        ar, br = alpha / h, beta / h
        while newt < nit:
            for i in range(3):
                for j in range(n):
                    ys[j] = y[j] + Z[i, j]
                st, fi, ne = _banded_f(t + c[i] * h, ys, t_ok, y_ok, u, ws, consts)
                nfev += ne
                if st != 0:
                    plant_bad = True
                    plant_status = st
                    y_fail[:] = ys
                    break
                F[i] = fi
            if plant_bad:
                break
            newt += 1
            nnewt += 1
            for j in range(n):
                a0 = TI[0, 0] * F[0, j] + TI[0, 1] * F[1, j] + TI[0, 2] * F[2, j]
                a1 = TI[1, 0] * F[0, j] + TI[1, 1] * F[1, j] + TI[1, 2] * F[2, j]
                a2 = TI[2, 0] * F[0, j] + TI[2, 1] * F[1, j] + TI[2, 2] * F[2, j]
                g1[j] = a0 - fr * W[0, j]
                gc[j] = complex(a1 - (ar * W[1, j] - br * W[2, j]),
                                a2 - (br * W[1, j] + ar * W[2, j]))
            _banded_solve(Sr, pr, Jb, mur, free_q, consts, g1)
            _banded_solve(Sc, pc, Jb, muc, free_q, consts, gc)
            acc = 0.0
            for j in range(n):
                r0 = g1[j] / scale[j]
                r1 = gc[j].real / scale[j]
                r2 = gc[j].imag / scale[j]
                acc += r0 * r0 + r1 * r1 + r2 * r2
            dyno = np.sqrt(acc / (3 * n))
            if not np.isfinite(dyno):
                break
            if newt > 1 and newt < nit:
                thq = dyno / dyno_old
                if newt == 2:
                    theta = thq
                else:
                    theta = np.sqrt(thq * thq_old)
                thq_old = thq
                if theta < 0.99:
                    faccon = theta / (1.0 - theta)
                    dyth = faccon * dyno * theta ** (nit - 1 - newt) / fnewt
                    if dyth >= 1.0:  # predicted not to converge in time: smaller step
                        qnewt = max(1e-4, min(20.0, dyth))
                        hhfac = 0.8 * qnewt ** (-1.0 / (4.0 + nit - 1 - newt))
                        break
                else:
                    break
            dyno_old = max(dyno, eps)
            for j in range(n):
                W[0, j] += g1[j]
                W[1, j] += gc[j].real
                W[2, j] += gc[j].imag
            for i in range(3):
                for j in range(n):
                    Z[i, j] = T[i, 0] * W[0, j] + T[i, 1] * W[1, j] + T[i, 2] * W[2, j]
            if faccon * dyno <= fnewt or dyno == 0.0:
                converged = True
                break

        if not converged:
            # unexpected step rejection (RADAU5 label 78 and the slow-convergence exit)
            h *= hhfac
            reject = True
            last = False
            need_lu = True
            if not caljac and not plant_bad:
                st, ne = _banded_jacobian(t, y, t_ok, y_ok, u, Jb, ws, consts)
                nfev += ne
                njev += 1
                caljac = True
                if st != 0:
                    status, plant_status = K.RADAU_PLANT_FAILED, st
                    y_fail[:] = y
                    break
            continue

        # error estimate (HW eq. 8.19-8.20)
        for j in range(n):
            ynew[j] = y[j] + Z[2, j]
            ze[j] = (E[0] * Z[0, j] + E[1] * Z[1, j] + E[2] * Z[2, j]) / h
            err[j] = f0[j] + ze[j]
            scale[j] = atol[j] + rtol * max(abs(y[j]), abs(ynew[j]))
        _banded_solve(Sr, pr, Jb, mur, free_q, consts, err)
        err_norm = K._radau_rms(err, scale)
        if err_norm >= 1.0 and (first or reject):
            for j in range(n):
                ys[j] = y[j] + err[j]
            st, fe = banded_plant_rhs(t, ys, u, *ws, *consts)  # no continuation: err may be large
            nfev += 1
            if st == 0:
                y_ok[:] = ys
                t_ok[0] = t
                for j in range(n):
                    err[j] = fe[j] + ze[j]
                _banded_solve(Sr, pr, Jb, mur, free_q, consts, err)
                err_norm = K._radau_rms(err, scale)
        if not np.isfinite(err_norm):
            err_norm = 1e10

        fac = min(safe, safe * (1.0 + 2.0 * nit) / (newt + 2.0 * nit))
        quot = max(facr, min(facl, err_norm ** 0.25 / fac))
        hnew = h / quot

        if err_norm < 1.0:
            st, fnew, ne = _banded_f(t + h if not last else t_end, ynew, t_ok, y_ok, u, ws, consts)
            nfev += ne
            if st != 0:  # should not happen next to the converged stage 3; be safe
                plant_status = st
                y_fail[:] = ynew
                h *= 0.5
                reject = True
                last = False
                need_lu = True
                continue
            first = False
            naccpt += 1
            plant_status = 0  # failures before this accepted step were resolved
            # predictive controller of Gustafsson (HW eq. 8.25)
            if naccpt > 1:
                facgus = (hacc / h) * (err_norm * err_norm / erracc) ** 0.25 / safe
                facgus = max(facr, min(facl, facgus))
                quot = max(quot, facgus)
                hnew = h / quot
            hacc = h
            erracc = max(1e-2, err_norm)
            # collocation polynomial of this step, outputs inside it
            for k in range(3):
                for j in range(n):
                    Q[k, j] = P[0, k] * Z[0, j] + P[1, k] * Z[1, j] + P[2, k] * Z[2, j]
            t_new = t_end if last else t + h
            if dense:
                while k_out < m_out and t_eval[k_out] <= t_new:
                    if t_eval[k_out] == t_new:
                        y_out[k_out] = ynew
                    else:
                        K._radau_dense(Q, y, (t_eval[k_out] - t) / h, y_out[k_out])
                    k_out += 1
            else:
                if k_out == m_out:
                    m_out *= 2
                    t2 = np.empty(m_out)
                    y2 = np.empty((m_out, n))
                    t2[:k_out] = t_out[:k_out]
                    y2[:k_out] = y_out[:k_out]
                    t_out, y_out = t2, y2
                t_out[k_out] = t_new
                y_out[k_out] = ynew
                k_out += 1
            Z3_old[:] = Z[2]
            have_poly = True
            h_old = h
            t = t_new
            y[:] = ynew
            f0 = fnew
            if reject:
                hnew = min(hnew, h)
            reject = False
            hnew = min(hnew, max_step)
            if last:
                break
            if theta > thet:
                st, ne = _banded_jacobian(t, y, t_ok, y_ok, u, Jb, ws, consts)
                nfev += ne
                njev += 1
                caljac = True
                if st != 0:
                    status, plant_status = K.RADAU_PLANT_FAILED, st
                    y_fail[:] = y
                    break
                h = hnew
                need_lu = True
            else:
                caljac = False
                qt = hnew / h
                if not (qt >= quot1 and qt <= quot2):
                    h = hnew
                    need_lu = True
        else:
            # step rejected by the error test
            reject = True
            last = False
            if first:
                h *= 0.1
            else:
                h = hnew
            if naccpt >= 1:
                nrejct += 1
            need_lu = True

    stats[0], stats[1], stats[2], stats[3] = nfev, njev, nlu, nstep
    stats[4], stats[5], stats[6] = naccpt, nrejct, nnewt
    if status != K.RADAU_PLANT_FAILED:
        y_fail[:] = y
    return status, t_out[:k_out], y_out[:k_out], stats, t, y_fail, plant_status



@njit(**_opts)
def _banded_jacobian(t, y, t_ok, y_ok, u, Jb, ws, consts):
    """The element blocks (Jacobian blocks of the deformations and mass coordinates) at
    (t, y) into Jb: the data of the Newton matrices. Returns (status, evaluations)."""
    st, f, ne = _banded_f(t, y, t_ok, y_ok, u, ws, consts)
    if st != 0:
        return st, ne
    sc = consts[3]
    Jb[0][:, :, :] = sc[32]
    Jb[1][:, :, :] = sc[33]
    return 0, ne


@njit(**_opts)
def _banded_factor(Jb, mu, S, piv, consts):
    """Banded LU of the augmented Newton matrix [[M_x + A_e^T (C / mu + K / mu^2) A_e,
    -A_k^T], [A_k, 0]] (mu real or complex; the first block row of mu^2 M_x + ... divided by
    mu^2, which keeps the constraint rows on the scale of the mass, as in the evaluation)
    from the blocks Jb; False if singular."""
    sc = consts[3]
    assemble_G(S, sc[29], 1.0, Jb[1], sc[8], sc[9], sc[27], Jb[0], sc[1], sc[25], sc[26],
               sc[2], sc[28], True, 1.0 / mu, 1.0 / (mu * mu), sc[12], sc[13], sc[14], sc[15],
               sc[31])
    return band_factor(S, sc[29], sc[29], piv)


@njit(**_opts)
def _banded_solve(S, piv, Jb, mu, free_q, consts, r):
    """Solve (mu I - J) x = r, r = [r_1; r_2] (2 n_q,) overwritten, with J = [[0, P], [-Mbar^-1
    Kbar, -Mbar^-1 Cbar]]: x_2 = r_2 / mu - (mu^2 Mbar + mu Cbar + Kbar)^-1 (Cbar r_2 +
    Kbar (r_2 / mu + r_1)) (the Schur complement solved by the augmented matrix of
    :func:`_banded_factor`), x_1 = (r_1 + P x_2) / mu."""
    sc = consts[3]
    tab, sel, n_o, kidx, kval, cidx, cval, n_m, idx_d = (sc[1], sc[2], sc[4], sc[12], sc[13],
                                                          sc[14], sc[15], sc[16], sc[17])
    def_el, def_loc, gx, kg = sc[25], sc[26], sc[27], sc[29]
    cols, ncols = tab[1], tab[2]
    DB = Jb[0]
    nq = free_q.shape[0]
    g = np.zeros_like(r[:nq])
    for t in range(kval.shape[0]):
        a, b = kidx[t, 0], kidx[t, 1]
        g[n_m + a] += kval[t] * (r[nq + n_m + b] / mu + r[n_m + b])
    for t in range(cval.shape[0]):
        a, b = cidx[t, 0], cidx[t, 1]
        g[n_m + a] += cval[t] * r[nq + n_m + b]
    rhs = np.zeros_like(S[:, 0])
    mu2 = mu * mu
    for a in range(idx_d.shape[0]):
        iq = idx_d[a]
        d = sel[n_o + iq]
        k, i = def_el[d], def_loc[d]
        v = g[iq] / mu2
        if v != 0.0:
            for j in range(ncols[k]):
                p = gx[cols[k, j]]
                if p >= 0:
                    rhs[p] += DB[k, i, j] * v
    band_solve(S, kg, kg, piv, rhs)
    x2 = np.empty_like(g)
    for i in range(nq):
        x2[i] = r[nq + i] / mu
    for a in range(idx_d.shape[0]):
        iq = idx_d[a]
        d = sel[n_o + iq]
        k, i = def_el[d], def_loc[d]
        acc = rhs[0] * 0.0
        for j in range(ncols[k]):
            p = gx[cols[k, j]]
            if p >= 0:
                acc += DB[k, i, j] * rhs[p]
        x2[iq] -= acc
    for i in range(nq):
        r[nq + i] = x2[i]
        if free_q[i]:
            r[i] = (r[i] + x2[i]) / mu
        else:
            r[i] = r[i] / mu
