"""INVDYN: rigid-link inverse kinematics and inverse dynamics against closed forms."""
import numpy as np
import pytest

from flexarm_model import Dynamics, TrajectoryError, simulate
from flexarm_model.invdyn import (inverse_kinematics, invdyn_actuators, plan_actuators,
                                  plan_path, plan_task)
from flexarm_model.trajectory import StraightLine, TrapezoidalProfile

from linear_models import G, planar_pendulum, planar_two_link

#: closed-form comparisons: KIN converges to 1e-11 m, so u0 agrees to ~1e-10 relative
TOL_U = 1e-9


def two_link_closed_form(e, ed, edd, L1=1.0, L2=0.8, rhoA1=3.0, rhoA2=2.0, m_tip=1.5, g=G):
    """Lagrange equations of a planar two-link arm of uniform rods with a tip mass.

    Link 1: mass m1 = rhoA1 L1, moment about the shoulder J1 = m1 L1^2/3, first
    moment s1 = m1 L1/2. Link 2 with the tip mass: mass mb = rhoA2 L2 + m_tip, first
    moment about the elbow s2 = rhoA2 L2^2/2 + m_tip L2, moment J2 = rhoA2 L2^3/3 + m_tip L2^2.
    Angles e1 absolute from +x, e2 relative; gravity -y (e.g. Spong, Hutchinson and
    Vidyasagar, Robot Modeling and Control, 2006, sec. 7.3, with rods instead of points):

    tau1 = (J1 + mb L1^2 + J2 + 2 L1 s2 c2) e1_dd + (J2 + L1 s2 c2) e2_dd
           - L1 s2 s2_(2 e1_dot e2_dot + e2_dot^2) + g ((s1 + mb L1) cos e1 + s2 cos(e1 + e2))
    tau2 = (J2 + L1 s2 c2) e1_dd + J2 e2_dd + L1 s2 sin e2 e1_dot^2 + g s2 cos(e1 + e2)
    """
    m1 = rhoA1 * L1
    J1, s1 = m1 * L1 ** 2 / 3, m1 * L1 / 2
    mb = rhoA2 * L2 + m_tip
    s2 = rhoA2 * L2 ** 2 / 2 + m_tip * L2
    J2 = rhoA2 * L2 ** 3 / 3 + m_tip * L2 ** 2
    e1, e2 = e[..., 0], e[..., 1]
    d1, d2 = ed[..., 0], ed[..., 1]
    a1, a2 = edd[..., 0], edd[..., 1]
    c2, sn2 = np.cos(e2), np.sin(e2)
    M11 = J1 + mb * L1 ** 2 + J2 + 2 * L1 * s2 * c2
    M12 = J2 + L1 * s2 * c2
    tau1 = (M11 * a1 + M12 * a2 - L1 * s2 * sn2 * (2 * d1 * d2 + d2 ** 2)
            + g * ((s1 + mb * L1) * np.cos(e1) + s2 * np.cos(e1 + e2)))
    tau2 = M12 * a1 + J2 * a2 + L1 * s2 * sn2 * d1 ** 2 + g * s2 * np.cos(e1 + e2)
    return np.stack([tau1, tau2], axis=-1)


def two_link_tip(e, ed, edd, L1=1.0, L2=0.8):
    """Forward kinematics p, p_dot, p_dd of the two-link arm (closed form)."""
    e1, e12 = e[..., 0], e[..., 0] + e[..., 1]
    w1, w12 = ed[..., 0], ed[..., 0] + ed[..., 1]
    a1, a12 = edd[..., 0], edd[..., 0] + edd[..., 1]
    p = np.stack([L1 * np.cos(e1) + L2 * np.cos(e12), L1 * np.sin(e1) + L2 * np.sin(e12)], -1)
    pd = np.stack([-L1 * np.sin(e1) * w1 - L2 * np.sin(e12) * w12,
                   L1 * np.cos(e1) * w1 + L2 * np.cos(e12) * w12], -1)
    pdd = np.stack([-L1 * (np.cos(e1) * w1 ** 2 + np.sin(e1) * a1)
                    - L2 * (np.cos(e12) * w12 ** 2 + np.sin(e12) * a12),
                    L1 * (-np.sin(e1) * w1 ** 2 + np.cos(e1) * a1)
                    + L2 * (-np.sin(e12) * w12 ** 2 + np.cos(e12) * a12)], -1)
    return p, pd, pdd


A_TWO, B_TWO = np.array([1.2, 0.5]), np.array([0.3, 1.2])
PROFILE = TrapezoidalProfile(1.0, 0.3)


@pytest.fixture(scope="module")
def two_link_plan():
    mech = planar_two_link()
    return mech, plan_path(mech, StraightLine(A_TWO, B_TWO, PROFILE), 1.0, 0.004,
                           e_guess=(0.3, 1.0))


