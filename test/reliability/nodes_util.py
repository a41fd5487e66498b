"""Shared helpers of the node reliability tests: the three nodes as separate OS processes (the
venv's ``planner_node``, ``controller_node`` and ``sim_node``), a private rclpy context on a
locked domain id in the test process, and sim_status read back.

Every wait is on a condition with a generous deadline, never a fixed sleep.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FLEX2 = str(REPO / "test" / "ros" / "models" / "flex2.yaml")
BIN = Path(sys.executable).parent
sys.path.insert(0, str(REPO / "test" / "ros"))      # harness.Probe

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE",
                      str(REPO / "config" / "fastdds_localhost.xml"))
os.environ.setdefault("ROS_HOME", str(REPO / ".ros_home"))

#: Deadline (s) for "the nodes come up" (first import of the compiled kernels included).
START_S = 120.0
#: Deadline (s) for anything else that must happen ("must not hang").
WAIT_S = 60.0


class Session:
    """A locked domain id, a private rclpy context and a SingleThreadedExecutor."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from flexarm_bringup.isolation import acquire_domain
        self.rclpy = rclpy
        self.lease = acquire_domain(hint=os.getpid() % 97)
        self.domain_id = self.lease.domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def probe(self, name="probe"):
        from harness import Probe
        return self.add(Probe(self.context, name=name))

    def spin_until(self, predicate, timeout=WAIT_S, what="condition"):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def env(self):
        return dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id))

    def close(self):
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        self.rclpy.try_shutdown(context=self.context)
        self.lease.release()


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
