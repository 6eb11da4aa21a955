"""Angle helpers shared by the controllers (ENU yaw, radians)."""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi
_PI = math.pi


def wrap_to_pi(angle_rad: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to the half-open interval (-pi, pi].

    Parameters
    ----------
    angle_rad : float or array_like
        Angles (rad), any shape.

    Returns
    -------
    float or numpy.ndarray
        Same shape as the input (a Python float for a scalar input), in (-pi, pi] (rad).

    Notes
    -----
    ``ControlCommand.heading_cmd_rad`` is documented on (-pi, pi]; numpy's
    remainder alone gives [-pi, pi), so -pi is mapped to +pi explicitly.
    """
    if type(angle_rad) is float and -_PI < angle_rad <= _PI:
        # Commonest call of all (commands, guidance): a Python float already in range is
        # returned as is, exactly what the scalar path below does, with one type test.
        return angle_rad
    if isinstance(angle_rad, (float, int)) and not isinstance(angle_rad, bool):
        # Scalar fast path (the controllers call this a dozen times per step): the same
        # arithmetic as the array path below, without numpy's per-call overhead.
        a = float(angle_rad)
        if -math.pi < a <= math.pi or not math.isfinite(a):
            return a if math.isfinite(a) else float("nan")
        w = math.pi - ((math.pi - a) % _TWO_PI)
        return w + _TWO_PI if w <= -math.pi else w
    a = np.asarray(angle_rad, dtype=float)
    wrapped = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    # pi - mod(pi - a, 2 pi) lies in (-pi, pi]; the mod can round to exactly 2 pi for
    # tiny negative arguments, which would give -pi: fold that back.
    wrapped = np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)
    # Angles already in range are returned untouched: the round trip through pi - (pi - a)
    # would lose the low bits of small angles.
    wrapped = np.where((a > -np.pi) & (a <= np.pi), a, wrapped)
    if wrapped.ndim == 0:
        return float(wrapped)
    return wrapped


def angle_difference_rad(to_rad: np.ndarray | float, from_rad: np.ndarray | float) -> np.ndarray | float:
    """Signed shortest rotation from ``from_rad`` to ``to_rad``, in (-pi, pi] (rad)."""
    return wrap_to_pi(np.asarray(to_rad, dtype=float) - np.asarray(from_rad, dtype=float))
