"""KIN: Newton on D^(sel)(x) = (0, q), DF, x_dot and the convective term (paper eq. 3-8)."""
import numpy as np

from .assembly import evaluate_curvature, evaluate_jacobian, evaluate_values
from .codes import kernel
from .sparse_lu import sparse_lu_factor, sparse_lu_solve
from .structs import KinModel


# ---------------------------------------------------------------- KIN + DYN in one call
KIN_OK, KIN_NOT_CONVERGED, KIN_SINGULAR = 0, 1, 2


@kernel
def kinematics_solve(x, q, q_dot, km, fac, have_lu, positions_only=False):
    """Newton on D^(sel)(x) = (0, q); DF; x_dot; (D^2F q_dot) q_dot (paper eq. 3-8).

    ``km`` is the mechanism as KIN sees it (:class:`.structs.KinModel`: the deformation
    table, the selected deformations, the calculable coordinates, tolerances). ``x`` is the
    predictor on entry and the solution on exit. ``fac`` (see
    :func:`new_factors`) holds the sparse LU of A at the previous solution (used for
    chord iterations when ``have_lu``) and is overwritten with the factorization at the
    new solution: one factorization per configuration serves DF and the convective term.
    Chord iterations need only the deformation values, so the first residual (at the
    predictor) is evaluated without the Jacobian; later iterates, usually the solution,
    get the full evaluation. With ``positions_only`` only x is computed (DF and the rates
    are returned as zeros, De is current only if a full Newton step needed it, and the
    factors are left as they were after a chord solve).

    Returns
    -------
    status, iterations, residual, worst (index into sel), e, De, DF (n_x, n_q), x_dot, D2F_qdqd
    """
    km = KinModel(*km)
    dim, sel, c, n_o = km.dim, km.sel, km.c, km.n_o
    types, cols, ncols, rows, nrows, par, bases, n_e = km.tab
    n_x = x.shape[0]
    n_sel = sel.shape[0]
    n_q = q.shape[0]
    n_c = c.shape[0]
    e = np.empty(n_e)
    De = np.zeros((n_e, n_x))
    r = np.empty((n_sel, 1))
    dx = np.empty((n_c, 1))
    status, it, res, worst, de_ok = _kin_newton(x, q, km, fac, have_lu, positions_only, e, De,
                                                r, dx)
    DF = np.zeros((n_x, n_q))
    xd = np.zeros(n_x)
    z = np.zeros(n_x)
    if status == KIN_OK and not de_ok and not positions_only:
        # De at the solution, for DF
        evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, e, De)
    if status != KIN_OK or positions_only:
        return status, it, res, worst, e, De, DF, xd, z
    # one factorization at the solution serves DF and the convective term
    if not sparse_lu_factor(De, sel, c, fac):
        return KIN_SINGULAR, it, res, worst, e, De, DF, xd, z
    R = np.zeros((n_sel, n_q))
    for k in range(n_q):
        R[n_o + k, k] = 1.0
    Xc = np.empty((n_c, n_q))
    sparse_lu_solve(fac, R, Xc)
    for j in range(n_c):
        for k in range(n_q):
            DF[c[j], k] = Xc[j, k]
    _kin_rates(x, q_dot, DF, km, fac, r, dx, xd, z)
    return status, it, res, worst, e, De, DF, xd, z


@kernel(inline=True)
def _kin_rates(x, q_dot, DF, km, fac, r, dx, xd, z):
    """x_dot = DF q_dot (eq. 5) and the convective term z = (D^2F q_dot) q_dot (eq. 8) at x,
    with ``fac`` the factors of A at x: written into the calculable entries of xd and z
    (``r``, ``dx``: work of :func:`kinematics_solve`'s sizes)."""
    dim, sel, c = km.dim, km.sel, km.c
    types, cols, ncols, rows, nrows, par, bases, n_e = km.tab
    n_q = q_dot.shape[0]
    n_c = c.shape[0]
    for j in range(n_c):
        i = c[j]
        acc = 0.0
        for k in range(n_q):
            acc += DF[i, k] * q_dot[k]
        xd[i] = acc
    s = np.empty(n_e)
    evaluate_curvature(x, xd, dim, types, cols, ncols, rows, nrows, par, bases, s)
    for i in range(sel.shape[0]):
        r[i, 0] = -s[sel[i]]
    sparse_lu_solve(fac, r, dx)
    for j in range(n_c):
        z[c[j]] = dx[j, 0]


@kernel(inline=True)
def kinematics_kept_df(x, q, q_dot, DF, km, fac):
    """KIN for a q a tiny move from the last solution (:func:`.plant.plant_rhs_map`'s
    ``kept_df``), keeping its DF and the factors of A (``fac``): one values pass checks
    that the predictor x (the last solution + DF (q - q_last)) solves D^(sel)(x) = (0, q)
    to KIN's tolerance, then x_dot and the convective term as :func:`kinematics_solve`
    gives them, with the kept DF and factors (their change over the move is of the order
    of |dq| relative).

    Returns
    -------
    status (KIN_OK, or KIN_NOT_CONVERGED when the predictor's residual is above the
    tolerance: the caller then solves in full), e, x_dot, D2F_qdqd
    """
    km = KinModel(*km)
    dim, sel, c, n_o, ang, tol = km.dim, km.sel, km.c, km.n_o, km.ang, km.tol
    types, cols, ncols, rows, nrows, par, bases, n_e = km.tab
    n_x = x.shape[0]
    n_sel = sel.shape[0]
    e = np.empty(n_e)
    evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, e)
    target = np.zeros(n_sel)
    target[n_o:] = q
    r = np.empty((n_sel, 1))
    res, worst = _kin_residual(e, target, sel, ang, r)
    xd = np.zeros(n_x)
    z = np.zeros(n_x)
    if not res <= tol:
        return KIN_NOT_CONVERGED, e, xd, z
    dx = np.empty((c.shape[0], 1))
    _kin_rates(x, q_dot, DF, km, fac, r, dx, xd, z)
    return KIN_OK, e, xd, z


