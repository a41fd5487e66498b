"""Compiled RADAU5 over a whole run of the plant on the banded path (:mod:`.banded_eom`).

KNOWN DUPLICATE of :mod:`.radau5` (see :func:`radau5_banded`): the project writes each
integrator once, but a single driver for both structures slowed the dense one.
"""
import numpy as np

from .banded_eom import banded_plant_rhs
from .banded_lu import band_solve
from .banded_newton import banded_factor, banded_keep_blocks, banded_newton_storage, banded_solve
from .codes import kernel
from .plant import PLANT_JUMP
from .structs import BandedModel, BandedPlant
from .radau5 import (NEWTON_MAX_ITER, RADAU_MAX_STEPS, RADAU_OK, RADAU_PLANT_FAILED,
                     RADAU_STEP_TOO_SMALL, _radau_dense, _radau_rms)


@kernel
def _banded_f(t, y, t_ok, y_ok, u, ws, plant):
    """banded_plant_rhs at (t, y), with continuation from (t_ok[0], y_ok), the last successful
    call.

    plant_rhs refuses a state more than its max_jump from the last KIN solution
    (PLANT_JUMP; see docs/formulation.md, KIN: a far jump could converge to a mirrored
    assembly). Then the path from y_ok to y is split into 2, then 8 equal pieces, as
    :meth:`flexarm_model.kinematics.Kinematics.predict` does in Python; a state still
    farther is left failed (the step is too large). On success y_ok becomes y.
    Returns (status, f, evaluations).
    """
    st, f = banded_plant_rhs(t, y, u, ws, plant)
    nfev = 1
    pieces = 2
    n = y.shape[0]
    while st == PLANT_JUMP and pieces <= 8:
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
            st, f = banded_plant_rhs(ts, ys, u, ws, plant)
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


@kernel
def banded_jacobian(t, y, t_ok, y_ok, u, Jb, ws, plant):
    """The element blocks (Jacobian blocks of the deformations and mass coordinates) at
    (t, y) into Jb: the data of the Newton matrices. Returns (status, evaluations)."""
    st, f, ne = _banded_f(t, y, t_ok, y_ok, u, ws, plant)
    if st != 0:
        return st, ne
    banded_keep_blocks(Jb, plant)
    return 0, ne


@kernel
def _banded_initial_step(y, f0, t_ok, y_ok, t0, t_end, rtol, atol, max_step, u, ws, plant):
    """Starting step of HW I (Solving ODEs I, sec. II.4), for an error of order 3 + 1.

    Returns (h, evaluations); h = 1e-6 (t_end - t0) if the trial evaluation fails.
    """
    n = y.shape[0]
    span = t_end - t0
    scale = atol + rtol * np.abs(y)
    d0 = _radau_rms(y, scale)
    d1 = _radau_rms(f0, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, span)
    y1 = y + h0 * f0
    st, f1 = banded_plant_rhs(t0 + h0, y1, u, ws, plant)
    if st != 0:
        return min(1e-6 * span, max_step), 1
    y_ok[:] = y1
    t_ok[0] = t0 + h0
    d2 = _radau_rms(f1 - f0, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 4.0)
    return min(100.0 * h0, h1, span, max_step), 1


@kernel
def _dx_sumsq(v, off, n_q, fac, scale_x, pos_a, r, b, AB, apiv, kla, kua, arow_sel, n_o):
    """Sum over the positions norm's nodal coordinates of ((DF fac v[off:off + n_q])_k /
    scale_x_k)^2: DF dq = A^-1 [0; dq] (eq. 6-7) by the banded LU of A in the KIN workspace
    (r, b: scratch of n_sel entries, r zero on the rigid rows 0..n_o-1)."""
    for i in range(n_q):
        r[n_o + i] = fac * v[off + i]
    for i in range(r.shape[0]):
        b[arow_sel[i]] = r[i]
    band_solve(AB, kla, kua, apiv, b)
    acc = 0.0
    for k in range(pos_a.shape[0]):
        z = b[pos_a[k]] / scale_x[k]
        acc += z * z
    return acc


