"""pytest plugin for rclpy integration tests against the flexarm nodes.

Installed with flexarm_bringup (entry point ``pytest11: flexarm``), so any test
suite in an environment with flexarm gets these fixtures without an import:

``ros_session``
    A :class:`RosSession`: a private rclpy Context on a ROS domain id that no
    other process on the machine uses meanwhile (:func:`flexarm_ros.domains.
    acquire_domain`), DDS on loopback, an executor, :meth:`RosSession.spin_until`.
``probe``
    A :class:`Probe` node on that session: records every message of the topics
    it listens to and publishes what a test injects.
``flexarm_nodes``
    A factory: ``flexarm_nodes(model, controller=True, processes=False, **params)``
    starts the planner and the simulator (and the flexarm controller unless
    ``controller=False``) on the session's domain, in this process or as separate
    OS processes, and returns :class:`FlexarmNodes`.

and the plain helper :func:`wait_until`. Every wait has a deadline and fails
the test naming what it waited for; nothing sleeps a fixed time. docs/testing.md
shows a complete example.

The plugin lives here, not in flexarm_ros, because it composes the node
packages, which themselves depend on flexarm_ros.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: Default deadline of every wait (s): generous, so that a loaded machine does not fail a
#: test; a wait that expires is a hang, not slowness.
DEFAULT_TIMEOUT_S = 60.0


def wait_until(predicate, timeout=DEFAULT_TIMEOUT_S, what="condition", poll_s=0.01):
    """Poll ``predicate()`` until it is true; AssertionError naming ``what`` at the deadline.

    For conditions outside an executor (a child process, a file). Inside a
    :class:`RosSession`, use :meth:`RosSession.spin_until`, which runs callbacks.
    """
    deadline = time.monotonic() + float(timeout)
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll_s)


def _loopback_environment():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


class RosSession:
    """A private rclpy Context on a leased domain id, and an executor.

    Parameters
    ----------
    executor : {'single', 'events'}
        rclpy's SingleThreadedExecutor or EventsExecutor (spun with a timeout,
        see :func:`flexarm_ros.node.make_executor`).
    """

    def __init__(self, executor="single"):
        import rclpy
        from flexarm_ros.domains import acquire_domain
        from flexarm_ros.node import make_executor
        _loopback_environment()
        self._lease = acquire_domain()
        self.domain_id = self._lease.domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = make_executor(executor, self.context)
        self.nodes = []

    def add(self, node):
        """Add a node to the executor; it is destroyed with the session."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout=DEFAULT_TIMEOUT_S, what="condition"):
        """Spin until ``predicate()`` is true; AssertionError naming ``what`` at the deadline."""
        deadline = time.monotonic() + float(timeout)
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for_count(self, get, n, timeout=DEFAULT_TIMEOUT_S, what="messages"):
        self.spin_until(lambda: get() >= n, timeout, what)

    def env(self):
        """Environment for a child process on this session's domain."""
        return dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id))

    def close(self):
        import rclpy
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.nodes = []
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
        self._lease.release()


def _probe_class():
    from rclpy.node import Node
    from flexarm_ros.topics import QOS_LATCHED, QOS_STATUS_ALL, QOS_STREAM

    class Probe(Node):
        """Subscribes to topics and keeps every message; publishes on demand.

        ``probe.listen(topic, cls, latched=False)``; the messages received are
        in ``probe.msgs[topic]``; ``probe.publisher(topic, cls)`` injects.
        """

        def __init__(self, context, name="probe"):
            super().__init__(name, context=context)
            self.msgs, self._subs, self._pubs = {}, {}, {}

        def listen(self, topic, cls, latched=False, qos=None):
            """Record ``topic``; ``latched``: transient_local with a deep reader history
            (every sample that arrives is kept; a late joiner still gets only what the
            publisher keeps, e.g. the newest sim_status). A stream is read with a KEEP_ALL
            history (:func:`~flexarm_bringup.recorder.reader_qos`, as the bag recorder):
            a test process that spins slower than a lock-step loop publishes, on a loaded
            machine, loses no sample (a KEEP_LAST 100 reader dropped the oldest)."""
            from .recorder import reader_qos
            self.msgs[topic] = []
            self._subs[topic] = self.create_subscription(
                cls, topic, self.msgs[topic].append,
                qos or (QOS_STATUS_ALL if latched else reader_qos(QOS_STREAM)))
            return self._subs[topic]

        def publisher(self, topic, cls, latched=False, qos=None):
            if topic not in self._pubs:
                self._pubs[topic] = self.create_publisher(
                    cls, topic, qos or (QOS_LATCHED if latched else QOS_STREAM))
            return self._pubs[topic]

        def matched(self):
            """Every subscription has a publisher and every publisher a subscriber."""
            return (all(s.get_publisher_count() >= 1 for s in self._subs.values())
                    and all(p.get_subscription_count() >= 1 for p in self._pubs.values()))

        def count(self, topic):
            return len(self.msgs[topic])

    return Probe


