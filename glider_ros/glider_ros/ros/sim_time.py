"""Simulated time in messages: builtin_interfaces/Time and rosgraph_msgs/Clock from seconds."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time


def stamp_of(t_s: float) -> Time:
    """builtin_interfaces/Time for a simulated time (s, >= 0), to the nanosecond."""
    total_ns = int(round(float(t_s) * 1e9))
    if total_ns < 0 or not math.isfinite(t_s):
        raise ValueError(f"stamp_of: t_s = {t_s!r}: must be finite and >= 0")
    return Time(sec=total_ns // 1_000_000_000, nanosec=total_ns % 1_000_000_000)


def seconds_of(stamp: Time) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9
