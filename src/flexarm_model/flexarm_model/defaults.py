"""The defaults of the loop's settings, in one table.

The nodes declare their parameters with these defaults, units and ranges
(``rate_hz``, ``n_points``, ...), ``flexarm run`` / ``study`` / ``linearize``
use them as option defaults, and the library functions as keyword defaults
(:func:`flexarm_model.schedule.gain_schedule`, ``flexarm_bringup.closed_loop.LoopSetup``,
``flexarm_bringup.run.RunOptions``, the study). README.md's parameter table
shows the same values (a test compares them).
"""
from dataclasses import dataclass

from .limits import MAX_LINEARIZATIONS


@dataclass(frozen=True)
class Setting:
    """One setting: ``name``, ``default``, ``unit`` (SI or None), the closed range
    ``low`` ... ``high`` (None: open on that side) and a one-line ``description``."""
    name: str
    default: object
    unit: str | None
    low: float | None
    high: float | None
    description: str

    def declare_args(self):
        """``default``, ``unit``, ``low``, ``high`` as keywords of
        ``flexarm_ros.node.declare`` (the unset ones left out)."""
        out = {"default": self.default}
        for key in ("unit", "low", "high"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out


SETTINGS = {s.name: s for s in (
    Setting("rate_hz", 500.0, "Hz", 1.0, 20000.0,
            "control rate (the sampling of the plan); a whole number of ns per period"),
    Setting("n_points", 13, None, 1, MAX_LINEARIZATIONS,
            "linearization points of the gain schedule (paper: 13)"),
    Setting("beta", 0.8, None, 1e-6, 10.0,
            "relative damping of the servo loops, eq. 21 (paper 0.7 ... 0.9)"),
    Setting("bandwidth_ratio", 0.5, None, None, None,
            "servo bandwidth omega_i / lowest corresponding constrained frequency (> 0; "
            "paper: 0.5)"),
    Setting("tail_s", 1.0, "s", 0.0, 3600.0, "simulated time after the end of the plan"),
    Setting("du_timeout_s", 5.0, "s", 1e-3, 3600.0,
            "lock-step: longest wait for du; real time: longest watchdog hold"),
    Setting("watchdog_s", 0.5, "s", 1e-3, 3600.0,
            "real time: no fresh du for this long holds the plant"),
    Setting("integrator", "trbdf2", None, None, None,
            "fixed-step integrator of the plant: trbdf2 (L-stable) or rk4"),
    Setting("marker_rate_hz", 30.0, "Hz", None, None,
            "marker rate in simulated time, 0 < rate <= rate_hz"),
    Setting("deflection_scale", 1.0, None, 0.0, None,
            "flexible deformations drawn times this (1: true size)"),
    Setting("start_timeout_s", 300.0, "s", None, None,
            "flexarm run: longest wait for the nodes to be ready"),
)}

RATE_HZ = SETTINGS["rate_hz"].default
N_POINTS = SETTINGS["n_points"].default
BETA = SETTINGS["beta"].default
BANDWIDTH_RATIO = SETTINGS["bandwidth_ratio"].default
TAIL_S = SETTINGS["tail_s"].default
DU_TIMEOUT_S = SETTINGS["du_timeout_s"].default
WATCHDOG_S = SETTINGS["watchdog_s"].default
INTEGRATOR = SETTINGS["integrator"].default
MARKER_RATE_HZ = SETTINGS["marker_rate_hz"].default
DEFLECTION_SCALE = SETTINGS["deflection_scale"].default
START_TIMEOUT_S = SETTINGS["start_timeout_s"].default


def declare_args(name):
    """The ``flexarm_ros.node.declare`` keywords (default, unit, range) of setting ``name``."""
    return SETTINGS[name].declare_args()
