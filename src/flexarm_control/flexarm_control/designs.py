"""State-feedback designs from the linearized models: discrete LQR and LQG (ROS-free).

The paper's state matrices (eq. 15-17) "can be used to develop and tune a
controller of any type". Besides the collocated PD of eq. 19-23
(:mod:`flexarm_control.core`) the controller offers two designs made with
python-control at every point of the gain schedule
(:class:`flexarm_model.schedule.GainSchedule`):

``lqr``
    Discrete-time LQR on the zero-order-hold discretization (``control.c2d``)
    of the linear model of each point, state x = [dq, dq_dot] (actuator and
    flexible coordinates and their rates, the full state the simulator
    publishes on joint_states), ``control.dlqr`` with

        J = sum_k x_k^T Q x_k + du_k^T R du_k,   Q = Q_x + C_tip^T W_tip C_tip,

    C_tip the tip rows of the output matrix (:meth:`LinearModel.output_matrix`),
    so a tip-error weight W_tip (1/m^2) penalizes the tip deviation
    DF_tip dq that the actuator and the elastic coordinates together cause.
    du_k = -K_i x_k with K_i of the point that holds at t_k (the same
    midpoint switching rule as the PD gains).
``lqg``
    The same regulator on the state estimate of a discrete Kalman filter
    (``control.dlqe``) from what a real arm measures: the actuator positions,
    their rates and, as an option, the tip position; process noise is a
    generalized force on every coordinate (covariance Q_N, N^2 or (N m)^2)
    and measurement noise has covariance R_N. The filter runs in the
    predictor-corrector form: x_post = x_prior + M (y - C x_prior),
    du = -K x_post, x_prior' = Ad x_post + Bd du, with M = P C^T (C P C^T + R_N)^-1
    from the stationary a-priori covariance P of ``dlqe``.

The nominal state. LINEAR linearizes about the rigid-link reference of
INVDYN (eps0 = 0), but the flexible arm cannot be at eps = 0 while it holds
itself up: under gravity it sags. The deviation the regulators act on is
taken from the quasi-static nominal instead:

    q_n(t) = (e0(t), eps_s(t)),   q_n_dot(t) = (e0_dot(t), eps_s_dot(t)),

with eps_s(t) the flexible coordinates of STATIC at the planned actuator
coordinates e0(t) (computed every ``every_s`` seconds and interpolated
linearly, as the metrics' static tip target y_s is) and eps_s_dot the slope
of that interpolant. At rest at B this is exactly where the arm must end, so
a regulator does not hold a steady force against the sag; the elastic
deflection under the inertial loads of the motion is a deviation it acts on.
The nominal tip (for the LQG tip measurement) is STATIC's tip, F(e0) + sag.

Stability. Every design is checked at every point: the spectral radius of
the sampled closed loop (plant and regulator, and for LQG the estimator too)
must be below 1, else :class:`DesignError` names the point and the reason
before a run starts.
"""
import numpy as np

#: Controller types of the controller node.
CONTROLLERS = ("pd", "lqr", "lqg", "servo")
#: Measurement groups an LQG design can use.
LQG_OUTPUTS = ("actuators", "actuator_rates", "tip")

#: Default weights (Bryson's rule: 1 / acceptable value^2).
DEFAULT_ACTUATOR_M = 1e-3      # acceptable actuator error (m or rad)
DEFAULT_FLEXIBLE_M = 1e-3      # acceptable elastic coordinate deviation (m or rad)
DEFAULT_ACTUATOR_RATE = 1e-1   # acceptable actuator rate error (m/s, rad/s)
DEFAULT_FLEXIBLE_RATE = 1e-2   # acceptable elastic rate (m/s, rad/s)
DEFAULT_FORCE_N = 1e2          # correction force scale (N or N m) of R
DEFAULT_TIP_M = 1e-4           # acceptable tip error (m), for the tip weight
DEFAULT_PROCESS_N = 10.0       # generalized force noise std (N or N m)
DEFAULT_POS_NOISE = 1e-6       # actuator position noise std (m, rad)
DEFAULT_RATE_NOISE = 1e-4      # actuator rate noise std (m/s, rad/s)
DEFAULT_TIP_NOISE = 1e-4       # tip position noise std (m)
#: A sampled loop counts as stable when its spectral radius is at most 1 - RADIUS_MARGIN
#: (a mode at 1 - 1e-12 is an undamped rigid-body mode that rounding made "stable").
RADIUS_MARGIN = 1e-6
#: STATIC of the nominal deflection every this many seconds (s).
NOMINAL_EVERY_S = 0.025


