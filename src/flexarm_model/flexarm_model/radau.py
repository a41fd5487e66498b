"""Compiled Radau IIA (order 5) simulation of eq. 13 with error control.

:func:`simulate_compiled` runs the RADAU5 algorithm of Hairer and Wanner (Solving
Ordinary Differential Equations II, sec. IV.8) in one compiled call
(:func:`flexarm_model.kernels.radau5_plant`), on the compiled plant right-hand side
(:func:`flexarm_model.kernels.plant_rhs`): no Python per step. It applies where
:attr:`Dynamics.compiled_plant_ok` holds (compiled backend, prescribed inputs only
:class:`~flexarm_model.dynamics.Hold`) and the input u is constant;
:func:`flexarm_model.simulation.simulate` with ``method="Radau"`` uses it there. The
tolerances mean what they mean for ``scipy.integrate.solve_ivp(method="Radau")``: the
local error estimate, RMS over the components of err / (atol + rtol |y|), stays below 1.
"""
import numpy as np

from . import kernels
from .dynamics import CompiledPlant
from .errors import ConvergenceError, fmt_array
from .results import SimulationResult

#: Jacobian reuse threshold (RADAU5's THET): J is recomputed after an accepted step only
#: when its Newton contraction exceeded this. A Jacobian costs n_q right-hand sides (the
#: position columns; more than a step on the paper's arm), so it is kept longer than
#: RADAU5's default 0.001 (its documentation: "increase THET, to 0.1 say, when Jacobian
#: evaluations are costly").
THET = 0.1

#: Jacobian refresh threshold: after an accepted step whose Newton contraction exceeded
#: this (at least two iterations), J is carried to the new configuration with that
#: configuration's mass matrix, [J_q, J_v] = Mbar_dd(q)^-1 (Mbar_dd [J_q, J_v])_old
#: (kernels.radau5._radau_refresh: less than one right-hand side, against n_q for a new
#: Jacobian); a new Jacobian follows when the step after a refresh still converged slower
#: than THET. Only the Newton iteration matrix changes, not what it converges to. On the
#: two-link arm, whose joints turn the links' modal coupling by 90 degrees in a second,
#: 40 refreshes replace 17 of its 26 Jacobians at rtol 1e-4 (153 steps instead of 163,
#: 1284 right-hand sides instead of 1794); on the spin-up beam and the paper arm, whose
#: reduced mass matrices hardly change, it is neutral. A lower threshold (0.01) refreshes
#: after nearly every step: as fast on the two-link arm, 12 % slower on the spin-up beam.
THET_REFRESH = 0.05


