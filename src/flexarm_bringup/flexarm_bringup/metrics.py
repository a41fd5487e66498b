"""Figures of merit of a closed-loop run, from its recorded data (ROS-free).

A run is reduced to a :class:`RunData` (one row per control period), read
back from the bag (:meth:`RunData.from_bag`, the truth of a ``flexarm run``)
or taken from the in-process loop (:meth:`RunData.from_history`, used by
``flexarm study``). :func:`run_metrics` then computes, with these definitions:

tip error
    ``|p_WT(t) - y0(t)|``: measured tip against the nominal rigid-link tip y0
    of INVDYN (m). It includes the static sag of the flexible arm (about 1 mm
    here), so it does not go to zero.
static target, static tip error
    ``y_s(t)``: the tip of STATIC at the nominal actuator coordinates e0(t),
    i.e. where the flexible arm would hang at rest there (quasi-static
    target); ``|p_WT - y_s|`` is the tip error that control can remove. At B
    (after the motion) y_s is the static-deflection position that the tip
    must end at.
settling time
    The earliest time after which the static tip error stays within
    ``band_m`` (default 1 mm) up to the end of the run (s from the start).
    ``None`` if the run ends outside the band.
tracking error
    ``max |p_WT - y_s|`` from ``track_from_s`` (default 0.5 s, the end of
    the paper's acceleration phase, by when the initial disturbance has died
    out) to the end: the path error of the motion itself;
    ``max_actuator_tracking_error`` is ``max |e - e0|`` over the same window.
    The tip error splits exactly into an actuator part and a deflection part,
    ``p - y_s = (F(e) - F(e0)) + ((p - F(e)) - (y_s - y0))`` with F the
    rigid-link tip (KIN at eps = 0): ``tip_error_from_actuators_m`` and
    ``tip_error_from_deflection_m`` are the maxima of the two over the window
    (what collocated feedback can see, and the elastic deflection beyond the
    static sag, which it cannot).
residual vibration at B
    RMS over the last ``window_s`` (default 0.5 s) of the run of
    ``|p_WT - p_rest|``, the tip deviation from its final static position
    p_rest (STATIC at the final measured actuator coordinates, where the arm
    comes to rest; it differs from y_s(B) by the final actuator error, which
    is reported separately); ``vibration_tail_start_m`` is the same RMS over
    the first ``window_s`` after the motion ends, so that the two show whether
    the vibration decays.
final actuator error
    ``max_i |e_i - e0_i|`` at the last sample (m or rad).
peak force
    ``max_t |u_i(t)|`` per actuator (N or N m), the applied actuator forces.

:func:`disturbance_tip_deviation` gives the tip deviation that the initial
actuator disturbance causes (KIN, rigid links), for comparison with the
paper's. The sampled-loop stability is :mod:`flexarm_bringup.stability`, what a
run writes and prints :mod:`flexarm_bringup.outputs`.
"""
import numpy as np

from flexarm_model import Kinematics, static_equilibrium
from flexarm_model.timebase import NS_PER_S

#: The paper's tip deviation for its initial disturbances (m): dx, dy, dz.
PAPER_TIP_DEVIATION_M = (-0.098, -0.0022, -0.033)