class DesignError(ValueError):
    """A controller setting or design that cannot be used (the message names the parameter)."""


# ---------------------------------------------------------------------------- weights
def weight_matrix(name, values, n, definite=False, what=""):
    """A symmetric weight from a parameter value: n entries (diagonal) or n*n (row-major).

    Parameters
    ----------
    name : str
        Parameter name (for the error message).
    values : sequence of float or ndarray
        Empty: None (use the default).
    n : int
        Size of the matrix.
    definite : bool
        Require positive definite (else positive semidefinite).

    Raises
    ------
    DesignError
        Wrong size, not finite, not symmetric, not (semi)definite.
    """
    a = np.asarray(values if values is not None else [], float)
    if a.size == 0:
        return None
    if a.ndim == 2 and a.shape != (n, n):
        raise DesignError(f"{name}: shape {a.shape}, expected ({n}, {n}){what}")
    a = a.reshape(-1)
    if not np.all(np.isfinite(a)):
        raise DesignError(f"{name}: entries must be finite, got {a.tolist()}")
    if a.size == n:
        W = np.diag(a)
    elif a.size == n * n:
        W = a.reshape(n, n)
    else:
        raise DesignError(f"{name}: {a.size} entries, expected {n} (the diagonal) or "
                          f"{n * n} (a {n} x {n} matrix, row-major){what}")
    scale = max(float(np.abs(W).max()), 1e-300)
    if not np.allclose(W, W.T, rtol=0, atol=1e-12 * scale):
        i, j = np.unravel_index(int(np.argmax(np.abs(W - W.T))), W.shape)
        raise DesignError(f"{name}: not symmetric (entry [{i}, {j}] = {W[i, j]:g} but "
                          f"[{j}, {i}] = {W[j, i]:g})")
    W = 0.5 * (W + W.T)
    lam = float(np.linalg.eigvalsh(W).min())
    if definite and not lam > 1e-12 * scale:
        raise DesignError(f"{name}: must be positive definite, smallest eigenvalue {lam:.3g}")
    if not definite and lam < -1e-12 * scale:
        raise DesignError(f"{name}: must be positive semidefinite, smallest eigenvalue "
                          f"{lam:.3g}")
    return W


