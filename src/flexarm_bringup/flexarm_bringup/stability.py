"""Stability of the sampled collocated PD loop (eq. 19 with a zero-order hold), from the
linearized models of the gain schedule (ROS-free)."""
import numpy as np

from flexarm_control.core import pd_loop_radius, zoh  # noqa: F401 - zoh re-exported


def sampled_loop_radius(model, Kp, Kv, h, full=True):
    """Spectral radius of the collocated PD loop of eq. 19 sampled every h with a ZOH
    (:func:`flexarm_control.core.pd_loop_radius`). Below 1: stable about that point."""
    return pd_loop_radius(model, Kp, Kv, h, servo=False, full=full)


def schedule_loop_radii(schedule, h):
    """:func:`sampled_loop_radius` at every point of a GainSchedule (n,)."""
    return np.array([sampled_loop_radius(m, schedule.Kp[i], schedule.Kv[i], h)
                     for i, m in enumerate(schedule.models)])