def Probe(context, name="probe"):  # noqa: N802  (a class made on first use: rclpy is optional)
    """A :class:`Probe` node on ``context`` (see :func:`_probe_class`)."""
    return _probe_class()(context, name)


#: The executables of the nodes (console scripts of their packages).
EXECUTABLES = {"planner": "planner_node", "controller": "controller_node", "sim": "sim_node"}


class FlexarmNodes:
    """The planner, the sim and optionally the flexarm controller on one :class:`RosSession`.

    In-process nodes are ``.planner``, ``.sim``, ``.controller`` (None if not started);
    with ``processes=True`` they are OS processes in ``.processes`` and the test sees
    them through the graph only (a probe).
    """

    def __init__(self, session, model, controller=True, processes=False, planner=None,
                 sim=None, control=None, executor="events"):
        self.session, self.model = session, str(model)
        self.planner = self.sim = self.controller = None
        self.processes = {}
        params = {"planner": dict(planner or {}), "sim": dict(sim or {}),
                  "controller": dict(control or {})}
        which = ["planner", "sim"] + (["controller"] if controller else [])
        if processes:
            for name in which:
                self.processes[name] = self._spawn(name, params[name], executor)
        else:
            from rclpy.parameter import Parameter
            from flexarm_control.node import ControllerNode
            from flexarm_planner.node import PlannerNode
            from flexarm_sim.node import SimNode
            classes = {"planner": PlannerNode, "sim": SimNode, "controller": ControllerNode}
            for name in which:
                over = [Parameter("model", value=self.model)] + [
                    Parameter(k, value=v) for k, v in params[name].items()]
                node = session.add(classes[name](context=session.context,
                                                 parameter_overrides=over))
                setattr(self, name, node)

    def _spawn(self, name, params, executor):
        exe = Path(sys.executable).with_name(EXECUTABLES[name])
        cmd = [str(exe), "--ros-args", "-p", f"model:={self.model}"]
        for k, v in params.items():
            cmd += ["-p", f"{k}:={_ros_arg(v)}"]
        env = self.session.env()
        env["FLEXARM_EXECUTOR"] = executor
        return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)

    def wait_ready(self, timeout=DEFAULT_TIMEOUT_S):
        """In-process: spin until the plan is there, the sim is set up and a controller
        (the flexarm one or the test's own) is matched to it."""
        s = self.session
        s.spin_until(lambda: self.sim.core is not None and self.sim.controller_present()
                     and (self.controller is None or self.controller.ready),
                     timeout, "the nodes to be ready")

    def wait_done(self, timeout=DEFAULT_TIMEOUT_S):
        """In-process: spin until the sim's run has ended; return its state."""
        self.session.spin_until(lambda: self.sim.finished, timeout, "the end of the run")
        return self.sim.state

    def stop(self, timeout=30.0):
        """End the processes (SIGINT, then SIGKILL after ``timeout``); return their output."""
        out = {}
        for name, p in self.processes.items():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
            try:
                out[name] = p.communicate(timeout=timeout)[0]
            except subprocess.TimeoutExpired:
                p.kill()
                out[name] = p.communicate()[0]
        return out


def _ros_arg(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_ros_arg(x) for x in v) + "]"
    return str(v)


@pytest.fixture
def ros_session():
    """A :class:`RosSession` (SingleThreadedExecutor) on a leased domain id."""
    pytest.importorskip("rclpy")
    s = RosSession()
    try:
        yield s
    finally:
        s.close()


@pytest.fixture
def probe(ros_session):
    """A :class:`Probe` node on ``ros_session``."""
    return ros_session.add(Probe(ros_session.context))


@pytest.fixture
def flexarm_nodes(ros_session):
    """Factory of :class:`FlexarmNodes` on ``ros_session``; processes are stopped at the end."""
    made = []

    def make(model="paper_manipulator", controller=True, processes=False, **kw):
        nodes = FlexarmNodes(ros_session, model, controller=controller, processes=processes,
                             **kw)
        made.append(nodes)
        return nodes
    try:
        yield make
    finally:
        for nodes in made:
            nodes.stop()