def test_pendulum_u0_closed_form():
    """u0 of a rigid pendulum (rod plus tip mass) equals I_O th_dd + (m L + rhoA L^2/2) g cos th.

    Reference: Lagrange's equation for a physical pendulum; I_O = m L^2 + rhoA L^3 / 3.
    """
    L, m, rhoA = 0.8, 2.0, 1.5
    mech = planar_pendulum(L=L, m_tip=m, rhoA=rhoA)

    def motion(t):
        return (np.array([0.3 * np.sin(3 * t) - 1.0]), np.array([0.9 * np.cos(3 * t)]),
                np.array([-2.7 * np.sin(3 * t)]))

    plan = plan_actuators(mech, motion, 2.0, 0.01)
    th, thd, thdd = plan.e[:, 0], plan.e_dot[:, 0], plan.e_dd[:, 0]
    I_O = m * L ** 2 + rhoA * L ** 3 / 3
    u_ref = I_O * thdd + (m * L + rhoA * L ** 2 / 2) * G * np.cos(th)
    np.testing.assert_allclose(plan.u0[:, 0], u_ref, rtol=TOL_U, atol=TOL_U * np.abs(u_ref).max())
    np.testing.assert_allclose(plan.y0, L * np.stack([np.cos(th), np.sin(th)], -1), atol=1e-10)
    np.testing.assert_allclose(plan.y0_dot, L * thd[:, None] * np.stack([-np.sin(th), np.cos(th)], -1),
                               atol=1e-10)


def test_two_link_path_and_u0_closed_form(two_link_plan):
    """Tip path prescribed: the actuator motion reproduces p, p_dot, p_dd of the path (closed-form
    forward kinematics) and u0 matches the Lagrange equations to 1e-9."""
    mech, plan = two_link_plan
    p, pd, pdd = two_link_tip(plan.e, plan.e_dot, plan.e_dd)
    ref = np.array([StraightLine(A_TWO, B_TWO, PROFILE)(t) for t in plan.t])
    np.testing.assert_allclose(p, ref[:, 0], atol=1e-10)
    np.testing.assert_allclose(pd, ref[:, 1], atol=1e-9)
    np.testing.assert_allclose(pdd, ref[:, 2], atol=1e-8)
    np.testing.assert_allclose(plan.y0, ref[:, 0], atol=1e-10)
    np.testing.assert_allclose(plan.y0_dot, ref[:, 1], atol=1e-9)
    u_ref = two_link_closed_form(plan.e, plan.e_dot, plan.e_dd)
    np.testing.assert_allclose(plan.u0, u_ref, rtol=TOL_U, atol=TOL_U * np.abs(u_ref).max())
    # the functional form agrees with the plan
    u0, y0 = invdyn_actuators(mech, plan.e, plan.e_dot, plan.e_dd)
    np.testing.assert_allclose(u0, plan.u0, rtol=1e-10, atol=1e-10)  # KIN converges to 1e-11


def test_plan_sample_is_exact_between_samples(two_link_plan):
    """Plan.sample re-evaluates the path exactly off the grid, and clamps at the ends at rest."""
    mech, plan = two_link_plan
    path = StraightLine(A_TWO, B_TWO, PROFILE)
    for t in (0.0013, 0.3, 0.5017, 0.9991):
        e, ed, edd, u0, y0 = plan.sample(t)
        p, pd, pdd = two_link_tip(e, ed, edd)
        np.testing.assert_allclose(p, path(t)[0], atol=1e-10)
        np.testing.assert_allclose(pd, path(t)[1], atol=1e-9)
        np.testing.assert_allclose(pdd, path(t)[2], atol=1e-8)
        np.testing.assert_allclose(u0, two_link_closed_form(e, ed, edd), rtol=TOL_U, atol=1e-8)
    e, ed, edd, u0, y0 = plan.sample(5.0)
    np.testing.assert_allclose(y0, B_TWO, atol=1e-10)
    assert not ed.any() and not edd.any()
    np.testing.assert_allclose(u0, two_link_closed_form(e, ed, edd), rtol=TOL_U, atol=1e-8)


def test_feedforward_reproduces_motion(two_link_plan):
    """Feeding u0(t) to DYN (rigid links) reproduces the planned tip motion: drift < 1e-6 m.

    The open-loop arm is unstable under gravity, so this checks u0 at every time,
    not only on the grid. Integrated piecewise between the profile's corners where u0 jumps.
    """
    mech, plan = two_link_plan
    dyn = Dynamics(mech)
    u = lambda t, y: plan.sample(t)[3]  # noqa: E731
    state = plan.state(0)
    worst = 0.0
    corners = PROFILE.breakpoints()
    for t0, t1 in zip(corners[:-1], corners[1:]):
        t_eval = np.linspace(t0, t1, 9)
        res = simulate(dyn, t1, state, u=u, method="DOP853", rtol=1e-11, atol=1e-12, t0=t0,
                       t_eval=t_eval)
        assert res.success
        for tk, qk in zip(res.t, res.q):
            x = dyn.kin.solve(qk).x
            worst = max(worst, float(np.linalg.norm(mech.output_position(x, "tip")
                                                    - plan.sample(tk)[4])))
        state = np.concatenate((res.q[-1], res.q_dot[-1]))
    assert worst < 1e-6


