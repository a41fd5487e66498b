"""Compiled Radau IIA (RADAU5) integration of the plant, the whole run in one call."""
import numpy as np

from .codes import kernel
from .dense_lu import _radau_lu_factor, _radau_lu_solve
from .eom import spd_back
from .plant import PLANT_JUMP, plant_rhs
from .rate_jacobian import plant_rate_jacobian


# ---------------------------------------------------------------- compiled Radau IIA (RADAU5)
# The integrator of :func:`flexarm_model.radau.simulate_compiled`. (It may live in its own
# module: the shared cache directory is keyed on every source of this subpackage,
# flexarm_model.numba_cache, so a change in plant_rhs's module recompiles it too.)
#
# Compiled Radau IIA (order 5) integration of the plant, the whole run in one call.
#
# The method is RADAU5 of Hairer and Wanner (Solving Ordinary Differential Equations II,
# 2nd ed., Springer 1996, sec. IV.8; "HW" below): the three-stage Radau IIA collocation
# method (order 5, stage order 3, stiffly accurate, L-stable), with
#
# * the stage equations solved by simplified Newton in the variables W = (T^-1 (x) I) Z,
#   where A^-1 = T Lambda T^-1 has one real eigenvalue gamma and a complex pair
#   alpha +- i beta: one real system (gamma/h I - J) and one complex system
#   ((alpha + i beta)/h I - J) per iteration (HW IV.8, eq. 8.15-8.17), each condensed
#   to n_q unknowns with the structure y = [q, q_dot], f_q = q_dot (:func:`_radau_factor`);
# * the Newton stopping rule eta ||dW|| <= kappa (eta = theta / (1 - theta) from the
#   observed contraction theta, the last step's eta to the power 0.8 on the first
#   iteration), and the early exit when the iteration is predicted not to converge
#   within the allowed iterations (HW IV.8, eq. 8.10-8.13);
# * J = [[0, P], [J_q, J_v]]: J_q by forward differences of the plant (n_q right-hand
#   sides), J_v = d q_dd / d q_dot exactly from the KIN solution and Mbar at y, without a
#   right-hand side (:mod:`.rate_jacobian`);
# * after a step that needed a second Newton iteration, J carried to the new configuration
#   with its mass matrix (:func:`_radau_refresh`, Mbar_dd^-1 (Mbar_dd [J_q, J_v])_old;
#   less than one right-hand side), a new J when that did not restore fast convergence;
# * the Jacobian J reused across steps while the contraction stays fast, and the LU
#   factors kept while the step size changes by less than 20 % (HW IV.8, "Step size
#   selection" and the RADAU5 code's parameters THET, QUOT1, QUOT2);
# * the embedded third-order error estimate filtered by (I - h gamma0 J)^-1,
#   gamma0 = 1/gamma, recomputed once from f(t, y + err) after a rejected first or
#   repeated step (HW IV.8, eq. 8.19-8.20);
# * the predictive (Gustafsson) step size controller (HW IV.8, eq. 8.25);
# * the collocation polynomial of the last step extrapolated as the Newton starting
#   guess and evaluated for dense output (HW IV.8, eq. 8.12 and "Continuous output").
#
# The error norm is the RMS of err / (atol + rtol max(|y_n|, |y_n+1|)), as in
# ``scipy.integrate.Radau``, so that tolerances mean the same in both.
#
# The right-hand side is :func:`flexarm_model.kernels.plant_rhs` (KIN + eq. 13 + the
# mixed-input solve) with the KIN workspace ``ws`` (:class:`.structs.KinWorkspace`) and the
# plant's data ``plant`` (:class:`.structs.Plant`) of :class:`flexarm_model.dynamics.CompiledPlant`.

#: status codes of :func:`radau5_plant`
RADAU_OK, RADAU_STEP_TOO_SMALL, RADAU_PLANT_FAILED, RADAU_MAX_STEPS = 0, 1, 2, 3

#: Newton iterations per step (RADAU5's NIT)
NEWTON_MAX_ITER = 7


# ---------------------------------------------------------------- pieces of a step
@kernel
def _radau_rms(v, scale):
    n = v.shape[0]
    acc = 0.0
    for i in range(n):
        r = v[i] / scale[i]
        acc += r * r
    return np.sqrt(acc / n)


