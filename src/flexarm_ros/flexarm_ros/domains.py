"""ROS domain ids that no other flexarm process on this machine holds at the same time.

Every flexarm run (and every test session that uses :func:`acquire_domain`) takes a
ROS domain id that no other such process holds: an exclusive ``flock`` on a lock file per
domain id (``<tmp>/flexarm-ros-domains/domain-<id>.lock``). The lock is held as long as
the lease is open and goes with the process when it dies (the kernel drops it; no stale
locks after a crash), so two runs started at the same moment, and parallel test sessions,
never get the same id. Processes that do not take these locks (a ``ros2`` tool, a node
started by hand on ROS_DOMAIN_ID=N) are not seen; a run's foreign-publisher watch
(:mod:`flexarm_bringup.isolation`) catches what then gets onto its topics.

No rclpy here: the leases are plain files.
"""
import fcntl
import os
import tempfile
from pathlib import Path

#: Domain ids handed out by :func:`acquire_domain` (Fast DDS's ports allow 0 ... 232;
#: 0 is everybody's default and stays free).
DOMAIN_FIRST, DOMAIN_LAST = 1, 200
#: Environment variable that moves the lock directory (default: the temp directory).
LOCK_DIR_ENV = "FLEXARM_DOMAIN_LOCK_DIR"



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
        try:
            self.release()
        except Exception:  # noqa: BLE001 - at interpreter exit the modules may be gone;
            pass           # the kernel drops the lock with the process anyway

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
