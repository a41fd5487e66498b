"""One TR-BDF2 step of the compiled plant (both stages), for
:class:`flexarm_model.integrators.TRBDF2`.

Written once: :mod:`.banded_trbdf2` compiles :func:`plant_newton` and
:func:`plant_trbdf2` again with the banded plant's right-hand side and Newton matrix bound
to their hooks (:func:`.codes.specialize`).
"""
import numpy as np

from .codes import kernel
from .plant import PLANT_SLOW, plant_rhs, plant_rhs_map
from .structs import NewtonControl, Plant, TRBDF2Coefficients


@kernel(inline=True)
def _apply(Minv, v, plant):
    """(I - d h J)^-1 v: Minv @ v with the dense plant's inverse iteration matrix Minv."""
    return Minv @ v


@kernel(inline=True)
def plant_newton(t, y, b, dh, Minv, eta0, newton, u, ws, plant, mb):
    """Simplified Newton on y - dh f(t, y) = b (one TR-BDF2 stage at time t) in one call.

    ``newton`` (:class:`.structs.NewtonControl`) holds atol, rtol and the iterations;
    ``u``, ``ws``, ``plant`` and ``mb`` are those of :func:`.plant.plant_rhs_map` (``mb``
    holds the input map of the last evaluation).

    Same iteration and stopping rule as ``integrators.TRBDF2._newton``. Its right-hand
    sides keep the last KIN solution's DF while no coordinate has moved from it by more than
    atol (:func:`.plant.plant_rhs_map`'s ``kept_df``): the later iterations, which move q
    by about 1e-9 at the default atol of 1e-8.
    Returns status (0, PLANT_SLOW, or a :func:`plant_rhs` status), y, f at the last iterate
    before the final update, eta, iterations.
    """
    nc = NewtonControl(*newton)
    atol, rtol, newton_iter = nc.atol, nc.rtol, nc.max_iter
    prev = np.inf
    eta = max(eta0, 1e-16) ** 0.8
    f = np.zeros(y.shape[0])
    for it in range(newton_iter):
        st, f = plant_rhs_map(t, y, u, ws, plant, mb, atol)
        if st != 0:
            return st, y, f, eta, it + 1
        G = y - dh * f - b
        dy = -_apply(Minv, G, plant)
        y = y + dy
        code, nrm, eta = newton_verdict(dy, y, atol, rtol, it, prev, eta)
        if code != NEWTON_GO_ON:
            return code, y, f, eta, it + 1
        prev = nrm
    return PLANT_SLOW, y, f, eta, newton_iter


#: :func:`newton_verdict`: not converged yet, iterate again
NEWTON_GO_ON = -1


@kernel
def newton_verdict(dy, y, atol, rtol, it, prev, eta):
    """The stopping rule of the simplified Newton iteration of a TR-BDF2 stage (shared by
    :func:`plant_newton` and :func:`.banded_trbdf2.banded_newton_stage`; that of
    ``integrators.TRBDF2._newton``) after iteration ``it`` (from 0) with update dy, new
    iterate y, last update norm ``prev`` and contraction estimate ``eta``.

    Returns (code, norm of dy, eta): code 0 converged, PLANT_SLOW diverging or too slow
    (theta >= 0.9, or not finite), NEWTON_GO_ON iterate again.
    """
    nrm = 0.0
    for i in range(y.shape[0]):
        v = abs(dy[i]) / (atol + rtol * abs(y[i]))
        if v > nrm:
            nrm = v
        elif not v <= nrm:   # NaN: kept (a later finite entry must not hide it)
            return PLANT_SLOW, v, eta
    if not np.isfinite(nrm):
        return PLANT_SLOW, nrm, eta
    if it:
        theta = nrm / prev
        if theta >= 0.9:
            return PLANT_SLOW, nrm, eta
        eta = theta / (1.0 - theta)
    if eta * nrm <= 1.0 or nrm <= 1e-3:
        return 0, nrm, eta
    return NEWTON_GO_ON, nrm, eta


@kernel
def carried_f0(y, y_end, f0, u, u_end, mb_end, idx_p):
    """First same as last (shared with :mod:`.banded_trbdf2`): where y equals y_end (but at
    the prescribed entries idx_p), (True, f0 + [0; mb_end (u - u_end)]) without an
    evaluation; else (False, f0)."""
    n = y.shape[0] // 2
    same = True
    for i in range(2 * n):
        if y[i] != y_end[i]:
            same = False
            for k in range(idx_p.shape[0]):
                if i == idx_p[k] or i == n + idx_p[k]:
                    same = True
            if not same:
                break
    if same:
        f0 = f0.copy()
        for i in range(n):
            acc = 0.0
            for j in range(u.shape[0]):
                acc += mb_end[i, j] * (u[j] - u_end[j])
            f0[n + i] += acc
    return same, f0