@kernel
def _radau_f(t, y, t_ok, y_ok, u, ws, plant):
    """plant_rhs at (t, y), with continuation from (t_ok[0], y_ok), the last successful call.

    plant_rhs refuses a state more than its max_jump from the last KIN solution
    (PLANT_JUMP; see docs/formulation.md, KIN: a far jump could converge to a mirrored
    assembly). Then the path from y_ok to y is split into 2, then 8 equal pieces, as
    :meth:`flexarm_model.kinematics.Kinematics.predict` does in Python; a state still
    farther is left failed (the step is too large). On success y_ok becomes y.
    Returns (status, f, evaluations).
    """
    st, f = plant_rhs(t, y, u, ws, plant)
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
            st, f = plant_rhs(ts, ys, u, ws, plant)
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


@kernel(inline=True)
def _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, MJ, ws, plant):
    """Jacobian of plant_rhs at (t, y) into J; frozen rows and columns zero.

    The state is y = [q, q_dot] with f_q = P q_dot (P = diag(not frozen)), so
    J = [[0, P], [J_q, J_v]]: the top half is set, not evaluated. J_v = d q_dd / d q_dot
    comes from :func:`.rate_jacobian.plant_rate_jacobian` at the KIN solution of f(t, y)
    (exact: q_dd is quadratic in q_dot; no plant_rhs call). J_q is a forward difference
    of plant_rhs, column j with the step 1e-7 max(|y_j|, 1) (as
    :func:`flexarm_model.integrators.jacobian_fd`), rounded so that y_j + d is exact; if
    the rate Jacobian is not available (Mbar_dd not positive definite at y), J_v is
    differenced the same way. Frozen components (locked actuator coordinates and their
    rates) have f = 0 identically: their columns are set to zero, which decouples them in
    the Newton systems, so they stay exactly constant. When the KIN predictor was last
    used away from y (y_ok != y), f(y) is evaluated again first, so that the rate
    Jacobian and every difference are taken from the KIN solution at y.

    MJ (n_q, 2 n_q) receives Mbar_dd [J_q, J_v] in the free rows (the generalized
    stiffness and damping that :func:`_radau_refresh` carries to a new configuration).
    Returns (status of the first failing plant_rhs or 0, evaluations, whether MJ was set).
    """
    n = y.shape[0]
    nq = n // 2
    nfev = 0
    same = t_ok[0] == t
    for j in range(n):
        if y_ok[j] != y[j]:
            same = False
    if not same:
        st, f0, nfev = _radau_f(t, y, t_ok, y_ok, u, ws, plant)
        if st != 0:
            return st, nfev, False
    Jv = np.empty((nq, nq))
    rate_ok, Mdd, L = plant_rate_jacobian(t, y, ws, plant, Jv, True)  # before the columns move ws
    n_free = 0
    for i in range(nq):
        if not frozen[nq + i]:
            n_free += 1
    if n_free != Mdd.shape[0]:   # frozen is not the prescribed set: difference it all
        rate_ok = False
    n_fd = nq if rate_ok else n
    yj = y.copy()
    for j in range(n_fd):
        if frozen[j]:
            for i in range(n):
                J[i, j] = 0.0
            continue
        yj[j] = y[j] + 1e-7 * max(abs(y[j]), 1.0)
        d = yj[j] - y[j]
        st, fj, ne = _radau_f(t, yj, t_ok, y_ok, u, ws, plant)
        nfev += ne
        yj[j] = y[j]
        if st != 0:
            return st, nfev, False
        for i in range(n):
            J[i, j] = (fj[i] - f0[i]) / d
    for i in range(n):
        if frozen[i]:
            for j in range(n):
                J[i, j] = 0.0
    if rate_ok:
        for i in range(nq):
            for j in range(nq):
                J[i, nq + j] = 1.0 if i == j and not frozen[nq + j] else 0.0
                J[nq + i, nq + j] = 0.0 if frozen[nq + j] else Jv[i, j]
        # MJ = Mbar_dd [J_q, J_v] over the free rows (Mdd's order: increasing free index)
        MJ[:, :] = 0.0
        a = 0
        for i in range(nq):
            if frozen[nq + i]:
                continue
            for j in range(n):
                acc = 0.0
                a2 = 0
                for i2 in range(nq):
                    if frozen[nq + i2]:
                        continue
                    acc += Mdd[a, a2] * J[nq + i2, j]
                    a2 += 1
                MJ[i, j] = acc
            a += 1
    return 0, nfev, rate_ok