class Settings:
    """Validated settings of a state-feedback design (the node's parameters).

    Parameters
    ----------
    controller : {'pd', 'lqr', 'lqg', 'servo'}
    n_q, n_m, n_tip : int
        Sizes: generalized coordinates, actuators, tip components.
    lqr_q : sequence, empty for the default
        State weight Q_x (2 n_q entries or (2 n_q)^2), state [dq, dq_dot].
    lqr_r : sequence
        Input weight R (n_m or n_m^2), positive definite.
    lqr_tip : sequence
        Tip-error weight W_tip (n_tip or n_tip^2, 1/m^2); zeros for none.
    lqg_outputs : sequence of str
        Measured groups, of :data:`LQG_OUTPUTS`; must contain 'actuators'.
    lqg_process_noise : sequence
        Q_N (n_q or n_q^2): covariance of a generalized force on every coordinate.
    lqg_sensor_noise : sequence
        R_N (n_y or n_y^2), positive definite; n_y from lqg_outputs.
    """

    def __init__(self, controller="pd", n_q=0, n_m=0, n_tip=0, lqr_q=(), lqr_r=(),
                 lqr_tip=(), lqg_outputs=("actuators", "actuator_rates"),
                 lqg_process_noise=(), lqg_sensor_noise=()):
        if controller not in CONTROLLERS:
            raise DesignError(f"controller: unknown controller {controller!r}; valid: "
                              f"{', '.join(CONTROLLERS)}")
        self.controller = controller
        self.n_q, self.n_m, self.n_tip = int(n_q), int(n_m), int(n_tip)
        n, m = 2 * self.n_q, self.n_m
        Q = weight_matrix("lqr_q", lqr_q, n, what=" (state [dq, dq_dot])")
        if Q is None:
            d = np.concatenate((np.full(m, DEFAULT_ACTUATOR_M ** -2),
                                np.full(self.n_q - m, DEFAULT_FLEXIBLE_M ** -2),
                                np.full(m, DEFAULT_ACTUATOR_RATE ** -2),
                                np.full(self.n_q - m, DEFAULT_FLEXIBLE_RATE ** -2)))
            Q = np.diag(d)
        R = weight_matrix("lqr_r", lqr_r, m, definite=True, what=" (actuators)")
        if R is None:
            R = np.eye(m) * DEFAULT_FORCE_N ** -2
        W = None
        if self.n_tip:
            W = weight_matrix("lqr_tip", lqr_tip, self.n_tip, what=" (tip x, y, z)")
        elif np.asarray(lqr_tip, float).size and np.any(np.asarray(lqr_tip, float)):
            raise DesignError("lqr_tip: the model has no output 'tip' to weight")
        if W is None:
            W = np.eye(self.n_tip) * DEFAULT_TIP_M ** -2
        self.Q, self.R, self.W_tip = Q, R, W
        outs = [str(o) for o in lqg_outputs]
        bad = [o for o in outs if o not in LQG_OUTPUTS]
        if bad:
            raise DesignError(f"lqg_outputs: unknown measurement {bad[0]!r}; valid: "
                              f"{', '.join(LQG_OUTPUTS)}")
        if len(set(outs)) != len(outs):
            raise DesignError(f"lqg_outputs: a measurement is named twice: {outs}")
        if controller == "lqg" and "actuators" not in outs:
            raise DesignError(f"lqg_outputs: lqg needs the actuator positions ('actuators'), "
                              f"got {outs}: without them the actuator coordinates are not "
                              f"observable")
        if "tip" in outs and not self.n_tip:
            raise DesignError("lqg_outputs: 'tip' is measured but the model has no output 'tip'")
        self.outputs = tuple(o for o in LQG_OUTPUTS if o in outs)   # canonical order
        QN = weight_matrix("lqg_process_noise", lqg_process_noise, self.n_q,
                           what=" (a generalized force on every coordinate)")
        self.QN = QN if QN is not None else np.eye(self.n_q) * DEFAULT_PROCESS_N ** 2
        ny = self.n_y
        RN = weight_matrix("lqg_sensor_noise", lqg_sensor_noise, ny, definite=True,
                           what=f" (measurements {', '.join(self.outputs)})")
        if RN is None:
            sig = {"actuators": DEFAULT_POS_NOISE, "actuator_rates": DEFAULT_RATE_NOISE,
                   "tip": DEFAULT_TIP_NOISE}
            RN = np.diag(np.concatenate([np.full(self._size(o), sig[o] ** 2)
                                         for o in self.outputs]))
        self.RN = RN

    def _size(self, o):
        return self.n_tip if o == "tip" else self.n_m

    @property
    def n_y(self):
        return sum(self._size(o) for o in self.outputs)

    def describe(self):
        """JSON-ready summary of the weights."""
        d = {"controller": self.controller, "lqr_q_diag": np.diag(self.Q).tolist(),
             "lqr_r_diag": np.diag(self.R).tolist(), "lqr_tip_diag": np.diag(self.W_tip).tolist()}
        if self.controller == "lqg":
            d.update(lqg_outputs=list(self.outputs),
                     lqg_process_noise_diag=np.diag(self.QN).tolist(),
                     lqg_sensor_noise_diag=np.diag(self.RN).tolist())
        return d


def settings_for(mech, controller="pd", **kw):
    """:class:`Settings` sized for a mechanism (tip components from its 'tip' output)."""
    n_tip = len(mech.nodes[mech.outputs["tip"]].index) if "tip" in mech.outputs else 0
    return Settings(controller, mech.n_q, mech.n_m, n_tip, **kw)


# ---------------------------------------------------------------------------- designs
def measurement_matrix(model, outputs):
    """C (n_y, 2 n_q) of the measured groups (actuator positions, actuator rates, tip)."""
    n, m = model.n_q, model.n_m
    rows = []
    for o in outputs:
        if o == "actuators":
            rows.append(np.hstack((np.eye(n)[:m], np.zeros((m, n)))))
        elif o == "actuator_rates":
            rows.append(np.hstack((np.zeros((m, n)), np.eye(n)[:m])))
        else:
            C, _ = model.output_matrix(("tip",))
            rows.append(C)
    return np.vstack(rows)


