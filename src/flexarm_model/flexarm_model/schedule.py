"""Piecewise-LTI gain schedule along a plan (paper eq. 19-23, docs/formulation.md).

Linearization times (the midpoint rule). The motion time T is divided into
n equal intervals and model i is linearized at the midpoint of interval i,

    t_i = (i - 1/2) T / n,   i = 1 ... n   (n = 1: t_1 = T / 2).

Model i holds on ((t_{i-1} + t_i)/2, (t_i + t_{i+1})/2), the paper's
switching rule; with midpoints this is exactly interval i,
[(i - 1) T / n, i T / n). Before 0 the first and after T the last model holds.

Gains (eq. 19-23): du = -Kp de - Kv de_dot with Kp = M0^ee Omega^2 and
Kv = 2 M0^ee beta Omega, Omega = diag(omega_i), beta = diag(beta_i), both
M0^ee and Omega taken at each linearization point.

Servo bandwidth per actuator. The paper sets omega_i = 0.5 (omega_1)_c, the
lowest constrained natural frequency "of the corresponding in-plane and
out-of-plane motion". We make "corresponding" operational with the modal
coupling of :meth:`LinearModel.modal_coupling`: c_ik, the fraction of
actuator i's effective mass carried by constrained mode k. Actuator i is
assigned the lowest constrained mode k with c_ik >= COUPLING_SHARE * sum_k c_ik,
i.e. the lowest mode that takes a non-negligible share of what that actuator
feels. For the paper's manipulator the in-plane modes couple only to the two
cylinders and the out-of-plane modes only to the base hinge, so this picks the
lowest in-plane mode for cylinders 1-2 and the lowest out-of-plane mode for
hinge 3. An actuator coupled to no flexible mode gets the lowest constrained
frequency overall.
"""
import numpy as np

from .defaults import BANDWIDTH_RATIO, BETA, N_POINTS
from .errors import ModelError
from .limits import MAX_LINEARIZATIONS
from .linear import linearize_plan

COUPLING_SHARE = 0.05
"""Share of an actuator's total modal coupling above which a mode 'corresponds' to it."""


def linearization_times(duration, n):
    """The paper's n linearization times by the midpoint rule: t_i = (i - 1/2) T / n (s).

    Parameters
    ----------
    duration : float
        Motion time T (s), > 0.
    n : int
        Number of points, >= 1 (paper: 13).

    Returns
    -------
    t : ndarray (n,)
    """
    T = float(duration)
    if not np.isfinite(T) or T <= 0:
        raise ValueError(f"duration must be > 0 s, got {duration!r}")
    if int(n) != n or not 1 <= n <= MAX_LINEARIZATIONS:
        raise ValueError(f"number of linearization points: expected an integer in "
                         f"[1, {MAX_LINEARIZATIONS}], got {n!r}")
    n = int(n)
    return (np.arange(1, n + 1) - 0.5) * T / n


def schedule_bounds(t_points, duration):
    """Switching times (n + 1,): 0, midpoints between consecutive t_i, T."""
    t = np.asarray(t_points, float)
    return np.concatenate(([0.0], 0.5 * (t[1:] + t[:-1]), [float(duration)]))


