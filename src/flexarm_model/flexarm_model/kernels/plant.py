"""The compiled plant: the state derivative [q_dot, q_dd] of eq. 13 with KIN warm-started
from the last solution, the inputs held and the drive profiles evaluated at t.
"""
import numpy as np

from .codes import kernel
from .drive_profiles import profile_eval
from .eom import accelerations_and_input_map, accelerations_from_kin
from .kin import KIN_OK, kinematics_kept_df
from .structs import KinWorkspace, Plant


# ---------------------------------------------------------------- compiled plant for TR-BDF2
PLANT_JUMP, PLANT_SLOW = 10, 11


@kernel(inline=True)
def plant_rhs(t, y, u, ws, plant):
    """:func:`plant_rhs_map` without the input map."""
    return plant_rhs_map(t, y, u, ws, plant, np.empty((0, 0)), 0.0)


@kernel
def plant_rhs_map(t, y, u, ws, plant, mb, kept_df):
    """State derivative [q_dot, q_dd] at time t (s) with the KIN workspace ``ws``
    (:class:`.structs.KinWorkspace`) updated in place; ``plant`` is the constant data
    (:class:`.structs.Plant`), u the held input.

    Entries idx_p are prescribed actuators: their coordinates, rates and accelerations are
    the motion profiles at t (``plant.prof``, :class:`.structs.ProfileTable`, row k of the
    motion table for actuator idx_p[k], :func:`profile_eval`), whatever y
    holds there; f is zero at those entries (they are placeholders that the caller
    overwrites with the profile). The force profiles (row j for actuator idx_f[j]) are
    added to u.

    ``mb`` (n_q, n_m), or (0, 0) for none, receives d q_dd / d u of this evaluation
    (:func:`.eom.accelerations_and_input_map`).

    ``kept_df`` (m or rad; 0 for never): when no coordinate moved by more than that from
    the last solution in ``ws``, KIN keeps that solution's DF and factors of A
    (:func:`.kin.kinematics_kept_df`: one values pass checks the predictor; no Jacobian pass,
    factorization or solve for DF) and ``ws`` is left as it is, so the next call measures
    its move from the same solution. DF changes over such a move by about the move
    relative to itself, and f by as much. The TR-BDF2 stages pass their Newton iteration's
    absolute tolerance (:func:`.trbdf2.plant_newton`: a change the stage cannot resolve);
    everything that differentiates f (the finite-difference Jacobians) or needs the
    workspace at this q passes 0.

    Returns status (0, a KIN/mass status of :func:`.eom.rhs_accelerations`, or PLANT_JUMP
    when q is more than ``max_jump`` from the last solution) and f.
    """
    x_last, q_last, DF_last, e_last, fac, have = KinWorkspace(*ws)
    p = Plant(*plant)
    max_jump, idx_d, idx_p = p.max_jump, p.idx_d, p.idx_p
    n = q_last.shape[0]
    f = np.empty(2 * n)
    q = y[:n].copy()
    qd = y[n:].copy()
    kinds_m, par_m, kinds_f, par_f, idx_f, knots = p.prof
    qdd_p = np.empty(idx_p.shape[0])
    for k in range(idx_p.shape[0]):
        i = idx_p[k]
        q[i], qd[i], qdd_p[k] = profile_eval(kinds_m[k], par_m[k], knots, t)
    uu = u.copy()
    for j in range(idx_f.shape[0]):
        uu[idx_f[j]] += profile_eval(kinds_f[j], par_f[j], knots, t)[0]
    dq = q - q_last
    jump = 0.0
    for i in range(n):
        if not abs(dq[i]) <= jump:
            jump = abs(dq[i])
    if not jump <= max_jump:
        return PLANT_JUMP, f
    x = x_last + DF_last @ dq
    if kept_df > 0.0 and have[0] and jump <= kept_df:
        st, e, xd, z = kinematics_kept_df(x, q, qd, DF_last, p.kin, fac)
        if st == KIN_OK:
            ok, qdd = accelerations_from_kin(x, xd, DF_last, z, q, qd, uu, qdd_p, idx_d,
                                             idx_p, p.mass, mb)
            if ok:
                return 0, _state_rate(f, qd, qdd, idx_p)
        # the predictor is not a solution, or Mbar is not positive definite: in full
    status, it, res, worst, e, DF, qdd = accelerations_and_input_map(
        x, q, qd, uu, qdd_p, idx_d, idx_p, p.kin, fac, have[0], p.mass, mb)
    have[0] = False
    if status != KIN_OK:
        return status, f
    have[0] = True
    x_last[:] = x
    q_last[:] = q
    DF_last[:, :] = DF
    e_last[:] = e
    return 0, _state_rate(f, qd, qdd, idx_p)


@kernel(inline=True)
def _state_rate(f, qd, qdd, idx_p):
    """f = [q_dot, q_dd], zero at the prescribed entries idx_p (in place; returned)."""
    n = qd.shape[0]
    f[:n] = qd
    f[n:] = qdd
    for k in range(idx_p.shape[0]):
        f[idx_p[k]] = 0.0
        f[n + idx_p[k]] = 0.0
    return f
