"""Keep concurrent flexarm runs apart: a free ROS domain id per run, a namespace, a watch for
foreign publishers.

Every flexarm run (and every test session that uses :func:`acquire_domain`) takes a
ROS domain id that no other such process holds: an exclusive ``flock`` on a lock file per
domain id (``<tmp>/flexarm-ros-domains/domain-<id>.lock``). The lock is held as long as
the lease is open and goes with the process when it dies (the kernel drops it; no stale
locks after a crash), so two runs started at the same moment, and parallel test sessions,
never get the same id. Processes that do not take these locks (a ``ros2`` tool, a node
started by hand on ROS_DOMAIN_ID=N) are not seen; the :class:`ForeignWatch` of a run
catches what then gets onto its topics.

This module does not import rclpy: :class:`ForeignWatch` works on any object with
rclpy's graph methods (``count_publishers``, ``get_publishers_info_by_topic``).
"""
import fcntl
import os
import re
import tempfile
from pathlib import Path

#: Domain ids handed out by :func:`acquire_domain` (Fast DDS's ports allow 0 ... 232;
#: 0 is everybody's default and stays free).
DOMAIN_FIRST, DOMAIN_LAST = 1, 200
#: Environment variable that moves the lock directory (default: the temp directory).
LOCK_DIR_ENV = "FLEXARM_DOMAIN_LOCK_DIR"

_NS_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def lock_dir():
    """Directory of the per-domain lock files (made if missing, writable by everyone)."""
    d = Path(os.environ.get(LOCK_DIR_ENV) or Path(tempfile.gettempdir()) / "flexarm-ros-domains")
    d.mkdir(parents=True, exist_ok=True)
    try:
        os.chmod(d, 0o1777)
    except OSError:
        pass
    return d


class DomainLease:
    """An exclusive lock on one ROS domain id; :meth:`release` (or the end of the process)
    gives it back. Use as a context manager or keep it for the life of the run."""

    def __init__(self, domain_id, fd, path):
        self.domain_id, self._fd, self.path = int(domain_id), fd, path

    @property
    def held(self):
        return self._fd is not None

    def release(self):
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def __del__(self):
        self.release()

    def __repr__(self):
        return f"DomainLease({self.domain_id}, {'held' if self.held else 'released'})"


def try_lock_domain(domain_id):
    """The :class:`DomainLease` of ``domain_id`` if no other process holds it, else None."""
    path = lock_dir() / f"domain-{int(domain_id)}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return DomainLease(domain_id, fd, path)


def acquire_domain(first=DOMAIN_FIRST, last=DOMAIN_LAST, hint=0):
    """Lock a ROS domain id in first..last that no other process holds.

    The search starts at a place spread by the process id and ``hint`` (few
    collisions on the locks themselves; a test session passes a counter, so that
    it does not take a just-released id again at once) and tries every id once.

    Raises
    ------
    RuntimeError
        Every id in the range is held.
    """
    n = last - first + 1
    start = (os.getpid() * 7919 + int(hint)) % n
    for k in range(n):
        lease = try_lock_domain(first + (start + k) % n)
        if lease is not None:
            return lease
    raise RuntimeError(f"no free ROS domain id in {first}..{last}: every one is locked by "
                       f"another flexarm process (lock files in {lock_dir()})")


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

    def check(self):
        """Look at the graph now; returns (and keeps in ``found``) one text per foreign finding."""
        new = []
        for topic, n_own in self.own.items():
            n = self.node.count_publishers(topic)
            if n > n_own:
                names = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                for i in self.node.get_publishers_info_by_topic(topic)})
                new.append(f"{topic} has {n} publishers (nodes {', '.join(names)}), "
                           f"expected {n_own} of this run")
        for text in new:
            if text not in self.found:
                self.found.append(text)
        return new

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
