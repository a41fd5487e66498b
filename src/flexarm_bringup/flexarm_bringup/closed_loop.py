"""The closed loop of the three cores in one Python loop, without ROS.

This is the reference that the lock-step ROS loop must reproduce bit for bit:
the same cores (:class:`flexarm_sim.core.SimCore`,
:class:`flexarm_control.core.PDCore`, :class:`flexarm_model.plan_table.PlanTable`)
called in the same order with the same numbers:

1. measure the plant at t_k (the sim publishes joint_states, tip, /clock);
2. du_k = -Kp de - Kv de_dot from that measurement (the controller answers);
3. u_k = u0(t_k) + du_k, held over [t_k, t_{k+1}] (the sim steps).

With the servo drives (:class:`flexarm_control.core.ServoCore`) step 2 is the
servo command for [t_k, t_{k+1}] and step 3 :meth:`SimCore.advance_servo` with
u0 at both ends of the period (eq. 19 inside the integration).

The loop ends with the measurement at the first t_k >= ``end_ns``.
"""
import numpy as np

from flexarm_control.core import PDCore, build_controller, build_schedule
from flexarm_model.defaults import BETA, INTEGRATOR, N_POINTS, RATE_HZ, TAIL_S
from flexarm_model.kernels import pd_loop
from flexarm_model.schedule import GainSchedule
from flexarm_model.timebase import NS_PER_S, period_ns, to_ns
from flexarm_model.plan_table import plan_table
from flexarm_sim.core import SensorNoise, SimCore, initial_state


class LoopHistory:
    """Time histories of a closed-loop run (one row per measurement).

    Attributes
    ----------
    t_ns : ndarray (N,) int
    q, q_dot, effort : ndarray (N, n_q)
    p_WT : ndarray (N, 3)
        Tip position (m).
    du : ndarray (N, n_m)
        Controller output for each measurement.
    u : ndarray (N - 1, n_m)
        Actuator forces applied over each step (after the force limit).
    q_true, q_dot_true, p_true : ndarray
        The plant's own q, q_dot, tip (equal to q, q_dot, p_WT without sensor noise).
    names : tuple of str
    """

    def __init__(self, names, n_m):
        self.names, self.n_m = names, n_m
        self._rows = {"t_ns": [], "q": [], "q_dot": [], "effort": [], "p_WT": [], "du": [],
                      "u": [], "q_true": [], "q_dot_true": [], "p_true": []}

    @classmethod
    def from_arrays(cls, names, t_ns, q, q_dot, effort, p_WT, du, u):
        """A history from its arrays (no sensor noise: the true values are the measured)."""
        h = cls(names, du.shape[1])
        del h._rows
        h.t_ns, h.q, h.q_dot, h.effort, h.p_WT, h.du, h.u = t_ns, q, q_dot, effort, p_WT, du, u
        h.q_true, h.q_dot_true, h.p_true = q.copy(), q_dot.copy(), p_WT.copy()
        return h

    def _add(self, key, value):
        self._rows[key].append(value)

    def freeze(self):
        for k, rows in self._rows.items():
            dt = np.int64 if k == "t_ns" else float
            setattr(self, k, np.array(rows, dtype=dt))
        del self._rows
        return self

    @property
    def t(self):
        return self.t_ns / 1e9


