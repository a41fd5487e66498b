"""INVDYN: rigid-link inverse kinematics and inverse dynamics along a trajectory.

The nominal motion holds every flexible deformation at zero (eps = 0, rigid
links; docs/formulation.md, INVDYN). The motion is given either as actuator
coordinates e^m(t) or as a tip path p(t); in the latter case the actuator
coordinates follow from the same transfer functions (KIN):

* position: Newton on e^m with the tip Jacobian J = D_e F_tip (eps = 0);
* velocity: e_dot = J^-1 p_dot (eq. 7);
* acceleration: e_dd = J^-1 (p_dd - ((D^2F q_dot) q_dot)_tip) (eq. 8).

The actuator forces follow from eq. 13 with eps = eps_dot = eps_dd = 0,
solved for u on the e^m rows: u0 = (Mbar q_dd - h)^e (eq. 11-13), and
the monitored output y0 is the tip position.
"""
import numpy as np

from .dynamics import Dynamics
from .errors import ConvergenceError, ModelError, TrajectoryError, fmt_array
from .trajectory import StraightLine, TrapezoidalProfile

COND_MAX = 1e6
"""Largest condition number of the tip Jacobian accepted along a path."""
MAX_PREDICT = 0.1
"""Largest Taylor-predictor increment of the actuator coordinates between samples (m, rad)."""
LOOK_AHEAD = 5
"""Samples solved past the first singular one, to tell a workspace boundary from a crossing."""
JUMP_TOL = 0.1
"""A sample step whose actuator increment departs from the trapezoidal integral of the
actuator velocities by more than this fraction is a jump between solution branches."""


# ---------------------------------------------------------------------------- helpers
def _tip_index(mech, tip):
    if tip in mech.outputs:
        return mech.nodes[mech.outputs[tip]].index
    if not mech.outputs:
        return None
    raise ModelError(f"unknown output {tip!r}; outputs of {mech.name!r}: "
                     f"{', '.join(mech.outputs)}")


def _q_rigid(mech, e):
    q = np.zeros(mech.n_q)
    q[:mech.n_m] = e
    return q


class _IKFailure(Exception):
    """Inverse kinematics failed; ``reason`` says why (internal)."""

    def __init__(self, reason, kind):
        super().__init__(reason)
        self.reason, self.kind = reason, kind


def _solve_ik(mech, kin, idx_tip, p_target, e_guess, tol=1e-10, max_iter=40, max_step=0.5):
    """Newton with backtracking on e^m so that the tip is at ``p_target`` (eps = 0).

    Returns (e, kinematic result at e, tip Jacobian). Raises _IKFailure.
    """
    e = np.array(e_guess, float)

    def evaluate(ee):
        try:
            r = kin.solve(_q_rigid(mech, ee))
        except ConvergenceError as exc:  # includes SingularConfigurationError
            raise _IKFailure(f"the mechanism's own kinematics fails there ({exc})", "mechanism")
        return r, p_target - r.x[idx_tip]

    r, res = evaluate(e)
    nres = float(np.linalg.norm(res))
    for it in range(max_iter + 1):
        J = r.DF[idx_tip, :mech.n_m]
        if nres <= tol:
            return e, r, J
        if it == max_iter:
            break
        try:
            de = np.linalg.solve(J, res)
        except np.linalg.LinAlgError:
            raise _IKFailure("the tip Jacobian is singular", "singular") from None
        big = float(np.max(np.abs(de)))
        if big > max_step:
            de *= max_step / big
        alpha = 1.0
        while True:
            try:
                r_new, res_new = evaluate(e + alpha * de)
                n_new = float(np.linalg.norm(res_new))
            except _IKFailure:
                n_new = np.inf
            if n_new < (1 - 0.25 * alpha) * nres or (n_new <= tol):
                break
            alpha *= 0.5
            if alpha < 1.0 / 256:
                raise _IKFailure(f"Newton stalls with the tip {nres:.3g} m from the target "
                                 f"(outside the workspace)", "unreachable")
        e = e + alpha * de
        r, res, nres = r_new, res_new, n_new
    raise _IKFailure(f"Newton did not converge in {max_iter} iterations (tip {nres:.3g} m "
                     f"from the target)", "unreachable")