class RunData:
    """Time histories of a closed-loop run on common sample times.

    Attributes
    ----------
    t : ndarray (N,)
        Time (s).
    names : list of str
        Actuator names (n_m).
    flexible_names : list of str
        Flexible coordinate names (n_eps).
    e, e_dot, u : ndarray (N, n_m)
        Measured actuator coordinates (m, rad), rates and applied forces (N, N m).
    eps, eps_dot : ndarray (N, n_eps)
        Flexible deformations (m or rad) and their rates.
    e0, e0_dot, u0 : ndarray (N, n_m)
        The plan: nominal actuator coordinates, rates and feed-forward forces.
    p : ndarray (N, 3)
        Measured tip (m).
    y0 : ndarray (N, 3)
        Nominal rigid-link tip (m).
    """

    def __init__(self, t, names, flexible_names, e, e_dot, u, eps, eps_dot, e0, e0_dot, u0,
                 p, y0):
        self.t = np.asarray(t, float)
        self.names, self.flexible_names = list(names), list(flexible_names)
        self.e, self.e_dot, self.u = (np.asarray(a, float) for a in (e, e_dot, u))
        self.eps, self.eps_dot = (np.asarray(a, float) for a in (eps, eps_dot))
        self.e0, self.e0_dot, self.u0 = (np.asarray(a, float) for a in (e0, e0_dot, u0))
        self.p, self.y0 = np.asarray(p, float), np.asarray(y0, float)
        N = self.t.shape[0]
        if N < 2:
            raise ValueError(f"a run needs at least 2 samples, got {N}")
        for key in ("e", "e_dot", "u", "e0", "e0_dot", "u0"):
            if getattr(self, key).shape != (N, len(self.names)):
                raise ValueError(f"{key} has shape {getattr(self, key).shape}, expected "
                                 f"({N}, {len(self.names)})")
        for key in ("p", "y0"):
            if getattr(self, key).shape != (N, 3):
                raise ValueError(f"{key} has shape {getattr(self, key).shape}, expected ({N}, 3)")

    @property
    def n(self):
        return self.t.shape[0]

    @classmethod
    def from_history(cls, hist, table, true=False):
        """From an in-process :class:`~flexarm_bringup.closed_loop.LoopHistory` and its plan
        (``true``: the plant's own q and tip, without the sensor noise)."""
        n_m = table.n_m
        if true:
            q, q_dot, p = hist.q_true, hist.q_dot_true, hist.p_true
        else:
            q, q_dot, p = hist.q, hist.q_dot, hist.p_WT
        sp = [table.sample(int(t)) for t in hist.t_ns]
        e0 = np.array([s.e for s in sp])
        y0 = np.array([s.y0 if s.y0 is not None else np.full(3, np.nan) for s in sp])
        names = list(hist.names)
        return cls(hist.t_ns / NS_PER_S, names[:n_m], names[n_m:], q[:, :n_m],
                   q_dot[:, :n_m], hist.effort[:, :n_m], q[:, n_m:],
                   q_dot[:, n_m:], e0, np.array([s.e_dot for s in sp]),
                   np.array([s.u0 for s in sp]), p, y0)

    @classmethod
    def from_bag(cls, path, namespace="flexarm"):
        """Read a ``flexarm run`` bag back (rosbags) and join the topics on their stamps.

        Uses ``joint_states`` (e, eps, efforts), ``setpoint`` (e0, e0_dot, u0),
        ``tip`` and ``nominal_tip``; samples present in all four are kept.
        """
        from .bagio import read_bag
        data = read_bag(path)
        ns = "/" + namespace.strip("/")
        try:
            js = data.joint[f"{ns}/joint_states"]
            sp = data.joint[f"{ns}/setpoint"]
            tip = data.point[f"{ns}/tip"]
            y0 = data.point[f"{ns}/nominal_tip"]
        except KeyError as exc:
            raise ValueError(f"bag {path} lacks topic {exc.args[0]}; topics: "
                             f"{', '.join(sorted(data.counts))}") from None
        t_ns = np.intersect1d(np.intersect1d(js.t_ns, sp.t_ns), np.intersect1d(tip.t_ns,
                                                                                 y0.t_ns))
        if t_ns.size < 2:
            raise ValueError(f"bag {path}: fewer than 2 samples common to joint_states, "
                             f"setpoint, tip and nominal_tip")

        def rows(series):
            # first occurrence of each stamp (a stamp is published once)
            idx = np.searchsorted(series.t_ns, t_ns)
            return idx
        names = list(sp.names)
        col = [js.names.index(n) for n in names]
        flex = [i for i, n in enumerate(js.names) if n not in names]
        i_js, i_sp, i_tip, i_y0 = rows(js), rows(sp), rows(tip), rows(y0)
        P, V, F = js.position[i_js], js.velocity[i_js], js.effort[i_js]
        return cls(t_ns / NS_PER_S, names, [js.names[i] for i in flex], P[:, col], V[:, col],
                   F[:, col], P[:, flex], V[:, flex], sp.position[i_sp], sp.velocity[i_sp],
                   sp.effort[i_sp], tip.p[i_tip], y0.p[i_y0])


