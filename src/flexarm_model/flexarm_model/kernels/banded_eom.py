"""Compiled equations of motion at a cost linear in the model: the augmented nodal system.

The dense path (:func:`.eom.rhs_accelerations`) forms DF (n_x x n_q) and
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
(:func:`.banded_lu.band_factor`, LAPACK's dgbtf2 algorithm) at O(n b^2); without constraint
rows the augmented matrix is M_x alone, symmetric positive definite, and only its lower
band is assembled and factored by a banded Cholesky (:func:`.banded_lu.band_cholesky`,
about a quarter of the LU's work). A is block lower triangular in that order (one block per
element on a chain of beams): its LU factors only the diagonal blocks
(:func:`.banded_lu.band_factor_blocks`, the blocks ``ablk`` of :class:`.structs.BandedModel`).
The KIN Newton iteration uses the same LU of A; the predictor of the next configuration is x + A^-1 [0; dq]
(the dense path's x + DF dq without DF).

The compiled Radau (:func:`.banded_radau5.radau5_banded`, the Newton matrices in
:mod:`.banded_newton`) solves its Newton systems with the same
structure:
(mu I - J) on y = [q, q_dot] reduces to (mu^2 Mbar + mu Cbar + Kbar) dq = r, the Schur
complement of the augmented matrix with M_x -> mu^2 M_x + A_eps^T (mu C + K) A_eps
(Kbar, Cbar: the elastic stiffness and damping; the geometric and convective terms are left
out of the iteration matrix, which changes the convergence rate of the simplified Newton
iteration, not its solution).
"""
import numpy as np

from .assembly import evaluate_curvature, evaluate_values
from .banded_lu import (band_factor, band_factor_blocks, band_solve, band_solve_blocks,
                        band_cholesky, band_cholesky_solve)
from .codes import kernel
from .drive_profiles import profile_eval
from .element_kernels import (MAX_COORDS, MAX_DIRECTORS, element_jacobian,
                              mass_all)
from .kin import KIN_NOT_CONVERGED, KIN_OK, KIN_SINGULAR
from .plant import PLANT_JUMP
from .structs import BandedModel, BandedPlant, BandedScratch, BandedWorkspace, MassPattern

#: status when the augmented matrix is singular (Mbar_dd not positive definite), as
#: :func:`.eom.rhs_accelerations`
MASSLESS = 3


# ---------------------------------------------------------------- element blocks
@kernel
def jacobian_blocks(x, dim, types, cols, ncols, rows, nrows, par, bases, out_v, out_B):
    """e = D(x) and, per deformation element k, its Jacobian block out_B[k, :nrows, :ncols]
    over its own coordinates (:func:`.assembly.evaluate_jacobian` without the
    dense n_e x n_x matrix)."""
    xe = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    for k in range(types.shape[0]):
        for j in range(ncols[k]):
            xe[j] = x[cols[k, j]]
        # the element writes its gradient straight into its block (C-contiguous, as the
        # scratch g of the dense passes): entries it never writes stay zero
        element_jacobian(types[k], dim, xe, par, bases, k, out_v, rows[k], out_B[k], Q)


@kernel
def mass_blocks(x, a, dim, types, cols, ncols, rows, nrows, par, bases, out_v, out_B, out_s):
    """Mass coordinates w, their Jacobian blocks W_x (per mass element, over its own
    coordinates) and ((D^2 W) a) a (:func:`.assembly.evaluate_all` with
    ``mass=True`` without the dense n_w x n_x matrix)."""
    xe = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    ae = np.empty(MAX_COORDS)
    for k in range(types.shape[0]):
        for j in range(ncols[k]):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
        mass_all(types[k], dim, xe, ae, par, bases, k, out_v, rows[k], out_B[k], out_s, Q)