@kernel
def end_derivative(y1, b2, dh, idx_p, f1):
    """f1 = the derivative at the end y1 of a step (shared with :mod:`.banded_trbdf2`):
    q_dot of y1, (y1 - b2) / (d h) of the BDF2 stage's own equation in the velocity rows,
    zero at the prescribed entries idx_p."""
    n = y1.shape[0] // 2
    for i in range(n):
        f1[i] = y1[n + i]
        f1[n + i] = (y1[n + i] - b2[n + i]) / dh
    for k in range(idx_p.shape[0]):
        f1[idx_p[k]] = 0.0
        f1[n + idx_p[k]] = 0.0


@kernel
def plant_trbdf2(t, y, f0, have_f0, h, coef, Minv, eta_io, f_prev, use_prev, newton, u, ws,
                 plant, f1, mb, carry, y_end, u_end, mb_end):
    """One TR-BDF2 step from time t of ``integrators.TRBDF2`` (both stages) in one call.

    Same predictors, iterations and stopping rules as ``TRBDF2._step_plant``: the
    trapezoidal stage to t + gamma h from y + gamma h f0 (plus the quadratic term with
    f_prev when ``use_prev``), then the BDF2 stage from the linearly implicit predictor
    yg + Minv (b2 - b1) (one Newton step about the converged first stage, whose derivative
    is (yg - b1) / (d h) by its own equation). ``coef`` is
    :class:`.structs.TRBDF2Coefficients`, ``newton`` :class:`.structs.NewtonControl`;
    ``u``, ``ws`` and ``plant`` are those of :func:`.plant.plant_rhs`. ``eta_io[0]``
    carries the Newton contraction estimate between stages and steps (updated after each
    successful stage).

    On success ``f1`` (2 n_q) receives the derivative at y1 for the next step's f0 (first
    same as last): q_dot of y1 in the position rows, (y1 - b2) / (d h) of the BDF2 stage's
    own equation in the velocity rows, zero at prescribed entries; ``mb`` (n_q, n_m) the
    input map d q_dd / d u of the last evaluation (:func:`.plant.plant_rhs_map`), which
    carries f1 over to a new held input.

    With ``carry`` (the step starts at the end time of the last one), ``f0`` is that step's
    f1 and ``y_end``, ``u_end``, ``mb_end`` its y1, input and input map: where y equals
    y_end (but at the prescribed entries, which f does not depend on), f0 is
    f1 + [0; mb_end (u - u_end)] without an evaluation; else f0 is evaluated here.

    Returns
    -------
    status (0, PLANT_SLOW, or a :func:`plant_rhs` status), y1, f0, right-hand sides
    evaluated, Newton iterations of stage 1 and of stage 2 (0 if not reached), and whether
    f0 was carried over (not evaluated at (t, y))
    """
    co = TRBDF2Coefficients(*coef)
    gamma, d, c1, c0 = co.gamma, co.d, co.c1, co.c0
    n_rhs = 0
    idx_p = Plant(*plant).idx_p
    carried = False
    if carry:
        carried, f0 = carried_f0(y, y_end, f0, u, u_end, mb_end, idx_p)
        have_f0 = carried
    if not have_f0:
        st, f0 = plant_rhs(t, y, u, ws, plant)
        n_rhs += 1
        if st != 0:
            return st, y, f0, n_rhs, 0, 0, carried
    dh = d * h
    yg0 = y + gamma * h * f0
    if use_prev:
        yg0 += (0.5 * gamma * gamma * h) * (f0 - f_prev)
    b1 = y + dh * f0
    st, yg, fg, eta, its1 = plant_newton(
        t + gamma * h, yg0, b1, dh, Minv, eta_io[0], newton, u, ws, plant, mb)
    n_rhs += its1
    if st != 0:
        return st, y, f0, n_rhs, its1, 0, carried
    eta_io[0] = eta
    b2 = c1 * yg - c0 * y
    y1 = yg + _apply(Minv, b2 - b1, plant)
    st, y1, fl, eta, its2 = plant_newton(
        t + h, y1, b2, dh, Minv, eta_io[0], newton, u, ws, plant, mb)
    n_rhs += its2
    if st != 0:
        return st, y, f0, n_rhs, its1, its2, carried
    eta_io[0] = eta
    end_derivative(y1, b2, dh, idx_p, f1)
    return 0, y1, f0, n_rhs, its1, its2, carried
