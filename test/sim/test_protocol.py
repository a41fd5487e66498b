"""The sim's stepping protocol (flexarm_sim.protocol) driven with made-up wall times: no ROS,
no plant; the decisions and counters alone."""
import numpy as np
import pytest

from flexarm_sim.protocol import (ADVANCE, FAIL, HOLD, HOLDING, REPUBLISH, RESUME, RUNNING,
                                  START_TIMER, StepProtocol)

DT = 0.002            # s
DT_NS = 2_000_000     # ns
DU = np.array([0.5, -0.25])


def kinds(actions):
    return [a.kind for a in actions]


class Plant:
    """Stands for the node: steps when told, tells the protocol the new measurement."""

    def __init__(self, proto):
        self.proto, self.k, self.applied = proto, 0, []

    def do(self, action, now):
        assert action is not None and action.kind == ADVANCE
        self.applied.append((self.k, self.proto.held_stamp))
        self.k += 1
        self.proto.advanced(self.k * DT_NS, self.k, now)


def lockstep(**kw):
    p = StepProtocol("lockstep", DT, du_timeout_s=5.0, watchdog_s=0.5,
                     held_du=np.zeros(2), **kw)
    p.start(0, 0, now=100.0)
    return p


def realtime(**kw):
    p = StepProtocol("realtime", DT, du_timeout_s=5.0, watchdog_s=0.5,
                     held_du=np.zeros(2), **kw)
    p.start(0, 0, now=100.0)
    return p


def test_lockstep_steps_on_the_answer_and_counts_the_rest_stale():
    p = lockstep()
    plant = Plant(p)
    assert p.on_du(DT_NS, DU, 100.001) == []                  # from the future: stale
    assert p.on_du(-DT_NS, DU, 100.001) == []                 # from the past: stale
    acts = p.on_du(0, DU, 100.002)
    assert kinds(acts) == [ADVANCE] and p.held_stamp == 0 and p.held_du is DU
    plant.do(acts[0], 100.003)
    assert p.expect_ns == DT_NS and p.wait_since == 100.003
    assert kinds(p.on_du(0, DU, 100.004)) == []               # answered already: stale
    assert p.stats == {"du_received": 4, "stale": 3, "missed": 0, "late": 0, "overruns": 0,
                       "ticks": 0, "holds": 0}


def test_lockstep_fails_after_du_timeout_without_an_answer():
    p = lockstep()
    Plant(p).do(p.on_du(0, DU, 100.0)[0], 200.0)
    assert p.supervise(204.9) is None                          # 4.9 s <= du_timeout_s
    act = p.supervise(205.01)
    assert act.kind == FAIL
    assert act.reason == ("lock-step: no valid delta_u for t = 0.002 s within du_timeout_s = "
                          "5 s (controller stopped or not answering); stopped at step 1")
    p.end()
    assert p.on_du(DT_NS, DU, 206.0) == [] and p.supervise(300.0) is None
    assert p.stats["du_received"] == 1


def test_lockstep_names_the_servo_command():
    p = StepProtocol("lockstep", DT, 1.0, 0.5, what="servo command")
    p.start(0, 0, 0.0)
    assert "no valid servo command for t = 0 s" in p.supervise(1.5).reason


def test_before_start_and_after_the_end_nothing_happens():
    p = StepProtocol("realtime", DT, 5.0, 0.5, held_du=np.zeros(2))
    assert p.on_du(0, DU, 1.0) == [] and p.tick(1.0) is None and p.supervise(1.0) is None
    assert p.stats["du_received"] == 0


def test_realtime_timer_starts_on_the_first_answer():
    p = realtime()
    acts = p.on_du(0, DU, 100.01)
    assert kinds(acts) == [START_TIMER] and acts[0].reason == ""
    assert p.last_tick == p.last_du_wall == 100.01
    assert p.on_du(0, DU, 100.011) == []                       # timer started once only
    assert p.supervise(200.0) is None                          # no timeout once running


def test_realtime_timer_starts_without_an_answer_after_du_timeout():
    p = realtime()
    assert p.supervise(104.99) is None
    act = p.supervise(105.01)
    assert act.kind == START_TIMER and "timer starts without it" in act.reason
    assert p.timer_started and p.supervise(105.02) is None