def inverse_kinematics(mech, p_tip, tip="tip", e_guess=None, tol=1e-10):
    """Actuator coordinates that put the tip at ``p_tip`` with rigid links (eps = 0).

    Parameters
    ----------
    mech : Mechanism
        Finalized; needs as many actuators as tip coordinates (n_m = dim).
    p_tip : array_like (dim,)
        Tip position (m).
    tip : str
        Name of the output point.
    e_guess : array_like (n_m,), optional
        Starting point of Newton (default: the reference configuration, 0).
    tol : float
        Tolerance on the tip position (m).

    Returns
    -------
    e_m : ndarray (n_m,)
        Actuator coordinates (m or rad).

    Raises
    ------
    TrajectoryError
        The target is unreachable, the tip Jacobian is singular, or the model
        does not have n_m = dim actuators.
    """
    dyn = Dynamics(mech)
    idx = _check_tip_square(mech, tip)
    p = _check_point(mech, p_tip, "p_tip")
    e0 = np.zeros(mech.n_m) if e_guess is None else np.asarray(e_guess, float)
    try:
        e, _, _ = _solve_ik(mech, dyn.kin, idx, p, e0, tol=tol)
    except _IKFailure as f:
        raise TrajectoryError(f"tip target {_fmt(p)} m is not reachable: {f.reason}") from None
    return e


def invdyn_actuators(mech, e, e_dot, e_dd, tip="tip", dyn=None):
    """Rigid-link inverse dynamics: actuator forces u0 and tip position y0 (eq. 13, eps = 0).

    Parameters
    ----------
    mech : Mechanism
    e, e_dot, e_dd : array_like (n_m,) or (N, n_m)
        Actuator coordinates (m, rad) and their first and second time derivatives.
    tip : str
        Output point for y0 (if the mechanism declares no outputs, y0 is empty).

    Returns
    -------
    u0 : ndarray (n_m,) or (N, n_m)
        Actuator forces and torques (N, N m), dual to e^m (eq. 11-12):
        ``u0 = (Mbar q_dd - h)^e`` with q = (e, 0), q_dot = (e_dot, 0), q_dd = (e_dd, 0).
    y0 : ndarray (dim,) or (N, dim)
        Nominal tip position (m).
    """
    dyn = dyn or Dynamics(mech)
    idx = _tip_index(mech, tip)
    E, Ed, Edd = (np.atleast_2d(np.asarray(a, float)) for a in (e, e_dot, e_dd))
    single = np.ndim(e) == 1
    for name, a in (("e", E), ("e_dot", Ed), ("e_dd", Edd)):
        if a.shape[1] != mech.n_m or a.shape != E.shape:
            raise ValueError(f"{name} has shape {a.shape}, expected (N, {mech.n_m}) = "
                             f"(samples, mechanism.n_m) like e {E.shape}")
    n_m, N = mech.n_m, E.shape[0]
    u0 = np.empty((N, n_m))
    y0 = np.empty((N, 0 if idx is None else len(idx)))
    for k in range(N):
        u0[k], x = _u0_at(mech, dyn, E[k], Ed[k], Edd[k])
        if idx is not None:
            y0[k] = x[idx]
    if single:
        return u0[0], y0[0]
    return u0, y0


def _u0_at(mech, dyn, e, e_dot, e_dd):
    T = dyn.terms(_q_rigid(mech, e), _q_rigid(mech, e_dot))
    n_m = mech.n_m
    u0 = T.Mbar[:n_m, :n_m] @ e_dd - T.h[:n_m]
    return u0, T.kin.x


