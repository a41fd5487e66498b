"""ROS-free core of the simulator: the nonlinear flexible plant stepped at the control rate.

The plant is eq. 13 of the paper, ``Mbar q_dd = h(q, q_dot) + B u``, integrated
with a fixed-step method (:meth:`flexarm_model.Dynamics.step`: L-stable
TR-BDF2 by default, or RK4) over one control
period with u held (zero-order hold). The state is ``[q, q_dot]`` with
q = (e^m, eps^m). Time is an integer step count times the period in ns
(:mod:`flexarm_model.timebase`), passed in, never read from a clock: the same
calls give the same bits, whether the core runs in a ROS node or in the
in-process closed loop (:mod:`flexarm_bringup.closed_loop`).
"""
import math

import numpy as np
from scipy.linalg import eigh

from flexarm_model import Dynamics, Kinematics, static_equilibrium
from flexarm_model.errors import ConvergenceError
from flexarm_model.integrators import C0, C1, D, GAMMA, jacobian_fd, rk4_stable_step
from flexarm_model.kernels import pd_loop
from flexarm_model.kernels.pd_loop import elastic_effort
from flexarm_model.timebase import to_s
from flexarm_model.servo import ServoLaw

#: RK4 substeps are sized to RK4_SAFETY times the stability limit at the start.
RK4_SAFETY = 0.7
#: Fixed-step methods of :meth:`flexarm_model.Dynamics.step`.
INTEGRATORS = ("trbdf2", "rk4")
#: A step that fails (Newton not converged, a state that is not finite) is redone from
#: the same state with the substeps times each of these factors in turn.
SPLIT_FACTORS = (2, 4, 8, 16, 32, 64)


class SensorNoise:
    """Seeded Gaussian sensor noise: what the sensors report, never the plant's state.

    Every measurement draws 2 n_q + 3 standard normal numbers from one
    ``numpy.random.Generator`` (PCG64) seeded with ``seed``, in a fixed order
    (positions, velocities, tip), so the same seed gives the same run bit for bit,
    in a node or in the in-process loop.

    Parameters
    ----------
    std : array_like (3,)
        Standard deviations of the noise on every generalized coordinate q (m or
        rad), every velocity q_dot (m/s or rad/s) and every tip coordinate (m);
        zeros: no noise.
    seed : int
        Seed (>= 0).

    Raises
    ------
    ValueError
        Naming ``sensor_noise_std`` or ``noise_seed``.
    """

    def __init__(self, std, seed=0):
        sd = np.asarray(std, float).reshape(-1)
        if sd.shape != (3,):
            raise ValueError(f"sensor_noise_std: {sd.size} entries, expected 3 (std of the "
                             f"positions, the velocities and the tip)")
        if not (np.all(np.isfinite(sd)) and np.all(sd >= 0)):
            raise ValueError(f"sensor_noise_std: entries must be finite and >= 0, "
                             f"got {sd.tolist()}")
        if isinstance(seed, bool) or int(seed) != seed or seed < 0:
            raise ValueError(f"noise_seed: must be an integer >= 0, got {seed!r}")
        self.std, self.seed = sd, int(seed)
        self.rng = np.random.default_rng(self.seed)

    @property
    def on(self):
        return bool(np.any(self.std > 0))

    def apply(self, q, q_dot, p, n_p):
        """Add the noise in place to q, q_dot (n_q,) and the first n_p entries of p."""
        n = q.size
        z = self.rng.standard_normal(2 * n + 3)
        q += self.std[0] * z[:n]
        q_dot += self.std[1] * z[n:2 * n]
        if p is not None:
            p[:n_p] += self.std[2] * z[2 * n:2 * n + n_p]