# ---------------------------------------------------------------------- static target
def static_tip(mech, e_m, output="tip", eps0=None, dyn=None):
    """Tip position (3,) of STATIC at actuator coordinates e_m, and the flexible q there."""
    st = static_equilibrium(mech, e_m=np.asarray(e_m, float), eps0=eps0, dyn=dyn)
    p = np.zeros(3)
    pos = np.asarray(mech.output_position(st.x, output), float)
    p[:pos.size] = pos
    return p, st.q[mech.n_m:]


def static_target(mech, t, e0, every_s=0.025, output="tip"):
    """Quasi-static tip target y_s(t) (N, 3): STATIC at e0(t).

    y_s = F(e0) + s(e0): the rigid-link tip F (KIN at eps = 0) at every
    sample, plus the static sag s = y_s - F from STATIC every ``every_s``
    seconds (and at the last sample), interpolated linearly. The sag changes
    slowly along a smooth motion, so the interpolation is accurate to well
    under a micrometre at the 25 ms default (the tip itself moves tens of mm
    in that time, which is why the position is not interpolated).
    """
    t = np.asarray(t, float)
    e0 = np.asarray(e0, float)
    F = _rigid_tips(mech, e0, output)
    if mech.n_eps == 0:
        return F
    k = np.unique(np.concatenate((np.searchsorted(t, np.arange(t[0], t[-1], every_s)),
                                  [len(t) - 1])))
    from flexarm_model import Dynamics
    dyn = Dynamics(mech)
    sag, eps, last_e, last_s = [], None, None, None
    for i in k:
        if last_e is not None and np.array_equal(e0[i], last_e):
            sag.append(last_s)
            continue
        p, eps = static_tip(mech, e0[i], output, eps0=eps, dyn=dyn)
        last_e, last_s = e0[i], p - F[i]
        sag.append(last_s)
    sag = np.array(sag)
    return F + np.stack([np.interp(t, t[k], sag[:, j]) for j in range(3)], axis=1)


def _rigid_tips(mech, e, output):
    """Rigid-link tips (N, 3): KIN at q = (e_i, 0) for each row of e (N, n_m)."""
    kin = Kinematics(mech)
    out = np.zeros((len(e), 3))
    q = np.zeros(mech.n_q)
    for i, ei in enumerate(e):
        q[:mech.n_m] = ei
        pos = mech.output_position(kin.solve(q.copy(), second=False).x, output)
        out[i, :len(pos)] = pos
    return out


# ---------------------------------------------------------------------- metrics
def settling_time(t, err, band):
    """Earliest time after which ``err`` stays within ``band`` to the end (None if it ends
    outside). ``t`` and ``err`` (N,); returns a time from ``t``."""
    err = np.asarray(err, float)
    outside = np.flatnonzero(~(err <= band))
    if outside.size == 0:
        return float(t[0])
    k = outside[-1] + 1
    return float(t[k]) if k < len(t) else None


def rms(x):
    """Root mean square of the rows' norms (x (N, d) or (N,))."""
    x = np.asarray(x, float)
    if x.ndim == 2:
        x = np.linalg.norm(x, axis=1)
    return float(np.sqrt(np.mean(x ** 2))) if x.size else None


