"""Fixed-step integrators for lock-step simulation of eq. 13.

:class:`TRBDF2` (default) is the one-step, L-stable, second-order TR-BDF2
method (Bank et al. 1985; Hosea and Shampine 1996): a trapezoidal stage to
t + gamma h and a BDF2 stage to t + h, gamma = 2 - sqrt(2), both with the
same iteration matrix I - d h J (d = gamma / 2). L-stability matters here:
one-element links have stiff high modes, and stiffness-proportional damping
turns them into large negative real eigenvalues that an explicit method must
resolve with tiny steps. The Jacobian J of the state equation is formed by
forward differences (on large models of the banded path: from the element blocks at
one evaluation, factored banded) and frozen; it is refreshed only when Newton converges
slowly, so a step costs a handful of right-hand-side evaluations: none for f0 at
the start of a step that continues the last one (first same as last: the
derivative at y1 from the BDF2 stage's own equation, (y1 - b2) / (d h), carried
over to a new held input by d q_dd / d u on the compiled plant), and the BDF2
stage starts from one linearly implicit step about the converged first stage,
yg + (I - d h J)^-1 (b2 - b1). The rules depend only on the computed numbers, so
the same inputs give the same bits.

:class:`RK4` is the classical explicit method with substeps sized from the
spectral radius of the linearized system (for non-stiff models and checks).
"""
from collections import namedtuple

import numpy as np
from scipy.linalg import eigvals, inv

from .errors import ConvergenceError

GAMMA = 2.0 - np.sqrt(2.0)
D = GAMMA / 2.0
C1 = 1.0 / (GAMMA * (2.0 - GAMMA))
C0 = (1.0 - GAMMA) ** 2 / (GAMMA * (2.0 - GAMMA))


def jacobian_fd(fun, t, y, f0, scale=1.0):
    """Forward-difference Jacobian of fun(t, y) at y (f0 = fun(t, y))."""
    n = y.size
    J = np.empty((n, n))
    for j in range(n):
        dj = 1e-7 * max(abs(y[j]), scale)
        yj = y.copy()
        yj[j] += dj
        J[:, j] = (fun(t, yj) - f0) / dj
    return J


