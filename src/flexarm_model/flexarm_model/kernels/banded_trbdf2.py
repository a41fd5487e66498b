"""One TR-BDF2 step of the compiled plant on the banded path (:mod:`.banded_eom`), for
:class:`flexarm_model.integrators.TRBDF2` on large models.

The step of :func:`.trbdf2.plant_trbdf2` with the right-hand side
:func:`.banded_eom.banded_plant_rhs` and the iteration matrix I - d h J applied through
the banded LU of RADAU5's Newton matrices (:func:`.banded_newton.banded_factor`,
:func:`.banded_newton.banded_solve`: I - d h J = d h (mu I - J) with mu = 1 / (d h), J
from the element blocks at the Jacobian's state, without the geometric and convective
terms, which changes the convergence rate of the simplified Newton iteration, not its
solution). The stopping rule, the first-same-as-last carry-over and the end derivative
are the dense kernel's own (:func:`.trbdf2.newton_verdict`, :func:`.trbdf2.carried_f0`,
:func:`.trbdf2.end_derivative`); the two short drivers below repeat the dense ones' order
of operations with the other linear algebra (a small known duplicate: one driver for both
would need the right-hand side and the solve passed as functions).
"""
import numpy as np

from .banded_eom import banded_plant_rhs
from .banded_newton import banded_solve
from .codes import kernel
from .plant import PLANT_SLOW
from .structs import BandedPlant, NewtonControl, TRBDF2Coefficients
from .trbdf2 import NEWTON_GO_ON, carried_f0, end_derivative, newton_verdict


@kernel
def banded_apply(NM, v, plant):
    """(I - d h J)^-1 v from the banded factors NM = (Jb, S, piv, free_q, mu) of
    mu I - J, mu = 1 / (d h): (mu I - J)^-1 (mu v), a new array."""
    Jb, S, piv, free_q, mu = NM
    x = v * mu
    banded_solve(S, piv, Jb, mu, free_q, plant, x)
    return x


@kernel
def banded_newton_stage(t, y, b, dh, NM, eta0, newton, u, ws, plant):
    """:func:`.trbdf2.plant_newton` on the banded path (no input map): simplified Newton on
    y - dh f(t, y) = b with the banded factors NM (:func:`banded_apply`). Returns status,
    y, f at the last iterate before the final update, eta, iterations."""
    nc = NewtonControl(*newton)
    atol, rtol, newton_iter = nc.atol, nc.rtol, nc.max_iter
    prev = np.inf
    eta = max(eta0, 1e-16) ** 0.8
    f = np.zeros(y.shape[0])
    for it in range(newton_iter):
        st, f = banded_plant_rhs(t, y, u, ws, plant)
        if st != 0:
            return st, y, f, eta, it + 1
        G = y - dh * f - b
        dy = -banded_apply(NM, G, plant)
        y = y + dy
        code, nrm, eta = newton_verdict(dy, y, atol, rtol, it, prev, eta)
        if code != NEWTON_GO_ON:
            return code, y, f, eta, it + 1
        prev = nrm
    return PLANT_SLOW, y, f, eta, newton_iter


@kernel
def banded_trbdf2(t, y, f0, have_f0, h, coef, NM, eta_io, f_prev, use_prev, newton, u, ws,
                  plant, f1, carry, y_end, u_end):
    """:func:`.trbdf2.plant_trbdf2` on the banded path: the same predictors, iterations,
    stopping rules and results, with NM = (Jb, S, piv, free_q, mu) the banded factors of
    the Newton matrix in place of Minv (:func:`banded_apply`), ``ws`` and ``plant`` those
    of :func:`.banded_eom.banded_plant_rhs`. The banded right-hand side gives no input map,
    so f0 carries over (``carry``) only to the same held input: where u differs from
    u_end, f0 is evaluated. Returns as plant_trbdf2; ``f1`` receives the end derivative.
    """
    co = TRBDF2Coefficients(*coef)
    gamma, d, c1, c0 = co.gamma, co.d, co.c1, co.c0
    n_rhs = 0
    idx_p = BandedPlant(*plant).idx_p
    carried = False
    if carry:
        same_u = True
        for j in range(u.shape[0]):
            if u[j] != u_end[j]:
                same_u = False
        if same_u:
            carried, f0 = carried_f0(y, y_end, f0, u, u_end, np.zeros((y.shape[0] // 2,
                                                                        u.shape[0])), idx_p)
        have_f0 = carried
    if not have_f0:
        st, f0 = banded_plant_rhs(t, y, u, ws, plant)
        n_rhs += 1
        if st != 0:
            return st, y, f0, n_rhs, 0, 0, carried
    dh = d * h
    yg0 = y + gamma * h * f0
    if use_prev:
        yg0 += (0.5 * gamma * gamma * h) * (f0 - f_prev)
    b1 = y + dh * f0
    st, yg, fg, eta, its1 = banded_newton_stage(
        t + gamma * h, yg0, b1, dh, NM, eta_io[0], newton, u, ws, plant)
    n_rhs += its1
    if st != 0:
        return st, y, f0, n_rhs, its1, 0, carried
    eta_io[0] = eta
    b2 = c1 * yg - c0 * y
    y1 = yg + banded_apply(NM, b2 - b1, plant)
    st, y1, fl, eta, its2 = banded_newton_stage(
        t + h, y1, b2, dh, NM, eta_io[0], newton, u, ws, plant)
    n_rhs += its2
    if st != 0:
        return st, y, f0, n_rhs, its1, its2, carried
    eta_io[0] = eta
    end_derivative(y1, b2, dh, idx_p, f1)
    return 0, y1, f0, n_rhs, its1, its2, carried
