"""d q_dd / d q_dot of the plant at a KIN solution, without a KIN solve or eq. 13 per column.

For fixed t and q the accelerations of eq. 13 depend on q_dot only through

* the convective terms: x_dot = DF q_dot, the KIN convective term z of eq. 8 (the solution
  of A z = -((D^2 e) x_dot) x_dot with the LU of KIN's Newton matrix A at the solution)
  and b_w = D_x w z + ((D^2 w) x_dot) x_dot, which enter h as -DW^T M_w b_w;
* the damping -C eps_dot of the flexible coordinates.

The positions x, DF, the LU of A, D_x w, DW = D_x w DF and the reduced mass matrix Mbar do
not depend on q_dot: they are taken from the last KIN solution (the plant's workspace) and
computed once per Jacobian. The second rates s(a) = ((D^2 e) a) a and ((D^2 w) a) a are
quadratic forms in a, so their gradients in a are exact from two evaluations per element
coordinate, d s / d a_j = (s(a + d e_j) - s(a - d e_j)) / (2 d) for any d (no truncation
error), element by element (:func:`curvature_gradients`); then
d x_dot / d q_dot = DF, and the prescribed accelerations do not depend on q_dot:
d q_dd_d / d q_dot = Mbar_dd^-1 d h_d / d q_dot.

A forward-difference column of the whole plant costs a KIN solve, DF (n_q solves with A's
LU) and eq. 13's O(n_w n_q^2) products; here all n_q columns together cost two second-rate
evaluations per element coordinate, one solve with A's LU for n_q right-hand sides and
O(n_w n_q^2) products, about one right-hand side in all.
"""
import numpy as np

from .assembly import evaluate_all
from .codes import kernel
from .drive_profiles import profile_eval
from .eom import eom_terms, spd_back, spd_factor
from .element_kernels import (MAX_COORDS, MAX_DIRECTORS, MAX_ROWS, element_curvature,
                              mass_all)
from .sparse_lu import sparse_lu_solve
from .structs import KinModel, KinWorkspace, MassModel, Plant


@kernel
def _element_second_rate(mv, mg, Q, t, xe, ae, dim, par, bases, k, mass, out):
    """s(a) of element k's outputs into out: ((D^2 e) a) a of a deformation element
    (as :func:`.assembly.evaluate_curvature`) or ((D^2 w) a) a of a mass element (as
    :func:`.assembly.evaluate_all`)."""
    if mass:
        mass_all(t, dim, xe, ae, par, bases, k, mv, 0, mg, out, Q)
    else:
        element_curvature(t, dim, xe, ae, par, bases, k, out, 0, Q)


@kernel
def curvature_gradients(x, a, dim, types, cols, ncols, rows, nrows, par, bases, mass, out_G):
    """out_G[i, j] = d s_i / d a_j of the second rates s(a) of a table at x (deformations, or
    mass coordinates when ``mass``), written only in each element's columns.

    s is quadratic in a: the central difference (s(a + d e_j) - s(a - d e_j)) / (2 d) is
    its gradient for any d, here d = max |a_e| over the element's coordinates (or 1 at rest),
    where the rounding is least.
    """
    mv = np.empty(MAX_ROWS)
    mg = np.empty((MAX_ROWS, MAX_COORDS))
    xe = np.empty(MAX_COORDS)
    Q = np.empty((MAX_DIRECTORS, 3, 7))
    ae = np.empty(MAX_COORDS)
    sp = np.empty(MAX_ROWS)
    sm = np.empty(MAX_ROWS)
    for k in range(types.shape[0]):
        nc = ncols[k]
        nr = nrows[k]
        an = 0.0
        for j in range(nc):
            xe[j] = x[cols[k, j]]
            ae[j] = a[cols[k, j]]
            an = max(an, abs(ae[j]))
        d = an if an > 0.0 else 1.0
        for jj in range(nc):
            a0 = ae[jj]
            ae[jj] = a0 + d
            _element_second_rate(mv, mg, Q, types[k], xe, ae, dim, par, bases, k, mass, sp)
            ae[jj] = a0 - d
            _element_second_rate(mv, mg, Q, types[k], xe, ae, dim, par, bases, k, mass, sm)
            ae[jj] = a0
            for i in range(nr):
                out_G[rows[k] + i, cols[k, jj]] = (sp[i] - sm[i]) / (2.0 * d)


