"""Mixed inputs (docs/formulation.md, DYN): a prescribed actuator coordinate and
a force-driven one in the same model.

Double pendulum (planar, rigid): the shoulder angle e1(t) is prescribed,
e1 = 0.4 sin(1.5 t) + 0.1 t; the elbow e2 is torque driven (u2 given). Then

* the simulated e1, e1_dot equal the prescription at every output time and the
  returned q_dd has e1_dd(t) (exact tracking);
* the free coordinate and the reaction torque u1 = ``dyn.input_forces`` follow
  the closed-form Lagrange equations (``modelkit.pendulum_inverse``): the row of
  e2 gives e2_dd, the row of e1 the torque;
* the force-driven model (nothing prescribed) given that torque u1 has the
  same accelerations, and a force-driven simulation with u1(t) reproduces the
  prescribed motion.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import CubicSpline

from flexarm_model import Dynamics, ModelError, simulate

from modelkit import pendulum_chain, pendulum_inverse

U2 = 0.15   # N m, constant elbow torque


def e1_of_t(t):
    """Prescribed shoulder angle (rad) and its first two derivatives."""
    return (0.4 * np.sin(1.5 * t) + 0.1 * t, 0.6 * np.cos(1.5 * t) + 0.1, -0.9 * np.sin(1.5 * t))


def _run_prescribed():
    M, p = pendulum_chain(2, False)
    dyn = Dynamics(M, prescribed={"e1": e1_of_t})
    t_eval = np.linspace(0.0, 2.0, 2001)
    state0 = np.array([0.0, 0.3, 0.0, -0.2])   # e1 entries are overwritten by the prescription
    res = simulate(dyn, 2.0, state0, u=np.array([0.0, U2]), method="DOP853", rtol=1e-11,
                   atol=1e-12, t_eval=t_eval)
    assert res.success, res.message
    return M, p, dyn, res


def test_prescribed_input_tracks_and_its_reaction_is_the_needed_torque():
    M, p, dyn, res = _run_prescribed()
    e, ed, _ = e1_of_t(res.t)
    assert_allclose(res.q[:, 0], e, rtol=0, atol=1e-14)
    assert_allclose(res.q_dot[:, 0], ed, rtol=0, atol=1e-14)
    assert np.ptp(res.q[:, 1]) > 0.3      # the free elbow really swings
    dyn_f = Dynamics(M)                    # the same model, all inputs force driven
    for k in range(0, len(res.t), 100):   # in time order: KIN predicts from its last solution
        t, q, qd = res.t[k], res.q[k].copy(), res.q_dot[k].copy()
        q_dd, T = dyn.accelerations(t, q, qd, np.array([123.0, U2]), return_terms=True)
        assert q_dd[0] == e1_of_t(t)[2]    # the prescribed acceleration, exactly
        u = dyn.input_forces(T, q_dd)
        u_ref = pendulum_inverse(p, q, qd, q_dd)
        assert_allclose(u, u_ref, rtol=0, atol=1e-9 * max(1.0, np.abs(u_ref).max()))
        assert_allclose(u[1], U2, rtol=0, atol=1e-9)   # the free joint's torque is the given one
        assert_allclose(dyn_f.accelerations(t, q.copy(), qd.copy(), u), q_dd,
                        rtol=0, atol=1e-9 * max(1.0, np.abs(q_dd).max()))


def test_force_driven_simulation_with_the_reaction_reproduces_the_motion():
    """Simulate the force-driven model with u1(t) = the reaction of the prescribed
    run (cubic spline through 2001 samples; interpolation error ~ dt^4 |u''''| ~ 1e-12)
    from the same initial state: e1(t) follows the prescription to 1e-8 rad over 2 s
    (both runs integrate with rtol 1e-11; the spline adds ~1e-12 N m)."""
    M, p, dyn, res = _run_prescribed()
    u1 = []
    for t, q, qd in zip(res.t, res.q, res.q_dot):
        q_dd, T = dyn.accelerations(t, q.copy(), qd.copy(), np.array([0.0, U2]), return_terms=True)
        u1.append(dyn.input_forces(T, q_dd)[0])
    u1 = CubicSpline(res.t, u1)
    state0 = np.concatenate((res.q[0], res.q_dot[0]))
    res_f = simulate(Dynamics(M), 2.0, state0, u=lambda t, y: np.array([u1(t), U2]),
                     method="DOP853", rtol=1e-11, atol=1e-12, t_eval=res.t)
    assert res_f.success, res_f.message
    assert_allclose(res_f.q[:, 0], e1_of_t(res.t)[0], rtol=0, atol=1e-8)
    assert_allclose(res_f.q[:, 1], res.q[:, 1], rtol=0, atol=1e-8)


def test_prescribing_an_unknown_actuator_is_an_error():
    M, _ = pendulum_chain(2, False)
    with pytest.raises(ModelError, match="'e9' is not an actuator"):
        Dynamics(M, prescribed={"e9": e1_of_t})
