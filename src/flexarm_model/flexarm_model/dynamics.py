"""DYN: reduced equations of motion (paper eq. 9-13) and their time integration.

With mass coordinates w = W(x) (constant mass matrix M_w, gravity load
f_w) and x = F(q) from KIN, the chain rule gives DW = W_x DF and
w_dd = DW q_dd + b_w with b_w = W_x (D^2F q_dot) q_dot + ((D^2W) x_dot) x_dot.
Then (eq. 13)

    Mbar q_dd = DW^T (f_w - M_w b_w) - [0; K eps + C eps_dot] + B u,

Mbar = DW^T M_w DW (eq. 10), B = [I; 0] (eq. 12). The state layout is
``state = [q, q_dot]`` everywhere (STYLE.md), with q = (e^m, eps^m).
"""
import numpy as np

from . import kernels
from .errors import ModelError, massless_message
from .kinematics import Kinematics
from .integrators import STEPPERS


class Hold:
    """A locked actuator: the prescribed motion ``e(t) = e0`` (rates and accelerations zero).

    Use as a value of ``Dynamics(prescribed=...)``; unlike an arbitrary callable it
    lets the compiled paths (the TR-BDF2 stages, :func:`simulate` with Radau) handle
    the actuator, since nothing about it depends on time.
    """

    __slots__ = ("e0",)

    def __init__(self, e0):
        self.e0 = float(e0)

    def __call__(self, t):
        return self.e0, 0.0, 0.0

    def __repr__(self):
        return f"Hold({self.e0!r})"


class EomTerms:
    """Terms of eq. 13 at one (t, q, q_dot): ``Mbar q_dd = h + B u``.

    Attributes
    ----------
    Mbar : ndarray (n_q, n_q)
    h : ndarray (n_q,)
        Generalized forces other than the inputs: gravity, inertia (convective),
        elastic and damping forces.
    kin : KinematicResult
    DW : ndarray (n_w, n_q)
    """

    __slots__ = ("Mbar", "h", "kin", "DW", "b_w")