@kernel
def plant_rate_jacobian(t, y, ws, plant, Jv, rates=True):
    """Jv = d q_dd / d q_dot of :func:`.plant.plant_rhs` at (t, y), from the KIN solution in ws.

    Parameters
    ----------
    t : float
        Time (s); the prescribed actuators' coordinates and rates are their profiles at t,
        as in plant_rhs.
    y : ndarray (2 n_q,)
        State [q, q_dot].
    ws : KinWorkspace
        Must hold the KIN solution at (t, y) with its LU factors (the last successful
        plant_rhs call was at (t, y)); not changed.
    plant : Plant
        The plant's data (:class:`.structs.Plant`).
    Jv : ndarray (n_q, n_q)
        Output: the rate Jacobian, zero in the prescribed rows and columns (their
        coordinates and rates are profiles).
    rates : bool
        False: only Mdd and L (Jv is left as it is).

    Returns
    -------
    ok : bool
        False (Jv, Mdd, L undefined) when ws does not hold the solution at (t, q) or its
        LU, or Mbar_dd is not positive definite; the caller then differentiates plant_rhs.
    Mdd : ndarray (n_d, n_d)
        Mbar_dd at q (rows and columns idx_d of eq. 13's reduced mass matrix).
    L : ndarray (n_d, n_d)
        Its Cholesky factor (:func:`.eom.spd_factor`).
    """
    x, q_last, DF, e_last, fac, have = KinWorkspace(*ws)
    p = Plant(*plant)
    km = KinModel(*p.kin)
    mm = MassModel(*p.mass)
    idx_d, idx_p = p.idx_d, p.idx_p
    n = q_last.shape[0]
    q = y[:n].copy()
    qd = y[n:].copy()
    kinds_m, par_m, kinds_f, par_f, idx_f, knots = p.prof
    for k in range(idx_p.shape[0]):
        i = idx_p[k]
        q[i], qd[i], _ = profile_eval(kinds_m[k], par_m[k], knots, t)
    nd = idx_d.shape[0]
    Mdd = np.zeros((nd, nd))
    if not have[0]:
        return False, Mdd, Mdd
    for i in range(n):
        if q[i] != q_last[i]:
            return False, Mdd, Mdd
    dim, sel, c = km.dim, km.sel, km.c
    types, cols, ncols, rows, nrows, par, bases, n_e = km.tab
    mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, n_w = mm.mtab
    n_x = x.shape[0]
    n_sel = sel.shape[0]
    n_c = c.shape[0]
    n_m = mm.n_m
    # x_dot = DF q_dot (DF is zero outside the calculable rows)
    xd = np.zeros(n_x)
    for i in range(n_x):
        acc = 0.0
        for k in range(n):
            acc += DF[i, k] * qd[k]
        xd[i] = acc
    # DW and Mbar at q (z only enters h and b, which are not used)
    Mbar, h, DW, b = eom_terms(x, xd, DF, np.zeros(n_x), q, qd, p.mass)
    for a in range(nd):
        for a2 in range(nd):
            Mdd[a, a2] = Mbar[idx_d[a], idx_d[a2]]
    L = np.zeros((nd, nd))
    ok = spd_factor(Mdd, L)
    if not ok or not rates:
        return ok, Mdd, L
    # gradients of both second rates in x_dot (element by element), times DF
    Ge = np.zeros((n_e, n_x))
    curvature_gradients(x, xd, dim, types, cols, ncols, rows, nrows, par, bases, False, Ge)
    Gw = np.zeros((n_w, n_x))
    curvature_gradients(x, xd, dim, mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, True,
                        Gw)
    w = np.empty(n_w)
    Dw = np.zeros((n_w, n_x))
    sw = np.empty(n_w)
    evaluate_all(x, xd, dim, mtypes, mcols, mncols, mrows, mnrows, mpar, mbases, True, w, Dw, sw)
    SE = np.zeros((n_e, nd))      # d s_e / d q_dot_d = Ge DF
    for k in range(types.shape[0]):
        for i in range(rows[k], rows[k] + nrows[k]):
            for jj in range(ncols[k]):
                col = cols[k, jj]
                g = Ge[i, col]
                if g != 0.0:
                    for a in range(nd):
                        SE[i, a] += g * DF[col, idx_d[a]]
    # dz = A^-1 (-d s_e[sel]) (eq. 8, one solve for all columns), scattered to x's rows
    R = np.empty((n_sel, nd))
    for i in range(n_sel):
        for a in range(nd):
            R[i, a] = -SE[sel[i], a]
    Zc = np.empty((n_c, nd))
    sparse_lu_solve(fac, R, Zc)
    DZ = np.zeros((n_x, nd))
    for jj in range(n_c):
        for a in range(nd):
            DZ[c[jj], a] = Zc[jj, a]
    # db_w = Gw DF + D_x w dz; both nonzero only in each mass element's columns
    DB = np.zeros((n_w, nd))
    for k in range(mtypes.shape[0]):
        for i in range(mrows[k], mrows[k] + mnrows[k]):
            for jj in range(mncols[k]):
                col = mcols[k, jj]
                g = Gw[i, col]
                dwv = Dw[i, col]
                if g != 0.0 or dwv != 0.0:
                    for a in range(nd):
                        DB[i, a] += g * DF[col, idx_d[a]] + dwv * DZ[col, a]
    # M_w db_w, block by block (one block per mass element)
    G = np.zeros((n_w, nd))
    for k in range(mtypes.shape[0]):
        r0, r1 = mrows[k], mrows[k] + mnrows[k]
        for i in range(r0, r1):
            for i2 in range(r0, r1):
                mv = mm.M_w[i, i2]
                if mv != 0.0:
                    for a in range(nd):
                        G[i, a] += mv * DB[i2, a]
    # dh_d / dq_dot_j = -(DW^T M_w db_w)_d - C (the damping of the flexible coordinates)
    n_eps = mm.C_eps.shape[0]
    hd = np.empty(nd)
    for i in range(n):
        for j in range(n):
            Jv[i, j] = 0.0
    for a in range(nd):
        j = idx_d[a]
        for a2 in range(nd):
            r = idx_d[a2]
            acc = 0.0
            for i in range(n_w):
                acc += DW[i, r] * G[i, a]
            hd[a2] = -acc
            if r >= n_m and j >= n_m and r - n_m < n_eps and j - n_m < n_eps:
                hd[a2] -= mm.C_eps[r - n_m, j - n_m]
        col = spd_back(L, hd)
        for a2 in range(nd):
            Jv[idx_d[a2], j] = col[a2]
    return True, Mdd, L
