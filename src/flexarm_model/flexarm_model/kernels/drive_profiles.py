"""Drive profiles: prescribed motion e(t) or force u(t) of the actuators
(:mod:`flexarm_model.profiles`), compiled so the plant evaluates them at every stage time.
"""
import numpy as np

from .codes import kernel


# ---------------------------------------------------------------- drive profiles
# Time functions of the actuators (flexarm_model.profiles): prescribed motion e(t) or force
# u(t), each a kind code and a parameter row; tables (a CSV file, the task's plan) are quintic
# Hermite segments through knot rows (t, value, rate, acceleration) of one shared array.
# profile_eval is the one statement of every profile formula: the Python Profile objects
# call it, and the compiled plant evaluates it at every stage time.
PROFILE_CONST, PROFILE_RAMP, PROFILE_CYCLOIDAL, PROFILE_SPIN_UP = 0, 1, 2, 3
PROFILE_TRAPEZOIDAL, PROFILE_TABLE = 4, 5
#: parameters per profile row
PROFILE_NPAR = 6


@kernel
def _hermite5_scalar(t0, t1, e0, v0, a0, e1, v1, a1, t):
    """Quintic Hermite through (value, rate, acceleration) at t0 and t1, at t (s)."""
    h = t1 - t0
    s = (t - t0) / h
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    b0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5
    b1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5
    b2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    b3 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5
    b4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5
    b5 = 0.5 * s3 - s4 + 0.5 * s5
    d0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4
    d1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4
    d2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4
    d3 = -d0
    d4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4
    d5 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4
    c0 = -60.0 * s + 180.0 * s2 - 120.0 * s3
    c1 = -36.0 * s + 96.0 * s2 - 60.0 * s3
    c2 = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3
    c3 = -c0
    c4 = -24.0 * s + 84.0 * s2 - 60.0 * s3
    c5 = 3.0 * s - 12.0 * s2 + 10.0 * s3
    p0, p1, p2, p3, p4, p5 = e0, v0 * h, a0 * h * h, e1, v1 * h, a1 * h * h
    e = b0 * p0 + b1 * p1 + b2 * p2 + b3 * p3 + b4 * p4 + b5 * p5
    ed = (d0 * p0 + d1 * p1 + d2 * p2 + d3 * p3 + d4 * p4 + d5 * p5) / h
    edd = (c0 * p0 + c1 * p1 + c2 * p2 + c3 * p3 + c4 * p4 + c5 * p5) / (h * h)
    return e, ed, edd


@kernel
def profile_eval(kind, par, knots, t):
    """Value, rate and acceleration of one drive profile at time t (s).

    Parameters
    ----------
    kind : int
        PROFILE_* code.
    par : ndarray (PROFILE_NPAR,)
        CONST (value); RAMP, CYCLOIDAL (start, end, t0, duration); SPIN_UP (omega, ts,
        start, t0); TRAPEZOIDAL (start, end, t0, duration, t_acc); TABLE (first knot row,
        number of knots).
    knots : ndarray (k, 4)
        Knot rows (t, value, rate, acceleration) of the TABLE profiles.

    The motions start at rest at ``start`` before t0. RAMP: linear to ``end`` over the
    duration. CYCLOIDAL: start + (end - start)(s - sin(2 pi s)/(2 pi)), s = (t - t0)/T.
    SPIN_UP (Kane, Ryan and Banerjee 1987): start + (omega/ts)(tau^2/2 + (ts/(2 pi))^2
    (cos(2 pi tau/ts) - 1)) for tau = t - t0 < ts, start + omega (tau - ts/2) after.
    TRAPEZOIDAL: constant acceleration for t_acc, constant rate, constant deceleration
    (docs/paper-arm.md, Fig. 5 of the paper). TABLE: quintic Hermite between knots
    (value, rate and acceleration continuous); beyond the ends the value continues with the
    end rate, acceleration zero.
    """
    if kind == PROFILE_CONST:
        return par[0], 0.0, 0.0
    if kind == PROFILE_RAMP or kind == PROFILE_CYCLOIDAL or kind == PROFILE_TRAPEZOIDAL:
        a, b, t0, T = par[0], par[1], par[2], par[3]
        d = b - a
        tau = t - t0
        if tau <= 0.0:
            return a, 0.0, 0.0
        if tau >= T:
            return b, 0.0, 0.0
        s = tau / T
        if kind == PROFILE_RAMP:
            return a + d * s, d / T, 0.0
        if kind == PROFILE_CYCLOIDAL:
            w = 2.0 * np.pi * s
            return (a + d * (s - np.sin(w) / (2.0 * np.pi)), d / T * (1.0 - np.cos(w)),
                    d / (T * T) * 2.0 * np.pi * np.sin(w))
        ta = par[4]
        v = d / (T - ta)
        acc = v / ta
        if tau < ta:
            return a + 0.5 * acc * tau * tau, acc * tau, acc
        if tau > T - ta:
            r = T - tau
            return b - 0.5 * acc * r * r, acc * r, -acc
        return a + v * (tau - 0.5 * ta), v, 0.0
    if kind == PROFILE_SPIN_UP:
        om, ts, a, t0 = par[0], par[1], par[2], par[3]
        tau = t - t0
        if tau <= 0.0:
            return a, 0.0, 0.0
        if tau < ts:
            w = 2.0 * np.pi * tau / ts
            c = ts / (2.0 * np.pi)
            return (a + om / ts * (0.5 * tau * tau + c * c * (np.cos(w) - 1.0)),
                    om / ts * (tau - c * np.sin(w)), om / ts * (1.0 - np.cos(w)))
        return a + om * (tau - 0.5 * ts), om, 0.0
    # PROFILE_TABLE
    k0 = int(par[0])
    m = int(par[1])
    last = k0 + m - 1
    if t < knots[k0, 0]:
        return knots[k0, 1] + knots[k0, 2] * (t - knots[k0, 0]), knots[k0, 2], 0.0
    if t > knots[last, 0]:
        return knots[last, 1] + knots[last, 2] * (t - knots[last, 0]), knots[last, 2], 0.0
    lo, hi = k0, last
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if knots[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    return _hermite5_scalar(knots[lo, 0], knots[hi, 0], knots[lo, 1], knots[lo, 2],
                            knots[lo, 3], knots[hi, 1], knots[hi, 2], knots[hi, 3], t)


@kernel
def profile_values(kinds, par, knots, t, out):
    """Every profile of a table at time t: out (n, 3) rows (value, rate, acceleration)."""
    for i in range(kinds.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = profile_eval(kinds[i], par[i], knots, t)