def run_closed_loop(sim, controller, table, end_ns, feedforward=True, on_step=None):
    """Run the loop of the three cores to ``end_ns`` (ns).

    Parameters
    ----------
    sim : SimCore
    controller : PDCore, LQRCore, LQGCore, ServoCore or None
        None: no feedback (du = 0). A core with ``delta_u_meas`` (the state-feedback
        designs of :mod:`flexarm_control.designs`) gets the whole measurement; a
        ServoCore's commands go to the servo drives (``du`` in the history is then
        the servo force at t_k, ``u`` the drive force at the end of each period).
    table : PlanTable
    end_ns : int
        The loop stops at the first measurement at or after this time.
    feedforward : bool
        Add the planned u0 to du.
    on_step : callable(k, measurement), optional
        Progress hook.

    Returns
    -------
    LoopHistory
    """
    if (on_step is None and isinstance(controller, PDCore) and controller.table is table
            and sim.compiled_pd_ok()):
        pd = _compiled_pd_plan(sim, controller, table, end_ns, feedforward)
        if pd is not None:
            return _run_compiled_pd(sim, controller, table, end_ns, feedforward, pd)
    n_m = sim.n_m
    hist = LoopHistory(sim.names, n_m)
    zero = np.zeros(n_m)
    # LQR/LQG cores (flexarm_control.designs) take the whole measurement, the PD only e, e_dot
    full_state = hasattr(controller, "delta_u_meas")
    servo = hasattr(controller, "command")
    # a PDCore on this plan takes the plan's sample of t_k, which the feed-forward uses too
    pd_setpoint = isinstance(controller, PDCore) and controller.table is table
    sp = None
    rows = hist._rows
    add_t, add_q, add_qd, add_eff, add_p = (rows[k].append for k in (
        "t_ns", "q", "q_dot", "effort", "p_WT"))
    add_true = tuple(rows[k].append for k in ("q_true", "q_dot_true", "p_true"))
    add_du, add_u = rows["du"].append, rows["u"].append
    while True:
        meas = sim.measure()
        add_t(meas.t_ns)
        add_q(meas.q)
        add_qd(meas.q_dot)
        add_eff(meas.effort)
        add_p(meas.p_WT)
        for add, v in zip(add_true, meas.true):
            add(v)
        if controller is None:
            du = zero
        elif servo:
            cmd = controller.command(meas.t_ns)
            du = cmd.delta_u(meas.q[:n_m], meas.q_dot[:n_m])
        elif full_state:
            du = controller.delta_u_meas(meas.t_ns, meas.q, meas.q_dot, meas.p_WT)
        elif pd_setpoint:
            sp = table.sample(meas.t_ns)
            du = controller.delta_u(meas.t_ns, meas.q[:n_m], meas.q_dot[:n_m], setpoint=sp)
        else:
            du = controller.delta_u(meas.t_ns, meas.q[:n_m], meas.q_dot[:n_m])
        add_du(du)
        if on_step is not None:
            on_step(sim.k, meas)
        if meas.t_ns >= end_ns:
            break
        if servo:
            u0a = u0b = zero
            if feedforward:
                u0a = table.sample(meas.t_ns).u0
                u0b = table.sample(meas.t_ns + sim.dt_ns).u0
            add_u(sim.advance_servo(cmd, u0a, u0b))
            continue
        u = du
        if feedforward:
            u = (sp if sp is not None else table.sample(meas.t_ns)).u0 + du
        add_u(sim.advance(u))
    return hist.freeze()


