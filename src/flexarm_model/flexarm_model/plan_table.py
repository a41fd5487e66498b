"""The plan table that the nodes exchange (ROS-free; the planner node publishes it).

The planner computes the nominal trajectory once (straight-line tip motion,
inverse kinematics and rigid-link INVDYN, :func:`flexarm_model.invdyn.plan_task`)
and every node works from the same table of samples:

* ``t_ns`` -- sample times in integer nanoseconds from the start of the task,
  exactly what a ``builtin_interfaces/Duration`` carries, so that the table
  survives a trip through a ``trajectory_msgs/JointTrajectory`` bit for bit;
* ``e``, ``e_dot``, ``e_dd`` -- nominal actuator coordinates e0^m and their
  derivatives (m or rad, per s, per s^2);
* ``u0`` -- the feed-forward actuator forces (N or N m, paper eq. 11-13, INVDYN);
* ``y0`` -- the nominal monitored output (tip position, m).

Times are integer nanoseconds everywhere (stamps, the simulation clock); the
float time a core sees is :func:`to_s` of them, computed the same way in every
node and in the in-process closed loop, so the loops agree bit for bit.
"""
import numpy as np

from .invdyn import interpolate_samples, plan_task
from .timebase import NS_PER_S, to_ns, to_s


class Setpoint:
    """One sample of the plan: e, e_dot, e_dd, u0 (n_m,) and y0 (3,) or None."""

    __slots__ = ("t_ns", "e", "e_dot", "e_dd", "u0", "y0")

    def __init__(self, t_ns, e, e_dot, e_dd, u0, y0):
        self.t_ns, self.e, self.e_dot, self.e_dd, self.u0, self.y0 = t_ns, e, e_dot, e_dd, u0, y0