# ---------------------------------------------------------------------------- plans
class Plan:
    """Result of INVDYN on a sampled trajectory with rigid links (eps = 0).

    Attributes
    ----------
    t : ndarray (N,)
        Sample times (s), from 0 to the duration.
    e, e_dot, e_dd : ndarray (N, n_m)
        Actuator coordinates (m, rad) and derivatives.
    u0 : ndarray (N, n_m)
        Feed-forward actuator forces and torques (N, N m).
    y0, y0_dot : ndarray (N, dim)
        Nominal tip position (m) and velocity (m/s).
    actuator_names : list of str
    duration : float
        Motion time (s); the plan is at rest outside [0, duration].
    """

    def __init__(self, mech, t, e, e_dot, e_dd, u0, y0, y0_dot, tip, evaluator=None):
        self.mech = mech
        self.t, self.e, self.e_dot, self.e_dd = t, e, e_dot, e_dd
        self.u0, self.y0, self.y0_dot = u0, y0, y0_dot
        self.actuator_names = list(mech.input_names)
        self.tip = tip
        self.duration = float(t[-1])
        self._evaluator = evaluator
        self._dyn = None

    def state(self, k=0):
        """Simulation state [q, q_dot] (eps = 0) at sample k."""
        return np.concatenate((_q_rigid(self.mech, self.e[k]), _q_rigid(self.mech, self.e_dot[k])))

    def nominal(self, t):
        """(q0, q0_dot, q0_dd) at time t (s): actuator values from :meth:`sample`, eps = 0."""
        e, ed, edd = self.nominal_actuators(t)
        return _q_rigid(self.mech, e), _q_rigid(self.mech, ed), _q_rigid(self.mech, edd)

    def nominal_actuators(self, t):
        """(e0, e0_dot, e0_dd) at time t (s), from :meth:`sample` (what LINEAR needs of a plan,
        as :meth:`flexarm_model.plan_table.PlanTable.nominal_actuators` gives it too)."""
        e, ed, edd, _, _ = self.sample(t)
        return e, ed, edd

    def sample(self, t):
        """Nominal (e, e_dot, e_dd, u0, y0) at time t (s), clamped to [0, duration].

        Exact re-evaluation of the path (inverse kinematics from the nearest
        sample, then inverse dynamics) when the plan knows its source, else
        quintic Hermite interpolation of (e, e_dot, e_dd) between samples
        followed by inverse dynamics. At the clamped ends the motion is at rest.
        """
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"sample time must be finite, got {t}")
        tc = min(max(t, self.t[0]), self.t[-1])
        k = int(np.clip(np.searchsorted(self.t, tc) - 1, 0, len(self.t) - 2))
        if self._evaluator is not None:
            j = k if tc - self.t[k] <= self.t[k + 1] - tc else k + 1
            e, ed, edd, u0, y0, _ = self._evaluator.at(tc, self.e[j], self.e_dot[j],
                                                       self.e_dd[j], tc - self.t[j])
        else:
            e, ed, edd = interpolate_samples(self.t, self.e, self.e_dot, self.e_dd, tc)
            u0, y0 = invdyn_actuators(self.mech, e, ed, edd, tip=self.tip, dyn=self._workspace())
        if t != tc:  # at rest beyond the ends
            ed, edd = np.zeros_like(ed), np.zeros_like(edd)
            u0, y0 = invdyn_actuators(self.mech, e, ed, edd, tip=self.tip, dyn=self._workspace())
        return e, ed, edd, u0, y0

    def _workspace(self):
        if self._evaluator is not None:
            return self._evaluator.dyn
        if self._dyn is None:
            self._dyn = Dynamics(self.mech)
        return self._dyn


