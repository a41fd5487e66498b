"""The sampled PD loop of the paper task in compiled code: the PD law (eq. 19), the
measurement and the plant's TR-BDF2 step for many control periods in one call.

:func:`pd_feedback` and :func:`elastic_effort` are the one spelling of the PD law and of the
reported elastic efforts; the Python cores (``flexarm_control.core.PDCore.delta_u``,
``flexarm_sim.core.SimCore.measure``) call them too, so a period run here and one run
through the cores (the ROS nodes' lock-step loop) give the same bits.
:func:`pd_loop_block` runs periods until one needs Python (see its return codes).
"""
import numpy as np

from .codes import kernel
from .kin import KIN_OK, kinematics_positions, unwrap_angles
from .trbdf2 import plant_trbdf2

#: :func:`pd_loop_block` return codes: the last measurement is at or after the end (done);
#: the iteration matrix is stale (the next step refreshes it in Python); the step's compiled
#: attempt failed (its result is returned for the Python step to go on from); the
#: measurement's KIN needs Python (continuation steps or a failure); u is not finite.
#: the step converged to a state that is not finite (the Python step splits it).
LOOP_DONE, LOOP_STALE, LOOP_STEP_FAILED, LOOP_MEASURE, LOOP_BAD_INPUT, LOOP_NOT_FINITE = range(6)


@kernel
def pd_feedback(Kp, Kv, e, e_dot, e0, e0_dot, du):
    """du = -Kp (e - e0) - Kv (e_dot - e0_dot) (paper eq. 19), written into du (n_m,).

    The differences are formed inside the products (n_m is the few actuators): nothing is
    allocated per control period."""
    n = du.shape[0]
    for i in range(n):
        a = 0.0
        b = 0.0
        for j in range(n):
            a += Kp[i, j] * (e[j] - e0[j])
            b += Kv[i, j] * (e_dot[j] - e0_dot[j])
        du[i] = -a - b


@kernel
def elastic_effort(K_eps, q, n_m, effort):
    """The flexible entries of a measurement's effort: sigma = K_eps eps with eps = q[n_m:],
    written into effort[n_m:]."""
    n_eps = K_eps.shape[0]
    for i in range(n_eps):
        acc = 0.0
        for j in range(n_eps):
            acc += K_eps[i, j] * q[n_m + j]
        effort[n_m + i] = acc


