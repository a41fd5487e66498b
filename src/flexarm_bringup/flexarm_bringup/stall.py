"""A hang guard for ``flexarm run``: a process that stops making progress ends with an error.

rclpy 7.1's EventsExecutor has a livelock: spun without a deadline it busy-waits at 100 %
CPU while every event posted from another thread (timer ticks, messages, a stop request)
starves, and from outside it cannot be woken (``shutdown`` from another thread blocks
too; test/reliability/test_stall_guard.py shows both). flexarm always spins it with a
deadline, but a run that still got stuck that way would spin forever: its own
lock-step and real-time watchdogs are timers, so they starve with the rest, and so do
the stop requests of SIGINT and SIGTERM.

:class:`StallGuard` is the last line: a daemon thread, independent of the executor,
that watches a progress counter. The run bumps it (:meth:`StallGuard.beat`) from a
timer of the executor and between the steps of its own loops; when it has not moved
for ``stall_s`` of wall time, the guard prints one line naming the stall and what the
run was doing, the stacks of every thread (:func:`faulthandler.dump_traceback`), and
ends the process with exit status 1 (:data:`EXIT_STALLED`). The staged output stays
``OUT.incomplete-*`` with the bag so far; nothing reports success. ``stall_s`` is far
above the longest callback of a running loop (one control step, milliseconds) and above
``du_timeout_s``, after which the sim's own watchdog ends a run whose controller went
quiet, so a slow or loaded machine does not trip it: it catches only a process that
has stopped running its callbacks altogether.

No ROS code here.
"""
import faulthandler
import os
import sys
import threading
import time

#: Exit status of a run ended by the guard (the same as any failed run).
EXIT_STALLED = 1

#: Default wall time (s) without progress after which the guard ends the process.
STALL_S = 120.0


class StallGuard:
    """Watch a progress counter from a daemon thread; end the process when it stalls.

    Parameters
    ----------
    stall_s : float
        Wall time (s) without a :meth:`beat` after which the process is ended.
    what : str
        Name of the process in the message (``flexarm run``).
    poll_s : float, optional
        How often the thread looks (s); default ``min(1, stall_s / 10)``.
    stream : file, optional
        Where the line and the stacks go (default ``sys.stderr``); must have a file
        descriptor (faulthandler writes to it directly).
    exit : callable, optional
        Called with :data:`EXIT_STALLED` to end the process (default :func:`os._exit`:
        the main thread is stuck, so nothing else can end it).

    Notes
    -----
    The guard starts disarmed: :meth:`arm` with the name of the phase (``"the closed
    loop"``) starts the clock, :meth:`disarm` stops it (a phase with no executor, such
    as writing the plots). :meth:`beat` is one integer increment, cheap enough for
    every timer tick.
    """

    def __init__(self, stall_s=STALL_S, what="flexarm run", poll_s=None, stream=None,
                 exit=os._exit):   # noqa: A002 - the process's exit, by name
        if not stall_s > 0:
            raise ValueError(f"stall_s must be > 0, got {stall_s!r}")
        self.stall_s = float(stall_s)
        self.what = what
        self.poll_s = min(1.0, self.stall_s / 10) if poll_s is None else float(poll_s)
        self.stream = stream
        self._exit = exit
        self.beats = 0
        self.phase = None
        self.phase_stall_s = self.stall_s
        self.fired = False
        self._wake = threading.Event()
        self._thread = None

    def beat(self):
        """Mark progress (any thread)."""
        self.beats += 1

    def arm(self, phase, stall_s=None):
        """Start (or move on to) watching ``phase`` (a phrase for the message), with
        ``stall_s`` for this phase (default: the guard's)."""
        self.phase = phase
        self.phase_stall_s = self.stall_s if stall_s is None else float(stall_s)
        self.beat()
        if self._thread is None:
            self._thread = threading.Thread(target=self._watch, name="flexarm-stall-guard",
                                            daemon=True)
            self._thread.start()

    def disarm(self):
        """Stop watching (the thread ends)."""
        self.phase = None
        self._wake.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        self._thread = None
        self._wake.clear()

    def _watch(self):
        seen, since = self.beats, time.monotonic()
        while not self._wake.wait(self.poll_s):
            now = time.monotonic()
            if self.beats != seen:
                seen, since = self.beats, now
            elif now - since >= self.phase_stall_s:
                self._fire(now - since)
                return

    def _fire(self, idle_s):
        self.fired = True
        stream = self.stream if self.stream is not None else sys.stderr
        try:
            stream.write(f"{self.what}: error: no progress for {idle_s:.0f} s during "
                         f"{self.phase} (the ROS executor stopped running callbacks: a "
                         f"livelock); the stacks of every thread follow, the output stays "
                         f"incomplete\n")
            stream.flush()
            faulthandler.dump_traceback(file=stream, all_threads=True)
            stream.flush()
        finally:
            self._exit(EXIT_STALLED)
