"""One TR-BDF2 step of the compiled plant (both stages), for
:class:`flexarm_model.integrators.TRBDF2`.
"""
import numpy as np

from .codes import kernel
from .plant import PLANT_SLOW, plant_rhs
from .structs import NewtonControl, TRBDF2Coefficients


@kernel(inline=True)
def plant_newton(t, y, b, dh, Minv, eta0, newton, u, ws, plant):
    """Simplified Newton on y - dh f(t, y) = b (one TR-BDF2 stage at time t) in one call.

    ``newton`` (:class:`.structs.NewtonControl`) holds atol, rtol and the iterations;
    ``u``, ``ws`` and ``plant`` are those of :func:`.plant.plant_rhs`.

    Same iteration and stopping rule as ``integrators.TRBDF2._newton``.
    Returns status (0, PLANT_SLOW, or a :func:`plant_rhs` status), y, f at the last iterate
    before the final update, eta, iterations.
    """
    nc = NewtonControl(*newton)
    atol, rtol, newton_iter = nc.atol, nc.rtol, nc.max_iter
    prev = np.inf
    eta = max(eta0, 1e-16) ** 0.8
    f = np.zeros(y.shape[0])
    for it in range(newton_iter):
        st, f = plant_rhs(t, y, u, ws, plant)
        if st != 0:
            return st, y, f, eta, it + 1
        G = y - dh * f - b
        dy = -(Minv @ G)
        y = y + dy
        nrm = 0.0
        for i in range(y.shape[0]):
            v = abs(dy[i]) / (atol + rtol * abs(y[i]))
            if not v <= nrm:
                nrm = v
        if not np.isfinite(nrm):
            return PLANT_SLOW, y, f, eta, it + 1
        if it:
            theta = nrm / prev
            if theta >= 0.9:
                return PLANT_SLOW, y, f, eta, it + 1
            eta = theta / (1.0 - theta)
        if eta * nrm <= 1.0 or nrm <= 1e-3:
            return 0, y, f, eta, it + 1
        prev = nrm
    return PLANT_SLOW, y, f, eta, newton_iter


@kernel
def plant_trbdf2(t, y, f0, have_f0, h, coef, Minv, eta_io, f_prev, use_prev, newton, u, ws,
                 plant):
    """One TR-BDF2 step from time t of ``integrators.TRBDF2`` (both stages) in one call.

    Same predictors, iterations and stopping rules as ``TRBDF2._step_plant``: the
    trapezoidal stage to t + gamma h from y + gamma h f0 (plus the quadratic term with
    f_prev when ``use_prev``), then the BDF2 stage from the quadratic through f0 and
    f(t + gamma h). ``coef`` is :class:`.structs.TRBDF2Coefficients`, ``newton``
    :class:`.structs.NewtonControl`; ``u``, ``ws`` and ``plant`` are those of
    :func:`.plant.plant_rhs`. ``eta_io[0]`` carries the Newton contraction estimate between
    stages and steps (updated after each successful stage).

    Returns
    -------
    status (0, PLANT_SLOW, or a :func:`plant_rhs` status), y1, f0, right-hand sides
    evaluated, Newton iterations of stage 1 and of stage 2 (0 if not reached)
    """
    co = TRBDF2Coefficients(*coef)
    gamma, d, c1, c0 = co.gamma, co.d, co.c1, co.c0
    n_rhs = 0
    if not have_f0:
        st, f0 = plant_rhs(t, y, u, ws, plant)
        n_rhs += 1
        if st != 0:
            return st, y, f0, n_rhs, 0, 0
    dh = d * h
    yg0 = y + gamma * h * f0
    if use_prev:
        yg0 += (0.5 * gamma * gamma * h) * (f0 - f_prev)
    st, yg, fg, eta, its1 = plant_newton(
        t + gamma * h, yg0, y + dh * f0, dh, Minv, eta_io[0], newton, u, ws, plant)
    n_rhs += its1
    if st != 0:
        return st, y, f0, n_rhs, its1, 0
    eta_io[0] = eta
    y1 = y + h * (f0 + (fg - f0) / (2 * gamma))
    st, y1, f1, eta, its2 = plant_newton(
        t + h, y1, c1 * yg - c0 * y, dh, Minv, eta_io[0], newton, u, ws, plant)
    n_rhs += its2
    if st != 0:
        return st, y, f0, n_rhs, its1, its2
    eta_io[0] = eta
    return 0, y1, f0, n_rhs, its1, its2