@kernel
def _pos_norm(err, nq, h, m_pos, scale_x, pos_a, r_sel, b_sel, AB, apiv, bm):
    """The positions norm of a local error estimate err = [dq, dq_dot] (:func:`_dx_sumsq`)."""
    acc = (_dx_sumsq(err, 0, nq, 1.0, scale_x, pos_a, r_sel, b_sel, AB, apiv, bm.kla, bm.kua,
                     bm.arow_sel, bm.n_o)
           + _dx_sumsq(err, nq, nq, h, scale_x, pos_a, r_sel, b_sel, AB, apiv, bm.kla, bm.kua,
                       bm.arow_sel, bm.n_o))
    return np.sqrt(acc / (2 * m_pos))


@kernel
def _scale_x(x_start, x_now, pos_x, atol_x, rtol, scale_x):
    """atol_x + rtol max(|x|, |x_now|) on the positions norm's nodal coordinates."""
    for k in range(pos_x.shape[0]):
        j = pos_x[k]
        scale_x[k] = atol_x + rtol * max(abs(x_start[j]), abs(x_now[j]))


@kernel
def radau5_banded(y0, t0, t_end, t_eval, dense, rtol, atol, h_first, max_step, max_steps, frozen,
                 thet, newton_tol, u, tableau, ws, plant, pos_x, pos_a, atol_x):
    """RADAU5 of :func:`.radau5.radau5_plant` on the banded path: d/dt y =
    :func:`.banded_eom.banded_plant_rhs`, the Newton systems by the banded augmented matrix.

    KNOWN DUPLICATE: this driver, :func:`_banded_f` and :func:`_banded_initial_step` are
    copies of :func:`.radau5.radau5_plant`, ``_radau_f`` and ``_radau_initial_step`` with
    only the plant evaluation and the Newton matrices' storage, Jacobian, factorization and
    solve swapped (:mod:`.banded_newton`); any change to the step control must be made in
    both. (One driver for both, dispatching on the plant's type through numba overloads,
    gave the same results bit for bit but made the dense path 2-5 % slower per step.)

    Parameters
    ----------
    y0 : ndarray (n,)
        Initial state [q, q_dot] (m or rad, m/s or rad/s), n = 2 n_q; the Newton
        systems are condensed with f_q = q_dot (:mod:`.banded_newton`), which the plant gives.
    t0, t_end : float
        Time interval (s), t_end > t0.
    t_eval : ndarray (m,)
        Output times (s), increasing, inside [t0, t_end]; used when ``dense``.
    dense : bool
        Output at t_eval (collocation polynomial, HW IV.8 "Continuous output");
        otherwise at t0 and at every accepted step.
    rtol : float
        Relative tolerance (> 0).
    atol : ndarray (n,)
        Absolute tolerances (units of y, > 0).
    h_first : float
        First step (s); <= 0 selects it (HW I, II.4).
    max_step : float
        Largest step (s).
    max_steps : int
        Most accepted plus rejected steps.
    frozen : ndarray (n,) of bool
        Components with f identically zero (locked actuators and their rates).
    thet : float
        Jacobian reuse threshold: after an accepted step whose Newton contraction
        theta exceeded thet, J is recomputed (RADAU5's THET).
    newton_tol : float
        kappa of the Newton stopping rule eta ||dW|| <= kappa (RADAU5's FNEWT; the
        norm is the error norm, so kappa is a fraction of the tolerance); <= 0 selects
        max(10 eps / rtol, min(0.03, sqrt(rtol))) as scipy does (RADAU5's default).
    u : ndarray (n_m,)
        Held actuator forces (N, N m).
    tableau : tuple
        :data:`TABLEAU`.
    ws : BandedWorkspace
        The banded KIN workspace (:class:`.structs.BandedWorkspace`, updated in place).
    plant : BandedPlant
        The plant's data (:class:`.structs.BandedPlant`, built by
        :class:`flexarm_model.sparse.SparsePath`). Its "Jacobian" is the element blocks at
        a state (one right-hand side, :func:`banded_jacobian`), so ``njev`` counts those.
    pos_x, pos_a : ndarray (m,) of int
        The positions norm (m > 0; m = 0: the state norm above): the point nodes' free
        coordinates x_k (m) it measures and their columns in A. The local error estimate
        and the Newton increments are measured by the node displacements they cause,
        dx = DF dq of the q part and h DF dq_dot of the rate part (the displacement a rate
        error makes over the step): RMS of dx_k / (atol_x + rtol max(|x_k|, |x_k,new|))
        over both parts. A finely meshed beam's deformations weight its mesh modes about
        like its lowest ones; its node displacements weight each mode by the displacement
        it makes, so modes below the tolerance are left to the method's damping
        (docs/formulation.md, the error norm).
    atol_x : float
        Absolute tolerance (m) of the positions norm.

    Returns
    -------
    status : int
        RADAU_OK, RADAU_STEP_TOO_SMALL, RADAU_PLANT_FAILED (plant_rhs failed at the
        state y_fail even with a step below the smallest allowed), RADAU_MAX_STEPS.
    t_out : ndarray (k,)
    y_out : ndarray (k, n)
        Outputs reached (all of t_eval on success).
    stats : ndarray (7,) of int64
        nfev, njev, nlu, steps (accepted + rejected), accepted, rejected, Newton iterations.
    t_fail : float
        Time where the integration stopped (t_end on success).
    y_fail : ndarray (n,)
        State where plant_rhs last failed (RADAU_PLANT_FAILED), else the last state.
    plant_status : int
        Last nonzero plant_rhs status (0 if none).
    """
    c, T, TI, P, E, gamma, alpha, beta = tableau
    n = y0.shape[0]
    eps = 2.220446049250313e-16
    nit = NEWTON_MAX_ITER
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
    st, f0, ne = _banded_f(t, y, t_ok, y_ok, u, ws, plant)
    nfev += ne
    if st != 0:
        stats[0] = nfev
        return RADAU_PLANT_FAILED, t_out[:0], y_out[:0], stats, t, y_fail, st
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
                                    plant)
        nfev += ne
    J, Sr, Sc, pr, pc = banded_newton_storage(plant)
    nq = n // 2
    free_q = np.empty(nq, dtype=np.bool_)
    for i in range(nq):
        free_q[i] = not frozen[i]
    mur = 1.0
    muc = complex(1.0, 0.0)
    st, ne = banded_jacobian(t, y, t_ok, y_ok, u, J, ws, plant)
    nfev += ne
    njev += 1
    if st != 0:
        stats[0], stats[1] = nfev, njev
        return RADAU_PLANT_FAILED, t_out[:k_out], y_out[:k_out], stats, t, y_fail, st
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
    status = RADAU_OK
    # the positions norm (pos_x.shape[0] > 0)
    bm = BandedModel(*BandedPlant(*plant).model)
    m_pos = pos_x.shape[0]
    posn = m_pos > 0
    n_sel = bm.arow_sel.shape[0]
    r_sel = np.zeros(n_sel)
    b_sel = np.empty(n_sel)
    scale_x = np.empty(m_pos)
    x_start = ws[0].copy()
    vre = np.empty(n)
    vim = np.empty(n)
    AB, apiv = ws[3], ws[4]

    while t < t_end:
        if nstep >= max_steps:
            status = RADAU_MAX_STEPS
            break
        h_min = 10.0 * eps * max(abs(t), abs(t_end))
        if h < h_min:
            # persistent plant failures since the last accepted step: report the plant's state
            status = RADAU_PLANT_FAILED if plant_status != 0 else RADAU_STEP_TOO_SMALL
            break
        if t + 1.0001 * h >= t_end:
            if h != t_end - t:
                need_lu = True
            h = t_end - t
            last = True
        if need_lu:
            mur = gamma / h
            muc = complex(alpha / h, beta / h)
            ok = (banded_factor(J, mur, Sr, pr, plant)
                  and banded_factor(J, muc, Sc, pc, plant))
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
        if posn:
            _scale_x(x_start, x_start, pos_x, atol_x, rtol, scale_x)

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
                st, fi, ne = _banded_f(t + c[i] * h, ys, t_ok, y_ok, u, ws, plant)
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
            banded_solve(Sr, pr, J, mur, free_q, plant, g1)
            banded_solve(Sc, pc, J, muc, free_q, plant, gc)
            if posn:
                for j in range(n):
                    vre[j] = gc[j].real
                    vim[j] = gc[j].imag
                acc = 0.0
                for v in (g1, vre, vim):
                    acc += _dx_sumsq(v, 0, nq, 1.0, scale_x, pos_a, r_sel, b_sel, AB, apiv,
                                     bm.kla, bm.kua, bm.arow_sel, bm.n_o)
                    acc += _dx_sumsq(v, nq, nq, h, scale_x, pos_a, r_sel, b_sel, AB, apiv,
                                     bm.kla, bm.kua, bm.arow_sel, bm.n_o)
                dyno = np.sqrt(acc / (6 * m_pos))
            else:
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
                st, ne = banded_jacobian(t, y, t_ok, y_ok, u, J, ws, plant)
                nfev += ne
                njev += 1
                caljac = True
                if st != 0:
                    status, plant_status = RADAU_PLANT_FAILED, st
                    y_fail[:] = y
                    break
            continue

        # error estimate (HW eq. 8.19-8.20)
        for j in range(n):
            ynew[j] = y[j] + Z[2, j]
            ze[j] = (E[0] * Z[0, j] + E[1] * Z[1, j] + E[2] * Z[2, j]) / h
            err[j] = f0[j] + ze[j]
            scale[j] = atol[j] + rtol * max(abs(y[j]), abs(ynew[j]))
        banded_solve(Sr, pr, J, mur, free_q, plant, err)
        if posn:
            _scale_x(x_start, ws[0], pos_x, atol_x, rtol, scale_x)
            err_norm = _pos_norm(err, nq, h, m_pos, scale_x, pos_a, r_sel, b_sel, AB, apiv, bm)
        else:
            err_norm = _radau_rms(err, scale)
        if err_norm >= 1.0 and (first or reject):
            for j in range(n):
                ys[j] = y[j] + err[j]
            st, fe = banded_plant_rhs(t, ys, u, ws, plant)  # no continuation: err may be large
            nfev += 1
            if st == 0:
                y_ok[:] = ys
                t_ok[0] = t
                for j in range(n):
                    err[j] = fe[j] + ze[j]
                banded_solve(Sr, pr, J, mur, free_q, plant, err)
                if posn:
                    err_norm = _pos_norm(err, nq, h, m_pos, scale_x, pos_a, r_sel, b_sel, AB,
                                         apiv, bm)
                else:
                    err_norm = _radau_rms(err, scale)
        if not np.isfinite(err_norm):
            err_norm = 1e10

        fac = min(safe, safe * (1.0 + 2.0 * nit) / (newt + 2.0 * nit))
        quot = max(facr, min(facl, err_norm ** 0.25 / fac))
        hnew = h / quot

        if err_norm < 1.0:
            st, fnew, ne = _banded_f(t + h if not last else t_end, ynew, t_ok, y_ok, u, ws, plant)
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
                        _radau_dense(Q, y, (t_eval[k_out] - t) / h, y_out[k_out])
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
            x_start[:] = ws[0]   # KIN at ynew (the evaluation of fnew)
            if reject:
                hnew = min(hnew, h)
            reject = False
            hnew = min(hnew, max_step)
            if last:
                break
            if theta > thet:
                st, ne = banded_jacobian(t, y, t_ok, y_ok, u, J, ws, plant)
                nfev += ne
                njev += 1
                caljac = True
                if st != 0:
                    status, plant_status = RADAU_PLANT_FAILED, st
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
    if status != RADAU_PLANT_FAILED:
        y_fail[:] = y
    return status, t_out[:k_out], y_out[:k_out], stats, t, y_fail, plant_status