@kernel
def _radau_refresh(t, y, frozen, J, MJ, ws, plant):
    """J carried to (t, y) from the last full Jacobian with the mass matrix at y.

    [J_q, J_v] = Mbar_dd(q)^-1 MJ with MJ = Mbar_dd [J_q, J_v] of the last
    :func:`_radau_jacobian`: the new configuration's mass matrix with the old generalized
    stiffness and damping. For a flexible arm MJ is dominated by the constant structural
    stiffness (-K), while Mbar changes with the configuration (a joint turning by 0.1 rad
    changes the coupling of the links' modes by several per cent): this keeps the
    simplified Newton contracting at the cost of eq. 13's Mbar (less than one right-hand
    side) instead of n_q right-hand sides. Only the iteration matrix changes, not the
    solution the Newton iteration converges to. ws must hold the KIN solution at (t, y).
    Returns False (J unchanged) when Mbar_dd is not available there.
    """
    n = y.shape[0]
    nq = n // 2
    ok, Mdd, L = plant_rate_jacobian(t, y, ws, plant, J, False)
    if not ok:
        return False
    nd = Mdd.shape[0]
    rhs = np.empty(nd)
    for j in range(n):
        if frozen[j]:
            continue
        a = 0
        for i in range(nq):
            if not frozen[nq + i]:
                rhs[a] = MJ[i, j]
                a += 1
        col = spd_back(L, rhs)
        a = 0
        for i in range(nq):
            if not frozen[nq + i]:
                J[nq + i, j] = col[a]
                a += 1
    return True


@kernel
def _radau_factor(J, mu, free_q, S, piv):
    """LU factors of the condensed iteration matrix S = mu I - J_v - J_q P / mu.

    The state is y = [q, q_dot] with f_q = P q_dot exactly (P = diag(free_q): zero at
    locked coordinates), so J = [[0, P], [J_q, J_v]] and (mu I - J) x = r reduces to
    S x_2 = r_2 + J_q r_1 / mu, x_1 = (r_1 + P x_2) / mu (n_q unknowns instead of 2 n_q:
    an eighth of the factorization work; cf. the second-order option of RADAU5, HW
    IV.8 "Implementation"). mu real (gamma/h) or complex ((alpha + i beta)/h).
    Returns False if S is singular.
    """
    nq = S.shape[0]
    for i in range(nq):
        for j in range(nq):
            v = mu * 0.0 - J[nq + i, nq + j]
            if free_q[j]:
                v -= J[nq + i, j] / mu
            S[i, j] = v
        S[i, i] += mu
    return _radau_lu_factor(S, piv)


@kernel
def _radau_solve(S, piv, J, mu, free_q, r):
    """Solve (mu I - J) x = r with the factors of :func:`_radau_factor`; r (2 n_q,) overwritten."""
    nq = S.shape[0]
    b = np.empty(nq, dtype=S.dtype)
    for i in range(nq):
        acc = r[nq + i]
        for j in range(nq):
            acc += J[nq + i, j] * r[j] / mu
        b[i] = acc
    _radau_lu_solve(S, piv, b)
    for i in range(nq):
        r[nq + i] = b[i]
        if free_q[i]:
            r[i] = (r[i] + b[i]) / mu
        else:
            r[i] = r[i] / mu


@kernel
def _radau_dense(Q, y_old, s, out):
    """Collocation polynomial y_old + Q[0] s + Q[1] s^2 + Q[2] s^3 into out."""
    n = y_old.shape[0]
    for j in range(n):
        out[j] = y_old[j] + s * (Q[0, j] + s * (Q[1, j] + s * Q[2, j]))


@kernel(inline=True)
def _radau_initial_step(y, f0, t_ok, y_ok, t0, t_end, rtol, atol, max_step, u, ws, plant):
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
    st, f1 = plant_rhs(t0 + h0, y1, u, ws, plant)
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


# ---------------------------------------------------------------- the plant's structure
# radau5_plant below is written once: the banded path (:mod:`.banded_radau5`) compiles the
# same source with these hooks (and plant_rhs, _radau_f, _radau_initial_step,
# _radau_jacobian, _radau_refresh) bound to its own (:func:`.codes.specialize`).
@kernel(inline=True)
def _newton_storage(n, plant):
    """The Newton matrices' storage: J (n, n), the real and complex condensed factors and
    their pivots (:func:`_radau_factor`), and MJ (n_q, n), Mbar_dd [J_q, J_v] of the last
    full Jacobian (:func:`_radau_refresh`)."""
    nq = n // 2
    return (np.empty((n, n)), np.empty((nq, nq)), np.empty((nq, nq), dtype=np.complex128),
            np.empty(nq, dtype=np.int64), np.empty(nq, dtype=np.int64), np.zeros((nq, n)))


