"""Small helpers the three flexarm nodes share: described parameters, lean nodes, ``main()``."""
import math
import os
import sys
import time

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from flexarm_model.threads import dump_stacks_on_sigusr1, single_threaded_blas
from flexarm_model.warmup import load_kernels


#: Shortest interval (s) between two log lines of one message counter (FlexarmNode.count).
COUNT_LOG_S = 1.0


class FlexarmNode(Node):
    """rclpy Node with an optional *lean* mode for many nodes in one process.

    A lean node has no parameter services (``ros2 param`` cannot reach it; its
    parameters are still declared, overridable and validated in-process), no type
    description service, and no default QoS-event handlers on its endpoints
    (no "incompatible QoS" warnings). Each of those is an entity that an rclpy
    executor visits on every wait; in the all-in-one run (planner, controller,
    sim and recorder on one executor) dropping them roughly halves the
    SingleThreadedExecutor's cost per control step (bench/bench_ros.py). Nodes
    started on their own (``main()``, ``ros2 run``) are not lean.
    """

    def __init__(self, node_name, lean=False, **kwargs):
        self._lean = bool(lean)
        if self._lean:
            kwargs.setdefault("start_parameter_services", False)
            over = list(kwargs.get("parameter_overrides") or [])
            if not any(p.name == "start_type_description_service" for p in over):
                over.append(Parameter("start_type_description_service", value=False))
            kwargs["parameter_overrides"] = over
        super().__init__(node_name, **kwargs)

    def count(self, key, text=None, level="warn"):
        """Add one to the message counter ``key`` (e.g. ``joint_states_dropped``) and, with
        ``text``, log it with the count so far (throttled to one line a second).

        The counters are in ``self.counters`` and, if any is not zero, in one log line when
        the node is destroyed (:meth:`counter_line`): what a node without a status topic
        dropped."""
        counters = self.__dict__.setdefault("counters", {})
        n = counters[key] = counters.get(key, 0) + 1
        if text is not None:
            # throttled per key here: rclpy's throttle is per call site, and one call site
            # must not change its severity between calls (rclpy raises ValueError)
            logged = self.__dict__.setdefault("_count_logged", {})
            now = time.monotonic()
            if now - logged.get(key, -math.inf) >= COUNT_LOG_S:
                logged[key] = now
                line = f"{text} ({key}: {n} so far)"
                if level == "error":
                    self.get_logger().error(line)
                else:
                    self.get_logger().warn(line)
        return n

    def _has_sim_drops(self):
        return False

    def counter_line(self):
        """'message counters: key=n ...' of every counter (``none`` if nothing was counted)."""
        counters = getattr(self, "counters", {})
        body = " ".join(f"{k}={v}" for k, v in sorted(counters.items())) or "none"
        return f"message counters: {body}"

    def destroy_node(self):
        try:
            if any(getattr(self, "counters", {}).values()) or self._has_sim_drops():
                self.get_logger().info(self.counter_line())
        except Exception:  # noqa: BLE001 - a logger gone at shutdown must not stop the cleanup
            pass
        return super().destroy_node()

    def declare_model(self):
        """Declare the read-only ``model`` parameter and load the mechanism it names."""
        from flexarm_model.models import load_model
        self.model_name = declare(self, "model", "paper_manipulator",
                                  "built-in model name or path to a YAML model file",
                                  read_only=True)
        self.mech = load_model(self.model_name)
        return self.mech

    def create_publisher(self, *args, **kwargs):
        if getattr(self, "_lean", False):
            kwargs.setdefault("event_callbacks",
                              PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        if getattr(self, "_lean", False):
            kwargs.setdefault("event_callbacks",
                              SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)

def matched(node, *endpoints):
    """Every given publisher (subscription) of ``node`` is matched to every subscription
    (publisher) that the ROS graph knows on its topic (none known: nothing to wait for).

    A count of at least one is not enough where several nodes listen on a topic: the
    count of a publisher becomes 1 when the first of them matches, and a message
    published then does not reach the others (volatile QoS).
    """
    for ep in endpoints:
        if hasattr(ep, "get_subscription_count"):
            have, known = ep.get_subscription_count(), node.count_subscribers(ep.topic_name)
        else:
            have, known = ep.get_publisher_count(), node.count_publishers(ep.topic_name)
        if have < known:
            return False
    return True


_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def declare(node, name, default, description, unit=None, read_only=False, low=None, high=None,
            ptype=None):
    """Declare a parameter with a description, its unit and an optional range; return its value.

    ``ptype`` (a ParameterType) is needed when the default does not fix the
    type (arrays). Ranges are enforced by rclpy; out-of-range overrides raise
    ``InvalidParameterValueException`` naming the parameter.
    """
    text = description + (f" [{unit}]" if unit else "")
    desc = ParameterDescriptor(name=name, description=text, read_only=read_only)
    if ptype is None:
        ptype = _TYPES[type(default)]
    desc.type = ptype
    if low is not None or high is not None:
        if ptype == ParameterType.PARAMETER_INTEGER:
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
    if unit:
        desc.additional_constraints = f"unit: {unit}"
    return node.declare_parameter(name, default, desc).value


def accept():
    return SetParametersResult(successful=True)


def reject(reason):
    return SetParametersResult(successful=False, reason=reason)


def spin_until(executor, predicate, timeout_s, step_s=0.05):
    """Spin ``executor`` until ``predicate()`` or ``timeout_s`` (wall); return predicate()."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        left = deadline - time.monotonic()
        if left <= 0:
            return bool(predicate())
        executor.spin_once(timeout_sec=min(step_s, left))
    return True


EXECUTORS = ("events", "single")


def make_executor(kind, context=None):
    """A single-threaded rclpy executor: 'events' (``rclpy.experimental.EventsExecutor``,
    C++; every callback runs in the spinning thread) or 'single' (SingleThreadedExecutor).

    The EventsExecutor must always be spun with a finite timeout: in rclpy 7.1
    (Jazzy) it busy-waits without one, and events from other threads (timers,
    messages from other processes) starve (``flexarm_bringup.run.spin_until_finished``).
    """
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    raise ValueError(f"unknown executor {kind!r}; valid: {', '.join(EXECUTORS)}")


def run_node(make_node, args=None, finished=None):
    """The Jazzy ``main()`` idiom for one node.

    ``rclpy.init(args=args)``; build the node (a construction error, such as
    a bad parameter, is logged and gives exit status 1); spin until Ctrl-C,
    an external shutdown, or ``finished(node)`` returns an exit status
    (an int); finally destroy the node and ``rclpy.try_shutdown()``.

    The executor is rclpy's EventsExecutor, or the SingleThreadedExecutor if
    the environment variable ``FLEXARM_EXECUTOR`` is ``single``. Either way it
    spins with a 0.1 s timeout (never without one, see :func:`make_executor`).
    BLAS is limited to one thread (:func:`flexarm_model.threads.single_threaded_blas`);
    SIGUSR1 prints the stacks of every thread (:func:`flexarm_model.threads.dump_stacks_on_sigusr1`).
    The kernels are loaded first (:func:`flexarm_model.warmup.load_kernels`: compiled once
    per machine, under a lock that nodes starting together share).
    """
    single_threaded_blas()
    dump_stacks_on_sigusr1()
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        # The executor first: rclpy's SIGINT handler visits every executor, and one
        # still under construction when Ctrl-C comes (the node has just said it is
        # up) has no guard condition yet (AttributeError '_sigint_gc').
        try:
            executor = make_executor(os.environ.get("FLEXARM_EXECUTOR") or "events")
        except ValueError as exc:
            print(f"[ERROR] FLEXARM_EXECUTOR: {exc}", file=sys.stderr)
            return 1
        try:
            # the first start on this machine compiles the kernels (and says so on
            # stderr); nodes starting together compile once, the others wait and load
            load_kernels()
            node = make_node()
        except Exception as exc:   # noqa: BLE001 - report any construction failure, then exit 1
            print(f"[ERROR] {exc}", file=sys.stderr)
            return 1
        executor.add_node(node)
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:   # noqa: BLE001 - re-raised unless the context was shut down
                # Ctrl-C between rclpy.ok() and the wait set: rclpy's SIGINT handler shut
                # the context down, and spin_once fails with RCLError ("the given context
                # is not valid") instead of raising ExternalShutdownException
                if rclpy.ok():
                    raise
                break
            if finished is not None:
                code = finished(node)
                if code is not None:
                    status = int(code)
                    break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