class PlanTable:
    """The nominal actuator trajectory, sampled, as exchanged between the nodes.

    Parameters
    ----------
    names : sequence of str (n_m,)
        Actuator names (``mech.input_names``), the joint names of the messages.
    t_ns : array_like of int (N,)
        Sample times (ns), strictly increasing, from 0.
    e, e_dot, e_dd : array_like (N, n_m)
        Nominal actuator coordinates (m or rad) and their first and second
        time derivatives.
    u0 : array_like (N, n_m)
        Feed-forward actuator forces (N or N m).
    y0 : array_like (N, 3), optional
        Nominal tip position (m).

    Raises
    ------
    ValueError
        Shapes that disagree, times not strictly increasing, non-finite values.
    """

    def __init__(self, names, t_ns, e, e_dot, e_dd, u0, y0=None):
        self.names = tuple(str(n) for n in names)
        n_m = len(self.names)
        if n_m == 0:
            raise ValueError("a plan needs at least one actuator name")
        if len(set(self.names)) != n_m:
            raise ValueError(f"actuator names are not unique: {list(self.names)}")
        self.t_ns = np.asarray(t_ns, dtype=np.int64).copy()
        N = self.t_ns.shape[0]
        if self.t_ns.shape != (N,) or N < 1:
            raise ValueError(f"t_ns has shape {self.t_ns.shape}, expected (N,) with N >= 1")
        if N > 1 and not np.all(np.diff(self.t_ns) > 0):
            raise ValueError("plan sample times are not strictly increasing")
        if self.t_ns[0] < 0:
            raise ValueError(f"plan starts at {self.t_ns[0]} ns, expected >= 0")
        arrays = {}
        for key, val in (("e", e), ("e_dot", e_dot), ("e_dd", e_dd), ("u0", u0)):
            a = np.array(val, dtype=float)
            if a.shape != (N, n_m):
                raise ValueError(f"plan {key} has shape {a.shape}, expected ({N}, {n_m}) = "
                                 f"(samples, actuators)")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"plan {key} has non-finite values")
            arrays[key] = a
        self.e, self.e_dot, self.e_dd, self.u0 = (arrays[k] for k in ("e", "e_dot", "e_dd", "u0"))
        if y0 is None:
            self.y0 = None
        else:
            self.y0 = np.array(y0, dtype=float)
            if self.y0.shape != (N, 3):
                raise ValueError(f"plan y0 has shape {self.y0.shape}, expected ({N}, 3)")

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_plan(cls, plan, names=None):
        """Table from a :class:`flexarm_model.invdyn.Plan` (times rounded to whole ns).

        A planar tip y0 (N, 2) gets z = 0.
        """
        t_ns = np.array([to_ns(t) for t in np.asarray(plan.t, float)], dtype=np.int64)
        y0 = getattr(plan, "y0", None)
        if y0 is not None:
            y0 = np.asarray(y0, float)
            if y0.ndim != 2 or y0.shape[1] not in (2, 3):
                y0 = None
            elif y0.shape[1] == 2:
                y0 = np.hstack((y0, np.zeros((y0.shape[0], 1))))
        names = plan.actuator_names if names is None else names
        return cls(names, t_ns, plan.e, plan.e_dot, plan.e_dd, plan.u0, y0)

    def with_rest_row(self, t_ns, e, u0, y0=None):
        """A copy with one more sample at ``t_ns``: at rest at e with holding force u0."""
        z = np.zeros((1, self.n_m))
        y = None
        if self.y0 is not None:
            y = np.zeros((1, 3))
            if y0 is not None:
                y0 = np.asarray(y0, float).reshape(-1)
                y[0, :y0.size] = y0
            y = np.vstack((self.y0, y))
        return PlanTable(self.names, np.append(self.t_ns, int(t_ns)),
                         np.vstack((self.e, np.reshape(e, (1, -1)))), np.vstack((self.e_dot, z)),
                         np.vstack((self.e_dd, z)), np.vstack((self.u0, np.reshape(u0, (1, -1)))),
                         y)

    @property
    def n_m(self):
        return len(self.names)

    @property
    def t(self):
        """Sample times (s), :func:`to_s` of ``t_ns``."""
        return self.t_ns / NS_PER_S

    @property
    def end_ns(self):
        """Time of the last sample (ns): the arm is at rest from here on."""
        return int(self.t_ns[-1])

    # ------------------------------------------------------------------ sampling
    def index(self, t_ns):
        """Index of the last sample at or before ``t_ns`` (clamped to the table)."""
        k = int(np.searchsorted(self.t_ns, int(t_ns), side="right")) - 1
        return min(max(k, 0), len(self.t_ns) - 1)

    def sample(self, t_ns):
        """The plan at ``t_ns`` (ns).

        At a sample time the stored row is returned exactly (no arithmetic).
        Between samples e and e_dot are cubic Hermite interpolants (using
        e_dot and e_dd), e_dd, u0 and y0 linear. Before the start and after
        the end the first and the last rows are held (the arm at rest at A
        and at B).
        """
        t_ns = int(t_ns)
        k = self.index(t_ns)
        if t_ns == self.t_ns[k] or t_ns < self.t_ns[0] or k == len(self.t_ns) - 1:
            return self._row(k, t_ns)
        t0, t1 = self.t_ns[k], self.t_ns[k + 1]
        h = (t1 - t0) / NS_PER_S
        s = (t_ns - t0) / (t1 - t0)
        e = _hermite(self.e[k], self.e[k + 1], self.e_dot[k], self.e_dot[k + 1], h, s)
        e_dot = _hermite(self.e_dot[k], self.e_dot[k + 1], self.e_dd[k], self.e_dd[k + 1], h, s)
        lin = lambda a: (1 - s) * a[k] + s * a[k + 1]  # noqa: E731
        y0 = None if self.y0 is None else lin(self.y0)
        return Setpoint(t_ns, e, e_dot, lin(self.e_dd), lin(self.u0), y0)

    def _row(self, k, t_ns):
        y0 = None if self.y0 is None else self.y0[k].copy()
        return Setpoint(t_ns, self.e[k].copy(), self.e_dot[k].copy(), self.e_dd[k].copy(),
                        self.u0[k].copy(), y0)

    @property
    def duration(self):
        """Time of the last sample (s): the plan is at rest from here on."""
        return float(self.t[-1])

    def nominal_actuators(self, t):
        """(e0, e0_dot, e0_dd) at time t (s) for LINEAR and the gain schedule.

        Quintic Hermite interpolation of (e, e_dot, e_dd) between the samples
        (:func:`flexarm_model.invdyn.interpolate_samples`, the same as an INVDYN
        :class:`~flexarm_model.invdyn.Plan` uses), at rest beyond the ends: every node
        that holds the same table gets the same nominal, bit for bit, wherever the table
        came from.
        """
        return interpolate_samples(self.t, self.e, self.e_dot, self.e_dd, t)

    def same_samples(self, other):
        """True if names, times, e, e_dot, e_dd and u0 are identical (what the trajectory
        message carries; y0 is not part of it)."""
        return (self.names == other.names and np.array_equal(self.t_ns, other.t_ns)
                and all(np.array_equal(getattr(self, k), getattr(other, k))
                        for k in ("e", "e_dot", "e_dd", "u0")))

    def __repr__(self):
        return (f"PlanTable({len(self.t_ns)} samples over {to_s(self.end_ns):.6g} s, "
                f"actuators {list(self.names)})")


