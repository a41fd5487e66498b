"""STATIC: equilibrium under gravity, loads and given inputs (docs/formulation.md).

At rest (q_dot = 0) eq. 13 reduces to ``0 = h(q) + B u``. With the actuator
coordinates e^m held, Newton on the flexible coordinates solves
``h_eps(e^m, eps) = 0``; the actuator forces that hold the configuration
are then ``u = -h_e``.

The loads of a model file marked ``release: true`` (``mech.f_release``) act here, in
addition to gravity and the other loads, and not in the equations of motion: the static
equilibrium under them is the initial state of a structure released at t = 0.

Newton's tangent: central differences of h for models of up to ``LARGE_N_Q`` coordinates
(:mod:`flexarm_model.linear`); for larger ones the analytic one,
``dh_eps/deps = -(K_eps + G0_eps,eps)`` with the geometric stiffness of the loads at rest
(:func:`flexarm_model.linear.nodal_geometric_stiffness`), which costs one
linearization instead of 2 n_eps evaluations of eq. 13.
"""
import numpy as np

from .dynamics import Dynamics
from .errors import ConvergenceError, fmt_array


class StaticResult:
    """Static equilibrium: q (n_q,), u holding forces (n_m,), x, iterations, residual (N)."""

    def __init__(self, q, u, x, iterations, residual):
        self.q, self.u, self.x, self.iterations, self.residual = q, u, x, iterations, residual

    def state(self):
        """Simulation state [q, 0] at rest."""
        return np.concatenate((self.q, np.zeros_like(self.q)))


def static_equilibrium(mech, e_m=None, eps0=None, tol=1e-10, max_iter=50, dyn=None,
                       release_loads=True, tangent=None):
    """Static equilibrium with the actuators held at ``e_m``.

    Parameters
    ----------
    mech : Mechanism
    e_m : array_like (n_m,), optional
        Actuator coordinates (m, rad); default the reference values (0).
    eps0 : array_like (n_eps,), optional
        Initial guess of the flexible coordinates (default 0).
    tol : float
        Tolerance on the generalized force residual on eps, relative to the
        unbalanced force of the initial guess.
    release_loads : bool
        Include the loads marked ``release: true`` (``mech.f_release``; default), the
        ones that hold the initial configuration of a simulation; without them the
        equilibrium of the equations of motion themselves.
    tangent : {None, 'analytic', 'differences'}
        Newton's tangent (module docstring); None: analytic for a model of more than
        ``LARGE_N_Q`` coordinates, else central differences.

    Returns
    -------
    StaticResult

    Raises
    ------
    ConvergenceError
        Newton did not converge (names the residual and iteration count), its tangent
        is singular, or the mechanism cannot be assembled with the actuators at ``e_m``
        (out of reach: names how far towards ``e_m`` it can be assembled).
    """
    dyn = dyn or Dynamics(mech)
    n_m, n_eps = mech.n_m, mech.n_eps
    q = np.zeros(mech.n_q)
    if e_m is not None:
        q[:n_m] = np.asarray(e_m, float)
    if eps0 is not None:
        q[n_m:] = np.asarray(eps0, float)
    zero = np.zeros(mech.n_q)
    f_rel = getattr(mech, "f_release", None)
    if not release_loads or f_rel is None or not np.any(f_rel):
        f_rel = None
    from .linear import LARGE_N_Q
    if tangent not in (None, "analytic", "differences"):
        raise ValueError(f"unknown tangent {tangent!r}; valid: analytic, differences")
    large = mech.n_q > LARGE_N_Q if tangent is None else tangent == "analytic"

    def h_of(qq):
        if large:
            return _h_at_rest(mech, dyn, qq, f_rel)
        T = dyn.terms(qq, zero)
        return T.h if f_rel is None else T.h + T.kin.DF.T @ f_rel

    try:
        h = h_of(q)
    except ConvergenceError as exc:
        if e_m is None or not np.any(q[:n_m]):
            raise
        raise _out_of_reach(mech, q[:n_m], exc) from None
    if not np.all(np.isfinite(h)):
        raise ConvergenceError(f"static equilibrium: the generalized forces are not finite "
                               f"at the start (q = {fmt_array(q)})")
    # residual scale: the generalized forces of the initial guess, actuator rows included
    # (if the guess is already balanced on eps, its own residual is round-off and cannot
    # be reduced by a further factor tol)
    scale = max(float(np.abs(h).max(initial=0.0)), 1e-300)
    it = 0
    while n_eps:
        r = h[n_m:]
        res = float(np.abs(r).max())
        if res <= tol * scale:
            break
        if it >= max_iter or not np.isfinite(res):
            raise ConvergenceError(f"static equilibrium did not converge after {it} iterations; "
                                   f"residual {res:.3e} (scale {scale:.3e})")
        # tangent -dh_eps/deps = K + geometric stiffness: analytic for a large model,
        # else by central differences
        J = _analytic_tangent(mech, dyn, q, f_rel) if large else np.empty((n_eps, n_eps))
        for k in range(0 if large else n_eps):
            dk = 1e-7 * max(1.0, abs(q[n_m + k]))
            qp, qm = q.copy(), q.copy()
            qp[n_m + k] += dk
            qm[n_m + k] -= dk
            J[:, k] = (h_of(qp)[n_m:] - h_of(qm)[n_m:]) / (2 * dk)
        try:
            q[n_m:] -= np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            raise ConvergenceError(f"static equilibrium: the tangent stiffness of the flexible "
                                   f"coordinates is singular after {it} iterations (residual "
                                   f"{res:.3e} N); the structure has no stiffness against the "
                                   f"load") from None
        h = h_of(q)
        it += 1
    kin = dyn.kin.solve(q)
    res = float(np.abs(h[n_m:]).max()) if n_eps else 0.0
    return StaticResult(q, -h[:n_m].copy(), kin.x, it, res)