# ---------------------------------------------------------------- assembly
@kernel
def assemble_A(DB, amap, AB):
    """Band of A = D^(sel)_x^c from the Jacobian blocks DB: AB zeroed, then each structural
    entry t copied from DB's flat position amap[t, 0] to AB's amap[t, 1] (built by
    :class:`flexarm_model.sparse.SparseStructure` from A's row of each selected deformation
    and column of each calculable coordinate: no index arithmetic per evaluation)."""
    D = DB.reshape(DB.size)   # views: DB and AB are C-contiguous
    F = AB.reshape(AB.size)
    F[:] = 0.0
    for t in range(amap.shape[0]):
        F[amap[t, 1]] = D[amap[t, 0]]


@kernel
def _a_solve(AB, kl, ku, piv, bend, arow_sel, rhs, b):
    """b = A^-1 rhs (rhs in the sel order, b (n_sel,) in A's column order; A's factors by
    its diagonal blocks ``bend``, :func:`.banded_lu.band_factor_blocks`); returns b."""
    n = arow_sel.shape[0]
    for i in range(n):
        b[arow_sel[i]] = rhs[i]
    band_solve_blocks(AB, kl, ku, piv, bend, b)
    return b


@kernel
def _add_mass(GB, kg, scale, MB, mtab, M_w, gx, lower):
    """GB += scale W_x^T M_w W_x (the nodal mass matrix M_x in the augmented positions gx,
    band storage with kl = kg; ``lower``: only the entries on and below the diagonal), from
    the mass elements' Jacobian blocks MB, element by element as W_x^T (M_w W_x). The zero
    entries of the blocks (most of them: a node's position or direction depends on few of
    its element's coordinates) are skipped, which leaves every sum as it is. The reference
    assembly (:func:`assemble_G`); the evaluations use the precomputed products of
    :func:`_add_mass_pattern`."""
    mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, n_w = mtab
    Tm = np.empty((MB.shape[1], MB.shape[2]))
    nzr = np.empty((MB.shape[2], MB.shape[1]), dtype=np.int64)
    nzc = np.empty(MB.shape[2], dtype=np.int64)
    for k in range(mtypes.shape[0]):
        r0 = mrows[k]
        nr = mnrows[k]
        nc = mncols[k]
        for i1 in range(nr):
            for j2 in range(nc):
                Tm[i1, j2] = 0.0
        for j2 in range(nc):
            nzc[j2] = 0
        for i2 in range(nr):
            for j2 in range(nc):
                w = MB[k, i2, j2]
                if w != 0.0:
                    nzr[j2, nzc[j2]] = i2
                    nzc[j2] += 1
                    for i1 in range(nr):
                        m = M_w[k, i1, i2]
                        if m != 0.0:
                            Tm[i1, j2] += m * w
        for j1 in range(nc):
            p1 = gx[mcols[k, j1]]
            if p1 < 0:
                continue
            for j2 in range(nc):
                p2 = gx[mcols[k, j2]]
                if p2 < 0 or (lower and p2 > p1):
                    continue
                acc = 0.0
                for t in range(nzc[j1]):
                    i1 = nzr[j1, t]
                    acc += MB[k, i1, j1] * Tm[i1, j2]
                GB[p1, p2 - p1 + kg] += scale * acc


@kernel
def _add_mass_pattern(GB, scale, MB, mpat, lower):
    """GB += scale M_x as :func:`_add_mass`, from the precomputed products of
    :class:`.structs.MassPattern` (the nonzero terms W[i1, j1] M_w[i1, i2] W[i2, j2] of each
    element's block and their band positions: no search for the nonzero entries)."""
    mp = MassPattern(*mpat)
    ptr, fa, m, at = mp.ptr, mp.a, mp.m, mp.at
    W = MB.reshape(MB.size)    # a view: the scratch blocks are C-contiguous
    for k in range(mp.nlo.shape[0]):
        end = ptr[k] + mp.nlo[k] if lower else ptr[k + 1]
        for t in range(ptr[k], end):
            GB[at[t, 0], at[t, 1]] += scale * (m[t] * W[fa[t, 0]]) * W[fa[t, 1]]


