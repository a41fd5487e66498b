"""The plan table the nodes exchange (flexarm_model.plan_table) and the integer-ns time base."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from flexarm_model.plan_table import PlanTable
from flexarm_model.timebase import period_ns, to_ns, to_s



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
