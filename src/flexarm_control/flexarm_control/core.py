"""ROS-free core of the controller: gain-scheduled PD on the actuator coordinates.

The PD runs either sampled (:class:`PDCore`: du_k from the measurement at t_k,
held over the period by the simulator) or in the drives (:class:`ServoCore`:
references and gains sent once per period, eq. 19 evaluated by the simulator's
servo drives inside the plant's integration, :mod:`flexarm_model.servo`).

Paper eq. 19-23: ``du = -Kp de - Kv de_dot`` with de = e^m - e0^m and
de_dot = e_dot^m - e0_dot^m the tracking errors of the collocated actuator
sensors, Kp = M0^ee Omega^2 and Kv = 2 M0^ee beta Omega from LINEAR at n
points of the nominal trajectory (omega_i = 0.5 times the lowest constrained
natural frequency), model i holding on ((t_{i-1} + t_i)/2, (t_i + t_{i+1})/2).
The schedule comes from :func:`flexarm_model.schedule.gain_schedule`; this
module only evaluates the control law at a time that is passed in.
"""
import numpy as np
from scipy.linalg import eigvals, expm

from flexarm_model.defaults import BETA, N_POINTS
from flexarm_model.kernels.pd_loop import pd_feedback
from flexarm_model.schedule import gain_schedule
from flexarm_model.timebase import to_s


def build_schedule(mech, table, n_points=N_POINTS, beta=BETA):
    """The gain schedule of eq. 20-23 along a plan table (LINEAR at ``n_points``).

    Parameters
    ----------
    mech : Mechanism
    table : flexarm_model.plan_table.PlanTable
    n_points : int
        Number of linearization points (the paper's 13).
    beta : float
        Relative damping of the servo loops (paper: 0.7 ... 0.9).
    """
    validate_settings(n_points, beta)
    if tuple(mech.input_names) != table.names:
        raise ValueError(f"plan actuators {list(table.names)} differ from the model's "
                         f"{list(mech.input_names)}")
    return gain_schedule(mech, table, n_points=int(n_points), beta=float(beta))


def validate_settings(n_points, beta):
    """Raise ValueError naming the setting if the schedule settings are unusable."""
    from flexarm_model.limits import MAX_LINEARIZATIONS
    if (isinstance(n_points, bool) or int(n_points) != n_points
            or not 1 <= n_points <= MAX_LINEARIZATIONS):
        raise ValueError(f"n_points must be an integer in [1, {MAX_LINEARIZATIONS}] (number of "
                         f"linearizations), got {n_points!r}")
    beta = float(beta)
    if not (np.isfinite(beta) and beta > 0):
        raise ValueError(f"beta must be a positive relative damping (paper: 0.7 ... 0.9), "
                         f"got {beta!r}")


class PDCore:
    """``du = -Kp(t) (e - e0(t)) - Kv(t) (e_dot - e0_dot(t))`` (paper eq. 19).

    Parameters
    ----------
    table : flexarm_model.plan_table.PlanTable
        Nominal trajectory e0(t), e0_dot(t).
    schedule : object with ``gains(t) -> (Kp, Kv)``
        Gain matrices (n_m, n_m) at time t (s): N/m, N s/m (or N m/rad ...).
    """

    def __init__(self, table, schedule):
        self.table = table
        self.schedule = schedule
        self.n_m = table.n_m

    def errors(self, t_ns, e, e_dot, setpoint=None):
        """Tracking errors (de, de_dot) at ``t_ns`` (ns) of measured e, e_dot (n_m,);
        ``setpoint``: ``table.sample(t_ns)`` when the caller has it already."""
        sp = self.table.sample(t_ns) if setpoint is None else setpoint
        return np.asarray(e, float) - sp.e, np.asarray(e_dot, float) - sp.e_dot

    def delta_u(self, t_ns, e, e_dot, setpoint=None):
        """The feedback correction du (n_m,) for measurements at ``t_ns`` (``setpoint`` as in
        :meth:`errors`)."""
        sp = self.table.sample(t_ns) if setpoint is None else setpoint
        Kp, Kv = self.schedule.gains(to_s(t_ns))
        e, e_dot = np.asarray(e, float), np.asarray(e_dot, float)
        if e.shape != (self.n_m,) or e_dot.shape != (self.n_m,):
            raise ValueError(f"e and e_dot have shapes {e.shape} and {e_dot.shape}, expected "
                             f"({self.n_m},) = actuators {list(self.table.names)}")
        du = np.empty(self.n_m)
        # the one spelling of eq. 19, also the compiled loop's (flexarm_model.kernels.pd_loop)
        pd_feedback(np.asarray(Kp, float), np.asarray(Kv, float), e, e_dot, sp.e, sp.e_dot, du)
        return du


class ServoCore:
    """The PD of eq. 19 for the servo drives: references and gains, one command per period.

    Parameters
    ----------
    table : flexarm_model.plan_table.PlanTable
        Nominal trajectory e0(t), e0_dot(t).
    schedule : object with ``gains(t) -> (Kp, Kv)``
    dt_ns : int
        Control period (ns): the command for t_k carries the references at t_k and
        t_k + dt_ns.
    """

    def __init__(self, table, schedule, dt_ns):
        self.table, self.schedule, self.dt_ns = table, schedule, int(dt_ns)
        self.n_m = table.n_m

    def command(self, t_ns):
        """The :class:`flexarm_model.servo.ServoCommand` for the period from ``t_ns`` (ns)."""
        from flexarm_model.servo import ServoCommand
        a, b = self.table.sample(t_ns), self.table.sample(int(t_ns) + self.dt_ns)
        Kp, Kv = self.schedule.gains(to_s(t_ns))
        return ServoCommand(t_ns, np.stack((a.e, b.e)), np.stack((a.e_dot, b.e_dot)), Kp, Kv)


