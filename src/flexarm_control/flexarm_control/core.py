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