def interpolate_samples(t, e, e_dot, e_dd, time):
    """(e, e_dot, e_dd) at ``time`` (s) from samples at times ``t`` (N,), quintic Hermite.

    The one interpolation of a sampled nominal motion between its samples, used by
    :class:`Plan` and :class:`flexarm_model.plan_table.PlanTable` alike. Outside
    [t[0], t[-1]] the motion is at rest at the first or last sample (rates zero).
    """
    time = float(time)
    if not np.isfinite(time):
        raise ValueError(f"sample time must be finite, got {time}")
    tc = min(max(time, t[0]), t[-1])
    k = int(np.clip(np.searchsorted(t, tc) - 1, 0, len(t) - 2))
    e_, ed, edd = _hermite5(t[k], t[k + 1], e[k], e_dot[k], e_dd[k], e[k + 1], e_dot[k + 1],
                            e_dd[k + 1], tc)
    if time != tc:  # at rest beyond the ends
        ed, edd = np.zeros_like(ed), np.zeros_like(edd)
    return e_, ed, edd


def rigid_coordinates(mech, e):
    """q with the actuator coordinates e and every flexible coordinate zero (eps = 0)."""
    return _q_rigid(mech, e)


def _hermite5(t0, t1, e0, v0, a0, e1, v1, a1, t):
    """Quintic Hermite interpolation of value, rate and acceleration (vectors)."""
    h = t1 - t0
    s = (t - t0) / h
    # basis on [0, 1] for (p0, v0 h, a0 h^2, p1, v1 h, a1 h^2)
    P = np.array([
        [1, 0, 0, -10, 15, -6], [0, 1, 0, -6, 8, -3], [0, 0, 0.5, -1.5, 1.5, -0.5],
        [0, 0, 0, 10, -15, 6], [0, 0, 0, -4, 7, -3], [0, 0, 0, 0.5, -1, 0.5]])
    pw = np.array([s ** i for i in range(6)])
    d1 = np.array([i * s ** (i - 1) if i else 0.0 for i in range(6)])
    d2 = np.array([i * (i - 1) * s ** (i - 2) if i > 1 else 0.0 for i in range(6)])
    C = np.stack([e0, v0 * h, a0 * h * h, e1, v1 * h, a1 * h * h])  # (6, n)
    B0, B1, B2 = P @ pw, P @ d1, P @ d2
    return B0 @ C, (B1 @ C) / h, (B2 @ C) / (h * h)


class _PathEvaluator:
    """Rigid-link IK + INVDYN of a tip path at a time (internal; one workspace)."""

    def __init__(self, mech, path, tip):
        self.mech, self.path, self.tip = mech, path, tip
        self.dyn = Dynamics(mech)
        self.idx = _check_tip_square(mech, tip)

    def at(self, t, e_prev, ed_prev, edd_prev, dt):
        """Exact nominal at t from a neighbouring solution (guess by Taylor over dt).

        Returns (e, e_dot, e_dd, u0, y0, info) with info = (J, cond, ydot)."""
        mech = self.mech
        p, pd, pdd = self.path(t)
        step = ed_prev * dt + 0.5 * edd_prev * dt * dt
        if not np.all(np.isfinite(step)) or np.max(np.abs(step), initial=0.0) > MAX_PREDICT:
            step = 0.0   # rates blow up near a singularity: no Taylor predictor there
        guess = e_prev + step
        e, r, J = _solve_ik(mech, self.dyn.kin, self.idx, p, guess)
        try:
            ed = np.linalg.solve(J, pd)
        except np.linalg.LinAlgError:
            raise _IKFailure("the tip Jacobian is singular", "singular") from None
        T = self.dyn.terms(_q_rigid(mech, e), _q_rigid(mech, ed))
        edd = np.linalg.solve(J, pdd - T.kin.D2F_qdqd[self.idx])
        n_m = mech.n_m
        u0 = T.Mbar[:n_m, :n_m] @ edd - T.h[:n_m]
        s = np.linalg.svd(J, compute_uv=False)
        cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
        return e, ed, edd, u0, T.kin.x[self.idx].copy(), (np.linalg.det(J), cond,
                                                          T.kin.x_dot[self.idx].copy())