@kernel
def _add_constraints(GB, kg, DB, tab, def_el, def_loc, sel, gcon, gx):
    """The constraint rows and columns of the augmented matrix: GB += [[0, -A_k^T], [A_k, 0]]
    (A_k the rows of A of the constrained deformations, from the Jacobian blocks DB)."""
    cols, ncols = tab[1], tab[2]
    for p in range(sel.shape[0]):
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


@kernel
def _add_elastic(GB, kg, idx, val, fac, DB, tab, def_el, def_loc, sel, eps_sel, gx):
    """GB += fac A_e^T V A_e, V the flexible coordinates' stiffness or damping (entries idx,
    val), A_e their rows of A (the Jacobian blocks DB)."""
    cols, ncols = tab[1], tab[2]
    for t in range(val.shape[0]):
        a, b2, v = idx[t, 0], idx[t, 1], fac * val[t]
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


@kernel
def assemble_G(GB, kg, scale, MB, mtab, M_w, gx, DB, tab, def_el, def_loc, sel, gcon,
               stiff, kc, ks, kidx, kval, cidx, cval, eps_sel):
    """Band (kl = ku = kg) of the augmented matrix [[scale M_x + A_e^T (kc C + ks K) A_e,
    -A_k^T], [A_k, 0]] (``stiff``: include the elastic terms, for the Newton matrices).

    gx[x index]: position of a free coordinate (-1 fixed); gcon[sel position]: position of
    a constrained row (-1 free). kidx (nnz, 2), kval: K_eps in coordinates; the same for C.
    eps_sel: sel position of flexible coordinate a. The reference assembly (the mass part
    by :func:`_add_mass`, element by element); the evaluations assemble the same matrix
    from the precomputed products of :func:`_add_mass_pattern`.
    """
    GB[:, :] = 0.0
    _add_mass(GB, kg, scale, MB, mtab, M_w, gx, False)
    _add_constraints(GB, kg, DB, tab, def_el, def_loc, sel, gcon, gx)
    if stiff:
        _add_elastic(GB, kg, kidx, kval, ks, DB, tab, def_el, def_loc, sel, eps_sel, gx)
        _add_elastic(GB, kg, cidx, cval, kc, DB, tab, def_el, def_loc, sel, eps_sel, gx)


# ---------------------------------------------------------------- KIN with the banded LU
@kernel
def kinematics_banded(x, q, q_dot, dim, tab, sel, c, n_o, ang, tol, max_iter, have_lu, AB, apiv,
                      kla, kua, ablk, amap, arow_sel, acol_c, DB, scr):
    """:func:`.kin.kinematics_solve` with the banded LU of A (AB, apiv; the
    factors at the previous solution serve chord iterations when ``have_lu``, and are
    overwritten with those at the new solution) and without DF: returns
    status, iterations, residual, worst, e, x_dot (DB holds the Jacobian blocks at x; e,
    x_dot and the work arrays are those of the scratch ``scr``,
    :class:`.structs.BandedScratch`)."""
    types, cols, ncols, rows, nrows, par, bases, n_e = tab
    n_sel = sel.shape[0]
    n_c = c.shape[0]
    sc = BandedScratch(*scr)
    e, target, r, xd, b = sc.e, sc.target, sc.r, sc.xd, sc.b
    target[:n_o] = 0.0
    target[n_o:] = q
    xd[:] = 0.0
    it = 0
    res = 0.0
    res_prev = np.inf
    worst = 0
    status = KIN_OK
    two_pi = 2.0 * np.pi
    chord = have_lu
    de_ok = False
    while True:
        if chord and it == 0:
            evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, e)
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
            status = KIN_NOT_CONVERGED
            break
        if chord and res > 0.1 * res_prev:
            chord = False
        if not chord:
            if not de_ok:
                jacobian_blocks(x, dim, types, cols, ncols, rows, nrows, par, bases, e, DB)
                de_ok = True
            assemble_A(DB, amap, AB)
            if not band_factor_blocks(AB, kla, kua, apiv, ablk):
                status = KIN_SINGULAR
                break
        _a_solve(AB, kla, kua, apiv, ablk, arow_sel, r, b)
        for j in range(n_c):
            x[c[j]] -= b[acol_c[j]]
        res_prev = res
        it += 1
    if status != KIN_OK:
        return status, it, res, worst, e, xd
    if not de_ok:
        jacobian_blocks(x, dim, types, cols, ncols, rows, nrows, par, bases, e, DB)
    assemble_A(DB, amap, AB)
    if not band_factor_blocks(AB, kla, kua, apiv, ablk):
        return KIN_SINGULAR, it, res, worst, e, xd
    for i in range(n_sel):
        r[i] = 0.0
    for i in range(q_dot.shape[0]):
        r[n_o + i] = q_dot[i]
    _a_solve(AB, kla, kua, apiv, ablk, arow_sel, r, b)
    for j in range(n_c):
        xd[c[j]] = b[acol_c[j]]
    return status, it, res, worst, e, xd


