"""C1 transition between the commands of two modes (Section 4.2, Eq. 43).

    u_final = (1 - sigma(tau)) u_old + sigma(tau) u_new,   tau in [0, T], T = 30 s.

sigma is the cubic smoothstep 3 s^2 - 2 s^3 of s = tau / T (clipped to [0, 1]):
an S-shaped ("sigmoid-based") map with sigma(0) = 0, sigma(T) = 1 and zero slope at
both ends, so, extended by 0 before and 1 after the interval, it is C1 on the whole
time line. A normalised logistic, by contrast, keeps a nonzero slope at the ends
once clipped and would only be C0 there. The quintic 'smootherstep' (C2) is offered
as well.

Headings are blended on the circle along the shortest arc: blending 179 deg and
-179 deg passes through 180 deg, not through 0. While the new mode's course moves
during the blend, the arc chosen at the start is continued (never flipped to the
other side), see :func:`continued_heading_delta_rad`.
"""

from __future__ import annotations

import math

import numpy as np

from .angles import angle_difference_rad, wrap_to_pi
from .command import ActuatorCommand

SHAPES = ("smoothstep", "smootherstep")


def transition_fraction(tau_s: np.ndarray | float, duration_s: float = 30.0,
                        shape: str = "smoothstep") -> np.ndarray | float:
    """sigma(tau): 0 at tau <= 0, 1 at tau >= duration, C1 (C2 for smootherstep) in between.

    Parameters
    ----------
    tau_s : float or array_like
        Time since the transition began (s).
    duration_s : float
        Transition length T (s), > 0; paper: 30.
    shape : {'smoothstep', 'smootherstep'}

    Returns
    -------
    float or numpy.ndarray
        Dimensionless in [0, 1], shape of ``tau_s``.
    """
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f"transition_fraction: duration_s must be finite and > 0, got {duration_s}")
    if shape not in SHAPES:
        raise ValueError(f"transition_fraction: shape must be one of {SHAPES}, got {shape!r}")
    tau = np.asarray(tau_s, dtype=float)
    if not np.all(np.isfinite(tau)):
        raise ValueError("transition_fraction: tau_s must be finite")
    s = np.clip(tau / duration_s, 0.0, 1.0)
    if shape == "smoothstep":
        sigma = s * s * (3.0 - 2.0 * s)
    else:
        sigma = s * s * s * (s * (6.0 * s - 15.0) + 10.0)
    sigma = np.clip(sigma, 0.0, 1.0)
    return float(sigma) if sigma.ndim == 0 else sigma


def blend_values(old: np.ndarray | float, new: np.ndarray | float, fraction: float) -> np.ndarray | float:
    """(1 - sigma) old + sigma new, for linear quantities (any units)."""
    out = (1.0 - fraction) * np.asarray(old, dtype=float) + fraction * np.asarray(new, dtype=float)
    return float(out) if out.ndim == 0 else out


def blend_angles_rad(old_rad: np.ndarray | float, new_rad: np.ndarray | float,
                     fraction: float) -> np.ndarray | float:
    """Blend angles along the shortest arc: old + sigma wrap(new - old), wrapped to (-pi, pi] (rad).

    At sigma = 1 the result is ``new`` wrapped; for exactly opposite angles the arc
    is taken counter-clockwise (wrap gives +pi), so the choice is deterministic.
    """
    return wrap_to_pi(np.asarray(old_rad, dtype=float)
                      + fraction * np.asarray(angle_difference_rad(new_rad, old_rad), dtype=float))


def continued_heading_delta_rad(old_rad: float, new_rad: float, previous_delta_rad: float | None) -> float:
    """Rotation from ``old_rad`` to ``new_rad`` (rad), kept continuous from step to step.

    At the start of a blend (``previous_delta_rad`` None) it is the shortest arc. After
    that it is the value nearest the previous one, so a moving target that crosses
    the point opposite ``old_rad`` does not flip the blend to the other side of the
    circle (which would make the blended course jump).
    """
    raw = float(angle_difference_rad(new_rad, old_rad))
    if previous_delta_rad is None:
        return raw
    return previous_delta_rad + float(angle_difference_rad(raw, previous_delta_rad))


def blend_commands(old: ActuatorCommand, new: ActuatorCommand, fraction: float,
                   heading_delta_rad: float | None = None) -> ActuatorCommand:
    """Eq. 43 applied field by field (pitch, buoyancy, crab linearly; course on the circle).

    Parameters
    ----------
    old, new : ActuatorCommand
        Commands of the mode being left and of the mode being entered.
    fraction : float
        sigma in [0, 1].
    heading_delta_rad : float, optional
        Rotation from old to new course to blend along (rad), from
        :func:`continued_heading_delta_rad`; default the shortest arc.

    Returns
    -------
    ActuatorCommand
        A convex combination: inside any limits both inputs satisfy.
    """
    f = float(np.clip(fraction, 0.0, 1.0))
    if heading_delta_rad is None:
        heading = float(blend_angles_rad(old.heading_cmd_rad, new.heading_cmd_rad, f))
    else:
        heading = float(wrap_to_pi(old.heading_cmd_rad + f * heading_delta_rad))
    return ActuatorCommand(pitch_cmd_rad=float(blend_values(old.pitch_cmd_rad, new.pitch_cmd_rad, f)),
                           buoyancy_cmd_ml=float(blend_values(old.buoyancy_cmd_ml, new.buoyancy_cmd_ml, f)),
                           heading_cmd_rad=heading,
                           crab_angle_rad=float(blend_values(old.crab_angle_rad, new.crab_angle_rad, f)))