def _h_at_rest(mech, dyn, q, f_rel):
    """h of eq. 13 at (q, 0) plus the released loads: DW^T f_w + DF^T f_x - [0; K eps],
    without the reduced mass matrix (for the large models)."""
    kin = dyn.kin.solve(q, second=False)
    _, Dw, _ = mech.mass_coordinates(kin.x)
    f = Dw.T @ mech.f_w + mech.f_x
    if f_rel is not None:
        f = f + f_rel
    h = kin.DF.T @ f
    if mech.n_eps:
        h[mech.n_m:] -= mech.K_eps @ q[mech.n_m:]
    return h


def _analytic_tangent(mech, dyn, q, f_rel):
    """dh_eps/deps = -(K_eps + G0) at rest, G0 = DF^T G_x DF for gravity and every load."""
    from .linear import nodal_geometric_stiffness
    kin = dyn.kin.solve(q, second=False)
    f_x = mech.f_x if f_rel is None else mech.f_x + f_rel
    Gx = nodal_geometric_stiffness(mech, kin.x, -mech.f_w, f_x)
    DFe = kin.DF[:, mech.n_m:]
    G = DFe.T @ (Gx @ DFe)
    return -(mech.K_eps + 0.5 * (G + G.T))


def _out_of_reach(mech, e_m, exc, n_bisect=14):
    """The error for actuator coordinates at which the mechanism cannot be assembled.

    Bisects the fraction s of the way from the reference configuration (e^m = 0) to
    ``e_m`` at which KIN (rigid links, eps = 0) still assembles, and names it.
    """
    from .kinematics import Kinematics
    names = mech.input_names

    def assembles(frac):
        q = np.zeros(mech.n_q)
        q[:mech.n_m] = frac * e_m
        try:
            Kinematics(mech).solve(q, second=False)
            return True
        except ConvergenceError:
            return False

    lo, hi = 0.0, 1.0
    for _ in range(n_bisect):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if assembles(mid) else (lo, mid)
    want = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, e_m) if v != 0)
    got = ", ".join(f"{n} = {lo * v:.4g}" for n, v in zip(names, e_m) if v != 0)
    from .errors import SingularConfigurationError
    why = ("the constraint Jacobian becomes singular" if isinstance(exc, SingularConfigurationError)
           else "the kinematics does not converge")
    return ConvergenceError(
        f"actuators out of reach: the mechanism {mech.name!r} cannot be assembled with "
        f"{want} (m or rad); on the way from the reference configuration it assembles up to "
        f"{got} ({lo:.0%} of the way), then {why}")
