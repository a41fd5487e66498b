"""Malformed messages on every subscribed topic of the three nodes, run as separate processes
(issue 9, "Must show": the node fuzz).

Topics and what is sent (a fixed table of cases plus seeded random ones; FLEXARM_FUZZ_N
sets how many random ones per topic, default 20):

* ``delta_u`` (sim): wrong effort counts, NaN and inf, unknown, repeated or too few names,
  an empty message, undecodable bytes -> ``dropped`` on sim_status; mid-run, du stamped
  before the start (stamps out of order) -> ``stale``.
* ``joint_states`` (controller): wrong array lengths, NaN and inf in the actuator entries,
  unknown or repeated names, missing actuators, an empty message, undecodable bytes ->
  ``joint_states_dropped``; measurements older than the last one -> answered and counted
  (``joint_states_out_of_order``).
* ``trajectory`` (sim and controller): wrong joint names, no points, wrong lengths, NaN ->
  ``trajectories_dropped`` / ``trajectory_dropped``; a valid second plan mid-run ->
  ``trajectories_ignored`` / ``trajectory_ignored``.
* ``/clock`` (planner): undecodable bytes -> ``clock_dropped``; times out of order ->
  answered and counted (``clock_out_of_order``).

Every node keeps running, the lock-step run ends ``done`` with the tip equal bit for bit to
the in-process loop (nothing malformed reached the loop), and every counter equals what
was sent (sim: sim_status; planner and controller: their last log line).
"""
import math
import os
import random
import signal

import pytest

pytest.importorskip("rclpy")
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402
from numpy.testing import assert_array_equal  # noqa: E402

from flexarm_bringup.closed_loop import LoopSetup  # noqa: E402
from flexarm_model.models import load_model  # noqa: E402
from flexarm_model.plan_table import PlanTable, plan_table  # noqa: E402
from flexarm_model.timebase import period_ns  # noqa: E402
from flexarm_ros.messages import stamp_ns, time_msg, trajectory_msg  # noqa: E402

from nodes_util import (FLEX2, START_S, WAIT_S, NodeProcs, Session, SimStatus,  # noqa: E402
                        counter_line)

pytestmark = [pytest.mark.ros, pytest.mark.slow]
N_RANDOM = int(os.environ.get("FLEXARM_FUZZ_N", "20"))
TAIL_S = 8.0
ACT = ["e1", "e2"]
FLEX = ["upper.bending_q", "fore.bending_q"]
BAD_FLOATS = [math.nan, math.inf, -math.inf]
#: A latched publisher that keeps every fuzz trajectory until it is delivered.
QOS_FUZZ_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)


def js(names, position=(), velocity=(), effort=(), t_ns=0):
    m = JointState()
    m.header.stamp = time_msg(t_ns) if t_ns >= 0 else _neg_time(t_ns)
    m.name = list(names)
    m.position, m.velocity, m.effort = (list(map(float, v)) for v in (position, velocity, effort))
    return m


