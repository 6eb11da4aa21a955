"""Environment variables every node of a run reads (no ROS here: the launcher checks them
before it starts anything, and the layering test keeps rclpy out of core modules).

- ``GLIDER_LIVELINESS_LEASE_S``: the liveliness lease of every node's lively writers and
  readers (glider_ros.ros.qos); run_mission.sh --liveliness-lease-s / --lossy-link set it.
  Every node of one graph must agree: a reader asking for a shorter lease than a writer
  offers does not match it.
- ``GLIDER_FAULT_STOP_AT``: fault injection for the reliability tests (docs/reliability.md,
  item 5): "GLIDER_ID:STEP" makes that glider's controller stop itself with SIGSTOP when it
  takes the fix of STEP, so that a stall starts at the same step in every run.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping

LEASE_ENV = "GLIDER_LIVELINESS_LEASE_S"
LEASE_RANGE_S = (0.5, 600.0)
DEFAULT_LEASE_S = 2.0
FAULT_STOP_ENV = "GLIDER_FAULT_STOP_AT"


def lease_from_environment(environ: Mapping[str, str] = os.environ) -> float:
    """The liveliness lease (s): ``GLIDER_LIVELINESS_LEASE_S`` if set, else DEFAULT_LEASE_S.

    Raises
    ------
    ValueError
        The variable is not a number within LEASE_RANGE_S (the message names it and the range).
    """
    text = environ.get(LEASE_ENV, "").strip()
    if not text:
        return DEFAULT_LEASE_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    low, high = LEASE_RANGE_S
    if not low <= value <= high:
        raise ValueError(f"{LEASE_ENV}={text!r}: allowed a number of seconds in [{low:g}, {high:g}]")
    return value


def fault_stop_step(glider_id: int, environ: Mapping[str, str] = os.environ) -> int | None:
    """The step at which glider ``glider_id``'s controller stops itself (``GLIDER_FAULT_STOP_AT``), or None.

    Raises
    ------
    ValueError
        The variable is set but not "GLIDER_ID:STEP" with integers, id >= 1, step >= 0.
    """
    text = environ.get(FAULT_STOP_ENV, "").strip()
    if not text:
        return None
    try:
        gid, step = (int(part) for part in text.split(":"))
    except ValueError:
        gid = step = -1
    if gid < 1 or step < 0:
        raise ValueError(f"{FAULT_STOP_ENV}={text!r}: allowed GLIDER_ID:STEP (integers, id >= 1, step >= 0)")
    return step if gid == glider_id else None