class TRBDF2:
    """TR-BDF2 with a frozen finite-difference Jacobian and simplified Newton.

    Where the compiled plant applies (compiled backend, inputs held or drive profiles:
    :attr:`flexarm_model.dynamics.Dynamics.compiled_plant_ok`), both stages of a step run
    in one compiled call (:func:`flexarm_model.kernels.plant_trbdf2`) and this class only
    keeps the Jacobian and its factor. On a model of the banded path (``dyn.banded``) the
    call is :func:`flexarm_model.kernels.banded_trbdf2` and the iteration matrix the banded
    LU of the plant's (:class:`flexarm_model.sparse.BandedCompiledPlant`: one evaluation
    per refresh, no dense 2 n_q x 2 n_q matrix; :attr:`newton_structure` says which).
    For what compiled code cannot call, an arbitrary Python right-hand side ``fun(t, y)``
    (an input ``u(t, y)`` computed in Python, such as a controller in the loop, callable
    prescribed motions, the reference backend) and the redo of a step whose compiled plant
    failed (which raises the diagnosed error), the stages are the same kernel's source run
    as Python (:func:`_python_stages`: :func:`flexarm_model.kernels.plant_trbdf2` with
    ``fun`` as its right-hand side): one TR-BDF2, one set of predictors, iterations and
    stopping rules; test_integrators checks that both paths give the same steps.

    Parameters
    ----------
    rtol, atol : float
        Newton convergence: estimated remaining error below atol + rtol |y| (inf-norm);
        the defaults sit two orders below the local truncation error of a 2 ms step on
        the paper's arm.
    max_iter : int
        Newton iterations per stage before the Jacobian is refreshed.
    """

    name = "trbdf2"

    def __init__(self, rtol=1e-6, atol=1e-8, max_iter=8, refresh_iter=3):
        self.rtol, self.atol, self.max_iter = rtol, atol, max_iter
        self.refresh_iter = refresh_iter  # a stage that needed more iterations: new J next step
        self._stale = False
        self._f_prev = self._h_prev = self._f_last = None
        self._eta = 1.0
        self.J = None
        self._Minv = None
        #: the iteration matrix is a banded plant's (kept there), not J and _Minv
        self._J_banded = False
        #: how the last iteration matrix was formed and factored: None (not yet), 'dense'
        #: (forward-difference J, explicit inverse) or 'banded' (the banded plant's LU,
        #: :class:`flexarm_model.sparse.BandedCompiledPlant`)
        self.newton_structure = None
        self._h = None
        self.n_jacobians = 0
        self.n_rhs = 0
        #: State rows the right-hand side depends on (None: all); the owner sets it
        #: (:class:`flexarm_model.dynamics.Dynamics`: the rows that are not prescribed).
        self.free_rows = None
        #: fix_f(t, f): the prescribed rows of the Python right-hand side at t, written into f
        #: (None: no prescribed rows).
        self.fix_f = None
        # first same as last: (t_end, y_end, f_end, u_end, input map or None) of the last
        # step (the map from the compiled plant, None after a Python step)
        self._fsal = None
        # the result of the next compiled step's first attempt, already run (resume_with)
        self._first = None

    def step(self, fun, t, y, h, plant=None, u=None):
        """One step of size h from (t, y); fun(t, y) is the state derivative (u held).

        ``plant`` (optional, :class:`flexarm_model.dynamics.CompiledPlant`) runs the
        Newton stages in compiled code with the same iteration; where it cannot (a large
        jump in q, a KIN failure) the step is redone here, which reports the error.

        ``u`` is the input inside ``fun``: an array held over the step, a callable
        ``u(t, y)``, or None (none). The derivative at the end of a step (from the BDF2
        stage's own equation) serves as the next step's f0 when that step starts at the
        same time and state with the same input value (first same as last; with the
        compiled plant also for a new held input, carried over by d q_dd / d u), so a step
        usually costs the Newton iterations only.
        """
        if plant is not None:
            try:
                return self._step_plant(fun, t, y, h, plant)
            except _Fallback:
                self._fsal = None
        u_now = _input_value(u, t, y)
        f0 = self._fsal_f0(t, y, h, u_now)
        self._fsal = None
        exact = f0 is None or self.J is None or self._stale
        if exact:
            f0 = self._f(fun, t, y)
        if self.J is None or self._stale:      # (also after a banded plant's step: J None)
            self._refresh(fun, t, y, f0, h)
            self._stale = False
        elif h != self._h:
            self._factor(h)
        f_prev = self._f_prev if (self._f_prev is not None and self._h_prev == h) else None
        eta = np.array([self._eta])
        f1 = np.empty(y.size)
        for attempt in range(2):
            # the compiled step's source (both stages, its predictors and stopping rule)
            st, y1, _, n_rhs, its1, its2, _ = _python_stages()(
                t, y, f0, True, h, (GAMMA, D, C1, C0), self._Minv, eta,
                y if f_prev is None else f_prev, f_prev is not None,
                (self.atol, self.rtol, self.max_iter), None, fun, _NO_PRESCRIBED, f1, None,
                False, y, None, None)
            self.n_rhs += n_rhs
            self._eta = float(eta[0])
            self._mark_stale(st, its1, its2)
            if st == 0:
                self._f_prev, self._h_prev = f0, h
                if self.fix_f is not None:
                    self.fix_f(t + h, f1)
                u_end = _input_value(u, t + h, y1)
                self._fsal = (t + h, y1.copy(), f1, None if u_end is None else u_end.copy(),
                              None)
                return y1
            if attempt:
                break
            if not exact:
                f0 = self._f(fun, t, y)   # the Jacobian's base point must be f(t, y)
                exact = True
            self._refresh(fun, t, y, f0, h)
        raise _not_converged(t, h)

    def _mark_stale(self, st, its1, its2):
        """A stage that converged slowly (more than refresh_iter iterations) asks for a new
        J next step; ``st``, ``its1``, ``its2``: a TR-BDF2 step's status and iterations."""
        if (st == 0 or its2 > 0) and its1 > self.refresh_iter:
            self._stale = True
        if st == 0 and its2 > self.refresh_iter:
            self._stale = True

    def resume_with(self, out):
        """The next step's first compiled attempt has already been run, with the arguments
        this object would pass, by a compiled loop of many steps
        (:func:`flexarm_model.kernels.pd_loop.pd_loop_block`), and failed: ``out`` is what
        :meth:`CompiledPlant.trbdf2 <flexarm_model.dynamics.CompiledPlant.trbdf2>` returned
        (the plant's KIN workspace already holds what it left). The next :meth:`step` goes
        on from it (a new iteration matrix and the second attempt, or the Python step) as
        if it had made that call itself."""
        self._first = out

    def state_for_loop(self, h):
        """What a compiled loop of steps of size h continues from, or None when its next
        step must run here (no dense iteration matrix for h, or a stale one): (Minv, eta,
        f_prev or None, the last step's end ``(t_end, y1, f1, u, input map)`` or None)."""
        if self.J is None or self._stale or self._J_banded or h != self._h:
            return None
        f_prev = self._f_prev if (self._f_prev is not None and self._h_prev == h) else None
        fs = self._fsal if (self._fsal is not None and self._fsal[4] is not None) else None
        return self._Minv, self._eta, f_prev, fs

    def continue_from_loop(self, eta, n_rhs, stale=None, f_prev=None, h=None, end=None):
        """Take back the state after a compiled loop's steps (see :meth:`state_for_loop`):
        the contraction estimate, the right-hand sides it evaluated, and when it completed
        steps, the last one's stale verdict, f0, size and end (t_end, y1, f1, u, map)."""
        self._eta = float(eta)
        self.n_rhs += int(n_rhs)
        if end is not None:
            self._stale = bool(stale)
            self._f_prev, self._h_prev = f_prev, h
            self._fsal = end

    def _fsal_f0(self, t, y, h, u_now):
        """The remembered end derivative as f0 of a Python step from (t, y), or None where it
        does not apply (another time, state or input value, or the end of a compiled step,
        whose f1 is the compiled plant's)."""
        fs = self._fsal
        if fs is None:
            return None
        t_end, y_end, f_end, u_end, mb = fs
        if mb is not None or not abs(t - t_end) <= 1e-9 * h:
            return None
        rows = self.free_rows
        if not (_same(y, y_end) if rows is None else _same(y[rows], y_end[rows])):
            return None
        if u_now is None or u_end is None:
            return f_end if (u_now is None and u_end is None) else None
        return f_end if _same(u_now, u_end) else None

    def _step_plant(self, fun, t, y, h, plant):
        """The step with both stages in one compiled call (same iteration as :meth:`step`;
        the kernel itself decides whether f0 carries over from the last step)."""
        pfun = _plant_fun(plant)   # the Jacobian of the plant's own f (zero at prescribed rows)
        banded = getattr(plant, "banded", False)
        first, self._first = self._first, None
        fs = self._fsal
        self._fsal = None
        f0 = None
        carry = None
        have_matrix = self._J_banded if banded else self.J is not None
        if not have_matrix or self._stale:
            st, f0 = plant.f(t, y)
            self.n_rhs += 1
            if st:
                raise _Fallback()
            self._refresh_plant(plant, pfun, t, y, f0, h)
            self._stale = False
        else:
            if h != self._h:
                self._factor_plant(plant, h)
            if fs is not None and fs[4] is not None and abs(t - fs[0]) <= 1e-9 * h:
                carry = fs            # the end of a compiled step (a Python one has no map)
        f_prev = self._f_prev if (self._f_prev is not None and self._h_prev == h) else None
        eta = np.array([self._eta])
        for attempt in range(2):
            if first is not None and not attempt:
                out = first           # run already (resume_with), with these arguments
            else:
                out = plant.trbdf2(t, y, f0, h, (GAMMA, D, C1, C0), self._Minv, eta, f_prev,
                                   self.atol, self.rtol, self.max_iter, carry)
            st, y1, f0, n_rhs, its1, its2, carried = out
            self.n_rhs += n_rhs
            self._eta = float(eta[0])
            self._mark_stale(st, its1, its2)
            if st == 0:
                self._f_prev, self._h_prev = f0, h
                self._fsal = (t + h, y1.copy(), plant.f1.copy(), plant.u.copy(),
                              plant.mb.copy())
                return y1
            if st != plant.SLOW:
                raise _Fallback()
            if attempt:
                break
            carry = None
            if carried or banded:
                # the Jacobian's base point must be f(t, y) itself (banded: its element
                # blocks are those of the last evaluation)
                st, f0 = plant.f(t, y)
                self.n_rhs += 1
                if st:
                    raise _Fallback()
            self._refresh_plant(plant, pfun, t, y, f0, h)
        raise _not_converged(t, h)

    def _refresh_plant(self, plant, pfun, t, y, f0, h):
        """A new iteration matrix at (t, y), just evaluated by plant.f: the forward-difference
        J, or on the banded plant the element blocks of that evaluation (no dense matrix)."""
        if getattr(plant, "banded", False):
            plant.keep_jacobian()
            self.J = None
            self._Minv = None
            self.n_jacobians += 1
            self._J_banded = True
            self.newton_structure = "banded"
            self._factor_plant(plant, h)
        else:
            self._J_banded = False
            self._refresh(pfun, t, y, f0, h)

    def _factor_plant(self, plant, h):
        if self._J_banded:
            if not plant.factor(h):
                raise ConvergenceError(f"TR-BDF2: the banded Newton matrix is singular with "
                                       f"h = {h:.3g} s")
            self._h = h
        else:
            self._factor(h)

    def _f(self, fun, t, y):
        self.n_rhs += 1
        return fun(t, y)

    def _refresh(self, fun, t, y, f0, h):
        self._J_banded = False
        self.newton_structure = "dense"
        self.J = jacobian_fd(lambda tt, yy: self._f(fun, tt, yy), t, y, f0)
        self.n_jacobians += 1
        self._factor(h)

    def _factor(self, h):
        n = self.J.shape[0]
        # explicit inverse of the small (2 n_q) iteration matrix: one matrix-vector
        # product per Newton iteration instead of a triangular solve through scipy's
        # wrappers (their overhead dominates at this size)
        self._Minv = inv(np.eye(n) - D * h * self.J, check_finite=False)
        self._h = h


