"""The hang guard of ``flexarm run`` (flexarm_bringup.stall) and the stack dump on SIGUSR1.

A process whose executor stops running callbacks must end with an error that says so and
where it was stuck, never spin forever. The first tests drive :class:`StallGuard` with a
recording ``exit``; the last one makes the real livelock of rclpy 7.1's EventsExecutor in a
child process (spun without a deadline, its timers starve and ``shutdown`` from another
thread blocks) and checks that the guard ends the child with exit status 1, the message and
the main thread's stack.
"""
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from flexarm_bringup.stall import EXIT_STALLED, StallGuard

from paths import REPO, fresh_domain_id  # noqa: F401 (test/support)

#: Hang bound (s) of the child processes: not a speed check.
HANG_S = 300


def _guard(tmp_path, stall_s):
    fired = threading.Event()
    codes = []

    def record_exit(code):
        codes.append(code)
        fired.set()
    stream = open(tmp_path / "guard.txt", "w")
    return StallGuard(stall_s, what="test run", stream=stream, exit=record_exit), fired, codes


def test_a_guard_that_sees_no_beat_prints_the_phase_and_the_stacks_and_exits_1(tmp_path):
    guard, fired, codes = _guard(tmp_path, 0.2)
    guard.arm("the closed loop")
    assert fired.wait(HANG_S)               # nobody beats: it must fire
    guard.stream.close()
    text = (tmp_path / "guard.txt").read_text()
    assert codes == [EXIT_STALLED] == [1]
    assert guard.fired
    first = text.splitlines()[0]
    assert first.startswith("test run: error: no progress for ")
    assert "during the closed loop" in first and "livelock" in first
    # faulthandler's dump names this test's frame (the main thread waits in it)
    assert "test_a_guard_that_sees_no_beat" in text
    assert "Thread 0x" in text or "Current thread" in text


def test_a_beating_guard_does_not_fire_and_disarm_ends_its_thread(tmp_path):
    guard, fired, codes = _guard(tmp_path, 30.0)
    guard.arm("the closed loop")
    for _ in range(50):
        guard.beat()
        time.sleep(0.01)
    guard.disarm()
    assert not fired.is_set() and codes == [] and not guard.fired
    assert not any(t.name == "flexarm-stall-guard" for t in threading.enumerate())


def test_a_guard_refuses_a_nonpositive_stall():
    with pytest.raises(ValueError, match="stall_s must be > 0"):
        StallGuard(0.0)


CHILD = textwrap.dedent("""
    import sys, threading
    import rclpy
    from rclpy.experimental import EventsExecutor
    from flexarm_bringup.stall import StallGuard
    from flexarm_model.threads import dump_stacks_on_sigusr1
    dump_stacks_on_sigusr1()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(sys.argv[1]))
    node = rclpy.create_node("stall_probe", context=ctx)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    guard = StallGuard(3.0, what="stall child")
    node.create_timer(0.05, guard.beat)      # what run_task's watch_stop timer does
    def no_livelock():                       # a fixed rclpy: the timer beats, end the spin
        if guard.beats > 20:
            print("NO-LIVELOCK", flush=True)
            ex.shutdown(timeout_sec=1.0)
    node.create_timer(0.5, no_livelock)
    guard.arm("a spin without a deadline")
    ex.spin()                                # rclpy 7.1: busy-waits, the timers starve
    print("SPIN-RETURNED", flush=True)
""")


@pytest.mark.ros
def test_the_guard_ends_a_real_events_executor_livelock(tmp_path):
    pytest.importorskip("rclpy")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    p = subprocess.run([sys.executable, "-c", CHILD, str(fresh_domain_id())], cwd=REPO,
                       env=env, capture_output=True, text=True, timeout=HANG_S)
    if "NO-LIVELOCK" in p.stdout:
        pytest.skip("this rclpy's EventsExecutor runs timers when spun without a deadline")
    assert p.returncode == EXIT_STALLED, (p.returncode, p.stdout, p.stderr[-3000:])
    assert "SPIN-RETURNED" not in p.stdout
    assert "stall child: error: no progress for " in p.stderr
    assert "during a spin without a deadline" in p.stderr
    # the main thread's Python stack: stuck in the executor's spin, called from <string>
    assert 'File "<string>"' in p.stderr, p.stderr[-3000:]


@pytest.mark.ros
def test_sigusr1_prints_the_stacks_of_a_flexarm_program_and_it_goes_on(tmp_path):
    """``kill -USR1`` on a flexarm program (here ``flexarm`` itself, held in a long command)
    prints its stacks and does not end it."""
    flexarm = os.path.join(os.path.dirname(sys.executable), "flexarm")
    log = tmp_path / "log.txt"
    with open(log, "w") as fh:
        p = subprocess.Popen([flexarm, "simulate", "paper_manipulator", "--from-rigid",
                              "--t-end", "600", "--json"], cwd=REPO, stdout=subprocess.DEVNULL,
                             stderr=fh)
    try:
        deadline = time.monotonic() + HANG_S
        while not _catches(p.pid, signal.SIGUSR1):   # registered at the start of main
            assert p.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "SIGUSR1 never got a handler"
            time.sleep(0.05)
        p.send_signal(signal.SIGUSR1)
        # the handler writes the dump as the signal comes: wait until the main thread's
        # stack is out, down to the program's own main()
        while not ("Current thread" in log.read_text()
                   and "flexarm_model/cli/__init__.py" in log.read_text()):
            assert p.poll() is None, log.read_text()
            assert time.monotonic() < deadline, f"no stack dump after SIGUSR1:\n{log.read_text()}"
            time.sleep(0.05)
        assert p.poll() is None           # still running after the dump
    finally:
        p.kill()
        p.wait()


def _catches(pid, sig):
    """Whether process ``pid`` has a handler for ``sig`` (Linux: SigCgt of /proc/PID/status)."""
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (int(sig) - 1) & 1)
    return False
