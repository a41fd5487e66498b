"""Keep concurrent flexarm runs apart: a free ROS domain id per run, a namespace, a watch for
foreign publishers.

Every flexarm run takes a ROS domain id that no other flexarm process holds
(:mod:`flexarm_ros.domains`: a ``flock`` per domain id). Processes that do not take these
locks (a ``ros2`` tool, a node started by hand on ROS_DOMAIN_ID=N) are not seen; the
:class:`ForeignWatch` of a run catches what then gets onto its topics.

This module does not import rclpy: :class:`ForeignWatch` works on any object with
rclpy's graph methods (``count_publishers``, ``get_publishers_info_by_topic``).
"""
import re

from flexarm_ros.domains import (DOMAIN_FIRST, DOMAIN_LAST, DomainLease,  # noqa: F401
                                 acquire_domain, lock_dir, try_lock_domain)

_NS_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def check_namespace(name):
    """'/name' of a ROS namespace given as 'name' or '/a/b'; ValueError naming the problem."""
    text = str(name).strip()
    tokens = [t for t in text.strip("/").split("/")]
    if not text.strip("/") or not all(_NS_TOKEN.match(t) for t in tokens):
        raise ValueError(f"namespace {name!r} is not a ROS namespace: expected names of "
                         f"letters, digits and '_' (not starting with a digit) separated "
                         f"by '/', e.g. flexarm_run2")
    return "/" + "/".join(tokens)


class Isolation:
    """How one run keeps to itself: ``domain_id``, ``namespace`` ('/flexarm'), the lease (if
    this process holds the domain's lock) and ``clock`` (the clock topic: '/clock' in the
    default namespace, '<namespace>/clock' in any other, so that two runs in different
    namespaces on one domain do not share a clock).

    Parameters
    ----------
    domain : int, optional
        The domain id to use (``--domain``); default: a free one (:func:`acquire_domain`).
    namespace : str, optional
        The nodes' namespace (``--namespace``); default ``/flexarm``.
    default_namespace : str
    """

    def __init__(self, domain=None, namespace=None, default_namespace="flexarm"):
        self.namespace = check_namespace(namespace or default_namespace)
        self.default_namespace = check_namespace(default_namespace)
        if domain is None:
            self.lease = acquire_domain()
            self.domain_id = self.lease.domain_id
            self.chosen = "a free domain id (locked for this run)"
        else:
            d = int(domain)
            if not 0 <= d <= 232:
                raise ValueError(f"--domain must be a ROS domain id in 0..232, got {domain}")
            self.domain_id = d
            self.lease = try_lock_domain(d)
            self.chosen = ("the given domain id (locked for this run)" if self.lease else
                           "the given domain id (also used by another flexarm process)")
        self.clock = ("/clock" if self.namespace == self.default_namespace
                      else f"{self.namespace}/clock")

    def topic(self, name):
        """Absolute name of a node-relative topic (absolute names other than /clock unchanged)."""
        if name == "/clock":
            return self.clock
        return name if name.startswith("/") else f"{self.namespace}/{name}"

    def node_args(self):
        """``cli_args`` for the nodes of this run: the clock remapped if it is not /clock."""
        if self.clock == "/clock":
            return []
        return ["--ros-args", "-r", f"/clock:={self.clock}"]

    def describe(self):
        """One line saying how the run is isolated."""
        return (f"isolation: ROS domain {self.domain_id} ({self.chosen}), namespace "
                f"{self.namespace}, clock {self.clock}; watch it with "
                f"ROS_DOMAIN_ID={self.domain_id}")

    def record(self):
        """The summary.json entry."""
        return {"domain_id": self.domain_id, "domain_locked": self.lease is not None,
                "domain_chosen": self.chosen, "namespace": self.namespace,
                "clock_topic": self.clock}

    def release(self):
        if self.lease is not None:
            self.lease.release()


class ForeignWatch:
    """Finds publishers on a run's topics that are not the run's own.

    Every flexarm topic has exactly one publisher in a run (the planner's
    trajectory, setpoint and nominal_tip, the sim's joint_states, tip, clock and
    sim_status, the controller's delta_u), so a topic with more publishers than
    its own has a foreign one. Node names cannot tell them apart (another run's
    controller is also ``/flexarm/controller``), the count can.

    Parameters
    ----------
    node : rclpy Node
        Any node of the run (its graph view is used).
    own : dict {topic: number of own publishers}
    """

    def __init__(self, node, own):
        self.node, self.own = node, dict(own)
        self.found = []
        self._by_topic = {}   # topic -> its finding in ``found`` (renamed as names arrive)

    def check(self):
        """Look at the graph now; returns (and keeps in ``found``) one text per foreign finding.

        DDS may announce an endpoint before the name of its node, which rclpy then shows
        as ``_NODE_NAME_UNKNOWN_``; a later check replaces the text of a topic already
        found with the names known by then.
        """
        new = []
        for topic, n_own in self.own.items():
            n = self.node.count_publishers(topic)
            if n > n_own:
                names = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                for i in self.node.get_publishers_info_by_topic(topic)})
                new.append((topic, f"{topic} has {n} publishers (nodes {', '.join(names)}), "
                                   f"expected {n_own} of this run"))
        for topic, text in new:
            old = self._by_topic.get(topic)
            if old is None:
                self.found.append(text)
            elif old != text and "_UNKNOWN_" in old:
                self.found[self.found.index(old)] = text
            else:
                continue
            self._by_topic[topic] = text
        return [text for _, text in new]

    def check_counts(self, published, received):
        """Messages received on a topic beyond what the run's nodes published there."""
        for topic, got in received.items():
            sent = published.get(topic)
            if sent is not None and got > sent:
                text = (f"{topic}: {got} messages received, this run published {sent}")
                if text not in self.found:
                    self.found.append(text)
        return self.found

    def reason(self):
        """The run's failure reason (None if nothing foreign was seen)."""
        if not self.found:
            return None
        return ("foreign publisher on this run's topics (another run or node on the same "
                "ROS domain and namespace; use another --domain or --namespace): "
                + "; ".join(self.found))