@kernel
def pd_loop_block(k0, t_s, t_ns, end_ns, rows, gidx, E0, E0d, U0, Kp, Kv, feedforward, limit,
                  limited, h, coef, Minv, eta_io, newton, refresh_iter, y, f_prev, use_prev,
                  carry, y_end, f_end, u_end, mb_end, u, f1, mb, ws, e_ref, plant, K_eps,
                  out_idx, km, max_jump, fac_out, have_out, e_out, x_out, ang_k, ang_from, Hq,
                  Hqd, Heff, Hp, Hdu, Hu, counts, first):
    """Control periods k0, k0 + 1, ... of the sampled PD loop until one needs Python.

    Period k starts from the measurement at t_k (row k of Hq, Hqd, Heff, Hp, written before)
    and does what ``flexarm_bringup.closed_loop.run_closed_loop`` does with a PDCore on its
    plan: du_k (:func:`pd_feedback`, setpoint row ``rows[k]`` of E0, E0d, gains
    ``Kp[gidx[k]]``, ``Kv[gidx[k]]``) into Hdu[k]; stop if t_ns[k] >= end_ns; u = U0[rows[k]]
    (if ``feedforward``) + du, clipped to +-limit (if ``limited``) into Hu[k]; the TR-BDF2
    step of ``TRBDF2._step_plant`` (:func:`.trbdf2.plant_trbdf2` with the f0 carry-over,
    the quadratic predictor term and the stale rule, the KIN workspace ``ws`` advanced in
    place and its angles made continuous against e_ref as ``Kinematics.restore`` does); the
    measurement at t_{k+1} (``SimCore.measure``: state, effort, the tip from
    :func:`.kin.kinematics_positions` against the plant's solution into x_out, e_out).

    Every array the Python objects keep (y, f_prev, y_end, f_end, u_end, mb_end, u, f1, mb,
    ws, e_ref, eta_io, fac_out, have_out, e_out, x_out) is updated in place as those objects
    would be after the same periods. ``counts`` (int64 (4,)): right-hand sides, saturated
    steps, whether the last step asked for a new iteration matrix, and whether the next step
    carries f0 over (set after each step). ``first`` (float (2,)) receives (carried, n_rhs) of a
    failed attempt.

    Returns
    -------
    code (LOOP_*), k (the period to go on with in Python: its measurement is in row k; for
    LOOP_MEASURE row k is still to be measured), and for LOOP_STEP_FAILED the failed
    attempt's status, y1, f0, its1, its2 (LOOP_NOT_FINITE: 0 and the step's y1, f0, its1,
    its2, its bookkeeping done; else 0, y, y, 0, 0)
    """
    n_m = u.shape[0]
    n = y.shape[0] // 2
    k = k0
    du = np.empty(n_m)
    uu = np.empty(n_m)
    while True:
        r = rows[k]
        g = gidx[k]
        pd_feedback(Kp[g], Kv[g], Hq[k, :n_m], Hqd[k, :n_m], E0[r], E0d[r], du)
        Hdu[k, :] = du
        if t_ns[k] >= end_ns:
            return LOOP_DONE, k, 0, y, y, 0, 0
        for i in range(n_m):
            v = du[i]
            if feedforward:
                v = U0[r, i] + du[i]
            uu[i] = v
        ok = True
        for i in range(n_m):
            if not np.isfinite(uu[i]):
                ok = False
        if not ok:
            return LOOP_BAD_INPUT, k, 0, y, y, 0, 0
        sat = False
        if limited:
            for i in range(n_m):
                c = min(max(uu[i], -limit[i]), limit[i])
                if c != uu[i]:
                    sat = True
                uu[i] = c
        u[:] = uu
        t = t_s[k]
        st, y1, f0, n_rhs, its1, its2, carried = plant_trbdf2(
            t, y, f_end, False, h, coef, Minv, eta_io, f_prev, use_prev, newton, u, ws, plant,
            f1, mb, carry, y_end, u_end, mb_end)
        x_last, q_last, DF_last, e_last, fac, have = ws
        if st != 0:
            # the Python step goes on from this attempt (its right-hand sides are counted
            # there, its KIN workspace is committed there)
            first[0] = 1.0 if carried else 0.0
            first[1] = n_rhs
            return LOOP_STEP_FAILED, k, st, y1, f0, its1, its2
        counts[0] += n_rhs
        unwrap_angles(e_last, q_last, e_ref, ang_k, ang_from)
        e_ref[:] = e_last
        stale = (its1 > refresh_iter) or (its2 > refresh_iter)
        counts[2] = 1 if stale else 0
        f_prev[:] = f0
        use_prev = True
        y_end[:] = y1
        f_end[:] = f1
        u_end[:] = u
        mb_end[:, :] = mb
        t_end = t + h
        carry = abs(t_s[k + 1] - t_end) <= 1e-9 * h
        counts[3] = 1 if carry else 0
        for i in range(2 * n):
            if not np.isfinite(y1[i]):
                return LOOP_NOT_FINITE, k, 0, y1, f0, its1, its2
        if sat:
            counts[1] += 1
        Hu[k, :] = u
        y[:] = y1
        k += 1
        # the measurement at t_k
        Hq[k, :] = y[:n]
        Hqd[k, :] = y[n:]
        Heff[k, :n_m] = u
        elastic_effort(K_eps, Hq[k], n_m, Heff[k])
        status, it, res, worst, x = kinematics_positions(
            x_last, q_last, DF_last, max_jump, Hq[k], km, fac_out, have_out[0], e_out, e_last,
            ang_k, ang_from)
        if status != KIN_OK:
            return LOOP_MEASURE, k, 0, y, y, 0, 0
        have_out[0] = have_out[0] or it > 0
        x_out[:] = x
        Hp[k, :] = 0.0
        for i in range(out_idx.shape[0]):
            Hp[k, i] = x[out_idx[i]]
        if stale:
            return LOOP_STALE, k, 0, y, y, 0, 0
