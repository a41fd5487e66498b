"""ROS domain ids that no other process on this machine is using at the same time.

Two flexarm runs, or two test sessions, on one machine with DDS on loopback see each
other whenever they share a domain id. :class:`DomainLease` takes an id and holds an
exclusive ``flock`` on a lock file of its own for as long as the lease lives; any other
process that asks for an id skips the ids whose locks are held. The kernel drops a lock
when its process ends, so a killed process never leaves an id taken.

The lock files live in ``$FLEXARM_DOMAIN_LOCKS`` (default: ``flexarm-ros-domains`` in the
temporary directory).
"""
import fcntl
import os
import tempfile
from pathlib import Path

#: Valid ROS 2 domain ids for Fast DDS's default port mapping are 0 ... 232.
MAX_DOMAIN_ID = 232


def lock_dir():
    """Directory of the lock files (created on first use)."""
    d = Path(os.environ.get("FLEXARM_DOMAIN_LOCKS")
             or Path(tempfile.gettempdir()) / "flexarm-ros-domains")
    d.mkdir(parents=True, exist_ok=True)
    return d


class DomainLease:
    """An exclusive ROS domain id in ``[low, high]``, held until :meth:`release`.

    Parameters
    ----------
    low, high : int
        The range to choose from (inclusive).
    domain_id : int, optional
        Take exactly this id; :class:`RuntimeError` if another process holds it.

    Raises
    ------
    ValueError
        A range outside 0 ... 232 or empty.
    RuntimeError
        Every id of the range is taken (or the requested one is).
    """

    def __init__(self, low=1, high=100, domain_id=None):
        if domain_id is not None:
            low = high = int(domain_id)
        low, high = int(low), int(high)
        if not 0 <= low <= high <= MAX_DOMAIN_ID:
            raise ValueError(f"domain id range [{low}, {high}] is not within "
                             f"[0, {MAX_DOMAIN_ID}]")
        self._fd = None
        self.domain_id = None
        span = high - low + 1
        start = (os.getpid() * 7919) % span   # spread concurrent processes over the range
        for k in range(span):
            cand = low + (start + k) % span
            fd = os.open(lock_dir() / f"domain-{cand}.lock", os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self._fd, self.domain_id = fd, cand
            return
        which = f"domain id {low}" if low == high else f"every domain id in [{low}, {high}]"
        raise RuntimeError(f"{which} is in use by another flexarm process on this machine")

    def release(self):
        """Give the id back (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def __del__(self):
        self.release()

    def __repr__(self):
        return f"DomainLease({self.domain_id})"
