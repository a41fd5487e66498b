"""Stop requests of ``flexarm run``: SIGINT, SIGTERM and SIGHUP end a run as an interrupt.

Python's default reactions do not let a run end cleanly: SIGTERM and SIGHUP
kill the process at once (the bag loses its index and metadata.yaml), and
SIGINT raises KeyboardInterrupt wherever the main thread happens to be, often
inside a node's callback (the EventsExecutor then logs a FATAL with a
traceback) or inside a library call. :class:`StopSignals` replaces the
handlers of the three signals by one that only records the request; the run
polls :attr:`StopRequest.requested` between callbacks, stops the simulator,
drains and closes the bag, writes summary.json with ``state: interrupted``
and exits with ``128 + signal number`` (130 SIGINT, 143 SIGTERM, 129 SIGHUP),
as a shell reports a process killed by that signal.

No ROS code here: the run's rclpy context is initialised without rclpy's own
signal handlers (rclpy's default for a non-default context).
"""
import signal

#: Signals that end a run as an interrupt.
STOP_SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")


class StopRequest:
    """A stop request: set once by :meth:`request` (a signal handler, or code), read by the run.

    Attributes
    ----------
    signum : int or None
        The first signal that asked to stop (None: not requested, or requested by code
        without a signal).
    requested : bool
    """

    def __init__(self):
        self.requested = False
        self.signum = None

    def request(self, signum=None):
        """Ask the run to stop (keeps the first signal; later requests change nothing)."""
        if not self.requested:
            self.requested, self.signum = True, signum

    @property
    def signal_name(self):
        """'SIGTERM' etc., or None."""
        return None if self.signum is None else signal.Signals(self.signum).name

    @property
    def reason(self):
        return (f"interrupted by {self.signal_name}" if self.signum is not None
                else "interrupted")

    @property
    def exit_code(self):
        """128 + signal number (130 when stopped without a signal, as for Ctrl-C)."""
        return 128 + (self.signum if self.signum is not None else signal.SIGINT)


class StopSignals(StopRequest):
    """Context manager: while inside, SIGINT, SIGTERM and SIGHUP only :meth:`request` a stop.

    The handler does nothing else (no exception, no I/O), so it is safe wherever the
    main thread is interrupted. A second signal while the first is being handled ends
    the process as that signal does by default (the bag is then not closed). The
    previous handlers are restored on exit. Must be entered in the main thread
    (Python's rule for signal handlers).
    """

    def __init__(self, names=STOP_SIGNALS):
        super().__init__()
        self._signals = [getattr(signal, n) for n in names if hasattr(signal, n)]
        self._previous = {}

    def _handle(self, signum, frame):   # noqa: ARG002 - signal handler signature
        if self.requested:
            # a second signal: the user insists (a stuck drain, say); end as the signal says
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)
            return
        self.request(signum)

    def __enter__(self):
        for s in self._signals:
            self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc):
        for s, old in self._previous.items():
            signal.signal(s, old)
        self._previous.clear()
        return False