# ---------------------------------------------------------------------- loop stability
#: A PD loop is refused when its spectral radius exceeds 1 + PD_RADIUS_MARGIN (a growing
#: mode); 1 itself is an undamped mode the collocated PD does not reach (reported, kept).
PD_RADIUS_MARGIN = 1e-6


def zoh(A, B, h):
    """Exact zero-order-hold discretization (Ad, Bd) of x_dot = A x + B u over h (s)."""
    n, m = B.shape
    Z = np.zeros((n + m, n + m))
    Z[:n, :n], Z[:n, n:] = A * h, B * h
    E = expm(Z)
    return E[:n, :n], E[:n, n:]


def pd_loop_radius(model, Kp, Kv, h, servo=False, full=True):
    """Spectral radius over one period h of the collocated PD loop of eq. 19 about a point.

    The plant is the linear model of eq. 15 (state [dq, dq_dot], input du).
    Sampled (``servo=False``): the controller measures de, de_dot at t_k and
    holds du_k = -Kp de_k - Kv de_dot_k over [t_k, t_k + h) (ZOH), as the
    simulator and controller nodes do with ``delta_u``. Servo: the PD acts
    continuously (the servo drives), and the radius is that of
    expm((A - B Kx) h), i.e. exp(h max Re lambda) of the continuous loop.
    Below 1: stable about that point.

    Parameters
    ----------
    model : LinearModel
    Kp, Kv : ndarray (n_m, n_m)
    h : float
        Control period (s).
    """
    A, B = model.matrices(full)
    n_q, n_m = model.n_q, model.n_m
    Kx = np.zeros((n_m, 2 * n_q))
    Kx[:, :n_m], Kx[:, n_q:n_q + n_m] = Kp, Kv
    if servo:
        lam = eigvals(A - B @ Kx)
        return float(np.exp(h * lam.real.max()))
    Ad, Bd = zoh(A, B, h)
    return float(np.abs(eigvals(Ad - Bd @ Kx)).max())


def schedule_pd_radii(schedule, h, servo=False):
    """:func:`pd_loop_radius` at every point of a GainSchedule (n,)."""
    return np.array([pd_loop_radius(m, schedule.Kp[i], schedule.Kv[i], h, servo)
                     for i, m in enumerate(schedule.models)])


def check_pd_radii(schedule, radius, servo):
    """Raise :class:`designs.DesignError` naming the first point whose PD loop grows."""
    from . import designs
    for i, r in enumerate(radius):
        if np.isfinite(r) and r <= 1.0 + PD_RADIUS_MARGIN:
            continue
        where = f"at schedule point {i} (t = {schedule.t_points[i]:.4g} s)"
        if servo:
            raise designs.DesignError(
                f"controller: the servo PD loop is unstable {where}: spectral radius {r:.6g} "
                f"over one period (must not exceed 1); change beta or n_points")
        raise designs.DesignError(
            f"controller: the sampled PD loop is unstable {where}: spectral radius {r:.6g} "
            f"per step (must not exceed 1); the actuators are (nearly) pure force sources: "
            f"use controller servo (the PD in the drives) or a model with drive inertias")


class Controller:
    """A complete controller: the core that answers measurements, and what it was built from.

    Attributes
    ----------
    core : PDCore, designs.LQRCore or designs.LQGCore
    schedule : GainSchedule
    design : designs.Design or None (PD)
    settings : designs.Settings
    """

    def __init__(self, core, schedule, design, settings, radius=None):
        self.core, self.schedule, self.design, self.settings = core, schedule, design, settings
        self._radius = radius

    @property
    def radius(self):
        """Closed-loop spectral radius over one period at each schedule point: of the
        design (lqr, lqg), or of the sampled (pd) or continuous (servo) PD loop."""
        if self._radius is not None:
            return self._radius
        return None if self.design is None else self.design.radius


def build_controller(mech, table, settings, n_points=N_POINTS, beta=BETA, schedule=None):
    """Schedule (LINEAR at ``n_points``) plus the controller ``settings.controller`` on it.

    The control period is the plan table's sample interval (the planner samples
    at the control rate). Raises ValueError (:class:`designs.DesignError`) naming
    the setting when a design is not possible or not stable at some point.
    """
    from . import designs
    if schedule is None:
        schedule = build_schedule(mech, table, n_points, beta)
    t_ns = np.asarray(table.t_ns)
    dt_ns = int(t_ns[1] - t_ns[0]) if len(t_ns) > 1 else 0
    h = to_s(dt_ns) if dt_ns else None
    if settings.controller in ("pd", "servo"):
        servo = settings.controller == "servo"
        radius = None
        if h:
            radius = schedule_pd_radii(schedule, h, servo)
            check_pd_radii(schedule, radius, servo)
        elif servo:
            raise designs.DesignError("controller: the plan has a single sample, so no "
                                      "control period for the servo commands")
        c = ServoCore(table, schedule, dt_ns) if servo else PDCore(table, schedule)
        return Controller(c, schedule, None, settings, radius)
    if not h:
        raise designs.DesignError("controller: the plan has a single sample, so no control "
                                  "period to discretize the linear models with")
    des = designs.design(schedule, h, settings)
    nominal = designs.Nominal(mech, table)
    return Controller(designs.make_core(table, schedule, des, nominal), schedule, des, settings)