@kernel(inline=True)
def _kin_residual(e, target, sel, ang, r):
    """The residual r = e[sel] - target of KIN's Newton loop (angles wrapped to the nearest
    turn), in place; returns its largest magnitude (any non-finite entry wins) and where."""
    two_pi = 2.0 * np.pi
    res = 0.0
    worst = 0
    for i in range(sel.shape[0]):
        k = sel[i]
        v = e[k] - target[i]
        if ang[k]:
            v -= two_pi * np.round(v / two_pi)
        r[i, 0] = v
        if abs(v) > res or not np.isfinite(v):
            res = abs(v)
            worst = i
    return res, worst


@kernel(inline=True)
def _kin_newton(x, q, km, fac, have_lu, positions_only, e, De, r, dx):
    """The Newton loop of :func:`kinematics_solve` on D^(sel)(x) = (0, q): x (the predictor)
    and e, De, r, dx (work) updated in place. Returns status, iterations, residual, worst
    and whether De is current (evaluated at the last x)."""
    dim, sel, c, n_o, ang, tol, max_iter = km.dim, km.sel, km.c, km.n_o, km.ang, km.tol, km.max_iter
    types, cols, ncols, rows, nrows, par, bases, n_e = km.tab
    n_sel = sel.shape[0]
    n_c = c.shape[0]
    target = np.zeros(n_sel)
    target[n_o:] = q
    it = 0
    res = 0.0
    res_prev = np.inf
    worst = 0
    status = KIN_OK
    chord = have_lu
    de_ok = False
    while True:
        if chord and (it == 0 or positions_only):
            evaluate_values(x, dim, types, cols, ncols, rows, nrows, par, bases, e)
            de_ok = False
        else:
            evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, e, De)
            de_ok = True
        res, worst = _kin_residual(e, target, sel, ang, r)
        if res <= tol:
            break
        if it >= max_iter or not np.isfinite(res):
            status = KIN_NOT_CONVERGED
            break
        if chord and res > 0.1 * res_prev:
            chord = False  # slow chord convergence: switch to full Newton
        if not chord:
            if not de_ok:
                evaluate_jacobian(x, dim, types, cols, ncols, rows, nrows, par, bases, e, De)
                de_ok = True
            if not sparse_lu_factor(De, sel, c, fac):
                status = KIN_SINGULAR
                break
        sparse_lu_solve(fac, r, dx)
        for j in range(n_c):
            x[c[j]] -= dx[j, 0]
        res_prev = res
        it += 1
    return status, it, res, worst, de_ok


@kernel
def kinematics_positions(x_last, q_last, DF_last, max_jump, q, km, fac, have_lu, e, e_ref,
                         ang_k, ang_from):
    """x = F(q) only, predicted from a last solution (x_last, q_last, DF_last; read, never
    changed): the predictor x_last + DF_last (q - q_last), the Newton loop of
    :func:`kinematics_solve` with ``positions_only`` (the factors as it leaves them) and
    the angles of e made continuous against e_ref (:func:`unwrap_angles`); e (n_e,) is
    written in place. For monitoring outputs once per control period (the measurement of
    :func:`.pd_loop.pd_loop_block`). Each call allocates x, the predictor's product, the
    dense work matrix De (n_e x n_x) and the Newton residual and step.

    Returns
    -------
    status (a KIN status, or -1 when q is more than ``max_jump`` from q_last: nothing was
    solved, the caller continues in steps), iterations, residual, worst, x
    """
    kmt = KinModel(*km)
    n_q = q.shape[0]
    jump = 0.0
    for i in range(n_q):
        v = abs(q[i] - q_last[i])
        if not v <= jump:
            jump = v
    if not jump <= max_jump:
        return -1, 0, 0.0, 0, x_last.copy()
    x = x_last + DF_last @ (q - q_last)
    n_e = kmt.tab[7]
    De = np.zeros((n_e, x.shape[0]))
    r = np.empty((kmt.sel.shape[0], 1))
    dx = np.empty((kmt.c.shape[0], 1))
    status, it, res, worst, de_ok = _kin_newton(x, q, kmt, fac, have_lu, True, e, De, r, dx)
    if status == KIN_OK:
        unwrap_angles(e, q, e_ref, ang_k, ang_from)
    return status, it, res, worst, x


@kernel
def unwrap_angles(e, q, e_last, ks, srcs):
    """Keep angular deformations continuous, in place: e[ks[i]] moved by whole turns to the
    turn of q[srcs[i]] (srcs[i] >= 0, an input), of 0 (-1, rigid) or of e_last[ks[i]] (-2)
    (what ``Kinematics.unwrap`` documents)."""
    two_pi = 2.0 * np.pi
    for i in range(ks.shape[0]):
        k = ks[i]
        src = srcs[i]
        if src >= 0:
            ref = q[src]
        elif src == -1:
            ref = 0.0
        else:
            ref = e_last[k]
        e[k] += two_pi * np.round((ref - e[k]) / two_pi)