class GainSchedule:
    """Piecewise-LTI models and PD gains at n linearization points (eq. 19-23).

    Attributes
    ----------
    t_points : ndarray (n,)
        Linearization times (s).
    bounds : ndarray (n + 1,)
        Model i holds on [bounds[i], bounds[i+1]) (first and last extended).
    M0ee : ndarray (n, n_m, n_m)
        Actuator block of the mass matrix (kg, kg m, kg m^2).
    omega : ndarray (n, n_m)
        Servo bandwidths (rad/s).
    beta : ndarray (n_m,)
        Active damping ratios.
    Kp, Kv : ndarray (n, n_m, n_m)
        Position and rate gains (N/m ... and N s/m ...).
    lowest_constrained_hz : ndarray (n,)
        Lowest constrained natural frequency (Hz) at each point.
    constrained_hz : ndarray (n, n_eps)
    assigned_mode : ndarray (n, n_m) of int
        Index of the constrained mode that sets omega of each actuator.
    controllable : ndarray (n,) of bool
        Modal controllability of the flexible modes from the actuators at each
        point (:meth:`LinearModel.controllability`, the eq. 17 condition).
    min_modal_coupling : ndarray (n,)
        min over constrained modes k of max over actuators of c_ik (0: a flexible
        mode no actuator can reach).
    models : list of LinearModel
    actuator_names : list of str
    """

    def __init__(self, t_points, bounds, models, M0ee, omega, beta, Kp, Kv, constrained_hz,
                 assigned_mode, controllable, min_modal_coupling, actuator_names,
                 bandwidth_ratio):
        self.t_points, self.bounds, self.models = t_points, bounds, models
        self.M0ee, self.omega, self.beta, self.Kp, self.Kv = M0ee, omega, beta, Kp, Kv
        self.constrained_hz = constrained_hz
        self.lowest_constrained_hz = (constrained_hz[:, 0] if constrained_hz.shape[1]
                                      else np.full(len(t_points), np.nan))
        self.assigned_mode = assigned_mode
        self.controllable = controllable
        self.min_modal_coupling = min_modal_coupling
        self.actuator_names = list(actuator_names)
        self.bandwidth_ratio = bandwidth_ratio

    @property
    def n(self):
        return len(self.t_points)

    def index(self, t):
        """Index of the model that holds at time t (s)."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"time must be finite, got {t}")
        i = int(np.searchsorted(self.bounds, t, side="right")) - 1
        return min(max(i, 0), self.n - 1)

    def gains(self, t):
        """(Kp, Kv) at time t (s), each (n_m, n_m)."""
        i = self.index(t)
        return self.Kp[i], self.Kv[i]

    def model(self, t):
        """The LinearModel that holds at time t (s)."""
        return self.models[self.index(t)]


def assign_bandwidths(model, bandwidth_ratio=BANDWIDTH_RATIO, stiffness="total"):
    """Servo bandwidths omega_i (rad/s) of one model and the mode index behind each.

    See the module docstring for the rule.

    Returns
    -------
    omega : ndarray (n_m,)
    mode : ndarray (n_m,) of int
    freq_hz : ndarray (n_eps,)
        The constrained frequencies.
    """
    freq, _ = model.constrained_modes(stiffness)
    if freq.size == 0:
        raise ModelError("the model has no flexible degrees of freedom, so no constrained "
                         "natural frequency to set the servo bandwidths from; pass omega=")
    if freq[0] <= 0:
        raise ModelError(f"lowest constrained mode is statically unstable at t = {model.t} s "
                         f"(eigenvalue < 0): cannot set servo bandwidths")
    c = model.modal_coupling(stiffness)
    mode = np.zeros(model.n_m, dtype=int)
    for i in range(model.n_m):
        tot = c[i].sum()
        if tot > 1e-12:
            mode[i] = int(np.flatnonzero(c[i] >= COUPLING_SHARE * tot)[0])
    omega = bandwidth_ratio * 2 * np.pi * freq[mode]
    return omega, mode, freq


def gain_schedule(mech, plan, n_points=N_POINTS, beta=BETA, bandwidth_ratio=BANDWIDTH_RATIO,
                  omega=None,
                  full=True, stiffness="total"):
    """Linearize along a plan at the midpoint times and design the PD gains (eq. 19-23).

    Parameters
    ----------
    mech : Mechanism
    plan : PlanTable or Plan
        Rigid-link nominal: the plan table the nodes exchange
        (:class:`~flexarm_model.plan_table.PlanTable`, as the controller gets it) or an
        INVDYN :class:`~flexarm_model.invdyn.Plan`; anything with ``duration`` and
        ``nominal_actuators(t)``.
    n_points : int
        Number of linearization points (paper: 13).
    beta : float or array_like (n_m,)
        Active damping ratios (paper: 0.7 ... 0.9).
    bandwidth_ratio : float
        omega_i / (lowest corresponding constrained frequency) (paper: 0.5).
    omega : array_like (n_m,), optional
        Fixed servo bandwidths (rad/s) instead of the frequency rule (needed
        for a model without flexible DOFs).
    full : bool
        Linearize with C0, K0N, G0 (eq. 15) or without (eq. 17).
    stiffness : {'total', 'structural'}
        Stiffness of the constrained-mode analysis (see LinearModel.constrained_modes).

    Returns
    -------
    GainSchedule
    """
    n_m = mech.n_m
    beta = np.broadcast_to(np.asarray(beta, float), (n_m,)).copy()
    if not np.all(beta > 0) or not np.all(np.isfinite(beta)):
        raise ValueError(f"beta must be positive, got {beta}")
    if not bandwidth_ratio > 0:
        raise ValueError(f"bandwidth_ratio must be > 0, got {bandwidth_ratio}")
    if omega is not None:
        omega = np.broadcast_to(np.asarray(omega, float), (n_m,)).copy()
        if not np.all(omega > 0):
            raise ValueError(f"omega must be positive (rad/s), got {omega}")
    t_points = linearization_times(plan.duration, n_points)
    bounds = schedule_bounds(t_points, plan.duration)
    n = len(t_points)
    models, freqs = [], []
    M0ee, Om = np.zeros((n, n_m, n_m)), np.zeros((n, n_m))
    Kp, Kv = np.zeros((n, n_m, n_m)), np.zeros((n, n_m, n_m))
    modes = np.zeros((n, n_m), dtype=int)
    ctrl, mincpl = np.zeros(n, bool), np.zeros(n)
    for i, t in enumerate(t_points):
        lm = linearize_plan(mech, plan, t, full=full)
        models.append(lm)
        if omega is None:
            Om[i], modes[i], f = assign_bandwidths(lm, bandwidth_ratio, stiffness)
        else:
            Om[i], modes[i] = omega, -1
            f, _ = lm.constrained_modes(stiffness)
        freqs.append(f)
        M0ee[i] = lm.M0[:n_m, :n_m]
        Kp[i] = M0ee[i] @ np.diag(Om[i] ** 2)
        Kv[i] = 2.0 * M0ee[i] @ np.diag(beta * Om[i])
        ctrl[i], mincpl[i] = lm.controllability(stiffness)
    return GainSchedule(t_points, bounds, models, M0ee, Om, beta, Kp, Kv, np.array(freqs),
                        modes, ctrl, mincpl, mech.input_names, bandwidth_ratio)