class _ActuatorEvaluator:
    """INVDYN of prescribed actuator functions e(t) (internal)."""

    def __init__(self, mech, e_fun, tip):
        self.mech, self.e_fun, self.tip = mech, e_fun, tip
        self.dyn = Dynamics(mech)
        self.idx = _tip_index(mech, tip)

    def at(self, t, *_):
        mech = self.mech
        e, ed, edd = (np.asarray(a, float).reshape(mech.n_m) for a in self.e_fun(t))
        T = self.dyn.terms(_q_rigid(mech, e), _q_rigid(mech, ed))
        n_m = mech.n_m
        u0 = T.Mbar[:n_m, :n_m] @ edd - T.h[:n_m]
        if self.idx is None:
            y0 = yd = np.zeros(0)
        else:
            y0, yd = T.kin.x[self.idx].copy(), T.kin.x_dot[self.idx].copy()
        return e, ed, edd, u0, y0, (None, None, yd)


def _sample_times(duration, dt):
    duration, dt = float(duration), float(dt)
    if not np.isfinite(duration) or duration <= 0:
        raise TrajectoryError(f"trajectory duration must be > 0 s, got {duration!r}")
    if not np.isfinite(dt) or dt <= 0:
        raise TrajectoryError(f"sampling interval dt must be > 0 s, got {dt!r}")
    n = max(1, int(np.ceil(duration / dt - 1e-9)))
    return np.linspace(0.0, duration, n + 1)


def plan_path(mech, path, duration, dt, tip="tip", e_guess=None, cond_max=COND_MAX):
    """Rigid-link INVDYN of a prescribed tip path, checked at every sample first.

    Parameters
    ----------
    mech : Mechanism
        Needs n_m equal to the number of tip coordinates (dim).
    path : callable t -> (p, p_dot, p_dd)
        Tip position (m), velocity (m/s), acceleration (m/s^2), e.g. :class:`StraightLine`.
    duration : float
        Motion time (s).
    dt : float
        Sampling interval (s); the last interval is shortened to end at ``duration``.
    tip : str
        Output point prescribed by the path.
    e_guess : array_like (n_m,), optional
        Newton start for the first sample (default: the reference configuration).
    cond_max : float
        Largest accepted condition number of the tip Jacobian.

    Returns
    -------
    Plan

    Raises
    ------
    TrajectoryError
        Before anything runs, naming the first bad time and why: a target out of
        reach, a singular tip Jacobian (condition number above ``cond_max``), a
        crossing of a singular configuration (the Jacobian determinant changes
        sign, or the solution jumps to another branch between samples), or a
        singular configuration of the mechanism itself.
    """
    t = _sample_times(duration, dt)
    ev = _PathEvaluator(mech, path, tip)
    _check_point(mech, path(0.0)[0], "path(0)")
    n_m, N = mech.n_m, len(t)
    E, Ed, Edd, U = (np.zeros((N, n_m)) for _ in range(4))
    Y, Yd = np.zeros((N, len(ev.idx))), np.zeros((N, len(ev.idx)))
    det, cond = np.zeros(N), np.zeros(N)
    e_prev = np.zeros(n_m) if e_guess is None else np.asarray(e_guess, float)
    ed_prev = edd_prev = np.zeros(n_m)
    bad, n_ok, k_cond = None, N, None
    for k, tk in enumerate(t):
        h = 0.0 if k == 0 else tk - t[k - 1]
        try:
            E[k], Ed[k], Edd[k], U[k], Y[k], (det[k], cond[k], Yd[k]) = ev.at(
                tk, e_prev, ed_prev, edd_prev, h)
        except _IKFailure as f:
            bad, n_ok = (k, f), k
            break
        e_prev, ed_prev, edd_prev = E[k], Ed[k], Edd[k]
        if k_cond is None and not cond[k] <= cond_max:
            k_cond = k
        if k_cond is not None and k >= k_cond + LOOK_AHEAD:
            n_ok = k + 1
            break
    sing = _first_singular(t[:n_ok], E[:n_ok], Ed[:n_ok], det[:n_ok], cond[:n_ok], cond_max)
    if bad is not None:
        k, f = bad
        p = path(t[k])[0]
        guesses = [E[j] for j in range(k - 1, -1, -1) if cond[j] <= np.sqrt(cond_max)][:1]
        guesses += [np.zeros(n_m)] + ([] if e_guess is None else [np.asarray(e_guess, float)])
        if _reachable(mech, ev, p, guesses):
            # the target is reachable, so continuation failed at a singularity
            if sing is None:
                sing = (k, f"the inverse kinematics cannot continue from t = {t[k - 1]:.4f} s: "
                           f"the target is reachable only on another solution branch")
        elif sing is None or _approaches_boundary(cond, sing[0], k):
            note = ("" if sing is None else f"; the arm reaches the boundary of its workspace "
                    f"at t = {t[sing[0]]:.4f} s")
            what = {"unreachable": "is not reachable", "singular": "is not reachable",
                    "mechanism": "is not feasible"}[f.kind]
            raise TrajectoryError(f"tip path {what} at t = {t[k]:.4f} s (target {_fmt(p)} m): "
                                  f"{f.reason}{note}")
    if sing is not None:
        k, why = sing
        if why.startswith("the actuator coordinates jump"):
            why += (f"; if the path is regular there, a smaller sampling interval than "
                    f"dt = {t[1] - t[0]:.4g} s resolves it")
        raise TrajectoryError(f"tip path passes through a singular configuration at t = "
                              f"{t[k]:.4f} s (tip {_fmt(path(t[k])[0])} m): {why}")
    return Plan(mech, t, E, Ed, Edd, U, Y, Yd, tip, evaluator=ev)


