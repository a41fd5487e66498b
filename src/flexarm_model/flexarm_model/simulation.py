"""DYN over a time interval: :func:`simulate` picks the integrator (compiled Radau IIA,
:mod:`.radau`, where the compiled plant applies; scipy's ``solve_ivp`` otherwise)."""
import numpy as np
from scipy.integrate import solve_ivp

from .radau import simulate_compiled
from .results import SimulationResult


def simulate(dyn, t_end, state0, u=None, method="Radau", rtol=1e-8, atol=1e-10,
             t_eval=None, max_step=np.inf, t0=0.0, compiled=None, newton_tol=None,
             error_norm="state"):
    """Integrate eq. 13 from ``state0`` over [t0, t_end] with error control.

    Parameters
    ----------
    dyn : Dynamics
    t_end : float
        Final time (s).
    state0 : ndarray (2 n_q,)
    u : None, ndarray (n_m,) or callable ``u(t, state) -> (n_m,)``
        Actuator forces (N, N m).
    method : str
        A ``scipy.integrate.solve_ivp`` method; 'Radau' and 'BDF' are stiff-capable.
    rtol, atol : float
        Error tolerances (atol may also be an array, one entry per state component).
    compiled : bool or None
        'Radau' only: run the compiled RADAU5 (:func:`flexarm_model.radau.
        simulate_compiled`, the whole integration in one compiled call) instead of
        ``solve_ivp``. None (default): wherever it applies, i.e.
        :attr:`Dynamics.compiled_plant_ok` and u None or a constant array; True: require
        it; False: always ``solve_ivp``.
    newton_tol : float, optional
        Compiled Radau only: the Newton stopping tolerance (see
        :func:`~flexarm_model.radau.simulate_compiled`).
    error_norm : {'state', 'positions'}
        Compiled Radau only: what the error estimate is measured on (see
        :func:`~flexarm_model.radau.simulate_compiled`); 'positions' (banded path): the node
        displacements, for finely meshed links.

    Returns
    -------
    SimulationResult
    """
    valid = ("Radau", "BDF", "LSODA", "RK45", "DOP853", "RK23")
    if method not in valid:
        raise ValueError(f"unknown method {method!r}; valid: {', '.join(valid)}")
    if compiled not in (None, True, False):
        raise ValueError(f"compiled must be None, True or False, got {compiled!r}")
    if compiled and method != "Radau":
        raise ValueError(f"compiled=True needs method='Radau', got {method!r}")
    if compiled or (compiled is None and method == "Radau" and dyn.compiled_plant_ok
                    and not callable(u)):
        return simulate_compiled(dyn, t_end, state0, u=u, rtol=rtol, atol=atol, t_eval=t_eval,
                                 t0=t0, max_step=max_step, newton_tol=newton_tol,
                                 error_norm=error_norm)
    if newton_tol is not None:
        raise ValueError("newton_tol applies to the compiled Radau integrator only")
    if error_norm != "state":
        raise ValueError("error_norm='positions' applies to the compiled Radau integrator only")
    state0 = np.asarray(state0, float).copy()
    n = dyn.n_q
    if state0.shape != (2 * n,):
        raise ValueError(f"state0 has shape {state0.shape}, expected ({2 * n},)")
    dyn.fix_prescribed(t0, state0)
    if callable(u):
        fun = lambda t, y: dyn.rhs(t, y, u(t, y))  # noqa: E731
    else:
        uu = None if u is None else np.asarray(u, float)
        fun = lambda t, y: dyn.rhs(t, y, uu)  # noqa: E731
    sol = solve_ivp(fun, (t0, t_end), state0, method=method, rtol=rtol, atol=atol,
                    t_eval=t_eval, max_step=max_step)
    y = sol.y.T.copy()
    for k, tk in enumerate(sol.t):
        dyn.fix_prescribed(tk, y[k])
    stats = {"integrator": f"scipy {method}", "njev": int(sol.njev), "nlu": int(sol.nlu)}
    return SimulationResult(sol.t, y[:, :n], y[:, n:], sol.nfev, sol.message, sol.success, stats)