def _neg_time(t_ns):
    from builtin_interfaces.msg import Time
    return Time(sec=-1 - (-t_ns) // 10**9, nanosec=0)


def garbage(rng):
    """Bytes that are no CDR message of any flexarm type (too short after the header)."""
    return bytes([0, 1, 0, 0]) + bytes(rng.randrange(256) for _ in range(rng.randrange(0, 4)))


def bad_delta_u(rng):
    """Cases and random messages the sim must drop (each one exactly once)."""
    out = [js([]), js(ACT, effort=[1.0]), js(ACT, effort=[1.0, 2.0, 3.0]),
           js(ACT, effort=[math.nan, 0.0]), js(ACT, effort=[0.0, math.inf]),
           js(["e1", "bogus"], effort=[0.0, 0.0]), js(["e1", "e1"], effort=[0.0, 0.0]),
           js(["e1"], effort=[0.0, 0.0]), js([], effort=[-math.inf, 1.0]), garbage(rng)]
    for _ in range(N_RANDOM):
        kind = rng.randrange(4)
        if kind == 0:                          # wrong length
            n = rng.choice([0, 1, 3, 4, 7])
            out.append(js(rng.choice([[], ACT]), effort=[rng.uniform(-1e3, 1e3)] * n))
        elif kind == 1:                        # a non-finite entry
            e = [rng.uniform(-10, 10) for _ in ACT]
            e[rng.randrange(2)] = rng.choice(BAD_FLOATS)
            out.append(js(rng.choice([[], ACT, ACT[::-1]]), effort=e))
        elif kind == 2:                        # unknown or repeated names
            names = rng.choice([["e1", "x"], ["e2", "e2"], ["E1", "e2"], ["e1", ""]])
            out.append(js(names, effort=[0.0, 0.0]))
        else:
            out.append(garbage(rng))
    return out


def bad_joint_states(rng):
    names = ACT + FLEX
    z = [0.0] * 4
    out = [js([]), js(names, z[:3], z), js(names, z, z[:2]), js(["e1", "e2", "zz", FLEX[1]], z, z),
           js(["e1", "e1", FLEX[0], FLEX[1]], z, z), js(FLEX, z[:2], z[:2]),
           js(names, [math.nan, 0, 0, 0], z), js(names, z, [0, math.inf, 0, 0]), garbage(rng)]
    for _ in range(N_RANDOM):
        kind = rng.randrange(4)
        if kind == 0:
            n = rng.choice([0, 1, 2, 3, 5])
            out.append(js(names, [0.1] * n, [0.0] * 4))
        elif kind == 1:
            p, v = [rng.uniform(-1, 1) for _ in names], [rng.uniform(-1, 1) for _ in names]
            rng.choice([p, v])[rng.randrange(2)] = rng.choice(BAD_FLOATS)
            out.append(js(names, p, v))
        elif kind == 2:
            bad = list(names)
            bad[rng.randrange(4)] = rng.choice(["e3", "tip", "upper.bending", "e1"])
            if len(set(bad)) == 4 and all(b in names for b in bad):
                bad[0] = "nope"
            out.append(js(bad, z, z))
        else:
            out.append(garbage(rng))
    return out


def bad_trajectories(table):
    good = trajectory_msg(table)
    out = []
    m = trajectory_msg(table)
    m.joint_names = ["e1", "bogus"]
    out.append(m)
    out.append(JointTrajectory())                                   # empty
    m = trajectory_msg(table)
    m.points = []
    out.append(m)
    m = trajectory_msg(table)
    m.points[3].positions = [0.0]                                   # wrong length
    out.append(m)
    m = trajectory_msg(table)
    m.points[5].effort = [math.nan, 0.0]                            # NaN
    out.append(m)
    m = trajectory_msg(table)
    m.points[2].time_from_start = m.points[1].time_from_start       # times not increasing
    out.append(m)
    assert good.points                                              # the good one stays good
    return out


def test_nodes_survive_and_count_malformed_messages(tmp_path):
    rng = random.Random(20240909)
    mech = load_model(FLEX2)
    dt = period_ns(500.0)
    table = plan_table(mech, dict(mech.task), dt)
    s = Session()
    procs = NodeProcs(s, tmp_path, params={"sim": {"tail_s": TAIL_S, "autostart": False}})
    try:
        fz = s.probe("fuzzer")
        status = SimStatus(fz)
        fz.listen("/flexarm/tip", PointStamped)
        pub_du = fz.publisher("/flexarm/delta_u", JointState)
        pub_js = fz.publisher("/flexarm/joint_states", JointState)
        pub_clock = fz.publisher("/clock", Clock)
        pub_traj = fz.create_publisher(JointTrajectory, "/flexarm/trajectory", QOS_FUZZ_LATCHED)
        start = fz.create_client(Trigger, "/flexarm/sim/start")
        s.spin_until(lambda: status.state() == "ready" and fz.matched()
                     and pub_traj.get_subscription_count() >= 2 and start.service_is_ready(),
                     START_S, "the nodes up, the controller ready, the fuzzer matched")

        def stat(key):
            return int(status.last().get(key, -1))

        # ---- before the run
        du_bad = bad_delta_u(rng)
        for m in du_bad:
            pub_du.publish(m)
        js_bad = bad_joint_states(rng)
        for m in js_bad:
            pub_js.publish(m)
        for t in (5.0, 3.0, 1.0):                 # valid, out of order: 2 (+1: the run's t = 0)
            pub_js.publish(js(ACT + FLEX, [0.0] * 4, [0.0] * 4, t_ns=int(t * 1e9)))
        clock_bad = [garbage(rng) for _ in range(3 + N_RANDOM // 4)]
        for m in clock_bad:
            pub_clock.publish(m)
        for t in (4.0, 2.0):                      # out of order: 1 (+1: the run's t = 0)
            pub_clock.publish(Clock(clock=time_msg(int(t * 1e9))))
        s.spin_until(lambda: stat("dropped") == len(du_bad), WAIT_S, "the sim's du drops")
        traj_bad = bad_trajectories(table)
        for k, m in enumerate(traj_bad):          # one at a time: the subscriptions keep one
            pub_traj.publish(m)
            s.spin_until(lambda: stat("trajectories_dropped") == k + 1, WAIT_S,
                         f"the sim's drop of bad trajectory {k}")
        assert status.state() == "ready", status.last()["message"]

        # ---- the run, with a second plan and more bad du mid-run
        fut = start.call_async(Trigger.Request())
        s.spin_until(fut.done, WAIT_S, "the start service")
        assert fut.result().success, fut.result().message
        s.spin_until(lambda: status.state() == "running" and fz.count("/flexarm/tip") > 50,
                     WAIT_S, "the run under way")
        other = PlanTable(table.names, table.t_ns, table.e + 0.01, table.e_dot, table.e_dd,
                          table.u0)
        pub_traj.publish(trajectory_msg(other))
        du_mid = bad_delta_u(rng)
        for m in du_mid:
            pub_du.publish(m)
        n_stale = 5
        for _ in range(n_stale):                  # shaped right, stamped before the start
            pub_du.publish(js(ACT, effort=[0.0, 0.0], t_ns=-10**9))
        s.spin_until(lambda: status.state() in ("done", "error"), WAIT_S * 2, "end of the run")
        assert status.state() == "done", status.last()["message"]
        n_du = len(du_bad) + len(du_mid)
        s.spin_until(lambda: stat("dropped") == n_du, WAIT_S, "every bad du counted")
        last = status.last()
        assert int(last["trajectories_dropped"]) == len(traj_bad)
        assert int(last["trajectories_ignored"]) == 1
        assert 0 < int(last["stale"]) <= n_stale      # those after the end are not counted

        # the loop never saw any of it: the tip equals the in-process loop bit for bit
        setup = LoopSetup(mech, mech.task, rate_hz=500.0, tail_s=TAIL_S,
                          disturbance=(0.0, -0.005))
        ref = setup.run()
        s.spin_until(lambda: fz.count("/flexarm/tip") >= len(ref.t_ns), WAIT_S, "every tip")
        tips = fz.msgs["/flexarm/tip"]
        assert_array_equal([stamp_ns(m.header.stamp) for m in tips], ref.t_ns)
        assert_array_equal([[m.point.x, m.point.y, m.point.z] for m in tips], ref.p_WT)

        for name in ("planner", "controller", "sim"):
            assert procs.alive(name), procs.log(name)[-3000:]
        for name in ("planner", "controller", "sim"):
            assert procs.stop(name, signal.SIGINT) == 0, procs.log(name)[-3000:]
        planner, ctrl, sim = (counter_line(procs.log(n)) for n in ("planner", "controller",
                                                                   "sim"))
        assert planner == {"clock_dropped": len(clock_bad), "clock_out_of_order": 2}, planner
        assert ctrl == {"joint_states_dropped": len(js_bad), "joint_states_out_of_order": 3,
                        "trajectory_dropped": len(traj_bad), "trajectory_ignored": 1}, ctrl
        assert sim["dropped"] == n_du and sim["trajectories_dropped"] == len(traj_bad)
        assert sim["trajectories_ignored"] == 1
        for name in ("planner", "controller", "sim"):
            assert "Traceback" not in procs.log(name), procs.log(name)[-3000:]
    finally:
        procs.close()
        s.close()