def _first_singular(t, E, Ed, det, cond, cond_max):
    """First sample index and reason of a singularity along a solved path, or None."""
    for k in range(len(t)):
        if not cond[k] <= cond_max:
            return k, f"condition number of the tip Jacobian {cond[k]:.3g} > {cond_max:.3g}"
        if k == 0:
            continue
        if np.sign(det[k]) != np.sign(det[k - 1]) and det[k - 1] != 0:
            return k, (f"the tip Jacobian determinant changes sign between t = {t[k - 1]:.4f} s "
                       f"and {t[k]:.4f} s")
        de = E[k] - E[k - 1]
        trap = 0.5 * (t[k] - t[k - 1]) * (Ed[k] + Ed[k - 1])
        mis = float(np.max(np.abs(de - trap)))
        if mis > JUMP_TOL * float(np.max(np.abs(de))) + 1e-9:
            return k, (f"the actuator coordinates jump by {float(np.max(np.abs(de))):.3g} between "
                       f"t = {t[k - 1]:.4f} s and {t[k]:.4f} s, inconsistent with their "
                       f"velocities (another solution branch)")
    return None


def _reachable(mech, ev, p, guesses):
    """Whether Newton reaches p from any of the guesses (telling unreachable from singular)."""
    for g in guesses:
        try:
            _solve_ik(mech, ev.dyn.kin, ev.idx, p, g)
            return True
        except _IKFailure:
            continue
    return False


def _approaches_boundary(cond, k_sing, k_bad):
    """True if the conditioning only worsens from the singular sample up to the unreachable one."""
    c = cond[max(k_sing - 1, 0):k_bad]
    return c.size < 2 or bool(np.all(np.diff(c) >= 0))