def discretize(model, h):
    """ZOH discretization (control.c2d) of eq. 15 with du and a generalized force w.

    Returns (Ad, Bd, Gd): x' = Ad x + Bd du + Gd w, w a force on every coordinate.
    """
    import control
    A, B = model.matrices(True)
    n = model.n_q
    Bw = np.zeros((2 * n, n))
    Bw[n:] = np.linalg.inv(model.M0)
    sys = control.ss(A, np.hstack((B, Bw)), np.eye(2 * n), np.zeros((2 * n, B.shape[1] + n)))
    sysd = control.c2d(sys, h, method="zoh")
    Bd = np.asarray(sysd.B)
    return np.asarray(sysd.A), Bd[:, :model.n_m], Bd[:, model.n_m:]


class Design:
    """LQR or LQG gains at every point of a schedule.

    Attributes
    ----------
    controller : str
    K : ndarray (n, n_m, 2 n_q)
        Regulator gains (du = -K x).
    Ad, Bd : ndarray (n, 2 n_q, 2 n_q), (n, 2 n_q, n_m)
    C, M : ndarray (n, n_y, 2 n_q), (n, 2 n_q, n_y) or None
        LQG: measurement matrix and Kalman innovation gain.
    radius : ndarray (n,)
        Spectral radius of the sampled closed loop at each point.
    estimator_radius : ndarray (n,) or None
    settings : Settings
    """

    def __init__(self, controller, K, Ad, Bd, C, M, radius, estimator_radius, settings, h):
        self.controller, self.K, self.Ad, self.Bd = controller, K, Ad, Bd
        self.C, self.M, self.radius = C, M, radius
        self.estimator_radius, self.settings, self.h = estimator_radius, settings, h


def design(schedule, h, settings):
    """LQR (and for 'lqg' the Kalman filter) at every schedule point; checks stability.

    Parameters
    ----------
    schedule : GainSchedule
        Linear models at the linearization points.
    h : float
        Control period (s).
    settings : Settings

    Raises
    ------
    DesignError
        No stabilizing solution, or a closed loop with spectral radius >= 1,
        at some point (named with its time).
    """
    import control
    s = settings
    K, Ads, Bds, Cs, Ms, rad, erad = [], [], [], [], [], [], []
    for i, lm in enumerate(schedule.models):
        where = f"at schedule point {i} (t = {schedule.t_points[i]:.4g} s)"
        Ad, Bd, Gd = discretize(lm, h)
        Q = s.Q
        if s.n_tip:
            Ct, _ = lm.output_matrix(("tip",))
            Q = Q + Ct.T @ s.W_tip @ Ct
            Q = 0.5 * (Q + Q.T)
        try:
            Ki, _, E = control.dlqr(Ad, Bd, Q, s.R)
        except Exception as exc:  # noqa: BLE001 - python-control/scipy: no stabilizing solution
            raise DesignError(f"lqr_q/lqr_r: no stabilizing LQR solution {where}: "
                              f"{_first_line(exc)}") from None
        Ki = np.asarray(Ki)
        Acl = Ad - Bd @ Ki
        r = float(np.abs(np.linalg.eigvals(Acl)).max())
        if not (np.isfinite(r) and r <= 1.0 - RADIUS_MARGIN):
            raise DesignError(f"lqr_q/lqr_r: the LQR loop is not asymptotically stable {where}: "
                              f"spectral radius {r:.9g} (must be below 1 - {RADIUS_MARGIN:g})")
        Ci = Mi = None
        if s.controller == "lqg":
            Ci = measurement_matrix(lm, s.outputs)
            try:
                _, P, _ = control.dlqe(Ad, Gd, Ci, s.QN, s.RN)
            except Exception as exc:  # noqa: BLE001
                raise DesignError(f"lqg_process_noise/lqg_sensor_noise: no stabilizing Kalman "
                                  f"filter {where}: {_first_line(exc)}") from None
            P = np.asarray(P)
            S = Ci @ P @ Ci.T + s.RN
            Mi = np.linalg.solve(S.T, (P @ Ci.T).T).T
            # estimator error e_post' = (I - M C) Ad e_post; closed loop of plant + filter
            Aest = (np.eye(len(Ad)) - Mi @ Ci) @ Ad
            er = float(np.abs(np.linalg.eigvals(Aest)).max())
            nx = len(Ad)
            # states (x, xhat_prior): du = -K (xhat + M (C x - C xhat))
            KM = Ki @ Mi @ Ci
            big = np.block([[Ad - Bd @ KM, -Bd @ (Ki - KM)],
                            [Ad @ Mi @ Ci - Bd @ KM, Ad - Ad @ Mi @ Ci - Bd @ (Ki - KM)]])
            r = float(np.abs(np.linalg.eigvals(big)).max())
            if not (np.isfinite(r) and max(r, er) <= 1.0 - RADIUS_MARGIN):
                raise DesignError(f"lqg_process_noise/lqg_sensor_noise: the LQG loop is not "
                                  f"asymptotically stable {where}: spectral radius "
                                  f"{max(r, er):.9g} (must be below 1 - {RADIUS_MARGIN:g})")
            del nx
            erad.append(er)
        K.append(Ki)
        Ads.append(Ad)
        Bds.append(Bd)
        Cs.append(Ci)
        Ms.append(Mi)
        rad.append(r)
    lqg = s.controller == "lqg"
    return Design(s.controller, np.array(K), np.array(Ads), np.array(Bds),
                  np.array(Cs) if lqg else None, np.array(Ms) if lqg else None,
                  np.array(rad), np.array(erad) if lqg else None, s, h)