class Dynamics:
    """Workspace for DYN on one mechanism, with optional prescribed actuator motions.

    Parameters
    ----------
    mech : Mechanism
    prescribed : dict, optional
        Actuator name -> callable ``f(t) -> (e, e_dot, e_dd)``: kinematic input
        (mixed mode, docs/formulation.md, DYN), e.g. a :class:`Hold` or a
        :class:`flexarm_model.profiles.Profile`. The other actuators are force driven by u.
    forces : dict, optional
        Actuator name -> callable ``f(t) -> (u, u_dot, u_dd)`` (a
        :class:`~flexarm_model.profiles.Profile`): a force (N or N m) added to u of that
        force-driven actuator in :meth:`rhs` and :meth:`step`.
    kin_tol : float
        Newton tolerance of KIN (m or rad).
    backend : {'compiled', 'python'}
        Element evaluation: numba kernels (fast) or the reference jets.
    structure : {'auto', 'dense', 'banded'}
        How the compiled backend solves eq. 13 in :meth:`rhs` and the compiled Radau its
        Newton systems: dense reduced matrices (DF, Mbar), or the banded augmented system in
        nodal coordinates (:mod:`flexarm_model.kernels.banded_eom`, cost linear in the number of
        elements of a chain); 'auto' takes the banded one for large models with narrow bands
        (:func:`flexarm_model.sparse.use_sparse`). Both give the same accelerations to
        round-off.
    """

    def __init__(self, mech, prescribed=None, kin_tol=1e-11, backend="compiled", forces=None,
                 structure="auto"):
        self.mech = mech
        self.kin = Kinematics(mech, tol=kin_tol, backend=backend)
        self.compiled_mass = mech.compiled(mass=True) if self.kin.backend == "compiled" else None
        self.n_q, self.n_m = mech.n_q, mech.n_m
        self.prescribed = {}
        for name, f in (prescribed or {}).items():
            if name not in mech.input_names:
                raise ModelError(f"prescribed input {name!r} is not an actuator; "
                                 f"actuators: {', '.join(mech.input_names)}")
            self.prescribed[mech.input_names.index(name)] = f
        self.forces = {}
        for name, f in (forces or {}).items():
            if name not in mech.input_names:
                raise ModelError(f"force profile {name!r} is not an actuator; "
                                 f"actuators: {', '.join(mech.input_names)}")
            i = mech.input_names.index(name)
            if i in self.prescribed:
                raise ModelError(f"actuator {name!r} has both a prescribed motion and a force "
                                 f"profile; give one")
            self.forces[i] = f
        self.idx_p = np.array(sorted(self.prescribed), dtype=int)
        self.idx_d = np.array([i for i in range(self.n_q) if i not in self.prescribed], dtype=int)
        self._ix_dd = np.ix_(self.idx_d, self.idx_d)
        self._ix_dp = np.ix_(self.idx_d, self.idx_p)
        self._prescribed_items = [(k, i, self.prescribed[i]) for k, i in enumerate(self.idx_p)]
        self._steppers = {}
        self._plant = None
        #: run the TR-BDF2 Newton stages in compiled code (same iteration; False: Python loop)
        self.use_compiled_stages = True
        self._u_zero = np.zeros(self.n_m)
        if structure not in ("auto", "dense", "banded"):
            raise ValueError(f"structure must be 'auto', 'dense' or 'banded', got {structure!r}")
        #: the banded path (:class:`flexarm_model.sparse.SparsePath`) or None (dense)
        self.banded = None
        if self.compiled_mass is not None and structure != "dense" and self.n_q > 0:
            from .sparse import AUTO_MIN_NQ, SparsePath, use_sparse
            if structure == "banded" or self.n_q >= AUTO_MIN_NQ:
                path = SparsePath(self)
                if structure == "banded" or use_sparse(path.structure, self.n_q):
                    self.banded = path

    # ------------------------------------------------------------------ eq. 13
    def mass_model(self, plain=False):
        """The mechanism as the compiled eq. 13 takes it (:class:`~flexarm_model.kernels.MassModel`;
        built again only when one of its parts was replaced); ``plain``: its plain-tuple twin
        (:func:`flexarm_model.kernels.plain`), what the kernels are passed."""
        m = self.mech
        key = (self.compiled_mass, m.M_w, m.f_w, m.f_x, m.K_eps, m.C_eps)
        cached = getattr(self, "_mass_model", None)
        if cached is None or any(a is not b for a, b in zip(cached[0], key)):
            mm = kernels.MassModel(m.n_m, m.dim, self.compiled_mass.table, m.M_w, m.f_w, m.f_x,
                                   m.K_eps, m.C_eps)
            self._mass_model = cached = (key, mm, kernels.plain(mm))
        return cached[2] if plain else cached[1]

    def terms(self, q, q_dot):
        """Mbar and h of eq. 13 at (q, q_dot)."""
        m = self.mech
        kin = self.kin.solve(q, q_dot, second=True)
        if self.compiled_mass is not None:
            Mbar, h, DW, b_w = kernels.eom_terms(
                kin.x, kin.x_dot, kin.DF, kin.D2F_qdqd, q, q_dot, self.mass_model(plain=True))
        else:
            w, Dw, wjets = m.mass_coordinates(kin.x, second=True)
            s_w = m.mass_curvature(wjets, kin.x_dot)
            DW = Dw @ kin.DF
            b_w = Dw @ kin.D2F_qdqd + s_w
            Mbar = DW.T @ (m.M_w @ DW)
            h = DW.T @ (m.f_w - m.M_w @ b_w) + kin.DF.T @ m.f_x
            if m.n_eps:
                eps, eps_dot = q[m.n_m:], q_dot[m.n_m:]
                h[m.n_m:] -= m.K_eps @ eps + m.C_eps @ eps_dot
        t = EomTerms()
        t.Mbar, t.h, t.kin, t.DW, t.b_w = Mbar, h, kin, DW, b_w
        return t

    def apply_prescribed(self, t, q, q_dot):
        """Overwrite prescribed actuator entries of (q, q_dot); return their accelerations."""
        qdd_p = np.zeros(len(self.idx_p))
        for k, i, f in self._prescribed_items:
            q[i], q_dot[i], qdd_p[k] = f(t)
        return qdd_p

    def accelerations(self, t, q, q_dot, u=None, return_terms=False):
        """q_dd from eq. 13 with mixed inputs.

        Parameters
        ----------
        t : float
            Time (s), used by prescribed inputs.
        q, q_dot : ndarray (n_q,)
            Modified in place at prescribed entries.
        u : ndarray (n_m,), optional
            Actuator forces/torques (N or N m), dual to e^m; entries of prescribed
            actuators are ignored (they are reactions).
        """
        qdd_p = self.apply_prescribed(t, q, q_dot)
        T = self.terms(q, q_dot)
        f = T.h.copy()
        if u is not None:
            f[:self.n_m] += u
        qdd = np.empty(self.n_q)
        d, p = self.idx_d, self.idx_p
        if p.size:
            qdd[p] = qdd_p
            f_d = f[d] - T.Mbar[self._ix_dp] @ qdd_p
            qdd[d] = _spd_solve(T.Mbar[self._ix_dd], f_d, q, [self.mech.q_names[i] for i in d])
        else:
            qdd[:] = _spd_solve(T.Mbar, f, q, self.mech.q_names)
        if return_terms:
            return qdd, T
        return qdd

    def input_forces(self, T, q_dd, u=None):
        """Actuator forces that realize q_dd: B^T (Mbar q_dd - h) restricted to e^m (INVDYN)."""
        r = T.Mbar @ q_dd - T.h
        return r[:self.n_m]

    def input_at(self, t, u=None):
        """The actuator forces at time t: u (or zero) plus the force profiles, or u itself."""
        if not self.forces:
            return u
        uu = np.zeros(self.n_m) if u is None else np.array(u, float)
        for i, f in self.forces.items():
            uu[i] += f(t)[0]
        return uu

    def rhs(self, t, state, u=None):
        """State derivative d/dt [q, q_dot] (same signature as control.nlsys updfcn).

        u (N, N m) plus the force profiles at t drive the force-driven actuators.
        """
        n = self.n_q
        u = self.input_at(t, u)
        q, qd = state[:n].copy(), state[n:].copy()
        if self.compiled_mass is None:
            qdd = self.accelerations(t, q, qd, u)
        else:
            qdd = self._fast_accelerations(t, q, qd, u)
        return np.concatenate((qd, qdd))

    def _fast_accelerations(self, t, q, qd, u):
        """:meth:`accelerations` in one compiled call (KIN + eq. 13 + solve)."""
        m, kin = self.mech, self.kin
        qdd_p = self.apply_prescribed(t, q, qd)
        uu = self._u_zero if u is None else np.asarray(u, float)
        if self.banded is not None:
            return self.banded.accelerations(q, qd, uu, qdd_p)
        x = kin.predict(q)
        have = kin.lu_valid
        kin.lu_valid = False
        status, it, res, worst, e, DF, qdd = kernels.rhs_accelerations(
            x, q, qd, uu, qdd_p, self.idx_d, self.idx_p, kin.kin_model(plain=True), kin.lu_factors,
            have, self.mass_model(plain=True))
        if status == 3:
            T = self.terms(q, qd)
            d = self.idx_d
            raise ModelError(massless_message(T.Mbar[self._ix_dd], q,
                                               [m.q_names[i] for i in d]))
        if status != kernels.KIN_OK:
            kin.raise_failure(status, it, res, worst, q, x)
        kin.commit(x, q, DF, e)
        return qdd

    def energy(self, q, q_dot):
        """Kinetic, gravitational-plus-elastic potential energy (J) at (q, q_dot)."""
        m = self.mech
        kin = self.kin.solve(q, q_dot, second=False)
        w, Dw, _ = m.mass_coordinates(kin.x)
        wd = Dw @ kin.x_dot
        T = 0.5 * wd @ m.M_w @ wd
        V = -m.f_w @ w - m.f_x @ kin.x
        if m.n_eps:
            eps = q[m.n_m:]
            V += 0.5 * eps @ m.K_eps @ eps
        return T, V

    # ------------------------------------------------------------------ fixed step
    def highest_frequency(self, q=None):
        """Highest natural angular frequency (rad/s) of the flexible DOFs about q (actuators locked)."""
        m = self.mech
        q = np.zeros(m.n_q) if q is None else np.asarray(q, float)
        T = self.terms(q.copy(), np.zeros(m.n_q))
        if m.n_eps == 0:
            return 0.0
        from scipy.linalg import eigh
        ee = slice(m.n_m, None)
        lam = eigh(m.K_eps, T.Mbar[ee, ee], eigvals_only=True)
        return float(np.sqrt(max(lam.max(), 0.0)))

    def step(self, state, u, dt, t=0.0, substeps=1, method="trbdf2"):
        """Advance ``state = [q, q_dot]`` by dt (s) with u held (zero-order hold).

        Parameters
        ----------
        state : ndarray (2 n_q,)
        u : ndarray (n_m,), None or callable ``u(t, state) -> (n_m,)``
            Actuator forces (N, N m), held over the step; a callable is a control
            law evaluated inside the integrator (at every stage and in the
            finite-difference Jacobian, so TR-BDF2's iteration matrix includes it;
            the servo drives of :mod:`flexarm_model.servo`). A callable runs the
            stages in Python (the compiled stages take a held u only).
        dt : float
            Step (s).
        t : float
            Time at the start (s), for prescribed inputs.
        substeps : int
            Equal substeps per dt.
        method : {'trbdf2', 'rk4'}
            L-stable implicit TR-BDF2 (default; see :mod:`flexarm_model.integrators`)
            or explicit RK4 (substeps must then satisfy its stability limit).

        Deterministic: the same sequence of calls gives the same bits.
        """
        state = np.asarray(state, float)
        if state.shape != (2 * self.n_q,):
            raise ValueError(f"state has shape {state.shape}, expected ({2 * self.n_q},)")
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        stepper = self._stepper(method)
        h = dt / substeps
        y = state.copy()
        if callable(u):
            fun = lambda tt, yy: self.rhs(tt, yy, u(tt, yy))  # noqa: E731
            for k in range(substeps):
                y = stepper.step(fun, t + k * h, y, h, u=u)
            self.fix_prescribed(t + dt, y)
            return y
        uu = None if u is None else np.asarray(u, float)
        if uu is not None and uu.shape != (self.n_m,):
            raise ValueError(f"u has shape {uu.shape}, expected ({self.n_m},) = number of actuators")
        fun = lambda tt, y: self.rhs(tt, y, uu)  # noqa: E731
        plant = self._compiled_plant(method)
        if plant is not None:
            plant.set_input(uu)
            for k in range(substeps):
                y = stepper.step(fun, t + k * h, y, h, plant=plant, u=uu)
                self.fix_prescribed(t + (k + 1) * h, y)
        else:
            for k in range(substeps):
                y = stepper.step(fun, t + k * h, y, h, u=uu)
        self.fix_prescribed(t + dt, y)
        return y

    @property
    def compiled_plant_ok(self):
        """True when the compiled plant applies: compiled backend, every prescribed input and
        force a :class:`Hold` or a :class:`~flexarm_model.profiles.Profile` (evaluated in the
        compiled code), not an arbitrary callable."""
        from .profiles import Profile
        return (self.compiled_mass is not None
                and all(isinstance(f, (Hold, Profile)) for f in self.prescribed.values())
                and all(isinstance(f, Profile) for f in self.forces.values()))

    def profile_table(self):
        """The compiled profile tables ``(kinds_m, par_m, kinds_f, par_f, idx_f, knots)``:
        one motion row per prescribed actuator (in idx_p order; a :class:`Hold` is the
        constant profile) and one force row per force profile (actuator idx_f[j])."""
        from .profiles import constant, profile_table
        motion = [constant(f.e0) if isinstance(f, Hold) else f
                  for f in (self.prescribed[i] for i in self.idx_p)]
        fidx = sorted(self.forces)
        forces = [self.forces[i] for i in fidx]
        kinds, par, knots = profile_table(motion + forces)
        k = len(motion)
        return kernels.ProfileTable(kinds[:k].copy(), par[:k].copy(), kinds[k:].copy(),
                                    par[k:].copy(), np.array(fidx, dtype=np.int64), knots)

    def _compiled_plant(self, method):
        """The compiled TR-BDF2 stages, where they apply (compiled backend, prescribed inputs
        and forces Hold or profiles): :class:`CompiledPlant`, or on the banded path
        :class:`flexarm_model.sparse.BandedCompiledPlant` (the banded Newton matrix). The
        plant, once made, holds the profile tables: the check runs once, not per step."""
        if method != "trbdf2" or not self.use_compiled_stages:
            return None
        if self._plant is None:
            if not self.compiled_plant_ok:
                return None
            if self.banded is not None:
                from .sparse import BandedCompiledPlant
                self._plant = BandedCompiledPlant(self)   # banded Newton matrix, no dense J
            else:
                self._plant = CompiledPlant(self)
        return self._plant

    def _stepper(self, method):
        st = self._steppers.get(method)
        if st is None:
            if method not in STEPPERS:
                raise ValueError(f"unknown step method {method!r}; valid: {', '.join(STEPPERS)}")
            st = self._steppers[method] = STEPPERS[method]()
            if self.idx_p.size and hasattr(st, "free_rows"):
                free = np.ones(2 * self.n_q, dtype=bool)
                free[self.idx_p] = free[self.n_q + self.idx_p] = False
                st.free_rows = np.flatnonzero(free)
                st.fix_f = self._prescribed_rates
        return st

    def _prescribed_rates(self, t, f):
        """Write the prescribed rates and accelerations at t into a state derivative f."""
        n = self.n_q
        for i in self.idx_p:
            _, ed, edd = self.prescribed[i](t)
            f[i], f[n + i] = ed, edd

    def fix_prescribed(self, t, y):
        if not self.idx_p.size:
            return
        n = self.n_q
        for i in self.idx_p:
            e, ed, _ = self.prescribed[i](t)
            y[i], y[n + i] = e, ed