def plan_actuators(mech, e_fun, duration, dt, tip="tip"):
    """Rigid-link INVDYN of prescribed actuator motions e^m(t).

    Parameters
    ----------
    e_fun : callable t -> (e, e_dot, e_dd)
        Actuator coordinates (m, rad) and derivatives, each (n_m,).
    duration, dt : float
        Motion time and sampling interval (s).

    Returns
    -------
    Plan
    """
    t = _sample_times(duration, dt)
    ev = _ActuatorEvaluator(mech, e_fun, tip)
    n_m, N = mech.n_m, len(t)
    n_y = 0 if ev.idx is None else len(ev.idx)
    E, Ed, Edd, U = (np.zeros((N, n_m)) for _ in range(4))
    Y, Yd = np.zeros((N, n_y)), np.zeros((N, n_y))
    for k, tk in enumerate(t):
        try:
            E[k], Ed[k], Edd[k], U[k], Y[k], (_, _, Yd[k]) = ev.at(tk)
        except ConvergenceError as exc:
            raise TrajectoryError(f"actuator motion is not feasible at t = {tk:.4f} s: {exc}") from None
    return Plan(mech, t, E, Ed, Edd, U, Y, Yd, tip, evaluator=ev)


TASK_KEYS = ("tip", "A", "B", "duration", "t_acc")
#: Fewest sampling intervals in the acceleration phase of a task: coarser samples step
#: over the velocity profile, and the branch check of :func:`plan_path` (actuator
#: increments against their trapezoidal velocity integral) cannot tell a jump from it.
#: (The planner node samples at its output rate, e.g. 100 Hz against t_acc = 30 ms.)
MIN_SAMPLES_PER_ACC = 1


def plan_task(mech, task=None, dt=0.002):
    """Plan a model's task: straight tip line A -> B, trapezoidal profile (paper Fig. 5).

    Parameters
    ----------
    mech : Mechanism
    task : dict, optional
        Keys ``tip`` (output name), ``A``, ``B`` (m), ``duration``, ``t_acc`` (s);
        optional ``e_guess`` (Newton start at A). Default ``mech.task``.
    dt : float
        Sampling interval (s).

    Returns
    -------
    Plan
    """
    if task is None:
        task = getattr(mech, "task", None)
        if not task:
            raise TrajectoryError(f"model {mech.name!r} defines no task; pass task= with keys "
                                  f"{', '.join(TASK_KEYS)}")
    missing = [k for k in TASK_KEYS if k not in task]
    if missing:
        raise TrajectoryError(f"task of {mech.name!r} lacks {', '.join(missing)}; "
                              f"needed keys: {', '.join(TASK_KEYS)}")
    profile = TrapezoidalProfile(task["duration"], task["t_acc"])
    dt = float(dt)
    dt_max = profile.t_acc / MIN_SAMPLES_PER_ACC
    if not (np.isfinite(dt) and 0 < dt <= dt_max * (1 + 1e-12)):
        raise TrajectoryError(
            f"sampling interval dt: expected a value in (0, {dt_max:.6g}] s (at most the "
            f"acceleration time t_acc = {profile.t_acc:g} s, so that the inverse kinematics "
            f"can follow the path sample by sample), got {dt:g} s")
    path = StraightLine(task["A"], task["B"], profile)
    return plan_path(mech, path, profile.duration, dt, tip=task["tip"],
                     e_guess=task.get("e_guess"))


def _check_tip_square(mech, tip):
    idx = _tip_index(mech, tip)
    if idx is None:
        raise ModelError(f"model {mech.name!r} declares no output point; a tip path needs "
                         f"one (add_output)")
    if len(idx) != mech.n_m:
        raise TrajectoryError(f"prescribing the tip path of {tip!r} needs as many actuators as "
                              f"tip coordinates: the model has n_m = {mech.n_m} actuators "
                              f"({', '.join(mech.input_names)}) and {len(idx)} tip coordinates")
    return idx


def _check_point(mech, p, what):
    p = np.asarray(p, float).reshape(-1)
    if p.shape != (mech.dim,):
        raise TrajectoryError(f"{what} has {p.size} coordinates, expected {mech.dim} "
                              f"(the model is {mech.dim}-D)")
    if not np.all(np.isfinite(p)):
        raise TrajectoryError(f"{what} is not finite: {p}")
    return p


def _fmt(p):
    return fmt_array(p, precision=4, separator=", ")
