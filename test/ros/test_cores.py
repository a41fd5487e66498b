"""The ROS-free cores of the three nodes: plan table, plant stepping, PD law, in-process loop."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from flexarm_model.models import load_model
from flexarm_model.timebase import period_ns, to_ns, to_s
from flexarm_model.plan_table import PlanTable, plan_table
from flexarm_model.integrators import jacobian_fd
from flexarm_sim.core import SimCore, initial_state, stable_substeps, system_frequency_max

from conftest import FLEX2


@pytest.fixture(scope="module")
def mech():
    return load_model(FLEX2)


@pytest.fixture(scope="module")
def table(mech):
    return plan_table(mech, mech.task, period_ns(500.0))


def test_ns_round_trip_is_exact():
    """to_s(to_ns(k dt)) recovers the time and to_ns(to_s(n)) the integer, for a long run."""
    dt_ns = period_ns(500.0)
    assert dt_ns == 2_000_000
    for k in (0, 1, 7, 1234, 10**6):
        n = k * dt_ns
        assert to_ns(to_s(n)) == n
    with pytest.raises(ValueError, match="whole number of nanoseconds"):
        period_ns(3e8)
    with pytest.raises(ValueError, match="positive"):
        period_ns(0.0)


def test_plan_table_samples_rows_exactly_and_interpolates_a_cubic_exactly():
    """Cubic Hermite interpolation reproduces a cubic e(t) = t^3 (and e_dot = 3 t^2 from e_dd)
    exactly; at sample times the stored rows come back without arithmetic."""
    t_ns = np.array([0, 10_000_000, 30_000_000, 60_000_000])
    t = t_ns / 1e9
    e = np.stack([t ** 3, -2 * t ** 3], axis=1)
    e_dot = np.stack([3 * t ** 2, -6 * t ** 2], axis=1)
    e_dd = np.stack([6 * t, -12 * t], axis=1)
    u0 = np.stack([1 + t, 2 - t], axis=1)
    tab = PlanTable(["a", "b"], t_ns, e, e_dot, e_dd, u0)
    sp = tab.sample(30_000_000)
    assert_array_equal(sp.e, e[2])
    assert_array_equal(sp.u0, u0[2])
    for tq_ns in (3_000_000, 17_000_000, 45_500_000):
        tq = tq_ns / 1e9
        sp = tab.sample(tq_ns)
        assert_allclose(sp.e, [tq ** 3, -2 * tq ** 3], rtol=1e-12, atol=1e-15)
        assert_allclose(sp.e_dot, [3 * tq ** 2, -6 * tq ** 2], rtol=1e-12, atol=1e-15)
        assert_allclose(sp.u0, [1 + tq, 2 - tq], rtol=1e-12)
    # held at rest outside the table
    assert_array_equal(tab.sample(10**12).e, e[-1])
    assert_array_equal(tab.sample(-5).e, e[0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(t_ns=[0, 5, 5]), "strictly increasing"),
    (dict(e=np.zeros((3, 3))), r"plan e has shape \(3, 3\), expected \(3, 2\)"),
    (dict(u0=np.full((3, 2), np.nan)), "u0 has non-finite"),
    (dict(names=["a", "a"]), "not unique"),
])
def test_plan_table_rejects_bad_input(kwargs, match):
    args = dict(names=["a", "b"], t_ns=[0, 5, 9], e=np.zeros((3, 2)), e_dot=np.zeros((3, 2)),
                e_dd=np.zeros((3, 2)), u0=np.zeros((3, 2)))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        PlanTable(**args)


def test_plan_table_of_the_task(mech, table):
    """The planner samples the task every control period from A to B and ends with a rest
    row one period after the motion: e(B), zero rates, and the holding force, which
    balances gravity (the rigid-link eq. 13 residual at rest vanishes)."""
    from flexarm_model import Dynamics
    T = mech.task["duration"]
    assert table.names == tuple(mech.input_names)
    assert table.t_ns[0] == 0 and table.end_ns == to_ns(T) + 2_000_000
    assert_array_equal(np.diff(table.t_ns), 2_000_000)
    assert_allclose(table.y0[0, :2], mech.task["A"], atol=1e-9)
    assert_allclose(table.y0[-2:, :2], [mech.task["B"]] * 2, atol=1e-9)
    assert_allclose(table.e_dot[[0, -2, -1]], 0.0, atol=1e-12)    # at rest at A and B
    assert_array_equal(table.e[-1], table.e[-2])
    assert_array_equal(table.e_dd[-1], 0.0)
    assert np.abs(table.e_dd[-2]).max() > 1.0           # the profile's deceleration at T
    q = np.zeros(mech.n_q)
    q[:mech.n_m] = table.e[-1]
    h = Dynamics(mech).terms(q, np.zeros(mech.n_q)).h
    assert_allclose(table.u0[-1] + h[:mech.n_m], 0.0, atol=1e-9)


def test_system_frequency_bounds_the_constrained_ones(mech):
    """Freeing the actuators raises the frequencies (Rayleigh: a constraint lowers the top
    eigenvalue), so the RK4 substep sized from the free (system) modes is the safe one."""
    from flexarm_model import Dynamics
    from scipy.linalg import eigh
    dyn = Dynamics(mech)
    q = np.zeros(mech.n_q)
    T = dyn.terms(q.copy(), np.zeros(mech.n_q))
    ee = slice(mech.n_m, None)
    w_c = np.sqrt(eigh(mech.K_eps, T.Mbar[ee, ee], eigvals_only=True).max())
    w_s = system_frequency_max(dyn, q)
    assert w_s >= w_c * (1 - 1e-12)
    # the RK4 substep keeps h lambda inside RK4's stability region for every eigenvalue of
    # the linearized state equation, damping included
    n = stable_substeps(dyn, q, 0.002)
    y0 = np.zeros(2 * mech.n_q)
    f = lambda t, y: dyn.rhs(t, y)  # noqa: E731
    lam = np.linalg.eigvals(jacobian_fd(f, 0.0, y0, f(0.0, y0)))
    lam = lam[lam.real <= 1e-9 * np.abs(lam)]   # growing (physically unstable) motions excluded
    z = 0.002 / n * lam
    assert np.all(np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24) <= 1 + 1e-9)


def test_initial_state_is_equilibrium_at_the_disturbed_start(mech, table):
    """At rest, actuators at e0(0) + de, flexible coordinates in static equilibrium:
    the accelerations vanish under the holding forces."""
    from flexarm_model import Dynamics
    de = np.array([0.0, -0.005])
    state0, u_hold = initial_state(mech, table.e[0], de)
    assert_array_equal(state0[:mech.n_m], table.e[0] + de)
    assert_array_equal(state0[mech.n_q:], 0.0)
    qdd = Dynamics(mech).rhs(0.0, state0, u_hold)[mech.n_q:]
    assert_allclose(qdd, 0.0, atol=1e-7)
    with pytest.raises(ValueError, match="disturbance has shape"):
        initial_state(mech, table.e[0], [0.0])


def test_sim_core_is_deterministic_and_clips_to_the_force_limit(mech, table):
    state0, u_hold = initial_state(mech, table.e[0])
    a = SimCore(mech, 2_000_000, state0, u_hold)
    b = SimCore(mech, 2_000_000, state0, u_hold, force_limit=[np.inf, 0.01])
    u = np.array([u_hold[0], 5.0])
    for _ in range(3):
        a.advance(u)
    c = SimCore(mech, 2_000_000, state0, u_hold)
    for _ in range(3):
        c.advance(u)
    assert_array_equal(a.state, c.state)                  # same calls, same bits
    assert a.t_ns == 6_000_000 and a.k == 3
    applied = b.advance(u)
    assert_array_equal(applied, [u_hold[0], 0.01])
    assert b.saturated_steps == 1
    m = b.measure()
    assert_array_equal(m.effort[:2], applied)
    assert_allclose(m.effort[2:], mech.K_eps @ m.q[2:])
    with pytest.raises(ValueError, match="force_limit entries must be > 0"):
        b.set_force_limit([1.0, -1.0])
    with pytest.raises(ValueError, match="u is not finite"):
        b.advance([np.nan, 0.0])


def test_pd_law_opposes_the_error_and_the_loop_converges(mech, table):
    """du = -Kp de - Kv de_dot with Kp positive definite: a position error alone gets a
    correction against it (de . du < 0); the in-process loop from the paper-style
    disturbance brings the actuator error down by more than 10x over a 0.4 s tail."""
    from flexarm_bringup.closed_loop import LoopSetup
    setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=0.4, disturbance=[0.0, -0.005],
                      table=table)
    ctrl = setup.controller
    sp = table.sample(0)
    for de in ([1e-3, 0.0], [0.0, -2e-3], [1e-3, 1e-3]):
        du = ctrl.delta_u(0, sp.e + de, sp.e_dot)
        assert np.dot(de, du) < 0
    hist = setup.run()
    err0 = np.abs(hist.q[0, :2] - table.sample(hist.t_ns[0]).e).max()
    err_end = np.abs(hist.q[-1, :2] - table.sample(hist.t_ns[-1]).e).max()
    assert err0 == pytest.approx(0.005)
    assert err_end < err0 / 10
    assert len(hist.t_ns) == (table.end_ns + to_ns(0.4)) // 2_000_000 + 1
    # at rest at B the feedback is only what the static deflection asks for
    assert np.abs(hist.du[-1]).max() < 0.01 * np.abs(table.u0[-1]).max()