def _first_line(exc):
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


# ---------------------------------------------------------------------------- nominal
class Nominal:
    """Quasi-static nominal state at the plan's samples (see the module docstring).

    Attributes
    ----------
    t_ns : ndarray (N,) int
        The plan's sample times.
    eps, eps_dot : ndarray (N, n_eps)
        STATIC flexible coordinates at e0(t) (interpolated) and their slope.
    tip : ndarray (N, 3)
        STATIC tip at e0(t): rigid-link tip F(e0) plus the interpolated sag (m).
    """

    def __init__(self, mech, table, every_s=NOMINAL_EVERY_S, output="tip"):
        from flexarm_model import Kinematics, static_equilibrium, Dynamics
        self.t_ns = np.asarray(table.t_ns)
        t = self.t_ns / 1e9
        e0 = np.asarray(table.e, float)
        n_m = mech.n_m
        N = len(t)
        k = np.unique(np.concatenate((np.searchsorted(t, np.arange(t[0], t[-1], every_s)),
                                      [N - 1])))
        dyn = Dynamics(mech)
        kin = Kinematics(mech)
        has_tip = output in mech.outputs
        eps_k, sag_k, guess = [], [], None
        for i in k:
            st = static_equilibrium(mech, e_m=e0[i], eps0=guess, dyn=dyn)
            guess = st.q[n_m:]
            eps_k.append(guess.copy())
            if has_tip:
                q = np.zeros(mech.n_q)
                q[:n_m] = e0[i]
                xr = kin.solve(q, second=False, positions_only=True).x
                sag_k.append(_tip(mech, st.x, output) - _tip(mech, xr, output))
        eps_k = np.array(eps_k).reshape(len(k), mech.n_eps)
        tk = t[k]
        self.eps = np.stack([np.interp(t, tk, eps_k[:, j]) for j in range(mech.n_eps)], axis=1) \
            if mech.n_eps else np.zeros((N, 0))
        slope = np.zeros((N, mech.n_eps))
        if len(k) > 1 and mech.n_eps:
            seg = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(k) - 2)
            d = (eps_k[1:] - eps_k[:-1]) / (tk[1:] - tk[:-1])[:, None]
            slope = d[seg]
            slope[t >= tk[-1]] = 0.0
        self.eps_dot = slope
        self.tip = np.zeros((N, 3))
        if has_tip:
            sag_k = np.array(sag_k)
            for i in range(N):
                q = np.zeros(mech.n_q)
                q[:n_m] = e0[i]
                self.tip[i] = _tip(mech, kin.solve(q, second=False, positions_only=True).x,
                                   output)
            self.tip += np.stack([np.interp(t, tk, sag_k[:, j]) for j in range(3)], axis=1)

    def index(self, t_ns):
        k = int(np.searchsorted(self.t_ns, int(t_ns), side="right")) - 1
        return min(max(k, 0), len(self.t_ns) - 1)