def test_realtime_missed_late_stale_and_overruns():
    p = realtime()
    plant = Plant(p)
    now = 100.0
    p.on_du(0, DU, now)                                        # timer starts
    # tick 1: the du for t0 is there: a step without a miss
    now += DT
    plant.do(p.tick(now), now)
    # tick 2: nothing for t1: missed, the t0 du held
    now += DT
    plant.do(p.tick(now), now)
    assert (p.stats["ticks"], p.stats["missed"]) == (2, 1)
    assert plant.applied == [(0, 0), (1, 0)]
    # the answer to t1 arrives while t2 is expected: late and newer, so held
    du1 = DU * 2
    assert p.on_du(DT_NS, du1, now + 1e-4) == []
    assert p.stats["late"] == 1 and p.held_stamp == DT_NS and p.held_du is du1
    # an older one after it: late, not held
    assert p.on_du(0, DU, now + 2e-4) == []
    assert p.stats["late"] == 2 and p.held_du is du1
    # one from the future: stale
    p.on_du(10 * DT_NS, DU, now + 3e-4)
    assert p.stats["stale"] == 1
    # a tick 2 periods after the last: overrun (1.4 periods is not)
    now += 1.4 * DT
    plant.do(p.tick(now), now)
    assert p.stats["overruns"] == 0
    now += 2 * DT
    plant.do(p.tick(now), now)
    assert p.stats["overruns"] == 1
    assert p.stats["ticks"] == 4 and p.stats["missed"] == 3
    assert p.stats["du_received"] == 4
    assert p.miss_note() == ("; the closed loop diverged in real time: 3 of 4 steps missed "
                             "their du (2 late), each applying a du one period old")


def test_a_pending_du_is_taken_before_the_step_counts_a_miss():
    p = realtime()
    plant = Plant(p)
    p.on_du(0, DU, 100.0)
    plant.do(p.tick(100.002), 100.002)
    calls = []

    def pending():
        calls.append(1)
        p.on_du(DT_NS, DU, 100.0041)

    plant.do(p.tick(100.004, pending), 100.004)
    assert calls == [1] and p.stats["missed"] == 0 and plant.applied[-1] == (1, DT_NS)
    # with the du held already, pending is not asked
    p.on_du(2 * DT_NS, DU, 100.005)
    plant.do(p.tick(100.006, pending), 100.006)
    assert calls == [1]


def test_realtime_watchdog_holds_resumes_and_fails():
    p = realtime()
    plant = Plant(p)
    now = 100.0
    p.on_du(0, DU, now)
    now += DT
    plant.do(p.tick(now), now)                                 # step 1, last fresh du at 100.0
    now = 100.4
    plant.do(p.tick(now), now)                                 # 0.4 s: a miss, still steps
    assert p.stats["missed"] == 1 and p.phase == RUNNING
    now = 100.51
    act = p.tick(now)                                          # 0.51 s > watchdog_s: hold
    assert act.kind == HOLD and p.phase == HOLDING and p.stats["holds"] == 1
    assert act.reason == (
        "real-time watchdog: no fresh delta_u for watchdog_s = 0.5 s (last du stamped t = 0 s);"
        " holding the safe state: plant frozen at t = 0.004 s, step 2 (no more steps); a du "
        "for that measurement resumes, none within du_timeout_s = 5 s stops the run")
    assert p.tick(now + DT) is None                            # no steps while holding
    assert p.stats["ticks"] == 2
    # republished every watchdog_s while holding
    assert p.supervise(100.8) is None
    assert p.supervise(101.01).kind == REPUBLISH
    assert p.supervise(101.02) is None
    # a du for an older measurement does not resume
    assert p.on_du(DT_NS, DU, 101.1) == [] and p.phase == HOLDING
    # one for the held measurement does
    acts = p.on_du(2 * DT_NS, DU, 102.0)
    assert kinds(acts) == [RESUME] and p.phase == RUNNING
    assert acts[0].reason == "running (resumed after holding 1.49 s at step 2)"
    assert p.held_stamp == 2 * DT_NS and p.last_tick == p.last_du_wall == 102.0
    plant.do(p.tick(102.002), 102.002)
    assert p.stats["ticks"] == 3 and p.stats["missed"] == 1
    # hold again, and no answer within du_timeout_s: fail
    assert p.tick(102.6).kind == HOLD and p.stats["holds"] == 2
    assert p.supervise(107.5).kind == REPUBLISH
    act = p.supervise(107.61)
    assert act.kind == FAIL
    assert act.reason.startswith("real-time watchdog: no delta_u for 5.01 s of holding "
                                 "(du_timeout_s = 5 s; controller stopped or not answering); "
                                 "stopped at t = 0.006 s, step 3")
    assert act.reason.endswith("1 of 3 steps missed their du (0 late), each applying a du "
                               "one period old")


def test_watchdog_with_no_du_at_all_says_none_yet():
    p = realtime()
    p.supervise(105.5)                                         # the timer starts without du
    assert "(none yet)" in p.tick(106.01).reason


def test_parameters_change_between_calls():
    p = lockstep()
    p.du_timeout_s = 0.1
    assert p.supervise(100.2).kind == FAIL


def test_counters_go_into_the_given_dict():
    stats = {"dropped": 3}
    p = StepProtocol("lockstep", DT, 1.0, 0.5, stats=stats)
    assert p.stats is stats and list(stats) == ["dropped", "du_received", "stale", "missed",
                                                "late", "overruns", "ticks", "holds"]


def test_a_bad_mode_is_refused():
    with pytest.raises(ValueError, match="mode: 'fast' is not one of lockstep, realtime"):
        StepProtocol("fast", DT, 1.0, 0.5)
