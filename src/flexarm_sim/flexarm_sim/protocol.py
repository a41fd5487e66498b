"""The sim's stepping protocol with the controller and its accounting (ROS-free).

The sim publishes the measurement at t_k and steps to t_{k+1} with the controller's answer
du (or servo command) stamped t_k. :class:`StepProtocol` decides when, and counts what went
wrong; the node (:mod:`flexarm_sim.node`) feeds it and does what it says: it integrates,
publishes, starts and cancels the timer. Times ``now`` are wall seconds from one monotonic
clock (``time.monotonic()``), passed in, so the decisions can be tested with made-up times.

``lockstep``
    Every du answering the expected measurement (stamp t_k) makes one step (:data:`ADVANCE`);
    any other stamp is *stale*. No valid du within ``du_timeout_s`` fails the run.
``realtime``
    A wall-clock timer steps once per period ``dt`` with the newest du held. The timer starts
    when the controller answers the first measurement, or after ``du_timeout_s`` without it.
    At a tick, no du for t_k held is a *miss* (the step applies the held, older one); a du for
    an earlier measurement arriving after its step began is *late* (held if newer than the
    held one); one for a later measurement is *stale*. A tick more than 1.5 dt after the last
    one is an *overrun*. Watchdog: no fresh du for ``watchdog_s`` at a tick *holds* the plant
    (no more steps; the measurement is republished every ``watchdog_s``); a du answering it
    resumes, none within ``du_timeout_s`` of holding fails the run.
"""
from dataclasses import dataclass

from flexarm_model.timebase import to_s

MODES = ("lockstep", "realtime")
#: The protocol's phases: not started, stepping, held by the watchdog, ended.
IDLE, RUNNING, HOLDING, ENDED = "idle", "running", "holding", "ended"
#: What the node is told to do (:attr:`Action.kind`).
ADVANCE = "advance"          #: integrate from t_k with :attr:`StepProtocol.held_du`
START_TIMER = "start_timer"  #: start the real-time timer (a reason: say why, as a warning)
HOLD = "hold"                #: cancel the timer, state holding with the reason
RESUME = "resume"            #: state running with the reason, restart the timer
REPUBLISH = "republish"      #: publish the last measurement again (holding)
FAIL = "fail"                #: end the run with an error, the reason
#: The counters the protocol keeps in :attr:`StepProtocol.stats`.
COUNTERS = ("du_received", "stale", "missed", "late", "overruns", "ticks", "holds")
#: A tick later than this many periods after the last one counts as an overrun.
OVERRUN_PERIODS = 1.5


@dataclass(frozen=True)
class Action:
    """One thing for the node to do: ``kind`` (:data:`ADVANCE`, ...) and a ``reason``."""
    kind: str
    reason: str = ""


_ADVANCE = Action(ADVANCE)
_REPUBLISH = Action(REPUBLISH)