@kernel(inline=True)
def _newton_factor(J, mu, free_q, S, piv, plant):
    """:func:`_radau_factor` (the dense plant's Newton matrix)."""
    return _radau_factor(J, mu, free_q, S, piv)


@kernel(inline=True)
def _newton_solve(S, piv, J, mu, free_q, plant, r):
    """:func:`_radau_solve` (the dense plant's Newton matrix)."""
    _radau_solve(S, piv, J, mu, free_q, r)


@kernel(inline=True)
def _norm_data(y, ws, plant, norm):
    """The error norm's data: none for the state norm (``norm`` is the banded path's)."""
    return 0


@kernel(inline=True)
def _norm_step(nw, ws, rtol):
    """The error norm's scale at the start of a step: the state norm's is in the driver."""
    return


@kernel(inline=True)
def _norm_accept(nw, ws):
    """The error norm's data after an accepted step: none for the state norm."""
    return


@kernel(inline=True)
def _newton_norm(g1, gc, scale, h, nw, ws):
    """The state norm of a Newton increment (g1 real, gc the complex pair's two parts):
    RMS of the 3 n entries over scale."""
    n = g1.shape[0]
    acc = 0.0
    for j in range(n):
        r0 = g1[j] / scale[j]
        r1 = gc[j].real / scale[j]
        r2 = gc[j].imag / scale[j]
        acc += r0 * r0 + r1 * r1 + r2 * r2
    return np.sqrt(acc / (3 * n))


@kernel(inline=True)
def _error_norm(err, scale, h, nw, ws, rtol, rescale):
    """The state norm of the local error estimate (RMS over scale)."""
    return _radau_rms(err, scale)