def test_inverse_kinematics_round_trip():
    mech = planar_two_link()
    e = inverse_kinematics(mech, (0.9, 0.7), e_guess=(0.2, 1.2))
    p, _, _ = two_link_tip(e, np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(p, (0.9, 0.7), atol=1e-10)


@pytest.mark.parametrize("A, B, match", [
    ((1.5, 1.0), (1.2, -2.0), r"not reachable at t = 0\.7\d+ s"),                 # |B| > L1 + L2
    ((0.8, 0.6), (-0.8, -0.6), r"singular configuration at t = 0\.5000 s"),      # through the base
    ((1.5, 0.5), (2.5, -0.5), r"not reachable at t = 0\.5020 s .*boundary of its workspace at "
                              r"t = 0\.5000 s"),                               # leaves at (2, 0)
])
def test_bad_paths(A, B, match):
    """Unreachable end point, a path through the base singularity (L1 = L2) and a path leaving
    the workspace through the stretched configuration at t = 0.5 s: TrajectoryError naming the
    first bad time and why, raised before any motion is returned."""
    mech = planar_two_link(L1=1.0, L2=1.0)
    e0 = inverse_kinematics(mech, A, e_guess=(0.3, 1.0))
    with pytest.raises(TrajectoryError, match=match):
        plan_path(mech, StraightLine(A, B, PROFILE), 1.0, 0.002, e_guess=e0)


def test_bad_plan_arguments():
    mech = planar_two_link()
    path = StraightLine(A_TWO, B_TWO, PROFILE)
    with pytest.raises(TrajectoryError, match="duration must be > 0"):
        plan_path(mech, path, 0.0, 0.01)
    with pytest.raises(TrajectoryError, match="dt must be > 0"):
        plan_path(mech, path, 1.0, 0.0)
    with pytest.raises(TrajectoryError, match="longer than half"):
        plan_task(mech, {"tip": "tip", "A": A_TWO, "B": B_TWO, "duration": 1.0, "t_acc": 0.7})
    with pytest.raises(TrajectoryError, match="lacks t_acc"):
        plan_task(mech, {"tip": "tip", "A": A_TWO, "B": B_TWO, "duration": 1.0})
    with pytest.raises(TrajectoryError, match="3 coordinates, expected 2"):
        plan_path(mech, StraightLine((1, 0, 0), (0, 1, 0), PROFILE), 1.0, 0.01)
    pend = planar_pendulum()
    with pytest.raises(TrajectoryError, match="as many actuators as tip coordinates"):
        plan_path(pend, path, 1.0, 0.01)


def test_plan_task_matches_plan_path(two_link_plan):
    mech, plan = two_link_plan
    task = {"tip": "tip", "A": A_TWO, "B": B_TWO, "duration": 1.0, "t_acc": 0.3,
            "e_guess": (0.3, 1.0)}
    p2 = plan_task(mech, task, dt=0.004)
    np.testing.assert_allclose(p2.u0, plan.u0, rtol=1e-12, atol=1e-10)


def test_plan_from_arrays_interpolates(two_link_plan):
    """A Plan built from sample arrays only (as a ROS node receives it) reproduces its samples
    exactly and interpolates between them (quintic Hermite in e, e_dot, e_dd) to within the
    interpolation error away from the profile's acceleration jumps."""
    from flexarm_model.invdyn import Plan
    mech, plan = two_link_plan
    bare = Plan(mech, plan.t, plan.e, plan.e_dot, plan.e_dd, plan.u0, plan.y0, plan.y0_dot, "tip")
    for k in (0, 17, 100, len(plan.t) - 1):
        e, ed, edd, u0, y0 = bare.sample(plan.t[k])
        np.testing.assert_allclose(e, plan.e[k], atol=1e-13)
        np.testing.assert_allclose(u0, plan.u0[k], rtol=1e-9, atol=1e-9)
    for t in (0.1013, 0.5017, 0.8991):
        exact, interp = plan.sample(t), bare.sample(t)
        np.testing.assert_allclose(interp[0], exact[0], atol=1e-9)    # e (rad)
        np.testing.assert_allclose(interp[3], exact[3], rtol=1e-5)    # u0