class StepProtocol:
    """Lock-step or real-time stepping decisions and their counters (see the module doc).

    Parameters
    ----------
    mode : str
        ``lockstep`` or ``realtime``.
    dt : float
        Control period (s).
    du_timeout_s, watchdog_s : float
        Wall times (s), see the module docstring; may be changed between calls.
    held_du : object
        The answer held before the first one arrives (zeros, or None for servo commands).
    what : str
        Name of the answer in messages (``delta_u`` or ``servo command``).
    stats : dict, optional
        Counter dict to keep :data:`COUNTERS` in (the node's, beside its own counters).
    """

    def __init__(self, mode, dt, du_timeout_s, watchdog_s, held_du=None, what="delta_u",
                 stats=None):
        if mode not in MODES:
            raise ValueError(f"mode: {mode!r} is not one of {', '.join(MODES)}")
        self.mode, self.dt, self.what = mode, float(dt), what
        self.du_timeout_s, self.watchdog_s = float(du_timeout_s), float(watchdog_s)
        self.stats = {} if stats is None else stats
        for key in COUNTERS:
            self.stats.setdefault(key, 0)
        self.phase = IDLE
        self.held_du = held_du          # du or ServoCommand applied over the next step
        self.held_stamp = -1            # the stamp (ns) of the measurement it answered
        self.expect_ns = None           # the measurement waiting for its answer
        self.t_ns, self.k = 0, 0        # the plant: time (ns) and step
        self.wait_since = None          # when expect_ns was published
        self.timer_started = False
        self.last_du_wall = None        # real time: when the last fresh du came
        self.last_tick = None
        self.hold_since = self.last_republish = None

    @property
    def realtime(self):
        return self.mode == "realtime"

    # ------------------------------------------------------------------ the run
    def start(self, t_ns, k, now):
        """The first measurement (t_ns, step k) is out at ``now``: running."""
        self.phase = RUNNING
        self.t_ns, self.k = t_ns, k
        self.expect_ns, self.wait_since = t_ns, now

    def advanced(self, t_ns, k, now):
        """A step ended at t_ns (step k); its measurement is out at ``now``."""
        self.t_ns, self.k = t_ns, k
        self.expect_ns, self.wait_since = t_ns, now

    def end(self):
        """The run ended (done, stopped or failed): no more decisions."""
        self.phase = ENDED

    # ------------------------------------------------------------------ events
    def on_du(self, t_ns, du, now):
        """A du (or servo command) stamped t_ns arrived at ``now``: the actions, in order."""
        actions = []
        if self.phase == HOLDING and t_ns == self.expect_ns:
            actions.append(self._resume(now))
        if self.phase != RUNNING:
            return actions
        self.stats["du_received"] += 1
        if not self.realtime:
            if t_ns != self.expect_ns:
                self.stats["stale"] += 1
            else:
                self.held_du, self.held_stamp = du, t_ns
                actions.append(_ADVANCE)
        elif t_ns == self.expect_ns:
            self.held_du, self.held_stamp = du, t_ns
            self.last_du_wall = now
            if not self.timer_started:
                actions.append(self._start_timer(now))
        elif t_ns < self.expect_ns:
            self.stats["late"] += 1
            if t_ns > self.held_stamp:
                self.held_du, self.held_stamp = du, t_ns
                self.last_du_wall = now
        else:
            self.stats["stale"] += 1
        return actions

    def tick(self, now, pending=None):
        """The real-time timer fired at ``now``: :data:`ADVANCE`, :data:`HOLD` or None.

        ``pending``, if given, is called when no du for this step is held yet: it hands
        over (:meth:`on_du`) the du messages that have arrived but not been handled, since a
        du that is there when the step begins is not a miss.
        """
        if self.phase != RUNNING:
            return None
        if self.last_tick is not None and now - self.last_tick > OVERRUN_PERIODS * self.dt:
            self.stats["overruns"] += 1
        self.last_tick = now
        if self.held_stamp != self.expect_ns and pending is not None:
            pending()
            if self.phase != RUNNING:
                return None
        if self.held_stamp != self.expect_ns and now - self.last_du_wall > self.watchdog_s:
            return self._hold(now)
        self.stats["ticks"] += 1
        if self.held_stamp != self.expect_ns:
            self.stats["missed"] += 1
        return _ADVANCE

    def supervise(self, now):
        """The periodic check at ``now``: :data:`FAIL`, :data:`START_TIMER`,
        :data:`REPUBLISH` or None."""
        if self.phase == RUNNING and not self.realtime:
            if now - self.wait_since > self.du_timeout_s:
                return Action(FAIL, (
                    f"lock-step: no valid {self.what} for t = {to_s(self.expect_ns):.6g} s "
                    f"within du_timeout_s = {self.du_timeout_s:g} s (controller stopped or not "
                    f"answering); stopped at step {self.k}"))
        elif self.phase == RUNNING and not self.timer_started:
            if now - self.wait_since > self.du_timeout_s:
                return self._start_timer(now, (
                    f"real time: no delta_u for the first measurement within du_timeout_s = "
                    f"{self.du_timeout_s:g} s; the timer starts without it"))
        elif self.phase == HOLDING:
            if now - self.hold_since > self.du_timeout_s:
                return Action(FAIL, (
                    f"real-time watchdog: no delta_u for {now - self.hold_since:.3g} s of "
                    f"holding (du_timeout_s = {self.du_timeout_s:g} s; controller stopped or "
                    f"not answering); stopped at t = {to_s(self.t_ns):.6g} s, step {self.k}"
                    + self.miss_note()))
            if now - self.last_republish >= self.watchdog_s:
                self.last_republish = now
                return _REPUBLISH
        return None

    def miss_note(self):
        """Real time with misses: the closed loop ran on du a period old; say how often."""
        s = self.stats
        if not self.realtime or not s["missed"]:
            return ""
        return (f"; the closed loop diverged in real time: {s['missed']} of {s['ticks']} steps "
                f"missed their du ({s['late']} late), each applying a du one period old")

    # ------------------------------------------------------------------ transitions
    def _start_timer(self, now, reason=""):
        self.timer_started = True
        self.last_tick = self.last_du_wall = now
        return Action(START_TIMER, reason)

    def _hold(self, now):
        self.stats["holds"] += 1
        self.phase = HOLDING
        self.hold_since = self.last_republish = now
        last = ("none yet" if self.held_stamp < 0
                else f"last du stamped t = {to_s(self.held_stamp):.6g} s")
        return Action(HOLD, (
            f"real-time watchdog: no fresh delta_u for watchdog_s = {self.watchdog_s:g} s "
            f"({last}); holding the safe state: plant frozen at t = {to_s(self.t_ns):.6g} s, "
            f"step {self.k} (no more steps); a du for that measurement resumes, none within "
            f"du_timeout_s = {self.du_timeout_s:g} s stops the run"))

    def _resume(self, now):
        held = now - self.hold_since
        self.phase = RUNNING
        self.hold_since = None
        self.last_du_wall = self.last_tick = now
        return Action(RESUME, f"running (resumed after holding {held:.3g} s at step {self.k})")