def _not_converged(t, h):
    return ConvergenceError(f"TR-BDF2 Newton iteration did not converge at t = {t:.6g} s "
                            f"with h = {h:.3g} s even with a fresh Jacobian; reduce dt or "
                            f"use more substeps")


def _same(a, b):
    """a and b (arrays) have the same shape and entries."""
    return a.shape == b.shape and bool((a == b).all())


def _input_value(u, t, y):
    """The input value of :meth:`TRBDF2.step`'s ``u`` at (t, y): the held array, u(t, y), or None."""
    if u is None:
        return None
    if callable(u):
        return np.array(u(t, y), dtype=float)
    return u


def _plant_fun(plant):
    """fun(t, y) of the compiled plant; a plant failure falls back to the Python step."""
    def fun(t, y):
        st, f = plant.f(t, y)
        if st:
            raise _Fallback()
        return f
    return fun


#: the Python stages' "plant": no prescribed entries in f (TRBDF2.fix_f writes them)
_NO_PRESCRIBED = (np.zeros(0, dtype=np.int64),)


def _python_rhs(t, y, u, fun, plant):
    """The Python stages' right-hand side (the hook ``plant_rhs``): fun(t, y), status 0 (a
    failure raises, with its diagnosis)."""
    return 0, fun(t, y)


