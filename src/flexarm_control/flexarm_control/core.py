"""ROS-free core of the controller: gain-scheduled PD on the actuator coordinates.

Paper eq. 19-23: ``du = -Kp de - Kv de_dot`` with de = e^m - e0^m and
de_dot = e_dot^m - e0_dot^m the tracking errors of the collocated actuator
sensors, Kp = M0^ee Omega^2 and Kv = 2 M0^ee beta Omega from LINEAR at n
points of the nominal trajectory (omega_i = 0.5 times the lowest constrained
natural frequency), model i holding on ((t_{i-1} + t_i)/2, (t_i + t_{i+1})/2).
The schedule comes from :func:`flexarm_model.schedule.gain_schedule`; this
module only evaluates the control law at a time that is passed in.
"""
import numpy as np

from flexarm_planner.core import to_s


def build_schedule(mech, table, n_points=13, beta=0.8):
    """The gain schedule of eq. 20-23 along a plan table (LINEAR at ``n_points``).

    Parameters
    ----------
    mech : Mechanism
    table : flexarm_planner.core.PlanTable
    n_points : int
        Number of linearization points (the paper's 13).
    beta : float
        Relative damping of the servo loops (paper: 0.7 ... 0.9).
    """
    validate_settings(n_points, beta)
    from flexarm_model.schedule import gain_schedule
    return gain_schedule(mech, table.to_plan(mech), n_points=int(n_points), beta=float(beta))


def validate_settings(n_points, beta):
    """Raise ValueError naming the setting if the schedule settings are unusable."""
    if isinstance(n_points, bool) or int(n_points) != n_points or n_points < 1:
        raise ValueError(f"n_points must be an integer >= 1 (number of linearizations), "
                         f"got {n_points!r}")
    beta = float(beta)
    if not (np.isfinite(beta) and beta > 0):
        raise ValueError(f"beta must be a positive relative damping (paper: 0.7 ... 0.9), "
                         f"got {beta!r}")


class PDCore:
    """``du = -Kp(t) (e - e0(t)) - Kv(t) (e_dot - e0_dot(t))`` (paper eq. 19).

    Parameters
    ----------
    table : flexarm_planner.core.PlanTable
        Nominal trajectory e0(t), e0_dot(t).
    schedule : object with ``gains(t) -> (Kp, Kv)``
        Gain matrices (n_m, n_m) at time t (s): N/m, N s/m (or N m/rad ...).
    """

    def __init__(self, table, schedule):
        self.table = table
        self.schedule = schedule
        self.n_m = table.n_m

    def errors(self, t_ns, e, e_dot):
        """Tracking errors (de, de_dot) at ``t_ns`` (ns) of measured e, e_dot (n_m,)."""
        sp = self.table.sample(t_ns)
        return np.asarray(e, float) - sp.e, np.asarray(e_dot, float) - sp.e_dot

    def delta_u(self, t_ns, e, e_dot):
        """The feedback correction du (n_m,) for measurements at ``t_ns``."""
        de, de_dot = self.errors(t_ns, e, e_dot)
        Kp, Kv = self.schedule.gains(to_s(t_ns))
        return -(np.asarray(Kp) @ de) - (np.asarray(Kv) @ de_dot)


class Controller:
    """A complete controller: the core that answers measurements, and what it was built from.

    Attributes
    ----------
    core : PDCore, designs.LQRCore or designs.LQGCore
    schedule : GainSchedule
    design : designs.Design or None (PD)
    settings : designs.Settings
    """

    def __init__(self, core, schedule, design, settings):
        self.core, self.schedule, self.design, self.settings = core, schedule, design, settings

    @property
    def radius(self):
        """Closed-loop spectral radius at each schedule point (state-feedback designs)."""
        return None if self.design is None else self.design.radius


def build_controller(mech, table, settings, n_points=13, beta=0.8, schedule=None):
    """Schedule (LINEAR at ``n_points``) plus the controller ``settings.controller`` on it.

    The control period is the plan table's sample interval (the planner samples
    at the control rate). Raises ValueError (:class:`designs.DesignError`) naming
    the setting when a design is not possible or not stable at some point.
    """
    from . import designs
    if schedule is None:
        schedule = build_schedule(mech, table, n_points, beta)
    if settings.controller == "pd":
        return Controller(PDCore(table, schedule), schedule, None, settings)
    t_ns = np.asarray(table.t_ns)
    h = to_s(int(t_ns[1] - t_ns[0])) if len(t_ns) > 1 else None
    if not h:
        raise designs.DesignError("controller: the plan has a single sample, so no control "
                                  "period to discretize the linear models with")
    des = designs.design(schedule, h, settings)
    nominal = designs.Nominal(mech, table)
    return Controller(designs.make_core(table, schedule, des, nominal), schedule, des, settings)