@kernel
def _predict_into(x, x_last, q_last, q, AB, apiv, kla, kua, ablk, arow_sel, acol_c, c, n_o,
                  have, r, b):
    """x = x_last + A^-1 [0; q - q_last], the Newton predictor (x_last itself without valid
    factors); r, b: scratch of n_sel entries."""
    x[:] = x_last
    if not have:
        return
    for i in range(n_o):
        r[i] = 0.0
    for i in range(q.shape[0]):
        r[n_o + i] = q[i] - q_last[i]
    _a_solve(AB, kla, kua, apiv, ablk, arow_sel, r, b)
    for j in range(c.shape[0]):
        x[c[j]] += b[acol_c[j]]


@kernel
def predict_banded(x_last, q_last, q, AB, apiv, kla, kua, ablk, arow_sel, acol_c, c, n_o,
                   have):
    """Newton predictor x_last + A^-1 [0; q - q_last] (x_last itself without valid factors),
    a new array (:func:`_predict_into`)."""
    x = np.empty_like(x_last)
    n_sel = arow_sel.shape[0]
    _predict_into(x, x_last, q_last, q, AB, apiv, kla, kua, ablk, arow_sel, acol_c, c, n_o,
                  have, np.empty(n_sel), np.empty(n_sel))
    return x