def _python_rhs_map(t, y, u, fun, plant, mb, kept_df):
    """The hook ``plant_rhs_map``: fun(t, y), no input map (``fun`` solves KIN in full)."""
    return 0, fun(t, y)


def _python_apply(Minv, v, plant):
    """The hook ``_apply``: Minv @ v."""
    return Minv @ v


#: the hook ``Plant``: the Python stages' plant data, (idx_p,)
_PythonPlant = namedtuple("_PythonPlant", "idx_p")


_stages = []


def _python_stages():
    """:func:`flexarm_model.kernels.plant_trbdf2`'s source as Python
    (:func:`flexarm_model.kernels.codes.python_twin`), its right-hand side the ``ws``
    argument, a Python function fun(t, y); made at the first use."""
    if not _stages:
        from .kernels import codes, plant_newton, plant_trbdf2
        newton = codes.python_twin(plant_newton, "python_newton", plant_rhs_map=_python_rhs_map,
                                   _apply=_python_apply)
        _stages.append(codes.python_twin(
            plant_trbdf2, "python_trbdf2", Plant=_PythonPlant, plant_rhs=_python_rhs,
            plant_newton=newton, _apply=_python_apply))
    return _stages[0]


class _Fallback(Exception):
    pass


class RK4:
    """Classical fourth-order Runge-Kutta (explicit); stable while |R(h lambda)| <= 1."""

    name = "rk4"

    def __init__(self):
        self.n_rhs = 0

    def step(self, fun, t, y, h, u=None):
        """One step of size h from (t, y) (``u``, the input inside fun, is not needed)."""
        k1 = fun(t, y)
        k2 = fun(t + h / 2, y + h / 2 * k1)
        k3 = fun(t + h / 2, y + h / 2 * k2)
        k4 = fun(t + h, y + h * k3)
        self.n_rhs += 4
        return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_stable_step(J, safety=0.9):
    """Largest h with |R(h lambda)| <= 1 for every decaying or oscillating eigenvalue of J.

    R is the RK4 stability polynomial. Eigenvalues with a positive real part (a
    physically growing motion, e.g. an arm falling under a held force) grow for any
    step and do not limit it; they are left out.
    """
    lam = eigvals(J)
    lam = lam[(np.abs(lam) > 1e-12) & (lam.real <= 1e-9 * np.abs(lam))]
    if lam.size == 0:
        return np.inf

    def stable(h):
        z = h * lam
        R = 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
        return np.all(np.abs(R) <= 1 + 1e-12)

    hi = 2.8 / np.abs(lam).max()
    lo = 0.0
    if stable(hi):
        return safety * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return safety * lo


STEPPERS = {"trbdf2": TRBDF2, "rk4": RK4}