# ---------------------------------------------------------------- the integrator
@kernel
def radau5_plant(y0, t0, t_end, t_eval, dense, rtol, atol, h_first, max_step, max_steps, frozen,
                 thet, thet_refresh, newton_tol, u, tableau, ws, plant, norm):
    """Integrate d/dt y = plant_rhs(y) from (t0, y0) to t_end with RADAU5 (HW IV.8).

    Parameters
    ----------
    y0 : ndarray (n,)
        Initial state [q, q_dot] (m or rad, m/s or rad/s), n = 2 n_q; the Newton
        systems are condensed with f_q = q_dot (:func:`_radau_factor`), which plant_rhs gives.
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
    thet_refresh : float
        After an accepted step whose Newton contraction exceeded thet_refresh (measured:
        at least two iterations), J is carried to the new configuration with its mass
        matrix (:func:`_radau_refresh`, less than one right-hand side instead of n_q);
        < 0: after every accepted step; >= 1: never. A full Jacobian follows when the
        step after a refresh still converged slower than thet, or failed.
    newton_tol : float
        kappa of the Newton stopping rule eta ||dW|| <= kappa (RADAU5's FNEWT; the
        norm is the error norm, so kappa is a fraction of the tolerance); <= 0 selects
        max(10 eps / rtol, min(0.03, sqrt(rtol))) as scipy does (RADAU5's default).
    u : ndarray (n_m,)
        Held actuator forces (N, N m).
    tableau : tuple
        :data:`TABLEAU`.
    ws : KinWorkspace
        KIN workspace (:class:`.structs.KinWorkspace`, updated in place through plant_rhs).
    plant : Plant
        The plant's data (:class:`.structs.Plant`) of
        :class:`flexarm_model.dynamics.CompiledPlant`.
    norm : tuple
        (pos_x, pos_a, atol_x): the banded path's positions norm
        (:func:`.banded_radau5.radau5_banded`); not used by the dense plant's state norm.

    Returns
    -------
    status : int
        RADAU_OK, RADAU_STEP_TOO_SMALL, RADAU_PLANT_FAILED (plant_rhs failed at the
        state y_fail even with a step below the smallest allowed), RADAU_MAX_STEPS.
    t_out : ndarray (k,)
    y_out : ndarray (k, n)
        Outputs reached (all of t_eval on success).
    stats : ndarray (10,) of int64
        nfev, njev, nlu, steps (accepted + rejected), accepted, rejected, Newton
        iterations, right-hand sides in Jacobians, right-hand sides in Newton iterations,
        Jacobian refreshes (:func:`_radau_refresh`).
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
    stats = np.zeros(10, dtype=np.int64)
    nfev, njev, nlu, nstep, naccpt, nrejct, nnewt = 0, 0, 0, 0, 0, 0, 0
    njfev, nnfev = 0, 0    # right-hand sides in Jacobians and in Newton iterations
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
    st, f0, ne = _radau_f(t, y, t_ok, y_ok, u, ws, plant)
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
        h, ne = _radau_initial_step(y, f0, t_ok, y_ok, t0, t_end, rtol, atol, max_step, u, ws,
                                    plant)
        nfev += ne
    J, Sr, Sc, pr, pc, MJ = _newton_storage(n, plant)   # MJ: see _radau_refresh
    nq = n // 2
    free_q = np.empty(nq, dtype=np.bool_)
    for i in range(nq):
        free_q[i] = not frozen[i]
    mur = 1.0
    muc = complex(1.0, 0.0)
    st, ne, have_mj = _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, MJ, ws, plant)
    nfev += ne
    njfev += ne
    njev += 1
    if st != 0:
        stats[0], stats[1], stats[7] = nfev, njev, njfev
        return RADAU_PLANT_FAILED, t_out[:k_out], y_out[:k_out], stats, t, y_fail, st
    caljac = True          # J is evaluated at the current (t, y)
    refreshed = False      # J is a refresh (_radau_refresh), not a full Jacobian
    since_jac = 0          # accepted steps since J was last evaluated or refreshed
    nref = 0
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
    nw = _norm_data(y, ws, plant, norm)
    status = RADAU_OK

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
            ok = (_newton_factor(J, mur, free_q, Sr, pr, plant)
                  and _newton_factor(J, muc, free_q, Sc, pc, plant))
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
        _norm_step(nw, ws, rtol)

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
                st, fi, ne = _radau_f(t + c[i] * h, ys, t_ok, y_ok, u, ws, plant)
                nfev += ne
                nnfev += ne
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
            _newton_solve(Sr, pr, J, mur, free_q, plant, g1)
            _newton_solve(Sc, pc, J, muc, free_q, plant, gc)
            dyno = _newton_norm(g1, gc, scale, h, nw, ws)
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
                st, ne, have_mj = _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, MJ, ws,
                                                  plant)
                nfev += ne
                njfev += ne
                njev += 1
                caljac = True
                refreshed = False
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
        _newton_solve(Sr, pr, J, mur, free_q, plant, err)
        err_norm = _error_norm(err, scale, h, nw, ws, rtol, True)
        if err_norm >= 1.0 and (first or reject):
            for j in range(n):
                ys[j] = y[j] + err[j]
            st, fe = plant_rhs(t, ys, u, ws, plant)  # no continuation: err may be large
            nfev += 1
            if st == 0:
                y_ok[:] = ys
                t_ok[0] = t
                for j in range(n):
                    err[j] = fe[j] + ze[j]
                _newton_solve(Sr, pr, J, mur, free_q, plant, err)
                err_norm = _error_norm(err, scale, h, nw, ws, rtol, False)
        if not np.isfinite(err_norm):
            err_norm = 1e10

        fac = min(safe, safe * (1.0 + 2.0 * nit) / (newt + 2.0 * nit))
        quot = max(facr, min(facl, err_norm ** 0.25 / fac))
        hnew = h / quot

        if err_norm < 1.0:
            st, fnew, ne = _radau_f(t + h if not last else t_end, ynew, t_ok, y_ok, u, ws, plant)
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
            _norm_accept(nw, ws)   # ws: KIN at ynew (the evaluation of fnew)
            if reject:
                hnew = min(hnew, h)
            reject = False
            hnew = min(hnew, max_step)
            if last:
                break
            since_jac += 1
            stale = theta > thet
            want = thet_refresh < 0.0 or (thet_refresh < 1.0 and newt >= 2
                                           and theta > thet_refresh)
            if want and have_mj and not (stale and refreshed and since_jac == 1):
                # carry J to y with Mbar(y) (when stale, a refresh that did not make the
                # next step converge fast is followed by a full Jacobian)
                if _radau_refresh(t, y, frozen, J, MJ, ws, plant):
                    nref += 1
                    refreshed = True
                    caljac = False
                    since_jac = 0
                    h = hnew
                    need_lu = True
                    continue
            if theta > thet:
                since_jac = 0
                st, ne, have_mj = _radau_jacobian(t, y, f0, t_ok, y_ok, u, frozen, J, MJ, ws,
                                                  plant)
                nfev += ne
                njfev += ne
                njev += 1
                caljac = True
                refreshed = False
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
    stats[7], stats[8], stats[9] = njfev, nnfev, nref
    if status != RADAU_PLANT_FAILED:
        y_fail[:] = y
    return status, t_out[:k_out], y_out[:k_out], stats, t, y_fail, plant_status
