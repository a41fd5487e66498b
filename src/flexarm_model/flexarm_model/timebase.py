"""Simulation time as integer nanoseconds, the one time base of every flexarm node and loop.

Stamps, the simulation clock and the plan's sample times are integer
nanoseconds (what ``builtin_interfaces/Time`` and ``Duration`` carry), so a
time survives a trip through a message bit for bit. The float time a core
sees is :func:`to_s` of them, computed the same way everywhere, so that the
nodes and the in-process closed loop agree bit for bit.
"""
import math

NS_PER_S = 1_000_000_000


def to_ns(t):
    """Seconds (float) -> integer nanoseconds, rounded to the nearest."""
    return int(round(float(t) * NS_PER_S))


def to_s(t_ns):
    """Integer nanoseconds -> seconds (float), the one conversion used everywhere."""
    return int(t_ns) / NS_PER_S


def period_ns(rate_hz):
    """Control period (integer ns) of a rate (Hz); the rate must give a whole number of ns."""
    rate_hz = float(rate_hz)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate must be positive and finite, got {rate_hz} Hz")
    dt_ns = NS_PER_S / rate_hz
    if abs(dt_ns - round(dt_ns)) > 1e-6 * dt_ns or round(dt_ns) < 1:
        raise ValueError(f"rate {rate_hz} Hz does not give a whole number of nanoseconds "
                         f"per period ({dt_ns} ns)")
    return int(round(dt_ns))