class Measurement:
    """What the plant reports at one instant.

    Attributes
    ----------
    t_ns : int
        Simulation time (ns).
    q, q_dot : ndarray (n_q,)
        Generalized coordinates (e^m, eps^m) and velocities (m, rad; per s).
    effort : ndarray (n_q,)
        Actuator entries: the force/torque u (N, N m) held over the step that
        ended at ``t_ns`` (at the start: the static holding force). Flexible
        entries: the elastic stress resultant sigma = K_eps eps (N, N m),
        dual to eps.
    p_WT : ndarray (3,) or None
        Position of the monitored output (tip) in the world frame (m); planar
        models get z = 0.
    truth : tuple (q, q_dot, p_WT) or None
        With sensor noise: the plant's own values (q, q_dot, p_WT above carry the
        noise); None without noise (they are the plant's).
    """

    __slots__ = ("t_ns", "q", "q_dot", "effort", "p_WT", "truth")

    def __init__(self, t_ns, q, q_dot, effort, p_WT, truth=None):
        self.t_ns, self.q, self.q_dot, self.effort, self.p_WT = t_ns, q, q_dot, effort, p_WT
        self.truth = truth

    @property
    def true(self):
        """(q, q_dot, p_WT) of the plant, without the sensor noise."""
        return self.truth if self.truth is not None else (self.q, self.q_dot, self.p_WT)


def system_frequency_max(dyn, q):
    """Highest natural angular frequency (rad/s) of the free plant about q (u fixed).

    Generalized eigenvalues of (K, Mbar) with K = diag(0, K_eps): the
    actuators are force driven, so the relevant modes are the system modes of
    the full homogeneous eq. 17, not the constrained ones of eq. 18 (whose
    frequencies are lower, which makes an RK4 step sized from them unstable).
    """
    m = dyn.mech
    if m.n_eps == 0:
        return 0.0
    T = dyn.terms(np.array(q, float), np.zeros(m.n_q))
    K = np.zeros((m.n_q, m.n_q))
    K[m.n_m:, m.n_m:] = m.K_eps
    lam = eigh(K, T.Mbar, eigvals_only=True)
    return float(np.sqrt(max(lam.max(), 0.0)))


def stable_substeps(dyn, q, dt):
    """RK4 substeps per control period dt (s): h lambda inside RK4's stability region for
    every eigenvalue lambda of the state equation linearized at rest at q, damping included
    (stiffness-proportional damping gives large negative real eigenvalues that a rule on
    the undamped frequencies misses), with the margin RK4_SAFETY for the change along the motion."""
    n = dyn.n_q
    y = np.concatenate((np.asarray(q, float), np.zeros(n)))
    fun = lambda t, yy: dyn.rhs(t, yy)  # noqa: E731
    h = rk4_stable_step(jacobian_fd(fun, 0.0, y, fun(0.0, y)), safety=RK4_SAFETY)
    return max(1, int(math.ceil(dt / h)))


def initial_state(mech, e_start, disturbance=None, dyn=None):
    """The default initial state: at rest in static equilibrium at ``e_start + disturbance``.

    Parameters
    ----------
    mech : Mechanism
    e_start : array_like (n_m,)
        Planned actuator coordinates at the start of the task (m, rad).
    disturbance : array_like (n_m,), optional
        Initial actuator-coordinate disturbance de^m (the paper's de1 = 0,
        de2 = -0.01 m, de3 = -0.005 rad). The arm starts at rest with its
        flexible coordinates in equilibrium at the disturbed configuration.

    Returns
    -------
    state0 : ndarray (2 n_q,)
    u_hold : ndarray (n_m,)
        Actuator forces that hold that configuration (N, N m).
    """
    e = np.array(e_start, float)
    if e.shape != (mech.n_m,):
        raise ValueError(f"e_start has shape {e.shape}, expected ({mech.n_m},) = mech.n_m")
    if disturbance is not None:
        d = np.array(disturbance, float)
        if d.shape != (mech.n_m,):
            raise ValueError(f"disturbance has shape {d.shape}, expected ({mech.n_m},) = "
                             f"actuators {', '.join(mech.input_names)}")
        e = e + d
    st = static_equilibrium(mech, e_m=e, dyn=dyn)
    return st.state(), st.u.copy()


