"""Shared helpers of the node reliability tests: the three nodes as separate OS processes (the
venv's ``planner_node``, ``controller_node`` and ``sim_node``), a private rclpy context on a
locked domain id in the test process, and sim_status read back.

Every wait is on a condition with a generous deadline, never a fixed sleep.
"""
import signal
import subprocess
import sys
from pathlib import Path

from flexarm_bringup.testing import Probe, RosSession

from paths import FLEX2, REPO  # noqa: F401  (test/support, on pythonpath)

BIN = Path(sys.executable).parent

#: Deadline (s) for "the nodes come up" (first import of the compiled kernels included).
START_S = 120.0
#: Deadline (s) for anything else that must happen ("must not hang").
WAIT_S = 60.0


class Session(RosSession):
    """The plugin's :class:`~flexarm_bringup.testing.RosSession` (a locked domain id, a
    private rclpy context, a SingleThreadedExecutor) with a probe factory."""

    def probe(self, name="probe"):
        return self.add(Probe(self.context, name=name))


class NodeProcs:
    """The three nodes as separate processes on the session's domain; output in log files.

    ``params``: {'planner'|'controller'|'sim': {name: value}} added to ``model:=FLEX2``.
    """

    EXE = {"planner": "planner_node", "controller": "controller_node", "sim": "sim_node"}

    def __init__(self, session, tmp_path, params=None, names=("planner", "controller", "sim")):
        self.session, self.tmp = session, Path(tmp_path)
        self.procs, self.logs = {}, {}
        params = params or {}
        for name in names:
            self.start(name, params.get(name, {}))

    def start(self, name, params=None):
        args = [str(BIN / self.EXE[name]), "--ros-args", "-p", f"model:={FLEX2}"]
        for k, v in (params or {}).items():
            args += ["-p", f"{k}:={_ros_value(v)}"]
        log = self.tmp / f"{name}-{len(self.logs)}.log"
        fh = open(log, "w")
        self.logs[name] = log
        self.procs[name] = subprocess.Popen(args, env=self.session.env(), cwd=REPO, stdout=fh,
                                            stderr=subprocess.STDOUT, text=True)
        fh.close()
        return self.procs[name]

    def alive(self, name):
        return self.procs[name].poll() is None

    def log(self, name):
        return self.logs[name].read_text()

    def stop(self, name, sig=signal.SIGINT, timeout=30):
        p = self.procs[name]
        p.send_signal(sig)
        return p.wait(timeout=timeout)

    def close(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()


def _ros_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_ros_value(x) for x in v) + "]"
    return str(v)


class SimStatus:
    """Every sim_status message a probe receives (``topic`` in the namespace /flexarm)."""

    def __init__(self, probe, topic="/flexarm/sim_status"):
        from diagnostic_msgs.msg import DiagnosticArray
        self.topic = topic
        probe.listen(topic, DiagnosticArray, latched=True)
        self.msgs = probe.msgs[topic]

    def __len__(self):
        return len(self.msgs)

    @staticmethod
    def parse(msg):
        st = msg.status[0]
        out = {kv.key: kv.value for kv in st.values}
        out["message"] = st.message
        out["level"] = st.level
        return out

    def last(self):
        return self.parse(self.msgs[-1]) if self.msgs else {}

    def state(self):
        return self.last().get("state", "")

    def all(self):
        return [self.parse(m) for m in self.msgs]


def counter_line(text):
    """{key: int} of the last 'message counters: k=v ...' log line of a node (None if none)."""
    lines = [ln for ln in text.splitlines() if "message counters:" in ln]
    if not lines:
        return None
    body = lines[-1].split("message counters:", 1)[1].split()
    return {k: int(v) for k, v in (item.split("=") for item in body)}


def wait_or_dump(p, timeout, log_path):
    """``p.wait(timeout)``; past it, the process is asked for the stacks of its threads
    (SIGUSR1: every flexarm program registers :func:`faulthandler.register` for it), then
    killed, and an AssertionError carries the end of ``log_path`` with the stacks: a run that
    hangs says where."""
    try:
        return p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGUSR1)
        try:   # the dump is written by the signal handler; give it a moment to land
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        p.kill()
        p.wait()
        text = Path(log_path).read_text(errors="replace")
        raise AssertionError(f"pid {p.pid} still running after {timeout:g} s; killed after "
                             f"SIGUSR1 (stacks below):\n{text[-12000:]}") from None