#: the input map argument of :func:`flexarm_model.kernels.plant_rhs_map` that asks for none
_NO_MAP = np.empty((0, 0))


class CompiledPlant:
    """A Dynamics workspace exposed to the compiled integrators (prescribed inputs and forces
    :class:`Hold` or :class:`~flexarm_model.profiles.Profile`, evaluated in the compiled
    code from :meth:`Dynamics.profile_table`).

    :meth:`f` and :meth:`trbdf2` call :func:`flexarm_model.kernels.plant_rhs_map` and
    :func:`~flexarm_model.kernels.plant_trbdf2` with copies of the KIN workspace and write
    the new solution back, so the Python and compiled paths share one predictor.
    """

    SLOW = kernels.PLANT_SLOW

    def __init__(self, dyn):
        m, kin = dyn.mech, dyn.kin
        self.dyn, self.kin = dyn, kin
        self.u = np.zeros(m.n_m)
        #: written by :meth:`trbdf2`: the derivative at the end of the step (first same as
        #: last) and the input map d q_dd / d u of its last evaluation
        self.f1 = np.zeros(2 * m.n_q)
        self.mb = np.zeros((m.n_q, m.n_m))
        self._controls = (None, None, None)   # (key, coefficients, Newton control) as floats
        #: the plant's constant data (:class:`~flexarm_model.kernels.Plant`)
        self.plant = kernels.Plant(kin.max_jump, dyn.idx_d, dyn.idx_p, kin.kin_model(),
                                   dyn.mass_model(), dyn.profile_table())
        #: its plain twin, what the kernels are passed
        self.constants = kernels.plain(self.plant)

    def set_input(self, u):
        self.u = self.u * 0.0 if u is None else np.asarray(u, float)

    def workspace(self):
        """The plain twin of :meth:`Kinematics.predictor_state` (a ``KinWorkspace``)."""
        return tuple(self.kin.predictor_state())

    def commit(self, ws):
        self.kin.restore(ws)

    def f(self, t, y):
        """(status, [q_dot, q_dd]) at (t, y) with the held input (zero at prescribed entries)."""
        ws = self.workspace()
        # plant_rhs_map without a map, not plant_rhs: the kernel the TR-BDF2 stages call,
        # already compiled (no second library holding the whole plant, kernels/codes.py)
        st, f = kernels.plant_rhs_map(float(t), y, self.u, ws, self.constants, _NO_MAP, 0.0)
        self.commit(ws)
        return st, f

    def controls(self, consts, atol, rtol, max_iter):
        """(``TRBDF2Coefficients``, ``NewtonControl``) as the kernels take them (plain floats
        and int, made again only when they change)."""
        key = (consts, atol, rtol, max_iter)
        if key != self._controls[0]:
            self._controls = (key, tuple(map(float, consts)),
                              (float(atol), float(rtol), int(max_iter)))   # kernels.NewtonControl
        return self._controls[1], self._controls[2]

    def trbdf2(self, t, y, f0, h, consts, Minv, eta_io, f_prev, atol, rtol, max_iter,
               carry=None):
        """Both TR-BDF2 stages from time t (:func:`flexarm_model.kernels.plant_trbdf2`) in one call.

        ``consts = (gamma, d, c1, c0)``; ``f0`` None lets the kernel evaluate it; ``f_prev``
        None: no quadratic predictor term; ``carry`` the last step's end
        ``(t_end, y1, f1, u, mb)`` to carry f0 over from where the state is the same (the
        kernel checks). Returns (status, y1, f0, n_rhs, its1, its2, carried); on success
        :attr:`f1` and :attr:`mb` hold the end derivative and the input map.
        """
        ws = self.workspace()
        coef, newton = self.controls(consts, atol, rtol, max_iter)
        if carry is not None:
            _, y_end, f_end, u_end, mb_end = carry
            f0, have_f0 = f_end, False
        else:
            y_end, u_end, mb_end = y, self.u, self.mb
            have_f0 = f0 is not None
        use_prev = f_prev is not None
        out = kernels.plant_trbdf2(
            float(t), y, f0 if f0 is not None else y, have_f0, h, coef, Minv,
            eta_io, f_prev if use_prev else y, use_prev, newton,
            self.u, ws, self.constants, self.f1, self.mb, carry is not None, y_end, u_end,
            mb_end)
        self.commit(ws)
        return out


def _spd_solve(M, f, q, names=None):
    ok, y = kernels.spd_solve(np.ascontiguousarray(M), np.asarray(f, float))
    if not ok:
        raise ModelError(massless_message(M, q, names))
    return y