class SimCore:
    """The plant stepped at a fixed control period with a zero-order hold on u.

    Parameters
    ----------
    mech : Mechanism
    dt_ns : int
        Control period (ns).
    state0 : array_like (2 n_q,)
        Initial state [q, q_dot].
    u_init : array_like (n_m,)
        Actuator effort reported at the start (the holding force of state0).
    force_limit : array_like (n_m,), optional
        Actuator force limits |u_i| <= limit_i (N or N m); inf (or None) for none.
    substeps : int, optional
        Integrator substeps per period; default 1 for the L-stable TR-BDF2
        (``method='trbdf2'``), :func:`stable_substeps` at state0 for RK4.
    method : {'trbdf2', 'rk4'}
        Fixed-step integrator (:meth:`flexarm_model.Dynamics.step`).
    output : str
        Name of the monitored output point (``mech.outputs``); None for none.
    dyn : Dynamics, optional
        Workspace (one is made).
    sensor_noise : SensorNoise, optional
        Noise added to every measurement (q, q_dot, tip; not the effort). None or
        all zeros: none (the measurement is the plant's state, bit for bit).
    """

    def __init__(self, mech, dt_ns, state0, u_init, force_limit=None, substeps=None,
                 output="tip", dyn=None, method="trbdf2", sensor_noise=None):
        self.mech = mech
        self.n_q, self.n_m = mech.n_q, mech.n_m
        self.dt_ns = int(dt_ns)
        if self.dt_ns <= 0:
            raise ValueError(f"control period must be > 0 ns, got {dt_ns}")
        self.dt = to_s(self.dt_ns)
        self.dyn = dyn or Dynamics(mech)
        self.state = np.array(state0, float)
        if self.state.shape != (2 * self.n_q,):
            raise ValueError(f"state0 has shape {self.state.shape}, expected ({2 * self.n_q},)")
        self.u_applied = np.array(u_init, float)
        if self.u_applied.shape != (self.n_m,):
            raise ValueError(f"u_init has shape {self.u_applied.shape}, expected ({self.n_m},)")
        self.force_limit = self._limits(force_limit)
        self._limited = bool(np.any(np.isfinite(self.force_limit)))
        self.method = method
        if substeps:
            self.substeps = int(substeps)
        elif method == "rk4":
            self.substeps = stable_substeps(self.dyn, self.state[:self.n_q], self.dt)
        else:
            self.substeps = 1
        if output is not None and output not in mech.outputs:
            raise ValueError(f"model {mech.name!r} has no output {output!r}; outputs: "
                             f"{', '.join(mech.outputs) or 'none'}")
        self.output = output
        # separate KIN workspace for the output, so that measuring never changes the
        # integrator's Newton predictor
        self._kin_out = Kinematics(mech)
        self.names = tuple(mech.input_names) + tuple(mech.flexible_names)
        self.k = 0
        self.saturated_steps = 0
        #: Steps that had to be split into more substeps (:data:`SPLIT_FACTORS`).
        self.split_steps = 0
        #: The largest split factor used so far (1: none).
        self.max_split = 1
        self._servo = None           # ServoLaw of the servo drives (advance_servo)
        self.noise = sensor_noise if sensor_noise is not None and sensor_noise.on else None
        #: Nodal coordinates x = F(q) at the last measurement's q (None: sensor noise on,
        #: no output, or nothing measured yet).
        self.measured_x = None

    def _limits(self, force_limit):
        if force_limit is None:
            return np.full(self.n_m, np.inf)
        lim = np.array(force_limit, float).reshape(-1)
        if lim.shape != (self.n_m,):
            raise ValueError(f"force_limit has {lim.size} entries, expected {self.n_m} "
                             f"(actuators {', '.join(self.mech.input_names)})")
        if np.any(np.isnan(lim)) or np.any(lim <= 0):
            raise ValueError(f"force_limit entries must be > 0 (inf for none), got {lim.tolist()}")
        return lim

    def set_force_limit(self, force_limit):
        """Change the actuator force limits (validated as in the constructor)."""
        self.force_limit = self._limits(force_limit)
        self._limited = bool(np.any(np.isfinite(self.force_limit)))
        if self._servo is not None:
            self._servo = None           # made again with the new limits

    @property
    def t_ns(self):
        """Current simulation time (ns) = k dt_ns."""
        return self.k * self.dt_ns

    def measure(self):
        """The :class:`Measurement` at the current time."""
        m = self.mech
        q = self.state[:self.n_q].copy()
        q_dot = self.state[self.n_q:].copy()
        effort = np.empty(self.n_q)
        effort[:self.n_m] = self.u_applied
        if m.n_eps:
            elastic_effort(m.K_eps, q, self.n_m, effort)
        p = None
        n_p = 0
        if self.output is not None:
            # predictor from the integrator's last KIN solution (read only: the integrator's
            # own workspace is not changed by measuring)
            x = self._kin_out.positions_from(self.dyn.kin, q)
            # F(q) of the measured q (no sensor noise: the measured q is the state's): the
            # markers draw it without a KIN solve of their own
            self.measured_x = x if self.noise is None else None
            p = np.zeros(3)
            pos = np.asarray(m.output_position(x, self.output), float)
            n_p = pos.size
            p[:n_p] = pos
        truth = None
        if self.noise is not None:
            truth = (q.copy(), q_dot.copy(), None if p is None else p.copy())
            self.noise.apply(q, q_dot, p, n_p)
        return Measurement(self.t_ns, q, q_dot, effort, p, truth)

    def saturate(self, u):
        """u clipped to the force limits; (u_clipped, saturated?)."""
        u = np.asarray(u, float)
        if not self._limited:
            return u.copy(), False       # what clip to +-inf gives, without its cost per step
        uc = np.clip(u, -self.force_limit, self.force_limit)
        return uc, bool(np.any(uc != u))

    def advance(self, u):
        """Apply u (n_m,) over one period (zero-order hold) and step the time.

        Returns
        -------
        ndarray (n_m,)
            The u actually applied (after the force limit).
        """
        u = np.asarray(u, float)
        if u.shape != (self.n_m,):
            raise ValueError(f"u has shape {u.shape}, expected ({self.n_m},)")
        if not np.isfinite(u).all():
            raise ValueError(f"u is not finite: {u.tolist()}")
        uc, sat = self.saturate(u)
        self.saturated_steps += sat
        self.state = self._step(uc)
        self.u_applied = uc
        self.k += 1
        return uc

    def _step(self, uc):
        """One period with the substeps; where that fails, split it further (the fast path
        is the plain step, so a run that never fails is unchanged bit for bit)."""
        t = to_s(self.t_ns)
        try:
            y = self.dyn.step(self.state, uc, self.dt, t=t, substeps=self.substeps,
                              method=self.method)
            if np.isfinite(y).all():
                return y
            first = "the state is not finite"
        except (ConvergenceError, np.linalg.LinAlgError, FloatingPointError) as exc:
            first = str(exc)
        return self._split(uc, first)

    def _split(self, uc, first):
        """The period from the state again in more substeps, after the plain step failed
        (``first`` says how)."""
        t = to_s(self.t_ns)
        for f in SPLIT_FACTORS:
            try:
                y = self.dyn.step(self.state, uc, self.dt, t=t, substeps=self.substeps * f,
                                  method=self.method)
            except (ConvergenceError, np.linalg.LinAlgError, FloatingPointError):
                continue
            if np.all(np.isfinite(y)):
                self.split_steps += 1
                self.max_split = max(self.max_split, f)
                return y
        raise ConvergenceError(
            f"plant step from t = {t:.6g} s failed ({first}) and also when split into "
            f"{self.substeps * SPLIT_FACTORS[-1]} substeps; |u| = "
            f"{float(np.abs(uc).max()):.4g} N or N m, |q_dot| = "
            f"{float(np.abs(self.state[self.n_q:]).max()):.4g}: the plant state diverged")

    # ------------------------------------------------------------ the compiled PD loop
    def compiled_pd_ok(self):
        """True when :meth:`run_pd` applies: TR-BDF2 with one substep on the dense compiled
        plant, no prescribed inputs, a monitored output and no sensor noise."""
        from flexarm_model.dynamics import CompiledPlant
        return (self.method == "trbdf2" and self.substeps == 1 and self.noise is None
                and self.output is not None and not self.dyn.idx_p.size
                and self._kin_out.compiled_elements is not None
                and isinstance(self.dyn._compiled_plant("trbdf2"), CompiledPlant))

    def run_pd(self, pd, hist, end_ns):
        """Periods of the sampled PD loop in compiled code
        (:func:`flexarm_model.kernels.pd_loop.pd_loop_block`), from the current period k,
        whose measurement is row k of ``hist``, until one needs Python.

        The same periods as :meth:`measure`, ``advance(u0 + du)`` with du from
        ``flexarm_control.core.PDCore.delta_u`` (the same formula,
        :func:`~flexarm_model.kernels.pd_loop.pd_feedback`) give the same bits: every
        object (this core, its plant, the TR-BDF2 stepper, both KIN workspaces) is left as
        those calls would leave it.

        Parameters
        ----------
        pd : tuple
            ``(t_s, t_ns, rows, gidx, E0, E0d, U0, Kp, Kv, feedforward)``: per period k its
            time (s, ns), the plan row and gain index of its setpoint; the plan's e, e_dot,
            u0 (N, n_m) and the gains (n, n_m, n_m); whether u0 is added.
        hist : tuple of ndarray
            ``(q, q_dot, effort, p_WT, du, u)`` with one row per period (u: applied force).
        end_ns : int
            The loop ends with the measurement at the first t_k >= end_ns.

        Returns
        -------
        (code, k)
            ``pd_loop.LOOP_*`` and the period k to go on with in Python: for LOOP_DONE the
            last one (du in its row); LOOP_MEASURE: measure (row k; also after a step whose
            state was not finite, split here); else the whole period k from its measurement
            (for LOOP_STEP_FAILED the stepper goes on from the failed attempt). None, when
            the next step must run in Python (a new iteration matrix).
        """
        dyn, kin, kout = self.dyn, self.dyn.kin, self._kin_out
        stepper, plant = dyn._stepper("trbdf2"), dyn._compiled_plant("trbdf2")
        h = self.dt
        loop = stepper.state_for_loop(h)
        if loop is None:
            return None
        Minv, eta, f_prev, fs = loop
        t_s, t_ns, rows, gidx, E0, E0d, U0, Kp, Kv, feedforward = pd
        Hq, Hqd, Heff, Hp, Hdu, Hu = hist
        k0 = self.k
        n_q, n_m = self.n_q, self.n_m
        t0 = float(t_s[k0])
        carry = fs is not None and abs(t0 - fs[0]) <= 1e-9 * h
        y = self.state.copy()
        if carry:
            y_end, f_end, u_end, mb_end = (fs[1].copy(), fs[2].copy(), fs[3].copy(),
                                           fs[4].copy())
        else:
            y_end, f_end, u_end, mb_end = (y.copy(), np.zeros(2 * n_q), np.zeros(n_m),
                                           np.zeros((n_q, n_m)))
        use_prev = f_prev is not None
        f_prev = f_prev.copy() if use_prev else np.zeros(2 * n_q)
        coef, newton = plant.controls((GAMMA, D, C1, C0), stepper.atol, stepper.rtol,
                                      stepper.max_iter)
        eta_io = np.array([eta])
        u = np.zeros(n_m)
        ws = plant.workspace()
        e_ref = kin.e_last.copy()
        m = self.mech
        out_idx = np.asarray(m.nodes[m.outputs[self.output]].index, dtype=np.int64)
        have_out = np.array([kout.lu_valid])
        e_out, x_out = np.empty(m.n_e), np.empty(m.n_x)
        counts = np.zeros(4, dtype=np.int64)
        first = np.zeros(2)
        code, k, st, y1, f0, its1, its2 = pd_loop.pd_loop_block(
            k0, t_s, t_ns, int(end_ns), rows, gidx, E0, E0d, U0, Kp, Kv, bool(feedforward),
            self.force_limit, self._limited, h, coef, Minv, eta_io, newton,
            stepper.refresh_iter, y, f_prev, use_prev, carry, y_end, f_end, u_end, mb_end, u,
            plant.f1, plant.mb, ws, e_ref, plant.constants, m.K_eps, out_idx,
            kout.kin_model(plain=True), kout.max_jump, kout.lu_factors, have_out, e_out,
            x_out, kin._ang_k, kin._ang_from, Hq, Hqd, Heff, Hp, Hdu, Hu, counts, first)
        steps = k - k0 + (code == pd_loop.LOOP_NOT_FINITE)
        measured = k - k0 - (code == pd_loop.LOOP_MEASURE)
        end = None
        if steps:
            t_end = float(t_s[k if code == pd_loop.LOOP_NOT_FINITE else k - 1]) + h
            end = (t_end, y_end, f_end, u_end, mb_end)
        stepper.continue_from_loop(eta_io[0], counts[0], bool(counts[2]), f_prev, h, end)
        if code == pd_loop.LOOP_STEP_FAILED:
            kin.e_last = e_ref          # the reference of the commit that the step makes
            plant.commit(ws)
            stepper.resume_with((st, y1, f0, int(first[1]), its1, its2, bool(first[0])))
        elif steps:
            kin.x_last, kin.q_last, kin.DF_last, kin.e_last = ws[0], ws[1], ws[2], ws[3]
            kin.lu_valid = kin.factors_at_last = bool(ws[5][0])
        if k > k0:
            self.state = y
            self.k = k
            self.u_applied = Hu[k - 1].copy()
            plant.u = self.u_applied
            self.saturated_steps += int(counts[1])
        if measured:
            self.measured_x = x_out
            kout.lu_valid = bool(have_out[0])
            kout.DF_last = kin.DF_last
            kout.x_last, kout.e_last = x_out, e_out
            kout.q_last = Hq[k - (code == pd_loop.LOOP_MEASURE)].copy()
        if code == pd_loop.LOOP_NOT_FINITE:
            # the rest of advance() after a plain step that left the state not finite
            uc, sat = self.saturate(U0[rows[k]] + Hdu[k] if feedforward else Hdu[k])
            self.saturated_steps += sat
            self.state = self._split(uc, "the state is not finite")
            self.u_applied = uc
            self.k += 1
            Hu[k] = uc
            return pd_loop.LOOP_MEASURE, k + 1
        return code, k

    def advance_servo(self, cmd, u0_start, u0_end):
        """One period with the servo drives: eq. 19 evaluated inside the integration.

        The law of :class:`flexarm_model.servo.ServoLaw` (references of ``cmd``
        interpolated within the period, feed-forward u0 linear from ``u0_start`` at
        t_k to ``u0_end`` at t_{k+1}, clipped to the force limits) is a function of
        the state at every integrator stage, so the plant sees a continuous PD and
        TR-BDF2's Jacobian includes it (the stages then run in Python).

        Parameters
        ----------
        cmd : flexarm_model.servo.ServoCommand
        u0_start, u0_end : array_like (n_m,)
            Feed-forward forces at t_k and t_{k+1} (zeros for none).

        Returns
        -------
        ndarray (n_m,)
            The drive force at the end of the period (t_{k+1}, the new state): what
            the next measurement reports as the actuator effort.
        """
        law = self._servo
        if law is None:
            law = self._servo = ServoLaw(self.n_q, self.n_m, self.dt, self.force_limit)
        law.set(cmd, u0_start, u0_end)
        t0 = to_s(self.t_ns)
        self.state = self.dyn.step(self.state, law, self.dt, t=t0, substeps=self.substeps,
                                   method=self.method)
        self.k += 1
        u = law(to_s(self.t_ns), self.state)
        self.saturated_steps += law.saturated
        self.u_applied = u
        return u