# ---------------------------------------------------------------- eq. 13, the augmented system
@kernel
def banded_accelerations(x, q, q_dot, u, qdd_p, have_lu, AB, apiv, bm):
    """KIN and the accelerations of eq. 13 through the augmented nodal system.

    ``bm`` is the mechanism's banded structure (:class:`.structs.BandedModel`, built by
    :class:`flexarm_model.sparse.SparseStructure`). Returns status (as
    :func:`.eom.rhs_accelerations`), iterations, residual, worst, e, q_dd (e and q_dd are
    arrays of the structure's scratch, :class:`.structs.BandedScratch`, overwritten by the
    next evaluation).
    """
    (dim, tab, sel, c, n_o, ang, tol, max_iter, mtab, M_w, f_w, f_x, kidx, kval, cidx, cval,
     n_m, idx_d, idx_p, kla, kua, ablk, acol, arow_sel, acol_c, amap, def_el, def_loc, gx, gcon,
     kg, n_g, eps_sel, DB, MB, mpat, sym, scr_t) = bm
    scr = BandedScratch(*scr_t)
    qdd = scr.qdd
    qdd[:] = 0.0
    status, it, res, worst, e, xd = kinematics_banded(
        x, q, q_dot, dim, tab, sel, c, n_o, ang, tol, max_iter, have_lu, AB, apiv, kla, kua,
        ablk, amap, arow_sel, acol_c, DB, scr_t)
    if status != KIN_OK:
        return status, it, res, worst, e, qdd
    types, cols, ncols, rows, nrows, par, bases, n_e = tab
    s = scr.s
    evaluate_curvature(x, xd, dim, types, cols, ncols, rows, nrows, par, bases, s)
    mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, n_w = mtab
    w = scr.w
    sw = scr.sw
    mass_blocks(x, xd, dim, mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, w, MB, sw)
    spd = n_g == c.shape[0]   # no constraint rows: the matrix is M_x, symmetric and PSD
    if spd:   # the lower band only (band_cholesky)
        GB = scr.GBl
        GB[:, :] = 0.0
        _add_mass_pattern(GB, 1.0, MB, mpat, True)
    else:
        GB = scr.GBf
        GB[:, :] = 0.0
        _add_mass_pattern(GB, 1.0, MB, mpat, False)
        _add_constraints(GB, kg, DB, tab, def_el, def_loc, sel, gcon, gx)
    rhs = scr.rhs
    rhs[:] = 0.0
    # nodal forces: W_x^T (f_w - M_w s_w) + f_x, over the entries of W that can be nonzero
    wptr, wij = mpat[5], mpat[6]
    g = scr.g
    for k in range(mtypes.shape[0]):
        r0 = mrows[k]
        nr = mnrows[k]
        # g = f_w - M_w s_w: each g[i] summed in the order of i2, the rows side by side (no
        # chain of dependent subtractions), the terms of s_w's zeros (a node position's
        # second rate) skipped
        for i in range(nr):
            g[i] = f_w[r0 + i]
        for i2 in range(nr):
            v = sw[r0 + i2]
            if v != 0.0:
                for i in range(nr):
                    g[i] -= M_w[k, i, i2] * v
        for t in range(wptr[k], wptr[k + 1]):
            i = wij[t, 0]
            rhs[wij[t, 2]] += MB[k, i, wij[t, 1]] * g[i]
    for j in range(f_x.shape[0]):
        p = gx[j]
        if p >= 0:
            rhs[p] += f_x[j]
    # generalized forces Q of the free coordinates: u - K eps - C eps_dot
    Q = scr.Q
    Q[:] = 0.0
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
    if spd:
        if not band_cholesky(GB, kg):
            return MASSLESS, it, res, worst, e, qdd
        band_cholesky_solve(GB, kg, rhs)
    else:
        piv = scr.gpiv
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


# ---------------------------------------------------------------- the plant on the banded path
@kernel
def banded_plant_rhs(t, y, u, ws, plant):
    """:func:`.plant.plant_rhs` on the banded path: [q_dot, q_dd] at time t with the banded
    KIN workspace ``ws`` (:class:`.structs.BandedWorkspace`) updated in place; ``plant`` is
    the constant data (:class:`.structs.BandedPlant`). Returns (status, f) as plant_rhs."""
    x_last, q_last, e_last, AB, apiv, have = BandedWorkspace(*ws)
    p = BandedPlant(*plant)
    max_jump, idx_p, prof = p.max_jump, p.idx_p, p.prof
    bm = BandedModel(*p.model)
    scr = BandedScratch(*bm.scr)
    n = q_last.shape[0]
    f = np.empty(2 * n)
    q, qd, qdd_p, uu = scr.q, scr.qd, scr.qdd_p, scr.uu
    q[:] = y[:n]
    qd[:] = y[n:]
    kinds_m, par_m, kinds_f, par_f, idx_f, knots = prof
    for k in range(idx_p.shape[0]):
        i = idx_p[k]
        q[i], qd[i], qdd_p[k] = profile_eval(kinds_m[k], par_m[k], knots, t)
    uu[:] = u
    for j in range(idx_f.shape[0]):
        uu[idx_f[j]] += profile_eval(kinds_f[j], par_f[j], knots, t)[0]
    jump = 0.0
    for i in range(n):
        d = abs(q[i] - q_last[i])
        if not d <= jump:
            jump = d
    if not jump <= max_jump:
        return PLANT_JUMP, f
    x = scr.x
    _predict_into(x, x_last, q_last, q, AB, apiv, bm.kla, bm.kua, bm.ablk, bm.arow_sel,
                  bm.acol_c, bm.c, bm.n_o, have[0], scr.r, scr.b)
    status, it, res, worst, e, qdd = banded_accelerations(x, q, qd, uu, qdd_p, have[0], AB,
                                                          apiv, p.model)
    have[0] = False
    if status != KIN_OK:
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