def radau_iia_tableau():
    """Constants of the three-stage Radau IIA method, computed from its definition.

    Returns
    -------
    tuple
        ``(c, T, TI, P, E, gamma, alpha, beta)``:

        * c (3,): the nodes (4 -+ sqrt 6)/10, 1 (zeros of the Radau polynomial, HW IV.5);
        * T, TI (3, 3): A^-1 = T Lambda TI, TI = T^-1, Lambda = [[gamma, 0, 0],
          [0, alpha, -beta], [0, beta, alpha]] (real eigenvalue gamma of A^-1, complex
          pair alpha +- i beta); T's columns scaled to a last row (1, 1, 0);
        * P (3, 3): collocation polynomial, u(t + s h) = y + sum_k (sum_i P[i, k] Z_i)
          s^(k+1) through u(t + c_i h) = y + Z_i;
        * E (3,): error estimate coefficients, err = (gamma/h - J)^-1 (f(t, y) +
          sum_i E_i Z_i / h), i.e. gamma (bhat - b)^T A^-1 with the embedded weights
          bhat of order 3 that give f(t, y) the weight gamma0 = 1/gamma (HW eq. 8.19);
          equal to (-(13 + 7 sqrt 6), -13 + 7 sqrt 6, -1)/3.
    """
    s6 = np.sqrt(6.0)
    c = np.array([(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0])
    A = np.array([[(88.0 - 7.0 * s6) / 360.0, (296.0 - 169.0 * s6) / 1800.0, (-2.0 + 3.0 * s6) / 225.0],
                  [(296.0 + 169.0 * s6) / 1800.0, (88.0 + 7.0 * s6) / 360.0, (-2.0 - 3.0 * s6) / 225.0],
                  [(16.0 - s6) / 36.0, (16.0 + s6) / 36.0, 1.0 / 9.0]])
    Ai = np.linalg.inv(A)
    lam, V = np.linalg.eig(Ai)
    kr = int(np.argmin(np.abs(lam.imag)))
    kc = int(np.argmax(lam.imag))  # alpha + i beta, beta > 0
    gamma = float(lam[kr].real)
    alpha, beta = float(lam[kc].real), float(lam[kc].imag)
    vr = (V[:, kr] / V[2, kr]).real
    vc = V[:, kc] / V[2, kc]
    # A^-1 (t2 - i t3) = (alpha + i beta)(t2 - i t3) <=> A^-1 [t2 t3] = [t2 t3] [[a, -b], [b, a]]
    T = np.column_stack((vr, vc.real, -vc.imag))
    TI = np.linalg.inv(T)
    P = np.empty((3, 3))
    for i in range(3):
        # l_i(s) = s prod_{j != i} (s - c_j) / (c_i prod_{j != i} (c_i - c_j)), coefficients of s^1..s^3
        poly = np.poly1d([1.0, 0.0])
        den = c[i]
        for j in range(3):
            if j != i:
                poly = poly * np.poly1d([1.0, -c[j]])
                den *= c[i] - c[j]
        coef = (poly / den).coeffs[::-1]  # s^0 .. s^3
        P[i] = coef[1:4]
    gamma0 = 1.0 / gamma
    b = A[2]
    bhat = np.linalg.solve(np.vstack((np.ones(3), c, c * c)), np.array([1.0 - gamma0, 0.5, 1.0 / 3.0]))
    E = gamma * (bhat - b) @ Ai
    return c, T, TI, P, E, gamma, alpha, beta


TABLEAU = radau_iia_tableau()

#: the ``norm`` argument of :func:`flexarm_model.kernels.radau5_plant` for the dense plant's
#: state norm (the banded path's positions norm takes (pos_x, pos_a, atol_x))
_STATE_NORM = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), 0.0)


