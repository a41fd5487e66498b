"""Message conversions: exact round trips and the reasons bad messages are dropped."""
import math

import pytest
from numpy.testing import assert_array_equal

pytest.importorskip("rclpy")
from sensor_msgs.msg import JointState  # noqa: E402

from flexarm_model.models import load_model  # noqa: E402
from flexarm_model.timebase import period_ns  # noqa: E402
from flexarm_model.plan_table import plan_table  # noqa: E402
from flexarm_ros.messages import (BadMessage, stamp_ns, table_from_trajectory,  # noqa: E402
                                  time_msg, trajectory_msg)
from flexarm_ros.joint_states import JointStateReader, delta_u_msg, parse_delta_u  # noqa: E402

from paths import FLEX2  # noqa: E402

ACT = ["e1", "e2"]
KNOWN = ACT + ["upper.bending_q", "fore.bending_q"]


@pytest.fixture(scope="module")
def table():
    mech = load_model(FLEX2)
    return plan_table(mech, mech.task, period_ns(500.0))


def test_trajectory_round_trip_is_bit_exact(table):
    """Table -> JointTrajectory -> table keeps every time (integer ns) and every float."""
    msg = trajectory_msg(table)
    assert msg.joint_names == ACT
    assert len(msg.points) == len(table.t_ns)
    p = msg.points[-2]
    assert list(p.effort) == table.u0[-2].tolist()
    back = table_from_trajectory(msg, ACT)
    assert_array_equal(back.t_ns, table.t_ns)
    for k in ("e", "e_dot", "e_dd", "u0"):
        assert_array_equal(getattr(back, k), getattr(table, k))


def test_time_messages_round_trip():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012):
        assert stamp_ns(time_msg(ns)) == ns


@pytest.mark.parametrize("mutate, match", [
    (lambda m: setattr(m, "joint_names", ["e2", "e1"]), "differ from the model's actuators"),
    (lambda m: setattr(m, "points", []), "no points"),
    (lambda m: setattr(m.points[3], "effort", [1.0]), "point 3: 1 effort, expected 2"),
    (lambda m: setattr(m.points[5], "time_from_start", m.points[4].time_from_start),
     "not strictly increasing"),
    (lambda m: setattr(m.points[2], "positions", [math.nan, 0.0]), "non-finite"),
])
def test_bad_trajectories_are_rejected_with_the_reason(table, mutate, match):
    msg = trajectory_msg(table)
    mutate(msg)
    with pytest.raises(BadMessage, match=match):
        table_from_trajectory(msg, ACT)


def test_delta_u_by_name_in_any_order():
    msg = delta_u_msg(["e2", "e1"], [2.0, 1.0], 4_000_000)
    t, du = parse_delta_u(msg, ACT)
    assert t == 4_000_000 and du.tolist() == [1.0, 2.0]
    msg.name = []
    assert parse_delta_u(msg, ACT)[1].tolist() == [2.0, 1.0]   # no names: model order


@pytest.mark.parametrize("names, effort, match", [
    (ACT, [1.0], "1 efforts, expected 2"),
    (ACT, [1.0, math.nan], r"effort\[1\] is nan"),
    (ACT, [math.inf, 0.0], r"effort\[0\] is inf"),
    (["e1", "bogus"], [1.0, 2.0], "unknown joints"),
    (["e1", "e1"], [1.0, 2.0], "twice"),
    (["e1"], [1.0, 2.0], "do not match"),
])
def test_bad_delta_u(names, effort, match):
    msg = JointState(name=names, effort=effort)
    with pytest.raises(BadMessage, match=match):
        parse_delta_u(msg, ACT)


def _js(names, pos, vel):
    m = JointState(name=names, position=pos, velocity=vel)
    m.header.stamp = time_msg(6_000_000)
    return m


def test_joint_state_reader_picks_actuators_by_name():
    r = JointStateReader(ACT, KNOWN)
    t, e, ed = r.read(_js(["fore.bending_q", "e2", "e1"], [9.0, 2.0, 1.0], [0.9, 0.2, 0.1]))
    assert t == 6_000_000 and e.tolist() == [1.0, 2.0] and ed.tolist() == [0.1, 0.2]


@pytest.mark.parametrize("names, pos, vel, match", [
    (["e1", "e2", "wrist"], [0.0] * 3, [0.0] * 3, "unknown joints"),
    (["e1"], [0.0], [0.0], r"lacks actuator joints \['e2'\]"),
    (ACT, [0.0, 0.0], [0.0], "must be equal"),
    (ACT, [math.nan, 0.0], [0.0, 0.0], "not finite"),
])
def test_bad_joint_states(names, pos, vel, match):
    with pytest.raises(BadMessage, match=match):
        JointStateReader(ACT, KNOWN).read(_js(names, pos, vel))