def _tip(mech, x, output):
    p = np.zeros(3)
    pos = np.asarray(mech.output_position(x, output), float)
    p[:pos.size] = pos
    return p


# ---------------------------------------------------------------------------- cores
class LQRCore:
    """``du = -K_i x``, x = [q - q_n(t), q_dot - q_n_dot(t)] from the full measured state.

    Parameters
    ----------
    table : PlanTable
    schedule : GainSchedule (for the switching rule ``index(t)``)
    design : Design
    nominal : Nominal
    """

    uses = "state"

    def __init__(self, table, schedule, design, nominal):
        self.table, self.schedule, self.design, self.nominal = table, schedule, design, nominal
        self.n_m = table.n_m
        self.n_q = design.K.shape[2] // 2
        self._x = np.zeros(2 * self.n_q)

    def deviation(self, t_ns, q, q_dot):
        sp = self.table.sample(t_ns)
        k = self.nominal.index(t_ns)
        m, n = self.n_m, self.n_q
        x = self._x
        x[:m] = np.asarray(q[:m], float) - sp.e
        x[m:n] = np.asarray(q[m:], float) - self.nominal.eps[k]
        x[n:n + m] = np.asarray(q_dot[:m], float) - sp.e_dot
        x[n + m:] = np.asarray(q_dot[m:], float) - self.nominal.eps_dot[k]
        return x

    def delta_u_meas(self, t_ns, q, q_dot, p_WT=None):
        """du (n_m,) for the measurement at ``t_ns`` (ns)."""
        i = self.schedule.index(t_ns / 1e9)
        return -(self.design.K[i] @ self.deviation(t_ns, q, q_dot))


class LQGCore(LQRCore):
    """LQR on the Kalman estimate from the actuator positions, rates and optionally the tip.

    Stateful: x_prior carries over between calls (and across schedule
    switches: the state coordinates are the same at every point). At the first
    measurement the prior takes the measured actuator deviations (positions and,
    if measured, rates) and zero elastic deviation, so that an initial actuator
    disturbance is not a huge innovation.
    """

    uses = "measurements"

    def __init__(self, table, schedule, design, nominal):
        super().__init__(table, schedule, design, nominal)
        self.outputs = design.settings.outputs
        self.x_prior = None
        self.x_post = np.zeros(2 * self.n_q)

    def measured(self, t_ns, q, q_dot, p_WT):
        """y - y_n: the measured deviations in the order of the design's outputs."""
        sp = self.table.sample(t_ns)
        parts = []
        for o in self.outputs:
            if o == "actuators":
                parts.append(np.asarray(q[:self.n_m], float) - sp.e)
            elif o == "actuator_rates":
                parts.append(np.asarray(q_dot[:self.n_m], float) - sp.e_dot)
            else:
                k = self.nominal.index(t_ns)
                parts.append(np.asarray(p_WT, float)[:self.design.settings.n_tip]
                             - self.nominal.tip[k][:self.design.settings.n_tip])
        return np.concatenate(parts)

    def delta_u_meas(self, t_ns, q, q_dot, p_WT=None):
        """du (n_m,): filter update with this measurement, regulator, prediction."""
        d = self.design
        i = self.schedule.index(t_ns / 1e9)
        y = self.measured(t_ns, q, q_dot, p_WT)
        if self.x_prior is None:
            xp = np.zeros(2 * self.n_q)
            m, n = self.n_m, self.n_q
            xp[:m] = y[:m]
            if "actuator_rates" in self.outputs:
                xp[n:n + m] = y[m:2 * m]
        else:
            xp = self.x_prior
        self.x_post = xp + d.M[i] @ (y - d.C[i] @ xp)
        du = -(d.K[i] @ self.x_post)
        self.x_prior = d.Ad[i] @ self.x_post + d.Bd[i] @ du
        return du


def make_core(table, schedule, design, nominal):
    """The LQR or LQG core of a design."""
    cls = LQGCore if design.controller == "lqg" else LQRCore
    return cls(table, schedule, design, nominal)


__all__ = ["CONTROLLERS", "LQG_OUTPUTS", "DesignError", "Settings", "settings_for", "design",
           "Design", "Nominal", "LQRCore", "LQGCore", "make_core", "weight_matrix",
           "measurement_matrix", "discretize"]