def _hermite(p0, p1, m0, m1, h, s):
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0
            + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * m1)


def plan_table(mech, task, dt_ns):
    """Plan the task (straight tip line A -> B, trapezoidal profile) sampled every ``dt_ns``.

    Parameters
    ----------
    mech : Mechanism
    task : dict
        ``tip``, ``A``, ``B`` (m), ``duration``, ``t_acc`` (s), optional
        ``e_guess`` (:func:`flexarm_model.invdyn.plan_task`).
    dt_ns : int
        Sampling interval (ns), normally the control period.

    Returns
    -------
    PlanTable

    Raises
    ------
    flexarm_model.TrajectoryError
        Unreachable, singular or otherwise infeasible task (the message says where).
    """
    plan = plan_task(mech, task, dt=to_s(dt_ns))
    table = PlanTable.from_plan(plan, mech.input_names)
    # The profile's last sample still carries the deceleration (e_dd = -a at t = T), and
    # holding it after the end would hold its inertial force in u0. The arm is at rest at
    # B from T on, so the table ends with one more row, a period later: e(B), zero rates,
    # the static holding force (INVDYN at rest), which is what is held afterwards.
    e, _, _, u_rest, y_rest = plan.sample(plan.duration + 1.0)
    return table.with_rest_row(table.end_ns + int(dt_ns), e, u_rest, y_rest)


def task_disturbance(mech, task=None):
    """The ``initial_disturbance`` of ``task`` (default: the model's task) as (n_m,) in
    actuator order (zeros if none).

    Accepts a list in actuator order or a mapping {actuator name: value}.
    """
    task = getattr(mech, "task", None) if task is None else task
    d = (task or {}).get("initial_disturbance")
    out = np.zeros(mech.n_m)
    if d is None:
        return out
    if isinstance(d, dict):
        for name, v in d.items():
            if name not in mech.input_names:
                raise ValueError(f"task.initial_disturbance names {name!r}, not an actuator; "
                                 f"actuators: {', '.join(mech.input_names)}")
            out[mech.input_names.index(name)] = float(v)
        return out
    arr = np.asarray(d, float).reshape(-1)
    if arr.shape != (mech.n_m,):
        raise ValueError(f"task.initial_disturbance has {arr.size} entries, expected "
                         f"{mech.n_m} (actuators {', '.join(mech.input_names)})")
    return arr