def run_metrics(data, mech, motion_end_s, band_m=1e-3, window_s=0.5, y_s=None,
                track_from_s=0.5):
    """The figures of merit of a run (see the module docstring for the definitions).

    Parameters
    ----------
    data : RunData
    mech : Mechanism
        The plant (for STATIC).
    motion_end_s : float
        End of the planned motion (s); the rest of the run is the tail at B.
    band_m : float
        Settling band of the static tip error (m).
    window_s : float
        Window of the residual vibration RMS (s).
    y_s : ndarray (N, 3), optional
        Quasi-static target (computed with :func:`static_target` if not given).
    track_from_s : float
        Start of the window of the tracking error (s).

    Returns
    -------
    dict
    """
    t = data.t
    if y_s is None:
        y_s = static_target(mech, t, data.e0)
    err = np.linalg.norm(data.p - data.y0, axis=1)
    err_s = np.linalg.norm(data.p - y_s, axis=1)
    de = data.e - data.e0
    out = {
        "max_tip_error_m": float(err.max()),
        "final_tip_error_m": float(err[-1]),
        "t_max_tip_error_s": float(t[int(err.argmax())]),
        "initial_tip_error_m": float(err[0]),
        "max_static_tip_error_m": float(err_s.max()),
        "final_static_tip_error_m": float(err_s[-1]),
        "settling_band_m": float(band_m),
        "settling_time_s": settling_time(t, err_s, band_m),
        "max_tracking_error_m": (float(err_s[t >= track_from_s].max())
                                 if np.any(t >= track_from_s) else None),
        "tracking_from_s": float(track_from_s),
        "max_actuator_tracking_error": (float(np.abs(de[t >= track_from_s]).max())
                                        if np.any(t >= track_from_s) else None),
        "final_actuator_error": float(np.abs(de[-1]).max()),
        "final_actuator_errors": dict(zip(data.names, de[-1].tolist())),
        "max_actuator_error": float(np.abs(de).max()),
        "peak_force": dict(zip(data.names, np.abs(data.u).max(axis=0).tolist())),
        "final_tip_m": data.p[-1].tolist(),
        "static_tip_B_m": y_s[-1].tolist(),
        "static_sag_B_m": float(np.linalg.norm(y_s[-1] - data.y0[-1])),
        "motion_end_s": float(motion_end_s),
        "vibration_window_s": float(window_s),
    }
    if data.eps.shape[1]:
        out["peak_deflection"] = dict(zip(data.flexible_names,
                                          np.abs(data.eps).max(axis=0).tolist()))
    tail = t > motion_end_s
    if mech.n_eps:
        p_rest = static_tip(mech, data.e[-1])[0]
    else:
        p_rest = _rigid_tips(mech, data.e[-1:], "tip")[0]
    out["rest_tip_m"] = p_rest.tolist()
    dev_B = data.p - p_rest
    last = t >= t[-1] - window_s + 1e-12
    first = tail & (t <= motion_end_s + window_s)
    out["residual_vibration_m"] = rms(dev_B[last & tail]) if np.any(last & tail) else None
    out["vibration_tail_start_m"] = rms(dev_B[first]) if np.any(first) else None
    out["tail_s"] = float(t[-1] - motion_end_s)
    w = t >= track_from_s
    if np.any(w):
        F_e = _rigid_tips(mech, data.e[w], "tip")
        part_e = np.linalg.norm(F_e - data.y0[w], axis=1)
        part_d = np.linalg.norm((data.p[w] - F_e) - (y_s[w] - data.y0[w]), axis=1)
        out["tip_error_from_actuators_m"] = float(part_e.max())
        out["tip_error_from_deflection_m"] = float(part_d.max())
    return out


def disturbance_tip_deviation(mech, e_start, disturbance, output="tip"):
    """Tip deviation (3,) caused by an actuator disturbance de at the start (rigid links).

    KIN at q = (e_start + de, 0) minus KIN at q = (e_start, 0): the paper's
    "tip deviation" of its initial disturbances (m). Also returns the same
    with the flexible arm in static equilibrium at both configurations.

    Returns
    -------
    dict with ``rigid_m`` (3,), ``static_m`` (3,), ``paper_m`` (3,)
    """
    e_start = np.asarray(e_start, float)
    d = np.asarray(disturbance, float)
    kin = Kinematics(mech)

    def tip(e):
        q = np.zeros(mech.n_q)
        q[:mech.n_m] = e
        p = np.zeros(3)
        pos = mech.output_position(kin.solve(q, second=False).x, output)
        p[:len(pos)] = pos
        return p
    rigid = tip(e_start + d) - tip(e_start)
    if mech.n_eps:
        static = static_tip(mech, e_start + d, output)[0] - static_tip(mech, e_start, output)[0]
    else:
        static = rigid
    return {"rigid_m": rigid.tolist(), "static_m": static.tolist(),
            "paper_m": list(PAPER_TIP_DEVIATION_M), "disturbance": d.tolist()}