def _compiled_pd_plan(sim, controller, table, end_ns, feedforward):
    """The PD loop's plan per period for :meth:`SimCore.run_pd`, computed once (it depends
    on the plan only), or None when the compiled loop does not apply (a period inside the
    plan that is not one of its samples, a gain schedule without gain tables)."""
    sched = controller.schedule
    if not isinstance(sched, GainSchedule) or end_ns < sim.t_ns:
        return None
    dt = sim.dt_ns
    K = max(sim.k, -(-int(end_ns) // dt))            # the last period: first t_k >= end_ns
    t_ns = np.arange(K + 1, dtype=np.int64) * dt
    t_s = t_ns / NS_PER_S                              # to_s of each (exact: an int / 1e9)
    T = table.t_ns
    rows = np.clip(np.searchsorted(T, t_ns, side="right") - 1, 0, len(T) - 1)
    exact = (T[rows] == t_ns) | (t_ns < T[0]) | (rows == len(T) - 1)
    if not exact[sim.k:].all():
        return None                                   # table.sample would interpolate
    gidx = np.clip(np.searchsorted(sched.bounds, t_s, side="right") - 1, 0, sched.n - 1)
    f = np.ascontiguousarray
    return (t_s, t_ns, rows.astype(np.int64), gidx.astype(np.int64), f(table.e, float),
            f(table.e_dot, float), f(table.u0, float), f(sched.Kp, float), f(sched.Kv, float),
            bool(feedforward))


def _run_compiled_pd(sim, controller, table, end_ns, feedforward, pd):
    """:func:`run_closed_loop` with a PDCore on its own plan, the periods in compiled code
    (:meth:`SimCore.run_pd`) and those that need Python (a new iteration matrix, a failed
    compiled attempt, a measurement with KIN continuation) through the cores as there: the
    same bits."""
    n_q, n_m = sim.n_q, sim.n_m
    t_ns = pd[1]
    N = len(t_ns)
    H = (np.zeros((N, n_q)), np.zeros((N, n_q)), np.zeros((N, n_q)), np.zeros((N, 3)),
         np.zeros((N, n_m)), np.zeros((max(N - 1, 0), n_m)))
    Hq, Hqd, Heff, Hp, Hdu, Hu = H
    k0 = sim.k

    def record(k, meas):
        Hq[k], Hqd[k], Heff[k], Hp[k] = meas.q, meas.q_dot, meas.effort, meas.p_WT

    record(k0, sim.measure())
    while True:
        res = sim.run_pd(pd, H, end_ns)
        k = sim.k
        if res is not None:
            code, k = res
            if code == pd_loop.LOOP_DONE:
                break
            if code == pd_loop.LOOP_MEASURE:
                record(k, sim.measure())
                continue
        # period k through the cores (its measurement is row k)
        sp = table.sample(int(t_ns[k]))
        du = controller.delta_u(int(t_ns[k]), Hq[k, :n_m], Hqd[k, :n_m], setpoint=sp)
        Hdu[k] = du
        if t_ns[k] >= end_ns:
            break
        Hu[k] = sim.advance(sp.u0 + du if feedforward else du)
        record(k + 1, sim.measure())
    return LoopHistory.from_arrays(sim.names, t_ns[k0:].copy(), Hq[k0:], Hqd[k0:], Heff[k0:],
                                   Hp[k0:], Hdu[k0:], Hu[k0:])


class LoopSetup:
    """Everything a run needs, built exactly as the three nodes build it from their parameters.

    Parameters
    ----------
    mech : Mechanism
    task : dict
        The planner's task (``tip``, ``A``, ``B``, ``duration``, ``t_acc``).
    rate_hz : float
        Control rate (Hz).
    tail_s : float
        Simulated time after the end of the plan (s).
    disturbance : array_like (n_m,)
        Initial actuator disturbance (m, rad).
    n_points, beta : int, float
        Gain schedule settings.
    force_limit : array_like (n_m,), optional
    substeps : int, optional
    integrator : {'trbdf2', 'rk4'}
        Fixed-step method of the plant (the sim node's ``integrator``).
    table : PlanTable, optional
        Use this plan instead of planning the task again.
    schedule : GainSchedule, optional
        Use this gain schedule (built from ``table``) instead of linearizing again.
    settings : flexarm_control.designs.Settings, optional
        Controller type and weights (the controller node's parameters); default the PD.
    sensor_noise_std : array_like (3,), optional
        Sensor noise std of positions, velocities, tip (the sim node's
        ``sensor_noise_std``); None: none.
    noise_seed : int
        Its seed (the sim node's ``noise_seed``).
    """

    def __init__(self, mech, task, rate_hz=RATE_HZ, tail_s=TAIL_S, disturbance=None,
                 n_points=N_POINTS, beta=BETA, force_limit=None, substeps=None, table=None,
                 integrator=INTEGRATOR, schedule=None, settings=None, sensor_noise_std=None,
                 noise_seed=0):
        self.mech = mech
        self.dt_ns = period_ns(rate_hz)
        self.table = table if table is not None else plan_table(mech, task, self.dt_ns)
        self.end_ns = self.table.end_ns + to_ns(tail_s)
        state0, u_init = initial_state(mech, self.table.e[0], disturbance)
        noise = None if sensor_noise_std is None else SensorNoise(sensor_noise_std, noise_seed)
        self.sim = SimCore(mech, self.dt_ns, state0, u_init, force_limit=force_limit,
                           substeps=substeps, method=integrator, sensor_noise=noise)
        self.schedule = (schedule if schedule is not None
                         else build_schedule(mech, self.table, n_points, beta))
        if settings is None or settings.controller == "pd":
            self.controller = PDCore(self.table, self.schedule)
            self.built = None
        else:
            self.built = build_controller(mech, self.table, settings, schedule=self.schedule)
            self.controller = self.built.core

    def run(self, feedforward=True, on_step=None):
        return run_closed_loop(self.sim, self.controller, self.table, self.end_ns,
                               feedforward=feedforward, on_step=on_step)
