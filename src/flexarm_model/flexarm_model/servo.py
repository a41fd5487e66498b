"""Drive-level servo: the PD of eq. 19 evaluated inside the plant's integration (ROS-free).

The paper's actuators are pure force and torque sources and its PD loop is
closed in continuous time (SIMULINK); a servo drive does the same in its own
fast loop. Sampled with a zero-order hold at the control rate, that PD is
unstable on pure force sources (docs/results.md, section 3). In the servo
mode the controller sends, once per control period, a :class:`ServoCommand`:
the references e0, e0_dot at both ends of the period [t_k, t_{k+1}] and the
scheduled gains Kp, Kv of the point that holds at t_k; the drives apply

    u(t) = u0(t) - Kp (e(t) - e0(t)) - Kv (e_dot(t) - e0_dot(t))       (eq. 19)

as a function of the plant's state inside every stage of the integrator
(:meth:`flexarm_model.Dynamics.step` with a callable u; the finite-difference
Jacobian of TR-BDF2 includes the law, so the stiff servo loop is integrated
implicitly). Within the period, with s = (t - t_k) / h:

- e0(t): cubic Hermite through e0 and e0_dot at both ends
  (:func:`flexarm_model.plan_table._hermite`, as the plan table interpolates);
- e0_dot(t) and u0(t): linear.

s is clamped to [0, 1]: a command used past its period (real time, a missed
command) holds its end reference. u is clipped to the force limits.
"""
import numpy as np

from .plan_table import _hermite
from .timebase import to_s


class ServoCommand:
    """What the controller sends the drives for one control period.

    Parameters
    ----------
    t_ns : int
        Start t_k of the period (ns): the stamp of the measurement it answers.
    e0, e0_dot : array_like (2, n_m)
        References at t_k (row 0) and t_{k+1} (row 1) (m, rad; per s).
    Kp, Kv : array_like (n_m, n_m)
        Gains of eq. 20-21 (N/m, N s/m, or per rad).

    Raises
    ------
    ValueError
        Shapes that disagree, values that are not finite.
    """

    __slots__ = ("t_ns", "e0", "e0_dot", "Kp", "Kv")

    def __init__(self, t_ns, e0, e0_dot, Kp, Kv):
        self.t_ns = int(t_ns)
        self.e0 = np.array(e0, float)
        if self.e0.ndim != 2 or self.e0.shape[0] != 2 or self.e0.shape[1] < 1:
            raise ValueError(f"servo command e0 has shape {self.e0.shape}, expected (2, n_m)")
        n_m = self.e0.shape[1]
        self.e0_dot = np.array(e0_dot, float)
        self.Kp = np.array(Kp, float)
        self.Kv = np.array(Kv, float)
        for key, want in (("e0", (2, n_m)), ("e0_dot", (2, n_m)), ("Kp", (n_m, n_m)),
                          ("Kv", (n_m, n_m))):
            a = getattr(self, key)
            if a.shape != want:
                raise ValueError(f"servo command {key} has shape {a.shape}, expected {want}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"servo command {key} is not finite: {a.tolist()}")

    @property
    def n_m(self):
        return self.e0.shape[1]

    @classmethod
    def hold(cls, t_ns, e):
        """No servo action (zero gains) at e (n_m,): only the feed-forward drives."""
        e = np.asarray(e, float)
        n = e.size
        return cls(t_ns, np.stack((e, e)), np.zeros((2, n)), np.zeros((n, n)), np.zeros((n, n)))

    def delta_u(self, e, e_dot):
        """The servo force -Kp (e - e0) - Kv (e_dot - e0_dot) at t_k (n_m,)."""
        return -(self.Kp @ (np.asarray(e, float) - self.e0[0])) - self.Kv @ (
            np.asarray(e_dot, float) - self.e0_dot[0])


class ServoLaw:
    """u(t, state) of eq. 19 over one period (the callable the integrator evaluates).

    Parameters
    ----------
    n_q, n_m : int
        Generalized coordinates (state [q, q_dot]) and actuators (the first n_m of q).
    dt : float
        Control period h (s).
    force_limit : ndarray (n_m,)
        |u_i| <= limit_i (inf for none).
    """

    def __init__(self, n_q, n_m, dt, force_limit):
        self.n_q, self.n_m, self.h = n_q, n_m, float(dt)
        self.force_limit = np.asarray(force_limit, float)
        self._limited = bool(np.any(np.isfinite(self.force_limit)))
        self.cmd = None
        self.saturated = False

    def set(self, cmd, u0_start, u0_end):
        """Use ``cmd`` with feed-forward u0 (n_m,) at t_k and t_{k+1}; resets ``saturated``."""
        if cmd.n_m != self.n_m:
            raise ValueError(f"servo command for {cmd.n_m} actuators, the model has {self.n_m}")
        self.cmd = cmd
        self.t0 = to_s(cmd.t_ns)
        self.u0a = np.asarray(u0_start, float)
        self.du0 = np.asarray(u0_end, float) - self.u0a
        self.saturated = False

    def __call__(self, t, y):
        c, n, m = self.cmd, self.n_q, self.n_m
        s = min(max((t - self.t0) / self.h, 0.0), 1.0)
        e0 = _hermite(c.e0[0], c.e0[1], c.e0_dot[0], c.e0_dot[1], self.h, s)
        v0 = c.e0_dot[0] + s * (c.e0_dot[1] - c.e0_dot[0])
        u = self.u0a + s * self.du0 - c.Kp @ (y[:m] - e0) - c.Kv @ (y[n:n + m] - v0)
        if self._limited:
            uc = np.clip(u, -self.force_limit, self.force_limit)
            if np.any(uc != u):
                self.saturated = True
            return uc
        return u