def simulate_compiled(dyn, t_end, state0, u=None, rtol=1e-8, atol=1e-10, t_eval=None, t0=0.0,
                      max_step=np.inf, first_step=None, max_steps=200000, thet=THET,
                      newton_tol=None, error_norm="state"):
    """Integrate eq. 13 from ``state0`` over [t0, t_end] with the compiled RADAU5.

    Parameters
    ----------
    dyn : Dynamics
        With :attr:`~flexarm_model.dynamics.Dynamics.compiled_plant_ok` (locked
        actuators as :class:`~flexarm_model.dynamics.Hold`, force-driven others).
    t_end : float
        Final time (s), > t0.
    state0 : ndarray (2 n_q,)
        Initial [q, q_dot]; prescribed (locked) entries are overwritten with their hold
        values.
    u : None or ndarray (n_m,)
        Actuator forces (N, N m), held constant; None is zero. Entries of locked
        actuators are ignored (they are reactions).
    rtol : float
        Relative tolerance, >= 100 machine epsilons.
    atol : float or ndarray (2 n_q,)
        Absolute tolerance (m or rad for q, m/s or rad/s for q_dot), > 0.
    t_eval : array_like, optional
        Output times (s), increasing, inside [t0, t_end] (from the collocation
        polynomial of the step containing them). Default: t0 and every accepted step.
    t0 : float
        Initial time (s).
    max_step : float
        Largest step (s).
    first_step : float, optional
        First step (s); default chosen from the initial derivative (Hairer, Norsett and
        Wanner, Solving ODEs I, sec. II.4).
    max_steps : int
        Most steps (accepted plus rejected) before giving up.
    thet : float
        Jacobian reuse threshold, see :data:`THET`.
    newton_tol : float, optional
        kappa of the Newton stopping rule (estimated remaining iteration error at most
        kappa times the tolerance, in the error norm); default
        max(10 eps / rtol, min(0.03, sqrt(rtol))) as in ``scipy`` (RADAU5's FNEWT
        default, which RADAU5 applies to its internally rescaled rtol). Larger values
        (0.1) save iterations; on the paper arm 10-30 % fewer right-hand sides for a
        global error at most 1.3 times larger.
    error_norm : {'state', 'positions'}
        What the local error estimate (and the Newton increments) are measured on.
        'state': the components of [q, q_dot] as above. 'positions' (banded path only):
        the displacements of the point nodes they cause, dx = DF dq and h DF dq_dot,
        each against atol + rtol |x| with atol a scalar in m: a finely meshed link's mesh
        modes then count by the displacement they make, not by their deformations (see
        :func:`flexarm_model.kernels.radau5_banded`, docs/formulation.md).

    Returns
    -------
    SimulationResult
        ``t, q, q_dot, nfev, message, success``, and ``stats``: njev, nlu, n_steps,
        n_accepted, n_rejected, n_newton (iterations), nfev_jacobian and nfev_newton
        (right-hand sides in the Jacobians and in the Newton iterations) and n_jac_refresh
        (Jacobians carried to a new configuration with its mass matrix,
        :func:`flexarm_model.kernels.radau5._radau_refresh`; always 0 on the banded path).

    Raises
    ------
    ModelError
        The plant failed (KIN did not converge, singular configuration, massless
        coordinate) at a state the step size control could not avoid: the error of
        :meth:`Dynamics.rhs` at that state.
    """
    if not dyn.compiled_plant_ok:
        raise ValueError("the compiled Radau integrator needs the compiled backend and "
                         "prescribed inputs and forces that are Hold or profiles "
                         "(flexarm_model.profiles); use simulate(..., compiled=False)")
    n = dyn.n_q
    t0 = _finite_float(t0, "t0")
    t_end = _finite_float(t_end, "t_end")
    if not t_end > t0:
        raise ValueError(f"t_end must be > t0, got t0 = {t0:g} s, t_end = {t_end:g} s")
    state0 = np.array(state0, dtype=float)
    if state0.shape != (2 * n,):
        raise ValueError(f"state0 has shape {state0.shape}, expected ({2 * n},)")
    if not np.all(np.isfinite(state0)):
        raise ValueError("state0 is not finite")
    if np.ndim(rtol) != 0:
        raise ValueError("rtol must be a scalar")
    rtol = float(rtol)
    if not rtol >= 100 * np.finfo(float).eps:
        raise ValueError(f"rtol must be >= {100 * np.finfo(float).eps:.3g}, got {rtol!r}")
    if error_norm not in ("state", "positions"):
        raise ValueError(f"error_norm must be 'state' or 'positions', got {error_norm!r}")
    atol_x = None
    if error_norm == "positions":
        if dyn.banded is None:
            raise ValueError("error_norm='positions' needs the banded path "
                             "(Dynamics(mech, structure='banded'))")
        if np.ndim(atol) != 0:
            raise ValueError("error_norm='positions' takes a scalar atol (m), got an array")
        atol_x = float(atol)
    atol_v = np.array(atol, dtype=float)
    if atol_v.ndim == 0:
        atol_v = np.full(2 * n, float(atol_v))
    if atol_v.shape != (2 * n,):
        raise ValueError(f"atol has shape {atol_v.shape}, expected a scalar or ({2 * n},)")
    if not np.all(atol_v > 0) or not np.all(np.isfinite(atol_v)):
        raise ValueError("atol must be > 0 and finite")
    if callable(u):
        raise TypeError("the compiled Radau integrator takes a constant u only; use "
                        "simulate(..., compiled=False) for u(t, state)")
    uu = np.zeros(dyn.n_m) if u is None else np.array(u, dtype=float)
    if uu.shape != (dyn.n_m,):
        raise ValueError(f"u has shape {uu.shape}, expected ({dyn.n_m},) = number of actuators")
    if not np.all(np.isfinite(uu)):
        raise ValueError("u is not finite")
    if t_eval is None:
        dense, te = False, np.zeros(0)
    else:
        te = np.array(t_eval, dtype=float).ravel()
        if te.size and (te[0] < t0 or te[-1] > t_end or np.any(np.diff(te) < 0)
                        or not np.all(np.isfinite(te))):
            raise ValueError(f"t_eval must be increasing and inside [t0, t_end] = "
                             f"[{t0:g}, {t_end:g}] s")
        dense = True
    max_step = float(max_step)
    if not max_step > 0:
        raise ValueError(f"max_step must be > 0, got {max_step!r}")
    h1 = 0.0
    if first_step is not None:
        h1 = float(first_step)
        if not (h1 > 0 and np.isfinite(h1)):
            raise ValueError(f"first_step must be > 0, got {first_step!r}")
    if not (isinstance(max_steps, (int, np.integer)) and max_steps >= 1):
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    kappa = 0.0
    if newton_tol is not None:
        kappa = float(newton_tol)
        if not 0 < kappa < 1:
            raise ValueError(f"newton_tol must be in (0, 1), got {newton_tol!r}")
    thet = float(thet)
    if not 0 <= thet < 1:
        raise ValueError(f"thet must be in [0, 1), got {thet!r}")

    dyn.fix_prescribed(t0, state0)
    frozen = np.zeros(2 * n, dtype=np.bool_)
    frozen[dyn.idx_p] = True
    frozen[n + dyn.idx_p] = True
    if dyn.banded is not None:
        # the banded path: its own KIN workspace and Newton matrices (flexarm_model.sparse)
        status, t, Y, stats, t_stop, y_fail, pst = dyn.banded.radau(
            state0, t0, t_end, te, dense, rtol, atol_v, h1, max_step, int(max_steps), frozen,
            thet, kappa, uu, TABLEAU, atol_x=atol_x)
    else:
        # seat the KIN predictor at q0 (continuation for a far start is done here, in Python)
        dyn.kin.solve(state0[:n].copy(), second=False)
        plant = CompiledPlant(dyn)
        plant.set_input(uu)
        ws = plant.workspace()
        status, t, Y, stats, t_stop, y_fail, pst = kernels.radau5_plant(
            state0, t0, t_end, te, dense, rtol, atol_v, h1, max_step, int(max_steps), frozen,
            thet, THET_REFRESH, kappa, plant.u, TABLEAU, ws, plant.constants, _STATE_NORM)
        plant.commit(ws)  # the last successful plant evaluation: the next predictor
    if status == kernels.RADAU_OK:
        message, success = "The solver successfully reached the end of the integration interval.", True
    elif status == kernels.RADAU_PLANT_FAILED:
        # the Python path raises the error the plant status stands for, with its diagnosis
        dyn.rhs(t_stop, y_fail, uu)
        raise ConvergenceError(
            f"compiled Radau: the plant failed (status {pst}) at t = {t_stop:.6g} s near "
            f"q = {fmt_array(y_fail[:n])} even with the smallest step")
    elif status == kernels.RADAU_STEP_TOO_SMALL:
        message, success = (f"Required step size is less than spacing between numbers "
                            f"(t = {t_stop:.6g} s)."), False
    else:
        message, success = f"more than max_steps = {max_steps} steps (t = {t_stop:.6g} s)", False
    y = np.array(Y)
    for k, tk in enumerate(t):   # prescribed entries: the profiles (f = 0 there in the kernel)
        dyn.fix_prescribed(tk, y[k])
    res = SimulationResult(np.array(t), y[:, :n], y[:, n:], int(stats[0]), message, success)
    res.stats = {"integrator": "compiled Radau" + (" (banded)" if dyn.banded is not None else ""),
                 "njev": int(stats[1]), "nlu": int(stats[2]),
                 "n_steps": int(stats[3]), "n_accepted": int(stats[4]),
                 "n_rejected": int(stats[5]), "n_newton": int(stats[6])}
    if len(stats) > 9:   # the right-hand sides by purpose
        res.stats["nfev_jacobian"] = int(stats[7])
        res.stats["nfev_newton"] = int(stats[8])
        res.stats["n_jac_refresh"] = int(stats[9])
    return res


def _finite_float(v, name):
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r}") from None
    if not np.isfinite(f):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return f
